"""The default IDA-PBC gains (``marine_pbc.control.ida_pbc_tuned``): the design conditions
on every bundled design model, the poles of the linearised closed loop (41) where the rule
says they are, partial gains, and a scenario that leaves them out."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from conftest import MODELS, SCENARIOS

from marine_pbc.control.ida_pbc import Gains, IdaPbcController
from marine_pbc.control.ida_pbc_tuned import (
    ROTATION_OMEGA,
    TRANSLATION_OMEGA,
    axis_omegas,
    axis_poles,
    tuned_gains,
)
from marine_pbc.errors import GainError
from marine_pbc.runner import build, run_scenario
from marine_pbc.scenario import load_scenario
from marine_pbc.sim import load_vehicle

BUNDLED = [("open_frame_uuv.xml", "planar"), ("open_frame_uuv_6dof.xml", "free"),
           ("bluerov2_heavy.xml", "planar"), ("bluerov2_heavy.xml", "free")]

POLE_RTOL = 1e-9
"""Relative tolerance on the linearised loop's eigenvalues against the rule's roots: the
roots of each axis are simple (−ω, −ω ± jω/√2), so LAPACK finds them to ~1e-14 relative
(measured 1e-15); 1e-9 leaves room for other BLAS while a wrong factor anywhere in the
rule (even 1 %) moves a root by 1e-3."""


@pytest.fixture(scope="module", params=BUNDLED, ids=lambda c: f"{c[0]}-{c[1]}")
def plant(request):
    file, joints = request.param
    return load_vehicle(MODELS / file, joints, thruster_limits=None).plant


def linearised_loop(gains: Gains, M: np.ndarray, J: np.ndarray) -> np.ndarray:
    """ẋ = A x of (41) with d(t) = 0, J(η) frozen at ``J``, x = (η̃, p̃, ζ − α):
    the interconnection matrix times ∇H_d = (2 K_d η̃, M⁻¹ p̃, K_I (ζ − α))."""
    n = M.shape[0]
    Z = np.zeros((n, n))
    interconnection = np.block([[gains.S11, J, J],
                                [-J.T, gains.S22, -gains.S33.T],
                                [-J.T, gains.S33, gains.S33]])
    hessian = np.block([[2 * gains.K_d, Z, Z], [Z, np.linalg.inv(M), Z],
                        [Z, Z, gains.K_I]])
    return interconnection @ hessian


def test_design_conditions_on_every_bundled_model(plant):
    g = tuned_gains(plant)  # Gains checks (36)-(38) and K_I, K_d SPD itself; again here
    assert g.n == plant.n
    for S in (g.S11, g.S22, g.S33):
        assert np.linalg.eigvalsh(S + S.T).max() < 0
    for K in (g.K_I, g.K_d):
        np.testing.assert_array_equal(K, K.T)
        assert np.linalg.eigvalsh(K).min() > 0


def test_linearised_poles_where_the_rule_puts_them(plant):
    """With M's diagonal (each axis decoupled) and J = I, the 3n eigenvalues of the
    linearised loop are the rule's roots of every axis."""
    g = tuned_gains(plant)
    M = np.diag(np.diag(np.asarray(plant.M, dtype=float)))
    eig = np.linalg.eigvals(linearised_loop(g, M, np.eye(plant.n)))
    expected = np.concatenate([axis_poles(w) for w in axis_omegas(plant)])
    key = lambda z: (round(z.real, 6), round(z.imag, 6))  # noqa: E731
    got, want = sorted(eig, key=key), sorted(expected, key=key)
    np.testing.assert_allclose(got, want, rtol=POLE_RTOL, atol=0)


def test_full_design_model_stays_stable(plant):
    """The full M (the open-frame vehicle's sway-yaw coupling) and J at other headings move
    the roots but keep them in the left half-plane (Property 2)."""
    g = tuned_gains(plant)
    M = np.asarray(plant.M, dtype=float)
    for psi in (0.0, 0.7, np.pi / 2, 2.5):
        J = np.eye(plant.n)
        c, s = np.cos(psi), np.sin(psi)
        J[:2, :2] = [[c, -s], [s, c]]
        assert np.linalg.eigvals(linearised_loop(g, M, J)).real.max() < 0, psi


def test_axis_classes():
    class P:
        n, M = 3, np.eye(3)

    np.testing.assert_array_equal(axis_omegas(P()), [TRANSLATION_OMEGA, TRANSLATION_OMEGA,
                                                     ROTATION_OMEGA])
    P.n, P.M, P.dofs = 6, np.eye(6), (0, 1, 2, 3, 4, 5)
    np.testing.assert_array_equal(axis_omegas(P()), [TRANSLATION_OMEGA] * 3 + [ROTATION_OMEGA] * 3)


def test_bluerov2_rule_is_the_hand_scaling():
    """The BlueROV2 scenarios scale the same loop by hand, with M rounded (20, 20, 32, 0.5
    for the rotations): the rule on those masses gives their gains exactly."""
    data = yaml.safe_load((SCENARIOS / "bluerov2_helix.yaml").read_text())

    class Rounded:
        n, dofs, M = 6, (0, 1, 2, 3, 4, 5), np.diag([20, 20, 32, 0.5, 0.5, 0.5])

    g = tuned_gains(Rounded())
    for name, diag in data["controller"]["gains"].items():
        np.testing.assert_allclose(np.diag(getattr(g, name)), diag, rtol=1e-12, err_msg=name)


def test_partial_gains_replace_only_theirs(plant):
    S22 = -3.0 * np.eye(plant.n)
    g = tuned_gains(plant, S22=S22)
    full = tuned_gains(plant)
    np.testing.assert_array_equal(g.S22, S22)
    for name in ("S11", "S33", "K_I", "K_d"):
        np.testing.assert_array_equal(getattr(g, name), getattr(full, name))
    with pytest.raises(GainError) as e:
        tuned_gains(plant, K_d=-np.eye(plant.n))
    assert e.value.matrix == "K_d"


def _scenario(tmp_path, gains):
    data = yaml.safe_load((SCENARIOS / "paper_circle_clean.yaml").read_text())
    data["model"]["file"] = str(MODELS / "open_frame_uuv.xml")
    data["simulation"]["duration"] = 1.0
    if gains is None:
        data["controller"].pop("gains")
    else:
        data["controller"]["gains"] = gains
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_scenario(path)


def test_scenario_gains_optional_partial_and_recorded(tmp_path):
    none = build(_scenario(tmp_path, None)).controller
    assert isinstance(none, IdaPbcController)
    assert none.gains == tuned_gains(none.plant)
    partial = build(_scenario(tmp_path, {"K_d": [1.0, 2.0, 3.0]})).controller
    np.testing.assert_array_equal(partial.gains.K_d, np.diag([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(partial.gains.S22, none.gains.S22)
    meta = run_scenario(_scenario(tmp_path, {"K_d": [1.0, 2.0, 3.0]})).record.meta
    assert meta["controller_gains"]["K_d"] == [1.0, 2.0, 3.0]
    assert meta["controller_gains"]["S22"] == np.diag(none.gains.S22).tolist()


def test_all_gains_given_are_used_as_written(tmp_path):
    """A scenario with every gain runs the scenario's gains (the goldens pin the runs)."""
    sc = load_scenario(SCENARIOS / "paper_circle_clean.yaml")
    assert build(sc).controller.gains == Gains.paper()
