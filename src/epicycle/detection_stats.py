"""Statistics of a detection study (:mod:`epicycle.detect`): ROC with bootstrap bands, AUC,
probability of detection against crack length at stated false-alarm rates, the 90 % detectable
length, and the attractor census.

**Score.** Every detector is scored two-sidedly against the healthy population of its operating
condition: s = |x - median_H| / (1.4826 MAD_H) (the robust z-score; the standard deviation when
the MAD is 0), so a crack that lowers an indicator is detected as well as one that raises it.

**Threshold** at false-alarm rate alpha: the empirical (1 - alpha) quantile of the healthy scores
when the healthy population has at least 1 / alpha cases ("empirical"), else the two-sided normal
quantile z_(1 - alpha/2) of the robust z-score ("normal fit": an extrapolation, stated as such), but
never below the largest healthy score ("healthy maximum": the tails are heavier than normal).

**ROC** (pooled over crack lengths): TPR at a grid of false-alarm rates; **AUC** by the
Mann-Whitney statistic P(s_cracked > s_healthy) + P(=)/2.  **POD**(length) = share of cracked cases
of that length above the threshold, with a Wilson 95 % interval.  **a90**: the smallest length at
which POD reaches 0.9, by linear interpolation between the studied lengths (NaN when it is not
reached; the smallest length when POD is already >= 0.9 there, flagged ``a90_bound`` = -1).
Bands and intervals: percentile bootstrap (cases resampled with replacement within each population,
the threshold recomputed from each healthy resample).

**Attractor census**: per condition and population, how many cases ended on each periodicity
verdict (period-n, not periodic), with their random initial states.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["DetectionResult", "detection_statistics", "auc", "robust_scores", "robust_location_scale", "threshold",
           "wilson", "a90"]

FAR_GRID = np.concatenate([[0.0], np.logspace(-3, 0, 61)])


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


def threshold(healthy_scores, alpha):
    """(threshold, method) for false-alarm rate ``alpha`` (see the module docstring)."""
    h = np.asarray(healthy_scores, dtype=float)
    if h.size * alpha >= 1:
        return float(np.quantile(h, 1 - alpha, method="higher")), "empirical"
    # never below the largest healthy score: heavier tails than normal would otherwise give a rarer
    # false alarm a lower threshold than the empirical one of a more frequent false alarm
    z = _normal_quantile(1 - alpha / 2)
    top = float(np.max(h)) if h.size else z
    return max(z, top), "normal fit" if z >= top else "healthy maximum"


def _normal_quantile(p, _cache={}):
    if p not in _cache:
        from scipy.stats import norm
        _cache[p] = float(norm.ppf(p))
    return _cache[p]


def auc(healthy_scores, cracked_scores):
    """Mann-Whitney AUC: P(cracked > healthy) + P(equal) / 2."""
    h = np.sort(np.asarray(healthy_scores, dtype=float))
    c = np.asarray(cracked_scores, dtype=float)
    below = np.searchsorted(h, c, side="left")
    equal = np.searchsorted(h, c, side="right") - below
    return float((below.sum() + 0.5 * equal.sum()) / (h.size * c.size))


def wilson(k, n, z=1.959964):
    """Wilson score interval (lo, hi) of a proportion k / n."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    d = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, centre - half), min(1.0, centre + half)


def a90(lengths, pod, level=0.9):
    """(a90 [mm], bound): linear interpolation of the first crossing of ``level``; bound -1 when POD
    is already >= level at the smallest length, NaN and 1 when the level is not reached."""
    lengths, pod = np.asarray(lengths, dtype=float), np.asarray(pod, dtype=float)
    if pod[0] >= level:
        return float(lengths[0]), -1
    for i in range(1, pod.size):
        if pod[i] >= level:
            f = (level - pod[i - 1]) / (pod[i] - pod[i - 1])
            return float(lengths[i - 1] + f * (lengths[i] - lengths[i - 1])), 0
    return math.nan, 1


def _tpr(h, c, fars):
    """TPR at each false-alarm rate: the share of ``c`` above the healthy (1 - far) quantile."""
    thr = np.quantile(np.asarray(h, dtype=float), 1 - np.asarray(fars), method="higher")
    return np.mean(np.asarray(c)[None, :] > thr[:, None], axis=1)


