/*
 * The native fast path's public header: limits and shared constants, enums, the three
 * context structures and the exported entry points.  Structures, enums and constants are
 * each written ONCE as an X-macro list (the pattern of MuJoCo's own mjxmacro.h).  The
 * same lists generate
 *   - the C structures (mpbc_act, mpbc_faults, mpbc_ctx) used by the callback, and
 *   - tables the library exports (mpbc_layout, mpbc_enum, mpbc_constants; _layout.c) so
 *     that Python checks its ctypes mirrors (marine_pbc/sim/native/_native.py) field by field
 *     (name, C type, offset, size), its IntEnums value by value and its constants when the
 *     library is loaded.
 * A field added, removed, reordered or retyped on one side only is a load error, not a
 * silent misread.
 *
 * Field list entries: S(type, name) a scalar, A(type, name, count) an array.
 * Enum list entries: E(C name, value, Python name).  Constant entries: K(Python name, value).
 */
#ifndef MPBC_H
#define MPBC_H

#include <stddef.h>

#define MPBC_MAXM 16   /* thrusters */
#define MPBC_MAXQ 36   /* quadratic damping terms */
#define MPBC_MAXPTS 64 /* points of a user thrust table (thrusters.T200_TABLE_POINTS_MAX) */
#define MPBC_MAXF 16   /* faults of one run (faults.MAX_FAULTS) */
#define MPBC_MAXFS (2 * MPBC_MAXF + 1) /* fault states: none + one per window boundary */

/* |thruster command| at or above this [N] counts as divergence (thrusters give ~1e2 N);
 * the same value as DIVERGENCE_COMMAND in sim/mujoco/simulator.py. */
#define MPBC_MAX_COMMAND 1e6
#define MPBC_INV_ITER 200   /* thrusters.INVERSE_MAX_ITER (T200 inverse, _thrusters.c) */
#define MPBC_TINY_REL 1e-12 /* Allocator._min_norm: the working-set optimum test
                               (tiny2 = (1e-12 (1 + ‖y_t‖))²) and the blocking test
                               (A d > 1e-12 ‖d‖), the same literals as allocation.py */
/* Time tables (mpbc_ctx.tab_*): RK4 has MPBC_RK4_STRIDE entries per step (t, t + h/2,
 * t + h); its four stages read entries MPBC_RK4_ENTRY_0..3 of them. */
#define MPBC_RK4_STRIDE 3
#define MPBC_RK4_ENTRY_0 0 /* t */
#define MPBC_RK4_ENTRY_1 1 /* t + h/2 */
#define MPBC_RK4_ENTRY_2 1 /* t + h/2 */
#define MPBC_RK4_ENTRY_3 2 /* t + h */

/* The constants above that Python must agree with (mpbc_constants; _native.CONSTANTS
 * mirrors them, checked at load).  Entries: K(Python name, value). */
#define MPBC_CONSTANT_LIST(K) \
  K(MAXM, MPBC_MAXM) \
  K(MAXQ, MPBC_MAXQ) \
  K(MAXPTS, MPBC_MAXPTS) \
  K(MAXF, MPBC_MAXF) \
  K(MAXFS, MPBC_MAXFS) \
  K(MAX_COMMAND, MPBC_MAX_COMMAND) \
  K(INVERSE_MAX_ITER, MPBC_INV_ITER) \
  K(TINY_REL, MPBC_TINY_REL) \
  K(RK4_STRIDE, MPBC_RK4_STRIDE) \
  K(RK4_ENTRY_0, MPBC_RK4_ENTRY_0) \
  K(RK4_ENTRY_1, MPBC_RK4_ENTRY_1) \
  K(RK4_ENTRY_2, MPBC_RK4_ENTRY_2) \
  K(RK4_ENTRY_3, MPBC_RK4_ENTRY_3)

/* ------------------------------------------------------------------ enums */

