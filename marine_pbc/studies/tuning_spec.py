"""Tuning files, parsed: :class:`TuneSpec`, its parameters and runs, and the objective
(the format: :mod:`marine_pbc.studies.tuning`)."""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from marine_pbc.errors import MarinePbcError, StudyError
from marine_pbc.scenario import Scenario, scenario_from_data
from marine_pbc.studies.keypath import set_path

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
        h = hashlib.sha256()
        h.update(json.dumps({"tune": self.raw, "bases": list(self.base_data)}, sort_keys=True,
                            default=str, separators=(",", ":")).encode())
        for p in self.model_paths():
            h.update(b"\0file\0" + file_digest(p))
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


def finite(v: Any) -> bool:
    """A real finite number (not a bool)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


HASH_CHUNK = 1 << 20
"""Bytes read at a time when hashing the runs' model files."""


def file_digest(path: Path) -> bytes:
    """SHA-256 of a model file of the runs (:class:`StudyError` if it cannot be read)."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            while chunk := f.read(HASH_CHUNK):
                h.update(chunk)
    except OSError as e:
        raise StudyError(f"cannot read {path}, an input of the tuning's runs "
                         f"({e.strerror})") from None
    return h.digest()


def run_seed_list(seed: int, stream: int, n: int) -> list[int]:
    """``n`` 63-bit seeds from ``SeedSequence([seed, stream])``."""
    return [int(c.generate_state(1, np.uint64)[0] >> np.uint64(1))
            for c in np.random.SeedSequence([seed, stream]).spawn(n)]


def trial_seed(seed: int, number: int) -> int:
    """The sampler's seed before trial ``number`` is asked (32 bits, as Optuna takes)."""
    return int(np.random.SeedSequence([seed, 2, number]).generate_state(1, np.uint32)[0])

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

