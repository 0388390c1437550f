"""Regression tests: every bundled scenario against its golden metrics.

Each scenario in ``scenarios/`` runs headless from the CLI in a subprocess
(``python -m marine_pbc run SCENARIO --out X.rrd --quiet``), its recording is
read back (:func:`marine_pbc.io.recording.record_from_recording`) and the error
metrics of the logged series (:func:`marine_pbc.analysis.metrics.golden_metrics`: RMS
and max position and heading error per disturbance window and overall, final
errors, max |τc| per axis, saturated time per thruster) are compared with
``tests/goldens.json``. ``scripts/regen_goldens.py`` runs the same pipeline
(the same :func:`marine_pbc.analysis.metrics.golden_run`) to regenerate that file.

Tolerances (:func:`marine_pbc.analysis.metrics.golden_tolerance`):
``GOLDEN_RTOL`` = 1e-6 relative with an absolute floor ``GOLDEN_ATOL`` =
1e-9; sample counts exact; saturated times ± ``GOLDEN_SATURATION_STEPS``
steps. The runs are deterministic, so the only legitimate differences are
floating-point library differences (libm, BLAS, FMA) damped by the stable
closed loop. Measured: the native fast path and the numpy path, which order
their floating-point operations differently, agree to 2e-11 relative on
every metric; 1e-6 leaves orders of margin for other platforms while any
change of the model, gains or numerics fails.

The scenarios run in parallel (:data:`WORKERS` subprocesses) as soon as the
module's first test asks for them; each test waits for its own run.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import Future, ThreadPoolExecutor

import pytest
from helpers.paths import REPO, TESTS

from marine_pbc.analysis import metrics
from marine_pbc.analysis.metrics import (
    GOLDEN_ATOL,
    GOLDEN_RTOL,
    GOLDEN_SATURATION_STEPS,
    GoldenRunError,
    golden_mismatches,
    golden_run,
)

ROOT = REPO
SCENARIO_FILES = sorted((ROOT / "scenarios").glob("*.yaml"))
GOLDENS = TESTS / "goldens.json"
REGEN = "python scripts/regen_goldens.py"

WORKERS = max(1, min(2, os.cpu_count() or 1))
"""Scenario subprocesses at a time (CI has 2 cores; each run is single-threaded)."""

def load_goldens() -> dict[str, dict[str, float]]:
    if not GOLDENS.is_file():
        return {}
    return json.loads(GOLDENS.read_text(encoding="utf-8"))["scenarios"]


@pytest.fixture(scope="module")
def goldens() -> dict[str, dict[str, float]]:
    return load_goldens()


@pytest.fixture(scope="module")
def runs(goldens, tmp_path_factory):
    """``{scenario stem: Future[GoldenRun]}`` for every scenario that has goldens."""
    workdir = tmp_path_factory.mktemp("regression")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    pool = ThreadPoolExecutor(max_workers=WORKERS)
    futures: dict[str, Future] = {
        p.stem: pool.submit(golden_run, p, workdir, env=env)
        for p in SCENARIO_FILES if p.stem in goldens
    }
    yield futures
    pool.shutdown(wait=True, cancel_futures=True)


def test_scenarios_exist():
    assert SCENARIO_FILES, "no scenarios/*.yaml found"


def test_no_stale_goldens(goldens):
    stale = sorted(set(goldens) - {p.stem for p in SCENARIO_FILES})
    assert not stale, (f"tests/goldens.json has values for scenarios that no longer exist: "
                       f"{', '.join(stale)}; regenerate with `{REGEN} --write`")


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=[p.stem for p in SCENARIO_FILES])
def test_scenario_matches_goldens(path, goldens, runs):
    name = path.stem
    if name not in goldens:
        pytest.fail(f"no golden values for scenarios/{path.name} in tests/goldens.json: "
                    f"run `{REGEN} {name}`, review the printed values, then "
                    f"`{REGEN} {name} --write`")
    try:
        run = runs[name].result()
    except GoldenRunError as e:
        pytest.fail(str(e))
    scenario = run.scenario

    # The recording is of this scenario as written (no overrides), in full.
    meta = run.record.meta
    assert meta["scenario"] == scenario.name
    assert meta["seed"] == scenario.seed
    assert meta["duration"] == scenario.simulation.duration
    assert meta["overrides"] == {}

    problems = golden_mismatches(goldens[name], run.metrics, scenario.simulation.dt)
    assert not problems, (
        f"{name}: {len(problems)} metric(s) differ from tests/goldens.json "
        f"(if the change is intended: `{REGEN} {name}` to review, then `--write`):\n  "
        + "\n  ".join(problems))


def test_mismatch_report_names_metric_and_tolerance():
    """The comparison itself: in tolerance passes, beyond it names the metric."""
    dt = 0.01
    golden = {"all/rms_position": 0.1, "samples": 11, "saturated_time/T1": 5.0}
    ok = {"all/rms_position": 0.1 * (1 + 0.5 * GOLDEN_RTOL), "samples": 11,
          "saturated_time/T1": 5.0 + GOLDEN_SATURATION_STEPS * dt}
    assert golden_mismatches(golden, ok, dt) == []
    bad = {"all/rms_position": 0.1 * (1 + 3 * GOLDEN_RTOL), "samples": 12,
           "saturated_time/T1": 5.0 + (GOLDEN_SATURATION_STEPS + 1) * dt, "extra": 1.0}
    problems = golden_mismatches(golden, bad, dt)
    assert len(problems) == 4
    assert any(p.startswith("all/rms_position: golden 0.1") and "rtol 1e-06" in p
               for p in problems)
    assert any(p.startswith("extra: not in the goldens") for p in problems)
    assert metrics.golden_close("x", 0.0, GOLDEN_ATOL / 2, dt)
