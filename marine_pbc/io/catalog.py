"""The bundled scenarios, studies and models, for ``marine-pbc list`` and bundled names.

Nothing here validates a file: a listing must work even when a file is broken.
"""

from __future__ import annotations

import difflib
import re
import shutil
import textwrap
from pathlib import Path

from marine_pbc.scenario.config import MODELS_DIR, SCENARIOS_DIR

STUDIES_DIR = SCENARIOS_DIR / "studies"
"""Bundled study files (``scenarios/studies/``, :func:`marine_pbc.resources.studies_dir`)."""

TUNING_DIR = SCENARIOS_DIR / "tuning"
"""Bundled tuning files of ``marine-pbc tune`` (``scenarios/tuning/``)."""

LIST_WIDTH_FALLBACK = 100
"""Line width of ``list`` when stdout is not a terminal."""

_INCLUDE_RE = re.compile(r"""<include\s+file\s*=\s*["']([^"']+)["']""")
_SENTENCE_END_RE = re.compile(r"(?<=[.!?])\s+(?=[A-Z(])")


def bundled_scenarios() -> list[Path]:
    """The bundled scenario files, sorted."""
    return sorted(SCENARIOS_DIR.glob("*.yaml")) if SCENARIOS_DIR.is_dir() else []


def is_file(path: str | Path) -> bool:
    """``Path.is_file`` that is False (not an error) for over-long or NUL-bearing paths."""
    try:
        return Path(path).is_file()
    except (OSError, ValueError):
        return False


def _exists(path: str) -> bool:
    try:
        return Path(path).exists()
    except (OSError, ValueError):
        return False


def resolve_scenario(arg: str) -> str:
    """A scenario argument as a path: a bundled scenario may be named without its
    directory and ``.yaml`` (``marine-pbc run paper_circle``)."""
    return _bundled(arg, SCENARIOS_DIR)


def bundled_studies() -> list[Path]:
    """The bundled study files (``marine-pbc sweep NAME``), sorted."""
    return sorted(STUDIES_DIR.glob("*.yaml")) if STUDIES_DIR.is_dir() else []


def _bundled(arg: str, directory: Path) -> str:
    if not _exists(arg) and "/" not in arg and "\\" not in arg and "\0" not in arg:
        bundled = directory / (arg if arg.endswith((".yaml", ".yml")) else f"{arg}.yaml")
        if is_file(bundled):
            return str(bundled)
    return arg


def resolve_study(arg: str) -> str:
    """A study argument as a path: a bundled study may be named without its directory
    and ``.yaml`` (``marine-pbc sweep kd_grid``); a file of that name in the current
    directory wins."""
    return _bundled(arg, STUDIES_DIR)


def bundled_tunings() -> list[Path]:
    """The bundled tuning files (``marine-pbc tune NAME``), sorted."""
    return sorted(TUNING_DIR.glob("*.yaml")) if TUNING_DIR.is_dir() else []


def resolve_tuning(arg: str) -> str:
    """A tuning argument as a path: a bundled tuning file may be named without its
    directory and ``.yaml`` (``marine-pbc tune paper_circle_pid``)."""
    return _bundled(arg, TUNING_DIR)


def tuning_suggestion(arg: str) -> str | None:
    """The bundled tuning name closest to a missing ``arg``, or None."""
    stem = Path(arg).name.removesuffix(".yaml").removesuffix(".yml")
    hits = difflib.get_close_matches(stem, [p.stem for p in bundled_tunings()], n=1)
    return hits[0] if hits else None


def study_suggestion(arg: str) -> str | None:
    """The bundled study name closest to a missing ``arg`` (``kd_gird`` → ``kd_grid``)."""
    stem = Path(arg).name.removesuffix(".yaml").removesuffix(".yml")
    hits = difflib.get_close_matches(stem, [p.stem for p in bundled_studies()], n=1)
    return hits[0] if hits else None


def suggestion(arg: str) -> str | None:
    """The bundled scenario name closest to a missing ``arg`` (``paper_circl`` →
    ``paper_circle``), or None."""
    stem = Path(arg).name.removesuffix(".yaml").removesuffix(".yml")
    names = [p.stem for p in bundled_scenarios()]
    hits = difflib.get_close_matches(stem, names, n=1)
    return hits[0] if hits else None


def description_line(path: Path) -> str:
    """The ``description`` of a scenario or study file (first paragraph) without validating
    it, read with the scenario loader's bounds (size, nesting, aliases)."""
    from marine_pbc.errors import ScenarioError
    from marine_pbc.scenario.loader import read_scenario_data

    try:
        data, _ = read_scenario_data(path)
    except ScenarioError:
        return "(unreadable)"
    if isinstance(data, dict) and isinstance(data.get("description"), str):
        return _first_paragraph(data["description"])
    return ""


def model_files() -> list[Path]:
    """Bundled MJCF models, without the fragments that other models include."""
    files = sorted(MODELS_DIR.glob("*.xml")) if MODELS_DIR.is_dir() else []
    included: set[str] = set()
    for p in files:
        try:
            included.update(Path(m).name for m in _INCLUDE_RE.findall(p.read_text("utf-8")))
        except (OSError, UnicodeDecodeError):
            pass
    return [p for p in files if p.name not in included]


def model_comment(path: Path) -> str:
    """The first sentence of the model's leading XML comment, if any."""
    try:
        text = path.read_text(encoding="utf-8").lstrip()
    except (OSError, UnicodeDecodeError):
        return "(unreadable)"
    if not text.startswith("<!--"):
        return ""
    body = text[4:text.find("-->")] if "-->" in text else text[4:]
    return _SENTENCE_END_RE.split(_first_paragraph(body), maxsplit=1)[0]


def _first_paragraph(text: str) -> str:
    paragraph = text.strip().split("\n\n", 1)[0] if text.strip() else ""
    return " ".join(paragraph.split())


def listing_lines(entries: list[tuple[str, str]], width: int | None = None) -> list[str]:
    """``name  text`` lines, the text wrapped at word boundaries under itself (never cut)."""
    if width is None:
        width = shutil.get_terminal_size((LIST_WIDTH_FALLBACK, 24)).columns
    name_w = max((len(name) for name, _ in entries), default=0)
    indent = " " * (2 + name_w + 2)
    lines = []
    for name, text in entries:
        head = f"  {name:<{name_w}}  "
        if not text:
            lines.append(head.rstrip())
            continue
        wrapped = textwrap.wrap(text, width=max(width - len(indent), 30),
                                break_long_words=False, break_on_hyphens=False)
        lines.append(head + wrapped[0])
        lines.extend(indent + w for w in wrapped[1:])
    return lines
