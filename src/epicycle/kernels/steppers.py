"""Compiled steppers: DOPRI5 with event location, RK4, RK4 on the variational equations.

Every right-hand-side call site chooses between the planetary form and the generic kernel with
its own ``if PS is not None`` (numba prunes the branch not taken in each specialisation).  A
shared dispatch helper inlined with ``inline="always"`` made the generic run 1.5x slower
(measured: the inlined helper's twenty array arguments are reference-counted at every call), and
one compiled without inlining pays the twenty-argument call the planetary form exists to avoid.
"""

import numpy as np

from epicycle.kernels.common import (A21, A31, A32, A41, A42, A43, A51, A52, A53, A54, A61, A62, A63, A64, A65, A71,
                                     A73, A74, A75, A76, BLASH, C2, C3, C4, C5, D1, D3, D4, D5, D6, D7, DIVERGED, E1,
                                     E3, E4, E5, E6, E7, FREE, MAX_STEPS, NON_FINITE, STEP_UNDERFLOW, SUCCESS, njit)
from epicycle.kernels.elements import _contact, rhs
from epicycle.kernels.structured import rhs_structured, tangent_structured

LOG_FACOLD_MIN = float(np.log(1e-4))     # the PI controller's floor of the previous error


@njit(cache=True)
def _error_norm(y, ynew, k1, k3, k4, k5, k6, k7, h, rtol, atol):
    """RMS of err_i / (atol + rtol max(|y_i|, |ynew_i|)), err = h sum_j E_j k_j the embedded error
    estimate, in one pass (no error vector is stored)."""
    acc = 0.0
    for i in range(y.size):
        err = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i])
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        acc += (err / sc) ** 2
    return np.sqrt(acc / y.size)


@njit(cache=True)
def _check_state(y, n, max_dev):
    """(-1, SUCCESS) if every component is finite and every coordinate within max_dev, else the
    index of the first offending component and NON_FINITE or DIVERGED.

    The common case is decided in one pass without early exits, which vectorises (any inf or
    NaN makes the sum of y_i * 0 NaN; the coordinates beyond max_dev are counted): 20 ns a step
    for 48 states where the searching loops took 54 (measured); only a failing state is
    searched for its first offending component."""
    bad = 0.0
    over = 0
    for i in range(n):
        bad += y[i] * 0.0 + y[n + i] * 0.0
        over += abs(y[i]) > max_dev
    if bad == 0.0 and over == 0:
        return -1, SUCCESS
    for i in range(y.size):
        if not np.isfinite(y[i]):
            return i, NON_FINITE
    for i in range(n):
        if abs(y[i]) > max_dev:
            return i, DIVERGED
    return -1, SUCCESS


@njit(cache=True, inline="always")
def _hermite(g0, d0, g1, d1, th):
    """Cubic Hermite interpolant on [0, 1] with values g0, g1 and slopes d0, d1 (per unit th)."""
    th2 = th * th
    th3 = th2 * th
    return ((2 * th3 - 3 * th2 + 1) * g0 + (th3 - 2 * th2 + th) * d0
            + (-2 * th3 + 3 * th2) * g1 + (th3 - th2) * d1)


@njit(cache=True, inline="always")
def _bracketed_root(g0, d0, g1, d1, qa, qb, qc, lo, hi):
    """A th with g(th) < 0 at most 1e-12 after the root of the Hermite cubic g in [lo, hi], where
    g(lo) >= 0 > g(hi) and g is monotone (g' = qa th^2 + qb th + qc).  Newton's method shrinks the
    bracket (a bisection step when a Newton step leaves it; near the root a probe 5e-13 beyond
    the estimate closes the other side) until it is narrower than 1e-12, then lo + 1e-12 is
    returned: past the root, by about 5e-13.  6-8 evaluations where bisection took 40.  Twin:
    :func:`epicycle.solvers.stepping.bracketed_root`."""
    x = 0.5 * (lo + hi)
    for _ in range(100):
        gx = _hermite(g0, d0, g1, d1, x)
        if gx >= 0.0:
            lo = x
        else:
            hi = x
        if hi - lo < 1e-12:
            break
        slope = (qa * x + qb) * x + qc
        xn = x - gx / slope if slope != 0.0 else 0.5 * (lo + hi)
        if abs(xn - x) < 5e-13:               # at the root: probe its other side
            xn = xn + 5e-13 if gx >= 0.0 else xn - 5e-13
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        x = xn
    return lo + 1e-12


