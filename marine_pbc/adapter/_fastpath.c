/*
 * Fast path of the marine_pbc closed loop: a native mjcb_control callback.
 *
 * It computes, at every MuJoCo callback call (every RK4 stage), exactly what
 * the clean path computes in Python (marine_pbc/adapter/simulator.py
 * Simulator._callback with marine_pbc/closed_loop.py ClosedLoop and
 * marine_pbc/controller.py IdaPbcController):
 *
 *   1. the state: η from qpos (planar: directly; free: quaternion -> ZYX Euler,
 *      φ and ψ unwrapped next to the previous step's pose), ν = E q̇;
 *   2. the controller on the measured state (held measurement-noise offsets):
 *      the IDA-PBC law (39) and the integral action (40); u = B⁺ τc, or the
 *      saturate allocation (_allocation.c);
 *   3. ctrl (thrusters: u, or the thruster model's applied force (_thrusters.c); ζ̇ for
 *      the integrator actuators), mj_fwdActuation;
 *   4. the exact added-mass method (DESIGN.md §6):
 *        (M_mj + Eᵀ M_A E) q̈ = f + Eᵀ f_b,  f = qfrc_passive − qfrc_bias + qfrc_actuator,
 *        f_b = −M_A Ė q̇ − C_A(ν)ν − D(ν)ν + buoyancy + τd,
 *      in a current (DESIGN.md §10) with ν_r = ν − [Rᵀ v_c^n; 0] in C_A and D and
 *      −M_A (Ė q̇ − ν̇_c), ν̇_c = [−ω × Rᵀ v_c^n + Rᵀ v̇_c^n; 0], v_c^n and v̇_c^n from a table,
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
 * Compiled at run time by marine_pbc/adapter/_native.py; the structures are declared in
 * _mpbc.h and their ctypes mirrors in _native.py are checked field by field (mpbc_layout).
 */
#include <math.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "_mpbc.h"     /* limits, enums, the context structures (X-macro lists) */

#define MPBC_PI 3.14159265358979323846 /* rounds to numpy.pi */

#include "_thrusters.c"  /* mpbc_act: thruster model (curves, dead band, rate limit) */
#include "_allocation.c" /* allocate(): pseudo_inverse and saturate (box least squares) */
#include "_faults.c"     /* thruster faults, fault-aware allocation */

/* |thruster command| at or above this [N] counts as divergence (thrusters give ~1e2 N);
 * the same value as DIVERGENCE_COMMAND in adapter/simulator.py. */
#define MPBC_MAX_COMMAND 1e6

/* mpbc_ctx: MPBC_CTX_FIELDS in _mpbc.h */

static mpbc_ctx *G = 0;
static const int RK4_OFS[4] = {0, 1, 1, 2}; /* stage times t, t + h/2, t + h/2, t + h */
#define RK4_STRIDE 3                          /* table entries per RK4 step */

/* ------------------------------------------------------------------ small linear algebra */

static void mv(int n, const double *A, const double *x, double *y) { /* y = A x */
  for (int i = 0; i < n; i++) {
    double s = 0.0;
    for (int k = 0; k < n; k++) s += A[i * n + k] * x[k];
    y[i] = s;
  }
}

static void mtv(int n, const double *A, const double *x, double *y) { /* y = Aᵀ x */
  for (int i = 0; i < n; i++) {
    double s = 0.0;
    for (int k = 0; k < n; k++) s += A[k * n + i] * x[k];
    y[i] = s;
  }
}

static void mm(int n, const double *A, const double *B, double *C) { /* C = A B */
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      double s = 0.0;
      for (int k = 0; k < n; k++) s += A[i * n + k] * B[k * n + j];
      C[i * n + j] = s;
    }
}

