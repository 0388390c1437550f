"""Round trips and failure modes of marine_pbc.io.recording (rerun .rrd files)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import rerun as rr
from helpers.recordings import SCENARIO, assert_records_equal, geometry, synthetic_record  # noqa: F401

import marine_pbc
from marine_pbc.errors import RecordingError
from marine_pbc.io import recording
from marine_pbc.io.recording import (
    VehicleGeometry,
    read_recording,
    record_from_recording,
    series_layout,
    write_recording,
)
from marine_pbc.record import POSE_NAMES, VELOCITY_NAMES

QUATERNION_TOL = 1e-6
"""Transforms are stored as float32 by rerun; 1e-6 is a few float32 ulps of a unit
quaternion (float32 eps ≈ 1.2e-7)."""

ROTATION_TOL = 1e-12
"""float64 quaternion from Euler angles vs. the ZYX rotation matrix (rounding only)."""









@pytest.mark.parametrize("n", [3, 6])
def test_round_trip_is_exact(tmp_path, n):
    rec = synthetic_record(n=n)
    path = write_recording(rec, tmp_path / "run.rrd", scenario_text=SCENARIO, vehicle=geometry())
    assert path == tmp_path / "run.rrd"
    back = record_from_recording(path)
    assert_records_equal(rec, back)
    assert back.length == rec.length
    assert back.saturated.dtype == bool
    assert back.meta == json.loads(json.dumps(
        {"seed": 0, "dt": 0.01, "scenario": "circle", "K_d": np.diag([0.3, 0.5, 0.1]).tolist()}))

    data = read_recording(path)
    assert data.scenario_text == SCENARIO
    assert data.version == marine_pbc.__version__
    assert data.application_id == "marine_pbc"
    np.testing.assert_array_equal(data["t"], rec.t)
    np.testing.assert_array_equal(data["pose/psi"], rec.eta[:, -1])


@pytest.mark.parametrize("n", [3, 6])
def test_entity_layout(tmp_path, n):
    m = 4
    path = write_recording(synthetic_record(n=n, m=m, rows=50), tmp_path / "run.rrd",
                           scenario_text=SCENARIO, vehicle=geometry(m))
    data = read_recording(path)
    pose, vel = POSE_NAMES[n], VELOCITY_NAMES[n]
    expected = (
        {f"pose/{p}" for p in pose} | {f"reference/{p}" for p in pose}
        | {f"error/{p}" for p in pose} | {f"velocity/{v}" for v in vel}
        | {f"tau_c/{v}" for v in vel} | {f"disturbance/{v}" for v in vel}
        | {f"zeta/{i}" for i in range(1, n + 1)} | {f"thrust/{j}" for j in range(1, m + 1)}
        | {f"command/{j}" for j in range(1, m + 1)}
        | {f"saturated/{j}" for j in range(1, m + 1)} | {"Hd"}
    )
    assert set(data.series) == expected
    assert {e for e, _, _ in series_layout(n, m)} == expected | {"time/t"}
    for entity in ("world", "world/vehicle/hull", "world/vehicle/thrusters", "world/path",
                   "world/reference_path", "plots/xy/path", "plots/xy/reference",
                   "info/scenario", "info/meta", "info/version"):
        assert entity in data.static_entities, entity


def test_sim_time_is_rounded_to_nearest_nanosecond(tmp_path):
    # rr.TimeColumn(duration=float seconds) truncates: 0.29 s -> 289999999 ns.
    rec = synthetic_record(rows=40)
    data = read_recording(write_recording(rec, tmp_path / "run.rrd"))
    np.testing.assert_array_equal(data.sim_time_ns, np.arange(40) * 10_000_000)


def test_only_filled_rows_are_written(tmp_path):
    full = synthetic_record(rows=100)
    full.length = 40
    back = record_from_recording(write_recording(full, tmp_path / "run.rrd"))
    assert back.t.shape == (40,)
    assert_records_equal(full.trimmed(), back)


def test_same_record_gives_identical_series(tmp_path):
    rec = synthetic_record(n=6, rows=300)
    a = read_recording(write_recording(rec, tmp_path / "a.rrd", scenario_text=SCENARIO))
    b = read_recording(write_recording(rec, tmp_path / "b.rrd", scenario_text=SCENARIO))
    assert a.recording_id == b.recording_id  # uuid5 of app id, scenario and meta
    assert a.series.keys() == b.series.keys()
    for key in a.series:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    np.testing.assert_array_equal(a.t, b.t)
    assert (a.scenario_text, a.meta) == (b.scenario_text, b.meta)
    other = read_recording(write_recording(rec, tmp_path / "c.rrd", scenario_text="other"))
    assert other.recording_id != a.recording_id


def test_blueprint_is_stored(tmp_path):
    path = write_recording(synthetic_record(), tmp_path / "run.rrd", scenario_text=SCENARIO)
    assert read_recording(path).has_blueprint
    reader = rr.chunk.RrdReader(path)
    (store,) = reader.blueprints()
    queries = []
    for chunk in reader.stream(store=store):
        rb = chunk.to_record_batch()
        if "ViewContents:query" in rb.schema.names:
            queries.extend(rb.column("ViewContents:query").to_pylist())
    assert ["/pose/x", "/reference/x"] in queries
    assert ["/tau_c/r"] in queries


def test_file_ends_with_the_completeness_marker(tmp_path):
    rec = synthetic_record()
    path = write_recording(rec, tmp_path / "run.rrd")
    # No rerun footer (its manifest is in hash-map order, so not deterministic): the
    # last chunk of the recording is the static info/end marker with the row count.
    reader = rr.chunk.RrdReader(path)
    chunks = list(reader.stream(store=reader.recordings()[0]))
    assert chunks[-1].entity_path == "/info/end" and chunks[-1].is_static
    text = chunks[-1].to_record_batch().column("TextDocument:text")[0].as_py()
    assert text == [f"rows: {rec.length}"]
    assert len(reader.stream().collect()) == len(chunks)  # rerun's eager reading works


def test_vehicle_transform_follows_pose(tmp_path):
    rec = synthetic_record(rows=30)
    path = write_recording(rec, tmp_path / "run.rrd", vehicle=geometry())
    reader = rr.chunk.RrdReader(path)
    quats, trans = [], []
    for chunk in reader.stream():
        if chunk.entity_path == "/world/vehicle" and not chunk.is_static:
            rb = chunk.to_record_batch()
            order = np.argsort(rb.column("sim_time").cast("int64").to_numpy())
            quats.append(np.array(rb.column("Transform3D:quaternion").to_pylist())[order, 0])
            trans.append(np.array(rb.column("Transform3D:translation").to_pylist())[order, 0])
    q, p = np.concatenate(quats), np.concatenate(trans)
    psi = rec.eta[:, 2]
    expected = np.stack([0 * psi, 0 * psi, np.sin(psi / 2), np.cos(psi / 2)], axis=1)
    np.testing.assert_allclose(q, expected, atol=QUATERNION_TOL)
    np.testing.assert_allclose(p[:, :2], rec.eta[:, :2], atol=QUATERNION_TOL * 10)
    np.testing.assert_array_equal(p[:, 2], 0.0)


def _rotation_zyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Fossen's R(Θ) = Rz(ψ) Ry(θ) Rx(φ) (body → NED)."""
    cf, sf, ct, st, cp, sp = (np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta),
                              np.cos(psi), np.sin(psi))
    rz = np.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1]])
    ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    return rz @ ry @ rx


