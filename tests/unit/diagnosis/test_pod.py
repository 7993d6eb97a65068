"""POD after MIL-HDBK-1823A (epicycle.diagnosis.pod): the maximum-likelihood fits against an independent
minimisation of the same likelihoods written out here (analytic tier), the uncensored â-vs-a fit
against its closed form (ordinary least squares), and the cases with no fit."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.stats import beta, norm

from epicycle.diagnosis.pod import clopper_pearson, fit_ahat, fit_hit_miss

#: a fixed hit/miss data set: 7 sizes x 30 inspections, POD logistic in ln a (a50 4 mm)
SIZES = np.repeat([0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0], 30)
HITS = np.random.default_rng(3).random(SIZES.size) < 1 / (1 + np.exp(-(np.log(SIZES) - np.log(4.0)) / 0.5))


def _by_hand(link):
    F = (lambda e: 1 / (1 + np.exp(-e))) if link == "logit" else norm.cdf
    x, y = np.log(SIZES), HITS.astype(float)

    def nll(b):
        p = F(b[0] + b[1] * x)
        return -np.sum(y * np.log(p) + (1 - y) * np.log(1 - p))
    return minimize(nll, [0.0, 1.0], method="Nelder-Mead",
                    options={"xatol": 1e-11, "fatol": 1e-13, "maxiter": 20000}).x


@pytest.mark.parametrize("link", ["logit", "probit"])
def test_hit_miss_equals_a_hand_written_maximum_likelihood_fit(link):
    fit = fit_hit_miss(SIZES, HITS, link)
    assert fit.status == "fitted"
    np.testing.assert_allclose(fit.params, _by_hand(link), atol=1e-6, rtol=0)
    b0, b1 = fit.params
    q = math.log(9) if link == "logit" else norm.ppf(0.9)
    assert fit.a50 == pytest.approx(math.exp(-b0 / b1), rel=1e-12)
    assert fit.a90 == pytest.approx(math.exp((q - b0) / b1), rel=1e-12)
    assert fit.a50 < fit.a90 < fit.a90_95
    assert fit.pod(fit.a90) == pytest.approx(0.9)
    # the Wald bound: POD's lower 95 % bound reaches 0.9 at a90/95
    assert float(fit.pod_lower(fit.a90_95)) == pytest.approx(0.9, abs=1e-9)


def test_logit_covariance_is_the_inverse_observed_information():
    fit = fit_hit_miss(SIZES, HITS, "logit")
    b0, b1 = fit.params
    X = np.column_stack([np.ones(SIZES.size), np.log(SIZES)])
    p = 1 / (1 + np.exp(-(X @ [b0, b1])))
    info = X.T @ ((p * (1 - p))[:, None] * X)
    np.testing.assert_allclose(fit.params_cov, np.linalg.inv(info), rtol=1e-8)


def test_separated_and_degenerate_sets_are_not_fitted():
    a = np.array([1.0, 1, 2, 2, 4, 4, 8, 8])
    sep = fit_hit_miss(a, [0, 0, 0, 0, 1, 1, 1, 1])
    assert sep.status == "separated" and sep.bracket == (2.0, 4.0) and math.isnan(sep.a90)
    assert "separated" in sep.describe()
    assert fit_hit_miss(a, np.zeros(8)).status == "no hits"
    assert fit_hit_miss(a, np.ones(8)).status == "all hits"
    assert fit_hit_miss(np.full(8, 3.0), [0, 1] * 4).status == "fewer than 2 sizes"


def test_uncensored_ahat_is_least_squares():
    rng = np.random.default_rng(1)
    x = np.log(SIZES)
    y = 0.5 + 1.2 * x + 0.4 * rng.standard_normal(x.size)
    fit = fit_ahat(SIZES, np.exp(y), decision=math.exp(2.0))
    b1, b0 = np.polyfit(x, y, 1)
    tau = math.sqrt(np.mean((y - b0 - b1 * x) ** 2))           # the maximum-likelihood (biased) variance
    np.testing.assert_allclose(fit.params, [b0, b1, math.log(tau)], atol=1e-7)
    # POD(a) = Phi((b0 + b1 ln a - ln a_dec) / tau)
    assert fit.a90 == pytest.approx(math.exp((2.0 + norm.ppf(0.9) * tau - b0) / b1), rel=1e-6)
    assert fit.a90 < fit.a90_95


def test_censored_ahat_equals_a_hand_written_tobit_fit():
    rng = np.random.default_rng(2)
    x = np.log(SIZES)
    y = 0.5 + 1.2 * x + 0.4 * rng.standard_normal(x.size)
    floor = 0.3
    fit = fit_ahat(SIZES, np.exp(y), decision=math.exp(2.0), floor=math.exp(floor))
    cens = y <= floor

    def nll(t):
        m, tau = t[0] + t[1] * x, math.exp(t[2])
        return -(np.sum(norm.logpdf((y[~cens] - m[~cens]) / tau) - t[2]) + np.sum(norm.logcdf((floor - m[cens]) / tau)))
    ref = minimize(nll, [0.0, 1.0, 0.0], method="Nelder-Mead",
                   options={"xatol": 1e-11, "fatol": 1e-13, "maxiter": 40000}).x
    assert cens.sum() > 20
    np.testing.assert_allclose(fit.params, ref, atol=1e-6)


def test_clopper_pearson_is_the_beta_quantiles():
    assert clopper_pearson(4, 100) == pytest.approx((beta.ppf(0.025, 4, 97), beta.ppf(0.975, 5, 96)))
    lo, hi = clopper_pearson(0, 50)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 50))


def test_a_flat_hit_miss_fit_has_no_lower_bound_and_raises_nothing():
    """A nearly flat POD (no detector separates: slope ~ 0, a90 infinite, the covariance ~1e67, as a
    tooth-fault study's detectors gave) has no lower bound: NaN, not a root finder's exception."""
    from epicycle.diagnosis.pod import PODFit
    cov = ((7.6e67, 3.1e67), (3.1e67, 1.3e67))
    flat = PODFit("hit/miss", "logit", "fitted", 30.0, math.inf, cov, (), (), 0)   # rebuilt from a90 = inf
    assert np.all(np.isnan(flat.pod_lower(np.array([0.5, 1.0, 2.0]))))
    steep = PODFit("hit/miss", "logit", "fitted", 30.0, 1e30, cov, (), (), 0)      # finite: a bound in [0, 1]
    low = steep.pod_lower(np.array([0.5, 1.0, 2.0]))
    assert np.all((low >= 0) & (low <= 1))
    nan_cov = PODFit("hit/miss", "logit", "fitted", 1.0, 0.5, ((np.nan, np.nan), (np.nan, np.nan)), (), (), 0)
    assert np.all(np.isnan(nan_cov.pod_lower(np.array([1.0]))))