static void cross(const double *a, const double *b, double *c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/* ------------------------------------------------------------------ kinematics */

/* R(Θ) = Rz(ψ) Ry(θ) Rx(φ), body -> NED (Fossen eq. 2.18). */
static void rotation(double phi, double theta, double psi, double *R) {
  double cf = cos(phi), sf = sin(phi), ct = cos(theta), st = sin(theta);
  double cp = cos(psi), sp = sin(psi);
  R[0] = cp * ct; R[1] = -sp * cf + cp * st * sf; R[2] = sp * sf + cp * cf * st;
  R[3] = sp * ct; R[4] = cp * cf + sf * st * sp;  R[5] = -cp * sf + st * sp * cf;
  R[6] = -st;     R[7] = ct * sf;                 R[8] = ct * cf;
}

/* J(η) and J(η)⁻¹ (eq. 12; Fossen 2.40), n×n compact. */
static void kin_J(int n, const double *eta, double *J, double *Ji) {
  memset(J, 0, sizeof(double) * n * n);
  memset(Ji, 0, sizeof(double) * n * n);
  if (n == 3) {
    double c = cos(eta[2]), s = sin(eta[2]);
    J[0] = c; J[1] = -s; J[3] = s; J[4] = c; J[8] = 1.0;
    Ji[0] = c; Ji[1] = s; Ji[3] = -s; Ji[4] = c; Ji[8] = 1.0;
    return;
  }
  double R[9], cf = cos(eta[3]), sf = sin(eta[3]), ct = cos(eta[4]), st = sin(eta[4]);
  double tt = tan(eta[4]);
  rotation(eta[3], eta[4], eta[5], R);
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++) {
      J[i * 6 + k] = R[i * 3 + k];
      Ji[i * 6 + k] = R[k * 3 + i];
    }
  /* T(Θ) (Fossen 2.29) and its closed-form inverse */
  J[3 * 6 + 3] = 1.0; J[3 * 6 + 4] = sf * tt; J[3 * 6 + 5] = cf * tt;
  J[4 * 6 + 4] = cf;  J[4 * 6 + 5] = -sf;
  J[5 * 6 + 4] = sf / ct; J[5 * 6 + 5] = cf / ct;
  Ji[3 * 6 + 3] = 1.0; Ji[3 * 6 + 5] = -st;
  Ji[4 * 6 + 4] = cf;  Ji[4 * 6 + 5] = ct * sf;
  Ji[5 * 6 + 4] = -sf; Ji[5 * 6 + 5] = ct * cf;
}

/* d/dt J⁻¹ along η̇ (= −J⁻¹ J̇ J⁻¹): planar r dRᵀ/dψ; 6 DOF blockdiag(−S(ω) Rᵀ, d/dt T⁻¹). */
static void kin_Jinv_dot(int n, const double *eta, const double *eta_dot, double *out) {
  memset(out, 0, sizeof(double) * n * n);
  if (n == 3) {
    double c = cos(eta[2]), s = sin(eta[2]), r = eta_dot[2];
    out[0] = -s * r; out[1] = c * r; out[3] = -c * r; out[4] = -s * r;
    return;
  }
  double cf = cos(eta[3]), sf = sin(eta[3]), ct = cos(eta[4]), st = sin(eta[4]);
  double fd = eta_dot[3], td = eta_dot[4], pd = eta_dot[5];
  /* ω = T⁻¹ Θ̇ */
  double w[3] = {fd - st * pd, cf * td + ct * sf * pd, -sf * td + ct * cf * pd};
  double R[9], Sm[9] = {0.0, w[2], -w[1], -w[2], 0.0, w[0], w[1], -w[0], 0.0}; /* S(−ω) */
  rotation(eta[3], eta[4], eta[5], R);
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      double s = 0.0;
      for (int k = 0; k < 3; k++) s += Sm[i * 3 + k] * R[j * 3 + k]; /* S(−ω) Rᵀ */
      out[i * 6 + j] = s;
    }
  out[3 * 6 + 5] = -ct * td;
  out[4 * 6 + 4] = -sf * fd;
  out[4 * 6 + 5] = ct * cf * fd - st * sf * td;
  out[5 * 6 + 4] = -cf * fd;
  out[5 * 6 + 5] = -ct * sf * fd - st * cf * td;
}

/* ------------------------------------------------------------------ hydrodynamics */

