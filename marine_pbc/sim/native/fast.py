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
:class:`~marine_pbc.control.pid.PidController` or
:class:`~marine_pbc.control.backstepping.BacksteppingController` (C in ``_controllers.c``) on a
:class:`~marine_pbc.physics.vehicle.Plant`, ``pseudo_inverse`` allocation (ideal or
limited thrusters, first-order thruster dynamics) and ``saturate`` allocation
(box-constrained least squares, up to :data:`SATURATE_MAXM` thrusters), thruster
models (:mod:`marine_pbc.actuation.thrusters`: ideal, T200, tables, dead band, rate limit;
C in ``_thrusters.c`` and ``_allocation.c``), planar and free joints,
RK4 and Euler, :class:`~marine_pbc.navigation.noise.MeasurementNoise`, any reference,
the disturbance types of :mod:`marine_pbc.physics.disturbances` and the currents of
:mod:`marine_pbc.physics.currents` (tabulated on the stage times like the disturbances).
Anything else runs
on the clean path: :func:`make_simulator` picks and says why.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
from collections.abc import Callable, Iterator

import mujoco
import numpy as np

from marine_pbc.actuation.allocation import FEASIBLE_RTOL
from marine_pbc.actuation.faults import FaultAwareAllocator, FaultSet
from marine_pbc.actuation.thrusters import ThrusterModel
from marine_pbc.control.external import ExternalController
from marine_pbc.errors import SimulationDiverged, SimulationError, SingularityError
from marine_pbc.physics.joints import FreeJoints
from marine_pbc.record import RunRecord
from marine_pbc.sim.mujoco.model import CompiledVehicle
from marine_pbc.sim.mujoco.simulator import DIVERGENCE_COMMAND, DIVERGENCE_SPEED, Simulator
from marine_pbc.sim.native import _native, _tables
from marine_pbc.sim.native._actuation import faults_from_c, faults_to_c, make_act, make_faults
from marine_pbc.sim.native._controllers import native_controller
from marine_pbc.sim.native._native import FastPathUnavailable
from marine_pbc.sim.native._support import _INTEGRATORS, SATURATE_MAXM, unsupported_reason

__all__ = ["FastSimulator", "FastPathUnavailable", "SATURATE_MAXM", "make_simulator",
           "unsupported_reason"]

TABLE_STEPS = 2000
"""Steps per chunk of time tables (bounds their memory; Python runs once per chunk)."""

_W = mujoco.mjtWarning
_MJ_WARNING_STATE = {int(_W.mjWARN_BADQPOS): "qpos", int(_W.mjWARN_BADQVEL): "qvel",
                     int(_W.mjWARN_BADQACC): "qacc", int(_W.mjWARN_BADCTRL): "ctrl"}
"""MuJoCo's warning (the C code reports which) -> the state it found bad and reset."""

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


_SHARED: dict[str, bool] = {}
"""Library path -> whether it uses the same libmujoco as the Python bindings."""


