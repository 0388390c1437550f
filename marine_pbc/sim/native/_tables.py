"""Time tables for the fast path: everything the closed loop needs that depends on time only.

The native callback reads, for every RK4 stage, the reference (η*, η̇*, η̈*),
the time-only body-frame disturbance, the NED-fixed disturbance force and
moment (rotated into the body frame in C with the current attitude), the ocean
current v_c^n and v̇_c^n (NED; rotated in C), and per
row d̄(t) and the measurement-noise draws.  They are computed here on the
exact stage times MuJoCo uses: step k starts at t_k = time0 + k h (the
simulators set ``d.time`` before every step, so no rounding accumulates) and
RK4 evaluates at t_k, t_k + h/2 and t_k + h.  The C code checks every call's ``d->time``
against its entry, so a mismatch can never go unnoticed.

The known reference and disturbance types are evaluated vectorised with the
same formulas (and operation order) as their ``evaluate``/``wrench``
methods; any other reference type is evaluated by a loop over its
``evaluate``.  Disturbances must be the types of
:mod:`marine_pbc.physics.disturbances` (a foreign one may depend on the pose).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from marine_pbc.guidance.references import Circle, ConstantPose, Helix, Sinusoid, Waypoints
from marine_pbc.physics.currents import ConstantCurrent, GaussMarkovCurrent
from marine_pbc.physics.disturbances import BodySine, BodyStep, DisturbanceSum, NedConstant


def stage_times(time0: float, h: float, k0: int, steps: int, rk4: bool) -> np.ndarray:
    """Stage times of the ``steps`` steps from row ``k0``; the final row's time if ``steps`` is 0.

    Step k starts at t_k = time0 + k·h exactly (the simulator sets ``d.time`` so);
    RK4 evaluates at t_k, t_k + h/2 (twice) and t_k + h, computed as MuJoCo does.
    RK4: (3 steps,) = [t_k, t_k + h/2, t_k + h, ...]; Euler: (steps,) = [t_k, ...].
    """
    tk = time0 + np.arange(k0, k0 + max(steps, 1), dtype=float) * h
    if not rk4 or steps == 0:
        return tk
    out = np.empty((steps, 3))
    out[:, 0] = tk
    out[:, 1] = tk + 0.5 * h
    out[:, 2] = tk + 1.0 * h
    return out.ravel()


# --------------------------------------------------------------------------- references


def _pack(out: np.ndarray, n: int, x, y, z, psi) -> None:
    """Write [x, y, psi] (n = 3) or [x, y, z, 0, 0, psi] (n = 6) into out (N, n)."""
    out[:, 0] = x
    out[:, 1] = y
    if n == 3:
        out[:, 2] = psi
    else:
        out[:, 2] = z
        out[:, 3] = 0.0
        out[:, 4] = 0.0
        out[:, 5] = psi


def _circle(ref, t: np.ndarray, out: np.ndarray, n: int, center, z0, zd) -> None:
    """Circle/Helix, as ``references._circle_plane`` and ``Circle.evaluate``."""
    radius, w = ref.radius, ref.omega
    phi = ref.start_phase + w * t
    c, s = np.cos(phi), np.sin(phi)
    if ref.heading == "tangent":
        psi, psid = phi + ref.direction * (0.5 * math.pi), w
    else:
        psi, psid = float(ref.heading), 0.0
    _pack(out[:, 0], n, center[0] + radius * c, center[1] + radius * s, z0, psi)
    _pack(out[:, 1], n, -radius * w * s, radius * w * c, zd, psid)
    _pack(out[:, 2], n, -radius * w * w * c, -radius * w * w * s, 0.0, 0.0)


def _sinusoid(ref: Sinusoid, t: np.ndarray, out: np.ndarray, n: int) -> None:
    """As ``Sinusoid.evaluate``."""
    U, A, W = ref.forward_speed, ref.amplitude, 2.0 * math.pi / ref.period
    c0, s0 = math.cos(ref.start_heading), math.sin(ref.start_heading)
    cw, sw = np.cos(W * t), np.sin(W * t)
    s = U * t
    l = A * sw  # noqa: E741 (the lateral offset, named as in references.py)
    ld = A * W * cw
    ldd = -A * W * W * sw
    lddd = -A * W * W * W * cw
    if ref.heading == "tangent":
        den = U * U + ld * ld
        psi = ref.start_heading + np.arctan2(ld, U)
        psid = U * ldd / den
        psidd = U * lddd / den - 2.0 * U * ld * ldd * ldd / (den * den)
    else:
        psi, psid, psidd = float(ref.heading), 0.0, 0.0
    _pack(out[:, 0], n, ref.start[0] + s * c0 - l * s0, ref.start[1] + s * s0 + l * c0,
          ref.depth, psi)
    _pack(out[:, 1], n, U * c0 - ld * s0, U * s0 + ld * c0, 0.0, psid)
    _pack(out[:, 2], n, -ldd * s0, ldd * c0, 0.0, psidd)


def reference_table(ref, t: np.ndarray, out: np.ndarray) -> None:
    """Fill ``out`` (N, 3, n) with (η*, η̇*, η̈*) at the times ``t`` (N,)."""
    n = out.shape[2]
    kind = type(ref)
    if kind is Circle:
        _circle(ref, t, out, n, ref.center, ref.depth, 0.0)
    elif kind is Helix:
        _circle(ref, t, out, n, ref.center, ref.center[2] + ref.depth_rate * t, ref.depth_rate)
    elif kind is Sinusoid:
        _sinusoid(ref, t, out, n)
    elif kind is ConstantPose:
        out[:, 0] = np.asarray(ref.pose)
        out[:, 1:] = 0.0
    elif kind is Waypoints:  # its evaluate is this, one time at a time
        out[:] = ref.evaluate_many(t)
    else:  # any other reference: its own evaluate, one time at a time
        for i, ti in enumerate(t.tolist()):
            a, b, c = ref.evaluate(ti)
            out[i, 0], out[i, 1], out[i, 2] = a, b, c


def vectorised_reference(ref) -> bool:
    """True if :func:`reference_table` evaluates ``ref`` without a Python loop."""
    return type(ref) in (Circle, Helix, Sinusoid, ConstantPose, Waypoints)


# --------------------------------------------------------------------------- disturbances


class Unsupported(Exception):
    """A disturbance the fast path cannot tabulate (the message says why)."""


def disturbance_terms(dist, n: int) -> list:
    """The flat list of terms of ``dist`` (None, a term or a DisturbanceSum)."""
    if dist is None:
        return []
    kind = type(dist)
    if kind is DisturbanceSum:
        if dist.n != n:
            raise Unsupported(f"the disturbance has n = {dist.n}, the vehicle n = {n}")
        return [term for sub in dist.terms for term in disturbance_terms(sub, n)]
    if kind in (BodyStep, BodySine, NedConstant):
        if dist.n != n:
            raise Unsupported(f"the disturbance has n = {dist.n}, the vehicle n = {n}")
        return [dist]
    raise Unsupported(
        f"disturbance of type {kind.__name__} (the fast path tabulates BodyStep, BodySine, "
        "NedConstant and DisturbanceSum of them)"
    )


def _active(term, t: np.ndarray) -> np.ndarray:
    return (term.start <= t) & (t < term.end)


def window_times(t: np.ndarray, rk4: bool) -> np.ndarray:
    """The step-start time of every stage time of :func:`stage_times` (on/off windows are
    tested there, as the clean simulator does: see ``DisturbanceSum.wrench``)."""
    if not rk4 or len(t) % 3:
        return t
    return np.repeat(t[::3], 3)


def disturbance_tables(terms: list, t: np.ndarray, body: np.ndarray, ned: np.ndarray,
                       t_window: np.ndarray | None = None) -> None:
    """Fill ``body`` (N, n) with the time-only body-frame part and ``ned`` (N, 6) with
    the NED force [3] and moment [3] (planar: [F_N, F_E, 0, 0, 0, M_z]) at times ``t``,
    windows tested at ``t_window`` (default ``t``)."""
    body[:] = 0.0
    ned[:] = 0.0
    tw = t if t_window is None else t_window
    for term in terms:
        on = _active(term, tw)
        kind = type(term)
        if kind is BodyStep:
            body[on] += np.asarray(term.value)
        elif kind is BodySine:
            s = np.sin(term.omega * t[on] + term.phase)
            body[on] += np.asarray(term.amplitude) * s[:, None]
        elif len(term.force) == 2:  # planar NedConstant
            ned[on, 0:2] += np.asarray(term.force)
            ned[on, 5] += 0.0 if term.torque is None else float(term.torque)
        else:
            ned[on, 0:3] += np.asarray(term.force)
            if term.torque is not None:
                ned[on, 3:6] += np.asarray(term.torque)


TABULATED_CURRENTS = (ConstantCurrent, GaussMarkovCurrent)
"""The currents (``CURRENTS``) the fast path tabulates: each has ``table(t, t_window)``."""


def current_table(current, t: np.ndarray, t_window: np.ndarray, out: np.ndarray) -> None:
    """Fill ``out`` (N, 6) with [v_c^n, v̇_c^n] at the stage times ``t`` of steps starting at
    ``t_window`` (the current's own ``table``: the clean simulator calls the same)."""
    v, vd = current.table(t, t_window)
    out[:, :3] = v
    out[:, 3:] = vd


# --------------------------------------------------------------------------- per-row values


def time_only_terms(d_bar) -> list | None:
    """The terms of ``d_bar`` if it is a time-only disturbance's ``wrench`` (so it can be
    tabulated vectorised), else ``None``.

    Recognised: ``functools.partial(X.wrench, eta=None)`` with X a BodyStep, BodySine or a
    DisturbanceSum of those, and the bound ``X.wrench`` of a BodyStep or BodySine.
    """
    func = d_bar
    if isinstance(d_bar, functools.partial):
        if d_bar.args or d_bar.keywords != {"eta": None}:
            return None
        func = d_bar.func
    owner = getattr(func, "__self__", None)
    if owner is None or getattr(func, "__func__", None) is not getattr(type(owner), "wrench", 0):
        return None
    if func is d_bar and type(owner) is DisturbanceSum:  # its wrench needs eta: not d̄(t)
        return None
    try:
        terms = disturbance_terms(owner, owner.n)
    except Unsupported:
        return None
    return terms if all(type(term) in (BodyStep, BodySine) for term in terms) else None


def d_bar_table(d_bar, t: np.ndarray, out: np.ndarray, terms: list | None = None) -> None:
    """Fill ``out`` (R, n) with d̄(t) for α in H_d (zero if ``d_bar`` is None).

    ``terms`` from :func:`time_only_terms` evaluates vectorised; otherwise
    ``d_bar`` is called once per row.
    """
    if d_bar is None:
        out[:] = 0.0
    elif terms is not None:
        disturbance_tables(terms, t, out, np.empty((len(t), 6)))
    else:
        for i, ti in enumerate(t.tolist()):
            out[i] = d_bar(ti)


def noise_table(noise, due: np.ndarray, out: np.ndarray) -> None:
    """Fill the rows ``due`` (bool (R,)) of ``out`` (R, 2n) with scaled draws [w_η, w_ν].

    Draws ``2n`` standard normals per due row from ``noise.rng`` in row order:
    the same numbers, in the same order, as ``MeasurementNoise.measure``.
    """
    out[:] = 0.0
    count = int(np.count_nonzero(due))
    if noise is None or count == 0:
        return
    w = noise.rng.standard_normal((count, out.shape[1]))
    w *= np.concatenate([noise.sigma_eta, noise.sigma_nu])
    out[due] = w
