"""Every numba-compiled function of epicycle, in one place.

The model enters as flat arrays (built by :class:`epicycle.equations.System`, its ``params``):

========== ======= ==============================================================================
name       shape   meaning
========== ======= ==============================================================================
gidx       (m, w+1) columns 0..w-1: the DOFs that element j couples (w <= MAX_WIDTH; the
                   elements are the 2N meshes, then the model's other springs: N post
                   springs of the torsional compliant-post model, the supports of the
                   lateral model); column w: its phase group
P          (m, 21) per-element parameters, columns named by the constants below
PG         (g, 4)  per phase group: cos, sin of the stiffness phase; cos, sin of the error phase
Minv       (n, n)  inverse mass matrix
torque     (n,)    external generalised forces (T_D on the sun, -T_L on the carrier)
fcos       (n,)    amplitudes of generalised forces ~ cos(omega t) (the post's inertial load, Eq. 16)
nharm      int     number of odd harmonics of Eq. (9)
omega      float   mesh angular frequency [rad/s]
DG         (m, n)  dense model form (the lateral model; None for the torsional model, whose
                   specialisation then has no trace of it): the elements' G rows, so that
                   x = DG q and v = DG qdot are small dense products
DS         (n, m+2n) [M^-1 H, A]: qdd = DC[0] + DC[1] cos(omega t) - M^-1 H F + A y, A y the
                   constant linear part (the lateral model's supports, A = -M^-1 [K_s, C_s])
DC         (2, n)  M^-1 torque and M^-1 fcos
========== ======= ==============================================================================

Columns of P: GVAL..GVAL+w-1 = G[j, gidx[j]] (deflection x = G q + crack(t) - e(t) + offset); HVAL.. =
H[gidx[j], j] (generalised force Q = torque - H F, H = G^T for "lagrange"); KMEAN mean stiffness
[N/m]; KVAR = 2 k_a / pi [N/m] (Eq. 9); BLASH half backlash [m]; DAMP [N s/m]; EAMP error
amplitude [m]; CRACK imposed crack displacement amplitude [m]; OFFSET static mesh displacement of a
pin position error [m].  One packed array keeps the compiled calls cheap
(each array argument costs reference counting at every call).

The state is y = (q, qdot), q the deviations from the nominal rigid rotation.  The readable
pure-Python twins are :func:`epicycle.equations.rhs_python` (right-hand side) and
:mod:`epicycle.stepping` (steppers); the tests hold each kernel to its twin.

Status codes returned by the solvers: 0 success, 1 too many steps, 2 step size underflow,
3 non-finite state, 4 deviation beyond the divergence limit.
"""

import numpy as np
from numba import njit as _njit

# No ZeroDivisionError checks in the loops; FMA contraction and reassociation allowed, but not the
# "no NaN / no inf" assumptions (the solvers must see a NaN to report it).
_FAST = {"nsz", "arcp", "contract", "reassoc"}


def njit(**kw):
    return _njit(error_model="numpy", fastmath=_FAST, **kw)

SUCCESS, MAX_STEPS, STEP_UNDERFLOW, NON_FINITE, DIVERGED = 0, 1, 2, 3, 4
FREE = 2        # contact state 'decided by the deflection' (see rhs)
MAX_WIDTH = 7   # DOFs one element may couple (7: a mesh of the lateral model)
GVAL, HVAL, KMEAN, KVAR, BLASH, DAMP, EAMP, CRACK, OFFSET = 0, 7, 14, 15, 16, 17, 18, 19, 20
N_COLUMNS = 21
INV_ODD = 1.0 / (2.0 * np.arange(64) + 1.0)   # 1/h for the odd harmonics h = 1, 3, 5, ...

# Dormand-Prince 5(4) tableau (Dormand & Prince 1980; Hairer, Norsett & Wanner, Solving ODE I, II.5)
C2, C3, C4, C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
A21 = 1 / 5
A31, A32 = 3 / 40, 9 / 40
A41, A42, A43 = 44 / 45, -56 / 15, 32 / 9
A51, A52, A53, A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
A61, A62, A63, A64, A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
A71, A73, A74, A75, A76 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
E1, E3, E4, E5, E6, E7 = 71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40
# dense output (Hairer's DOPRI5 contd5)
D1, D3, D4 = -12715105075 / 11282082432, 87487479700 / 32700410799, -10690763975 / 1880347072
D5, D6, D7 = 701980252875 / 199316789632, -1453857185 / 822651844, 69997945 / 29380423


