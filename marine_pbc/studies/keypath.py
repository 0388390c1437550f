"""Key paths into plain scenario data: ``controller.gains.K_d``, ``disturbances[0].value``.

A key path is a dot-separated list of mapping keys, each optionally followed
by ``[i]`` list indices (``a.b[2][0]``).  :func:`set_path` changes a copy of
the data the YAML loader returned, before the scenario is validated, so a
value set by key path is checked exactly like the same value typed in the file.
"""

from __future__ import annotations

import copy
import re
from typing import Any

from marine_pbc.errors import ScenarioError

_TOKEN_RE = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")
_INDEX_RE = re.compile(r"\[(\d+)\]")


def parse_path(path: str, where: str) -> list[str | int]:
    """The steps of ``path`` (keys as str, indices as int); ``where`` names it in errors."""
    if not isinstance(path, str) or not path:
        raise ScenarioError(where, path, "a key path such as controller.gains.K_d")
    steps: list[str | int] = []
    for part in path.split("."):
        m = _TOKEN_RE.fullmatch(part)
        if m is None:
            raise ScenarioError(where, path, "a key path of names and [index] parts, such as "
                                             "disturbances[0].value")
        steps.append(m.group(1))
        steps.extend(int(i) for i in _INDEX_RE.findall(m.group(2)))
    return steps


def set_path(data: dict, path: str, value: Any, where: str) -> None:
    """Set ``path`` to ``value`` in ``data`` (in place).

    Missing (or null) mappings on the way are created, so a key the schema
    does not know reaches the scenario validation and is rejected there by
    name; list indices must exist.
    """
    steps = parse_path(path, where)
    node: Any = data
    for i, step in enumerate(steps):
        last = i == len(steps) - 1
        shown = _shown(steps[: i + 1])
        if isinstance(step, int):
            if not isinstance(node, list):
                raise ScenarioError(where, path, f"a key path whose {_shown(steps[:i])} is a "
                                                 f"list in the base scenario")
            if step >= len(node):
                raise ScenarioError(where, path, f"an index below {len(node)} for {shown} "
                                                 f"(the base scenario has {len(node)} items)")
            if last:
                node[step] = copy.deepcopy(value)
            else:
                if node[step] is None:
                    node[step] = {}
                node = node[step]
            continue
        if not isinstance(node, dict):
            raise ScenarioError(where, path, f"a key path whose {_shown(steps[:i]) or 'top'} "
                                             f"is a mapping in the base scenario")
        if last:
            node[step] = copy.deepcopy(value)
        else:
            if node.get(step) is None:
                node[step] = {} if isinstance(steps[i + 1], str) else []
            node = node[step]


def get_path(data: Any, path: str) -> Any:
    """The value at ``path`` in ``data`` (KeyError / IndexError if absent)."""
    node = data
    for step in parse_path(path, path):
        node = node[step]
    return node


def _shown(steps: list[str | int]) -> str:
    out = ""
    for s in steps:
        out += f"[{s}]" if isinstance(s, int) else (f".{s}" if out else s)
    return out