/* Status of a run (mpbc_ctx.status); _native.Status mirrors it. */
#define MPBC_STATUS_LIST(E) \
  E(ST_OK, 0, OK)                 /* running */ \
  E(ST_DIVERGED, 1, DIVERGED)     /* |q̇| ≥ divergence bound or non-finite after a step */ \
  E(ST_SINGULAR, 2, SINGULAR)     /* 6 DOF: measured θ within the margin of ±π/2 */ \
  E(ST_TIME, 3, TIME)             /* d->time differs from the table's stage time */ \
  E(ST_TABLE, 4, TABLE)           /* row outside the filled tables */ \
  E(ST_NONFINITE, 5, NONFINITE)   /* τc not finite */ \
  E(ST_STAGES, 6, STAGES)         /* more callback calls per step than the integrator has */ \
  E(ST_CHOLESKY, 7, CHOLESKY)     /* M_mj + Eᵀ M_A E not positive definite */ \
  E(ST_ROWS, 8, ROWS)             /* record full */ \
  E(ST_NOSAMPLE, 9, NOSAMPLE)     /* sampled mode called before its first sample */ \
  E(ST_MJRESET, 10, MJRESET)      /* MuJoCo found a bad qpos/qvel/qacc/ctrl and reset */ \
  E(ST_COMMAND, 11, COMMAND)      /* thruster command non-finite or beyond MPBC_MAX_COMMAND */ \
  E(ST_CONTROLLER, 12, CONTROLLER) /* ctrl_type is no row of the controller table */

/* Thruster model (mpbc_act.model); _native.ThrusterModelId mirrors it. */
#define MPBC_THRUSTER_LIST(E) \
  E(THR_NONE, 0, NONE)   /* no thruster model */ \
  E(THR_IDEAL, 1, IDEAL) /* command = force */ \
  E(THR_T200, 2, T200)   /* Blue Robotics T200 polynomial fit */ \
  E(THR_TABLE, 3, TABLE) /* user (command, force) table, linear in between */

/* Fault kind (mpbc_faults.kind); _native.FaultKind mirrors it. */
#define MPBC_FAULT_LIST(E) \
  E(FLT_LOST, 0, LOST)             /* zero force */ \
  E(FLT_STUCK, 1, STUCK)           /* holds a force */ \
  E(FLT_EFFICIENCY, 2, EFFICIENCY) /* force × value */

/* Controller (mpbc_ctx.ctrl_type); _native.ControllerType mirrors it. */
#define MPBC_CONTROLLER_LIST(E) \
  E(CTRL_IDA_PBC, 0, IDA_PBC)           /* the paper's (39)-(40) */ \
  E(CTRL_PID, 1, PID)                   /* Fossen (2021) ch. 15 */ \
  E(CTRL_BACKSTEPPING, 2, BACKSTEPPING) /* Fossen (2021) ch. 16 */ \
  E(CTRL_PD, 3, PD)                     /* Fossen (2021) §15.3 without K_i */ \
  E(CTRL_EXTERNAL, 4, EXTERNAL)         /* sampled: the command Python gives at each sample */

#define MPBC_ENUM_MEMBER(cname, value, pyname) cname = value,
enum { MPBC_STATUS_LIST(MPBC_ENUM_MEMBER) };
enum { MPBC_THRUSTER_LIST(MPBC_ENUM_MEMBER) };
enum { MPBC_FAULT_LIST(MPBC_ENUM_MEMBER) };
enum { MPBC_CONTROLLER_LIST(MPBC_ENUM_MEMBER) };

/* ------------------------------------------------------------------ structures */

typedef struct mpbc_faults_s mpbc_faults;
typedef struct mpbc_act_s mpbc_act;

