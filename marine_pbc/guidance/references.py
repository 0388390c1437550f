"""Reference trajectories η*(t) with analytic first and second derivatives.

Every reference is a small frozen dataclass with a DOF count ``n`` (3: planar
η = [x, y, ψ]; 6: η = [x, y, z, φ, θ, ψ]) and a method
``evaluate(t) -> (eta_ref, eta_ref_dot, eta_ref_ddot)`` returning three new
``(n,)`` arrays. The controller of section 4 needs η*, η̇* and η̈*
(eqs. 39, 40, 46), so all three are analytic, never finite differences.

Conventions (docs/conventions.md)
---------------------------------
- NED frame: x north, y east, z down; ψ measured from north towards east.
- A vehicle moving with horizontal velocity (ẋ, ẏ) has *tangent heading*
  ψ = atan2(ẏ, ẋ). Tangent headings here are continuous functions of time
  (unwrapped, never wrapped to ±π), because the controller's quadratic
  V_d(η̃) is defined on ℝⁿ and needs a continuous ψ* (docs/equations.md §4).
- For the 6-DOF references φ* = θ* = 0 unless given explicitly.
- Parameters are validated at construction; a bad value is a programming
  error here (the scenario loader validates user input first), so it raises
  :class:`ValueError` with a message naming the parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marine_pbc.guidance.waypoints import Waypoints
from marine_pbc.physics.params import check_dof, finite, positive, vector
from marine_pbc.registry import Implementation, Registry

__all__ = [
    "Circle",
    "Sinusoid",
    "ConstantPose",
    "Waypoints",
    "Helix",
]

TWO_PI = 2.0 * math.pi

Evaluation = tuple[np.ndarray, np.ndarray, np.ndarray]


# --------------------------------------------------------------------------- helpers


def _tuple(name: str, value, lengths: int | tuple[int, ...]) -> tuple[float, ...]:
    """A checked vector as a tuple (hashable dataclass field)."""
    return tuple(float(a) for a in vector(name, value, lengths))


def _heading_option(value: str | float) -> str | float:
    if isinstance(value, str):
        if value != "tangent":
            raise ValueError(f'heading must be "tangent" or a number [rad], got {value!r}')
        return value
    return finite("heading", value)


def _pack(n: int, x: float, y: float, z: float, psi: float) -> np.ndarray:
    """Assemble η (or a derivative) from planar/vertical parts; φ = θ = 0."""
    if n == 3:
        return np.array([x, y, psi])
    return np.array([x, y, z, 0.0, 0.0, psi])


# --------------------------------------------------------------------------- circle & helix


def _circle_plane(
    radius: float, omega: float, cx: float, cy: float, phase0: float, t: float
) -> tuple[float, float, float, float, float, float, float]:
    """Point on a circle with phase φ(t) = phase0 + ω t and its derivatives.

    Returns ``(x, y, ẋ, ẏ, ẍ, ÿ, φ)``.
    """
    phi = phase0 + omega * t
    c = math.cos(phi)
    s = math.sin(phi)
    return (
        cx + radius * c,
        cy + radius * s,
        -radius * omega * s,
        radius * omega * c,
        -radius * omega * omega * c,
        -radius * omega * omega * s,
        phi,
    )


@dataclass(frozen=True)
class Circle:
    """Circle traversed at constant speed, η*(t).

    x*(t) = x_c + R cos φ(t),  y*(t) = y_c + R sin φ(t),
    φ(t) = start_phase + direction · (2π / period) · t.

    ``direction = +1`` means the phase increases: the point moves from +x
    (north) towards +y (east), i.e. clockwise when seen from above on a chart
    with north up and east right, which is a positive yaw rate about the NED
    z axis (down). ``direction = -1`` reverses it.

    With ``heading="tangent"`` the heading is the direction of travel,
    ψ*(t) = φ(t) + direction · π/2 (= atan2(ẏ*, ẋ*)), a linear, unwrapped
    function of t with ψ̇* = direction · 2π/period. A number instead holds the
    heading fixed at that value [rad].

    Parameters
    ----------
    radius : float
        Radius R > 0 [m]. Paper scenario 1: 3.5 m.
    period : float
        Time for one revolution > 0 [s]. Paper scenario 1: 75 s.
    center : (2,) sequence
        Centre (x_c, y_c) [m].
    start_phase : float
        Phase φ(0) [rad]; the point starts at center + R (cos φ(0), sin φ(0)).
    direction : {+1, -1}
        Sense of traversal (see above).
    heading : "tangent" or float
        Tangent heading, or a fixed heading [rad].
    n : {3, 6}
        DOF count; for 6 the reference has z* = ``depth``, φ* = θ* = 0.
    depth : float
        Constant z* [m] (NED, positive down) when ``n = 6``.
    """

    radius: float
    period: float
    center: tuple[float, float] = (0.0, 0.0)
    start_phase: float = 0.0
    direction: int = 1
    heading: str | float = "tangent"
    n: int = 3
    depth: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive("radius", self.radius))
        object.__setattr__(self, "period", positive("period", self.period))
        object.__setattr__(self, "center", _tuple("center", self.center, 2))
        object.__setattr__(self, "start_phase", finite("start_phase", self.start_phase))
        if self.direction not in (1, -1) or isinstance(self.direction, bool):
            raise ValueError(f"direction must be +1 or -1, got {self.direction!r}")
        object.__setattr__(self, "direction", int(self.direction))
        object.__setattr__(self, "heading", _heading_option(self.heading))
        object.__setattr__(self, "n", check_dof(self.n))
        object.__setattr__(self, "depth", finite("depth", self.depth))

    @property
    def omega(self) -> float:
        """Signed phase rate dφ/dt = direction · 2π / period [rad/s]."""
        return self.direction * TWO_PI / self.period

    @property
    def speed(self) -> float:
        """Path speed R · 2π / period [m/s]."""
        return self.radius * TWO_PI / self.period

    def evaluate(self, t: float) -> Evaluation:
        """Return ``(eta_ref, eta_ref_dot, eta_ref_ddot)`` at time ``t`` [s]."""
        w = self.omega
        x, y, xd, yd, xdd, ydd, phi = _circle_plane(
            self.radius, w, self.center[0], self.center[1], self.start_phase, t
        )
        if self.heading == "tangent":
            psi, psid = phi + self.direction * (0.5 * math.pi), w
        else:
            psi, psid = float(self.heading), 0.0
        n = self.n
        return (
            _pack(n, x, y, self.depth, psi),
            _pack(n, xd, yd, 0.0, psid),
            _pack(n, xdd, ydd, 0.0, 0.0),
        )


@dataclass(frozen=True)
class Helix:
    """6-DOF helix: a :class:`Circle` in x-y with z* linear in time.

    z*(t) = z_0 + depth_rate · t (NED: a positive rate dives), φ* = θ* = 0,
    ψ* tangent to the horizontal projection (ψ* = φ(t) + direction · π/2) or
    fixed. See :class:`Circle` for the horizontal motion and ``direction``.

    Parameters
    ----------
    radius, period : float
        Radius [m] and revolution period [s], both > 0.
    depth_rate : float
        ż* [m/s] (any sign; 0 gives a horizontal circle at depth z_0).
    center : (2,) or (3,) sequence
        (x_c, y_c) or (x_c, y_c, z_0) [m]; z_0 = 0 if omitted.
    start_phase, direction, heading
        As for :class:`Circle`.
    """

    radius: float
    period: float
    depth_rate: float
    center: tuple[float, ...] = (0.0, 0.0, 0.0)
    start_phase: float = 0.0
    direction: int = 1
    heading: str | float = "tangent"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive("radius", self.radius))
        object.__setattr__(self, "period", positive("period", self.period))
        object.__setattr__(self, "depth_rate", finite("depth_rate", self.depth_rate))
        center = _tuple("center", self.center, (2, 3))
        if len(center) == 2:
            center = (*center, 0.0)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "start_phase", finite("start_phase", self.start_phase))
        if self.direction not in (1, -1) or isinstance(self.direction, bool):
            raise ValueError(f"direction must be +1 or -1, got {self.direction!r}")
        object.__setattr__(self, "direction", int(self.direction))
        object.__setattr__(self, "heading", _heading_option(self.heading))

    @property
    def n(self) -> int:
        """Always 6."""
        return 6

    @property
    def omega(self) -> float:
        """Signed phase rate dφ/dt [rad/s]."""
        return self.direction * TWO_PI / self.period

    def evaluate(self, t: float) -> Evaluation:
        """Return ``(eta_ref, eta_ref_dot, eta_ref_ddot)`` at time ``t`` [s]."""
        w = self.omega
        cx, cy, z0 = self.center
        x, y, xd, yd, xdd, ydd, phi = _circle_plane(self.radius, w, cx, cy, self.start_phase, t)
        if self.heading == "tangent":
            psi, psid = phi + self.direction * (0.5 * math.pi), w
        else:
            psi, psid = float(self.heading), 0.0
        return (
            _pack(6, x, y, z0 + self.depth_rate * t, psi),
            _pack(6, xd, yd, self.depth_rate, psid),
            _pack(6, xdd, ydd, 0.0, 0.0),
        )


# --------------------------------------------------------------------------- sinusoid


@dataclass(frozen=True)
class Sinusoid:
    """Forward motion at constant speed with a sinusoidal lateral offset.

    With along-track distance s(t) = U t and lateral offset
    l(t) = A sin(Ω t), Ω = 2π / period, the path is

        [x*, y*] = start + s(t) · [cos ψ₀, sin ψ₀] + l(t) · [−sin ψ₀, cos ψ₀],

    ψ₀ = ``start_heading``; a positive offset is to the right of the direction
    of motion (starboard, +y for ψ₀ = 0). The tangent heading is

        ψ*(t) = ψ₀ + atan(l̇ / U),   l̇ = A Ω cos(Ω t),

    continuous for all t because U > 0 keeps atan in (−π/2, π/2); its
    derivatives are ψ̇* = U l̈ / (U² + l̇²) and
    ψ̈* = U l⃛ / (U² + l̇²) − 2 U l̇ l̈² / (U² + l̇²)².

    Paper scenario 2: ``Sinusoid(forward_speed=0.2, amplitude=1.2, period=30)``
    (x from 0 to 30 m over 150 s).

    Parameters
    ----------
    forward_speed : float
        U > 0 [m/s].
    amplitude : float
        A [m] (any sign; 0 gives a straight line).
    period : float
        Period of the lateral oscillation in time, > 0 [s].
    start : (2,) sequence
        Path point at t = 0 [m].
    start_heading : float
        Direction of the along-track axis ψ₀ [rad].
    heading : "tangent" or float
        Tangent heading, or a fixed heading [rad].
    n : {3, 6}
        DOF count; for 6, z* = ``depth`` and φ* = θ* = 0.
    depth : float
        Constant z* [m] when ``n = 6``.
    """

    forward_speed: float
    amplitude: float
    period: float
    start: tuple[float, float] = (0.0, 0.0)
    start_heading: float = 0.0
    heading: str | float = "tangent"
    n: int = 3
    depth: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "forward_speed", positive("forward_speed", self.forward_speed))
        object.__setattr__(self, "amplitude", finite("amplitude", self.amplitude))
        object.__setattr__(self, "period", positive("period", self.period))
        object.__setattr__(self, "start", _tuple("start", self.start, 2))
        object.__setattr__(self, "start_heading", finite("start_heading", self.start_heading))
        object.__setattr__(self, "heading", _heading_option(self.heading))
        object.__setattr__(self, "n", check_dof(self.n))
        object.__setattr__(self, "depth", finite("depth", self.depth))

    def evaluate(self, t: float) -> Evaluation:
        """Return ``(eta_ref, eta_ref_dot, eta_ref_ddot)`` at time ``t`` [s]."""
        U = self.forward_speed
        A = self.amplitude
        W = TWO_PI / self.period
        c0 = math.cos(self.start_heading)
        s0 = math.sin(self.start_heading)
        cw = math.cos(W * t)
        sw = math.sin(W * t)
        s = U * t
        l = A * sw  # lateral offset and its derivatives
        ld = A * W * cw
        ldd = -A * W * W * sw
        lddd = -A * W * W * W * cw
        x = self.start[0] + s * c0 - l * s0
        y = self.start[1] + s * s0 + l * c0
        xd = U * c0 - ld * s0
        yd = U * s0 + ld * c0
        xdd = -ldd * s0
        ydd = ldd * c0
        if self.heading == "tangent":
            den = U * U + ld * ld
            psi = self.start_heading + math.atan2(ld, U)
            psid = U * ldd / den
            psidd = U * lddd / den - 2.0 * U * ld * ldd * ldd / (den * den)
        else:
            psi, psid, psidd = float(self.heading), 0.0, 0.0
        n = self.n
        return (
            _pack(n, x, y, self.depth, psi),
            _pack(n, xd, yd, 0.0, psid),
            _pack(n, xdd, ydd, 0.0, psidd),
        )


# --------------------------------------------------------------------------- constant pose


@dataclass(frozen=True)
class ConstantPose:
    """Station keeping: η*(t) = pose, η̇* = η̈* = 0.

    Parameters
    ----------
    pose : (3,) or (6,) sequence
        [x, y, ψ] or [x, y, z, φ, θ, ψ] (SI, radians); ``n = len(pose)``.
    """

    pose: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", _tuple("pose", self.pose, (3, 6)))

    @property
    def n(self) -> int:
        """Number of generalized coordinates, ``len(pose)``."""
        return len(self.pose)

    def evaluate(self, t: float) -> Evaluation:
        """Return ``(pose, 0, 0)`` (new arrays) for any ``t``."""
        n = self.n
        return np.array(self.pose), np.zeros(n), np.zeros(n)


REFERENCES: Registry[Implementation] = Registry("reference", "reference.type")
"""Every ``reference.type`` and its class (the scenario's parameters are its keyword
arguments); the fast path tabulates any reference on the stage times."""
for _name, _cls, _summary in (
        ("circle", "Circle", "a circle at constant speed (the paper's section 6)"),
        ("sinusoid", "Sinusoid", "a sinusoid along a straight line (the paper's section 6)"),
        ("constant", "ConstantPose", "a fixed pose (station keeping)"),
        ("waypoints", "marine_pbc.guidance.waypoints:Waypoints",
         "a smooth path through waypoints"),
        ("helix", "Helix", "a circle with a constant depth rate (6 DOF)")):
    REFERENCES.add(Implementation(_name, _cls if ":" in _cls else f"{__name__}:{_cls}",
                                  _summary))
