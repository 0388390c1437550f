"""Load the native fast-path library (``_fastpath.c`` and the files beside it) and mirror
its context.

The C source is compiled at run time with the machine's C compiler against the
headers and the library shipped in the ``mujoco`` wheel, linked with an rpath
to that library so the loaded code shares MuJoCo's globals (``mjcb_control``)
with the Python bindings.  Building and the self-healing on-disk cache (checksum
beside each library, rebuilt when it does not match, fallback directory,
concurrent first runs) are in :mod:`._build`; this module checks that a library
is the fast path (its entry points, its structures field by field, its enums and its
shared constants) and loads it once per process.
"""

from __future__ import annotations

import ctypes
from ctypes import POINTER, c_char_p, c_double, c_int, c_long, c_void_p
from enum import IntEnum
from pathlib import Path

from marine_pbc.sim.native._build import (  # noqa: F401  (re-exported)
    BUILD_INFO,
    C_SOURCES,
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
"""Most thrusters (``MPBC_MAXM`` in ``_mpbc.h``)."""

MAXQ = 36
"""Most quadratic damping terms (``MPBC_MAXQ``)."""

MAXPTS = 64
"""Points of a user thrust table (``MPBC_MAXPTS``, ``thrusters.T200_TABLE_POINTS_MAX``)."""

MAXF = 16
"""Most faults of one run on the fast path (``MPBC_MAXF`` in ``_mpbc.h``)."""

MAX_COMMAND = 1e6
"""|thruster command| at or above this counts as divergence in C (``MPBC_MAX_COMMAND``,
``adapter.simulator.DIVERGENCE_COMMAND``)."""

INVERSE_MAX_ITER = 200
"""Iterations of the T200 inverse in C (``MPBC_INV_ITER``, ``thrusters.INVERSE_MAX_ITER``)."""

RK4_STRIDE = 3
"""Time-table entries per RK4 step: t, t + h/2, t + h (``MPBC_RK4_STRIDE``;
``_tables.stage_times``)."""

RK4_ENTRIES = (0, 1, 1, 2)
"""The entry (of the :data:`RK4_STRIDE`) each of RK4's four stages reads
(``MPBC_RK4_ENTRY_0..3``)."""

CONSTANTS = {
    "MAXM": MAXM, "MAXQ": MAXQ, "MAXPTS": MAXPTS, "MAXF": MAXF, "MAXFS": 2 * MAXF + 1,
    "MAX_COMMAND": MAX_COMMAND, "INVERSE_MAX_ITER": INVERSE_MAX_ITER, "TINY_REL": 1e-12,
    "RK4_STRIDE": RK4_STRIDE, **{f"RK4_ENTRY_{k}": e for k, e in enumerate(RK4_ENTRIES)},
}
"""The constants C and Python share (``MPBC_CONSTANT_LIST`` in ``_mpbc.h``; checked at
load).  ``TINY_REL`` is the literal 1e-12 of ``Allocator._min_norm``."""


class Status(IntEnum):
    """Status of a run (``MPBC_STATUS_LIST`` in ``_mpbc.h``; checked at load)."""

    OK = 0
    DIVERGED = 1
    SINGULAR = 2
    TIME = 3
    TABLE = 4
    NONFINITE = 5
    STAGES = 6
    CHOLESKY = 7
    ROWS = 8
    NOSAMPLE = 9
    MJRESET = 10
    COMMAND = 11
    CONTROLLER = 12


class ThrusterModelId(IntEnum):
    """``mpbc_act.model`` (``MPBC_THRUSTER_LIST`` in ``_mpbc.h``; checked at load)."""

    NONE = 0
    IDEAL = 1
    T200 = 2
    TABLE = 3


class FaultKind(IntEnum):
    """``mpbc_faults.kind`` (``MPBC_FAULT_LIST`` in ``_mpbc.h``; checked at load)."""

    LOST = 0
    STUCK = 1
    EFFICIENCY = 2


class ControllerType(IntEnum):
    """``mpbc_ctx.ctrl_type`` (``MPBC_CONTROLLER_LIST`` in ``_mpbc.h``; checked at load)."""

    IDA_PBC = 0
    PID = 1
    BACKSTEPPING = 2
    PD = 3
    EXTERNAL = 4


STATUS = {
    Status.OK: "ok", Status.DIVERGED: "diverged", Status.SINGULAR: "singular",
    Status.TIME: "stage time differs from the table",
    Status.TABLE: "row outside the filled tables",
    Status.NONFINITE: "non-finite control force",
    Status.STAGES: "unexpected number of callback calls",
    Status.CHOLESKY: "mass matrix not positive definite", Status.ROWS: "record full",
    Status.NOSAMPLE: "sampled controller called before its first sample",
    Status.MJRESET: "MuJoCo reset the state",
    Status.COMMAND: "thruster command beyond bounds",
    Status.CONTROLLER: "unknown controller type",
}
"""What each :class:`Status` means, as the error messages say it."""

ENUMS = ((0, Status), (1, ThrusterModelId), (2, FaultKind), (3, ControllerType))
"""``mpbc_enum`` ids (``MPBC_ENUM_*`` in ``_mpbc.h``) and the IntEnum that mirrors each."""

ENTRY_POINTS = ("mpbc_ctx_size", "mpbc_installed", "mpbc_callback_address",
                "mpbc_run_steps", "mpbc_run_batch", "mpbc_observe", "mpbc_finish",
                "mpbc_callback", "mpbc_layout", "mpbc_enum",
                "mpbc_constants", "mpbc_control_law", "mpbc_control_energy",
                "mpbc_control_after_allocation", "mpbc_water_force", "mpbc_allocate",
                "mpbc_thrusters_apply")
"""Symbols a library must export to be the fast path (checked right after loading)."""


_D = POINTER(c_double)


class Ctx(ctypes.Structure):
    """Mirror of ``mpbc_ctx`` (``MPBC_CTX_FIELDS`` in ``_mpbc.h``; checked field by field)."""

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
        ("ext_thrusters", c_int), ("ext_ready", c_int), ("ext_due", c_int),
        ("ext_cmd", c_double * MAXM), ("ext_Hd", c_double), ("obs_row", c_long),
        ("obs_t", c_double), ("obs_eta", c_double * 6), ("obs_nu", c_double * 6),
        ("obs_true_eta", c_double * 6), ("obs_true_nu", c_double * 6),
        ("obs_ref", c_double * 18),
    ]