/* Allocation constants (_allocation.c) and the thruster model (_thrusters.c). */
#define MPBC_ACT_FIELDS(S, A) \
  /* ---- allocation (Allocator) ---- */ \
  S(int, saturate)                  /* 0: u = B⁺ τ; 1: box-constrained least squares */ \
  S(int, k_null)                    /* columns of N = m − rank B */ \
  A(double, B, 6 * MPBC_MAXM)       /* n×m */ \
  A(double, B_pinv, MPBC_MAXM * 6)  /* m×n */ \
  A(double, lo, MPBC_MAXM) \
  A(double, hi, MPBC_MAXM) \
  A(int, fixed, MPBC_MAXM)          /* lo == hi */ \
  A(int, null_row, MPBC_MAXM)       /* ‖N_j‖ > RANK_RTOL */ \
  A(double, N, MPBC_MAXM * MPBC_MAXM) /* m×k_null, row-major (stride k_null) */ \
  S(double, norm_B) \
  S(double, bound_tol) \
  S(double, bound_tol2) \
  S(double, kkt_rtol) \
  S(double *, pinv_tab)             /* (2^m, m, n): pinv(B[:, free]) by free mask */ \
  /* ---- thruster model (ThrusterModel) ---- */ \
  S(int, model)                     /* THR_* */ \
  S(int, n_pts) \
  A(double, tab_c, MPBC_MAXPTS) \
  A(double, tab_f, MPBC_MAXPTS) \
  A(double, cmd_lo, MPBC_MAXM) \
  A(double, cmd_hi, MPBC_MAXM) \
  A(double, frc_lo, MPBC_MAXM) \
  A(double, frc_hi, MPBC_MAXM) \
  S(double, dead_band) \
  S(int, has_rate) \
  S(double, rate_limit) \
  A(double, rate_state, MPBC_MAXM) \
  S(int, commit)                    /* 0 while evaluating the final row */ \
  S(double, step_t)                 /* start time of the current step */ \
  S(double *, rec_cmd)              /* (rows, m) record of the commands */ \
  S(mpbc_faults *, faults)          /* thruster faults (_faults.c), NULL: none */

/* Fault windows, their state and the fault-aware allocators (_faults.c). */
#define MPBC_FAULTS_FIELDS(S, A) \
  S(int, n_f) \
  A(int, thr, MPBC_MAXF) \
  A(int, kind, MPBC_MAXF)           /* FLT_* */ \
  A(int, has_value, MPBC_MAXF) \
  A(double, value, MPBC_MAXF) \
  A(double, start, MPBC_MAXF) \
  A(double, end, MPBC_MAXF) \
  A(int, flags, MPBC_MAXF) \
  A(int, latched, MPBC_MAXF) \
  A(double, held, MPBC_MAXF) \
  A(double, last, MPBC_MAXM)        /* applied force at the last step's first call */ \
  S(int, aware) \
  S(int, n_states) \
  S(int, state) \
  A(int, state_mask, MPBC_MAXFS)    /* bit i: fault i active */ \
  S(mpbc_act *, alloc)              /* n_states allocators (Python-owned) */

