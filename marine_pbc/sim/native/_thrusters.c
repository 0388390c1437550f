/*
 * The thruster model of the fast path (its own translation unit; see _internal.h).
 *
 * mpbc_act holds the allocation constants (see _allocation.c) and the thruster model,
 * a verbatim port of marine_pbc/actuation/thrusters.py (same formulas, same operation order, so
 * the same bits): the allocator's force u → command c = F⁻¹(clip(u)) clipped to
 * [c_lo, c_hi] → dead band (|c| < δ: 0) → F(c) → rate limit (state s per thruster, the
 * force at the step's start: at the first call f = clip(f⁰, s ± R h), s ← f unless this
 * is the final row; at later stages f = clip(f⁰, s ± R (t − t_k))) → ctrl.
 * mpbc_act is declared in _mpbc.h (MPBC_ACT_FIELDS); _native.Act mirrors it, checked field by field.
 */
#include "_internal.h"


static double t200_force(double V) {
  double V2 = V * V;
  return V * (8.9 + V2 * (176.0 + V2 * (-404.1 + V2 * (389.9 + V2 * -140.3))));
}

static double t200_slope(double V) {
  double V2 = V * V;
  return 8.9 + V2 * (528.0 + V2 * (-2020.5 + V2 * (2729.3 + V2 * -1262.7)));
}

/* thrusters.t200_inverse: safeguarded Newton (rtsafe) on [lo, hi]. */
static double t200_inverse(double f, double lo, double hi) {
  if (f <= t200_force(lo)) return lo;
  if (f >= t200_force(hi)) return hi;
  double x = f / 8.9;
  if (!(lo < x && x < hi)) x = 0.5 * (lo + hi);
  double dx_old = hi - lo;
  for (int it = 0; it < MPBC_INV_ITER; it++) {
    double r = t200_force(x) - f;
    if (r == 0.0) break;
    if (r > 0.0) hi = x; else lo = x;
    double dx = r / t200_slope(x);
    double xn = x - dx;
    if (!(lo < xn && xn < hi && fabs(dx) <= 0.5 * fabs(dx_old))) {
      xn = 0.5 * (lo + hi);
      dx = x - xn;
    }
    if (xn == x) break;
    dx_old = dx;
    x = xn;
  }
  return x;
}

static double pymax(double a, double b) { return b > a ? b : a; } /* Python max(a, b) */
static double pymin(double a, double b) { return b < a ? b : a; } /* Python min(a, b) */

static int table_segment(const double *xs, int npts, double x) {
  int a = 0, b = npts - 2;
  while (a < b) {
    int mid = (a + b + 1) / 2;
    if (xs[mid] <= x) a = mid; else b = mid - 1;
  }
  return a;
}

static double table_force(const mpbc_act *a, double c) {
  c = pymin(pymax(c, a->tab_c[0]), a->tab_c[a->n_pts - 1]);
  int i = table_segment(a->tab_c, a->n_pts, c);
  double c0 = a->tab_c[i], c1 = a->tab_c[i + 1], f0 = a->tab_f[i], f1 = a->tab_f[i + 1];
  return f0 + (f1 - f0) * ((c - c0) / (c1 - c0));
}

static double table_inverse(const mpbc_act *a, double f, double lo, double hi) {
  f = pymin(pymax(f, a->tab_f[0]), a->tab_f[a->n_pts - 1]);
  int i = table_segment(a->tab_f, a->n_pts, f);
  double c0 = a->tab_c[i], c1 = a->tab_c[i + 1], f0 = a->tab_f[i], f1 = a->tab_f[i + 1];
  double c = c0 + (c1 - c0) * ((f - f0) / (f1 - f0));
  return pymin(pymax(c, lo), hi);
}

static double thr_curve(const mpbc_act *a, double c) {
  if (a->model == THR_T200) return t200_force(c);
  if (a->model == THR_TABLE) return table_force(a, c);
  return c;
}

/* ThrusterModel.command */
static double thr_command(const mpbc_act *a, double u, int k) {
  if (u <= a->frc_lo[k]) return a->cmd_lo[k];
  if (u >= a->frc_hi[k]) return a->cmd_hi[k];
  if (a->model == THR_T200) return t200_inverse(u, a->cmd_lo[k], a->cmd_hi[k]);
  if (a->model == THR_TABLE) return table_inverse(a, u, a->cmd_lo[k], a->cmd_hi[k]);
  return u;
}

/* ThrusterModel.apply: commands and forces of m thrusters at one callback call. */
void thr_apply(mpbc_act *a, int m, const double *u, int first, double elapsed, double h,
               double *cmd, double *force) {
  for (int k = 0; k < m; k++) {
    double c = thr_command(a, u[k], k);
    double f = fabs(c) < a->dead_band ? 0.0 : thr_curve(a, c);
    if (a->has_rate) {
      double s = a->rate_state[k];
      double span = first ? a->rate_limit * h : a->rate_limit * elapsed;
      f = pymin(pymax(f, s - span), s + span);
      if (first && a->commit) a->rate_state[k] = f;
    }
    cmd[k] = c;
    force[k] = f;
  }
}
