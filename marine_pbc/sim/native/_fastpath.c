/*
 * Fast path of the marine_pbc closed loop: a native mjcb_control callback (this file: the
 * state, the callback, the run/finish entry points and the per-stage test entry points;
 * the other stages are in the files listed in _internal.h).
 *
 * It computes, at every MuJoCo callback call (every RK4 stage), exactly what
 * the clean path computes in Python (marine_pbc/sim/mujoco/simulator.py
 * Simulator.callback with marine_pbc/control/closed_loop.py ClosedLoop and the controller):
 *
 *   1. the state: η from qpos (planar: directly; free: quaternion -> ZYX Euler,
 *      φ and ψ unwrapped next to the previous step's pose), ν = E q̇;
 *   2. the controller on the measured state (held measurement-noise offsets), through the
 *      controller table (_controllers.c): IDA-PBC (39)-(40) (_ida_pbc.c), PID or
 *      backstepping; u = B⁺ τc, or the saturate allocation (_allocation.c), fault-aware
 *      (_faults.c); the controller's after-allocation hook (PID anti-windup);
 *   3. ctrl (thrusters: u, or the thruster model's applied force (_thrusters.c); ζ̇ for
 *      the integrator actuators), mj_fwdActuation;
 *   4. the exact added-mass method (docs/added-mass.md):
 *        (M_mj + Eᵀ M_A E) q̈ = f + Eᵀ (f_b + τd),  f = qfrc_passive − qfrc_bias + qfrc_actuator,
 *        f_b = −M_A (Ė q̇ − ν̇_c) − C_A(ν_r)ν_r − D(ν_r)ν_r + buoyancy (water_force,
 *      _hydrodynamics.c; in a current (Fossen 2021, ch. 10) ν_r = ν − [Rᵀ v_c^n; 0] and
 *      ν̇_c = [−ω × Rᵀ v_c^n + Rᵀ v̇_c^n; 0], v_c^n and v̇_c^n from a table; in still water
 *      ν_r = ν, ν̇_c = 0),
 *        qfrc_applied = M_mj q̈ − f;
 *   5. at the first call of a step, the record row (thrust = ctrl, and the commands).
 *
 * Everything that depends on time only (η*, η̇*, η̈*, the time-only and the
 * NED-fixed disturbance terms, d̄ for α in H_d, the measurement-noise draws)
 * comes from tables that Python fills per chunk on the exact stage times
 * MuJoCo uses (step k starts at t = time0 + k h, set before each mj_step as
 * the clean path does; RK4 stages at t + h/2 and t + h); every call checks
 * d->time against its table entry.
 *
 * Matrices are row-major; n×n matrices are stored compactly (stride n).
 * Compiled at run time by marine_pbc/sim/native/_build.py (every .c of this directory in one
 * compiler invocation); the structures are declared in _mpbc.h and their ctypes mirrors in
 * _native.py are checked field by field (mpbc_layout, _layout.c).
 */
#include "_internal.h"

/* mpbc_ctx: MPBC_CTX_FIELDS in _mpbc.h */

/* The context of the simulation this thread is stepping (set by the run entry points). */
static _Thread_local mpbc_ctx *G = 0;

/* mjcb_control is MuJoCo's process-global callback: the run entry points install
 * mpbc_callback for their own steps and put back what was there (SAVED) when the last
 * running one returns; ACTIVE counts them over threads (LOCK: a spin lock, the critical
 * sections are a few loads and stores). */
static volatile char LOCK = 0;
static long ACTIVE = 0;
static mjfGeneric SAVED = 0;

static void lock(void) { while (__atomic_test_and_set(&LOCK, __ATOMIC_ACQUIRE)) {} }
static void unlock(void) { __atomic_clear(&LOCK, __ATOMIC_RELEASE); }

/* Make c this thread's context and mpbc_callback MuJoCo's; returns the previous context. */
static mpbc_ctx *enter(mpbc_ctx *c) {
  mpbc_ctx *prev = G;
  G = c;
  lock();
  if (ACTIVE++ == 0) {
    SAVED = mjcb_control;
    mjcb_control = mpbc_callback;
  }
  unlock();
  return prev;
}

