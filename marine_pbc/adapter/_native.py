"""Build, cache and load the native fast-path callback (``_fastpath.c``).

The C source is compiled at run time with the machine's C compiler against the
headers and the library shipped in the ``mujoco`` wheel, linked with an rpath
to that library so the loaded code shares MuJoCo's globals (``mjcb_control``)
with the Python bindings.  The shared object goes into an on-disk cache keyed
by a hash of the source, the flags, the MuJoCo version and location and the
platform; it is written to a temporary file and renamed into place, so
concurrent runs never see a half-written library.

Cache directory: ``$MARINE_PBC_CACHE``, else ``$XDG_CACHE_HOME/marine_pbc``,
else ``~/.cache/marine_pbc``.  Compiler: ``$CC``, else ``cc``, else ``gcc``.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from ctypes import POINTER, c_double, c_int, c_long, c_void_p
from pathlib import Path

import mujoco

from marine_pbc.errors import SimulationError

SOURCE = Path(__file__).with_name("_fastpath.c")
"""The C source of the native callback."""

CFLAGS = ("-O2", "-fPIC", "-shared", "-std=c11", "-ffp-contract=off")
"""Compiler flags.  ``-ffp-contract=off``: no fused multiply-adds, so the C
arithmetic rounds like numpy's scalar arithmetic; no ``-march=native``, so a
cache shared between machines stays valid."""

MAXM = 16
MAXQ = 36

STATUS = {
    0: "ok", 1: "diverged", 2: "singular", 3: "stage time differs from the table",
    4: "row outside the filled tables", 5: "non-finite control force",
    6: "unexpected number of callback calls", 7: "mass matrix not positive definite",
    8: "record full", 9: "sampled controller called before its first sample",
    10: "MuJoCo reset the state", 11: "thruster command beyond bounds",
}
"""Status codes of the C context (see the enum in ``_fastpath.c``)."""


class FastPathUnavailable(SimulationError):
    """The fast path cannot run here (no compiler, failed build, unsupported setup)."""


_D = POINTER(c_double)


class Ctx(ctypes.Structure):
    """Mirror of ``mpbc_ctx`` in ``_fastpath.c`` (same order; size checked at load)."""

    _fields_ = [
        ("n", c_int), ("free_joint", c_int), ("m", c_int), ("n_int", c_int), ("rk4", c_int),
        ("sampled", c_int), ("every", c_int), ("has_noise", c_int),
        ("thr_id", c_int * MAXM), ("int_id", c_int * 6), ("int_act", c_int * 6),
        ("dofs", c_int * 6),
        ("M_A", c_double * 36), ("D_lin", c_double * 36), ("n_quad", c_int),
        ("quad_i", c_int * MAXQ), ("quad_j", c_int * MAXQ), ("quad_k", c_int * MAXQ),
        ("quad_v", c_double * MAXQ), ("buoyancy", c_double), ("r_b", c_double * 3),
        ("c_M6", c_double * 36), ("c_D_lin", c_double * 36), ("c_n_quad", c_int),
        ("c_quad_i", c_int * MAXQ), ("c_quad_j", c_int * MAXQ), ("c_quad_k", c_int * MAXQ),
        ("c_quad_v", c_double * MAXQ), ("c_W", c_double), ("c_B", c_double),
        ("c_r_g", c_double * 3), ("c_r_b", c_double * 3),
        ("M", c_double * 36), ("M_inv", c_double * 36), ("S11", c_double * 36),
        ("S22", c_double * 36), ("S33", c_double * 36), ("K_I", c_double * 36),
        ("K_d", c_double * 36), ("hess_Vd", c_double * 36), ("S11_hess", c_double * 36),
        ("M_K_I", c_double * 36), ("S22S33T_K_I", c_double * 36), ("alpha_mat", c_double * 36),
        ("sin_margin", c_double), ("period", c_double), ("B_pinv", c_double * (MAXM * 6)),
        ("tab_t", _D), ("tab_ref", _D), ("tab_body", _D), ("tab_ned", _D), ("tab_len", c_long),
        ("tab_noise", _D), ("tab_dbar", _D), ("tab_row0", c_long), ("tab_rows", c_long),
        ("rec_t", _D), ("rec_eta", _D), ("rec_nu", _D), ("rec_eta_ref", _D), ("rec_error", _D),
        ("rec_tau_c", _D), ("rec_thrust", _D), ("rec_zeta", _D), ("rec_Hd", _D),
        ("rec_tau_d", _D), ("rec_rows", c_long),
        ("data", c_void_p), ("row", c_long), ("stage", c_int),
        ("eta_prev", c_double * 6), ("noise_eta", c_double * 6), ("noise_nu", c_double * 6),
        ("zeta", c_double * 6), ("held_zeta", c_double * 6), ("u_held", c_double * MAXM),
        ("tau_held", c_double * 6), ("have_u", c_int), ("divergence", c_double),
        ("status", c_int), ("status_t", c_double), ("status_val", c_double),
        ("calls", c_long), ("written", c_long), ("time0", c_double), ("h", c_double),
        ("has_current", c_int), ("n_cur", c_int), ("tab_cur", _D), ("rec_cur", _D),
    ]


CALLBACK_TYPE = ctypes.CFUNCTYPE(None, c_void_p, c_void_p)


def cache_dir() -> Path:
    """Directory of the compiled libraries (see the module docstring)."""
    if os.environ.get("MARINE_PBC_CACHE"):
        return Path(os.environ["MARINE_PBC_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "marine_pbc"


def compiler() -> str | None:
    """The C compiler to use, or ``None`` if there is none."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc) or (cc if os.path.isfile(cc) else None)
    return shutil.which("cc") or shutil.which("gcc")


