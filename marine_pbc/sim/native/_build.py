"""Compile the fast path's C files and keep the library in a self-healing on-disk cache.

A cached library is trusted only if it matches the checksum written beside it
(``NAME.so.sha256``: SHA-256 and size) after a successful build *and* load
check; anything else (truncated, foreign, garbage, stale checksum) is never
``dlopen``-ed and is rebuilt.  Builds go to a temporary file in the cache
directory, are loaded and checked from that unique name, then renamed into
place; the checksum file is written likewise (temporary file, rename).
Concurrent first runs serialise on an advisory lock of the directory
(``flock``), so one of them compiles and the others load its result.

Where the library goes: ``$MARINE_PBC_CACHE``, else ``$XDG_CACHE_HOME/marine_pbc``,
else ``~/.cache/marine_pbc``.  If that directory cannot be created or written
(read-only, or the path is a file), the per-user directory
``<tempdir>/marine_pbc-<uid>`` (private, owned by the user) is used instead,
with one warning; if that is unusable too, the library is built in a fresh
temporary directory that is removed as soon as the library is loaded.

Compiler: ``$CC`` split like a shell command (``CC="ccache gcc"``,
``CC="gcc -O2"``), else ``cc``, else ``gcc``.  The cache key does not include
the compiler: delete the cache directory to rebuild with another one.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import platform
import shlex
import shutil
import stat
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TypeVar

import mujoco

from marine_pbc import resources
from marine_pbc.errors import SimulationError

SOURCE = resources.fastpath_source()
"""The C file of the native callback (``_fastpath.c``); the library's other files are beside it."""

C_FILES = ("_fastpath.c", "_kinematics.c", "_hydrodynamics.c", "_ida_pbc.c", "_controllers.c",
           "_thrusters.c", "_allocation.c", "_faults.c", "_layout.c")
"""The library's translation units, all compiled in one compiler invocation into the one
shared library (one concern each; see ``_internal.h``)."""

H_FILES = ("_mpbc.h", "_internal.h")
"""Its headers: the public one (structures, enums, constants, exported entry points) and
the internal one (hidden cross-file functions, inline linear algebra)."""

C_SOURCES = tuple(SOURCE.with_name(name) for name in C_FILES)
"""The ``.c`` files the compiler gets."""

SOURCES = (*C_SOURCES, *(SOURCE.with_name(name) for name in H_FILES))
"""Every C source of the library (all of them go into the cache key)."""

CFLAGS = ("-O2", "-fPIC", "-shared", "-std=c11", "-ffp-contract=off")
"""Compiler flags.  ``-ffp-contract=off``: no fused multiply-adds, so the C
arithmetic rounds like numpy's scalar arithmetic; no ``-march=native``, so a
cache shared between machines stays valid."""

CHECKSUM_SUFFIX = ".sha256"
"""The checksum file beside a cached library: ``<sha256 hex> <size in bytes>``."""

COMPILE_TIMEOUT_S = 120.0
"""A compiler still running after this long counts as failed (a build takes ~1 s)."""

COMPILING_NOTE = "compiling the fast path once, ~1 s"
"""Announced (through ``notify``) before the compiler runs."""

STALE_TEMP_S = 600.0
"""A build's temporary file older than this is left over from a killed process (a build
takes ~1 s and is stopped after :data:`COMPILE_TIMEOUT_S`) and is removed by the next build."""

MESSAGE_CHARS = 200
"""Compiler output quoted in an error is cut to this many characters (one line)."""

BUILD_INFO: dict = {}
"""Filled by :func:`obtain`: ``path`` (the library loaded), ``compiled`` (bool),
``seconds``, ``cache`` (the directory used, ``None`` for a removed temporary one)."""

Notify = Callable[[str], None]
T = TypeVar("T")


class FastPathUnavailable(SimulationError):
    """The fast path cannot run here (no compiler, failed build, unsupported setup)."""


