/*
 * Kinematics of the fast path: the rotation R(Θ), the paper's J(η) (12) and its inverse,
 * and d/dt J⁻¹ along η̇.  The same formulas, in the same operation order, as
 * marine_pbc/physics/kinematics.py (rotation, J, J_inv, J_inv_dot), the oracle.
 * Matrices are row-major; n×n ones compact (stride n).
 */
#include "_internal.h"

/* R(Θ) = Rz(ψ) Ry(θ) Rx(φ), body -> NED (Fossen eq. 2.18). */
void rotation(double phi, double theta, double psi, double *R) {
  double cf = cos(phi), sf = sin(phi), ct = cos(theta), st = sin(theta);
  double cp = cos(psi), sp = sin(psi);
  R[0] = cp * ct; R[1] = -sp * cf + cp * st * sf; R[2] = sp * sf + cp * cf * st;
  R[3] = sp * ct; R[4] = cp * cf + sf * st * sp;  R[5] = -cp * sf + st * sp * cf;
  R[6] = -st;     R[7] = ct * sf;                 R[8] = ct * cf;
}

/* J(η) and J(η)⁻¹ (eq. 12; Fossen 2.40), n×n compact. */
void kin_J(int n, const double *eta, double *J, double *Ji) {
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
void kin_Jinv_dot(int n, const double *eta, const double *eta_dot, double *out) {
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
