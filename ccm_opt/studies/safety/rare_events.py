"""Rare-event probabilities in a standard-normal parameter space: plain and adaptive sampling.

An encounter model draws its parameters from independent standard normals u (each mapped by
an inverse CDF, elsewhere); a study supplies a vectorised ``score(u)``, u of shape (n, d),
returning one number per row, and the event (a near mid-air collision, say) is
``score(u) <= 0``. Each evaluation of a row is one encounter flown, so the estimators here
count them (``replays``):

- :func:`monte_carlo`: plain sampling from the model, u ~ N(0, I);
- :func:`importance_sampling`: sampling from a Gaussian proposal N(mean, diag std^2), with
  likelihood-ratio weights computed in logarithms;
- :func:`cross_entropy`: the multilevel cross-entropy method, which finds a Gaussian proposal
  adaptively and then runs importance sampling with it.

Each returns a :class:`RareEventResult` holding an :class:`~.estimators.Estimate`. The same
seed gives the same numbers.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..._validation import positive_array, real_array, real_number, whole_number
from ...errors import InvalidParameterError
from .estimators import Estimate, _confidence, _frame, estimate_probability

__all__ = [
    "RARE_EVENT_STATUSES",
    "RareEventResult",
    "cross_entropy",
    "importance_sampling",
    "monte_carlo",
]

RARE_EVENT_STATUSES = ("ok", "max_levels")
"""A result's ``status``: estimated; or the cross-entropy levels stopped above 0 (``max_levels``
reached), the final estimate then made with the last proposal (unbiased, maybe imprecise)."""


_STD_FLOOR = 1e-6  # a proposal's standard deviation stays a width, never a point


@dataclass(frozen=True)
class RareEventResult:
    """A rare-event probability estimate and how it was found.

    Attributes
    ----------
    estimate : Estimate
        The probability of ``score(u) <= 0``, its interval, sample sizes and relative error.
    method : str
        ``"monte-carlo"``, ``"importance-sampling"`` or ``"cross-entropy"``.
    replays : int
        Rows of u the score was evaluated on, in all (each one an encounter flown): the
        adaptive levels' and the final run's.
    levels : tuple of float
        The cross-entropy levels gamma_1, gamma_2, ... (the last 0 when ``status="ok"``);
        empty for the other methods.
    proposal_mean, proposal_std : tuple of float
        The Gaussian the final samples were drawn from (0 and 1 for plain Monte Carlo).
    status : str
        One of :data:`RARE_EVENT_STATUSES`.
    seed : int
        The seed of the random numbers.
    """

    estimate: Estimate
    method: str
    replays: int
    levels: tuple[float, ...]
    proposal_mean: tuple[float, ...]
    proposal_std: tuple[float, ...]
    status: str
    seed: int

    @property
    def value(self) -> float:
        """The probability estimate (``estimate.value``)."""
        return self.estimate.value

    @property
    def relative_error(self) -> float:
        """The estimate's standard error over its value (``estimate.relative_error``)."""
        return self.estimate.relative_error

    def to_dict(self) -> dict:
        """Flat dictionary: the estimate's fields, then the method's (``levels`` as a count
        and the tuples as they are)."""
        d = self.estimate.to_dict()
        for f in dataclasses.fields(self):
            if f.name != "estimate":
                d[f.name] = getattr(self, f.name)
        return d

    def __str__(self) -> str:
        levels = (
            f", {len(self.levels)} levels ending at {self.levels[-1]:.4g}" if self.levels else ""
        )
        return (
            f"{self.method}: {self.estimate}\n  {self.replays} replays{levels}; "
            f"status {self.status}"
        )

    def _repr_html_(self) -> str:
        return _frame(self.to_dict())


def _score_function(score):
    if not callable(score):
        raise InvalidParameterError(
            "score", score, "must be a callable score(u) -> array of shape (n,)"
        )
    return score


def _evaluate(score, u: np.ndarray) -> np.ndarray:
    """``score(u)`` checked: one finite real number per row of u."""
    out = score(u)
    try:
        values = real_array("score", out, "an array of real numbers")
    except InvalidParameterError:
        raise InvalidParameterError(
            "score", out, "returned something that is not an array of real numbers"
        ) from None
    n = u.shape[0]
    if values.shape != (n,):
        raise InvalidParameterError(
            "score",
            out,
            f"returned shape {values.shape} for u of shape {u.shape}: must return ({n},)",
        )
    bad = ~np.isfinite(values)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InvalidParameterError(
            "score",
            float(values[i]),
            f"returned a non-finite value at u={np.round(u[i], 6).tolist()} (row {i})",
        )
    return values


