"""Analytic tier: the lateral model's specialised right-hand side (its planetary form,
:mod:`epicycle.kernels.lateral`) against the generic dense kernel it replaces, over random
trains, options and states; its Jacobian products, its refusal without the structure, whole runs."""

import warnings
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import epicycle
from epicycle import kernels as K
from epicycle.kernels import lateral as L
from epicycle.kernels.planetary import CO, CO_KIND
from epicycle.kernels.structured import rhs_structured
from epicycle.model.lateral_system import lateral_planetary_form
from epicycle.model.system import System
from epicycle.solvers.methods import RK4, Dopri5, RK4Variational
from epicycle.solvers.options import SolverOptions


def _system(cfg):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return System.from_config(cfg, warn=False)


@pytest.fixture(scope="module")
def lateral():
    return epicycle.load_preset("fan2016_lateral")


@st.composite
def lateral_trains(draw):
    # tooth counts that space N planets equally (z_s + z_r divisible by N) without overlap
    n, (zs, zp, zr) = draw(st.sampled_from([(2, (38, 47, 132)), (3, (37, 47, 131)), (4, (37, 47, 131)),
                                            (5, (38, 47, 132)), (6, (40, 20, 80))]))
    compliant = draw(st.booleans())
    over = {"gears.n_planets": n, "gears.teeth_sun": zs, "gears.teeth_planet": zp, "gears.teeth_ring": zr,
            "crack.model": "compliant-post" if compliant else "imposed-shift",
            "crack.length_mm": draw(st.sampled_from([0.0, 20.0, 60.0, 140.0])),
            "crack.post": draw(st.integers(1, n)),
            "mesh.phasing": draw(st.sampled_from(["in-phase", "parker-lin"])),
            "mesh.stiffness_harmonics": draw(st.integers(1, 9)),
            "operating.input_torque_percent": draw(st.sampled_from([10.0, 50.0, 200.0])),
            "lateral.carrier_speed_terms": draw(st.booleans()),
            "lateral.post_compliance_radial": compliant and draw(st.booleans()),
            "lateral.sun_shaft_N_m_per_rad": draw(st.sampled_from([0.0, 1e5])),
            "lateral.carrier_shaft_N_m_per_rad": draw(st.sampled_from([0.0, 1e6])),
            "lateral.planet_bearing_radial_N_per_m": draw(st.sampled_from([1e7, 1e8, 1e10])),
            "lateral.ring_kg": draw(st.sampled_from([2.0, 6.0, 40.0]))}
    if draw(st.booleans()):
        over["mesh.pin_position_error_um"] = draw(st.lists(st.floats(-20, 20), min_size=n, max_size=n))
    if draw(st.booleans()):
        over["mesh.half_backlash_ring_planet_um"] = 0.0
    return over


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(over=lateral_trains(), seed=st.integers(0, 2 ** 32 - 1), t=st.floats(0.0, 30.0))
def test_lateral_form_equals_the_generic_dense_kernel(lateral, over, seed, t):
    """Same dy and the same mesh deflections / rates with every contact branch imposed or free,
    on N = 2..6 trains, both crack models (radial post compliance too), phased meshes, pin errors,
    zero backlash, shafts and the carrier-speed terms; the difference is rounding (<= 1e-15)."""
    system = _system(lateral.replace(over))
    p = system.params
    assert p.PS is not None and p.PS.flags.f_contiguous and p.PS[CO, CO_KIND] == L.LATERAL
    rng = np.random.default_rng(seed)
    n, m, N = system.n_dof, p.P.shape[0], system.train.n_planets
    y = np.concatenate([rng.normal(0, 3e-5, n), rng.normal(0, 0.5, n)])
    state = rng.choice(np.array([-1, 0, 1, K.FREE]), size=m).astype(np.int64)
    state[2 * N:] = 1              # the forced supports: no backlash, the steppers keep them at 1
    out = []
    for params in (p, p.generic()):
        dy, xv = np.zeros(2 * n), np.zeros(2 * m)
        K.rhs(t, y, *params, dy, np.empty(3 * p.PG.shape[0]), np.empty(n), None, state, xv)
        out.append((dy, np.concatenate([xv[:2 * N], xv[m:m + 2 * N]])))
    (dy_s, xv_s), (dy_g, xv_g) = out
    np.testing.assert_allclose(dy_s, dy_g, rtol=1e-10, atol=1e-10 * np.max(np.abs(dy_g)))
    np.testing.assert_allclose(xv_s, xv_g, rtol=1e-10, atol=1e-10 * np.max(np.abs(xv_g)))