/* The callback's context (_fastpath.c). Matrices are row-major; n×n ones compact. */
#define MPBC_CTX_FIELDS(S, A) \
  /* ---- layout ---- */ \
  S(int, n)          /* controlled DOFs: 3 (slide x, slide y, hinge z) or 6 (free joint) */ \
  S(int, free_joint) /* 1: free joint (nq 7, nv 6); 0: planar (nq = nv = 3) */ \
  S(int, m)          /* thrusters */ \
  S(int, n_int)      /* ζ integrator actuators (n in continuous mode, 0 in sampled mode) */ \
  S(int, rk4)        /* 1: RK4 (4 calls per step), 0: Euler (1 call) */ \
  S(int, sampled)    /* 0: continuous control; 1: sampled (zero-order hold, Euler ζ) */ \
  S(int, every)      /* sampled: control period in steps */ \
  S(int, has_noise)  /* measurement noise table present */ \
  A(int, thr_id, MPBC_MAXM) \
  A(int, int_id, 6) \
  A(int, int_act, 6) \
  A(int, dofs, 6)    /* indices of the controlled DOFs in 6-vectors */ \
  /* ---- simulated water (the vehicle) ---- */ \
  A(double, M_A, 36)   /* added mass, 6×6 */ \
  A(double, D_lin, 36) /* linear damping, 6×6 */ \
  S(int, n_quad)       /* quadratic damping: D[i, j] += v |ν_k| */ \
  A(int, quad_i, MPBC_MAXQ) \
  A(int, quad_j, MPBC_MAXQ) \
  A(int, quad_k, MPBC_MAXQ) \
  A(double, quad_v, MPBC_MAXQ) \
  S(double, buoyancy)  /* B [N] */ \
  A(double, r_b, 3)    /* centre of buoyancy (body) */ \
  /* ---- the controller's design model (Plant params, 6-DOF coefficients) ---- */ \
  A(double, c_M6, 36)  /* M_RB + M_A */ \
  A(double, c_D_lin, 36) \
  S(int, c_n_quad) \
  A(int, c_quad_i, MPBC_MAXQ) \
  A(int, c_quad_j, MPBC_MAXQ) \
  A(int, c_quad_k, MPBC_MAXQ) \
  A(double, c_quad_v, MPBC_MAXQ) \
  S(double, c_W) \
  S(double, c_B) \
  A(double, c_r_g, 3) \
  A(double, c_r_b, 3) \
  /* ---- controller constants, n×n compact ---- */ \
  A(double, M, 36) \
  A(double, M_inv, 36) \
  A(double, S11, 36) \
  A(double, S22, 36) \
  A(double, S33, 36) \
  A(double, K_I, 36) \
  A(double, K_d, 36) \
  A(double, hess_Vd, 36)     /* ∇²Vd = 2 K_d */ \
  A(double, S11_hess, 36)    /* S11 ∇²Vd */ \
  A(double, M_K_I, 36)       /* M K_I */ \
  A(double, S22S33T_K_I, 36) /* (S22 + S33ᵀ) K_I */ \
  A(double, alpha_mat, 36)   /* ((S22 + S33ᵀ) K_I)⁻¹, α = alpha_mat d̄ (49) */ \
  S(double, sin_margin)      /* |cos θ| below this is singular (6 DOF) */ \
  S(double, period)          /* sampled: control period T [s] */ \
  A(double, B_pinv, MPBC_MAXM * 6) /* m×n allocation pseudo-inverse */ \
  /* ---- time tables (Python-owned); entry j: RK4 j = MPBC_RK4_STRIDE (row − tab_row0) \
   *      + MPBC_RK4_ENTRY_<stage>; Euler j = row − tab_row0 ---- */ \
  S(double *, tab_t)    /* (tab_len,) stage times */ \
  S(double *, tab_ref)  /* (tab_len, 3, n): η*, η̇*, η̈* */ \
  S(double *, tab_body) /* (tab_len, n): time-only body-frame disturbance */ \
  S(double *, tab_ned)  /* (tab_len, 6): NED force [3] and moment [3] */ \
  S(long, tab_len) \
  S(double *, tab_noise) /* (tab_rows, 2n): scaled normal draws [w_η, w_ν] of each row */ \
  S(double *, tab_dbar)  /* (tab_rows, n): d̄(t) for α in H_d */ \
  S(long, tab_row0) \
  S(long, tab_rows) \
  /* ---- record (Python-owned RunRecord arrays, C-contiguous) ---- */ \
  S(double *, rec_t) \
  S(double *, rec_eta) \
  S(double *, rec_nu) \
  S(double *, rec_eta_ref) \
  S(double *, rec_error) \
  S(double *, rec_tau_c) \
  S(double *, rec_thrust) \
  S(double *, rec_zeta) \
  S(double *, rec_Hd) \
  S(double *, rec_tau_d) \
  S(long, rec_rows) \
  /* ---- run state ---- */ \
  S(void *, data)        /* the mjData this context serves; calls for other data ignored */ \
  S(long, row)           /* record row of the current step */ \
  S(int, stage)          /* callback calls so far in this step */ \
  A(double, eta_prev, 6) /* pose of the previous row (unwrapping) */ \
  A(double, noise_eta, 6) /* continuous: offsets held over the step */ \
  A(double, noise_nu, 6) \
  A(double, zeta, 6)     /* sampled: */ \
  A(double, held_zeta, 6) \
  A(double, u_held, MPBC_MAXM) \
  A(double, tau_held, 6) \
  S(int, have_u) \
  S(double, divergence)  /* |q̇| bound */ \
  /* ---- diagnostics ---- */ \
  S(int, status)         /* ST_* */ \
  S(double, status_t) \
  S(double, status_val) \
  A(double, status_eta, 6) /* state and commands of the failing call */ \
  A(double, status_nu, 6) \
  A(double, status_u, MPBC_MAXM) \
  S(long, calls) \
  S(long, written)       /* record rows written so far (row k written -> k + 1) */ \
  /* ---- clock: step k starts at t = time0 + k h exactly ---- */ \
  S(double, time0) \
  S(double, h) \
  /* ---- allocation and thrusters (_thrusters.c, _allocation.c; Python-owned) ---- */ \
  S(mpbc_act *, act) \
  /* ---- ocean current (Fossen 2021, ch. 10) ---- */ \
  S(int, has_current)    /* 1: tab_cur holds the current; 0: still water (ν_r = ν) */ \
  S(int, n_cur)          /* recorded current components: 2 (planar) or 3 */ \
  S(double *, tab_cur)   /* (tab_len, 6): v_c^n [3], v̇_c^n [3] in NED, at the stage times */ \
  S(double *, rec_cur)   /* (rec_rows, n_cur) recorded v_c^n, or NULL */ \
  /* ---- baseline controllers (_controllers.c; Fossen 2021, ch. 15-16) ---- */ \
  S(int, ctrl_type)      /* CTRL_* */ \
  S(int, b_feed_forward) /* PID: + M J⁻¹ η̈* */ \
  S(int, b_anti_windup)  /* PID: conditional integration while the allocation is infeasible */ \
  S(int, b_integral)     /* backstepping: integral action (z = ∫η̃) */ \
  A(double, b_Kp, 36)    /* n×n compact; M above is the design M */ \
  A(double, b_Kd, 36) \
  A(double, b_Ki, 36) \
  A(double, b_Lambda, 36) \
  S(double, feasible_rtol) /* allocation.FEASIBLE_RTOL (the anti-windup's feasibility test) */ \
  /* ---- external command (CTRL_EXTERNAL, sampled mode): mpbc_run_steps stops at a sample \
   *      without a command (ext_due = 1, obs_* filled); Python sets ext_cmd, ext_ready ---- */ \
  S(int, ext_thrusters)  /* 1: ext_cmd is the thruster commands u (m, no allocation); 0: τ (n) */ \
  S(int, ext_ready)      /* a command for the pending sample is in ext_cmd */ \
  S(int, ext_due)        /* the run stopped at a sample that needs a command */ \
  A(double, ext_cmd, MPBC_MAXM) \
  S(double, ext_Hd)      /* energy logged in Hd until the next sample (NaN: none) */ \
  S(long, obs_row)       /* the sample's row */ \
  S(double, obs_t)       /* its time */ \
  A(double, obs_eta, 6)  /* measured η, ν (the state plus the row's noise draw) */ \
  A(double, obs_nu, 6) \
  A(double, obs_true_eta, 6) /* true η, ν */ \
  A(double, obs_true_nu, 6) \
  A(double, obs_ref, 18) /* η*, η̇*, η̈* (3 × n) */

