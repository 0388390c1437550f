"""The baseline controllers wired into the closed loop and the scenario (``controller.type``).

The control laws themselves are proved in ``tests/control/test_baselines.py``; here: the common
interface (ClosedLoop treats every controller alike, z sized by ``n_states``, the energy
column, the anti-windup hook), the scenario key and its one-line errors, and the tuned
defaults converging on the bundled vehicles (clean numpy path).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from conftest import SCENARIOS

from marine_pbc.control.closed_loop import ClosedLoop
from marine_pbc.control.pid import PidController, PidGains
from marine_pbc.errors import ScenarioError
from marine_pbc.guidance.references import ConstantPose
from marine_pbc.runner import build, run_scenario
from marine_pbc.scenario import scenario_from_data

STATION_S = 40.0
"""Length of the station-keeping runs [s]: the tuned PID's integrator pole/zero pair near
−ω_n/10 = −0.1 rad/s leaves a slow tail that needs a few of its 10-s time constants."""

SETTLED_M = 0.05
"""Position error [m] a tuned baseline must be within at the end of the station-keeping
run (5 % of the 1 m initial offset; no disturbance, no noise)."""


def paper_data(kind: str | None = None, gains: dict | None = None, **over) -> dict:
    data = yaml.safe_load((SCENARIOS / "paper_circle.yaml").read_text())
    data = copy.deepcopy(data)
    if kind is not None:
        data["controller"]["type"] = kind
        data["controller"]["gains"] = gains or {}
    data.update(over)
    return data


def station(kind: str, file: str = "paper_circle.yaml", **gains) -> dict:
    """A STATION_S station keeping from a 1 m (and 0.2 rad) offset, no disturbance, no noise."""
    data = copy.deepcopy(yaml.safe_load((SCENARIOS / file).read_text()))
    n = 6 if data["model"].get("joints") == "free" else 3
    data["simulation"]["duration"] = STATION_S
    data["controller"] = {"type": kind, "gains": gains}
    npos, natt = (2, 1) if n == 3 else (3, 3)
    data["reference"] = {"type": "constant", "position": [0.0] * npos,
                         "attitude_deg": [0.0] * natt}
    data["disturbances"] = []
    data.pop("noise", None)
    data.pop("current", None)
    data["initial"] = {"position": [1.0] + [0.0] * (npos - 1),
                       "attitude_deg": [0.0] * (natt - 1) + [11.5]}
    return data


def load(data):
    return scenario_from_data(data, SCENARIOS / "paper_circle.yaml")


# ----------------------------------------------------------------------------- scenario key
def test_default_type_is_ida_pbc():
    assert load(paper_data()).controller.type == "ida_pbc"


@pytest.mark.parametrize("kind, gains, key", [
    ("pid", {"K_p": [1, -1, 1]}, "controller.gains.K_p"),
    ("pid", {"K_i": [1, 1]}, "controller.gains.K_i"),
    ("pid", {"anti_windup": "yes"}, "controller.gains.anti_windup"),
    ("pid", {"S11": [-1, -1, -1]}, "controller.gains.S11"),
    ("backstepping", {"Lambda": [0, 1, 1]}, "controller.gains.Lambda"),
    ("backstepping", {"K_p": [[1, 0.5, 0], [0.5, 1, 0], [0, 0, 1]], "Lambda": [1, 2, 3]},
     "controller.gains.K_p"),
    ("backstepping", {"integral": 1}, "controller.gains.integral"),
    ("mpc", {}, "controller.type"),
])
def test_bad_baseline_gains_name_the_key(kind, gains, key):
    with pytest.raises(ScenarioError) as info:
        load(paper_data(kind, gains))
    assert str(info.value).startswith(key), str(info.value)
    assert "\n" not in str(info.value)


def test_gains_that_only_fail_with_the_tuned_defaults_name_the_key():
    # a full Λ with the tuned (diagonal, unequal) K_p: K_p Λ is not symmetric
    data = station("backstepping", Lambda=[[1, 0.5, 0], [0.5, 1, 0], [0, 0, 1]])
    with pytest.raises(ScenarioError) as info:
        build(load(data), fast=False)
    assert str(info.value).startswith("controller.gains.K_p"), str(info.value)


def test_given_gains_override_tuned_defaults():
    s = build(load(station("pid", K_p=[7, 8, 9], feed_forward=True)), fast=False)
    g = s.controller.gains
    np.testing.assert_array_equal(np.diag(g.K_p), [7, 8, 9])
    assert g.feed_forward and g.anti_windup  # anti_windup defaults to true in scenarios
    M = np.diag(s.controller.plant.M)
    np.testing.assert_allclose(np.diag(g.K_d), 2.0 * M)  # tuned: 2 ζ ω_n m, ζ = ω_n = 1


def test_backstepping_without_integral_has_no_states():
    s = build(load(station("backstepping")), fast=False)
    assert s.controller.n_states == 0 and s.hook.n_states == 0
    assert len(s.vehicle.integrator_ids) == 0
    s = build(load(station("backstepping", integral=True)), fast=False)
    assert s.hook.n_states == 3 and len(s.vehicle.integrator_ids) == 3


# ----------------------------------------------------------------------------- closed loop
@pytest.mark.parametrize("file", ["paper_circle.yaml", "helix_6dof.yaml",
                                  "bluerov2_helix.yaml"])
@pytest.mark.parametrize("kind, gains", [("pid", {}), ("backstepping", {}),
                                         ("backstepping", {"integral": True})])
def test_tuned_defaults_converge(file, kind, gains):
    # The native fast path where the machine has one (it equals the clean path to 1e-10,
    # tests/sim/test_controller_fastpath.py): a property of the closed loop, not of a simulator.
    res = run_scenario(load(station(kind, file, **gains)))
    e = res.record.error
    n = e.shape[1]
    pos = np.linalg.norm(e[:, : 2 if n == 3 else 3], axis=1)
    assert pos[0] > 0.9 and pos[-1] < SETTLED_M, (pos[0], pos[-1])
    hd = res.record.Hd
    if kind == "pid":
        assert np.all(np.isnan(hd))  # PID has no energy function
    else:  # backstepping's V, no disturbance: decreasing from its start
        assert np.all(np.isfinite(hd)) and hd[-1] < 1e-3 * hd[0]


LEVEL_DEG = 15.0
"""Largest roll/pitch error [deg] the default PID may reach on the BlueROV2 survey (its
turns; measured 9.2°). With roll/pitch tuned at ω_n = 1 rad/s like the other axes it
tipped over (pitch to 90°) and diverged at 103 s."""


def test_default_pid_roll_pitch_rule_and_the_survey_stays_level():
    data = yaml.safe_load((SCENARIOS / "bluerov2_survey_gauss_markov.yaml").read_text())
    data["controller"] = {"type": "pid"}
    sc = scenario_from_data(data, SCENARIOS / "bluerov2_survey_gauss_markov.yaml")
    s = build(sc)
    m = np.diag(s.controller.plant.M)
    w = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 1.0])  # DEFAULT_OMEGA_N, ROLL_PITCH_OMEGA_N
    np.testing.assert_allclose(np.diag(s.controller.gains.K_p), m * w**2, rtol=1e-15)
    np.testing.assert_allclose(np.diag(s.controller.gains.K_i), m * w**3 / 10.0, rtol=1e-15)
    rec = s.simulator.run(sc.simulation.duration)
    assert np.degrees(np.abs(rec.error[:, 3:5])).max() < LEVEL_DEG
    assert np.linalg.norm(rec.error[-1, :3]) < 1.0  # it finishes the survey


class _PlanarMass:
    """A planar design model with only inertia (what PidController needs)."""

    n = 3
    M = np.diag([100.0, 100.0, 10.0])

    def G(self, eta):
        return np.zeros(3)


class _Saturating:
    """An allocator that reports every command infeasible (thrusters saturated)."""

    def allocate(self, tau):
        return np.zeros(3), False


def test_anti_windup_hook_freezes_growing_integral():
    plant = _PlanarMass()
    for aw in (False, True):
        ctrl = PidController(plant, PidGains.from_diagonals([1] * 3, [1] * 3, [1] * 3,
                                                            anti_windup=aw))
        hook = ClosedLoop(ctrl, ConstantPose(np.zeros(3)), _Saturating(), dt=0.01)
        hook.reset()
        hook.begin_step(0, 0.0)
        z = np.array([1.0, -1.0, 1.0])  # integral pushes each axis the way η̃ does, but axis 3
        _, z_dot = hook(0.0, np.array([0.5, -0.5, -0.5]), np.zeros(3), z)
        expected = [0.0, 0.0, -0.5] if aw else [0.5, -0.5, -0.5]
        np.testing.assert_array_equal(z_dot, expected)


def test_the_gains_a_baseline_ran_with_are_in_the_meta(tmp_path):
    """Tuned defaults are not in the scenario text: the record's meta has them, also
    through a CSV round trip."""
    from marine_pbc.io.csvfile import read_csv_with_meta, write_csv

    data = station("pid", K_p=[7, 8, 9])
    data["simulation"]["duration"] = 0.5
    res = run_scenario(load(data))
    g = res.record.meta["controller_gains"]
    s = build(load(data), fast=False)
    assert g["K_p"] == [7.0, 8.0, 9.0]
    assert g["K_d"] == np.diag(s.controller.gains.K_d).tolist() and g["anti_windup"] is True
    write_csv(res.record, tmp_path / "r.csv")
    assert read_csv_with_meta(tmp_path / "r.csv")[1]["controller_gains"] == g
    # IDA-PBC too (its gains may be tuned defaults now): the scenario's, as written
    ida = run_scenario(load(station("ida_pbc") | {
        "controller": paper_data()["controller"]})).record.meta["controller_gains"]
    assert ida == {k: [float(x) for x in v]
                   for k, v in paper_data()["controller"]["gains"].items()}
