#!/usr/bin/env python3
"""Regenerate ``tests/goldens.json``, the golden metrics of the regression tests.

Runs every scenario in ``scenarios/`` exactly as ``tests/analysis/test_regression.py``
does (``marine-pbc run SCENARIO --out X.rrd --quiet`` in a subprocess, the
``.rrd`` read back, :func:`marine_pbc.analysis.metrics.golden_metrics`), prints a table
of old against new values for review and writes the file only with
``--write``::

    python scripts/regen_goldens.py                 # all scenarios, show the diff
    python scripts/regen_goldens.py --all           # also the unchanged values
    python scripts/regen_goldens.py helix_6dof      # only these (others kept)
    python scripts/regen_goldens.py --write         # review first, then write

Exit status: 0 when nothing is out of tolerance (or ``--write`` was given),
1 when some value moved beyond the test tolerance, 2 when a run failed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from marine_pbc import __version__, resources  # noqa: E402
from marine_pbc.analysis.metrics import GoldenRunError, golden_close, golden_run  # noqa: E402

GOLDENS = REPO / "tests" / "goldens.json"
SCENARIOS = resources.scenarios_dir()

ABOUT = (
    "Golden metrics of every scenario in scenarios/, checked by tests/analysis/test_regression.py. "
    "Each comes from `python -m marine_pbc run SCENARIO --out X.rrd --quiet` (default seed "
    "and duration), the .rrd read back with marine_pbc.io.recording.record_from_recording and "
    "marine_pbc.analysis.metrics.golden_metrics. SI units (m, N, N m, s), angles in radians; "
    "<a>-<b>s are the windows between disturbance switching times. Tolerances: "
    "marine_pbc.analysis.metrics.golden_tolerance. Regenerate with "
    "`python scripts/regen_goldens.py` "
    "(review the diff), then `--write`."
)


def default_jobs() -> int:
    return max(1, min(2, os.cpu_count() or 1))


def load_goldens(path: Path = GOLDENS) -> dict:
    if not path.is_file():
        return {"scenarios": {}}
    return json.loads(path.read_text(encoding="utf-8"))


def environment() -> dict[str, str]:
    import mujoco
    import numpy

    return {
        "marine_pbc": __version__,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "mujoco": mujoco.__version__,
        "platform": f"{platform.system()} {platform.machine()}",
        # The runner picks the native fast path where it supports the scenario
        # unless MARINE_PBC_FAST=0; both paths agree far inside the tolerance.
        "MARINE_PBC_FAST": os.environ.get("MARINE_PBC_FAST", "(unset: automatic)"),
    }


def run_all(paths: list[Path], jobs: int) -> dict[str, object]:
    """``{stem: GoldenRun or GoldenRunError}``, run ``jobs`` at a time."""
    results: dict[str, object] = {}
    with tempfile.TemporaryDirectory(prefix="regen_goldens_") as tmp:
        def one(p: Path):
            try:
                return golden_run(p, tmp)
            except GoldenRunError as e:
                return e

        with ThreadPoolExecutor(max_workers=jobs) as pool:
            for p, res in zip(paths, pool.map(one, paths), strict=True):
                results[p.stem] = res
                if isinstance(res, GoldenRunError):
                    print(f"{p.stem}: FAILED: {res}", file=sys.stderr)
                else:
                    print(f"{p.stem}: ran in {res.wall_time_s:.1f} s", file=sys.stderr)
    return results


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, int) or (isinstance(v, float) and v.is_integer() and abs(v) < 1e9):
        return f"{v:g}"
    return f"{v:.10g}"


def diff_rows(name: str, old: dict | None, new: dict, dt: float,
              show_all: bool) -> tuple[list[tuple[str, ...]], int]:
    """Table rows for one scenario and the number of values beyond tolerance."""
    rows: list[tuple[str, ...]] = []
    beyond = 0
    old = old or {}
    for key in list(new) + [k for k in old if k not in new]:
        a, b = old.get(key), new.get(key)
        if a is None:
            status = "new"
        elif b is None:
            status = "REMOVED"
            beyond += 1
        elif a == b or (math.isnan(a) and math.isnan(b)):
            status = "same"
        elif golden_close(key, float(a), float(b), dt):
            status = "within tol"
        else:
            status = "CHANGED"
            beyond += 1
        if status in ("same",) and not show_all:
            continue
        if a is not None and b is not None and status != "same":
            rel = abs(b - a) / abs(a) if a else math.inf
            rel_s = f"{rel:.2e}"
        else:
            rel_s = ""
        rows.append((name, key, _fmt(a), _fmt(b), rel_s, status))
    return rows, beyond


def print_table(rows: list[tuple[str, ...]]) -> None:
    header = ("scenario", "metric", "old", "new", "rel diff", "status")
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    for r in [header, tuple("-" * w for w in widths), *rows]:
        print("  ".join(c.ljust(w) if i < 2 else c.rjust(w)
                        for i, (c, w) in enumerate(zip(r, widths, strict=True))).rstrip())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", metavar="SCENARIO",
                        help="scenario names (file stems) to regenerate; default: all")
    parser.add_argument("--write", action="store_true", help=f"write {GOLDENS}")
    parser.add_argument("--all", action="store_true", help="also list unchanged values")
    parser.add_argument("--jobs", "-j", type=int, default=default_jobs(),
                        help="scenarios run in parallel (default: %(default)s)")
    args = parser.parse_args(argv)

    available = {p.stem: p for p in sorted(SCENARIOS.glob("*.yaml"))}
    unknown = [n for n in args.names if n not in available]
    if unknown:
        parser.error(f"no scenario {', '.join(unknown)} in {SCENARIOS} "
                     f"(have: {', '.join(available)})")
    selected = args.names or list(available)

    old_file = load_goldens()
    old = old_file.get("scenarios", {})
    results = run_all([available[n] for n in selected], max(1, args.jobs))
    failed = [n for n, r in results.items() if isinstance(r, GoldenRunError)]
    if failed:
        print(f"not written: {len(failed)} run(s) failed: {', '.join(failed)}", file=sys.stderr)
        return 2

    rows: list[tuple[str, ...]] = []
    beyond = 0
    new = dict(old) if args.names else {}
    for n in selected:
        run = results[n]
        new[n] = run.metrics
        r, b = diff_rows(n, old.get(n), run.metrics, run.scenario.simulation.dt, args.all)
        rows += r
        beyond += b
    for n in sorted(set(old) - set(new)):
        rows.append((n, "(all)", "present", "-", "", "REMOVED (no scenario file)"))
        beyond += 1
    if rows:
        print_table(rows)
    else:
        print("no differences: every value is bit-identical to the stored goldens")
    print(f"{beyond} value(s) beyond the test tolerance")

    if args.write:
        out = {"about": ABOUT, "generated_with": environment(),
               "scenarios": {k: new[k] for k in sorted(new)}}
        GOLDENS.write_text(json.dumps(out, indent=2, allow_nan=True) + "\n", encoding="utf-8")
        print(f"wrote {GOLDENS}")
        return 0
    if beyond or rows:
        print("not written (pass --write after reviewing)")
    return 1 if beyond else 0


if __name__ == "__main__":
    sys.exit(main())