static void leave(mpbc_ctx *prev) {
  lock();
  if (--ACTIVE == 0) {
    mjcb_control = SAVED;
    SAVED = 0;
  }
  unlock();
  G = prev;
}
static const int RK4_OFS[4] = {MPBC_RK4_ENTRY_0, MPBC_RK4_ENTRY_1, MPBC_RK4_ENTRY_2,
                               MPBC_RK4_ENTRY_3}; /* stage times t, t + h/2, t + h/2, t + h */
#define RK4_STRIDE MPBC_RK4_STRIDE                /* table entries per RK4 step */

/* ------------------------------------------------------------------ state */

/* Python's float % (sign of the divisor), as in joints.wrap_near. */
static double pymod(double a, double b) {
  double r = fmod(a, b);
  if (r != 0.0) {
    if ((b < 0) != (r < 0)) r += b;
  } else {
    r = copysign(0.0, b);
  }
  return r;
}

static double wrap_near(double angle, double near) {
  return near + pymod(angle - near + MPBC_PI, 2.0 * MPBC_PI) - MPBC_PI;
}

/* η (n), ν₆ = E q̇ (6), E (6×nv) and R = body -> world rotation (3×3). */
static void state_of(const mpbc_ctx *c, const mjData *d, double *eta, double *nu6, double *E,
                     double *R) {
  const double *q = d->qpos, *qd = d->qvel;
  memset(nu6, 0, sizeof(double) * 6);
  if (!c->free_joint) { /* planar: E = P_planarᵀ Rz(ψ)ᵀ */
    double cs = cos(q[2]), sn = sin(q[2]);
    eta[0] = q[0]; eta[1] = q[1]; eta[2] = q[2];
    memset(E, 0, sizeof(double) * 18);
    E[0] = cs; E[1] = sn; E[3] = -sn; E[4] = cs; E[5 * 3 + 2] = 1.0;
    double Rp[9] = {cs, -sn, 0.0, sn, cs, 0.0, 0.0, 0.0, 1.0};
    memcpy(R, Rp, sizeof Rp);
    nu6[0] = cs * qd[0] + sn * qd[1];
    nu6[1] = -sn * qd[0] + cs * qd[1];
    nu6[5] = qd[2];
    return;
  }
  double w = q[3], x = q[4], y = q[5], z = q[6];
  R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - w * z);     R[2] = 2 * (x * z + w * y);
  R[3] = 2 * (x * y + w * z);     R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - w * x);
  R[6] = 2 * (x * z - w * y);     R[7] = 2 * (y * z + w * x);     R[8] = 1 - 2 * (x * x + y * y);
  memset(E, 0, sizeof(double) * 36); /* E = blockdiag(Rᵀ, I) */
  for (int i = 0; i < 3; i++) {
    for (int k = 0; k < 3; k++) E[i * 6 + k] = R[k * 3 + i];
    E[(i + 3) * 6 + i + 3] = 1.0;
  }
  for (int i = 0; i < 3; i++) {
    nu6[i] = R[i] * qd[0] + R[3 + i] * qd[1] + R[6 + i] * qd[2]; /* Rᵀ v_world */
    nu6[3 + i] = qd[3 + i];                                      /* body angular velocity */
  }
  /* ZYX Euler angles (Fossen 2.68), φ and ψ continuous next to the previous pose */
  double s = 2.0 * (w * y - x * z);
  if (s > 1.0) s = 1.0;
  if (s < -1.0) s = -1.0;
  eta[0] = q[0]; eta[1] = q[1]; eta[2] = q[2];
  eta[3] = wrap_near(atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)), c->eta_prev[3]);
  eta[4] = asin(s);
  eta[5] = wrap_near(atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)), c->eta_prev[5]);
}

