"""The native cache heals itself, with real files in a temporary cache.

A damaged cached library (truncated, foreign, garbage, stale checksum) is never
loaded and is rebuilt; an unusable cache directory falls back to one per-user
directory (or a temporary one that is removed); ``$CC`` is split like a shell;
a failing compiler gives its own error in one line; concurrent first runs
share one build.  When the clean path runs, one warning line says why and how
much slower; the meta names the simulator.  Fast-path divergence messages give
the time and the state.  Every case checks that no temporary file is left.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import pytest
from conftest import PAPER_MODEL, SCENARIOS

from marine_pbc.cli import main as cli
from marine_pbc.errors import SimulationDiverged
from marine_pbc.scenario import Scenario, load_scenario, with_overrides
from marine_pbc.sim.native import _build, _native

pytestmark = pytest.mark.skipif(
    _native.compiler() is None,
    reason="no C compiler (cc/gcc or $CC): the fast path cannot be built",
)

RUN_S = 0.5
"""Simulated seconds of the runs that only show which simulator ran."""

TRUNCATED_FRACTION = 3
"""A truncated library keeps 1/3 of its bytes (a cut-off copy: ELF header intact, so an
unverified dlopen would map it and die with SIGBUS when touching the missing part)."""


QUICK_CFLAGS = tuple("-O0" if f == "-O2" else f for f in _build.CFLAGS)
"""The compiler flags of the in-process cache tests: they check the cache, not the code it
caches, and an unoptimised build takes ~2.5× less time (the flags are part of the
library's name, so these libraries never mix with the real ones)."""

OTHER_PROCESS_TESTS = ("test_truncated_library_in_a_fresh_process",
                       "test_concurrent_first_runs_build_once")
"""Tests whose library is (also) built by a child process, which uses the real flags."""


@pytest.fixture
def cache(monkeypatch, tmp_path, request) -> Path:
    """An empty cache directory, a private temporary directory, no library loaded yet."""
    if request.node.originalname not in OTHER_PROCESS_TESTS:
        monkeypatch.setattr(_build, "CFLAGS", QUICK_CFLAGS)
    d = tmp_path / "cache"
    monkeypatch.setenv("MARINE_PBC_CACHE", str(d))
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))  # the fallback lives here
    monkeypatch.setattr(_native, "_LOADED", None)
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.delenv("MARINE_PBC_FAST", raising=False)
    return d


def obtain(notes: list[str] | None = None, **kw) -> _native.Native:
    return _native.obtain(_native.Native, (notes if notes is not None else []).append, **kw)


def lib_path(d: Path) -> Path:
    return d / _build.library_name()


def assert_clean_cache(d: Path) -> None:
    """Exactly the library and its checksum file, which match: no temporary files."""
    lib = lib_path(d)
    assert sorted(p.name for p in d.iterdir()) == sorted([lib.name, lib.name + ".sha256"])
    assert _build.verified(lib)


def assert_no_temporaries(tmp: Path) -> None:
    left = [p for p in tmp.rglob("*") if p.name.startswith(("marine_pbc_build-", ".build-",
                                                            ".tmp-"))]
    assert left == []


def fast_run(notes: list[str] | None = None):
    scenario = with_overrides(load_scenario(SCENARIOS / "paper_circle.yaml"), duration=RUN_S)
    from marine_pbc.runner import run_scenario

    return run_scenario(scenario, notify=(notes if notes is not None else []).append)


def replace_file(lib: Path, data: bytes) -> None:
    """Damage ``lib`` as a bad copy would: a new file renamed over it.

    Never in place: this process has the library mapped (the build loads it), and
    changing a mapped file's bytes or size kills the process with SIGBUS when the
    changed pages are touched (at exit at the latest).  The cache itself never writes
    a library in place either (temporary file, then rename).
    """
    tmp = lib.with_name(lib.name + ".damaged")
    tmp.write_bytes(data)
    os.replace(tmp, lib)


