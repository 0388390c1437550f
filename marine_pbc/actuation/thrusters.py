"""Thrusters as they are: thrust curves, command limits, dead band and rate limit.

Pure numpy (no MuJoCo).  The allocator asks thruster k for a force u_k [N];
a :class:`ThrusterModel` turns it into the command c_k sent to the thruster
and the force f_k it then applies:

1. clip the request to the thruster's force range, ũ = clip(u, F(c_lo), F(c_hi));
2. invert the curve exactly, c = F⁻¹(ũ), and clip it to [c_lo, c_hi]
   (a request at a bound gives that bound's command exactly);
3. dead band δ ≥ 0 (command units): f⁰ = 0 where |c| < δ, else f⁰ = F(c);
4. rate limit R > 0 [N/s] on the force (see :meth:`ThrusterModel.apply`).

Curves F (command → force, strictly increasing on their command range):

- ideal: c is the force itself, F(c) = c (command range = the force limits);
- :data:`T200`: the BlueRobotics T200 fit of von Benzon et al. (2022),
  F(V) = −140.3 V⁹ + 389.9 V⁷ − 404.1 V⁵ + 176.0 V³ + 8.9 V [N].  F(±1) = ±30.4 N,
  but the fit is *not* monotone on all of [−1, 1]: F′ vanishes at
  |V| = V* ≈ 0.97166 (F(V*) ≈ 30.62 N) and F decreases beyond.  The command
  range is therefore [−V*, V*] (V* = :data:`T200_V_PEAK`, the root of F′
  computed to round-off): commands beyond V* give less thrust than V*, so a
  thruster is never asked for them.  F⁻¹ is a bracketed Newton/bisection
  iteration to round-off (:func:`t200_inverse`).
- :class:`TableCurve`: user points (c_i, f_i), both strictly increasing,
  linear interpolation; F⁻¹ is the exact inverse interpolation.

The force limits [min, max] [N] of each thruster cut the command range:
c_lo = F⁻¹(max(min, F(c_min))), c_hi = F⁻¹(min(max, F(c_max))) on the curve's
domain [c_min, c_max]; the thruster's force range is [F(c_lo), F(c_hi)] (what
a saturation-aware allocator gets as limits).

Every scalar formula here is written once with a fixed operation order and
repeated verbatim in ``sim/native/_thrusters.c``, so the two simulators agree to
the last bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from marine_pbc.errors import DeadBandError, ThrusterError
from marine_pbc.registry import Registry

__all__ = ["T200", "T200_V_PEAK", "ThrusterModel", "TableCurve", "t200_force", "t200_inverse",
           "t200_slope", "CURVES"]

CURVES = ("ideal", "t200")
"""Named ``thrusters.model`` values (besides a user ``curve`` table)."""

INVERSE_MAX_ITER = 200
"""Cap on the Newton/bisection iterations of :func:`t200_inverse`: bisection alone halves a
bracket of width 2 to one ulp in < 60 steps, so 200 is never reached in practice."""

T200_TABLE_POINTS_MAX = 64
"""Most points of a user curve table (the native fast path holds this many)."""


def t200_force(V: float) -> float:
    """T200 thrust F(V) [N] for the normalised command V (Horner form in V²)."""
    V2 = V * V
    return V * (8.9 + V2 * (176.0 + V2 * (-404.1 + V2 * (389.9 + V2 * -140.3))))


def t200_slope(V: float) -> float:
    """dF/dV of :func:`t200_force` [N]."""
    V2 = V * V
    return 8.9 + V2 * (528.0 + V2 * (-2020.5 + V2 * (2729.3 + V2 * -1262.7)))


def _slope2(V: float) -> float:
    V2 = V * V
    return V * (1056.0 + V2 * (-8082.0 + V2 * (16375.8 + V2 * -10101.6)))


def _peak() -> float:
    """V* in (0.9, 1): the root of F′ (F′(0.9) > 0 > F′(1)), bisection + Newton to round-off."""
    lo, hi = 0.9, 1.0
    x = 0.97
    for _ in range(INVERSE_MAX_ITER):
        s = t200_slope(x)
        if s > 0.0:
            lo = x
        else:
            hi = x
        xn = x - s / _slope2(x)
        if not lo < xn < hi:
            xn = 0.5 * (lo + hi)
        if xn == x:
            break
        x = xn
    return x


T200_V_PEAK = _peak()
"""V* ≈ 0.971656: the T200 fit's maximum; the command range is [−V*, V*]."""


