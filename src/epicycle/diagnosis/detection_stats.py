"""Statistics of a detection study (:mod:`epicycle.diagnosis.detection_study`): thresholds on a training part,
false alarms and POD measured on held-out gearboxes, AUC against its null band, POD after
MIL-HDBK-1823A (:mod:`epicycle.diagnosis.pod`), the detector chosen on the training part, the attractor
census and the physical regime.

Everything is computed per operating condition and crack model, against that crack model's own
healthy population (:mod:`epicycle.diagnosis.detection_spec`: matched baselines), with the cases' split:

**Score.** Two-sided robust z-score against the *training* healthy cases: s = |x - median| /
(1.4826 MAD) (the standard deviation when the MAD is 0), so a crack that lowers an indicator is
detected as well as one that raises it.

**Threshold** at false-alarm rate alpha, from the training healthy scores: their empirical
(1 - alpha) quantile ("empirical") when the held-out part can measure alpha (alpha >= 3 / n_test,
and alpha n_train >= 1); otherwise the normal tail model of the robust z-score, z_(1 - alpha/2)
("normal tail model": an extrapolation, stated as such, its false-alarm rate not measurable here).
**FAR** measured on the held-out healthy gearboxes with its Clopper-Pearson 95 % interval.

**Null populations** (lengths up to :data:`NULL_MAX_MM`, e.g. 1e-4 mm) are checked per length
against the AUC null band and kept out of every pooled statistic, fit and choice below.

**AUC** (Mann-Whitney, test part, lengths pooled and per length) with a percentile-bootstrap band
and its **null band**: the 95 % range of the AUC when nothing differs, by permuting the labels of
whole gearboxes (:func:`gearbox_permutation_bands`: the records of one gearbox share its
manufacturing and are not independent, so the i.i.d. band 0.5 +/- 1.96 sqrt((n_h + n_c + 1) /
(12 n_h n_c)), :func:`auc_null_band`, is too narrow when gearboxes repeat), per detector and
family-wise over the detectors (the 95 % quantile of the largest |AUC - 0.5|).  **ROC** on the test part with bootstrap bands.

**POD** per length (test part) with Clopper-Pearson intervals; the hit/miss fit (logit on ln a)
and the â-vs-a fit (censored regression of ln s on ln a, censored below the training healthy
scores' median, decision level the threshold) with a50, a90 and a90/95, or the reason there is
none (a separated set: the bracket in which a90 lies).

**Detector choice**: per condition, crack model and alpha, the detector with the smallest hit/miss
a90 on the *training* cracked and healthy cases (a separated fit ranks by its bracket's upper end;
none: the largest training AUC); its a90 and a90/95 are then read from the test part.
"""

from __future__ import annotations

import math

import numpy as np

from epicycle.diagnosis.detection_spec import PERIODICITY
from epicycle.diagnosis.pod import PODFit, clopper_pearson, fit_ahat, fit_hit_miss
from epicycle.result import RATTLE_CONTACT_LOSS  # one threshold for a run and for a population

__all__ = ["DetectionResult", "detection_statistics", "auc", "auc_null_band", "gearbox_permutation_bands", "robust_scores",
           "robust_location_scale", "threshold", "FAR_GRID"]

FAR_GRID = np.concatenate([[0.0], np.logspace(-3, 0, 61)])
#: crack lengths up to this [mm] are null populations (no crack the model can see): they are checked
#: against their null band, and kept out of the pooled AUC, the POD fits and the detector choice
NULL_MAX_MM = 1e-3


def robust_location_scale(healthy):
    """(median, 1.4826 MAD) of the healthy population (the standard deviation when the MAD is 0,
    1 when both are)."""
    h = np.asarray(healthy, dtype=float)
    med = float(np.median(h))
    scale = 1.4826 * float(np.median(np.abs(h - med)))
    if not scale > 0:
        scale = float(np.std(h))
    return med, scale if scale > 0 else 1.0


def robust_scores(values, healthy, location_scale=None):
    """Two-sided robust z-scores of ``values`` against the ``healthy`` population (or its
    precomputed ``location_scale``)."""
    med, scale = location_scale or robust_location_scale(healthy)
    return np.abs(np.asarray(values, dtype=float) - med) / scale


