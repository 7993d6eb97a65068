"""The detection section of docs/results.md from the study docs/studies/fan2016_detection.toml.

    python docs/scripts/detection_results.py [--study-dir DIR]           # run (or resume) the study, rewrite the section
    python docs/scripts/detection_results.py --check [--study-dir DIR]   # exit 1 if the section differs

The study (its case count and its time on 2 cores: benchmarks/RESULTS.md, bench_detect.py) is written to DIR (default: a temporary
directory; give a directory to keep it, a finished one is only verified).  The section between
``<!-- detection:begin -->`` and ``<!-- detection:end -->`` is generated: the chosen detectors with their
out-of-sample false alarms and MIL-HDBK-1823A a90 and a90/95, the AUC of the paper's feature, the 1 x f_c
line and the rms against their null bands, the null test at the shortest length, the attractor census and
the regime.  Without
``--check`` the figures docs/figures/detection_roc_*.png and detection_pod.png are rewritten.  The
slow test tier runs ``--check``: words and verdicts exactly, numbers within 15 % or 0.05 (the cases are
irregular runs whose numbers change with the build); a detector choice that the training part does not
make (``tied_detectors``: another detector's training a90 within the chosen one's a90/95; another build
chose rms where this one chose fc at 50 % torque) is marked as noise (``doc_blocks.noise``), so that the
check holds that a tie is there, not which of the tied detectors won it.
"""

from __future__ import annotations

import argparse

import numpy as np
import re
import sys
import tempfile
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from doc_blocks import noise, write_or_check  # noqa: E402
RESULTS = DOCS / "results.md"
SPEC = DOCS / "studies" / "fan2016_detection.toml"
BLOCK = re.compile(r"<!-- detection:begin -->.*?<!-- detection:end -->", re.S)


