"""Independent oracle for the free (6-DOF) vehicle in open loop, shared by the tests.

The equations are written here from the physics, independently of the adapter: the
Kirchhoff form of C(ν)ν (C_RB + C_A from the momentum h = Mν), the restoring force of weight
and buoyancy from the rotation matrix, and quaternion kinematics, integrated with scipy's
DOP853 far tighter than the tolerances the tests assert.  Only the damping D(ν) is taken
from the parameters' own function (it is a plain sum of the model's terms).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from marine_pbc.physics import hydrodynamics as hd
from marine_pbc.physics.vehicle import VehicleParams

ODE_RTOL = 1e-11
ODE_ATOL = 1e-12
"""The oracle is integrated far tighter (rtol 1e-11) than the tolerances asserted."""


def quat_R(q: np.ndarray) -> np.ndarray:
    """Rotation matrix body → NED of a (not necessarily unit) quaternion [w, x, y, z]."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def free_vehicle_rhs(
    params: VehicleParams, B6: np.ndarray, thrust: Callable[[float], np.ndarray]
) -> Callable[[float, np.ndarray], np.ndarray]:
    """ṡ(t, s) for s = [p (3, NED), q (4, quaternion), ν (6, body)].

    M ν̇ = B6 u(t) − C(ν)ν − D(ν)ν − G(q), with C(ν)ν = [ω × h₁; v × h₁ + ω × h₂] (h = Mν).
    """
    M = params.M
    W, Bf, r_g, r_b = params.W, params.B, params.r_g, params.r_b

    def rhs(t: float, s: np.ndarray) -> np.ndarray:
        q, nu = s[3:7], s[7:]
        R = quat_R(q)
        h = M @ nu
        v, w = nu[:3], nu[3:]
        C_nu = np.concatenate([np.cross(w, h[:3]), np.cross(v, h[:3]) + np.cross(w, h[3:])])
        D_nu = params.D(nu) @ nu
        down = R.T @ np.array([0, 0, 1.0])
        weight, buoy = W * down, -Bf * down
        G = -np.concatenate([weight + buoy, np.cross(r_g, weight) + np.cross(r_b, buoy)])
        nu_dot = np.linalg.solve(M, B6 @ thrust(t) - C_nu - D_nu - G)
        qw, qx, qy, qz = q
        q_dot = 0.5 * np.array(
            [
                -qx * w[0] - qy * w[1] - qz * w[2],
                qw * w[0] + qy * w[2] - qz * w[1],
                qw * w[1] - qx * w[2] + qz * w[0],
                qw * w[2] + qx * w[1] - qy * w[0],
            ]
        )
        return np.concatenate([R @ v, q_dot, nu_dot])

    return rhs


def solve_free_vehicle(vehicle, params: VehicleParams, thrust, eta0, nu0, t_eval):
    """Integrate the oracle from (η0, ν0) over ``t_eval``; returns scipy's solution.

    ``vehicle`` is the compiled vehicle (its joints give the initial quaternion, its B6 the
    thrust allocation); ``params`` the coefficients to integrate with.
    """
    qpos0, _ = vehicle.joints.qpos_qvel(np.asarray(eta0), np.asarray(nu0))
    sol = solve_ivp(
        free_vehicle_rhs(params, vehicle.B6, thrust),
        (t_eval[0], t_eval[-1]),
        np.concatenate([qpos0, nu0]),
        t_eval=t_eval,
        method="DOP853",
        rtol=ODE_RTOL,
        atol=ODE_ATOL,
    )
    assert sol.success, sol.message
    return sol


def position_error(sol, eta: np.ndarray) -> float:
    """max over the rows of ‖p_ode − p_sim‖ [m]."""
    return float(np.max(np.linalg.norm(sol.y[:3].T - eta[:, :3], axis=1)))


def attitude_error(sol, eta: np.ndarray, every: int = 50) -> float:
    """max rotation angle between the two attitudes, every ``every``-th row [rad]."""
    err = 0.0
    for k in range(0, eta.shape[0], every):
        R_ode = quat_R(sol.y[3:7, k])
        R_sim = hd.rotation(*eta[k, 3:])
        cos_angle = np.clip((np.trace(R_sim.T @ R_ode) - 1) / 2, -1, 1)
        err = max(err, float(np.arccos(cos_angle)))
    return err
