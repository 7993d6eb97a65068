"""epicycle: nonlinear dynamics of planetary gear trains and carrier-plate crack diagnosis.

Implements the torsional (2+N)-DOF model of Fan et al. (Chin. J. Aeronaut. 2016) in a
consistent Lagrangian form (and as printed, for comparison), and a translational-rotational
3(N+3)-DOF model with a housing accelerometer (``model.type = "lateral"``), compiled with numba.

Layers, bottom to top (each imports only those below it; docs/architecture.md):

======================== ========================================================================
module or package        owns
======================== ========================================================================
``errors``               one-line errors (:class:`ConfigError`) and warnings; range checks
``strict_json``          JSON without NaN or Infinity
``toml_files``           reading TOML files: every way one can be wrong, one line
``cache``                the cache folder (``$EPICYCLE_CACHE`` or ``~/.cache/epicycle``)
``result_arrays``        a result's variables as numpy arrays; the netCDF writer without xarray
``_version``             the version, and the libraries' (:func:`library_versions`)
``kernels``              every ``@njit`` function: right-hand sides (generic, planetary, lateral),
                         DOPRI5, RK4, RK4 monodromy
``plotting``             matplotlib figures of typed results (no pyplot; computes nothing)
``studies``              the case runner (``runner``: in-process, Dask LocalCluster, scheduler;
                         ``clusters``: SLURM, Kubernetes, SSH) and crash-safe Zarr stores on a
                         path or any fsspec URL (``location``, ``lock``, ``store``)
``model``                train Eq. (1)-(3), mesh Eq. (8)-(13), crack Eq. (14)-(16), operating
                         point, lateral physics, torsional equations, the assembled model, the
                         builder :meth:`System.from_config`, the kernels' readable twins; the
                         single gear pair (``gear_pair``)
``signals``              the ring sensor and accelerometer, spectra, signal files, indicators
``solvers``              method objects (:class:`Dopri5`, :class:`RK4`, :class:`RK4Variational`),
                         :class:`SolverOptions`, :class:`PeriodicOptions`, the steppers' twins
``config``               TOML configurations and presets, validation with one-line errors
``references``           the reference registry and the references of a model
``result``               :class:`Simulation`, periodicity and attractor verdicts, netCDF I/O
``analysis``             :func:`simulate`, initial states, periodicity, attractors, periodic
                         orbits and Floquet multipliers, modes, speed sweeps, stability maps;
                         the gear pair's runs, sweeps and harmonic balance
``diagnosis``            the N f_c feature and its curves, sweeps, POD (MIL-HDBK-1823A),
                         detection studies and statistics, :func:`diagnose`, the paper's inversion
``carrier``              the carrier plate's static finite elements (Table 4 for any carrier)
``damage``               damage tolerance: load cycles, crack growth, detection before critical
``cli``                  the ``epicycle`` command, ``epicycle compile``, the reproduction and report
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
    "library_versions": ("_version", "library_versions"),
    "GearPair": ("model.gear_pair", "GearPair"),
    "simulate_pair": ("analysis.gear_pair", "simulate_pair"),
    "pair_frequency_response": ("analysis.gear_pair", "pair_frequency_response"),
    "harmonic_balance": ("analysis.harmonic_balance", "harmonic_balance"),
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
