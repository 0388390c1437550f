"""Thrust allocation: thruster forces u from a body-frame generalized force τ.

The thrusters produce τ = B u, with B the (n, m) allocation matrix read from
the compiled model (n = 3 or 6 generalized axes, m thrusters) and u the
thruster forces [N]. :class:`Allocator` inverts this map:

- ``"pseudo_inverse"``: u = B⁺ τ, the minimum-norm solution (least squares
  when τ is not in the range of B). Limits, if given, are only checked, not
  enforced: the thrusters (simulator) saturate.
- ``"saturate"``: the box-constrained least-squares optimum

      minimise ‖B u − τ‖₂  subject to  lo ≤ u ≤ hi,

  and among several minimisers (m > rank B, or τ reachable with slack) the
  one of minimum ‖u‖₂. Solved exactly in two phases: a bounded-variable
  least-squares active-set method (Stark & Parker 1995, Lawson–Hanson style)
  finds a minimiser u₁; then, because every minimiser is u₁ + N y with N an
  orthonormal basis of null(B), the minimum-norm one is the projection of
  −Nᵀu₁ onto the polytope {y : lo ≤ u₁ + N y ≤ hi} (dimension m − rank B,
  1 or 2 for the usual layouts), solved by a small primal active-set method.

Both modes start with the precomputed B⁺ τ; when it is within the limits it
is the answer (the common, fast path). Pseudo-inverses of the column subsets
met by the active-set method are cached per subset.
"""

from __future__ import annotations

import math

import numpy as np

from marine_pbc.errors import AllocationError

__all__ = ["Allocator", "MODES"]

MODES = ("pseudo_inverse", "saturate")
"""Allocation modes accepted by :class:`Allocator`."""

FEASIBLE_RTOL = 1e-9
"""``feasible`` means ‖B u − τ‖ ≤ FEASIBLE_RTOL · (‖τ‖ + ‖B‖₂ ‖u‖): rounding
in B u is of order ε ‖B‖ ‖u‖ (ε ≈ 2e-16), so 1e-9 leaves a wide margin for
conditioning while still flagging any physically meaningful shortfall."""

BOUND_RTOL = 1e-12
"""Slack when testing lo ≤ u ≤ hi (Euclidean distance of u from the box),
relative to 1 + max |finite limit|: absorbs rounding of B⁺τ for a τ that
puts a thruster exactly at its limit."""

KKT_RTOL = 1e-11
"""Optimality tolerance of the active-set loop on the gradient Bᵀ(B u − τ),
relative to ‖B‖₂ (‖τ‖ + ‖B‖₂ ‖u‖), the size of its rounding error."""

RANK_RTOL = 1e-10
"""Singular values below RANK_RTOL · σ_max count as zero (rank of B)."""