# ----------------------------------------------------------------------------- inputs
def cache_dir() -> Path:
    """Configured directory of the compiled libraries (see the module docstring)."""
    if os.environ.get("MARINE_PBC_CACHE"):
        return Path(os.environ["MARINE_PBC_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "marine_pbc"


def fallback_dir() -> Path:
    """The per-user cache used when :func:`cache_dir` is not writable."""
    uid = os.getuid() if hasattr(os, "getuid") else os.getpid()
    return Path(tempfile.gettempdir()) / f"marine_pbc-{uid}"


def compiler_command() -> list[str]:
    """The compiler as an argument list (``$CC`` split like a shell, else ``cc``/``gcc``).

    Raises :class:`FastPathUnavailable` (message starting "no C compiler") if there is none.
    """
    cc = os.environ.get("CC", "").strip()
    if not cc:
        exe = shutil.which("cc") or shutil.which("gcc")
        if exe is None:
            raise FastPathUnavailable("no C compiler found (install gcc or set CC)")
        return [exe]
    try:
        argv = shlex.split(cc)
    except ValueError as exc:
        raise FastPathUnavailable(f"no C compiler: CC={cc!r} does not split like a shell "
                                  f"command ({exc})") from None
    exe = shutil.which(argv[0]) if argv else None
    if exe is None:
        raise FastPathUnavailable(f"no C compiler: CC={cc!r} names no executable "
                                  f"({argv[0] if argv else ''!r} not found)")
    return [exe, *argv[1:]]


def compiler() -> list[str] | None:
    """The compiler command, or ``None`` if there is none."""
    try:
        return compiler_command()
    except FastPathUnavailable:
        return None


def mujoco_library() -> tuple[Path, Path]:
    """(include dir, shared library) of the installed mujoco wheel."""
    root = Path(mujoco.__file__).parent
    libs = sorted(root.glob("libmujoco.so*")) + sorted(root.glob("libmujoco*.dylib"))
    if not libs or not (root / "include" / "mujoco" / "mujoco.h").is_file():
        raise FastPathUnavailable(f"the mujoco wheel at {root} ships no headers/library to link")
    return root / "include", libs[0]


def library_key() -> str:
    """Hash of everything the compiled library depends on."""
    _, lib = mujoco_library()
    h = hashlib.sha256()
    for part in (*(src.read_bytes() for src in SOURCES), " ".join(CFLAGS).encode(),
                 mujoco.__version__.encode(),
                 str(lib.resolve()).encode(), platform.machine().encode(), sys.platform.encode()):
        h.update(part)
        h.update(b"\0")
    return h.hexdigest()[:20]


def library_name() -> str:
    """File name of the cached library for this source, mujoco and platform."""
    return f"marine_pbc_fastpath-{library_key()}.so"


# ----------------------------------------------------------------------------- checksums
def _digest(path: Path) -> tuple[str, int]:
    data = path.read_bytes()
    return hashlib.sha256(data).hexdigest(), len(data)


def checksum_path(lib: Path) -> Path:
    """The checksum file of the library ``lib``."""
    return lib.with_name(lib.name + CHECKSUM_SUFFIX)


def verified(lib: Path) -> bool:
    """Whether ``lib`` is a regular file matching its checksum file (size, then SHA-256)."""
    try:
        digest, size = checksum_path(lib).read_text(encoding="ascii").split()
        st = os.stat(lib)
        if not stat.S_ISREG(st.st_mode) or st.st_size != int(size):
            return False
        return _digest(lib)[0] == digest
    except (OSError, ValueError, UnicodeDecodeError):
        return False


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="ascii") as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


# ----------------------------------------------------------------------------- directories
def unusable(directory: Path, *, private: bool = False) -> str | None:
    """Why ``directory`` cannot hold the cache (created if missing), or ``None`` if it can.

    ``private``: it must also be a real directory owned by this user and writable by
    no one else (the fallback lives in the shared temporary directory).
    """
    if (directory.exists() or directory.is_symlink()) and not directory.is_dir():
        return "is not a directory"
    try:
        directory.mkdir(parents=True, exist_ok=True, mode=0o700 if private else 0o777)
        st = os.lstat(directory)
    except OSError as exc:
        return f"cannot be created ({exc.strerror or exc})"
    if stat.S_ISLNK(st.st_mode) and private:
        return "is a symbolic link"
    if not directory.is_dir():
        return "is not a directory"
    if private and hasattr(os, "getuid") and (st.st_uid != os.getuid() or st.st_mode & 0o022):
        return "is not owned by this user or is writable by others"
    if not os.access(directory, os.W_OK | os.X_OK):
        return "is not writable"
    return None


@contextlib.contextmanager
def _locked(directory: Path) -> Iterator[None]:
    """Hold an exclusive advisory lock on ``directory`` (best effort: none if unsupported)."""
    try:
        import fcntl

        fd = os.open(directory, os.O_RDONLY)
    except (ImportError, OSError):
        yield
        return
    try:
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


# ----------------------------------------------------------------------------- compiling
def compile_command(cc: list[str], sources, out: Path, include: Path, lib: Path) -> list[str]:
    """The one compiler invocation that builds the library ``out`` from the ``.c`` files
    ``sources`` (against mujoco's headers in ``include`` and its library ``lib``)."""
    return [*cc, *CFLAGS, f"-I{include}", *(str(src) for src in sources), "-o", str(out),
            f"-L{lib.parent}", f"-l:{lib.name}", f"-Wl,-rpath,{lib.parent}", "-lm"]


def _compile(out: Path, notify: Notify) -> None:
    """Compile the source to ``out``; :class:`FastPathUnavailable` with the compiler's error."""
    include, lib = mujoco_library()
    cc = compiler_command()
    notify(COMPILING_NOTE)
    cmd = compile_command(cc, C_SOURCES, out, include, lib)
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=COMPILE_TIMEOUT_S,
                              stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        raise FastPathUnavailable(f"compiling the fast path failed: {cc[0]} still running "
                                  f"after {COMPILE_TIMEOUT_S:g} s") from None
    except OSError as exc:
        raise FastPathUnavailable(f"compiling the fast path failed: cannot run {cc[0]} "
                                  f"({exc.strerror or exc})") from None
    if proc.returncode != 0:
        lines = [ln.strip() for ln in (proc.stderr + "\n" + proc.stdout).splitlines()
                 if ln.strip()]
        first = next((ln for ln in lines if "error" in ln.lower()), lines[0] if lines else "")
        said = " ".join(first.split())[:MESSAGE_CHARS] or "no message"
        raise FastPathUnavailable(f"compiling the fast path failed: {Path(cc[0]).name} "
                                  f"exited with status {proc.returncode}: {said}")
    if not out.is_file() or out.stat().st_size == 0:
        raise FastPathUnavailable(f"compiling the fast path failed: {Path(cc[0]).name} "
                                  "wrote no library")


def _remove_stale_temporaries(directory: Path) -> None:
    """Delete build and checksum temporaries of killed processes (older than STALE_TEMP_S)."""
    now = time.time()
    for p in [*directory.glob(".build-*.so"), *directory.glob(".tmp-*")]:
        with contextlib.suppress(OSError):
            if now - p.lstat().st_mtime > STALE_TEMP_S:
                p.unlink()


def _build_into(directory: Path, name: str, load: Callable[[Path], T], notify: Notify,
                *, keep: bool) -> T:
    """Compile into a temporary file of ``directory``, load it from there; if ``keep``,
    rename it to ``name`` and write its checksum file (both atomic)."""
    fd, tmp_name = tempfile.mkstemp(prefix=".build-", suffix=".so", dir=directory)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        _compile(tmp, notify)
        digest, size = _digest(tmp)
        loaded = load(tmp)  # from its unique name: never a stale handle of an older file
        if keep:
            final = directory / name
            try:
                os.chmod(tmp, 0o755)  # mkstemp made it private
                os.replace(tmp, final)  # atomic: readers see the old file or the new one
                _atomic_write(checksum_path(final), f"{digest} {size}\n")
            except OSError as exc:
                notify(f"warning: cannot cache the fast path in {directory} "
                       f"({exc.strerror or exc}); it will be compiled again next run")
        return loaded
    finally:
        if tmp.exists():
            tmp.unlink()


def _try_cached(lib: Path, load: Callable[[Path], T], notify: Notify) -> T | None:
    """The loaded cached library if it exists and checks out, else ``None`` (rebuild)."""
    if not (lib.exists() or lib.is_symlink()):
        return None
    if verified(lib):
        try:
            return load(lib)
        except FastPathUnavailable as exc:
            notify(f"warning: the cached fast-path library {lib} does not load ({exc}); "
                   "rebuilding it")
            return None
    notify(f"warning: the cached fast-path library {lib} does not match its checksum "
           "(damaged or foreign); rebuilding it")
    return None


def obtain(load: Callable[[Path], T], notify: Notify | None = None, *,
           force: bool = False) -> T:
    """``load(path)`` of a verified cached library, building and caching it if needed.

    ``load`` must raise :class:`FastPathUnavailable` for a library that is not the
    fast path (missing symbols, wrong layout).  ``notify`` receives one-line notes
    and warnings (the compile announcement, a rebuilt cache, a fallback directory).
    ``force`` rebuilds even if a valid library is cached.  Raises
    :class:`FastPathUnavailable` if there is no usable library and none can be built.
    """
    say: Notify = notify or (lambda _msg: None)
    t0 = time.perf_counter()
    name = library_name()
    primary, fallback = cache_dir(), fallback_dir()

    def done(result: T, path: Path, compiled: bool, cache: Path | None) -> T:
        BUILD_INFO.clear()
        BUILD_INFO.update(path=str(path), compiled=compiled,
                          seconds=time.perf_counter() - t0, cache=cache and str(cache))
        return result

    quiet: Notify = lambda _msg: None  # noqa: E731  (first look: warn only under the lock)
    if not force:  # a read-only cache directory may still hold a valid library
        found = _try_cached(primary / name, load, quiet)
        if found is not None:
            return done(found, primary / name, False, primary)
    why = unusable(primary)
    target: Path | None = primary
    if why is not None:
        if not force:  # built there by an earlier run with the same unusable directory
            found = _try_cached(fallback / name, load, quiet)
            if found is not None:
                return done(found, fallback / name, False, fallback)
        fb_why = unusable(fallback, private=True)
        target = None if fb_why else fallback
        where = (f"caching the fast path in {fallback}" if target else
                 f"{fallback} {fb_why} too; building the fast path in a temporary directory "
                 "that is removed after loading")
        say(f"warning: the cache directory {primary} {why}; {where}")
    if target is None:
        tmpdir = Path(tempfile.mkdtemp(prefix="marine_pbc_build-"))
        try:
            result = _build_into(tmpdir, name, load, say, keep=False)
        finally:
            shutil.rmtree(tmpdir, ignore_errors=True)
        return done(result, tmpdir / name, True, None)
    with _locked(target):
        if not force:  # another process may have built it while we waited
            found = _try_cached(target / name, load, say)
            if found is not None:
                return done(found, target / name, False, target)
        _remove_stale_temporaries(target)
        result = _build_into(target, name, load, say, keep=True)
    return done(result, target / name, True, target)
