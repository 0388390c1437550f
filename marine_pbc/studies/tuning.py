"""Tuning files and the tuning loop of ``marine-pbc tune``: every controller tuned the same way.

A tuning file (YAML; README, "Tuning")::

    name: paper_circle_pid           # [file stem]
    description: "..."               # [""]
    base: ../paper_circle.yaml       # a scenario file (relative to this file), a bundled
                                     # scenario name, or a list of them (averaged over)
    controller:                      # the controller block of every run
      type: pid                      # required: the controller to tune
      gains: {K_i: [0, 0, 0]}        # fixed gains [none]; other keys (mode, model, ...)
                                     # replace the base scenario's
    gains:                           # what is tuned: a parameter per diagonal entry
      K_p.0: {log_uniform: [1, 1000]}
      K_p.1: {log_uniform: [1, 1000]}
      K_d:   {log_uniform: [1, 1000]} # no index: every diagonal entry, one value
    objective:                       # J of one run (lower is better), averaged over runs
      metrics: {all/rms_position: 1.0, all/rms_heading: 0.5}
      effort_weight: 0.0             # [0] times effort = ∫‖τc‖² dt
      effort_cap: 1.0e6              # [none] see below
    budget: 30                       # trials, >= 1
    seed: 0                          # [0] sampler and run seeds
    sampler: tpe                     # [tpe] or cmaes
    startup_trials: 10               # [10] TPE's random trials before the model is used
    overrides: {simulation.duration: 40}   # [none] key path -> value, every run
    evaluate:                        # the runs of each trial
      seeds: 2                       # [1] a count (derived from seed) or a list of seeds
      variations: [{}]               # [[{}]] key path -> value mappings, one run set each
    held_out:                        # [none] the best gains judged on other runs
      seeds: 5
      variations:
        - {}
        - {controller.model.scale.added_mass: 1.2, controller.model.scale.damping_linear: 1.2,
           controller.model.scale.damping_quadratic: 1.2}

Parameterisation (constraints hold by construction, nothing is rejected): a parameter
``NAME.i`` is diagonal entry ``i`` of the gain matrix ``NAME`` of the controller type
(IDA-PBC: S11, S22, S33, K_I, K_d; PID: K_p, K_d, K_i; backstepping: Lambda, K_d, K_p;
PD: K_p, K_d); ``NAME`` alone sets every diagonal entry to one value. Tuned matrices are
diagonal, so K_p Λ is symmetric. For IDA-PBC's S11, S22 and S33 the parameter is the
entry's magnitude: ``S22.0: {log_uniform: [1, 100]}`` tunes S22[0][0] in [-100, -1], so
S + Sᵀ < 0 always; every other entry is the value itself, positive (K_i of PID may be 0:
``uniform: [0, hi]``). A range must be ``[lo, hi]`` with lo < hi, lo > 0 for
``log_uniform`` (and for ``uniform`` of a definite matrix). Diagonal entries of a
partly tuned matrix that are not tuned come from ``controller.gains`` (a list of n
numbers), else the base scenario's gains of the same controller type; the matrices not
tuned at all from there, else the controller's tuned defaults.

Objective of one run: ``J = Σ w_m · m + effort_weight · effort``, ``m`` the metrics of
the run summary (the columns of a sweep's results: ``all/rms_position`` [m],
``all/rms_heading`` [rad], ``<window>/max_position``, ``final/position_error``,
``effort``, ``saturated_time/any``, ...); with ``effort_cap`` C a run whose effort E
exceeds C has J multiplied by ``1 + EFFORT_CAP_SLOPE · (E/C − 1)``. A trial's value is
the mean J over its runs (bases × variations × seeds); a trial with any run that
diverged or failed is told to the sampler as failed (never the best).

Runs of trial ``t``: case ``c`` (base-major, then variation, then seed) is run index
``t · n_cases + c`` of the results file; the held-out runs follow the last trial's: first
the best gains on each held-out case, then the base scenario's own gains (or the tuned
defaults) on the same cases. Seeds: ``SeedSequence([seed, 0])`` (training) and
``SeedSequence([seed, 1])`` (held out) spawned, 63 bits each, when given as a count.

Determinism: trials are asked in batches of ``batch`` (the worker count); before each
trial is asked the sampler is re-created with a seed derived from ``(seed, trial
number)``, the batch's runs go to the engine together, and the values are told in trial
order once the whole batch is back, so the trials depend on the file, the seed and the
batch size only (not on which run finishes first), and a resumed tuning
(the Optuna journal beside the results) asks the same trials as an uninterrupted one.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from marine_pbc.control.registry import CONTROLLER_TYPES, CONTROLLERS
from marine_pbc.errors import MarinePbcError, ScenarioError, StudyError
from marine_pbc.scenario import Scenario, read_scenario_data, scenario_from_data
from marine_pbc.studies.keypath import parse_path, set_path
from marine_pbc.studies.values import resolve_base, seed_value, study_error

TUNE_KEYS = ("name", "description", "base", "controller", "gains", "objective", "budget",
             "seed", "sampler", "startup_trials", "overrides", "evaluate", "held_out")
"""The top-level keys of a tuning file; its top-level ``gains`` tells it from a study."""

SAMPLERS = ("tpe", "cmaes")
DISTRIBUTIONS = ("log_uniform", "uniform")
OBJECTIVE_KEYS = ("metrics", "effort_weight", "effort_cap")
RUNSET_KEYS = ("seeds", "variations")

NEGATIVE_GAINS = {"ida_pbc": ("S11", "S22", "S33")}
"""Gain matrices whose tuned parameters are magnitudes (entry = −value): the conditions
S + Sᵀ < 0 of the paper hold for any positive value."""

EFFORT_CAP_SLOPE = 10.0
"""Penalty slope above ``effort_cap``: J × (1 + 10 (E/C − 1)), so 10 % over the cap
doubles J; continuous at the cap, so the sampler sees a gradient back under it."""

DEFAULT_STARTUP_TRIALS = 10
"""TPE's random trials before its model is used (Optuna's default)."""

MAX_TUNING_RUNS = 10**6
"""Most runs one tuning may ask for (trials × runs per trial + held-out runs), as sweeps."""

METRIC_NAMES = ("samples", "rms_position", "max_position", "rms_heading", "max_heading")
FIXED_METRICS = ("effort", "saturated_time/any", "final/position_error",
                 "final/heading_error", "samples", "duration")

PARAM_PREFIX = "gains."
"""Results columns of the parameters: ``gains.K_p.0`` (the tuning file's key path)."""

PHASES = ("tune", "held_out", "held_out_base")
"""``phase`` column: a trial's run, the best gains on a held-out case, the base gains
(the scenario's own or the tuned defaults) on the same held-out case."""


@dataclass(frozen=True)
class Param:
    """One tuned parameter: ``matrix``, its diagonal ``index`` (None: every entry)."""

    name: str
    matrix: str
    index: int | None
    low: float
    high: float
    log: bool
    sign: float

    @property
    def column(self) -> str:
        return PARAM_PREFIX + self.name


@dataclass(frozen=True)
class Case:
    """One run of each trial (or of the held-out evaluation)."""

    base: int
    variation: int
    seed: int


@dataclass(frozen=True)
class TuneSpec:
    """A parsed tuning file (see the module docstring)."""

    path: Path
    name: str
    description: str
    base_paths: tuple[Path, ...]
    base_data: tuple[dict, ...]
    controller_type: str
    controller: dict
    params: tuple[Param, ...]
    fixed_diagonals: dict[str, list[float]]
    objective: dict[str, float]
    effort_weight: float
    effort_cap: float | None
    budget: int
    seed: int
    sampler: str
    startup_trials: int
    overrides: dict[str, Any]
    variations: tuple[dict, ...]
    seeds: tuple[int, ...]
    held_variations: tuple[dict, ...] = ()
    held_seeds: tuple[int, ...] = ()
    n: int = 0
    raw: dict = field(default_factory=dict)

    # -- what a ResultsWriter needs of a "study" (studies.results.study_description)
    @property
    def base_path(self) -> Path:
        return self.base_paths[0]

    grid: dict = field(default_factory=dict)
    distributions: dict = field(default_factory=dict)
    random_n: int = 0

    @property
    def cases(self) -> list[Case]:
        return [Case(b, v, s) for b in range(len(self.base_paths))
                for v in range(len(self.variations)) for s in self.seeds]

    @property
    def held_cases(self) -> list[Case]:
        return [Case(b, v, s) for b in range(len(self.base_paths))
                for v in range(len(self.held_variations)) for s in self.held_seeds]

    @property
    def size(self) -> int:
        """Every run: the trials' and the held-out ones (best and base gains)."""
        return self.budget * len(self.cases) + 2 * len(self.held_cases)

    @functools.cached_property
    def hash(self) -> str:
        """Digest of the tuning file's values, the base scenarios' data and every model
        file the runs read (``--resume`` refuses another)."""
        from marine_pbc.studies.spec import _file_digest

        h = hashlib.sha256()
        h.update(json.dumps({"tune": self.raw, "bases": list(self.base_data)}, sort_keys=True,
                            default=str, separators=(",", ":")).encode())
        for p in self.model_paths():
            h.update(b"\0file\0" + _file_digest(p))
        return h.hexdigest()[:32]

    def model_paths(self) -> list[Path]:
        from marine_pbc.io.safety import model_files

        seen: dict[Path, None] = {}
        for sc in self.check_scenarios():
            paths = [Path(sc.model.path)]
            design = sc.controller.model
            if design is not None and design.path is not None:
                paths.append(Path(design.path))
            for m in paths:
                for p in model_files(m):
                    seen.setdefault(p, None)
        return list(seen)

    def input_ids(self) -> dict[Any, str]:
        """Every input of the tuning by file identity: the tuning file, the base scenarios,
        their models and design models (never an output)."""
        from marine_pbc.io.safety import file_id, scenario_inputs

        inputs: dict[Any, str] = {}
        if (fid := file_id(self.path)) is not None:
            inputs[fid] = f"the tuning file {self.path}"
        for p in self.base_paths:
            if (fid := file_id(p)) is not None:
                inputs.setdefault(fid, f"the base scenario {p}")
        for sc in self.check_scenarios():
            for fid, what in scenario_inputs(sc).items():
                inputs.setdefault(fid, what)
        return inputs

    # -- the runs
    def gains_of(self, values: dict[str, float]) -> dict[str, Any]:
        """``controller.gains`` of the runs with the parameter ``values`` (by name)."""
        gains = copy.deepcopy(self.controller.get("gains", {}))
        diag = {m: list(v) for m, v in self.fixed_diagonals.items()}
        for p in self.params:
            x = p.sign * float(values[p.name])
            d = diag.setdefault(p.matrix, [math.nan] * self.n)
            if p.index is None:
                d[:] = [x] * self.n
            else:
                d[p.index] = x
        gains.update(diag)
        return gains

    def controller_block(self, values: dict[str, float] | None) -> dict[str, Any]:
        """The ``controller:`` mapping of a run (``values`` None: without tuned gains)."""
        block = copy.deepcopy(self.controller)
        if values is not None:
            block["gains"] = self.gains_of(values)
        return block

    def run_data(self, case: Case, values: dict[str, float] | None, variations=None,
                 *, base_gains: bool = False) -> dict:
        """The scenario data of one run: the base scenario, the controller block (or, with
        ``base_gains``, the base's own controller of the tuned type: its gains or the
        tuned defaults), the overrides, the case's variation and seed."""
        variations = self.variations if variations is None else variations
        data = copy.deepcopy(self.base_data[case.base])
        own = data.get("controller") if isinstance(data.get("controller"), dict) else {}
        ctrl = {k: v for k, v in own.items() if k not in ("type", "gains")}
        gains = copy.deepcopy(own.get("gains") or {}) \
            if own.get("type", "ida_pbc") == self.controller_type else {}
        ctrl.update(copy.deepcopy({k: v for k, v in self.controller.items() if k != "gains"}))
        if not base_gains:
            gains.update(self.controller_block(values).get("gains", {}))
        ctrl["gains"] = gains
        ctrl["type"] = self.controller_type
        data["controller"] = ctrl
        for key, value in self.overrides.items():
            set_path(data, key, value, f"overrides.{key}")
        for key, value in variations[case.variation].items():
            set_path(data, key, value, key)
        data["seed"] = case.seed
        return data

    def midpoint(self) -> dict[str, float]:
        """Parameter values in the middle of their ranges (geometric for log ranges)."""
        return {p.name: math.sqrt(p.low * p.high) if p.log else 0.5 * (p.low + p.high)
                for p in self.params}

    def check_scenarios(self) -> list[Scenario]:
        """One validated scenario per distinct (base, variation) of the trials and the
        held-out runs, at the parameters' midpoint (cached)."""
        cached = self.__dict__.get("_checked")
        if cached is None:
            cached = self.__dict__["_checked"] = self._check()
        return cached

    def _check(self) -> list[Scenario]:
        out = []
        mid = self.midpoint()
        for section, variations in (("evaluate", self.variations),
                                    ("held_out", self.held_variations)):
            for b in range(len(self.base_paths)):
                for v in range(len(variations)):
                    where = (f"{section}.variations[{v}]" if variations[v] else
                             "controller" if section == "evaluate" else None)
                    if where is None:
                        continue
                    try:
                        data = self.run_data(Case(b, v, 0), mid, variations)
                        out.append(scenario_from_data(data, self.base_paths[b]))
                    except MarinePbcError as e:
                        raise StudyError(f"{self.path}: {where} (base "
                                         f"{self.base_paths[b].name}): {e}") from None
        return out


def run_seed_list(seed: int, stream: int, n: int) -> list[int]:
    """``n`` 63-bit seeds from ``SeedSequence([seed, stream])``."""
    return [int(c.generate_state(1, np.uint64)[0] >> np.uint64(1))
            for c in np.random.SeedSequence([seed, stream]).spawn(n)]


def trial_seed(seed: int, number: int) -> int:
    """The sampler's seed before trial ``number`` is asked (32 bits, as Optuna takes)."""
    return int(np.random.SeedSequence([seed, 2, number]).generate_state(1, np.uint32)[0])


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


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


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
    if not (isinstance(arg, list) and len(arg) == 2 and all(_finite(x) for x in arg)):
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
                and all(_finite(x) for x in source)):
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
        if not _finite(w) or w < 0:
            raise study_error(path, f"objective.metrics.{name}", w, "a weight >= 0")
        metrics[str(name)] = float(w)
    ew = d.get("effort_weight", 0.0)
    if not _finite(ew) or ew < 0:
        raise study_error(path, "objective.effort_weight", ew, "a weight >= 0")
    cap = d.get("effort_cap")
    if cap is not None and (not _finite(cap) or cap <= 0):
        raise study_error(path, "objective.effort_cap", cap, "a positive effort [N² s] or null")
    if not any(metrics.values()) and not ew:
        raise study_error(path, "objective.metrics", m, "at least one positive weight")
    return metrics, float(ew), None if cap is None else float(cap)


