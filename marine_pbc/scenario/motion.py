"""Parsers of the reference and disturbance sections."""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any

import numpy as np

from marine_pbc.errors import ScenarioError
from marine_pbc.scenario.checks import (
    _check_keys,
    _choice,
    _count,
    _key,
    _mapping,
    _number,
    _required,
    _vector,
    _window,
)
from marine_pbc.scenario.config import (
    DISTURBANCE_TYPES,
    REFERENCE_TYPES,
    DisturbanceConfig,
    ReferenceConfig,
    _frozen_array,
    n_attitude,
    n_position,
)


def _planar_xy(v: Any, path: str) -> tuple[float, float]:
    x, y = _vector(v, path, 2, "[x, y] in m")
    return (x, y)


def _pose(d: dict, path: str, n: int, *, required: bool) -> np.ndarray:
    """Pose from ``position`` ([x, y] / [x, y, z]) and ``attitude_deg``
    ([psi] / [phi, theta, psi])."""
    k, ka = n_position(n), n_attitude(n)
    pos_what = "[x, y] in m" if n == 3 else "[x, y, z] in m"
    att_what = "[psi] in degrees" if n == 3 else "[phi, theta, psi] in degrees"
    if required:
        pos_v = _required(d, "position", path, f"a list of {k} numbers ({pos_what})")
        att_v = _required(d, "attitude_deg", path,
                          f"a list of {_count(ka, 'number')} ({att_what})")
    else:
        pos_v = d.get("position", [0.0] * k)
        att_v = d.get("attitude_deg", [0.0] * ka)
    pos = _vector(pos_v, _key(path, "position"), k, pos_what)
    att = _vector(att_v, _key(path, "attitude_deg"), ka, att_what)
    return np.array(pos + tuple(math.radians(a) for a in att))


def _heading_option(d: dict, path: str) -> str | float:
    """``heading: tangent`` (default) or ``heading_deg: <fixed>`` → "tangent" or radians."""
    if "heading" in d and "heading_deg" in d:
        raise ScenarioError(_key(path, "heading_deg"), d["heading_deg"],
                            "either heading: tangent or heading_deg, not both")
    if "heading_deg" in d:
        return math.radians(_number(d["heading_deg"], _key(path, "heading_deg"),
                                    what="a fixed heading in degrees"))
    h = d.get("heading", "tangent")
    if h != "tangent":
        raise ScenarioError(_key(path, "heading"), h,
                            "tangent (use heading_deg for a fixed heading)")
    return "tangent"


def _direction(d: dict, path: str) -> int:
    direction = d.get("direction", 1)
    if isinstance(direction, bool) or direction not in (1, -1):
        raise ScenarioError(_key(path, "direction"), direction,
                            "+1 (phase increasing: from +x towards +y) or -1")
    return int(direction)


def _depth(d: dict, path: str, n: int) -> float:
    if "depth" in d and n != 6:
        raise ScenarioError(_key(path, "depth"), d["depth"],
                            "no depth for model.joints: planar (depth needs joints: free)")
    return _number(d.get("depth", 0.0), _key(path, "depth"), what="a depth z [m] (NED, down)")


CIRCLE_KEYS = ("type", "radius", "period", "center", "start_phase_deg", "direction", "heading",
               "heading_deg", "depth")
SINUSOID_KEYS = ("type", "forward_speed", "amplitude", "period", "start", "start_heading_deg",
                 "heading", "heading_deg", "depth")
HELIX_KEYS = ("type", "radius", "period", "depth_rate", "center", "start_phase_deg",
              "direction", "heading", "heading_deg")


def _positive(d: dict, path: str, key: str, what: str) -> float:
    return _number(_required(d, key, path, what), _key(path, key), positive=True, what=what)


def _circle_params(d: dict, path: str, n: int) -> dict[str, Any]:
    _check_keys(d, path, CIRCLE_KEYS)
    p: dict[str, Any] = {}
    p["radius"] = _positive(d, path, "radius", "a positive radius [m]")
    p["period"] = _positive(d, path, "period", "a positive period [s]")
    p["center"] = _planar_xy(d.get("center", [0.0, 0.0]), "reference.center")
    p["start_phase"] = math.radians(_number(d.get("start_phase_deg", 0.0),
                                            "reference.start_phase_deg",
                                            what="a phase in degrees"))
    p["direction"] = _direction(d, path)
    p["heading"] = _heading_option(d, path)
    p["n"] = n
    p["depth"] = _depth(d, path, n)
    return p


