"""MuJoCo's own ``accelerometer`` and ``gyro`` at a site read the specific force and the
angular rate of marine_pbc.navigation.imu, including the added-mass dynamics the simulator
applies: a measured fact the IMU in the loop can rely on (its truth may come from either).

- A rigid body (no water): at a rotated, offset site, the sensors equal
  ``specific_force(a_b, ω, ω̇, R, r)`` and R_bsᵀ ω computed from MuJoCo's qacc, qvel (and
  free fall reads zero).
- The 6-DOF vehicle in the clean simulator (added mass, damping, restoring forces through
  ``qfrc_applied``): after a step the sensors hold the values at the step's start, and they
  equal the formula with ν̇ from the independent ODE oracle (tests/helpers/free_vehicle_ode.py)
  at that state; a surge force on the vehicle at rest reads F/(m + X_u̇), not F/m.
"""

from __future__ import annotations

import shutil

import mujoco
import numpy as np
from helpers.free_vehicle_ode import free_vehicle_rhs, quat_R
from helpers.open_loop import sixdof_thrust
from helpers.paths import REPO

from marine_pbc.navigation.imu import origin_acceleration, specific_force
from marine_pbc.physics.disturbances import BodyStep
from marine_pbc.sim.mujoco.model import load_vehicle
from marine_pbc.sim.mujoco.open_loop import OpenLoop
from marine_pbc.sim.mujoco.simulator import Simulator

ROUND_OFF = 1e-12
"""MuJoCo's accelerations come from its own factorisation of M (and, in water, from the
simulator's solve of M_mj + EᵀM_A E), the oracle's from numpy's solve of M: measured
agreement 2e-15 m/s² on O(1-10) m/s² values; 1e-12 leaves room for another BLAS."""

SITE = '<site name="imu_site" pos="0.25 -0.12 0.08" euler="0.3 -0.2 1.1"/>'
"""An IMU off the origin and rotated (radians: the models set ``<compiler angle="radian"/>``)."""

SENSORS = '<sensor><accelerometer site="imu_site"/><gyro site="imu_site"/></sensor>'

RIGID_MJCF = f"""
<mujoco><compiler angle="radian"/><option gravity="0 0 9.81"/>
  <worldbody><body name="vehicle"><freejoint/>
    <geom type="box" size="0.3 0.2 0.1" mass="10"/>{SITE}</body></worldbody>{SENSORS}
</mujoco>"""


def _site(model, data):
    R = data.xmat[1].reshape(3, 3)
    R_bs = R.T @ data.site_xmat[0].reshape(3, 3)
    return R, R_bs, model.site_pos[0].copy(), float(model.opt.gravity[2])


def test_mujoco_accelerometer_and_gyro_equal_the_specific_force_on_a_rigid_body():
    model = mujoco.MjModel.from_xml_string(RIGID_MJCF)
    rng = np.random.default_rng(0)
    for _ in range(3):
        data = mujoco.MjData(model)
        q = rng.standard_normal(4)
        data.qpos[3:7] = q / np.linalg.norm(q)
        data.qvel[:] = rng.standard_normal(6)
        data.xfrc_applied[1] = 20 * rng.standard_normal(6)
        mujoco.mj_forward(model, data)
        R, R_bs, r, g = _site(model, data)
        # free joint: linear qvel/qacc in world axes, angular in body axes
        a_b, w, w_dot = R.T @ data.qacc[:3], data.qvel[3:], data.qacc[3:]
        f = specific_force(a_b, w, w_dot, R, r, gravity=g)[0]
        np.testing.assert_allclose(data.sensordata[:3], R_bs.T @ f, rtol=0, atol=ROUND_OFF)
        np.testing.assert_allclose(data.sensordata[3:], R_bs.T @ w, rtol=0, atol=ROUND_OFF)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)  # at rest, falling freely: no specific force
    np.testing.assert_allclose(data.sensordata[:3], 0.0, atol=ROUND_OFF)


def _vehicle_with_imu(tmp_path):
    for f in (REPO / "models").glob("open_frame_uuv*.xml"):
        shutil.copy(f, tmp_path / f.name)
    path = tmp_path / "open_frame_uuv_6dof.xml"
    text = path.read_text()
    text = text.replace('<freejoint name="vehicle_root"/>',
                        '<freejoint name="vehicle_root"/>' + SITE, 1)
    text = text.replace("</actuator>", "</actuator>" + SENSORS, 1)
    path.write_text(text)
    return load_vehicle(path, "free", thruster_limits=None)


def test_the_accelerometer_sees_the_added_mass_dynamics(tmp_path):
    veh = _vehicle_with_imu(tmp_path)
    p = veh.params
    # a surge force on the vehicle at rest, level: u̇ = F / (m + X_u̇)
    F = 58.0
    sim = Simulator(veh, disturbance=BodyStep((F, 0, 0, 0, 0, 0)))
    sim.reset(np.zeros(6), np.zeros(6))
    with sim.session(3):
        sim.step()
        R, R_bs, r, g = _site(veh.model, sim.data)
        surge = R_bs @ sim.data.sensordata[:3]  # body axes (at rest: no ω terms)
    m_total = p.M[0, 0]
    assert p.M_A[0, 0] > 0.5 * p.M_RB[0, 0]  # the added mass is not small
    assert abs(surge[0] - F / m_total) < ROUND_OFF
    assert abs(surge[0] - F / p.M_RB[0, 0]) > 0.1  # what a sensor blind to it would read

    # moving, rolling and pitching under thrust: the reading at a step's start is the
    # formula with the oracle's ν̇ at the state of that start
    sim = Simulator(veh, OpenLoop(sixdof_thrust))
    eta0 = np.array([0.0, 0.0, 1.0, 0.1, -0.05, 0.4])
    nu0 = np.array([0.3, -0.1, 0.05, 0.08, -0.06, 0.1])
    sim.reset(eta0, nu0)
    rhs = free_vehicle_rhs(p, veh.B6, sixdof_thrust)
    with sim.session(40):
        for _ in range(30):
            t = float(sim.data.time)
            state = np.concatenate([sim.data.qpos, veh.joints.E(sim.data.qpos)
                                    @ sim.data.qvel])
            sim.step()
        R, R_bs, r, g = _site(veh.model, sim.data)
        reading = sim.data.sensordata.copy()
    nu = state[7:]
    nu_dot = rhs(t, state)[7:]
    R0 = quat_R(state[3:7])
    f = specific_force(origin_acceleration(nu, nu_dot), nu[3:], nu_dot[3:], R0, r, gravity=g)
    np.testing.assert_allclose(reading[:3], R_bs.T @ f[0], rtol=0, atol=ROUND_OFF)
    np.testing.assert_allclose(reading[3:], R_bs.T @ nu[3:], rtol=0, atol=ROUND_OFF)
