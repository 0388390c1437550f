"""Fuzzing the scenario and study parsers (Hypothesis): bad YAML is refused, never a crash.

Two kinds of input, both run in-process through ``marine_pbc.cli.main.main(["validate",
PATH])`` (the CLI's error handling included, fast enough for the default test run):

- generated YAML documents: random nested mappings, lists and scalars whose keys come
  partly from the scenario schema (so the parser gets past the top level), written in
  flow style with random anchors and aliases (undefined ones, and aliases inside their
  own anchor's collection: the recursive alias of the issue);
- mutations of the bundled scenarios: a value at a random key path replaced by a random
  value, a key deleted, an unknown key added, a key renamed.

Each must give exit 0 (nothing on stderr) or exit 2 with exactly one stderr line
``marine-pbc: error: ...``, never a traceback or an exception out of ``main``, never a
file written, and within :data:`EXAMPLE_TIME_BOUND_S` (a Hypothesis deadline, with a
hard SIGALRM stop at :data:`HANG_LIMIT_S` so that a hang fails instead of stalling the
suite). The study parser (``load_study`` and ``Study.runs``) gets the same treatment:
a :class:`~marine_pbc.errors.MarinePbcError` of one line, or a study.

``derandomize=True``: the examples are the same on every run (CI is reproducible); the
example counts keep the file's time to a few seconds.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import os
import shutil
import signal
import time
from datetime import timedelta
from pathlib import Path

import pytest
import yaml
from helpers.paths import REPO, TESTS
from hypothesis import HealthCheck, given, settings  # the `test` extra
from hypothesis import strategies as st

from marine_pbc.cli import main as cli
from marine_pbc.errors import MarinePbcError
from marine_pbc.scenario import TOP_KEYS, read_scenario_data
from marine_pbc.studies.spec import STUDY_KEYS, load_study

HERE = TESTS
SCENARIOS = sorted((REPO / "scenarios").glob("*.yaml"))
MODELS = REPO / "models"

EXAMPLE_TIME_BOUND_S = 10.0
"""Deadline of one example. A refusal takes milliseconds and a validation (which
compiles the model) 0.01-0.1 s once warm (the fixture warms every bundled model up);
the bound is loose for a 2-core machine loaded by other test workers (a random
campaign saw 5.5 s once), yet a hang or an alias expansion is far beyond it."""

HANG_LIMIT_S = 20
"""Hard stop of one example (SIGALRM): a hang fails the test instead of stalling it."""

FUZZ_SCALE = int(os.environ.get("MARINE_PBC_FUZZ_SCALE", "1"))
"""Multiplier of the example counts below, for a longer campaign by hand
(``MARINE_PBC_FUZZ_SCALE=50 pytest -n0 tests/scenario/test_fuzz_parsers.py``); 1 in the suite."""

MAX_EXAMPLES_DOCUMENTS = 150 * FUZZ_SCALE
MAX_EXAMPLES_MUTATIONS = 120 * FUZZ_SCALE
MAX_EXAMPLES_STUDIES = 80 * FUZZ_SCALE
"""Examples per property: together a few seconds, while covering every schema key,
every bundled scenario and the four kinds of mutation many times over."""

FUZZ_SETTINGS = settings(
    derandomize=True,
    deadline=timedelta(seconds=EXAMPLE_TIME_BOUND_S),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                           HealthCheck.function_scoped_fixture],
    database=None,
)

SCHEMA_KEYS = sorted({*TOP_KEYS, "file", "joints", "duration", "dt", "integrator", "type",
                      "mode", "rate_hz", "gains", "model", "scale", "S11", "S22", "S33",
                      "K_I", "K_d", "K_p", "K_i", "Lambda", "radius", "period", "center",
                      "position", "attitude_deg", "velocity", "zeta", "value", "start",
                      "end", "speed", "direction_deg", "mean", "sigma", "time_constant",
                      "thruster", "limit", "dead_band", "curve", "points", "times", "rrd",
                      "csv", "fault_aware", "amplitude", "omega", "force", "torque",
                      "mass", "<<"})


class Hang(BaseException):
    """Raised by SIGALRM in an example that ran past HANG_LIMIT_S."""


@contextlib.contextmanager
def hang_limit(seconds: float):
    def on_alarm(signum, frame):
        raise Hang(f"an example ran for more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def listing(directory: Path) -> dict[str, tuple[int, int]]:
    """Every entry below ``directory`` with its size and mtime (what a write changes)."""
    out = {}
    for p in directory.rglob("*"):
        st_ = p.lstat()
        out[str(p.relative_to(directory))] = (st_.st_size, st_.st_mtime_ns)
    return out


def check_validate(path: Path, capsys, workdir: Path) -> int:
    """``validate path``: exit 0 and a clean stderr, or exit 2 and one error line."""
    capsys.readouterr()
    before = listing(workdir)
    t0 = time.monotonic()
    with hang_limit(HANG_LIMIT_S):
        try:
            rc = cli.main(["validate", str(path)])
        except Hang:
            raise
        except BaseException as e:  # noqa: BLE001 - any exception out of main is the bug
            pytest.fail(f"validate raised {type(e).__name__}: {e!r} on\n{path.read_text()}")
    elapsed = time.monotonic() - t0
    out, err = capsys.readouterr()
    text = path.read_text(encoding="utf-8", errors="replace")
    assert "Traceback" not in err, (err, text)
    if rc == 0:
        assert err == "" and out.startswith("ok "), (out, err, text)
    else:
        assert rc == cli.EXIT_BAD_INPUT, (rc, err, text)
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("marine-pbc: error: "), (err, text)
        assert out == "", (out, text)
    assert listing(workdir) == before, "validate wrote or changed a file"
    assert elapsed < EXAMPLE_TIME_BOUND_S, (elapsed, text)
    return rc


pytestmark = pytest.mark.filterwarnings("ignore::hypothesis.errors.HypothesisWarning")
"""(Hypothesis warns that the repr of the composite strategies is long: harmless.)"""


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    """A directory with the bundled models and scenarios (``../models`` as in the repo)."""
    root = tmp_path_factory.mktemp("fuzz")
    shutil.copytree(MODELS, root / "models")
    (root / "scenarios").mkdir()
    for p in SCENARIOS:
        shutil.copy(p, root / "scenarios" / p.name)
    (root / "work").mkdir()
    with contextlib.redirect_stdout(io.StringIO()):  # warm-up: imports, model compiles
        for p in SCENARIOS:
            assert cli.main(["validate", str(root / "scenarios" / p.name)]) == 0
    return root


@pytest.fixture(autouse=True)
def _in_workdir(workdir):
    with contextlib.chdir(workdir / "work"):
        yield


# ---------------------------------------------------------------------------
# Generated YAML documents (flow style, with anchors and aliases)
# ---------------------------------------------------------------------------

ANCHORS = ("a", "b", "c")
"""Anchor names: few, so that aliases often hit a defined one (or its own ancestor)."""

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**20, 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(["model", "planar", "free", "ida_pbc", "pid", "circle", "table", "t200",
                     "sampled", "constant", "gauss_markov", "lost", "-1e400", "1e-3",
                     "../models/open_frame_uuv.xml", "open_frame_uuv.xml", "", "~"]),
    st.text(max_size=12),
)
keys = st.one_of(st.sampled_from(SCHEMA_KEYS), st.text(max_size=8))


def _tree(children):
    return st.one_of(st.lists(children, max_size=4),
                     st.dictionaries(keys, children, max_size=5))


trees = st.recursive(scalars, _tree, max_leaves=30)


def _scalar_text(v) -> str:
    if isinstance(v, float) and v != v:
        return ".nan"
    if isinstance(v, float) and v in (float("inf"), float("-inf")):
        return ".inf" if v > 0 else "-.inf"
    return json.dumps(v)  # JSON is a flow-style YAML scalar


@st.composite
def documents(draw) -> str:
    """YAML text of a random tree, some collections anchored, some nodes aliases."""
    tree = draw(trees)

    def emit(node, depth: int) -> str:
        prefix = ""
        if depth and draw(st.integers(0, 9)) == 0:
            return "*" + draw(st.sampled_from(ANCHORS))
        if isinstance(node, (list, dict)) and draw(st.integers(0, 3)) == 0:
            prefix = "&" + draw(st.sampled_from(ANCHORS)) + " "
        if isinstance(node, list):
            return prefix + "[" + ", ".join(emit(x, depth + 1) for x in node) + "]"
        if isinstance(node, dict):
            return prefix + "{" + ", ".join(f"{json.dumps(k)}: {emit(v, depth + 1)}"
                                            for k, v in node.items()) + "}"
        return _scalar_text(node)

    return emit(tree, 0) + "\n"


@settings(FUZZ_SETTINGS, max_examples=MAX_EXAMPLES_DOCUMENTS)
@given(text=documents())
def test_generated_documents_are_refused_or_valid(text, capsys, workdir):
    path = workdir / "work" / "doc.yaml"
    path.write_text(text, encoding="utf-8")
    try:
        check_validate(path, capsys, workdir)
    finally:
        path.unlink()


# ---------------------------------------------------------------------------
# Mutations of the bundled scenarios
# ---------------------------------------------------------------------------


def _paths(node, prefix=()) -> list[tuple]:
    """Every key path in ``node`` (mapping keys and list indices)."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append((*prefix, k))
            out.extend(_paths(v, (*prefix, k)))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.append((*prefix, i))
            out.extend(_paths(v, (*prefix, i)))
    return out


