/*
 * Thrust allocation of the fast path (its own translation unit; see _internal.h).
 *
 * A line-by-line port of marine_pbc/actuation/allocation.py (the oracle):
 *   pseudo_inverse:  u = B⁺ τ;
 *   saturate:        minimise ‖B u − τ‖₂ over lo ≤ u ≤ hi, the minimum-‖u‖ minimiser:
 *     B⁺τ when it is within the box (clipped to it); else phase 1, a bounded-variable
 *     least-squares active-set method (Allocator._bvls: same state rules, same iteration
 *     caps 20 m + 20 and m + 1, same tie-breaking: first index of the min / max), then
 *     phase 2, the minimum-norm point u₁ + N y over the null space (Allocator._min_norm).
 * The pseudo-inverses of the column subsets the active set meets are numpy's own
 * (Allocator._pinv_of), precomputed by fast.py for every subset (table indexed by the
 * bit mask of the free thrusters), so both paths step through the same numbers; B⁺,
 * N (orthonormal basis of null B) and the tolerances also come from the Allocator.
 */
#include "_internal.h"

/* MPBC_TINY_REL (_mpbc.h): the literal 1e-12 of Allocator._min_norm */

/* u = B⁺ τ (m × n, row-major). */
static void alloc_pinv(const mpbc_act *a, int n, int m, const double *tau, double *u) {
  for (int k = 0; k < m; k++) {
    double s = 0.0;
    for (int i = 0; i < n; i++) s += a->B_pinv[k * n + i] * tau[i];
    u[k] = s;
  }
}

