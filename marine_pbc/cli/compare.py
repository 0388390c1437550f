"""``marine-pbc compare``: scenarios run under several controllers, side by side
(``--tuned FILE...``: some of them with the gains of a ``marine-pbc tune`` result).

The runs, metrics, table and output files are :mod:`marine_pbc.analysis.compare`; this
module is the command: arguments, every input validated before any run, what is printed
and the exit status.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from marine_pbc.analysis.compare import (
    DEFAULT_CONTROLLERS,
    TABLE_REASON_CHARS,
    compare,
    csv_paths,
    cut,
    failed,
    format_table,
    parse_controllers,
    public,
    read_tuned,
    rrd_path,
    write_outputs,
)
from marine_pbc.cli.common import (
    EXIT_OK,
    EXIT_SIMULATION,
    error,
    nonnegative_int,
    positive_float,
    scenario_path,
)
from marine_pbc.cli.run import add_allow_code_flag, with_flag_overrides
from marine_pbc.errors import OutputError


def cmd_compare(args: argparse.Namespace) -> int:
    from marine_pbc.io.safety import same_file, scenario_inputs
    from marine_pbc.scenario import load_scenario

    paths_in, bases = [], []
    for a in args.scenarios:  # every file validated before any run; errors name the file
        args.scenario = a
        args.scenario = scenario_path(a)
        paths_in.append(args.scenario)
        bases.append(with_flag_overrides(args, load_scenario(args.scenario)))
    args.scenario = None
    tuned = _tuned_files(args)
    inputs = {}
    for p, b in zip(paths_in, bases, strict=True):
        inputs.update(scenario_inputs(b, Path(p)))
    from marine_pbc.io.safety import file_id

    for file, _ in tuned.values():
        if (fid := file_id(file)) is not None:
            inputs.setdefault(fid, f"the tuned gains {file}")
    csvs: list[list[Path]] | None = None
    if args.csv_dir is not None:
        csvs = [csv_paths(args.csv_dir, b.name, args.controllers, inputs=inputs, force=args.force)
                for b in bases]
        flat = [str(p) for ps in csvs for p in ps]
        if len(set(flat)) != len(flat):
            raise OutputError("--csv-dir: two scenarios have the same name, their CSV "
                              "files would collide")
    rrd = None if args.out is None else rrd_path(args.out, inputs=inputs, force=args.force)
    if rrd is not None and any(same_file(rrd, p) for ps in csvs or () for p in ps):
        raise OutputError(f"--out and --csv-dir name the same file ({rrd})")
    overrides = {**({"seed": args.seed} if args.seed is not None else {}),
                 **({"duration": args.duration} if args.duration is not None else {})}
    tables = []
    for p in paths_in:
        args.scenario = p  # a variant's ScenarioError names its file
        tables.append(compare(p, args.controllers,
                              adjust=lambda sc: with_flag_overrides(args, sc),
                              overrides=overrides or None, allow_code=args.allow_code,
                              tuned=tuned))
    args.scenario = None
    every = [r for rows in tables for r in rows]
    done = [r for r in every if r["status"] == "ok"]  # failed runs write nothing
    csv_out = None if csvs is None else [p for p, r in zip([p for ps in csvs for p in ps],
                                                           every, strict=True)
                                         if r["status"] == "ok"]
    rrd_out = rrd if done else None  # no recording of zero runs
    if csv_out or rrd_out is not None:
        write_outputs(done, csv_out or None, rrd=rrd_out, force=args.force)
    if args.quiet:
        pass  # nothing on success; a failed run is still the one error line below
    elif args.json:
        print(json.dumps([public(r) for r in every], indent=2))
    else:
        print("\n\n".join(format_table(rows) for rows in tables))
        for p in [*(csv_out or ()), *([rrd_out] if rrd_out else [])]:
            print(f"wrote {p}")
        if rrd is not None and rrd_out is None:
            print(f"not written: {rrd} (every run failed)")
    bad = failed(every)
    if not bad:
        return EXIT_OK
    names = ", ".join(f"{r['scenario']}/{r['controller']}" for r in bad)
    error(f"{len(bad)} of {len(every)} runs failed: {names} (first: "
           f"{cut(bad[0]['error'], TABLE_REASON_CHARS)})")
    return EXIT_SIMULATION


def _tuned_files(args: argparse.Namespace) -> dict[str, tuple[str, dict]]:
    """``--tuned FILE...``: controller type -> (file, controller block), one file per type;
    a type not in ``--controllers`` is appended to it (``args.controllers``)."""
    from marine_pbc.errors import StudyError
    from marine_pbc.io.catalog import is_file

    tuned: dict[str, tuple[str, dict]] = {}
    for file in args.tuned or ():
        if not is_file(file):
            raise StudyError(f"--tuned: got {file!r}, expected an existing file of tuned gains "
                             "(the --best file of marine-pbc tune)")
        kind, block = read_tuned(file)
        if kind in tuned:
            raise StudyError(f"--tuned: {file} and {tuned[kind][0]} both hold {kind} gains; "
                             "give one file per controller type")
        tuned[kind] = (file, block)
        if kind not in args.controllers:
            args.controllers = [*args.controllers, kind]
    return tuned


def add_compare_command(sub: argparse._SubParsersAction) -> None:
    """Register ``compare`` on the subparsers of ``marine-pbc``."""
    cp = sub.add_parser(
        "compare", help="run a scenario under several controllers, side by side",
        description="Run each SCENARIO once per controller (controller.type; baselines the "
                    "scenario does not configure get their tuned default gains) with the "
                    "same vehicle, thrusters, noise draws and disturbances, and print one "
                    "table: RMS / max position and heading error overall and per "
                    "disturbance window (with the settling time after each switch), "
                    "effort ∫‖τc‖² dt, time saturated, simulator. "
                    "--out writes the runs into one rerun recording (rerun FILE.rrd) "
                    "with views overlaying their paths, errors and effort. Every run is "
                    "attempted: one that fails while running (diverges, reaches the pitch "
                    "singularity, ...) is a row 'failed: REASON' (in --json status "
                    "\"failed\", error, null metrics) and writes no output; the others are "
                    "shown and written. Exit status: 0 every run ok, 1 any run failed "
                    "(one stderr line names them), 2 bad input (nothing written). The table's "
                    "gains column says which gains each run used: default (the controller's "
                    "tuned defaults), scenario (the scenario's own controller.gains) or tuned "
                    "from FILE (--tuned).")
    cp.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                    help="scenario YAML files or names of bundled scenarios (one table each)")
    cp.add_argument("--controllers", type=parse_controllers, default=DEFAULT_CONTROLLERS,
                    metavar="LIST",
                    help="comma-separated distinct controller types, no empty item "
                         f"(default: {DEFAULT_CONTROLLERS})")
    cp.add_argument("--tuned", nargs="+", action="extend", metavar="FILE",
                    help="files of tuned gains (the --best output of marine-pbc tune: a "
                         "controller: block), one per controller type: that controller runs "
                         "with them (added to --controllers if missing); give them after the "
                         "scenarios")
    shown = cp.add_mutually_exclusive_group()
    shown.add_argument("--json", action="store_true",
                       help="print a JSON list, one object per run (controller, scenario, "
                            "status ok|failed, error, simulator, gains (default|scenario|tuned "
                            "from FILE), metrics with units in their "
                            "names, windows with settling_s and settled: null for the first "
                            "window, else true|false)")
    shown.add_argument("--quiet", "-q", action="store_true",
                       help="print nothing on success (no table, no 'wrote' lines); a failed "
                            "run is still one error line on stderr")
    cp.add_argument("--csv-dir", "--csv", dest="csv_dir", metavar="DIR",
                    help="also write one CSV per successful run (many runs: a directory, "
                         "where `run --csv` takes one file), DIR/SCENARIO-CONTROLLER.csv; DIR "
                         "must exist (it is not created); a failed run writes none and leaves "
                         "a file of its name as it was. --csv is a deprecated alias")
    cp.add_argument("--seed", type=nonnegative_int, metavar="N",
                    help="measurement-noise seed of every run, overriding the scenario's seed")
    cp.add_argument("--duration", type=positive_float, metavar="S",
                    help="simulated time of every run in seconds, overriding "
                         "simulation.duration (a whole number of steps of simulation.dt)")
    cp.add_argument("--out", metavar="FILE.rrd",
                    help="also write one rerun recording of the successful runs, each "
                         "under runs/SCENARIO/CONTROLLER, with a blueprint overlaying their "
                         "x-y paths, vehicles, position and heading errors and effort "
                         "(not written if every run failed)")
    cp.add_argument("--force", action="store_true",
                    help="replace existing output files (CSV, recording)")
    add_allow_code_flag(cp, "the runs of controller python (list it in --controllers)")
    cp.set_defaults(func=cmd_compare)