def _mujoco_library() -> tuple[Path, Path]:
    """(include dir, shared library) of the installed mujoco wheel."""
    root = Path(mujoco.__file__).parent
    libs = sorted(root.glob("libmujoco.so*")) + sorted(root.glob("libmujoco*.dylib"))
    if not libs or not (root / "include" / "mujoco" / "mujoco.h").is_file():
        raise FastPathUnavailable(f"the mujoco wheel at {root} ships no headers/library to link")
    return root / "include", libs[0]


def library_key() -> str:
    """Hash of everything the compiled library depends on."""
    include, lib = _mujoco_library()
    h = hashlib.sha256()
    for part in (SOURCE.read_bytes(), " ".join(CFLAGS).encode(), mujoco.__version__.encode(),
                 str(lib.resolve()).encode(), platform.machine().encode(), sys.platform.encode()):
        h.update(part)
        h.update(b"\0")
    return h.hexdigest()[:20]


BUILD_INFO: dict = {}
"""Filled by :func:`build`: ``path``, ``compiled`` (bool), ``seconds``."""


def build(force: bool = False) -> Path:
    """The path of the compiled library, compiling it if it is not cached.

    Raises :class:`FastPathUnavailable` if there is no compiler or it fails.
    """
    t0 = time.perf_counter()
    include, lib = _mujoco_library()
    target_dir = cache_dir()
    path = target_dir / f"marine_pbc_fastpath-{library_key()}.so"
    if path.is_file() and not force:
        BUILD_INFO.update(path=str(path), compiled=False, seconds=time.perf_counter() - t0)
        return path
    cc = compiler()
    if cc is None:
        raise FastPathUnavailable("no C compiler found (install gcc or set CC)")
    try:
        target_dir.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=".so", dir=target_dir)
    except OSError:  # unwritable cache: build in a private temporary directory
        target_dir = Path(tempfile.mkdtemp(prefix="marine_pbc_"))
        path = target_dir / path.name
        fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=".so", dir=target_dir)
    os.close(fd)
    cmd = [cc, *CFLAGS, f"-I{include}", str(SOURCE), "-o", tmp, f"-L{lib.parent}",
           f"-l:{lib.name}", f"-Wl,-rpath,{lib.parent}", "-lm"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        if proc.returncode != 0:
            first = next((ln for ln in proc.stderr.splitlines() if "error" in ln), proc.stderr)
            raise FastPathUnavailable(f"compiling the fast path failed: {first.strip()[:200]}")
        os.chmod(tmp, 0o755)  # mkstemp made it private
        os.replace(tmp, path)  # atomic: concurrent builders each rename a complete file
    except (OSError, subprocess.SubprocessError) as exc:
        raise FastPathUnavailable(f"compiling the fast path failed: {exc}") from exc
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    BUILD_INFO.update(path=str(path), compiled=True, seconds=time.perf_counter() - t0)
    return path


class Native:
    """The loaded library: the callback pointer and the entry points."""

    def __init__(self, path: Path) -> None:
        lib = ctypes.CDLL(str(path))
        lib.mpbc_ctx_size.restype = c_long
        if lib.mpbc_ctx_size() != ctypes.sizeof(Ctx):
            raise FastPathUnavailable(
                f"fast-path context layout mismatch (C {lib.mpbc_ctx_size()} bytes, "
                f"Python {ctypes.sizeof(Ctx)}): rebuild with "
                "marine_pbc.adapter._native.build(force=True)"
            )
        lib.mpbc_set_ctx.argtypes = [c_void_p]
        lib.mpbc_set_ctx.restype = None
        lib.mpbc_installed.restype = c_void_p
        lib.mpbc_callback_address.restype = c_void_p
        lib.mpbc_run_steps.argtypes = [c_void_p, c_void_p, c_long]
        lib.mpbc_run_steps.restype = c_long
        lib.mpbc_finish.argtypes = [c_void_p, c_void_p]
        lib.mpbc_finish.restype = c_int
        self.lib = lib
        self.path = path
        self.callback = CALLBACK_TYPE(lib.mpbc_callback_address())
        self.callback_address = lib.mpbc_callback_address()

    def installed(self) -> int | None:
        """Address of the ``mjcb_control`` MuJoCo currently has (as seen from C)."""
        return self.lib.mpbc_installed()


_LOADED: Native | None = None


def load() -> Native:
    """Build (or find in the cache) and load the library once per process."""
    global _LOADED
    if _LOADED is None:
        try:
            _LOADED = Native(build())
        except OSError as exc:
            raise FastPathUnavailable(f"cannot load the fast-path library: {exc}") from exc
    return _LOADED
