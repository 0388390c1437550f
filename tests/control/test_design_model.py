"""A design model that is not the plant: ``controller.model``.

The controller cancels C(ν)ν + D(ν)ν and shapes the energy with the *design* model's M;
when that model is wrong the cancellation is not exact.  On the paper's circle the
body-frame velocities are constant once tracking, so the residual of a wrong model is a
constant body-frame force, which the integral action rejects: the error still vanishes.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import MODEL_6DOF, MODELS, SCENARIOS

from marine_pbc.errors import ScenarioError
from marine_pbc.physics.vehicle import SCALE_FACTORS, scaled
from marine_pbc.runner import run_scenario
from marine_pbc.scenario import parse_scenario
from marine_pbc.sim import load_vehicle

MISMATCH_FINAL_TOL = 1e-5
"""‖(x̃, ỹ)‖ at t = 150 s with ±20 % added mass and damping in the design model [m]: the
integral action rejects the constant residual, so the error decays exponentially as with
the exact model (measured 1.5e-6 m at +20 %, 6.8e-8 m exact)."""
MIN_DEVIATION = 1e-3
"""A mismatch of 10 % visibly changes the closed loop [m] (measured 0.02 m of deviation
from the exact-model trajectory), so the growth test below is not comparing noise."""


def circle_scenario(design: dict | None = None) -> dict:
    """The paper circle (no noise), a constant body disturbance from t = 0, an offset start."""
    base = yaml.safe_load((SCENARIOS / "paper_circle_clean.yaml").read_text())
    base["disturbances"] = [{"type": "body_step", "value": [100.0, 200.0, 20.0]}]
    base["initial"] = {"position": [3.7, -0.2], "attitude_deg": [95.0]}
    if design is not None:
        base["controller"]["model"] = design
    return base


def run(data: dict, base_dir: Path = SCENARIOS):
    return run_scenario(parse_scenario(data, base_dir=base_dir, text=""))


@pytest.fixture(scope="module")
def exact():
    return run(circle_scenario())


def test_scaled_multiplies_exactly_its_group():
    p = load_vehicle(MODEL_6DOF, "free").params
    ones = scaled(p)
    assert ones.W == p.W and ones.B == p.B
    for k in ("M_RB", "M_A", "D_lin", "D_quad", "r_g", "r_b"):
        np.testing.assert_array_equal(getattr(ones, k), getattr(p, k))
    q = scaled(p, mass=2.0, added_mass=0.5, damping_linear=3.0, damping_quadratic=0.25,
               buoyancy=1.5, center_of_buoyancy_z=4.0)
    np.testing.assert_array_equal(q.M_RB, 2.0 * p.M_RB)
    assert q.W == 2.0 * p.W and q.B == 1.5 * p.B
    np.testing.assert_array_equal(q.M_A, 0.5 * p.M_A)
    np.testing.assert_array_equal(q.D_lin, 3.0 * p.D_lin)
    np.testing.assert_array_equal(q.D_quad[:, :3], p.D_quad[:, :3])  # the indices stay
    np.testing.assert_array_equal(q.D_quad[:, 3], 0.25 * p.D_quad[:, 3])
    np.testing.assert_array_equal(q.r_b, [p.r_b[0], p.r_b[1], 4.0 * p.r_b[2]])
    np.testing.assert_array_equal(q.r_g, p.r_g)
    with pytest.raises(ValueError, match="valid: mass"):
        scaled(p, inertia=2.0)


def test_exact_design_model_gives_todays_results_bit_for_bit(exact, tmp_path):
    """Omitted, the plant's own file, and factors of 1 are the same run, bit for bit."""
    same_file = run(circle_scenario({"file": "../models/open_frame_uuv.xml"}))
    ones = run(circle_scenario({"scale": dict.fromkeys(SCALE_FACTORS, 1.0)}))
    for other in (same_file, ones):
        assert other.path == exact.path == "fast"
        for name in exact.record.SERIES:
            np.testing.assert_array_equal(getattr(other.record, name),
                                          getattr(exact.record, name), err_msg=name)
    assert exact.record.meta["controller_model"] == "plant"
    assert same_file.record.meta["controller_model"] == {
        "file": "../models/open_frame_uuv.xml", "scale": {}}


def test_small_mismatch_still_converges_under_a_constant_disturbance():
    for f in (0.8, 1.2):
        factors = {"added_mass": f, "damping_linear": f, "damping_quadratic": f}
        res = run(circle_scenario({"scale": factors}))
        assert res.path == "fast"  # a design model ≠ plant runs on the native path
        err = np.linalg.norm(res.record.error[-1, :2])
        assert err < MISMATCH_FINAL_TOL, f"factor {f}: final error {err:.3e} m"
        assert res.record.meta["controller_model"]["scale"] == factors


def test_deviation_from_the_exact_loop_grows_with_the_mismatch(exact):
    def deviation(f):
        rec = run(circle_scenario({"scale": {"added_mass": f}})).record
        return float(np.max(np.linalg.norm(rec.eta[:, :2] - exact.record.eta[:, :2], axis=1)))

    over = [deviation(f) for f in (1.1, 1.2, 1.5, 2.0)]
    under = [deviation(f) for f in (0.9, 0.8, 0.5)]
    assert over[0] > MIN_DEVIATION and under[0] > MIN_DEVIATION
    assert np.all(np.diff(over) > 0), over
    assert np.all(np.diff(under) > 0), under


def test_design_model_from_another_file(tmp_path, exact):
    """An edited copy of the model (added mass +30 %) as the design model equals the same
    factor given under ``scale``, bit for bit: the file is read, not the plant."""
    for name in ("open_frame_uuv.xml", "open_frame_uuv_hull.xml",
                 "open_frame_uuv_hydrodynamics.xml"):
        shutil.copy(MODELS / name, tmp_path / name)
    hydro = tmp_path / "open_frame_uuv_hydrodynamics.xml"
    text = hydro.read_text()
    marker = 'name="marine_pbc_added_mass" data="'
    start = text.index(marker) + len(marker)
    end = text.index('"', start)
    values = np.array(text[start:end].split(), dtype=float) * 1.3
    hydro.write_text(text[:start] + " ".join(repr(float(v)) for v in values) + text[end:])
    from_file = run(circle_scenario({"file": str(tmp_path / "open_frame_uuv.xml")}))
    from_scale = run(circle_scenario({"scale": {"added_mass": 1.3}}))
    assert not np.array_equal(from_file.record.eta, exact.record.eta)
    np.testing.assert_array_equal(from_file.record.eta, from_scale.record.eta)


@pytest.mark.parametrize(
    ("model", "key"),
    [
        ("plant", "controller.model"),
        ({"scale": {"inertia": 2.0}}, "controller.model.scale.inertia"),
        ({"scale": {"mass": 0.0}}, "controller.model.scale.mass"),
        ({"scale": {"added_mass": -0.1}}, "controller.model.scale.added_mass"),
        ({"scale": {"damping_linear": 1e308}}, "controller.model.scale.damping_linear"),
        ({"scale": {"buoyancy": "x"}}, "controller.model.scale.buoyancy"),
        ({"scale": [1.0]}, "controller.model.scale"),
        ({"file": "no_such_model.xml"}, "controller.model.file"),
        ({"file": 3}, "controller.model.file"),
        ({"files": "a.xml"}, "controller.model.files"),
    ],
)
def test_bad_design_models_name_the_key(model, key):
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(circle_scenario(model), base_dir=SCENARIOS, text="")
    assert exc.value.key_path == key, str(exc.value)