def _sinusoid_params(d: dict, path: str, n: int) -> dict[str, Any]:
    _check_keys(d, path, SINUSOID_KEYS)
    p: dict[str, Any] = {}
    p["forward_speed"] = _positive(d, path, "forward_speed", "a positive forward speed [m/s]")
    p["amplitude"] = _number(_required(d, "amplitude", path, "an amplitude [m]"),
                             "reference.amplitude", what="an amplitude [m]")
    p["period"] = _positive(d, path, "period", "a positive period [s]")
    p["start"] = _planar_xy(d.get("start", [0.0, 0.0]), "reference.start")
    p["start_heading"] = math.radians(_number(d.get("start_heading_deg", 0.0),
                                              "reference.start_heading_deg",
                                              what="a heading in degrees"))
    p["heading"] = _heading_option(d, path)
    p["n"] = n
    p["depth"] = _depth(d, path, n)
    return p


def _constant_params(d: dict, path: str, n: int) -> dict[str, Any]:
    _check_keys(d, path, ("type", "position", "attitude_deg"))
    return {"pose": _frozen_array(_pose(d, path, n, required=True))}


def _helix_params(d: dict, path: str, n: int) -> dict[str, Any]:
    if n != 6:
        raise ScenarioError("reference.type", "helix",
                            "a planar reference type (helix needs model.joints: free)")
    _check_keys(d, path, HELIX_KEYS)
    p: dict[str, Any] = {}
    p["radius"] = _positive(d, path, "radius", "a positive radius [m]")
    p["period"] = _positive(d, path, "period", "a positive period [s]")
    p["depth_rate"] = _number(_required(d, "depth_rate", path, "a depth rate [m/s]"),
                              "reference.depth_rate", what="a depth rate [m/s]")
    center = d.get("center", [0.0, 0.0, 0.0])
    if isinstance(center, list) and len(center) == 2:
        center = [*center, 0.0]
    p["center"] = _vector(center, "reference.center", 3, "[x, y, z] or [x, y] in m")
    p["start_phase"] = math.radians(_number(d.get("start_phase_deg", 0.0),
                                            "reference.start_phase_deg",
                                            what="a phase in degrees"))
    p["direction"] = _direction(d, path)
    p["heading"] = _heading_option(d, path)
    return p


def _parse_reference(v: Any, n: int) -> ReferenceConfig:
    path = "reference"
    d = _mapping(v, path, "a mapping with a type")
    kind = _choice(_required(d, "type", path, "one of " + ", ".join(REFERENCE_TYPES)),
                   "reference.type", REFERENCE_TYPES)
    p = REFERENCE_PARAMETERS[kind](d, path, n)
    config = ReferenceConfig(kind=kind, params=MappingProxyType(p))
    try:
        config.build()
    except ValueError as e:  # what the constructor itself rejects (e.g. a waypoint pause)
        raise ScenarioError(path, {k: d[k] for k in d if k != "type"},
                            f"a valid {kind} reference ({e})") from None
    return config


REFERENCE_PARAMETERS = MappingProxyType({
    "circle": _circle_params, "sinusoid": _sinusoid_params, "constant": _constant_params,
    "waypoints": lambda d, path, n: _parse_waypoints(d, path, n), "helix": _helix_params})
"""The YAML parameter parser of each ``reference.type`` (``REFERENCES`` in
:mod:`marine_pbc.guidance.references`): ``(mapping, key path, n) -> keyword arguments``."""


def _parse_waypoints(d: dict, path: str, n: int) -> dict[str, Any]:
    """``points`` (one row per waypoint), ``times`` and ``heading``.

    ``heading: given`` (default): rows are [x, y, psi_deg] (planar) or
    [x, y, z, phi_deg, theta_deg, psi_deg] (free), angles interpolated as
    given (write a continuous sequence). ``heading: tangent``: rows are
    positions only ([x, y] or [x, y, z]); the heading follows the direction of
    travel, roll = pitch = 0. The path is C² through the points, at rest at the
    first and last (see :class:`marine_pbc.guidance.references.Waypoints`).
    """
    _check_keys(d, path, ("type", "points", "times", "heading"))
    k_pos = n_position(n)
    heading = d.get("heading", "given")
    if heading not in ("given", "tangent"):
        raise ScenarioError(_key(path, "heading"), heading,
                            "given (angles in each point) or tangent (positions only)")
    tangent = heading == "tangent"
    width = k_pos if tangent else n
    if n == 3:
        row_what = "[x, y] in m" if tangent else "[x, y, psi_deg] (or set heading: tangent)"
    else:
        row_what = ("[x, y, z] in m" if tangent else
                    "[x, y, z, phi_deg, theta_deg, psi_deg] (or set heading: tangent)")
    pts_v = _required(d, "points", path, f"a list of at least 2 points {row_what}")
    ppath = _key(path, "points")
    if not isinstance(pts_v, list) or len(pts_v) < 2:
        raise ScenarioError(ppath, pts_v, f"a list of at least 2 points {row_what}")
    rows = [_vector(r, f"{ppath}[{i}]", width, row_what) for i, r in enumerate(pts_v)]
    times_v = _required(d, "times", path, f"a list of {len(rows)} increasing times [s]")
    tpath = _key(path, "times")
    times = _vector(times_v, tpath, len(rows), "one increasing time [s] per point")
    for i, t in enumerate(times):
        if t < 0:
            raise ScenarioError(f"{tpath}[{i}]", t, "a non-negative time [s]")
        if i and t <= times[i - 1]:
            raise ScenarioError(f"{tpath}[{i}]", t,
                                f"a time after the previous one ({times[i - 1]:g} s)")
    arr = np.array(rows, dtype=float)
    if not tangent:
        arr[:, k_pos:] = np.radians(arr[:, k_pos:])
    return {"points": _frozen_array(arr), "times": _frozen_array(times), "n": n,
            "heading": heading}