@njit(cache=True, inline="always")
def _first_exit(g0, d0, g1, d1, th_min):
    """First th in (th_min, 1] where the Hermite cubic of (g0, d0, g1, d1) turns negative, else 2.

    g >= 0 is the condition of a contact branch (e.g. g = x - B on the drive flank).  g0 < 0 (a
    branch entered a rounding error early) counts as 0.  A root at or below ``th_min`` (a grazing
    contact, or one just switched) is not an event: the stepper then corrects the branch at the
    end of the step.
    """
    g0 = max(g0, 0.0)
    # Bernstein control points of the cubic all >= 0: g >= 0 on [0, 1] (convex hull), no exit
    if g1 >= 0.0 and g0 + d0 / 3.0 >= 0.0 and g1 - d1 / 3.0 >= 0.0:
        return 2.0
    # interval ends: 0, the cubic's turning points inside (0, 1) as t1 <= t2 (1.0 where there is
    # none: an empty interval [1, 1] cannot hold a sign change), 1; scalars, not an array (this
    # runs at every possible branch exit, and an array here was an allocation each time)
    c3 = 2 * g0 + d0 - 2 * g1 + d1          # g = c3 th^3 + c2 th^2 + d0 th + g0
    c2 = -3 * g0 - 2 * d0 + 3 * g1 - d1
    t1 = 1.0
    t2 = 1.0
    qa, qb, qc = 3 * c3, 2 * c2, d0        # g' = qa th^2 + qb th + qc
    if abs(qa) > 1e-300:
        disc = qb * qb - 4 * qa * qc
        if disc > 0:
            sq = np.sqrt(disc)
            r1 = (-qb - sq) / (2 * qa)
            r2 = (-qb + sq) / (2 * qa)
            if r1 > r2:
                r1, r2 = r2, r1
            if 0.0 < r1 < 1.0:
                t1 = r1
            if 0.0 < r2 < 1.0:
                if t1 == 1.0:
                    t1 = r2
                else:
                    t2 = r2
    elif abs(qb) > 1e-300:
        r1 = -qc / qb
        if 0.0 < r1 < 1.0:
            t1 = r1
    ga = g0
    lo = 0.0
    for k in range(3):
        hi = t1 if k == 0 else (t2 if k == 1 else 1.0)
        gb = _hermite(g0, d0, g1, d1, hi)
        if ga >= 0.0 and gb < 0.0:     # monotone on [lo, hi]: the root, bracketed
            hi = _bracketed_root(g0, d0, g1, d1, qa, qb, qc, lo, hi)
            return hi if hi > th_min else 2.0
        ga = gb
        lo = hi
    return 2.0


@njit(cache=True, inline="always")
def _branch_exit(state, x0, d0, x1, d1, b):
    """(th, new branch): where in a step (deflection x0 -> x1, slopes d0, d1 per unit th) a mesh
    with half backlash b leaves its contact branch ``state``, and the branch it enters (th = 2:
    it stays)."""
    if state == 1:
        return _first_exit(x0 - b, d0, x1 - b, d1, 1e-6), 0
    if state == -1:
        return _first_exit(-x0 - b, -d0, -x1 - b, -d1, 1e-6), 0
    up = _first_exit(b - x0, -d0, b - x1, -d1, 1e-6)
    down = _first_exit(x0 + b, d0, x1 + b, d1, 1e-6)
    if down < up:
        return down, -1
    return up, 1


