"""``marine-pbc validate`` (scenario and study files, without running them) and
``marine-pbc list`` (the bundled scenarios, studies and models)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from marine_pbc.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    error,
    quiet_numerics,
    scenario_message,
    scenario_path,
)
from marine_pbc.errors import MarinePbcError

if TYPE_CHECKING:
    from marine_pbc.scenario import Scenario


def _describe(s: Scenario) -> str:
    code = (f", Python controller {s.controller.entry} (not imported)"
            if s.controller.entry is not None else "")
    return (f"{s.name}: {s.n} DOF, {s.simulation.duration:g} s, "
            f"{s.reference.kind} reference{code}")


def _build_checked(s: Scenario) -> None:
    """Compile the scenario's model and build its controller (no stepping); a
    ``controller.type: python`` entry is checked in form only, never imported (a stand-in
    controller takes its place)."""
    from marine_pbc.control.external import CommandInput
    from marine_pbc.runner import build
    from marine_pbc.sim.mujoco.callbacks import mujoco_warnings_collected

    stand_in = CommandInput(s.n) if s.controller.entry is not None else None
    with quiet_numerics(), mujoco_warnings_collected():  # no MuJoCo lines on stderr
        build(s, fast=False, controller=stand_in)


def _validate_study(arg: str) -> str:
    """Validate a study file or a bundled study's name: every run resolved and validated,
    the first run's model compiled. Returns the ``ok`` line's description."""
    from marine_pbc.studies.spec import describe_study, load_study

    study = load_study(arg)
    runs = study.runs()
    if runs:
        _build_checked(runs[0].scenario)
    return describe_study(study)


def cmd_validate(args: argparse.Namespace) -> int:
    from marine_pbc.scenario import load_scenario
    from marine_pbc.studies.spec import is_study_file

    failed = 0
    for arg in args.scenarios:
        path = arg
        try:
            from marine_pbc.studies.tuning import describe_tuning, is_tuning_file, load_tuning

            if is_tuning_file(arg):  # top-level `base:` and `gains:` (marine-pbc tune)
                print(f"ok {arg} ({describe_tuning(load_tuning(arg))})")
                continue
            if is_study_file(arg):  # a top-level `base:` key (a path or a bundled name)
                print(f"ok {arg} ({_validate_study(arg)})")
                continue
            path = scenario_path(arg)
            s = load_scenario(path)
            _build_checked(s)
        except MarinePbcError as e:
            error(scenario_message(path, e))
            failed += 1
            continue
        print(f"ok {path} ({_describe(s)})")
    return EXIT_BAD_INPUT if failed else EXIT_OK


def cmd_list(args: argparse.Namespace) -> int:
    from marine_pbc.io.catalog import (
        STUDIES_DIR,
        TUNING_DIR,
        bundled_scenarios,
        bundled_studies,
        bundled_tunings,
        description_line,
        listing_lines,
        model_comment,
        model_files,
    )
    from marine_pbc.scenario import MODELS_DIR, SCENARIOS_DIR

    scenarios = bundled_scenarios()
    print(f"scenarios ({SCENARIOS_DIR}):")
    for line in listing_lines([(p.stem, description_line(p)) for p in scenarios]) or ["  (none)"]:
        print(line)
    print(f"studies ({STUDIES_DIR}):")
    studies = [(p.stem, description_line(p)) for p in bundled_studies()]
    for line in listing_lines(studies) or ["  (none)"]:
        print(line)
    print(f"tuning files ({TUNING_DIR}):")
    tunings = [(p.stem, description_line(p)) for p in bundled_tunings()]
    for line in listing_lines(tunings) or ["  (none)"]:
        print(line)
    print(f"models ({MODELS_DIR}):")
    for line in listing_lines([(p.name, model_comment(p)) for p in model_files()]) or ["  (none)"]:
        print(line)
    return EXIT_OK


def add_validate_commands(sub: argparse._SubParsersAction) -> None:
    """Register ``validate`` and ``list`` on the subparsers of ``marine-pbc``."""
    val = sub.add_parser(
        "validate", help="check scenario and study files without running them",
        description="Load and validate each FILE (compiling the scenario's model) and print "
                    "`ok PATH (...)` or one error line per file; a controller.type: python "
                    "entry is checked in form, never imported. A YAML file with a "
                    "top-level `base:` key is a study: every one of its runs is resolved and "
                    "validated, and the first run's model compiled; one that also has a "
                    "top-level `gains:` is a tuning file (marine-pbc tune), every run of it "
                    "validated. Exit status 2 if any "
                    "file is invalid.")
    val.add_argument("scenarios", nargs="+", metavar="FILE",
                     help="scenario or study YAML files, or names of bundled scenarios "
                          "(or studies)")
    val.set_defaults(func=cmd_validate)

    lst = sub.add_parser("list", help="list the bundled scenarios, studies, tuning files "
                                              "and models",
                         description="List the bundled scenario, study and tuning files (with "
                                     "their description; run, sweep or tune them by name) and "
                                     "MJCF models.")
    lst.set_defaults(func=cmd_list)
