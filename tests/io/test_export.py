"""CSV export: columns, exact round trip, atomic writes."""

from __future__ import annotations

import os

import numpy as np
import pytest

from marine_pbc.errors import RecordingError
from marine_pbc.io import csvfile as export
from marine_pbc.io.csvfile import csv_columns, read_csv, write_csv
from marine_pbc.record import RunRecord


def synthetic_record(n: int = 3, m: int = 4, rows: int = 500, seed: int = 0) -> RunRecord:
    """Circle of radius 3.5 m with noise; values spread over many magnitudes."""
    rng = np.random.default_rng(seed)
    rec = RunRecord.allocate(rows, n, m)
    t = np.arange(rows) * 0.01
    w = 2 * np.pi / 75.0
    rec.t[:] = t
    rec.eta_ref[:, 0] = 3.5 * np.sin(w * t)
    rec.eta_ref[:, 1] = 3.5 * (1 - np.cos(w * t))
    rec.eta_ref[:, -1] = w * t
    rec.eta[:] = rec.eta_ref + 0.01 * rng.standard_normal((rows, n))
    rec.error[:] = rec.eta - rec.eta_ref
    for name in ("nu", "tau_c", "zeta", "tau_d", "thrust"):
        arr = getattr(rec, name)
        arr[:] = rng.standard_normal(arr.shape) * 10.0 ** rng.integers(-12, 12, arr.shape)
    rec.Hd[:] = rng.random(rows)
    rec.Hd[1] = np.nan
    rec.tau_c[2, 0] = -np.inf
    rec.tau_c[3, 1] = -0.0
    rec.thrust[4, 0] = 5e-324  # smallest subnormal
    rec.thrust[5, 0] = np.finfo(float).max
    rec.length = rows
    return rec


def test_columns_3dof():
    assert csv_columns(3, 4) == [
        "t", "x", "y", "psi", "u", "v", "r", "x_ref", "y_ref", "psi_ref",
        "e_x", "e_y", "e_psi", "tau_u", "tau_v", "tau_r", "zeta_1", "zeta_2", "zeta_3",
        "Hd", "thrust_1", "thrust_2", "thrust_3", "thrust_4", "cmd_1", "cmd_2", "cmd_3", "cmd_4",
        "taud_u", "taud_v", "taud_r",
    ]


def test_columns_6dof():
    cols = csv_columns(6, 8)
    assert cols[:13] == ["t", "x", "y", "z", "phi", "theta", "psi",
                         "u", "v", "w", "p", "q", "r"]
    assert cols[13:19] == [f"{p}_ref" for p in ("x", "y", "z", "phi", "theta", "psi")]
    assert cols[19:25] == [f"e_{p}" for p in ("x", "y", "z", "phi", "theta", "psi")]
    assert cols[25:31] == [f"tau_{v}" for v in ("u", "v", "w", "p", "q", "r")]
    assert cols[31:37] == [f"zeta_{i}" for i in range(1, 7)]
    assert cols[37] == "Hd"
    assert cols[38:46] == [f"thrust_{j}" for j in range(1, 9)]
    assert cols[46:54] == [f"cmd_{j}" for j in range(1, 9)]
    assert cols[54:] == [f"taud_{v}" for v in ("u", "v", "w", "p", "q", "r")]
    assert len(set(cols)) == len(cols)


def _expected(rec: RunRecord) -> dict[str, np.ndarray]:
    cols = csv_columns(rec.n, rec.m)
    blocks = [rec.t[:, None], rec.eta, rec.nu, rec.eta_ref, rec.error, rec.tau_c, rec.zeta,
              rec.Hd[:, None], rec.thrust, rec.command, rec.tau_d]
    table = np.hstack(blocks)
    return {c: table[:, i] for i, c in enumerate(cols)}


def _assert_exact(got: dict[str, np.ndarray], want: dict[str, np.ndarray]) -> None:
    assert list(got) == list(want)
    for key in want:
        # Exact, no tolerance: the text form must read back as the same double.
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)
        assert np.array_equal(np.signbit(got[key]), np.signbit(want[key])), key


@pytest.mark.parametrize("n,m", [(3, 4), (6, 8)])
def test_round_trip_is_exact(tmp_path, n, m):
    rec = synthetic_record(n=n, m=m)
    path = write_csv(rec, tmp_path / "run.csv")
    assert path == tmp_path / "run.csv"
    _assert_exact(read_csv(path), _expected(rec))
    header = path.read_text().splitlines()[0]
    assert header == ",".join(csv_columns(n, m))


def test_numpy_fallback_is_exact_too(tmp_path, monkeypatch):
    monkeypatch.setattr(export, "_pa", None)
    rec = synthetic_record()
    path = write_csv(rec, tmp_path / "run.csv")
    _assert_exact(read_csv(path), _expected(rec))


def test_numbers_are_shortest_repr(tmp_path):
    rec = synthetic_record(rows=10)
    rec.t[:3] = [0.0, 0.1, 0.30000000000000004]
    rec.length = 3
    text = write_csv(rec, tmp_path / "run.csv").read_text().splitlines()
    assert [line.split(",")[0] for line in text[1:]] == ["0", "0.1", "0.30000000000000004"]


def test_only_filled_rows(tmp_path):
    rec = synthetic_record(rows=50)
    rec.length = 20
    got = read_csv(write_csv(rec, tmp_path / "run.csv"))
    assert got["t"].shape == (20,)
    _assert_exact(got, _expected(rec.trimmed()))


def test_failure_leaves_no_file(tmp_path, monkeypatch):
    out = tmp_path / "run.csv"
    out.write_text("previous")

    def boom(f, table, columns):
        f.write(b"1,2,3\n")  # partially written...
        raise OSError("disk full")

    monkeypatch.setattr(export, "_write_rows", boom)
    with pytest.raises(RecordingError, match="disk full"):
        write_csv(synthetic_record(), out)
    assert sorted(os.listdir(tmp_path)) == ["run.csv"]
    assert out.read_text() == "previous"


def test_errors(tmp_path):
    with pytest.raises(RecordingError, match="does not exist"):
        write_csv(synthetic_record(), tmp_path / "missing" / "run.csv")
    rec = synthetic_record()
    rec.thrust = rec.thrust[:, :3]
    with pytest.raises(RecordingError, match="record.thrust"):
        write_csv(rec, tmp_path / "run.csv")
    with pytest.raises(RecordingError):
        read_csv(tmp_path / "nothing.csv")
    with pytest.raises(RecordingError):
        csv_columns(4, 4)
    assert os.listdir(tmp_path) == []
