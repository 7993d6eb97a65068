"""A repeated natural frequency's mode shapes do not depend on the eigensolver's choice of basis
(analysis.modal.canonical_basis): the planet modes of a symmetric train come out the same for
any rotation of the eigenspace, and they remain eigenvectors."""

import numpy as np
import pytest
import scipy.linalg as sla

from epicycle.analysis.modal import canonical_basis, modes, system_modes
from epicycle.model.system import System


def _eig(system):
    K, M = system.mean_stiffness_matrix, system.M
    w2, V = sla.eigh(K, M)
    return K, M, w2, V, np.sqrt(np.abs(w2)) / (2 * np.pi)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_basis_is_the_same_for_any_rotation_of_the_eigenspace(fan, seed):
    system = System.from_config(fan, warn=False)
    K, M, w2, V, f = _eig(system)
    planet = np.flatnonzero(np.abs(f - f[2]) < 1e-6 * f[2])
    assert planet.size == system.train.n_planets - 1           # the planet modes: N - 1 at one frequency
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(planet.size, planet.size)))
    W = V.copy()
    W[:, planet] = V[:, planet] @ Q                             # another valid eigenbasis
    a, b = canonical_basis(V, f), canonical_basis(W, f)
    np.testing.assert_allclose(b, a, atol=1e-9 * np.abs(a).max())
    for j in planet:                                            # still eigenvectors of K v = w^2 M v
        v = a[:, j]
        assert np.linalg.norm(K @ v - w2[j] * (M @ v)) <= 1e-9 * np.linalg.norm(K @ v)
    assert np.linalg.matrix_rank(a[:, planet]) == planet.size  # still a basis of the eigenspace


def test_the_planet_modes_of_fan2016_in_the_canonical_basis(fan):
    """With 5 planets: mode k moves planet k against planet 5, sun and carrier still."""
    res = modes(fan)
    planet = [m for m in res.modes if m.kind == "planet"]
    assert len(planet) == 4
    for k, m in enumerate(planet):
        expected = np.zeros(7)
        expected[2 + k], expected[6] = 1.0, -1.0
        np.testing.assert_allclose(m.shape, expected, atol=1e-9)


def test_simple_frequencies_are_left_alone(fan):
    system = System.from_config(fan, warn=False)
    _, _, _, V, f = _eig(system)
    single = [j for j in range(len(f)) if np.sum(np.abs(f - f[j]) < 1e-6 * max(f[j], 1.0)) == 1]
    assert single
    np.testing.assert_array_equal(canonical_basis(V, f)[:, single], V[:, single])
    assert len(system_modes(system).modes) == len(f)