class Act(ctypes.Structure):
    """Mirror of ``mpbc_act`` (``MPBC_ACT_FIELDS`` in ``_mpbc.h``): allocation and thruster
    model constants."""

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


class Faults(ctypes.Structure):
    """Mirror of ``mpbc_faults`` (``MPBC_FAULTS_FIELDS`` in ``_mpbc.h``): fault windows, state,
    fault-aware allocators."""

    _fields_ = [
        ("n_f", c_int), ("thr", c_int * MAXF), ("kind", c_int * MAXF),
        ("has_value", c_int * MAXF), ("value", c_double * MAXF), ("start", c_double * MAXF),
        ("end", c_double * MAXF), ("flags", c_int * MAXF), ("latched", c_int * MAXF),
        ("held", c_double * MAXF), ("last", c_double * MAXM), ("aware", c_int),
        ("n_states", c_int), ("state", c_int), ("state_mask", c_int * (2 * MAXF + 1)),
        ("alloc", c_void_p),
    ]


CALLBACK_TYPE = ctypes.CFUNCTYPE(None, c_void_p, c_void_p)


class CField(ctypes.Structure):
    """``mpbc_field``: one field of a C structure as the compiler laid it out."""

    _fields_ = [("name", c_char_p), ("type", c_char_p), ("offset", c_long), ("size", c_long)]


class CEnumMember(ctypes.Structure):
    """``mpbc_enum_member``: one member of a C enum (its Python name and value)."""

    _fields_ = [("name", c_char_p), ("value", c_long)]


class CConstant(ctypes.Structure):
    """``mpbc_constant``: one constant C and Python share (its Python name and value)."""

    _fields_ = [("name", c_char_p), ("value", c_double)]


LAYOUTS = ((0, "mpbc_ctx", Ctx), (1, "mpbc_act", Act), (2, "mpbc_faults", Faults))
"""``mpbc_layout`` ids (``MPBC_LAYOUT_*`` in ``_mpbc.h``), C names and ctypes mirrors
(``<C name>_size()`` gives each structure's ``sizeof``)."""

_C_TYPES = {c_int: "int", c_long: "long", c_double: "double", _D: "double *"}
"""The C element type each ctypes type stands for (``c_void_p``: any pointer)."""


def _element(ctype: type) -> type:
    while issubclass(ctype, ctypes.Array):
        ctype = ctype._type_
    return ctype


def _table(lib: ctypes.CDLL, which: int | None, function: str, limit: int = 1000) -> list:
    entries = getattr(lib, function)(*(() if which is None else (which,)))
    rows = []
    while entries and entries[len(rows)].name is not None and len(rows) < limit:
        rows.append(entries[len(rows)])
    return rows


