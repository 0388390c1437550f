"""Scenario files: schema, loading and validation.

A scenario YAML file describes one run (model, integration, controller gains,
reference, disturbances, measurement noise, thruster limits, initial state and
default outputs). :func:`load_scenario` reads it with ``yaml.safe_load`` and
turns it into frozen dataclasses; every problem is reported as one
:class:`~marine_pbc.errors.ScenarioError` naming the full key path
(``disturbances[1].start``), the offending value and what was expected.

Units: SI and radians everywhere in the dataclasses. Degrees appear only in
the YAML, under keys ending in ``_deg``; they are converted here.

The reference and disturbance ``params`` mappings hold exactly the keyword
arguments of the constructors in :mod:`marine_pbc.references` and
:mod:`marine_pbc.disturbances` (``Circle(**params)`` etc.), already in SI
units and radians.

Schema (n = 3 for ``model.joints: planar``, 6 for ``free``; "pos" vectors are
[x, y] / [x, y, z], "att" vectors [psi] / [phi, theta, psi]; [default])::

    name: str [file stem]          description: str [""]        seed: int >= 0 [0]
    model:       file (relative to the scenario file, else models/), joints [planar]
    simulation:  duration > 0, dt in (0, duration], integrator RK4|Euler [RK4]
    controller:  mode continuous|sampled [continuous], rate_hz (sampled only; 1/rate
                 an integer multiple of dt), singularity_margin_deg in (0, 90) [5],
                 gains: S11 S22 S33 K_I K_d, each n numbers (diagonal) or n×n
    reference:   type circle:    radius, period, center [0,0], start_phase_deg [0],
                                 direction ±1 [1], heading tangent | heading_deg,
                                 depth (free only) [0]
                 type sinusoid:  forward_speed > 0, amplitude, period, start [0,0],
                                 start_heading_deg [0], heading | heading_deg, depth
                 type constant:  position (pos), attitude_deg (att)
                 type waypoints: points, times (increasing), heading given|tangent
                                 [given]; given: rows pos+att_deg, tangent: rows pos
                 type helix:     (free only) radius, period, depth_rate,
                                 center [x,y(,z)], start_phase_deg, direction, heading
    disturbances: list of {type, start [0], end [forever]} with
                 body_step: value (n) | body_sine: amplitude (n), omega | frequency_hz,
                 phase | phase_deg [0] (sin(omega t + phase), t absolute) |
                 ned_constant: force [F_N, F_E(, F_D)], torque (optional)
    noise:       (omit/null: none) position, heading_deg (planar) | attitude_deg
                 (free), velocity_linear, velocity_angular_deg; sigmas >= 0 [0]
    thrusters:   limit null | model | L > 0 | [min, max] [null],
                 time_constant null | > 0 [null]
    allocation:  mode pseudo_inverse | saturate (needs a limit) [pseudo_inverse]
    initial:     position (pos), attitude_deg (att), velocity (n), zeta (n) [zeros]
    output:      rrd, csv: default CLI output paths (relative to the cwd) [null]
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import yaml

from .errors import GainError, ScenarioError

REPO_DIR = Path(__file__).resolve().parent.parent
"""The checkout holding the package (``scenarios/`` and ``models/`` live here)."""

SCENARIOS_DIR = REPO_DIR / "scenarios"
"""Bundled scenario files."""

MODELS_DIR = REPO_DIR / "models"
"""Bundled MJCF models; a bare ``model.file`` name is also looked up here."""

RATE_MULTIPLE_TOL = 1e-9
"""Relative tolerance on "1/rate_hz is an integer multiple of dt": the ratio
(1/rate_hz)/dt may differ from an integer by this much (absorbs the binary
rounding of decimal values such as dt = 0.01, rate_hz = 20)."""

STEP_COUNT_TOL = 1e-9
"""Slack when counting the steps that fit in the duration, so that a duration
that is a multiple of dt in decimal (150 / 0.01) gives the exact count."""

MAX_SINGULARITY_MARGIN_DEG = 90.0
"""The singularity margin is measured from theta = +-90 deg; it must be below this."""

JOINT_DOFS = {"planar": 3, "free": 6}
"""DOF count of each joint set of the model."""

INTEGRATORS = ("RK4", "Euler")
CONTROLLER_MODES = ("continuous", "sampled")
ALLOCATION_MODES = ("pseudo_inverse", "saturate")
REFERENCE_TYPES = ("circle", "sinusoid", "constant", "waypoints", "helix")
DISTURBANCE_TYPES = ("body_step", "body_sine", "ned_constant")
GAIN_NAMES = ("S11", "S22", "S33", "K_I", "K_d")

GAIN_CONDITIONS = {
    "S11": "S11 + S11ᵀ negative definite",
    "S22": "S22 + S22ᵀ negative definite",
    "S33": "S33 + S33ᵀ negative definite",
    "K_I": "K_I symmetric positive definite",
    "K_d": "K_d symmetric positive definite",
}
"""What each gain must satisfy (section 4 of the paper), for error messages."""


# ---------------------------------------------------------------------------
# Dataclasses
# ---------------------------------------------------------------------------


def n_position(n: int) -> int:
    """Number of position coordinates in a pose of n DOF (2 planar, 3 free)."""
    return 2 if n == 3 else 3


def n_attitude(n: int) -> int:
    """Number of Euler angles in a pose of n DOF (1 planar: psi, 3 free)."""
    return n - n_position(n)


def _frozen_array(values: Any) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True)
class ModelConfig:
    """``model:``. ``path`` is the resolved, existing MJCF file."""

    file: str
    """As written in the scenario."""
    path: Path
    """Absolute path of the model file."""
    joints: str
    """``"planar"`` (surge, sway, yaw) or ``"free"`` (6 DOF)."""

    @property
    def n(self) -> int:
        return JOINT_DOFS[self.joints]


@dataclass(frozen=True)
class SimulationConfig:
    """``simulation:``."""

    duration: float
    """Simulated time [s]."""
    dt: float
    """Integration step [s]."""
    integrator: str
    """``"RK4"`` or ``"Euler"``."""

    @property
    def steps(self) -> int:
        """Number of integration steps: ``floor(duration / dt)`` (the recorded
        rows are ``steps + 1``, at ``k * dt``)."""
        return int(math.floor(self.duration / self.dt + STEP_COUNT_TOL))


@dataclass(frozen=True, eq=False)
class ControllerConfig:
    """``controller:``. Gain matrices are read-only n×n arrays."""

    mode: str
    """``"continuous"`` (evaluated at every integrator stage) or ``"sampled"``."""
    rate_hz: float | None
    """Control rate for ``sampled`` (None for continuous)."""
    sample_steps: int
    """Integration steps per control sample (1 for continuous)."""
    singularity_margin: float
    """Minimum distance of theta from +-pi/2 [rad] (6 DOF only)."""
    S11: np.ndarray
    S22: np.ndarray
    S33: np.ndarray
    K_I: np.ndarray
    K_d: np.ndarray

    def gains(self) -> Any:
        """A :class:`marine_pbc.controller.Gains` built from the matrices."""
        from .controller import Gains

        return Gains(**{name: np.array(getattr(self, name)) for name in GAIN_NAMES})


@dataclass(frozen=True, eq=False)
class ReferenceConfig:
    """``reference:``. ``kind`` is the YAML ``type``; ``params`` are the
    constructor keyword arguments (SI units, radians):

    - ``circle`` → ``Circle(radius, period, center, start_phase, direction, heading, n,
      depth)``
    - ``sinusoid`` → ``Sinusoid(forward_speed, amplitude, period, start, start_heading,
      heading, n, depth)``
    - ``constant`` → ``ConstantPose(pose)``
    - ``waypoints`` → ``Waypoints(points, times, n, heading)``
    - ``helix`` → ``Helix(radius, period, depth_rate, center, start_phase, direction,
      heading)``

    ``heading`` is ``"tangent"`` or a fixed angle [rad] (waypoints: ``"tangent"``
    or ``"given"``). :meth:`build` constructs the object.
    """

    kind: str
    params: Mapping[str, Any]

    def build(self) -> Any:
        """The reference object, e.g. ``Circle(**params)``."""
        from . import references

        cls = {"circle": references.Circle, "sinusoid": references.Sinusoid,
               "constant": references.ConstantPose, "waypoints": references.Waypoints,
               "helix": references.Helix}[self.kind]
        return cls(**self.params)


@dataclass(frozen=True, eq=False)
class DisturbanceConfig:
    """One entry of ``disturbances:``. ``kind`` is the YAML ``type``:

    - ``body_step`` → ``BodyStep(value, start, end)``
    - ``body_sine`` → ``BodySine(amplitude, omega, phase, start, end)``
    - ``ned_constant`` → ``NedConstant(force, start, end[, torque])``

    ``end`` is ``math.inf`` when the YAML leaves it out. :meth:`build`
    constructs the object.
    """

    kind: str
    params: Mapping[str, Any]

    def build(self) -> Any:
        """The disturbance object, e.g. ``BodyStep(**params)``."""
        from . import disturbances

        cls = {"body_step": disturbances.BodyStep, "body_sine": disturbances.BodySine,
               "ned_constant": disturbances.NedConstant}[self.kind]
        return cls(**self.params)

    @property
    def start(self) -> float:
        return float(self.params["start"])

    @property
    def end(self) -> float:
        return float(self.params["end"])


@dataclass(frozen=True)
class NoiseConfig:
    """``noise:``: standard deviations of additive white Gaussian measurement
    noise (SI, radians). ``attitude`` applies to every Euler angle (the heading
    alone in the planar case)."""

    position: float = 0.0
    """[m]"""
    attitude: float = 0.0
    """[rad]"""
    velocity_linear: float = 0.0
    """[m/s]"""
    velocity_angular: float = 0.0
    """[rad/s]"""

    def eta_sigma(self, n: int) -> np.ndarray:
        """Per-coordinate sigma of the pose measurement, shape (n,)."""
        k = n_position(n)
        return np.array([self.position] * k + [self.attitude] * (n - k))

    def nu_sigma(self, n: int) -> np.ndarray:
        """Per-coordinate sigma of the body-velocity measurement, shape (n,)."""
        k = n_position(n)
        return np.array([self.velocity_linear] * k + [self.velocity_angular] * (n - k))

    def build(self, rng: np.random.Generator, n: int) -> Any:
        """A :class:`marine_pbc.noise.MeasurementNoise` with these sigmas."""
        from .noise import MeasurementNoise

        return MeasurementNoise(self.position, self.attitude, self.velocity_linear,
                                self.velocity_angular, rng=rng, n=n)

    @property
    def is_zero(self) -> bool:
        return not any((self.position, self.attitude, self.velocity_linear,
                        self.velocity_angular))


@dataclass(frozen=True)
class ThrusterConfig:
    """``thrusters:``."""

    limits: tuple[float, float] | None = None
    """(min, max) force of every thruster [N]; None = unlimited (ideal), or
    the model's limits when ``from_model``."""
    from_model: bool = False
    """``limit: model``: use the model's actuator ``ctrlrange`` as the limits."""
    time_constant: float | None = None
    """First-order lag [s]; None = no thruster dynamics."""