def damage_and_heal(cache: Path, damage) -> list[str]:
    """Build, damage the cached file with ``damage(lib)``, then check a run heals it."""
    obtain()
    lib = lib_path(cache)
    damage(lib)
    notes: list[str] = []
    result = fast_run(notes)
    assert result.path == "fast" and result.record.meta["simulator"] == "fast"
    assert _native.BUILD_INFO["compiled"] is True
    assert_clean_cache(cache)
    assert _native.COMPILING_NOTE in notes
    assert all("\n" not in n for n in notes)
    return notes


# ----------------------------------------------------------------------------- damaged files
def test_truncated_library_is_rebuilt(cache):
    def truncate(lib: Path) -> None:
        data = lib.read_bytes()
        replace_file(lib, data[: len(data) // TRUNCATED_FRACTION])

    notes = damage_and_heal(cache, truncate)
    assert any("does not match its checksum" in n for n in notes)


def _foreign_library() -> Path:
    import _ctypes

    for p in ("/lib/x86_64-linux-gnu/libm.so.6", "/usr/lib/x86_64-linux-gnu/libm.so.6",
              "/lib64/libm.so.6", "/usr/lib64/libm.so.6", "/lib/aarch64-linux-gnu/libm.so.6"):
        if os.path.isfile(p):
            return Path(p)
    return Path(_ctypes.__file__)  # any shared object that is not ours


def test_foreign_library_is_rebuilt(cache):
    notes = damage_and_heal(cache, lambda lib: replace_file(lib, _foreign_library().read_bytes()))
    assert any("does not match its checksum" in n for n in notes)


def test_foreign_library_with_forged_checksum_fails_the_symbol_check(cache):
    """The check after loading: a library matching its checksum but not exporting our
    entry points is refused (one line naming them) and rebuilt."""
    def forge(lib: Path) -> None:
        replace_file(lib, _foreign_library().read_bytes())
        digest, size = _build._digest(lib)
        _build.checksum_path(lib).write_text(f"{digest} {size}\n", encoding="ascii")

    obtain()
    forge(lib_path(cache))
    with pytest.raises(_native.FastPathUnavailable, match="is not the fast-path library"):
        _native.Native(lib_path(cache))
    notes = damage_and_heal(cache, forge)
    assert any("does not load" in n and "mpbc_" in n for n in notes)


def test_garbage_file_is_rebuilt(cache):
    notes = damage_and_heal(cache, lambda lib: replace_file(lib, os.urandom(5000)))
    assert any("does not match its checksum" in n for n in notes)


@pytest.mark.parametrize("checksum", ["stale", "missing", "unreadable"])
def test_bad_checksum_file_means_rebuild(cache, checksum):
    def spoil(lib: Path) -> None:
        side = _build.checksum_path(lib)
        if checksum == "stale":
            digest, size = side.read_text().split()
            side.write_text(f"{'0' * len(digest)} {size}\n")
        elif checksum == "missing":
            side.unlink()
        else:
            side.write_bytes(b"\xff\xfe not a checksum")

    damage_and_heal(cache, spoil)


def test_temporaries_of_killed_builds_are_removed(cache):
    """A build killed mid-way leaves its temporary file; the next build removes it if it
    is older than STALE_TEMP_S (a younger one may belong to a build still running)."""
    cache.mkdir()
    old, young = cache / ".build-killed.so", cache / ".build-running.so"
    for p in (old, young):
        p.write_bytes(b"partial")
    past = time.time() - 2 * _build.STALE_TEMP_S
    os.utime(old, (past, past))
    obtain()
    assert not old.exists() and young.exists()
    young.unlink()
    assert_clean_cache(cache)


def test_valid_cache_is_used_without_compiling(cache):
    obtain()
    notes: list[str] = []
    obtain(notes)
    assert _native.BUILD_INFO["compiled"] is False and notes == []
    assert_clean_cache(cache)


def test_truncated_library_in_a_fresh_process(cache, tmp_path):
    """The SIGBUS case end to end: the CLI heals the cache and runs the fast path."""
    obtain()
    lib = lib_path(cache)
    data = lib.read_bytes()
    replace_file(lib, data[: len(data) // TRUNCATED_FRACTION])
    proc = run_cli(tmp_path, "--no-rrd")
    assert proc.returncode == 0, proc.stderr
    assert "simulator: fast" in proc.stdout
    err = proc.stderr.splitlines()
    assert len(err) == 2 and "does not match its checksum" in err[0]
    assert err[1] == f"marine-pbc: {_native.COMPILING_NOTE}"
    assert_clean_cache(cache)


# ----------------------------------------------------------------------------- directories
def test_cache_path_that_is_a_file_uses_the_fallback_once(cache, monkeypatch):
    cache.parent.mkdir(exist_ok=True)
    cache.write_text("not a directory")
    notes: list[str] = []
    obtain(notes)
    fallback = _build.fallback_dir()
    assert fallback.parent == Path(tempfile.gettempdir())
    assert str(os.getuid()) in fallback.name
    assert stat.S_IMODE(fallback.stat().st_mode) == 0o700
    assert [n for n in notes if n.startswith("warning")] == [
        f"warning: the cache directory {cache} is not a directory; "
        f"caching the fast path in {fallback}"]
    assert_clean_cache(fallback)
    monkeypatch.setattr(_native, "_LOADED", None)
    again: list[str] = []
    result = fast_run(again)  # a later run: found in the fallback, no compile, no warning
    assert result.path == "fast" and again == [] and _native.BUILD_INFO["compiled"] is False
    assert cache.read_text() == "not a directory"
    assert_no_temporaries(Path(tempfile.gettempdir()))


def test_read_only_cache_dir_uses_the_fallback(cache, monkeypatch):
    """Tests run as root (chmod does not stop writes): the access check is simulated."""
    cache.mkdir()
    real_access = os.access

    def access(path, mode, *a, **kw):
        if Path(path) == cache and mode & os.W_OK:
            return False
        return real_access(path, mode, *a, **kw)

    monkeypatch.setattr(os, "access", access)
    notes: list[str] = []
    obtain(notes)
    assert any(f"{cache} is not writable" in n for n in notes)
    assert list(cache.iterdir()) == []
    assert_clean_cache(_build.fallback_dir())


def test_read_only_cache_with_a_valid_library_is_used(cache, monkeypatch):
    obtain()
    monkeypatch.setattr(os, "access", lambda *a, **kw: False)
    notes: list[str] = []
    obtain(notes)
    assert notes == [] and _native.BUILD_INFO["compiled"] is False
    assert _native.BUILD_INFO["cache"] == str(cache)


def test_no_usable_directory_builds_in_a_removed_temporary_dir(cache, monkeypatch):
    cache.parent.mkdir(exist_ok=True)
    cache.write_text("file")
    fallback = _build.fallback_dir()
    fallback.write_text("also a file")
    notes: list[str] = []
    native = obtain(notes)
    assert native.installed() is None  # loaded and callable although its file is gone
    assert any("temporary directory that is removed after loading" in n for n in notes)
    assert _native.BUILD_INFO["cache"] is None
    assert sorted(p.name for p in Path(tempfile.gettempdir()).iterdir()) == [fallback.name]


def test_fallback_owned_by_someone_else_is_not_used(cache, monkeypatch):
    cache.parent.mkdir(exist_ok=True)
    cache.write_text("file")
    fallback = _build.fallback_dir()
    fallback.mkdir(mode=0o777)
    os.chmod(fallback, 0o777)  # writable by others: a planted library could be loaded
    notes: list[str] = []
    obtain(notes)
    assert any("writable by others" in n for n in notes)
    assert list(fallback.iterdir()) == []


# ----------------------------------------------------------------------------- compilers
def _script(path: Path, body: str) -> Path:
    path.write_text("#!/bin/sh\n" + textwrap.dedent(body))
    path.chmod(0o755)
    return path


def test_cc_with_arguments(cache, monkeypatch):
    cc = _native.compiler_command()[0]
    monkeypatch.setenv("CC", f"{cc} -O2")
    obtain()
    assert _native.BUILD_INFO["compiled"] is True
    assert_clean_cache(cache)


def test_cc_wrapper_like_ccache_with_a_space_in_its_path(cache, monkeypatch, tmp_path):
    """``CC="ccache gcc"``: a wrapper word before the compiler, quoted like a shell."""
    d = tmp_path / "dir with space"
    d.mkdir()
    log = tmp_path / "wrapper.log"
    wrapper = _script(d / "fake-ccache", f'echo "$@" > "{log}"\nexec "$@"\n')
    cc = _native.compiler_command()[0]
    monkeypatch.setenv("CC", f"'{wrapper}' {cc}")
    obtain()
    assert _native.BUILD_INFO["compiled"] is True
    assert log.read_text().startswith(f"{cc} {_build.CFLAGS[0]}")  # the real compiler ran
    assert_clean_cache(cache)


@pytest.mark.parametrize("cc, words", [
    ("false", "false exited with status 1: no message"),
    ("SCRIPT", "fake-cc exited with status 3: fake-cc: fatal error: simulated out of licences"),
    ("no-such-compiler-xyz", "no C compiler: CC='no-such-compiler-xyz' names no executable"),
    ("'unbalanced", "does not split like a shell command"),
])
def test_failing_compiler_gives_its_error(cache, monkeypatch, tmp_path, cc, words):
    if cc == "SCRIPT":
        cc = str(_script(tmp_path / "fake-cc", """\
            echo "compiling..." >&2
            echo "fake-cc: fatal error: simulated out of licences" >&2
            echo "compilation terminated." >&2
            exit 3
            """))
    monkeypatch.setenv("CC", cc)
    with pytest.raises(_native.FastPathUnavailable) as info:
        obtain()
    msg = str(info.value)
    assert words in msg and "\n" not in msg
    assert not cache.exists() or list(cache.iterdir()) == []
    assert_no_temporaries(tmp_path)
    notes: list[str] = []  # the run goes on, on the clean path, and says why
    result = fast_run(notes)
    assert result.path.startswith("clean") and words in result.reason
    assert result.record.meta["simulator"] == "clean"
    assert words in result.record.meta["simulator_reason"]
    assert notes[-1].startswith("warning: using the clean numpy path") and words in notes[-1]


def test_concurrent_first_runs_build_once(cache, tmp_path):
    code = ("from marine_pbc.sim.native import _native; _native.load(); "
            "print(_native.BUILD_INFO['compiled'])")
    env = {**os.environ, "MARINE_PBC_CACHE": str(cache)}
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(3)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [o[1] for o in outs]
    compiled = [o[0].strip() for o in outs]
    assert sorted(compiled) == ["False", "False", "True"]  # the lock: one build, shared
    assert_clean_cache(cache)


# ----------------------------------------------------------------------------- clean path, CLI
def run_cli(cwd: Path, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "marine_pbc", "run", "paper_circle", "--duration", str(RUN_S),
           *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300,
                          env={**os.environ, **(env or {})})


def test_clean_path_warns_once_and_records_why(cache, monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("MARINE_PBC_FAST", "0")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "paper_circle", "--duration", str(RUN_S), "--no-rrd"]) == 0
    out, err = capsys.readouterr()
    assert err.splitlines() == [
        "marine-pbc: warning: using the clean numpy path, ~80x slower than the fast path "
        "(~120x a bare mj_step instead of ~1.5x): fast path disabled (MARINE_PBC_FAST=0)"]
    assert "simulator: clean (fast path disabled (MARINE_PBC_FAST=0))" in out
    assert cli.main(["run", "paper_circle", "--duration", str(RUN_S), "--no-rrd", "-q"]) == 0
    assert capsys.readouterr() == ("", "")
    from marine_pbc.io.recording import read_recording

    assert cli.main(["run", "paper_circle", "--duration", str(RUN_S), "-q", "--out",
                     "r.rrd"]) == 0
    meta = read_recording(tmp_path / "r.rrd").meta
    assert meta["simulator"] == "clean"
    assert meta["simulator_reason"] == "fast path disabled (MARINE_PBC_FAST=0)"


def test_compile_announced_and_progress_clock_starts_after_setup(cache, monkeypatch):
    """Order of events: the compile note, then ``started``, then progress calls."""
    events: list[str] = []
    scenario = with_overrides(load_scenario(SCENARIOS / "paper_circle.yaml"), duration=RUN_S)
    from marine_pbc.runner import run_scenario

    result = run_scenario(scenario, notify=events.append, started=lambda: events.append("start"),
                          progress=lambda t: events.append("progress"))
    assert result.path == "fast" and result.record.meta["simulator"] == "fast"
    assert "simulator_reason" not in result.record.meta
    assert events[0] == _native.COMPILING_NOTE and events[1] == "start"
    assert set(events[2:]) == {"progress"}


def test_progress_start_restarts_the_clock():
    now = [100.0]
    p = cli.Progress(10.0, stream=_Sink(), clock=lambda: now[0])
    now[0] = 160.0  # a long set-up (compile)
    p.start()
    now[0] = 160.0 + cli.PROGRESS_DELAY_S + 0.5
    p(5.0)  # half-way after 2.5 s of stepping: ~2.5 s left, not ~60
    assert p.stream.text.strip() == "t = 5.0 / 10 s (50%), 2 s elapsed, ~2 s left"


class _Sink:
    def __init__(self) -> None:
        self.text = ""

    def write(self, s: str) -> None:
        self.text += s

    def flush(self) -> None:
        pass


# ----------------------------------------------------------------------------- divergence
def _disturbed(tmp_path: Path, force: float) -> Scenario:
    text = (SCENARIOS / "paper_circle.yaml").read_text()
    text = text.replace("../models/open_frame_uuv.xml", str(PAPER_MODEL))
    text = text.replace("value: [100, 200, 20], start: 20", f"value: [{force:g}, 0, 0], start: 1")
    path = tmp_path / "big.yaml"
    path.write_text(text)
    return with_overrides(load_scenario(path), duration=3.0)


@pytest.mark.parametrize("force, words", [
    (1e12, "controller output u = ["),
    (1e20, "MuJoCo found a non-finite or huge qacc and reset the state; last recorded state "
           "at t = 1.0000 s: eta = ["),
])
@pytest.mark.parametrize("fast", [True, False], ids=["fast", "clean"])
def test_enormous_disturbance_is_divergence_with_time_and_state(tmp_path, force, words, fast):
    """Both simulators word it alike, with the time and the last state before MuJoCo's
    reset (not the reset state, nor t = 0 after it)."""
    from marine_pbc.runner import run_scenario

    scenario = _disturbed(tmp_path, force)
    with pytest.raises(SimulationDiverged) as info:
        run_scenario(scenario, fast=fast)
    msg = str(info.value)
    assert msg.startswith("simulation diverged at t = 1.0") and words in msg
    assert "eta = [" in msg and "nu = [" in msg and "stage time" not in msg



def test_runaway_command_message_is_the_clean_paths(tmp_path):
    """Both paths stop at the same call with the same u, η, ν (they agree to ~1e-14,
    far below the 4 printed digits), so the messages are the same text."""
    from marine_pbc.runner import run_scenario

    scenario = _disturbed(tmp_path, 1e12)
    messages = []
    for fast in (True, False):
        with pytest.raises(SimulationDiverged) as info:
            run_scenario(scenario, fast=fast)
        messages.append(str(info.value))
    assert messages[0] == messages[1]