#define MPBC_DECLARE_S(type, name) type name;
#define MPBC_DECLARE_A(type, name, count) type name[count];

struct mpbc_act_s { MPBC_ACT_FIELDS(MPBC_DECLARE_S, MPBC_DECLARE_A) };
struct mpbc_faults_s { MPBC_FAULTS_FIELDS(MPBC_DECLARE_S, MPBC_DECLARE_A) };
typedef struct { MPBC_CTX_FIELDS(MPBC_DECLARE_S, MPBC_DECLARE_A) } mpbc_ctx;

/* ------------------------------------------------------------------ exported tables */

/* One field of a structure as the compiler laid it out. */
typedef struct {
  const char *name;
  const char *type; /* the C element type as written in the list ("double *", "int", ...) */
  long offset;
  long size;        /* of the whole field (count × element) */
} mpbc_field;

/* One member of an enum. */
typedef struct {
  const char *name; /* the Python member name */
  long value;
} mpbc_enum_member;

/* One shared constant. */
typedef struct {
  const char *name; /* the Python name (_native.CONSTANTS) */
  double value;
} mpbc_constant;

/* Structure ids of mpbc_layout and enum ids of mpbc_enum. */
enum { MPBC_LAYOUT_CTX = 0, MPBC_LAYOUT_ACT = 1, MPBC_LAYOUT_FAULTS = 2 };
enum { MPBC_ENUM_STATUS = 0, MPBC_ENUM_THRUSTER = 1, MPBC_ENUM_FAULT = 2,
       MPBC_ENUM_CONTROLLER = 3 };

