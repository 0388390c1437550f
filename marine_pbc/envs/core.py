"""What the environments share: the observation vector, the action scaling and the reward.

Pure numpy, one definition used by :class:`~marine_pbc.envs.env.MarinePbcEnv` and the
batched :class:`~marine_pbc.envs.vector.MarinePbcVectorEnv` (README "Gymnasium
environments" lists the same).

Observation (float32, finite bounds; values beyond a bound are clipped to it), for n DOF
(3 planar, 6) and m thrusters, from the *measured* state of the sample:

============  ====  =====================================================  ===========
block         size  content                                                bound
============  ====  =====================================================  ===========
error         n     position error η̃_p rotated into the body frame (Rᵀ,    ±POSITION_BOUND_M
                    measured attitude); attitude errors wrapped to (−π, π]   (±π angles)
velocity      n     body velocity ν                                        ±VELOCITY_BOUND
ref_velocity  n     reference velocity η̇* (position part rotated into the  ±VELOCITY_BOUND
                    body frame)
ref_accel     n     reference acceleration η̈* (idem)                      ±ACCEL_BOUND
prev_action   k     the previous action (only with ``previous_action``)    ±1
============  ====  =====================================================  ===========

Action in [−1, 1]^k: thruster commands u = a · u_max (k = m; u_max the thrusters' force
limit, per thruster) or τ = a · τ_max (k = n; τ_max per axis, the largest |τ_i| the
thrusters can give: Σ_j |B_ij| u_max,j, or given).

Reward of a step (period T), from the true state at the step's end:
``r = −T (‖e_p‖² / (1 m)² + w_att ‖e_att‖² + w_u ‖a‖² / k)`` — the squared position and
attitude errors whose RMS the run metrics report, and the effort as the normalised
command (defaults ``w_att = 1 rad⁻²``, ``w_u = 0.01``).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ACCEL_BOUND", "POSITION_BOUND_M", "VELOCITY_BOUND", "EnvLayout"]

POSITION_BOUND_M = 20.0
"""Bound of the body-frame position error in the observation [m] (the default safety
radius, 10 m, terminates the episode well inside it)."""
VELOCITY_BOUND = 5.0
"""Bound of the velocities [m/s, rad/s] (the vehicles move at ~1 m/s)."""
ACCEL_BOUND = 5.0
"""Bound of the reference accelerations [m/s², rad/s²]."""


def _rot_T(eta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rᵀ(η) v for the position part v (2 planar, 3): body-frame components."""
    if eta.size == 3:
        c, s = math.cos(eta[2]), math.sin(eta[2])
        return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])
    phi, theta, psi = eta[3], eta[4], eta[5]
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    R = np.array([[cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
                  [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
                  [-st, ct * sf, ct * cf]])
    return R.T @ v


def _rot_T_many(eta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """:func:`_rot_T` row by row: eta (N, n), v (N, 2 or 3).  Planar: cos/sin by ``math``
    per row (numpy's vectorised ones may round differently by array length), the rest
    elementwise, so a row's result does not depend on the other rows."""
    if eta.shape[1] == 3:
        c = np.array([math.cos(x) for x in eta[:, 2]])
        s = np.array([math.sin(x) for x in eta[:, 2]])
        out = np.empty_like(v)
        out[:, 0] = c * v[:, 0] + s * v[:, 1]
        out[:, 1] = -s * v[:, 0] + c * v[:, 1]
        return out
    return np.array([_rot_T(e, x) for e, x in zip(eta, v, strict=True)])


def wrap(a):
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


class EnvLayout:
    """The spaces' shapes and bounds of one vehicle, and the three maps (module docstring).

    Parameters
    ----------
    n, m : DOF and thrusters.
    action : ``"thrusters"`` or ``"tau"``.
    scale : (k,) the command of action 1 per entry (u_max or τ_max).
    previous_action : append the previous action to the observation.
    w_att, w_u : reward weights.
    """

    def __init__(self, n: int, m: int, action: str, scale: np.ndarray, *,
                 previous_action: bool = False, w_att: float = 1.0, w_u: float = 0.01) -> None:
        self.n, self.m, self.action = n, m, action
        self.k = m if action == "thrusters" else n
        self.scale = np.asarray(scale, dtype=float)
        self.previous_action = previous_action
        self.w_att, self.w_u = w_att, w_u
        self.npos = 2 if n == 3 else 3
        ang = np.full(n - self.npos, math.pi)
        err = np.concatenate([np.full(self.npos, POSITION_BOUND_M), ang])
        hi = np.concatenate([err, np.full(n, VELOCITY_BOUND), np.full(n, VELOCITY_BOUND),
                             np.full(n, ACCEL_BOUND)])
        if previous_action:
            hi = np.concatenate([hi, np.ones(self.k)])
        self.obs_high = hi.astype(np.float32)

    def observation(self, obs, prev_action: np.ndarray | None) -> np.ndarray:
        """The observation vector of a :class:`marine_pbc.stepping.Observation` (the one-row
        case of :meth:`observations`, so single and vector envs agree bit for bit)."""
        prev = None if prev_action is None else np.asarray(prev_action)[None, :]
        return self.observations([obs], prev)[0]

    def observations(self, obs: list, prev_actions: np.ndarray | None) -> np.ndarray:
        """:meth:`observation` of several samples at once (the vector env), (N, size)."""
        p = self.npos
        eta = np.array([o.eta for o in obs])
        err = np.array([o.error for o in obs])
        rv = np.array([o.eta_ref_dot for o in obs])
        ra = np.array([o.eta_ref_ddot for o in obs])
        parts = [_rot_T_many(eta, err[:, :p]), err[:, p:], np.array([o.nu for o in obs]),
                 _rot_T_many(eta, rv[:, :p]), rv[:, p:], _rot_T_many(eta, ra[:, :p]), ra[:, p:]]
        if self.previous_action:
            parts.append(np.zeros((len(obs), self.k)) if prev_actions is None else prev_actions)
        v = np.concatenate(parts, axis=1).astype(np.float32)
        return np.clip(v, -self.obs_high, self.obs_high)

    def rewards(self, obs: list, actions: np.ndarray, period: float) -> np.ndarray:
        """:meth:`reward` of several samples at once, (N,)."""
        p = self.npos
        e = np.array([o.eta_true - o.eta_ref for o in obs])
        ea = wrap(e[:, p:])
        a = np.asarray(actions, dtype=float)
        return -period * (np.einsum("ij,ij->i", e[:, :p], e[:, :p])
                          + self.w_att * np.einsum("ij,ij->i", ea, ea)
                          + self.w_u * np.einsum("ij,ij->i", a, a) / self.k)

    def position_errors(self, obs: list) -> np.ndarray:
        """:meth:`position_error` of several samples, (N,)."""
        p = self.npos
        e = np.array([o.eta_true[:p] - o.eta_ref[:p] for o in obs])
        return np.sqrt(np.einsum("ij,ij->i", e, e))

    def command(self, action: np.ndarray) -> np.ndarray:
        """The command of an action in [−1, 1]^k (τ or u)."""
        return np.asarray(action, dtype=float) * self.scale

    def reward(self, obs, action: np.ndarray, period: float) -> float:
        """The step's reward from the true state of ``obs`` (module docstring)."""
        return float(self.rewards([obs], np.asarray(action)[None, :], period)[0])

    def position_error(self, obs) -> float:
        """‖η_p − η*_p‖ of the true state [m] (the safety test)."""
        return float(self.position_errors([obs])[0])

