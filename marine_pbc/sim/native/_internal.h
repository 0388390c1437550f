/*
 * The fast path's internal declarations: the functions one .c file of the library calls in
 * another, and the tiny linear-algebra helpers every file shares.
 *
 * Every .c file of marine_pbc/sim is compiled in ONE compiler invocation into the one
 * shared library (marine_pbc/sim/native/_build.py).  The functions declared here are
 * MPBC_HIDDEN: visible between the files, not exported by the library, which exports only
 * the mpbc_* entry points (_mpbc.h).  The helpers below are static inline so the hot loops
 * stay inlined in every file that uses them.
 *
 * Who defines what:
 *   _kinematics.c     rotation, kin_J, kin_Jinv_dot            (the paper's (12); Fossen 2.18-2.40)
 *   _hydrodynamics.c  coriolis, damping, design_restoring,     (Fossen 3.2, 4.6, 6.43, ch. 10)
 *                     design_cd, water_force
 *   _ida_pbc.c        ida_pbc_control, ida_pbc_energy           (the paper's (39)-(40), (42))
 *   _controllers.c    pid_*, bs_*, the controller table, control, control_energy
 *   _thrusters.c      thr_apply
 *   _allocation.c     allocate, alloc_feasible
 *   _faults.c         fault_begin, fault_apply, fault_allocate, fault_feasible
 *   _fastpath.c       the state, the callback, the run/finish and per-stage entry points
 *   _layout.c         the exported field, enum and constant tables
 */
#ifndef MPBC_INTERNAL_H
#define MPBC_INTERNAL_H

#include <math.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "_mpbc.h" /* limits, enums, the context structures (X-macro lists) */

#define MPBC_HIDDEN __attribute__((visibility("hidden")))

#define MPBC_PI 3.14159265358979323846 /* rounds to numpy.pi */

/* ------------------------------------------------------------------ small linear algebra */

static inline void mv(int n, const double *A, const double *x, double *y) { /* y = A x */
  for (int i = 0; i < n; i++) {
    double s = 0.0;
    for (int k = 0; k < n; k++) s += A[i * n + k] * x[k];
    y[i] = s;
  }
}

static inline void mtv(int n, const double *A, const double *x, double *y) { /* y = Aᵀ x */
  for (int i = 0; i < n; i++) {
    double s = 0.0;
    for (int k = 0; k < n; k++) s += A[k * n + i] * x[k];
    y[i] = s;
  }
}

static inline void mm(int n, const double *A, const double *B, double *C) { /* C = A B */
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      double s = 0.0;
      for (int k = 0; k < n; k++) s += A[i * n + k] * B[k * n + j];
      C[i * n + j] = s;
    }
}

