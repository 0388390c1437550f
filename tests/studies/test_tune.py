"""``marine-pbc tune`` (README, "Tuning"): a known optimum is found, the same file and
worker count give the same trials, the parameterisation keeps the gains' conditions, and
the best gains are a ``controller:`` block that ``compare --tuned`` runs.

Runs are short (20 s of the paper circle with its disturbance and noise, ~35 ms each)."""

from __future__ import annotations

import math

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from marine_pbc.cli.main import main
from marine_pbc.studies.tuning import Case, load_tuning, run_objective, trial_value
from marine_pbc.studies.worker import Task, execute

pytest.importorskip("optuna")

# One parameter (PID's K_p, every axis), K_d and K_i at their tuned defaults: the
# position error falls as K_p grows, the effort term rises, so J has one interior minimum
# (near K_p ~ 2000 on this run: measured J = 0.034 at 1000, 0.028 at 2150, 0.051 at 4650).
ONE_GAIN = """
name: one_gain
base: paper_circle
controller: {type: pid}
gains:
  K_p: {log_uniform: [10, 100000]}
objective:
  metrics: {all/rms_position: 1.0}
  effort_weight: 1.0e-7
budget: 16
startup_trials: 6
seed: 3
overrides: {simulation.duration: 20}
"""

SWEEP_POINTS = 41
"""Fine sweep of the same runs: 41 log-spaced K_p over the range (ratio 1.26 apart)."""

OPTIMUM_J_RTOL = 0.03
"""The tuned J may exceed the sweep's best by 3 %: J is flat near its minimum (a 26 %
step in K_p changes it by ~3 %), and 16 trials over 4 decades is a small budget."""

OPTIMUM_LOG10_TOL = 0.18
"""The tuned K_p within a factor 1.5 (10^0.18) of the sweep's best K_p: the width of the
region where J is within a few % of its minimum."""

TIMING_COLUMNS = ("wall_time_s", "cpu_time_s")


@pytest.fixture(scope="module")
def one_gain(tmp_path_factory):
    """The one-gain tuning run once with 2 workers; its spec, directory and rows."""
    d = tmp_path_factory.mktemp("tune")
    (d / "one_gain.yaml").write_text(ONE_GAIN)
    assert main(["tune", str(d / "one_gain.yaml"), "--out", str(d / "a.parquet"),
                 "--workers", "2"]) == 0
    return load_tuning(d / "one_gain.yaml"), d, pq.read_table(d / "a.parquet")


def _trials(table) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in table.to_pylist()]


def test_tune_finds_the_optimum_of_a_fine_sweep(one_gain):
    spec, d, table = one_gain
    rows = table.to_pylist()
    assert len(rows) == spec.budget and {r["phase"] for r in rows} == {"tune"}
    best = min(rows, key=lambda r: r["objective"])
    sweep = []
    for x in np.geomspace(spec.params[0].low, spec.params[0].high, SWEEP_POINTS):
        js = [run_objective(spec, execute(Task(0, c.seed, {}, spec.run_data(c, {"K_p": x}),
                                               str(spec.base_paths[0]))))
              for c in spec.cases]
        sweep.append((trial_value(js), x))
    j_star, x_star = min(sweep)
    assert sweep[0][0] > 3 * j_star and sweep[-1][0] > 3 * j_star  # a real interior minimum
    assert best["objective"] <= j_star * (1 + OPTIMUM_J_RTOL)
    assert abs(math.log10(best["gains.K_p"] / x_star)) <= OPTIMUM_LOG10_TOL
    # the best gains file holds that trial's K_p on every axis, as a controller block
    block = yaml.safe_load((d / "a.best.yaml").read_text())
    assert set(block) == {"controller"} and block["controller"]["type"] == "pid"
    np.testing.assert_allclose(block["controller"]["gains"]["K_p"], [best["gains.K_p"]] * 3,
                               rtol=1e-5)


def test_same_file_seed_and_workers_give_the_same_trials(one_gain, tmp_path):
    spec, d, table = one_gain
    assert main(["tune", str(d / "one_gain.yaml"), "--out", str(tmp_path / "b.parquet"),
                 "--workers", "2"]) == 0
    assert _trials(pq.read_table(tmp_path / "b.parquet")) == _trials(table)
    assert (tmp_path / "b.best.yaml").read_text() == (d / "a.best.yaml").read_text()


def test_each_trial_is_told_the_mean_objective_of_its_runs(tmp_path):
    """Two seeds per trial: the Parquet has a row per (trial, seed) with its own J, the
    trial's value is their mean (what the best file reports)."""
    text = ONE_GAIN.replace("budget: 16", "budget: 3").replace(
        "overrides:", "evaluate: {seeds: 2}\noverrides:")
    (tmp_path / "t.yaml").write_text(text)
    assert main(["tune", str(tmp_path / "t.yaml"), "--out", str(tmp_path / "t.parquet"),
                 "--workers", "1"]) == 0
    rows = pq.read_table(tmp_path / "t.parquet").to_pylist()
    assert [(r["trial"], r["case"]) for r in rows] == [(t, c) for t in range(3) for c in (0, 1)]
    assert rows[0]["seed"] != rows[1]["seed"] and rows[0]["objective"] != rows[1]["objective"]
    means = [np.mean([r["objective"] for r in rows if r["trial"] == t]) for t in range(3)]
    head = (tmp_path / "t.best.yaml").read_text().splitlines()[0]
    assert f"trial {int(np.argmin(means))}, objective {min(means):.6g}" in head


