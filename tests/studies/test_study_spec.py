"""Study files: key paths, grid × random resolution, seeds, validation errors (exit 2)."""

from __future__ import annotations

import numpy as np
import pytest

from marine_pbc.cli.main import main
from marine_pbc.errors import ScenarioError, StudyError
from marine_pbc.studies import load_study, run_seeds
from marine_pbc.studies.keypath import get_path, parse_path, set_path


def write(tmp_path, text, name="study.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_parse_path_steps():
    assert parse_path("controller.gains.K_d", "k") == ["controller", "gains", "K_d"]
    assert parse_path("disturbances[0].value", "k") == ["disturbances", 0, "value"]
    assert parse_path("a.b[2][1]", "k") == ["a", "b", 2, 1]
    for bad in ("", "a..b", "a[x]", "[0]", "a.b[", "1a"):
        with pytest.raises(ScenarioError):
            parse_path(bad, "grid.x")


def test_set_path_in_place_and_creates_mappings():
    data = {"controller": {"gains": {"K_d": [1, 2, 3]}}, "disturbances": [{"value": [1]}],
            "noise": None}
    set_path(data, "controller.gains.K_d", [4, 5, 6], "k")
    set_path(data, "disturbances[0].value", [9], "k")
    set_path(data, "noise.position", 0.5, "k")
    set_path(data, "current.velocity", [1, 0], "k")  # unknown to the schema: rejected later
    assert get_path(data, "controller.gains.K_d") == [4, 5, 6]
    assert data["disturbances"][0]["value"] == [9]
    assert data["noise"] == {"position": 0.5}
    assert data["current"] == {"velocity": [1, 0]}
    with pytest.raises(ScenarioError, match="index below 1"):
        set_path(data, "disturbances[3].value", [1], "grid.disturbances[3].value")
    with pytest.raises(ScenarioError, match="is a list"):
        set_path(data, "controller[0]", 1, "k")


STUDY = """
base: paper_circle
seed: 11
grid:
  controller.gains.K_d: [[0.1, 0.5, 0.1], [0.3, 0.5, 0.1]]
  simulation.duration: [5, 10]
random:
  n: 3
  seed: 4
  disturbances[0].value: {uniform: [[50, 100, 10], [150, 300, 30]]}
  initial.position: {normal: {mean: [3.5, 0.0], std: [0.1, 0.1]}}
  allocation.mode: {choice: [pseudo_inverse]}
"""


def test_grid_times_random_order_and_common_draws(tmp_path):
    study = load_study(write(tmp_path, STUDY))
    assert study.size == 2 * 2 * 3
    runs = study.runs()
    assert [r.index for r in runs] == list(range(12))
    # run i = g * n + r, the last grid key fastest; every grid point sees the same draws
    assert runs[0].values["simulation.duration"] == 5
    assert runs[3].values["simulation.duration"] == 10
    assert runs[6].values["controller.gains.K_d"] == [0.3, 0.5, 0.1]
    for g in range(4):
        for r in range(3):
            assert (runs[g * 3 + r].values["disturbances[0].value"]
                    == runs[r].values["disturbances[0].value"])
    # the draws: default_rng(random.seed), key by key, n values per key
    rng = np.random.default_rng(4)
    u = rng.uniform([50, 100, 10], [150, 300, 30], size=(3, 3))
    nrm = rng.normal([3.5, 0.0], [0.1, 0.1], size=(3, 2))
    assert [r.values["disturbances[0].value"] for r in runs[:3]] == u.tolist()
    assert [r.values["initial.position"] for r in runs[:3]] == nrm.tolist()
    # resolved values reach the validated scenario; the spawned seed replaces the base seed
    s = runs[7].scenario
    assert s.simulation.duration == runs[7].values["simulation.duration"]
    np.testing.assert_array_equal(s.initial.eta[:2], runs[7].values["initial.position"])
    assert s.seed == runs[7].seed == run_seeds(11, 12)[7]


def test_seeds_depend_on_index_only():
    seeds = run_seeds(5, 100)
    assert run_seeds(5, 7) == seeds[:7]  # not on N (so not on how many runs a resume has)
    assert len(set(seeds)) == 100 and all(0 <= s < 2**63 for s in seeds)
    children = np.random.SeedSequence(5).spawn(100)
    assert seeds[42] == int(children[42].generate_state(1, np.uint64)[0] >> np.uint64(1))
    assert run_seeds(6, 3) != seeds[:3]


def test_varied_seed_is_not_replaced(tmp_path):
    study = load_study(write(tmp_path, "base: paper_circle\ngrid:\n  seed: [3, 4]\n"))
    runs = study.runs()
    assert [r.scenario.seed for r in runs] == [3, 4] == [r.seed for r in runs]


def test_base_relative_to_study_file(tmp_path):
    sub = tmp_path / "s"
    sub.mkdir()
    from marine_pbc.scenario import SCENARIOS_DIR

    (tmp_path / "base.yaml").write_text((SCENARIOS_DIR / "paper_circle.yaml").read_text()
                                        .replace("../models/", ""))
    study = load_study(write(sub, "base: ../base.yaml\nrandom: {n: 2}\n"))
    assert study.base_path == (tmp_path / "base.yaml")
    assert study.size == 2 and study.runs()[1].scenario.source_path == tmp_path / "base.yaml"


BAD_STUDIES = [
    ("grid: {seed: [1]}\n", "base"),
    ("base: nowhere_at_all\ngrid: {seed: [1]}\n", "base"),
    ("base: paper_circle\n", "grid"),
    ("base: paper_circle\ngrids: {seed: [1]}\n", "grids"),
    ("base: paper_circle\ngrid: {seed: []}\n", "grid.seed"),
    ("base: paper_circle\ngrid: {'a..b': [1]}\n", "grid.a..b"),
    ("base: paper_circle\nrandom: {n: 0}\n", "random.n"),
    ("base: paper_circle\nrandom: {n: 2, x: {uniform: [2, 1]}}\n", "random.x.uniform"),
    ("base: paper_circle\nrandom: {n: 2, x: {normal: {mean: 1}}}\n", "random.x.normal"),
    ("base: paper_circle\nrandom: {n: 2, x: {poisson: 3}}\n", "random.x"),
    ("base: paper_circle\ngrid: {x: [1]}\nrandom: {n: 2, x: {choice: [1]}}\n", "random.x"),
    ("base: paper_circle\nseed: -1\ngrid: {x: [1]}\n", "seed"),
    # an unknown key inside each study section with fixed keys
    ("base: paper_circle\nrandom: {n: 2, x: {normal: {mean: 1, std: 1, sd: 1}}}\n",
     "random.x.normal"),
    ("base: paper_circle\nrandom: {n: 2, x: {uniform: [1, 2], seed: 3}}\n", "random.x"),
    ("base: paper_circle\nrandom: {seed: 2, x: {choice: [1]}}\n", "random"),
]


@pytest.mark.parametrize("text,key", BAD_STUDIES)
def test_bad_study_file(tmp_path, text, key):
    with pytest.raises(StudyError, match=rf"study\.yaml: {key}"):
        load_study(write(tmp_path, text))


def test_bad_resolved_run_names_run_and_key(tmp_path, capsys):
    """A bad value in run 2 only: exit 2, one line with the run and the key path, nothing run."""
    p = write(tmp_path, "base: paper_circle\ngrid:\n"
                        "  controller.gains.K_d: [[0.3, 0.5, 0.1], [0.3, 0.5, 0.2], "
                        "[0.3, -0.5, 0.1]]\n")
    out = tmp_path / "r.parquet"
    assert main(["sweep", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "run 2 (controller.gains.K_d = [0.3, -0.5, 0.1])" in err
    assert "controller.gains.K_d: got [0.3, -0.5, 0.1]" in err
    assert not out.exists()


@pytest.mark.parametrize("grid,key", [
    ("controller.type: [pid]", "controller.type"),  # a key the schema does not know (yet)
    ("current.velocity: [[0.1, 0]]", "current"),
    ("disturbances[5].value: [[1, 2, 3]]", "disturbances[5].value"),
])
def test_unknown_keys_rejected_by_scenario_validation(tmp_path, capsys, grid, key):
    p = write(tmp_path, f"base: paper_circle\ngrid:\n  {grid}\n")
    assert main(["sweep", str(p), "--out", str(tmp_path / "r.parquet")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "run 0" in err and key in err


def test_bundled_example_studies_resolve():
    from marine_pbc.scenario import SCENARIOS_DIR

    files = sorted((SCENARIOS_DIR / "studies").glob("*.yaml"))
    assert files
    for f in files:
        study = load_study(f)
        runs = study.runs()
        assert len(runs) == study.size > 1


def test_validate_helpers_tell_a_study_from_a_scenario(tmp_path):
    from marine_pbc.studies.spec import describe_study, is_study_file

    assert is_study_file("kd_grid") and not is_study_file("paper_circle")
    assert not is_study_file(tmp_path / "missing.yaml")
    assert describe_study(load_study("kd_grid")) == (
        "study kd_grid: 20 runs of paper_circle.yaml, 4 draws, varying controller.gains.K_d")
