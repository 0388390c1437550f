"""Shared test helpers (from test_controller.py):
PaperPlant3, Reference, TestPlant6, random_state."""

from __future__ import annotations

import numpy as np

PAPER_M = np.array([[290.0, 0.0, 0.0], [0.0, 404.0, 50.0], [0.0, 50.0, 132.0]])


class PaperPlant3:
    """The paper's 3-DOF case-study plant (section 5), typed directly."""

    n = 3
    M = PAPER_M

    def C(self, nu):
        u, v, r = nu
        return np.array(
            [
                [0.0, 0.0, -404.0 * v - 50.0 * r],
                [0.0, 0.0, 290.0 * u],
                [404.0 * v + 50.0 * r, -290.0 * u, 0.0],
            ]
        )

    def D(self, nu):
        u, v, r = nu
        # printed so in the paper: surge uses |v|, sway uses |u|
        return np.diag([95.0 + 268.0 * abs(v), 613.0 + 164.0 * abs(u), 105.0])

    def V(self, eta):
        return 0.0

    def grad_V(self, eta):
        return np.zeros(3)

    def G(self, eta):
        return np.zeros(3)


def _S(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class TestPlant6:
    """A 6-DOF plant: SPD M with couplings, Fossen-form skew C(ν), D(ν) > 0, and the
    restoring potential (16) of a neutrally buoyant vehicle, G typed from Fossen (4.6)."""

    __test__ = False  # not a pytest class
    n = 6

    def __init__(self, seed=0):
        rng = np.random.default_rng(seed)
        A = rng.normal(size=(6, 6))
        self.M = np.diag([200.0, 250.0, 300.0, 30.0, 40.0, 50.0]) + 5.0 * (A @ A.T)
        B = rng.normal(size=(6, 6))
        self.D_L = np.diag([60.0, 80.0, 90.0, 20.0, 25.0, 30.0]) + 2.0 * (B @ B.T)
        self.D_Q = np.array([100.0, 150.0, 160.0, 10.0, 12.0, 15.0])
        self.W = 1400.0  # weight = buoyancy [N]
        self.r_b = np.array([0.02, -0.03, -0.12])  # centre of buoyancy rel. to CG [m]

    def C(self, nu):
        M = self.M
        a = M[:3, :3] @ nu[:3] + M[:3, 3:] @ nu[3:]
        b = M[3:, :3] @ nu[:3] + M[3:, 3:] @ nu[3:]
        out = np.zeros((6, 6))
        out[:3, 3:] = -_S(a)
        out[3:, :3] = -_S(a)
        out[3:, 3:] = -_S(b)
        return out

    def D(self, nu):
        return self.D_L + np.diag(self.D_Q * np.abs(nu))

    def V(self, eta):
        """(16): V = −W sθ X_B + W cθ sφ Y_B + W cθ cφ Z_B."""
        X, Y, Z = self.r_b
        phi, theta = eta[3], eta[4]
        W = self.W
        return (
            -W * np.sin(theta) * X
            + W * np.cos(theta) * np.sin(phi) * Y
            + W * np.cos(theta) * np.cos(phi) * Z
        )

    def grad_V(self, eta):
        X, Y, Z = self.r_b
        phi, theta = eta[3], eta[4]
        W = self.W
        cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
        out = np.zeros(6)
        out[3] = W * ct * cf * Y - W * ct * sf * Z
        out[4] = -W * ct * X - W * st * sf * Y - W * st * cf * Z
        return out

    def G(self, eta):
        """Fossen (2011) eq. 4.6 with W = B, r_g = 0, r_b = (x_b, y_b, z_b)."""
        xb, yb, zb = self.r_b
        B = self.W
        phi, theta = eta[3], eta[4]
        cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
        return np.array(
            [
                0.0,
                0.0,
                0.0,
                yb * B * ct * cf - zb * B * ct * sf,
                -zb * B * st - xb * B * ct * cf,
                xb * B * ct * sf + yb * B * st,
            ]
        )


class Reference:
    """Smooth reference η*(t) = c0 + c1 t + a sin(ω t + φ0), complex-safe, exact derivatives."""

    def __init__(self, rng, n):
        self.c0 = rng.uniform(-2, 2, n)
        self.c1 = rng.uniform(-0.5, 0.5, n)
        self.a = rng.uniform(-1, 1, n)
        self.w = rng.uniform(0.05, 1.0, n)
        self.ph = rng.uniform(0, 2 * np.pi, n)
        if n == 6:
            self.c0[4] *= 0.2  # keep θ* moderate (not needed by the maths)
            self.a[4] *= 0.3

    def __call__(self, t):
        s = np.sin(self.w * t + self.ph)
        c = np.cos(self.w * t + self.ph)
        return (
            self.c0 + self.c1 * t + self.a * s,
            self.c1 + self.a * self.w * c,
            -self.a * self.w**2 * s,
        )


def random_state(rng, n):
    if n == 3:
        eta = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-10, 10)])  # unwrapped ψ
    else:
        eta = np.array(
            [
                *rng.uniform(-5, 5, 3),
                rng.uniform(-1, 1),
                rng.uniform(-1.2, 1.2),
                rng.uniform(-10, 10),
            ]
        )
    return eta, rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