def _axes(n: int) -> str:
    return "[X, Y, N]" if n == 3 else "[X, Y, Z, K, M, N]"


def _body_step_params(d: dict, path: str, n: int) -> dict[str, Any]:
    axes = _axes(n)
    _check_keys(d, path, ("type", "value", "start", "end"))
    return {"value": _frozen_array(_vector(
        _required(d, "value", path, f"a list of {n} numbers {axes}"),
        _key(path, "value"), n, f"body-frame force/moment {axes}"))}


def _body_sine_params(d: dict, path: str, n: int) -> dict[str, Any]:
    axes = _axes(n)
    p: dict[str, Any] = {}
    _check_keys(d, path, ("type", "amplitude", "omega", "frequency_hz", "phase",
                          "phase_deg", "start", "end"))
    p["amplitude"] = _frozen_array(_vector(
        _required(d, "amplitude", path, f"a list of {n} numbers {axes}"),
        _key(path, "amplitude"), n, f"body-frame force/moment amplitude {axes}"))
    if "omega" in d and "frequency_hz" in d:
        raise ScenarioError(_key(path, "frequency_hz"), d["frequency_hz"],
                            "either omega [rad/s] or frequency_hz, not both")
    if "frequency_hz" in d:
        p["omega"] = 2 * math.pi * _number(d["frequency_hz"], _key(path, "frequency_hz"),
                                           positive=True, what="a positive frequency [Hz]")
    else:
        p["omega"] = _number(_required(d, "omega", path, "an angular frequency [rad/s] "
                                       "(or frequency_hz)"),
                             _key(path, "omega"), positive=True,
                             what="a positive angular frequency [rad/s]")
    if "phase" in d and "phase_deg" in d:
        raise ScenarioError(_key(path, "phase_deg"), d["phase_deg"],
                            "either phase [rad] or phase_deg, not both")
    if "phase_deg" in d:
        p["phase"] = math.radians(_number(d["phase_deg"], _key(path, "phase_deg")))
    else:
        p["phase"] = _number(d.get("phase", 0.0), _key(path, "phase"),
                             what="a phase [rad]")
    return p


def _ned_constant_params(d: dict, path: str, n: int) -> dict[str, Any]:
    p: dict[str, Any] = {}
    _check_keys(d, path, ("type", "force", "torque", "start", "end"))
    k = n_position(n)
    what = "[F_N, F_E] in N" if n == 3 else "[F_N, F_E, F_D] in N"
    p["force"] = _frozen_array(_vector(
        _required(d, "force", path, f"a list of {k} numbers {what}"),
        _key(path, "force"), k, what))
    if d.get("torque") is not None:
        tpath = _key(path, "torque")
        if n == 3:
            p["torque"] = _number(d["torque"], tpath, what="a yaw moment [N·m]")
        else:
            p["torque"] = _vector(d["torque"], tpath, 3, "NED moment [M_N, M_E, M_D] in N·m")
    return p


DISTURBANCE_PARAMETERS = MappingProxyType({
    "body_step": _body_step_params, "body_sine": _body_sine_params,
    "ned_constant": _ned_constant_params})
"""The YAML parameter parser of each ``disturbances[].type`` (``DISTURBANCES`` in
:mod:`marine_pbc.physics.disturbances`), without the window (``start``, ``end``)."""


def _parse_disturbance(v: Any, path: str, n: int) -> DisturbanceConfig:
    d = _mapping(v, path, "a mapping with a type")
    kind = _choice(_required(d, "type", path, "one of " + ", ".join(DISTURBANCE_TYPES)),
                   _key(path, "type"), DISTURBANCE_TYPES)
    p = DISTURBANCE_PARAMETERS[kind](d, path, n)
    p["start"], p["end"] = _window(d, path)
    config = DisturbanceConfig(kind=kind, params=MappingProxyType(p))
    try:
        config.build()
    except ValueError as e:  # anything the constructor rejects that we did not
        raise ScenarioError(path, {k: d[k] for k in d if k != "type"},
                            f"a valid {kind} disturbance ({e})") from None
    return config


