"""The values of a study file, checked one by one, and the random draws of its runs.

Every error names the file, the key path, the value and what was expected
(:class:`~marine_pbc.errors.StudyError`); the whole file is read by
:func:`marine_pbc.studies.spec.load_study`.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

import numpy as np

from marine_pbc.errors import ScenarioError, StudyError
from marine_pbc.scenario import SCENARIOS_DIR
from marine_pbc.studies.keypath import parse_path

DISTRIBUTIONS = ("uniform", "normal", "choice")
"""The distributions of a study's ``random`` keys."""


def study_error(path: Path, key: str, value: Any, expected: str) -> StudyError:
    """``path: key: got value, expected ...`` (the scenario errors' wording)."""
    return StudyError(f"{path}: {ScenarioError(key, value, expected)}")


def seed_value(v: Any, path: Path, key: str) -> int:
    """A seed: an integer >= 0."""
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise study_error(path, key, v, "a non-negative integer")
    return v


def numbers(v: Any, path: Path, key: str) -> Any:
    """A number or a flat list of numbers, as floats."""
    def ok(x: Any) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x)

    if ok(v):
        return float(v)
    if isinstance(v, list) and v and all(ok(x) for x in v):
        return [float(x) for x in v]
    raise study_error(path, key, v, "a finite number or a non-empty list of finite numbers")


def distribution(v: Any, path: Path, key: str) -> tuple[str, Any]:
    """``(kind, argument)`` of one ``random`` key: uniform, normal or choice."""
    expected = ("a mapping with one of uniform: [lo, hi], normal: {mean, std}, "
                "choice: [values]")
    if not isinstance(v, dict) or len(v) != 1 or next(iter(v)) not in DISTRIBUTIONS:
        raise study_error(path, key, v, expected)
    kind, arg = next(iter(v.items()))
    where = f"{key}.{kind}"
    if kind == "uniform":
        if not isinstance(arg, list) or len(arg) != 2:
            raise study_error(path, where, arg, "[lo, hi]: two numbers or two equal-length lists")
        lo, hi = numbers(arg[0], path, f"{where}[0]"), numbers(arg[1], path, f"{where}[1]")
        if np.shape(lo) != np.shape(hi) or np.any(np.asarray(lo) > np.asarray(hi)):
            raise study_error(path, where, arg, "[lo, hi] of equal shape with lo <= hi")
        return kind, (lo, hi)
    if kind == "normal":
        if not isinstance(arg, dict) or set(arg) != {"mean", "std"}:
            raise study_error(path, where, arg, "a mapping {mean, std}")
        mean = numbers(arg["mean"], path, f"{where}.mean")
        std = numbers(arg["std"], path, f"{where}.std")
        if np.shape(mean) != np.shape(std) or np.any(np.asarray(std) < 0):
            raise study_error(path, where, arg, "mean and std of equal shape with std >= 0")
        return kind, (mean, std)
    if not isinstance(arg, list) or not arg:
        raise study_error(path, where, arg, "a non-empty list of values")
    return kind, arg


def key_path(key: Any, path: Path, section: str) -> str:
    """A checked key path of the ``grid`` or ``random`` section."""
    where = f"{section}.{key}"
    if not isinstance(key, str):
        raise study_error(path, where, key, "a key path such as controller.gains.K_d")
    try:
        parse_path(key, where)
    except ScenarioError as e:
        raise StudyError(f"{path}: {e}") from None
    return key


def resolve_base(base: str, study_dir: Path) -> Path | None:
    """The base scenario file: relative to the study file, else a bundled name."""
    p = Path(base)
    candidates = [p if p.is_absolute() else study_dir / p]
    if os.sep not in base and "/" not in base:
        candidates.append(SCENARIOS_DIR / (base if base.endswith((".yaml", ".yml"))
                                           else f"{base}.yaml"))
    found = next((c for c in candidates if c.is_file()), None)
    return None if found is None else found.resolve()


def is_study_data(data: Any) -> bool:
    """Whether parsed YAML data is a study rather than a scenario: a mapping with a
    top-level ``base`` key (no scenario section is called ``base``)."""
    return isinstance(data, dict) and "base" in data


def draw_values(rng: np.random.Generator, kind: str, arg: Any, n: int) -> list[Any]:
    """``n`` draws from the distribution ``(kind, arg)`` of :func:`distribution`."""
    if kind == "uniform":
        lo, hi = arg
        x = rng.uniform(np.asarray(lo, float), np.asarray(hi, float),
                        size=(n, *np.shape(lo)))
    elif kind == "normal":
        mean, std = arg
        x = rng.normal(np.asarray(mean, float), np.asarray(std, float),
                       size=(n, *np.shape(mean)))
    else:
        idx = rng.integers(len(arg), size=n)
        return [copy.deepcopy(arg[int(j)]) for j in idx]
    return x.tolist()  # plain floats (lists for vectors), as the YAML would give
