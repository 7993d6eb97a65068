"""epicycle: nonlinear dynamics of planetary gear trains and carrier-plate crack diagnosis.

Implements the torsional (2+N)-DOF model of Fan et al. (Chin. J. Aeronaut. 2016) in a
consistent Lagrangian form (and as printed, for comparison), and a translational-rotational
3(N+3)-DOF model with a housing accelerometer (``model.type = "lateral"``), compiled with numba.

======================== ========================================================================
module                   owns
======================== ========================================================================
``train``                gear geometry and inertias; ratios Eq. (1)-(2); Table 1 frequencies, Eq. (3)
``mesh``                 mesh stiffness Eq. (9)-(11), backlash Eq. (12), damping Eq. (13), errors Eq. (8)
``crack``                shift law Eq. (14), Table 4 refit, breathing Eq. (16), severity Table 2
``operating``            sun speed and torque pair (balanced T_L = T_D i by default)
``config``               TOML configurations and presets, validation with one-line errors
``options``              solver methods (:class:`Dopri5`, :class:`RK4`) and :class:`SolverOptions`
``equations``            model -> flat arrays (G, H, M); readable right-hand side (the kernels' twin)
``lateral``              the lateral model's coordinates, meshes, supports, carrier-speed terms (numpy)
``lateral_system``       the lateral model assembled: crack, pin errors, the kernels' dense and planetary forms
``kernels``             every ``@njit`` function (a package): the generic and the specialised
                         (planetary: torsional, lateral) right-hand sides, DOPRI5, RK4, RK4 monodromy
``stepping``             readable pure-Python twins of the compiled steppers
``solve``                :func:`simulate`: lead time, sampling, periodicity verdict, status
``attractors``           do other initial states end on the same steady state? (``solver.attractor_starts``)
``result``               :class:`Simulation` (variables, xarray Dataset on demand, status), netCDF I/O
``result_arrays``        a result's variables as numpy arrays; the netCDF writer without xarray
``modal``                natural frequencies and mode shapes of the mean linear system (lateral: Lin-Parker classes)
``sensor``               the virtual ring sensor (transmission-path windows, noise, tach); the housing accelerometer
``features``             the N f_c crack feature and its curves over crack length and torque
``diagnose``             a recording's diagnosis: domain checks, a decision at a stated false-alarm rate
                         (calibrated on scattered populations), then length, interval and post
``feature_inversion``    the paper's inversion of a noise-free feature curve (for the reproduction)
``io``                   signal files in (netCDF, CSV, WAV), tach pulses
``periodic``             periodic orbits by shooting, Floquet multipliers, synthesised signals
``frequency_response``   sun-speed sweeps up and down by continuation (Fig. 10)
``sweep``                sweep specs into a Zarr store (cases on the case runner), resume, status
``sweep_store``          the store's life: atomic creation, writer lock, spec digest, per-case checksums
``stability``            parametric-instability maps (LTP and orbit Floquet multipliers over a grid)
``detect``               detection studies: the cases on the case runner into a crash-safe store
``detection_case``       one case of a study: the record (noise floor, gain, tone), its detectors and regime
``detection_spec``       a detection study's spec: matched populations, label-blind scatter, train/test split
``detection_stats``      held-out false alarms, AUC with null bands, ROC, POD fits, chosen detector, census
``pod``                  POD after MIL-HDBK-1823A: hit/miss and censored a-hat-vs-a fits, a50, a90, a90/95
``detect_cli``           ``epicycle detect``: the study's files (store, statistics, figures, tables)
``indicators``           TSA, regular/residual/difference, condition indicators, planetary methods
``reproduce``            every table and figure of the paper with verdicts; ``report``: the HTML page
``spectrum``             amplitude and order spectra, characteristic lines
``carrier``              the carrier plate's static finite elements (Table 4 for any carrier; a package)
``plotting``             figures (with ``carrier.plotting``, the only modules that import matplotlib)
``precompile``           ``epicycle compile``: every kernel specialisation compiled once, in parallel
``cli``                  the ``epicycle`` command (``cli_parser``: its subcommands and flags;
                         ``_numba_start``: numba started without its scipy.linalg probe)
======================== ========================================================================

Quick start::

    import epicycle
    cfg = epicycle.load_preset("fan2016").replace({"crack.length_mm": 60})
    sim = epicycle.simulate(cfg)
    sim.status.message, sim.dataset.F_sp
"""

from epicycle._version import __version__

_LAZY = {
    "simulate": ("analysis.solve", "simulate"),
    "Simulation": ("result", "Simulation"),
    "load_result": ("result", "load_result"),
    "Config": ("config", "Config"),
    "load_config": ("config", "load_config"),
    "load_preset": ("config", "load_preset"),
    "preset_names": ("config", "preset_names"),
    "GearTrain": ("model.train", "GearTrain"),
    "characteristic_frequencies": ("model.train", "characteristic_frequencies"),
    "SolverOptions": ("solvers.options", "SolverOptions"),
    "Dopri5": ("solvers.methods", "Dopri5"),
    "RK4": ("solvers.methods", "RK4"),
    "modes": ("analysis.modal", "modes"),
    "System": ("model.system", "System"),
    "PeriodicOptions": ("solvers.options", "PeriodicOptions"),
    "RK4Variational": ("solvers.methods", "RK4Variational"),
    "run_cases": ("studies.runner", "run_cases"),
    "periodic_orbit": ("analysis.periodic", "periodic_orbit"),
    "stability_map": ("analysis.stability", "stability_map"),
    "REFERENCES": ("references", "REGISTRY"),
    "simulate_periodic": ("analysis.periodic", "simulate_periodic"),
    "periodic_crack_feature": ("diagnosis.features", "periodic_crack_feature"),
    "feature_curves": ("diagnosis.features", "feature_curves"),
    "sweep_speed": ("analysis.frequency_response", "sweep_speed"),
    "diagnose": ("diagnosis.diagnose", "diagnose"),
    "read_signal": ("signals.files", "read_signal"),
    "Sensor": ("signals.sensor", "Sensor"),
    "LateralParameters": ("model.lateral", "LateralParameters"),
    "ConfigError": ("errors", "ConfigError"),
    "EpicycleWarning": ("errors", "EpicycleWarning"),
}

__all__ = sorted(_LAZY)


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


def __getattr__(name):
    if name in _LAZY:
        import importlib
        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(f".{mod}", __name__), attr)
    raise AttributeError(f"module 'epicycle' has no attribute {name!r}")
