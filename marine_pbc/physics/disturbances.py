"""Disturbances τd(t, η): body-frame generalized forces added to the model (13).

Every term has a DOF count ``n`` (3 or 6) and ``wrench(t, eta) -> (n,)``, the
body-frame generalized force [N, N·m] at time ``t`` [s] for the pose ``eta``
(only NED-fixed terms use the pose). Terms are frozen dataclasses whose
arrays are precomputed, so evaluation (at every integrator stage) is cheap;
``wrench`` always returns a new array.

Time windows are half-open: a term is active for ``start <= t < end``,
i.e. μ(t − start) − μ(t − end) with the Heaviside convention μ(0) = 1.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from marine_pbc.physics.kinematics import rotation
from marine_pbc.physics.params import check_dof, vector
from marine_pbc.protocols import DisturbanceModel
from marine_pbc.registry import Implementation, Registry

__all__ = [
    "BodyStep",
    "BodySine",
    "NedConstant",
    "DisturbanceSum",
    "paper_eq54",
]


# --------------------------------------------------------------------------- helpers


def _check_dim(n: int) -> int:
    return check_dof(n, "disturbance dimension")


def _window(start: float, end: float) -> tuple[float, float]:
    start = float(start)
    end = float(end)
    if math.isnan(start) or math.isnan(end) or start == math.inf or end == -math.inf:
        raise ValueError(f"invalid time window [{start}, {end})")
    if not end > start:
        raise ValueError(f"time window end ({end}) must be after start ({start})")
    return start, end


# --------------------------------------------------------------------------- terms


@dataclass(frozen=True)
class BodyStep:
    """Constant body-frame force inside a window: value · [μ(t − start) − μ(t − end)].

    Parameters
    ----------
    value : (n,) sequence
        Generalized force [N, N·m], n = 3 or 6.
    start, end : float
        Active for start ≤ t < end [s]; ``end`` may be ``inf``.
    """

    value: tuple[float, ...]
    start: float = 0.0
    end: float = math.inf
    _value: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        arr = vector("value", self.value, (3, 6))
        object.__setattr__(self, "_value", arr)
        object.__setattr__(self, "value", tuple(float(v) for v in arr))
        start, end = _window(self.start, self.end)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)

    @property
    def n(self) -> int:
        """Number of generalized axes, ``len(value)``."""
        return len(self.value)

    def wrench(
        self, t: float, eta: np.ndarray | None = None, t_window: float | None = None
    ) -> np.ndarray:
        """Body-frame force at ``t`` (``eta`` unused); window tested at ``t_window`` (or t)."""
        tw = t if t_window is None else t_window
        if self.start <= tw < self.end:
            return self._value.copy()
        return np.zeros(self._value.shape[0])


@dataclass(frozen=True)
class BodySine:
    """Sinusoidal body-frame force: amplitude · sin(ω t + phase) inside a window.

    The sine is of absolute time t, as eq. (54) writes sin(0.5πt), not of
    the time since ``start``.

    Parameters
    ----------
    amplitude : (n,) sequence
        Amplitude per axis [N, N·m], n = 3 or 6.
    omega : float
        Angular frequency ω [rad/s].
    phase : float
        Phase [rad].
    start, end : float
        Active for start ≤ t < end [s].
    """

    amplitude: tuple[float, ...]
    omega: float
    phase: float = 0.0
    start: float = 0.0
    end: float = math.inf
    _amplitude: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        arr = vector("amplitude", self.amplitude, (3, 6))
        object.__setattr__(self, "_amplitude", arr)
        object.__setattr__(self, "amplitude", tuple(float(v) for v in arr))
        for name in ("omega", "phase"):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        start, end = _window(self.start, self.end)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)

    @property
    def n(self) -> int:
        """Number of generalized axes, ``len(amplitude)``."""
        return len(self.amplitude)

    def wrench(
        self, t: float, eta: np.ndarray | None = None, t_window: float | None = None
    ) -> np.ndarray:
        """Body-frame force at ``t`` (``eta`` unused); window tested at ``t_window`` (or t)."""
        tw = t if t_window is None else t_window
        if self.start <= tw < self.end:
            return self._amplitude * math.sin(self.omega * t + self.phase)
        return np.zeros(self._amplitude.shape[0])


@dataclass(frozen=True)
class NedConstant:
    """Force (and moment) constant in the NED frame, seen in the body frame.

    f_body = R(Θ)ᵀ f_NED, the rotation part of J(η) (docs/equations.md §1):
    for n = 3, R is the rotation about z by ψ = η[2]; for n = 6, R(φ, θ, ψ)
    with ZYX Euler angles η[3:6]. The moment is rotated the same way.

    Parameters
    ----------
    force : (2,) or (3,) sequence
        [F_N, F_E] (n = 3) or [F_N, F_E, F_D] (n = 6) [N]. The length sets n.
    start, end : float
        Active for start ≤ t < end [s].
    torque : float, (3,) sequence or None
        Moment constant in NED [N·m]: a scalar yaw moment for n = 3 (equal in
        both frames), a 3-vector for n = 6; ``None`` for none.
    """

    force: tuple[float, ...]
    start: float = 0.0
    end: float = math.inf
    torque: float | tuple[float, ...] | None = None
    _f: np.ndarray = field(init=False, repr=False, compare=False)
    _m: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        f = vector("force", self.force, (2, 3))
        object.__setattr__(self, "force", tuple(float(v) for v in f))
        if f.shape[0] == 2:
            if self.torque is None:
                m = np.zeros(1)
            else:
                try:
                    mz = float(self.torque)  # type: ignore[arg-type]
                except (TypeError, ValueError):
                    raise ValueError(
                        f"torque must be a number for a planar force, got {self.torque!r}"
                    ) from None
                if not math.isfinite(mz):
                    raise ValueError(f"torque must be finite, got {self.torque!r}")
                m = np.array([mz])
                object.__setattr__(self, "torque", mz)
        else:
            if self.torque is None:
                m = np.zeros(3)
            else:
                m = vector("torque", self.torque, (3,))  # type: ignore[arg-type]
                object.__setattr__(self, "torque", tuple(float(v) for v in m))
        object.__setattr__(self, "_f", f)
        object.__setattr__(self, "_m", m)
        start, end = _window(self.start, self.end)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)

    @property
    def n(self) -> int:
        """3 for a planar force [F_N, F_E], 6 for [F_N, F_E, F_D]."""
        return 3 if len(self.force) == 2 else 6

    def wrench(self, t: float, eta: np.ndarray, t_window: float | None = None) -> np.ndarray:
        """Body-frame generalized force R(Θ)ᵀ [f_NED; m_NED] at ``t``, pose ``eta``.

        The window is tested at ``t_window`` (default ``t``).
        """
        n = self.n
        tw = t if t_window is None else t_window
        if not (self.start <= tw < self.end):
            return np.zeros(n)
        f = self._f
        if n == 3:
            psi = float(eta[2])
            c, s = math.cos(psi), math.sin(psi)
            # R(ψ)ᵀ = [[c, s], [−s, c]]
            return np.array([c * f[0] + s * f[1], -s * f[0] + c * f[1], self._m[0]])
        Rt = rotation(float(eta[3]), float(eta[4]), float(eta[5])).T
        out = np.empty(6)
        out[:3] = Rt @ f
        out[3:] = Rt @ self._m
        return out


@dataclass(frozen=True)
class DisturbanceSum:
    """Sum of disturbance terms of one dimension.

    Parameters
    ----------
    terms : iterable of terms
        Each with the same ``n``.
    n : int or None
        Dimension; required when ``terms`` is empty, else checked.
    """

    terms: tuple[DisturbanceModel, ...] = ()
    n: int | None = None

    def __post_init__(self) -> None:
        terms = tuple(self.terms)
        object.__setattr__(self, "terms", terms)
        dims = {t.n for t in terms}
        if len(dims) > 1:
            raise ValueError(f"disturbance terms have different dimensions: {sorted(dims)}")
        if self.n is None:
            if not terms:
                raise ValueError("an empty DisturbanceSum needs n (use DisturbanceSum.none(n))")
            object.__setattr__(self, "n", dims.pop())
        else:
            n = _check_dim(self.n)
            if dims and dims != {n}:
                raise ValueError(f"disturbance terms have dimension {dims.pop()}, expected {n}")
            object.__setattr__(self, "n", n)

    @classmethod
    def none(cls, n: int) -> DisturbanceSum:
        """No disturbance: ``wrench`` is always zero."""
        return cls((), n)

    @classmethod
    def of(cls, terms: Iterable[DisturbanceModel], n: int | None = None) -> DisturbanceSum:
        """Build from any iterable of terms."""
        return cls(tuple(terms), n)

    def wrench(self, t: float, eta: np.ndarray, t_window: float | None = None) -> np.ndarray:
        """Σ of the terms' body-frame forces at ``t``, pose ``eta``.

        ``t_window`` (default ``t``) is the time at which every term's window
        [start, end) is tested.  The simulator passes the start of the current
        integration step, so a window edge falls on a step boundary and every
        stage of one step sees the same set of active terms: a step input then
        costs RK4 no accuracy (testing each stage time instead would switch the
        term on inside the step that ends at ``start``, an O(dt) error).
        """
        out = np.zeros(self.n)  # type: ignore[arg-type]
        for term in self.terms:
            out += term.wrench(t, eta, t_window)
        return out


def paper_eq54() -> DisturbanceSum:
    """The case-study disturbance, eq. (54), as written (body frame, n = 3).

    τd(t) = μ(t − 20)·[100, 200, 20] + [μ(t − 70) − μ(t − 120)]·[50, 100, 10]·sin(0.5πt)

    (μ the Heaviside step, μ(0) = 1). The paper's Figure 3 force plots look
    consistent with the opposite sign of τd; this is the equation as printed
    (docs/equations.md §7).
    """
    return DisturbanceSum(
        (
            BodyStep((100.0, 200.0, 20.0), start=20.0),
            BodySine((50.0, 100.0, 10.0), omega=0.5 * math.pi, start=70.0, end=120.0),
        )
    )


DISTURBANCES: Registry[Implementation] = Registry("disturbance", "disturbances[].type")
"""Every ``disturbances[].type`` and its class (the scenario's parameters are its keyword
arguments); the fast path tabulates each type (``marine_pbc.sim.native._tables``)."""
DISTURBANCES.add(Implementation("body_step", f"{__name__}:BodyStep",
                                "a body-frame wrench switched on in a window"))
DISTURBANCES.add(Implementation("body_sine", f"{__name__}:BodySine",
                                "a body-frame sinusoidal wrench"))
DISTURBANCES.add(Implementation("ned_constant", f"{__name__}:NedConstant",
                                "a constant wrench in NED (rotated into the body frame)"))
