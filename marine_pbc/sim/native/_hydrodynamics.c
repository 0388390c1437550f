/*
 * Hydrodynamics of the fast path (marine_pbc/physics/hydrodynamics.py, the oracle, same formulas
 * and operation order):
 *   - coriolis (Fossen Thm 3.2 / eq. 6.43) and damping D(ν) = D_L + Σ v |ν_k| e_i e_jᵀ;
 *   - the controller's design model in its n DOFs: the restoring force G(η) (Fossen 4.6)
 *     and (C(ν) + D(ν)) x, used by IDA-PBC (39), PID and backstepping;
 *   - the simulated vehicle's body-frame water force of the exact added-mass method
 *     (docs/added-mass.md), in a current (Fossen 2021, ch. 10) with ν_r = ν − [Rᵀ v_c^n; 0]:
 *       f_b = −M_A (Ė q̇ − ν̇_c) − C_A(ν_r)ν_r − D(ν_r)ν_r + buoyancy,
 *       Ė q̇ = [−ω × ν₁; 0],  ν̇_c = [−ω × Rᵀ v_c^n + Rᵀ v̇_c^n; 0].
 */
#include "_internal.h"

/* C(ν) of a symmetric 6×6 inertia M (Fossen Thm 3.2 / eq. 6.43), 6×6. */
void coriolis(const double *M, const double *nu, double *C) {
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
void damping(const double *D_lin, int nq, const int *qi, const int *qj, const int *qk,
                    const double *qv, const double *nu, double *D) {
  memcpy(D, D_lin, sizeof(double) * 36);
  for (int q = 0; q < nq; q++) D[qi[q] * 6 + qj[q]] += qv[q] * fabs(nu[qk[q]]);
}


/* The design model's restoring force G(η) in the n DOFs (Fossen 4.6: −[f_g + f_b;
 * r_g × f_g + r_b × f_b]; zero in the plane). */
void design_restoring(const mpbc_ctx *c, const double *eta, double *g) {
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
void design_cd(const mpbc_ctx *c, const double *nu, const double *x, double *out) {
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

/* The simulated vehicle's body-frame water force f_b (6) at the body velocity ν₆ and the
 * attitude R (body -> NED, row-major), without the disturbance τd:
 *   f_b = −M_A (Ė q̇ − ν̇_c) − (C_A(ν_r) + D(ν_r)) ν_r + [Rᵀ(0, 0, −B); r_b × (.)];
 * cur = v_c^n [3], v̇_c^n [3] in NED, or NULL in still water (ν_r = ν, ν̇_c = 0). */
void water_force(const mpbc_ctx *c, const double *R, const double *nu6, const double *cur,
                 double *fb) {
  double om_x_nu[3], edq[6] = {0.0}, nu_r[6], ncd[3] = {0.0}, CD[36], Dm[36];
  memcpy(nu_r, nu6, sizeof nu_r);
  if (cur) { /* ν_r = ν − [Rᵀ v_c^n; 0], ν̇_c = [−ω × v_c + Rᵀ v̇_c^n; 0] */
    double vc[3], vcd[3], w_x_vc[3];
    for (int i = 0; i < 3; i++) {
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
