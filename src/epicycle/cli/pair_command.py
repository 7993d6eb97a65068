"""``epicycle pair FILE``: a single gear pair from a ``[pair]`` TOML file (docs/model.md section 16):
one run at the file's speed, or with ``--ratios`` the frequency response swept up and down with
its jumps and, where it applies, the harmonic balance's folds."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from epicycle.errors import ConfigError

__all__ = ["run_pair", "load_pair"]


def load_pair(path):
    """The :class:`~epicycle.model.gear_pair.GearPair` of a TOML file holding one ``[pair]`` table."""
    from epicycle.model.gear_pair import GearPair
    from epicycle.toml_files import read_toml_text
    _, data = read_toml_text(path, "gear-pair file")
    other = sorted(set(data) - {"pair"})
    if other:
        raise ConfigError(f"{other[0]}: not known in a gear-pair file (accepted: a [pair] table)")
    if "pair" not in data:
        raise ConfigError("pair: missing (a gear-pair file holds a [pair] table)")
    return GearPair.from_table(data["pair"])


def _ratios(text):
    try:
        lo, hi, step = (float(v) for v in text.split(":"))
    except ValueError:
        raise ConfigError(f"--ratios {text!r}: accepted FROM:TO:STEP (frequency ratios omega_m / omega_n)") from None
    if not (0.001 <= lo < hi <= 1000 and 0 < step <= hi - lo) or (hi - lo) / step > 100_000:
        raise ConfigError(f"--ratios {text!r}: accepted 0.001 <= FROM < TO <= 1000 and 0 < STEP <= TO - FROM "
                          "(at most 100,000 ratios)")
    import numpy as np
    return np.round(np.arange(lo, hi + 0.5 * step, step), 12)


def run_pair(args, _print, _check_out) -> int:
    """The command's body; ``_print`` and ``_check_out`` are the CLI's helpers."""
    from epicycle.analysis.gear_pair import pair_frequency_response, simulate_pair
    pair = load_pair(args.pair_file)
    out = Path(args.out) if args.out else None
    if out is not None:
        _check_out(args.out, "dir", "--out")
    base = {"file": str(args.pair_file), "pair": pair.to_table(),
            "natural_frequency_hz": pair.natural_frequency / (2 * math.pi), "mesh_frequency_hz": pair.mesh_frequency}
    if args.ratios is None:
        sim = simulate_pair(pair, periods=args.periods, keep=args.keep)
        res = dict(base, status=sim.status.message, ok=sim.status.ok,
                   frequency_ratio=pair.omega_m / pair.natural_frequency, dynamic_factor=sim.dynamic_factor,
                   contact_loss_fraction=sim.contact_loss_fraction)
        if out is not None and sim.status.ok:
            out.mkdir(parents=True, exist_ok=True)
            sim.to_dataset().to_netcdf(out / "pair.nc")
            sim.plot().savefig(out / "pair.png", dpi=110)
            res["files"] = [str(out / "pair.nc"), str(out / "pair.png")]
        text = [f"gear pair {args.pair_file}: omega_m / omega_n = {res['frequency_ratio']:.4f} "
                f"(f_m {pair.mesh_frequency:.1f} Hz, f_n {res['natural_frequency_hz']:.1f} Hz)", sim.status.message]
        if sim.status.ok:
            text.append(f"dynamic factor {sim.dynamic_factor:.3f}, teeth off the drive flank "
                        f"{sim.contact_loss_fraction:.1%} of the time")
        _print(res, args.json, "\n".join(text))
        return 0 if sim.status.ok else 1
    ratios = _ratios(args.ratios)
    fr = pair_frequency_response(pair, ratios, periods=args.periods, keep=args.keep, progress=not args.no_progress)
    failed = sum(1 for d in fr.messages for m in fr.messages[d] if not m.startswith("success"))
    jumps = {d: fr.jump(d) for d in fr.ratio}
    hb = None
    if pair.b > 0 and pair.k_ratio == 0 and pair.T1 > 0:
        from epicycle.analysis.harmonic_balance import harmonic_balance
        hb = harmonic_balance(pair)
    res = dict(base, ratios=int(ratios.size), failed=failed,
               jumps={d: (None if j is None else {"from_ratio": j[0], "to_ratio": j[1], "from_amplitude": j[2],
                                                  "to_amplitude": j[3]}) for d, j in jumps.items()},
               harmonic_balance=None if hb is None else {
                   "jump_up_sweep": [r for r, _ in hb.jump_up_sweep],
                   "jump_down_sweep": [r for r, _ in hb.jump_down_sweep]})
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        fr.to_dataset().to_netcdf(out / "pair_sweep.nc")
        fr.plot(harmonic_balance=hb).savefig(out / "pair_sweep.png", dpi=110)
        res["files"] = [str(out / "pair_sweep.nc"), str(out / "pair_sweep.png")]
    text = [f"gear pair {args.pair_file}: {ratios.size} ratios omega_m / omega_n, up and down"
            + (f" ({failed} runs failed: see --json)" if failed else "")]
    for d, j in jumps.items():
        text.append(f"  sweep {d}: " + ("no jump" if j is None else
                                        f"jump between {j[0]:.4f} and {j[1]:.4f} (amplitude {j[2]:.4f} -> {j[3]:.4f} of B)"))
    if hb is not None:
        text.append("  harmonic balance folds: up " + ", ".join(f"{r:.4f}" for r, _ in hb.jump_up_sweep) + "; down "
                    + ", ".join(f"{r:.4f}" for r, _ in hb.jump_down_sweep))
    _print(res, args.json, "\n".join(text))
    if failed:
        print(f"epicycle: note: {failed} of {2 * ratios.size} runs failed (their messages: --json)", file=sys.stderr)
    return 0 if not failed else 1