@dataclass(frozen=True)
class AllocationConfig:
    """``allocation:``."""

    mode: str = "pseudo_inverse"
    """``"pseudo_inverse"`` or ``"saturate"`` (needs thruster limits)."""


@dataclass(frozen=True, eq=False)
class InitialConfig:
    """``initial:``: read-only arrays of length n (SI, radians)."""

    eta: np.ndarray
    """Pose [x, y, psi] or [x, y, z, phi, theta, psi]."""
    nu: np.ndarray
    """Body velocity."""
    zeta: np.ndarray
    """Integrator state of the controller."""


@dataclass(frozen=True)
class OutputConfig:
    """``output:``: default output paths for the CLI (relative paths are taken
    relative to the current working directory when the CLI runs)."""

    rrd: str | None = None
    csv: str | None = None


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario."""

    name: str
    description: str
    seed: int
    model: ModelConfig
    simulation: SimulationConfig
    controller: ControllerConfig
    reference: ReferenceConfig
    disturbances: tuple[DisturbanceConfig, ...]
    noise: NoiseConfig | None
    """None when the scenario is noise-free."""
    thrusters: ThrusterConfig
    allocation: AllocationConfig
    initial: InitialConfig
    output: OutputConfig
    source_path: Path | None = None
    """The file it was loaded from (None for :func:`parse_scenario` input)."""
    text: str = field(default="", repr=False)
    """The raw YAML text (stored in recordings)."""

    @property
    def n(self) -> int:
        """DOF count: 3 (planar) or 6 (free)."""
        return self.model.n


# ---------------------------------------------------------------------------
# YAML loading
# ---------------------------------------------------------------------------


class _Loader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys and reads ``1e-3`` as a float
    (YAML 1.2 style; PyYAML's YAML 1.1 rules would make it a string)."""