static void fail(mpbc_ctx *c, int code, double t, double val) {
  if (!c->status) {
    c->status = code;
    c->status_t = t;
    c->status_val = val;
  }
}

/* fail() keeping the (true) state η, ν of the call and its thruster commands u (may be 0). */
static void fail_at(mpbc_ctx *c, int code, double t, double val, const double *eta,
                    const double *nu, const double *u) {
  if (c->status) return;
  fail(c, code, t, val);
  for (int i = 0; i < c->n; i++) { c->status_eta[i] = eta[i]; c->status_nu[i] = nu[i]; }
  for (int k = 0; k < c->m; k++) c->status_u[k] = u ? u[k] : 0.0;
}

/* ------------------------------------------------------------------ the callback */

void mpbc_callback(const mjModel *m, mjData *d) {
  mpbc_ctx *c = G;
  if (!c || (void *)d != c->data) { /* data no running context owns: the saved callback's */
    mjfGeneric saved = SAVED;
    if (saved && saved != mpbc_callback) saved(m, d);
    return;
  }
  const int n = c->n, nv = m->nv, stage = c->stage++;
  c->calls++;
  if (c->status) { mju_zero(d->qfrc_applied, nv); return; }
  /* bookkeeping checks: any failure stops the work (the Python side raises) */
  long r = c->row - c->tab_row0;
  long j = c->rk4 ? RK4_STRIDE * r + RK4_OFS[stage < 4 ? stage : 0] : r;
  if (stage >= (c->rk4 ? 4 : 1)) fail(c, ST_STAGES, d->time, stage);
  else if (c->row >= c->rec_rows) fail(c, ST_ROWS, d->time, c->row);
  else if (r < 0 || r >= c->tab_rows || j >= c->tab_len) fail(c, ST_TABLE, d->time, c->row);
  else if (d->time != c->tab_t[j]) fail(c, ST_TIME, d->time, c->tab_t[j]);
  if (c->status) { mju_zero(d->qfrc_applied, nv); return; }
  const double t = d->time, *ref = c->tab_ref + j * 3 * n;
  const int first = stage == 0;

  /* 1. state */
  double eta[6], nu6[6], nu[6], E[36], R[9], zeta[6] = {0.0}, tau[6] = {0.0}, zdot[6] = {0.0}, u[MPBC_MAXM];
  state_of(c, d, eta, nu6, E, R);
  for (int i = 0; i < n; i++) nu[i] = nu6[c->dofs[i]];
  const double *w = c->tab_noise + r * 2 * n;

  if (first) fault_begin(c->act, t); /* fault flags of this step, before the allocation */

  /* 2. controller and allocation */
  if (!c->sampled) {
    double em[6] = {0.0}, num[6] = {0.0};
    for (int i = 0; i < c->n_int; i++) zeta[i] = d->act[c->int_act[i]];
    if (first && c->has_noise)
      for (int i = 0; i < n; i++) { /* offsets (η + w) − η, held over the step */
        c->noise_eta[i] = (eta[i] + w[i]) - eta[i];
        c->noise_nu[i] = (nu[i] + w[n + i]) - nu[i];
      }
    for (int i = 0; i < n; i++) { em[i] = eta[i] + c->noise_eta[i]; num[i] = nu[i] + c->noise_nu[i]; }
    int st = control(c, em, num, zeta, ref, tau, zdot);
    if (st) { fail_at(c, st, t, n == 6 ? em[4] : 0.0, eta, nu, 0); mju_zero(d->qfrc_applied, nv); return; }
    fault_allocate(c->act, n, c->m, tau, u); /* u = B⁺ τc, or the box least squares */
    control_after_allocation(c, tau, u, zeta, zdot); /* PID anti-windup */
  } else {
    if (first && c->row % c->every == 0 && c->ctrl_type == CTRL_EXTERNAL) {
      /* a sample of a command from Python (given for this row after mpbc_run_steps stopped
       * here, from what observe() measured) */
      if (!c->ext_ready || c->obs_row != c->row) { fail(c, ST_NOSAMPLE, t, 0.0); mju_zero(d->qfrc_applied, nv); return; }
      if (c->ext_thrusters) { /* u given: no allocation; τc = B u (logged) */
        for (int k = 0; k < c->m; k++) c->u_held[k] = c->ext_cmd[k];
        for (int i = 0; i < n; i++) {
          double s = 0.0;
          for (int k = 0; k < c->m; k++) s += c->act->B[i * c->m + k] * c->ext_cmd[k];
          tau[i] = s;
        }
      } else {
        int st = control(c, eta, nu, zeta, ref, tau, zdot); /* τ = ext_cmd */
        if (st) { fail_at(c, st, t, 0.0, eta, nu, 0); mju_zero(d->qfrc_applied, nv); return; }
        fault_allocate(c->act, n, c->m, tau, c->u_held);
      }
      for (int i = 0; i < n; i++) { c->tau_held[i] = tau[i]; c->held_zeta[i] = 0.0; }
      c->have_u = 1;
    } else if (first && c->row % c->every == 0) { /* a sample: measure, compute, hold */
      double em[6] = {0.0}, num[6] = {0.0};
      for (int i = 0; i < n; i++) {
        em[i] = c->has_noise ? eta[i] + w[i] : eta[i];
        num[i] = c->has_noise ? nu[i] + w[n + i] : nu[i];
        zeta[i] = c->zeta[i];
      }
      int st = control(c, em, num, zeta, ref, tau, zdot);
      if (st) { fail_at(c, st, t, n == 6 ? em[4] : 0.0, eta, nu, 0); mju_zero(d->qfrc_applied, nv); return; }
      fault_allocate(c->act, n, c->m, tau, c->u_held);
      control_after_allocation(c, tau, c->u_held, zeta, zdot);
      for (int i = 0; i < n; i++) {
        c->tau_held[i] = tau[i];
        c->held_zeta[i] = zeta[i];
        c->zeta[i] = zeta[i] + c->period * zdot[i]; /* ζ ← ζ + T ζ̇ */
      }
      c->have_u = 1;
    }
    if (!c->have_u) { fail(c, ST_NOSAMPLE, t, 0.0); mju_zero(d->qfrc_applied, nv); return; }
    memcpy(u, c->u_held, sizeof(double) * c->m);
  }

  /* 3. commands and this call's actuator force */
  for (int k = 0; k < c->m; k++)
    if (!(fabs(u[k]) < MPBC_MAX_COMMAND)) { fail_at(c, ST_COMMAND, t, u[k], eta, nu, u); mju_zero(d->qfrc_applied, nv); return; }
  for (int i = 0; i < c->n_int; i++)
    if (!isfinite(zdot[i])) { fail_at(c, ST_COMMAND, t, zdot[i], eta, nu, u); mju_zero(d->qfrc_applied, nv); return; }
  double cmd[MPBC_MAXM];
  if (first) c->act->step_t = t;
  double force[MPBC_MAXM];
  if (c->act->model) { /* thruster curve, limits, dead band, rate limit: ctrl = applied force */
    thr_apply(c->act, c->m, u, first, t - c->act->step_t, c->h, cmd, force);
  } else {
    memcpy(cmd, u, sizeof(double) * c->m);
    memcpy(force, u, sizeof(double) * c->m);
  }
  fault_apply(c->act, c->m, first, force); /* lost / stuck / efficiency */
  for (int k = 0; k < c->m; k++) { /* clamped as MuJoCo would: ctrl (logged) is what it gets */
    const int id = c->thr_id[k];
    double f = force[k];
    if (m->actuator_ctrllimited[id]) {
      const double lo = m->actuator_ctrlrange[2 * id], hi = m->actuator_ctrlrange[2 * id + 1];
      f = f > lo ? f : lo; /* np.maximum, then np.minimum */
      f = f < hi ? f : hi;
    }
    d->ctrl[id] = f;
  }
  for (int i = 0; i < c->n_int; i++) d->ctrl[c->int_id[i]] = zdot[i];
  mj_fwdActuation(m, d);

  /* 4. exact added mass: (M_mj + Eᵀ M_A E) q̈ = f + Eᵀ f_b, qfrc_applied = M_mj q̈ − f */
  double Mmj[36], A[36], f[6], fb[6], tau_d[6] = {0.0}, x[6], ME[36], rhs[6], qacc[6];
  mj_fullM(m, d, Mmj);
  for (int i = 0; i < nv; i++) f[i] = d->qfrc_passive[i] - d->qfrc_bias[i] + d->qfrc_actuator[i];
  double vcn[3] = {0.0}; /* v_c^n of this call (recorded) */
  const double *cur = c->has_current ? c->tab_cur + j * 6 : 0;
  if (cur)
    for (int i = 0; i < 3; i++) vcn[i] = cur[i];
  water_force(c, R, nu6, cur, fb); /* −M_A (Ė q̇ − ν̇_c) − (C_A + D)(ν_r) ν_r + buoyancy */
  { /* τd = time-only body part + Rᵀ (NED force, moment) */
    const double *body = c->tab_body + j * n, *ned = c->tab_ned + j * 6;
    if (n == 3) {
      double cs = R[0], sn = R[3]; /* Rz(ψ) */
      tau_d[0] = body[0] + (cs * ned[0] + sn * ned[1]);
      tau_d[1] = body[1] + (-sn * ned[0] + cs * ned[1]);
      tau_d[2] = body[2] + ned[5];
    } else {
      for (int i = 0; i < 3; i++) {
        tau_d[i] = body[i] + (R[i] * ned[0] + R[3 + i] * ned[1] + R[6 + i] * ned[2]);
        tau_d[3 + i] = body[3 + i] + (R[i] * ned[3] + R[3 + i] * ned[4] + R[6 + i] * ned[5]);
      }
    }
    for (int i = 0; i < n; i++) fb[c->dofs[i]] += tau_d[i];
  }
  for (int i = 0; i < 6; i++) /* M_A E, 6×nv */
    for (int k = 0; k < nv; k++) {
      double s = 0.0;
      for (int l = 0; l < 6; l++) s += c->M_A[i * 6 + l] * E[l * nv + k];
      ME[i * nv + k] = s;
    }
  for (int i = 0; i < nv; i++) {
    double s = 0.0;
    for (int l = 0; l < 6; l++) s += E[l * nv + i] * fb[l];
    rhs[i] = f[i] + s;
    for (int k = 0; k < nv; k++) {
      double a = 0.0;
      for (int l = 0; l < 6; l++) a += E[l * nv + i] * ME[l * nv + k];
      A[i * nv + k] = Mmj[i * nv + k] + a;
    }
  }
  if (mju_cholFactor(A, nv, 0.0) != nv) { fail_at(c, ST_CHOLESKY, t, 0.0, eta, nu, u); mju_zero(d->qfrc_applied, nv); return; }
  mju_cholSolve(qacc, A, rhs, nv);
  for (int i = 0; i < nv; i++) {
    double s = 0.0;
    for (int k = 0; k < nv; k++) s += Mmj[i * nv + k] * qacc[k];
    x[i] = s;
  }
  for (int i = 0; i < nv; i++) d->qfrc_applied[i] = x[i] - f[i];

  /* 5. the record row, at the step's first call (true state) */
  if (first) {
    long k = c->row;
    const double *zrow = c->sampled ? c->held_zeta : zeta;
    const double *trow = c->sampled ? c->tau_held : tau;
    c->rec_t[k] = t;
    for (int i = 0; i < n; i++) {
      c->rec_eta[k * n + i] = eta[i];
      c->rec_nu[k * n + i] = nu[i];
      c->rec_eta_ref[k * n + i] = ref[i];
      c->rec_error[k * n + i] = eta[i] - ref[i];
      c->rec_tau_c[k * n + i] = trow[i];
      c->rec_zeta[k * n + i] = zrow[i];
      c->rec_tau_d[k * n + i] = tau_d[i];
    }
    for (int i = 0; i < c->m; i++) c->rec_thrust[k * c->m + i] = d->ctrl[c->thr_id[i]];
    for (int i = 0; i < c->m; i++) c->act->rec_cmd[k * c->m + i] = cmd[i];
    if (c->rec_cur)
      for (int i = 0; i < c->n_cur; i++) c->rec_cur[k * c->n_cur + i] = vcn[i];
    c->rec_Hd[k] = control_energy(c, eta, nu, zrow, ref, c->tab_dbar + r * n);
    if (k + 1 > c->written) c->written = k + 1;
  }
}

