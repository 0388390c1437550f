"""``marine-pbc tune``: tune a controller's gains with Optuna on the study engines.

The tuning file, the parameterisation, the objective and the loop are
:mod:`marine_pbc.studies.tuning`; this module is the command: the output files and their
checks (the rules of ``sweep``: never an input, an existing file only with ``--resume`` or
``--force``, one tuning per results file), the engine, signals and what is printed.

Files, from ``--out R.parquet`` (default ``NAME.parquet``): ``R.parquet`` (one row per run:
trial, case, parameters, metrics, objective), its journal and lock as ``sweep`` has,
``R.optuna.journal`` (the Optuna study, for ``--resume``), ``R.best.yaml`` (``--best``: the
best gains as a ``controller:`` block) and ``R.held_out.txt`` (the held-out table).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from marine_pbc.cli.common import EXIT_INTERRUPTED, EXIT_OK, EXIT_TERMINATED
from marine_pbc.errors import StudyError

STORAGE_SUFFIX = ".optuna.journal"
BEST_SUFFIX = ".best.yaml"
HELD_OUT_SUFFIX = ".held_out.txt"


def beside(out: Path, suffix: str) -> Path:
    """``R.parquet`` -> ``R<suffix>`` (the tuning's other files)."""
    return out.with_name(out.name.removesuffix(".parquet") + suffix)


def storage_path(out: Path) -> Path:
    return beside(out, STORAGE_SUFFIX)


def _output_file(value: str, option: str, inputs: dict, *, force: bool) -> Path:
    """``value`` checked as an output (never an input, a directory or a device; existing
    only with ``force``), and the path to write: a symbolic link's target (the link itself
    is never replaced), as ``sweep`` does."""
    import os

    from marine_pbc.io.safety import check_output_path

    p = check_output_path(value, option, inputs=inputs, force=force)
    if os.path.islink(p):
        target = os.path.realpath(p)
        p = check_output_path(target, f"{option} (the target of the link {value})",
                              inputs=inputs, force=force)
    return p


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def cmd_tune(args: argparse.Namespace) -> int:
    from marine_pbc.io.outputs import default_output_name
    from marine_pbc.studies.engines import check_scheduler, default_workers
    from marine_pbc.studies.results import ResultsLock, ResultsWriter, journal_path, lock_path
    from marine_pbc.studies.tuning import load_tuning, optuna_module, tuning_description

    if args.scheduler is not None:
        check_scheduler(args.scheduler)
        if args.engine == "local":
            raise StudyError("--scheduler: needs --engine dask (or no --engine)")
    engine = "dask" if args.scheduler is not None else (args.engine or "local")
    spec = load_tuning(args.tuning)
    optuna_module()  # installed? (before anything is written)
    inputs = spec.input_ids()
    value, option = (args.out, "--out") if args.out is not None else \
        (default_output_name(spec.name, ".parquet"), "--out (default from the tuning's name)")
    out = _output_file(value, option, inputs, force=True)
    for path, what in ((journal_path(out), "journal"), (lock_path(out), "lock file"),
                       (storage_path(out), "Optuna journal")):
        _output_file(str(path), f"{option} (its {what})", inputs, force=True)
    best = _output_file(args.best if args.best is not None else str(beside(out, BEST_SUFFIX)),
                        "--best", inputs, force=args.force)
    held = _output_file(str(beside(out, HELD_OUT_SUFFIX)), f"{option} (its held-out table)",
                        inputs, force=args.force) if spec.held_cases else None
    names = {p.resolve() for p in (out, storage_path(out), best) if p is not None}
    if len(names) != 3:
        raise StudyError(f"--best: {best} is also --out or its Optuna journal")
    storage = storage_path(out)
    lock = ResultsLock(out).acquire()
    try:
        writer = ResultsWriter(out, spec, resume=args.resume, force=args.force)
        writer.meta = tuning_description(spec)
        if storage.exists() and not (args.resume or args.force):
            raise StudyError(f"--out: {storage} exists; use --resume to continue that tuning "
                             "or --force to start over")
        if args.resume and not storage.exists() and writer.rows:
            raise StudyError(f"--resume: {out} has rows but its Optuna journal {storage} is "
                             "missing; use --force to start over")
        batch = args.workers or default_workers()
        if args.force and not args.resume:
            try:
                storage.unlink(missing_ok=True)
            except OSError as e:
                raise StudyError(f"--force: cannot remove {storage} ({e.strerror})") from None
        from marine_pbc.studies.tuning import open_study

        study, batch = open_study(spec, storage, resume=args.resume, batch=batch)
        writer.start()
        return _tune(args, spec, engine, out, writer, study, batch, best, held)
    finally:
        lock.release()


def _tune(args, spec, engine: str, out: Path, writer, study, batch: int, best: Path,
          held: Path | None) -> int:
    from marine_pbc.cli.sweep import StudyProgress
    from marine_pbc.io.signals import Terminated
    from marine_pbc.studies.engines import LocalPool, dask_client, default_workers, run_dask
    from marine_pbc.studies.tuning import best_yaml, held_out_table, trials_table, tune

    workers = args.workers or default_workers()
    if writer.done:
        print(f"resuming: {len(writer.done)} of {spec.size} runs already in {out}",
              file=sys.stderr)
    progress = StudyProgress(spec.size, len(writer.done))

    def record(row: dict[str, Any]) -> None:
        writer.add(row)
        progress(row)

    client_cm = dask_client(args.scheduler, workers) if engine == "dask" else None
    pool = LocalPool(workers) if client_cm is None else None  # kept over the batches
    try:
        if client_cm is not None:
            client = client_cm.__enter__()

            def run_batch(tasks, on_row):
                run_dask(tasks, on_row, workers, client=client)
        else:
            run_batch = pool.run
        try:
            outcome = tune(spec, study, batch, run_batch, record, writer.rows)
        finally:
            if client_cm is not None:
                client_cm.__exit__(None, None, None)
            if pool is not None:
                pool.close()
    except KeyboardInterrupt as e:
        progress.close()
        writer.close()
        what = "terminated" if isinstance(e, Terminated) else "interrupted"
        print(f"{what}: {len(writer.done)} of {spec.size} runs kept in {out}; resume with: "
              f"marine-pbc tune {args.tuning} --out {out} --resume", file=sys.stderr)
        return EXIT_TERMINATED if isinstance(e, Terminated) else EXIT_INTERRUPTED
    except BaseException:
        writer.close()
        raise
    progress.close()
    writer.close()
    print(trials_table(spec, study))
    if outcome.best_number is None:
        raise StudyError(f"{spec.path}: every one of the {spec.budget} trials failed (a run "
                         f"diverged or failed; see the message column of {out}): no best gains")
    table = held_out_table(spec, writer.rows)
    if table:
        print(table)
    _write_texts([(best, best_yaml(spec, outcome)), *([(held, table + "\n")] if held else [])],
                 force=args.force)
    print(f"wrote {out}")
    print(f"wrote {best}")
    if held is not None:
        print(f"wrote {held}")
    return EXIT_OK


def _write_texts(files: list[tuple[Path, str]], *, force: bool) -> None:
    """Write the text files to temporaries, then rename them all into place (or none)."""
    import os

    from marine_pbc.errors import OutputError
    from marine_pbc.io.safety import PendingOutputs

    pending = PendingOutputs()
    try:
        for path, text in files:
            with open(pending.temp_path(path), "w", encoding="utf-8") as f:
                f.write(text)
        for path, _ in files:
            if not force and os.path.lexists(path):
                raise OutputError(f"{path} was created while the tuning ran; pass --force to "
                                  "replace it")
        pending.commit()
    except OSError as e:
        raise OutputError(f"cannot write {', '.join(str(p) for p, _ in files)} "
                          f"({e.strerror or e}); the results file is kept") from None
    finally:
        pending.discard()


def add_tune_command(sub: argparse._SubParsersAction) -> None:
    """Register ``tune`` on the subparsers of ``marine-pbc``."""
    tp = sub.add_parser(
        "tune", help="tune a controller's gains (Optuna) on the study engines",
        description="Tune the gains named in TUNE (a tuning YAML file: base scenario(s), "
                    "controller type, gain ranges, objective, budget, the runs of each trial "
                    "and the held-out runs; README, \"Tuning\") with Optuna (TPE, or CMA-ES), "
                    "asking trials in batches of --workers and running each batch's runs on "
                    "the local pool or Dask like sweep. Writes the trials' rows (Parquet), "
                    "the Optuna journal beside them (--resume continues it), the best gains "
                    "as a controller: block (--best; for compare --tuned, or to paste into a "
                    "scenario) "
                    "and the held-out table. Same file, seed and --workers: the same trials. "
                    "Ctrl-C (130) or SIGTERM (143) keeps the finished runs. Needs optuna: pip "
                    "install 'marine-pbc[tune]'.")
    tp.add_argument("tuning", metavar="TUNE",
                    help="tuning YAML file, or the name of a bundled one (see `marine-pbc "
                         "list`)")
    tp.add_argument("--out", metavar="PATH",
                    help="results Parquet file (default: NAME.parquet in the current "
                         "directory); beside it the Optuna journal (PATH without .parquet, "
                         f"plus {STORAGE_SUFFIX}) and the held-out table (plus "
                         f"{HELD_OUT_SUFFIX})")
    tp.add_argument("--best", metavar="FILE.yaml",
                    help=f"the best gains as a controller: block (default: PATH without "
                         f".parquet plus {BEST_SUFFIX})")
    tp.add_argument("--engine", choices=("local", "dask"),
                    help="local process pool (default) or dask.distributed")
    tp.add_argument("--workers", type=_positive_int, metavar="N",
                    help="worker processes, and the trials asked per batch (default: the "
                         "number of cores; a resumed tuning keeps its batch size)")
    tp.add_argument("--scheduler", metavar="ADDRESS",
                    help="address of a running Dask scheduler (implies --engine dask)")
    mode = tp.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true",
                      help="continue the tuning in --out and its Optuna journal (same file)")
    mode.add_argument("--force", action="store_true",
                      help="start over, replacing the results, the Optuna journal, --best "
                           "and the held-out table")
    tp.set_defaults(func=cmd_tune)