def _normal_quantile(p, _cache={}):
    if p not in _cache:
        from scipy.stats import norm
        _cache[p] = float(norm.ppf(p))
    return _cache[p]


def threshold(train_scores, alpha, n_test):
    """(threshold, method) for false-alarm rate ``alpha`` from the training healthy scores, with
    ``n_test`` held-out healthy cases to measure it (see the module docstring)."""
    h = np.asarray(train_scores, dtype=float)
    if h.size * alpha >= 1 and alpha * n_test >= 3:
        return float(np.quantile(h, 1 - alpha, method="higher")), "empirical"
    return _normal_quantile(1 - alpha / 2), "normal tail model"


def auc(healthy_scores, cracked_scores):
    """Mann-Whitney AUC: P(cracked > healthy) + P(equal) / 2."""
    h = np.sort(np.asarray(healthy_scores, dtype=float))
    c = np.asarray(cracked_scores, dtype=float)
    if h.size == 0 or c.size == 0:
        return math.nan
    below = np.searchsorted(h, c, side="left")
    equal = np.searchsorted(h, c, side="right") - below
    return float((below.sum() + 0.5 * equal.sum()) / (h.size * c.size))


def auc_null_band(n_healthy, n_cracked, z=1.959964):
    """The 95 % band of the AUC of two samples of these sizes drawn from one population."""
    if n_healthy < 1 or n_cracked < 1:
        return math.nan, math.nan
    half = z * math.sqrt((n_healthy + n_cracked + 1) / (12.0 * n_healthy * n_cracked))
    return 0.5 - half, 0.5 + half


def _tpr(h, c, fars):
    """TPR at each false-alarm rate: the share of ``c`` above the healthy (1 - far) quantile."""
    thr = np.quantile(np.asarray(h, dtype=float), 1 - np.asarray(fars), method="higher")
    return np.mean(np.asarray(c)[None, :] > thr[:, None], axis=1)


def _rank_key(fit, auc_train, smallest):
    """Sort key of a detector's training result: the length it detects with 90 % probability (the
    fitted a90; for a separated set the upper end of its bracket; with hits at every length the
    smallest length), then the training AUC; a detector without an estimate ranks last."""
    auc_key = -auc_train if math.isfinite(auc_train) else 0.0
    if fit.ok:
        return (fit.a90, auc_key)
    if fit.status == "separated":
        return (fit.bracket[1], auc_key)
    if fit.status == "all hits":
        return (smallest, auc_key)
    return (math.inf, auc_key)


def tied_detectors(fits, chosen, names) -> tuple:
    """The detectors whose training result cannot be told from the chosen one's: ``fits`` the
    training hit/miss fits (None where a detector has none), ``chosen`` the chosen one's index.
    Tied: a fitted detector whose a90 lies within the chosen one's 95 % upper confidence bound
    (its a90/95), i.e. the training data do not rank the two; () where the chosen fit has no bound."""
    best = fits[chosen]
    if best is None or not best.ok or not math.isfinite(best.a90_95):
        return ()
    return tuple(n for k, (n, f) in enumerate(zip(names, fits))
                 if k != chosen and f is not None and f.ok and f.a90 <= best.a90_95)