/* Phase 1 (Allocator._bvls): a minimiser of ‖B u − τ‖ over the box, from u0 = B⁺τ. */
static void alloc_bvls(const mpbc_act *a, int n, int m, const double *tau, const double *u0,
                       double *u) {
  const double *B = a->B, *lo = a->lo, *hi = a->hi;
  int state[MPBC_MAXM];
  for (int j = 0; j < m; j++) {
    state[j] = 0;
    if (u0[j] <= lo[j]) state[j] = -1;
    if (u0[j] >= hi[j]) state[j] = 1;
    if (a->fixed[j]) state[j] = 1;
    u[j] = u0[j] < lo[j] ? lo[j] : (u0[j] > hi[j] ? hi[j] : u0[j]); /* np.clip */
  }
  const double kkt_scale = a->kkt_rtol * a->norm_B;
  double tt = 0.0;
  for (int i = 0; i < n; i++) tt += tau[i] * tau[i];
  const double scale_tau = sqrt(tt);
  for (int outer = 0; outer < 20 * m + 20; outer++) {
    for (int inner = 0; inner < m + 1; inner++) {
      int mask = 0, nfree = 0, fidx[MPBC_MAXM];
      for (int j = 0; j < m; j++)
        if (state[j] == 0) { mask |= 1 << j; fidx[nfree++] = j; }
      if (!nfree) break;
      double r[6], d[MPBC_MAXM], z[MPBC_MAXM];
      for (int i = 0; i < n; i++) {
        double s = 0.0;
        for (int j = 0; j < m; j++) s += B[i * m + j] * u[j];
        r[i] = tau[i] - s;
      }
      const double *P = a->pinv_tab + (long)mask * m * n;
      for (int j = 0; j < m; j++) d[j] = 0.0;
      for (int q = 0; q < nfree; q++) {
        double s = 0.0;
        for (int i = 0; i < n; i++) s += P[q * n + i] * r[i];
        d[fidx[q]] = s;
      }
      int any = 0, over[MPBC_MAXM], under[MPBC_MAXM];
      for (int j = 0; j < m; j++) {
        z[j] = u[j] + d[j];
        over[j] = state[j] == 0 && z[j] > hi[j];
        under[j] = state[j] == 0 && z[j] < lo[j];
        any |= over[j] | under[j];
      }
      if (!any) {
        for (int j = 0; j < m; j++) {
          int fr = state[j] == 0;
          u[j] = z[j];
          if (fr && z[j] >= hi[j]) state[j] = 1;
          if (fr && z[j] <= lo[j]) state[j] = -1;
        }
        break;
      }
      int jmin = 0;
      double amin = INFINITY;
      for (int j = 0; j < m; j++) {
        double aj = INFINITY;
        if (over[j]) aj = (hi[j] - u[j]) / d[j];
        if (under[j]) aj = (lo[j] - u[j]) / d[j];
        if (aj < amin) { amin = aj; jmin = j; }
      }
      double alpha = amin < 0.0 ? 0.0 : amin;
      if (alpha > 1.0) alpha = 1.0;
      int hit_hi[MPBC_MAXM], hit_lo[MPBC_MAXM], fr[MPBC_MAXM];
      for (int j = 0; j < m; j++) {
        fr[j] = state[j] == 0;
        u[j] = u[j] + alpha * d[j];
        hit_hi[j] = fr[j] && u[j] >= hi[j];
        hit_lo[j] = fr[j] && u[j] <= lo[j];
      }
      if (over[jmin]) hit_hi[jmin] = 1; else hit_lo[jmin] = 1;
      for (int j = 0; j < m; j++) if (hit_hi[j]) u[j] = hi[j];
      for (int j = 0; j < m; j++) if (hit_lo[j]) u[j] = lo[j];
      for (int j = 0; j < m; j++) if (hit_hi[j]) state[j] = 1;
      for (int j = 0; j < m; j++) if (hit_lo[j]) state[j] = -1;
    }
    /* KKT check on the bound entries */
    double r[6], uu = 0.0;
    for (int i = 0; i < n; i++) {
      double s = 0.0;
      for (int j = 0; j < m; j++) s += B[i * m + j] * u[j];
      r[i] = s - tau[i];
    }
    for (int j = 0; j < m; j++) uu += u[j] * u[j];
    const double tol = kkt_scale * (scale_tau + a->norm_B * sqrt(uu));
    int kmax = 0;
    double vmax = -INFINITY;
    for (int j = 0; j < m; j++) {
      double g = 0.0;
      for (int i = 0; i < n; i++) g += B[i * m + j] * r[i];
      double v = a->fixed[j] ? 0.0 : g * (double)state[j];
      if (v > vmax) { vmax = v; kmax = j; }
    }
    if (vmax <= tol) break;
    state[kmax] = 0;
  }
}

/* Allocator._snap: clip to the box, entries within rounding of a bound put on it. */
static void alloc_snap(const mpbc_act *a, int m, double *u) {
  for (int j = 0; j < m; j++) {
    double v = u[j] > a->lo[j] ? u[j] : a->lo[j];
    v = v < a->hi[j] ? v : a->hi[j];
    if (v <= a->lo[j] + a->bound_tol) v = a->lo[j];
    if (v >= a->hi[j] - a->bound_tol) v = a->hi[j];
    u[j] = v;
  }
}

/* Solve G x = h (k ≤ MPBC_MAXM): closed forms for 1×1 and 2×2 as _solve_small, else
 * Cholesky (G = Aw Awᵀ is symmetric positive semi-definite).  Returns 0 if singular. */
static int alloc_solve_small(int k, const double *G, const double *h, double *x) {
  if (k == 1) {
    if (G[0] <= 0.0) return 0;
    x[0] = h[0] / G[0];
    return 1;
  }
  if (k == 2) {
    double det = G[0] * G[3] - G[1] * G[2];
    if (fabs(det) <= 1e-12 * (G[0] * G[3])) return 0;
    x[0] = (G[3] * h[0] - G[1] * h[1]) / det;
    x[1] = (G[0] * h[1] - G[2] * h[0]) / det;
    return 1;
  }
  double L[MPBC_MAXM * MPBC_MAXM];
  memcpy(L, G, sizeof(double) * k * k);
  if (mju_cholFactor(L, k, 0.0) != k) return 0;
  mju_cholSolve(x, L, h, k);
  return 1;
}