def test_quaternions_match_zyx_rotation():
    rng = np.random.default_rng(1)
    eta = np.zeros((20, 6))
    eta[:, 3:] = rng.uniform(-1.4, 1.4, (20, 3)) * np.array([2.0, 1.0, 4.0])
    q = recording.scene.quaternions(eta, 6)
    for (x, y, z, w), (phi, theta, psi) in zip(q, eta[:, 3:], strict=True):
        r_q = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ])
        np.testing.assert_allclose(r_q, _rotation_zyx(phi, theta, psi), atol=ROTATION_TOL)


# --------------------------------------------------------------------------- failures


def _leftovers(directory) -> list[str]:
    return sorted(os.listdir(directory))


def test_failure_while_logging_leaves_nothing(tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(recording.writer, "log_scene", boom)
    with pytest.raises(RecordingError, match="disk on fire"):
        write_recording(synthetic_record(), tmp_path / "run.rrd", scenario_text=SCENARIO)
    assert _leftovers(tmp_path) == []


def test_failure_midway_keeps_previous_output(tmp_path, monkeypatch):
    out = tmp_path / "run.rrd"
    out.write_bytes(b"previous")
    calls = {"n": 0}
    original = rr.RecordingStream.send_chunks

    def flaky(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:  # 1: static data, 2: first slice of series, 3: ...
            raise ValueError("bad column")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(rr.RecordingStream, "send_chunks", flaky)
    monkeypatch.setattr(recording.writer, "CHUNK_ROWS", 100)
    with pytest.raises(RecordingError, match="bad column"):
        write_recording(synthetic_record(), out)
    assert _leftovers(tmp_path) == ["run.rrd"]
    assert out.read_bytes() == b"previous"


def test_interrupt_is_not_wrapped_and_cleans_up(tmp_path, monkeypatch):
    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(recording.writer, "_log_series", interrupt)
    with pytest.raises(KeyboardInterrupt):
        write_recording(synthetic_record(), tmp_path / "run.rrd")
    assert _leftovers(tmp_path) == []


def test_rerun_disabled_by_environment_is_an_error(tmp_path, monkeypatch):
    monkeypatch.setenv("RERUN", "off")
    with pytest.raises(RecordingError, match="RERUN=off"):
        write_recording(synthetic_record(), tmp_path / "run.rrd")
    assert _leftovers(tmp_path) == []


def test_missing_directory(tmp_path):
    with pytest.raises(RecordingError, match="does not exist"):
        write_recording(synthetic_record(), tmp_path / "nope" / "run.rrd")


def test_bad_shapes_and_geometry(tmp_path):
    rec = synthetic_record()
    rec.Hd = rec.Hd[:-1]
    with pytest.raises(RecordingError, match="record.Hd"):
        write_recording(rec, tmp_path / "run.rrd")
    with pytest.raises(RecordingError, match="thrusters"):
        write_recording(synthetic_record(m=4), tmp_path / "run.rrd", vehicle=geometry(3))
    with pytest.raises(RecordingError, match="thruster_directions"):
        VehicleGeometry(np.zeros((4, 3)), np.zeros((3, 3)), np.ones(3))
    rec = synthetic_record()
    rec.t[10] = rec.t[9]
    with pytest.raises(RecordingError, match="strictly increasing"):
        write_recording(rec, tmp_path / "run.rrd")
    assert _leftovers(tmp_path) == []


def test_reading_missing_or_corrupt_files(tmp_path):
    with pytest.raises(RecordingError, match="does not exist"):
        read_recording(tmp_path / "missing.rrd")
    garbage = tmp_path / "garbage.rrd"
    garbage.write_bytes(b"not an rrd file at all")
    with pytest.raises(RecordingError, match="cannot read"):
        read_recording(garbage)
    good = write_recording(synthetic_record(), tmp_path / "good.rrd")
    data = good.read_bytes()
    truncated = tmp_path / "truncated.rrd"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError, match="cannot read|incomplete"):
        record_from_recording(truncated)
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[:-10])
    with pytest.raises(RecordingError, match="cannot read|incomplete"):
        read_recording(cut)
    # Cut at a message boundary: every message left is intact, only the last one (the
    # info/end marker) is lost, so nothing but the marker can tell.
    pos, last = 12, 0  # stream header; then (kind u64, length u64) + payload per message
    while pos + 16 <= len(data):
        last = pos
        pos += 16 + int.from_bytes(data[pos + 8:pos + 16], "little")
    assert pos == len(data)
    no_marker = tmp_path / "no_marker.rrd"
    no_marker.write_bytes(data[:last])
    with pytest.raises(RecordingError, match="incomplete"):
        read_recording(no_marker)


def test_recording_without_commands_reads_thrust_as_command(tmp_path, monkeypatch):
    """A recording written before thruster commands were logged (ideal thrusters) reads back
    with command = thrust."""
    from marine_pbc.io.recording import layout

    monkeypatch.setattr(layout, "_GROUPS", tuple(g for g in layout._GROUPS if g[0] != "command"))
    rec = synthetic_record(n=3, m=4, rows=20)
    path = write_recording(rec, tmp_path / "old.rrd", scenario_text=SCENARIO, vehicle=geometry(4))
    monkeypatch.undo()
    assert not any(k.startswith("command/") for k in read_recording(path).series)
    back = record_from_recording(path)
    np.testing.assert_array_equal(back.command, rec.thrust)
    np.testing.assert_array_equal(back.thrust, rec.thrust)
