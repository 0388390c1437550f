/* The baseline controllers of the fast path, MIMO nonlinear PID and PD (Fossen 2021, ch. 15) and
 * backstepping (Fossen 2021, ch. 16) (marine_pbc/control/pid.py, pd.py, backstepping.py), and the
 * controller TABLE: one row {control law, energy, after-allocation hook} per controller,
 * indexed by the controller enum (CTRL_* in _mpbc.h).  The callback calls control(),
 * control_energy() and control_after_allocation(), which go through the table; adding a
 * controller is its functions and its row (and its CTRL_* member).
 *
 * Same equations, term by term, as the numpy classes, which are the oracle
 * (tests/sim/test_controller_fastpath.py, tests/sim/test_native_stages.py):
 *
 *   PID:          τ = g(η) − Jᵀ(K_p η̃ + K_d η̃̇ + K_i z) [+ M J⁻¹ η̈*],   ż = η̃
 *                 anti-windup: while saturated, ż_i = 0 where sign η̃_i = sign (K_i z)_i
 *   PD:           τ = g(η) − Jᵀ(K_p η̃ + K_d η̃̇) [+ M J⁻¹ η̈*],   no state
 *   backstepping: e = η̃ [+ Λz], s = ė + Λe, ν_r = J⁻¹ η̇_r,
 *                 τ = M ν̇_r + (C(ν) + D(ν)) ν_r + g(η) − Jᵀ K_d s − Jᵀ K_p e,  ż = η̃
 *                 V = ½ (J⁻¹s)ᵀ M (J⁻¹s) + ½ eᵀ K_p e
 */
#include "_internal.h"

/* The nonlinear PD core of PID and PD: τ = g(η) − Jᵀ(K_p η̃ + K_d η̃̇ [+ Kz]) [+ M J⁻¹ η̈*],
 * with Kz = K_i z for PID and NULL for PD (the sum is rounded as (K_p η̃ + K_d η̃̇) + Kz, as
 * numpy's left-to-right sum); et gets η̃. ST_NONFINITE if τ is not finite. */
static int pd_core(const mpbc_ctx *c, const double *eta, const double *nu, const double *ref,
                   const double *Kz, double *tau, double *et) {
  const int n = c->n;
  const double *er = ref, *erd = ref + n, *erdd = ref + 2 * n;
  double J[36], Ji[36], etd[6], Jnu[6], a[6], b[6], x[6], g[6], JTx[6];
  kin_J(n, eta, J, Ji);
  mv(n, J, nu, Jnu);
  for (int i = 0; i < n; i++) { et[i] = eta[i] - er[i]; etd[i] = Jnu[i] - erd[i]; }
  mv(n, c->b_Kp, et, a);  /* K_p η̃ */
  mv(n, c->b_Kd, etd, b); /* K_d η̃̇ */
  for (int i = 0; i < n; i++) x[i] = Kz ? a[i] + b[i] + Kz[i] : a[i] + b[i];
  mtv(n, J, x, JTx);
  design_restoring(c, eta, g);
  for (int i = 0; i < n; i++) tau[i] = g[i] - JTx[i];
  if (c->b_feed_forward) { /* + M J⁻¹ η̈* */
    double y[6], My[6];
    mv(n, Ji, erdd, y);
    mv(n, c->M, y, My);
    for (int i = 0; i < n; i++) tau[i] = tau[i] + My[i];
  }
  for (int i = 0; i < n; i++)
    if (!isfinite(tau[i])) return ST_NONFINITE;
  return ST_OK;
}

/* PID (marine_pbc/control/pid.py): the PD core with K_i z, ż = η̃. */
static int pid_control(const mpbc_ctx *c, const double *eta, const double *nu, const double *z,
                       const double *ref, double *tau, double *zdot) {
  double k[6];
  mv(c->n, c->b_Ki, z, k); /* K_i z */
  return pd_core(c, eta, nu, ref, k, tau, zdot); /* zdot ← η̃ */
}

/* PD: τ = g(η) − Jᵀ(K_p η̃ + K_d η̃̇) [+ M J⁻¹ η̈*], no state (ζ̇ = 0) (marine_pbc/control/pd.py). */
static int pd_control(const mpbc_ctx *c, const double *eta, const double *nu, const double *z,
                      const double *ref, double *tau, double *zdot) {
  (void)z; /* no integral state */
  double et[6];
  int st = pd_core(c, eta, nu, ref, 0, tau, et);
  for (int i = 0; i < c->n; i++) zdot[i] = 0.0;
  return st;
}

