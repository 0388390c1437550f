"""The compiled MJCF vehicle: parameters read from the model and the allocation matrix."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import MODEL_6DOF, PAPER_MODEL

from marine_pbc.errors import ModelError
from marine_pbc.sim import load_vehicle

MATRIX_TOL = 1e-12
"""Matrices read from the model are the typed numbers up to rounding."""

PAPER_M = np.array([[290.0, 0, 0], [0, 404, 50], [0, 50, 132]])


def x_layout(positions_xy, angles) -> np.ndarray:
    """Closed-form 3×4 X allocation: column i = [cos a_i, sin a_i, x_i sin a_i − y_i cos a_i]."""
    cols = [
        [np.cos(a), np.sin(a), x * np.sin(a) - y * np.cos(a)]
        for (x, y), a in zip(positions_xy, angles, strict=True)
    ]
    return np.array(cols).T


def test_planar_model_has_the_papers_mass_and_damping():
    veh = load_vehicle(PAPER_MODEL, "planar")
    assert veh.n == 3 and veh.m == 4 and veh.model.nv == 3
    np.testing.assert_allclose(veh.plant.M, PAPER_M, atol=MATRIX_TOL)
    u, v = 0.3, -0.2
    np.testing.assert_allclose(
        veh.plant.D(np.array([u, v, 0.1])),
        np.diag([95 + 268 * abs(v), 613 + 164 * abs(u), 105]),
        atol=MATRIX_TOL,
    )
    assert veh.params.W == pytest.approx(140 * 9.81)


def test_allocation_matrix_equals_closed_form_x_layout():
    veh = load_vehicle(PAPER_MODEL, "planar")
    q = np.pi / 4
    expected = x_layout([(0.5, 0.35), (0.5, -0.35), (-0.5, 0.35), (-0.5, -0.35)], [-q, q, q, -q])
    np.testing.assert_allclose(veh.B, expected, atol=MATRIX_TOL)
    assert np.linalg.matrix_rank(veh.B) == 3


def test_allocation_matrix_agrees_with_mujoco_actuator_moments():
    """At an arbitrary pose the generalized actuator moments equal Eᵀ B6 (free joint)."""
    veh = load_vehicle(MODEL_6DOF, "free")
    assert np.linalg.matrix_rank(veh.B6) == 6
    m = veh.model
    d = mujoco.MjData(m)
    d.qpos[:3] = [1.0, -2.0, 0.5]
    d.qpos[3:7] = np.array([0.9, 0.1, -0.2, 0.3]) / np.linalg.norm([0.9, 0.1, -0.2, 0.3])
    mujoco.mj_forward(m, d)
    moment = np.zeros((m.nu, m.nv))
    mujoco.mju_sparse2dense(
        moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind
    )
    E = veh.joints.E(d.qpos)
    np.testing.assert_allclose(moment[veh.thruster_ids].T, E.T @ veh.B6, atol=MATRIX_TOL)


def test_variants_limits_dynamics_and_integrators():
    veh = load_vehicle(
        PAPER_MODEL,
        "free",
        thruster_limits=(-40.0, 60.0),
        thruster_time_constant=0.2,
        n_integrators=6,
    )
    m = veh.model
    assert m.nv == 6 and veh.n == 6
    np.testing.assert_array_equal(m.actuator_ctrlrange[veh.thruster_ids], [[-40, 60]] * 4)
    assert np.all(m.actuator_dyntype[veh.thruster_ids] == mujoco.mjtDyn.mjDYN_FILTER)
    assert np.all(m.actuator_dynprm[veh.thruster_ids, 0] == 0.2)
    assert len(veh.integrator_ids) == 6
    assert np.all(m.actuator_gainprm[veh.integrator_ids] == 0)
    ideal = load_vehicle(PAPER_MODEL, "planar", thruster_limits=None)
    assert not np.any(ideal.model.actuator_ctrllimited[ideal.thruster_ids])


def test_bad_models_raise_model_error(tmp_path):
    with pytest.raises(ModelError, match="not found"):
        load_vehicle(tmp_path / "nope.xml")
    with pytest.raises(ModelError, match="unknown joint variant"):
        load_vehicle(PAPER_MODEL, "hovercraft")
    bad = tmp_path / "bad.xml"
    bad.write_text(
        "<mujoco><worldbody><body name='vehicle'><freejoint/>"
        "<geom size='0.1'/></body></worldbody></mujoco>"
    )
    with pytest.raises(ModelError, match="thruster"):
        load_vehicle(bad)
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody>")
    with pytest.raises(ModelError, match="cannot parse"):
        load_vehicle(broken)


def test_implicit_integrators_and_multibody_vehicles_are_refused(tmp_path):
    text = PAPER_MODEL.read_text()
    implicit = tmp_path / "implicit.xml"
    implicit.write_text(text.replace('integrator="RK4"', 'integrator="implicitfast"').replace(
        "open_frame_uuv_", str(PAPER_MODEL.parent / "open_frame_uuv_")))
    with pytest.raises(ModelError, match="RK4 or Euler"):
        load_vehicle(implicit)
    two = tmp_path / "two.xml"
    two.write_text(text.replace('<include file="open_frame_uuv_hull.xml"/>',
                                '<include file="open_frame_uuv_hull.xml"/>'
                                '<body name="arm"><geom size="0.05" mass="1"/></body>').replace(
        "open_frame_uuv_", str(PAPER_MODEL.parent / "open_frame_uuv_")))
    with pytest.raises(ModelError, match="single rigid body"):
        load_vehicle(two)
