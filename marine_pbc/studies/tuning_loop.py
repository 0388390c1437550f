"""The tuning loop: Optuna studies in a journal file, samplers re-seeded per trial,
trials asked in batches and told in trial order (:func:`tune`; see
:mod:`marine_pbc.studies.tuning`)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from marine_pbc.errors import StudyError
from marine_pbc.studies.tuning_spec import (
    TuneSpec,
    run_objective,
    trial_seed,
    trial_value,
)

# ---------------------------------------------------------------------------
# The loop
# ---------------------------------------------------------------------------


RunBatch = Callable[[list[Any], Callable[[dict[str, Any]], None]], None]
"""``(tasks, on_row)``: run the tasks on an engine, calling ``on_row`` per finished run."""


def optuna_module():
    try:
        import optuna
    except ImportError as e:
        raise StudyError(f"tune: needs optuna (pip install 'marine-pbc[tune]'): {e}") from None
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    return optuna


def make_sampler(spec: TuneSpec, seed: int):
    optuna = optuna_module()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ExperimentalWarning (multivariate), 1-D CMA-ES
        if spec.sampler == "cmaes":
            try:
                import cmaes  # noqa: F401
            except ImportError as e:
                raise StudyError(f"sampler: cmaes needs the cmaes package (pip install "
                                 f"'marine-pbc[tune]'): {e}") from None
            return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False,
                                                n_startup_trials=spec.startup_trials)
        return optuna.samplers.TPESampler(seed=seed, multivariate=True,
                                          n_startup_trials=spec.startup_trials)


def distributions(spec: TuneSpec) -> dict[str, Any]:
    optuna = optuna_module()
    return {p.name: optuna.distributions.FloatDistribution(p.low, p.high, log=p.log)
            for p in spec.params}


def open_study(spec: TuneSpec, storage_path: Path, *, resume: bool, batch: int):
    """The Optuna study in the journal file ``storage_path`` (created unless ``resume``);
    on resume its tuning hash must match and its batch size is kept. Returns
    ``(study, batch)``."""
    optuna = optuna_module()
    from optuna.storages.journal import JournalFileBackend, JournalStorage

    if resume and storage_path.exists():
        _drop_cut_line(storage_path)
    try:
        storage = JournalStorage(JournalFileBackend(str(storage_path), lock_obj=_held_lock()))
    except (OSError, ValueError) as e:
        raise StudyError(f"--out: cannot open the Optuna journal {storage_path} ({e})") from None
    names = [s.study_name for s in storage.get_all_studies()]
    if resume and spec.name in names:
        study = optuna.load_study(study_name=spec.name, storage=storage,
                                  sampler=make_sampler(spec, trial_seed(spec.seed, 0)))
        attrs = study.user_attrs
        if attrs.get("tuning_hash") != spec.hash:
            raise StudyError(f"--resume: {storage_path} holds another tuning (hash "
                             f"{attrs.get('tuning_hash')}, this one {spec.hash}: the tuning "
                             "file, a base scenario or a model file changed); use --force to "
                             "start over")
        return study, int(attrs.get("batch", batch))
    if names:
        raise StudyError(f"--resume: {storage_path} holds no tuning named {spec.name!r}; use "
                         "--force to start over")
    study = optuna.create_study(study_name=spec.name, storage=storage, direction="minimize",
                                sampler=make_sampler(spec, trial_seed(spec.seed, 0)))
    study.set_user_attr("tuning_hash", spec.hash)
    study.set_user_attr("batch", batch)
    return study, batch


def _held_lock():
    """A journal lock that is always free: the tuning holds the results file's lock
    (:class:`~marine_pbc.studies.results.ResultsLock`) for its whole duration, so no other
    process writes the journal; Optuna's default lock file, left behind by a killed
    tuning, would stall the next one for its 30 s grace period."""
    from optuna.storages.journal._file import BaseJournalFileLock

    class HeldLock(BaseJournalFileLock):
        def acquire(self) -> bool:
            return True

        def release(self) -> None:
            return None

    return HeldLock()


def _drop_cut_line(path: Path) -> None:
    """Cut the journal after its last complete line (a SIGKILL during a write leaves a
    partial line, and Optuna refuses a journal with lines after one)."""
    with open(path, "rb+") as f:
        data = f.read()
        end = data.rfind(b"\n") + 1
        if end != len(data):
            f.truncate(end)


@dataclass
class TuneOutcome:
    best_number: int | None
    best_value: float
    best_params: dict[str, float]
    n_trials: int
    n_failed: int


def trial_values(spec: TuneSpec, number: int, params: dict[str, float], case: int,
                 phase: str = "tune") -> dict[str, Any]:
    """The ``values`` of a run's task (its row's leading columns)."""
    c = (spec.cases if phase == "tune" else spec.held_cases)[case]
    return {"phase": phase, "trial": number, "case": case, "base": spec.base_paths[c.base].stem,
            "variation": c.variation,
            **{p.column: float(params[p.name]) for p in spec.params}} if params else \
        {"phase": phase, "trial": number, "case": case, "base": spec.base_paths[c.base].stem,
         "variation": c.variation}


def _tasks(spec: TuneSpec, number: int, params: dict[str, float], done: set[int]):
    from marine_pbc.studies.worker import Task

    out = []
    k = len(spec.cases)
    for c, case in enumerate(spec.cases):
        index = number * k + c
        if index in done:
            continue
        out.append(Task(index, case.seed, trial_values(spec, number, params, c),
                        spec.run_data(case, params), str(spec.base_paths[case.base])))
    return out


def held_out_tasks(spec: TuneSpec, best: dict[str, float], number: int, done: set[int]):
    """Tasks of the held-out runs: the best gains, then the base gains, on each case."""
    from marine_pbc.studies.worker import Task

    first = spec.budget * len(spec.cases)
    h = len(spec.held_cases)
    out = []
    for c, case in enumerate(spec.held_cases):
        for phase, offset in (("held_out", 0), ("held_out_base", h)):
            index = first + offset + c
            if index in done:
                continue
            values = trial_values(spec, number if phase == "held_out" else -1,
                                  best if phase == "held_out" else {}, c, phase)
            data = spec.run_data(case, best if phase == "held_out" else None,
                                 spec.held_variations, base_gains=phase == "held_out_base")
            out.append(Task(index, case.seed, values, data, str(spec.base_paths[case.base])))
    return sorted(out, key=lambda t: t.index)


def _finish_ask(spec: TuneSpec, study, frozen, dists: dict[str, Any]) -> dict[str, float]:
    """The parameters of a trial whose ask was cut short (killed between Optuna's writes of
    its parameters): the missing ones sampled as the uninterrupted ask would have, by
    replaying it with the same sampler seed: the relative sample, then for each parameter
    in order either its stored value (an independent draw consumed and discarded, as the
    first ask made it) or a new one."""
    import optuna

    study.sampler = make_sampler(spec, trial_seed(spec.seed, frozen.number))
    trial = optuna.trial.Trial(study, frozen._trial_id)
    for name, dist in dists.items():
        if name in frozen.params:
            if not trial._is_relative_param(name, dist):
                study.sampler.sample_independent(study, frozen, name, dist)
        else:
            trial._suggest(name, dist)
    return dict(trial.params)


def tune(spec: TuneSpec, study, batch: int, run_batch: RunBatch,
         record: Callable[[dict[str, Any]], None], rows: dict[int, dict[str, Any]],
         *, on_trial: Callable[[int, float], None] | None = None) -> TuneOutcome:
    """Run the trials still to run (see the module docstring) and the held-out runs.

    ``rows``: every row recorded so far by run index (those of an interrupted tuning);
    ``record(row)`` records a new one (and adds it to ``rows``, the caller's writer).
    """
    from optuna.trial import TrialState

    from marine_pbc.io.signals import signals_blocked

    optuna_module()
    dists = distributions(spec)
    k = len(spec.cases)

    def on_row(row: dict[str, Any]) -> None:
        if row.get("phase") == "tune" or row.get("phase") is None:
            row["objective"] = run_objective(spec, row)
        record(row)

    while True:
        trials = study.get_trials(deepcopy=False)
        running = [t for t in trials if t.state == TrialState.RUNNING]
        if not running and len(trials) >= spec.budget:
            break
        b0 = min(t.number for t in running) if running else len(trials)
        b_end = min(spec.budget, (b0 // batch + 1) * batch)
        params: dict[int, dict[str, float]] = {}
        with signals_blocked():
            for t in running:  # asked before an interruption (a kill mid-ask: params missing)
                params[t.number] = dict(t.params) if set(t.params) == set(dists) else \
                    _finish_ask(spec, study, t, dists)
            while len(study.get_trials(deepcopy=False)) < b_end:
                number = len(study.get_trials(deepcopy=False))
                study.sampler = make_sampler(spec, trial_seed(spec.seed, number))
                trial = study.ask(dists)
                params[trial.number] = dict(trial.params)
        todo = [t for n in sorted(params) for t in _tasks(spec, n, params[n], set(rows))]
        if todo:
            run_batch(todo, on_row)
        with signals_blocked():  # told in trial order, all of the batch or none
            for number in sorted(params):
                js = [rows[number * k + c].get("objective", math.nan) if number * k + c in rows
                      else math.nan for c in range(k)]
                value = trial_value([math.nan if v is None else v for v in js])
                if math.isfinite(value):
                    study.tell(number, value)
                else:
                    study.tell(number, state=TrialState.FAIL)
                if on_trial is not None:
                    on_trial(number, value)
    complete = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
    failed = sum(t.state == TrialState.FAIL for t in study.get_trials(deepcopy=False))
    if not complete:
        return TuneOutcome(None, math.nan, {}, spec.budget, failed)
    best = min(complete, key=lambda t: (t.value, t.number))
    outcome = TuneOutcome(best.number, float(best.value), dict(best.params), spec.budget, failed)
    if spec.held_cases:
        todo = held_out_tasks(spec, outcome.best_params, best.number, set(rows))
        if todo:
            run_batch(todo, on_row)
    return outcome

