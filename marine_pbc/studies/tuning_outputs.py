"""What a tuning leaves: the best gains file, the held-out table, the trials summary,
and (from a results file) the history and parameter importances."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from marine_pbc.studies.tuning_loop import TuneOutcome, optuna_module
from marine_pbc.studies.tuning_spec import (
    PARAM_PREFIX,
    TuneSpec,
    finite,
    run_objective,
    trial_value,
)

# ---------------------------------------------------------------------------
# Outputs
# ---------------------------------------------------------------------------


def best_yaml(spec: TuneSpec, outcome: TuneOutcome) -> str:
    """The best gains as a YAML file holding one ``controller:`` block (type, the tuning
    file's controller settings and every gain the runs of the first base used), in the
    scenario format: ``compare --tuned FILE`` reads it, and it can replace a scenario's
    ``controller:`` block. What it came from is in its leading comments."""
    import yaml

    block = spec.controller_block(outcome.best_params)
    used = spec.run_data(spec.cases[0], outcome.best_params)["controller"].get("gains", {})
    block["gains"] = {k: ([float(f"{x:.6g}") for x in v] if isinstance(v, list)
                          and all(finite(x) for x in v) else v) for k, v in used.items()}
    params = ", ".join(f"{k} = {v:.6g}" for k, v in outcome.best_params.items())
    head = (f"# marine-pbc tune {spec.path.name} ({spec.name}): best of {outcome.n_trials} "
            f"trials, trial {outcome.best_number}, objective {outcome.best_value:.6g}\n"
            f"# seed {spec.seed}, sampler {spec.sampler}; tuned on "
            f"{', '.join(p.name for p in spec.base_paths)}, {len(spec.cases)} runs per trial\n"
            f"# parameters: {params}\n")
    return head + yaml.safe_dump({"controller": block}, sort_keys=False,
                                 default_flow_style=None)


HELD_OUT_Z95 = 1.959963984540054
"""z of a two-sided 95 % normal interval: mean ± z·s/√N over the held-out runs."""


def held_out_table(spec: TuneSpec, rows: dict[int, dict[str, Any]]) -> str:
    """Mean and 95 % interval (normal, over the held-out runs) of each objective metric,
    effort and J, for the tuned gains and the base gains."""
    if not spec.held_cases:
        return ""
    first = spec.budget * len(spec.cases)
    h = len(spec.held_cases)
    cols = [*spec.objective, "effort"]
    lines = [f"held-out evaluation of {spec.name} ({spec.controller_type}): {h} runs "
             f"({len(spec.held_variations)} variations x {len(spec.held_seeds)} seeds"
             f"{' x ' + str(len(spec.base_paths)) + ' bases' if len(spec.base_paths) > 1 else ''}"
             "), mean ± 95 % interval",
             f"{'gains':14s} " + " ".join(f"{c:>26s}" for c in [*cols, "J"]) + "  failed"]
    for label, offset in (("tuned", 0), ("base", h)):
        rs = [rows.get(first + offset + c) for c in range(h)]
        ok = [r for r in rs if r is not None and r.get("status") == "ok"]
        cells = []
        for c in [*cols, "J"]:
            x = np.array([run_objective(spec, r) if c == "J" else float(r[c]) for r in ok])
            if x.size == 0:
                cells.append("-")
                continue
            half = HELD_OUT_Z95 * x.std(ddof=1) / math.sqrt(x.size) if x.size > 1 else math.nan
            cells.append(f"{x.mean():.4g} ± {half:.2g}")
        lines.append(f"{label:14s} " + " ".join(f"{c:>26s}" for c in cells)
                     + f"  {len(rs) - len(ok)}")
    return "\n".join(lines)


def history(rows: list[dict[str, Any]], meta: dict[str, Any]) -> list[tuple[int, float, dict]]:
    """``(trial, value, params)`` per trial from a tuning's results rows (value: the mean
    objective of its runs, NaN if any failed or is missing), in trial order."""
    tuning = meta.get("tuning", {})
    k = int(tuning.get("cases", 1)) or 1
    by_trial: dict[int, list[dict[str, Any]]] = {}
    for r in rows:
        if r.get("phase") == "tune" and isinstance(r.get("trial"), int):
            by_trial.setdefault(r["trial"], []).append(r)
    out = []
    for t in sorted(by_trial):
        rs = by_trial[t]
        js = [r.get("objective") for r in rs]
        value = trial_value([math.nan if j is None else float(j) for j in js]) \
            if len(rs) == k else math.nan
        params = {name: rs[0].get(PARAM_PREFIX + name) for name in tuning.get("params", [])}
        out.append((t, value, params))
    return out


def tuning_summary(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    """What ``marine-pbc report`` prints for a tuning's results: trials, the best one,
    and the held-out means (tuned against base gains)."""
    tuning = meta.get("tuning", {})
    hist = history(rows, meta)
    ok = [(t, v, p) for t, v, p in hist if math.isfinite(v)]
    lines = [f"tuning {meta.get('name', '')}: {tuning.get('controller', '?')}, {len(hist)} of "
             f"{tuning.get('budget', '?')} trials, {len(hist) - len(ok)} failed, sampler "
             f"{tuning.get('sampler', '?')}, objective "
             + " + ".join(f"{w:g}·{m}" for m, w in tuning.get("objective", {}).items())
             + (f" + {tuning['effort_weight']:g}·effort" if tuning.get("effort_weight") else "")]
    if ok:
        t, v, p = min(ok, key=lambda x: (x[1], x[0]))
        lines.append(f"best: trial {t}, objective {v:.6g} ("
                     + ", ".join(f"{k} = {x:.4g}" for k, x in p.items() if x is not None) + ")")
    for phase, label in (("held_out", "held out, tuned gains"),
                         ("held_out_base", "held out, base gains")):
        rs = [r for r in rows if r.get("phase") == phase]
        good = [r for r in rs if r.get("status") == "ok"]
        if rs:
            parts = [f"{m} {np.mean([float(r[m]) for r in good]):.4g}"
                     for m in tuning.get("objective", {}) if good]
            lines.append(f"{label}: {len(good)} of {len(rs)} runs ok"
                         + (f", mean {', '.join(parts)}" if parts else ""))
    return "\n".join(lines)


def param_importances(rows: list[dict[str, Any]], meta: dict[str, Any]) -> dict[str, float]:
    """Optuna's PED-ANOVA importances of the parameters over the finished trials (how
    differently each parameter is distributed in the best 10 % of trials than in all;
    deterministic, and unlike fANOVA it needs no scikit-learn); empty with fewer than two
    finished trials."""
    optuna = optuna_module()
    tuning = meta.get("tuning", {})
    ranges = tuning.get("ranges", {})
    dists = {n: optuna.distributions.FloatDistribution(lo, hi, log=bool(log))
             for n, (lo, hi, log) in ranges.items()}
    ok = [(t, v, p) for t, v, p in history(rows, meta) if math.isfinite(v)
          and all(p.get(n) is not None for n in dists)]
    if len(ok) < 2 or not dists:
        return {}
    study = optuna.create_study(direction="minimize")
    for _, v, p in ok:
        study.add_trial(optuna.trial.create_trial(params={n: float(p[n]) for n in dists},
                                                  distributions=dists, value=v))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ExperimentalWarning
        evaluator = optuna.importance.PedAnovaImportanceEvaluator()
    try:
        return dict(optuna.importance.get_param_importances(study, evaluator=evaluator))
    except (RuntimeError, ValueError, ZeroDivisionError):  # e.g. every trial the same value
        return {}


def trials_table(spec: TuneSpec, study) -> str:
    """A short summary of the trials: count, failures, best trial and its gains."""
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    failed = sum(t.state == TrialState.FAIL for t in trials)
    lines = [f"tune {spec.name}: {spec.controller_type}, {len(trials)} trials x "
             f"{len(spec.cases)} runs, {failed} failed, sampler {spec.sampler}"]
    if complete:
        best = min(complete, key=lambda t: (t.value, t.number))
        shown = ", ".join(f"{k} = {v:.4g}" for k, v in best.params.items())
        lines.append(f"best: trial {best.number}, objective {best.value:.6g} ({shown})")
    return "\n".join(lines)
