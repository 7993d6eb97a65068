"""Natural frequencies and mode shapes of the mean linear system.

The time-averaged, backlash-free model M qdd + K q = 0 with K = H diag(k_mean) G.  For the
Lagrangian formulation K is symmetric and M positive definite: ``scipy.linalg.eigh(K, M)``.  The
paper's printed equations give a non-symmetric K; its eigenvalues of M^-1 K are then general, and a
negative one (an imaginary frequency) is a static instability, reported as such.

Each mode is classified as

* ``rigid-body``: zero frequency, the Willis kinematics (a 1-DOF mechanism with the ring fixed);
* ``planet``: sun and carrier at rest, planets moving with zero sum (N - 1 of them in a train of
  equally spaced, identical planets; Lin & Parker 1999 call them planet modes);
* ``rotational``: all others (sun, carrier and planets moving together).

The lateral model's modes (``model.type = "lateral"``, its non-rotating system) are classified after
Lin & Parker (1999): ``rotational`` (central members rotate only, every planet moves alike;
multiplicity 1; the zero-frequency Willis mode is ``rigid-body``), ``translational`` (central members
translate only; multiplicity 2), ``planet`` (central members still; multiplicity N - 3), else
``mixed`` (a train without that symmetry).  Each mode carries its ``multiplicity`` (the number of
modes within a relative 1e-6 of its frequency).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from epicycle.model.system import System, as_system

__all__ = ["Mode", "ModalResult", "modes"]


@dataclass(frozen=True)
class Mode:
    """One mode: frequency [Hz] (negative = imaginary, i.e. unstable), kind, shape (one value per
    DOF, normalised to a largest entry of 1)."""

    frequency: float
    kind: str
    shape: tuple
    multiplicity: int = 1

    def to_dict(self, dof_names):
        return {"frequency_hz": self.frequency, "kind": self.kind, "multiplicity": self.multiplicity,
                "shape": dict(zip(dof_names, self.shape))}


@dataclass(frozen=True)
class ModalResult:
    formulation: str
    dof_names: tuple
    modes: tuple

    @property
    def frequencies(self) -> np.ndarray:
        return np.array([m.frequency for m in self.modes])

    def to_dict(self) -> dict:
        return {"formulation": self.formulation, "modes": [m.to_dict(self.dof_names) for m in self.modes]}

    def plot(self, ax=None):
        """Mode shapes (one bar group per DOF, one colour per mode) with their frequencies; returns
        the figure (delegates to :func:`epicycle.plotting.plot_modes`)."""
        from epicycle.plotting import plot_modes
        return plot_modes(self, ax=ax)


def _classify(shape, freq, f_max, n_planets):
    if abs(freq) < 1e-6 * f_max:
        return "rigid-body"
    sc = np.abs(shape[:2]).max()
    planets = shape[2:]
    if sc < 1e-6 * np.abs(planets).max() and abs(planets.sum()) < 1e-6 * np.abs(planets).max() * n_planets:
        return "planet"
    return "rotational"


def _multiplicities(freq, rel=1e-6):
    f_max = max(float(np.max(np.abs(freq))), 1e-300)
    return [int(np.sum(np.abs(freq - f) <= rel * max(abs(f), 1e-3 * f_max))) for f in freq]


def canonical_basis(V, freq, rel=1e-6):
    """``V`` with the columns of every repeated frequency replaced by one basis of their eigenspace
    that does not depend on round-off: the basis whose components at the first coordinates that
    span the space (in coordinate order) form the identity.

    A repeated eigenvalue (the planet modes: N - 1 of them at one frequency) leaves its eigenvectors
    any basis of the eigenspace, and LAPACK's choice changes with the machine; this one is fixed
    by the space alone (to round-off)."""
    V = np.array(V, dtype=float, copy=True)
    mult = _multiplicities(np.asarray(freq, dtype=float), rel)
    f_max = max(float(np.max(np.abs(freq))), 1e-300)
    done = set()
    for i, k in enumerate(mult):
        if k < 2 or i in done:
            continue
        cols = [j for j in range(len(freq)) if abs(freq[j] - freq[i]) <= rel * max(abs(freq[i]), 1e-3 * f_max)]
        done.update(cols)
        S = V[:, cols]
        scale = float(np.abs(S).max())
        piv = []
        for r in range(S.shape[0]):
            trial = S[piv + [r], :]
            if np.linalg.matrix_rank(trial, tol=1e-6 * scale) > len(piv):
                piv.append(r)
            if len(piv) == len(cols):
                break
        V[:, cols] = S @ np.linalg.inv(S[piv, :])
    return V


def _lateral_modes(system) -> ModalResult:
    """Modes of the lateral model's non-rotating system, classified (module docstring)."""
    K = system.stationary_stiffness_matrix
    w2, V = sla.eigh(K, system.M)
    freq = np.sqrt(np.abs(w2)) / (2 * np.pi)
    V = canonical_basis(V, freq)
    mult = _multiplicities(freq)
    N = system.train.n_planets
    tr = system.train
    names = system.dof_names
    ix = {name: i for i, name in enumerate(names)}
    # length scale of every coordinate: rotations times their radius, translations as they are
    scale = np.ones(len(names))
    scale[ix["sun"]], scale[ix["carrier"]], scale[ix["ring"]] = tr.r_bs, tr.r_c, tr.r_br
    scale[2:2 + N] = tr.r_bp
    central_rot = [ix["sun"], ix["carrier"], ix["ring"]]
    central_tr = [ix[f"{m}_{a}"] for m in ("sun", "ring", "carrier") for a in "xy"]
    planet_sets = [[2 + i, ix[f"planet{i + 1}_r"], ix[f"planet{i + 1}_t"]] for i in range(N)]
    f_max = float(freq.max())
    out = []
    for i in range(len(freq)):
        v = V[:, i] * scale
        tol = 1e-6 * np.abs(v).max()
        still_rot = np.abs(v[central_rot]).max() < tol
        still_tr = np.abs(v[central_tr]).max() < tol
        alike = all(np.abs(v[ps] - v[planet_sets[0]]).max() < tol for ps in planet_sets)
        if freq[i] < 1e-6 * f_max:
            kind = "rigid-body"
        elif still_rot and still_tr:
            kind = "planet"
        elif still_tr and alike:
            kind = "rotational"
        elif still_rot:
            kind = "translational"
        else:
            kind = "mixed"
        shape = V[:, i] / V[np.argmax(np.abs(V[:, i])), i]
        out.append(Mode(float(freq[i]) if kind != "rigid-body" else 0.0, kind, tuple(float(a) for a in shape), mult[i]))
    return ModalResult(system.formulation, tuple(names), tuple(out))