/* ------------------------------------------------------------------ entry points */

void *mpbc_installed(void) { return (void *)mjcb_control; }
void *mpbc_callback_address(void) { return (void *)&mpbc_callback; }

/* What a sample of CTRL_EXTERNAL measures at the current row, into c->obs_*: the true
 * state, the state plus the row's noise draw (the expressions of the sampled branch of
 * the callback) and the reference at the row's time. */
static int observe(mpbc_ctx *c, const mjData *d) {
  const int n = c->n;
  long r = c->row - c->tab_row0;
  long j = c->rk4 ? RK4_STRIDE * r + RK4_OFS[0] : r;
  const double t = c->time0 + (double)c->row * c->h;
  if (c->row >= c->rec_rows) { fail(c, ST_ROWS, t, c->row); return c->status; }
  if (r < 0 || r >= c->tab_rows || j >= c->tab_len) { fail(c, ST_TABLE, t, c->row); return c->status; }
  double eta[6], nu6[6], E[36], R[9];
  state_of(c, d, eta, nu6, E, R);
  const double *w = c->tab_noise + r * 2 * n, *ref = c->tab_ref + j * 3 * n;
  for (int i = 0; i < n; i++) {
    const double nu = nu6[c->dofs[i]];
    c->obs_true_eta[i] = eta[i];
    c->obs_true_nu[i] = nu;
    c->obs_eta[i] = c->has_noise ? eta[i] + w[i] : eta[i];
    c->obs_nu[i] = c->has_noise ? nu + w[n + i] : nu;
  }
  for (int i = 0; i < 3 * n; i++) c->obs_ref[i] = ref[i];
  c->obs_t = t;
  c->obs_row = c->row;
  c->ext_ready = 0; /* a fresh sample: its command is still to come */
  return ST_OK;
}

