"""Parsers of the scenario sections and the top-level parse_scenario / with_overrides."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from marine_pbc.actuation.thrusters import THRUSTER_MODELS, TableCurve
from marine_pbc.errors import ScenarioError, ThrusterError
from marine_pbc.scenario.checks import (
    _check_keys,
    _choice,
    _integer,
    _mapping,
    _number,
    _required,
    _string,
    _vector,
)
from marine_pbc.scenario.config import (
    ALLOCATION_MODES,
    INTEGRATORS,
    JOINT_DOFS,
    MAX_STEPS,
    STEP_COUNT_TOL,
    AllocationConfig,
    InitialConfig,
    ModelConfig,
    NoiseConfig,
    OutputConfig,
    Scenario,
    SimulationConfig,
    ThrusterConfig,
    _frozen_array,
)
from marine_pbc.scenario.controller import model_file, parse_controller
from marine_pbc.scenario.faults import parse_faults
from marine_pbc.scenario.motion import _parse_disturbance, _parse_reference, _pose
from marine_pbc.scenario.navigation import check_duration, parse_navigation
from marine_pbc.scenario.water import parse_current

# ---------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------

TOP_KEYS = ("name", "description", "seed", "model", "simulation", "controller", "reference",
            "disturbances", "noise", "thrusters", "allocation", "initial", "output",
            "current", "faults", "navigation")


def _parse_model(v: Any, base_dir: Path) -> ModelConfig:
    path = "model"
    d = _mapping(v, path, "a mapping with file and joints")
    _check_keys(d, path, ("file", "joints"))
    file = _string(_required(d, "file", path, "the path of the MJCF model file"),
                   "model.file", "the path of the MJCF model file (a string)")
    joints = _choice(d.get("joints", "planar"), "model.joints", JOINT_DOFS)
    return ModelConfig(file=file, path=model_file(file, "model.file", base_dir), joints=joints)


def _parse_simulation(v: Any) -> SimulationConfig:
    path = "simulation"
    d = _mapping(v, path, "a mapping with duration, dt and integrator")
    _check_keys(d, path, ("duration", "dt", "integrator"))
    duration = _number(_required(d, "duration", path, "a positive number of seconds"),
                       "simulation.duration", positive=True,
                       what="a positive number of seconds")
    dt = _number(_required(d, "dt", path, "a positive step in seconds"), "simulation.dt",
                 positive=True, what="a positive step in seconds")
    if dt > duration:
        raise ScenarioError("simulation.dt", d["dt"],
                            f"a step no longer than the duration ({duration:g} s)")
    _check_step_count(duration, dt, d["duration"])
    integrator = _choice(d.get("integrator", "RK4"), "simulation.integrator", INTEGRATORS)
    return SimulationConfig(duration=duration, dt=dt, integrator=integrator)


def _check_step_count(duration: float, dt: float, value: Any) -> None:
    """The duration must be a whole number of steps, and not more than MAX_STEPS."""
    ratio = duration / dt
    if not ratio <= MAX_STEPS * (1.0 + STEP_COUNT_TOL):  # also inf (1e308 / 0.01)
        raise ScenarioError("simulation.duration", value,
                            f"at most {MAX_STEPS:,} steps of dt = {dt:g} s "
                            f"({MAX_STEPS * dt:g} s): the run record is kept in memory")
    steps = round(ratio)
    if abs(ratio - steps) > STEP_COUNT_TOL * max(1.0, ratio):
        raise ScenarioError("simulation.duration", value,
                            f"a whole number of steps of dt = {dt:g} s "
                            f"(e.g. {max(steps, 1) * dt:g} s)")
    if steps > MAX_STEPS:
        raise ScenarioError("simulation.duration", value,
                            f"at most {MAX_STEPS:,} steps of dt = {dt:g} s "
                            f"({MAX_STEPS * dt:g} s): the run record is kept in memory")


def _parse_noise(v: Any, n: int) -> NoiseConfig | None:
    if v is None:
        return None
    path = "noise"
    d = _mapping(v, path, "a mapping of noise standard deviations (or null)")
    angle_key = "heading_deg" if n == 3 else "attitude_deg"
    other = "attitude_deg" if n == 3 else "heading_deg"
    if other in d:
        raise ScenarioError(f"noise.{other}", d[other],
                            f"{angle_key} for model.joints: {'planar' if n == 3 else 'free'}")
    _check_keys(d, path, ("position", angle_key, "velocity_linear", "velocity_angular_deg"))

    def sigma(key: str, unit: str) -> float:
        return _number(d.get(key, 0.0), f"noise.{key}", nonnegative=True,
                       what=f"a non-negative standard deviation [{unit}]")

    return NoiseConfig(position=sigma("position", "m"),
                       attitude=math.radians(sigma(angle_key, "deg")),
                       velocity_linear=sigma("velocity_linear", "m/s"),
                       velocity_angular=math.radians(sigma("velocity_angular_deg", "deg/s")))


def _limit_pair(lim: Any, path: str, what: str) -> tuple[float, float]:
    if not isinstance(lim, list) or len(lim) != 2:
        raise ScenarioError(path, lim, what)
    lo = _number(lim[0], f"{path}[0]")
    hi = _number(lim[1], f"{path}[1]")
    if not lo < hi:
        raise ScenarioError(path, lim, "[min, max] with min < max")
    if not lo <= 0.0 <= hi:
        raise ScenarioError(path, lim, "[min, max] with min <= 0 <= max (a thruster must be "
                                       "able to give zero force)")
    return lo, hi


def _parse_thrusters(v: Any) -> ThrusterConfig:
    if v is None:
        return ThrusterConfig()
    path = "thrusters"
    d = _mapping(v, path, "a mapping with model, limit, time_constant, dead_band, rate_limit")
    _check_keys(d, path, ("model", "curve", "limit", "time_constant", "dead_band",
                          "rate_limit"))
    limits: tuple | None = None
    lim = d.get("limit")
    from_model = False
    what = ("null (unlimited), model, a positive number L (±L N), [min, max] in N, or one "
            "[min, max] per thruster")
    if lim == "model":
        from_model = True
    elif isinstance(lim, list) and lim and all(isinstance(x, list) for x in lim):
        limits = tuple(_limit_pair(x, f"thrusters.limit[{i}]", "[min, max] in N")
                       for i, x in enumerate(lim))
    elif isinstance(lim, list):
        limits = _limit_pair(lim, "thrusters.limit", what)
    elif lim is not None:
        L = _number(lim, "thrusters.limit", positive=True, what=what)
        limits = (-L, L)
    tc = d.get("time_constant")
    time_constant = None
    if tc is not None:
        time_constant = _number(tc, "thrusters.time_constant", positive=True,
                                what="null (no dynamics) or a positive time constant [s]")
    model = _choice(d.get("model", "table" if "curve" in d else "ideal"), "thrusters.model",
                    THRUSTER_MODELS.names)
    curve = None
    if THRUSTER_MODELS.get(model).points:
        raw = _required(d, "curve", path, "[[command, force], ...] points for model: table")
        try:
            curve = tuple(map(tuple, TableCurve(raw).points.tolist()))
        except ThrusterError as exc:
            raise ScenarioError("thrusters.curve", raw, f"[[command, force], ...] ({exc})") \
                from None
    elif "curve" in d:
        raise ScenarioError("thrusters.curve", d["curve"],
                            f"no curve with model: {model} (curve points need model: table)")
    dead_band = _number(d.get("dead_band", 0.0), "thrusters.dead_band", nonnegative=True,
                        what="a non-negative command half-width (N for ideal, V for t200)")
    rl = d.get("rate_limit")
    rate_limit = None
    if rl is not None:
        rate_limit = _number(rl, "thrusters.rate_limit", positive=True,
                             what="null (none) or a positive force rate [N/s]")
    return ThrusterConfig(limits=limits, from_model=from_model, time_constant=time_constant,
                          model=model, curve=curve, dead_band=dead_band, rate_limit=rate_limit)


def _parse_allocation(v: Any, thrusters: ThrusterConfig) -> AllocationConfig:
    if v is None:
        return AllocationConfig()
    path = "allocation"
    d = _mapping(v, path, "a mapping with mode")
    _check_keys(d, path, ("mode", "fault_aware"))
    mode = _choice(d.get("mode", "pseudo_inverse"), "allocation.mode", ALLOCATION_MODES)
    aware = d.get("fault_aware", False)
    if not isinstance(aware, bool):
        raise ScenarioError("allocation.fault_aware", aware,
                            "true or false (does the allocator know of the thruster faults)")
    if mode == "saturate" and thrusters.limits is None and not thrusters.from_model \
            and thrusters.model == "ideal":
        raise ScenarioError("allocation.mode", mode,
                            "pseudo_inverse when thrusters.limit is null with ideal thrusters "
                            "(saturate needs thruster limits or a thrust curve)")
    return AllocationConfig(mode=mode, fault_aware=aware)


def _parse_initial(v: Any, n: int) -> InitialConfig:
    if v is None:
        v = {}
    path = "initial"
    d = _mapping(v, path, "a mapping with position, attitude_deg, velocity, zeta")
    _check_keys(d, path, ("position", "attitude_deg", "velocity", "zeta"))
    eta = _pose(d, path, n, required=False)
    vel_what = "body velocity [u, v, r]" if n == 3 else "body velocity [u, v, w, p, q, r]"
    nu = _vector(d.get("velocity", [0.0] * n), "initial.velocity", n,
                 vel_what + " in m/s and rad/s")
    zeta = _vector(d.get("zeta", [0.0] * n), "initial.zeta", n, "controller integrator state")
    return InitialConfig(eta=_frozen_array(eta), nu=_frozen_array(nu),
                         zeta=_frozen_array(zeta))


def _parse_output(v: Any) -> OutputConfig:
    if v is None:
        return OutputConfig()
    path = "output"
    d = _mapping(v, path, "a mapping with rrd and csv")
    _check_keys(d, path, ("rrd", "csv"))
    out = {}
    for key in ("rrd", "csv"):
        val = d.get(key)
        if val is not None:
            val = _string(val, f"output.{key}", "null or a file path")
            if not val.strip():
                raise ScenarioError(f"output.{key}", val, "null or a non-empty file path")
            if "\0" in val:
                raise ScenarioError(f"output.{key}", val, "a file path without NUL characters")
        out[key] = val
    return OutputConfig(**out)


def parse_scenario(data: Any, *, base_dir: str | Path, text: str = "",
                   source: str = "<string>", source_path: Path | None = None) -> Scenario:
    """Validate a scenario given as the ``yaml.safe_load`` result.

    ``base_dir`` is the directory relative model paths start from; ``source``
    names the input in errors about the document as a whole.
    """
    if data is None:
        raise ScenarioError(source, "", "a YAML mapping of scenario keys (the file is empty)")
    if not isinstance(data, dict):
        raise ScenarioError(source, data, "a YAML mapping of scenario keys at the top level")
    d = _mapping(data, "")
    _check_keys(d, "", TOP_KEYS)

    if source_path is not None:
        default_name = source_path.stem
    else:
        default_name = Path(source).stem if source != "<string>" else "scenario"
    name = _string(d.get("name", default_name), "name", "a string")
    if not name.strip():
        raise ScenarioError("name", name, "a non-empty string")
    if "\0" in name:
        raise ScenarioError("name", name, "a string without NUL characters")
    description = d.get("description", "")
    description = _string("" if description is None else description, "description")
    seed = _integer(d.get("seed", 0), "seed", "a non-negative integer")
    if seed < 0:
        raise ScenarioError("seed", seed, "a non-negative integer")

    model = _parse_model(_required(d, "model", "", "a mapping with file and joints"),
                         Path(base_dir))
    n = model.n
    simulation = _parse_simulation(_required(d, "simulation", "",
                                             "a mapping with duration, dt and integrator"))
    controller = parse_controller(_required(d, "controller", "", "a mapping with gains"),
                                   n, simulation.dt, Path(base_dir))
    reference = _parse_reference(_required(d, "reference", "", "a mapping with a type"), n)

    dist_v = d.get("disturbances")
    if dist_v is None:
        dist_v = []
    if not isinstance(dist_v, list):
        raise ScenarioError("disturbances", dist_v, "a list of disturbances (or nothing)")
    disturbances = tuple(_parse_disturbance(x, f"disturbances[{i}]", n)
                         for i, x in enumerate(dist_v))

    current = parse_current(d.get("current"), n)
    faults = parse_faults(d.get("faults"))
    noise = _parse_noise(d.get("noise"), n)
    thrusters = _parse_thrusters(d.get("thrusters"))
    allocation = _parse_allocation(d.get("allocation"), thrusters)
    initial = _parse_initial(d.get("initial"), n)
    output = _parse_output(d.get("output"))
    navigation = parse_navigation(d.get("navigation"), simulation.dt, simulation.duration)

    return Scenario(name=name, description=description.strip(), seed=seed, model=model,
                    simulation=simulation, controller=controller, reference=reference,
                    disturbances=disturbances, noise=noise, thrusters=thrusters,
                    allocation=allocation, initial=initial, output=output,
                    source_path=source_path, text=text, current=current,
                    faults=faults, navigation=navigation)


def with_overrides(scenario: Scenario, seed: int | None = None,
                   duration: float | None = None) -> Scenario:
    """A copy with the command-line overrides applied (validated like the YAML)."""
    changes: dict[str, Any] = {}
    if seed is not None:
        s = _integer(seed, "seed", "a non-negative integer")
        if s < 0:
            raise ScenarioError("seed", seed, "a non-negative integer")
        changes["seed"] = s
    if duration is not None:
        T = _number(duration, "simulation.duration", positive=True,
                    what="a positive number of seconds")
        if scenario.simulation.dt > T:
            raise ScenarioError("simulation.duration", duration,
                                f"a duration no shorter than simulation.dt = "
                                f"{scenario.simulation.dt:g} s")
        _check_step_count(T, scenario.simulation.dt, duration)
        check_duration(scenario.navigation, T)
        changes["simulation"] = dataclasses.replace(scenario.simulation, duration=T)
    return dataclasses.replace(scenario, **changes) if changes else scenario
