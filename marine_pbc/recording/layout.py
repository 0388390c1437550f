"""What a recording holds: entity names, series layout, vehicle geometry, blueprint."""

from __future__ import annotations

import uuid
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import rerun.blueprint as rrb

from marine_pbc.errors import RecordingError
from marine_pbc.record import CURRENT_COMPONENTS, POSE_NAMES, VELOCITY_NAMES

TIMELINE = "sim_time"
"""Name of the (duration) timeline every temporal entity is indexed by."""

TIME_ENTITY = "time/t"
SCENARIO_ENTITY = "info/scenario"
META_ENTITY = "info/meta"
VERSION_ENTITY = "info/version"
END_ENTITY = "info/end"
"""Static text written last (``rows: N``): a file without it was cut short."""

RUNS_ROOT = "runs"
"""Root of the runs in a compare recording: run k lives under ``runs/<scenario>/<controller>``
(:mod:`marine_pbc.recording.multi`)."""

RUNS_ENTITY = "info/runs"
"""Static JSON list of a compare recording's runs, ``[{"name": ..., "prefix": ...}, ...]``."""

RECORDING_NAMESPACE = uuid.UUID("0b8a3f4e-2d5c-5f7e-9a61-6d3c1e2b4a70")
"""Namespace of the deterministic (uuid5) recording ids."""

_SCENE_PREFIXES = ("world/", "plots/")
_SCALARS_COLUMN = "Scalars:scalars"
_TEXT_COLUMN = "TextDocument:text"

# Colours (RGB) used in the viewer.
_ACTUAL = (31, 119, 180)
_REFERENCE = (255, 127, 14)
_ERROR = (214, 39, 40)

RUN_COLORS: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
    (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207))
"""Colours of the runs in a compare recording, in order (matplotlib's tab10 without its
orange, which is the reference's); cycled when there are more runs."""

_PATH_RADIUS = 0.02
"""Line/point radius in the path views [m]."""

_ARROW_LENGTH_FACTOR = 0.8
"""Thruster arrow length as a multiple of the largest hull half extent."""

# (attribute of RunRecord, entity prefix, names kind) for the (N, n) / (N, m) arrays.
_GROUPS: tuple[tuple[str, str, str], ...] = (
    ("eta", "pose", "pose"),
    ("eta_ref", "reference", "pose"),
    ("error", "error", "pose"),
    ("nu", "velocity", "velocity"),
    ("tau_c", "tau_c", "velocity"),
    ("tau_d", "disturbance", "velocity"),
    ("zeta", "zeta", "index_n"),
    ("thrust", "thrust", "index_m"),
    ("command", "command", "index_m"),
    ("saturated", "saturated", "index_m"),
)


@dataclass(frozen=True)
class VehicleGeometry:
    """Geometry drawn in the 3D view (body frame: x forward, y starboard, z down).

    Attributes
    ----------
    thruster_positions : (m, 3) thruster positions [m].
    thruster_directions : (m, 3) unit thrust directions.
    half_extents : (3,) hull box half sizes [m].
    """

    thruster_positions: np.ndarray
    thruster_directions: np.ndarray
    half_extents: np.ndarray

    def __post_init__(self) -> None:
        pos = np.asarray(self.thruster_positions, dtype=float)
        dirs = np.asarray(self.thruster_directions, dtype=float)
        half = np.asarray(self.half_extents, dtype=float)
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise RecordingError(f"thruster_positions: expected shape (m, 3), got {pos.shape}")
        if dirs.shape != pos.shape:
            raise RecordingError(
                f"thruster_directions: expected shape {pos.shape}, got {dirs.shape}")
        if half.shape != (3,) or not np.all(half > 0):
            raise RecordingError(f"half_extents: expected 3 positive sizes, got {half!r}")
        object.__setattr__(self, "thruster_positions", pos)
        object.__setattr__(self, "thruster_directions", dirs)
        object.__setattr__(self, "half_extents", half)


@dataclass(frozen=True)
class RunStyle:
    """How one run among several is drawn: ``label`` names every series of the run (so
    an overlay view's legend tells the runs apart) and ``color`` (RGB) colours its
    series, path, vehicle and hull."""

    label: str
    color: tuple[int, int, int]


@dataclass
class Recording:
    """What :func:`read_recording` returns.

    ``series`` maps entity paths (``"pose/x"``, ``"thrust/1"``, ``"Hd"``, ...,
    without a leading slash) to (N,) float64 arrays sorted by time; ``t`` is
    the float64 ``time/t`` series and ``sim_time_ns`` the timeline itself.
    ``recording["pose/x"]`` and ``recording["t"]`` also work.
    """

    t: np.ndarray
    sim_time_ns: np.ndarray
    series: dict[str, np.ndarray]
    scenario_text: str | None
    meta: dict[str, Any]
    version: str | None
    application_id: str
    recording_id: str
    has_blueprint: bool
    static_entities: list[str] = field(default_factory=list)

    def __getitem__(self, key: str) -> np.ndarray:
        if key == "t":
            return self.t
        return self.series[key]

    def __contains__(self, key: object) -> bool:
        return key == "t" or key in self.series