/* ------------------------------------------------------------------ exported entry points */
/* Everything the library exports (the mpbc_* names; the functions one file calls in
 * another are hidden, _internal.h).  Arrays are row-major doubles. */

struct mjModel_;
struct mjData_;

/* _layout.c: the field table of structure `which` (MPBC_LAYOUT_*), terminated by a NULL
 * name; NULL for an unknown id. */
const mpbc_field *mpbc_layout(int which);
/* The member table of enum `which` (MPBC_ENUM_*), terminated by a NULL name. */
const mpbc_enum_member *mpbc_enum(int which);
/* The shared constants (MPBC_CONSTANT_LIST), terminated by a NULL name. */
const mpbc_constant *mpbc_constants(void);
long mpbc_ctx_size(void);
long mpbc_act_size(void);
long mpbc_faults_size(void);

/* _fastpath.c: the callback and the run.  Each simulation has its own context: the run
 * entry points take it, make it this thread's current one and install mpbc_callback as
 * MuJoCo's mjcb_control for their own steps only (counted across threads; the callback
 * that was installed before is put back after, and gets every call for data no running
 * context owns).  So any number of simulations live in one process. */
void mpbc_callback(const struct mjModel_ *m, struct mjData_ *d);
void *mpbc_installed(void);
void *mpbc_callback_address(void);
/* Step c's data n times (no Python in between); returns the steps done (stops on any
 * status, and, for CTRL_EXTERNAL, at a sample without a command: c->ext_due = 1). */
long mpbc_run_steps(mpbc_ctx *c, const struct mjModel_ *m, struct mjData_ *d, long n);
/* mpbc_run_steps for k simulations in one call (c[i] steps d[i] with m[i]); done[i] as
 * mpbc_run_steps returns; then each one's next sample of CTRL_EXTERNAL is observed
 * (mpbc_observe) if its tables cover it. */
void mpbc_run_batch(int k, mpbc_ctx **c, const struct mjModel_ **m, struct mjData_ **d,
                    long n, long *done);
/* Fill c->obs_* for the current row (what a sample of CTRL_EXTERNAL measures); status. */
int mpbc_observe(mpbc_ctx *c, const struct mjModel_ *m, struct mjData_ *d);
/* The final record row (one more callback call through mj_forward); returns the status. */
int mpbc_finish(mpbc_ctx *c, const struct mjModel_ *m, struct mjData_ *d);

/* _fastpath.c: the callback's stages alone (tests compare them with numpy). */
/* The controller's law through the controller table: τ (n), ζ̇ (n) at (η, ν, ζ) and
 * ref = [η*, η̇*, η̈*] (3n); returns the status (ST_OK, ST_SINGULAR, ST_NONFINITE, ...). */
int mpbc_control_law(const mpbc_ctx *c, const double *eta, const double *nu,
                     const double *zeta, const double *ref, double *tau, double *zdot);
/* The controller's energy (H_d (42) for IDA-PBC, V for backstepping, NaN for PID);
 * ref = [η*, η̇*] (at least 2n), dbar = d̄ (n) for α (49). */
double mpbc_control_energy(const mpbc_ctx *c, const double *eta, const double *nu,
                           const double *zeta, const double *ref, const double *dbar);
/* The controller's after-allocation hook (PID anti-windup) on ζ̇ (n), in place. */
void mpbc_control_after_allocation(const mpbc_ctx *c, const double *tau, const double *u,
                                   const double *zeta, double *zdot);
/* The body-frame water force f_b (6) of the simulated vehicle without τd, at attitude R
 * (3×3, body -> NED) and body velocity ν₆ (6); cur = v_c^n [3], v̇_c^n [3] (NED) or NULL. */
void mpbc_water_force(const mpbc_ctx *c, const double *R, const double *nu6,
                      const double *cur, double *fb);
/* The allocator and the thruster model alone. */
void mpbc_allocate(const mpbc_act *a, int n, int m, const double *tau, double *u);
void mpbc_thrusters_apply(mpbc_act *a, int m, const double *u, int first, double elapsed,
                          double h, double *cmd, double *force);

#endif /* MPBC_H */
