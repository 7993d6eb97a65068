"""Initial states of a run: the options' start (zero deviation, static equilibrium, seeded random
without rigid-body velocity) and the last state of a previous result."""

from __future__ import annotations

import numpy as np

from epicycle.model.assembled import AssembledSystem
from epicycle.solvers.options import SolverOptions

__all__ = ["initial_state", "rigid_body_modes", "random_state", "state_of"]


def initial_state(system: AssembledSystem, options: SolverOptions):
    """(state y0, text) of ``options.initial_state`` for ``system`` (see :class:`SolverOptions`)."""
    from epicycle.errors import ConfigError
    from epicycle.model.equations import static_equilibrium
    n = system.n_dof
    kind = options.initial_state
    if kind == "zero":
        return np.zeros(2 * n), "zero deviation from the nominal rotation"
    if kind == "static":
        try:
            q, _ = static_equilibrium(system)
        except ValueError:
            raise ConfigError("solver.initial_state = 'static': at this load some meshes are out of contact in the "
                              "static equilibrium (use 'zero' or 'random')") from None
        return np.concatenate([q, np.zeros(n)]), "static equilibrium (mean stiffness, every mesh in contact)"
    s = options.initial_scale
    return (random_state(system, options.initial_seed, s),
            f"random (seed {options.initial_seed}, {s:g} rad on the angles, {s:g} x omega_m on the rates, "
            "no rigid-body velocity)")


def rigid_body_modes(system: AssembledSystem) -> np.ndarray:
    """The motions that load no spring (columns, orthonormal): the null space of the mean stiffness
    matrix, the train's free rotation (the torques drive it, no spring holds it)."""
    from scipy.linalg import null_space
    return null_space(np.asarray(system.mean_stiffness_matrix, dtype=float), rcond=1e-9)


def random_state(system: AssembledSystem, seed: int, scale: float) -> np.ndarray:
    """A seeded random initial state: Gaussian angles of ``scale`` [rad] and rates of
    ``scale`` x omega_m [rad/s], the rates' rigid-body part removed (projected out in the
    kinetic-energy inner product, so that no free rotation drifts the run towards the divergence
    limit: a start perturbs the meshes, not the train's speed)."""
    n = system.n_dof
    rng = np.random.default_rng(seed)
    q, v = rng.normal(0.0, scale, n), rng.normal(0.0, scale * system.omega_m, n)
    R = rigid_body_modes(system)
    if R.size:
        M = np.asarray(system.M, dtype=float)
        MR = M @ R
        v = v - R @ np.linalg.solve(R.T @ MR, MR.T @ v)
    return np.concatenate([q, v])


def state_of(sim):
    """(state y0, time t0, text) at the last sample of a previous :class:`Simulation`, to start a new
    run from (``simulate(..., y0=y0, t0=t0)``)."""
    from epicycle.errors import ConfigError
    ds = sim.dataset
    if ds.sizes.get("time", 0) == 0:
        raise ConfigError("initial state: the previous result has no samples")
    if "u_post" in ds:
        raise ConfigError("initial state: a compliant-post result does not store its post velocities; "
                          "start it from 'zero', 'static' or 'random'")
    if "displacement" in ds:                    # lateral model: the rotations, then ring and translations
        y0 = np.concatenate([ds.theta.values[-1], [ds.theta_ring.values[-1]], ds.displacement.values[-1],
                             ds.omega.values[-1], [ds.omega_ring.values[-1]], ds.velocity.values[-1]])
    else:
        y0 = np.concatenate([ds.theta.values[-1], ds.omega.values[-1]])
    t0 = float(ds.time.values[-1])
    return y0, t0, f"the last sample (t = {t0:.6g} s) of a previous result"