/* Phase 2 (Allocator._min_norm): u = u₁ + N y*, y* = argmin ½‖y − y_t‖², A y ≤ b. */
static void alloc_min_norm(const mpbc_act *a, int m, const double *u1, double *u) {
  const int k = a->k_null;
  const double *N = a->N;
  if (k == 0) { memcpy(u, u1, sizeof(double) * m); return; }
  double y_t[MPBC_MAXM], A[2 * MPBC_MAXM * MPBC_MAXM], b[2 * MPBC_MAXM];
  for (int c = 0; c < k; c++) {
    double s = 0.0;
    for (int j = 0; j < m; j++) s += u1[j] * N[j * k + c];
    y_t[c] = -s;
  }
  /* rows ±N_j of the thrusters with null-space freedom; infinite bounds dropped */
  int rows = 0, keep[MPBC_MAXM], nk = 0;
  for (int j = 0; j < m; j++) if (a->null_row[j]) keep[nk++] = j;
  for (int side = 0; side < 2; side++)
    for (int q = 0; q < nk; q++) {
      int j = keep[q];
      double bb = side == 0 ? a->hi[j] - u1[j] : u1[j] - a->lo[j];
      if (!isfinite(bb)) continue;
      for (int c = 0; c < k; c++) A[rows * k + c] = side == 0 ? N[j * k + c] : -N[j * k + c];
      b[rows++] = bb > 0.0 ? bb : 0.0;
    }
  if (k == 1) {
    double upper = INFINITY, lower = -INFINITY;
    int has_pos = 0, has_neg = 0;
    for (int r = 0; r < rows; r++) {
      double ar = A[r], q = b[r] / ar;
      if (ar > 0.0) { upper = has_pos ? (q < upper ? q : upper) : q; has_pos = 1; }
      if (ar < 0.0) { lower = has_neg ? (q > lower ? q : lower) : q; has_neg = 1; }
    }
    double y = y_t[0] > lower ? y_t[0] : lower;
    y = y < upper ? y : upper;
    for (int j = 0; j < m; j++) u[j] = u1[j] + N[j] * y;
    alloc_snap(a, m, u);
    return;
  }
  double y[MPBC_MAXM] = {0.0}, yn = 0.0;
  int W[MPBC_MAXM], nw = 0;
  for (int c = 0; c < k; c++) yn += y_t[c] * y_t[c];
  const double t1 = MPBC_TINY_REL * (1.0 + sqrt(yn)), tiny2 = t1 * t1;
  for (int it = 0; it < 10 * (k + rows); it++) {
    double lam[MPBC_MAXM], y_star[MPBC_MAXM];
    if (nw) {
      double G[MPBC_MAXM * MPBC_MAXM], h[MPBC_MAXM];
      for (int p = 0; p < nw; p++) {
        double s = 0.0;
        for (int c = 0; c < k; c++) s += A[W[p] * k + c] * y_t[c];
        h[p] = s - b[W[p]];
        for (int q = 0; q < nw; q++) {
          double g = 0.0;
          for (int c = 0; c < k; c++) g += A[W[p] * k + c] * A[W[q] * k + c];
          G[p * nw + q] = g;
        }
      }
      if (!alloc_solve_small(nw, G, h, lam)) break; /* dependent working set (rounding) */
      for (int c = 0; c < k; c++) {
        double s = 0.0;
        for (int p = 0; p < nw; p++) s += lam[p] * A[W[p] * k + c];
        y_star[c] = y_t[c] - s;
      }
    } else {
      memcpy(y_star, y_t, sizeof(double) * k);
    }
    double dvec[MPBC_MAXM], dd = 0.0;
    for (int c = 0; c < k; c++) { dvec[c] = y_star[c] - y[c]; dd += dvec[c] * dvec[c]; }
    if (nw == k || dd <= tiny2) {
      memcpy(y, y_star, sizeof(double) * k);
      if (!nw) break;
      int imin = 0;
      for (int p = 1; p < nw; p++) if (lam[p] < lam[imin]) imin = p;
      if (lam[imin] >= 0.0) break;
      for (int p = imin; p < nw - 1; p++) W[p] = W[p + 1];
      nw--;
      continue;
    }
    const double bt = MPBC_TINY_REL * sqrt(dd);
    int jbest = -1;
    double sbest = INFINITY;
    for (int r = 0; r < rows; r++) {
      int inW = 0;
      for (int p = 0; p < nw; p++) inW |= W[p] == r;
      double Ad = 0.0, Ay = 0.0;
      for (int c = 0; c < k; c++) { Ad += A[r * k + c] * dvec[c]; Ay += A[r * k + c] * y[c]; }
      if (inW || !(Ad > bt)) continue;
      double st = (b[r] - Ay) / Ad;
      if (jbest < 0 || st < sbest) { sbest = st; jbest = r; }
    }
    if (jbest < 0) { memcpy(y, y_star, sizeof(double) * k); continue; }
    if (sbest >= 1.0) {
      memcpy(y, y_star, sizeof(double) * k);
    } else {
      double al = sbest > 0.0 ? sbest : 0.0;
      for (int c = 0; c < k; c++) y[c] = y[c] + al * dvec[c];
      W[nw++] = jbest;
    }
  }
  for (int j = 0; j < m; j++) {
    double s = 0.0;
    for (int c = 0; c < k; c++) s += N[j * k + c] * y[c];
    u[j] = u1[j] + s;
  }
  alloc_snap(a, m, u);
}