def _check_shared(native: _native.Native) -> None:
    """:class:`FastPathUnavailable` unless the library steps with the bindings' libmujoco
    (the same ``mjcb_control``): it steps the bindings' ``MjData`` itself.  Once per library."""
    key = str(native.path)
    if key not in _SHARED:
        from marine_pbc.sim.mujoco.callbacks import callback_lifted

        with callback_lifted():  # whatever is installed is put back
            mujoco.set_mjcb_control(native.callback)
            try:
                _SHARED[key] = native.installed() == native.callback_address
            finally:
                mujoco.set_mjcb_control(None)
    if not _SHARED[key]:
        raise FastPathUnavailable("the fast-path library does not share MuJoCo's mjcb_control "
                                  "(a different libmujoco is loaded)")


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
        _check_shared(self._native)
        self._terms = _tables.disturbance_terms(disturbance, self.n)
        self._d_bar_terms = _tables.time_only_terms(hook.d_bar) if hook.d_bar is not None else None
        self._rk4 = _INTEGRATORS[self.model.opt.integrator]
        self._every = int(hook.steps_per_sample)
        self._external = hook.controller if type(hook.controller) is ExternalController else None
        self._window = (0, 0, -1)  # tables cover rows [k0, k0 + rows) of a window of `steps`
        self._ctx = _native.Ctx()
        self._active = False
        self._steps_done = 0
        self._configure()
        n, S = self.n, TABLE_STEPS
        entries = (3 if self._rk4 else 1) * S
        self._tab = {
            "t": np.zeros(entries), "ref": np.zeros((entries, 3, n)),
            "body": np.zeros((entries, n)),
            "ned": np.zeros((entries, 6)), "noise": np.zeros((S + 1, 2 * n)),
            "dbar": np.zeros((S + 1, n)), "cur": np.zeros((entries, 6)),
        }
        c = self._ctx
        c.tab_t, c.tab_ref = _ptr(self._tab["t"]), _ptr(self._tab["ref"])
        c.tab_body, c.tab_ned = _ptr(self._tab["body"]), _ptr(self._tab["ned"])
        c.tab_noise, c.tab_dbar = _ptr(self._tab["noise"]), _ptr(self._tab["dbar"])
        c.has_current, c.tab_cur = int(current is not None), _ptr(self._tab["cur"])
        self._obs = {name: np.ctypeslib.as_array(getattr(c, name))
                     for name in ("obs_eta", "obs_nu", "obs_true_eta", "obs_true_nu",
                                  "obs_ref", "ext_cmd")}
        self._lib = self._native.lib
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

    # -- tables --------------------------------------------------------------------------
    def _tables_for(self, k0: int, steps: int, rows: int) -> None:
        """Tables for ``steps`` steps from row ``k0`` (or its final row if 0) and ``rows`` rows."""
        tab, c, hook = self._tab, self._ctx, self.hook
        times = _tables.stage_times(self._ctx.time0, self.dt, k0, steps, self._rk4)
        L = len(times)
        tab["t"][:L] = times
        _tables.reference_table(hook.reference, times, tab["ref"][:L])
        t_window = _tables.window_times(times, self._rk4 and steps > 0)
        _tables.disturbance_tables(self._terms, times, tab["body"][:L], tab["ned"][:L], t_window)
        if self.current is not None:
            _tables.current_table(self.current, times, t_window, tab["cur"][:L])
        row_t = times[:: 3 if self._rk4 and steps else 1][:rows]
        _tables.d_bar_table(hook.d_bar, row_t, tab["dbar"][:rows], self._d_bar_terms)
        due = np.ones(rows, dtype=bool)
        if hook.mode == "sampled":
            due = (np.arange(k0, k0 + rows) % self._every) == 0
        _tables.noise_table(hook.noise, due, tab["noise"][:rows])
        c.tab_len, c.tab_row0, c.tab_rows = L, k0, rows
        self._window = (k0, rows, steps)

    def _cover(self, k: int) -> int:
        """Tables covering row ``k``; returns the end of the rows they cover.

        Windows follow each other (the next starts where the last ended, so every row's
        noise is drawn once, in order, however the steps are grouped); their length is a
        multiple of the control period, so a sample and its period share one window.  The
        session's final row gets a window of its own (its stage time only).
        """
        k0, rows, _ = self._window
        if k0 <= k < k0 + rows:
            return k0 + rows
        last = len(self.record.t) - 1  # the final row
        if k > last:
            raise SimulationError(f"record full: the session was opened for {last + 1} rows")
        if k == last:
            self._tables_for(k, 0, 1)
            return k + 1
        every = self._every
        size = max(every, TABLE_STEPS // every * every)
        steps = min(size, last - k)
        self._tables_for(k, steps, steps)
        return k + steps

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
        c.tab_rows, self._window = 0, (0, 0, -1)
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
        cmd = ext.sample(c.obs_t, o["obs_eta"][:n].copy(), o["obs_nu"][:n].copy(),
                         ref[:n].copy(), ref[n : 2 * n].copy(), ref[2 * n : 3 * n].copy())
        o["ext_cmd"][: cmd.size] = cmd
        c.ext_Hd = ext.held_energy
        c.ext_ready, c.ext_due = 1, 0

    def step(self) -> None:
        """Advance one time step, recording the state at its start (inside :meth:`session`)."""
        self._advance(1)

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
        """Raise the error the C code reported, worded as the clean path's (time and state)."""
        self._eta_prev = np.array(self._ctx.eta_prev[: self.n])
        c, n = self._ctx, self.n
        at = (f"eta = {np.array2string(np.array(c.status_eta[:n]), precision=4)}, "
              f"nu = {np.array2string(np.array(c.status_nu[:n]), precision=4)}")
        if code == _native.Status.DIVERGED:
            eta, nu = self.state()
            raise SimulationDiverged(
                f"simulation diverged at t = {self.data.time:.4f} s: "
                f"eta = {np.array2string(eta, precision=4)}, "
                f"nu = {np.array2string(nu, precision=4)}"
            )
        if code == _native.Status.MJRESET:  # MuJoCo reset the data: the last row is the last state
            what = _MJ_WARNING_STATE.get(int(val), "state")
            raise SimulationDiverged(f"simulation diverged at t = {t:.4f} s: MuJoCo found a "
                                     f"non-finite or huge {what} and reset the state; "
                                     f"{self._last_recorded()}")
        if code == _native.Status.COMMAND:
            u = np.array(c.status_u[: self.vehicle.m])
            raise SimulationDiverged(f"simulation diverged at t = {t:.4f} s: controller output "
                                     f"u = {np.array2string(u, precision=4)} (thruster commands "
                                     f"must stay below {DIVERGENCE_COMMAND:g} N, ζ̇ finite); {at}")
        if code == _native.Status.CHOLESKY:
            raise SimulationDiverged(f"simulation diverged at t = {t:.4f} s: the mass matrix "
                                     f"M_mj + Eᵀ M_A E is not positive definite; {at}")
        if code == _native.Status.SINGULAR:  # the controller's own message for the measured pitch
            try:
                self.hook.controller.check_singularity(np.array([0, 0, 0, 0, val, 0], dtype=float))
            except SingularityError as exc:
                raise SimulationError(f"at t = {t:.4f} s: {exc}") from exc
        if code == _native.Status.NONFINITE:
            raise SimulationError(f"at t = {t:.4f} s: tau has non-finite entries; {at}")
        if code == _native.Status.NOSAMPLE:
            raise SimulationError(f"control callback failed at t = {t:.4f} s: RuntimeError: "
                                  "sampled controller called before its first sample")
        what = _native.STATUS.get(code, code)
        raise SimulationError(f"fast path failed at t = {t:.4f} s: {what} ({val!r}), an internal "
                              "error of the fast path (MARINE_PBC_FAST=0 runs the clean path); "
                              f"{self._last_recorded()}")

    def _last_recorded(self) -> str:
        """The state in the last written record row, for messages."""
        rec = self.record
        if rec is None or rec.length == 0:
            return "no state recorded yet"
        k = rec.length - 1
        return (f"last recorded state at t = {rec.t[k]:.4f} s: "
                f"eta = {np.array2string(rec.eta[k], precision=4)}, "
                f"nu = {np.array2string(rec.nu[k], precision=4)}")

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
