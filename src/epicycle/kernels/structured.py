"""One entry point for the specialised right-hand sides; the packed array's type picks the model's.

The torsional model's planetary form (:mod:`.planetary`) is a C-ordered array, the lateral
model's (:mod:`.lateral`) a Fortran-ordered one (each planet's coefficients, a column, are then
contiguous).  The memory layout is part of numba's array type, so :func:`rhs_structured` and
:func:`tangent_structured` select the model's kernel when a caller is compiled and not at every
call: a runtime branch on ``PS[CO, CO_KIND]`` made the one function hold both bodies and cost
20 ns a call more on both models (measured, interleaved; of 51 ns torsional).  ``CO_KIND`` stays
in both layouts, and the builders and tests check that it agrees with the layout.
"""

from numba.extending import overload

from epicycle.kernels.common import JIT_OPTIONS
from epicycle.kernels.lateral import lateral_body, lateral_tangent_columns, rhs_lateral
from epicycle.kernels.planetary import planetary_body, rhs_planetary, tangent_columns


def _is_lateral(PS):
    return PS.flags.f_contiguous and not PS.flags.c_contiguous


def rhs_structured(t, y, PS, dy, state=None, xv=None, Kt=None):
    """dy/dt of the model whose planetary form is ``PS``, into ``dy`` (arguments as in
    :func:`.planetary.planetary_body` and :func:`.lateral.lateral_body`).  Called from Python it
    runs the compiled :func:`.planetary.rhs_planetary` or :func:`.lateral.rhs_lateral`."""
    (rhs_lateral if _is_lateral(PS) else rhs_planetary)(t, y, PS, dy, state, xv, Kt)


def tangent_structured(PS, Ktv, Ps, out, n):
    """J Ps by the model's structure (:func:`.planetary.tangent_columns`,
    :func:`.lateral.lateral_tangent_columns`)."""
    (lateral_tangent_columns if _is_lateral(PS) else tangent_columns)(PS, Ktv, Ps, out, n)


@overload(rhs_structured, jit_options=JIT_OPTIONS)
def _rhs_structured_typed(t, y, PS, dy, state=None, xv=None, Kt=None):
    if PS.layout == "F":
        def impl(t, y, PS, dy, state=None, xv=None, Kt=None):
            lateral_body(t, y, PS, dy, state, xv, Kt, None)
    else:
        def impl(t, y, PS, dy, state=None, xv=None, Kt=None):
            planetary_body(t, y, PS, dy, state, xv, Kt)
    return impl


@overload(tangent_structured, jit_options=JIT_OPTIONS)
def _tangent_structured_typed(PS, Ktv, Ps, out, n):
    if PS.layout == "F":
        def impl(PS, Ktv, Ps, out, n):
            lateral_tangent_columns(PS, Ktv, Ps, out, n)
    else:
        def impl(PS, Ktv, Ps, out, n):
            tangent_columns(PS, Ktv, Ps, out, n)
    return impl


__all__ = ["rhs_structured", "tangent_structured"]
