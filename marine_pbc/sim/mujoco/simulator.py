"""The clean (numpy) simulator of the MuJoCo adapter (callbacks: :mod:`.callbacks`).

MuJoCo integrates the rigid body; at every callback call (every RK4 stage)
:meth:`Simulator.callback` lets the control hook set ``ctrl`` and then applies
the water's generalized force *exactly* (docs/added-mass.md).  With ν₆ = E q̇ the
body velocity and f = qfrc_passive − qfrc_bias + qfrc_actuator MuJoCo's rigid
generalized force, it solves

    (M_mj + Eᵀ M_A E) q̈* = f + Eᵀ f_b,
    f_b = −M_A Ė q̇ − C_A(ν)ν − D(ν)ν + buoyancy(η) + τd(t, η)      (body frame)

In a current v_c^n(t) (Fossen 2021, ch. 10; docs/equations.md §9) the water terms use ν_r = ν − ν_c,
ν_c = [Rᵀ v_c^n; 0], and M_A ν̇_r = M_A ν̇ − M_A ν̇_c with
ν̇_c = [−S(ω) v_c + Rᵀ v̇_c^n; 0] known from state and time, so

    f_b = −M_A (Ė q̇ − ν̇_c) − C_A(ν_r)ν_r − D(ν_r)ν_r + buoyancy(η) + τd(t, η);

the rigid-body terms (MuJoCo's) use ν.

and sets ``qfrc_applied = M_mj q̈* − f``, so MuJoCo's own q̈ equals q̈* and it
integrates (M_RB + M_A)ν̇ + (C_RB + C_A)ν + D(ν)ν + G(η) = τ with no
previous-step acceleration anywhere.  (MuJoCo applies the weight; C_RB is in
``qfrc_bias``.)  Exact for Euler and RK4 with no MuJoCo-side damping.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

import mujoco
import numpy as np

from marine_pbc.actuation.faults import FaultSet
from marine_pbc.actuation.thrusters import ThrusterModel
from marine_pbc.control.external import Sample
from marine_pbc.errors import ControllerError, MarinePbcError, SimulationDiverged, SimulationError
from marine_pbc.physics import hydrodynamics as hd
from marine_pbc.physics.joints import E_dot_qdot
from marine_pbc.protocols import ControlHook, CurrentModel, DisturbanceModel
from marine_pbc.record import RunRecord
from marine_pbc.sim.mujoco.callbacks import control_callback, owner
from marine_pbc.sim.mujoco.model import CompiledVehicle
from marine_pbc.sim.mujoco.open_loop import OpenLoop  # noqa: F401  (re-exported)

DIVERGENCE_SPEED = 1e3
"""|q̇| above this [m/s or rad/s] counts as divergence (the vehicle moves at ~1 m/s)."""

DIVERGENCE_COMMAND = 1e6
"""|thruster command| at or above this [N] counts as divergence (the thrusters give ~1e2 N);
the fast path's C code uses the same bound (MPBC_MAX_COMMAND)."""

_BAD_STATE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)
"""MuJoCo warnings raised when it resets a non-finite or huge state or control."""

_WARNING_WHAT = {mujoco.mjtWarning.mjWARN_BADQPOS: "qpos", mujoco.mjtWarning.mjWARN_BADQVEL: "qvel",
                 mujoco.mjtWarning.mjWARN_BADQACC: "qacc", mujoco.mjtWarning.mjWARN_BADCTRL: "ctrl"}
"""What each of the warnings names in a divergence message (as the fast path says)."""