/* Whether the current row is a sample of CTRL_EXTERNAL still waiting for its command. */
static int needs_command(const mpbc_ctx *c) {
  return c->ctrl_type == CTRL_EXTERNAL && c->sampled && c->row % c->every == 0 &&
         !(c->ext_ready && c->obs_row == c->row);
}

/* Step n times (no Python in between); row k is written at the first call of step k.
 * Returns the number of steps done; stops early on any status (c->status), and before a
 * sample of CTRL_EXTERNAL that has no command yet (c->ext_due = 1, c->obs_* filled). */
static long run_steps(mpbc_ctx *c, const mjModel *m, mjData *d, long n) {
  const int calls = c->rk4 ? 4 : 1;
  c->ext_due = 0;
  for (long s = 0; s < n; s++) {
    if (needs_command(c)) {
      c->ext_ready = 0;
      if (observe(c, d) == ST_OK) c->ext_due = 1;
      return s;
    }
    int bad[4]; /* mjWARN_BADQPOS, BADQVEL, BADQACC, BADCTRL */
    for (int w = 0; w < 4; w++) bad[w] = d->warning[mjWARN_BADQPOS + w].number;
    d->time = c->time0 + (double)c->row * c->h; /* no accumulated rounding in the clock */
    const double t0 = d->time;
    c->stage = 0;
    mj_step(m, d);
    for (int w = 0; w < 4; w++) /* mj_step resets the data on a bad state: report, not continue */
      if (d->warning[mjWARN_BADQPOS + w].number != bad[w]) {
        /* the reset moved d->time: the stage-time, table and call-count checks that then
         * failed are its consequence, not the cause */
        if (c->status == ST_TIME || c->status == ST_TABLE || c->status == ST_STAGES) c->status = ST_OK;
        fail(c, ST_MJRESET, t0, mjWARN_BADQPOS + w);
      }
    if (!c->status && c->stage != calls) fail(c, ST_STAGES, d->time, c->stage);
    if (c->status) return s;
    for (int i = 0; i < c->n; i++) c->eta_prev[i] = c->rec_eta[c->row * c->n + i];
    c->row++;
    for (int i = 0; i < m->nv; i++)
      if (!(fabs(d->qvel[i]) < c->divergence)) {
        fail(c, ST_DIVERGED, d->time, d->qvel[i]);
        return s + 1;
      }
  }
  return n;
}