class DetectionResult:
    """``.dataset`` (xarray: thresholds, out-of-sample FAR, AUC with null bands, ROC, POD, the
    MIL-HDBK-1823A fits, the chosen detectors, census, regime), ``.table()`` (the chosen detector
    per condition, crack model and false-alarm rate), ``.plot_roc()``, ``.plot_pod()`` (figures via
    :mod:`epicycle.plotting`), ``.to_netcdf()``, ``.to_csv()``."""

    def __init__(self, dataset, study=None):
        self.dataset = dataset
        self.study = study            # the study store's Dataset the statistics came from

    def best(self):
        """One row per (condition, crack model, far): the detector chosen on the training part and
        its test-part results."""
        ds = self.dataset
        rows = []
        for c in ds.condition.values:
            for m in ds.crack_model.values:
                for f in ds.far.values:
                    det = str(ds.chosen_detector.sel(condition=c, crack_model=m, far=f).values)
                    tied = (str(ds.tied_detectors.sel(condition=c, crack_model=m, far=f).values)
                            if "tied_detectors" in ds else "")
                    sub = ds.sel(detector=det, condition=c, crack_model=m, far=f)
                    rows.append({"torque_percent": float(c), "crack_model": str(m), "far": float(f),
                                 "detector": det, "tied_with": tied, "far_test": float(sub.far_test),
                                 "far_test_lo": float(sub.far_test_lo), "far_test_hi": float(sub.far_test_hi),
                                 "threshold_method": str(sub.threshold_method.values),
                                 "a50_mm": float(sub.hm_a50), "a90_mm": float(sub.hm_a90),
                                 "a90_95_mm": float(sub.hm_a90_95), "hit_miss_status": str(sub.hm_status.values),
                                 "bracket_lo_mm": float(sub.hm_bracket_lo), "bracket_hi_mm": float(sub.hm_bracket_hi),
                                 "ahat_a90_mm": float(sub.ahat_a90), "ahat_a90_95_mm": float(sub.ahat_a90_95),
                                 "ahat_status": str(sub.ahat_status.values), "auc": float(sub.auc)})
        return rows

    def a90_text(self, status, a90, a90_95, lo=math.nan, hi=math.nan) -> str:
        """'a90 (a90/95)', or why there is none; an a90 beyond the longest studied crack is named an
        extrapolation."""
        if status == "fitted":
            top = float(self.dataset.length_mm.values.max())
            if a90 > top:
                return f"beyond {top:g} (fit: {a90:.3g})"
            return f"{a90:.3g} ({a90_95:.3g})" if a90_95 <= top else f"{a90:.3g} (beyond {top:g}: {a90_95:.3g})"
        if status == "separated":
            return f"separated: in ({lo:.3g}, {hi:.3g}]"
        return status

    def table(self, mark_tie=None) -> str:
        """The chosen detectors as a Markdown table; a choice the training part does not make
        (:func:`tied_detectors`) says with which detectors it is tied, passed through ``mark_tie``
        (a function of the cell's text) where given."""
        lines = ["| torque | crack model | FAR | detector (chosen on training) | FAR measured (95 % CI) | "
                 "hit/miss a90 (a90/95) [mm] | â-vs-a a90 (a90/95) [mm] | AUC |",
                 "|---|---|---|---|---|---|---|---|"]
        for r in self.best():
            far = (f"{r['far_test']:.3f} ({r['far_test_lo']:.3f}-{r['far_test_hi']:.3f})"
                   + ("" if r["threshold_method"] == "empirical" else f", {r['threshold_method']}"))
            hm = self.a90_text(r["hit_miss_status"], r["a90_mm"], r["a90_95_mm"], r["bracket_lo_mm"], r["bracket_hi_mm"])
            ah = self.a90_text(r["ahat_status"], r["ahat_a90_mm"], r["ahat_a90_95_mm"])
            det = r["detector"]
            if r["tied_with"]:
                det = f"{det} (tied on training: {r['tied_with'].replace(',', ', ')})"
                det = mark_tie(det) if mark_tie is not None else det
            lines.append(f"| {r['torque_percent']:g} % | {r['crack_model']} | {r['far']:g} | {det} | {far} | "
                         f"{hm} | {ah} | {r['auc']:.3f} |")
        return "\n".join(lines)

    def to_csv(self, path):
        import csv
        rows = self.best()
        with open(path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        return path

    def to_netcdf(self, path):
        self.dataset.to_netcdf(path)
        return path

    def plot_roc(self, condition=None, crack_model=None, detectors=4, ax=None):
        from epicycle.plotting import plot_roc
        return plot_roc(self, condition, crack_model, detectors, ax=ax)

    def plot_pod(self, far=None, detectors=4, size_label="crack length [mm]"):
        """POD against size (:func:`epicycle.plotting.plot_pod`; ``size_label`` the x axis: a
        tooth-fault study's sizes are its fault key's)."""
        from epicycle.plotting import plot_pod
        return plot_pod(self, far, detectors, size_label)

    @staticmethod
    def hit_miss_fit(sub) -> PODFit:
        """The hit/miss fit of one (detector, condition, crack model, false-alarm rate) selection
        ``sub`` of :attr:`dataset`, rebuilt from its a50 and a90 (a logit curve) and, for the lower
        bound, from the covariance the statistics kept."""
        a50, a90 = float(sub.hm_a50), float(sub.hm_a90)
        mu = math.log(a50)
        sigma = (math.log(a90) - mu) / math.log(9.0)
        cov = np.asarray(sub.hm_cov.values) if "hm_cov" in sub else np.zeros((2, 2))
        return PODFit("hit/miss", "logit", "fitted", mu, sigma, tuple(map(tuple, cov)), (), (), 0)


def _split_masks(ds, ci, mi):
    done = ds.done.values == 1
    base = done & (ds.condition.values == ci) & (ds.crack_model.values == mi)
    healthy = ds.length_mm.values == 0
    train = ds.split.values == 0
    return base & healthy & train, base & healthy & ~train, base & ~healthy & train, base & ~healthy & ~train


def gearbox_permutation_bands(values, gearbox, healthy, cracked, location_scale, n_perm, rng, z_level=0.95):
    """The null bands of the AUC of ``cracked`` against ``healthy`` records (boolean masks) when
    records of one gearbox are not independent: the gearboxes' labels are permuted (as many
    "cracked" gearboxes as there are), the AUC of every detector recomputed each time.

    ``values``: {detector: (cases,) array}; ``location_scale``: {detector: (median, scale)} of its
    training healthy records.  Returns ({detector: (2.5 %, 97.5 %)}, (low, high)): per detector, and
    family-wise over the detectors (the ``z_level`` quantile of max |AUC - 0.5| under permutation, so
    that all detectors lie inside it with that probability when nothing differs)."""
    sel = healthy | cracked
    g = gearbox[sel]
    gh, gc = np.unique(gearbox[healthy]), np.unique(gearbox[cracked])
    units = np.unique(g)
    k = gc.size
    if k == 0 or gh.size == 0:
        return {d: (math.nan, math.nan) for d in values}, (math.nan, math.nan)
    scores = {d: robust_scores(v[sel], None, location_scale[d]) for d, v in values.items()}
    perms = [np.isin(g, rng.choice(units, k, replace=False)) for _ in range(n_perm)]
    per, fw = {}, np.zeros(n_perm)
    for d, sc in scores.items():
        fin = np.isfinite(sc)
        a = np.array([auc(sc[~lab & fin], sc[lab & fin]) for lab in perms])
        per[d] = tuple(np.nanpercentile(a, [2.5, 97.5])) if np.isfinite(a).any() else (math.nan, math.nan)
        fw = np.fmax(fw, np.abs(a - 0.5))
    q = float(np.quantile(fw, z_level))
    return per, (0.5 - q, 0.5 + q)


def _population_stats(x, length, masks, fars, lengths, bootstrap, rng):
    """Every statistic of one detector, condition and crack model (a dict of arrays)."""
    htr_m, hte_m, ctr_m, cte_m = masks
    fin = np.isfinite(x)
    htr, hte = x[htr_m & fin], x[hte_m & fin]
    out = {}
    if htr.size < 2 or hte.size < 1:
        return None
    ls = robust_location_scale(htr)
    s_htr, s_hte = robust_scores(htr, None, ls), robust_scores(hte, None, ls)
    s_ctr, l_ctr = robust_scores(x[ctr_m & fin], None, ls), length[ctr_m & fin]
    s_cte, l_cte = robust_scores(x[cte_m & fin], None, ls), length[cte_m & fin]
    floor = float(np.median(s_htr))
    out["auc_length"] = [auc(s_hte, s_cte[l_cte == L]) for L in lengths]
    out["auc_length_null"] = [auc_null_band(s_hte.size, int(np.sum(l_cte == L))) for L in lengths]
    # null populations (lengths up to NULL_MAX_MM) enter the null check above, not the pooled
    # statistics, the POD fits or the choice of detector below
    real_tr, real_te = l_ctr > NULL_MAX_MM, l_cte > NULL_MAX_MM
    s_ctr, l_ctr, s_cte_all, l_cte_all = s_ctr[real_tr], l_ctr[real_tr], s_cte, l_cte
    s_cte, l_cte = s_cte[real_te], l_cte[real_te]
    out["auc"] = auc(s_hte, s_cte)
    out["auc_train"] = auc(s_htr, s_ctr)
    out["auc_null"] = auc_null_band(s_hte.size, s_cte.size)
    out["roc"] = _tpr(s_hte, s_cte, FAR_GRID) if s_cte.size else np.full(FAR_GRID.size, np.nan)
    boot_auc, boot_roc = [], []
    if s_cte.size:
        for _ in range(bootstrap):
            hb = rng.choice(s_hte, s_hte.size)
            cb = rng.choice(s_cte, s_cte.size)
            boot_auc.append(auc(hb, cb))
            boot_roc.append(_tpr(hb, cb, FAR_GRID))
        out["auc_band"] = tuple(np.percentile(boot_auc, [2.5, 97.5]))
        out["roc_band"] = tuple(np.percentile(boot_roc, [2.5, 97.5], axis=0))
    per_far = []
    for a in fars:
        thr, method = threshold(s_htr, a, s_hte.size)
        k = int(np.sum(s_hte > thr))
        r = {"threshold": thr, "method": method, "far": k / s_hte.size, "far_ci": clopper_pearson(k, s_hte.size)}
        pods = []
        for L in lengths:
            s = s_cte_all[l_cte_all == L]
            h = int(np.sum(s > thr))
            pods.append((h / s.size, *clopper_pearson(h, s.size)) if s.size else (math.nan,) * 3)
        r["pod"] = pods
        r["hm"] = fit_hit_miss(l_cte, s_cte > thr)
        r["hm_train"] = fit_hit_miss(l_ctr, s_ctr > thr)
        r["ahat"] = fit_ahat(l_cte, s_cte, thr, floor=floor)
        per_far.append(r)
    out["per_far"] = per_far
    return out


def detection_statistics(ds, false_alarm_rates=(0.01, 0.001), bootstrap=200, seed=0) -> DetectionResult:
    """The statistics of a study store's Dataset (:func:`epicycle.diagnosis.detection_study.open_study`)."""
    import xarray as xr
    detectors = tuple(str(ds.attrs["detectors"]).split(","))
    rng = np.random.default_rng([seed, 7919])
    torques = [float(v) for v in np.atleast_1d(ds.attrs["condition_torque_percent"])]
    models = [s.split(" ", 1)[1] for s in str(ds.attrs["crack_model_meaning"]).split(", ")]
    length = ds.length_mm.values
    lengths = np.unique(length[length > 0])
    fars = np.asarray(false_alarm_rates, dtype=float)
    D, C, M, F, L, G = len(detectors), len(torques), len(models), fars.size, lengths.size, FAR_GRID.size

    def full(*shape, fill=np.nan, dtype=float):
        return np.full(shape, fill, dtype=dtype)
    v3 = {k: full(D, C, M) for k in ("auc", "auc_lo", "auc_hi", "auc_null_lo", "auc_null_hi", "auc_train")}
    vl = {k: full(D, C, M, L) for k in ("auc_length", "auc_length_null_lo", "auc_length_null_hi")}
    vg = {k: full(D, C, M, G) for k in ("roc_tpr", "roc_lo", "roc_hi")}
    vf = {k: full(D, C, M, F) for k in ("threshold", "far_test", "far_test_lo", "far_test_hi", "hm_a50", "hm_a90",
                                        "hm_a90_95", "hm_bracket_lo", "hm_bracket_hi", "hm_a90_train", "ahat_a90",
                                        "ahat_a90_95")}
    sf = {k: full(D, C, M, F, fill="no data", dtype=object) for k in ("threshold_method", "hm_status", "ahat_status",
                                                                      "hm_status_train")}
    vp = {k: full(D, C, M, F, L) for k in ("pod", "pod_lo", "pod_hi")}
    hm_cov = full(D, C, M, F, 2, 2)
    fw_band = full(2, C, M, L)
    chosen = full(C, M, F, fill="", dtype=object)
    tied = full(C, M, F, fill="", dtype=object)
    n_htr, n_hte = np.zeros((C, M), dtype=np.int64), np.zeros((C, M), dtype=np.int64)
    n_cte = np.zeros((C, M, L), dtype=np.int64)
    for ci in range(C):
        for mi in range(M):
            masks = _split_masks(ds, ci, mi)
            n_htr[ci, mi], n_hte[ci, mi] = int(masks[0].sum()), int(masks[1].sum())
            for li, Lv in enumerate(lengths):
                n_cte[ci, mi, li] = int((masks[3] & (length == Lv)).sum())
            keys = [[] for _ in range(F)]
            train_fits = [[] for _ in range(F)]
            for di, det in enumerate(detectors):
                st = _population_stats(ds[det].values, length, masks, fars, lengths, bootstrap, rng)
                if st is None:
                    for fi in range(F):
                        keys[fi].append((math.inf, 0.0))
                        train_fits[fi].append(None)
                    continue
                idx = (di, ci, mi)
                v3["auc"][idx], v3["auc_train"][idx] = st["auc"], st["auc_train"]
                v3["auc_null_lo"][idx], v3["auc_null_hi"][idx] = st["auc_null"]
                if "auc_band" in st:
                    v3["auc_lo"][idx], v3["auc_hi"][idx] = st["auc_band"]
                    vg["roc_lo"][idx], vg["roc_hi"][idx] = st["roc_band"]
                vl["auc_length"][idx] = st["auc_length"]
                vl["auc_length_null_lo"][idx], vl["auc_length_null_hi"][idx] = np.array(st["auc_length_null"]).T
                vg["roc_tpr"][idx] = st["roc"]
                for fi, r in enumerate(st["per_far"]):
                    j = idx + (fi,)
                    vf["threshold"][j], sf["threshold_method"][j] = r["threshold"], r["method"]
                    vf["far_test"][j] = r["far"]
                    vf["far_test_lo"][j], vf["far_test_hi"][j] = r["far_ci"]
                    vp["pod"][j], vp["pod_lo"][j], vp["pod_hi"][j] = np.array(r["pod"]).T
                    hm, ah, tr = r["hm"], r["ahat"], r["hm_train"]
                    vf["hm_a50"][j], vf["hm_a90"][j], vf["hm_a90_95"][j] = hm.a50, hm.a90, hm.a90_95
                    hm_cov[j] = np.asarray(hm.cov)
                    vf["hm_bracket_lo"][j], vf["hm_bracket_hi"][j] = hm.bracket
                    vf["hm_a90_train"][j] = tr.a90
                    vf["ahat_a90"][j], vf["ahat_a90_95"][j] = ah.a90, ah.a90_95
                    sf["hm_status"][j], sf["ahat_status"][j], sf["hm_status_train"][j] = hm.status, ah.status, tr.status
                    keys[fi].append(_rank_key(tr, st["auc_train"], float(lengths.min())))
                    train_fits[fi].append(tr)
            for fi in range(F):
                best = min(range(D), key=lambda d: keys[fi][d])
                chosen[ci, mi, fi] = detectors[best]
                tied[ci, mi, fi] = ",".join(tied_detectors(train_fits[fi], best, detectors))
            if "gearbox" in ds:              # records of one gearbox are not independent: permute gearboxes
                vals = {d: ds[d].values for d in detectors}
                ls = {}
                for d in detectors:
                    h = vals[d][masks[0] & np.isfinite(vals[d])]
                    ls[d] = robust_location_scale(h) if h.size >= 2 else (0.0, 1.0)
                prng = np.random.default_rng([seed, 104729, ci, mi])
                gb = ds.gearbox.values
                groups = [(li, masks[3] & (length == Lv)) for li, Lv in enumerate(lengths)]
                groups.append((None, masks[3] & (length > NULL_MAX_MM)))
                for li, cm in groups:
                    per_d, fwb = gearbox_permutation_bands(vals, gb, masks[1], cm, ls, bootstrap, prng)
                    for di, d in enumerate(detectors):
                        if li is None:
                            v3["auc_null_lo"][di, ci, mi], v3["auc_null_hi"][di, ci, mi] = per_d[d]
                        else:
                            vl["auc_length_null_lo"][di, ci, mi, li], vl["auc_length_null_hi"][di, ci, mi, li] = per_d[d]
                    if li is not None:
                        fw_band[:, ci, mi, li] = fwb
    census = np.zeros((C, 2 * M, len(PERIODICITY)), dtype=np.int64)
    regime = {k: full(C, 2 * M) for k in ("dynamic_load_factor", "contact_loss_fraction")}
    per = ds.periodicity.values
    done = ds.done.values == 1
    pops = []
    for mi, m in enumerate(models):
        pops += [f"{m} healthy", f"{m} cracked"]
    for ci in range(C):
        for mi in range(M):
            for k, sel_len in enumerate((length == 0, length > 0)):
                sel = done & (ds.condition.values == ci) & (ds.crack_model.values == mi) & sel_len
                census[ci, 2 * mi + k] = np.bincount(per[sel].astype(int), minlength=len(PERIODICITY))[:len(PERIODICITY)]
                for var in regime:
                    if var in ds and sel.any():
                        v = ds[var].values[sel]
                        v = v[np.isfinite(v)]
                        regime[var][ci, 2 * mi + k] = float(np.median(v)) if v.size else np.nan
    dims3 = ("detector", "condition", "crack_model")
    data = {k: (dims3, v) for k, v in v3.items()}
    data.update({k: (dims3 + ("length_mm",), v) for k, v in vl.items()})
    data.update({k: (dims3 + ("far_grid",), v) for k, v in vg.items()})
    data.update({k: (dims3 + ("far",), v) for k, v in vf.items()})
    data.update({k: (dims3 + ("far",), v.astype(str)) for k, v in sf.items()})
    data.update({k: (dims3 + ("far", "length_mm"), v) for k, v in vp.items()})
    data["auc_length_null_fw_lo"] = (("condition", "crack_model", "length_mm"), fw_band[0],
                                      {"long_name": "family-wise (over detectors) 95 % null band of the AUC per length"})
    data["auc_length_null_fw_hi"] = (("condition", "crack_model", "length_mm"), fw_band[1])
    data["hm_cov"] = (dims3 + ("far", "mu_sigma", "mu_sigma_"), hm_cov,
                      {"long_name": "covariance of (mu, sigma) of the hit/miss POD curve F((ln a - mu) / sigma)"})
    data["chosen_detector"] = (("condition", "crack_model", "far"), chosen.astype(str))
    data["tied_detectors"] = (("condition", "crack_model", "far"), tied.astype(str),
                              {"long_name": "detectors the training part does not rank against the chosen one "
                                            "(a90 within its a90/95; comma-separated, '' for none)"})
    data["n_healthy_train"] = (("condition", "crack_model"), n_htr)
    data["n_healthy_test"] = (("condition", "crack_model"), n_hte)
    data["n_cracked_test"] = (("condition", "crack_model", "length_mm"), n_cte)
    data["census"] = (("condition", "population", "verdict"), census)
    data.update({k: (("condition", "population"), v) for k, v in regime.items()})
    coords = {"detector": list(detectors), "condition": torques, "crack_model": models, "far": fars,
              "length_mm": lengths, "far_grid": FAR_GRID, "population": pops, "verdict": list(PERIODICITY),
              "mu_sigma": ["mu", "sigma"], "mu_sigma_": ["mu", "sigma"]}
    attrs = {"score": "two-sided robust z-score against the crack model's training healthy cases",
             "threshold": "training healthy cases; FAR measured on the held-out gearboxes (Clopper-Pearson 95 %)",
             "pod": "MIL-HDBK-1823A: hit/miss logit on ln a and censored a-hat vs a, Wald a90/95, test part",
             "rattle_contact_loss": RATTLE_CONTACT_LOSS,
             "bootstrap": int(bootstrap), "seed": int(seed), "study_toml": ds.attrs.get("study_toml", ""),
             "config_toml": ds.attrs.get("config_toml", ""), "epicycle_version": ds.attrs.get("epicycle_version", ""),
             "phasing": ds.attrs.get("phasing", ""), "units": ds.attrs.get("units", "")}
    return DetectionResult(xr.Dataset(data, coords=coords, attrs=attrs), study=ds)