def mirror_mismatch(c_fields: list[tuple[str, str, int, int]], mirror: type) -> str | None:
    """The first difference between a C field table and a ctypes mirror, or ``None``.

    ``c_fields`` are (name, C element type, offset, size) in declaration order; the mirror
    must have the same fields in the same order, each with the same offset and size and
    an element type that stands for the C one (``c_void_p`` for any pointer).
    """
    py = [(name, ctype) for name, ctype in mirror._fields_]
    for k in range(max(len(py), len(c_fields))):
        if k >= len(py):
            return f"{mirror.__name__} lacks field {c_fields[k][0]!r} (#{k} in C)"
        if k >= len(c_fields):
            return f"{mirror.__name__}.{py[k][0]} (#{k}) is not in the C structure"
        name, ctype = py[k]
        c_name, c_type, c_offset, c_size = c_fields[k]
        field = getattr(mirror, name)
        element = _element(ctype)
        if name != c_name:
            return f"field #{k} is {name!r} in {mirror.__name__}, {c_name!r} in C"
        wanted = _C_TYPES.get(element)
        if (wanted is None and not (element is c_void_p and c_type.endswith("*"))) or \
                (wanted is not None and wanted != c_type):
            return f"{mirror.__name__}.{name} is {element.__name__}, C has {c_type!r}"
        if (field.offset, field.size) != (c_offset, c_size):
            return (f"{mirror.__name__}.{name} at offset {field.offset} size {field.size}, "
                    f"C at offset {c_offset} size {c_size}")
    return None


def layout_mismatch(lib: ctypes.CDLL) -> str | None:
    """The first difference between the library's structures and their mirrors, or None."""
    for which, c_name, mirror in LAYOUTS:
        rows = [(f.name.decode(), f.type.decode(), f.offset, f.size)
                for f in _table(lib, which, "mpbc_layout")]
        if not rows:
            return f"the library exports no layout of {c_name}"
        problem = mirror_mismatch(rows, mirror)
        if problem:
            return f"{c_name}: {problem}"
        size = getattr(lib, f"{c_name}_size")
        size.restype = c_long
        if size() != ctypes.sizeof(mirror):  # trailing padding
            return f"{c_name} is {size()} bytes in C, {ctypes.sizeof(mirror)} in Python"
    return None


def enum_mismatch(lib: ctypes.CDLL) -> str | None:
    """The first difference between the library's enums and the IntEnums, or None."""
    for which, enum in ENUMS:
        c_members = {m.name.decode(): m.value for m in _table(lib, which, "mpbc_enum")}
        py_members = {m.name: int(m) for m in enum}
        if c_members != py_members:
            return f"{enum.__name__} is {py_members}, C has {c_members}"
    return None


def constant_mismatch(lib: ctypes.CDLL) -> str | None:
    """The first difference between the library's shared constants and :data:`CONSTANTS`."""
    c_values = {k.name.decode(): k.value for k in _table(lib, None, "mpbc_constants")}
    if c_values != CONSTANTS:
        diff = sorted(k for k in {*c_values, *CONSTANTS} if c_values.get(k) != CONSTANTS.get(k))
        return ("constants differ: " + ", ".join(
            f"{k} is {CONSTANTS.get(k)!r} in Python, {c_values.get(k)!r} in C" for k in diff))
    return None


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
        lib.mpbc_layout.restype = POINTER(CField)
        lib.mpbc_layout.argtypes = [c_int]
        lib.mpbc_enum.restype = POINTER(CEnumMember)
        lib.mpbc_enum.argtypes = [c_int]
        lib.mpbc_constants.restype = POINTER(CConstant)
        lib.mpbc_constants.argtypes = []
        problem = layout_mismatch(lib) or enum_mismatch(lib) or constant_mismatch(lib)
        if problem:
            raise FastPathUnavailable(
                f"fast-path library {path} does not match its Python mirror: {problem}; "
                "rebuild with marine_pbc.sim.native._native.build(force=True)")
        lib.mpbc_installed.restype = c_void_p
        lib.mpbc_callback_address.restype = c_void_p
        lib.mpbc_run_steps.argtypes = [c_void_p, c_void_p, c_void_p, c_long]
        lib.mpbc_run_steps.restype = c_long
        lib.mpbc_run_batch.argtypes = [c_int, c_void_p, c_void_p, c_void_p, c_long, c_void_p]
        lib.mpbc_run_batch.restype = None
        lib.mpbc_observe.argtypes = [c_void_p, c_void_p, c_void_p]
        lib.mpbc_observe.restype = c_int
        lib.mpbc_finish.argtypes = [c_void_p, c_void_p, c_void_p]
        lib.mpbc_finish.restype = c_int
        lib.mpbc_allocate.argtypes = [c_void_p, c_int, c_int, _D, _D]
        lib.mpbc_allocate.restype = None
        lib.mpbc_thrusters_apply.argtypes = [c_void_p, c_int, _D, c_int, c_double, c_double, _D, _D]
        lib.mpbc_thrusters_apply.restype = None
        lib.mpbc_control_law.argtypes = [c_void_p, _D, _D, _D, _D, _D, _D]
        lib.mpbc_control_law.restype = c_int
        lib.mpbc_control_energy.argtypes = [c_void_p, _D, _D, _D, _D, _D]
        lib.mpbc_control_energy.restype = c_double
        lib.mpbc_control_after_allocation.argtypes = [c_void_p, _D, _D, _D, _D]
        lib.mpbc_control_after_allocation.restype = None
        lib.mpbc_water_force.argtypes = [c_void_p, _D, _D, _D, _D]
        lib.mpbc_water_force.restype = None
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
