"""Every numba-compiled function of epicycle, in one package.

============================ ==================================================================
module                       owns
============================ ==================================================================
:mod:`.common`               the numba decorator, status codes, packed columns, DOPRI5 tableau
:mod:`.elements`             the generic right-hand side :func:`rhs` (any model, the reference
                             kernel) and :func:`element_response`
:mod:`.planetary`            :func:`rhs_planetary`, the torsional model's specialised
                             right-hand side, its Jacobian products (``tangent_columns``)
                             and :func:`sincos`
:mod:`.lateral`              :func:`.lateral.rhs_lateral`, the lateral model's specialised
                             right-hand side and its Jacobian products
:mod:`.structured`           :func:`.structured.rhs_structured` and ``tangent_structured``:
                             the one entry point of the steppers, which compiles the model's
                             body by the packed array's layout (C: torsional, F: lateral)
:mod:`.steppers`             :func:`dopri5_solve`, :func:`rk4_solve`, :func:`rk4_monodromy`
============================ ==================================================================

The model enters as flat arrays (built by :class:`epicycle.model.system.System`, its ``params``):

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
PS         (r, L)  the model's planetary form (:mod:`.planetary`, C-ordered, or :mod:`.lateral`,
                   Fortran-ordered); None: the generic kernel runs (a model without the
                   structure, or a caller asking for the reference)
========== ======= ==============================================================================

Columns of P: GVAL..GVAL+w-1 = G[j, gidx[j]] (deflection x = G q + crack(t) - e(t) + offset); HVAL.. =
H[gidx[j], j] (generalised force Q = torque - H F, H = G^T for "lagrange"); KMEAN mean stiffness
[N/m]; KVAR = 2 k_a / pi [N/m] (Eq. 9); BLASH half backlash [m]; DAMP [N s/m]; EAMP error
amplitude [m]; CRACK imposed crack displacement amplitude [m]; OFFSET static mesh displacement of a
pin position error [m].  One packed array keeps the compiled calls cheap
(each array argument costs reference counting at every call).

The state is y = (q, qdot), q the deviations from the nominal rigid rotation.  The readable
pure-Python twins are :func:`epicycle.model.equations.rhs_python` (right-hand side) and
:mod:`epicycle.solvers.stepping` (steppers); the tests hold each kernel to its twin, and the specialised
right-hand side to the generic one.

Status codes returned by the solvers: 0 success, 1 too many steps, 2 step size underflow,
3 non-finite state, 4 deviation beyond the divergence limit.
"""
from epicycle.kernels.common import (A21, A31, A32, A41, A42, A43, A51, A52, A53, A54, A61, A62, A63, A64, A65, A71,
                                     A73, A74, A75, A76, BLASH, C2, C3, C4, C5, CRACK, D1, D3, D4, D5, D6, D7, DAMP,
                                     DIVERGED, E1, E3, E4, E5, E6, E7, EAMP, FREE, GVAL, HVAL, INV_ODD, KMEAN, KVAR,
                                     MAX_STEPS, MAX_WIDTH, N_COLUMNS, NON_FINITE, OFFSET, STEP_UNDERFLOW, SUCCESS)
from epicycle.kernels.elements import element_response, rhs
from epicycle.kernels.planetary import rhs_planetary, sincos
from epicycle.kernels.steppers import dopri5_solve, rk4_monodromy, rk4_solve

__all__ = ["rhs", "rhs_planetary", "sincos", "element_response", "dopri5_solve", "rk4_solve", "rk4_monodromy",
           "SUCCESS", "MAX_STEPS", "STEP_UNDERFLOW", "NON_FINITE", "DIVERGED", "FREE", "MAX_WIDTH", "N_COLUMNS",
           "GVAL", "HVAL", "KMEAN", "KVAR", "BLASH", "DAMP", "EAMP", "CRACK", "OFFSET", "INV_ODD",
           "A21", "A31", "A32", "A41", "A42", "A43", "A51", "A52", "A53", "A54", "A61", "A62", "A63", "A64",
           "A65", "A71", "A73", "A74", "A75", "A76", "C2", "C3", "C4", "C5", "D1", "D3", "D4", "D5", "D6",
           "D7", "E1", "E3", "E4", "E5", "E6", "E7"]
