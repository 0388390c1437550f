"""Value checkers shared by the section parsers: each raises ScenarioError with the key path."""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable
from typing import Any

from marine_pbc.errors import ScenarioError

# ---------------------------------------------------------------------------
# Value checkers
# ---------------------------------------------------------------------------


class _MissingType:
    def __repr__(self) -> str:
        return "nothing (key missing)"


_MISSING: Any = _MissingType()


def _key(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _type_name(value: Any) -> str:
    return type(value).__name__


def _mapping(value: Any, path: str, what: str = "a mapping") -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(path, value, what)
    for k in value:
        if not isinstance(k, str):
            raise ScenarioError(_key(path, str(k)), k, "a string key")
    return value


def _check_keys(d: dict, path: str, allowed: Iterable[str]) -> None:
    allowed = list(allowed)
    for k in d:
        if k not in allowed:
            hint = difflib.get_close_matches(k, allowed, n=1)
            extra = f"; did you mean {hint[0]!r}?" if hint else ""
            raise ScenarioError(
                _key(path, k), d[k],
                f"one of the known keys {', '.join(sorted(allowed))} ({k!r} is unknown{extra})")


def _required(d: dict, key: str, path: str, expected: str) -> Any:
    if key not in d:
        raise ScenarioError(_key(path, key), _MISSING, expected)
    return d[key]


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(v: Any, path: str, *, positive: bool = False, nonnegative: bool = False,
            what: str | None = None) -> float:
    """A finite real number (bool is not a number)."""
    if what is None:
        what = ("a positive number" if positive else
                "a non-negative number" if nonnegative else "a finite number")
    if not _is_number(v):
        raise ScenarioError(path, v, what)
    try:
        x = float(v)
    except OverflowError:  # an integer beyond the doubles (a 400-digit YAML literal)
        raise ScenarioError(path, v, what if "finite" in what else what + " (finite)") from None
    if not math.isfinite(x):
        raise ScenarioError(path, v, what if "finite" in what else what + " (finite)")
    if (positive and x <= 0) or (nonnegative and x < 0):
        raise ScenarioError(path, v, what)
    return x


def _integer(v: Any, path: str, what: str = "an integer") -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ScenarioError(path, v, what)
    return int(v)


def _string(v: Any, path: str, what: str = "a string") -> str:
    if not isinstance(v, str):
        raise ScenarioError(path, v, what)
    return v


def _choice(v: Any, path: str, choices: Iterable[str]) -> str:
    choices = tuple(choices)
    if not isinstance(v, str) or v not in choices:
        raise ScenarioError(path, v, "one of " + ", ".join(choices))
    return v


def _vector(v: Any, path: str, length: int, what: str) -> tuple[float, ...]:
    """A list of ``length`` finite numbers."""
    expected = f"a list of {_count(length, 'number')} ({what})"
    if not isinstance(v, list) or len(v) != length:
        raise ScenarioError(path, v, expected)
    return tuple(_number(x, f"{path}[{i}]") for i, x in enumerate(v))


def _count(k: int, noun: str) -> str:
    return f"{k} {noun}" if k == 1 else f"{k} {noun}s"


def _window(d: dict, path: str) -> tuple[float, float]:
    start = _number(d.get("start", 0.0), _key(path, "start"), nonnegative=True,
                    what="a non-negative time [s]")
    end_v = d.get("end")
    if end_v is None:
        return start, math.inf
    end = _number(end_v, _key(path, "end"), what="a time [s] after start, or null (forever)")
    if end <= start:
        raise ScenarioError(_key(path, "end"), end_v, f"a time after start = {start:g} s")
    return start, end


