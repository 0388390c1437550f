"""Shared test helpers (from test_cli.py):
REPO, SUBPROCESS_TIMEOUT_S, assert_one_error_line, run_cli."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from helpers import paths as _paths

REPO = _paths.REPO


SUBPROCESS_TIMEOUT_S = 120
"""Generous bound on one CLI invocation (bad input returns in well under 1 s)."""


def run_cli(*args: str | Path, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "marine_pbc", *map(str, args)], cwd=cwd,
                          env=env, capture_output=True, text=True,
                          timeout=SUBPROCESS_TIMEOUT_S)


def assert_one_error_line(stderr: str, *fragments: str) -> None:
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("marine-pbc: error: "), stderr
    assert "Traceback" not in stderr
    for f in fragments:
        assert f in lines[0], (f, stderr)