class Simulator:
    """Closed- or open-loop simulation of a compiled vehicle with exact hydrodynamics.

    Parameters
    ----------
    vehicle : from :func:`marine_pbc.sim.mujoco.model.load_vehicle`.
    hook : sets the thruster commands (and ζ̇) at every callback call; ``None`` = zero thrust.
    disturbance : body-frame disturbance τd(t, η) (n,), applied in the hydrodynamics step.
    thrusters : :class:`~marine_pbc.actuation.thrusters.ThrusterModel` turning the hook's
        forces into
        commands and applied forces (curve, limits, dead band, rate limit) at every call;
        ``None``: ideal thrusters, ``ctrl`` = the hook's forces (MuJoCo clamps to ctrlrange).
    current : ocean current (:mod:`marine_pbc.physics.currents`), ``None`` = still water; the record
        then has a ``current`` series.
    faults : thruster faults (:class:`~marine_pbc.actuation.faults.FaultSet`) applied to the
        thrusters'
        forces, its state set at each step's first call before the hook (a fault-aware
        allocator in the hook reads it); ``None``: healthy thrusters.
    """

    def __init__(
        self,
        vehicle: CompiledVehicle,
        hook: ControlHook | None = None,
        disturbance: DisturbanceModel | None = None,
        thrusters: ThrusterModel | None = None,
        current: CurrentModel | None = None,
        faults: FaultSet | None = None,
    ) -> None:
        self.vehicle = vehicle
        self.model = vehicle.model
        self.data = mujoco.MjData(self.model)
        self.hook = hook if hook is not None else OpenLoop(lambda t: np.zeros(vehicle.m))
        if self.hook.n_states != len(vehicle.integrator_ids):
            raise SimulationError(
                f"the control hook has {self.hook.n_states} integrator states but the model was "
                f"compiled with {len(vehicle.integrator_ids)} (load_vehicle(n_integrators=...))"
            )
        self.disturbance = disturbance
        self.current = current
        self.faults = faults
        self.joints = vehicle.joints
        self.n = vehicle.n
        self.dt = float(self.model.opt.timestep)
        grid = getattr(current, "dt", None)  # a Gauss–Markov current lives on the step grid
        if grid is not None and grid != self.dt:
            raise SimulationError(f"the current is discretised on dt = {grid} s but the model "
                                  f"steps dt = {self.dt} s (build it with the model's timestep)")
        p = vehicle.params
        self._M_A = np.array(p.M_A)
        self._dofs = list(self.joints.dofs)
        self._M_mj = np.zeros((self.model.nv, self.model.nv))
        self._thr = vehicle.thruster_ids
        self._int_act = self.model.actuator_actadr[vehicle.integrator_ids].astype(int)
        self._int = vehicle.integrator_ids
        limited = self.model.actuator_ctrllimited[self._thr].astype(bool)
        self._lo = np.where(limited, self.model.actuator_ctrlrange[self._thr, 0], -np.inf)
        self._hi = np.where(limited, self.model.actuator_ctrlrange[self._thr, 1], np.inf)
        # MuJoCo clamps ctrl to these; clamping first makes ctrl (the logged thrust) the
        # force the actuator gets, not an out-of-range request
        self._ctrl_lo, self._ctrl_hi = self._lo, self._hi
        self.thrusters = thrusters
        if thrusters is not None:
            if thrusters.m != vehicle.m:
                raise SimulationError(f"the thruster model has {thrusters.m} thrusters, the "
                                      f"vehicle {vehicle.m}")
            self._lo = thrusters.force_range[:, 0].copy()
            self._hi = thrusters.force_range[:, 1].copy()
        self._commit = True  # False while evaluating the final row (rate-limit state kept)
        self._cmd = np.zeros(vehicle.m)
        self._eta_prev: np.ndarray | None = None
        self._row: int | None = None
        self._steps_done = 0
        self._t0 = 0.0
        self._t_step = 0.0
        self.record: RunRecord | None = None
        self.last_tau_d = np.zeros(self.n)

    # -- state -----------------------------------------------------------------------------
    def reset(self, eta: np.ndarray, nu: np.ndarray, z: np.ndarray | None = None) -> None:
        """Set the pose η, body velocity ν (n-vectors) and controller states z; time 0.

        ``z`` is the controller's ζ: integrated by MuJoCo when the hook has
        integrator states (continuous mode), else handed to ``hook.reset``.
        """
        mujoco.mj_resetData(self.model, self.data)
        self.hook.reset(z)
        if self.thrusters is not None:
            self.thrusters.reset()
        if self.faults is not None:
            self.faults.reset()
        qpos, qvel = self.joints.qpos_qvel(np.asarray(eta, float), np.asarray(nu, float))
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        if z is not None and self.hook.n_states:
            self.data.act[self._int_act] = z
        self._eta_prev = np.array(eta, dtype=float)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Current (η, ν), heading continuous."""
        d = self.data
        eta = self.joints.pose(d.qpos, self._eta_prev)
        nu = (self.joints.E(d.qpos) @ d.qvel)[self._dofs]
        return eta, nu

    @property
    def z(self) -> np.ndarray:
        """Integrator states (the controller's ζ in continuous mode)."""
        return np.array(self.data.act[self._int_act])

    # -- the callback ----------------------------------------------------------------------
    def callback(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """MuJoCo's ``mjcb_control`` for this simulator (called through
        :func:`marine_pbc.sim.mujoco.callbacks.control_callback`): the hook's commands,
        then the exact water force (module docstring)."""
        qpos, qvel = d.qpos, d.qvel
        eta = self.joints.pose(qpos, self._eta_prev)
        E = self.joints.E(qpos)  # (6, nv)
        nu6 = E @ qvel  # (6,) body velocity
        nu = nu6[self._dofs]
        t = d.time
        if self.faults is not None and self._row is not None:
            self.faults.begin_step(self._t_step)  # before the hook (a fault-aware allocator)

        u, zdot = self.hook(t, eta, nu, d.act[self._int_act])
        if not (np.all(np.abs(u) < DIVERGENCE_COMMAND) and np.all(np.isfinite(zdot))):
            raise SimulationDiverged(
                f"simulation diverged at t = {t:.4f} s: controller output "
                f"u = {np.array2string(np.asarray(u), precision=4)} (thruster commands must "
                f"stay below {DIVERGENCE_COMMAND:g} N, ζ̇ finite); "
                f"eta = {np.array2string(eta, precision=4)}, "
                f"nu = {np.array2string(nu, precision=4)}"
            )
        if self.thrusters is not None:  # curve, limits, dead band, rate limit
            cmd, force = self.thrusters.apply(u, first=self._row is not None,
                                              elapsed=t - self._t_step, h=self.dt,
                                              commit=self._commit)
        else:
            cmd = force = u
        if self.faults is not None:  # lost / stuck / efficiency on the applied force
            force = self.faults.apply(force, first=self._row is not None, commit=self._commit)
        d.ctrl[self._thr] = np.minimum(np.maximum(force, self._ctrl_lo), self._ctrl_hi)
        if self._row is not None:
            self._cmd = np.array(cmd, dtype=float)
        if len(self._int):
            d.ctrl[self._int] = zdot
        mujoco.mj_fwdActuation(m, d)  # this call's qfrc_actuator
        mujoco.mj_fullM(m, d, self._M_mj)
        f = d.qfrc_passive - d.qfrc_bias + d.qfrc_actuator  # (nv,) rigid generalized force

        p = self.vehicle.params
        eta6 = self.joints.pose6(eta)
        v_c = None
        if self.current is None:  # still water
            f_b = (
                -self._M_A @ E_dot_qdot(nu6) - (p.C_A(nu6) + p.D(nu6)) @ nu6
                + p.buoyancy_wrench(eta6)
            )  # (6,) body-frame water force
        else:  # relative velocity ν_r = ν − ν_c (Fossen 2021, ch. 10)
            v, vd = self.current.table(np.array([t]), np.array([self._t_step]))
            v_c = v[0]
            R = hd.rotation(eta6[3], eta6[4], eta6[5])
            nu_r = nu6 - hd.current_velocity(R, v_c)
            nu_c_dot = hd.current_acceleration(R, nu6[3:], v_c, vd[0])
            f_b = (
                -self._M_A @ E_dot_qdot(nu6)
                + hd.water_force(self._M_A, p.D_lin, p.D_quad, nu_r, nu_c_dot)
                + p.buoyancy_wrench(eta6)
            )  # −M_A(Ė q̇ − ν̇_c) − C_A(ν_r)ν_r − D(ν_r)ν_r + buoyancy
        tau_d = np.zeros(self.n)
        if self.disturbance is not None:
            tau_d = np.asarray(self.disturbance.wrench(t, eta, self._t_step), dtype=float)
            f_b[self._dofs] += tau_d
        A = self._M_mj + E.T @ self._M_A @ E
        qacc = np.linalg.solve(A, f + E.T @ f_b)
        d.qfrc_applied[:] = self._M_mj @ qacc - f

        if self._row is not None:
            self._write_row(self._row, t, eta, nu, tau_d, v_c)
            self._row = None

    def _write_row(self, k: int, t: float, eta, nu, tau_d, v_c=None) -> None:
        rec = self.record
        assert rec is not None
        rec.t[k] = t
        rec.eta[k] = eta
        rec.nu[k] = nu
        thrust = self.data.ctrl[self._thr]
        rec.thrust[k] = thrust
        rec.command[k] = self._cmd
        rec.saturated[k] = (thrust <= self._lo) | (thrust >= self._hi)
        rec.tau_d[k] = tau_d
        if rec.current is not None and v_c is not None:
            rec.current[k] = v_c[: rec.current.shape[1]]
        self.hook.write_row(rec, k)
        rec.length = max(rec.length, k + 1)

    # -- running ---------------------------------------------------------------------------
    @contextlib.contextmanager
    def session(self, rows: int, meta: dict | None = None) -> Iterator[RunRecord]:
        """Install the callback and a fresh record of ``rows`` rows; use :meth:`step` inside.

        Several simulators' sessions may be open at once (callback calls are
        dispatched per MjData); the callback is removed when the last one closes.
        """
        self.record = RunRecord.allocate(rows, self.n, self.vehicle.m, meta,
                                         current=self.current is not None)
        self._steps_done = 0
        self._t0 = float(self.data.time)
        self._warnings = {w: self.data.warning[w].number for w in _BAD_STATE_WARNINGS}
        with control_callback(self):
            yield self.record

    def step(self) -> None:
        """Advance one time step, recording the state at its start (inside :meth:`session`)."""
        rec = self.record
        k = self._steps_done
        if rec is None or owner(self.data) is not self:
            raise SimulationError("Simulator.step() must be called inside Simulator.session()")
        if k + 1 >= len(rec.t):
            raise SimulationError(f"record full: the session was opened for {len(rec.t)} rows")
        # Step k of the session starts at exactly t0 + k·dt: MuJoCo's accumulated
        # clock drifts by rounding (t[7000] would be 69.9999999999989), which
        # would shift disturbance windows and references by a step.
        self.data.time = self._t0 + k * self.dt
        self._guarded(k, mujoco.mj_step)
        self._eta_prev = rec.eta[k]
        self._steps_done = k + 1
        d = self.data
        reset = self._reset_error(k)
        if reset is not None:
            raise reset
        if not np.all(np.abs(d.qvel) < DIVERGENCE_SPEED):
            eta, nu = self.state()
            raise SimulationDiverged(
                f"simulation diverged at t = {d.time:.4f} s: "
                f"eta = {np.array2string(eta, precision=4)}, "
                f"nu = {np.array2string(nu, precision=4)}"
            )

    def advance(self, steps: int) -> None:
        """:meth:`step` ``steps`` times (the fast path does them in one call into C)."""
        for _ in range(steps):
            self.step()

    def observe_sample(self) -> Sample:
        """The sample due at the current step, measured now (inside :meth:`session`).

        For a hook with an external controller in sampled mode at a sample step (a
        step-wise simulation): the noise of the sample is drawn here and the sample then
        uses it, so what this returns is what the controller is given.
        """
        rec, k = self.record, self._steps_done
        if rec is None or owner(self.data) is not self:
            raise SimulationError("observe_sample() must be called inside session()")
        eta, nu = self.state()
        t, eta_m, nu_m, ref = self.hook.observe(self._t0 + k * self.dt, eta, nu)
        return Sample(t, eta_m.copy(), nu_m.copy(), *(np.array(r) for r in ref), eta, nu)

    def finish(self) -> RunRecord:
        """Record the final state (one more callback via ``mj_forward``); return the record."""
        self.data.time = self._t0 + self._steps_done * self.dt
        self._commit = False
        try:
            self._guarded(self._steps_done, mujoco.mj_forward)
        finally:
            self._commit = True
        assert self.record is not None
        return self.record

    def _reset_error(self, k: int) -> SimulationDiverged | None:
        """The divergence error if MuJoCo reset the state during step ``k``, else None.

        The data then hold MuJoCo's reset state (t = 0): the message reports the step's
        start and its recorded row, worded as the fast path's.
        """
        d, rec = self.data, self.record
        bad = [w for w in _BAD_STATE_WARNINGS if d.warning[w].number > self._warnings[w]]
        if not bad or rec is None:
            return None
        return SimulationDiverged(
            f"simulation diverged at t = {self._t0 + k * self.dt:.4f} s: MuJoCo found a "
            f"non-finite or huge {_WARNING_WHAT[bad[0]]} and reset the state; last "
            f"recorded state at t = {rec.t[k]:.4f} s: "
            f"eta = {np.array2string(rec.eta[k], precision=4)}, "
            f"nu = {np.array2string(rec.nu[k], precision=4)}"
        )

    def _guarded(self, row: int, fn: Callable[[mujoco.MjModel, mujoco.MjData], None]) -> None:
        d = self.data
        self._row = row
        self._t_step = float(d.time)  # windows switch on step boundaries (see DisturbanceSum)
        try:
            self.hook.begin_step(row, d.time)
            fn(self.model, d)
        except Exception as exc:
            # a later RK4 stage of a step in which MuJoCo reset the state fails on the
            # reset data: the reset is the cause
            reset = self._reset_error(row) if getattr(self, "_warnings", None) else None
            if reset is not None:
                raise reset from exc
            self._reraise(exc)
        finally:
            self._row = None

    def _reraise(self, exc: Exception) -> None:
        """Raise ``exc`` (from the callback) as a SimulationError naming the time."""
        t = self.data.time
        if isinstance(exc, (SimulationError, ControllerError)):  # the user's code: as it is
            raise exc
        if isinstance(exc, MarinePbcError):
            raise SimulationError(f"at t = {t:.4f} s: {exc}") from exc
        # any other error raised inside the callback comes out of mj_step
        raise SimulationError(
            f"control callback failed at t = {t:.4f} s: {type(exc).__name__}: {exc}"
        ) from exc

    def run(
        self,
        duration: float,
        *,
        progress: Callable[[float], None] | None = None,
        progress_every: int = 1000,
        meta: dict | None = None,
    ) -> RunRecord:
        """Step for ``duration`` seconds from the current state and return the record.

        Row k of the record holds the state at t = t0 + k·dt (t0 the time at the start,
        0 after :meth:`reset`) and the controller values
        computed there (the first callback call of step k); the last row holds the
        final state.  Raises :class:`SimulationError` (with the simulation time) if
        the callback fails and :class:`SimulationDiverged` if the state blows up.
        """
        steps = int(round(duration / self.dt))
        if steps < 1:
            raise SimulationError(f"duration {duration} s is shorter than one step ({self.dt} s)")
        with self.session(steps + 1, meta):
            for k in range(steps):
                self.step()
                if progress is not None and (k + 1) % progress_every == 0:
                    progress(self.data.time)
            record = self.finish()
        if progress is not None:
            progress(self.data.time)
        return record