BUNDLED = {p.name: read_scenario_data(p)[0] for p in SCENARIOS}
PATHS = {name: _paths(data) for name, data in BUNDLED.items()}


@st.composite
def mutations(draw) -> tuple[str, str]:
    name = draw(st.sampled_from(sorted(BUNDLED)))
    data = copy.deepcopy(BUNDLED[name])
    path = draw(st.sampled_from(PATHS[name]))
    *parents, last = path
    holder = data
    for step in parents:
        holder = holder[step]
    op = draw(st.sampled_from(["replace", "delete", "add", "rename"]))
    if op == "replace":
        holder[last] = draw(trees)
    elif op == "delete":
        del holder[last]
    elif isinstance(holder, dict):  # add / rename apply to the mapping holding the key
        new_key = draw(st.one_of(st.sampled_from(SCHEMA_KEYS), st.text(min_size=1,
                                                                        max_size=8)))
        if op == "add":
            holder.setdefault(new_key, draw(trees))
        elif new_key not in holder:
            holder[new_key] = holder.pop(last)
    else:  # in a list: insert an element instead
        holder.insert(last, draw(trees))
    return name, yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


@settings(FUZZ_SETTINGS, max_examples=MAX_EXAMPLES_MUTATIONS)
@given(case=mutations())
def test_mutated_bundled_scenarios_are_refused_or_valid(case, capsys, workdir):
    name, text = case
    path = workdir / "scenarios" / f"mutated-{name}"  # beside the originals: ../models works
    path.write_text(text, encoding="utf-8")
    try:
        check_validate(path, capsys, workdir)
    finally:
        path.unlink()


