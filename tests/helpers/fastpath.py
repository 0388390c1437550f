"""Shared test helpers (from test_fastpath.py):
SAME_RTOL, assert_same, planar_case, six_dof_case."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from conftest import MODEL_6DOF, PAPER_MODEL

from marine_pbc.actuation.allocation import Allocator
from marine_pbc.control.closed_loop import ClosedLoop
from marine_pbc.control.ida_pbc import Gains, IdaPbcController
from marine_pbc.guidance.references import Circle, Helix
from marine_pbc.navigation.noise import MeasurementNoise
from marine_pbc.physics.disturbances import (
    BodySine,
    BodyStep,
    DisturbanceSum,
    NedConstant,
    paper_eq54,
)
from marine_pbc.physics.vehicle import Plant, VehicleParams
from marine_pbc.sim import load_vehicle

SAME_RTOL = 1e-10
"""Issue requirement: fast vs clean, per logged series, max |fast − clean| relative to
max |clean| over the run.  The two paths do the same arithmetic in a different order (C
loops vs numpy/BLAS), so they differ by rounding only: measured ≤ 3e-14 over 60 s."""


GAINS_6DOF = Gains.from_diagonals(S11=[-0.3] * 3 + [-1.0] * 3, S22=[-40.0] * 6, S33=[-2.0] * 6,
                                  K_I=[0.5] * 6, K_d=[0.5] * 6)


D_BAR = np.array([100.0, 200.0, 20.0])


D_BAR_6 = np.array([20.0, 10.0, 15.0, 2.0, 2.0, 5.0])


def planar_case(*, mode="continuous", noise=True, limits=None, tau=None, integrator=None,
                mismatch=False, seed=1, d_bar_partial=False):
    veh = load_vehicle(PAPER_MODEL, "planar", thruster_limits=limits, thruster_time_constant=tau,
                       n_integrators=3 if mode == "continuous" else 0, integrator=integrator)
    plant = veh.plant
    if mismatch:  # the controller designed on a model with 20 % more added mass and damping
        p = veh.params
        params = VehicleParams(p.M_RB, 1.2 * p.M_A, 1.2 * p.D_lin, p.D_quad, p.W, p.B, p.r_g, p.r_b)
        plant = Plant(params, veh.joints.dofs)
    ctrl = IdaPbcController(plant, Gains.paper())
    ref = Circle(radius=3.5, period=75.0)
    # eq. (54) plus a NED-fixed force and yaw moment (time-varying in the body frame)
    ned = NedConstant((-10.0, -10.0), start=30.0, torque=2.0)
    dist = DisturbanceSum(paper_eq54().terms + (ned,))
    nz = None
    if noise:
        nz = MeasurementNoise(0.02, np.deg2rad(0.2), 0.01, np.deg2rad(0.1),
                              np.random.default_rng(seed), 3)
    steps = BodyStep(tuple(D_BAR), start=20.0)
    d_bar = functools.partial(DisturbanceSum((steps,)).wrench, eta=None) if d_bar_partial else \
        (lambda t: D_BAR * (t >= 20.0))
    alloc_limits = None
    if limits is not None:
        alloc_limits = np.array(veh.model.actuator_ctrlrange[veh.thruster_ids])
    hook = ClosedLoop(ctrl, ref, Allocator(veh.B, limits=alloc_limits), mode=mode,
                      dt=float(veh.model.opt.timestep),
                      steps_per_sample=4 if mode == "sampled" else 1, noise=nz, d_bar=d_bar)
    eta0 = ref.evaluate(0.0)[0] + np.array([0.2, -0.15, 0.1])
    return veh, hook, dist, eta0


def coupled_params(p: VehicleParams) -> VehicleParams:
    """``p`` with the couplings the bundled 6-DOF model lacks (it has only M_A's sway–yaw pair).

    A full symmetric M_A (``full_added_mass()`` of ``tests/sim/test_open_loop.py``), a non-symmetric
    off-diagonal D_lin (symmetric part still positive definite), B = 1.002 W and a centre
    of buoyancy off the z axis.
    """
    M_A = np.diag([150.0, 264, 500, 12, 25, 114.6])
    for (i, j), value in {(1, 5): 50.0, (0, 4): 15.0, (1, 3): -10.0, (2, 4): 8.0, (0, 2): 20.0,
                          (3, 5): 2.0}.items():
        M_A[i, j] = M_A[j, i] = value
    D_lin = np.array(p.D_lin, dtype=float)
    for (i, j), value in {(0, 1): 20.0, (1, 0): -12.0, (1, 5): 30.0, (5, 1): 18.0, (2, 4): -9.0,
                          (4, 2): 6.0, (0, 5): 5.0, (3, 4): 3.0}.items():
        D_lin[i, j] = value
    params = dataclasses.replace(p, M_A=M_A, D_lin=D_lin, B=1.002 * p.W,
                                 r_b=np.array([0.02, -0.01, -0.08]))
    assert np.min(np.linalg.eigvalsh(params.M_A)) > 0
    assert np.min(np.linalg.eigvalsh(0.5 * (D_lin + D_lin.T))) > 0
    assert np.count_nonzero(M_A - np.diag(np.diag(M_A))) > 2  # more than the sway–yaw pair
    return params


def six_dof_case(*, mode="continuous", noise=True, integrator=None, coupled=False):
    veh = load_vehicle(MODEL_6DOF, "free", thruster_limits=None,
                       n_integrators=6 if mode == "continuous" else 0, integrator=integrator)
    if coupled:
        params = coupled_params(veh.params)
        veh = dataclasses.replace(veh, params=params, plant=Plant(params, veh.plant.dofs))
    ctrl = IdaPbcController(veh.plant, GAINS_6DOF)
    ref = Helix(radius=3.0, period=60.0, depth_rate=0.02, center=(0.0, 0.0, 1.0))
    dist = DisturbanceSum((
        BodyStep(tuple(D_BAR_6), start=20.0),
        BodySine((5.0, 5.0, 5.0, 1.0, 1.0, 1.0), omega=0.7, start=10.0, end=50.0),
        NedConstant((-10.0, 5.0, 3.0), start=30.0, torque=(1.0, -1.0, 0.5)),
    ))
    nz = None
    if noise:
        nz = MeasurementNoise(0.02, np.deg2rad(0.2), 0.01, np.deg2rad(0.1),
                              np.random.default_rng(3), 6)
    hook = ClosedLoop(ctrl, ref, Allocator(veh.B), mode=mode, dt=float(veh.model.opt.timestep),
                      steps_per_sample=5 if mode == "sampled" else 1, noise=nz,
                      d_bar=lambda t: D_BAR_6 * (t >= 20.0))
    # off the helix in every coordinate (roll/pitch transients, restoring moments active)
    eta0 = ref.evaluate(0.0)[0] + np.array([0.5, -0.4, 0.3, 0.15, -0.1, 0.2])
    return veh, hook, dist, eta0


def assert_same(clean, fast):
    """Every logged series of the two records agrees to SAME_RTOL relative to its largest
    value; flags exactly; NaN (PID's energy column) at the same places. Shared by the
    fast-vs-clean tests of the other modules."""
    assert fast.length == clean.length == len(clean.t)
    for name in clean.SERIES:
        a, b = getattr(clean, name), getattr(fast, name)
        if a.dtype == bool:
            np.testing.assert_array_equal(b, a, err_msg=name)
            continue
        np.testing.assert_array_equal(np.isnan(b), np.isnan(a), err_msg=name)
        if np.all(np.isnan(a)):
            continue
        scale = max(float(np.nanmax(np.abs(a))), 1e-300)
        err = float(np.nanmax(np.abs(b - a)))
        assert err <= SAME_RTOL * scale, f"{name}: max |fast − clean| {err:.3e}, scale {scale:.3e}"
