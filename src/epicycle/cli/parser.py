"""The ``epicycle`` command's argument parser: every subcommand, its flags and their help.

Only argparse is imported here, so that ``--help`` and refused flags stay fast (tests/unit/cli/test_startup.py).
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["build_parser"]


def _source_args(p):
    g = p.add_mutually_exclusive_group()
    g.add_argument("--preset", default=None, help="built-in preset (default fan2016; see 'epicycle preset list')")
    g.add_argument("--config", default=None, metavar="FILE", help="TOML configuration file")
    p.add_argument("--model", choices=["torsional", "lateral"],
                   help="model family (default: the configuration's model.type, torsional; lateral: the "
                        "translational-rotational model with its [lateral] section or the fan2016_lateral values)")


def _operating_args(p):
    p.add_argument("--sun-speed", type=float, metavar="RPM", help="sun speed [r/min]")
    p.add_argument("--torque", metavar="T", help="input torque on the sun, with its unit: '50%%' (of rated torque) or '345.5Nm'")


def _crack_args(p):
    p.add_argument("--crack-length", type=float, metavar="MM", help="carrier crack length [mm] (0 = healthy)")
    p.add_argument("--crack-post", type=int, metavar="K", help="cracked post 1..N")
    p.add_argument("--crack-model", choices=["imposed-shift", "compliant-post"],
                   help="crack model (default imposed-shift, the paper's)")
    p.add_argument("--formulation", choices=["lagrange", "paper"], help="equations of motion (default lagrange)")
    p.add_argument("--shift-table", metavar="CSV", help="finite-element shift table (Table 4 format, e.g. "
                   "'epicycle carrier-fe' output): the crack models' shift law and load case")


def _store_run_args(p, what):
    """--resume, --workers, --scheduler, --no-progress, --json of the commands that fill a store."""
    p.add_argument("--resume", action="store_true", help=f"continue an interrupted {what}: run only missing cases")
    p.add_argument("--workers", type=int, help="local worker processes (default: every core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--cluster", metavar="FILE", help="a cluster file: start SLURM, Kubernetes or SSH workers with "
                   "Dask's own deployers (docs/sweeps.md)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", action="store_true")


def _sensor_args(p):
    p.add_argument("--sensor-angle", type=float, metavar="DEG", help="sensor position on the ring [deg] (default 0)")
    p.add_argument("--noise-snr", type=float, metavar="DB", help="add white noise at this SNR [dB] to the sensor channels")
    p.add_argument("--seed", type=int, help="noise seed (default 0)")
    p.add_argument("--sensor", choices=["mesh-force", "accelerometer"],
                   help="mesh-force: the window sum of mesh forces [N] (default); accelerometer: the housing "
                        "acceleration [m/s^2] (lateral model)")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) that point at the command's --help."""

    def error(self, message):
        print(f"epicycle: error: {self.prog}: {message} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(2)


def build_parser():
    """The ``epicycle`` parser (``ap.commands``: the subcommands' parsers)."""
    ap = _Parser(prog="epicycle", description=(
        "Nonlinear dynamics of planetary gear trains and carrier-plate crack diagnosis "
        "(Fan et al., Chin. J. Aeronaut. 2016)."))
    ap.add_argument("--version", action="version", version=f"epicycle {_version()}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    ap.commands = sub.choices

    p = sub.add_parser("simulate", help="simulate a train, save netCDF and a figure")
    _source_args(p)
    _operating_args(p)
    _crack_args(p)
    p.add_argument("--duration", type=float, metavar="S", help="kept duration [s] (default 2)")
    p.add_argument("--lead-time", type=float, metavar="S", help="discarded transient [s] (default one carrier revolution)")
    p.add_argument("--fs", type=float, metavar="HZ", help="output sampling rate [Hz] (default 20000)")
    p.add_argument("--method", choices=["dopri5", "rk4"], help="time stepper (default dopri5)")
    p.add_argument("--rtol", type=float, help="relative tolerance of dopri5 (default 1e-6)")
    p.add_argument("--initial-state", metavar="KIND|FILE.nc",
                   help="zero (default), static, random (seeded by --seed), or a previous result's netCDF file "
                        "(start from its last sample)")
    p.add_argument("--attractor-starts", type=int, metavar="K",
                   help="also start from K seeded random states and say whether they end on the same attractor")
    p.add_argument("--no-events", dest="events", action="store_const", const=False, default=None,
                   help="step across contact changes instead of locating them (as scipy's solve_ivp does)")
    _sensor_args(p)
    p.add_argument("--out", metavar="FILE.nc", help="write the result (with the sensor channels) as netCDF")
    p.add_argument("--plot", metavar="FILE.png", help="write a figure of planet 1's mesh forces")
    p.add_argument("--sensor-plot", metavar="PREFIX", help="write PREFIX-time.png (Fig. 11) and PREFIX-spectrum.png (Fig. 12)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")

    p = sub.add_parser("features", help="N f_c feature curves over crack length x torque (Figs. 13-15)")
    _source_args(p)
    p.add_argument("--sun-speed", type=float, metavar="RPM", help="sun speed [r/min]")
    p.add_argument("--crack-post", type=int, metavar="K", help="cracked post 1..N")
    p.add_argument("--formulation", choices=["lagrange", "paper"])
    p.add_argument("--crack-model", choices=["imposed-shift", "compliant-post", "both"],
                   help="crack model; 'both' draws the two on the same figures (default imposed-shift)")
    p.add_argument("--lengths", metavar="MM,MM,...", help="crack lengths [mm] (default: Table 4's 14 lengths)")
    p.add_argument("--torques", metavar="PCT,PCT,...", default="25,50,75,100", help="torques [%% of rated] (default 25,50,75,100)")
    p.add_argument("--revolutions", type=int, default=10, help="kept carrier revolutions per run (default 10)")
    p.add_argument("--sensor", choices=["mesh-force", "accelerometer"],
                   help="the channel the feature is read from: mesh-force, the ring sensor [N] (default); "
                        "accelerometer, the housing acceleration [m/s^2] (lateral model)")
    p.add_argument("--sensor-angle", type=float, metavar="DEG", help="sensor position on the ring [deg] (default 0)")
    p.add_argument("--workers", type=int, help="processes (default: every core)")
    p.add_argument("--out-dir", default="epicycle-features", metavar="DIR")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("diagnose", help="decide whether a sensor signal shows a carrier-plate crack at a stated "
                       "false-alarm rate, then estimate its length and post")
    p.add_argument("signal", metavar="SIGNAL", help="epicycle netCDF, CSV or WAV")
    _source_args(p)
    _operating_args(p)
    p.add_argument("--far", type=float, default=0.05, metavar="RATE", help="false-alarm rate of the decision (default 0.05)")
    p.add_argument("--detector", "--feature", dest="detector", default="fc", metavar="NAME",
                   help="detector of the decision (default fc, the 1 x f_c line; nfc = the paper's N x f_c; any "
                        "detector of epicycle detect)")
    p.add_argument("--use-file-config", action="store_true",
                   help="take the file's whole recorded configuration (crack model, post, scatter): not blind")
    p.add_argument("--calibration-healthy", type=int, default=100, metavar="N",
                   help="healthy calibration records per crack model, half held out (default 100)")
    p.add_argument("--calibration-cracked", type=int, default=10, metavar="N",
                   help="cracked calibration records per crack model and length (default 10)")
    p.add_argument("--crack-post", type=int, metavar="K", help="calibrate cracks on this post only (default: every post)")
    p.add_argument("--crack-model", choices=["imposed-shift", "compliant-post"],
                   help="calibrate this crack model only (default: both)")
    p.add_argument("--fs", type=float, metavar="HZ", help="sampling rate [Hz] (CSV without a time column)")
    p.add_argument("--channel", help="signal column / variable / WAV channel")
    p.add_argument("--tach", metavar="COLUMN", help="tach column (CSV name or index, WAV index)")
    p.add_argument("--scale", type=float, metavar="N_PER_UNIT",
                   help="the model's unit (N; m/s^2 for the accelerometer) per unit of the file (required for WAV)")
    p.add_argument("--sensor-angle", type=float, metavar="DEG", help="sensor position [deg] (default: the configuration's)")
    p.add_argument("--tach-angle", type=float, default=0.0, metavar="DEG",
                   help="angle of planet 1 (in the direction of carrier rotation) when the tach fires [deg]; posts "
                        "are numbered from it (default 0: planet 1 at the sensor's reference)")
    p.add_argument("--workers", type=int, help="processes for the calibration runs")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("sweep-speed", help="frequency response: sun-speed sweep up and down by shooting (Fig. 10)")
    _source_args(p)
    p.add_argument("--fig10", action="store_true", help="the paper's Fig. 10 setting: alshyyab2007, N = 4, l = 0, "
                   "100-15000 r/min, 300 speeds, up and down")
    p.add_argument("--from", dest="speed_from", type=float, metavar="RPM", default=500.0)
    p.add_argument("--to", dest="speed_to", type=float, metavar="RPM", default=15000.0)
    p.add_argument("--points", type=int, default=300)
    p.add_argument("--direction", choices=["up", "down", "both"], default="both")
    p.add_argument("--torque", metavar="T", help="input torque, with its unit: '50%%' (of rated torque) or '345.5Nm'")
    p.add_argument("--workers", type=int, help="processes (default: one per sweep direction, at most every core)")
    p.add_argument("--out-dir", default="epicycle-sweep", metavar="DIR")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("sweep", help="parameter sweep on Dask into a Zarr store ('epicycle sweep status STORE': counts)")
    p.add_argument("spec", metavar="SPEC", help="sweep spec TOML (or the word 'status')")
    p.add_argument("store", nargs="?", metavar="STORE", help="with 'status': the store to inspect")
    p.add_argument("--out", metavar="STORE", help="Zarr store to write: a path or an fsspec URL (s3://bucket/sweep.zarr)")
    _store_run_args(p, "sweep")
    p.add_argument("--retry-failed", action="store_true", help="with --resume: also rerun failed cases")
    p.add_argument("--threads", action="store_true", help="one process with worker threads (debugging)")

    p = sub.add_parser("detect", help="detection study: ROC, POD and the 90 %% detectable crack length under scatter")
    p.add_argument("spec", metavar="SPEC", help="study spec TOML (docs/detection.md)")
    p.add_argument("--out", metavar="DIR", required=True, help="directory for study.zarr, detection.nc, figures, tables")
    p.add_argument("--store", metavar="URL", help="the study's Zarr store elsewhere: a path or an fsspec URL, e.g. "
                   "s3://bucket/study.zarr (default DIR/study.zarr)")
    _store_run_args(p, "study")

    p = sub.add_parser("carrier-fe", help="static finite-element analysis of the cracked carrier plate: "
                       "Table 4 (post shifts) for any carrier")
    p.add_argument("config_file", nargs="?", metavar="CONFIG",
                   help="TOML configuration; its [carrier] section describes the plate (absent keys: the fan2016 carrier)")
    p.add_argument("--preset", default=None, help="built-in preset for the gears and load (default fan2016)")
    p.add_argument("--config", default=None, metavar="FILE", help="the configuration, as a flag")
    p.add_argument("--lengths", default="0:145:14", metavar="FROM:TO:N",
                   help="crack lengths [mm], FROM:TO:N or MM,MM,... (default 0:145:14, Table 4's)")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for the table, fit, stiffnesses and figures")
    p.add_argument("--crack-post", type=int, metavar="K", help="cracked post 1..N (default carrier.crack_post, 1)")
    p.add_argument("--post-model", choices=["rigid", "elastic"], help="posts as rigid (default) or elastic inserts")
    p.add_argument("--analysis", choices=["plane-stress", "solid"],
                   help="plane stress (default), or the plate as a 3-D solid with the post load above the mid-plane "
                        "(its moment tilts the posts; slower, no stress intensity factors)")
    p.add_argument("--mesh-size", type=float, metavar="MM", help="element size away from the crack [mm]")
    p.add_argument("--tip-size", type=float, metavar="MM", help="element size at the crack tips [mm]")
    p.add_argument("--cache", metavar="DIR", help="result cache (default ~/.cache/epicycle/carrier-fe, or $EPICYCLE_CACHE)")
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--workers", type=int, help="local worker processes (default: every core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("damage-tolerance", help="crack growth from the carrier FE and the load spectrum, and the "
                       "probability that the monitor detects the crack before it is critical")
    p.add_argument("spec", metavar="SPEC", help="damage-tolerance spec TOML (docs/damage_tolerance.md)")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for the summary, tables and figures")
    p.add_argument("--cache", metavar="DIR", help="carrier-fe result cache (default ~/.cache/epicycle/carrier-fe)")
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the carrier-fe cache")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--workers", type=int, help="local worker processes (default: every core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("indicators", help="gear condition indicators of a signal (TSA on the carrier, planetary methods)")
    p.add_argument("signal", metavar="SIGNAL", help="epicycle netCDF, CSV, WAV, MATLAB .mat (v5, v7.3) or HDF5")
    _source_args(p)
    p.add_argument("--sun-speed", type=float, metavar="RPM", help="sun speed [r/min] (when there is no tach)")
    p.add_argument("--fs", type=float, metavar="HZ")
    p.add_argument("--channel")
    p.add_argument("--tach", metavar="COLUMN")
    p.add_argument("--records", type=int, default=1, help="split into K consecutive records for NA4/NB4 (default 1)")
    p.add_argument("--scale", type=float, metavar="K", help="multiply the samples by K (e.g. newtons per unit)")
    p.add_argument("--baseline", metavar="FILE", help="a healthy signal: adds NA4*")
    p.add_argument("--plot", metavar="FILE.png", help="figure of the TSA and its residual")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("reproduce", help="everything the paper shows: figures, data, an HTML report with verdicts")
    p.add_argument("--model", choices=["torsional", "lateral"], default="torsional",
                   help="the paper's torsional model (default) or the same steps on fan2016_lateral (accelerometer)")
    p.add_argument("--out", default="epicycle-report", metavar="DIR")
    p.add_argument("--quick", action="store_true", help="coarse grids (a smoke test, not results)")
    p.add_argument("--workers", type=int)
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("periodic", help="the periodic steady state by shooting, with Floquet stability")
    _source_args(p)
    _operating_args(p)
    _crack_args(p)
    p.add_argument("--period", type=int, default=1, help="look for a period-n orbit (n mesh periods; default 1)")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("stability-map", help="largest Floquet multiplier over sun speed x a parameter (instability tongues)")
    _source_args(p)
    p.add_argument("--speeds", default="500:20000:80", metavar="FROM:TO:N", help="sun speeds [r/min] (default 500:20000:80)")
    p.add_argument("--parameter", default="mesh.stiffness_amplitude_ratio", metavar="SECTION.KEY",
                   help="the configuration field on the other axis (default mesh.stiffness_amplitude_ratio)")
    p.add_argument("--values", default="0:0.6:13", metavar="FROM:TO:N", help="its values (default 0:0.6:13)")
    p.add_argument("--kind", choices=["linear", "orbit"], default="linear",
                   help="linear: the LTP system (no backlash, no forcing); orbit: the nonlinear period-1 orbit")
    p.add_argument("--workers", type=int)
    p.add_argument("--out-dir", default="epicycle-stability", metavar="DIR")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("cluster", help="what a cluster file starts (SLURM: the job script), without starting it")
    p.add_argument("cluster_file", metavar="FILE", help="cluster file TOML (docs/sweeps.md)")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("compile", help="compile every kernel once, in parallel (what a first run after install "
                       "would do step by step); later runs load numba's cache")
    p.add_argument("--workers", type=int, help="local worker processes (default: every core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("frequencies", help="ratios and characteristic frequencies (Table 1, Eq. 1-3)")
    _source_args(p)
    p.add_argument("--sun-speed", type=float, metavar="RPM", help="sun speed [r/min]")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("modes", help="natural frequencies and mode shapes of the mean linear system")
    _source_args(p)
    p.add_argument("--formulation", choices=["lagrange", "paper"])
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("preset", help="list or show the built-in presets")
    psub = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    psub.add_parser("list", help="names and descriptions").add_argument("--json", action="store_true")
    ps = psub.add_parser("show", help="print a preset's TOML (a template for your own configuration)")
    ps.add_argument("name")

    p = sub.add_parser("pair", help="a single spur gear pair with backlash ([pair] file): one run, or the frequency "
                       "response swept up and down with its jumps (docs/model.md section 16)")
    p.add_argument("pair_file", metavar="FILE", help="TOML file with a [pair] table (docs/examples/gear_pair.toml)")
    p.add_argument("--ratios", metavar="FROM:TO:STEP", help="sweep omega_m / omega_n up and down over these ratios")
    p.add_argument("--periods", type=int, default=300, help="mesh periods per run (default 300)")
    p.add_argument("--keep", type=int, default=40, help="of which the last are kept (default 40)")
    p.add_argument("--out", metavar="DIR", help="write the result (netCDF) and its figure here")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("demo", help="the paper's default case: fan2016, 50%% torque, 60 mm crack on post 1")
    p.add_argument("--out-dir", default="epicycle-demo", metavar="DIR", help="where to write demo.nc and demo.png")
    p.add_argument("--duration", type=float, default=2.0, metavar="S", help="kept duration [s] (default 2)")
    p.add_argument("--json", action="store_true")
    return ap


def _version():
    from epicycle._version import __version__
    return __version__

