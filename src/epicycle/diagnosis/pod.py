"""Probability of detection after MIL-HDBK-1823A: hit/miss and â-vs-a fits, a50, a90, a90/95.

**Hit/miss** (MIL-HDBK-1823A §3, "binary response"): each inspected crack of size a is a hit
(1) or a miss (0); the model is POD(a) = F(b0 + b1 ln a) with F the logistic ("logit") or the
standard normal ("probit") distribution function, fitted by maximum likelihood (Newton's method on
the log-likelihood, expected information; the canonical logit link makes it the observed one).

**â vs a** (§4, "signal response"): the detector's response â (here a positive score) is
regressed as ln â = b0 + b1 ln a + tau e, e ~ N(0, 1), by maximum likelihood with the responses
below a recording floor left-censored at it (a Tobit model: a censored response contributes
Phi((y_floor - m) / tau)); a crack is detected when â exceeds the decision level â_dec, so
POD(a) = Phi((b0 + b1 ln a - ln â_dec) / tau).

Both give a POD curve F((ln a - mu) / sigma); a_p = exp(mu + F^-1(p) sigma).  **a90/95** is the
Wald bound of the handbook: with the covariance V of (mu, sigma) from the fit (delta method),
ln a90/95 = mu + z90 sigma + z_0.95 sqrt(V_mumu + 2 z90 V_musigma + z90^2 V_sigmasigma), z90 the
link's 0.9 quantile and z_0.95 = 1.645 the normal one-sided 95 % quantile.

A fit that the data cannot support is not forced: complete or quasi-complete separation (every miss
at or below every hit: the likelihood has no maximum), no hits, no misses, fewer than two sizes or
a slope that is not positive give a status that says so, NaN estimates, and for a separated set the
bracket in which a90 lies (the largest size with a hit share below 0.9, and the next size).

References
----------
MIL-HDBK-1823A, Nondestructive Evaluation System Reliability Assessment, US Department of Defense,
2009 (§3 hit/miss, §4 â vs a, Appendix G: the Wald confidence bound).
Cheng RCH, Iles TC. Confidence bands for cumulative distribution functions of continuous random
variables. Technometrics 1983;25(1):77-86.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PODFit", "fit_hit_miss", "fit_ahat", "clopper_pearson", "LINKS"]

#: z of the one-sided 95 % normal bound
Z95 = 1.6448536269514722


def _norm():
    from scipy.stats import norm
    return norm


def _exp(v: float) -> float:
    """exp(v), inf beyond the float range (a bound that the data leave open)."""
    return math.exp(v) if v < 709.0 else math.inf


def _logistic_cdf(x):
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(x, dtype=float)))


LINKS = ("logit", "probit")


def _cdf(link, x):
    return _logistic_cdf(x) if link == "logit" else _norm().cdf(x)


def _quantile(link, p):
    return math.log(p / (1 - p)) if link == "logit" else float(_norm().ppf(p))


@dataclass(frozen=True)
class PODFit:
    """A fitted POD curve POD(a) = F((ln a - mu) / sigma).

    ``status`` is "fitted" or the reason there is no fit ("separated", "no hits", "all hits",
    "fewer than 2 sizes", "slope not positive", "not converged", "too few responses above the floor");
    ``a50``, ``a90``, ``a90_95`` [the unit of a] are NaN without a fit; ``bracket`` is, for a
    separated hit/miss set, (the largest size whose hit share is below 0.9, the next size): a90 lies
    between them.  ``params`` and ``params_cov`` are
    the fitted parameters ((b0, b1) or (b0, b1, ln tau)) and their covariance; ``cov`` that of (mu,
    sigma)."""

    kind: str
    link: str
    status: str
    mu: float
    sigma: float
    cov: tuple
    params: tuple
    params_cov: tuple
    n: int
    bracket: tuple = (math.nan, math.nan)

    @property
    def ok(self) -> bool:
        return self.status == "fitted"

    def a_p(self, p: float) -> float:
        """The size detected with probability ``p``."""
        if not self.ok:
            return math.nan
        return _exp(self.mu + _quantile(self.link, p) * self.sigma)

    @property
    def a50(self) -> float:
        return self.a_p(0.5)

    @property
    def a90(self) -> float:
        return self.a_p(0.9)

    def a_p_bound(self, p: float = 0.9, z: float = Z95) -> float:
        """The Wald upper bound of a_p (a90/95 for p = 0.9 and the default z)."""
        if not self.ok:
            return math.nan
        zp = _quantile(self.link, p)
        V = np.asarray(self.cov)
        var = V[0, 0] + 2 * zp * V[0, 1] + zp * zp * V[1, 1]
        if not (np.isfinite(var) and var >= 0):
            return math.nan
        return _exp(self.mu + zp * self.sigma + z * math.sqrt(var))

    @property
    def a90_95(self) -> float:
        return self.a_p_bound(0.9)

    def pod(self, a):
        """POD at sizes ``a`` (NaN without a fit)."""
        a = np.asarray(a, dtype=float)
        if not self.ok:
            return np.full(a.shape, np.nan)
        return _cdf(self.link, (np.log(a) - self.mu) / self.sigma)

    def pod_lower(self, a, z: float = Z95):
        """The Wald lower 95 % bound of the POD curve at sizes ``a``: the level p whose bound
        :meth:`a_p_bound` is a (so that it reaches 0.9 at a90/95): F(w) with w the root of
        mu + w sigma + z sqrt(V_mumu + 2 w V_musigma + w^2 V_sigmasigma) = ln a."""
        from scipy.optimize import brentq
        a = np.asarray(a, dtype=float)
        V = np.asarray(self.cov, dtype=float)
        if not self.ok or V.shape != (2, 2) or not (np.all(np.isfinite(V)) and math.isfinite(self.mu)
                                                  and math.isfinite(self.sigma) and self.sigma > 0):
            return np.full(a.shape, np.nan)       # no fit, or a degenerate one (a flat curve: a90 infinite)

        def g(w, la):
            return self.mu + w * self.sigma + z * math.sqrt(max(V[0, 0] + 2 * w * V[0, 1] + w * w * V[1, 1], 0.0)) - la
        out = np.empty(a.size)
        for k, la in enumerate(np.log(a.ravel())):
            lo, hi = -60.0, 60.0
            if g(lo, la) > 0:
                out[k] = 0.0
            elif g(hi, la) < 0:
                out[k] = 1.0
            else:
                out[k] = float(_cdf(self.link, brentq(g, lo, hi, args=(la,), xtol=1e-13)))
        return out.reshape(a.shape)

    def describe(self, unit="mm") -> str:
        """One line: a50, a90, a90/95, or why there is no fit."""
        if self.ok:
            return (f"{self.kind} ({self.link}): a50 {self.a50:.3g} {unit}, a90 {self.a90:.3g} {unit}, "
                    f"a90/95 {self.a90_95:.3g} {unit} ({self.n} points)")
        if self.status == "separated":
            lo, hi = self.bracket
            return (f"{self.kind}: no fit, the data are separated (no miss above any hit): a90 lies between "
                    f"{lo:.3g} and {hi:.3g} {unit}; the grid does not resolve the transition")
        return f"{self.kind}: no fit ({self.status}, {self.n} points)"


def _empty(kind, link, status, n, bracket=(math.nan, math.nan)):
    nan2 = ((math.nan, math.nan), (math.nan, math.nan))
    return PODFit(kind, link, status, math.nan, math.nan, nan2, (), (), int(n), bracket)


def _hit_miss_loglik(beta, x, y, link):
    eta = beta[0] + beta[1] * x
    p = np.clip(_cdf(link, eta), 1e-300, 1 - 1e-16)
    return float(np.sum(y * np.log(p) + (1 - y) * np.log1p(-p)))


def fit_hit_miss(sizes, hits, link: str = "logit", max_iter: int = 100, tol: float = 1e-12) -> PODFit:
    """Maximum-likelihood hit/miss POD on ln a (see the module docstring).

    Parameters
    ----------
    sizes : array_like
        Crack sizes a > 0 (e.g. mm).
    hits : array_like of bool or 0/1
        Whether each crack was detected.
    link : {"logit", "probit"}
    """
    if link not in LINKS:
        raise ValueError(f"link = {link!r}: not known (accepted: {', '.join(LINKS)})")
    a = np.asarray(sizes, dtype=float)
    y = np.asarray(hits, dtype=float)
    ok = np.isfinite(a) & (a > 0) & np.isfinite(y)
    a, y = a[ok], y[ok]
    n = a.size
    kind = "hit/miss"
    if n == 0 or np.unique(a).size < 2:
        return _empty(kind, link, "fewer than 2 sizes", n)
    if not y.any():
        return _empty(kind, link, "no hits", n)
    if y.all():
        return _empty(kind, link, "all hits", n)
    x = np.log(a)
    top_miss, low_hit = float(x[y == 0].max()), float(x[y == 1].min())
    if top_miss <= low_hit:
        # the bracket of a90 the data give: the largest size whose hit share is below 0.9 and the
        # next size (all sizes above it reach 0.9)
        sizes = np.unique(a)
        share = np.array([y[a == v].mean() for v in sizes])
        below = np.flatnonzero(share < 0.9)
        lo = float(sizes[below[-1]]) if below.size else math.nan
        hi = float(sizes[below[-1] + 1]) if below.size and below[-1] + 1 < sizes.size else math.nan
        return _empty(kind, link, "separated", n, (lo, hi))
    X = np.column_stack([np.ones(n), x])
    # start: the least-squares line through the link-transformed empirical POD per size
    beta = np.array([0.0, 1.0 / max(float(np.std(x)), 1e-12)])
    beta[0] = -beta[1] * float(np.mean(x))
    ll = _hit_miss_loglik(beta, x, y, link)
    converged = False
    for _ in range(max_iter):
        eta = X @ beta
        p = np.clip(_cdf(link, eta), 1e-15, 1 - 1e-15)
        if link == "logit":
            dens = p * (1 - p)
        else:
            dens = _norm().pdf(eta)
        w = dens * dens / (p * (1 - p))                 # expected information weights
        score = X.T @ ((y - p) * dens / (p * (1 - p)))
        info = X.T @ (w[:, None] * X)
        try:
            step = np.linalg.solve(info, score)
        except np.linalg.LinAlgError:
            break
        t = 1.0
        while t > 1e-10:                                 # step halving keeps the likelihood rising
            new = beta + t * step
            ll_new = _hit_miss_loglik(new, x, y, link)
            if ll_new >= ll - 1e-12 * abs(ll):
                break
            t *= 0.5
        beta, ll = new, ll_new
        if np.max(np.abs(t * step)) < tol * (1 + np.max(np.abs(beta))):
            converged = True
            break
    if not converged:
        return _empty(kind, link, "not converged", n)
    eta = X @ beta
    p = np.clip(_cdf(link, eta), 1e-15, 1 - 1e-15)
    dens = p * (1 - p) if link == "logit" else _norm().pdf(eta)
    info = X.T @ ((dens * dens / (p * (1 - p)))[:, None] * X)
    cov_b = np.linalg.inv(info)
    b0, b1 = float(beta[0]), float(beta[1])
    if not b1 > 0:
        return _empty(kind, link, "slope not positive", n)
    mu, sigma = -b0 / b1, 1.0 / b1
    J = np.array([[-1.0 / b1, b0 / b1 ** 2], [0.0, -1.0 / b1 ** 2]])
    cov = J @ cov_b @ J.T
    return PODFit(kind, link, "fitted", mu, sigma, tuple(map(tuple, cov)), (b0, b1), tuple(map(tuple, cov_b)), n)


def _tobit_negloglik_grad(theta, x, y, cens, floor):
    b0, b1, ls = theta
    tau = math.exp(ls)
    m = b0 + b1 * x
    norm = _norm()
    r = (y - m) / tau                                   # uncensored
    c = (floor - m) / tau                               # censored
    u = ~cens
    ll = float(np.sum(-0.5 * r[u] ** 2 - ls - 0.5 * math.log(2 * math.pi)) + np.sum(norm.logcdf(c[cens])))
    # d/dm of the uncensored term: r / tau; of the censored: -phi(c)/Phi(c) / tau
    mills = np.exp(norm.logpdf(c[cens]) - norm.logcdf(c[cens]))
    dm = np.zeros_like(x)
    dm[u] = r[u] / tau
    dm[cens] = -mills / tau
    dls = float(np.sum(r[u] ** 2 - 1.0) + np.sum(-mills * c[cens]))
    grad = np.array([np.sum(dm), np.sum(dm * x), dls])
    return -ll, -grad


def fit_ahat(sizes, responses, decision, floor=None) -> PODFit:
    """Censored (Tobit) â-vs-a regression on ln a and its POD curve (see the module docstring).

    Parameters
    ----------
    sizes : array_like
        Crack sizes a > 0.
    responses : array_like
        Responses â > 0 (a detector's score).
    decision : float
        The decision level â_dec > 0 (the detector's threshold).
    floor : float or None
        Responses at or below ``floor`` are left-censored there (None or not positive: none
        censored).
    """
    from scipy.optimize import minimize
    a = np.asarray(sizes, dtype=float)
    r = np.asarray(responses, dtype=float)
    ok = np.isfinite(a) & (a > 0) & np.isfinite(r) & (r > 0)
    a, r = a[ok], r[ok]
    n = a.size
    kind = "a-hat vs a"
    if n == 0 or np.unique(a).size < 2:
        return _empty(kind, "probit", "fewer than 2 sizes", n)
    x, y = np.log(a), np.log(r)
    yf = -np.inf if floor is None or not floor > 0 else math.log(floor)
    cens = y <= yf
    y = np.where(cens, yf, y)
    if (~cens).sum() < 3 or np.unique(x[~cens]).size < 2:
        return _empty(kind, "probit", "too few responses above the floor", n)
    b1, b0 = np.polyfit(x[~cens], y[~cens], 1)
    res = y[~cens] - (b0 + b1 * x[~cens])
    theta0 = np.array([b0, b1, math.log(max(float(np.std(res)), 1e-6))])
    sol = minimize(_tobit_negloglik_grad, theta0, args=(x, y, cens, yf), jac=True, method="BFGS",
                   options={"gtol": 1e-10, "maxiter": 1000})
    theta = sol.x
    g = _tobit_negloglik_grad(theta, x, y, cens, yf)[1]
    if not np.all(np.isfinite(theta)) or np.max(np.abs(g)) > 1e-6 * max(1.0, n):
        return _empty(kind, "probit", "not converged", n)
    # observed information by central differences of the analytic gradient
    H = np.zeros((3, 3))
    for k in range(3):
        h = 1e-5 * max(1.0, abs(theta[k]))
        e = np.zeros(3)
        e[k] = h
        H[:, k] = (_tobit_negloglik_grad(theta + e, x, y, cens, yf)[1]
                   - _tobit_negloglik_grad(theta - e, x, y, cens, yf)[1]) / (2 * h)
    H = 0.5 * (H + H.T)
    try:
        cov_t = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return _empty(kind, "probit", "not converged", n)
    b0, b1, ls = map(float, theta)
    tau = math.exp(ls)
    if not b1 > 0:
        return _empty(kind, "probit", "slope not positive", n)
    yd = math.log(decision)
    mu, sigma = (yd - b0) / b1, tau / b1
    J = np.array([[-1.0 / b1, -(yd - b0) / b1 ** 2, 0.0], [0.0, -tau / b1 ** 2, tau / b1]])
    cov = J @ cov_t @ J.T
    return PODFit(kind, "probit", "fitted", mu, sigma, tuple(map(tuple, cov)), (b0, b1, ls),
                  tuple(map(tuple, cov_t)), n)


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple:
    """The exact (Clopper-Pearson) interval of a proportion k / n (scipy's binomtest)."""
    if n <= 0:
        return math.nan, math.nan
    from scipy.stats import binomtest
    ci = binomtest(int(k), int(n)).proportion_ci(confidence, method="exact")
    return float(ci.low), float(ci.high)
