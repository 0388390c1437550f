"""Ocean currents: the NED current velocity v_c^n(t) and its time derivative v̇_c^n(t).

Irrotational currents (Fossen 2021, ch. 10; docs/equations.md §9).  A current depends on
time only, so its values can be tabulated on the integrator's stage times like
the reference and the disturbances.  The hydrodynamics use the relative velocity
ν_r = ν − ν_c, ν_c = [Rᵀ v_c^n; 0, 0, 0] (:mod:`marine_pbc.physics.hydrodynamics`).

Every current has ``table(t, t_step) -> (v, v_dot)``: at the times ``t`` (N,)
of steps starting at ``t_step`` (N,), the NED velocity v_c^n (N, 3) [m/s] and
its derivative v̇_c^n (N, 3) [m/s²].  On/off windows are half-open,
``start <= t_step < end``, and are tested at the start of the integration step
(as the disturbances are: ``DisturbanceSum.wrench``), so a current switches on
a step boundary: ν_r jumps there and v̇_c^n has no impulse (no M_A Δν_c kick).

Direction convention: ``direction`` β is the direction the current flows
*towards*, measured from north, clockwise (towards east):
v_c^n = V [cos β, sin β, 0].  A current "setting east" has β = 90°.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from marine_pbc.physics.params import finite, positive, vector
from marine_pbc.protocols import CurrentModel
from marine_pbc.registry import Implementation, Registry

__all__ = ["ConstantCurrent", "GaussMarkovCurrent", "current_rng", "CURRENT_STREAM"]

CURRENT_STREAM = 0x63757272
"""Second entropy word of the current's Generator (``b"curr"``): the current draws from
``default_rng([seed, CURRENT_STREAM])``, a stream independent of the measurement noise's
``default_rng(seed)``, so adding a current does not change the noise draws."""

_CHUNK = 4096
"""Gauss–Markov steps drawn per call of the Generator (draws are in step order whatever
the chunking, so the values do not depend on how far ahead they are asked for)."""


_GRID_SLACK = 1e-9
"""Without a step start, t belongs to grid step floor(t/h + this): a stage time t_k + h
computed in floating point may land a few ulps below t_{k+1} (it then still counts as the
start of step k + 1, where its value is the same: the path is continuous)."""


def current_rng(seed: int) -> np.random.Generator:
    """The Generator of a scenario's current: seeded from the scenario seed, independent
    of the noise stream (see :data:`CURRENT_STREAM`)."""
    return np.random.default_rng([int(seed), CURRENT_STREAM])


def _window(start: float, end: float) -> tuple[float, float]:
    start, end = float(start), float(end)
    if math.isnan(start) or math.isnan(end) or start == math.inf or end == -math.inf:
        raise ValueError(f"invalid time window [{start}, {end})")
    if not end > start:
        raise ValueError(f"time window end ({end}) must be after start ({start})")
    return start, end


def _steps(t: np.ndarray, t_step: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    t = np.atleast_1d(np.asarray(t, dtype=float))
    ts = t if t_step is None else np.broadcast_to(np.asarray(t_step, dtype=float), t.shape)
    return t, ts


@dataclass(frozen=True)
class ConstantCurrent:
    """A current constant in NED inside a window: v_c^n = velocity, v̇_c^n = 0.

    Parameters
    ----------
    velocity : (2,) or (3,) sequence
        [v_N, v_E] or [v_N, v_E, v_D] [m/s]; a missing v_D is 0.
    start, end : float
        Active for start ≤ t < end [s] (tested at the step start).
    """

    velocity: tuple[float, ...]
    start: float = 0.0
    end: float = math.inf
    _v: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        v = vector("velocity", self.velocity, (2, 3))
        object.__setattr__(self, "velocity", tuple(float(x) for x in v))
        full = np.zeros(3)
        full[: v.shape[0]] = v
        object.__setattr__(self, "_v", full)
        start, end = _window(self.start, self.end)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)

    @classmethod
    def from_speed(cls, speed: float, direction: float, start: float = 0.0,
                   end: float = math.inf) -> ConstantCurrent:
        """Horizontal current of ``speed`` [m/s] flowing towards ``direction`` [rad]
        (from north, clockwise): velocity = speed [cos β, sin β]."""
        V, beta = finite("speed", speed), finite("direction", direction)
        return cls((V * math.cos(beta), V * math.sin(beta)), start, end)

    def table(self, t: np.ndarray, t_step: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """(v_c^n (N, 3), v̇_c^n (N, 3) = 0) at the times ``t`` of steps starting at ``t_step``."""
        t, ts = _steps(t, t_step)
        on = (self.start <= ts) & (ts < self.end)
        v = np.zeros((t.shape[0], 3))
        v[on] = self._v
        return v, np.zeros((t.shape[0], 3))


@dataclass(frozen=True)
class _Process:
    """One clipped first-order Gauss–Markov process x (speed or direction)."""

    mean: float
    time_constant: float
    sigma: float
    lo: float
    hi: float
    initial: float


BOUND_SIGMAS = 3.0
"""Default Gauss–Markov bounds: mean ± this many stationary σ (clipping then moves the
stationary law little: 0.27 % of a Gaussian lies beyond 3σ)."""


def default_bounds(mean: float, sigma: float, *, speed: bool) -> tuple[float, float]:
    """(min, max) of a Gauss–Markov process whose bounds are not given: mean ± 3σ, a speed
    not below 0 (σ = 0: the mean, a constant)."""
    lo, hi = mean - BOUND_SIGMAS * sigma, mean + BOUND_SIGMAS * sigma
    return (max(lo, 0.0) if speed else lo), hi


class GaussMarkovCurrent:
    """Horizontal current whose speed V and direction β are first-order Gauss–Markov processes.

    For each of x = V [m/s] and x = β [rad] (Fossen 2021, §10.3):

        ẋ + μ (x − x̄) = w,   μ = 1 / time_constant,   x clipped to [x_min, x_max],

    w white noise with intensity 2μσ², so that σ is the stationary standard deviation of
    the unclipped process.  It is discretised *exactly* on the integration grid
    t_k = k h (h = ``dt``):

        x_{k+1} = clip(x̄ + a (x_k − x̄) + σ √(1 − a²) ξ_k, x_min, x_max),   a = e^{−μh},

    ξ_k standard normal draws from ``rng`` (two per step, speed first), x_0 = ``initial``
    (default x̄).  Inside step k (t_k ≤ t ≤ t_k + h) x is interpolated linearly, so
    ẋ = (x_{k+1} − x_k)/h is the exact derivative of the path the integrator sees;
    v_c^n = V [cos β, sin β, 0] and v̇_c^n = V̇ [cos β, sin β, 0] + V β̇ [−sin β, cos β, 0].
    The grid values are generated lazily in step order and kept, so the same seed always
    gives the same current.

    Parameters
    ----------
    speed, direction : dict
        Each {mean, time_constant > 0, sigma ≥ 0, min, max, initial (optional)};
        min ≤ mean ≤ max and min ≤ initial ≤ max; speed min ≥ 0.  Bounds left out are
        :func:`default_bounds` (mean ± 3σ).  Direction in radians,
        towards which the current flows, from north clockwise.
    dt : float
        The integration step h [s].
    rng : numpy.random.Generator
        The current's own stream (:func:`current_rng`).
    start, end : float
        Active for start ≤ t < end [s] (tested at the step start); the process runs from
        t = 0 whatever the window.
    """

    def __init__(self, speed: dict, direction: dict, dt: float, rng: np.random.Generator,
                 start: float = 0.0, end: float = math.inf) -> None:
        self.speed = self._process("speed", speed)
        self.direction = self._process("direction", direction)
        if self.speed.lo < 0.0:
            raise ValueError(f"speed min must be >= 0, got {self.speed.lo!r}")
        self.dt = positive("dt", dt)
        self.start, self.end = _window(start, end)
        self._rng = rng
        self._buf = np.empty((_CHUNK + 1, 2))  # grid values [V_k, β_k]; capacity doubles
        self._buf[0] = (self.speed.initial, self.direction.initial)
        self._len = 1

    @staticmethod
    def _process(name: str, p: dict) -> _Process:
        keys = {"mean", "time_constant", "sigma", "min", "max", "initial"}
        unknown = set(p) - keys
        if unknown:
            raise ValueError(f"{name}: unknown parameters {sorted(unknown)}")
        mean = finite(f"{name} mean", p["mean"])
        sigma = finite(f"{name} sigma", p.get("sigma", 0.0))
        lo_d, hi_d = default_bounds(mean, max(sigma, 0.0), speed=name == "speed")
        proc = _Process(mean, positive(f"{name} time_constant", p["time_constant"]), sigma,
                        finite(f"{name} min", p.get("min", lo_d)),
                        finite(f"{name} max", p.get("max", hi_d)),
                        finite(f"{name} initial", p.get("initial", mean)))
        if proc.sigma < 0:
            raise ValueError(f"{name} sigma must be >= 0, got {proc.sigma!r}")
        if not proc.lo <= proc.mean <= proc.hi or not proc.lo <= proc.initial <= proc.hi:
            raise ValueError(f"{name}: need min <= mean <= max and min <= initial <= max, got "
                             f"min {proc.lo}, mean {proc.mean}, initial {proc.initial}, "
                             f"max {proc.hi}")
        return proc

    def grid(self, k_max: int) -> np.ndarray:
        """Grid values [V_k, β_k] for k = 0..k_max, shape (k_max + 1, 2) (a view)."""
        while self._len <= k_max:
            self._extend()
        return self._buf[: k_max + 1]

    def _extend(self) -> None:
        xi = self._rng.standard_normal((_CHUNK, 2))
        if self._len + _CHUNK > self._buf.shape[0]:
            grown = np.empty((2 * self._buf.shape[0] + _CHUNK, 2))
            grown[: self._len] = self._buf[: self._len]
            self._buf = grown
        out = self._buf[self._len : self._len + _CHUNK]
        for col, p in enumerate((self.speed, self.direction)):
            a = math.exp(-self.dt / p.time_constant)
            s = p.sigma * math.sqrt(1.0 - a * a)
            m, lo, hi = p.mean, p.lo, p.hi

            def step(x: float, w: float, m=m, a=a, lo=lo, hi=hi) -> float:
                return min(max(m + a * (x - m) + w, lo), hi)  # x_{k+1} from x_k, w = s ξ_k

            x0 = float(self._buf[self._len - 1, col])
            xs = itertools.accumulate((s * xi[:, col]).tolist(), step, initial=x0)
            out[:, col] = list(xs)[1:]
        self._len += _CHUNK

    def table(self, t: np.ndarray, t_step: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """(v_c^n (N, 3), v̇_c^n (N, 3)) at the times ``t`` of steps starting at ``t_step``
        (default: the grid step containing t)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        h = self.dt
        if t_step is None:
            k = np.floor(t / h + _GRID_SLACK).astype(np.int64)
        else:
            ts = np.broadcast_to(np.asarray(t_step, dtype=float), t.shape)
            k = np.rint(ts / h).astype(np.int64)
        k = np.maximum(k, 0)
        on = (self.start <= k * h) & (k * h < self.end) if t_step is None else \
            (self.start <= ts) & (ts < self.end)
        x = self.grid(int(k.max()) + 1 if k.size else 1)
        x0, x1 = x[k], x[k + 1]
        lam = (t - k * h) / h
        slope = (x1 - x0) / h
        V = x0[:, 0] + lam * (x1[:, 0] - x0[:, 0])
        beta = x0[:, 1] + lam * (x1[:, 1] - x0[:, 1])
        c, s = np.cos(beta), np.sin(beta)
        v = np.zeros((t.shape[0], 3))
        vd = np.zeros((t.shape[0], 3))
        v[:, 0], v[:, 1] = V * c, V * s
        vd[:, 0] = slope[:, 0] * c - V * slope[:, 1] * s
        vd[:, 1] = slope[:, 0] * s + V * slope[:, 1] * c
        v[~on] = 0.0
        vd[~on] = 0.0
        return v, vd


def _build_constant(params: dict, seed: int, dt: float) -> ConstantCurrent:
    return ConstantCurrent(**params)


def _build_gauss_markov(params: dict, seed: int, dt: float) -> GaussMarkovCurrent:
    return GaussMarkovCurrent(dict(params["speed"]), dict(params["direction"]), dt,
                              current_rng(seed), params["start"], params["end"])


@dataclass(frozen=True)
class CurrentType(Implementation):
    """A ``current.type``: its class and ``build(params, seed, dt)`` (a Gauss–Markov current
    draws from ``current_rng(seed)`` on the step ``dt``)."""

    build: Callable[[dict, int, float], CurrentModel] | None = None


CURRENTS: Registry[CurrentType] = Registry("current", "current.type")
"""Every ``current.type``; the fast path tabulates each on the stage times
(``marine_pbc.sim.native._tables``)."""
CURRENTS.add(CurrentType("constant", f"{__name__}:ConstantCurrent",
                         "a constant NED velocity in a window", _build_constant))
CURRENTS.add(CurrentType("gauss_markov", f"{__name__}:GaussMarkovCurrent",
                         "speed and direction as Gauss-Markov processes (Fossen 2021, §10.3)",
                         _build_gauss_markov))
