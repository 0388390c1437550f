"""The fast path: the whole closed loop in a native ``mjcb_control`` callback.

:class:`FastSimulator` is a drop-in :class:`~marine_pbc.sim.mujoco.simulator.Simulator`
(same ``reset``, ``run``, ``session``/``step``/``finish``, ``state``, ``z``,
``record``, same :class:`~marine_pbc.record.RunRecord`) whose callback is C
code (``_fastpath.c``, built and cached by :mod:`._native`) computing exactly
what the clean path computes in Python: state, the controller, the allocation,
the thruster model, the exact added-mass hydrodynamics and the record row.  ``mj_step`` is looped
in C (``mpbc_run_steps``), so no Python runs per step; Python fills the time
tables (:mod:`._tables`) once per chunk of steps.  The clean path stays the
oracle: tests check both give the same trajectories.

Supported: :class:`~marine_pbc.control.closed_loop.ClosedLoop` (continuous or sampled)
with :class:`~marine_pbc.control.ida_pbc.IdaPbcController` (39)–(40),
:class:`~marine_pbc.control.pid.PidController`, :class:`~marine_pbc.control.pd.PdController`
or :class:`~marine_pbc.control.backstepping.BacksteppingController` (C in ``_controllers.c``)
on a :class:`~marine_pbc.physics.vehicle.Plant`, or a user's controller in Python (sampled
:class:`~marine_pbc.control.external.ExternalController`: Python computes each sample), ``pseudo_inverse`` allocation (ideal or
limited thrusters, first-order thruster dynamics) and ``saturate`` allocation
(box-constrained least squares, up to :data:`SATURATE_MAXM` thrusters), thruster
models (:mod:`marine_pbc.actuation.thrusters`: ideal, T200, tables, dead band, rate limit;
C in ``_thrusters.c`` and ``_allocation.c``), planar and free joints,
RK4 and Euler, :class:`~marine_pbc.navigation.noise.MeasurementNoise`, any reference,
the disturbance types of :mod:`marine_pbc.physics.disturbances` and the currents of
:mod:`marine_pbc.physics.currents` (tabulated on the stage times like the disturbances).
Anything else runs on the clean path: :func:`make_simulator` picks and says why.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
from collections.abc import Callable, Iterator

import numpy as np

from marine_pbc.actuation.allocation import FEASIBLE_RTOL
from marine_pbc.actuation.faults import FaultAwareAllocator, FaultSet
from marine_pbc.actuation.thrusters import ThrusterModel
from marine_pbc.control.external import CommandInput, ExternalController, Sample
from marine_pbc.errors import SimulationError
from marine_pbc.physics.joints import FreeJoints
from marine_pbc.record import RunRecord
from marine_pbc.sim.mujoco.model import CompiledVehicle
from marine_pbc.sim.mujoco.simulator import DIVERGENCE_SPEED, Simulator
from marine_pbc.sim.native import _native
from marine_pbc.sim.native._actuation import faults_from_c, faults_to_c, make_act, make_faults
from marine_pbc.sim.native._controllers import native_controller
from marine_pbc.sim.native._native import FastPathUnavailable
from marine_pbc.sim.native._shared import check_shared
from marine_pbc.sim.native._status import raise_status
from marine_pbc.sim.native._support import _INTEGRATORS, SATURATE_MAXM, unsupported_reason
from marine_pbc.sim.native._windows import TableWindows

__all__ = ["FastSimulator", "FastPathUnavailable", "SATURATE_MAXM", "make_simulator",
           "unsupported_reason"]

TABLE_STEPS = 2000
"""Steps per chunk of time tables (bounds their memory; Python runs once per chunk)."""

_C_SERIES = ("t", "eta", "nu", "eta_ref", "error", "tau_c", "thrust", "zeta", "Hd", "tau_d")
"""Record series the C code writes (``saturated`` is set in Python after each chunk)."""

def make_simulator(vehicle: CompiledVehicle, hook=None, disturbance=None, *,
                   fast: bool | None = None,
                   notify: Callable[[str], None] | None = None,
                   thrusters: ThrusterModel | None = None,
                   current=None, faults: FaultSet | None = None) -> tuple[Simulator, str | None]:
    """A :class:`FastSimulator` if this configuration and machine allow it, else the clean one.

    Returns ``(simulator, reason)``: ``reason`` is ``None`` for the fast path,
    else one line saying why the clean path runs.  ``fast=True`` raises
    :class:`FastPathUnavailable` instead of falling back; ``fast=False`` (or
    the environment variable ``MARINE_PBC_FAST=0`` when ``fast`` is ``None``)
    forces the clean path.  ``notify`` receives the one-line notes of
    :func:`._native.load` (the compile announcement, cache warnings).  ``current``: an
    ocean current (:mod:`marine_pbc.physics.currents`) or ``None`` (still water); ``faults``: the
    thruster faults (:class:`~marine_pbc.actuation.faults.FaultSet`) or ``None``.
    """
    if fast is False:
        return (Simulator(vehicle, hook, disturbance, thrusters, current=current, faults=faults),
                "fast path disabled (fast=False)")
    if fast is None and os.environ.get("MARINE_PBC_FAST", "").strip() == "0":
        return (Simulator(vehicle, hook, disturbance, thrusters, current=current, faults=faults),
                "fast path disabled (MARINE_PBC_FAST=0)")
    reason = unsupported_reason(vehicle, hook, disturbance, thrusters, current, faults)
    native = None
    if reason is None:
        try:
            native = _native.load(notify)
        except FastPathUnavailable as exc:
            reason = str(exc)
    if reason is None:
        return FastSimulator(vehicle, hook, disturbance, thrusters, native=native,
                             current=current, faults=faults), None
    if fast:
        raise FastPathUnavailable(f"fast path unavailable: {reason}")
    return Simulator(vehicle, hook, disturbance, thrusters, current=current, faults=faults), reason


def _fill(arr: ctypes.Array, values) -> None:
    flat = np.ascontiguousarray(values, dtype=float).ravel()
    arr[: flat.size] = flat.tolist()


def _ptr(a: np.ndarray):
    assert a.dtype == np.float64 and a.flags.c_contiguous
    return a.ctypes.data_as(_native._D)


def _quad(ctx, prefix: str, terms: np.ndarray) -> None:
    setattr(ctx, prefix + "n_quad", len(terms))
    for col, name in enumerate(("quad_i", "quad_j", "quad_k")):
        getattr(ctx, prefix + name)[: len(terms)] = [int(v) for v in terms[:, col]]
    getattr(ctx, prefix + "quad_v")[: len(terms)] = [float(v) for v in terms[:, 3]]


class FastSimulator(Simulator):
    """:class:`Simulator` with the closed loop in native code (same results, same API).

    Any number of fast simulations live in one process (each has its own C context; the
    C run entry points install the callback for their own steps only), next to clean ones.
    Sampled mode writes its ζ back to the hook after each session, as the clean
    hook keeps it.  With an :class:`~marine_pbc.control.external.ExternalController` (a
    user's controller, sampled mode) the C code stops at each sample, Python calls the
    controller once with the measured state, and C goes on.
    """

    def __init__(self, vehicle: CompiledVehicle, hook, disturbance=None,
                 thrusters: ThrusterModel | None = None, *,
                 native: _native.Native | None = None, current=None,
                 faults: FaultSet | None = None) -> None:
        super().__init__(vehicle, hook, disturbance, thrusters, current=current, faults=faults)
        reason = unsupported_reason(vehicle, hook, disturbance, thrusters, current, faults)
        if reason is not None:
            raise FastPathUnavailable(f"fast path unavailable: {reason}")
        self._native = native or _native.load()
        check_shared(self._native)
        self._batch_k0 = 0
        self._rk4 = _INTEGRATORS[self.model.opt.integrator]
        self._every = int(hook.steps_per_sample)
        self._external = hook.controller if type(hook.controller) is ExternalController else None
        self._ctx = _native.Ctx()
        self._active = False
        self._steps_done = 0
        self._configure()
        c = self._ctx
        self._windows = TableWindows(c, hook, disturbance, current, self.n, self.dt,
                                     rk4=self._rk4, every=self._every, size=TABLE_STEPS)
        self._obs = {name: np.ctypeslib.as_array(getattr(c, name))
                     for name in ("obs_eta", "obs_nu", "obs_true_eta", "obs_true_nu",
                                  "obs_ref", "ext_cmd")}
        self._lib = self._native.lib
        self.native = self._native
        self._addr = (ctypes.addressof(c), self.model._address, self.data._address)
    def _configure(self) -> None:
        """Copy the constants of the vehicle, controller and allocation into the C context."""
        c, v, hook = self._ctx, self.vehicle, self.hook
        ctrl = hook.controller
        n = self.n
        c.n, c.free_joint, c.m = n, int(self.joints is FreeJoints), v.m
        c.n_int, c.rk4 = len(self._int), int(self._rk4)
        c.sampled, c.every = int(hook.mode == "sampled"), self._every
        c.has_noise = int(hook.noise is not None)
        c.thr_id[: v.m] = [int(i) for i in self._thr]
        c.int_id[: len(self._int)] = [int(i) for i in self._int]
        c.int_act[: len(self._int)] = [int(i) for i in self._int_act]
        c.dofs[:n] = list(self._dofs)
        p = v.params
        _fill(c.M_A, p.M_A)
        _fill(c.D_lin, p.D_lin)
        _quad(c, "", p.D_quad)
        c.buoyancy = p.B
        _fill(c.r_b, p.r_b)
        # the controller's design model (may differ from the vehicle; a Python controller's
        # C row reads none of it)
        q = (v.plant if self._external is not None or ctrl.plant is None else ctrl.plant).params
        _fill(c.c_M6, q.M)
        _fill(c.c_D_lin, q.D_lin)
        _quad(c, "c_", q.D_quad)
        c.c_W, c.c_B = q.W, q.B
        _fill(c.c_r_g, q.r_g)
        _fill(c.c_r_b, q.r_b)
        row = native_controller(ctrl)  # the controller's C id and encoder
        c.ctrl_type = row.c_id
        c.feasible_rtol = FEASIBLE_RTOL
        row.encode(c, ctrl)
        c.period = float(hook.period)
        _fill(c.B_pinv, hook.allocator.B_pinv)
        c.divergence = DIVERGENCE_SPEED
        c.data = self.data._address
        alloc = hook.allocator
        aware = alloc if type(alloc) is FaultAwareAllocator else None
        self._act, self._pinv_tab = make_act(alloc if aware is None else aware.base,
                                             self.thrusters, n, v.m)
        c.act = ctypes.addressof(self._act)
        self._faults_c = None
        if self.faults is not None:
            self._faults_keep = make_faults(self._act, self.faults, aware, n, v.m)
            self._faults_c = self._faults_keep[0]

    def _cover(self, k: int) -> int:
        """Tables covering row ``k`` of this session (:meth:`.TableWindows.cover`)."""
        return self._windows.cover(k, len(self.record.t) - 1)

    def _time0(self) -> float:
        """Start of the session's clock: step k starts at t = time0 + k·dt.

        The time at the session's start, as in the clean :meth:`Simulator.step`
        (0 after a reset; a run continuing from a previous one continues its clock).
        """
        return float(self.data.time)

    # -- running -------------------------------------------------------------------------
    @contextlib.contextmanager
    def session(self, rows: int, meta: dict | None = None) -> Iterator[RunRecord]:
        """A fresh record of ``rows`` rows and the C context ready to step this data."""
        rec = RunRecord.allocate(rows, self.n, self.vehicle.m, meta,
                                 current=self.current is not None)
        self.record, self._steps_done = rec, 0
        c, n, hook = self._ctx, self.n, self.hook
        for name in _C_SERIES:
            setattr(c, "rec_" + name, _ptr(getattr(rec, name)))
        self._act.rec_cmd = _ptr(rec.command)
        if self.thrusters is not None:
            _fill(self._act.rate_state, self.thrusters.state)
        if self.faults is not None:
            faults_to_c(self._faults_c, self.faults)
        c.rec_cur = None if rec.current is None else _ptr(rec.current)
        c.n_cur = 0 if rec.current is None else rec.current.shape[1]
        c.rec_rows, c.row, c.stage, c.status, c.calls, c.written = rows, 0, 0, 0, 0, 0
        c.time0, c.h = self._time0(), self.dt
        self._windows.start(c.time0)
        c.ext_ready, c.ext_due, c.obs_row = 0, 0, -1
        prev = self._eta_prev if self._eta_prev is not None else self.joints.pose(self.data.qpos)
        _fill(c.eta_prev, prev)
        _fill(c.noise_eta, np.zeros(n))
        _fill(c.noise_nu, np.zeros(n))
        if hook.mode == "sampled":
            _fill(c.zeta, hook.zeta)
            c.have_u = 0
        self._active = True
        try:
            yield rec
        finally:
            self._active = False
            self.data.qfrc_applied[:] = 0.0
            self._eta_prev = np.array(c.eta_prev[:n])
            if self.thrusters is not None:  # the clean model keeps its rate-limit state
                self.thrusters.state[:] = self._act.rate_state[: self.vehicle.m]
            if self.faults is not None:  # and its fault state
                faults_from_c(self._faults_c, self.faults)
            if hook.mode == "sampled" and c.have_u and self._external is None:
                hook.restore_sample_hold(c.zeta[:n], c.held_zeta[:n], c.tau_held[:n],
                                         c.u_held[: self.vehicle.m])

    def _check_active(self) -> None:
        if self.record is None or not self._active:
            raise SimulationError(
                "FastSimulator.step() must be called inside FastSimulator.session()")

    def _advance(self, steps: int) -> None:
        """``steps`` steps; at each sample of a Python controller, its command."""
        self._check_active()
        rec, k0 = self.record, self._steps_done
        if k0 + steps >= len(rec.t):
            raise SimulationError(f"record full: the session was opened for {len(rec.t)} rows")
        c, lib, (ctx, m, d) = self._ctx, self._lib, self._addr
        k, end = k0, k0 + steps
        try:
            while k < end and not c.status:
                stop = min(end, self._cover(k))
                done = lib.mpbc_run_steps(ctx, m, d, stop - k)
                if done < 0:
                    raise SimulationError("fast path failed: the C context does not serve this "
                                          "simulation's data (an internal error)")
                k += done
                if c.ext_due:
                    self._command(self._external)
                elif done < stop - k + done and not c.status:
                    raise SimulationError("fast path failed: the run stopped early without a "
                                          "reason (an internal error)")
        finally:
            self._steps_done = k
        self._after(k0)

    def _command(self, ext: ExternalController) -> None:
        """The command of the sample C stopped at (``obs_*``), from the Python controller."""
        c, o, n = self._ctx, self._obs, self.n
        ref = o["obs_ref"]
        if type(ext.user) is CommandInput:  # a step-wise command, checked when it was given
            cmd = ext.user.command
            o["ext_cmd"][: cmd.size] = cmd
            c.ext_Hd = ext.held_energy
            c.ext_ready, c.ext_due = 1, 0
            return
        cmd = ext.sample(c.obs_t, o["obs_eta"][:n].copy(), o["obs_nu"][:n].copy(),
                         ref[:n].copy(), ref[n : 2 * n].copy(), ref[2 * n : 3 * n].copy())
        o["ext_cmd"][: cmd.size] = cmd
        c.ext_Hd = ext.held_energy
        c.ext_ready, c.ext_due = 1, 0

    @staticmethod
    def advance_many(sims: list[FastSimulator], steps: int) -> None:
        """:meth:`advance` ``steps`` steps of several simulations in one call into C.

        Each must be in a session, driven by an external controller at a sample whose
        observation was taken (:meth:`observe_sample`) and whose window of tables covers
        the period (true when ``steps`` is the control period); the command of each comes
        from its controller first (in Python, one call each), then C steps them all.
        """
        k = len(sims)
        ctx, mod, dat = (ctypes.c_void_p * k)(), (ctypes.c_void_p * k)(), (ctypes.c_void_p * k)()
        done = (ctypes.c_long * k)()
        for i, sim in enumerate(sims):
            ctx[i], mod[i], dat[i] = sim.batch_ready(steps)
        sims[0].native.lib.mpbc_run_batch(k, ctx, mod, dat, steps, done)
        for sim, d in zip(sims, done, strict=True):
            sim.batch_done(int(d))

    def batch_ready(self, steps: int) -> tuple[int, int, int]:
        """:meth:`advance_many`: the command of this sample, the C addresses to step."""
        self._check_active()
        k0 = self._steps_done
        if self._external is None or k0 % self._every or self._cover(k0) < k0 + steps:
            raise SimulationError("advance_many: every simulation must be at a sample of an "
                                  "external controller with its period in one window")
        self._command(self._external)
        self._batch_k0 = k0
        return self._addr

    def batch_done(self, done: int) -> None:
        """:meth:`advance_many`: ``done`` steps were taken in C (errors raised here)."""
        k0 = self._batch_k0
        self._steps_done = k0 + max(done, 0)
        self._after(k0)

    def step(self) -> None:
        """Advance one time step, recording the state at its start (inside :meth:`session`)."""
        self._advance(1)

    def advance(self, steps: int) -> None:
        """``steps`` time steps in C (a Python controller called at its samples)."""
        self._advance(steps)

    def finish(self) -> RunRecord:
        """Record the final state (one more callback call via ``mj_forward``); return the record."""
        self._check_active()
        k = self._steps_done
        self._cover(k)
        self._ctx.row = k
        if self._external is not None and self._sample_needed():
            self._observe()
            self._command(self._external)
        self._lib.mpbc_finish(*self._addr)
        self._after(k)
        assert self.record is not None
        return self.record

    # -- step-wise use (a command given from outside at each sample) ---------------------------
    def observe_sample(self) -> Sample:
        """The sample due at the current step, measured now (as :meth:`Simulator.observe_sample`;
        the same C expressions as the sample the run then takes)."""
        self._check_active()
        c, o, n = self._ctx, self._obs, self.n
        if not (c.obs_row == self._steps_done and c.row == c.obs_row):  # C did not yet
            c.row = self._steps_done
            self._observe()
        c.ext_ready = 0
        ref = o["obs_ref"]
        return Sample(c.obs_t, o["obs_eta"][:n].copy(), o["obs_nu"][:n].copy(),
                      ref[:n].copy(), ref[n : 2 * n].copy(), ref[2 * n : 3 * n].copy(),
                      o["obs_true_eta"][:n].copy(), o["obs_true_nu"][:n].copy())

    def _sample_needed(self) -> bool:
        c = self._ctx
        return (c.row % self._every == 0) and not (c.ext_ready and c.obs_row == c.row)

    def _observe(self) -> None:
        """The sample at the current row measured into ``obs_*`` (tables covering it)."""
        self._cover(self._ctx.row)
        self._lib.mpbc_observe(*self._addr)
        if self._ctx.status:
            self._after(self._steps_done)

    def _after(self, k0: int) -> None:
        """Saturation flags of the new rows, record length, and any error the C code reported."""
        rec, c = self.record, self._ctx
        rec.length = max(rec.length, int(c.written))
        thrust = rec.thrust[k0 : rec.length]
        rec.saturated[k0 : rec.length] = (thrust <= self._lo) | (thrust >= self._hi)
        if c.status:
            self._raise(int(c.status), float(c.status_t), float(c.status_val))

    def _raise(self, code: int, t: float, val: float) -> None:
        """Raise the error the C code reported (:func:`._status.raise_status`)."""
        self._eta_prev = np.array(self._ctx.eta_prev[: self.n])
        raise_status(self._ctx, code, t, val, m=self.vehicle.m, record=self.record,
                     state=self.state, time=float(self.data.time), controller=self.hook.controller)

    def run(self, duration: float, *, progress: Callable[[float], None] | None = None,
            progress_every: int = 1000, meta: dict | None = None) -> RunRecord:
        """As :meth:`Simulator.run`; ``progress`` is called every ``progress_every`` steps."""
        steps = int(round(duration / self.dt))
        if steps < 1:
            raise SimulationError(f"duration {duration} s is shorter than one step ({self.dt} s)")
        every = max(1, int(progress_every))
        with self.session(steps + 1, meta):
            k = 0
            while k < steps:
                chunk = min(TABLE_STEPS, steps - k, every - k % every)
                self._advance(chunk)
                k += chunk
                if progress is not None and k % every == 0:
                    progress(self.data.time)
            record = self.finish()
        if progress is not None:
            progress(self.data.time)
        return record
