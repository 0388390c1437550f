"""Reference trajectories η*(t) with analytic first and second derivatives.

Every reference is a small frozen dataclass with a DOF count ``n`` (3: planar
η = [x, y, ψ]; 6: η = [x, y, z, φ, θ, ψ]) and a method
``evaluate(t) -> (eta_ref, eta_ref_dot, eta_ref_ddot)`` returning three new
``(n,)`` arrays. The controller of section 4 needs η*, η̇* and η̈*
(eqs. 39, 40, 46), so all three are analytic, never finite differences.

Conventions (DESIGN.md section 3)
---------------------------------
- NED frame: x north, y east, z down; ψ measured from north towards east.
- A vehicle moving with horizontal velocity (ẋ, ẏ) has *tangent heading*
  ψ = atan2(ẏ, ẋ). Tangent headings here are continuous functions of time
  (unwrapped, never wrapped to ±π), because the controller's quadratic
  V_d(η̃) is defined on ℝⁿ and needs a continuous ψ* (DESIGN.md section 4).
- For the 6-DOF references φ* = θ* = 0 unless given explicitly.
- Parameters are validated at construction; a bad value is a programming
  error here (the scenario loader validates user input first), so it raises
  :class:`ValueError` with a message naming the parameter.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.polynomial import polynomial as P

__all__ = [
    "Reference",
    "Circle",
    "Sinusoid",
    "ConstantPose",
    "Waypoints",
    "Helix",
]

TWO_PI = 2.0 * math.pi

Evaluation = tuple[np.ndarray, np.ndarray, np.ndarray]


class Reference(Protocol):
    """What the controller needs from a reference trajectory."""

    @property
    def n(self) -> int:
        """Number of generalized coordinates (3 or 6)."""
        ...

    def evaluate(self, t: float) -> Evaluation:
        """Return ``(eta_ref, eta_ref_dot, eta_ref_ddot)`` at time ``t`` [s]."""
        ...


# --------------------------------------------------------------------------- validation


def _finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return v


def _positive(name: str, value: float) -> float:
    v = _finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be positive, got {value!r}")
    return v


def _check_n(n: int) -> int:
    if n not in (3, 6) or isinstance(n, bool):
        raise ValueError(f"n must be 3 or 6, got {n!r}")
    return int(n)


def _vector(name: str, value, length: int | tuple[int, ...]) -> tuple[float, ...]:
    lengths = (length,) if isinstance(length, int) else length
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of numbers, got {value!r}") from None
    if arr.ndim != 1 or arr.shape[0] not in lengths:
        want = " or ".join(str(k) for k in lengths)
        raise ValueError(f"{name} must have {want} components, got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return tuple(float(a) for a in arr)


def _heading_option(value: str | float) -> str | float:
    if isinstance(value, str):
        if value != "tangent":
            raise ValueError(f'heading must be "tangent" or a number [rad], got {value!r}')
        return value
    return _finite("heading", value)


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
        object.__setattr__(self, "radius", _positive("radius", self.radius))
        object.__setattr__(self, "period", _positive("period", self.period))
        object.__setattr__(self, "center", _vector("center", self.center, 2))
        object.__setattr__(self, "start_phase", _finite("start_phase", self.start_phase))
        if self.direction not in (1, -1) or isinstance(self.direction, bool):
            raise ValueError(f"direction must be +1 or -1, got {self.direction!r}")
        object.__setattr__(self, "direction", int(self.direction))
        object.__setattr__(self, "heading", _heading_option(self.heading))
        object.__setattr__(self, "n", _check_n(self.n))
        object.__setattr__(self, "depth", _finite("depth", self.depth))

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
        object.__setattr__(self, "radius", _positive("radius", self.radius))
        object.__setattr__(self, "period", _positive("period", self.period))
        object.__setattr__(self, "depth_rate", _finite("depth_rate", self.depth_rate))
        center = _vector("center", self.center, (2, 3))
        if len(center) == 2:
            center = (*center, 0.0)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "start_phase", _finite("start_phase", self.start_phase))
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
        object.__setattr__(self, "forward_speed", _positive("forward_speed", self.forward_speed))
        object.__setattr__(self, "amplitude", _finite("amplitude", self.amplitude))
        object.__setattr__(self, "period", _positive("period", self.period))
        object.__setattr__(self, "start", _vector("start", self.start, 2))
        object.__setattr__(self, "start_heading", _finite("start_heading", self.start_heading))
        object.__setattr__(self, "heading", _heading_option(self.heading))
        object.__setattr__(self, "n", _check_n(self.n))
        object.__setattr__(self, "depth", _finite("depth", self.depth))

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
        object.__setattr__(self, "pose", _vector("pose", self.pose, (3, 6)))

    @property
    def n(self) -> int:
        """Number of generalized coordinates, ``len(pose)``."""
        return len(self.pose)

    def evaluate(self, t: float) -> Evaluation:
        """Return ``(pose, 0, 0)`` (new arrays) for any ``t``."""
        n = self.n
        return np.array(self.pose), np.zeros(n), np.zeros(n)


# --------------------------------------------------------------------------- waypoints

# Quintic Hermite basis on s ∈ [0, 1] (coefficients of 1, s, …, s⁵) for zero
# end accelerations: p(s) = P0 h00 + T V0 h10 + P1 h01 + T V1 h11.
_H00 = np.array([1.0, 0.0, 0.0, -10.0, 15.0, -6.0])
_H10 = np.array([0.0, 1.0, 0.0, -6.0, 8.0, -3.0])
_H01 = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])
_H11 = np.array([0.0, 0.0, 0.0, -4.0, 7.0, -3.0])

_HEADING_SAMPLES = 256
"""Samples per segment of the tangent-heading branch table (see Waypoints)."""

_MAX_HEADING_STEP = math.pi / 4.0
"""Largest heading change allowed between table samples; more means the path
(nearly) stops inside a segment, where the tangent heading is undefined."""


@dataclass(frozen=True)
class Waypoints:
    """Smooth path through timed waypoints, C² in position.

    Between consecutive waypoints each coordinate is a quintic polynomial in
    time with prescribed position, velocity and acceleration at both ends, so
    position, velocity and acceleration are continuous everywhere, including
    at the first and last waypoints where the path starts from and comes to
    rest. Before ``times[0]`` the first point is held, after ``times[-1]``
    the last point.

    Waypoint velocity rule (documented choice): V₀ = V_{K−1} = 0; interior
    V_i = (P_{i+1} − P_{i−1}) / (t_{i+1} − t_{i−1}) (non-uniform Catmull–Rom),
    except that both ends of a zero-length segment (two identical consecutive
    waypoints: a pause) get V = 0. All waypoint accelerations are zero. The
    path may overshoot a waypoint coordinate where the neighbours lie on the
    same side (as any C² interpolant through sharp corners does).

    Heading
    -------
    ``heading="given"``: ``points`` hold full poses ([x, y, ψ] for n = 3,
    [x, y, z, φ, θ, ψ] for n = 6) and the angles are interpolated by the same
    rule, so ψ*, ψ̇*, ψ̈* are continuous. Angles are used as given (not
    wrapped): give a continuous sequence.

    ``heading="tangent"``: ``points`` hold positions ([x, y] for n = 3,
    [x, y, z] for n = 6); φ* = θ* = 0 and ψ* = atan2(ẏ*, ẋ*), exact and
    continuous (unwrapped). At the first and last waypoints, where the path
    is at rest, ψ* is the limiting direction of travel (the velocity there
    has a double zero, divided out analytically), and that value is held
    before/after the path. The tangent heading depends on the third
    derivative of the position, which quintic segments do not match, so ψ̈*
    may jump at interior waypoints, and ψ̇* generally steps from 0 to a
    non-zero value where the motion starts and ends; use ``"given"`` when a
    C² heading is required. The tangent is undefined where the horizontal
    motion stops (a pause, a waypoint with zero interior velocity, or a
    reversal inside a segment); such paths raise :class:`ValueError`. The
    2π branch of atan2 is chosen from a table of the unwrapped heading
    sampled at construction (``_HEADING_SAMPLES`` per segment); the value and
    derivatives themselves are analytic.

    Parameters
    ----------
    points : (K, d) array_like
        K ≥ 2 waypoints; d as described above.
    times : (K,) array_like
        Strictly increasing arrival times [s].
    n : {3, 6}
        DOF count.
    heading : {"tangent", "given"}
        Heading rule (see above).
    """

    points: tuple[tuple[float, ...], ...]
    times: tuple[float, ...]
    n: int = 3
    heading: str = "tangent"
    _coeffs: np.ndarray = field(init=False, repr=False, compare=False)
    _durations: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _q: np.ndarray | None = field(init=False, repr=False, compare=False)
    _psi_table: np.ndarray | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = _check_n(self.n)
        object.__setattr__(self, "n", n)
        if self.heading not in ("tangent", "given"):
            raise ValueError(f'heading must be "tangent" or "given", got {self.heading!r}')
        tangent = self.heading == "tangent"
        d = (2 if n == 3 else 3) if tangent else n
        try:
            pts = np.array(self.points, dtype=float)
            ts = np.array(self.times, dtype=float)
        except (TypeError, ValueError):
            raise ValueError("points and times must be numeric arrays") from None
        if pts.ndim != 2 or pts.shape[1] != d:
            raise ValueError(
                f"points must have shape (K, {d}) for n={n}, heading={self.heading!r}; "
                f"got shape {pts.shape}"
            )
        K = pts.shape[0]
        if K < 2:
            raise ValueError(f"need at least 2 waypoints, got {K}")
        if ts.shape != (K,):
            raise ValueError(f"times must have shape ({K},), got {ts.shape}")
        if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(ts))):
            raise ValueError("points and times must be finite")
        T = np.diff(ts)
        if np.any(T <= 0.0):
            raise ValueError(f"times must be strictly increasing, got {ts.tolist()}")
        object.__setattr__(self, "points", tuple(tuple(float(v) for v in p) for p in pts))
        object.__setattr__(self, "times", tuple(float(v) for v in ts))
        object.__setattr__(self, "_durations", tuple(float(v) for v in T))

        # Waypoint velocities (rule in the class docstring).
        V = np.zeros_like(pts)
        V[1:-1] = (pts[2:] - pts[:-2]) / (ts[2:] - ts[:-2])[:, None]
        pause = np.all(pts[1:] == pts[:-1], axis=1)  # zero-length segments
        V[:-1][pause] = 0.0
        V[1:][pause] = 0.0

        # Segment coefficients in s = (t − t_j)/T_j: shape (K−1, 6, d).
        coeffs = (
            _H00[None, :, None] * pts[:-1, None, :]
            + _H10[None, :, None] * (V[:-1] * T[:, None])[:, None, :]
            + _H01[None, :, None] * pts[1:, None, :]
            + _H11[None, :, None] * (V[1:] * T[:, None])[:, None, :]
        )
        coeffs.setflags(write=False)
        object.__setattr__(self, "_coeffs", coeffs)

        if tangent:
            q, table = self._tangent_setup(coeffs, V)
            object.__setattr__(self, "_q", q)
            object.__setattr__(self, "_psi_table", table)
        else:
            object.__setattr__(self, "_q", None)
            object.__setattr__(self, "_psi_table", None)

    @staticmethod
    def _tangent_setup(coeffs: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reduced horizontal velocity polynomials and the heading branch table.

        For each segment, q(s) is dp_xy/ds divided by s² when the segment
        starts at rest and by (1 − s)² when it ends at rest (exact: the
        velocity and acceleration vanish there), so q has the direction of
        travel on the closed segment. Returns ``q`` of shape (K−1, 3, 5, 2)
        (q, q', q'' coefficient arrays padded to degree 4) and the unwrapped
        heading samples of shape (K−1, _HEADING_SAMPLES + 1).
        """
        nseg = coeffs.shape[0]
        K = nseg + 1
        horizontal_rest = np.all(V[:, :2] == 0.0, axis=1)
        interior = np.flatnonzero(horizontal_rest[1:-1]) + 1
        if interior.size:
            raise ValueError(
                f"tangent heading is undefined at waypoint {int(interior[0])}: the horizontal "
                'motion stops there (pause or reversal); use heading="given"'
            )
        q_all = np.zeros((nseg, 3, 5, 2))
        s_grid = np.linspace(0.0, 1.0, _HEADING_SAMPLES + 1)
        wrapped = np.empty((nseg, s_grid.size))
        for j in range(nseg):
            cols = []
            for k in range(2):
                dp = P.polyder(coeffs[j, :, k])  # degree 4 in s
                if j == 0:  # starts at rest (V₀ = 0 and A₀ = 0): divide by s²
                    dp = dp[2:]
                if j == K - 2:  # ends at rest: divide by (1 − s)²
                    dp, _ = P.polydiv(dp, [1.0, -2.0, 1.0])
                cols.append(dp)
            for k in range(2):
                c = cols[k]
                for order in range(3):
                    q_all[j, order, : c.size, k] = c
                    c = P.polyder(c) if c.size > 1 else np.zeros(1)
            qx = P.polyval(s_grid, q_all[j, 0, :, 0])
            qy = P.polyval(s_grid, q_all[j, 0, :, 1])
            scale = max(float(np.max(np.hypot(qx, qy))), 1e-300)
            if float(np.min(np.hypot(qx, qy))) <= 1e-9 * scale:
                raise ValueError(
                    f"tangent heading is undefined in segment {j}: the horizontal motion "
                    'stops inside it; use heading="given"'
                )
            wrapped[j] = np.arctan2(qy, qx)
        unwrapped = np.unwrap(wrapped.ravel()).reshape(wrapped.shape)
        steps = np.abs(np.diff(unwrapped, axis=1))
        if float(np.max(steps)) > _MAX_HEADING_STEP:
            j = int(np.argmax(np.max(steps, axis=1)))
            raise ValueError(
                f"tangent heading is undefined in segment {j}: the horizontal motion "
                'nearly stops or reverses inside it; use heading="given"'
            )
        q_all.setflags(write=False)
        unwrapped.setflags(write=False)
        return q_all, unwrapped

    def _column_state(self, t: float) -> tuple[int, float, np.ndarray, np.ndarray, np.ndarray]:
        """Segment index, normalized time s and the interpolated columns."""
        times = self.times
        c = self._coeffs
        if t <= times[0]:
            p = c[0, 0].copy()
            z = np.zeros_like(p)
            return 0, 0.0, p, z, z.copy()
        if t >= times[-1]:
            j = len(times) - 2
            p = np.array(self.points[-1])
            z = np.zeros_like(p)
            return j, 1.0, p, z, z.copy()
        j = bisect.bisect_right(times, t) - 1
        T = self._durations[j]
        s = (t - times[j]) / T
        s2 = s * s
        s3 = s2 * s
        # rows: d⁰/dt⁰, d/dt, d²/dt² of [1, s, …, s⁵] (chain rule: ds/dt = 1/T)
        iT = 1.0 / T
        iT2 = iT * iT
        basis = np.array(
            [
                [1.0, s, s2, s3, s3 * s, s3 * s2],
                [0.0, iT, 2.0 * s * iT, 3.0 * s2 * iT, 4.0 * s3 * iT, 5.0 * s3 * s * iT],
                [0.0, 0.0, 2.0 * iT2, 6.0 * s * iT2, 12.0 * s2 * iT2, 20.0 * s3 * iT2],
            ]
        )
        p, dp, ddp = basis @ c[j]
        return j, s, p, dp, ddp

    def _tangent_heading(self, j: int, s: float, moving: bool) -> tuple[float, float, float]:
        """ψ*, ψ̇*, ψ̈* from the reduced velocity q of segment j at s."""
        q = self._q
        assert q is not None and self._psi_table is not None
        s2 = s * s
        # rows q, q', q'' (derivatives in s); columns x, y
        (qx, qy), (qxd, qyd), (qxdd, qydd) = (
            np.array([1.0, s, s2, s2 * s, s2 * s2]) @ q[j]
        ).tolist()
        psi_w = math.atan2(qy, qx)
        ref = float(self._psi_table[j, int(round(s * _HEADING_SAMPLES))])
        psi = psi_w + TWO_PI * round((ref - psi_w) / TWO_PI)
        if not moving:
            return psi, 0.0, 0.0
        N = qx * qyd - qy * qxd
        D = qx * qx + qy * qy
        Nd = qx * qydd - qy * qxdd
        Dd = 2.0 * (qx * qxd + qy * qyd)
        T = self._durations[j]
        return psi, N / D / T, (Nd * D - N * Dd) / (D * D) / (T * T)

    def evaluate(self, t: float) -> Evaluation:
        """Return ``(eta_ref, eta_ref_dot, eta_ref_ddot)`` at time ``t`` [s]."""
        j, s, p, dp, ddp = self._column_state(t)
        if self.heading == "given":
            return p, dp, ddp
        moving = self.times[0] < t < self.times[-1]
        psi, psid, psidd = self._tangent_heading(j, s, moving)
        n = self.n
        if n == 3:
            return (
                np.array([p[0], p[1], psi]),
                np.array([dp[0], dp[1], psid]),
                np.array([ddp[0], ddp[1], psidd]),
            )
        return (
            np.array([p[0], p[1], p[2], 0.0, 0.0, psi]),
            np.array([dp[0], dp[1], dp[2], 0.0, 0.0, psid]),
            np.array([ddp[0], ddp[1], ddp[2], 0.0, 0.0, psidd]),
        )
