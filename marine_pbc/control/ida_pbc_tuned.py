r"""Default IDA-PBC gains from the design model: one normalized closed loop per axis.

The rule (:func:`tuned_gains`), for axis i with inertia mᵢ = Mᵢᵢ of the design model and a
chosen bandwidth ωᵢ [1/s] (:data:`TRANSLATION_OMEGA` for surge, sway, heave;
:data:`ROTATION_OMEGA` for roll, pitch, yaw)::

    S11ᵢ = −1 / (ωᵢ mᵢ)   K_dᵢ = ωᵢ² mᵢ / 4   S22ᵢ = −2 ωᵢ mᵢ   S33ᵢ = −ωᵢ mᵢ   K_Iᵢ = 1 / (2 mᵢ)

all diagonal, so S + Sᵀ < 0 and K_I, K_d symmetric positive definite hold by construction
(every mᵢ > 0, ωᵢ > 0): conditions (36)–(38) of the paper and those after (40).  It is the
scaling the BlueROV2 scenarios apply by hand (``scenarios/bluerov2_helix.yaml``), written
for any vehicle.

Why these numbers.  The closed loop of Property 1 (41) with d(t) = 0 and
∇H_d = (2 K_d η̃, M⁻¹ p̃, K_I (ζ − α)) is linear in (η̃, p̃, ζ − α) once J(η) is frozen.
Linearised about the reference where J = I (heading and attitude zero; with diagonal M and
gains it then splits per axis), one axis with mass m and scalar gains s11, k_d, s22, s33, k_I
is ẋ = A x, x = (η̃, p̃, ζ − α)::

        [ 2 s11 k_d     1/m        k_I     ]
    A = [ −2 k_d        s22/m      −s33 k_I ]
        [ −2 k_d        s33/m      s33 k_I  ]

In the coordinates (η̃, p̃/m, (ζ − α)/m) (a similarity: the same eigenvalues) it reads

        [ a     1     k   ]      a = 2 s11 k_d,  b = 2 k_d / m,  c = s22 / m,
    Â = [ −b    c     −s k ]      s = s33 / m,    k = k_I m,
        [ −b    s     s k  ]

and expanding det(λI − Â) along its first row gives the characteristic polynomial

    p(λ) = (λ − a)[(λ − c)(λ − s k) + s² k] + b (1 + k) λ − b k (s + c).

The rule makes a = −ω/2, b = ω²/2, c = −2ω, s = −ω and k = 1/2 (the mass cancels from
every coefficient), so

    p(λ) = (λ + ω/2)(λ² + 5ω/2 λ + 3ω²/2) + 3ω²/4 λ + 3ω³/4
         = λ³ + 3ω λ² + 7ω²/2 λ + 3ω³/2
         = (λ + ω)(λ² + 2ω λ + 3ω²/2),

roots λ = −ω and λ = −ω ± jω/√2 (:func:`axis_poles`): every axis settles like a
well-damped third-order loop of bandwidth ω (relative damping of the complex pair
ζ = √(2/3) ≈ 0.82), whatever its mass.  The test ``tests/control/test_ida_pbc_tuned.py``
builds the full 3n linearised loop from these gains and each bundled design model's
diagonal M and checks its eigenvalues against these roots.  Off that point (J ≠ I, or the
open-frame vehicle's sway-yaw coupling M₂₆ = 50 in the full M, which moves its real parts
to −0.99 … −2.4 1/s) the roots move, but Property 2 (Ḣ_d ≤ 0) holds for any gains
meeting the conditions, and the test checks they stay in the left half-plane.

ω = 1 1/s for translations is the baselines' natural frequency
(:data:`marine_pbc.control.pid.DEFAULT_OMEGA_N`: well above the bundled references'
frequencies, ≤ 0.31 rad/s); rotations get 2 1/s, as in the BlueROV2 scenarios (their
inertia is small against the thrusters' moment arms, and a slower yaw loop let a 0.5 N m
step swing the heading by 13°) -- unlike the baselines, yaw is included.

Pure numpy: the plant needs ``n`` and ``M`` (and ``dofs`` when it has them).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from marine_pbc.control.ida_pbc import Gains
from marine_pbc.errors import GainError

TRANSLATION_OMEGA = 1.0
"""Bandwidth ω [1/s] of the tuned loop of surge, sway and heave (roots −ω, −ω ± jω/√2)."""

ROTATION_OMEGA = 2.0
"""Bandwidth ω [1/s] of the tuned loop of roll, pitch and yaw."""

_PLANAR_DOFS = (0, 1, 5)


def axis_omegas(plant: Any) -> np.ndarray:
    """ω of each of the plant's axes: :data:`TRANSLATION_OMEGA` for the DOFs 0-2 (surge,
    sway, heave), :data:`ROTATION_OMEGA` for 3-5 (roll, pitch, yaw).  ``plant.dofs`` names
    them; without it n = 3 is surge, sway, yaw and n = 6 all six."""
    n = int(plant.n)
    dofs = getattr(plant, "dofs", None)
    if dofs is None:
        dofs = _PLANAR_DOFS if n == 3 else tuple(range(n))
    return np.array([ROTATION_OMEGA if d >= 3 else TRANSLATION_OMEGA for d in dofs])


def axis_poles(omega: float) -> np.ndarray:
    """The roots of the linearised per-axis closed loop under the rule (module docstring):
    −ω and −ω ± jω/√2."""
    w = float(omega)
    return np.array([-w, complex(-w, w / np.sqrt(2.0)), complex(-w, -w / np.sqrt(2.0))])


def tuned_gains(plant: Any, **given: Any) -> Gains:
    """The IDA-PBC :class:`Gains` of the rule (module docstring) on the design model
    ``plant`` (mᵢ = Mᵢᵢ); ``given`` (any of S11, S22, S33, K_I, K_d as n×n arrays)
    replaces the tuned matrix of that name.  Raises :class:`GainError` naming a matrix
    that breaks its condition, or ``S11`` when an inertia Mᵢᵢ is not positive."""
    m = np.diag(np.asarray(plant.M, dtype=float)).copy()
    if not np.all(np.isfinite(m)) or np.any(m <= 0):
        raise GainError("S11", f"the design model's inertia diagonal must be positive, got {m}")
    w = axis_omegas(plant)
    mats = {"S11": np.diag(-1.0 / (w * m)), "S22": np.diag(-2.0 * w * m),
            "S33": np.diag(-w * m), "K_I": np.diag(0.5 / m), "K_d": np.diag(0.25 * w**2 * m)}
    unknown = [k for k in given if k not in mats]
    if unknown:
        raise GainError(unknown[0], f"is not an IDA-PBC gain (one of {', '.join(mats)})")
    mats.update({k: np.asarray(v, dtype=float) for k, v in given.items() if v is not None})
    return Gains(**mats)