class DetectionResult:
    """``.dataset`` (xarray: AUC, ROC, POD, a90 with intervals, thresholds, census), ``.table()``
    (the best detector per condition, crack model and false-alarm rate), ``.plot_roc()``,
    ``.plot_pod()`` (figures via :mod:`epicycle.plotting`), ``.to_netcdf()``, ``.to_csv()``."""

    def __init__(self, dataset, study=None):
        self.dataset = dataset
        self.study = study            # the study store's Dataset the statistics came from

    def best(self):
        """Rows (condition torque [%], crack model, far, detector, a90, a90_lo, a90_hi, AUC) of the
        detector with the smallest a90 (ties and unreached a90: the largest AUC)."""
        ds = self.dataset
        rows = []
        for c in ds.condition.values:
            for m in ds.crack_model.values:
                for f in ds.far.values:
                    sub = ds.sel(condition=c, crack_model=m, far=f)
                    a = sub.a90.values
                    key = np.where(np.isfinite(a), a, np.inf)
                    order = np.lexsort((-sub.auc.values, key))
                    d = int(order[0])
                    rows.append({"torque_percent": float(c), "crack_model": str(m), "far": float(f),
                                 "detector": str(ds.detector.values[d]), "a90_mm": float(a[d]),
                                 "a90_lo_mm": float(sub.a90_lo.values[d]), "a90_hi_mm": float(sub.a90_hi.values[d]),
                                 "a90_bound": int(sub.a90_bound.values[d]), "auc": float(sub.auc.values[d]),
                                 "threshold_method": str(sub.threshold_method.values[d])})
        return rows

    def table(self) -> str:
        """The best detectors as a Markdown table."""
        lines = ["| torque | crack model | false-alarm rate | best detector | a90 [mm] (95 % interval) | AUC | threshold |",
                 "|---|---|---|---|---|---|---|"]
        for r in self.best():
            a = r["a90_mm"]
            if not math.isfinite(a):
                txt = "not reached"
            else:
                lo, hi = r["a90_lo_mm"], r["a90_hi_mm"]
                iv = f"{lo:.1f}-{hi:.1f}" if math.isfinite(lo) and math.isfinite(hi) else "interval open"
                txt = ("<= " if r["a90_bound"] == -1 else "") + f"{a:.1f} ({iv})"
            lines.append(f"| {r['torque_percent']:g} % | {r['crack_model']} | {r['far']:g} | {r['detector']} | {txt} | "
                         f"{r['auc']:.3f} | {r['threshold_method']} |")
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
        from .plotting import plot_roc
        return plot_roc(self, condition, crack_model, detectors, ax=ax)

    def plot_pod(self, far=None, detectors=4):
        from .plotting import plot_pod
        return plot_pod(self, far, detectors)


