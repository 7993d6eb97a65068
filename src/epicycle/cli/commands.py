"""The ``epicycle`` subcommands: each reads its parsed arguments, calls the API and prints text
or ``--json`` (:data:`COMMANDS`; the parser is :mod:`epicycle.cli.parser`, the entry point and the
error handling :mod:`epicycle.cli.main`)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from epicycle.errors import ConfigError

__all__ = ["COMMANDS"]


def _load(args, base=None):
    from epicycle.config import load_config, load_preset
    if base is not None:
        cfg = base
    else:
        cfg = load_config(args.config) if args.config else load_preset(args.preset or "fan2016")
    changes = {}
    if getattr(args, "sun_speed", None) is not None:
        changes["operating.sun_speed_rpm"] = args.sun_speed
    if getattr(args, "torque", None) is not None:
        from epicycle.model.operating import parse_torque
        changes["operating.input_torque_Nm"] = parse_torque(args.torque, cfg.operating.rated_torque)
        changes["operating.input_torque_percent"] = None
    if getattr(args, "crack_length", None) is not None:
        changes["crack.length_mm"] = args.crack_length
    if getattr(args, "crack_post", None) is not None:
        changes["crack.post"] = args.crack_post
    if getattr(args, "crack_model", None) in ("imposed-shift", "compliant-post"):
        changes["crack.model"] = args.crack_model
    if getattr(args, "shift_table", None):
        changes["crack.shift_table"] = str(Path(args.shift_table).resolve())
        # the table's fit and load case replace the preset's law and Table 3-4 load case
        changes.update({"crack.coefficients_deg": None, "crack.post_force_N": None, "crack.post_shift0_deg": None})
    if getattr(args, "formulation", None):
        changes["model.formulation"] = args.formulation
    if getattr(args, "model", None):
        changes["model.type"] = args.model
    if getattr(args, "sensor", None):
        changes["sensor.kind"] = args.sensor
    options = [("duration", "solver.duration_s"), ("lead_time", "solver.lead_time_s"),
               ("method", "solver.method"), ("rtol", "solver.rtol"), ("sensor_angle", "sensor.angle_deg"),
               ("noise_snr", "sensor.noise_snr_db"), ("seed", "sensor.seed"),
               ("attractor_starts", "solver.attractor_starts")]
    if getattr(args, "command", "") not in ("diagnose", "indicators"):   # there --fs is the file's rate
        options.append(("fs", "solver.fs_hz"))
    for attr, key in options:
        if getattr(args, attr, None) is not None:
            changes[key] = getattr(args, attr)
    if getattr(args, "events", None) is False:
        changes["solver.events"] = False
    kind = getattr(args, "initial_state", None)
    if kind in ("zero", "static", "random"):
        changes["solver.initial_state"] = kind
        if kind == "random" and getattr(args, "seed", None) is not None:
            changes["solver.initial_state_seed"] = args.seed
    return cfg.replace(changes) if changes else cfg


def _refs(refs):
    return [r.to_dict() for r in refs]


def _print(obj, as_json, text):
    if as_json:
        reasons = {}
        from epicycle.strict_json import jsonable
        data = jsonable(obj, "", reasons)
        if reasons and isinstance(data, dict):
            data["null_reasons"] = dict(data.get("null_reasons", {}), **reasons)
        print(json.dumps(data, indent=2, allow_nan=False))
    else:
        print(text)


_FIGURE_TYPES = None


def _check_out(path, kind, flag):
    """Refuse, before any computation, an output ``path`` that cannot be written or whose suffix is
    not that of its format (``kind``: "netcdf", "figure", "dir", "zarr"); returns the Path."""
    import os
    global _FIGURE_TYPES
    if path is None:
        return None
    p = Path(path)
    if kind == "dir":
        if p.exists() and not p.is_dir():
            raise ConfigError(f"{flag} {path}: exists and is not a directory")
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"{flag} {path}: cannot create the directory ({exc.strerror})") from None
        if not os.access(p, os.W_OK):
            raise ConfigError(f"{flag} {path}: the directory is not writable")
        return p
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise ConfigError(f"{flag} {path}: the directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise ConfigError(f"{flag} {path}: the directory {str(parent)!r} is not writable")
    suffix = p.suffix.lower().lstrip(".")
    if kind == "netcdf" and suffix not in ("nc",):
        raise ConfigError(f"{flag} {path}: the suffix decides the format (accepted: .nc for netCDF)")
    if kind == "figure":
        if _FIGURE_TYPES is None:
            from matplotlib.backend_bases import FigureCanvasBase
            _FIGURE_TYPES = sorted(FigureCanvasBase.get_supported_filetypes())
        if suffix not in _FIGURE_TYPES:
            raise ConfigError(f"{flag} {path}: the suffix decides the format (accepted: "
                              f"{', '.join('.' + t for t in _FIGURE_TYPES)})")
    return p


def _cmd_simulate(args, cfg=None):
    cfg = cfg or _load(args)
    _check_out(args.out, "netcdf", "--out")
    _check_out(args.plot, "figure", "--plot")
    if getattr(args, "sensor_plot", None):
        _check_out(f"{args.sensor_plot}-time.png", "figure", "--sensor-plot")
    if args.out and cfg.sensor.fs is not None and not math.isclose(cfg.sensor.fs, cfg.solver.fs, rel_tol=1e-9):
        raise ConfigError(f"sensor.fs_hz = {cfg.sensor.fs:g} Hz differs from solver.fs_hz = {cfg.solver.fs:g} Hz: "
                          "a netCDF result holds one time axis (set them equal, or leave sensor.fs_hz unset)")
    from epicycle.cli.numba_start import skip_blas_probe
    skip_blas_probe()                 # numba without importing all of scipy.linalg (bench_startup.py)
    from epicycle.analysis.solve import simulate
    kind = getattr(args, "initial_state", None)
    if kind is not None and kind not in ("zero", "static", "random"):
        from epicycle.analysis.initial_states import state_of
        from epicycle.result import load_result
        if not Path(kind).exists():
            raise ConfigError(f"--initial-state {kind}: neither a kind (accepted: zero, static, random) nor a "
                              "result file (no such file)")
        try:
            y0, t0, note = state_of(load_result(kind))
        except ConfigError as exc:
            raise ConfigError(f"--initial-state {kind}: {exc}") from None
        sim = simulate(cfg, y0=y0, t0=t0, initial_note=f"{note} ({kind})")
    else:
        sim = simulate(cfg)
    summ = sim.summary()
    if args.out:
        summ["netcdf"] = str(sim.to_netcdf(args.out, sensor=cfg.sensor))
    if getattr(args, "sensor_plot", None) and summ.get("samples"):
        from epicycle.signals.spectrum import sensor_spectrum
        sim.sensor(cfg.sensor).plot().savefig(f"{args.sensor_plot}-time.png", dpi=110)
        spec = sensor_spectrum(sim, cfg.sensor)
        spec.plot(f_max=spec.meta["f_max"]).savefig(f"{args.sensor_plot}-spectrum.png", dpi=110)
        summ["sensor_figures"] = [f"{args.sensor_plot}-time.png", f"{args.sensor_plot}-spectrum.png"]
    if args.plot:
        fig = sim.plot()
        fig.savefig(args.plot, dpi=110)
        summ["figure"] = args.plot
    fr = sim.frequencies
    summ.update(config=cfg.name, model=cfg.model_type, crack_length_mm=cfg.crack.length_mm, crack_post=cfg.crack.post,
                crack_severity=cfg.crack.severity, crack_model=cfg.crack.model,
                shift_law_source=cfg.crack.law.source, input_torque_Nm=cfg.operating.input_torque,
                sun_speed_rpm=cfg.operating.sun_speed_rpm, formulation=cfg.formulation,
                f_c_hz=fr.f_c, f_m_hz=fr.f_m, periodicity_message=sim.periodicity.message,
                initial_state=sim.arrays.attrs.get("initial_state", ""),
                references=[r.to_dict() for r in sim.references])
    lines = [
        _case_line(cfg),
        f"solver: {sim.status.message}",
        *([f"crack: {cfg.crack.model}, shift law: {cfg.crack.law.source}"]
          if cfg.crack.law.source != "Fan et al. 2016, Eq. (14)" else []),
        f"initial state: {sim.arrays.attrs.get('initial_state', '')}",
        f"periodicity: {sim.periodicity.message}",
        f"f_c = {fr.f_c:.3f} Hz, f_m = {fr.f_m:.2f} Hz",
    ]
    if summ.get("samples"):
        for v in ("F_sp", "F_rp"):
            lines.append(f"{v} mean [N] per planet: " + ", ".join(f"{a:.1f}" for a in summ[f"{v}_mean_N"]))
        lines.append("teeth separated (sun, ring) per planet: " + ", ".join(
            f"{a:.0%}/{b:.0%}" for a, b in zip(summ["separated_fraction_sp"], summ["separated_fraction_rp"])))
        lines.append("back-flank contact (sun, ring) per planet: " + ", ".join(
            f"{a:.0%}/{b:.0%}" for a, b in zip(summ["back_flank_fraction_sp"], summ["back_flank_fraction_rp"])))
        from epicycle.result import load_regime_text
        lines.append(load_regime_text(summ))
    for key in ("netcdf", "figure", "sensor_figures"):
        if key in summ:
            lines += [f"wrote {f}" for f in ([summ[key]] if isinstance(summ[key], str) else summ[key])]
    _print(summ, args.json, "\n".join(lines))
    return 0 if sim.status.ok else 1


def _floats(text, field):
    from epicycle.errors import check_range
    try:
        return [check_range(field, v) for v in str(text).split(",") if v.strip()]
    except ConfigError:
        raise ConfigError(f"{field} = {text!r}: expected comma-separated numbers"
                          + (" or FROM:TO:N" if field in ("--speeds", "--values", "--lengths") else "")) from None


def _cmd_features(args):
    from epicycle.diagnosis.features import TABLE4_LENGTHS, feature_curves
    cfg = _load(args)
    lengths = _floats(args.lengths, "--lengths") if args.lengths else list(TABLE4_LENGTHS)
    torques = _floats(args.torques, "--torques")
    out = _check_out(args.out_dir, "dir", "--out-dir")
    models = ["imposed-shift", "compliant-post"] if args.crack_model == "both" else [cfg.crack.model]
    # what the cracked runs borrow from the paper's train, announced once (the runs keep theirs too)
    borrowed = list(dict.fromkeys(w for m in models for w in cfg.replace(
        {"crack.model": m, "crack.length_mm": max(max(lengths), 1.0)}).borrowed if not w.startswith("crack.severity")))
    for w in borrowed:
        print(f"epicycle: warning: {w}", file=sys.stderr)
    curves, files = [], []
    for model in models:
        fc = feature_curves(cfg.replace({"crack.model": model}), lengths, torques, sensor=cfg.sensor,
                            revolutions=args.revolutions, workers=args.workers, progress=not args.no_progress)
        suffix = "" if len(models) == 1 else f"-{model}"
        fc.to_csv(out / f"features{suffix}.csv")
        fc.to_netcdf(out / f"features{suffix}.nc")
        files += [str(out / f"features{suffix}.csv"), str(out / f"features{suffix}.nc")]
        curves.append(fc)
    from epicycle.plotting import plot_feature_curves
    for fig, name in zip(plot_feature_curves(curves[0], others=curves[1:]),
                         ("fig13_amplitudes.png", "fig14_feature_curves.png", "fig15_total.png")):
        fig.savefig(out / name, dpi=110)
        files.append(str(out / name))
    res = {"out_dir": str(out), "files": files, "models": models, "warnings": borrowed,
           "fits": {m: c.fits for m, c in zip(models, curves)},
           "failed": int(sum((c.dataset.status != "success").sum() for c in curves)),
           "references": _refs(dict.fromkeys(r for c in curves for r in c.references))}
    text = [f"wrote {f}" for f in files]
    for m, c in zip(models, curves):
        terms = "motion + path terms" if c.dataset.attrs.get("sensor_kind") == "accelerometer" else "A_sun + A_ring"
        text.append(f"{m}: A_total (= {terms} at N f_c) against crack length, linear fit per torque:")
        unit = c.dataset.attrs.get("units", "N")
        text += [f"  {k:>5s} %: slope {v['slope']:.4g} {unit}/mm, R^2 = {v['r2']:.3f}" for k, v in c.fits["against_length"].items()]
        share = c.dataset.mean_F_sp_cracked / c.dataset.mean_F_sp_others
        text.append("  load of the cracked planet / the others' mean, at the longest crack: " + ", ".join(
            f"{tq:g} %: {float(v):.3g}" for tq, v in zip(c.dataset.torque_percent.values, share.values[:, -1])))
    if res["failed"]:
        text.append(f"{res['failed']} runs failed (see the status column)")
    from epicycle.diagnosis.features import rattle_message
    if (msg := rattle_message(curves)) is not None:
        print(f"epicycle: warning: {msg}", file=sys.stderr)
        res["warnings"] = res["warnings"] + [msg]
    _print(res, args.json, "\n".join(text))
    return 0


def _recorded_operating_point(args, cfg, rec):
    """The configuration at the torque and speed a file records: used where the flag is omitted,
    a flag that contradicts the file refused."""
    for key, given, flag, changes, unit, now in (
            ("input_torque_Nm", args.torque, "--torque",
             lambda v: {"operating.input_torque_Nm": v, "operating.input_torque_percent": None}, "N m",
             cfg.operating.input_torque),
            ("sun_speed_rpm", args.sun_speed, "--sun-speed", lambda v: {"operating.sun_speed_rpm": v}, "r/min",
             cfg.operating.sun_speed_rpm)):
        if key not in rec:
            continue
        if given is None:
            if not math.isclose(rec[key], now, rel_tol=1e-9):          # the file says what it was run at
                cfg = cfg.replace(changes(rec[key]))
        elif not math.isclose(rec[key], now, rel_tol=5e-3):
            raise ConfigError(f"{flag} {given}: {now:.4g} {unit} differs from the {rec[key]:.4g} {unit} recorded "
                              f"in {args.signal} (omit {flag} to use the recorded value)")
    return cfg


def _cmd_diagnose(args):
    from epicycle.diagnosis.diagnose import blind_config, diagnose
    from epicycle.errors import check_int, check_range
    from epicycle.signals.files import read_signal
    far = check_range("--far", args.far, 0, 0.5, lo_open=True)
    healthy = check_int("--calibration-healthy", args.calibration_healthy, 8, 10 ** 6)
    cracked = check_int("--calibration-cracked", args.calibration_cracked, 2, 10 ** 6)
    if healthy % 4 or cracked % 2:
        raise ConfigError(f"--calibration-healthy {healthy} / --calibration-cracked {cracked}: expected multiples of 4 "
                          "and 2 (half of each population is held out)")
    sig = read_signal(args.signal, fs=args.fs, channel=args.channel, tach_channel=args.tach, scale=args.scale)
    for note in sig.notes:
        print(f"epicycle: note: {note}", file=sys.stderr)
    rec = sig.recorded
    cfg = _load(args)
    notes = []
    if "config_toml" in rec:                                     # the file says which train made it
        from epicycle.config import recorded_config
        own = recorded_config(rec["config_toml"], f"the configuration recorded in {args.signal}",
                              folder=Path(args.signal).resolve().parent)
        if not args.use_file_config:
            own = blind_config(own)
        if args.config is None and args.preset is None:
            cfg = _load(args, base=own)
            notes.append("using the file's whole recorded configuration (its crack model, post, pin errors, phases: "
                         "not a blind diagnosis)" if args.use_file_config else
                         "from the file's recorded configuration only its train, operating point and sensor were taken "
                         "(blind; --use-file-config takes all of it)")
        elif own.train != cfg.train:
            given = f"--config {args.config}" if args.config else f"--preset {args.preset}"
            raise ConfigError(f"{given}: its train differs from the one recorded in {args.signal} "
                              f"({own.name}); omit {given.split()[0]} to use the file's")
    elif args.use_file_config:
        raise ConfigError(f"--use-file-config: {args.signal} records no configuration")
    cfg = _recorded_operating_point(args, cfg, rec)
    angle = None if args.sensor_angle is None else math.radians(args.sensor_angle)
    opts = {"healthy": healthy, "cracked": cracked}
    if args.crack_model in ("imposed-shift", "compliant-post"):
        opts["crack_models"] = (args.crack_model,)
    elif args.use_file_config and "crack" in cfg.data:
        opts["crack_models"] = (cfg.crack.model,)
    if args.use_file_config:
        opts["phasing"] = cfg.phasing                  # what the file's run used (in-phase unless it says)
    if args.crack_post is not None:
        opts["posts"] = (check_int("--crack-post", args.crack_post, 1, cfg.train.n_planets),)
    tach_angle = math.radians(check_range("--tach-angle", args.tach_angle, -360, 360, unit="deg"))
    d = diagnose(sig, cfg, detector=args.detector, far=far, sensor_angle=angle, workers=args.workers,
                 progress=not args.no_progress, calibration_options=opts, tach_angle=tach_angle)
    from dataclasses import replace
    d = replace(d, messages=d.messages + tuple(notes))
    from epicycle.references import references_of_config
    _print(dict(d.to_dict(), references=_refs(references_of_config(cfg.replace({"crack.length_mm": 60.0}), sensor=True))),
           args.json, d.text())
    return 0


def _cmd_sweep_speed(args):
    import numpy as np

    from epicycle.analysis.frequency_response import FIG10_SPEEDS, sweep_speed
    from epicycle.errors import check_int, check_range
    if args.fig10:
        from epicycle.config import load_preset
        cfg = load_preset("alshyyab2007").replace({"crack.length_mm": 0.0})
        lo, hi, n = FIG10_SPEEDS[0], FIG10_SPEEDS[1], 300
    else:
        cfg = _load(args)
        lo = check_range("--from", args.speed_from, 0, 1e6, lo_open=True, unit="r/min")
        hi = check_range("--to", args.speed_to, lo, 1e6, lo_open=True, unit="r/min")
        n = check_int("--points", args.points, 2, 100000)
    dirs = ("up", "down") if args.direction == "both" else (args.direction,)
    out = _check_out(args.out_dir, "dir", "--out-dir")
    sw = sweep_speed(cfg, np.linspace(lo, hi, n), dirs, workers=args.workers, progress=not args.no_progress)
    sw.dataset.to_netcdf(out / "sweep.nc")
    sw.dataset.drop_attrs().to_dataframe().to_csv(out / "sweep.csv")
    sw.plot().savefig(out / "sweep.png", dpi=110)
    ds = sw.dataset
    hy = sw.hysteresis()
    res = {"files": [str(out / f) for f in ("sweep.nc", "sweep.csv", "sweep.png")], "hysteresis": hy,
           "not_converged": int(ds.attrs["n_not_converged"]), "unstable": int((ds.converged - ds.stable).sum()),
           "resonances_rpm": [{"speed_rpm": r[0], "harmonic": r[1], "natural_hz": r[2], "mode": r[3], "multiplicity": r[4]}
                              for r in sw.resonances if lo <= r[0] <= hi], "references": _refs(sw.references)}
    text = [f"wrote {f}" for f in res["files"]]
    if hy["softening"] is not None:
        text.append(f"up and down sweeps differ between {hy['from_rpm']:.0f} and {hy['to_rpm']:.0f} r/min (largest gap "
                    f"{hy['gap']:.3g} in RMS F_sp_bar): {'softening' if hy['softening'] else 'hardening'} jump with hysteresis")
    elif hy.get("reason"):
        text.append(f"no hysteresis reported: {hy['reason']}")
    else:
        text.append("the up and down sweeps agree: no hysteresis found")
    nc = res["not_converged"]
    text.append(f"{res['unstable']} unstable orbit{'' if res['unstable'] == 1 else 's'}, "
                f"{nc} speed{'' if nc == 1 else 's'} without a periodic orbit")
    _print(res, args.json, "\n".join(text))
    return 0


def _cmd_detect(args):
    from epicycle.cli.detect_files import run_detect
    return run_detect(args, _print, _check_out)


def _cmd_sweep(args):
    from epicycle.cli.sweep_command import run_sweep_command
    return run_sweep_command(args, _print, _check_out)


def _cmd_indicators(args):
    from epicycle.cli.indicators_command import run_indicators
    return run_indicators(args, _load, _print, _check_out, _refs)


def _cmd_pair(args):
    from epicycle.cli.pair_command import run_pair
    return run_pair(args, _print, _check_out)


def _cmd_reproduce(args):
    from epicycle.cli.report import write_report
    from epicycle.cli.reproduce import reproduce
    _check_out(args.out, "dir", "--out")
    rep = reproduce(quick=args.quick, workers=args.workers, progress=not args.no_progress, model=args.model)
    path = write_report(rep, args.out)
    counts = {}
    for c in rep.claims:
        counts[c.verdict] = counts.get(c.verdict, 0) + 1
    res = {"report": str(path), "verdicts": counts, "claims": [c.__dict__ for c in rep.claims], "timings_s": rep.timings,
           "warnings": rep.warnings, "references": [r.to_dict() for r in rep.references]}
    text = [f"wrote {path}"] + [f"[{c.verdict}] {c.item}: {c.epicycle}" for c in rep.claims]
    text.append("verdicts: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    _print(res, args.json, "\n".join(text))
    return 0


def _case_line(cfg) -> str:
    """The train and operating point a command solved, as its first line of text."""
    return (f"{cfg.name}: crack {cfg.crack.length_mm:g} mm on post {cfg.crack.post} ({cfg.crack.severity}), "
            f"T_D = {cfg.operating.input_torque:.1f} N m, sun {cfg.operating.sun_speed_rpm:g} r/min, {cfg.formulation}")


def _cmd_periodic(args):
    from epicycle.analysis.periodic import periodic_orbit
    cfg = _load(args)
    o = periodic_orbit(cfg, n=args.period)
    res = {"case": _case_line(cfg), "config": cfg.name, "crack_length_mm": cfg.crack.length_mm,
           "input_torque_Nm": cfg.operating.input_torque, "sun_speed_rpm": cfg.operating.sun_speed_rpm,
           "converged": o.converged, "stable": o.stable, "period_s": o.period, "mesh_periods": o.n,
           "iterations": o.iterations, "residual": o.residual, "message": o.message,
           "floquet_multipliers_abs": sorted((float(abs(m)) for m in o.multipliers), reverse=True)}
    from epicycle.references import references_of_config
    res["references"] = _refs(references_of_config(cfg, periodic=True))
    _print(res, args.json, _case_line(cfg) + "\n" + o.message)
    return 0 if o.converged else 1


def _grid(text, flag):
    """'FROM:TO:N' -> N evenly spaced numbers (or a comma-separated list)."""
    import numpy as np
    parts = str(text).split(":")
    if len(parts) not in (1, 3):
        raise ConfigError(f"{flag} = {text!r}: expected FROM:TO:N (e.g. 500:20000:80) or comma-separated numbers")
    if len(parts) == 3:
        from epicycle.errors import check_int, check_range
        lo, hi = check_range(flag, parts[0]), check_range(flag, parts[1])
        n = check_int(flag, int(parts[2]) if parts[2].strip().isdigit() else parts[2], 1, 100000)
        return np.linspace(lo, hi, n)
    return np.asarray(_floats(text, flag))


def _cmd_stability_map(args):
    cfg = _load(args)
    speeds = _grid(args.speeds, "--speeds")
    values = _grid(args.values, "--values")
    out = _check_out(args.out_dir, "dir", "--out-dir")
    from epicycle.analysis.stability import stability_map
    sm = stability_map(cfg, speeds, args.parameter, values, kind=args.kind, workers=args.workers,
                       progress=not args.no_progress)
    sm.dataset.to_netcdf(out / "stability.nc")
    sm.plot().savefig(out / "stability.png", dpi=110)
    mu = sm.dataset.max_multiplier
    worst = mu.where(mu == mu.max(), drop=True)
    res = {"files": [str(out / "stability.nc"), str(out / "stability.png")], "kind": args.kind,
           "parameter": args.parameter, "unstable_cells": int(sm.unstable.sum()), "cells": int(mu.size),
           "largest_multiplier": float(mu.max()),
           "at": {"speed_rpm": float(worst.speed_rpm.values[0]), "value": float(worst.value.values[0])}
           if worst.size else None,
           "combinations": [{"speed_rpm": c[0], "harmonic": c[1], "f_i_hz": c[2], "f_j_hz": c[3]}
                            for c in sm.combinations]}
    text = [f"wrote {f}" for f in res["files"]]
    text.append(f"{res['unstable_cells']} of {res['cells']} cells unstable (|mu| > 1); largest |mu| = "
                f"{res['largest_multiplier']:.4f}" + (f" at {res['at']['speed_rpm']:.0f} r/min, {args.parameter} = "
                                                      f"{res['at']['value']:g}" if res["at"] else ""))
    _print(res, args.json, "\n".join(text))
    return 0


def _cmd_carrier_fe(args):
    from epicycle.carrier.command import run_carrier_fe
    return run_carrier_fe(args, _load, _grid, _print, _check_out)


def _cmd_damage_tolerance(args):
    from epicycle.damage.command import run_damage_tolerance
    return run_damage_tolerance(args, _print, _check_out)


def _cmd_cluster(args):
    from epicycle.cli.cluster_command import run_cluster
    return run_cluster(args, _print)


def _cmd_compile(args):
    from epicycle.cli.precompile import run_compile_command
    return run_compile_command(args, _print)


def _cmd_frequencies(args):
    from epicycle.model.train import characteristic_frequencies
    from epicycle.references import cite
    cfg = _load(args)
    fr = characteristic_frequencies(cfg.train, cfg.operating.sun_speed_rpm)
    from epicycle.model.mesh import phasing_class
    classes = {h: phasing_class(cfg.train.teeth_sun, cfg.train.n_planets, h) for h in range(1, 7)}
    from epicycle.model.tooth_faults import tooth_fault_frequencies
    faults = tooth_fault_frequencies(cfg.train.n_planets, fr)
    out = dict(fr.to_dict(), tooth_fault_frequencies_hz=faults,
               ratio_sun_carrier=cfg.train.ratio_sun_carrier, ratio_sun_planet=cfg.train.ratio_sun_planet,
               n_planets=cfg.train.n_planets, teeth_ring=cfg.train.teeth_ring, train=cfg.train.summary(),
               mesh_phasing_class={str(h): c for h, c in classes.items()},
               references=_refs(cite("fan2016-train", "parker-lin2004")))
    text = "\n".join([
        f"{cfg.name}: z_s/z_p/z_r = {cfg.train.teeth_sun}/{cfg.train.teeth_planet}/{cfg.train.teeth_ring}, N = {cfg.train.n_planets}",
        f"i_sc = (z_s + z_r)/z_s = {cfg.train.ratio_sun_carrier:.4f} (Eq. 1), i_sp = z_p/z_s = {cfg.train.ratio_sun_planet:.4f} (Eq. 2)",
        f"sun {fr.sun_speed_rpm:.1f} r/min, carrier {fr.carrier_speed_rpm:.2f} r/min, planet relative to carrier "
        f"{fr.planet_speed_rel_carrier_rpm:.1f} r/min (absolute {fr.planet_speed_abs_rpm:.1f})",
        f"f_s   = {fr.f_s:10.4f} Hz  sun rotation",
        f"f_c   = {fr.f_c:10.4f} Hz  carrier rotation",
        f"f_s-c = {fr.f_s_c:10.4f} Hz  sun relative to carrier",
        f"f_p-c = {fr.f_p_c:10.4f} Hz  planet relative to carrier",
        f"f_pp  = {fr.f_pp:10.4f} Hz  planet pass (N f_c)",
        f"f_m   = {fr.f_m:10.4f} Hz  mesh (z_r f_c, Eq. 3)",
        f"tooth faults: a sun tooth meets the planets at N f_s-c = {faults['sun']:.4f} Hz, a planet tooth the sun "
        f"and the ring at f_p-c and 2 f_p-c = {faults['planet'][1]:.4f} Hz, a ring tooth the planets at N f_c = "
        f"{faults['ring']:.4f} Hz",
        "mesh phasing of Parker-Lin phased planets, harmonics 1-6: " + ", ".join(f"{h}: {c}" for h, c in classes.items()),
    ])
    _print(out, args.json, text)
    return 0


def _cmd_modes(args):
    from epicycle.analysis.modal import modes
    cfg = _load(args)
    res = modes(cfg)
    family = ", lateral model (non-rotating system; classes after Lin & Parker 1999)" if cfg.model_type == "lateral" else ""
    text = [f"{cfg.name}{family}, {res.formulation} formulation: modes of the mean linear system (no backlash)"]
    text += [f"{m.frequency:10.2f} Hz  {m.kind + (f' x{m.multiplicity}' if m.multiplicity > 1 else ''):40s} "
             + " ".join(f"{round(v, 3) + 0.0:+.3f}" for v in m.shape) for m in res.modes]
    text.append("shape order: " + ", ".join(res.dof_names))
    from epicycle.references import references_of_config
    _print(dict(res.to_dict(), references=_refs(references_of_config(cfg))), args.json, "\n".join(text))
    return 0


def _cmd_preset(args):
    from epicycle.config import load_preset, preset_names, preset_text
    if args.action == "list":
        items = [{"name": n, "description": load_preset(n).description} for n in preset_names()]
        _print(items, args.json, "\n".join(f"{i['name']:16s} {i['description']}" for i in items))
    else:
        print(preset_text(args.name), end="")
    return 0


def _cmd_demo(args):
    from epicycle.config import load_preset
    out = _check_out(args.out_dir, "dir", "--out-dir")
    cfg = load_preset("fan2016").replace({"crack.length_mm": 60.0, "crack.post": 1,
                                           "operating.input_torque_percent": 50.0,
                                           "solver.duration_s": args.duration})
    ns = argparse.Namespace(out=str(out / "demo.nc"), plot=str(out / "demo.png"), json=args.json,
                            sensor_plot=str(out / "demo-sensor"))
    if not args.json:
        from epicycle.analysis.modal import modes
        from epicycle.model.train import characteristic_frequencies
        fr = characteristic_frequencies(cfg.train, cfg.operating.sun_speed_rpm)
        print(f"characteristic frequencies (Table 1, Eq. 3): f_s {fr.f_s:.3f}, f_c {fr.f_c:.4f}, f_s-c {fr.f_s_c:.3f}, "
              f"f_p-c {fr.f_p_c:.3f}, f_pp {fr.f_pp:.3f}, f_m {fr.f_m:.2f} Hz")
        print("natural frequencies of the mean linear system: " + ", ".join(
            f"{m.frequency:.1f} Hz ({m.kind})" for m in modes(cfg).modes if m.kind != "rigid-body"))
    return _cmd_simulate(ns, cfg)


#: subcommand -> its function (args) -> exit code
COMMANDS = {
    "simulate": _cmd_simulate,
    "frequencies": _cmd_frequencies,
    "modes": _cmd_modes,
    "preset": _cmd_preset,
    "demo": _cmd_demo,
    "features": _cmd_features,
    "diagnose": _cmd_diagnose,
    "sweep-speed": _cmd_sweep_speed,
    "periodic": _cmd_periodic,
    "reproduce": _cmd_reproduce,
    "indicators": _cmd_indicators,
    "sweep": _cmd_sweep,
    "stability-map": _cmd_stability_map,
    "detect": _cmd_detect,
    "carrier-fe": _cmd_carrier_fe,
    "damage-tolerance": _cmd_damage_tolerance,
    "compile": _cmd_compile,
    "cluster": _cmd_cluster,
    "pair": _cmd_pair,
}
