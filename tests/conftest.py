"""Shared fixtures: paths to the bundled models and scenarios."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
SCENARIOS = ROOT / "scenarios"
PAPER_MODEL = MODELS / "open_frame_uuv.xml"
MODEL_6DOF = MODELS / "open_frame_uuv_6dof.xml"


@pytest.fixture(scope="session")
def paper_model_path() -> Path:
    return PAPER_MODEL