@njit(cache=True, inline="always")
def _dense(out, y, ynew, k1, k7, r5, h, th):
    """Hairer's continuous extension of the step (y -> ynew, size h) at fraction th, into out."""
    th1 = 1.0 - th
    for i in range(y.size):
        d = ynew[i] - y[i]
        r3 = h * k1[i] - d
        r4 = d - h * k7[i] - r3
        out[i] = y[i] + th * (d + th1 * (r3 + th * (r4 + th1 * r5[i])))


@njit(cache=True)
def dopri5_solve(y0, t0, t_end, t_out, rtol, atol, h0, h_max, max_steps, max_dev, fixed_step, events,
                 gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS):
    """Adaptive DOPRI5 from t0 to t_end with dense output at the sorted times ``t_out``.

    Error norm: RMS of err_i / (atol + rtol max(|y_i|, |y_new_i|)).  With ``fixed_step``
    true every step has size h0 (no error control; for order tests).  With ``events`` true the
    contact changes of Eq. (12) are located: each step keeps every mesh on the contact branch it
    started on (a smooth right-hand side), a branch exit inside an accepted step is found on the
    cubic Hermite interpolant of the deflection, and the step is cut there (the state from the
    step's dense output), so no step straddles a kink of f(x, B).

    Returns (Y, status, t_stop, where, stats) with Y[k] the state at t_out[k] (NaN after a
    failure), ``where`` the index of the offending state component (-1 if none) and stats
    = [accepted, rejected, rhs calls, located contact changes].
    """
    nn = y0.size
    n = nn // 2
    m = gidx.shape[0]
    Y = np.full((t_out.size, nn), np.nan)
    y = y0.copy()
    ynew = np.empty(nn)
    k1 = np.empty(nn)
    k2 = np.empty(nn)
    k3 = np.empty(nn)
    k4 = np.empty(nn)
    k5 = np.empty(nn)
    k6 = np.empty(nn)
    k7 = np.empty(nn)
    tmp = np.empty(nn)
    r5 = np.empty(nn)
    work = np.empty(3 * PG.shape[0])
    qdd = np.empty(n)
    xv0 = np.empty(2 * m)
    xv1 = np.empty(2 * m)
    state = np.full(m, FREE, dtype=np.int64)
    th_e = np.empty(m)
    ns_e = np.zeros(m, dtype=np.int64)
    stats = np.zeros(4, dtype=np.int64)
    use_events = events and not fixed_step
    t = t0
    h = min(h0, t_end - t0)
    if PS is not None:       # the planetary form (a cheap call: few arguments)
        rhs_structured(t, y, PS, k1, state, xv0)
    else:
        rhs(t, y, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, k1, work, qdd, None, state, xv0)
    stats[2] += 1
    if use_events:
        for e in range(m):
            # with B = 0 the drive-flank branch x - 0 is Eq. (12) for every x: it never changes
            state[e] = _contact(xv0[e], P[e, BLASH]) if P[e, BLASH] != 0.0 else 1
    j = 0
    while j < t_out.size and t_out[j] < t0:
        j += 1
    if j < t_out.size and t_out[j] == t0:
        Y[j, :] = y
        j += 1
    status = SUCCESS
    where = -1
    rejected_last = False
    log_facold = LOG_FACOLD_MIN
    while t < t_end:
        if stats[0] + stats[1] >= max_steps:
            status = MAX_STEPS
            break
        if h < 1e-14 * max(1.0, abs(t)):
            status = STEP_UNDERFLOW
            break
        if t + h > t_end:
            h = t_end - t
        # one Dormand-Prince step from (t, y) with k1 = f(t, y) (inlined: a call costs ~25 %)
        for i in range(nn):
            tmp[i] = y[i] + h * A21 * k1[i]
        if PS is not None:       # the planetary form (a cheap call: few arguments)
            rhs_structured(t + C2 * h, tmp, PS, k2, state, None)
        else:
            rhs(t + C2 * h, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, k2, work, qdd, None, state)
        for i in range(nn):
            tmp[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i])
        if PS is not None:       # the planetary form (a cheap call: few arguments)
            rhs_structured(t + C3 * h, tmp, PS, k3, state, None)
        else:
            rhs(t + C3 * h, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, k3, work, qdd, None, state)
        for i in range(nn):
            tmp[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])
        if PS is not None:       # the planetary form (a cheap call: few arguments)
            rhs_structured(t + C4 * h, tmp, PS, k4, state, None)
        else:
            rhs(t + C4 * h, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, k4, work, qdd, None, state)
        for i in range(nn):
            tmp[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
        if PS is not None:       # the planetary form (a cheap call: few arguments)
            rhs_structured(t + C5 * h, tmp, PS, k5, state, None)
        else:
            rhs(t + C5 * h, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, k5, work, qdd, None, state)
        for i in range(nn):
            tmp[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i])
        if PS is not None:       # the planetary form (a cheap call: few arguments)
            rhs_structured(t + h, tmp, PS, k6, state, None)
        else:
            rhs(t + h, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, k6, work, qdd, None, state)
        for i in range(nn):
            ynew[i] = y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i])
        if PS is not None:       # the planetary form (a cheap call: few arguments)
            rhs_structured(t + h, ynew, PS, k7, state, xv1)
        else:
            rhs(t + h, ynew, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, k7, work, qdd, None, state, xv1)
        stats[2] += 6
        en = _error_norm(y, ynew, k1, k3, k4, k5, k6, k7, h, rtol, atol)
        if not np.isfinite(en):
            en = 1e10
        # PI step-size control (Hairer, Norsett & Wanner, Solving ODE I, IV.2; beta = 0.04):
        # fac = en^0.17 / facold^0.04 / 0.9 by one log and one exp (two pow calls cost twice that)
        lg = np.log(max(en, 1e-300))
        fac = max(0.1, min(5.0, np.exp(0.17 * lg - 0.04 * log_facold) / 0.9))
        h_old = h
        if en <= 1.0 or fixed_step:
            stats[0] += 1
            # the first contact change inside the step, if any
            th_ev = 2.0
            e_ev = -1
            if use_events:
                for e in range(m):
                    b = P[e, BLASH]
                    th_e[e] = 2.0
                    if b == 0.0:        # no backlash: f(x, 0) = x has no kink
                        continue
                    th, ns = _branch_exit(state[e], xv0[e], h * xv0[m + e], xv1[e], h * xv1[m + e], b)
                    th_e[e] = th
                    ns_e[e] = ns
                    if th < th_ev:
                        th_ev = th
                        e_ev = e
            t_new = t + h if e_ev < 0 else t + th_ev * h
            if e_ev >= 0 or (j < t_out.size and t_out[j] <= t_new):
                for i in range(nn):
                    r5[i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i])
                while j < t_out.size and t_out[j] <= t_new:
                    _dense(Y[j], y, ynew, k1, k7, r5, h, (t_out[j] - t) / h)
                    j += 1
            if e_ev >= 0:
                # cut the step at the contact change: state from the dense output, new branch
                _dense(tmp, y, ynew, k1, k7, r5, h, th_ev)
                t = t_new
                for i in range(nn):
                    y[i] = tmp[i]
                # every mesh leaving its branch at the same moment (identical planets do)
                for e in range(m):
                    if th_e[e] <= th_ev + 1e-6:
                        state[e] = ns_e[e]
                        stats[3] += 1
                if PS is not None:       # the planetary form (a cheap call: few arguments)
                    rhs_structured(t, y, PS, k1, state, xv0)
                else:
                    rhs(t, y, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, k1, work, qdd, None, state, xv0)
                stats[2] += 1
            else:
                t = t_new
                for i in range(nn):
                    y[i] = ynew[i]
                    k1[i] = k7[i]
                for i in range(2 * m):
                    xv0[i] = xv1[i]
                if use_events:
                    # a branch left within th_min of the start (grazing): correct it here
                    changed = False
                    for e in range(m):
                        ce = _contact(xv0[e], P[e, BLASH])
                        if ce != state[e] and P[e, BLASH] != 0.0:
                            state[e] = ce
                            changed = True
                    if changed:
                        if PS is not None:       # the planetary form (a cheap call: few arguments)
                            rhs_structured(t, y, PS, k1, state, xv0)
                        else:
                            rhs(t, y, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, k1, work, qdd, None, state, xv0)
                        stats[2] += 1
            where, code = _check_state(y, n, max_dev)
            if where >= 0:
                status = code
                break
            if fixed_step:
                continue
            h = min(h / fac, h_max)
            if rejected_last:
                h = min(h, h_old)
            log_facold = max(lg, LOG_FACOLD_MIN)
            rejected_last = False
        else:
            stats[1] += 1
            h = h / min(5.0, np.exp(0.17 * lg) / 0.9)
            rejected_last = True
    if status != SUCCESS:
        for jj in range(j, t_out.size):
            for i in range(nn):
                Y[jj, i] = np.nan
    return Y, status, t, where, stats


