"""The periodicity verdict of a response on the Poincare section at the mesh period."""

from __future__ import annotations

import numpy as np

from epicycle.model.equations import mesh_response
from epicycle.result import Periodicity

__all__ = ["periodicity"]


def periodicity(system, t_sec, q_sec, qdot_sec, max_period=8, tol=None):
    """Period of the response on the Poincare section t_k = t_0 + k T_m (T_m the mesh period).

    Compares mesh deflections and their rates (which do not see the rigid-body mode) at sections
    k and k + n.  The mismatch d_n is the largest difference over the window, relative to the
    largest value of that quantity; the verdict is period-n for the smallest n <= ``max_period``
    with d_n < ``tol`` (default 1e-4; :func:`simulate` uses 300 rtol within [1e-7, 1e-3], the
    level of the solver's own error at the sections), otherwise "not periodic".

    Returns
    -------
    Periodicity
    """
    tol = 1e-4 if tol is None else tol
    if len(t_sec) < 2 * max_period + 2:
        return Periodicity("unknown", 0, float("nan"),
                           f"not checked: {len(t_sec)} mesh periods kept, need {2 * max_period + 2}")
    r = mesh_response(system, t_sec, q_sec, qdot_sec)
    parts = [r["x"], r["xdot"]]
    mism = []
    for n in range(1, max_period + 1):
        d = max(float(np.max(np.abs(a[n:] - a[:-n]))) / max(float(np.max(np.abs(a))), 1e-300) for a in parts)
        mism.append(d)
        if d < tol:
            return Periodicity(f"period-{n}", n, d,
                               f"period-{n}: sections {n} mesh periods apart agree to {d:.1e} "
                               f"(relative) over {len(t_sec)} mesh periods")
    best = int(np.argmin(mism)) + 1
    return Periodicity("not periodic", 0, min(mism),
                       f"not periodic up to period-{max_period}: best mismatch {min(mism):.1e} at n = {best} "
                       f"(tolerance {tol:.0e}); the response may be quasi-periodic, chaotic or still in its "
                       "transient, and may depend on the initial state (lengthen solver.lead_time_s to check)")
