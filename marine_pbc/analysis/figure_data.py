"""What a figure of a run needs, read from a recording, a CSV or a scenario run.

:class:`Run` holds the series a figure draws (SI units, radians) and the disturbance
windows; :func:`load_input` reads a ``marine-pbc run`` or ``compare`` recording (``.rrd``)
or a run's CSV, :func:`run_in_process` runs a scenario. Drawing is in
:mod:`marine_pbc.analysis.figures`; the ``plot`` command in :mod:`marine_pbc.cli.plot`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from marine_pbc.errors import MarinePbcError

__all__ = ["INPUT_KINDS", "PlotError", "Run", "Window", "load_csv", "load_input", "load_rrd",
           "run_from_record", "run_in_process"]


class PlotError(MarinePbcError):
    """An input cannot be plotted, or matplotlib is missing."""


INSTALL_HINT = "pip install 'marine-pbc[plot]'"


INPUT_KINDS = {".rrd": "a run's recording", ".csv": "a run's CSV",
               ".parquet": "a study's results"}
"""The inputs ``plot`` reads, by extension."""


KIND_LABEL = {
    "body_step": "constant body force",
    "body_sine": "sinusoidal body force",
    "ned_constant": "constant NED force",
}


POSITION_AXES = {3: 2, 6: 3}
"""How many leading pose components are positions (x, y[, z])."""


@dataclass
class Window:
    """One disturbance's active interval [start, end)."""

    kind: str
    start: float
    end: float  # math.inf when it lasts to the end of the run


@dataclass
class Phase:
    """A time interval with a fixed set of active disturbances."""

    t0: float
    t1: float
    kinds: tuple[str, ...]


@dataclass
class Run:
    """What a figure needs of one run (SI units, radians)."""

    name: str
    description: str
    t: np.ndarray
    eta: np.ndarray
    eta_ref: np.ndarray
    error: np.ndarray
    windows: list[Window] | None
    """The disturbance windows; None when the input does not say (a CSV)."""
    tau_c: np.ndarray | None = None
    tau_d: np.ndarray | None = None
    controller: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.eta.shape[1])

    def position_error(self) -> np.ndarray:
        """‖(e_x, e_y[, e_z])‖ per sample."""
        return np.linalg.norm(self.error[:, :POSITION_AXES.get(self.n, 2)], axis=1)

    def heading_error_deg(self) -> np.ndarray:
        return np.degrees(self.error[:, self.n - 1])

    def phases(self) -> list[Phase]:
        """Split [t0, tN] at every disturbance switch time."""
        t0, t1 = float(self.t[0]), float(self.t[-1])
        cuts = {t0, t1}
        for w in self.windows or ():
            cuts.update(c for c in (w.start, w.end) if t0 < c < t1)
        edges = sorted(cuts)
        out: list[Phase] = []
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            mid = 0.5 * (a + b)
            kinds = tuple(sorted({w.kind for w in self.windows or ()
                                  if w.start <= mid < w.end}))
            if out and out[-1].kinds == kinds:
                out[-1].t1 = b
            else:
                out.append(Phase(a, b, kinds))
        return out or [Phase(t0, t1, ())]

    def switch_times(self) -> list[float]:
        return [p.t0 for p in self.phases()[1:]]


def phase_name(kinds: tuple[str, ...]) -> str:
    if not kinds:
        return "no disturbance"
    names = [KIND_LABEL.get(k, k) for k in kinds]
    if len(names) == 2 and all(n.endswith("body force") for n in names):
        return f"{names[0].removesuffix(' body force')} + {names[1]}"
    return " + ".join(names)


def windows_from_yaml_text(text: str | None) -> list[Window]:
    """Disturbance windows from the scenario text stored in a recording (best effort: a
    text that does not parse gives none)."""
    if not text:
        return []
    import yaml

    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError:
        return []
    out = []
    items = data.get("disturbances") if isinstance(data, dict) else None
    for d in items if isinstance(items, list) else []:
        if isinstance(d, dict) and "type" in d:
            try:
                end = d.get("end")
                out.append(Window(str(d["type"]), float(d.get("start", 0.0)),
                                  math.inf if end is None else float(end)))
            except (TypeError, ValueError):
                continue
    return out