def _pinv(A: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """Pseudo-inverse with a relative singular-value cutoff."""
    if A.size == 0:
        return np.zeros((A.shape[1], A.shape[0]))
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    keep = s > rtol * s[0] if s.size and s[0] > 0.0 else np.zeros(s.shape, dtype=bool)
    return (Vt[keep].T / s[keep]) @ U[:, keep].T


class Allocator:
    """Map a body-frame generalized force τ to thruster forces u.

    Parameters
    ----------
    B : (n, m) array_like
        Allocation matrix, τ = B u (columns: generalized force per newton of
        each thruster).
    limits : (m, 2) array_like or None
        ``[min, max]`` force of each thruster [N]; ``None`` for ideal
        thrusters. ``min == max`` fixes a thruster (e.g. a failed one at 0);
        infinite entries mean no bound on that side.
    mode : {"pseudo_inverse", "saturate"}
        See the module docstring.

    Raises
    ------
    AllocationError
        Wrong shapes, non-finite B, NaN limits, min > max, or an unknown mode.

    Attributes
    ----------
    B, B_pinv : ndarray
        The allocation matrix (n, m) and its pseudo-inverse (m, n); read-only.
    limits : ndarray or None
        (m, 2) limits; read-only.
    rank : int
        Numerical rank of B.
    """

    def __init__(self, B, limits=None, mode: str = "pseudo_inverse") -> None:
        try:
            B = np.array(B, dtype=float)
        except (TypeError, ValueError):
            raise AllocationError(f"allocation matrix is not numeric: {B!r}") from None
        if B.ndim != 2 or B.shape[0] == 0 or B.shape[1] == 0:
            raise AllocationError(f"allocation matrix must be 2-D (n, m), got shape {B.shape}")
        if not np.all(np.isfinite(B)):
            raise AllocationError("allocation matrix has non-finite entries")
        if mode not in MODES:
            raise AllocationError(f"allocation mode must be one of {MODES}, got {mode!r}")
        n, m = B.shape
        self.n = n
        self.m = m
        self.mode = mode
        B.setflags(write=False)
        self.B = B

        if limits is None:
            self.limits = None
            self._lo = np.full(m, -np.inf)
            self._hi = np.full(m, np.inf)
        else:
            try:
                L = np.array(limits, dtype=float)
            except (TypeError, ValueError):
                raise AllocationError(f"thruster limits are not numeric: {limits!r}") from None
            if L.shape != (m, 2):
                raise AllocationError(
                    f"thruster limits must have shape ({m}, 2) for {m} thrusters, got {L.shape}"
                )
            if np.any(np.isnan(L)):
                raise AllocationError("thruster limits contain NaN")
            bad = np.flatnonzero(L[:, 0] > L[:, 1])
            if bad.size:
                i = int(bad[0])
                raise AllocationError(
                    f"thruster {i}: min limit {L[i, 0]} exceeds max limit {L[i, 1]}"
                )
            if np.any(L[:, 0] == np.inf) or np.any(L[:, 1] == -np.inf):
                raise AllocationError("thruster limits: min must be < +inf and max > -inf")
            L.setflags(write=False)
            self.limits = L
            self._lo = L[:, 0].copy()
            self._hi = L[:, 1].copy()

        # Precomputed factors.
        U, s, Vt = np.linalg.svd(B)
        smax = float(s[0]) if s.size else 0.0
        r = int(np.sum(s > RANK_RTOL * smax)) if smax > 0.0 else 0
        self.rank = r
        self._norm_B = smax
        B_pinv = (Vt[:r].T / s[:r]) @ U[:, :r].T
        B_pinv.setflags(write=False)
        self.B_pinv = B_pinv
        self._N = Vt[r:].T.copy()  # (m, m − r) orthonormal basis of null(B)
        finite = np.concatenate([self._lo[np.isfinite(self._lo)], self._hi[np.isfinite(self._hi)]])
        largest = float(np.max(np.abs(finite))) if finite.size else 0.0
        self._bound_tol = BOUND_RTOL * (1.0 + largest)
        self._bound_tol2 = self._bound_tol**2
        self._fixed = self._lo == self._hi
        self._pinv_cache: dict[bytes, np.ndarray] = {}
        self._null_rows = np.linalg.norm(self._N, axis=1) > RANK_RTOL
        self._A_null = np.concatenate([self._N[self._null_rows], -self._N[self._null_rows]])

    # ------------------------------------------------------------------ public

    def allocate(self, tau) -> tuple[np.ndarray, bool]:
        """Thruster forces for the generalized force ``tau``.

        Parameters
        ----------
        tau : (n,) array_like
            Desired body-frame generalized force τ.

        Returns
        -------
        u : (m,) ndarray
            Thruster forces [N] (a new array).
        feasible : bool
            True when u is within the limits and B u = τ (to FEASIBLE_RTOL).
            In ``"pseudo_inverse"`` mode u may violate the limits (then
            False); in ``"saturate"`` mode u always respects them and False
            means τ is out of reach, u being the least-squares best.

        Raises
        ------
        AllocationError
            ``tau`` has the wrong shape or non-finite entries.
        """
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (self.n,):
            raise AllocationError(f"tau must have shape ({self.n},), got {tau.shape}")
        tt = float(tau @ tau)  # NaN or inf here is the cheap test for non-finite entries
        if not math.isfinite(tt) and not np.all(np.isfinite(tau)):
            raise AllocationError(f"tau has non-finite entries: {tau}")
        u = self.B_pinv @ tau
        if self.limits is None:
            return u, self._reaches(u, tau)
        clipped = np.minimum(np.maximum(u, self._lo), self._hi)
        dev = clipped - u
        if float(dev @ dev) <= self._bound_tol2:  # B⁺τ within the limits: fast path
            if self.mode == "saturate":
                u = clipped
            return u, self._reaches(u, tau)
        if self.mode == "pseudo_inverse":
            return u, False
        u = self._bvls(tau, u)
        u = self._min_norm(u)
        return u, self._reaches(u, tau)

    def at_limit(self, u) -> np.ndarray:
        """Boolean (m,) mask of thrusters at or beyond a limit (all False if none)."""
        u = np.asarray(u, dtype=float)
        if self.limits is None:
            return np.zeros(self.m, dtype=bool)
        tol = self._bound_tol
        return (u <= self._lo + tol) | (u >= self._hi - tol)

    def pinv_of(self, free: np.ndarray) -> np.ndarray:
        """pinv(B[:, free]) of a boolean (m,) mask of free thrusters (cached; read-only use)."""
        key = free.tobytes()
        Bp = self._pinv_cache.get(key)
        if Bp is None:
            Bp = _pinv(self.B[:, free])
            self._pinv_cache[key] = Bp
        return Bp

    def constants(self) -> dict:
        """What the saturate method works with (the fast path copies it): the box ``lo``,
        ``hi``, ``norm_B`` = ‖B‖₂, ``bound_tol`` (and its square ``bound_tol2``), the
        ``fixed`` mask (lo = hi), the null-space basis ``N`` and its ``null_rows`` mask."""
        return {"lo": self._lo, "hi": self._hi, "norm_B": self._norm_B,
                "bound_tol": self._bound_tol, "bound_tol2": self._bound_tol2,
                "fixed": self._fixed, "N": self._N, "null_rows": self._null_rows}

    def __repr__(self) -> str:
        lim = "None" if self.limits is None else self.limits.tolist()
        return f"Allocator(n={self.n}, m={self.m}, mode={self.mode!r}, limits={lim})"

    # ------------------------------------------------------------------ internals

    def _reaches(self, u: np.ndarray, tau: np.ndarray) -> bool:
        """‖B u − τ‖ ≤ FEASIBLE_RTOL · (‖τ‖ + ‖B‖₂ ‖u‖)."""
        r = self.B @ u - tau
        scale = math.sqrt(float(tau @ tau)) + self._norm_B * math.sqrt(float(u @ u))
        return float(r @ r) <= (FEASIBLE_RTOL * scale) ** 2

    def _bvls(self, tau: np.ndarray, u0: np.ndarray) -> np.ndarray:
        """Phase 1: a minimiser of ‖B u − τ‖ over the box (bounded-variable LS).

        State per thruster: 0 free, −1 at its lower bound, +1 at its upper
        bound. Start from B⁺τ clipped to the box, the clipped entries bound.
        Inner loop (Lawson–Hanson): with the bound entries fixed, step the free
        ones to the minimum-change least-squares solution, stopping at the
        first bound met and fixing it. Outer loop: release the bound entry
        whose gradient gᵢ = [Bᵀ(B u − τ)]ᵢ most strongly points into the box;
        stop when none does (KKT: gᵢ ≥ 0 at lower, ≤ 0 at upper, 0 if free).
        The loops are capped (``20 m + 20`` releases); the iterate always
        respects the limits, so a capped result is still a valid command.
        """
        B = self.B
        lo, hi = self._lo, self._hi
        m = self.m
        state = np.zeros(m, dtype=np.int8)
        state[u0 <= lo] = -1
        state[u0 >= hi] = 1
        state[self._fixed] = 1
        u = np.clip(u0, lo, hi)
        kkt_scale = KKT_RTOL * self._norm_B
        scale_tau = math.sqrt(float(tau @ tau))
        inf = np.full(m, np.inf)
        for _ in range(20 * m + 20):
            # ---- inner loop: optimise the free entries with the bound ones fixed
            for _ in range(m + 1):
                free = state == 0
                if not free.any():
                    break
                d = np.zeros(m)
                d[free] = self.pinv_of(free) @ (tau - B @ u)
                z = u + d
                over = free & (z > hi)
                under = free & (z < lo)
                if not (over.any() or under.any()):
                    u = z
                    state[free & (z >= hi)] = 1
                    state[free & (z <= lo)] = -1
                    break
                a = np.divide(hi - u, d, out=inf.copy(), where=over)
                np.divide(lo - u, d, out=a, where=under)
                j = int(np.argmin(a))
                alpha = min(max(float(a[j]), 0.0), 1.0)
                u = u + alpha * d
                hit_hi = free & (u >= hi)
                hit_lo = free & (u <= lo)
                if over[j]:
                    hit_hi[j] = True
                else:
                    hit_lo[j] = True
                u[hit_hi] = hi[hit_hi]
                u[hit_lo] = lo[hit_lo]
                state[hit_hi] = 1
                state[hit_lo] = -1
            # ---- outer loop: KKT check on the bound entries
            g = B.T @ (B @ u - tau)
            tol = kkt_scale * (scale_tau + self._norm_B * math.sqrt(float(u @ u)))
            viol = g * state  # > 0 where the gradient points into the box
            viol[self._fixed] = 0.0
            k = int(np.argmax(viol))
            if viol[k] <= tol:
                break
            state[k] = 0
        return u

    def _min_norm(self, u1: np.ndarray) -> np.ndarray:
        """Phase 2: the minimum-norm minimiser, u₁ + N y*.

        y* = argmin ½‖y − y_t‖², y_t = −Nᵀu₁, subject to A y ≤ b with the rows
        ±Nᵢ and bounds hiᵢ − u₁ᵢ, u₁ᵢ − loᵢ. One null direction (k = 1, e.g.
        3 × 4): clamp to an interval. Otherwise a primal active-set method from
        y = 0 (feasible): every blocking constraint added is independent of
        the working set, so the multipliers λ are unique; stop when λ ≥ 0.
        """
        N = self._N
        k = N.shape[1]
        if k == 0:
            return u1
        lo, hi = self._lo, self._hi
        y_t = -(u1 @ N)
        # constraints A y ≤ b; rows of N that vanish (no null-space freedom)
        # and infinite bounds never bind and are dropped
        keep = self._null_rows
        A = self._A_null
        b = np.concatenate([hi[keep] - u1[keep], u1[keep] - lo[keep]])
        finite = np.isfinite(b)
        if not finite.all():
            A, b = A[finite], b[finite]
        np.maximum(b, 0.0, out=b)
        if k == 1:
            a = A[:, 0]
            pos = a > 0.0
            neg = a < 0.0
            upper = float(np.min(b[pos] / a[pos])) if pos.any() else math.inf
            lower = float(np.max(b[neg] / a[neg])) if neg.any() else -math.inf
            y = min(max(float(y_t[0]), lower), upper)
            return self._snap(u1 + N[:, 0] * y)
        y = np.zeros(k)
        W: list[int] = []
        tiny2 = (1e-12 * (1.0 + math.sqrt(float(y_t @ y_t)))) ** 2
        for _ in range(10 * (k + A.shape[0])):
            if W:
                Aw = A[W]
                try:
                    lam = _solve_small(Aw @ Aw.T, Aw @ y_t - b[W])
                except np.linalg.LinAlgError:  # dependent working set (rounding): stop
                    break
                y_star = y_t - lam @ Aw
            else:
                lam = None
                y_star = y_t
            d = y_star - y
            dd = float(d @ d)
            if len(W) == k or dd <= tiny2:
                # at the working-set optimum: check the multipliers (λ ≥ 0)
                y = y_star
                if lam is None:
                    break
                i = int(np.argmin(lam))
                if lam[i] >= 0.0:
                    break
                W.pop(i)
                continue
            Ad = A @ d
            blocking = Ad > 1e-12 * math.sqrt(dd)
            blocking[W] = False
            if not blocking.any():
                y = y_star
                continue
            steps = np.divide(b - A @ y, Ad, out=np.full(Ad.shape, np.inf), where=blocking)
            j = int(np.argmin(steps))
            alpha = float(steps[j])
            if alpha >= 1.0:
                y = y_star
            else:
                y = y + max(alpha, 0.0) * d
                W.append(j)
        return self._snap(u1 + N @ y)

    def _snap(self, u: np.ndarray) -> np.ndarray:
        """Clip to the box and put entries within rounding of a bound on it."""
        lo, hi = self._lo, self._hi
        tol = self._bound_tol
        u = np.minimum(np.maximum(u, lo), hi)
        u[u <= lo + tol] = lo[u <= lo + tol]
        u[u >= hi - tol] = hi[u >= hi - tol]
        return u


def _solve_small(G: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Solve G x = h for a 1×1 or 2×2 G in closed form (else LAPACK)."""
    if G.shape == (1, 1):
        if G[0, 0] <= 0.0:
            raise np.linalg.LinAlgError("singular")
        return h / G[0, 0]
    if G.shape == (2, 2):
        det = G[0, 0] * G[1, 1] - G[0, 1] * G[1, 0]
        if abs(det) <= 1e-12 * (G[0, 0] * G[1, 1]):
            raise np.linalg.LinAlgError("singular")
        return np.array([G[1, 1] * h[0] - G[0, 1] * h[1], G[0, 0] * h[1] - G[1, 0] * h[0]]) / det
    return np.linalg.solve(G, h)
