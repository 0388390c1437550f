"""Shared fixtures: paths to the bundled models and scenarios (as the package finds them)."""

from __future__ import annotations

from pathlib import Path

import pytest

from marine_pbc import resources

MODELS = resources.models_dir()
SCENARIOS = resources.scenarios_dir()
PAPER_MODEL = MODELS / "open_frame_uuv.xml"
MODEL_6DOF = MODELS / "open_frame_uuv_6dof.xml"


@pytest.fixture(scope="session")
def paper_model_path() -> Path:
    return PAPER_MODEL