def section(res, ds_store, marker="detection", detectors=("nfc", "fc", "rms"), decision_rule=True, unit="mm") -> str:
    """The generated section between ``<!-- marker:begin -->`` and ``<!-- marker:end -->``: the chosen
    detectors with their out-of-sample FAR and MIL-HDBK-1823A a90 / a90/95, the ``detectors`` of
    interest (default the paper's feature, the 1 f_c line and the rms), the null population (the
    shortest length) against its band, with ``decision_rule`` that of ``epicycle diagnose``, the
    census and the regime; every sentence built from the numbers (sizes in ``unit``)."""
    ds = res.dataset
    n = int(ds_store.sizes["case"])
    failed = int((ds_store.done.values == 2).sum())
    top = float(ds.length_mm.values.max())
    lines = [f"<!-- {marker}:begin -->",
             f"{n} cases ({int(ds.n_healthy_train.sum() + ds.n_healthy_test.sum())} healthy, {failed} failed; "
             f"mesh phasing {ds.attrs.get('phasing', '')}). Detector chosen on the training gearboxes; FAR, POD and "
             "a90 from the held-out ones.", "",
             res.table(mark_tie=noise), ""]
    far = float(ds.far.values[0])
    lines += [f"At a false-alarm rate of {far:g} (training threshold), per detector of interest:", "",
              "| torque | crack model | detector | AUC (95 % bootstrap) | AUC null band | measured FAR | "
              f"hit/miss a90 (a90/95) [{unit}] |", "|---|---|---|---|---|---|---|"]
    for c in ds.condition.values:
        for m in ds.crack_model.values:
            for d in detectors:
                s = ds.sel(condition=c, crack_model=m, detector=d)
                f = s.sel(far=far)
                hm = res.a90_text(str(f.hm_status.values), float(f.hm_a90), float(f.hm_a90_95),
                                  float(f.hm_bracket_lo), float(f.hm_bracket_hi))
                lines.append(f"| {c:g} % | {m} | {d} | {float(s.auc):.3f} ({float(s.auc_lo):.3f}-{float(s.auc_hi):.3f}) | "
                             f"{float(s.auc_null_lo):.3f}-{float(s.auc_null_hi):.3f} | {float(f.far_test):.3f} | {hm} |")
    lines += [""]
    from epicycle.diagnosis.detection_stats import NULL_MAX_MM
    nulls = [float(v) for v in ds.length_mm.values if v <= NULL_MAX_MM]
    if nulls:
        L0 = nulls[0]
        a0 = ds.auc_length.sel(length_mm=L0)
        lo0, hi0 = ds.auc_length_null_lo.sel(length_mm=L0), ds.auc_length_null_hi.sel(length_mm=L0)
        outside = int(((a0 < lo0) | (a0 > hi0)).sum().item())
        total = int(np.isfinite(a0.values).sum())
        pairs = []
        for c in ds.condition.values:
            for m in ds.crack_model.values:
                a = a0.sel(condition=c, crack_model=m)
                flo = float(ds.auc_length_null_fw_lo.sel(condition=c, crack_model=m, length_mm=L0))
                fhi = float(ds.auc_length_null_fw_hi.sel(condition=c, crack_model=m, length_mm=L0))
                far_off = float(np.nanmax(np.abs(a.values - 0.5)))
                d = str(ds.detector.values[int(np.nanargmax(np.abs(a.values - 0.5)))])
                pairs.append((c, m, 0.5 + far_off * np.sign(float(a.sel(detector=d)) - 0.5), d, flo, fhi))
        out_pairs = [p for p in pairs if not p[4] <= p[2] <= p[5]]
        chance = 1 - 0.95 ** len(pairs)
        n_gb = int(ds_store.gearbox.values[(ds_store.length_mm.values == L0) & (ds_store.split.values == 1)
                                           & (ds_store.condition.values == 0) & (ds_store.crack_model.values == 0)].size)
        lines.append(f"* Null test, the {L0:g} {unit} population against its own crack model's healthy one (bands by "
                     f"permuting whole gearboxes; {n_gb} held-out records per population): {outside} of {total} "
                     f"detector AUCs outside their own 95 % band; family-wise over the detectors, {len(out_pairs)} "
                     f"of {len(pairs)} condition and crack-model pairs outside their 95 % band (at least one is "
                     f"outside {chance:.0%} of the time by chance)" + (": " + "; ".join(
                         f"{c:g} % {m}, {d} {a:.3f} against {lo:.3f}-{hi:.3f}" for c, m, a, d, lo, hi in out_pairs)
                         if out_pairs else "") + ".")
    else:
        lines.append(f"* This study has no null population (a size up to {NULL_MAX_MM:g} {unit}): no null test.")
    for m in ds.crack_model.values:
        parts = []
        for c in ds.condition.values:
            det = str(ds.chosen_detector.sel(condition=c, crack_model=m, far=far).values)
            f = ds.sel(condition=c, crack_model=m, far=far, detector=det)
            tied = str(ds.tied_detectors.sel(condition=c, crack_model=m, far=far).values)
            det_text = noise(f"{det}, tied on training with {tied.replace(',', ', ')}") if tied else det
            st = str(f.hm_status.values)
            if st == "fitted" and float(f.hm_a90) <= top:
                parts.append(f"{float(f.hm_a90):.3g} {unit}, a90/95 {float(f.hm_a90_95):.3g} {unit} ({det_text}, {c:g} % torque)")
            elif st == "separated":
                parts.append(f"between {float(f.hm_bracket_lo):.3g} and {float(f.hm_bracket_hi):.3g} {unit}, not resolved "
                             f"by the grid ({det_text}, {c:g} % torque)")
            else:
                parts.append(f"not reached within {top:g} {unit} ({det_text}, {c:g} % torque: {st})")
        lines.append(f"* {m} against its own healthy population, at a false-alarm rate of {far:g}: a90 " + "; ".join(parts) + ".")
    nfc = ds.auc.sel(detector="nfc").values
    lines.append(f"* The paper's feature N f_c (`nfc`) has AUC {np.nanmin(nfc):.3f} to {np.nanmax(nfc):.3f} over "
                 "conditions and crack models.")
    if decision_rule:
        _decision_rule(lines, ds, ds_store)
    _census(lines, ds)
    lines.append(f"<!-- {marker}:end -->")
    return "\n".join(lines)