_FLOAT_RE = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+][0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_RE, list("-+0123456789."))


def _construct_mapping(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    seen: dict[Any, Any] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            duplicate = key in seen
        except TypeError:  # unhashable key; construct_mapping reports it
            duplicate = False
        if duplicate:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, f"found duplicate key {key!r}", mark)
        seen[key] = None
    return loader.construct_mapping(node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _yaml_error(err: yaml.YAMLError, source: str, text: str) -> ScenarioError:
    mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
    problem = getattr(err, "problem", None) or str(err)
    if mark is None:
        return ScenarioError(source, "", f"valid YAML ({problem})")
    lines = text.splitlines()
    line = lines[mark.line].strip() if 0 <= mark.line < len(lines) else ""
    return ScenarioError(f"{source}:{mark.line + 1}:{mark.column + 1}", line,
                         f"valid YAML ({problem})")


def load_scenario(path: str | Path) -> Scenario:
    """Read, parse and validate a scenario file.

    Raises :class:`ScenarioError`; for problems with the file as a whole
    (missing, unreadable, YAML syntax, empty, not a mapping) the key path is
    the file path (``path:line:column`` for syntax errors).
    """
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise ScenarioError(source, str(path), "an existing scenario file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(source, str(path), f"a readable UTF-8 text file ({e})") from None
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as e:
        raise _yaml_error(e, source, text) from None
    return parse_scenario(data, base_dir=path.resolve().parent, text=text, source=source,
                          source_path=path.resolve())


def parse_scenario_text(text: str, *, base_dir: str | Path, source: str = "<string>") -> Scenario:
    """Parse scenario YAML given as a string (model paths relative to base_dir)."""
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as e:
        raise _yaml_error(e, source, text) from None
    return parse_scenario(data, base_dir=base_dir, text=text, source=source)


# ---------------------------------------------------------------------------
# Value checkers
# ---------------------------------------------------------------------------


class _MissingType:
    def __repr__(self) -> str:
        return "nothing (key missing)"


_MISSING: Any = _MissingType()


def _key(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _type_name(value: Any) -> str:
    return type(value).__name__


def _mapping(value: Any, path: str, what: str = "a mapping") -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(path, value, what)
    for k in value:
        if not isinstance(k, str):
            raise ScenarioError(_key(path, str(k)), k, "a string key")
    return value


def _check_keys(d: dict, path: str, allowed: Iterable[str]) -> None:
    allowed = list(allowed)
    for k in d:
        if k not in allowed:
            hint = difflib.get_close_matches(k, allowed, n=1)
            extra = f"; did you mean {hint[0]!r}?" if hint else ""
            raise ScenarioError(
                _key(path, k), d[k],
                f"one of the known keys {', '.join(sorted(allowed))} ({k!r} is unknown{extra})")


def _required(d: dict, key: str, path: str, expected: str) -> Any:
    if key not in d:
        raise ScenarioError(_key(path, key), _MISSING, expected)
    return d[key]


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(v: Any, path: str, *, positive: bool = False, nonnegative: bool = False,
            what: str | None = None) -> float:
    """A finite real number (bool is not a number)."""
    if what is None:
        what = ("a positive number" if positive else
                "a non-negative number" if nonnegative else "a finite number")
    if not _is_number(v):
        raise ScenarioError(path, v, what)
    x = float(v)
    if not math.isfinite(x):
        raise ScenarioError(path, v, what if "finite" in what else what + " (finite)")
    if (positive and x <= 0) or (nonnegative and x < 0):
        raise ScenarioError(path, v, what)
    return x


def _integer(v: Any, path: str, what: str = "an integer") -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ScenarioError(path, v, what)
    return int(v)


def _string(v: Any, path: str, what: str = "a string") -> str:
    if not isinstance(v, str):
        raise ScenarioError(path, v, what)
    return v


def _choice(v: Any, path: str, choices: Iterable[str]) -> str:
    choices = tuple(choices)
    if not isinstance(v, str) or v not in choices:
        raise ScenarioError(path, v, "one of " + ", ".join(choices))
    return v


def _vector(v: Any, path: str, length: int, what: str) -> tuple[float, ...]:
    """A list of ``length`` finite numbers."""
    expected = f"a list of {_count(length, 'number')} ({what})"
    if not isinstance(v, list) or len(v) != length:
        raise ScenarioError(path, v, expected)
    return tuple(_number(x, f"{path}[{i}]") for i, x in enumerate(v))


def _count(k: int, noun: str) -> str:
    return f"{k} {noun}" if k == 1 else f"{k} {noun}s"


def _window(d: dict, path: str) -> tuple[float, float]:
    start = _number(d.get("start", 0.0), _key(path, "start"), nonnegative=True,
                    what="a non-negative time [s]")
    end_v = d.get("end")
    if end_v is None:
        return start, math.inf
    end = _number(end_v, _key(path, "end"), what="a time [s] after start, or null (forever)")
    if end <= start:
        raise ScenarioError(_key(path, "end"), end_v, f"a time after start = {start:g} s")
    return start, end


# ---------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------

TOP_KEYS = ("name", "description", "seed", "model", "simulation", "controller", "reference",
            "disturbances", "noise", "thrusters", "allocation", "initial", "output")


def _parse_model(v: Any, base_dir: Path) -> ModelConfig:
    path = "model"
    d = _mapping(v, path, "a mapping with file and joints")
    _check_keys(d, path, ("file", "joints"))
    file = _string(_required(d, "file", path, "the path of the MJCF model file"),
                   "model.file", "the path of the MJCF model file (a string)")
    joints = _choice(d.get("joints", "planar"), "model.joints", JOINT_DOFS)
    candidates = [Path(base_dir) / file]
    if not Path(file).is_absolute():
        candidates.append(MODELS_DIR / file)
    for c in candidates:
        if c.is_file():
            return ModelConfig(file=file, path=c.resolve(), joints=joints)
    shown = " or ".join(str(c) for c in dict.fromkeys(candidates))
    raise ScenarioError("model.file", file, f"an existing model file (looked for {shown})")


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
    integrator = _choice(d.get("integrator", "RK4"), "simulation.integrator", INTEGRATORS)
    return SimulationConfig(duration=duration, dt=dt, integrator=integrator)


def _gain_matrix(v: Any, path: str, n: int) -> np.ndarray:
    expected = f"a list of {n} numbers (the diagonal) or a {n}×{n} nested list ({n} DOF)"
    if not isinstance(v, list) or len(v) != n:
        raise ScenarioError(path, v, expected)
    if all(not isinstance(x, list) for x in v):
        return np.diag([_number(x, f"{path}[{i}]") for i, x in enumerate(v)])
    if not all(isinstance(row, list) and len(row) == n for row in v):
        raise ScenarioError(path, v, expected)
    return np.array([[_number(x, f"{path}[{i}][{j}]") for j, x in enumerate(row)]
                     for i, row in enumerate(v)])


def _parse_controller(v: Any, n: int, dt: float) -> ControllerConfig:
    path = "controller"
    d = _mapping(v, path, "a mapping with mode and gains")
    _check_keys(d, path, ("mode", "rate_hz", "singularity_margin_deg", "gains"))
    mode = _choice(d.get("mode", "continuous"), "controller.mode", CONTROLLER_MODES)
    rate_hz: float | None = None
    sample_steps = 1
    if mode == "sampled":
        rate_v = _required(d, "rate_hz", path, "a positive control rate [Hz] for mode: sampled")
        rate_hz = _number(rate_v, "controller.rate_hz", positive=True,
                          what="a positive control rate [Hz]")
        ratio = 1.0 / rate_hz / dt
        k = round(ratio)
        if k < 1 or abs(ratio - k) > RATE_MULTIPLE_TOL * max(1.0, ratio):
            raise ScenarioError("controller.rate_hz", rate_v,
                                f"a rate whose period 1/rate_hz is an integer multiple of "
                                f"simulation.dt = {dt:g} s (1/rate_hz / dt = {ratio:.6g})")
        sample_steps = int(k)
    elif "rate_hz" in d:
        raise ScenarioError("controller.rate_hz", d["rate_hz"],
                            "no rate_hz with mode: continuous (set mode: sampled to use it)")
    margin_v = d.get("singularity_margin_deg", 5.0)
    margin = _number(margin_v, "controller.singularity_margin_deg", positive=True,
                     what=f"an angle in (0, {MAX_SINGULARITY_MARGIN_DEG:g}) degrees")
    if margin >= MAX_SINGULARITY_MARGIN_DEG:
        raise ScenarioError("controller.singularity_margin_deg", margin_v,
                            f"an angle in (0, {MAX_SINGULARITY_MARGIN_DEG:g}) degrees")
    gpath = "controller.gains"
    g = _mapping(_required(d, "gains", path, "a mapping of S11, S22, S33, K_I, K_d"), gpath,
                 "a mapping of S11, S22, S33, K_I, K_d")
    _check_keys(g, gpath, GAIN_NAMES)
    mats = {}
    for name in GAIN_NAMES:
        raw = _required(g, name, gpath, f"a list of {n} numbers or a {n}×{n} nested list")
        mats[name] = _gain_matrix(raw, f"{gpath}.{name}", n)

    from .controller import Gains  # the design conditions live with the controller

    try:
        Gains(**{k: m.copy() for k, m in mats.items()})
    except GainError as e:
        name = e.matrix if e.matrix in GAIN_NAMES else "S11"
        cond = GAIN_CONDITIONS.get(e.matrix, "gains satisfying the IDA-PBC conditions")
        detail = str(e).removeprefix(f"{e.matrix}: ")
        if "eigenvalues" in detail:
            detail = detail[detail.index("eigenvalues"):]
        raise ScenarioError(f"{gpath}.{name}", g.get(name), f"{cond} ({detail})") from None
    return ControllerConfig(mode=mode, rate_hz=rate_hz, sample_steps=sample_steps,
                            singularity_margin=math.radians(margin),
                            **{k: _frozen_array(m) for k, m in mats.items()})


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


def _parse_reference(v: Any, n: int) -> ReferenceConfig:
    path = "reference"
    d = _mapping(v, path, "a mapping with a type")
    kind = _choice(_required(d, "type", path, "one of " + ", ".join(REFERENCE_TYPES)),
                   "reference.type", REFERENCE_TYPES)
    p: dict[str, Any] = {}

    def pos(key: str, what: str) -> float:
        return _number(_required(d, key, path, what), _key(path, key), positive=True,
                       what=what)

    if kind == "circle":
        _check_keys(d, path, CIRCLE_KEYS)
        p["radius"] = pos("radius", "a positive radius [m]")
        p["period"] = pos("period", "a positive period [s]")
        p["center"] = _planar_xy(d.get("center", [0.0, 0.0]), "reference.center")
        p["start_phase"] = math.radians(_number(d.get("start_phase_deg", 0.0),
                                                "reference.start_phase_deg",
                                                what="a phase in degrees"))
        p["direction"] = _direction(d, path)
        p["heading"] = _heading_option(d, path)
        p["n"] = n
        p["depth"] = _depth(d, path, n)
    elif kind == "sinusoid":
        _check_keys(d, path, SINUSOID_KEYS)
        p["forward_speed"] = pos("forward_speed", "a positive forward speed [m/s]")
        p["amplitude"] = _number(_required(d, "amplitude", path, "an amplitude [m]"),
                                 "reference.amplitude", what="an amplitude [m]")
        p["period"] = pos("period", "a positive period [s]")
        p["start"] = _planar_xy(d.get("start", [0.0, 0.0]), "reference.start")
        p["start_heading"] = math.radians(_number(d.get("start_heading_deg", 0.0),
                                                  "reference.start_heading_deg",
                                                  what="a heading in degrees"))
        p["heading"] = _heading_option(d, path)
        p["n"] = n
        p["depth"] = _depth(d, path, n)
    elif kind == "constant":
        _check_keys(d, path, ("type", "position", "attitude_deg"))
        p["pose"] = _frozen_array(_pose(d, path, n, required=True))
    elif kind == "waypoints":
        p.update(_parse_waypoints(d, path, n))
    elif kind == "helix":
        if n != 6:
            raise ScenarioError("reference.type", "helix",
                                "a planar reference type (helix needs model.joints: free)")
        _check_keys(d, path, HELIX_KEYS)
        p["radius"] = pos("radius", "a positive radius [m]")
        p["period"] = pos("period", "a positive period [s]")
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
    config = ReferenceConfig(kind=kind, params=MappingProxyType(p))
    try:
        config.build()
    except ValueError as e:  # what the constructor itself rejects (e.g. a waypoint pause)
        raise ScenarioError(path, {k: d[k] for k in d if k != "type"},
                            f"a valid {kind} reference ({e})") from None
    return config


def _parse_waypoints(d: dict, path: str, n: int) -> dict[str, Any]:
    """``points`` (one row per waypoint), ``times`` and ``heading``.

    ``heading: given`` (default): rows are [x, y, psi_deg] (planar) or
    [x, y, z, phi_deg, theta_deg, psi_deg] (free), angles interpolated as
    given (write a continuous sequence). ``heading: tangent``: rows are
    positions only ([x, y] or [x, y, z]); the heading follows the direction of
    travel, roll = pitch = 0. The path is C² through the points, at rest at the
    first and last (see :class:`marine_pbc.references.Waypoints`).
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


def _parse_disturbance(v: Any, path: str, n: int) -> DisturbanceConfig:
    d = _mapping(v, path, "a mapping with a type")
    kind = _choice(_required(d, "type", path, "one of " + ", ".join(DISTURBANCE_TYPES)),
                   _key(path, "type"), DISTURBANCE_TYPES)
    axes = "[X, Y, N]" if n == 3 else "[X, Y, Z, K, M, N]"
    p: dict[str, Any] = {}
    if kind == "body_step":
        _check_keys(d, path, ("type", "value", "start", "end"))
        p["value"] = _frozen_array(_vector(
            _required(d, "value", path, f"a list of {n} numbers {axes}"),
            _key(path, "value"), n, f"body-frame force/moment {axes}"))
    elif kind == "body_sine":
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
    else:  # ned_constant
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
    p["start"], p["end"] = _window(d, path)
    config = DisturbanceConfig(kind=kind, params=MappingProxyType(p))
    try:
        config.build()
    except ValueError as e:  # anything the constructor rejects that we did not
        raise ScenarioError(path, {k: d[k] for k in d if k != "type"},
                            f"a valid {kind} disturbance ({e})") from None
    return config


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


def _parse_thrusters(v: Any) -> ThrusterConfig:
    if v is None:
        return ThrusterConfig()
    path = "thrusters"
    d = _mapping(v, path, "a mapping with limit and time_constant")
    _check_keys(d, path, ("limit", "time_constant"))
    limits: tuple[float, float] | None = None
    lim = d.get("limit")
    from_model = False
    if lim == "model":
        from_model = True
    elif lim is not None:
        what = "null (unlimited), model, a positive number L (±L N) or [min, max] in N"
        if isinstance(lim, list):
            if len(lim) != 2:
                raise ScenarioError("thrusters.limit", lim, what)
            lo = _number(lim[0], "thrusters.limit[0]")
            hi = _number(lim[1], "thrusters.limit[1]")
            if not lo < hi:
                raise ScenarioError("thrusters.limit", lim, "[min, max] with min < max")
            limits = (lo, hi)
        else:
            L = _number(lim, "thrusters.limit", positive=True, what=what)
            limits = (-L, L)
    tc = d.get("time_constant")
    time_constant = None
    if tc is not None:
        time_constant = _number(tc, "thrusters.time_constant", positive=True,
                                what="null (no dynamics) or a positive time constant [s]")
    return ThrusterConfig(limits=limits, from_model=from_model, time_constant=time_constant)


def _parse_allocation(v: Any, thrusters: ThrusterConfig) -> AllocationConfig:
    if v is None:
        return AllocationConfig()
    path = "allocation"
    d = _mapping(v, path, "a mapping with mode")
    _check_keys(d, path, ("mode",))
    mode = _choice(d.get("mode", "pseudo_inverse"), "allocation.mode", ALLOCATION_MODES)
    if mode == "saturate" and thrusters.limits is None and not thrusters.from_model:
        raise ScenarioError("allocation.mode", mode,
                            "pseudo_inverse when thrusters.limit is null "
                            "(saturate needs thruster limits)")
    return AllocationConfig(mode=mode)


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
    controller = _parse_controller(_required(d, "controller", "", "a mapping with gains"),
                                   n, simulation.dt)
    reference = _parse_reference(_required(d, "reference", "", "a mapping with a type"), n)

    dist_v = d.get("disturbances")
    if dist_v is None:
        dist_v = []
    if not isinstance(dist_v, list):
        raise ScenarioError("disturbances", dist_v, "a list of disturbances (or nothing)")
    disturbances = tuple(_parse_disturbance(x, f"disturbances[{i}]", n)
                         for i, x in enumerate(dist_v))

    noise = _parse_noise(d.get("noise"), n)
    thrusters = _parse_thrusters(d.get("thrusters"))
    allocation = _parse_allocation(d.get("allocation"), thrusters)
    initial = _parse_initial(d.get("initial"), n)
    output = _parse_output(d.get("output"))

    return Scenario(name=name, description=description.strip(), seed=seed, model=model,
                    simulation=simulation, controller=controller, reference=reference,
                    disturbances=disturbances, noise=noise, thrusters=thrusters,
                    allocation=allocation, initial=initial, output=output,
                    source_path=source_path, text=text)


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
        changes["simulation"] = dataclasses.replace(scenario.simulation, duration=T)
    return dataclasses.replace(scenario, **changes) if changes else scenario
