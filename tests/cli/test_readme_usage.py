"""The README's usage block runs top to bottom on a fresh checkout without an error.

The commands are parsed out of README.md (the set-up's ``marine-pbc run``, then every
line of the ```sh block of "Using it") and run in order by ``bash`` with ``marine-pbc``
on PATH, in a fresh directory laid out like the repository root (``scenarios`` and
``models`` linked there), without a display. Skipped: ``rerun ...`` (a viewer). The
``--spawn`` line runs (without a display it prints a note instead of opening a viewer).

This failed on an older README: its ``run paper_circle --seed 7 --duration 60
--spawn`` found the ``paper_circle.rrd`` the set-up had written and was refused (exit 2).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from helpers.paths import REPO

README = REPO / "README.md"

COMMAND_TIMEOUT_S = 120
"""Generous bound on one README command (each takes a few seconds)."""

SKIPPED_PREFIXES = ("rerun ",)
"""Commands that need a viewer."""


def _sh_blocks(text: str) -> list[str]:
    return re.findall(r"```sh\n(.*?)```", text, flags=re.S)


def _section(text: str, title: str) -> str:
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else len(text)]


def setup_command(text: str) -> str:
    """The set-up's ``marine-pbc run ...`` (the part of its first command after the
    installation, ``.venv/bin/`` dropped)."""
    first = _sh_blocks(_section(text, "Set-up"))[0].strip().splitlines()[0]
    part = next(p for p in first.split("&&") if "marine-pbc run" in p)
    return part.strip().replace(".venv/bin/", "")


def usage_commands(text: str) -> list[str]:
    block = _sh_blocks(_section(text, "Using it"))[0]
    return [line.strip() for line in block.splitlines() if line.strip()]


def test_the_readme_block_is_parsed():
    """The parser finds what the README shows (so the test below cannot pass vacuously)."""
    text = README.read_text()
    assert setup_command(text).startswith("marine-pbc run ")
    cmds = usage_commands(text)
    assert len(cmds) >= 5
    assert all(c.startswith(("marine-pbc ", *SKIPPED_PREFIXES)) for c in cmds), cmds


@pytest.fixture(scope="module")
def checkout(tmp_path_factory) -> tuple[Path, dict[str, str]]:
    """A directory laid out like the repository root and an environment with
    ``marine-pbc`` on PATH and no display."""
    root = tmp_path_factory.mktemp("checkout")
    for name in ("scenarios", "models"):
        (root / name).symlink_to(REPO / name, target_is_directory=True)
    bin_dir = tmp_path_factory.mktemp("bin")
    exe = bin_dir / "marine-pbc"
    exe.write_text(f'#!/bin/sh\nexec {sys.executable} -m marine_pbc "$@"\n')
    exe.chmod(0o755)
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return root, env


def test_readme_usage_block_runs_top_to_bottom(checkout):
    root, env = checkout
    text = README.read_text()
    commands = [setup_command(text), *usage_commands(text)]
    ran = 0
    for cmd in commands:
        if cmd.startswith(SKIPPED_PREFIXES):
            continue
        r = subprocess.run(["bash", "-c", cmd], cwd=root, env=env, capture_output=True,
                           text=True, timeout=COMMAND_TIMEOUT_S)
        assert r.returncode == 0, f"{cmd}\nexit {r.returncode}\n{r.stderr}"
        assert "Traceback" not in r.stderr and "error:" not in r.stderr, f"{cmd}\n{r.stderr}"
        if "--csv -" in cmd:  # the CSV alone on stdout: header, then data rows
            lines = r.stdout.splitlines()
            assert lines and lines[0].startswith("t,x,y,psi,"), r.stdout[:500]
        ran += 1
    assert ran == len(commands) - sum(c.startswith(SKIPPED_PREFIXES) for c in commands)