@njit(cache=True)
def rk4_solve(y0, t0, t_end, t_out, h, max_steps, max_dev,
              gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS):
    """Classical fixed-step RK4 with cubic Hermite output at ``t_out``; same returns as dopri5_solve."""
    nn = y0.size
    n = nn // 2
    Y = np.full((t_out.size, nn), np.nan)
    y = y0.copy()
    ynew = np.empty(nn)
    f0 = np.empty(nn)
    f1 = np.empty(nn)
    k2 = np.empty(nn)
    k3 = np.empty(nn)
    k4 = np.empty(nn)
    tmp = np.empty(nn)
    work = np.empty(3 * PG.shape[0])
    qdd = np.empty(n)
    stats = np.zeros(3, dtype=np.int64)
    t = t0
    if PS is not None:       # the planetary form (a cheap call: few arguments)
        rhs_structured(t, y, PS, f0, None, None)
    else:
        rhs(t, y, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, f0, work, qdd)
    stats[2] += 1
    j = 0
    while j < t_out.size and t_out[j] < t0:
        j += 1
    if j < t_out.size and t_out[j] == t0:
        Y[j, :] = y
        j += 1
    status = SUCCESS
    where = -1
    n_steps = int(np.ceil((t_end - t0) / h - 1e-9))
    if n_steps > max_steps:
        return Y, MAX_STEPS, t, -1, stats
    for step in range(n_steps):
        hh = min(h, t_end - t)
        for i in range(nn):
            tmp[i] = y[i] + 0.5 * hh * f0[i]
        if PS is not None:       # the planetary form (a cheap call: few arguments)
            rhs_structured(t + 0.5 * hh, tmp, PS, k2, None, None)
        else:
            rhs(t + 0.5 * hh, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, k2, work, qdd)
        for i in range(nn):
            tmp[i] = y[i] + 0.5 * hh * k2[i]
        if PS is not None:       # the planetary form (a cheap call: few arguments)
            rhs_structured(t + 0.5 * hh, tmp, PS, k3, None, None)
        else:
            rhs(t + 0.5 * hh, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, k3, work, qdd)
        for i in range(nn):
            tmp[i] = y[i] + hh * k3[i]
        if PS is not None:       # the planetary form (a cheap call: few arguments)
            rhs_structured(t + hh, tmp, PS, k4, None, None)
        else:
            rhs(t + hh, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, k4, work, qdd)
        for i in range(nn):
            ynew[i] = y[i] + hh / 6.0 * (f0[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if PS is not None:       # the planetary form (a cheap call: few arguments)
            rhs_structured(t + hh, ynew, PS, f1, None, None)
        else:
            rhs(t + hh, ynew, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, f1, work, qdd)
        stats[2] += 4
        stats[0] += 1
        t_new = t + hh
        while j < t_out.size and t_out[j] <= t_new + 1e-12 * hh:
            th = (t_out[j] - t) / hh
            for i in range(nn):
                d = ynew[i] - y[i]
                Y[j, i] = ((1 - th) * y[i] + th * ynew[i]
                           + th * (th - 1) * ((1 - 2 * th) * d + (th - 1) * hh * f0[i] + th * hh * f1[i]))
            j += 1
        t = t_new
        for i in range(nn):
            y[i] = ynew[i]
            f0[i] = f1[i]
        where, code = _check_state(y, n, max_dev)
        if where >= 0:
            status = code
            break
    if status != SUCCESS:
        for jj in range(j, t_out.size):
            for i in range(nn):
                Y[jj, i] = np.nan
    return Y, status, t, where, stats


@njit(cache=True)
def rk4_monodromy(y0, t0, T, n_steps, Cd, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS):
    """State and monodromy matrix over [t0, t0 + T] by classical RK4 on the variational equations.

    Integrates y' = f(t, y) and Phi' = J(t, y) Phi, Phi(t0) = I, with J = [[0, I], [-Minv Kt, Cd]]
    (``Cd`` = -Minv H diag(c) G, constant).  Returns (trajectory (n_steps + 1, 2n), Phi(t0 + T)).
    With the planetary form ``PS`` the products J Phi come from :func:`.planetary.tangent_columns`
    (the model's structure; ``Cd`` unused) instead of dense n x n products.
    """
    nn = y0.size
    n = nn // 2
    h = T / n_steps
    traj = np.empty((n_steps + 1, nn))
    y = y0.copy()
    Phi = np.eye(nn)
    work = np.empty(3 * PG.shape[0])
    qdd = np.empty(n)
    Kt = np.empty((n, n))
    A = np.empty((n, n))
    Ktv = np.empty(PS.shape[1] if PS is not None else 0)
    ky = np.empty((4, nn))
    kP = np.empty((4, nn, nn))
    ys = np.empty(nn)
    Ps = np.empty((nn, nn))
    dy = np.empty(nn)
    traj[0] = y
    t = t0
    for step in range(n_steps):
        for stage in range(4):
            if stage == 0:
                tt = t
                ys[:] = y
                Ps[:, :] = Phi
            else:
                fac = 0.5 if stage < 3 else 1.0
                tt = t + fac * h
                for i in range(nn):
                    ys[i] = y[i] + fac * h * ky[stage - 1, i]
                    for j in range(nn):
                        Ps[i, j] = Phi[i, j] + fac * h * kP[stage - 1, i, j]
            if PS is not None:             # the planetary form: J Ps by the model's structure
                rhs_structured(tt, ys, PS, dy, None, None, Ktv)
                for i in range(nn):
                    ky[stage, i] = dy[i]
                tangent_structured(PS, Ktv, Ps, kP[stage], n)
                continue
            rhs(tt, ys, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, PS, dy, work, qdd, Kt)
            for i in range(nn):
                ky[stage, i] = dy[i]
            for a in range(n):
                for b in range(n):
                    acc = 0.0
                    for c in range(n):
                        acc -= Minv[a, c] * Kt[c, b]
                    A[a, b] = acc
            if DG is not None:             # the linear part's stiffness block (its damping is in Cd)
                mm = gidx.shape[0]
                for a in range(n):
                    for b in range(n):
                        A[a, b] += DS[a, mm + b]
            for i in range(n):
                for j in range(nn):
                    kP[stage, i, j] = Ps[n + i, j]
                    acc = 0.0
                    for c in range(n):
                        acc += A[i, c] * Ps[c, j] + Cd[i, c] * Ps[n + c, j]
                    kP[stage, n + i, j] = acc
        for i in range(nn):
            y[i] += h / 6.0 * (ky[0, i] + 2 * ky[1, i] + 2 * ky[2, i] + ky[3, i])
            for j in range(nn):
                Phi[i, j] += h / 6.0 * (kP[0, i, j] + 2 * kP[1, i, j] + 2 * kP[2, i, j] + kP[3, i, j])
        t = t0 + (step + 1) * h
        traj[step + 1] = y
    return traj, Phi



