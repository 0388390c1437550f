"""Study files: what varies across the runs of ``marine-pbc sweep``, and the resolved runs.

A study file (YAML)::

    name: kd_grid                   # [file stem]
    description: "..."              # [""]
    base: paper_circle              # scenario file, relative to the study file, or a
                                    # bundled scenario name
    seed: 7                         # study seed, integer >= 0 [0]
    grid:                           # key path -> list of values (cartesian product)
      controller.gains.K_d: [[0.1, 0.5, 0.1], [0.3, 0.5, 0.1]]
      simulation.duration: [10, 20]
    random:                         # n draws, each key from its distribution
      n: 50
      seed: 3                       # seed of the draws [the study seed]
      disturbances[0].value: {uniform: [[50, 100, 10], [150, 300, 30]]}
      initial.position: {normal: {mean: [3.5, 0], std: [0.1, 0.1]}}
      controller.mode: {choice: [continuous, sampled]}

Distributions: ``uniform: [lo, hi]`` and ``normal: {mean, std}`` take numbers
or equal-length lists (a vector-valued key, drawn component by component);
``choice: [...]`` picks one of the listed values with equal probability.
The draws come from ``numpy.random.default_rng(random.seed)``, key by key in
the file's order, ``n`` values per key.

Runs: grid points in ``itertools.product`` order (the last key varies
fastest) times the random draws: run ``i = g * n + r`` is grid point ``g``
with draw ``r``, so every grid point sees the same ``n`` draws (common
random numbers: the grid points are compared on the same model errors).
Without ``grid`` there is one grid point; without ``random``, ``n = 1`` and
no draws.  ``random`` with no keys gives ``n`` runs that differ only by seed.

Seeds: run ``i`` gets ``SeedSequence(study seed).spawn(N)[i]`` (a 63-bit
integer from it), which depends on ``i`` only, not on ``N``, the engine,
the worker count or the order runs finish in. It replaces the scenario's
``seed`` unless ``seed`` is itself a varied key (listed in ``grid``; in
``random`` the keys ``n`` and ``seed`` belong to the draws).

Size: a study of more than :data:`MAX_RUNS` runs is refused when it is read,
before any run is resolved. Its hash (:attr:`Study.hash`, checked by
``--resume``) covers the study's values, the base scenario's data (not their
comments) and the bytes of every model file the runs read: each run's MJCF
model with the files it includes (meshes, textures, ...) and a
``controller.model.file`` design model.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from marine_pbc.errors import MarinePbcError, ScenarioError, StudyError
from marine_pbc.scenario import Scenario, read_scenario_data, scenario_from_data
from marine_pbc.studies.keypath import set_path
from marine_pbc.studies.values import (  # noqa: F401  (DISTRIBUTIONS, resolve_base re-exported)
    DISTRIBUTIONS,
    distribution,
    draw_values,
    is_study_data,
    key_path,
    resolve_base,
    seed_value,
    study_error,
)

STUDY_KEYS = ("name", "description", "base", "seed", "grid", "random")

MAX_RUNS = 10**6
"""Most runs one study may have (grid points x random draws): a larger study is refused
when the file is read, before anything is allocated (a million rows is already a
results file of ~0.5 GB and hours of computing on a workstation)."""

HASH_CHUNK = 1 << 20
"""Bytes read at a time when hashing the runs' input files."""


@dataclass(frozen=True)
class Run:
    """One resolved run of a study."""

    index: int
    seed: int
    values: dict[str, Any]
    """The varied values of this run, by key path (plain YAML values)."""
    data: dict
    """The resolved scenario as plain YAML data (what is sent to a worker)."""
    scenario: Scenario
    """``data`` validated (:func:`~marine_pbc.scenario.scenario_from_data`)."""