def detection_statistics(ds, false_alarm_rates=(0.01, 0.001), bootstrap=200, seed=0) -> DetectionResult:
    """The statistics of a study store's Dataset (:func:`epicycle.detect.open_study`)."""
    import xarray as xr

    from .detect import PERIODICITY
    detectors = tuple(str(ds.attrs["detectors"]).split(","))
    rng = np.random.default_rng([seed, 7919])
    torques = [float(v) for v in np.atleast_1d(ds.attrs["condition_torque_percent"])]
    models = [s.split(" ", 1)[1] for s in str(ds.attrs["crack_model_meaning"]).split(", ")]
    done = ds.done.values == 1
    cond, model, length = ds.condition.values, ds.crack_model.values, ds.length_mm.values
    lengths = np.unique(length[model > 0])
    fars = np.asarray(false_alarm_rates, dtype=float)
    D, C, Mo, F, L, G = len(detectors), len(torques), len(models) - 1, fars.size, lengths.size, FAR_GRID.size
    out = {k: np.full((D, C, Mo), np.nan) for k in ("auc", "auc_lo", "auc_hi")}
    roc = {k: np.full((D, C, Mo, G), np.nan) for k in ("roc_tpr", "roc_lo", "roc_hi")}
    pod = {k: np.full((D, C, Mo, F, L), np.nan) for k in ("pod", "pod_lo", "pod_hi")}
    a9 = {k: np.full((D, C, Mo, F), np.nan) for k in ("a90", "a90_lo", "a90_hi")}
    bound = np.zeros((D, C, Mo, F), dtype=np.int8)
    thr = np.full((D, C, F), np.nan)
    method = np.full((D, C, F), "", dtype=object)
    n_h = np.zeros(C, dtype=np.int64)
    n_c = np.zeros((C, Mo, L), dtype=np.int64)
    for ci in range(C):
        hmask = done & (cond == ci) & (model == 0)
        n_h[ci] = int(hmask.sum())
        for di, det in enumerate(detectors):
            x = ds[det].values
            h_raw = x[hmask & np.isfinite(x)]
            if h_raw.size < 2:
                continue
            hs = robust_scores(h_raw, h_raw)
            for fi, a in enumerate(fars):
                thr[di, ci, fi], method[di, ci, fi] = threshold(hs, a)
            for mi in range(Mo):
                cmask = done & (cond == ci) & (model == mi + 1) & np.isfinite(x)
                if not cmask.any():
                    continue
                cs = robust_scores(x[cmask], h_raw)
                cl = length[cmask]
                out["auc"][di, ci, mi] = auc(hs, cs)
                roc["roc_tpr"][di, ci, mi] = _tpr(hs, cs, FAR_GRID)
                per_len = [cs[cl == L_] for L_ in lengths]
                for li, s in enumerate(per_len):
                    n_c[ci, mi, li] = s.size
                boot_auc, boot_roc = [], []
                boot_a90 = [[] for _ in range(F)]
                groups = [x[cmask][cl == L_] for L_ in lengths]
                for _ in range(bootstrap):
                    hb_raw = rng.choice(h_raw, h_raw.size)
                    ls = robust_location_scale(hb_raw)
                    hb = robust_scores(hb_raw, None, ls)
                    sb = [robust_scores(rng.choice(g, g.size), None, ls) if g.size else np.zeros(0) for g in groups]
                    cb = np.concatenate(sb)
                    boot_auc.append(auc(hb, cb))
                    boot_roc.append(_tpr(hb, cb, FAR_GRID))
                    for fi, a in enumerate(fars):
                        t_b, _ = threshold(hb, a)
                        pod_b = [float(np.mean(s > t_b)) if s.size else math.nan for s in sb]
                        boot_a90[fi].append(a90(lengths, pod_b)[0])
                out["auc_lo"][di, ci, mi], out["auc_hi"][di, ci, mi] = np.percentile(boot_auc, [2.5, 97.5])
                roc["roc_lo"][di, ci, mi], roc["roc_hi"][di, ci, mi] = np.percentile(boot_roc, [2.5, 97.5], axis=0)
                for fi in range(F):
                    t = thr[di, ci, fi]
                    for li, s in enumerate(per_len):
                        if s.size:
                            k = int(np.sum(s > t))
                            pod["pod"][di, ci, mi, fi, li] = k / s.size
                            pod["pod_lo"][di, ci, mi, fi, li], pod["pod_hi"][di, ci, mi, fi, li] = wilson(k, s.size)
                    a9["a90"][di, ci, mi, fi], bound[di, ci, mi, fi] = a90(lengths, pod["pod"][di, ci, mi, fi])
                    b = np.asarray(boot_a90[fi])
                    # an interval only where every resample reaches 0.9 (else it is open)
                    if np.all(np.isfinite(b)):
                        a9["a90_lo"][di, ci, mi, fi], a9["a90_hi"][di, ci, mi, fi] = np.percentile(b, [2.5, 97.5])
    census = np.zeros((C, Mo + 1, len(PERIODICITY)), dtype=np.int64)
    per = ds.periodicity.values
    for ci in range(C):
        for mi in range(Mo + 1):
            sel = done & (cond == ci) & (model == mi)
            census[ci, mi] = np.bincount(per[sel].astype(int), minlength=len(PERIODICITY))[:len(PERIODICITY)]
    dims3 = ("detector", "condition", "crack_model")
    data = {k: (dims3, v) for k, v in out.items()}
    data.update({k: (dims3 + ("far_grid",), v) for k, v in roc.items()})
    data.update({k: (dims3 + ("far", "length_mm"), v) for k, v in pod.items()})
    data.update({k: (dims3 + ("far",), v) for k, v in a9.items()})
    data["a90_bound"] = (dims3 + ("far",), bound)
    data["threshold"] = (("detector", "condition", "far"), thr)
    data["threshold_method"] = (("detector", "condition", "far"), method.astype(str))
    data["n_healthy"] = (("condition",), n_h)
    data["n_cracked"] = (("condition", "crack_model", "length_mm"), n_c)
    data["census"] = (("condition", "population", "verdict"), census)
    coords = {"detector": list(detectors), "condition": torques, "crack_model": models[1:], "far": fars,
              "length_mm": lengths, "far_grid": FAR_GRID, "population": ["healthy"] + models[1:],
              "verdict": list(PERIODICITY)}
    attrs = {"score": "two-sided robust z-score against the condition's healthy population",
             "bootstrap": int(bootstrap), "seed": int(seed), "study_toml": ds.attrs.get("study_toml", ""),
             "config_toml": ds.attrs.get("config_toml", ""), "epicycle_version": ds.attrs.get("epicycle_version", "")}
    return DetectionResult(xr.Dataset(data, coords=coords, attrs=attrs), study=ds)