# ---------------------------------------------------------------------------
# layout


def _names(kind: str, n: int, m: int) -> tuple[str, ...]:
    if kind == "pose":
        return POSE_NAMES[n]
    if kind == "velocity":
        return VELOCITY_NAMES[n]
    if kind == "index_n":
        return tuple(str(i + 1) for i in range(n))
    return tuple(str(j + 1) for j in range(m))


CURRENT_ENTITY = "current"
"""Prefix of the ocean-current series (only in runs with a current): ``current/N``,
``current/E`` (, ``current/D``) the NED current [m/s] (RunRecord ``current``) and
``current/u_r``, ... the velocity relative to the water (``RunRecord.relative_velocity()``,
attribute name ``nu_r`` here)."""


def series_layout(n: int, m: int, current: bool = False) -> list[tuple[str, str, int | None]]:
    """``(entity path, RunRecord attribute, column or None)`` of every logged series
    (with the ``current/*`` series when ``current``)."""
    if n not in POSE_NAMES:
        raise RecordingError(f"n must be 3 or 6, got {n}")
    layout: list[tuple[str, str, int | None]] = [(TIME_ENTITY, "t", None)]
    for attr, prefix, kind in _GROUPS:
        for i, name in enumerate(_names(kind, n, m)):
            layout.append((f"{prefix}/{name}", attr, i))
    layout.append(("Hd", "Hd", None))
    if current:
        for i, name in enumerate("NED"[: CURRENT_COMPONENTS[n]]):
            layout.append((f"{CURRENT_ENTITY}/{name}", "current", i))
        for i, name in enumerate(VELOCITY_NAMES[n]):
            layout.append((f"{CURRENT_ENTITY}/{name}_r", "nu_r", i))
    return layout


def default_blueprint(n: int, m: int, current: bool = False) -> rrb.Blueprint:
    """Viewer layout after the paper's Figures 1–6 (one tab per group of figures).

    Tabs: the x–y path against the reference (Fig. 1/4, 2D top view and 3D
    scene); per-DOF position with reference, error and velocity (Fig. 2/5 and
    the left column of Fig. 3/6); forces and torque τc (right column of
    Fig. 3/6), thrusters, saturation and disturbance; H_d and ζ; scenario text.
    """
    pose, vel = POSE_NAMES[n], VELOCITY_NAMES[n]

    def ts(name: str, *entities: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(name=name, contents=[f"/{e}" for e in entities])

    path_tab = rrb.Horizontal(
        rrb.Spatial2DView(name="x–y path vs reference (Fig. 1, 4; top view)",
                          origin="/plots/xy"),
        rrb.Spatial3DView(name="vehicle (NED)", origin="/world"),
        name="Path",
    )
    motion_tab = rrb.Horizontal(
        *[
            rrb.Vertical(
                ts(f"{p} and {p}*", f"pose/{p}", f"reference/{p}"),
                ts(f"error {p}", f"error/{p}"),
                ts(f"velocity {v}", f"velocity/{v}"),
            )
            for p, v in zip(pose, vel, strict=True)
        ],
        name="Motion (Fig. 2, 5; 3, 6 left)",
    )
    forces_tab = rrb.Vertical(
        rrb.Horizontal(*[ts(f"tau_c {v}", f"tau_c/{v}") for v in vel]),
        rrb.Horizontal(
            ts("thrust", "thrust/**"),
            ts("command", "command/**"),
            ts("saturated", "saturated/**"),
            ts("disturbance tau_d", "disturbance/**"),
            *([ts("current (NED) and relative velocity", f"{CURRENT_ENTITY}/**")]
              if current else []),
        ),
        name="Forces (Fig. 3, 6 right)",
    )
    energy_tab = rrb.Horizontal(ts("H_d", "Hd"), ts("zeta", "zeta/**"), name="H_d, zeta")
    info_tab = rrb.Horizontal(
        rrb.TextDocumentView(name="scenario", origin=f"/{SCENARIO_ENTITY}"),
        rrb.TextDocumentView(name="meta", origin=f"/{META_ENTITY}"),
        name="Scenario",
    )
    return rrb.Blueprint(
        rrb.Tabs(path_tab, motion_tab, forces_tab, energy_tab, info_tab),
        collapse_panels=False,
    )


