"""epicycle.solvers."""
