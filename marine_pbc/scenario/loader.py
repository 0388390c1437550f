"""Reading scenario YAML (safe loader, duplicate keys, line numbers in errors)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from marine_pbc.errors import ScenarioError, short_repr
from marine_pbc.scenario.config import Scenario
from marine_pbc.scenario.sections import parse_scenario

MAX_SCENARIO_BYTES = 1 << 20
"""Largest scenario file read (1 MiB; the bundled ones are ~2 KB)."""

MAX_YAML_DEPTH = 32
"""Deepest nesting of YAML collections (the schema needs 4: gains rows in a mapping in a
mapping in the document); PyYAML composes recursively, so a bound also keeps a deeply
nested file from exhausting Python's stack. The bound holds with aliases expanded too
(an alias of a deep collection placed deep), so no walk of the loaded data recurses
deeper than this."""

MAX_YAML_NODES = 100_000
"""Most YAML nodes in the document *with aliases expanded*: a scenario has a few hundred;
a "billion laughs" alias bomb of 1 KB expands to ~10⁹ and is refused before it is built."""

# ---------------------------------------------------------------------------
# YAML loading
# ---------------------------------------------------------------------------


class _Loader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate and unhashable keys, bounds the nesting depth
    (:data:`MAX_YAML_DEPTH`) and the alias-expanded size (:data:`MAX_YAML_NODES`), and
    reads ``1e-3`` as a float (YAML 1.2 style; PyYAML's YAML 1.1 rules would make it a
    string)."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise yaml.composer.ComposerError(
                    None, None, f"collections nested deeper than {MAX_YAML_DEPTH} levels",
                    self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def get_single_node(self) -> Any:
        node = super().get_single_node()
        if node is not None:
            _check_expanded_size(node)
        return node


def _check_expanded_size(root: yaml.Node) -> None:
    """Refuse a document that, with its aliases expanded, is cyclic, holds more than
    :data:`MAX_YAML_NODES` nodes or nests deeper than :data:`MAX_YAML_DEPTH` levels.

    An alias is the same node object as its anchor, so an alias inside the collection
    it names (``a: &a [*a]``) makes the node graph cyclic: its expansion is infinite,
    and PyYAML would build a self-containing list that every later walk of the data
    loops on. Sizes and depths are memoised per node object, so this costs one visit
    per distinct node however large the expansion, and it ends on a cycle: a node met
    again while its own children are still being visited (an ancestor of itself).
    """
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    open_: set[int] = set()  # the nodes whose children are being visited: the ancestors
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        key = id(node)
        if key in size:
            continue
        if isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        elif isinstance(node, yaml.MappingNode):
            children = [c for pair in node.value for c in pair]
        else:
            size[key], depth[key] = 1, 0
            continue
        if children_done:
            open_.discard(key)
            size[key] = 1 + sum(size[id(c)] for c in children)
            depth[key] = 1 + max((depth[id(c)] for c in children), default=0)
            if size[key] > MAX_YAML_NODES:
                raise yaml.composer.ComposerError(
                    None, None, f"more than {MAX_YAML_NODES:,} values once aliases are "
                    "expanded (an alias bomb?)", node.start_mark)
            if depth[key] > MAX_YAML_DEPTH:
                raise yaml.composer.ComposerError(
                    None, None, f"collections nested deeper than {MAX_YAML_DEPTH} levels "
                    "once aliases are expanded", node.start_mark)
        elif key in open_:
            raise yaml.composer.ComposerError(
                None, None, "a recursive alias: an alias inside the collection its anchor "
                "names, whose expansion never ends", node.start_mark)
        else:
            open_.add(key)
            stack.append((node, True))
            stack.extend((c, False) for c in children if id(c) not in size)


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


_SURROGATE_RE = re.compile("[\ud800-\udfff]")


def _construct_str(loader: _Loader, node: yaml.ScalarNode) -> str:
    """A string; an escaped surrogate (``"\\ud800"``) is refused: it is not a character,
    and no file name, message or output could hold it."""
    value = loader.construct_scalar(node)
    m = _SURROGATE_RE.search(value)
    if m:
        raise yaml.constructor.ConstructorError(
            None, None, f"found the surrogate code point U+{ord(m.group()):04X} (an escape "
            "that is not a character) in a string", node.start_mark)
    return value


_Loader.add_constructor("tag:yaml.org,2002:str", _construct_str)


def _construct_mapping(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    seen: dict[Any, Any] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if isinstance(key, str) and not key.isprintable():
            raise yaml.constructor.ConstructorError(
                None, None, f"found the key {short_repr(key)}, which holds a control or "
                "unprintable character (keys must be plain names)", key_node.start_mark)
        try:
            duplicate = key in seen
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, f"found a {type(key).__name__} as a mapping key (keys must be "
                "plain names)", key_node.start_mark) from None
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
    problem = _one_line(problem)
    if mark is None:
        return ScenarioError(source, "", f"valid YAML ({problem})")
    lines = text.splitlines()
    line = lines[mark.line].strip() if 0 <= mark.line < len(lines) else ""
    return ScenarioError(f"{source}:{mark.line + 1}:{mark.column + 1}", line,
                         f"valid YAML ({problem})")


def _one_line(text: str, limit: int = 200) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _load_yaml(text: str, source: str) -> Any:
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as e:
        raise _yaml_error(e, source, text) from None
    except RecursionError:  # a bound above should prevent it; never a traceback
        raise ScenarioError(source, "", f"YAML nested at most {MAX_YAML_DEPTH} levels "
                            "deep") from None


def read_scenario_data(path: str | Path) -> tuple[Any, str]:
    """Read a scenario file as plain YAML data (no validation): ``(data, text)``.

    Same reader as :func:`load_scenario` (duplicate keys, ``1e-3`` floats,
    errors with ``path:line:column``); :func:`scenario_from_data` validates
    the data, possibly after changing it (studies set values by key path).
    """
    path = Path(path)
    source = str(path)
    try:
        exists = path.is_file()
    except (OSError, ValueError):  # e.g. a name longer than NAME_MAX
        exists = False
    if not exists:
        raise ScenarioError(source, str(path), "an existing scenario file")
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_SCENARIO_BYTES + 1)
        if len(raw) > MAX_SCENARIO_BYTES:
            raise ScenarioError(source, f"{path} (over {MAX_SCENARIO_BYTES:,} bytes)",
                                f"a scenario file of at most {MAX_SCENARIO_BYTES:,} bytes")
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(source, str(path), f"a readable UTF-8 text file ({e})") from None
    if "\0" in text:
        raise ScenarioError(source, str(path), "a text file (it contains NUL characters)")
    return _load_yaml(text, source), text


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
    data = _load_yaml(text, source)
    return parse_scenario(data, base_dir=base_dir, text=text, source=source)


