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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .equations import System, as_system

__all__ = ["Mode", "ModalResult", "modes"]


@dataclass(frozen=True)
class Mode:
    """One mode: frequency [Hz] (negative = imaginary, i.e. unstable), kind, shape (one value per
    DOF, normalised to a largest entry of 1)."""

    frequency: float
    kind: str
    shape: tuple

    def to_dict(self, dof_names):
        return {"frequency_hz": self.frequency, "kind": self.kind,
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
        from .plotting import plot_modes
        return plot_modes(self, ax=ax)


def _classify(shape, freq, f_max, n_planets):
    if abs(freq) < 1e-6 * f_max:
        return "rigid-body"
    sc = np.abs(shape[:2]).max()
    planets = shape[2:]
    if sc < 1e-6 * np.abs(planets).max() and abs(planets.sum()) < 1e-6 * np.abs(planets).max() * n_planets:
        return "planet"
    return "rotational"


def system_modes(system: System) -> ModalResult:
    """Modes of an assembled :class:`~epicycle.equations.System`."""
    K = system.mean_stiffness_matrix
    M = system.M
    if system.formulation == "lagrange":
        w2, V = sla.eigh(K, M)
    else:
        w2, V = sla.eig(K, M)
        order = np.argsort(w2.real)
        w2, V = w2[order].real, V[:, order].real
    freq = np.sign(w2) * np.sqrt(np.abs(w2)) / (2 * np.pi)
    f_max = float(np.max(np.abs(freq)))
    out = []
    for i in range(len(freq)):
        v = V[:, i] / V[np.argmax(np.abs(V[:, i])), i]
        kind = _classify(v, freq[i], f_max, system.train.n_planets)
        if freq[i] < 0 and kind != "rigid-body":
            kind += " (unstable: imaginary frequency)"
        out.append(Mode(float(freq[i]) if kind != "rigid-body" else 0.0, kind, tuple(float(a) for a in v)))
    return ModalResult(system.formulation, tuple(system.dof_names), tuple(out))


def modes(model) -> ModalResult:
    """Natural frequencies [Hz] and mode shapes of the configured train (mean stiffness, no backlash).

    ``model``: a :class:`~epicycle.config.Config` or an assembled :class:`~epicycle.equations.System`.
    The imposed-shift crack does not enter the linear mean system (its shift is a forcing, not a
    stiffness), so cracked and healthy trains have the same modes here.  The model's warnings (crack
    forcing, torque balance) concern the time response and are not raised here.
    """
    return system_modes(as_system(model, warn=False))