@njit(cache=True, inline="always")
def _phase_groups(s, c, PG, nharm, work):
    """Per phase group g: the stiffness series of Eq. (9) (odd harmonics by the recurrence
    S_(h+2) = 2 cos(2u) S_h - S_(h-2)) and sin, cos of (omega t + phi) for Eq. (8), into work[3g:3g+3]."""
    for g in range(PG.shape[0]):
        sk = s * PG[g, 0] + c * PG[g, 1]
        c2 = 1.0 - 2.0 * sk * sk
        prev = -sk
        cur = sk
        series = 0.0
        for i in range(nharm):
            series += cur * INV_ODD[i]
            nxt = 2.0 * c2 * cur - prev
            prev = cur
            cur = nxt
        work[3 * g] = series
        work[3 * g + 1] = s * PG[g, 2] + c * PG[g, 3]
        work[3 * g + 2] = c * PG[g, 2] - s * PG[g, 3]


@njit(cache=True, inline="always")
def _element(j, y, n, width, gidx, P, work, s, c, omega):
    """Deflection x, its rate v and the stiffness k(t) of element j."""
    x = 0.0
    v = 0.0
    for k in range(width):
        x += P[j, GVAL + k] * y[gidx[j, k]]
        v += P[j, GVAL + k] * y[n + gidx[j, k]]
    return _element_terms(j, x, v, width, gidx, P, work, s, c, omega)


@njit(cache=True, inline="always")
def _element_terms(j, x, v, width, gidx, P, work, s, c, omega):
    """Element j's deflection and rate with its imposed terms added (from G q, G qdot), and k(t)."""
    g3 = 3 * gidx[j, width]
    # imposed crack shift (Eq. 16-17) and transmission error (Eq. 8)
    x += P[j, CRACK] * (1.0 - c) - P[j, EAMP] * work[g3 + 1]
    if P[j, OFFSET] != 0.0:          # a branch, so that trains without pin errors keep their arithmetic
        x += P[j, OFFSET]
    v += omega * (P[j, CRACK] * s - P[j, EAMP] * work[g3 + 2])
    kt = P[j, KMEAN] + P[j, KVAR] * work[g3]
    return x, v, kt


@njit(cache=True, inline="always")
def _contact(x, b):
    """Contact state of a mesh with half backlash b (Eq. (12)): 1 drive flank, -1 back flank, 0 apart."""
    if x > b:
        return 1
    if x < -b:
        return -1
    return 0


@njit(cache=True, inline="always")
def _elastic(x, b, state):
    """The elastic deflection f(x, B) of Eq. (12) on the branch ``state`` (its linear extension
    beyond the branch's end: the event-located stepper keeps a branch for a whole step)."""
    if state > 0:
        return x - b
    if state < 0:
        return x + b
    return 0.0


@njit(cache=True)
def rhs(t, y, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, dy, work, qdd, Kt=None, state=None, xv=None):
    """dy/dt of the gear-train model, written into ``dy`` (``work``, ``qdd``: work arrays).

    ``work`` needs 3 * PG.shape[0] entries.  The stiffness series and the error of each phase
    group (meshes with the same phases, e.g. all meshes of in-phase planets) are computed once.
    With an (n x n) array ``Kt`` the tangent stiffness Kt = H diag(k(t) [|x| > B]) G is also
    assembled from the meshes in contact, whatever their deflection (a mesh without backlash is always
    in contact; the damping part H diag(c) G is constant).  ``state`` (int array, one entry per
    element) imposes each element's contact branch (1, 0, -1; FREE: decided by x); ``xv`` (2m
    floats) receives the deflections x and rates v.  Omitted (None) arguments are compiled out
    (numba prunes the dead branches).
    """
    if DG is not None:       # None (torsional): numba compiles this branch out of that specialisation
        _rhs_dense(t, y, gidx, P, PG, nharm, omega, DG, DS, DC, dy, work, qdd, Kt, state, xv)
        return
    m = gidx.shape[0]
    width = gidx.shape[1] - 1
    n = Minv.shape[0]
    s = np.sin(omega * t)
    c = np.cos(omega * t)
    _phase_groups(s, c, PG, nharm, work)
    for k in range(n):
        qdd[k] = torque[k] + fcos[k] * c
    if Kt is not None:
        for a in range(n):
            for b in range(n):
                Kt[a, b] = 0.0
    for j in range(m):
        x, v, kt = _element(j, y, n, width, gidx, P, work, s, c, omega)
        b = P[j, BLASH]
        if xv is not None:
            xv[j] = x
            xv[m + j] = v
        if state is not None and state[j] != FREE:
            st = state[j]
        elif b != 0.0:
            st = _contact(x, b)
        else:
            st = 1                  # B = 0: the drive-flank branch x - 0 is Eq. (12) for every x, always in contact
        fe = _elastic(x, b, st)
        if Kt is not None and st != 0:  # tangent stiffness by contact state, not by the size of the force
            for a in range(width):
                for c_ in range(width):
                    Kt[gidx[j, a], gidx[j, c_]] += P[j, HVAL + a] * kt * P[j, GVAL + c_]
        f = kt * fe + P[j, DAMP] * v
        for k in range(width):
            qdd[gidx[j, k]] -= P[j, HVAL + k] * f
    for k in range(n):
        acc = 0.0
        for i in range(n):
            acc += Minv[k, i] * qdd[i]
        dy[k] = y[n + k]
        dy[n + k] = acc


