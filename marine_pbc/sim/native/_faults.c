/*
 * Thruster faults of the fast path (its own translation unit; see _internal.h).
 *
 * A verbatim port of marine_pbc/actuation/faults.py: at the first call of a step (time t_k) the
 * active flags start ≤ t_k < end and the stuck forces (value, or the force applied at the
 * last step's first call) are set (fault_begin); the thruster model's forces become the
 * applied ones (fault_apply: lost 0, stuck f_s, efficiency value·f, in list order); a
 * fault-aware allocation (fault_allocate) subtracts the stuck forces B_k f_s from τ and
 * allocates with the mpbc_act of the current fault state, filled by Python from numpy's
 * Allocator of B_f (faults.FaultAwareAllocator), so both paths use the same matrices.
 * mpbc_faults is declared in _mpbc.h (MPBC_FAULTS_FIELDS); _native.Faults mirrors it, checked field by field.
 */
#include "_internal.h"

/* FaultSet.begin_step */
void fault_begin(mpbc_act *a, double t) {
  mpbc_faults *F = a->faults;
  if (!F) return;
  int mask = 0;
  for (int i = 0; i < F->n_f; i++) {
    F->flags[i] = F->start[i] <= t && t < F->end[i];
    if (F->flags[i]) mask |= 1 << i;
    if (F->flags[i] && F->kind[i] == FLT_STUCK && !F->latched[i]) {
      F->held[i] = F->has_value[i] ? F->value[i] : F->last[F->thr[i]];
      F->latched[i] = 1;
    }
  }
  F->state = 0;
  for (int s = 0; s < F->n_states; s++)
    if (F->state_mask[s] == mask) { F->state = s; break; }
}

/* FaultSet.apply, in place */
void fault_apply(mpbc_act *a, int m, int first, double *force) {
  mpbc_faults *F = a->faults;
  if (!F) return;
  for (int i = 0; i < F->n_f; i++) {
    if (!F->flags[i]) continue;
    int k = F->thr[i];
    if (F->kind[i] == FLT_LOST) force[k] = 0.0;
    else if (F->kind[i] == FLT_STUCK) force[k] = F->held[i];
    else force[k] = F->value[i] * force[k];
  }
  if (first && a->commit)
    for (int k = 0; k < m; k++) F->last[k] = force[k];
}

/* τ − B_k f_s over the active stuck faults k (FaultAwareAllocator.allocate) */
static void fault_tau(const mpbc_act *a, int n, int m, const double *tau, double *t2) {
  const mpbc_faults *F = a->faults;
  for (int i = 0; i < n; i++) t2[i] = tau[i];
  for (int f = 0; f < F->n_f; f++)
    if (F->flags[f] && F->kind[f] == FLT_STUCK)
      for (int i = 0; i < n; i++) t2[i] = t2[i] - a->B[i * m + F->thr[f]] * F->held[f];
}

/* FaultAwareAllocator.allocate (or the plain allocator) */
void fault_allocate(const mpbc_act *a, int n, int m, const double *tau, double *u) {
  const mpbc_faults *F = a->faults;
  if (!F || !F->aware) { allocate(a, n, m, tau, u); return; }
  double t2[6];
  fault_tau(a, n, m, tau, t2);
  allocate(&F->alloc[F->state], n, m, t2, u);
}

/* The ``feasible`` flag of FaultAwareAllocator.allocate (or of the plain allocator) */
int fault_feasible(const mpbc_act *a, int n, int m, double rtol, const double *tau,
                   const double *u) {
  const mpbc_faults *F = a->faults;
  if (!F || !F->aware) return alloc_feasible(a, n, m, rtol, tau, u);
  double t2[6];
  fault_tau(a, n, m, tau, t2);
  return alloc_feasible(&F->alloc[F->state], n, m, rtol, t2, u);
}
