"""Rare-event estimators against closed forms, against plain Monte Carlo, and on bad input."""

import math

import numpy as np
import pytest
from scipy import stats

from ccm_opt.errors import InvalidParameterError
from ccm_opt.studies.safety.estimators import Estimate
from ccm_opt.studies.safety.rare_events import (
    RareEventResult,
    cross_entropy,
    importance_sampling,
    monte_carlo,
)

HMD_NMAC = 500 * 0.3048  # m, the near mid-air collision's horizontal miss distance
VMD_NMAC = 100 * 0.3048  # m, and its vertical one


def inside(mu, sigma, half_width):
    """P(|X| < half_width) for X ~ N(mu, sigma): the closed form, from both tails."""
    return stats.norm.sf((-half_width - mu) / sigma) - stats.norm.sf((half_width - mu) / sigma)


class Counted:
    """A score that counts the rows it is evaluated on (the replays flown)."""

    def __init__(self, score):
        self.score, self.rows = score, 0

    def __call__(self, u):
        self.rows += u.shape[0]
        return self.score(u)


def straight_line_hmd(mu, sigma):
    """A straight-line encounter whose miss distance is HMD = mu + sigma u: NMAC if < 500 ft."""
    return lambda u: np.abs(mu + sigma * u[:, 0]) - HMD_NMAC


def straight_line_hmd_vmd(mu_h, sigma_h, mu_v, sigma_v):
    """NMAC = |HMD| < 500 ft and |VMD| < 100 ft, each miss distance Gaussian in its own u."""

    def score(u):
        horizontal = np.abs(mu_h + sigma_h * u[:, 0]) / HMD_NMAC - 1
        vertical = np.abs(mu_v + sigma_v * u[:, 1]) / VMD_NMAC - 1
        return np.maximum(horizontal, vertical)

    return score


# --- (a) closed forms ---------------------------------------------------------------------


def test_cross_entropy_one_in_a_million_nmac_from_a_gaussian_miss_distance():
    mu, sigma = 4850.0, 1000.0
    exact = inside(mu, sigma, HMD_NMAC)
    assert 5e-7 < exact < 2e-6
    score = Counted(straight_line_hmd(mu, sigma))
    res = cross_entropy(score, 1, seed=1)
    assert res.status == "ok" and res.levels[-1] == 0.0
    assert score.rows == res.replays <= 100_000
    assert abs(res.value / exact - 1) < 0.2
    assert res.relative_error < 0.2
    assert res.estimate.lower <= exact <= res.estimate.upper
    # the proposal sits on the NMAC interval of u: (-152.4 - mu)/sigma .. (152.4 - mu)/sigma
    assert (-HMD_NMAC - mu) / sigma < res.proposal_mean[0] < (HMD_NMAC - mu) / sigma


def test_cross_entropy_nmac_with_horizontal_and_vertical_miss_distances():
    mu_h, sigma_h, mu_v, sigma_v = 1100.0, 300.0, 320.0, 100.0
    exact = inside(mu_h, sigma_h, HMD_NMAC) * inside(mu_v, sigma_v, VMD_NMAC)
    assert 5e-7 < exact < 2e-6
    score = Counted(straight_line_hmd_vmd(mu_h, sigma_h, mu_v, sigma_v))
    res = cross_entropy(score, 2, seed=2)
    assert res.status == "ok"
    assert score.rows == res.replays <= 100_000
    assert abs(res.value / exact - 1) < 0.2
    assert res.relative_error < 0.2
    assert res.estimate.lower <= exact <= res.estimate.upper


def test_cross_entropy_on_a_linear_limit_state_in_five_dimensions():
    # score = beta - a . u with |a| = 1: P = Phi(-beta), whatever the other directions
    a = np.array([0.6, 0.0, 0.8, 0.0, 0.0])
    beta = 5.0
    res = cross_entropy(lambda u: beta - u @ a, 5, seed=4)
    exact = stats.norm.sf(beta)
    assert abs(res.value / exact - 1) < 0.2
    assert res.estimate.lower <= exact <= res.estimate.upper
    # the proposal's mean points along a, about beta away (the design point)
    mean = np.array(res.proposal_mean)
    assert np.dot(mean, a) / np.linalg.norm(mean) > 0.99
    assert 0.9 * beta < np.linalg.norm(mean) < 1.2 * beta