@njit(cache=True, inline="always")
def _rhs_dense(t, y, gidx, P, PG, nharm, omega, DG, DS, DC, dy, work, qdd, Kt, state, xv):
    """:func:`rhs` of a model in dense form (DG, DS, DC; the lateral model): the element loop gathers
    x = DG q, v = DG qdot as dense products, keeps the element forces in ``qdd`` (m <= n) and
    applies qdd = DC[0] + DC[1] cos - M^-1 H F + A y as one dense product (small dense products
    vectorise; the index gathers of the sparse rows do not)."""
    m = gidx.shape[0]
    width = gidx.shape[1] - 1
    n = DG.shape[1]
    s = np.sin(omega * t)
    c = np.cos(omega * t)
    _phase_groups(s, c, PG, nharm, work)
    if Kt is not None:
        for a in range(n):
            for b in range(n):
                Kt[a, b] = 0.0
    _dense_rows(DG, y, dy, m, n)             # dy as scratch: x_j = dy[j], v_j = dy[m + j] (2m <= 2n)
    for j in range(m):
        x, v, kt = _element_terms(j, dy[j], dy[m + j], width, gidx, P, work, s, c, omega)
        b = P[j, BLASH]
        if xv is not None:
            xv[j] = x
            xv[m + j] = v
        if state is not None and state[j] != FREE:
            st = state[j]
        elif b != 0.0:
            st = _contact(x, b)
        else:
            st = 1
        fe = _elastic(x, b, st)
        if Kt is not None and st != 0:
            for a in range(width):
                for c_ in range(width):
                    Kt[gidx[j, a], gidx[j, c_]] += P[j, HVAL + a] * kt * P[j, GVAL + c_]
        qdd[j] = kt * fe + P[j, DAMP] * v
    _dense_apply(DS, DC, qdd, y, dy, m, n, c)


# The two dense products are functions of their own: compiled apart, LLVM vectorises their
# reductions (inlined into the element loop it did not: the right-hand side ran 2-3x slower).
@njit(cache=True)
def _dense_rows(DG, y, out, m, n):
    """out[j] = DG[j] . q, out[m + j] = DG[j] . qdot of the state y = (q, qdot), j < m."""
    for j in range(m):
        x = 0.0
        v = 0.0
        for i in range(n):
            x += DG[j, i] * y[i]
            v += DG[j, i] * y[n + i]
        out[j] = x
        out[m + j] = v


@njit(cache=True)
def _dense_apply(DS, DC, f, y, dy, m, n, c):
    """dy = (qdot, DC[0] + DC[1] c - DS[:, :m] f + DS[:, m:] y)."""
    for k in range(n):
        acc = DC[0, k] + DC[1, k] * c
        for j in range(m):
            acc -= DS[k, j] * f[j]
        for i in range(2 * n):
            acc += DS[k, m + i] * y[i]
        dy[k] = y[n + k]
        dy[n + k] = acc


@njit(cache=True)
def _error_norm(y, ynew, err, rtol, atol):
    acc = 0.0
    for i in range(y.size):
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        acc += (err[i] / sc) ** 2
    return np.sqrt(acc / y.size)