def run_from_record(record, name: str, windows: list[Window], description: str = "") -> Run:
    """A :class:`Run` of a :class:`~marine_pbc.record.RunRecord`."""
    rec = record.trimmed() if getattr(record, "length", 0) > 0 else record
    meta = dict(rec.meta or {})
    return Run(name, description or str(meta.get("description", "")), np.asarray(rec.t),
               np.asarray(rec.eta), np.asarray(rec.eta_ref), np.asarray(rec.error), windows,
               np.asarray(rec.tau_c), np.asarray(rec.tau_d),
               str(meta.get("controller_type", "")), meta)


def run_in_process(path: Path, notify=None) -> Run:
    """Run the scenario file ``path`` and return its :class:`Run`."""
    from marine_pbc.runner import run_scenario
    from marine_pbc.scenario import load_scenario

    scenario = load_scenario(path)
    if notify is not None:
        notify(f"running {scenario.name} ({scenario.simulation.duration:g} s simulated) ...")
    result = run_scenario(scenario)
    if notify is not None:
        notify(f"  done in {result.wall_time_s:.1f} s ({result.path} path)")
    windows = [Window(d.kind, d.start, d.end) for d in scenario.disturbances]
    return run_from_record(result.record, scenario.name, windows, scenario.description)


def load_rrd(path: Path) -> list[Run]:
    """The run of a ``marine-pbc run`` recording, or every run of a ``compare`` one."""
    from marine_pbc.io.recording import read_recording
    from marine_pbc.io.recording.reader import as_run_record, read_compare_recording

    try:
        recs = {"": read_recording(path)}
    except MarinePbcError as e:
        if "read_compare_recording" not in str(e):
            raise
        recs = read_compare_recording(path)
    runs = []
    for label, rec in recs.items():
        record = as_run_record(rec, f"recording {path}" + (f" ({label})" if label else ""))
        name = label or str(record.meta.get("scenario", path.stem))
        runs.append(run_from_record(record, name, windows_from_yaml_text(rec.scenario_text)))
    return runs


def load_csv(path: Path) -> Run:
    """The run of a CSV written by ``marine-pbc run --csv`` (no disturbance windows: the CSV
    does not hold the scenario; τd is plotted from its ``taud_*`` columns)."""
    from marine_pbc.io.csvfile import read_csv_with_meta
    from marine_pbc.record import POSE_NAMES, VELOCITY_NAMES

    cols, meta = read_csv_with_meta(path)
    n = 6 if "z" in cols else 3
    pose, vel = POSE_NAMES[n], VELOCITY_NAMES[n]
    need = ["t", *pose, *(f"{p}_ref" for p in pose), *(f"e_{p}" for p in pose),
            *(f"tau_{v}" for v in vel)]
    missing = [c for c in need if c not in cols]
    if missing:
        raise PlotError(f"{path}: expected a CSV of `marine-pbc run --csv` (columns "
                        f"{', '.join(need[:4])}, ...), missing {', '.join(missing[:5])}")
    if cols["t"].size == 0:
        raise PlotError(f"{path}: the CSV has no rows")

    def stack(names) -> np.ndarray:
        return np.column_stack([cols[c] for c in names])

    taud = [f"taud_{v}" for v in vel]
    return Run(str(meta.get("scenario", path.stem)), str(meta.get("description", "")),
               cols["t"], stack(pose), stack(f"{p}_ref" for p in pose),
               stack(f"e_{p}" for p in pose), None,
               stack(f"tau_{v}" for v in vel),
               stack(taud) if all(c in cols for c in taud) else None,
               str(meta.get("controller_type", "")), meta)


def load_input(path: Path) -> list[Run]:
    """The runs of a ``.rrd`` or ``.csv`` file."""
    if path.suffix.lower() == ".csv":
        return [load_csv(path)]
    runs = load_rrd(path)
    if any(r.t.size == 0 for r in runs):
        raise PlotError(f"{path}: the recording has no samples")
    return runs