def t200_inverse(f: float, lo: float, hi: float) -> float:
    """The V in [lo, hi] with F(V) = f (F increasing there; f within [F(lo), F(hi)]).

    Safeguarded Newton (``rtsafe`` of Press et al., *Numerical Recipes*, §9.4): the
    bracket [lo, hi] shrinks on the sign of F(x) − f; a Newton step is replaced by
    bisection when it leaves the open bracket or is not at most half the previous
    step (F is S-shaped: from some f plain Newton cycles between the two sides of an
    inflection, shrinking the bracket by ulps); stops when the iterate no longer
    changes or F(x) = f exactly (round-off), at most :data:`INVERSE_MAX_ITER`
    iterations.  Same operations as the C version.
    """
    if f <= t200_force(lo):
        return lo
    if f >= t200_force(hi):
        return hi
    x = f / 8.9  # small-signal guess (F ≈ 8.9 V near 0)
    if not lo < x < hi:
        x = 0.5 * (lo + hi)
    dx_old = hi - lo
    for _ in range(INVERSE_MAX_ITER):
        r = t200_force(x) - f
        if r == 0.0:
            break
        if r > 0.0:
            hi = x
        else:
            lo = x
        dx = r / t200_slope(x)
        xn = x - dx
        if not (lo < xn < hi and abs(dx) <= 0.5 * abs(dx_old)):
            xn = 0.5 * (lo + hi)
            dx = x - xn
        if xn == x:
            break
        dx_old = dx
        x = xn
    return x


class TableCurve:
    """A user thrust curve: points (c_i, f_i), both strictly increasing; linear in between.

    Raises :class:`ThrusterError` (one line) for fewer than 2 or more than
    :data:`T200_TABLE_POINTS_MAX` points, non-finite values, or values not strictly
    increasing.
    """

    def __init__(self, points) -> None:
        try:
            P = np.array(points, dtype=float)
        except (TypeError, ValueError):
            raise ThrusterError(f"curve points must be [command, force] number pairs, "
                                f"got {points!r}") from None
        if P.ndim != 2 or P.shape[1] != 2 or not 2 <= P.shape[0] <= T200_TABLE_POINTS_MAX:
            raise ThrusterError(f"curve must be a list of 2 to {T200_TABLE_POINTS_MAX} "
                                f"[command, force] pairs, got shape {P.shape}")
        if not np.all(np.isfinite(P)):
            raise ThrusterError("curve points must be finite")
        for col, what in ((0, "commands"), (1, "forces")):
            bad = np.flatnonzero(np.diff(P[:, col]) <= 0.0)
            if bad.size:
                i = int(bad[0])
                raise ThrusterError(f"curve {what} must be strictly increasing: point {i + 1} "
                                    f"has {P[i, col]:g}, point {i + 2} has {P[i + 1, col]:g}")
        P.setflags(write=False)
        self.points = P
        self.c = [float(v) for v in P[:, 0]]
        self.f = [float(v) for v in P[:, 1]]
        self.domain = (self.c[0], self.c[-1])

    @staticmethod
    def _segment(xs: list[float], x: float) -> int:
        """The largest i ≤ len − 2 with xs[i] ≤ x (0 if x < xs[0]); binary search."""
        a, b = 0, len(xs) - 2
        while a < b:
            mid = (a + b + 1) // 2
            if xs[mid] <= x:
                a = mid
            else:
                b = mid - 1
        return a

    def force(self, c: float) -> float:
        """F(c) on the clipped command c ∈ [c_0, c_last]."""
        c = min(max(c, self.c[0]), self.c[-1])
        i = self._segment(self.c, c)
        c0, c1, f0, f1 = self.c[i], self.c[i + 1], self.f[i], self.f[i + 1]
        return f0 + (f1 - f0) * ((c - c0) / (c1 - c0))

    def inverse(self, f: float, lo: float, hi: float) -> float:
        """The command c with F(c) = f, exact inverse interpolation, clipped to [lo, hi]."""
        f = min(max(f, self.f[0]), self.f[-1])
        i = self._segment(self.f, f)
        c0, c1, f0, f1 = self.c[i], self.c[i + 1], self.f[i], self.f[i + 1]
        c = c0 + (c1 - c0) * ((f - f0) / (f1 - f0))
        return min(max(c, lo), hi)