static int bs_control(const mpbc_ctx *c, const double *eta, const double *nu, const double *z,
                      const double *ref, double *tau, double *zdot) {
  const int n = c->n, integ = c->b_integral;
  const double *er = ref, *erd = ref + n, *erdd = ref + 2 * n, *L = c->b_Lambda;
  double J[36], Ji[36], Jid[36], et[6], etd[6], Jnu[6], e[6], ed[6], Le[6], Let[6], Letd[6];
  double erd_r[6], erdd_r[6], nu_r[6], nu_rd[6], s[6], t1[6], t2[6];
  kin_J(n, eta, J, Ji);
  mv(n, J, nu, Jnu);
  for (int i = 0; i < n; i++) { et[i] = eta[i] - er[i]; etd[i] = Jnu[i] - erd[i]; }
  mv(n, L, et, Let);
  mv(n, L, etd, Letd);
  if (integ) {
    double Lz[6];
    mv(n, L, z, Lz);
    for (int i = 0; i < n; i++) { e[i] = et[i] + Lz[i]; ed[i] = etd[i] + Let[i]; }
  } else {
    for (int i = 0; i < n; i++) { e[i] = et[i]; ed[i] = etd[i]; }
  }
  mv(n, L, e, Le);
  if (integ) { /* η̇_r = η̇* − Λe − Λη̃,  η̈_r = η̈* − 2Λη̃̇ − Λ(Λη̃) */
    double LLet[6];
    mv(n, L, Let, LLet);
    for (int i = 0; i < n; i++) {
      erd_r[i] = erd[i] - Le[i] - Let[i];
      erdd_r[i] = erdd[i] - 2.0 * Letd[i] - LLet[i];
    }
  } else { /* η̇_r = η̇* − Λe,  η̈_r = η̈* − Λη̃̇ */
    for (int i = 0; i < n; i++) { erd_r[i] = erd[i] - Le[i]; erdd_r[i] = erdd[i] - Letd[i]; }
  }
  mv(n, Ji, erd_r, nu_r);                 /* ν_r = J⁻¹ η̇_r */
  kin_Jinv_dot(n, eta, Jnu, Jid);
  mv(n, Jid, erd_r, t1);
  mv(n, Ji, erdd_r, t2);
  for (int i = 0; i < n; i++) { nu_rd[i] = t1[i] + t2[i]; s[i] = ed[i] + Le[i]; }
  double CDnr[6], Mnrd[6], g[6], Kds[6], Kpe[6], x[6], JTx[6];
  design_cd(c, nu, nu_r, CDnr);                        /* (C(ν) + D(ν)) ν_r */
  mv(n, c->M, nu_rd, Mnrd);
  design_restoring(c, eta, g);
  mv(n, c->b_Kd, s, Kds);
  mv(n, c->b_Kp, e, Kpe);
  for (int i = 0; i < n; i++) x[i] = Kds[i] + Kpe[i];
  mtv(n, J, x, JTx);
  for (int i = 0; i < n; i++) {
    tau[i] = Mnrd[i] + CDnr[i] + g[i] - JTx[i];
    zdot[i] = integ ? et[i] : 0.0;
    if (!isfinite(tau[i])) return ST_NONFINITE;
  }
  return ST_OK;
}

static double bs_energy(const mpbc_ctx *c, const double *eta, const double *nu, const double *z,
                        const double *ref, const double *dbar) {
  (void)dbar; /* V does not depend on the disturbance */
  const int n = c->n;
  const double *er = ref, *erd = ref + n, *L = c->b_Lambda;
  double J[36], Ji[36], et[6], etd[6], Jnu[6], e[6], ed[6], s[6], sn[6], Ms[6], Kpe[6], y[6];
  kin_J(n, eta, J, Ji);
  mv(n, J, nu, Jnu);
  for (int i = 0; i < n; i++) { et[i] = eta[i] - er[i]; etd[i] = Jnu[i] - erd[i]; }
  if (c->b_integral) {
    double Lz[6], Let[6];
    mv(n, L, z, Lz);
    mv(n, L, et, Let);
    for (int i = 0; i < n; i++) { e[i] = et[i] + Lz[i]; ed[i] = etd[i] + Let[i]; }
  } else {
    for (int i = 0; i < n; i++) { e[i] = et[i]; ed[i] = etd[i]; }
  }
  mv(n, L, e, y);
  for (int i = 0; i < n; i++) s[i] = ed[i] + y[i];
  mv(n, Ji, s, sn);
  mv(n, c->M, sn, Ms);
  mv(n, c->b_Kp, e, Kpe);
  double A = 0.0, B = 0.0;
  for (int i = 0; i < n; i++) { A += sn[i] * Ms[i]; B += e[i] * Kpe[i]; }
  return 0.5 * A + 0.5 * B;
}