/* C(ν) of a symmetric 6×6 inertia M (Fossen Thm 3.2 / eq. 6.43), 6×6. */
static void coriolis(const double *M, const double *nu, double *C) {
  double a[3], b[3];
  for (int i = 0; i < 3; i++) {
    double sa = 0.0, sb = 0.0;
    for (int k = 0; k < 6; k++) {
      sa += M[i * 6 + k] * nu[k];
      sb += M[(i + 3) * 6 + k] * nu[k];
    }
    a[i] = sa;
    b[i] = sb;
  }
  memset(C, 0, sizeof(double) * 36);
  /* −S(a) in both off-diagonal blocks, −S(b) in the lower-right block */
  double Sa[9] = {0.0, a[2], -a[1], -a[2], 0.0, a[0], a[1], -a[0], 0.0};
  double Sb[9] = {0.0, b[2], -b[1], -b[2], 0.0, b[0], b[1], -b[0], 0.0};
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++) {
      C[i * 6 + 3 + k] = Sa[i * 3 + k];
      C[(i + 3) * 6 + k] = Sa[i * 3 + k];
      C[(i + 3) * 6 + 3 + k] = Sb[i * 3 + k];
    }
}

/* D(ν) = D_L + Σ v |ν_k| e_i e_jᵀ, 6×6. */
static void damping(const double *D_lin, int nq, const int *qi, const int *qj, const int *qk,
                    const double *qv, const double *nu, double *D) {
  memcpy(D, D_lin, sizeof(double) * 36);
  for (int q = 0; q < nq; q++) D[qi[q] * 6 + qj[q]] += qv[q] * fabs(nu[qk[q]]);
}

/* ------------------------------------------------------------------ controller (39)–(40) */

/* The design model's restoring force G(η) in the n DOFs (Fossen 4.6: −[f_g + f_b;
 * r_g × f_g + r_b × f_b]; zero in the plane). */
static void design_restoring(const mpbc_ctx *c, const double *eta, double *g) {
  double Gv[6] = {0.0};
  if (c->n == 6) {
    double R[9], fg[3], fb[3], t1[3], t2[3];
    rotation(eta[3], eta[4], eta[5], R);
    for (int i = 0; i < 3; i++) { fg[i] = c->c_W * R[6 + i]; fb[i] = -c->c_B * R[6 + i]; }
    cross(c->c_r_g, fg, t1);
    cross(c->c_r_b, fb, t2);
    for (int i = 0; i < 3; i++) { Gv[i] = -(fg[i] + fb[i]); Gv[3 + i] = -(t1[i] + t2[i]); }
  }
  for (int i = 0; i < c->n; i++) g[i] = Gv[c->dofs[i]];
}

/* (C(ν) + D(ν)) x of the design model in the n DOFs (ν, x and the result compact). */
static void design_cd(const mpbc_ctx *c, const double *nu, const double *x, double *out) {
  const int n = c->n;
  double nu6[6] = {0.0}, C6[36], D6[36];
  for (int i = 0; i < n; i++) nu6[c->dofs[i]] = nu[i];
  coriolis(c->c_M6, nu6, C6);
  damping(c->c_D_lin, c->c_n_quad, c->c_quad_i, c->c_quad_j, c->c_quad_k, c->c_quad_v, nu6, D6);
  for (int i = 0; i < n; i++) {
    double s = 0.0;
    for (int k = 0; k < n; k++) {
      int a = c->dofs[i] * 6 + c->dofs[k];
      s += (C6[a] + D6[a]) * x[k];
    }
    out[i] = s;
  }
}

