"""The analysis layer: :func:`~epicycle.analysis.solve.simulate` and its initial states, the
periodicity and attractor verdicts, periodic orbits and Floquet multipliers, modes, speed sweeps
and stability maps."""
