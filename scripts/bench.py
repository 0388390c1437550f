#!/usr/bin/env python
"""Benchmark of the closed loop: a benchmark, not a test.

For each configuration (the planar paper vehicle, ``scenarios/paper_circle.yaml``;
the 6-DOF vehicle, ``scenarios/helix_6dof.yaml``; both continuous control, RK4,
dt = 0.01 s, ideal thrusters, recording to memory on; and ``saturate``,
``scenarios/station_keeping_saturation.yaml``: box-constrained allocation of ±40 N
thrusters with a 0.2 s lag) it measures in one process,
interleaved repetition by repetition:

- ``bare``: a Python loop of ``mujoco.mj_step`` on the same compiled model, no callback;
- ``fast``: ``FastSimulator.run`` (the native closed loop, record filled);
- ``clean``: ``Simulator.run`` (the numpy closed loop; a shorter run);

and prints µs per step (median, min, max), the ratios to ``bare`` and the real-time
factor.  Then the end-to-end figure: ``marine-pbc run scenarios/paper_circle.yaml
--out <tmp>.rrd`` as a subprocess (cold and warm fast-path cache), the same at
dt = 0.001 s (a temporary copy of the scenario), and the split interpreter start-up /
imports / set-up / stepping / logging measured by a driver subprocess that does
what the CLI does.  Last, memory: a 1-hour simulated run (peak traced allocation
against the size of its preallocated record), and the peak resident set size of that
run without outputs and with the ``.rrd`` and the CSV written, each in its own
subprocess, with their ratio (target: with outputs ≤ 1.5× without).

A user's Python controller at every step and the Gymnasium environments (one ``env.step``,
the native vector env with N = 64): ``scripts/bench_api.py``, run here unless ``--skip-api``.

Study throughput (:func:`bench_study`): 64 paper-scenario runs on the local
pool and on a Dask LocalCluster against the ideal (workers × the rate of one warm
in-process run); ``--json`` keys ``study.local.efficiency``, ``study.dask.efficiency``.
Tuning (:func:`bench_tune`, ``--only-tune``): the same ``tune`` with 1 and 2 local workers,
``tune.efficiency`` = speed-up / 2 (target ≥ 0.8).

    python scripts/bench.py [--reps 7] [--json] [--skip-end-to-end] [--skip-memory]

(with the Python of the environment marine-pbc is installed in, e.g. ``.venv/bin/python``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from marine_pbc import resources

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = resources.scenarios_dir()
CONFIGS = {"planar": "paper_circle.yaml", "6dof": "helix_6dof.yaml",
           "saturate": "station_keeping_saturation.yaml",
           "bluerov2": "bluerov2_survey_gauss_markov.yaml",
           "planar_real": "paper_circle_current.yaml",
           "pid": "paper_circle.yaml", "backstepping": "paper_circle.yaml",
           "pid_6dof": "helix_6dof.yaml", "backstepping_6dof": "helix_6dof.yaml"}
TARGETS = {"planar": 3.0, "6dof": 5.0, "saturate": 3.0, "bluerov2": 5.0, "planar_real": 3.0,
           "pid": 3.0,
           "backstepping": 3.0, "pid_6dof": 5.0, "backstepping_6dof": 5.0}
"""Closed loop / bare step, per configuration (saturate allocation with
limited, lagged thrusters on the planar vehicle, planar target; the BlueROV2 with a
Gauss–Markov current, the T200 curve, saturate allocation and a fault, 6-DOF target; the
paper vehicle in its current with ±150 N thrusters, a dead band, a rate limit, saturate
fault-aware allocation and a fault, planar target;
the baseline controllers with their tuned default gains, their vehicle's target)."""
EDITS = {"bluerov2": (("  mode: saturate\n", "  mode: saturate\n  fault_aware: true\n"),
                      ("initial:\n", "faults:\n  - {thruster: 3, type: efficiency, value: 0.5, "
                                     "start: 20}\ninitial:\n")),
         "planar_real": (("  limit: null\n", "  limit: 150\n  dead_band: 0.5\n  rate_limit: 500\n"),
                         ("  mode: pseudo_inverse\n", "  mode: saturate\n  fault_aware: true\n"),
                         ("initial:\n", "faults:\n  - {thruster: 2, type: efficiency, "
                                        "value: 0.5, start: 30}\ninitial:\n"))}
"""Text edits of a configuration's scenario (the BlueROV2 survey gets a thruster at half
efficiency from 20 s and a fault-aware allocator; ``planar_real`` as described above)."""
CONTROLLER_TYPE = {"pid": "pid", "backstepping": "backstepping", "pid_6dof": "pid",
                   "backstepping_6dof": "backstepping"}
"""Configurations that replace the scenario's controller (``controller.type``, default gains)."""
MEMORY_RATIO_TARGET = 1.5
"""Peak RSS with outputs / without, 1-hour run."""
E2E_TARGET_S = 2.0
E2E_FINE_FACTOR = 4.0


def _stats(samples: list[float]) -> dict:
    return {"median": statistics.median(samples), "min": min(samples), "max": max(samples),
            "n": len(samples)}


def bench_config(name: str, reps: int, fast_steps: int, clean_steps: int) -> dict:
    import mujoco

    from marine_pbc.runner import build
    from marine_pbc.scenario import parse_scenario_text
    from marine_pbc.sim.native.fast import FastSimulator

    text = (SCENARIOS / CONFIGS[name]).read_text()
    for old, new in EDITS.get(name, ()):
        assert text.count(old) == 1, (name, old)
        text = text.replace(old, new)
    if name in CONTROLLER_TYPE:
        data = yaml.safe_load(text)
        data["controller"] = {"mode": data["controller"].get("mode", "continuous"),
                              "type": CONTROLLER_TYPE[name], "gains": {}}
        text = yaml.safe_dump(data, allow_unicode=True)
    scenario = parse_scenario_text(text, base_dir=SCENARIOS)
    t0 = time.perf_counter()
    fast = build(scenario, fast=True)
    setup_s = time.perf_counter() - t0
    clean = build(scenario, fast=False)
    assert isinstance(fast.simulator, FastSimulator)
    assert not isinstance(clean.simulator, FastSimulator)
    init = scenario.initial
    dt = scenario.simulation.dt
    model = fast.vehicle.model
    data = mujoco.MjData(model)

    def bare() -> float:
        mujoco.mj_resetData(model, data)
        data.qpos[:] = fast.simulator.data.qpos
        step = mujoco.mj_step
        t = time.perf_counter()
        for _ in range(fast_steps):
            step(model, data)
        return (time.perf_counter() - t) / fast_steps

    def closed(setup, steps: int) -> float:
        sim = setup.simulator
        sim.reset(init.eta, init.nu, init.zeta)
        t = time.perf_counter()
        sim.run(steps * dt)
        return (time.perf_counter() - t) / steps

    assert mujoco.get_mjcb_control() is None
    bare_s, fast_s, clean_s = [], [], []
    closed(fast, 100)  # warm-up: first tables, caches
    for rep in range(reps):
        bare_s.append(bare())
        fast_s.append(closed(fast, fast_steps))
        if rep < max(1, reps // 3):
            clean_s.append(closed(clean, clean_steps))
    ratio_fast = [f / b for f, b in zip(fast_s, bare_s, strict=True)]
    ratio_clean = [c / statistics.median(bare_s) for c in clean_s]
    us = 1e6
    return {
        "config": name, "scenario": CONFIGS[name], "dt": dt, "steps_fast": fast_steps,
        "steps_clean": clean_steps, "fast_setup_s": setup_s,
        "bare_us": _stats([x * us for x in bare_s]),
        "fast_us": _stats([x * us for x in fast_s]),
        "clean_us": _stats([x * us for x in clean_s]),
        "fast_ratio": _stats(ratio_fast), "clean_ratio": _stats(ratio_clean),
        "fast_rtf": _stats([dt / x for x in fast_s]),
        "clean_rtf": _stats([dt / x for x in clean_s]),
        "target_ratio": TARGETS[name],
    }


def bench_memory(hours: float = 1.0) -> dict:
    """Peak traced allocation of a long planar fast run against the size of its record."""
    import tracemalloc

    from marine_pbc.runner import build
    from marine_pbc.scenario import load_scenario

    scenario = load_scenario(SCENARIOS / CONFIGS["planar"])
    setup = build(scenario, fast=True)
    sim = setup.simulator
    sim.run(1.0)  # warm-up
    init = scenario.initial
    sim.reset(init.eta, init.nu, init.zeta)
    duration = 3600.0 * hours
    tracemalloc.start()
    t = time.perf_counter()
    rec = sim.run(duration)
    wall = time.perf_counter() - t
    current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    record_bytes = sum(getattr(rec, k).nbytes for k in rec.SERIES)
    return {"simulated_s": duration, "steps": len(rec.t) - 1, "wall_s": wall,
            "record_MB": record_bytes / 1e6, "peak_traced_MB": peak / 1e6,
            "beyond_record_MB": (peak - record_bytes) / 1e6}


MEMORY_DRIVER = r"""
import json, resource, sys, tempfile
from pathlib import Path
from marine_pbc.io.recording import write_recording
from marine_pbc.io.csvfile import write_csv
from marine_pbc.runner import run_scenario
from marine_pbc.scenario import load_scenario, with_overrides
scenario = with_overrides(load_scenario(sys.argv[1]), duration=float(sys.argv[2]))
result = run_scenario(scenario)
if sys.argv[3] == "outputs":
    with tempfile.TemporaryDirectory() as tmp:
        write_recording(result.record, Path(tmp) / "run.rrd", scenario_text=scenario.text,
                        vehicle=result.geometry)
        write_csv(result.record, Path(tmp) / "run.csv")
        sizes = {p.name: p.stat().st_size for p in Path(tmp).iterdir()}
else:
    sizes = {}
record_bytes = sum(getattr(result.record, k).nbytes for k in result.record.SERIES)
print(json.dumps({"peak_rss_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "record_MB": record_bytes / 1e6,
                  "files_MB": {k: v / 1e6 for k, v in sizes.items()}, "path": result.path}))
"""


def bench_output_memory(hours: float = 1.0) -> dict:
    """Peak RSS of a run without outputs and with ``.rrd`` + CSV, one subprocess each."""
    out: dict = {"simulated_s": 3600.0 * hours}
    for mode in ("none", "outputs"):
        proc = subprocess.run([sys.executable, "-c", MEMORY_DRIVER,
                               str(SCENARIOS / CONFIGS["planar"]), str(3600.0 * hours), mode],
                              capture_output=True, text=True, cwd=ROOT)
        if proc.returncode != 0:
            raise SystemExit(f"memory driver ({mode}) failed:\n{proc.stderr}")
        out[mode] = json.loads(proc.stdout.strip().splitlines()[-1])
    out["ratio"] = out["outputs"]["peak_rss_MB"] / out["none"]["peak_rss_MB"]
    out["target_ratio"] = MEMORY_RATIO_TARGET
    return out


DRIVER = r"""
import json, sys, time
t0 = time.perf_counter()
from marine_pbc.cli.main import main  # noqa: F401  (what the CLI imports at start)
from marine_pbc.scenario import load_scenario
from marine_pbc.runner import run_scenario
from marine_pbc.io.recording import write_recording
from marine_pbc.sim.native import _native
t1 = time.perf_counter()
scenario = load_scenario(sys.argv[1])
result = run_scenario(scenario)
t2 = time.perf_counter()
write_recording(result.record, sys.argv[2], scenario_text=scenario.text, vehicle=result.geometry)
t3 = time.perf_counter()
print(json.dumps({"imports": t1 - t0, "load_scenario_and_run": t2 - t1, "logging": t3 - t2,
                  "timings": result.timings, "path": result.path, "build": _native.BUILD_INFO}))
"""


def _fine_copy(src: Path, dt: float, tmp: Path) -> Path:
    """A copy of the scenario with ``simulation.dt`` changed (model path made absolute)."""
    data = yaml.safe_load(src.read_text())
    data["simulation"]["dt"] = dt
    data["model"]["file"] = str((src.parent / data["model"]["file"]).resolve())
    out = tmp / f"{src.stem}_dt{dt:g}.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def _wall(cmd: list[str], env: dict) -> float:
    t = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr}")
    return wall


def bench_end_to_end(reps: int) -> dict:
    py = sys.executable
    cli = [py, "-m", "marine_pbc", "run", "--force"]  # the same run.rrd each repetition
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        env = dict(os.environ)
        scen = SCENARIOS / "paper_circle.yaml"
        fine = _fine_copy(scen, 0.001, tmp)
        rrd = str(tmp / "run.rrd")
        cold_env = dict(env, MARINE_PBC_CACHE=str(tmp / "cold-cache"))
        out["startup_s"] = _stats([_wall([py, "-c", "pass"], env) for _ in range(reps)])
        out["cold_cache_s"] = _wall([*cli, str(scen), "--out", rrd, "--quiet"], cold_env)
        _wall([*cli, str(scen), "--out", rrd, "--quiet"], env)  # make sure the cache is warm
        out["warm_s"] = _stats([_wall([*cli, str(scen), "--out", rrd, "--quiet"], env)
                                for _ in range(reps)])
        out["fine_dt0.001_s"] = _stats([_wall([*cli, str(fine), "--out", rrd, "--quiet"], env)
                                        for _ in range(max(1, reps // 2))])
        splits = []
        for path in (scen, fine):
            proc = subprocess.run([py, "-c", DRIVER, str(path), rrd], env=env, cwd=ROOT,
                                  capture_output=True, text=True, check=True)
            splits.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        out["split_dt0.01"], out["split_dt0.001"] = splits
    out["target_s"] = E2E_TARGET_S
    out["target_fine_s"] = E2E_FINE_FACTOR * E2E_TARGET_S
    return out

STUDY_TARGETS = {"local": 0.8, "dask": 0.7}
"""Study throughput / (workers × the rate of one warm in-process run)."""


def bench_study(runs: int = 64, workers: int | None = None) -> dict:
    """Study throughput on ``runs`` paper-scenario runs (150 s each, seeds differing) on
    the local pool and a Dask LocalCluster, against the ideal: ``workers`` × the rate of
    one warm in-process run of the same work (:func:`marine_pbc.studies.worker.execute`:
    validation, set-up, stepping, metrics). Rows go to a results file as in ``sweep``.
    Dask's ``efficiency`` counts from the connected client to the last row (the cluster
    start-up, a fixed cost whatever the study size, is ``startup_s`` and is included in
    ``efficiency_with_startup``); the local pool's includes starting its workers."""
    from marine_pbc.runner import run_scenario
    from marine_pbc.studies.engines import dask_client, run_dask, run_local
    from marine_pbc.studies.results import ResultsWriter
    from marine_pbc.studies.spec import load_study
    from marine_pbc.studies.worker import Task, execute, warm

    workers = workers or os.cpu_count() or 1
    out: dict = {"runs": runs, "workers": workers, "load_average": os.getloadavg()}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench_study.yaml"
        path.write_text(f"base: {SCENARIOS / CONFIGS['planar']}\nseed: 1\nrandom: {{n: {runs}}}\n")
        study = load_study(path)
        tasks = [Task(r.index, r.seed, r.values, r.data, str(study.base_path))
                 for r in study.runs()]
        warm()
        execute(tasks[0])
        single, single_cpu, stepping = [], [], []
        for t in tasks[1:6]:
            t0, c0 = time.perf_counter(), time.process_time()
            execute(t)
            single.append(time.perf_counter() - t0)
            single_cpu.append(time.process_time() - c0)
            stepping.append(run_scenario(t.scenario()).timings["stepping"])
        per_run = statistics.median(single)
        per_run_cpu = statistics.median(single_cpu)
        step_s = statistics.median(stepping)
        ideal = workers / per_run
        out.update(per_run_s=per_run, per_run_cpu_s=per_run_cpu, stepping_s=step_s,
                   ideal_runs_per_s=ideal,
                   in_worker_overhead=(per_run - step_s) / step_s)

        def timed(engine: str, go) -> dict:
            writer = ResultsWriter(Path(tmp) / f"{engine}.parquet", study, resume=False,
                                   force=True)
            t0 = time.perf_counter()
            go(writer.add)
            writer.close()
            wall = time.perf_counter() - t0
            assert len(writer.rows) == runs and all(r["status"] == "ok"
                                                    for r in writer.rows.values())
            rate = runs / wall
            in_runs = sum(r["wall_time_s"] for r in writer.rows.values())
            return {"wall_s": wall, "runs_per_s": rate, "efficiency": rate / ideal,
                    "per_run_overhead": (workers * wall / runs - step_s) / step_s,
                    # efficiency = utilisation / slowdown: the machinery's share (worker
                    # time not spent in runs) and the CPU contention's (a run in a worker
                    # against the same run alone), apart
                    "utilisation": in_runs / (workers * wall),
                    "slowdown": in_runs / runs / per_run,
                    # CPU seconds of a run in a worker against alone: load-independent, so
                    # utilisation / cpu_ratio is the efficiency with a free core per worker
                    "cpu_ratio": sum(r["cpu_time_s"] for r in writer.rows.values()) / runs
                    / per_run_cpu,
                    "target": STUDY_TARGETS[engine]}

        out["local"] = timed("local", lambda add: run_local(tasks, add, workers))
        t0 = time.perf_counter()
        with dask_client(None, workers) as client:
            client.wait_for_workers(workers)
            client.run(warm)
            startup = time.perf_counter() - t0
            d = timed("dask", lambda add: run_dask(tasks, add, workers, client=client))
        d["startup_s"] = startup
        d["efficiency_with_startup"] = runs / (d["wall_s"] + startup) / ideal
        out["dask"] = d
    return out


TUNE_TARGET = 0.8
"""Parallel efficiency of ``tune`` on the local pool, 2 workers against 1 (issue 20)."""


def bench_tune(trials: int = 16) -> dict:
    """Tuning throughput: the same tuning (PID on paper scenario 1, 150 s runs, two noise
    seeds per trial, ``trials`` trials) with 1 and then 2 local workers (batches of 1 and 2
    trials), in this process; efficiency = (wall with 1 / wall with 2) / 2. Both include
    the ask/tell of every trial and a pool started per batch, as ``marine-pbc tune``."""
    from marine_pbc.studies.engines import run_local
    from marine_pbc.studies.tuning import load_tuning, open_study, tune
    from marine_pbc.studies.worker import warm

    out: dict = {"trials": trials, "load_average": os.getloadavg(), "target": TUNE_TARGET}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench_tune.yaml"
        path.write_text(f"base: {SCENARIOS / CONFIGS['planar']}\ncontroller: {{type: pid}}\n"
                        "gains:\n  K_p: {log_uniform: [100, 5000]}\n"
                        "  K_d: {log_uniform: [100, 5000]}\n"
                        "objective: {metrics: {all/rms_position: 1.0}}\n"
                        f"budget: {trials}\nevaluate: {{seeds: 2}}\n")
        spec = load_tuning(path)
        warm()
        for workers in (1, 2):
            study, batch = open_study(spec, Path(tmp) / f"w{workers}.journal", resume=False,
                                      batch=workers)
            rows: dict = {}
            t0 = time.perf_counter()
            tune(spec, study, batch,
                 lambda tasks, on_row, w=workers: run_local(tasks, on_row, w),
                 lambda row, rs=rows: rs.__setitem__(row["run"], row), rows)
            wall = time.perf_counter() - t0
            out[f"workers_{workers}"] = {
                "wall_s": wall, "runs": len(rows),
                "cpu_per_run_s": statistics.mean(r["cpu_time_s"] for r in rows.values()),
                # worker time spent in runs: the machinery's share (pools, ask/tell)
                "utilisation": sum(r["wall_time_s"] for r in rows.values()) / (workers * wall)}
    out["efficiency"] = out["workers_1"]["wall_s"] / out["workers_2"]["wall_s"] / 2
    return out


def report_tune(t: dict) -> list[str]:
    one, two = t["workers_1"], t["workers_2"]
    return [f"tune throughput: {t['trials']} trials x 2 runs (PID, paper scenario 1, 150 s), "
            f"load average {t['load_average'][0]:.1f} at the start",
            f"  1 worker {one['wall_s']:.1f} s, 2 workers {two['wall_s']:.1f} s: parallel "
            f"efficiency {t['efficiency']:.2f} of ideal (target ≥ {t['target']:g})",
            f"  utilisation (worker time in runs) {one['utilisation']:.2f} / "
            f"{two['utilisation']:.2f}; CPU per run {one['cpu_per_run_s']:.3f} s / "
            f"{two['cpu_per_run_s']:.3f} s; with a free core per worker the efficiency is "
            f"about the 2-worker utilisation"]


def report_study(s: dict) -> list[str]:
    lines = [f"study throughput: {s['runs']} paper-scenario runs (150 s), {s['workers']} workers"
             f" (load average {s['load_average'][0]:.1f} at the start)",
             f"  one warm in-process run {s['per_run_s']:.3f} s (stepping {s['stepping_s']:.3f} s,"
             f" set-up + validation + metrics +{100 * s['in_worker_overhead']:.0f} %): ideal "
             f"{s['ideal_runs_per_s']:.2f} runs/s"]
    for engine in ("local", "dask"):
        e = s[engine]
        extra = (f", cluster start-up {e['startup_s']:.1f} s (with it "
                 f"{e['efficiency_with_startup']:.2f})" if engine == "dask" else "")
        lines.append(f"  {engine:5s} {e['runs_per_s']:.2f} runs/s in {e['wall_s']:.1f} s: "
                     f"efficiency {e['efficiency']:.2f} of ideal (target ≥ {e['target']:g}), "
                     f"per-run overhead {100 * e['per_run_overhead']:.0f} % of stepping{extra}")
        lines.append(f"        = utilisation {e['utilisation']:.2f} (worker time in runs) / "
                     f"slowdown {e['slowdown']:.2f} (a run in a worker vs alone: contention); "
                     f"CPU per run {e['cpu_ratio']:.2f}× alone, so with a free core per "
                     f"worker ≈ {e['utilisation'] / e['cpu_ratio']:.2f}")
    return lines


def _fmt(s: dict, unit: str = "", prec: int = 2) -> str:
    return f"{s['median']:.{prec}f}{unit} [{s['min']:.{prec}f}–{s['max']:.{prec}f}]"


def report(results: dict) -> str:
    lines = ["closed loop per step: median [min–max] over repetitions (one process)"]
    for r in results["configs"]:
        lines += [
            f"{r['config']} ({r['scenario']}, dt = {r['dt']} s, {r['steps_fast']} steps)",
            f"  bare mj_step     {_fmt(r['bare_us'], ' µs')}",
            f"  fast closed loop {_fmt(r['fast_us'], ' µs')}   ratio {_fmt(r['fast_ratio'], '×')}"
            f"   (target ≤ {r['target_ratio']:g}×)   real time ×{r['fast_rtf']['median']:.0f}",
            f"  clean closed loop {_fmt(r['clean_us'], ' µs', 1)}   ratio "
            f"{_fmt(r['clean_ratio'], '×', 1)}   real time ×{r['clean_rtf']['median']:.1f}",
            f"  fast set-up (build from the scenario) {r['fast_setup_s']:.3f} s",
        ]
    mem = results.get("memory")
    if mem:
        lines.append(
            f"memory: {mem['simulated_s'] / 3600:g} h at dt = 0.01 s ({mem['steps']} steps, "
            f"{mem['wall_s']:.1f} s wall): record {mem['record_MB']:.1f} MB, peak traced "
            f"{mem['peak_traced_MB']:.1f} MB (+{mem['beyond_record_MB']:.2f} MB beyond the record)")
    om = results.get("output_memory")
    if om:
        files = ", ".join(f"{k} {v:.0f} MB" for k, v in om["outputs"]["files_MB"].items())
        lines.append(
            f"memory with outputs: {om['simulated_s'] / 3600:g} h, peak RSS without outputs "
            f"{om['none']['peak_rss_MB']:.0f} MB, with .rrd + CSV "
            f"{om['outputs']['peak_rss_MB']:.0f} MB ({files}): ratio {om['ratio']:.2f}× "
            f"(target ≤ {om['target_ratio']:g}×)")
    e = results.get("end_to_end")
    if e:
        lines += [
            "end to end: marine-pbc run scenarios/paper_circle.yaml --out run.rrd (150 s)",
            f"  interpreter start-up      {_fmt(e['startup_s'], ' s', 3)}",
            f"  warm fast-path cache      {_fmt(e['warm_s'], ' s')}"
            f"   (target ≤ {e['target_s']:g} s)",
            f"  cold cache (compile)      {e['cold_cache_s']:.2f} s",
            f"  dt = 0.001 s (15000 → 150000 steps) {_fmt(e['fine_dt0.001_s'], ' s')}"
            f"   (target ≤ {e['target_fine_s']:g} s)",
        ]
        for key in ("split_dt0.01", "split_dt0.001"):
            s = e[key]
            lines.append(
                f"  split {key[6:]}: imports {s['imports']:.2f} s, "
                f"set-up {s['timings']['setup']:.2f} s, "
                f"stepping {s['timings']['stepping']:.2f} s, logging {s['logging']:.2f} s "
                f"(path: {s['path'] or 'fast'})")
    if results.get("api"):
        from bench_api import report_api

        lines += report_api(results["api"])
    if results.get("study"):
        lines += report_study(results["study"])
    if results.get("tune"):
        lines += report_tune(results["tune"])
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=7, help="repetitions (median, min, max)")
    ap.add_argument("--steps", type=int, default=15000, help="steps per bare/fast repetition")
    ap.add_argument("--clean-steps", type=int, default=500, help="steps per clean repetition")
    ap.add_argument("--json", action="store_true", help="print JSON instead of the table")
    ap.add_argument("--skip-end-to-end", action="store_true", help="only the in-process ratios")
    ap.add_argument("--skip-memory", action="store_true", help="skip the 1-hour memory runs")
    ap.add_argument("--only-memory", action="store_true",
                    help="only the memory runs (no timings)")
    ap.add_argument("--config", choices=list(CONFIGS), action="append", help="default: all")
    ap.add_argument("--skip-study", action="store_true", help="skip the study throughput")
    ap.add_argument("--skip-api", action="store_true",
                    help="skip the Python-controller and Gymnasium configurations")
    ap.add_argument("--study-runs", type=int, default=64, help="runs of the study section")
    ap.add_argument("--skip-tune", action="store_true",
                    help="skip the tuning efficiency (needs optuna)")
    ap.add_argument("--only-tune", action="store_true", help="only the tuning efficiency")
    args = ap.parse_args(argv)
    results: dict = {"python": sys.version.split()[0], "machine": os.uname().machine,
                     "cpus": os.cpu_count(), "load_average": os.getloadavg()}
    if args.only_tune:
        results["tune"] = bench_tune()
        print(json.dumps(results, indent=2) if args.json
              else "\n".join(report_tune(results["tune"])))
        return 0
    results["configs"] = [] if args.only_memory else [
        bench_config(c, args.reps, args.steps, args.clean_steps)
        for c in (args.config or list(CONFIGS))]
    if not args.skip_api and not args.only_memory:
        from bench_api import bench_api

        results["api"] = bench_api(args.reps)
    if not args.skip_memory:
        results["memory"] = bench_memory()
        results["output_memory"] = bench_output_memory()
    if not args.skip_end_to_end and not args.only_memory:
        results["end_to_end"] = bench_end_to_end(max(3, args.reps // 2))
    if not args.skip_study:
        results["study"] = bench_study(args.study_runs)
    if not args.skip_tune:
        results["tune"] = bench_tune()
    print(json.dumps(results, indent=2) if args.json else report(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