@dataclass(frozen=True)
class Study:
    """A parsed study file (see the module docstring)."""

    path: Path
    name: str
    description: str
    base_path: Path
    base_data: dict
    seed: int
    grid: dict[str, list]
    random_n: int
    random_seed: int
    distributions: dict[str, tuple[str, Any]] = field(default_factory=dict)

    @property
    def keys(self) -> list[str]:
        """The varied key paths: grid keys, then random keys."""
        return [*self.grid, *self.distributions]

    @property
    def grid_points(self) -> list[dict[str, Any]]:
        keys = list(self.grid)
        return [dict(zip(keys, combo, strict=True))
                for combo in itertools.product(*(self.grid[k] for k in keys))]

    @property
    def n_draws(self) -> int:
        return self.random_n if self.random_n else 1

    @property
    def size(self) -> int:
        """Number of runs N (computed without expanding the grid)."""
        return math.prod(len(v) for v in self.grid.values()) * self.n_draws

    @functools.cached_property
    def hash(self) -> str:
        """Digest of everything that determines the runs: the study's values, the base
        scenario data and the content of every input file of the runs
        (:meth:`input_files`)."""
        h = hashlib.sha256()
        spec = {"base": self.base_data, "seed": self.seed, "grid": self.grid,
                "random": {"n": self.random_n, "seed": self.random_seed,
                           "keys": {k: list(v) for k, v in self.distributions.items()}}}
        h.update(json.dumps(spec, sort_keys=True, default=str, separators=(",", ":")).encode())
        for path in self.input_files(models_only=True):  # the YAML files: by their data
            h.update(b"\0file\0" + _file_digest(path))
        return h.hexdigest()[:32]

    def input_files(self, models_only: bool = False) -> list[Path]:
        """Every file the runs read, once each, in a fixed order: the study file and the
        base scenario (unless ``models_only``), then per distinct model of the runs the
        MJCF file and every file it includes
        (:func:`marine_pbc.io.safety.model_files`), the design model
        (``controller.model.file``) with its files, and a Python controller's module files
        (:func:`marine_pbc.control.python_entry.entry_files`)."""
        from marine_pbc.control.python_entry import entry_files
        from marine_pbc.io.safety import file_id, model_files

        seen: dict[Any, Path] = {}

        def add(p: Path) -> None:
            fid = file_id(p)
            if fid is not None and fid not in seen:
                seen[fid] = p

        if not models_only:
            add(self.path)
            add(self.base_path)
        models: dict[Path, None] = {}
        code: dict[Path, None] = {}
        for run in self.runs():
            models[run.scenario.model.path] = None
            code.update(dict.fromkeys(entry_files(run.scenario.controller)))
            design = run.scenario.controller.model
            if design is not None and design.path is not None:
                models[Path(design.path)] = None
        for m in models:
            for p in model_files(Path(m)):
                add(p)
        for p in code:
            add(p)
        return list(seen.values())

    def input_ids(self) -> dict[Any, str]:
        """The runs' inputs by file identity, with a description (as
        :func:`marine_pbc.io.safety.run_inputs` gives for one run)."""
        from marine_pbc.control.python_entry import entry_files
        from marine_pbc.io.safety import file_id, run_inputs

        inputs: dict[Any, str] = {}
        for p in (self.path, self.base_path):
            fid = file_id(p)
            if fid is not None:
                inputs.setdefault(fid, f"the study file {p}" if p == self.path
                                  else f"the base scenario {p}")
        seen: set[tuple[Path, Path | None, str | None]] = set()
        for run in self.runs():
            model = run.scenario.model.path
            design = run.scenario.controller.model
            dpath = Path(design.path) if design is not None and design.path is not None \
                else None
            key = (model, dpath, run.scenario.controller.entry)
            if key in seen:
                continue
            seen.add(key)
            code = entry_files(run.scenario.controller)
            for fid, what in run_inputs(None, Path(model), dpath, code).items():
                inputs.setdefault(fid, what)
        return inputs

    def draws(self) -> list[dict[str, Any]]:
        """The ``n`` random draws (``[{}]`` without ``random``)."""
        if not self.random_n:
            return [{}]
        rng = np.random.default_rng(self.random_seed)
        columns = {k: draw_values(rng, kind, arg, self.random_n)
                   for k, (kind, arg) in self.distributions.items()}
        return [{k: col[r] for k, col in columns.items()} for r in range(self.random_n)]

    def runs(self) -> list[Run]:
        """Every run, resolved and validated (:class:`StudyError` names the first bad one);
        resolved once, then cached."""
        cached = self.__dict__.get("_runs")
        if cached is None:
            cached = self.__dict__["_runs"] = self._resolve_runs()
        return cached

    def _resolve_runs(self) -> list[Run]:
        seeds = run_seeds(self.seed, self.size)
        draws = self.draws()
        out = []
        for g, point in enumerate(self.grid_points):
            for r, draw in enumerate(draws):
                i = g * len(draws) + r
                values = {**point, **draw}
                data, scenario = self.resolve(values, seeds[i], i)
                out.append(Run(i, seeds[i] if "seed" not in values else values["seed"],
                               values, data, scenario))
        return out

    def resolve(self, values: dict[str, Any], seed: int, index: int) -> tuple[dict, Scenario]:
        """The data and validated scenario of run ``index`` with ``values`` set."""
        data = copy.deepcopy(self.base_data)
        try:
            if "seed" not in values:
                data["seed"] = seed
            for key, value in values.items():
                set_path(data, key, value, key)
            return data, scenario_from_data(data, self.base_path)
        except MarinePbcError as e:
            shown = ", ".join(f"{k} = {_short(v)}" for k, v in values.items())
            raise StudyError(f"{self.path}: run {index} ({shown or 'base values'}): {e}") \
                from None


def scenario_text(data: dict) -> str:
    """The YAML text stored with a resolved run's scenario."""
    return yaml.dump(data, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper), sort_keys=False)


def run_seeds(study_seed: int, n: int) -> list[int]:
    """The seed of each of ``n`` runs: ``SeedSequence(study_seed).spawn(n)``, 63 bits each."""
    return [int(child.generate_state(1, np.uint64)[0] >> np.uint64(1))
            for child in np.random.SeedSequence(study_seed).spawn(n)]


def _file_digest(path: Path) -> bytes:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            while chunk := f.read(HASH_CHUNK):
                h.update(chunk)
    except OSError as e:
        raise StudyError(f"cannot read {path}, an input of the study's runs "
                         f"({e.strerror})") from None
    return h.digest()


