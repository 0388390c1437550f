"""``marine-pbc compare``: the same scenario under several controllers, side by side."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from conftest import MODELS, SCENARIOS

from marine_pbc.cli import main
from marine_pbc.compare import compare
from marine_pbc.metrics import disturbance_windows, summarize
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


def test_ida_pbc_needs_an_ida_pbc_scenario(tmp_path, capsys):
    data = yaml.safe_load((SCENARIOS / "paper_circle.yaml").read_text())
    data["model"]["file"] = str(MODELS / "open_frame_uuv.xml")
    data["controller"] = {"type": "pid"}
    path = tmp_path / "pid.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["compare", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "controller.type" in err and len(err.splitlines()) == 1
    assert "pid.yaml" in err  # names the file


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
    from marine_pbc.compare import SETTLE_BAND_M, settling_time

    t = np.arange(0.0, 10.0 + 1e-9, 0.5)
    pos = np.full(t.size, 0.01)
    pos[(t >= 4.0) & (t < 6.5)] = 0.3  # a transient after the switch at 4 s
    assert settling_time(t, pos, 4.0, 10.0) == 2.5  # inside again from 6.5 s
    assert settling_time(t, pos, 0.0, 3.0) == 0.0  # never outside
    pos[-1] = 2 * SETTLE_BAND_M
    assert math.isnan(settling_time(t, pos, 4.0, 10.0))  # outside at the end
