"""What a recording holds: entity names, series layout, how series are drawn, vehicle
geometry, the top view's frame (the blueprint: :mod:`marine_pbc.io.recording.blueprint`)."""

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
(:mod:`marine_pbc.io.recording.multi`)."""

RUNS_ENTITY = "info/runs"
"""Static JSON list of a compare recording's runs, ``[{"name": ..., "prefix": ...}, ...]``."""

RECORDING_NAMESPACE = uuid.UUID("0b8a3f4e-2d5c-5f7e-9a61-6d3c1e2b4a70")
"""Namespace of the deterministic (uuid5) recording ids."""

SCENE_PREFIXES = ("world/", "plots/")
SCALARS_COLUMN = "Scalars:scalars"
TEXT_COLUMN = "TextDocument:text"

# Colours (RGB) used in the viewer.
ACTUAL_COLOR = (31, 119, 180)
REFERENCE_COLOR = (255, 127, 14)
ERROR_COLOR = (214, 39, 40)

RUN_COLORS: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
    (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207))
"""Colours of the runs in a compare recording, in order (matplotlib's tab10 without its
orange, which is the reference's); cycled when there are more runs."""

PATH_RADIUS = 0.02
"""Line/point radius in the path views [m]."""

ARROW_LENGTH_FACTOR = 0.8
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


# ---------------------------------------------------------------------------
# how the series are drawn

SERIES_PALETTE: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
    (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207), (255, 127, 14))
"""Colours of the series that share a plot (thruster k, disturbance axis k, ζ_k, ...):
matplotlib's tab10, cycled."""

_GREEK = {"phi": "φ", "theta": "θ", "psi": "ψ"}
ANGLES = ("phi", "theta", "psi")
RATES = ("p", "q", "r")

DEGREES_ROOT = "plots/deg"
"""Angles and angular rates in degrees for the plots: ``plots/deg/<pose|reference|error>/
<angle>`` [deg] and ``plots/deg/velocity/<p|q|r>`` [deg/s], the same samples as the SI
series (which stay the data of the file) times 180/π."""


def degree_series(n: int) -> list[tuple[str, str, int]]:
    """``(entity, RunRecord attribute, column)`` of the degree-valued plot series."""
    out = []
    for attr, group in (("eta", "pose"), ("eta_ref", "reference"), ("error", "error")):
        for i, name in enumerate(POSE_NAMES[n]):
            if name in ANGLES:
                out.append((f"{DEGREES_ROOT}/{group}/{name}", attr, i))
    for i, name in enumerate(VELOCITY_NAMES[n]):
        if name in RATES:
            out.append((f"{DEGREES_ROOT}/velocity/{name}", "nu", i))
    return out


def symbol(name: str) -> str:
    """``psi`` → ``ψ``; other axis names as they are."""
    return _GREEK.get(name, name)


def series_style(entity: str) -> tuple[str, tuple[int, int, int]]:
    """The legend name and colour of a single run's series ``entity`` (without prefix):
    the pose blue and its reference orange, errors red, and the members of a group that
    share a plot (``thrust/1..m``, ``command/1..m``, ``saturated/1..m``, ``disturbance/*``,
    ``zeta/*``, ``current/*``) one colour of :data:`SERIES_PALETTE` each."""
    parts = entity.split("/")
    if parts[0] == "plots" and len(parts) >= 4 and parts[1] == "deg":
        parts = parts[2:]
    group, leaf = parts[0], parts[-1]
    if len(parts) == 1:
        return entity, ACTUAL_COLOR
    if group == "pose":
        return symbol(leaf), ACTUAL_COLOR
    if group == "reference":
        return symbol(leaf) + "*", REFERENCE_COLOR
    if group == "error":
        return f"error {symbol(leaf)}", ERROR_COLOR
    if group == "velocity":
        return symbol(leaf), ACTUAL_COLOR
    names = {"thrust": "T{}", "command": "command {}", "saturated": "saturated {}",
             "disturbance": "τd {}", "zeta": "ζ{}", "current": "{}"}
    if group in names:
        if leaf.isdigit():
            k = int(leaf) - 1
        elif leaf in "NED":
            k = "NED".index(leaf)
        else:  # u, v, w, p, q, r (and their _r relative velocities after N, E, D)
            axis = leaf.removesuffix("_r")
            k = (VELOCITY_NAMES[6].index(axis) if axis in VELOCITY_NAMES[6] else 0) + (
                3 if group == "current" else 0)
        return names[group].format(leaf), SERIES_PALETTE[k % len(SERIES_PALETTE)]
    if group == "tau_c":
        return f"τc {leaf}", ACTUAL_COLOR
    return entity, ACTUAL_COLOR