def test_parameterisation_keeps_the_ida_pbc_conditions(tmp_path):
    """S22 entries are tuned as magnitudes (S22 = -diag), partly tuned matrices take
    their other entries from the base scenario, and each run's scenario validates."""
    (tmp_path / "t.yaml").write_text("""
base: paper_circle
controller: {type: ida_pbc}
gains:
  S22.0: {log_uniform: [1, 100]}
  K_d: {uniform: [0.1, 1.0]}
objective: {metrics: {all/rms_position: 1.0}}
budget: 2
""")
    spec = load_tuning(tmp_path / "t.yaml")
    data = spec.run_data(Case(0, 0, 5), {"S22.0": 7.0, "K_d": 0.4})
    gains = data["controller"]["gains"]
    assert gains["S22"] == [-7.0, -40, -40]  # entries 1, 2: the paper's, from the base
    assert gains["K_d"] == [0.4, 0.4, 0.4] and gains["S11"] == [-0.3, -0.3, -1.0]
    assert data["seed"] == 5 and data["controller"]["type"] == "ida_pbc"


def test_held_out_runs_judge_the_best_and_the_base_gains_on_a_perturbed_model(tmp_path):
    text = ONE_GAIN.replace("budget: 16", "budget: 2") + """
held_out:
  seeds: 2
  variations:
    - {}
    - {controller.model.scale.added_mass: 1.2, controller.model.scale.damping_linear: 0.8}
"""
    (tmp_path / "t.yaml").write_text(text)
    assert main(["tune", str(tmp_path / "t.yaml"), "--out", str(tmp_path / "t.parquet"),
                 "--workers", "1"]) == 0
    rows = pq.read_table(tmp_path / "t.parquet").to_pylist()
    held = [r for r in rows if r["phase"] == "held_out"]
    base = [r for r in rows if r["phase"] == "held_out_base"]
    assert len(held) == len(base) == 4 and all(r["status"] == "ok" for r in held + base)
    train_seeds = {r["seed"] for r in rows if r["phase"] == "tune"}
    assert not train_seeds & {r["seed"] for r in held}  # other noise draws
    assert [r["seed"] for r in held] == [r["seed"] for r in base]  # the same ones for both
    assert all(r["gains.K_p"] is None for r in base)
    assert {r["variation"] for r in held} == {0, 1}
    table = (tmp_path / "t.held_out.txt").read_text()
    assert "tuned" in table and "base" in table and "±" in table


def test_report_of_a_tuning_shows_the_best_trial_and_draws_history_and_importances(
        one_gain, capsys):
    pytest.importorskip("matplotlib")
    spec, d, table = one_gain
    best = min(table.to_pylist(), key=lambda r: r["objective"])
    capsys.readouterr()
    assert main(["report", str(d / "a.parquet"), "--plot", str(d / "a.png")]) == 0
    out = capsys.readouterr().out
    assert "16 of 16 trials, 0 failed" in out
    assert f"best: trial {best['trial']}, objective {best['objective']:.6g}" in out
    assert (d / "a.png").read_bytes()[:4] == b"\x89PNG"


def test_importances_rank_the_parameter_that_matters_first():
    """PED-ANOVA on made-up trials where only K_p moves the objective: K_p ranks first."""
    from marine_pbc.studies.tuning import param_importances

    rng = np.random.default_rng(0)
    meta = {"tuning": {"cases": 1, "params": ["K_p", "K_d"],
                       "ranges": {"K_p": [1, 100, True], "K_d": [1, 100, True]}}}
    rows = []
    for t in range(60):
        kp, kd = 10 ** rng.uniform(0, 2), 10 ** rng.uniform(0, 2)
        rows.append({"phase": "tune", "trial": t, "objective": (math.log10(kp) - 1) ** 2,
                     "gains.K_p": kp, "gains.K_d": kd, "status": "ok"})
    imp = param_importances(rows, meta)
    assert list(imp) == ["K_p", "K_d"] and imp["K_p"] > 2 * imp["K_d"]


def test_bundled_tuning_files_give_every_controller_the_same_budget_and_objective(capsys):
    """scenarios/tuning/: per scenario, IDA-PBC, PID and backstepping with the same budget,
    objective, effort cap, training and held-out runs; every file valid; all listed."""
    from marine_pbc.io.catalog import bundled_tunings

    files = bundled_tunings()
    specs = [load_tuning(p) for p in files]
    by_base: dict[str, list] = {}
    for s in specs:
        by_base.setdefault(s.base_paths[0].stem, []).append(s)
    assert set(by_base) == {"paper_circle", "paper_sinusoid", "bluerov2_helix",
                            "bluerov2_survey_gauss_markov"}
    for group in by_base.values():
        assert sorted(s.controller_type for s in group) == ["backstepping", "ida_pbc", "pid"]
        same = {repr((s.budget, s.objective, s.effort_weight, s.effort_cap, s.seeds,
                      s.variations, s.held_seeds, s.held_variations)) for s in group}
        assert len(same) == 1
        assert all(s.held_cases and s.budget == 200 for s in group)
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert all(f"  {p.stem}  " in out for p in files)


def test_cmaes_sampler_is_deterministic_too(tmp_path):
    pytest.importorskip("cmaes")
    text = ONE_GAIN.replace("budget: 16", "budget: 5").replace(
        "duration: 20", "duration: 5").replace(
        "startup_trials: 6", "startup_trials: 0\nsampler: cmaes").replace(
        "K_p: {log_uniform: [10, 100000]}",
        "K_p: {log_uniform: [10, 100000]}\n  K_d: {log_uniform: [10, 100000]}")
    (tmp_path / "c.yaml").write_text(text)
    tables = []
    for name in ("a", "b"):
        out = tmp_path / f"{name}.parquet"
        assert main(["tune", str(tmp_path / "c.yaml"), "--out", str(out), "--workers", "2"]) == 0
        tables.append(_trials(pq.read_table(out)))
    assert tables[0] == tables[1] and len({r["gains.K_p"] for r in tables[0]}) == 5