@njit(cache=True)
def _check_state(y, n, max_dev):
    """-1 if fine, else index of the first offending component (status in the sign of the code)."""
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
    # interval ends: 0, the cubic's turning points inside (0, 1), 1
    c3 = 2 * g0 + d0 - 2 * g1 + d1          # g = c3 th^3 + c2 th^2 + d0 th + g0
    c2 = -3 * g0 - 2 * d0 + 3 * g1 - d1
    pts = np.empty(4)
    npt = 1
    pts[0] = 0.0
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
                pts[npt] = r1
                npt += 1
            if 0.0 < r2 < 1.0:
                pts[npt] = r2
                npt += 1
    elif abs(qb) > 1e-300:
        r1 = -qc / qb
        if 0.0 < r1 < 1.0:
            pts[npt] = r1
            npt += 1
    pts[npt] = 1.0
    npt += 1
    ga = g0
    for k in range(npt - 1):
        lo = pts[k]
        hi = pts[k + 1]
        gb = _hermite(g0, d0, g1, d1, hi)
        if ga >= 0.0 and gb < 0.0:     # monotone on [lo, hi]: bisect
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                if _hermite(g0, d0, g1, d1, mid) >= 0.0:
                    lo = mid
                else:
                    hi = mid
                if hi - lo < 1e-12:
                    break
            return hi if hi > th_min else 2.0
        ga = gb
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
                 gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC):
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
    err = np.empty(nn)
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
    rhs(t, y, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, k1, work, qdd, None, state, xv0)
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
    facold = 1e-4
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
        rhs(t + C2 * h, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, k2, work, qdd, None, state)
        for i in range(nn):
            tmp[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i])
        rhs(t + C3 * h, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, k3, work, qdd, None, state)
        for i in range(nn):
            tmp[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])
        rhs(t + C4 * h, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, k4, work, qdd, None, state)
        for i in range(nn):
            tmp[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
        rhs(t + C5 * h, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, k5, work, qdd, None, state)
        for i in range(nn):
            tmp[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i])
        rhs(t + h, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, k6, work, qdd, None, state)
        for i in range(nn):
            ynew[i] = y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i])
        rhs(t + h, ynew, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, k7, work, qdd, None, state, xv1)
        for i in range(nn):
            err[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i])
        stats[2] += 6
        en = _error_norm(y, ynew, err, rtol, atol)
        if not np.isfinite(en):
            en = 1e10
        # PI step-size control (Hairer, Norsett & Wanner, Solving ODE I, IV.2; beta = 0.04)
        fac11 = en ** 0.17
        fac = max(0.1, min(5.0, fac11 / facold ** 0.04 / 0.9))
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
                rhs(t, y, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, k1, work, qdd, None, state, xv0)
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
                        rhs(t, y, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, k1, work, qdd, None, state, xv0)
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
            facold = max(en, 1e-4)
            rejected_last = False
        else:
            stats[1] += 1
            h = h / min(5.0, fac11 / 0.9)
            rejected_last = True
    if status != SUCCESS:
        for jj in range(j, t_out.size):
            for i in range(nn):
                Y[jj, i] = np.nan
    return Y, status, t, where, stats


@njit(cache=True)
def rk4_solve(y0, t0, t_end, t_out, h, max_steps, max_dev,
              gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC):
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
    rhs(t, y, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, f0, work, qdd)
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
        rhs(t + 0.5 * hh, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, k2, work, qdd, None)
        for i in range(nn):
            tmp[i] = y[i] + 0.5 * hh * k2[i]
        rhs(t + 0.5 * hh, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, k3, work, qdd, None)
        for i in range(nn):
            tmp[i] = y[i] + hh * k3[i]
        rhs(t + hh, tmp, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, k4, work, qdd, None)
        for i in range(nn):
            ynew[i] = y[i] + hh / 6.0 * (f0[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        rhs(t + hh, ynew, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, f1, work, qdd, None)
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
def rk4_monodromy(y0, t0, T, n_steps, Cd, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC):
    """State and monodromy matrix over [t0, t0 + T] by classical RK4 on the variational equations.

    Integrates y' = f(t, y) and Phi' = J(t, y) Phi, Phi(t0) = I, with J = [[0, I], [-Minv Kt, Cd]]
    (``Cd`` = -Minv H diag(c) G, constant).  Returns (trajectory (n_steps + 1, 2n), Phi(t0 + T)).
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
            rhs(tt, ys, gidx, P, PG, Minv, torque, fcos, nharm, omega, DG, DS, DC, dy, work, qdd, Kt)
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


@njit(cache=True)
def element_response(t_arr, Y, gidx, P, PG, nharm, omega):
    """Deflections x, elastic forces k f(x, B) and damping forces c xdot of every element at the
    sampled states ``Y`` (T x 2n) and times ``t_arr``: the compiled twin of
    :func:`epicycle.equations.mesh_response` (which the tests hold it to)."""
    T = t_arr.size
    m = gidx.shape[0]
    width = gidx.shape[1] - 1
    n = Y.shape[1] // 2
    X = np.empty((T, m))
    Fe = np.empty((T, m))
    Fd = np.empty((T, m))
    work = np.empty(3 * PG.shape[0])
    for r in range(T):
        t = t_arr[r]
        s = np.sin(omega * t)
        c = np.cos(omega * t)
        _phase_groups(s, c, PG, nharm, work)
        y = Y[r]
        for j in range(m):
            x, v, kt = _element(j, y, n, width, gidx, P, work, s, c, omega)
            fe = _elastic(x, P[j, BLASH], _contact(x, P[j, BLASH]))
            X[r, j] = x
            Fe[r, j] = kt * fe
            Fd[r, j] = P[j, DAMP] * v
    return X, Fe, Fd
