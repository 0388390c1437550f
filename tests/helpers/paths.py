"""Where things are: the repository and its tests/ directory."""

from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]
"""tests/ (bad_inputs/, goldens.json, cli_child.py)."""

REPO = TESTS.parent
"""The repository root (models/, scenarios/, README.md)."""