def test_importance_sampling_at_the_design_point_of_a_half_space():
    beta = 4.0
    res = importance_sampling(lambda u: beta - u[:, 0], [beta, 0.0], 1.0, 5000, seed=3)
    exact = stats.norm.sf(beta)
    assert res.estimate.lower <= exact <= res.estimate.upper
    assert res.relative_error < 0.05
    assert res.replays == 5000 and res.proposal_std == (1.0, 1.0)
    assert res.estimate.method == "normal"


def test_importance_sampling_weights_are_the_density_ratio():
    # with the proposal equal to the model the weights are all 1: the same mean as plain
    # sampling on the same numbers
    score = straight_line_hmd(1500.0, 600.0)
    weighted = importance_sampling(score, [0.0], [1.0], 4000, seed=8)
    plain = monte_carlo(score, 1, 4000, seed=8)
    assert weighted.value == pytest.approx(plain.value, rel=1e-12)
    assert weighted.estimate.effective_sample_size == pytest.approx(4000, rel=1e-12)


# --- (b) against plain Monte Carlo where both fit -------------------------------------------


def test_cross_entropy_and_monte_carlo_agree_near_one_percent():
    mu, sigma = 1500.0, 600.0
    exact = inside(mu, sigma, HMD_NMAC)
    assert 5e-3 < exact < 2e-2
    score = straight_line_hmd(mu, sigma)
    mc = monte_carlo(score, 1, 40_000, seed=5)
    ce = cross_entropy(score, 1, seed=5, samples_per_level=1000, final_samples=4000)
    assert mc.estimate.lower <= ce.value <= mc.estimate.upper
    assert ce.estimate.lower <= mc.value <= ce.estimate.upper
    assert mc.estimate.lower <= exact <= mc.estimate.upper
    assert ce.estimate.lower <= exact <= ce.estimate.upper
    assert mc.method == "monte-carlo" and mc.estimate.method == "wilson"


def test_cross_entropy_is_unbiased_over_seeds():
    mu, sigma = 1500.0, 600.0
    exact = inside(mu, sigma, HMD_NMAC)
    score = straight_line_hmd(mu, sigma)
    values = np.array(
        [
            cross_entropy(score, 1, seed=s, samples_per_level=500, final_samples=1000).value
            for s in range(30)
        ]
    )
    standard_error = values.std(ddof=1) / math.sqrt(values.size)
    # three standard errors of the mean: a test at about the 0.3 % level, not a coin flip
    assert abs(values.mean() - exact) <= 3 * standard_error
    assert standard_error < 0.05 * exact


def test_monte_carlo_is_wilson_on_the_counted_events():
    res = monte_carlo(lambda u: 1.0 - u[:, 0], 1, 2000, seed=9)
    u = np.random.default_rng(9).standard_normal((2000, 1))
    assert res.estimate.events == int(np.sum(u[:, 0] >= 1.0))
    assert res.value == res.estimate.events / 2000


# --- seeds, statuses, printing -------------------------------------------------------------


@pytest.mark.parametrize("method", ["monte_carlo", "importance_sampling", "cross_entropy"])
def test_same_seed_same_numbers(method):
    score = straight_line_hmd(1500.0, 600.0)
    run = {
        "monte_carlo": lambda s: monte_carlo(score, 1, 3000, seed=s),
        "importance_sampling": lambda s: importance_sampling(score, [-2.5], 0.5, 3000, seed=s),
        "cross_entropy": lambda s: cross_entropy(
            score, 1, seed=s, samples_per_level=500, final_samples=1000
        ),
    }[method]
    first, again, other = run(12), run(12), run(13)
    assert first == again
    assert first.value != other.value


def test_levels_that_stop_above_zero_are_reported():
    score = straight_line_hmd(4850.0, 1000.0)
    res = cross_entropy(score, 1, seed=1, max_levels=1, samples_per_level=500)
    assert res.status == "max_levels" and len(res.levels) == 1 and res.levels[0] > 0
    assert res.replays == 500 + 10_000


def test_levels_decrease_to_zero():
    res = cross_entropy(straight_line_hmd(4850.0, 1000.0), 1, seed=1)
    assert all(b <= a for a, b in zip(res.levels, res.levels[1:], strict=False))
    assert res.levels[-1] == 0.0 and res.levels[0] > 0.0


