"""The closed-loop MuJoCo simulations that ``test_closed_loop.py`` checks.

Each case is a module-level function with no arguments that builds its vehicle,
controller, reference and disturbance, runs the simulation and returns a
:class:`Run` (or a dict of them).  They live in their own module, not in the
test file, so that the test module can run them in worker processes (they must
be importable and picklable by name) and so that a session can rerun one case
by hand to measure it::

    /work/venv/bin/python -c "import sys; sys.path.insert(0, 'tests');
    import closed_loop_cases as c; r = c.property2(); print(r.wall, r.record.error[-1])"

Every case uses ideal thrusters (no limits, no dynamics) and the pseudo-inverse
allocation, so τ applied = τc exactly.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from helpers import paths as _paths
from marine_pbc.actuation.allocation import Allocator
from marine_pbc.control.closed_loop import ClosedLoop
from marine_pbc.control.ida_pbc import Gains, IdaPbcController
from marine_pbc.guidance.references import Circle, Helix, Sinusoid
from marine_pbc.navigation.noise import MeasurementNoise
from marine_pbc.physics.disturbances import BodyStep, NedConstant, paper_eq54
from marine_pbc.record import RunRecord
from marine_pbc.sim import Simulator, load_vehicle
from marine_pbc.sim.native.fast import make_simulator

ROOT = _paths.REPO
PAPER_MODEL = ROOT / "models" / "open_frame_uuv.xml"
MODEL_6DOF = ROOT / "models" / "open_frame_uuv_6dof.xml"

DT = 0.01
"""The paper-rate time step [s] (the model files' timestep; RK4)."""
DURATION = 150.0
"""The paper's scenarios last 150 s."""

CIRCLE = Circle(radius=3.5, period=75.0)
"""Scenario 1 reference (docs/equations.md §7, the paper's section 5): radius 3.5 m, period
75 s, tangent heading."""
D_BAR = np.array([100.0, 200.0, 20.0])
"""The constant body-frame part of eq. (54) [N, N, N·m]."""
SINUSOID = Sinusoid(forward_speed=0.2, amplitude=1.2, period=30.0)
"""Scenario 2 reference: from (0, 0), heading 0, x from 0 to 30 m over 150 s."""
SCENARIO2_START = np.array([1.0, 0.5, np.pi / 2])
"""Scenario 2 initial pose (1 m, 0.5 m, ψ = π/2), at rest."""
NED_FORCE = NedConstant((-10.0, -10.0), start=70.0)
"""Scenario 2 disturbance: F_N = F_E = −10 N, constant in NED, from t = 70 s."""

PROPERTY3_OFFSET = np.array([0.2, -0.15, 0.1])
"""Initial pose offset from the reference in the Property 3 run [m, m, rad], so that the
disturbance-free interval [0, 20) s shows the exponential convergence (Property 2)."""

# ----------------------------------------------------------------------------- 6 DOF
HELIX = Helix(radius=3.0, period=60.0, depth_rate=0.02, center=(0.0, 0.0, 2.0))
"""6-DOF reference: 3 m radius, one turn a minute, diving 2 cm/s from 2 m depth."""
GAINS_6DOF = Gains.from_diagonals(
    S11=[-0.5, -0.5, -0.5, -1.0, -1.0, -1.0],
    S22=[-30.0, -40.0, -40.0, -20.0, -20.0, -40.0],
    S33=[-5.0, -5.0, -5.0, -1.0, -1.0, -1.0],
    K_I=[0.5, 0.5, 0.5, 0.5, 0.5, 0.5],
    K_d=[0.5, 0.5, 0.5, 0.5, 0.5, 0.5],
)
"""6-DOF gains.  The paper gives only the horizontal-plane gains; these extend them axis by
axis: S22, S33 and K_I keep the paper's surge/sway/yaw values, heave copies sway, roll and
pitch copy yaw's S33 with half its S22 (their inertia, 12–25 kg·m² added, is far below
yaw's).  S11 and K_d are made uniform, 0.5 on every axis (the paper has S11 = −0.3/−1 and
K_d = 0.1–0.5): measured, the error then decays at a steady ≈ 0.11 1/s (a factor ≈ 3 every
10 s, 1.8e-5 m at 80 s), whereas the paper's values extended unchanged give an uneven decay
(factors 2–5 per 10 s, 3.5e-5 m at 80 s).  All are diagonal with negative (S) or positive
(K) entries, so S + Sᵀ < 0 and K_I, K_d > 0: the conditions (36)–(38) hold and
:class:`Gains` accepts them."""
D_BAR_6DOF = np.array([30.0, -40.0, 25.0, 5.0, -8.0, 10.0])
"""Constant body-frame disturbance of the 6-DOF run [N ×3, N·m ×3]."""
OFFSET_6DOF = np.array([0.5, -0.4, 0.3, 0.15, -0.1, 0.2])
"""Initial pose offset from the helix [m ×3, rad ×3]; the vehicle starts at rest."""
DURATION_6DOF = 80.0

# ----------------------------------------------------------------------------- sampled
ZOH_DT = 0.002
"""Fine time step for the sampled run with a real zero-order hold (5 steps per sample)."""
ZOH_STEPS_PER_SAMPLE = 5
ZOH_DURATION = 30.0
"""The start-up transient, where the continuous/sampled difference is largest (measured: it
peaks at t ≈ 1.5 s, the disturbance acting from t = 0); the full 150 s at dt = 0.002 would
cost ~32 s of wall time alone.  The dt = 0.01 sampled run covers the whole 150 s."""

NOISE_SEED_A = 20170607
NOISE_SEED_B = 20170608
NOISE_SIGMAS = {
    "sigma_position": 0.01,
    "sigma_heading": 0.005,
    "sigma_velocity_linear": 0.005,
    "sigma_velocity_angular": 0.002,
}
"""Plausible sensor noise (the paper does not give its values): 1 cm position, 0.3° heading,
5 mm/s and 0.1°/s velocities."""
NOISE_DURATION = 20.0


@dataclass
class Run:
    """One simulation: its record, α(d̄) of the constant disturbance, and its wall time."""

    record: RunRecord
    alpha: np.ndarray
    wall: float
    simulator: str = "clean"
    """``"fast"``, or why the clean numpy path ran."""


def simulate(
    vehicle,
    controller: IdaPbcController,
    reference,
    disturbance,
    eta0: np.ndarray,
    duration: float,
    *,
    mode: str = "continuous",
    dt: float = DT,
    steps_per_sample: int = 1,
    noise=None,
    d_bar: Callable[[float], np.ndarray] | None = None,
    nu0: np.ndarray | None = None,
    fast: bool | None = None,
) -> Run:
    """Close the loop with ideal thrusters, start at (η0, ν0 = 0, ζ = 0) and run."""
    hook = ClosedLoop(
        controller,
        reference,
        Allocator(vehicle.B),
        mode=mode,
        dt=dt,
        steps_per_sample=steps_per_sample,
        noise=noise,
        d_bar=d_bar,
    )
    # The native fast path when this machine has it (it is checked against the clean
    # path, its oracle, in test_fastpath.py; MARINE_PBC_FAST=0 runs these on the clean path).
    sim, reason = make_simulator(vehicle, hook, disturbance, fast=fast)
    sim.reset(eta0, np.zeros(vehicle.n) if nu0 is None else nu0)
    start = time.perf_counter()
    record = sim.run(duration)
    wall = time.perf_counter() - start
    d_end = np.zeros(vehicle.n) if d_bar is None else d_bar(record.t[-1])
    return Run(record=record, alpha=controller.alpha(d_end), wall=wall, simulator=reason or "fast")


def paper_vehicle(mode: str = "continuous", dt: float = DT):
    """The paper's vehicle, planar joints, ideal thrusters; ζ integrators for continuous mode."""
    return load_vehicle(
        PAPER_MODEL,
        "planar",
        thruster_limits=None,
        n_integrators=3 if mode == "continuous" else 0,
        timestep=dt,
    )


def _constant_d_bar(t: float) -> np.ndarray:
    return D_BAR


def _eq54_d_bar(t: float) -> np.ndarray:
    """The constant part d̄ of (54): [100, 200, 20] from t = 20 s (the sine is d(t))."""
    return D_BAR if t >= 20.0 else np.zeros(3)


def _circle_case(mode: str, dt: float, steps_per_sample: int, duration: float, noise=None,
                 fast: bool | None = None) -> Run:
    vehicle = paper_vehicle(mode, dt)
    controller = IdaPbcController(vehicle.plant, Gains.paper())
    return simulate(
        vehicle,
        controller,
        CIRCLE,
        BodyStep(tuple(D_BAR)),
        CIRCLE.evaluate(0.0)[0],
        duration,
        mode=mode,
        dt=dt,
        steps_per_sample=steps_per_sample,
        noise=noise,
        d_bar=_constant_d_bar,
        fast=fast,
    )


# ----------------------------------------------------------------------------- the cases
def property2() -> Run:
    """Circle, constant body disturbance D_BAR from t = 0, start on the reference at rest."""
    return _circle_case("continuous", DT, 1, DURATION)


def property3() -> Run:
    """Circle with disturbance (54), starting PROPERTY3_OFFSET off the reference at rest."""
    vehicle = paper_vehicle()
    controller = IdaPbcController(vehicle.plant, Gains.paper())
    return simulate(
        vehicle,
        controller,
        CIRCLE,
        paper_eq54(),
        CIRCLE.evaluate(0.0)[0] + PROPERTY3_OFFSET,
        DURATION,
        d_bar=_eq54_d_bar,
    )


def scenario2() -> Run:
    """The paper's scenario 2: sinusoid, start (1, 0.5, π/2) at rest, NED force from 70 s."""
    vehicle = paper_vehicle()
    controller = IdaPbcController(vehicle.plant, Gains.paper())
    return simulate(vehicle, controller, SINUSOID, NED_FORCE, SCENARIO2_START, DURATION)


def six_dof() -> Run:
    """Fully actuated vehicle on free joints tracking the helix, constant 6-DOF disturbance."""
    vehicle = load_vehicle(MODEL_6DOF, "free", thruster_limits=None, n_integrators=6)
    controller = IdaPbcController(vehicle.plant, GAINS_6DOF)
    return simulate(
        vehicle,
        controller,
        HELIX,
        BodyStep(tuple(D_BAR_6DOF)),
        HELIX.evaluate(0.0)[0] + OFFSET_6DOF,
        DURATION_6DOF,
        d_bar=lambda t: D_BAR_6DOF,
    )


def sampled_100hz() -> Run:
    """Property 2's scenario with a 100 Hz sampled controller at dt = 0.01 (one step/sample)."""
    return _circle_case("sampled", DT, 1, DURATION)


def sampled_zoh() -> Run:
    """The same 100 Hz controller at dt = 0.002: the command is held over 5 physics steps."""
    return _circle_case("sampled", ZOH_DT, ZOH_STEPS_PER_SAMPLE, ZOH_DURATION)


class ReplayThrust:
    """Open-loop hook replaying a record's thrust, held over each step as a sampled run holds it.

    ``begin_step(k)`` latches row k's commands; every callback call of step k returns them.
    """

    n_states = 0

    def __init__(self, thrust: np.ndarray) -> None:
        self.thrust = np.array(thrust)
        self._u = self.thrust[0]
        self._empty = np.zeros(0)

    def reset(self, z0: np.ndarray | None) -> None:
        self._u = self.thrust[0]

    def begin_step(self, k: int, t: float) -> None:
        self._u = self.thrust[min(k, len(self.thrust) - 1)]

    def __call__(self, t, eta, nu, z):
        return self._u, self._empty

    def write_row(self, record: RunRecord, row: int) -> None:
        return None


def noise() -> dict[str, Run]:
    """Sampled 100 Hz circle runs with measurement noise: seed A twice, seed B, and a replay.

    ``"replay"`` drives the same vehicle and disturbance open loop with the thrust recorded
    in run ``"a"``: if the noise reaches the physics only through the controller's commands,
    it reproduces run ``"a"``'s true states bit for bit.
    """

    def noisy(seed: int) -> Run:
        meas = MeasurementNoise.from_seed(seed, **NOISE_SIGMAS)
        # The clean path, like the replay below, so that the replay can be bit for bit.
        return _circle_case("sampled", DT, 1, NOISE_DURATION, noise=meas, fast=False)

    runs = {"a": noisy(NOISE_SEED_A), "a_again": noisy(NOISE_SEED_A), "b": noisy(NOISE_SEED_B)}
    vehicle = paper_vehicle("sampled")
    sim = Simulator(vehicle, ReplayThrust(runs["a"].record.thrust), BodyStep(tuple(D_BAR)))
    sim.reset(CIRCLE.evaluate(0.0)[0], np.zeros(3))
    start = time.perf_counter()
    record = sim.run(NOISE_DURATION)
    runs["replay"] = Run(record=record, alpha=np.zeros(3), wall=time.perf_counter() - start)
    return runs


CASES: dict[str, Callable[[], object]] = {
    "property2": property2,
    "property3": property3,
    "scenario2": scenario2,
    "six_dof": six_dof,
    "sampled_100hz": sampled_100hz,
    "sampled_zoh": sampled_zoh,
    "noise": noise,
}
"""Every case by name (the test module's fixture names)."""
