"""Tiny user controllers for ``controller.type: python`` (tests/scenario/test_python_controller.py,
tests/cli/test_allow_code.py): a planar PD law and broken variants.

Standard library and numpy only, as a user's module would be. The CLI tests copy this file
beside their scenario as ``user_controllers.py`` (the scenario's directory is searched).
"""

from __future__ import annotations

import math

import numpy as np

BUILT: list[dict] = []
"""The keyword arguments of every :func:`make_pd` call (in-process tests read them)."""


class PlanarPd:
    """τ = Jᵀ(ψ)(−K_p η̃ − K_d (J ν − η̇*)), η̃ = η − η* (heading error wrapped), planar."""

    def __init__(self, kp, kd, *, with_energy: bool = False) -> None:
        self.kp = np.asarray(kp, dtype=float)
        self.kd = np.asarray(kd, dtype=float)
        self.resets = 0
        self.calls = 0
        if with_energy:
            self.energy = self._energy

    def reset(self) -> None:
        self.resets += 1

    @staticmethod
    def _J(psi: float) -> np.ndarray:
        c, s = math.cos(psi), math.sin(psi)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def compute(self, t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot):
        self.calls += 1
        e = eta - eta_ref
        e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
        J = self._J(eta[2])
        return J.T @ (-self.kp * e - self.kd * (J @ nu - eta_ref_dot))

    def _energy(self, t, eta, nu, eta_ref, eta_ref_dot):
        e = eta - eta_ref
        return 0.5 * float(e @ (self.kp * e))


def make_pd(n, period, plant, omega=1.0, energy=False):
    """PD on the design model's inertia: K_p = mᵢω², K_d = 2ωmᵢ (mᵢ = Mᵢᵢ)."""
    BUILT.append({"n": n, "period": period, "plant": plant, "omega": omega})
    if n != 3:
        raise ValueError(f"PlanarPd is planar, got n = {n}")
    m = np.diag(plant.M)
    return PlanarPd(m * omega**2, 2 * omega * m, with_energy=energy)


def make_pd_gains(kp, kd):
    """PD with the gains given (no context keywords: the factory takes only its params)."""
    return PlanarPd(kp, kd)


def make_pd_kwargs(**kwargs):
    """Takes every context keyword through ``**kwargs``."""
    BUILT.append(dict(kwargs))
    return PlanarPd(kwargs["kp"], kwargs["kd"])


class RaisingPd(PlanarPd):
    def compute(self, t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot):
        if t >= 0.25:
            raise ValueError("the user's law failed")
        return super().compute(t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot)


def make_raising(plant):
    m = np.diag(plant.M)
    return RaisingPd(m, 2 * m)


class WrongShape:
    def compute(self, t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot):
        return np.zeros(2)


def make_wrong_shape():
    return WrongShape()


def make_no_compute():
    return object()


def make_failing(gain=1.0):
    raise RuntimeError(f"gain {gain} is not allowed")


NOT_CALLABLE = 3
