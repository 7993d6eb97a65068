"""``epicycle damage-tolerance SPEC --out DIR``: crack growth from the carrier FE and the gear
model's load spectrum, and the probability that the monitor detects the crack before it is critical.

DIR receives ``damage_tolerance.json`` (the summary), ``growth.csv`` (crack length against flight
hours), ``cycles.csv`` (one flight hour's load cycles), ``intervals.csv`` (P against the interval)
and the figures ``growth.png`` and ``intervals.png``.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["run_damage_tolerance"]


def run_damage_tolerance(args, print_result, check_out) -> int:
    from epicycle.damage.spec import read_spec
    from epicycle.damage.study import damage_tolerance
    from epicycle.strict_json import dumps
    out = check_out(args.out, "dir", "--out")
    spec = read_spec(args.spec)
    try:
        res = damage_tolerance(spec, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress,
                               cache_dir=args.cache, use_cache=not args.no_cache)
    except RuntimeError as exc:                   # a solver that failed: where and why, in one line
        import sys
        print(f"epicycle: error: {exc}", file=sys.stderr)
        return 1
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = res.summary()
    files = {"summary": out / "damage_tolerance.json", "growth": out / "growth.csv", "cycles": out / "cycles.csv",
             "intervals": out / "intervals.csv"}
    files["summary"].write_text(dumps(summary, indent=2) + "\n")
    g = res.growth
    files["growth"].write_text("flight_hours,crack_length_mm\n" + "".join(
        f"{t:.9g},{a * 1e3:.9g}\n" for t, a in zip(g.hours, g.length) if t == t and t != float("inf")))
    c = res.cycles
    files["cycles"].write_text("regime,F_max_N,F_min_N,cycles_per_hour\n" + "".join(
        f"{'ground-air-ground' if r < 0 else spec.regimes[r].name},{hi:.9g},{lo:.9g},{n:.9g}\n"
        for r, hi, lo, n in zip(c.regime, c.fmax, c.fmin, c.per_hour)))
    iv = res.interval
    files["intervals"].write_text("interval_h,probability\n" + "".join(
        f"{T:.9g},{p:.9g}\n" for T, p in zip(iv.intervals, iv.probability)))
    if not args.no_figures:
        for name, fig in (("growth", res.plot_growth()), ("intervals", res.plot_intervals())):
            path = out / f"{name}.png"
            fig.savefig(path, dpi=110)
            files[name + "_figure"] = path
    summary["files"] = {k: str(v) for k, v in files.items()}
    print_result(summary, args.json, res.text() + "\n" + "\n".join(f"wrote {f}" for f in files.values()))
    return 0
