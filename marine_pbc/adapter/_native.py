"""Load the native fast-path callback (``_fastpath.c``) and mirror its context.

The C source is compiled at run time with the machine's C compiler against the
headers and the library shipped in the ``mujoco`` wheel, linked with an rpath
to that library so the loaded code shares MuJoCo's globals (``mjcb_control``)
with the Python bindings.  Building and the self-healing on-disk cache (checksum
beside each library, rebuilt when it does not match, fallback directory,
concurrent first runs) are in :mod:`._build`; this module checks that a library
is the fast path (its entry points and the context size) and loads it once per
process.
"""

from __future__ import annotations

import ctypes
from ctypes import POINTER, c_double, c_int, c_long, c_void_p
from pathlib import Path

from marine_pbc.adapter._build import (  # noqa: F401  (re-exported)
    BUILD_INFO,
    CFLAGS,
    COMPILING_NOTE,
    SOURCE,
    SOURCES,
    FastPathUnavailable,
    Notify,
    cache_dir,
    compiler,
    compiler_command,
    library_key,
    obtain,
)

MAXM = 16
MAXQ = 36
MAXPTS = 64
"""Points of a user thrust table (``MPBC_MAXPTS``, ``thrusters.T200_TABLE_POINTS_MAX``)."""

STATUS = {
    0: "ok", 1: "diverged", 2: "singular", 3: "stage time differs from the table",
    4: "row outside the filled tables", 5: "non-finite control force",
    6: "unexpected number of callback calls", 7: "mass matrix not positive definite",
    8: "record full", 9: "sampled controller called before its first sample",
    10: "MuJoCo reset the state", 11: "thruster command beyond bounds",
}
"""Status codes of the C context (see the enum in ``_fastpath.c``)."""

ENTRY_POINTS = ("mpbc_ctx_size", "mpbc_set_ctx", "mpbc_installed", "mpbc_callback_address",
                "mpbc_run_steps", "mpbc_finish", "mpbc_callback")
"""Symbols a library must export to be the fast path (checked right after loading)."""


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
        ("status_eta", c_double * 6), ("status_nu", c_double * 6), ("status_u", c_double * MAXM),
        ("calls", c_long), ("written", c_long), ("time0", c_double), ("h", c_double),
        ("act", c_void_p),
        ("has_current", c_int), ("n_cur", c_int), ("tab_cur", _D), ("rec_cur", _D),
        ("ctrl_type", c_int), ("b_feed_forward", c_int), ("b_anti_windup", c_int),
        ("b_integral", c_int), ("b_Kp", c_double * 36), ("b_Kd", c_double * 36),
        ("b_Ki", c_double * 36), ("b_Lambda", c_double * 36), ("feasible_rtol", c_double),
    ]


class Act(ctypes.Structure):
    """Mirror of ``mpbc_act`` in ``_thrusters.c``: allocation and thruster model constants."""

    _fields_ = [
        ("saturate", c_int), ("k_null", c_int), ("B", c_double * (6 * MAXM)),
        ("B_pinv", c_double * (MAXM * 6)), ("lo", c_double * MAXM), ("hi", c_double * MAXM),
        ("fixed", c_int * MAXM), ("null_row", c_int * MAXM), ("N", c_double * (MAXM * MAXM)),
        ("norm_B", c_double), ("bound_tol", c_double), ("bound_tol2", c_double),
        ("kkt_rtol", c_double), ("pinv_tab", _D),
        ("model", c_int), ("n_pts", c_int), ("tab_c", c_double * MAXPTS),
        ("tab_f", c_double * MAXPTS), ("cmd_lo", c_double * MAXM), ("cmd_hi", c_double * MAXM),
        ("frc_lo", c_double * MAXM), ("frc_hi", c_double * MAXM), ("dead_band", c_double),
        ("has_rate", c_int), ("rate_limit", c_double), ("rate_state", c_double * MAXM),
        ("commit", c_int), ("step_t", c_double), ("rec_cmd", _D), ("faults", c_void_p),
    ]


MAXF = 16
"""Most faults of one run on the fast path (``MPBC_MAXF`` in ``_faults.c``)."""


class Faults(ctypes.Structure):
    """Mirror of ``mpbc_faults`` in ``_faults.c``: fault windows, state, fault-aware allocators."""

    _fields_ = [
        ("n_f", c_int), ("thr", c_int * MAXF), ("kind", c_int * MAXF),
        ("has_value", c_int * MAXF), ("value", c_double * MAXF), ("start", c_double * MAXF),
        ("end", c_double * MAXF), ("flags", c_int * MAXF), ("latched", c_int * MAXF),
        ("held", c_double * MAXF), ("last", c_double * MAXM), ("aware", c_int),
        ("n_states", c_int), ("state", c_int), ("state_mask", c_int * (2 * MAXF + 1)),
        ("alloc", c_void_p),
    ]


CALLBACK_TYPE = ctypes.CFUNCTYPE(None, c_void_p, c_void_p)


def build(force: bool = False, notify: Notify | None = None) -> Path:
    """The path of the verified cached library, compiling it if needed (see :mod:`._build`).

    Raises :class:`FastPathUnavailable` if there is no compiler or it fails.
    """
    obtain(Native, notify, force=force)
    return Path(BUILD_INFO["path"])


class Native:
    """The loaded library: the callback pointer and the entry points."""

    def __init__(self, path: Path) -> None:
        try:
            lib = ctypes.CDLL(str(path))
        except OSError as exc:
            raise FastPathUnavailable(f"cannot load {path}: {exc}") from None
        missing = [name for name in ENTRY_POINTS if not hasattr(lib, name)]
        if missing:
            raise FastPathUnavailable(f"{path} is not the fast-path library (it exports no "
                                      f"{', '.join(missing)})")
        # the C structures and their ctypes mirrors must have the same layout
        for what, size, mirror in (("context", lib.mpbc_ctx_size, Ctx),
                                   ("allocation/thruster", lib.mpbc_act_size, Act),
                                   ("fault", lib.mpbc_faults_size, Faults)):
            size.restype = c_long
            if size() != ctypes.sizeof(mirror):
                raise FastPathUnavailable(
                    f"fast-path {what} layout mismatch (C {size()} bytes, Python "
                    f"{ctypes.sizeof(mirror)}) in {path}: rebuild with "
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
        lib.mpbc_allocate.argtypes = [c_void_p, c_int, c_int, _D, _D]
        lib.mpbc_allocate.restype = None
        lib.mpbc_thrusters_apply.argtypes = [c_void_p, c_int, _D, c_int, c_double, c_double, _D, _D]
        lib.mpbc_thrusters_apply.restype = None
        self.lib = lib
        self.path = path
        self.callback = CALLBACK_TYPE(lib.mpbc_callback_address())
        self.callback_address = lib.mpbc_callback_address()

    def installed(self) -> int | None:
        """Address of the ``mjcb_control`` MuJoCo currently has (as seen from C)."""
        return self.lib.mpbc_installed()


_LOADED: Native | None = None


def load(notify: Notify | None = None) -> Native:
    """Find in the cache (or build) and load the library, once per process.

    ``notify`` receives one-line notes and warnings while the library is obtained:
    :data:`COMPILING_NOTE` before a compile, a rebuilt damaged cache, a fallback
    cache directory.
    """
    global _LOADED
    if _LOADED is None:
        native = obtain(Native, notify)
        native.path = Path(BUILD_INFO["path"])
        _LOADED = native
    return _LOADED