def test_the_unmutated_bundled_scenarios_validate(capsys, workdir):
    """The baseline of the mutations: every bundled scenario is valid as dumped."""
    for name, data in BUNDLED.items():
        path = workdir / "scenarios" / f"dumped-{name}"
        path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
        try:
            assert check_validate(path, capsys, workdir) == 0
        finally:
            path.unlink()


# ---------------------------------------------------------------------------
# The study parser
# ---------------------------------------------------------------------------

SCENARIO_KEY_PATHS = sorted({".".join(str(s) if isinstance(s, str) else f"[{s}]"
                                      for s in p).replace(".[", "[")
                             for paths in PATHS.values() for p in paths})

distributions = st.one_of(
    st.fixed_dictionaries({"uniform": st.lists(st.one_of(st.floats(-5, 5), trees),
                                               max_size=3)}),
    st.fixed_dictionaries({"normal": st.one_of(
        st.fixed_dictionaries({"mean": st.floats(-5, 5), "std": st.floats(-1, 2)}), trees)}),
    st.fixed_dictionaries({"choice": st.lists(trees, max_size=3)}),
    trees,
)

studies = st.fixed_dictionaries(
    {"base": st.one_of(st.sampled_from([p.stem for p in SCENARIOS]), scalars)},
    optional={
        "name": st.one_of(st.text(max_size=10), scalars),
        "description": scalars,
        "seed": st.one_of(st.integers(-3, 2**70), scalars),
        "grid": st.one_of(st.dictionaries(st.one_of(st.sampled_from(SCENARIO_KEY_PATHS),
                                                    keys),
                                          st.lists(trees, min_size=1, max_size=2),
                                          max_size=2), trees),
        "random": st.one_of(
            st.dictionaries(st.one_of(st.sampled_from(SCENARIO_KEY_PATHS), keys),
                            distributions, max_size=2).map(lambda d: {"n": 2, **d}), trees),
        "unknown": trees,
    })


@settings(FUZZ_SETTINGS, max_examples=MAX_EXAMPLES_STUDIES)
@given(study=studies, alias=st.booleans())
def test_generated_studies_are_refused_or_loaded(study, alias, workdir):
    assert set(STUDY_KEYS) >= set(study) - {"unknown"}
    text = yaml.safe_dump(study, sort_keys=False)
    if alias:  # a recursive alias in the study file itself
        text += "description: &a [*a]\n" if "description" not in study else "x: &a [*a]\n"
    path = workdir / "scenarios" / "study.yaml"
    path.write_text(text, encoding="utf-8")
    before = listing(workdir)
    t0 = time.monotonic()
    try:
        with hang_limit(HANG_LIMIT_S):
            try:
                load_study(path).runs()
                assert not alias, "a recursive alias was accepted"
            except MarinePbcError as e:
                assert "\n" not in str(e), str(e)
            except Hang:
                raise
            except BaseException as e:  # noqa: BLE001
                pytest.fail(f"load_study raised {type(e).__name__}: {e!r} on\n{text}")
        assert listing(workdir) == before
    finally:
        path.unlink()
    assert time.monotonic() - t0 < EXAMPLE_TIME_BOUND_S, text