def metric_names(scenario: Scenario) -> list[str]:
    """The row metrics an objective may name for runs of ``scenario``."""
    from marine_pbc.analysis.metrics import FORCE_NAMES, _window_tag, disturbance_windows

    out = list(FIXED_METRICS)
    for label, a, b in disturbance_windows(scenario):
        tag = _window_tag(label, a, b)
        out += [f"{tag}/{m}" for m in METRIC_NAMES]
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


# ---------------------------------------------------------------------------
# Objective
# ---------------------------------------------------------------------------


def run_objective(spec: TuneSpec, row: dict[str, Any]) -> float:
    """J of one run's row (NaN if it did not finish; see the module docstring)."""
    if row.get("status") != "ok":
        return math.nan
    j = sum(w * float(row[m]) for m, w in spec.objective.items() if w)
    effort = float(row.get("effort", math.nan))
    j += spec.effort_weight * effort if spec.effort_weight else 0.0
    if spec.effort_cap is not None and effort > spec.effort_cap:
        j *= 1.0 + EFFORT_CAP_SLOPE * (effort / spec.effort_cap - 1.0)
    return float(j)


def trial_value(values: list[float]) -> float:
    """A trial's value: the mean J of its runs, NaN if any run failed."""
    if not values or any(not math.isfinite(v) for v in values):
        return math.nan
    return float(np.mean(values))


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
                          and all(_finite(x) for x in v) else v) for k, v in used.items()}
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
