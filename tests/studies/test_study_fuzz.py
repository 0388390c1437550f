"""Fuzzing the study parser with Hypothesis: generated study documents, mutations of the
bundled studies and arbitrary text give a study or a :class:`StudyError` (exit 2, one
line), never another exception, in bounded time, and nothing is written."""

from __future__ import annotations

import copy
import time
from pathlib import Path

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from marine_pbc.errors import MarinePbcError  # noqa: E402
from marine_pbc.io.catalog import bundled_studies  # noqa: E402
from marine_pbc.scenario import SCENARIOS_DIR  # noqa: E402
from marine_pbc.studies import load_study  # noqa: E402

EXAMPLE_TIME_S = 10.0
"""Longest wall time of one example (reading and, for up to MAX_RESOLVED runs,
resolving and validating every run; ~10 ms per run on a loaded machine)."""

MAX_RESOLVED = 12
"""Runs resolved per example: a valid study with more is only read (its size is known
without resolving), so that the time per example stays bounded."""

EXAMPLES = 40
"""Examples per property: enough to reach each section's checks, cheap enough for the suite."""

FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

FIELD_EXAMPLES = 10
"""Examples per broken part of a generated study (every part is tried)."""

FIELD_FUZZ = settings(max_examples=FIELD_EXAMPLES, deadline=None, derandomize=True,
                      database=None, suppress_health_check=[HealthCheck.too_slow])

KEY_PATHS = ["controller.gains.K_d", "controller.gains.K_I", "simulation.duration",
             "simulation.dt", "initial.position", "initial.velocity", "seed",
             "disturbances[0].value", "allocation.mode", "controller.mode", "noise.position",
             "controller", "model.file", "controller.model.file", "nope.x", "a[9]", "", "1a"]

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)),
    max_leaves=12)
distributions = st.one_of(
    st.fixed_dictionaries({"uniform": st.lists(values, max_size=3)}),
    st.fixed_dictionaries({"normal": st.fixed_dictionaries({"mean": values, "std": values})}),
    st.fixed_dictionaries({"choice": st.lists(values, max_size=3)}), values)
GOOD_GRID = {"controller.gains.K_d": [[0.3, 0.5, 0.1], [0.6, 1.0, 0.2]],
             "simulation.duration": [1, 2]}
GOOD_RANDOM = {"n": 2, "seed": 1,
               "initial.position": {"normal": {"mean": [3.5, 0.0], "std": [0.1, 0.1]}}}
FIELDS = ["name", "description", "seed", "base", "grid", "random", "extra_key",
          "grid.key", "grid.values", "random.n", "random.seed", "random.key",
          "random.distribution", "random.uniform", "random.normal", "random.choice"]
"""What one example breaks: a top-level key, or one part of the grid or random section."""


@st.composite
def studies(draw, field: str):
    """A valid study (paper_circle, a grid and/or random section) with one part replaced
    by a generated value, so that each example reaches the check of the part it breaks."""
    doc = {"name": "fuzz", "base": "paper_circle", "seed": 3}
    sections = draw(st.sampled_from(["grid", "random", "both"]))
    if sections in ("grid", "both"):
        doc["grid"] = copy.deepcopy(GOOD_GRID)
    if sections in ("random", "both"):
        doc["random"] = copy.deepcopy(GOOD_RANDOM)
    value = draw(values)
    section, _, part = field.partition(".")
    target = doc.setdefault(section, {}) if part else doc
    if not part:
        doc[field] = value
    elif part == "key":
        target[draw(st.sampled_from(KEY_PATHS))] = draw(
            st.lists(values, max_size=3) if section == "grid" else distributions)
    elif part == "values":
        target[draw(st.sampled_from(KEY_PATHS))] = value
    elif part in ("n", "seed"):
        target[part] = value
    elif part == "distribution":
        target["initial.velocity"] = draw(distributions)
    else:
        target["initial.velocity"] = {part: value}
    return doc


def check(path: Path, tmp_path: Path) -> None:
    before = sorted(tmp_path.iterdir())
    t0 = time.monotonic()
    try:
        study = load_study(path)
        if study.size <= MAX_RESOLVED:
            study.runs()
            assert study.hash
    except MarinePbcError as e:
        assert str(e).strip()
    assert time.monotonic() - t0 < EXAMPLE_TIME_S
    assert sorted(tmp_path.iterdir()) == before


@pytest.mark.parametrize("field", FIELDS)
def test_generated_study_documents(tmp_path, field):
    @FIELD_FUZZ
    @given(doc=studies(field))
    def one(doc):
        p = tmp_path / "study.yaml"
        p.write_text(yaml.safe_dump(doc, allow_unicode=True))
        check(p, tmp_path)

    one()


@FUZZ
@given(text=st.text(alphabet=st.characters(codec="utf-8"), max_size=200))
def test_arbitrary_text(tmp_path, text):
    p = tmp_path / "study.yaml"
    p.write_text(text, encoding="utf-8")
    check(p, tmp_path)


def _paths(data, prefix=()):
    yield prefix
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _paths(v, (*prefix, i))


BUNDLED = [(p, yaml.safe_load(p.read_text())) for p in bundled_studies()]


@FUZZ
@given(which=st.integers(0, 10**6), where=st.integers(0, 10**6), value=values,
       delete=st.booleans())
def test_mutated_bundled_studies(tmp_path, which, where, value, delete):
    src, data = BUNDLED[which % len(BUNDLED)]
    data = copy.deepcopy(data)
    data["base"] = str((src.parent / data["base"]).resolve()) if isinstance(
        data.get("base"), str) and data["base"].startswith("..") else data.get("base")
    paths = [p for p in _paths(data) if p]
    path = paths[where % len(paths)]
    parent = data
    for step in path[:-1]:
        parent = parent[step]
    if delete and isinstance(parent, dict):
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    p = tmp_path / "study.yaml"
    p.write_text(yaml.safe_dump(data, allow_unicode=True))
    check(p, tmp_path)


def test_bundled_studies_resolve(tmp_path):
    assert BUNDLED and SCENARIOS_DIR.is_dir()
    for src, _ in BUNDLED:
        check(src, tmp_path)
