"""Probability estimates and risk ratios: closed forms, coverage by simulation, bad input."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import stats

from ccm_opt.errors import InvalidParameterError
from ccm_opt.studies.safety.estimators import (
    Estimate,
    RiskRatio,
    estimate_probability,
    proportion_interval,
    risk_ratio,
)

REPLICATIONS = 2000
# three binomial standard errors of a coverage near 0.95 measured over REPLICATIONS draws
COVERAGE_SLACK = 3.0 * math.sqrt(0.95 * 0.05 / REPLICATIONS)


def z_of(confidence):
    return stats.norm.ppf(0.5 + confidence / 2)


# --- proportion_interval: closed forms and defining properties ---------------------------


@pytest.mark.parametrize("n", [1, 7, 100, 5000])
@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_clopper_pearson_closed_forms_at_zero_and_all_events(n, confidence):
    alpha = 1 - confidence
    lo, hi = proportion_interval(0, n, confidence, "clopper-pearson")
    assert lo == 0.0
    assert hi == pytest.approx(1 - (alpha / 2) ** (1 / n), rel=1e-10)
    lo, hi = proportion_interval(n, n, confidence, "clopper-pearson")
    assert hi == 1.0
    assert lo == pytest.approx((alpha / 2) ** (1 / n), rel=1e-10)


@pytest.mark.parametrize(("k", "n"), [(1, 10), (3, 50), (17, 40), (99, 100)])
def test_clopper_pearson_ends_invert_the_binomial_tails(k, n):
    # the definition, by the binomial distribution rather than the beta quantiles used
    lo, hi = proportion_interval(k, n, 0.95, "clopper-pearson")
    assert stats.binom.cdf(k, n, hi) == pytest.approx(0.025, rel=1e-8)
    assert stats.binom.sf(k - 1, n, lo) == pytest.approx(0.025, rel=1e-8)


@pytest.mark.parametrize(("k", "n"), [(1, 10), (3, 50), (17, 40), (99, 100), (5, 100_000)])
@pytest.mark.parametrize("confidence", [0.8, 0.95])
def test_wilson_ends_are_where_the_score_test_is_at_z(k, n, confidence):
    # Wilson's ends solve (p - pi)^2 = z^2 pi (1 - pi) / n: a quadratic in pi, solved here
    z, p = z_of(confidence), k / n
    a, b, c = 1 + z * z / n, -(2 * p + z * z / n), p * p
    roots = np.sort(np.roots([a, b, c]).real)
    lo, hi = proportion_interval(k, n, confidence)
    assert (lo, hi) == pytest.approx(tuple(roots), rel=1e-9)


def test_wilson_at_zero_and_all_events():
    z = z_of(0.95)
    lo, hi = proportion_interval(0, 20)
    assert lo == 0.0
    assert hi == pytest.approx((z * z / 20) / (1 + z * z / 20), rel=1e-12)
    lo, hi = proportion_interval(20, 20)
    assert hi == 1.0
    assert lo == pytest.approx(1 / (1 + z * z / 20), rel=1e-12)


def exact_coverage(n, p, method):
    ks = np.arange(n + 1)
    ends = np.array([proportion_interval(int(k), n, 0.95, method) for k in ks])
    covered = (ends[:, 0] <= p) & (p <= ends[:, 1])
    return float(stats.binom.pmf(ks, n, p)[covered].sum())


@pytest.mark.parametrize(("n", "p"), [(20, 0.3), (50, 0.2), (100, 0.1), (200, 0.05)])
def test_exact_coverage_clopper_pearson_at_least_and_wilson_near_nominal(n, p):
    assert exact_coverage(n, p, "clopper-pearson") >= 0.95
    # Wilson's coverage oscillates about the nominal level with k's discreteness; Brown, Cai
    # and DasGupta (2001) show it stays within a few points of it
    assert 0.92 <= exact_coverage(n, p, "wilson") <= 0.98


def test_wilson_coverage_averaged_over_p_is_nominal():
    grid = np.linspace(0.05, 0.95, 37)
    mean = np.mean([exact_coverage(60, p, "wilson") for p in grid])
    assert 0.94 <= mean <= 0.96


@pytest.mark.parametrize("method", ["wilson", "clopper-pearson"])
def test_coverage_by_seeded_simulation(method):
    n, p = 50, 0.2
    rng = np.random.default_rng(20261224)
    covered = 0
    for _ in range(REPLICATIONS):
        est = estimate_probability(rng.random(n) < p, method=method)
        covered += est.lower <= p <= est.upper
    coverage = covered / REPLICATIONS
    assert abs(coverage - exact_coverage(n, p, method)) <= COVERAGE_SLACK
    if method == "clopper-pearson":
        assert coverage >= 0.95 - COVERAGE_SLACK
    else:
        assert abs(coverage - 0.95) <= COVERAGE_SLACK


@given(
    st.integers(1, 10_000).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))),
    st.floats(0.5, 0.999),
    st.sampled_from(["wilson", "clopper-pearson"]),
)
def test_intervals_hold_the_proportion_and_nest_with_the_level(kn, confidence, method):
    k, n = kn
    lo, hi = proportion_interval(k, n, confidence, method)
    assert 0.0 <= lo <= k / n <= hi <= 1.0
    wider_lo, wider_hi = proportion_interval(k, n, (1 + confidence) / 2, method)
    assert wider_lo <= lo and hi <= wider_hi


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"events": 3, "trials": 2}, "events"),
        ({"events": -1, "trials": 2}, "events"),
        ({"events": 1.0, "trials": 2}, "events"),
        ({"events": True, "trials": 2}, "events"),
        ({"events": 0, "trials": 0}, "trials"),
        ({"events": 0, "trials": 2.5}, "trials"),
        ({"events": 1, "trials": 2, "confidence": 0.0}, "confidence"),
        ({"events": 1, "trials": 2, "confidence": 1.0}, "confidence"),
        ({"events": 1, "trials": 2, "confidence": 95}, "confidence"),
        ({"events": 1, "trials": 2, "confidence": float("nan")}, "confidence"),
        ({"events": 1, "trials": 2, "method": "wald"}, "method"),
    ],
)
def test_proportion_interval_refuses_bad_input(kwargs, name):
    with pytest.raises(InvalidParameterError) as err:
        proportion_interval(**kwargs)
    assert err.value.parameter == name


# --- estimate_probability -----------------------------------------------------------------


def test_unweighted_estimate_fields():
    hits = np.zeros(400, dtype=bool)
    hits[:10] = True
    est = estimate_probability(hits)
    assert isinstance(est, Estimate)
    assert est.value == 10 / 400
    assert (est.lower, est.upper) == proportion_interval(10, 400)
    assert est.standard_error == pytest.approx(math.sqrt(0.025 * 0.975 / 400), rel=1e-12)
    assert est.relative_error == pytest.approx(est.standard_error / 0.025, rel=1e-12)
    assert (est.encounters, est.effective_sample_size, est.events, est.failed) == (
        400,
        400.0,
        10,
        0,
    )
    assert est.method == "wilson"
    cp = estimate_probability(hits, method="clopper-pearson", confidence=0.9)
    assert (cp.lower, cp.upper) == proportion_interval(10, 400, 0.9, "clopper-pearson")


def test_zero_events_has_infinite_relative_error_and_a_finite_upper_end():
    est = estimate_probability(np.zeros(300, dtype=bool), method="clopper-pearson")
    assert est.value == 0.0 and est.relative_error == math.inf
    assert est.upper == pytest.approx(1 - 0.025 ** (1 / 300), rel=1e-10)


def test_failed_flights_count_as_events_or_are_excluded_never_dropped():
    hits = np.array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0], dtype=bool)
    failed = np.array([0, 1, 1, 0, 0, 0, 0, 0, 0, 0], dtype=bool)
    as_events = estimate_probability(hits, failed=failed)
    assert (as_events.value, as_events.encounters, as_events.failed) == (0.4, 10, 2)
    assert as_events.failures == "event" and as_events.events == 4
    excluded = estimate_probability(hits, failed=failed, failures="exclude")
    assert (excluded.value, excluded.encounters, excluded.failed) == (2 / 8, 8, 2)
    assert (excluded.lower, excluded.upper) == proportion_interval(2, 8)
    # a failed flight that had the event is counted once either way
    both = estimate_probability(hits, failed=hits)
    assert both.value == 0.2


def test_weighted_estimate_is_the_mean_of_w_times_i_with_the_sample_variance():
    w = np.array([0.5, 2.0, 0.25, 0.3, 0.75])
    hits = np.array([True, False, True, True, True])
    est = estimate_probability(hits, w, confidence=0.9)
    terms = np.array([0.5, 0.0, 0.25, 0.3, 0.75])
    mean = terms.mean()
    sd = math.sqrt(((terms - mean) ** 2).sum() / 4)
    assert est.value == pytest.approx(mean, rel=1e-12)
    assert est.standard_error == pytest.approx(sd / math.sqrt(5), rel=1e-12)
    half = z_of(0.9) * sd / math.sqrt(5)
    assert mean - half > 0  # the data chosen so that no clipping happens
    assert est.lower == pytest.approx(mean - half, rel=1e-12)
    assert est.upper == pytest.approx(mean + half, rel=1e-12)
    assert est.effective_sample_size == pytest.approx(w.sum() ** 2 / (w**2).sum(), rel=1e-12)
    assert est.method == "normal"


def test_weighted_lower_end_is_clipped_at_zero():
    hits = np.zeros(50, dtype=bool)
    hits[0] = True
    est = estimate_probability(hits, np.full(50, 0.01))
    assert est.value == pytest.approx(0.01 / 50)
    assert est.value - z_of(0.95) * est.standard_error < 0
    assert est.lower == 0.0


def test_weighted_upper_end_is_clipped_at_one():
    est = estimate_probability([True] * 5, [4.0, 0.1, 0.1, 0.1, 0.1])
    assert est.value == pytest.approx(0.88)
    assert est.value + z_of(0.95) * est.standard_error > 1
    assert est.upper == 1.0


def test_equal_unit_weights_give_the_proportion():
    hits = np.arange(200) % 8 == 0
    est = estimate_probability(hits, np.ones(200))
    k, n = 25, 200
    assert est.value == pytest.approx(k / n, rel=1e-12)
    assert est.standard_error == pytest.approx(
        math.sqrt(k * (n - k) / (n * (n - 1))) / math.sqrt(n), rel=1e-12
    )
    assert est.effective_sample_size == pytest.approx(200.0, rel=1e-12)


def test_weighted_estimate_is_unbiased_and_its_interval_covers():
    # u ~ N(0, 1), event u > 2.5, sampled from the proposal N(2.5, 1)
    shift, n = 2.5, 400
    exact = stats.norm.sf(shift)
    rng = np.random.default_rng(7)
    values, covered = [], 0
    for _ in range(REPLICATIONS):
        u = shift + rng.standard_normal(n)
        w = np.exp(-shift * u + shift * shift / 2)
        est = estimate_probability(u > shift, w)
        values.append(est.value)
        covered += est.lower <= exact <= est.upper
    values = np.array(values)
    assert abs(values.mean() - exact) <= 3 * values.std(ddof=1) / math.sqrt(REPLICATIONS)
    assert abs(covered / REPLICATIONS - 0.95) <= COVERAGE_SLACK


@pytest.mark.parametrize(
    ("weights", "why"),
    [
        ([1.0, -0.5, 1.0], "non-negative"),
        ([1.0, float("nan"), 1.0], "finite"),
        ([1.0, float("inf"), 1.0], "finite"),
        ([0.0, 0.0, 0.0], "zero"),
        ([1.0, 1.0], "one weight per encounter"),
        ([[1.0, 1.0, 1.0]], "one weight per encounter"),
        (["a", "b", "c"], "number"),
    ],
)
def test_bad_weights_are_refused_by_name(weights, why):
    with pytest.raises(InvalidParameterError, match=why) as err:
        estimate_probability([True, False, False], weights)
    assert err.value.parameter == "weights"


def test_weights_all_zero_on_the_flown_encounters_are_refused():
    with pytest.raises(InvalidParameterError) as err:
        estimate_probability([1, 0, 0], [1.0, 0.0, 0.0], failed=[1, 0, 0], failures="exclude")
    assert err.value.parameter == "weights"


@pytest.mark.parametrize(
    ("args", "kwargs", "name"),
    [
        (([0, 2, 1],), {}, "indicator"),
        ((["yes", "no"],), {}, "indicator"),
        (([],), {}, "indicator"),
        (([[True, False]],), {}, "indicator"),
        ((None,), {}, "indicator"),
        (([True, False],), {"failed": [True]}, "failed"),
        (([True, False],), {"failed": [0.5, 0]}, "failed"),
        (([True, False],), {"failed": [1, 1], "failures": "exclude"}, "failed"),
        (([True, False],), {"failures": "drop"}, "failures"),
        (([True, False],), {"confidence": 1.5}, "confidence"),
        (([True, False],), {"method": "normal"}, "method"),
        (([True, False], [1.0, 1.0]), {"method": "wilson"}, "method"),
    ],
)
def test_estimate_probability_refuses_bad_input(args, kwargs, name):
    with pytest.raises(InvalidParameterError) as err:
        estimate_probability(*args, **kwargs)
    assert err.value.parameter == name


def test_estimate_prints_and_converts():
    est = estimate_probability([True] + [False] * 99, failed=[False, True] + [False] * 98)
    text = str(est)
    assert "P = 0.02" in text and "95% interval" in text and "1 failed" in text
    d = est.to_dict()
    assert d["value"] == 0.02 and d["encounters"] == 100 and d["failed"] == 1
    assert list(d) == [
        "value",
        "lower",
        "upper",
        "confidence",
        "method",
        "encounters",
        "effective_sample_size",
        "relative_error",
        "failed",
        "events",
        "standard_error",
        "failures",
    ]
    assert "<table" in est._repr_html_() and "effective_sample_size" in est._repr_html_()


# --- risk_ratio -------------------------------------------------------------------------


def pairs(a, b, c, d):
    """Indicator arrays with a pairs (1, 1), b (1, 0), c (0, 1) and d (0, 0)."""
    x = np.array([1] * a + [1] * b + [0] * c + [0] * d, dtype=bool)
    y = np.array([1] * a + [0] * b + [1] * c + [0] * d, dtype=bool)
    return x, y


def test_risk_ratio_matches_the_matched_pairs_formula():
    a, b, c, d = 12, 5, 40, 943
    x, y = pairs(a, b, c, d)
    rr = risk_ratio(x, y, confidence=0.9)
    assert isinstance(rr, RiskRatio)
    assert rr.ratio == pytest.approx((a + b) / (a + c), rel=1e-12)
    se = math.sqrt((b + c) / ((a + b) * (a + c)))
    assert rr.log_standard_error == pytest.approx(se, rel=1e-12)
    z = z_of(0.9)
    assert rr.lower == pytest.approx(rr.ratio * math.exp(-z * se), rel=1e-12)
    assert rr.upper == pytest.approx(rr.ratio * math.exp(z * se), rel=1e-12)
    assert (rr.status, rr.method, rr.encounters) == ("ok", "delta-log", 1000)
    assert rr.mitigated.value == (a + b) / 1000 and rr.unmitigated.value == (a + c) / 1000


def test_pairing_narrows_the_interval_against_independent_samples():
    x, y = pairs(30, 2, 20, 948)
    paired = risk_ratio(x, y).log_standard_error
    p1, p0, n = 32 / 1000, 50 / 1000, 1000
    independent = math.sqrt((1 - p1) / (n * p1) + (1 - p0) / (n * p0))
    assert paired < 0.6 * independent


def test_unit_weights_give_the_unweighted_ratio():
    x, y = pairs(12, 5, 40, 943)
    plain, weighted = risk_ratio(x, y), risk_ratio(x, y, np.ones(x.size))
    assert weighted.ratio == pytest.approx(plain.ratio, rel=1e-12)
    assert weighted.log_standard_error == pytest.approx(plain.log_standard_error, rel=1e-12)


def test_weighted_risk_ratio_matches_its_delta_method():
    rng = np.random.default_rng(3)
    x, y = rng.random(300) < 0.2, rng.random(300) < 0.4
    w = rng.uniform(0.2, 1.8, 300)
    rr = risk_ratio(x, y, w)
    p1, p0 = np.mean(w * x), np.mean(w * y)
    cov = np.cov(np.vstack([w * x, w * y]), ddof=0)
    var = (cov[0, 0] / p1**2 + cov[1, 1] / p0**2 - 2 * cov[0, 1] / (p1 * p0)) / 300
    assert rr.ratio == pytest.approx(p1 / p0, rel=1e-12)
    assert rr.log_standard_error == pytest.approx(math.sqrt(var), rel=1e-10)


def test_risk_ratio_coverage_on_a_paired_model_with_known_ratio():
    # without the law an event with probability 0.2; the law resolves 70 % of them and
    # induces one in 2 % of the others: P1 = 0.2 * 0.3 + 0.8 * 0.02, R = 0.076 / 0.2
    n, true_ratio = 1000, 0.076 / 0.2
    rng = np.random.default_rng(11)
    covered = 0
    for _ in range(REPLICATIONS):
        y = rng.random(n) < 0.2
        v = rng.random(n)
        x = np.where(y, v < 0.3, v < 0.02)
        rr = risk_ratio(x, y)
        covered += rr.lower <= true_ratio <= rr.upper
    assert abs(covered / REPLICATIONS - 0.95) <= COVERAGE_SLACK


def test_weighted_risk_ratio_coverage_under_importance_sampling():
    # u ~ N(0, 1) sampled from N(2, 1), v ~ U(0, 1) from the model; without the law the event
    # is u > 2, with it u > 2.2 or (u > 2 and v < 0.2)
    n, shift = 500, 2.0
    s2, s22 = stats.norm.sf(2.0), stats.norm.sf(2.2)
    true_ratio = (s22 + 0.2 * (s2 - s22)) / s2
    rng = np.random.default_rng(5)
    covered, reps = 0, 1000
    for _ in range(reps):
        u, v = shift + rng.standard_normal(n), rng.random(n)
        w = np.exp(-shift * u + shift * shift / 2)
        y = u > 2.0
        x = (u > 2.2) | (y & (v < 0.2))
        rr = risk_ratio(x, y, w)
        covered += rr.lower <= true_ratio <= rr.upper
    assert abs(covered / reps - 0.95) <= 3 * math.sqrt(0.95 * 0.05 / reps)


def test_no_unmitigated_event_makes_the_ratio_undefined_not_an_error():
    rr = risk_ratio([1, 0, 0, 0], [0, 0, 0, 0])
    assert math.isnan(rr.ratio) and math.isnan(rr.lower) and math.isnan(rr.upper)
    assert rr.status == "no_unmitigated_events" and "undefined" in rr.reason
    assert rr.mitigated.value == 0.25 and rr.unmitigated.value == 0.0


def test_no_mitigated_event_gives_zero_with_a_bonferroni_upper_end():
    x, y = pairs(0, 0, 10, 90)
    rr = risk_ratio(x, y)
    assert (rr.ratio, rr.lower, rr.status) == (0.0, 0.0, "no_mitigated_events")
    u1 = 1 - 0.0125 ** (1 / 100)
    l0 = stats.beta.ppf(0.0125, 10, 91)
    assert rr.upper == pytest.approx(u1 / l0, rel=1e-9)
    weighted = risk_ratio(x, y, np.ones(100))
    assert weighted.ratio == 0.0 and math.isnan(weighted.upper)


def test_failed_equipped_flights_as_events_or_pairs_excluded():
    x, y = pairs(5, 5, 20, 70)
    failed = np.zeros(100, dtype=bool)
    failed[-4:] = True  # four (0, 0) pairs whose equipped flight failed
    as_events = risk_ratio(x, y, failed=failed)
    assert as_events.ratio == pytest.approx(14 / 25)
    assert as_events.mitigated.failed == 4 and as_events.mitigated.failures == "event"
    excluded = risk_ratio(x, y, failed=failed, failures="exclude")
    subset = risk_ratio(x[:-4], y[:-4])
    assert excluded.encounters == 96 and excluded.ratio == pytest.approx(subset.ratio)
    assert excluded.log_standard_error == pytest.approx(subset.log_standard_error)
    assert excluded.mitigated.failed == 4 and excluded.unmitigated.encounters == 96


@pytest.mark.parametrize(
    ("args", "kwargs", "name"),
    [
        (([1, 0, 1], [1, 1]), {}, "unmitigated"),
        (([1, 0, 3], [1, 1, 0]), {}, "mitigated"),
        (([1, 0], [1, 1]), {"failures": "ignore"}, "failures"),
        (([1, 0], [1, 1], [1.0, -1.0]), {}, "weights"),
        (([1, 0], [1, 1]), {"confidence": 0}, "confidence"),
        (([1, 0], [1, 1]), {"failed": [1, 0, 0]}, "failed"),
    ],
)
def test_risk_ratio_refuses_bad_input(args, kwargs, name):
    with pytest.raises(InvalidParameterError) as err:
        risk_ratio(*args, **kwargs)
    assert err.value.parameter == name


def test_risk_ratio_prints_and_converts():
    x, y = pairs(12, 5, 40, 943)
    rr = risk_ratio(x, y)
    text = str(rr)
    assert "risk ratio = 0.3269" in text and "with the law" in text and "without" in text
    d = rr.to_dict()
    assert d["ratio"] == rr.ratio and d["mitigated_value"] == rr.mitigated.value
    assert d["unmitigated_encounters"] == 1000 and "mitigated" not in d
    assert "<table" in rr._repr_html_()