# ---------------------------------------------------------------------------
# The recursive alias, under run, validate and sweep
# ---------------------------------------------------------------------------

RECURSIVE = {
    "sequence": "description: &a [*a]\n",
    "mapping": "initial: &a {position: *a}\n",
    "merge": "initial: &a {<<: *a}\n",
    "deep": "a: &a [*a, [[*a]]]\n",
}


@pytest.mark.parametrize("text", RECURSIVE.values(), ids=RECURSIVE)
def test_a_recursive_alias_is_refused_in_bounded_time(text, capsys, workdir):
    """Before the fix, ``description: &a [*a]`` (20 bytes) hung run, validate and sweep
    with memory growing: the expanded-size check looped on the cycle."""
    good = (workdir / "scenarios" / "paper_circle_clean.yaml").read_text()
    for where, doc in (("alone", text), ("in a scenario", good + text.replace(
            "description", "x-description"))):
        path = workdir / "scenarios" / "recursive.yaml"
        path.write_text(doc)
        try:
            for argv in (["validate", str(path)], ["run", str(path), "--no-rrd"]):
                t0 = time.monotonic()
                with hang_limit(HANG_LIMIT_S):
                    rc = cli.main(argv)
                err = capsys.readouterr().err
                assert rc == 2 and err.count("\n") == 1, (where, err)
                assert "recursive alias" in err, (where, err)
                assert time.monotonic() - t0 < EXAMPLE_TIME_BOUND_S
        finally:
            path.unlink()


def test_a_recursive_alias_in_a_study_or_its_base_is_refused(capsys, workdir):
    scen = workdir / "scenarios"
    (scen / "rbase.yaml").write_text(
        (scen / "paper_circle_clean.yaml").read_text().replace(
            "description:", "description: &a [*a]\nx-old-description:", 1))
    (scen / "st1.yaml").write_text("base: paper_circle_clean\ndescription: &a [*a]\n"
                                   "grid: {seed: [1, 2]}\n")
    (scen / "st2.yaml").write_text("base: rbase.yaml\ngrid: {seed: [1, 2]}\n")
    try:
        for study in ("st1.yaml", "st2.yaml"):
            with hang_limit(HANG_LIMIT_S):
                rc = cli.main(["sweep", str(scen / study), "--out", "r.parquet"])
            err = capsys.readouterr().err
            assert rc == 2 and err.count("\n") == 1 and "recursive alias" in err, err
            assert not os.path.exists("r.parquet")
    finally:
        for n in ("rbase.yaml", "st1.yaml", "st2.yaml"):
            (scen / n).unlink()


# ---------------------------------------------------------------------------
# Output paths (the values of --out, --csv, output.rrd, output.csv)
# ---------------------------------------------------------------------------

path_parts = st.one_of(st.sampled_from(["", ".", "..", "sub", "file", "link", "dangling",
                                        "loop", "devnull", "x" * 300, "\0", "\ud800",
                                        "\udcff", "/"]),
                       st.text(max_size=10))


@settings(FUZZ_SETTINGS, max_examples=MAX_EXAMPLES_DOCUMENTS)
@given(parts=st.lists(path_parts, min_size=1, max_size=4), force=st.booleans(),
       absolute=st.booleans())
def test_output_paths_are_checked_or_refused(parts, force, absolute, workdir):
    """``check_output_path`` returns a path or raises OutputError (one line), for any text,
    in a directory holding a file, a directory, links to each, a dangling link, a loop and
    a link to /dev/null; nothing is created or changed."""
    from marine_pbc.errors import OutputError
    from marine_pbc.io.safety import check_output_path, file_id

    base = workdir / "out"
    if not base.exists():
        (base / "sub").mkdir(parents=True)
        (base / "file").write_bytes(b"x")
        for name, target in (("link", "file"), ("dangling", "nowhere"), ("loop", "loop"),
                             ("devnull", "/dev/null"), ("sublink", "sub")):
            os.symlink(target, base / name)
    value = "/".join(parts)
    if absolute:
        value = f"{base}/{value}"
    inputs = {file_id(base / "file"): "an input"} if force else {}
    before = listing(workdir)
    with contextlib.chdir(base), hang_limit(HANG_LIMIT_S):
        try:
            check_output_path(value, "--out", inputs=inputs, force=force)
        except OutputError as e:
            assert "\n" not in str(e) and str(e).startswith("--out: ")
    assert listing(workdir) == before
