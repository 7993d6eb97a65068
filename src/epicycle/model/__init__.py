"""The model layer: the gear train (Eq. 1-3), mesh physics (Eq. 8-13), the crack (Eq. 14-16),
the operating point, the lateral physics, the torsional equations (Eq. 5-7, 17-18), the assembled
model every analysis takes, and the one builder from configuration to model
(:meth:`epicycle.model.system.System.from_config`).  Imports only the core and the kernels."""