@pytest.mark.slow          # 27 s: compiles the general lateral layout
def test_python_entry_point_dispatches_by_layout(lateral, fan):
    """rhs_structured from Python runs the model's kernel; the torsional form stays C-ordered."""
    for cfg in (lateral.replace({"crack.length_mm": 60.0}), fan.replace({"crack.length_mm": 60.0})):
        s = _system(cfg)
        p = s.params
        y = np.random.default_rng(3).normal(0, 1e-5, 2 * s.n_dof)
        a, b = np.empty(2 * s.n_dof), np.empty(2 * s.n_dof)
        rhs_structured(0.013, y, p.PS, a)
        K.rhs(0.013, y, *p.generic(), b, np.empty(3 * p.PG.shape[0]), np.empty(s.n_dof))
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10 * np.max(np.abs(b)))
    assert _system(fan).params.PS.flags.c_contiguous


def test_lateral_form_is_refused_without_its_structure(lateral):
    """None (the dense generic form runs) when a planet's shared coefficient differs, when a bearing
    couples another coordinate, when the mass matrix couples the sun, or when the sun meshes'
    stiffness laws differ."""
    s = _system(lateral.replace({"crack.length_mm": 60.0}))
    p = s.params
    group, n_loop = p.gidx[:, -1], p.gidx.shape[0]
    assert lateral_planetary_form(s, p.PG, group, n_loop) is not None
    N = s.train.n_planets

    def refused(**changes):
        return lateral_planetary_form(replace(s, **changes), p.PG, group, n_loop) is None

    G = s.G.copy()
    G[1, 1] *= 1.01                                  # planet 2's sun mesh: another base radius
    assert refused(G=G, H=G.T.copy())
    G = s.G.copy()
    j = list(s.element_names).index("planet1-bearing-radial")
    G[j, 0] = 1e-3                                   # a radial bearing on the sun's rotation
    assert refused(G=G, H=G.T.copy())
    H = s.H.copy()
    H[0, 0] *= 1.01                                  # H != G^T on a mesh
    assert refused(H=H)
    M = s.M.copy()
    M[0, 2] = M[2, 0] = 1e-4                         # sun coupled to a planet
    assert refused(M=M)
    kmean = s.arrays.kmean.copy()
    kmean[N - 1] *= 1.01
    assert refused(arrays=s.arrays._replace(kmean=kmean))


@pytest.mark.parametrize("over", [{"crack.length_mm": 60.0},
                                  {"crack.model": "compliant-post", "crack.length_mm": 40.0, "lateral.post_compliance_radial": True},
                                  {"lateral.carrier_speed_terms": True, "mesh.phasing": "parker-lin"},
                                  {"mesh.pin_position_error_um": [5.0, -3.0, 0.0, 2.0, 0.0],
                                   "mesh.half_backlash_sun_planet_um": 0.0}])
def test_lateral_monodromy_equals_the_generic_one(lateral, over):
    """The variational kernel with the lateral form's J Phi (its body linearised, column by column):
    the same trajectory and monodromy as the dense generic route."""
    system = _system(lateral.replace(over))
    y0 = np.random.default_rng(2).normal(0, 1e-6, 2 * system.n_dof)
    (ta, Pa), (tb, Pb) = (RK4Variational(100, specialised=sp).integrate(system, y0, 1) for sp in (True, False))
    np.testing.assert_allclose(ta, tb, rtol=1e-10, atol=1e-10 * np.max(np.abs(tb)))
    np.testing.assert_allclose(Pa, Pb, rtol=1e-8, atol=1e-9 * np.max(np.abs(Pb)))


@pytest.mark.parametrize("method", [Dopri5(rtol=1e-8, atol=1e-14), RK4(step=1e-6)])
def test_lateral_simulate_specialised_equals_generic(lateral, method):
    """A whole lateral run with its contact changes located (or fixed steps): the same step counts
    and the same samples to 1e-9 of the force scale.  A short lead: the lateral train's motion is
    irregular, and over the default lead (many mesh periods) a rounding difference moves a contact
    change and with it the step sequence (measured: 307,137 against 307,890 calls at rtol 1e-8)."""
    cfg = lateral.replace({"crack.length_mm": 60.0})
    runs = [epicycle.simulate(_system(cfg), SolverOptions(replace(method, specialised=sp), duration=0.01, fs=20000.0,
                                                          lead_time=0.005))
            for sp in (True, False)]
    assert runs[0].status.ok and runs[1].status.ok
    assert runs[0].status.info["rhs_calls"] == runs[1].status.info["rhs_calls"]
    a, b = (r.dataset.F_sp.values for r in runs)
    assert float(np.max(np.abs(a - b)) / np.max(np.abs(b))) <= 1e-9