# ---------------------------------------------------------------------------
# the top view


@dataclass(frozen=True)
class TopView:
    """Frame of the 2-D top view: north up, east right, as the paper's Figures 1 and 4.

    rerun's 2-D space is x right, y down, so a point (north N, east E) is drawn at
    ``(E, −N)`` (:meth:`to_view`). ``east``/``north`` are the drawn ranges [m] (the
    paths with a margin), ``step`` the grid spacing [m]; the legend sits right of the
    paths (``legend_east``), so it never covers them."""

    east: tuple[float, float]
    north: tuple[float, float]
    step: float
    legend_east: float
    down: tuple[float, float] = (0.0, 0.0)
    """Depth range of the paths [m] (0 for planar runs): where the 3-D view looks."""

    @staticmethod
    def to_view(north_east: np.ndarray) -> np.ndarray:
        """(N, 2) (north, east) [m] → rerun 2-D view coordinates ``(east, −north)``."""
        ne = np.asarray(north_east)
        return np.ascontiguousarray(np.stack([ne[:, 1], -ne[:, 0]], axis=1))

    @property
    def bounds(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Visible x (east, legend included) and y (−north) ranges of the view."""
        span = self.east[1] - self.east[0]
        # room left of the grid for the north tick labels, right of it for the legend
        x = (self.east[0] - 0.14 * span, self.legend_east + 0.45 * span)
        return x, (-self.north[1], -self.north[0] + 0.04 * span)

    def eye(self) -> rrb.EyeControls3D:
        """A 3-D camera (NED) looking at the paths' centre from the south-west, above."""
        span = self.north[1] - self.north[0]
        c = np.array([sum(self.north) / 2, sum(self.east) / 2, sum(self.down) / 2])
        return rrb.EyeControls3D(position=c + np.array([-0.9, -0.6, -0.9]) * span,
                                 look_target=c, eye_up=[0.0, 0.0, -1.0])


_TOP_VIEW_MARGIN = 0.08
"""Margin around the paths in the top view, as a fraction of their larger extent."""


def _nice_step(span: float) -> float:
    """A grid spacing 1, 2 or 5 × 10^k giving about 4–8 lines over ``span``."""
    raw = max(span, 1e-9) / 5.0
    k = np.floor(np.log10(raw))
    for f in (1.0, 2.0, 5.0, 10.0):
        if f * 10.0**k >= raw:
            return float(f * 10.0**k)
    return float(10.0 ** (k + 1))


def top_view(paths: list[np.ndarray]) -> TopView:
    """The :class:`TopView` showing every (N, 2) (north, east) or (N, 3) (north, east,
    down) path (finite rows only)."""
    pts = [p[np.all(np.isfinite(p), axis=1)] for p in paths]
    pts = [p for p in pts if p.size]
    if not pts:
        return TopView((-1.0, 1.0), (-1.0, 1.0), 0.5, 1.0)
    depth = [p[:, 2] for p in pts if p.shape[1] > 2]
    down = ((float(min(d.min() for d in depth)), float(max(d.max() for d in depth)))
            if depth else (0.0, 0.0))
    allp = np.concatenate([p[:, :2] for p in pts])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-3))
    margin = _TOP_VIEW_MARGIN * span
    # square data area (equal scale): centre each axis in the larger span
    half = span / 2 + margin
    c = (lo + hi) / 2
    north = (float(c[0] - half), float(c[0] + half))
    east = (float(c[1] - half), float(c[1] + half))
    return TopView(east, north, _nice_step(span), east[1], down)
