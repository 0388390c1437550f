"""Smooth waypoint paths: quintic segments with continuous acceleration.

Part of the references (:mod:`marine_pbc.guidance.references` re-exports
:class:`Waypoints`); same conventions: NED, continuous headings, analytic
first and second derivatives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import polynomial as P

from marine_pbc.physics.params import check_dof

TWO_PI = 2.0 * math.pi

Evaluation = tuple[np.ndarray, np.ndarray, np.ndarray]

# --------------------------------------------------------------------------- waypoints

# Quintic Hermite basis on s ∈ [0, 1] (coefficients of 1, s, …, s⁵) for zero
# end accelerations: p(s) = P0 h00 + T V0 h10 + P1 h01 + T V1 h11.
_H00 = np.array([1.0, 0.0, 0.0, -10.0, 15.0, -6.0])
_H10 = np.array([0.0, 1.0, 0.0, -6.0, 8.0, -3.0])
_H01 = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])
_H11 = np.array([0.0, 0.0, 0.0, -4.0, 7.0, -3.0])

_HEADING_SAMPLES = 256
"""Samples per segment of the tangent-heading branch table (see Waypoints)."""

_MAX_HEADING_STEP = math.pi / 4.0
"""Largest heading change allowed between table samples; more means the path
(nearly) stops inside a segment, where the tangent heading is undefined."""


@dataclass(frozen=True)
class Waypoints:
    """Smooth path through timed waypoints, C² in position.

    Between consecutive waypoints each coordinate is a quintic polynomial in
    time with prescribed position, velocity and acceleration at both ends, so
    position, velocity and acceleration are continuous everywhere, including
    at the first and last waypoints where the path starts from and comes to
    rest. Before ``times[0]`` the first point is held, after ``times[-1]``
    the last point.

    Waypoint velocity rule (documented choice): V₀ = V_{K−1} = 0; interior
    V_i = (P_{i+1} − P_{i−1}) / (t_{i+1} − t_{i−1}) (non-uniform Catmull–Rom),
    except that both ends of a zero-length segment (two identical consecutive
    waypoints: a pause) get V = 0. All waypoint accelerations are zero. The
    path may overshoot a waypoint coordinate where the neighbours lie on the
    same side (as any C² interpolant through sharp corners does).

    Heading
    -------
    ``heading="given"``: ``points`` hold full poses ([x, y, ψ] for n = 3,
    [x, y, z, φ, θ, ψ] for n = 6) and the angles are interpolated by the same
    rule, so ψ*, ψ̇*, ψ̈* are continuous. Angles are used as given (not
    wrapped): give a continuous sequence.

    ``heading="tangent"``: ``points`` hold positions ([x, y] for n = 3,
    [x, y, z] for n = 6); φ* = θ* = 0 and ψ* = atan2(ẏ*, ẋ*), exact and
    continuous (unwrapped). At the first and last waypoints, where the path
    is at rest, ψ* is the limiting direction of travel (the velocity there
    has a double zero, divided out analytically), and that value is held
    before/after the path. The tangent heading depends on the third
    derivative of the position, which quintic segments do not match, so ψ̈*
    may jump at interior waypoints, and ψ̇* generally steps from 0 to a
    non-zero value where the motion starts and ends; use ``"given"`` when a
    C² heading is required. The tangent is undefined where the horizontal
    motion stops (a pause, a waypoint with zero interior velocity, or a
    reversal inside a segment); such paths raise :class:`ValueError`. The
    2π branch of atan2 is chosen from a table of the unwrapped heading
    sampled at construction (``_HEADING_SAMPLES`` per segment); the value and
    derivatives themselves are analytic.

    Parameters
    ----------
    points : (K, d) array_like
        K ≥ 2 waypoints; d as described above.
    times : (K,) array_like
        Strictly increasing arrival times [s].
    n : {3, 6}
        DOF count.
    heading : {"tangent", "given"}
        Heading rule (see above).
    """

    points: tuple[tuple[float, ...], ...]
    times: tuple[float, ...]
    n: int = 3
    heading: str = "tangent"
    _coeffs: np.ndarray = field(init=False, repr=False, compare=False)
    _durations: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _q: np.ndarray | None = field(init=False, repr=False, compare=False)
    _psi_table: np.ndarray | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = check_dof(self.n)
        object.__setattr__(self, "n", n)
        if self.heading not in ("tangent", "given"):
            raise ValueError(f'heading must be "tangent" or "given", got {self.heading!r}')
        tangent = self.heading == "tangent"
        d = (2 if n == 3 else 3) if tangent else n
        try:
            pts = np.array(self.points, dtype=float)
            ts = np.array(self.times, dtype=float)
        except (TypeError, ValueError):
            raise ValueError("points and times must be numeric arrays") from None
        if pts.ndim != 2 or pts.shape[1] != d:
            raise ValueError(
                f"points must have shape (K, {d}) for n={n}, heading={self.heading!r}; "
                f"got shape {pts.shape}"
            )
        K = pts.shape[0]
        if K < 2:
            raise ValueError(f"need at least 2 waypoints, got {K}")
        if ts.shape != (K,):
            raise ValueError(f"times must have shape ({K},), got {ts.shape}")
        if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(ts))):
            raise ValueError("points and times must be finite")
        T = np.diff(ts)
        if np.any(T <= 0.0):
            raise ValueError(f"times must be strictly increasing, got {ts.tolist()}")
        object.__setattr__(self, "points", tuple(tuple(float(v) for v in p) for p in pts))
        object.__setattr__(self, "times", tuple(float(v) for v in ts))
        object.__setattr__(self, "_durations", tuple(float(v) for v in T))

        # Waypoint velocities (rule in the class docstring).
        V = np.zeros_like(pts)
        V[1:-1] = (pts[2:] - pts[:-2]) / (ts[2:] - ts[:-2])[:, None]
        pause = np.all(pts[1:] == pts[:-1], axis=1)  # zero-length segments
        V[:-1][pause] = 0.0
        V[1:][pause] = 0.0

        # Segment coefficients in s = (t − t_j)/T_j: shape (K−1, 6, d).
        coeffs = (
            _H00[None, :, None] * pts[:-1, None, :]
            + _H10[None, :, None] * (V[:-1] * T[:, None])[:, None, :]
            + _H01[None, :, None] * pts[1:, None, :]
            + _H11[None, :, None] * (V[1:] * T[:, None])[:, None, :]
        )
        coeffs.setflags(write=False)
        object.__setattr__(self, "_coeffs", coeffs)

        if tangent:
            q, table = self._tangent_setup(coeffs, V)
            object.__setattr__(self, "_q", q)
            object.__setattr__(self, "_psi_table", table)
        else:
            object.__setattr__(self, "_q", None)
            object.__setattr__(self, "_psi_table", None)

    @staticmethod
    def _tangent_setup(coeffs: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reduced horizontal velocity polynomials and the heading branch table.

        For each segment, q(s) is dp_xy/ds divided by s² when the segment
        starts at rest and by (1 − s)² when it ends at rest (exact: the
        velocity and acceleration vanish there), so q has the direction of
        travel on the closed segment. Returns ``q`` of shape (K−1, 3, 5, 2)
        (q, q', q'' coefficient arrays padded to degree 4) and the unwrapped
        heading samples of shape (K−1, _HEADING_SAMPLES + 1).
        """
        nseg = coeffs.shape[0]
        K = nseg + 1
        horizontal_rest = np.all(V[:, :2] == 0.0, axis=1)
        interior = np.flatnonzero(horizontal_rest[1:-1]) + 1
        if interior.size:
            raise ValueError(
                f"tangent heading is undefined at waypoint {int(interior[0])}: the horizontal "
                'motion stops there (pause or reversal); use heading="given"'
            )
        q_all = np.zeros((nseg, 3, 5, 2))
        s_grid = np.linspace(0.0, 1.0, _HEADING_SAMPLES + 1)
        wrapped = np.empty((nseg, s_grid.size))
        for j in range(nseg):
            cols = []
            for k in range(2):
                dp = P.polyder(coeffs[j, :, k])  # degree 4 in s
                if j == 0:  # starts at rest (V₀ = 0 and A₀ = 0): divide by s²
                    dp = dp[2:]
                if j == K - 2:  # ends at rest: divide by (1 − s)²
                    dp, _ = P.polydiv(dp, [1.0, -2.0, 1.0])
                cols.append(dp)
            for k in range(2):
                c = cols[k]
                for order in range(3):
                    q_all[j, order, : c.size, k] = c
                    c = P.polyder(c) if c.size > 1 else np.zeros(1)
            qx = P.polyval(s_grid, q_all[j, 0, :, 0])
            qy = P.polyval(s_grid, q_all[j, 0, :, 1])
            scale = max(float(np.max(np.hypot(qx, qy))), 1e-300)
            if float(np.min(np.hypot(qx, qy))) <= 1e-9 * scale:
                raise ValueError(
                    f"tangent heading is undefined in segment {j}: the horizontal motion "
                    'stops inside it; use heading="given"'
                )
            wrapped[j] = np.arctan2(qy, qx)
        unwrapped = np.unwrap(wrapped.ravel()).reshape(wrapped.shape)
        steps = np.abs(np.diff(unwrapped, axis=1))
        if float(np.max(steps)) > _MAX_HEADING_STEP:
            j = int(np.argmax(np.max(steps, axis=1)))
            raise ValueError(
                f"tangent heading is undefined in segment {j}: the horizontal motion "
                'nearly stops or reverses inside it; use heading="given"'
            )
        q_all.setflags(write=False)
        unwrapped.setflags(write=False)
        return q_all, unwrapped

    def _columns(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Segment index j (N,), normalized time s (N,) and the columns (N, 3, d):
        position, velocity and acceleration of the interpolated coordinates.

        Element-wise operations only (no reductions whose order could depend on N),
        so one time gives the same bits alone or inside a batch.
        """
        times = np.asarray(self.times)
        c = self._coeffs
        nseg = c.shape[0]
        before, after = t <= times[0], t >= times[-1]
        j = np.clip(np.searchsorted(times, t, side="right") - 1, 0, nseg - 1)
        j[after] = nseg - 1
        T = np.asarray(self._durations)[j]
        s = (t - times[j]) / T
        s[before] = 0.0
        s[after] = 1.0
        s2 = s * s
        s3 = s2 * s
        # d⁰/dt⁰, d/dt, d²/dt² of [1, s, …, s⁵] (chain rule: ds/dt = 1/T)
        iT = 1.0 / T
        iT2 = iT * iT
        zero = np.zeros_like(s)
        rows = (
            (np.ones_like(s), s, s2, s3, s3 * s, s3 * s2),
            (zero, iT, 2.0 * s * iT, 3.0 * s2 * iT, 4.0 * s3 * iT, 5.0 * s3 * s * iT),
            (zero, zero, 2.0 * iT2, 6.0 * s * iT2, 12.0 * s2 * iT2, 20.0 * s3 * iT2),
        )
        cj = c[j]  # (N, 6, d)
        out = np.empty((t.size, 3, c.shape[2]))
        for r, basis in enumerate(rows):
            acc = basis[0][:, None] * cj[:, 0]
            for i in range(1, 6):
                acc = acc + basis[i][:, None] * cj[:, i]
            out[:, r] = acc
        out[before, 0] = c[0, 0]
        out[after, 0] = np.asarray(self.points[-1])
        out[before | after, 1:] = 0.0
        return j, s, before | after, out

    def _tangent_heading(self, j: np.ndarray, s: np.ndarray,
                         held: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """ψ*, ψ̇*, ψ̈* (N,) from the reduced velocity q of segments j at s."""
        q = self._q
        assert q is not None and self._psi_table is not None
        s2 = s * s
        powers = (np.ones_like(s), s, s2, s2 * s, s2 * s2)
        qj = q[j]  # (N, 3, 5, 2): rows q, q', q'' (derivatives in s); columns x, y
        acc = powers[0][:, None, None] * qj[:, :, 0]
        for i in range(1, 5):
            acc = acc + powers[i][:, None, None] * qj[:, :, i]
        (qx, qy), (qxd, qyd), (qxdd, qydd) = acc[:, 0].T, acc[:, 1].T, acc[:, 2].T
        psi_w = np.arctan2(qy, qx)
        ref = self._psi_table[j, np.rint(s * _HEADING_SAMPLES).astype(np.intp)]
        psi = psi_w + TWO_PI * np.rint((ref - psi_w) / TWO_PI)
        N = qx * qyd - qy * qxd
        D = qx * qx + qy * qy
        Nd = qx * qydd - qy * qxdd
        Dd = 2.0 * (qx * qxd + qy * qyd)
        T = np.asarray(self._durations)[j]
        psid = N / D / T
        psidd = (Nd * D - N * Dd) / (D * D) / (T * T)
        psid[held] = 0.0
        psidd[held] = 0.0
        return psi, psid, psidd

    def evaluate_many(self, t: np.ndarray) -> np.ndarray:
        """(η*, η̇*, η̈*) at the times ``t`` (N,) [s], as an (N, 3, n) array.

        The same numbers as :meth:`evaluate` at each time (which calls this).
        """
        t = np.asarray(t, dtype=float).reshape(-1)
        j, s, held, cols = self._columns(t)
        if self.heading == "given":
            return cols
        psi, psid, psidd = self._tangent_heading(j, s, held)
        n = self.n
        out = np.zeros((t.size, 3, n))
        if n == 3:
            out[:, :, :2] = cols[:, :, :2]
        else:
            out[:, :, :3] = cols
        out[:, 0, n - 1] = psi
        out[:, 1, n - 1] = psid
        out[:, 2, n - 1] = psidd
        return out

    def evaluate(self, t: float) -> Evaluation:
        """Return ``(eta_ref, eta_ref_dot, eta_ref_ddot)`` at time ``t`` [s]."""
        a, b, c = self.evaluate_many(np.array([t], dtype=float))[0]
        return a, b, c
