"""The ctypes mirrors of the native context agree with the C structures field by field.

The C structures and enums are written once, as X-macro lists in ``_mpbc.h``; the library
exports their field tables (name, C type, offset, size) and enum members, and loading it
compares them with ``_native.Ctx``/``Act``/``Faults`` and the IntEnums. Two fields of the
same size swapped on one side (S22/S33, c_W/c_B) keep the total size, so a size check
alone passes them; these tests show the field-by-field check does not.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import pytest

from marine_pbc.sim.native import _build, _native

NATIVE = _native.load()


def _c_rows(lib: ctypes.CDLL, which: int) -> list[tuple[str, str, int, int]]:
    return [(f.name.decode(), f.type.decode(), f.offset, f.size)
            for f in _native._table(lib, which, "mpbc_layout")]


def _swapped(mirror: type, a: str, b: str) -> type:
    """A copy of ``mirror`` with fields ``a`` and ``b`` exchanged (names and types)."""
    fields = list(mirror._fields_)
    i = next(k for k, f in enumerate(fields) if f[0] == a)
    j = next(k for k, f in enumerate(fields) if f[0] == b)
    fields[i], fields[j] = fields[j], fields[i]
    return type(f"Swapped{mirror.__name__}", (ctypes.Structure,), {"_fields_": fields})


def test_loaded_library_matches_every_mirror_field_by_field():
    assert _native.layout_mismatch(NATIVE.lib) is None
    assert _native.enum_mismatch(NATIVE.lib) is None
    # the tables are complete: every Python field is listed, in order
    for which, _, mirror in _native.LAYOUTS:
        assert [r[0] for r in _c_rows(NATIVE.lib, which)] == [f[0] for f in mirror._fields_]


@pytest.mark.parametrize(("which", "mirror", "a", "b"), [
    (0, _native.Ctx, "S22", "S33"),
    (0, _native.Ctx, "c_W", "c_B"),
    (0, _native.Ctx, "tab_len", "tab_noise"),   # long and pointer: same size, other type
    (1, _native.Act, "lo", "hi"),
    (2, _native.Faults, "start", "end"),
])
def test_same_size_fields_swapped_in_python_are_caught(which, mirror, a, b):
    mutant = _swapped(mirror, a, b)
    assert ctypes.sizeof(mutant) == ctypes.sizeof(mirror)  # a size check would pass it
    problem = _native.mirror_mismatch(_c_rows(NATIVE.lib, which), mutant)
    assert problem is not None and a in problem


def test_retyped_field_is_caught():
    fields = [(n, ctypes.c_long if n == "period" else t) for n, t in _native.Ctx._fields_]
    mutant = type("RetypedCtx", (ctypes.Structure,), {"_fields_": fields})
    problem = _native.mirror_mismatch(_c_rows(NATIVE.lib, 0), mutant)
    assert problem is not None and "period" in problem and "double" in problem


def test_enum_value_changed_in_python_is_caught(monkeypatch):
    from enum import IntEnum

    class Swapped(IntEnum):
        IDA_PBC = 0
        PID = 2
        BACKSTEPPING = 1

    monkeypatch.setattr(_native, "ENUMS", ((3, Swapped),))
    problem = _native.enum_mismatch(NATIVE.lib)
    assert problem is not None and "PID" in problem


@pytest.mark.skipif(_build.compiler() is None, reason="no C compiler")
def test_same_size_fields_swapped_in_the_c_header_are_caught(tmp_path):
    """A library built from a header whose S22 and S33 lines are exchanged fails the check
    (the C-side mutant; compiled once, ~1 s)."""
    src = tmp_path / "src"
    shutil.copytree(_build.SOURCE.parent, src,
                    ignore=shutil.ignore_patterns("*.py", "__pycache__"))
    header = (src / "_mpbc.h").read_text()
    s22, s33 = "  A(double, S22, 36) \\\n", "  A(double, S33, 36) \\\n"
    assert header.count(s22) == 1 and header.count(s33) == 1
    (src / "_mpbc.h").write_text(header.replace(s22, "@@").replace(s33, s22).replace("@@", s33))
    include, lib = _build.mujoco_library()
    out = tmp_path / "mutant.so"
    subprocess.run(_build.compile_command(_build.compiler(),
                                          [src / p.name for p in _build.C_SOURCES],
                                          out, include, lib), check=True, capture_output=True)
    mutant = ctypes.CDLL(str(out))
    mutant.mpbc_layout.restype = ctypes.POINTER(_native.CField)
    mutant.mpbc_layout.argtypes = [ctypes.c_int]
    mutant.mpbc_enum.restype = ctypes.POINTER(_native.CEnumMember)
    mutant.mpbc_enum.argtypes = [ctypes.c_int]
    problem = _native.layout_mismatch(mutant)
    assert problem is not None and "S22" in problem
    with pytest.raises(_native.FastPathUnavailable, match="does not match its Python mirror"):
        _native.Native(out)


def test_shared_constants_match_at_load():
    """The limits, the divergence bound and the RK4 table layout the C code uses are the
    ones Python has (``mpbc_constants`` against ``_native.CONSTANTS``)."""
    assert _native.constant_mismatch(NATIVE.lib) is None
    rows = {k.name.decode(): k.value for k in _native._table(NATIVE.lib, None, "mpbc_constants")}
    assert rows == _native.CONSTANTS
    assert rows["MAXM"] == len(_native.Ctx().thr_id)  # the mirror is sized by it


@pytest.mark.parametrize("name, value", [("MAXM", 12), ("MAX_COMMAND", 1e5),
                                         ("RK4_ENTRY_2", 2)])
def test_constant_changed_in_python_is_caught(monkeypatch, name, value):
    monkeypatch.setitem(_native.CONSTANTS, name, value)
    problem = _native.constant_mismatch(NATIVE.lib)
    assert problem is not None and name in problem


def test_python_owners_of_the_shared_constants_agree():
    """Each constant C shares with Python is the value of the Python module that owns it:
    the divergence bound of the clean simulator, the thruster model's table size and
    inverse iterations, and the RK4 layout of the time tables (entry RK4_STRIDE k +
    RK4_ENTRIES[s] of ``stage_times`` is stage s of step k, at t_k + c_s h)."""
    from marine_pbc.actuation import thrusters
    from marine_pbc.sim.mujoco.simulator import DIVERGENCE_COMMAND
    from marine_pbc.sim.native import _tables

    assert _native.MAX_COMMAND == DIVERGENCE_COMMAND
    assert _native.MAXPTS == thrusters.T200_TABLE_POINTS_MAX
    assert _native.INVERSE_MAX_ITER == thrusters.INVERSE_MAX_ITER
    t0, h, k0, steps = 0.25, 0.01, 7, 3
    times = _tables.stage_times(t0, h, k0, steps, True)
    assert len(times) == _native.RK4_STRIDE * steps
    for k in range(steps):
        t_k = t0 + (k0 + k) * h
        for s, c_s in enumerate((0.0, 0.5, 0.5, 1.0)):  # RK4's stage times
            assert times[_native.RK4_STRIDE * k + _native.RK4_ENTRIES[s]] == t_k + c_s * h