/* PID and PD have no energy function: NaN where IDA-PBC logs H_d (PidController.energy,
 * PdController.energy). */
static double pid_energy(const mpbc_ctx *c, const double *eta, const double *nu,
                         const double *z, const double *ref, const double *dbar) {
  (void)c; (void)eta; (void)nu; (void)z; (void)ref; (void)dbar;
  return NAN;
}

static double sgn(double x) { return (x > 0.0) - (x < 0.0); }

/* PID conditional integration: ż as PidController.integrator_rate after allocate(). */
static void anti_windup(const mpbc_ctx *c, const double *tau, const double *u, const double *z,
                        double *zdot) {
  if (!c->b_anti_windup || fault_feasible(c->act, c->n, c->m, c->feasible_rtol, tau, u)) return;
  double k[6];
  mv(c->n, c->b_Ki, z, k);
  for (int i = 0; i < c->n; i++)
    if (sgn(zdot[i]) == sgn(k[i])) zdot[i] = 0.0;
}

/* CTRL_EXTERNAL: the command Python computed for this sample (a user's controller, or
 * the command given to a step-wise simulation); its energy is what Python logged with it.
 * The callback calls the law only in τ mode (ext_thrusters = 0) and only at a sample with
 * a command (ext_ready). */
static int external_control(const mpbc_ctx *c, const double *eta, const double *nu,
                            const double *z, const double *ref, double *tau, double *zdot) {
  (void)eta; (void)nu; (void)z; (void)ref;
  for (int i = 0; i < c->n; i++) {
    tau[i] = c->ext_cmd[i];
    zdot[i] = 0.0;
    if (!isfinite(tau[i])) return ST_NONFINITE;
  }
  return ST_OK;
}

static double external_energy(const mpbc_ctx *c, const double *eta, const double *nu,
                              const double *z, const double *ref, const double *dbar) {
  (void)eta; (void)nu; (void)z; (void)ref; (void)dbar;
  return c->ext_Hd;
}

/* The controller table, indexed by CTRL_* (designated initialisers: a row cannot land on
 * another controller's id). */
static const mpbc_controller CONTROLLERS[] = {
    [CTRL_IDA_PBC] = {ida_pbc_control, ida_pbc_energy, 0},
    [CTRL_PID] = {pid_control, pid_energy, anti_windup},
    [CTRL_BACKSTEPPING] = {bs_control, bs_energy, 0},
    [CTRL_PD] = {pd_control, pid_energy, 0},
    [CTRL_EXTERNAL] = {external_control, external_energy, 0},
};
#define N_CONTROLLERS ((int)(sizeof CONTROLLERS / sizeof CONTROLLERS[0]))
#define MPBC_ONE(cname, value, pyname) +1
_Static_assert(N_CONTROLLERS == 0 MPBC_CONTROLLER_LIST(MPBC_ONE),
               "one row of CONTROLLERS per member of MPBC_CONTROLLER_LIST");

const mpbc_controller *controller_of(const mpbc_ctx *c) {
  if (c->ctrl_type < 0 || c->ctrl_type >= N_CONTROLLERS || !CONTROLLERS[c->ctrl_type].law)
    return 0;
  return &CONTROLLERS[c->ctrl_type];
}

/* The control law of c->ctrl_type; ST_CONTROLLER for an unknown type. */
int control(const mpbc_ctx *c, const double *eta, const double *nu, const double *z,
            const double *ref, double *tau, double *zdot) {
  const mpbc_controller *k = controller_of(c);
  if (!k) return ST_CONTROLLER;
  return k->law(c, eta, nu, z, ref, tau, zdot);
}

/* The energy of c->ctrl_type (NaN for an unknown type). */
double control_energy(const mpbc_ctx *c, const double *eta, const double *nu, const double *z,
                      const double *ref, const double *dbar) {
  const mpbc_controller *k = controller_of(c);
  if (!k) return NAN;
  return k->energy(c, eta, nu, z, ref, dbar);
}

/* The after-allocation hook of c->ctrl_type, if it has one. */
void control_after_allocation(const mpbc_ctx *c, const double *tau, const double *u,
                              const double *z, double *zdot) {
  const mpbc_controller *k = controller_of(c);
  if (k && k->after_allocation) k->after_allocation(c, tau, u, z, zdot);
}