static inline void cross(const double *a, const double *b, double *c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/* ------------------------------------------------------------------ _kinematics.c */

/* R(Θ) = Rz(ψ) Ry(θ) Rx(φ), body -> NED (Fossen eq. 2.18). */
MPBC_HIDDEN void rotation(double phi, double theta, double psi, double *R);
/* J(η) and J(η)⁻¹ (the paper's (12); Fossen 2.40), n×n compact. */
MPBC_HIDDEN void kin_J(int n, const double *eta, double *J, double *Ji);
/* d/dt J⁻¹ along η̇ (= −J⁻¹ J̇ J⁻¹), n×n compact. */
MPBC_HIDDEN void kin_Jinv_dot(int n, const double *eta, const double *eta_dot, double *out);

/* ------------------------------------------------------------------ _hydrodynamics.c */

/* C(ν) of a symmetric 6×6 inertia M (Fossen Thm 3.2 / eq. 6.43), 6×6. */
MPBC_HIDDEN void coriolis(const double *M, const double *nu, double *C);
/* D(ν) = D_L + Σ v |ν_k| e_i e_jᵀ, 6×6. */
MPBC_HIDDEN void damping(const double *D_lin, int nq, const int *qi, const int *qj,
                         const int *qk, const double *qv, const double *nu, double *D);
/* The design model's restoring force G(η) in the n DOFs (Fossen 4.6). */
MPBC_HIDDEN void design_restoring(const mpbc_ctx *c, const double *eta, double *g);
/* (C(ν) + D(ν)) x of the design model in the n DOFs. */
MPBC_HIDDEN void design_cd(const mpbc_ctx *c, const double *nu, const double *x, double *out);
/* The simulated vehicle's body-frame water force (6) at body velocity ν₆ and attitude R
 * (body -> NED), without τd; cur: v_c^n [3], v̇_c^n [3] (NED), or NULL in still water. */
MPBC_HIDDEN void water_force(const mpbc_ctx *c, const double *R, const double *nu6,
                             const double *cur, double *fb);

/* ------------------------------------------------------------------ controllers */

/* A control law: τ and ζ̇ (n each) at the measured state; returns ST_OK or the failure. */
typedef int (*mpbc_law_fn)(const mpbc_ctx *c, const double *eta, const double *nu,
                           const double *z, const double *ref, double *tau, double *zdot);
/* Its energy (logged as H_d): the true state, ref = η*, η̇*, d̄ for IDA-PBC's α (49). */
typedef double (*mpbc_energy_fn)(const mpbc_ctx *c, const double *eta, const double *nu,
                                 const double *z, const double *ref, const double *dbar);
/* After the allocation u of τ: adjust ζ̇ (PID anti-windup); NULL: nothing to do. */
typedef void (*mpbc_after_fn)(const mpbc_ctx *c, const double *tau, const double *u,
                              const double *z, double *zdot);

/* One row of the controller table (_controllers.c), indexed by CTRL_*. */
typedef struct {
  mpbc_law_fn law;
  mpbc_energy_fn energy;
  mpbc_after_fn after_allocation;
} mpbc_controller;

/* _ida_pbc.c */
MPBC_HIDDEN int ida_pbc_control(const mpbc_ctx *c, const double *eta, const double *nu,
                                const double *zeta, const double *ref, double *tau,
                                double *zdot);
MPBC_HIDDEN double ida_pbc_energy(const mpbc_ctx *c, const double *eta, const double *nu,
                                  const double *zeta, const double *ref, const double *dbar);

/* _controllers.c: the table row of c->ctrl_type (NULL if out of range) and the dispatch */
MPBC_HIDDEN const mpbc_controller *controller_of(const mpbc_ctx *c);
MPBC_HIDDEN int control(const mpbc_ctx *c, const double *eta, const double *nu,
                        const double *z, const double *ref, double *tau, double *zdot);
MPBC_HIDDEN double control_energy(const mpbc_ctx *c, const double *eta, const double *nu,
                                  const double *z, const double *ref, const double *dbar);
MPBC_HIDDEN void control_after_allocation(const mpbc_ctx *c, const double *tau,
                                          const double *u, const double *z, double *zdot);

/* ------------------------------------------------------------------ actuation */

/* _thrusters.c: ThrusterModel.apply, commands and forces of m thrusters at one call. */
MPBC_HIDDEN void thr_apply(mpbc_act *a, int m, const double *u, int first, double elapsed,
                           double h, double *cmd, double *force);

/* _allocation.c: Allocator.allocate (forces only) and its ``feasible`` flag. */
MPBC_HIDDEN void allocate(const mpbc_act *a, int n, int m, const double *tau, double *u);
MPBC_HIDDEN int alloc_feasible(const mpbc_act *a, int n, int m, double rtol,
                               const double *tau, const double *u);

/* _faults.c: FaultSet.begin_step / apply, FaultAwareAllocator.allocate / feasible. */
MPBC_HIDDEN void fault_begin(mpbc_act *a, double t);
MPBC_HIDDEN void fault_apply(mpbc_act *a, int m, int first, double *force);
MPBC_HIDDEN void fault_allocate(const mpbc_act *a, int n, int m, const double *tau, double *u);
MPBC_HIDDEN int fault_feasible(const mpbc_act *a, int n, int m, double rtol, const double *tau,
                               const double *u);

#endif /* MPBC_INTERNAL_H */