def test_result_prints_and_converts():
    res = cross_entropy(straight_line_hmd(4850.0, 1000.0), 1, seed=1)
    assert isinstance(res, RareEventResult) and isinstance(res.estimate, Estimate)
    text = str(res)
    assert text.startswith("cross-entropy: P = ") and "replays" in text and "levels" in text
    d = res.to_dict()
    assert d["value"] == res.value and d["replays"] == res.replays
    assert d["levels"] == res.levels and d["method"] == "cross-entropy"
    assert "<table" in res._repr_html_()


# --- (c) bad input --------------------------------------------------------------------------


def line(u):
    return 3.0 - u[:, 0]


@pytest.mark.parametrize(
    ("call", "name", "why"),
    [
        (lambda: cross_entropy("score", 1, seed=0), "score", "callable"),
        (lambda: monte_carlo(lambda u: u, 2, 10, seed=0), "score", r"shape \(10, 2\)"),
        (lambda: monte_carlo(lambda u: u[:5, 0], 1, 10, seed=0), "score", r"shape \(5,\)"),
        (lambda: monte_carlo(lambda u: 1.0, 1, 10, seed=0), "score", "shape"),
        (
            lambda: monte_carlo(lambda u: np.full(len(u), np.inf), 1, 4, seed=0),
            "score",
            "non-finite",
        ),
        (lambda: monte_carlo(lambda u: ["a"] * len(u), 1, 3, seed=0), "score", "real numbers"),
        (lambda: monte_carlo(line, 0, 10, seed=0), "dimension", ">= 1"),
        (lambda: monte_carlo(line, 1.5, 10, seed=0), "dimension", "whole"),
        (lambda: monte_carlo(line, 1, 0, seed=0), "n", ">= 1"),
        (lambda: monte_carlo(line, 1, 10, seed=-1), "seed", ">= 0"),
        (lambda: monte_carlo(line, 1, 10, seed=0, confidence=1.0), "confidence", "between"),
        (lambda: importance_sampling(line, [[0.0]], 1.0, 10, seed=0), "mean", "1-D"),
        (lambda: importance_sampling(line, [np.nan], 1.0, 10, seed=0), "mean", "finite"),
        (lambda: importance_sampling(line, [0.0], -1.0, 10, seed=0), "std", "positive"),
        (lambda: importance_sampling(line, [0.0, 0.0], [1.0] * 3, 10, seed=0), "std", "one"),
        (lambda: importance_sampling(line, [0.0], 1.0, 1, seed=0), "n", ">= 2"),
        (lambda: cross_entropy(line, 0, seed=0), "dimension", ">= 1"),
        (lambda: cross_entropy(line, 1, seed=0, elite_fraction=0.0), "elite_fraction", ""),
        (lambda: cross_entropy(line, 1, seed=0, elite_fraction=1.0), "elite_fraction", ""),
        (
            lambda: cross_entropy(line, 1, seed=0, elite_fraction=1e-4),
            "elite_fraction",
            "at least 2",
        ),
        (lambda: cross_entropy(line, 1, seed=0, samples_per_level=1), "samples_per_level", ""),
        (lambda: cross_entropy(line, 1, seed=0, max_levels=0), "max_levels", ""),
        (lambda: cross_entropy(line, 1, seed=0, final_samples=1), "final_samples", ""),
        (lambda: cross_entropy(line, 1, seed=0, std_smoothing=0.0), "std_smoothing", ""),
        (lambda: cross_entropy(line, 1, seed=0, mean_smoothing=1.5), "mean_smoothing", ""),
        (lambda: cross_entropy(line, 1, seed=1.0), "seed", ""),
        (lambda: cross_entropy(line, 1, seed=0, confidence=0.0), "confidence", ""),
    ],
)
def test_bad_input_is_refused_by_name(call, name, why):
    with pytest.raises(InvalidParameterError, match=why or None) as err:
        call()
    assert err.value.parameter == name


def test_bad_parameters_are_refused_before_the_score_is_called():
    score = Counted(line)
    with pytest.raises(InvalidParameterError):
        cross_entropy(score, 1, seed=0, elite_fraction=2.0)
    with pytest.raises(InvalidParameterError):
        importance_sampling(score, [0.0], 1.0, 10, seed=0, confidence=2.0)
    assert score.rows == 0


def test_a_non_finite_score_names_the_row():
    def score(u):
        out = 1.0 - u[:, 0]
        out[3] = np.nan
        return out

    with pytest.raises(InvalidParameterError, match=r"row 3") as err:
        monte_carlo(score, 1, 10, seed=0)
    assert err.value.parameter == "score"
