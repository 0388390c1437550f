"""``marine-pbc compare``: the same scenario under several controllers, side by side."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import MODELS, SCENARIOS

from marine_pbc.analysis.compare import METRIC_KEYS, RUN_KEYS, compare, format_table
from marine_pbc.analysis.metrics import disturbance_windows, summarize
from marine_pbc.cli.main import main
from marine_pbc.io.recording import read_compare_recording
from marine_pbc.runner import run_scenario
from marine_pbc.scenario import load_scenario

SHORT_S = 30.0
"""Compared runs [s]: past the body step at 20 s, so two disturbance windows."""


@pytest.fixture()
def short_circle(tmp_path):
    data = yaml.safe_load((SCENARIOS / "paper_circle.yaml").read_text())
    data["model"]["file"] = str(MODELS / "open_frame_uuv.xml")
    data["simulation"]["duration"] = SHORT_S
    path = tmp_path / "circle.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_json_rows_and_same_conditions(short_circle, capsys):
    assert main(["compare", str(short_circle), "--json"]) == 0
    out = capsys.readouterr().out
    assert "NaN" not in out  # strict JSON: not settled is null
    rows = json.loads(out)
    assert [r["controller"] for r in rows] == ["ida_pbc", "pid", "backstepping"]
    for r in rows:
        assert r["scenario"] == "paper_circle" and r["simulator"] == "fast"
        for key in ("rms_position_m", "max_position_m", "rms_heading_deg", "max_heading_deg",
                    "effort_N2s", "saturated_s"):
            assert math.isfinite(r[key]), key
        assert [w["window"] for w in r["windows"]] == ["0–20 s", "20–30 s"]
        assert r["windows"][0]["settling_s"] is None  # no switch at t = 0
    # the ida_pbc row is what `run` of the scenario gives
    sc = load_scenario(short_circle)
    s = summarize(run_scenario(sc).record, disturbance_windows(sc))
    assert rows[0]["rms_position_m"] == s.overall.rms_position
    assert rows[0]["max_heading_deg"] == math.degrees(s.overall.max_heading)
    assert len({r["rms_position_m"] for r in rows}) == 3  # the controllers differ


def test_same_disturbance_and_noise_for_every_controller(short_circle):
    rows = compare(str(short_circle), ["ida_pbc", "pid"])
    a, b = rows[0]["_record"], rows[1]["_record"]
    np.testing.assert_array_equal(a.tau_d, b.tau_d)  # body-frame terms: the same wrench
    assert a.meta["seed"] == b.meta["seed"]
    assert a.meta["controller_type"] == "ida_pbc" and b.meta["controller_type"] == "pid"


def test_table_and_csv_never_replaced_without_force(short_circle, tmp_path, capsys):
    out = tmp_path / "csv"
    out.mkdir()
    argv = ["compare", str(short_circle), "--controllers", "pid,backstepping", "--csv", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "RMS pos [m]" in text and "20–30 s" in text
    files = sorted(p.name for p in out.iterdir())
    assert files == ["paper_circle-backstepping.csv", "paper_circle-pid.csv"]
    before = (out / "paper_circle-pid.csv").read_bytes()
    assert main(argv) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "paper_circle-pid.csv").read_bytes() == before
    assert main(argv + ["--force"]) == 0


@pytest.mark.parametrize("value", ["pid,mpc", "pid,pid", ""])
def test_bad_controllers_flag(short_circle, value, capsys):
    assert main(["compare", str(short_circle), "--controllers", value]) == 2
    err = capsys.readouterr().err
    assert "--controllers" in err and len(err.strip().splitlines()) == 1


PID_ONLY_RMS_BOUND_M = 0.1
"""Bound [m] on IDA-PBC's RMS position error with its tuned default gains on the 30 s
paper circle (eq. (54) step of 100 N / 200 N at 20 s, noise): measured 0.037 m, the
paper's hand-picked gains 0.15 m on the same run; an untracked circle (a gain rule gone
wrong: poles in the right half-plane, or loops ten times too slow) errs by metres."""


def test_pid_only_scenario_compares_all_three(tmp_path, capsys):
    """A scenario with only a ``pid`` block runs under the three default controllers (exit
    0), IDA-PBC on its tuned defaults (recorded in the meta) and tracking.  Before: exit 2,
    ``controller.type`` refused (IDA-PBC had no default gains)."""
    data = yaml.safe_load((SCENARIOS / "paper_circle.yaml").read_text())
    data["model"]["file"] = str(MODELS / "open_frame_uuv.xml")
    data["simulation"]["duration"] = SHORT_S
    data["controller"] = {"type": "pid"}
    path = tmp_path / "pid.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["compare", str(path), "--json"]) == 0
    rows = {r["controller"]: r for r in json.loads(capsys.readouterr().out)}
    assert list(rows) == ["ida_pbc", "pid", "backstepping"]
    assert all(r["status"] == "ok" for r in rows.values())
    assert rows["ida_pbc"]["rms_position_m"] < PID_ONLY_RMS_BOUND_M
    (ida,) = [r for r in compare(str(path), ["ida_pbc"])]
    gains = ida["_record"].meta["controller_gains"]
    assert set(gains) == {"S11", "S22", "S33", "K_I", "K_d"}
    assert all(v < 0 for v in gains["S22"]) and all(v > 0 for v in gains["K_d"])


def test_several_scenarios(short_circle, tmp_path, capsys):
    data = yaml.safe_load(short_circle.read_text())
    data["name"] = "other"
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump(data, allow_unicode=True))
    assert main(["compare", str(short_circle), str(other), "--controllers", "pid", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [(r["scenario"], r["controller"]) for r in rows] == [("paper_circle", "pid"),
                                                                 ("other", "pid")]
    assert rows[0]["rms_position_m"] == rows[1]["rms_position_m"]  # same run, other name


def test_settling_time_on_a_synthetic_error():
    from marine_pbc.analysis.compare import SETTLE_BAND_M, settling_time

    t = np.arange(0.0, 10.0 + 1e-9, 0.5)
    pos = np.full(t.size, 0.01)
    pos[(t >= 4.0) & (t < 6.5)] = 0.3  # a transient after the switch at 4 s
    assert settling_time(t, pos, 4.0, 10.0) == 2.5  # inside again from 6.5 s
    assert settling_time(t, pos, 0.0, 3.0) == 0.0  # never outside
    pos[-1] = 2 * SETTLE_BAND_M
    assert math.isnan(settling_time(t, pos, 4.0, 10.0))  # outside at the end


FAIL_S = 3.0
"""Runs that fail [s]: the singularity below is reached at ≈ 1.3 s, the divergence at 1 s."""

PITCH_MOMENT_NM = 50.0
"""A body pitch moment from 0.5 s that tips the 6-DOF vehicle past 10° under IDA-PBC (its
pitch is reached at ≈ 1.3 s) while backstepping holds it within ≈ 1° (measured)."""

SINGULARITY_MARGIN_DEG = 80.0
"""So the pitch singularity is met at |θ| = 10°: θ(0) = 0 passes the initial check."""

HUGE_FORCE_N = 1e9
"""A body force no thruster can counter: every controller's command passes the divergence
bound (1e6 N) one step after it starts."""


def _scenario(tmp_path, base: str, name: str, **changes):
    data = yaml.safe_load((SCENARIOS / base).read_text())
    data["model"]["file"] = str(MODELS / Path(data["model"]["file"]).name)
    data["simulation"]["duration"] = FAIL_S
    data["name"] = name
    for key, value in changes.items():
        section, _, sub = key.partition("__")
        if sub:
            data[section][sub] = value
        else:
            data[section] = value
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    return path


@pytest.fixture()
def tipping(tmp_path):
    """6 DOF: IDA-PBC reaches the pitch singularity margin mid-run, backstepping does not."""
    return _scenario(tmp_path, "helix_6dof.yaml", "tipping",
                     controller__singularity_margin_deg=SINGULARITY_MARGIN_DEG,
                     disturbances=[{"type": "body_step", "start": 0.5,
                                    "value": [0, 0, 0, 0, PITCH_MOMENT_NM, 0]}])


@pytest.fixture()
def diverging(tmp_path):
    """Every controller diverges one step after t = 1 s."""
    return _scenario(tmp_path, "paper_circle.yaml", "diverging",
                     disturbances=[{"type": "body_step", "start": 1.0,
                                    "value": [HUGE_FORCE_N, 0, 0]}])


def test_a_failed_run_is_a_row_and_the_others_run(tipping, capsys):
    argv = ["compare", str(tipping), "--controllers", "backstepping,ida_pbc"]
    assert main(argv + ["--json"]) == 1
    out, err = capsys.readouterr()
    rows = json.loads(out)
    ok, bad = rows
    assert (ok["controller"], ok["status"], ok["error"]) == ("backstepping", "ok", None)
    assert math.isfinite(ok["rms_position_m"]) and ok["simulator"] == "fast"
    assert (bad["controller"], bad["status"]) == ("ida_pbc", "failed")
    assert bad["error"].startswith("at t = ") and "singularity margin" in bad["error"]
    assert "\n" not in bad["error"]
    for key in RUN_KEYS:
        assert bad[key] is None, key
    assert [w["window"] for w in bad["windows"]] == [w["window"] for w in ok["windows"]]
    assert all(w[k] is None for w in bad["windows"] for k in (*METRIC_KEYS, "settled"))
    err_lines = err.strip().splitlines()
    assert len(err_lines) == 1 and "1 of 2 runs failed: tipping/ida_pbc" in err_lines[0]
    # the successful run is the one a comparison of it alone gives
    assert main(["compare", str(tipping), "--controllers", "backstepping", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == [ok]
    # the text table: the other run's numbers, the failed one's reason
    assert main(argv) == 1
    text = capsys.readouterr().out
    line = next(ln for ln in text.splitlines() if ln.startswith("ida_pbc"))
    assert line.split(None, 1)[1].startswith("failed: at t = ")
    assert f"{ok['rms_position_m']:.4f}" in text


def test_outputs_of_the_successful_runs_only(tipping, diverging, tmp_path, capsys):
    d = tmp_path / "csv"
    d.mkdir()
    stale = d / "tipping-ida_pbc.csv"
    stale.write_text("an earlier run\n")
    rrd = tmp_path / "all.rrd"
    argv = ["compare", str(tipping), str(diverging), "--controllers", "backstepping,ida_pbc",
            "--csv", str(d), "--out", str(rrd)]
    assert main(argv) == 2  # checked before any run: the failure is not known yet
    assert "--force" in capsys.readouterr().err
    assert main(argv + ["--force"]) == 1
    out, err = capsys.readouterr()
    assert "3 of 4 runs failed: tipping/ida_pbc, diverging/backstepping, diverging/ida_pbc" \
        in err
    assert sorted(p.name for p in d.iterdir()) == ["tipping-backstepping.csv",
                                                    "tipping-ida_pbc.csv"]
    assert stale.read_text() == "an earlier run\n"  # a failed run leaves its file alone
    assert sorted(read_compare_recording(rrd)) == ["tipping/backstepping"]
    assert f"wrote {rrd}" in out and "diverging-" not in out
    # every run failed: no recording at all, said so
    rrd2 = tmp_path / "none.rrd"
    assert main(["compare", str(diverging), "--controllers", "pid", "--out", str(rrd2)]) == 1
    out = capsys.readouterr().out
    assert not rrd2.exists() and f"not written: {rrd2} (every run failed)" in out
    assert "failed: simulation diverged at t = 1.0" in out
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".mpbc-")) == []


@pytest.mark.parametrize("value", ["pid,,backstepping", ",pid", "pid,", " , ", "pid, pid"])
def test_empty_or_repeated_controllers_refused(short_circle, value, capsys):
    assert main(["compare", str(short_circle), "--controllers", value]) == 2
    err = capsys.readouterr().err.strip()
    assert "--controllers" in err and len(err.splitlines()) == 1
    assert ("empty item" in err) != ("repeated" in err)


def test_settled_tells_no_switch_from_not_settled():
    from marine_pbc.analysis.compare import SETTLE_BAND_M, settling
    from marine_pbc.analysis.metrics import WindowStats

    t = np.arange(0.0, 10.0 + 1e-9, 0.5)
    pos = np.full(t.size, 0.01)
    pos[(t >= 4.0) & (t < 6.5)] = 0.3
    pos[t > 8.0] = 2 * SETTLE_BAND_M  # outside at the end of the last window

    def win(a, b):
        k = int(np.sum((t >= a) & (t <= b)))
        return WindowStats("w", a, b, k, 0.0, 0.0, 0.0, 0.0)

    first = settling(t, pos, win(0.0, 4.0))
    assert first["settled"] is None and math.isnan(first["settling_s"])  # no switch at 0
    assert settling(t, pos, win(4.0, 8.0)) == {"settling_s": 2.5, "settled": True}
    last = settling(t, pos, win(8.0, 10.0))
    assert last["settled"] is False and math.isnan(last["settling_s"])


def test_table_shows_heading_per_window(short_circle):
    rows = compare(str(short_circle), ["ida_pbc", "pid"])
    text = format_table(rows)
    assert "per disturbance window: RMS / max heading error [deg]" in text
    for w in rows[1]["windows"]:
        assert f"{w['rms_heading_deg']:.3f} / {w['max_heading_deg']:.3f}" in text
    assert [r["status"] for r in rows] == ["ok", "ok"]
    for r in rows:  # the text table and --json agree on "settled"
        assert r["windows"][0]["settled"] is None
        assert r["windows"][1]["settled"] is math.isfinite(r["windows"][1]["settling_s"])