class _T200Curve:
    domain = (-T200_V_PEAK, T200_V_PEAK)

    @staticmethod
    def force(c: float) -> float:
        return t200_force(c)

    @staticmethod
    def inverse(f: float, lo: float, hi: float) -> float:
        return t200_inverse(f, lo, hi)


T200 = _T200Curve()
"""The T200 curve on its monotone command range [−V*, V*]."""


class ThrusterModel:
    """Command and force of m thrusters with a curve, limits, dead band and rate limit.

    Parameters
    ----------
    m : number of thrusters.
    curve : ``None`` (ideal: command = force), :data:`T200` or a :class:`TableCurve`.
    limits : (m, 2) force limits [min, max] [N] (±inf: none on that side) or None.
    dead_band : δ ≥ 0 in command units (N for ideal): |c| < δ gives zero force.
    rate_limit : R > 0 [N/s] on the force, or None.

    Rate limit (one state s per thruster, the force at the start of the
    current step; s = 0 after :meth:`reset`, thrusters at rest).  At the first
    call of a step (its start time t_k): f = clip(f⁰, s − R h, s + R h) and s ← f
    (committed; not for the final row, ``commit=False``).  At the other calls
    of the step (RK4 stages, time t): f = clip(f⁰, s − R (t − t_k), s + R (t − t_k)).
    So successive step-start forces differ by at most R h, every stage's force
    is within R·(elapsed time) of the step's, and a rate limit that never binds
    changes nothing.

    Raises :class:`ThrusterError` for inconsistent limits (empty command range), and
    :class:`~marine_pbc.errors.DeadBandError` for a dead band reaching an end of a
    thruster's command range (no force that way).
    """

    def __init__(self, m: int, curve=None, limits=None, dead_band: float = 0.0,
                 rate_limit: float | None = None) -> None:
        self.m = int(m)
        self.curve = curve
        L = np.full((self.m, 2), [-np.inf, np.inf]) if limits is None else \
            np.array(limits, dtype=float).reshape(self.m, 2)
        if not dead_band >= 0.0 or not math.isfinite(dead_band):
            raise ThrusterError(f"dead band must be a finite number >= 0, got {dead_band!r}")
        if rate_limit is not None and not (rate_limit > 0.0 and math.isfinite(rate_limit)):
            raise ThrusterError(f"rate limit must be a finite number > 0, got {rate_limit!r}")
        self.dead_band = float(dead_band)
        self.rate_limit = None if rate_limit is None else float(rate_limit)
        cmd = np.empty((self.m, 2))
        for k in range(self.m):
            lo, hi = float(L[k, 0]), float(L[k, 1])
            if curve is None:
                cmd[k] = lo, hi
            else:
                c_min, c_max = curve.domain
                f_min, f_max = curve.force(c_min), curve.force(c_max)
                if lo >= f_max or hi <= f_min:
                    raise ThrusterError(
                        f"thruster {k + 1}: limit [{lo:g}, {hi:g}] N is outside the curve's force "
                        f"range [{f_min:.6g}, {f_max:.6g}] N")
                cmd[k, 0] = c_min if lo <= f_min else curve.inverse(lo, c_min, c_max)
                cmd[k, 1] = c_max if hi >= f_max else curve.inverse(hi, c_min, c_max)
            if not cmd[k, 0] < cmd[k, 1]:
                raise ThrusterError(f"thruster {k + 1}: empty command range "
                                    f"[{cmd[k, 0]:g}, {cmd[k, 1]:g}]")
        for k, (c_lo, c_hi) in enumerate(cmd):
            for end in (c_lo, c_hi):  # a side the range has must outlast the dead band
                if end != 0.0 and self.dead_band >= abs(end):
                    raise DeadBandError(
                        f"dead band {self.dead_band:g} swallows thruster {k + 1}'s command "
                        f"range [{c_lo:.6g}, {c_hi:.6g}]: no force one way")
        self.command_range = cmd
        """(m, 2) command limits [c_lo, c_hi] (N for ideal, curve units otherwise)."""
        self.force_range = np.array([[self._F(a), self._F(b)] for a, b in cmd])
        """(m, 2) force range [F(c_lo), F(c_hi)] [N]: the limits for the allocator."""
        self._cmd = [(float(a), float(b)) for a, b in cmd]
        self._frc = [(float(a), float(b)) for a, b in self.force_range]
        self.state = np.zeros(self.m)

    def _F(self, c: float) -> float:
        return c if self.curve is None else self.curve.force(c)

    def reset(self) -> None:
        """Thrusters at rest: the rate-limit state s = 0."""
        self.state[:] = 0.0

    def command(self, u: float, k: int) -> float:
        """Command c of thruster k for the requested force u (steps 1–2)."""
        (c_lo, c_hi), (f_lo, f_hi) = self._cmd[k], self._frc[k]
        if u <= f_lo:
            return c_lo
        if u >= f_hi:
            return c_hi
        if self.curve is None:
            return u
        return self.curve.inverse(u, c_lo, c_hi)

    def static_force(self, c: float) -> float:
        """F(c) with the dead band (step 3)."""
        if abs(c) < self.dead_band:
            return 0.0
        return self._F(c)

    def apply(self, u, *, first: bool, elapsed: float, h: float, commit: bool = True):
        """(commands (m,), forces (m,)) for the requested forces ``u`` at one callback call.

        ``first``: the first call of a step (``elapsed`` = 0); ``elapsed``: time since the
        step's start; ``h``: the step; ``commit``: store the rate-limit state (not for
        the final row).
        """
        m = self.m
        cmd = np.empty(m)
        force = np.empty(m)
        R = self.rate_limit
        for k in range(m):
            c = self.command(float(u[k]), k)
            f = self.static_force(c)
            if R is not None:
                s = float(self.state[k])
                span = R * h if first else R * elapsed
                f = min(max(f, s - span), s + span)
                if first and commit:
                    self.state[k] = f
            cmd[k] = c
            force[k] = f
        return cmd, force

    def __repr__(self) -> str:
        name = "ideal" if self.curve is None else ("t200" if self.curve is T200 else "table")
        return (f"ThrusterModel({name}, m={self.m}, dead_band={self.dead_band:g}, "
                f"rate_limit={self.rate_limit})")