static int controller(const mpbc_ctx *c, const double *eta, const double *nu, const double *zeta,
                      const double *ref, double *tau, double *zdot) {
  const int n = c->n;
  const double *er = ref, *erd = ref + n, *erdd = ref + 2 * n;
  if (n == 6 && fabs(cos(eta[4])) < c->sin_margin) return ST_SINGULAR;

  double J[36], Ji[36], Jid[36], MJi[36], dMJi[36];
  double eta_dot[6], et[6], g[6], s11g[6], a1[6], a2[6], JTg[6], x[6], y[6];
  kin_J(n, eta, J, Ji);
  mv(n, J, nu, eta_dot);             /* η̇ = J ν */
  mm(n, c->M, Ji, MJi);              /* M J⁻¹ */
  kin_Jinv_dot(n, eta, eta_dot, Jid);
  mm(n, c->M, Jid, dMJi);            /* d/dt(M J⁻¹), M constant */
  for (int i = 0; i < n; i++) et[i] = eta[i] - er[i]; /* η̃ (continuous heading) */
  mv(n, c->hess_Vd, et, g);          /* ∇Vd = 2 K_d η̃ */
  mv(n, c->S11, g, s11g);            /* S11 ∇Vd */
  mv(n, Ji, s11g, a1);               /* J⁻¹ S11 ∇Vd */
  mv(n, Ji, erd, a2);                /* J⁻¹ η̇* */
  mtv(n, J, g, JTg);                 /* Jᵀ ∇Vd */

  /* (40): ζ̇ = −Jᵀ∇Vd + S33 [ν − J⁻¹ S11 ∇Vd − J⁻¹ η̇*] */
  for (int i = 0; i < n; i++) x[i] = nu[i] - a1[i] - a2[i];
  mv(n, c->S33, x, y);
  for (int i = 0; i < n; i++) zdot[i] = -JTg[i] + y[i];

  /* (39), term by term.  Jᵀ∇V = G(η) (A1); J₂ ν = (C(ν) + D(ν)) ν. */
  double Gv[6], CDnu[6];
  design_restoring(c, eta, Gv);
  design_cd(c, nu, nu, CDnu);
  double t_dS[6], t_MS[6], t_MKz[6], t_dr[6], t_Mr[6], t_S22nu[6], t_S22a1[6], t_S22a2[6], t_z[6];
  mv(n, dMJi, s11g, t_dS);                                /* d/dt(M J⁻¹) S11 ∇Vd */
  for (int i = 0; i < n; i++) x[i] = eta_dot[i] - erd[i];
  mv(n, c->S11_hess, x, y);
  mv(n, MJi, y, t_MS);                                    /* M J⁻¹ S11 ∇²Vd (Jν − η̇*) */
  mv(n, c->M_K_I, zdot, t_MKz);                           /* M K_I ζ̇ */
  mv(n, dMJi, erd, t_dr);                                 /* d/dt(M J⁻¹) η̇* */
  mv(n, MJi, erdd, t_Mr);                                 /* M J⁻¹ η̈* */
  mv(n, c->S22, nu, t_S22nu);                             /* S22 ν */
  mv(n, c->S22, a1, t_S22a1);                             /* S22 J⁻¹ S11 ∇Vd */
  mv(n, c->S22, a2, t_S22a2);                             /* S22 J⁻¹ η̇* */
  mv(n, c->S22S33T_K_I, zeta, t_z);                       /* (S22 + S33ᵀ) K_I ζ */
  for (int i = 0; i < n; i++) {
    tau[i] = Gv[i] + CDnu[i] + t_dS[i] + t_MS[i] + t_MKz[i] + t_dr[i] + t_Mr[i]
             - JTg[i] + t_S22nu[i] - t_S22a1[i] - t_S22a2[i] - t_z[i];
    if (!isfinite(tau[i])) return ST_NONFINITE;
  }
  return ST_OK;
}

/* H_d = ½ p̃ᵀM⁻¹p̃ + Vd(η̃) + ½ (ζ − α)ᵀ K_I (ζ − α) (42), p̃ = Mν − p* (46), true state. */
static double energy(const mpbc_ctx *c, const double *eta, const double *nu, const double *zeta,
                     const double *ref, const double *dbar) {
  const int n = c->n;
  double J[36], Ji[36], et[6], g[6], x[6], y[6], alpha[6], zt[6], ps[6], pt[6], Mnu[6], t1[6];
  kin_J(n, eta, J, Ji);
  mv(n, c->alpha_mat, dbar, alpha);                   /* α (49) */
  for (int i = 0; i < n; i++) { et[i] = eta[i] - ref[i]; zt[i] = zeta[i] - alpha[i]; }
  mv(n, c->hess_Vd, et, g);
  mv(n, c->S11, g, x);
  for (int i = 0; i < n; i++) x[i] = x[i] + ref[n + i]; /* S11 ∇Vd + η̇* */
  mv(n, Ji, x, y);
  mv(n, c->M, y, ps);                                 /* M J⁻¹ (S11 ∇Vd + η̇*) */
  mv(n, c->M_K_I, zt, t1);
  mv(n, c->M, nu, Mnu);
  for (int i = 0; i < n; i++) pt[i] = Mnu[i] - (ps[i] + t1[i]);
  double H = 0.0, V = 0.0, Z = 0.0;
  mv(n, c->M_inv, pt, x);
  mv(n, c->K_d, et, y);
  mv(n, c->K_I, zt, t1);
  for (int i = 0; i < n; i++) { H += pt[i] * x[i]; V += et[i] * y[i]; Z += zt[i] * t1[i]; }
  return 0.5 * H + V + 0.5 * Z;
}

