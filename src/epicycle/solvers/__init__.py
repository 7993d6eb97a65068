"""The solvers layer: the method objects (:class:`~epicycle.solvers.methods.Dopri5`,
:class:`~epicycle.solvers.methods.RK4`, :class:`~epicycle.solvers.methods.RK4Variational`, the only
callers of the compiled steppers), their :class:`~epicycle.solvers.methods.SolverStatus`, the
options objects, and the steppers' readable twins."""