@dataclass(frozen=True)
class ThrusterModelType:
    """A ``thrusters.model``: the curve from command to force it gives the
    :class:`ThrusterModel` (``curve(points)``; ``points`` says whether ``thrusters.curve``
    is required)."""

    name: str
    summary: str
    curve: Callable[[Any], Any]
    points: bool = False


THRUSTER_MODELS: Registry[ThrusterModelType] = Registry("thruster model", "thrusters.model")
"""Every ``thrusters.model``; the fast path's C id of each curve is in
``marine_pbc.sim.native._actuation`` (``THRUSTER_CURVES``)."""
THRUSTER_MODELS.add(ThrusterModelType("ideal", "command = force", lambda points: None))
THRUSTER_MODELS.add(ThrusterModelType("t200", "the Blue Robotics T200 fit, command in volts",
                                      lambda points: T200))
THRUSTER_MODELS.add(ThrusterModelType("table", "a (command, force) table, linear in between",
                                      TableCurve, points=True))


def per_thruster_limits(limits: Sequence | None, m: int) -> np.ndarray:
    """(m, 2) limits from one [min, max] pair, m pairs, or None (unlimited)."""
    if limits is None:
        return np.full((m, 2), [-np.inf, np.inf])
    L = np.array(limits, dtype=float)
    if L.shape == (2,):
        return np.tile(L, (m, 1))
    if L.shape != (m, 2):
        raise ThrusterError(f"limits must be one [min, max] pair or {m} pairs (one per thruster), "
                            f"got shape {L.shape}")
    return L