def _decision_rule(lines, ds, ds_store):
    from epicycle.diagnosis.detection_stats import NULL_MAX_MM
    lines += ["", "The decision rule of `epicycle diagnose` on this study (detector `fc`, the healthy records of both "
              "crack models pooled, a 95 % tolerance threshold from the training half at a false-alarm rate of "
              "0.05; the held-out half measures it; POD: the share of held-out cracked records above it):", ""]
    from epicycle.diagnosis.diagnose import DiagnosisCalibration
    from epicycle.errors import ConfigError
    for ci, c in enumerate(ds.condition.values):
        cal = DiagnosisCalibration.from_study(ds_store, condition=ci)
        try:
            loc, scale, thr, far_m, (lo, hi), n_tr, n_te = cal.decision_rule("fc", 0.05)
        except ConfigError as exc:
            lines.append(f"* {c:g} %: {exc}")
            continue
        x = cal.values["fc"]
        hit = (np.abs(x - loc) / scale > thr) & (cal.split == 1)
        parts = []
        for mi, m in enumerate(cal.models):
            test = (cal.split == 1) & (cal.length > NULL_MAX_MM) & (cal.model == mi)
            pods = [f"{L:g} mm {hit[test & (cal.length == L)].mean():.2f}" for L in np.unique(cal.length[test])]
            parts.append(f"POD {m}: " + ", ".join(pods))
        lines.append(f"* {c:g} %: false alarms {far_m:.3f} ({lo:.3f}-{hi:.3f}) on {n_te} held-out healthy records; "
                     + "; ".join(parts))


def _census(lines, ds):
    lines += ["", "Attractor census (periodicity verdicts, random initial states) and regime (medians: ring-mesh "
              "force spread over its mean, share of samples off the drive flank):", ""]
    for c in ds.condition.values:
        for pop in ds.population.values:
            counts = ds.census.sel(condition=c, population=pop)
            text = ", ".join(f"{v} {int(k)}" for v, k in zip(ds.verdict.values, counts.values) if k)
            dlf = float(ds.dynamic_load_factor.sel(condition=c, population=pop))
            loss = float(ds.contact_loss_fraction.sel(condition=c, population=pop))
            rattle = " (rattle regime)" if loss > float(ds.attrs["rattle_contact_loss"]) else ""
            lines.append(f"* {c:g} %, {pop}: {text}; spread/mean {dlf:.2f}, contact loss {loss:.2f}{rattle}")


def study_section_main(doc, spec_path, results, block, marker, section_kwargs, figures, extra=None):
    """The command line of a study-section script: run (or resume) the study of ``spec_path``, build
    its section (:func:`section` with ``section_kwargs``), then write it into ``results`` between the
    ``block`` markers (``figures(res)`` writes the figures) or, with ``--check``, compare: words and
    verdicts exactly, numbers within 15 % or 0.05 (the study's cases are irregular runs, whose
    numbers change with the build: docs/model.md, "Floating-point reproducibility"); ``extra(spec)``
    returns more lines for the section's end."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--study-dir", type=Path)
    ap.add_argument("--workers", type=int)
    args = ap.parse_args()
    from epicycle.diagnosis.detection_study import detect, load_study
    spec = load_study(spec_path)
    with tempfile.TemporaryDirectory() as tmp:
        out = args.study_dir or Path(tmp)
        fresh = not (out / "study.zarr").exists()
        res = detect(spec, out, workers=args.workers, resume=not fresh, progress=True)
        block_text = section(res, res.study, marker=marker, **section_kwargs)
        if extra is not None:
            end = f"<!-- {marker}:end -->"
            block_text = block_text.replace(end, "\n".join(extra(spec)) + "\n" + end)
        if not args.check:
            figures(res)
    sys.exit(write_or_check(results, block, block_text, marker, args.check, tolerance=(0.15, 0.05)))


def _figures(res):
    for c in res.dataset.condition.values:
        for m in res.dataset.crack_model.values:
            res.plot_roc(c, m).savefig(DOCS / "figures" / f"detection_roc_{c:g}pct_{m}.png", dpi=100)
    res.plot_pod(float(res.dataset.far.values[0])).savefig(DOCS / "figures" / "detection_pod.png", dpi=100)


def main():
    study_section_main(__doc__, SPEC, RESULTS, BLOCK, "detection", {}, _figures)


if __name__ == "__main__":
    main()
