/*
 * The IDA-PBC controller of the fast path (marine_pbc/control/ida_pbc.py IdaPbcController, the
 * oracle): the control law (39), the integral action (40) and the closed-loop energy H_d
 * (42) with α (49), term by term in the numpy order.  The constants (M, S11 ∇²Vd, M K_I,
 * (S22 + S33ᵀ) K_I and its inverse, ...) are computed by numpy and copied into the
 * context (marine_pbc/sim/native/fast.py), so both paths multiply the same numbers.
 */
#include "_internal.h"

/* τc (39) and ζ̇ (40) at the measured state; ST_SINGULAR within the pitch margin (6 DOF). */
int ida_pbc_control(const mpbc_ctx *c, const double *eta, const double *nu, const double *zeta,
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
double ida_pbc_energy(const mpbc_ctx *c, const double *eta, const double *nu, const double *zeta,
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
