"""Additive, uncorrelated Gaussian measurement noise on the controller's inputs.

The controller sees η_meas = η + w_η and ν_meas = ν + w_ν with independent
zero-mean normal w per channel; the physics is never perturbed (the inputs
are not modified, new arrays are returned). Angles stay continuous: noise is
added to the unwrapped heading, never wrapped.

Draw sequence (deterministic by construction): every call to
:meth:`MeasurementNoise.measure` draws exactly 2n standard normals from the
generator, in the order [η channels, ν channels], and scales them by the
per-channel σ. A channel with σ = 0 still consumes its draw, so the sequence
of numbers a channel receives depends only on the seed and the number of
calls, not on which other σ are zero; and σ = 0 gives x + 0·w = x exactly.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["MeasurementNoise"]


def _sigma(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"{name} must be a finite non-negative number, got {value!r}")
    return v


class MeasurementNoise:
    """Gaussian measurement noise for pose η and body velocity ν.

    Parameters
    ----------
    sigma_position : float
        σ of x, y (and z for n = 6) [m].
    sigma_heading : float
        σ of ψ for n = 3; of φ, θ, ψ for n = 6 [rad].
    sigma_velocity_linear : float
        σ of u, v (and w) [m/s].
    sigma_velocity_angular : float
        σ of r (and p, q) [rad/s].
    rng : numpy.random.Generator
        Source of randomness (seeded from the scenario); consumed 2n normals
        per :meth:`measure` call.
    n : {3, 6}
        DOF count.

    Attributes
    ----------
    sigma_eta, sigma_nu : ndarray
        Per-channel σ of η and ν, shape (n,) each; read-only.
    """

    __slots__ = ("n", "rng", "sigma_eta", "sigma_nu", "_sigma", "_is_zero")

    def __init__(
        self,
        sigma_position: float,
        sigma_heading: float,
        sigma_velocity_linear: float,
        sigma_velocity_angular: float,
        rng: np.random.Generator,
        n: int = 3,
    ) -> None:
        if isinstance(n, bool) or n not in (3, 6):
            raise ValueError(f"n must be 3 or 6, got {n!r}")
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        sp = _sigma("sigma_position", sigma_position)
        sh = _sigma("sigma_heading", sigma_heading)
        svl = _sigma("sigma_velocity_linear", sigma_velocity_linear)
        sva = _sigma("sigma_velocity_angular", sigma_velocity_angular)
        k = 2 if n == 3 else 3  # linear channels; angular: n − k
        sigma_eta = np.array([sp] * k + [sh] * (n - k))
        sigma_nu = np.array([svl] * k + [sva] * (n - k))
        sigma = np.concatenate([sigma_eta, sigma_nu])
        for a in (sigma_eta, sigma_nu, sigma):
            a.setflags(write=False)
        self.n = int(n)
        self.rng = rng
        self.sigma_eta = sigma_eta
        self.sigma_nu = sigma_nu
        self._sigma = sigma
        self._is_zero = not bool(np.any(sigma))

    @classmethod
    def from_seed(
        cls,
        seed: int | None,
        sigma_position: float,
        sigma_heading: float,
        sigma_velocity_linear: float,
        sigma_velocity_angular: float,
        n: int = 3,
    ) -> MeasurementNoise:
        """Build with ``numpy.random.default_rng(seed)`` as the generator."""
        return cls(
            sigma_position,
            sigma_heading,
            sigma_velocity_linear,
            sigma_velocity_angular,
            np.random.default_rng(seed),
            n,
        )

    @property
    def is_zero(self) -> bool:
        """True when every σ is 0 (measurements equal the true state)."""
        return self._is_zero

    def measure(self, eta, nu) -> tuple[np.ndarray, np.ndarray]:
        """Noisy copies of the pose and the body velocity.

        Parameters
        ----------
        eta, nu : (n,) array_like
            True pose η and body velocity ν (not modified).

        Returns
        -------
        eta_meas, nu_meas : (n,) ndarray
            New arrays η + w_η, ν + w_ν; 2n normals are drawn per call.
        """
        n = self.n
        eta = np.asarray(eta, dtype=float)
        nu = np.asarray(nu, dtype=float)
        if eta.shape != (n,) or nu.shape != (n,):
            raise ValueError(f"eta and nu must have shape ({n},), got {eta.shape} and {nu.shape}")
        w = self.rng.standard_normal(2 * n)
        w *= self._sigma
        return eta + w[:n], nu + w[n:]

    def __repr__(self) -> str:
        return (
            f"MeasurementNoise(n={self.n}, sigma_eta={self.sigma_eta.tolist()}, "
            f"sigma_nu={self.sigma_nu.tolist()})"
        )