#include "_controllers.c" /* control(), control_energy(): IDA-PBC, PID, backstepping */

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
  if (!c || (void *)d != c->data) return; /* data we do not own: leave it alone */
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
    anti_windup(c, tau, u, zeta, zdot);
  } else {
    if (first && c->row % c->every == 0) { /* a sample: measure, compute, hold */
      double em[6] = {0.0}, num[6] = {0.0};
      for (int i = 0; i < n; i++) {
        em[i] = c->has_noise ? eta[i] + w[i] : eta[i];
        num[i] = c->has_noise ? nu[i] + w[n + i] : nu[i];
        zeta[i] = c->zeta[i];
      }
      int st = control(c, em, num, zeta, ref, tau, zdot);
      if (st) { fail_at(c, st, t, n == 6 ? em[4] : 0.0, eta, nu, 0); mju_zero(d->qfrc_applied, nv); return; }
      fault_allocate(c->act, n, c->m, tau, c->u_held);
      anti_windup(c, tau, c->u_held, zeta, zdot);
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
  double Mmj[36], A[36], f[6], fb[6], tau_d[6] = {0.0}, CD[36], Dm[36], x[6], ME[36], rhs[6], qacc[6];
  mj_fullM(m, d, Mmj);
  for (int i = 0; i < nv; i++) f[i] = d->qfrc_passive[i] - d->qfrc_bias[i] + d->qfrc_actuator[i];
  double vcn[3] = {0.0}; /* v_c^n of this call (recorded) */
  {
    double om_x_nu[3], edq[6] = {0.0}, nu_r[6], ncd[3] = {0.0};
    memcpy(nu_r, nu6, sizeof nu_r);
    if (c->has_current) { /* ν_r = ν − [Rᵀ v_c^n; 0], ν̇_c = [−ω × v_c + Rᵀ v̇_c^n; 0] */
      const double *cur = c->tab_cur + j * 6;
      double vc[3], vcd[3], w_x_vc[3];
      for (int i = 0; i < 3; i++) {
        vcn[i] = cur[i];
        vc[i] = R[i] * cur[0] + R[3 + i] * cur[1] + R[6 + i] * cur[2];
        vcd[i] = R[i] * cur[3] + R[3 + i] * cur[4] + R[6 + i] * cur[5];
      }
      cross(nu6 + 3, vc, w_x_vc);
      for (int i = 0; i < 3; i++) { nu_r[i] = nu6[i] - vc[i]; ncd[i] = -w_x_vc[i] + vcd[i]; }
    }
    cross(nu6 + 3, nu6, om_x_nu);
    for (int i = 0; i < 3; i++) edq[i] = -om_x_nu[i] - ncd[i]; /* Ė q̇ − ν̇_c, Ė q̇ = [−ω × ν₁; 0] */
    coriolis(c->M_A, nu_r, CD);
    damping(c->D_lin, c->n_quad, c->quad_i, c->quad_j, c->quad_k, c->quad_v, nu_r, Dm);
    for (int i = 0; i < 36; i++) CD[i] += Dm[i];
    double down[3] = {R[6], R[7], R[8]}, fbu[3], mbu[3]; /* Rᵀ e_z: NED down in the body */
    for (int i = 0; i < 3; i++) fbu[i] = -c->buoyancy * down[i];
    cross(c->r_b, fbu, mbu);
    for (int i = 0; i < 6; i++) {
      double s1 = 0.0, s2 = 0.0;
      for (int k = 0; k < 6; k++) { s1 += c->M_A[i * 6 + k] * edq[k]; s2 += CD[i * 6 + k] * nu_r[k]; }
      fb[i] = -s1 - s2 + (i < 3 ? fbu[i] : mbu[i - 3]);
    }
  }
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

void mpbc_set_ctx(mpbc_ctx *c) { G = c; }
long mpbc_ctx_size(void) { return (long)sizeof(mpbc_ctx); }
long mpbc_act_size(void) { return (long)sizeof(mpbc_act); }
long mpbc_faults_size(void) { return (long)sizeof(mpbc_faults); }

/* Field and enum tables generated from the X-macro lists of _mpbc.h (the ctypes mirrors in
 * _native.py are checked against them when the library is loaded). */
#define MPBC_FIELD_S(type, name) \
  {#name, #type, (long)offsetof(MPBC_STRUCT, name), (long)sizeof(((MPBC_STRUCT *)0)->name)},
#define MPBC_FIELD_A(type, name, count) MPBC_FIELD_S(type, name)
#define MPBC_STRUCT mpbc_ctx
static const mpbc_field CTX_FIELDS[] = {MPBC_CTX_FIELDS(MPBC_FIELD_S, MPBC_FIELD_A){0, 0, 0, 0}};
#undef MPBC_STRUCT
#define MPBC_STRUCT mpbc_act
static const mpbc_field ACT_FIELDS[] = {MPBC_ACT_FIELDS(MPBC_FIELD_S, MPBC_FIELD_A){0, 0, 0, 0}};
#undef MPBC_STRUCT
#define MPBC_STRUCT mpbc_faults
static const mpbc_field FAULTS_FIELDS[] = {
    MPBC_FAULTS_FIELDS(MPBC_FIELD_S, MPBC_FIELD_A){0, 0, 0, 0}};
#undef MPBC_STRUCT

const mpbc_field *mpbc_layout(int which) {
  switch (which) {
    case MPBC_LAYOUT_CTX: return CTX_FIELDS;
    case MPBC_LAYOUT_ACT: return ACT_FIELDS;
    case MPBC_LAYOUT_FAULTS: return FAULTS_FIELDS;
    default: return 0;
  }
}

#define MPBC_ENUM_ENTRY(cname, value, pyname) {#pyname, (long)(cname)},
static const mpbc_enum_member STATUS_MEMBERS[] = {MPBC_STATUS_LIST(MPBC_ENUM_ENTRY){0, 0}};
static const mpbc_enum_member THRUSTER_MEMBERS[] = {MPBC_THRUSTER_LIST(MPBC_ENUM_ENTRY){0, 0}};
static const mpbc_enum_member FAULT_MEMBERS[] = {MPBC_FAULT_LIST(MPBC_ENUM_ENTRY){0, 0}};
static const mpbc_enum_member CONTROLLER_MEMBERS[] = {
    MPBC_CONTROLLER_LIST(MPBC_ENUM_ENTRY){0, 0}};

const mpbc_enum_member *mpbc_enum(int which) {
  switch (which) {
    case MPBC_ENUM_STATUS: return STATUS_MEMBERS;
    case MPBC_ENUM_THRUSTER: return THRUSTER_MEMBERS;
    case MPBC_ENUM_FAULT: return FAULT_MEMBERS;
    case MPBC_ENUM_CONTROLLER: return CONTROLLER_MEMBERS;
    default: return 0;
  }
}
void *mpbc_installed(void) { return (void *)mjcb_control; }
void *mpbc_callback_address(void) { return (void *)&mpbc_callback; }

/* Step n times (no Python in between); row k is written at the first call of step k.
 * Returns the number of steps done; stops early on any status (c->status). */
long mpbc_run_steps(const mjModel *m, mjData *d, long n) {
  mpbc_ctx *c = G;
  if (!c || (void *)d != c->data) return -1;
  const int calls = c->rk4 ? 4 : 1;
  for (long s = 0; s < n; s++) {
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

/* The final record row: one more callback call through mj_forward. */
int mpbc_finish(const mjModel *m, mjData *d) {
  mpbc_ctx *c = G;
  if (!c || (void *)d != c->data) return -1;
  d->time = c->time0 + (double)c->row * c->h;
  c->stage = 0;
  c->act->commit = 0; /* the final row does not advance the rate-limit state */
  mj_forward(m, d);
  c->act->commit = 1;
  if (!c->status && c->stage != 1) fail(c, ST_STAGES, d->time, c->stage);
  return c->status;
}

/* ------------------------------------------------------------------ test entry points */

/* The allocator and the thruster model alone (tests compare them with the numpy ones). */
void mpbc_allocate(const mpbc_act *a, int n, int m, const double *tau, double *u) {
  allocate(a, n, m, tau, u);
}

void mpbc_thrusters_apply(mpbc_act *a, int m, const double *u, int first, double elapsed,
                          double h, double *cmd, double *force) {
  thr_apply(a, m, u, first, elapsed, h, cmd, force);
}