/* Allocator.allocate (the thruster forces only; the feasibility flag is not needed). */
void allocate(const mpbc_act *a, int n, int m, const double *tau, double *u) {
  alloc_pinv(a, n, m, tau, u);
  if (!a->saturate) return;
  double clipped[MPBC_MAXM], dev = 0.0;
  for (int j = 0; j < m; j++) {
    double v = u[j] > a->lo[j] ? u[j] : a->lo[j]; /* np.minimum(np.maximum(u, lo), hi) */
    clipped[j] = v < a->hi[j] ? v : a->hi[j];
    double e = clipped[j] - u[j];
    dev += e * e;
  }
  if (dev <= a->bound_tol2) { memcpy(u, clipped, sizeof(double) * m); return; }
  double u0[MPBC_MAXM], u1[MPBC_MAXM];
  memcpy(u0, u, sizeof(double) * m);
  alloc_bvls(a, n, m, tau, u0, u1);
  alloc_min_norm(a, m, u1, u);
}

/* Allocator.allocate's ``feasible`` for the returned u: within the box (saturate mode:
 * always) and ‖B u − τ‖ ≤ rtol (‖τ‖ + ‖B‖₂ ‖u‖) (Allocator._reaches). */
int alloc_feasible(const mpbc_act *a, int n, int m, double rtol, const double *tau,
                   const double *u) {
  if (!a->saturate) {
    double dev = 0.0;
    for (int j = 0; j < m; j++) {
      double v = u[j] > a->lo[j] ? u[j] : a->lo[j];
      v = v < a->hi[j] ? v : a->hi[j];
      dev += (v - u[j]) * (v - u[j]);
    }
    if (!(dev <= a->bound_tol2)) return 0;
  }
  double rr = 0.0, tt = 0.0, uu = 0.0;
  for (int i = 0; i < n; i++) {
    double r = 0.0;
    for (int j = 0; j < m; j++) r += a->B[i * m + j] * u[j];
    r -= tau[i];
    rr += r * r;
    tt += tau[i] * tau[i];
  }
  for (int j = 0; j < m; j++) uu += u[j] * u[j];
  double scale = rtol * (sqrt(tt) + a->norm_B * sqrt(uu));
  return rr <= scale * scale;
}