long mpbc_run_steps(mpbc_ctx *c, const mjModel *m, mjData *d, long n) {
  if (!c || (void *)d != c->data) return -1;
  mpbc_ctx *prev = enter(c);
  long done = run_steps(c, m, d, n);
  leave(prev);
  return done;
}

void mpbc_run_batch(int k, mpbc_ctx **c, const mjModel **m, mjData **d, long n, long *done) {
  for (int i = 0; i < k; i++) {
    done[i] = mpbc_run_steps(c[i], m[i], d[i], n);
    /* the next sample measured now when its tables are at hand (Python asks otherwise) */
    mpbc_ctx *x = c[i];
    if (done[i] == n && !x->status && needs_command(x) && x->row - x->tab_row0 < x->tab_rows)
      observe(x, d[i]);
  }
}

int mpbc_observe(mpbc_ctx *c, const mjModel *m, mjData *d) {
  (void)m;
  if (!c || (void *)d != c->data) return -1;
  return observe(c, d);
}

/* The final record row: one more callback call through mj_forward. */
int mpbc_finish(mpbc_ctx *c, const mjModel *m, mjData *d) {
  if (!c || (void *)d != c->data) return -1;
  mpbc_ctx *prev = enter(c);
  d->time = c->time0 + (double)c->row * c->h;
  c->stage = 0;
  c->act->commit = 0; /* the final row does not advance the rate-limit state */
  mj_forward(m, d);
  c->act->commit = 1;
  if (!c->status && c->stage != 1) fail(c, ST_STAGES, d->time, c->stage);
  leave(prev);
  return c->status;
}