def system_modes(system: System) -> ModalResult:
    """Modes of an assembled :class:`~epicycle.model.system.System`."""
    if system.family == "lateral":
        return _lateral_modes(system)
    K = system.mean_stiffness_matrix
    M = system.M
    if system.formulation == "lagrange":
        w2, V = sla.eigh(K, M)
    else:
        w2, V = sla.eig(K, M)
        order = np.argsort(w2.real)
        w2, V = w2[order].real, V[:, order].real
    freq = np.sign(w2) * np.sqrt(np.abs(w2)) / (2 * np.pi)
    V = canonical_basis(V, freq)
    f_max = float(np.max(np.abs(freq)))
    out = []
    for i in range(len(freq)):
        v = V[:, i] / V[np.argmax(np.abs(V[:, i])), i]
        kind = _classify(v, freq[i], f_max, system.train.n_planets)
        if freq[i] < 0 and kind != "rigid-body":
            kind += " (unstable: imaginary frequency)"
        out.append(Mode(float(freq[i]) if kind != "rigid-body" else 0.0, kind, tuple(float(a) for a in v)))
    mult = _multiplicities(np.array([m.frequency for m in out]))
    out = [Mode(m.frequency, m.kind, m.shape, k) for m, k in zip(out, mult)]
    return ModalResult(system.formulation, tuple(system.dof_names), tuple(out))


def modes(model) -> ModalResult:
    """Natural frequencies [Hz] and mode shapes of the configured train (mean stiffness, no backlash).

    ``model``: a :class:`~epicycle.config.Config` or an assembled :class:`~epicycle.model.system.System`.
    The imposed-shift crack does not enter the linear mean system (its shift is a forcing, not a
    stiffness), so cracked and healthy trains have the same modes here.  The model's warnings (crack
    forcing, torque balance) concern the time response and are not raised here.
    """
    return system_modes(as_system(model, warn=False))