def _short(v: Any) -> str:
    s = json.dumps(v) if not isinstance(v, str) else v
    return s if len(s) <= 60 else s[:57] + "..."


# ---------------------------------------------------------------------------
# Parsing
# ---------------------------------------------------------------------------


def is_study_file(arg: str | Path) -> bool:
    """Whether ``arg`` (a path, or a bundled study name) is a study file, told by its
    top-level ``base`` key (:func:`is_study_data`); False for anything unreadable (the
    scenario loader then reports it). For ``marine-pbc validate``."""
    from marine_pbc.io.catalog import is_file, resolve_study

    path = resolve_study(str(arg))
    if not is_file(path):
        return False
    try:
        data, _ = read_scenario_data(path)
    except ScenarioError:
        return False
    return is_study_data(data)


def describe_study(study: Study) -> str:
    """One line about a study: its name, number of runs, base and what varies."""
    varied = [*study.grid, *study.distributions]
    random = f", {study.random_n} draws" if study.random_n else ""
    return (f"study {study.name}: {study.size} runs of {study.base_path.name}{random}, "
            f"varying {', '.join(varied) if varied else 'the seed only'}")


def load_study(path: str | Path) -> Study:
    """Read and check a study file, or a bundled study named without its directory and
    ``.yaml`` (``kd_grid``); the runs are validated by :meth:`Study.runs`."""
    from marine_pbc.io.catalog import is_file, resolve_study, study_suggestion

    path = Path(resolve_study(str(path)))
    if not is_file(path):
        hint = study_suggestion(str(path))
        extra = f"; did you mean {hint!r}?" if hint else " (see marine-pbc list)"
        raise StudyError(f"{path}: got no such file, expected an existing study file or a "
                         f"bundled study name{extra}")
    try:  # the scenario reader: duplicate keys rejected, 1e-3 read as a float
        data, _ = read_scenario_data(path)
    except ScenarioError as e:
        raise StudyError(f"{e}") from None
    if not isinstance(data, dict):
        raise study_error(path, "study", data, "a mapping with base and grid and/or random")
    for k in data:
        if k not in STUDY_KEYS:
            raise study_error(path, str(k), data[k],
                              f"one of the study keys {', '.join(STUDY_KEYS)}")
    if "base" not in data or not isinstance(data["base"], str):
        raise study_error(path, "base", data.get("base"), "a scenario file (relative to the study "
                                                   "file) or a bundled scenario name")
    base_path = resolve_base(data["base"], path.resolve().parent)
    if base_path is None:
        raise study_error(path, "base", data["base"], "an existing scenario file (relative to "
                          "the study file) or a bundled scenario name")
    try:
        base_data, _ = read_scenario_data(base_path)
    except ScenarioError as e:
        raise StudyError(f"{path}: base: {e}") from None
    if not isinstance(base_data, dict):
        raise study_error(path, "base", data["base"], "a scenario file holding a mapping")
    seed = seed_value(data.get("seed", 0), path, "seed")
    name = data.get("name", path.stem)
    description = data.get("description", "") or ""
    if not isinstance(name, str) or not name.strip() or not isinstance(description, str):
        raise study_error(path, "name", name, "a non-empty string (and description a string)")

    grid: dict[str, list] = {}
    g = data.get("grid")
    if g is not None:
        if not isinstance(g, dict) or not g:
            raise study_error(path, "grid", g, "a mapping of key path -> list of values")
        for key, values in g.items():
            key = key_path(key, path, "grid")
            if not isinstance(values, list) or not values:
                raise study_error(path, f"grid.{key}", values, "a non-empty list of values")
            grid[key] = values

    n, rseed, dists = 0, seed, {}
    r = data.get("random")
    if r is not None:
        if not isinstance(r, dict) or "n" not in r:
            raise study_error(path, "random", r, "a mapping with n, seed (optional) and key paths")
        n = r["n"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise study_error(path, "random.n", n, "a positive number of draws")
        rseed = seed_value(r.get("seed", seed), path, "random.seed")
        for key, v in r.items():
            if key in ("n", "seed"):
                continue
            key = key_path(key, path, "random")
            if key in grid:
                raise study_error(path, f"random.{key}", v, "a key path not also in grid")
            dists[key] = distribution(v, path, f"random.{key}")
    if g is None and r is None:
        raise study_error(path, "grid", None, "a grid and/or a random section (what varies)")
    size = math.prod(len(v) for v in grid.values()) * (n or 1)
    if size > MAX_RUNS:
        shown = " x ".join([*(str(len(v)) for v in grid.values()), *([str(n)] if n else [])])
        raise StudyError(f"{path}: grid / random.n: {shown} = {size:.3g} runs, expected at "
                         f"most {MAX_RUNS:,} runs in one study")
    return Study(path=path, name=name, description=description.strip(), base_path=base_path,
                 base_data=base_data, seed=seed, grid=grid, random_n=n, random_seed=rseed,
                 distributions=dists)
