"""A ``marine-pbc`` process that pauses at a chosen moment, for the signal tests.

Usage: ``python cli_child.py MOMENT ARGS...`` runs ``marine_pbc.cli.main.main(ARGS)`` with a
stand-in runner (a short fake record, no simulator) and, at MOMENT, prints ``READY`` on
stdout and sleeps until a signal arrives:

- ``import``: while ``main`` imports yaml (start-up, before the scenario is read);
- ``run``: during the (stand-in) simulation;
- ``rrd``: inside the recording writer, after part of the temporary file is written;
- ``csv``: inside the CSV writer, after the recording's temporary file is complete
  and part of the CSV temporary is written.

The exit status is ``main``'s.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from types import ModuleType

PAUSE_S = 60.0
"""Longest pause: the test sends its signal long before (it fails on a timeout)."""


def pause() -> None:
    print("READY", flush=True)
    time.sleep(PAUSE_S)


class _PauseOnImport:
    """Meta-path finder pausing once when ``yaml`` is imported."""

    def find_spec(self, name, path=None, target=None):
        if name == "yaml":
            sys.meta_path.remove(self)
            pause()
        return None


def fake_runner(moment: str) -> ModuleType:
    import numpy as np

    from marine_pbc.record import RunRecord

    mod = ModuleType("marine_pbc.runner")

    def run_scenario(scenario, progress=None, **_kw):
        if moment == "run":
            pause()
        rows = 11
        rec = RunRecord.allocate(rows, scenario.n, 4, meta={"seed": scenario.seed})
        rec.t[:] = np.arange(rows) * scenario.simulation.dt
        rec.length = rows
        return type("Result", (), {"record": rec, "wall_time_s": 0.1, "geometry": None,
                                   "path": "fake"})()

    mod.run_scenario = run_scenario
    return mod


def main() -> int:
    moment, argv = sys.argv[1], sys.argv[2:]
    if moment == "import":
        sys.meta_path.insert(0, _PauseOnImport())
        from marine_pbc.cli.main import main as cli_main

        return cli_main(argv)

    from marine_pbc.cli.main import main as cli_main
    from marine_pbc.io import csvfile as export
    from marine_pbc.io import recording

    sys.modules["marine_pbc.runner"] = fake_runner(moment)
    real_rrd, real_csv = recording.write_recording, export.write_csv

    def slow_rrd(record, path, **kw):
        if moment == "rrd":
            Path(path).write_bytes(b"partial recording")
            pause()
        return real_rrd(record, path, **kw)

    def slow_csv(record, path):
        if moment == "csv":
            Path(path).write_bytes(b"partial csv")
            pause()
        return real_csv(record, path)

    recording.write_recording, export.write_csv = slow_rrd, slow_csv
    return cli_main(argv)


if __name__ == "__main__":
    raise SystemExit(main())