def _seed(value) -> int:
    return whole_number("seed", value, minimum=0)


def _log_weights(u: np.ndarray, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
    """log(phi(u) / q(u)) for q = N(mean, diag std^2), row by row (the 2 pi terms cancel)."""
    z = (u - mean) / std
    return np.sum(-0.5 * u * u + 0.5 * z * z + np.log(std), axis=1)


def _proposal(mean, std) -> tuple[np.ndarray, np.ndarray]:
    m = real_array("mean", mean)
    if m.ndim != 1 or m.size == 0:
        raise InvalidParameterError("mean", mean, "must be a non-empty 1-D array (one per u)")
    if not np.all(np.isfinite(m)):
        raise InvalidParameterError("mean", mean, "must be finite (not NaN or inf)")
    s = positive_array("std", std)
    if s.ndim == 0:
        s = np.full(m.shape, float(s))
    if s.shape != m.shape:
        raise InvalidParameterError(
            "std", std, f"must be a positive number or one per component of mean ({m.size})"
        )
    return m, s


def _sampled(score, mean, std, n, seed, confidence, *, rng=None, plain=False):
    """Draw n rows from N(mean, diag std^2), score them, weigh them (unless ``plain``)."""
    rng = np.random.default_rng(seed) if rng is None else rng
    u = mean + std * rng.standard_normal((n, mean.size))
    hits = _evaluate(score, u) <= 0.0
    if plain:
        return estimate_probability(hits, confidence=confidence)
    weights = np.exp(_log_weights(u, mean, std))
    return estimate_probability(hits, weights, confidence=confidence)


def _fraction(name: str, value) -> float:
    """A smoothing weight in (0, 1]."""
    x = real_number(name, value)
    if not 0.0 < x <= 1.0:
        raise InvalidParameterError(name, value, "must lie in (0, 1]")
    return x


def _tuple(a: np.ndarray) -> tuple[float, ...]:
    return tuple(float(x) for x in a)


def monte_carlo(
    score, dimension: int, n: int, *, seed: int, confidence: float = 0.95
) -> RareEventResult:
    """The probability of ``score(u) <= 0`` for u ~ N(0, I_d), by plain Monte Carlo.

    Parameters
    ----------
    score : callable
        ``score(u)`` with u of shape (n, d) returns n finite real numbers; the event is
        ``score <= 0``.
    dimension : int
        d, the number of standard normals of an encounter (at least 1).
    n : int
        Number of samples (replays), at least 1.
    seed : int
        Seed of the random numbers (a whole number >= 0).
    confidence : float, default 0.95
        Confidence level, strictly between 0 and 1.

    Returns
    -------
    RareEventResult
        Its estimate the proportion of events with Wilson's interval.

    Raises
    ------
    InvalidParameterError
        For a score that is not callable or returns a wrong shape or a non-finite value
        (naming ``score``), a dimension or n below 1, a bad seed or confidence.

    Notes
    -----
    P = E[1{score(u) <= 0}] estimated by k/n; its relative error sqrt((1 - P) / (n P)) asks
    for about 100 / P samples for 10 %: the reason for the other two estimators.

    Examples
    --------
    >>> res = monte_carlo(lambda u: 1.0 - u[:, 0], 1, 10_000, seed=1)
    >>> est = res.estimate   # P(u > 1) = 0.1587
    >>> est.lower < 0.1587 < est.upper, res.replays
    (True, 10000)
    """
    score = _score_function(score)
    d = whole_number("dimension", dimension)
    n = whole_number("n", n)
    seed = _seed(seed)
    level = _confidence(confidence)
    est = _sampled(score, np.zeros(d), np.ones(d), n, seed, level, plain=True)
    return RareEventResult(
        estimate=est,
        method="monte-carlo",
        replays=n,
        levels=(),
        proposal_mean=(0.0,) * d,
        proposal_std=(1.0,) * d,
        status="ok",
        seed=seed,
    )


def importance_sampling(
    score, mean, std, n: int, *, seed: int, confidence: float = 0.95
) -> RareEventResult:
    """The probability of ``score(u) <= 0`` for u ~ N(0, I_d), sampled from N(mean, diag std^2).

    Parameters
    ----------
    score : callable
        ``score(u)`` with u of shape (n, d) returns n finite real numbers; the event is
        ``score <= 0``.
    mean : array_like, shape (d,)
        The proposal's mean (finite); its length is the dimension d.
    std : float or array_like, shape (d,)
        The proposal's standard deviations (positive, finite).
    n : int
        Number of samples (replays), at least 2.
    seed : int
        Seed of the random numbers (a whole number >= 0).
    confidence : float, default 0.95
        Confidence level, strictly between 0 and 1.

    Returns
    -------
    RareEventResult
        Its estimate the weighted mean of :func:`~.estimators.estimate_probability`.

    Raises
    ------
    InvalidParameterError
        For a bad score (naming ``score``), mean, std, n, seed or confidence.

    Notes
    -----
    With q the proposal's density and phi the standard normal's, the weights are
    w = phi(u) / q(u), computed in logarithms (the normalising constants cancel but for the
    standard deviations):

    .. math:: \\log w = \\sum_j \\left(-\\frac{u_j^2}{2}
              + \\frac{(u_j - m_j)^2}{2 s_j^2} + \\log s_j\\right),

    and P is estimated by mean(w 1{score <= 0}), unbiased for any proposal whose support
    covers the event (every Gaussian does).

    Examples
    --------
    >>> res = importance_sampling(lambda u: 4.0 - u[:, 0], [4.0], 1.0, 4000, seed=2)
    >>> abs(res.value / 3.167e-5 - 1) < 0.05   # P(u > 4) = Phi(-4)
    True
    """
    score = _score_function(score)
    m, s = _proposal(mean, std)
    n = whole_number("n", n, minimum=2)
    seed = _seed(seed)
    level = _confidence(confidence)
    est = _sampled(score, m, s, n, seed, level)
    return RareEventResult(
        estimate=est,
        method="importance-sampling",
        replays=n,
        levels=(),
        proposal_mean=_tuple(m),
        proposal_std=_tuple(s),
        status="ok",
        seed=seed,
    )


def cross_entropy(
    score,
    dimension: int,
    *,
    seed: int,
    samples_per_level: int = 2000,
    elite_fraction: float = 0.1,
    max_levels: int = 20,
    final_samples: int = 10_000,
    mean_smoothing: float = 1.0,
    std_smoothing: float = 0.5,
    confidence: float = 0.95,
) -> RareEventResult:
    """The probability of ``score(u) <= 0`` for u ~ N(0, I_d) by the cross-entropy method.

    The multilevel cross-entropy method (Rubinstein and Kroese; De Boer, Kroese, Mannor and
    Rubinstein's tutorial, 2005) moves a Gaussian proposal towards the event level by level,
    then estimates the probability by importance sampling with the proposal found.

    Parameters
    ----------
    score : callable
        ``score(u)`` with u of shape (n, d) returns n finite real numbers; the event is
        ``score <= 0``.
    dimension : int
        d, the number of standard normals of an encounter (at least 1).
    seed : int
        Seed of the random numbers (a whole number >= 0).
    samples_per_level : int, default 2000
        N, the samples drawn at each adaptive level.
    elite_fraction : float, default 0.1
        rho, the fraction of each level's samples kept as elite (0 < rho < 1, with at least
        two elite samples: rho N >= 2).
    max_levels : int, default 20
        The most adaptive levels run (at least 1).
    final_samples : int, default 10000
        The samples of the final importance-sampling run (at least 2).
    mean_smoothing : float, default 1.0
        alpha in (0, 1]: the weight of a level's mean against the previous proposal's (1:
        the level's mean is taken whole).
    std_smoothing : float, default 0.5
        beta in (0, 1]: the weight of a level's standard deviations against the previous
        proposal's (see the Notes for why they are smoothed).
    confidence : float, default 0.95
        Confidence level, strictly between 0 and 1.

    Returns
    -------
    RareEventResult
        The estimate, the replays (``levels * N + final_samples``), the levels gamma_k, the
        proposal found and the status (``"max_levels"`` when the last level was above 0).

    Raises
    ------
    InvalidParameterError
        For a bad score (naming ``score``), dimension, seed, sample sizes, elite fraction,
        level count, smoothings or confidence.

    Notes
    -----
    Start from the model, m_0 = 0, s_0 = 1. At level k, draw N samples u_i from
    q_{k-1} = N(m_{k-1}, diag s_{k-1}^2), score them and take the level

    .. math:: \\gamma_k = \\max\\left(0,\\ \\text{the } \\rho\\text{-quantile of }
              \\operatorname{score}(u_i)\\right):

    the elite E_k = {i : score(u_i) <= gamma_k} is the rarest rho N samples, or the event
    itself once gamma_k = 0. The proposal nearest (in Kullback-Leibler divergence) to the
    model conditioned on score <= gamma_k, among Gaussians with diagonal covariance, has the
    likelihood-ratio-weighted moments of the elite, w_i = phi(u_i) / q_{k-1}(u_i)
    (computed in logarithms and scaled by their largest, which cancels):

    .. math:: \\tilde m = \\frac{\\sum_{E_k} w_i u_i}{\\sum_{E_k} w_i}, \\qquad
              \\tilde s^2 = \\frac{\\sum_{E_k} w_i (u_i - \\tilde m)^2}{\\sum_{E_k} w_i},

    smoothed as m_k = alpha m~ + (1 - alpha) m_{k-1}, s_k = beta s~ + (1 - beta) s_{k-1}
    (none goes below 1e-6, which only weights concentrated on one elite sample could reach).

    Why the standard deviations are smoothed: when the proposal is narrower than the model
    conditioned on the level (as it is after a few levels towards a far event), the weights
    grow towards the tail the proposal seldom reaches, so the weighted spread of the elite
    samples drawn underestimates the conditional's; taken whole, the underestimate compounds
    from level to level, the proposal collapses before the levels reach 0 and the levels
    stall. Keeping part of the previous spread (beta = 0.5) stops the compounding; the mean
    needs no such care and takes its full step (alpha = 1) by default.
    The levels stop at the first gamma_k = 0 (status ``"ok"``) or after ``max_levels``
    (``"max_levels"``). The final run draws ``final_samples`` new samples from the last
    proposal and estimates P = mean(w 1{score <= 0}) (:func:`importance_sampling`): with
    samples independent of those that chose the proposal it is unbiased, and its interval
    is the normal one of :func:`~.estimators.estimate_probability`.

    Examples
    --------
    >>> res = cross_entropy(lambda u: 4.5 - u[:, 0], 1, seed=3, final_samples=4000)
    >>> abs(res.value / 3.398e-6 - 1) < 0.1, res.levels[-1], res.status   # P = Phi(-4.5)
    (True, 0.0, 'ok')
    """
    score = _score_function(score)
    d = whole_number("dimension", dimension)
    seed = _seed(seed)
    n_level = whole_number("samples_per_level", samples_per_level, minimum=2)
    rho = real_number("elite_fraction", elite_fraction)
    if not 0.0 < rho < 1.0:
        raise InvalidParameterError(
            "elite_fraction", elite_fraction, "must lie strictly between 0 and 1"
        )
    n_elite = math.ceil(rho * n_level)
    if n_elite < 2:
        raise InvalidParameterError(
            "elite_fraction",
            elite_fraction,
            f"keeps {n_elite} of samples_per_level={n_level}: at least 2 elite samples needed",
        )
    levels_max = whole_number("max_levels", max_levels)
    n_final = whole_number("final_samples", final_samples, minimum=2)
    alpha = _fraction("mean_smoothing", mean_smoothing)
    beta = _fraction("std_smoothing", std_smoothing)
    level = _confidence(confidence)

    rng = np.random.default_rng(seed)
    mean, std = np.zeros(d), np.ones(d)
    levels: list[float] = []
    status = "max_levels"
    for _ in range(levels_max):
        u = mean + std * rng.standard_normal((n_level, d))
        values = _evaluate(score, u)
        # the rho-quantile as an order statistic: the n_elite-th smallest score
        gamma = max(0.0, float(np.partition(values, n_elite - 1)[n_elite - 1]))
        levels.append(gamma)
        elite = values <= gamma
        log_w = _log_weights(u[elite], mean, std)
        w = np.exp(log_w - np.max(log_w))
        ue = u[elite]
        new_mean = w @ ue / np.sum(w)
        new_std = np.sqrt(w @ (ue - new_mean) ** 2 / np.sum(w))
        mean = alpha * new_mean + (1.0 - alpha) * mean
        std = np.maximum(beta * new_std + (1.0 - beta) * std, _STD_FLOOR)
        if gamma == 0.0:
            status = "ok"
            break
    est = _sampled(score, mean, std, n_final, seed, level, rng=rng)
    return RareEventResult(
        estimate=est,
        method="cross-entropy",
        replays=len(levels) * n_level + n_final,
        levels=tuple(levels),
        proposal_mean=_tuple(mean),
        proposal_std=_tuple(std),
        status=status,
        seed=seed,
    )
