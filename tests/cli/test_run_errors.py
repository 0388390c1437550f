"""User-facing failures of real runs: each is one line on stderr and the right exit code."""

from __future__ import annotations

from pathlib import Path

import mujoco
import pytest
from conftest import MODELS, SCENARIOS

from marine_pbc.cli import main as cli

CLEAN = SCENARIOS / "paper_circle_clean.yaml"
HELIX = SCENARIOS / "helix_6dof.yaml"


def scenario_variant(tmp_path: Path, source: Path, *replacements: tuple[str, str]) -> Path:
    text = source.read_text().replace("../models/", f"{MODELS}/")
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / "variant.yaml"
    path.write_text(text)
    return path


def run_cli(capsys, *argv: str) -> tuple[int, list[str]]:
    rc = cli.main(list(argv))
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err


@pytest.mark.parametrize("fast", ["1", "0"], ids=["fast", "clean"])
def test_runaway_controller_output_is_a_simulation_failure(tmp_path, capsys, monkeypatch, fast):
    """Gains that pass the design conditions but blow up the commands: exit 1, no file,
    no MuJoCo warning lines, the callback removed."""
    monkeypatch.setenv("MARINE_PBC_FAST", fast)
    monkeypatch.chdir(tmp_path)
    path = scenario_variant(tmp_path, CLEAN, ("K_I: [0.5, 0.5, 0.5]", "K_I: [1e9, 1e9, 1e9]"))
    rc, err = run_cli(capsys, "run", str(path), "--duration", "1", "--out", "x.rrd")
    assert rc == cli.EXIT_SIMULATION
    # one error line; before it only the set-up notes (clean-path warning, compile note)
    notes = ("marine-pbc: warning: using the clean numpy path", "marine-pbc: compiling the fast")
    assert [ln for ln in err if ln.startswith("marine-pbc: error: ")] == err[-1:]
    assert all(ln.startswith(notes) for ln in err[:-1])
    assert any(ln.startswith(notes[0]) for ln in err) == (fast == "0")
    assert "diverged at t = " in err[-1] and "1e+06 N" in err[-1]
    assert not (tmp_path / "x.rrd").exists() and not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert mujoco.get_mjcb_control() is None


def test_under_actuated_6dof_vehicle_is_bad_input(tmp_path, capsys):
    path = scenario_variant(tmp_path, HELIX, ("open_frame_uuv_6dof.xml", "open_frame_uuv.xml"))
    rc, err = run_cli(capsys, "validate", str(path))
    assert rc == cli.EXIT_BAD_INPUT
    assert len(err) == 1 and "model.file" in err[0] and "actuate 3 of the 6 DOF" in err[0]


def test_singular_initial_pitch_is_bad_input(tmp_path, capsys):
    pitched = ("attitude_deg: [0, 0, 90]", "attitude_deg: [0, 88, 90]")  # margin is 5 deg
    path = scenario_variant(tmp_path, HELIX, pitched)
    rc, err = run_cli(capsys, "run", str(path), "--no-rrd", "-q")
    assert rc == cli.EXIT_BAD_INPUT
    assert len(err) == 1 and "initial.attitude_deg" in err[0]


def test_validate_compiles_the_model(tmp_path, capsys):
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody>")
    path = scenario_variant(tmp_path, CLEAN, (f"{MODELS}/open_frame_uuv.xml", str(broken)))
    rc, err = run_cli(capsys, "validate", str(path))
    assert rc == cli.EXIT_BAD_INPUT
    assert len(err) == 1 and "model.file" in err[0] and "cannot parse" in err[0]
    rc, _ = run_cli(capsys, "validate", str(CLEAN), "paper_sinusoid")
    assert rc == cli.EXIT_OK
