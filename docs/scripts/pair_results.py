"""The single gear pair's jumps: harmonic balance against the time march, the table of
docs/model.md section 16 and docs/figures/gear_pair_response.png.

    python docs/scripts/pair_results.py            # compute, rewrite the table and the figure
    python docs/scripts/pair_results.py --check    # exit 1 if docs/model.md's table differs

About 20 s.  The slow test tier runs ``--check``.  The time-march jumps are located on a grid of
frequency ratios (the step is in the table), so they move only if a run's branch changes; the
amplitudes are held within 0.1 %.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from doc_blocks import script_args, write_or_check  # noqa: E402

DOC = Path(__file__).resolve().parents[1] / "model.md"
FIG = Path(__file__).resolve().parents[1] / "figures" / "gear_pair_response.png"
BLOCK = re.compile(r"<!-- gear-pair:begin -->.*?<!-- gear-pair:end -->", re.S)
K, B = 3e8, 10e-6            # mean stiffness [N/m], half backlash [m]
#: (F_m = F_m / (k B), F_a = E / B, zeta, the swept ratios: coarse, then fine around the jumps)
CASES = ((0.1, 0.02, 0.05), (0.1, 0.04, 0.05), (0.2, 0.04, 0.03))
STEP = 0.0005


def pair_of(Fm, Fa, zeta):
    from epicycle.model.gear_pair import GearPair
    return GearPair(teeth_pinion=25, teeth_gear=30, r1=0.035, r2=0.042, I1=2e-3, I2=4e-3, k_mean=K, speed_rpm=1000,
                    zeta=zeta, b=B, e_amp=Fa * B, T1=0.035 * K * B * Fm)


def ratios_around(hb, step=STEP):
    """Ratios from 0.1 below the lowest fold to 0.1 above the highest, at ``step`` within 5 % of
    each fold and at 10 ``step`` elsewhere."""
    folds = [r for r, _ in hb.jump_up_sweep + hb.jump_down_sweep]
    lo, hi = min(folds) - 0.1, max(folds) + 0.1
    coarse = np.arange(lo, hi + 1e-12, 10 * step)
    fine = np.concatenate([np.arange(f * 0.95, f * 1.05, step) for f in folds])
    return np.unique(np.round(np.concatenate([coarse, fine]), 6))


def single_valued_difference(hb, fr, direction, excluded):
    """The largest relative difference between the time march's and the harmonic balance's
    amplitude over the swept ratios at which the balance has one solution, outside the
    ``excluded`` intervals (between each fold and its time-march jump, where the two are on
    different branches by construction)."""
    worst = 0.0
    for r, a in zip(fr.ratio[direction], fr.amplitude[direction]):
        hb_a = hb.amplitudes_at(r)
        if hb_a.size == 1 and not any(lo <= r <= hi for lo, hi in excluded):
            worst = max(worst, abs(a - hb_a[0]) / hb_a[0])
    return worst


def compute():
    from epicycle.analysis.gear_pair import pair_frequency_response
    from epicycle.analysis.harmonic_balance import harmonic_balance
    rows = ["| F_m / (k B) | E / B | zeta | sweep | harmonic balance: fold | time march: jump between | "
            "difference | amplitude where single-valued: largest difference |", "|---|---|---|---|---|---|---|---|"]
    results = []
    for Fm, Fa, zeta in CASES:
        p = pair_of(Fm, Fa, zeta)
        hb = harmonic_balance(p)
        r = ratios_around(hb)
        fr = pair_frequency_response(p, r, periods=300, keep=40)
        results.append((p, hb, fr))
        found = {}
        for d, folds in (("up", hb.jump_up_sweep), ("down", hb.jump_down_sweep)):
            j = fr.jump(d)
            if folds and j is not None:
                fold = folds[0][0] if d == "up" else folds[-1][0]
                found[d] = (fold, j)
        excluded = [(min(f, j[0]) - STEP, max(f, j[1]) + STEP) for f, j in found.values()]
        for d in ("up", "down"):
            if d not in found:
                rows.append(f"| {Fm:g} | {Fa:g} | {zeta:g} | {d} | no fold or no jump | | | |")
                continue
            fold, j = found[d]
            mid = 0.5 * (j[0] + j[1])
            rows.append(f"| {Fm:g} | {Fa:g} | {zeta:g} | {d} | {fold:.4f} | {j[0]:.4f}-{j[1]:.4f} | "
                        f"{(fold - mid) / mid:+.1%} | {single_valued_difference(hb, fr, d, excluded):.1%} |")
    # the jump does not move with a five times longer settling (the first pair's downward sweep,
    # from above its branch's end)
    p, hb, fr = results[0]
    j = fr.jump("down")
    r = np.round(np.concatenate([np.arange(j[0] - 10 * STEP, j[1] + 0.5 * STEP, STEP),
                                 np.arange(j[1] + STEP, j[1] + 0.05, 10 * STEP)]), 6)
    long = pair_frequency_response(p, r, directions=("down",), periods=1500, keep=40).jump("down")
    rows.append("")
    rows.append(f"With 1500 mesh periods per ratio instead of 300, the first pair's downward jump lies between "
                f"{long[0]:.4f} and {long[1]:.4f} (300: {j[0]:.4f}-{j[1]:.4f}).")
    text = "\n".join(rows)
    return "<!-- gear-pair:begin -->\n" + text + "\n<!-- gear-pair:end -->", results


def figure(results):
    from epicycle.plotting import plot_pair_response
    p, hb, fr = results[0]
    fig = plot_pair_response(fr, harmonic_balance=hb)
    ax = fig.axes[0]
    ax.set_title(f"gear pair, F_m/(kB) = {p.static_deflection / p.b:g}, E/B = {p.e_amp / p.b:g}, zeta = {p.zeta:g}")
    ax.set_ylim(0, 1.15 * float(np.nanmax([np.nanmax(a) for a in fr.amplitude.values()])))
    fig.savefig(FIG, dpi=110)


def main(argv=None):
    args = script_args(__doc__, argv)
    block, results = compute()
    return write_or_check(DOC, BLOCK, block, "gear-pair", args.check, on_write=lambda: figure(results),
                          tolerance=(1e-3, 1e-4))


if __name__ == "__main__":
    raise SystemExit(main())