/* ------------------------------------------------------------------ test entry points */

/* The controller table's law, energy and after-allocation hook (tests compare them with
 * the numpy controllers). */
int mpbc_control_law(const mpbc_ctx *c, const double *eta, const double *nu,
                     const double *zeta, const double *ref, double *tau, double *zdot) {
  return control(c, eta, nu, zeta, ref, tau, zdot);
}

double mpbc_control_energy(const mpbc_ctx *c, const double *eta, const double *nu,
                           const double *zeta, const double *ref, const double *dbar) {
  return control_energy(c, eta, nu, zeta, ref, dbar);
}

void mpbc_control_after_allocation(const mpbc_ctx *c, const double *tau, const double *u,
                                   const double *zeta, double *zdot) {
  control_after_allocation(c, tau, u, zeta, zdot);
}

/* The callback's body-frame water force (tests compare it with marine_pbc/physics/hydrodynamics.py). */
void mpbc_water_force(const mpbc_ctx *c, const double *R, const double *nu6,
                      const double *cur, double *fb) {
  water_force(c, R, nu6, cur, fb);
}

/* The allocator and the thruster model alone (tests compare them with the numpy ones). */
void mpbc_allocate(const mpbc_act *a, int n, int m, const double *tau, double *u) {
  allocate(a, n, m, tau, u);
}

void mpbc_thrusters_apply(mpbc_act *a, int m, const double *u, int first, double elapsed,
                          double h, double *cmd, double *force) {
  thr_apply(a, m, u, first, elapsed, h, cmd, force);
}
