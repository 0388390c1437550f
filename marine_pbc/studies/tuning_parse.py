"""Reading and checking a tuning file (:func:`load_tuning`; the format:
:mod:`marine_pbc.studies.tuning`): every error names the key path."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

from marine_pbc.control.registry import CONTROLLER_TYPES, CONTROLLERS
from marine_pbc.errors import MarinePbcError, ScenarioError, StudyError
from marine_pbc.scenario import Scenario, read_scenario_data, scenario_from_data
from marine_pbc.studies.keypath import parse_path
from marine_pbc.studies.tuning_spec import (
    DEFAULT_STARTUP_TRIALS,
    DISTRIBUTIONS,
    FIXED_METRICS,
    MAX_TUNING_RUNS,
    METRIC_NAMES,
    NEGATIVE_GAINS,
    OBJECTIVE_KEYS,
    RUNSET_KEYS,
    SAMPLERS,
    TUNE_KEYS,
    Param,
    TuneSpec,
    finite,
    run_seed_list,
)
from marine_pbc.studies.values import resolve_base, seed_value, study_error

# ---------------------------------------------------------------------------
# Parsing
# ---------------------------------------------------------------------------


def is_tuning_data(data: Any) -> bool:
    """A tuning file: a mapping with top-level ``base`` and ``gains`` (a study has ``base``
    without ``gains``; no scenario has ``base``)."""
    return isinstance(data, dict) and "base" in data and "gains" in data


def is_tuning_file(arg: str | Path) -> bool:
    """Whether ``arg`` (a path, or a bundled tuning name) is a tuning file (False for
    anything unreadable); for ``marine-pbc validate``."""
    from marine_pbc.io.catalog import is_file, resolve_tuning

    path = resolve_tuning(str(arg))
    if not is_file(path):
        return False
    try:
        data, _ = read_scenario_data(path)
    except ScenarioError:
        return False
    return is_tuning_data(data)


def _mapping_of(v: Any, path: Path, key: str, expected: str) -> dict:
    if not isinstance(v, dict):
        raise study_error(path, key, v, expected)
    return v


def _runset(v: Any, path: Path, key: str, seed: int, stream: int) -> tuple[tuple, tuple]:
    d = _mapping_of(v if v is not None else {}, path, key,
                    "a mapping with seeds (a count or a list) and variations (a list)")
    for k in d:
        if k not in RUNSET_KEYS:
            raise study_error(path, f"{key}.{k}", d[k], f"one of {', '.join(RUNSET_KEYS)}")
    s = d.get("seeds", 1)
    if isinstance(s, list):
        if not s:
            raise study_error(path, f"{key}.seeds", s, "a positive count or a non-empty list "
                                                       "of seeds")
        seeds = tuple(seed_value(x, path, f"{key}.seeds[{i}]") for i, x in enumerate(s))
    elif isinstance(s, int) and not isinstance(s, bool) and 1 <= s <= MAX_TUNING_RUNS:
        seeds = tuple(run_seed_list(seed, stream, s))
    else:
        raise study_error(path, f"{key}.seeds", s, "a positive count or a non-empty list of "
                                                   "seeds")
    vs = d.get("variations", [{}])
    if not isinstance(vs, list) or not vs:
        raise study_error(path, f"{key}.variations", vs, "a non-empty list of mappings of key "
                                                         "path -> value ({} for the base)")
    variations = []
    for i, m in enumerate(vs):
        where = f"{key}.variations[{i}]"
        m = _mapping_of(m if m is not None else {}, path, where,
                        "a mapping of key path -> value ({} for the base)")
        for k in m:
            _key_path(k, path, f"{where}.{k}")
            if k.split(".")[0].split("[")[0] == "seed":
                raise study_error(path, f"{where}.{k}", m[k], f"no seed here (use {key}.seeds)")
        variations.append(dict(m))
    return tuple(variations), seeds


def _key_path(key: Any, path: Path, where: str) -> str:
    if not isinstance(key, str):
        raise study_error(path, where, key, "a key path such as simulation.duration")
    try:
        parse_path(key, where)
    except ScenarioError as e:
        raise StudyError(f"{path}: {e}") from None
    return key


def _range(v: Any, path: Path, key: str, matrix: str, kind_of: str) -> tuple[float, float, bool]:
    expected = "a mapping with one of log_uniform: [lo, hi], uniform: [lo, hi]"
    if not isinstance(v, dict) or len(v) != 1 or next(iter(v)) not in DISTRIBUTIONS:
        raise study_error(path, key, v, expected)
    kind, arg = next(iter(v.items()))
    where = f"{key}.{kind}"
    if not (isinstance(arg, list) and len(arg) == 2 and all(finite(x) for x in arg)):
        raise study_error(path, where, arg, "[lo, hi]: two finite numbers")
    lo, hi = float(arg[0]), float(arg[1])
    if not lo < hi:
        raise study_error(path, where, arg, "[lo, hi] with lo < hi (a range that is neither "
                                            "empty nor inverted)")
    semi = kind_of == "semi"
    if lo < 0 or (lo == 0 and (kind == "log_uniform" or not semi)):
        what = {"negative": f"the magnitude of a diagonal entry of {matrix} (tuned as "
                            f"{matrix} = -diag(values), so {matrix} + {matrix}ᵀ < 0 needs "
                            "values > 0)",
                "semi": f"a diagonal entry of {matrix} (positive semi-definite: values >= 0)",
                "definite": f"a diagonal entry of {matrix} (positive definite: values > 0)"}
        need = "lo > 0" if kind == "log_uniform" or not semi else "lo >= 0"
        raise study_error(path, where, arg, f"{need}: {what[kind_of]}"
                          + ("; log_uniform needs lo > 0" if kind == "log_uniform" else ""))
    return lo, hi, kind == "log_uniform"


def _params(g: Any, path: Path, kind: str, n: int) -> tuple[Param, ...]:
    entry = CONTROLLERS.get(kind)
    g = _mapping_of(g, path, "gains", "a mapping of gain parameter (e.g. K_d.0) -> range")
    if not g:
        raise study_error(path, "gains", g, "at least one gain parameter to tune")
    out: list[Param] = []
    covered: dict[tuple[str, int], str] = {}
    indices = f"0-{n - 1}" if n > 1 else "0"
    for name, v in g.items():
        key = f"gains.{name}"
        s = str(name)
        matrix, dot, idx = s.partition(".")
        expected = (f"a gain of controller.type {kind}: one of {', '.join(entry.matrices)}, "
                    f"optionally with a diagonal index .{indices} ({n} DOF)")
        if matrix not in entry.matrices or (dot and not idx.isdigit()):
            raise study_error(path, key, v, expected)
        index = int(idx) if dot else None
        if index is not None and index >= n:
            raise study_error(path, key, v, f"a diagonal index .{indices} ({n} DOF)")
        kind_of = ("negative" if matrix in NEGATIVE_GAINS.get(kind, ())
                   else "semi" if matrix in entry.semi_definite else "definite")
        lo, hi, log = _range(v, path, key, matrix, kind_of)
        for i in (range(n) if index is None else [index]):
            if (matrix, i) in covered:
                raise study_error(path, key, v, f"a parameter not overlapping "
                                                f"gains.{covered[(matrix, i)]}")
            covered[(matrix, i)] = s
        out.append(Param(s, matrix, index, lo, hi, log,
                         -1.0 if kind_of == "negative" else 1.0))
    return tuple(out)


def _fixed_diagonals(params: tuple[Param, ...], fixed: dict, bases: list[dict], kind: str,
                     n: int, path: Path) -> dict[str, list[float]]:
    """For each partly tuned matrix, its diagonal from ``controller.gains`` or the bases."""
    out: dict[str, list[float]] = {}
    for matrix in dict.fromkeys(p.matrix for p in params):
        mine = [p for p in params if p.matrix == matrix]
        if any(p.index is None for p in mine):
            continue
        tuned = {p.index for p in mine}
        if len(tuned) == n:
            continue
        source, where = fixed.get(matrix), f"controller.gains.{matrix}"
        if source is None:
            for b in bases:
                own = b.get("controller") if isinstance(b.get("controller"), dict) else {}
                if own.get("type", "ida_pbc") == kind and isinstance(own.get("gains"), dict):
                    source, where = own["gains"].get(matrix), f"the base's controller.gains." \
                                                              f"{matrix}"
                    break
        missing = min(set(range(n)) - tuned)
        if source is None:
            raise study_error(path, f"gains.{matrix}.{missing}", None,
                              f"a range for every diagonal entry of {matrix}, or its diagonal "
                              f"as controller.gains.{matrix} (entry {missing} is not tuned "
                              "and neither the tuning file nor the base scenario gives it)")
        if not (isinstance(source, list) and len(source) == n
                and all(finite(x) for x in source)):
            raise study_error(path, where, source, f"a list of {n} numbers (the diagonal of "
                                                   f"{matrix}, whose other entries are tuned)")
        out[matrix] = [float(x) for x in source]
    return out


def _objective(v: Any, path: Path) -> tuple[dict[str, float], float, float | None]:
    d = _mapping_of(v, path, "objective", "a mapping with metrics (name -> weight), "
                                          "effort_weight and effort_cap")
    for k in d:
        if k not in OBJECTIVE_KEYS:
            raise study_error(path, f"objective.{k}", d[k], f"one of {', '.join(OBJECTIVE_KEYS)}")
    m = d.get("metrics")
    if not isinstance(m, dict) or not m:
        raise study_error(path, "objective.metrics", m, "a non-empty mapping of metric name "
                                                        "-> weight, e.g. all/rms_position: 1")
    metrics = {}
    for name, w in m.items():
        if not finite(w) or w < 0:
            raise study_error(path, f"objective.metrics.{name}", w, "a weight >= 0")
        metrics[str(name)] = float(w)
    ew = d.get("effort_weight", 0.0)
    if not finite(ew) or ew < 0:
        raise study_error(path, "objective.effort_weight", ew, "a weight >= 0")
    cap = d.get("effort_cap")
    if cap is not None and (not finite(cap) or cap <= 0):
        raise study_error(path, "objective.effort_cap", cap, "a positive effort [N² s] or null")
    if not any(metrics.values()) and not ew:
        raise study_error(path, "objective.metrics", m, "at least one positive weight")
    return metrics, float(ew), None if cap is None else float(cap)


def metric_names(scenario: Scenario) -> list[str]:
    """The row metrics an objective may name for runs of ``scenario``."""
    from marine_pbc.analysis.metrics import ATTITUDE_METRICS, FORCE_NAMES, disturbance_windows

    out = list(FIXED_METRICS)
    for label, a, b in disturbance_windows(scenario):
        tag = "all" if label == "all" else f"{a:g}-{b:g}s"  # the row's window tags
        out += [f"{tag}/{m}" for m in METRIC_NAMES]
        if scenario.n == 6:  # depth, roll and pitch (attitude_metrics)
            out += [f"{tag}/{m}" for m in ATTITUDE_METRICS]
    out += [f"max_abs_tau_c/{f}" for f in FORCE_NAMES[scenario.n]]
    return out


def load_tuning(path: str | Path) -> TuneSpec:
    """Read and check a tuning file, or a bundled one named without its directory and
    ``.yaml``; every run is validated (at the middle of the ranges) before it returns."""
    from marine_pbc.io.catalog import is_file, resolve_tuning, tuning_suggestion

    path = Path(resolve_tuning(str(path)))
    if not is_file(path):
        hint = tuning_suggestion(str(path))
        extra = f"; did you mean {hint!r}?" if hint else " (see marine-pbc list)"
        raise StudyError(f"{path}: got no such file, expected an existing tuning file or a "
                         f"bundled tuning name{extra}")
    try:
        data, _ = read_scenario_data(path)
    except ScenarioError as e:
        raise StudyError(f"{e}") from None
    if not isinstance(data, dict):
        raise study_error(path, "tuning", data, "a mapping with base, controller, gains, "
                                                "objective and budget")
    for k in data:
        if k not in TUNE_KEYS:
            raise study_error(path, str(k), data[k], f"one of the tuning keys "
                                                     f"{', '.join(TUNE_KEYS)}")
    for k in ("base", "controller", "gains", "objective", "budget"):
        if k not in data:
            raise study_error(path, k, None, f"a {k} (required in a tuning file)")
    bases = data["base"] if isinstance(data["base"], list) else [data["base"]]
    base_paths, base_data = [], []
    for i, b in enumerate(bases):
        key = "base" if not isinstance(data["base"], list) else f"base[{i}]"
        found = resolve_base(b, path.resolve().parent) if isinstance(b, str) else None
        if found is None:
            raise study_error(path, key, b, "an existing scenario file (relative to the tuning "
                                            "file) or a bundled scenario name")
        try:
            bd, _ = read_scenario_data(found)
        except ScenarioError as e:
            raise StudyError(f"{path}: {key}: {e}") from None
        if not isinstance(bd, dict):
            raise study_error(path, key, b, "a scenario file holding a mapping")
        base_paths.append(found)
        base_data.append(bd)
    if not bases:
        raise study_error(path, "base", data["base"], "a scenario or a non-empty list of them")
    ctrl = _mapping_of(data["controller"], path, "controller",
                       "a mapping with the controller type (and fixed settings)")
    kind = ctrl.get("type")
    if kind not in CONTROLLER_TYPES:
        raise study_error(path, "controller.type", kind, f"one of {', '.join(CONTROLLER_TYPES)}")
    fixed = ctrl.get("gains", {})
    fixed = _mapping_of(fixed if fixed is not None else {}, path, "controller.gains",
                        "a mapping of fixed gains")
    ns = []
    for b, bp in zip(base_data, base_paths, strict=True):
        try:
            ns.append(scenario_from_data(b, bp).n)
        except MarinePbcError as e:
            raise StudyError(f"{path}: base {bp.name}: {e}") from None
    if len(set(ns)) != 1:
        raise study_error(path, "base", data["base"], "scenarios with the same number of DOF "
                                                      f"(got {', '.join(map(str, ns))})")
    n = ns[0]
    params = _params(data["gains"], path, kind, n)
    diagonals = _fixed_diagonals(params, fixed, base_data, kind, n, path)
    metrics, ew, cap = _objective(data["objective"], path)
    budget = data["budget"]
    if isinstance(budget, bool) or not isinstance(budget, int) or not 1 <= budget:
        raise study_error(path, "budget", budget, "a positive number of trials")
    seed = seed_value(data.get("seed", 0), path, "seed")
    sampler = data.get("sampler", "tpe")
    if sampler not in SAMPLERS:
        raise study_error(path, "sampler", sampler, f"one of {', '.join(SAMPLERS)}")
    st = data.get("startup_trials", DEFAULT_STARTUP_TRIALS)
    if isinstance(st, bool) or not isinstance(st, int) or st < 0:
        raise study_error(path, "startup_trials", st, "a number of trials >= 0")
    ov = data.get("overrides") or {}
    ov = _mapping_of(ov, path, "overrides", "a mapping of key path -> value")
    for k in ov:
        _key_path(k, path, f"overrides.{k}")
        if k.split(".")[0].split("[")[0] in ("seed", "controller"):
            raise study_error(path, f"overrides.{k}", ov[k], "a key path outside seed and "
                              "controller (set those in evaluate.seeds and controller)")
    variations, seeds = _runset(data.get("evaluate"), path, "evaluate", seed, 0)
    held_v, held_s = ((), ()) if data.get("held_out") is None else \
        _runset(data["held_out"], path, "held_out", seed, 1)
    name = data.get("name", path.stem)
    description = data.get("description", "") or ""
    if not isinstance(name, str) or not name.strip() or not isinstance(description, str):
        raise study_error(path, "name", name, "a non-empty string (and description a string)")
    spec = TuneSpec(path=path, name=name, description=description.strip(),
                    base_paths=tuple(base_paths), base_data=tuple(base_data),
                    controller_type=kind, controller=copy.deepcopy(ctrl), params=params,
                    fixed_diagonals=diagonals, objective=metrics, effort_weight=ew,
                    effort_cap=cap, budget=budget, seed=seed, sampler=sampler,
                    startup_trials=st, overrides=dict(ov), variations=variations,
                    seeds=seeds, held_variations=held_v, held_seeds=held_s, n=n,
                    raw=copy.deepcopy(data))
    if spec.size > MAX_TUNING_RUNS:
        raise StudyError(f"{path}: budget: {budget} trials x {len(spec.cases)} runs = "
                         f"{spec.size:.3g} runs, expected at most {MAX_TUNING_RUNS:,}")
    scenarios = spec.check_scenarios()  # every run's scenario valid before any starts
    for sc in scenarios:
        known = metric_names(sc)
        for m in metrics:
            if m not in known:
                from difflib import get_close_matches

                close = get_close_matches(m, known, n=1)
                hint = f" (did you mean {close[0]}?)" if close else ""
                examples = [k for k in known if k.startswith("all/")][1:5] + known[:1]
                raise study_error(path, f"objective.metrics.{m}", metrics[m],
                                  f"a metric of the run summary{hint}: e.g. "
                                  f"{', '.join(examples)}")
    return spec


def describe_tuning(spec: TuneSpec) -> str:
    """One line about a tuning file, for ``validate``."""
    held = f", held out on {len(spec.held_cases)} runs" if spec.held_cases else ""
    names = [p.name for p in spec.params]
    shown = ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")
    return (f"tuning {spec.name}: {spec.controller_type}, {len(spec.params)} parameters "
            f"({shown}), {spec.budget} trials x "
            f"{len(spec.cases)} runs, sampler {spec.sampler}{held}")


def tuning_description(spec: TuneSpec) -> dict[str, Any]:
    """The results file's study metadata of a tuning (``read_results`` reads it)."""
    cols = [p.column for p in spec.params]
    return {"name": spec.name, "path": str(spec.path), "base": str(spec.base_path),
            "seed": spec.seed, "grid_keys": ["phase", "trial", "case", *cols],
            "random_keys": [], "random_n": 0, "n_runs": spec.size,
            "tuning": {"controller": spec.controller_type, "params": [p.name for p in
                                                                       spec.params],
                       "ranges": {p.name: [p.low, p.high, p.log] for p in spec.params},
                       "budget": spec.budget, "sampler": spec.sampler,
                       "objective": spec.objective, "effort_weight": spec.effort_weight,
                       "effort_cap": spec.effort_cap, "cases": len(spec.cases),
                       "held_out_cases": len(spec.held_cases),
                       "bases": [p.name for p in spec.base_paths]}}

