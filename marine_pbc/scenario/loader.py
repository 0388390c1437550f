"""Reading scenario YAML (safe loader, duplicate keys, line numbers in errors)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from ..errors import ScenarioError
from .config import Scenario
from .sections import parse_scenario

# ---------------------------------------------------------------------------
# YAML loading
# ---------------------------------------------------------------------------


class _Loader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys and reads ``1e-3`` as a float
    (YAML 1.2 style; PyYAML's YAML 1.1 rules would make it a string)."""


_FLOAT_RE = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+][0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_RE, list("-+0123456789."))


def _construct_mapping(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    seen: dict[Any, Any] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            duplicate = key in seen
        except TypeError:  # unhashable key; construct_mapping reports it
            duplicate = False
        if duplicate:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, f"found duplicate key {key!r}", mark)
        seen[key] = None
    return loader.construct_mapping(node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _yaml_error(err: yaml.YAMLError, source: str, text: str) -> ScenarioError:
    mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
    problem = getattr(err, "problem", None) or str(err)
    if mark is None:
        return ScenarioError(source, "", f"valid YAML ({problem})")
    lines = text.splitlines()
    line = lines[mark.line].strip() if 0 <= mark.line < len(lines) else ""
    return ScenarioError(f"{source}:{mark.line + 1}:{mark.column + 1}", line,
                         f"valid YAML ({problem})")


def read_scenario_data(path: str | Path) -> tuple[Any, str]:
    """Read a scenario file as plain YAML data (no validation): ``(data, text)``.

    Same reader as :func:`load_scenario` (duplicate keys, ``1e-3`` floats,
    errors with ``path:line:column``); :func:`scenario_from_data` validates
    the data, possibly after changing it (studies set values by key path).
    """
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise ScenarioError(source, str(path), "an existing scenario file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(source, str(path), f"a readable UTF-8 text file ({e})") from None
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as e:
        raise _yaml_error(e, source, text) from None
    return data, text


def scenario_from_data(data: Any, path: str | Path, text: str = "") -> Scenario:
    """Validate scenario data read from (or derived from) the file ``path``.

    Model paths are relative to the file's directory and the default name is
    its stem, exactly as for :func:`load_scenario`; ``text`` is stored as the
    scenario's text.
    """
    path = Path(path)
    return parse_scenario(data, base_dir=path.resolve().parent, text=text, source=str(path),
                          source_path=path.resolve())


def load_scenario(path: str | Path) -> Scenario:
    """Read, parse and validate a scenario file.

    Raises :class:`ScenarioError`; for problems with the file as a whole
    (missing, unreadable, YAML syntax, empty, not a mapping) the key path is
    the file path (``path:line:column`` for syntax errors).
    """
    data, text = read_scenario_data(path)
    return scenario_from_data(data, path, text)


def parse_scenario_text(text: str, *, base_dir: str | Path, source: str = "<string>") -> Scenario:
    """Parse scenario YAML given as a string (model paths relative to base_dir)."""
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as e:
        raise _yaml_error(e, source, text) from None
    return parse_scenario(data, base_dir=base_dir, text=text, source=source)


