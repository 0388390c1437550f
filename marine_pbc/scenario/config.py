"""Scenario dataclasses and constants: the validated, SI-unit form of a scenario file."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from marine_pbc import resources
from marine_pbc.actuation.thrusters import THRUSTER_MODELS as _THRUSTER_MODELS
from marine_pbc.control.registry import GAIN_CONDITIONS, GAIN_NAMES  # noqa: F401 (re-exported)
from marine_pbc.guidance.references import REFERENCES
from marine_pbc.physics.disturbances import DISTURBANCES

SCENARIOS_DIR = resources.scenarios_dir()
"""Bundled scenario files (``scenarios/``; see :mod:`marine_pbc.resources`)."""

MODELS_DIR = resources.models_dir()
"""Bundled MJCF models (``models/``); a bare ``model.file`` name is also looked up here."""

RATE_MULTIPLE_TOL = 1e-9
"""Relative tolerance on "1/rate_hz is an integer multiple of dt": the ratio
(1/rate_hz)/dt may differ from an integer by this much (absorbs the binary
rounding of decimal values such as dt = 0.01, rate_hz = 20)."""

MAX_STEPS = 5_000_000
"""Most integration steps a run may have: the run record (one row per step, up
to ~420 bytes a row) is held in memory, so 5e6 steps is at most ~2 GB
(13.9 h simulated at dt = 0.01 s)."""

STEP_COUNT_TOL = 1e-9
"""Slack when counting the steps that fit in the duration, so that a duration
that is a multiple of dt in decimal (150 / 0.01) gives the exact count."""

MAX_GAIN_ABS = 1e100
"""Largest magnitude of a gain entry. Far above any useful gain (the paper's are below
50; 1e9 is accepted and simply diverges), low enough that S + Sᵀ, the eigenvalues of the
design conditions and the products of gains in (39)–(40) cannot overflow a double
(1e100² = 1e200 < 1.8e308); 1e308 made the eigenvalue solver fail."""

MAX_SINGULARITY_MARGIN_DEG = 90.0
"""The singularity margin is measured from theta = +-90 deg; it must be below this."""

JOINT_DOFS = {"planar": 3, "free": 6}
"""DOF count of each joint set of the model."""

INTEGRATORS = ("RK4", "Euler")
CONTROLLER_MODES = ("continuous", "sampled")
ALLOCATION_MODES = ("pseudo_inverse", "saturate")
THRUSTER_MODELS = _THRUSTER_MODELS.names
REFERENCE_TYPES = REFERENCES.names
DISTURBANCE_TYPES = DISTURBANCES.names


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


MAX_SCALE_FACTOR = 1000.0
"""Largest factor accepted under ``controller.model.scale`` (a larger one is a typo)."""


@dataclass(frozen=True)
class DesignModelConfig:
    """``controller.model:``: the model the controller is designed on, when not the plant's.

    The design coefficients are those of ``path`` (another MJCF, same joints) or,
    when ``path`` is None, the plant's own, with the factors of ``scale`` applied
    (:func:`marine_pbc.physics.vehicle.scaled`).
    """

    file: str | None
    """As written in the scenario (None: the plant's own coefficients)."""
    path: Path | None
    """Absolute path of the design-model file, or None."""
    scale: tuple[tuple[str, float], ...] = ()
    """(name, factor) pairs, in ``vehicle.SCALE_FACTORS`` order; factors omitted are 1."""

    def describe(self) -> dict:
        """What the run's metadata records: the file and the factors."""
        return {"file": self.file, "scale": dict(self.scale)}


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
    S11: np.ndarray | None = None
    S22: np.ndarray | None = None
    S33: np.ndarray | None = None
    K_I: np.ndarray | None = None
    K_d: np.ndarray | None = None
    """IDA-PBC gains (None for the baseline controllers)."""
    model: DesignModelConfig | None = None
    """The design model (``controller.model``); None: the plant's own coefficients."""
    type: str = "ida_pbc"
    """``controller.type``: a name of :data:`marine_pbc.control.registry.CONTROLLERS`."""
    baseline: dict | None = None
    """Baseline gains (:func:`marine_pbc.control.registry.parse_baseline_gains`): the
    matrices given (others tuned on the design model at build time) and the flags."""
    period: float | None = None
    """Sampled mode: the control period T = ``sample_steps`` × ``simulation.dt`` [s] (the
    loop's period); None in continuous mode."""
    entry: str | None = None
    """``controller.type: python``: ``controller.entry``, ``"package.module:factory"`` (the
    module is not imported when the scenario is read)."""
    params: Mapping[str, Any] | None = None
    """``controller.type: python``: ``controller.params``, read-only (the factory's keyword
    arguments; a fresh copy of each value is passed at every build)."""
    entry_dir: Path | None = None
    """``controller.type: python``: the scenario file's directory, where the module of
    ``entry`` is looked for after ``sys.path``."""

    def gains(self) -> Any:
        """A :class:`marine_pbc.control.ida_pbc.Gains` built from the matrices."""
        from marine_pbc.control.ida_pbc import Gains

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
        return REFERENCES.get(self.kind).load()(**self.params)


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
        return DISTURBANCES.get(self.kind).load()(**self.params)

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
        """A :class:`marine_pbc.navigation.noise.MeasurementNoise` with these sigmas."""
        from marine_pbc.navigation.noise import MeasurementNoise

        return MeasurementNoise(self.position, self.attitude, self.velocity_linear,
                                self.velocity_angular, rng=rng, n=n)

    @property
    def is_zero(self) -> bool:
        return not any((self.position, self.attitude, self.velocity_linear,
                        self.velocity_angular))


@dataclass(frozen=True)
class ThrusterConfig:
    """``thrusters:``."""

    limits: tuple | None = None
    """(min, max) force of every thruster [N], or one (min, max) pair per thruster;
    None = unlimited (ideal), or the model's limits when ``from_model``."""
    from_model: bool = False
    """``limit: model``: use the model's actuator ``ctrlrange`` as the limits."""
    time_constant: float | None = None
    """First-order lag [s]; None = no thruster dynamics."""
    model: str = "ideal"
    """``"ideal"`` (command = force), ``"t200"`` or ``"table"`` (the ``curve`` points)."""
    curve: tuple[tuple[float, float], ...] | None = None
    """``model: table``: the (command, force [N]) points, both strictly increasing."""
    dead_band: float = 0.0
    """|command| below this gives zero force (command units: N for ideal, V for t200)."""
    rate_limit: float | None = None
    """Most rate of change of each thruster's force [N/s]; None = none."""

    @property
    def per_thruster(self) -> bool:
        """True when ``limits`` holds one (min, max) pair per thruster."""
        return self.limits is not None and isinstance(self.limits[0], tuple)

    @property
    def needs_model(self) -> bool:
        """True unless the thrusters are ideal with no dead band and no rate limit (then the
        simulators set ``ctrl`` to the allocator's forces, as before thruster models)."""
        return self.model != "ideal" or self.dead_band > 0.0 or self.rate_limit is not None


@dataclass(frozen=True)
class AllocationConfig:
    """``allocation:``."""

    mode: str = "pseudo_inverse"
    """``"pseudo_inverse"`` or ``"saturate"`` (needs thruster limits)."""
    fault_aware: bool = False
    """True: the allocator re-allocates around the faulted thrusters from the fault time
    (:class:`~marine_pbc.actuation.faults.FaultAwareAllocator`); False: it does not know."""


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
    current: Any = None
    """``current:`` as a :class:`~marine_pbc.scenario.water.CurrentConfig`; None = still water."""
    faults: tuple = ()
    """``faults:`` as :class:`~marine_pbc.scenario.faults.FaultConfig` entries; () = healthy."""
    navigation: Any = None
    """``navigation:`` as a :class:`~marine_pbc.scenario.navigation.NavigationConfig`; None =
    no sensor models (the controller sees the ``noise:`` model, as before)."""

    @property
    def n(self) -> int:
        """DOF count: 3 (planar) or 6 (free)."""
        return self.model.n


