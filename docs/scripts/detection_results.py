"""The detection section of docs/results.md from the study docs/studies/fan2016_detection.toml.

    python docs/scripts/detection_results.py [--study-dir DIR]           # run (or resume) the study, rewrite the section
    python docs/scripts/detection_results.py --check [--study-dir DIR]   # exit 1 if the section differs

The study (2,008 cases, about 15 minutes on 2 cores) is written to DIR (default: a temporary
directory; give a directory to keep it, a finished one is only verified).  The section between
``<!-- detection:begin -->`` and ``<!-- detection:end -->`` is generated: the best detectors, the
AUC and a90 of the paper's feature and of the 1 x f_c line, and the attractor census.  Without
``--check`` the figures docs/figures/detection_roc_*.png and detection_pod.png are rewritten.  The
slow test tier runs ``--check``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import re
import sys
import tempfile
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
RESULTS = DOCS / "results.md"
SPEC = DOCS / "studies" / "fan2016_detection.toml"
BLOCK = re.compile(r"<!-- detection:begin -->.*?<!-- detection:end -->", re.S)


def _a90(sub):
    a, lo, hi, b = float(sub.a90), float(sub.a90_lo), float(sub.a90_hi), int(sub.a90_bound)
    if not math.isfinite(a):
        return "not reached"
    iv = f" ({lo:.1f}-{hi:.1f})" if math.isfinite(lo) and math.isfinite(hi) else " (interval open)"
    return ("≤ " if b == -1 else "") + f"{a:.1f} mm" + iv


def section(res, ds_store) -> str:
    ds = res.dataset
    n = int(ds_store.sizes["case"])
    failed = int((ds_store.done.values == 2).sum())
    lines = ["<!-- detection:begin -->",
             f"{n} cases ({int(ds.n_healthy.sum())} healthy, {failed} failed); a90 = the crack length detected "
             "with 90 % probability (95 % bootstrap interval).", "",
             res.table(), "",
             "| torque | crack model | AUC of N f_c (`nfc`) | AUC of 1 f_c (`fc`) | a90 of `fc` at 0.01 | a90 of `nfc` at 0.01 |",
             "|---|---|---|---|---|---|"]
    far = float(ds.far.values[0])
    for c in ds.condition.values:
        for m in ds.crack_model.values:
            s = ds.sel(condition=c, crack_model=m)
            auc = {d: f"{float(s.auc.sel(detector=d)):.3f} ({float(s.auc_lo.sel(detector=d)):.3f}-"
                      f"{float(s.auc_hi.sel(detector=d)):.3f})" for d in ("nfc", "fc")}
            lines.append(f"| {c:g} % | {m} | {auc['nfc']} | {auc['fc']} | {_a90(s.sel(detector='fc', far=far))} | "
                         f"{_a90(s.sel(detector='nfc', far=far))} |")
    lines += [""]
    for m in ds.crack_model.values:
        s = ds.sel(crack_model=m, far=far)
        reached = np.isfinite(s.a90.values)
        if reached.any():
            best = [(float(s.a90.sel(condition=c).min()), str(ds.detector.values[int(np.nanargmin(
                np.where(np.isfinite(s.a90.sel(condition=c).values), s.a90.sel(condition=c).values, np.inf)))]), c)
                for c in ds.condition.values if np.isfinite(s.a90.sel(condition=c).values).any()]
            lines.append(f"* {m}: at a false-alarm rate of {far:g} the smallest a90 is " + "; ".join(
                f"{a:.1f} mm ({d}, {c:g} % torque)" for a, d, c in best) + ".")
        else:
            auc = s.auc.values
            i = np.unravel_index(np.nanargmax(auc), auc.shape)
            lines.append(f"* {m}: no detector reaches POD 0.9 up to {float(ds.length_mm.values[-1]):g} mm at a false-alarm "
                         f"rate of {far:g}; the largest AUC is {float(auc[i]):.3f} ({ds.detector.values[i[0]]}, "
                         f"{float(ds.condition.values[i[1]]):g} % torque).")
    nfc = ds.auc.sel(detector="nfc").values
    lines.append(f"* The paper's feature N f_c (`nfc`) has AUC {np.nanmin(nfc):.3f} to {np.nanmax(nfc):.3f} over "
                 "conditions and crack models.")
    lines += ["", "Attractor census (periodicity verdict of each case's steady state, random initial states):", ""]
    for c in ds.condition.values:
        for pop in ds.population.values:
            counts = ds.census.sel(condition=c, population=pop)
            text = ", ".join(f"{v} {int(k)}" for v, k in zip(ds.verdict.values, counts.values) if k)
            lines.append(f"* {c:g} %, {pop}: {text}")
    lines.append("<!-- detection:end -->")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--study-dir", type=Path)
    ap.add_argument("--workers", type=int)
    args = ap.parse_args()
    from epicycle.detect import detect, load_study
    spec = load_study(SPEC)
    with tempfile.TemporaryDirectory() as tmp:
        out = args.study_dir or Path(tmp)
        fresh = not (out / "study.zarr").exists()
        res = detect(spec, out, workers=args.workers, resume=not fresh, progress=True)
        block = section(res, res.study)
        if not args.check:
            for c in res.dataset.condition.values:
                for m in res.dataset.crack_model.values:
                    res.plot_roc(c, m).savefig(DOCS / "figures" / f"detection_roc_{c:g}pct_{m}.png", dpi=100)
            res.plot_pod(float(res.dataset.far.values[0])).savefig(DOCS / "figures" / "detection_pod.png", dpi=100)
    text = RESULTS.read_text()
    found = BLOCK.search(text)
    if args.check:
        same = found is not None and found.group(0) == block
        if not same:
            print("differs:\n" + block)
        sys.exit(0 if same else 1)
    RESULTS.write_text(BLOCK.sub(lambda m: block, text) if found else text + "\n" + block + "\n")
    print(block)


if __name__ == "__main__":
    main()
