"""Probabilities with their confidence: proportions, importance-sampling means, risk ratios.

A safety assessment flies many encounters and counts the bad outcomes (a near mid-air
collision, a loss of well-clear). This module turns those counts into probability estimates
with confidence intervals:

- :func:`proportion_interval`: the Wilson score and the exact Clopper-Pearson intervals of a
  binomial proportion;
- :func:`estimate_probability`: a probability from per-encounter event indicators, plain or
  weighted by importance-sampling likelihood ratios, with the encounters that failed to fly
  counted as events or set apart (never silently dropped), as an :class:`Estimate`;
- :func:`risk_ratio`: the risk ratio of a law, P(event | equipped) / P(event | unequipped),
  on paired encounters (each one flown with and without the law), with a delta-method
  interval that uses the covariance of the pair, as a :class:`RiskRatio`.

Everything is numpy and scipy: no solver, no replay.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from ..._validation import check_choice, positive_array, real_number, whole_number
from ...errors import InvalidParameterError

__all__ = [
    "FAILURE_POLICIES",
    "PROPORTION_METHODS",
    "RISK_RATIO_STATUSES",
    "Estimate",
    "RiskRatio",
    "estimate_probability",
    "proportion_interval",
    "risk_ratio",
]

PROPORTION_METHODS = ("wilson", "clopper-pearson")
"""The intervals of an unweighted proportion: Wilson's score interval, Clopper-Pearson's exact."""

FAILURE_POLICIES = ("event", "exclude")
"""What a failed flight is: an event (the conservative reading) or set apart from the count."""

RISK_RATIO_STATUSES = ("ok", "no_mitigated_events", "no_unmitigated_events")
"""A risk ratio's ``status``: estimated; no event with the law (ratio 0); none without (nan)."""

_WEIGHTED_METHOD = "normal"


def _confidence(value) -> float:
    """The confidence level, a real number strictly between 0 and 1."""
    level = real_number("confidence", value)
    if not 0.0 < level < 1.0:
        raise InvalidParameterError("confidence", value, "must lie strictly between 0 and 1")
    return level


def _z(confidence: float) -> float:
    """The two-sided standard-normal quantile z = Phi^-1(1 - alpha/2), alpha = 1 - confidence."""
    return float(stats.norm.ppf(0.5 + confidence / 2.0))


def _mask(name: str, value, size: int | None = None) -> np.ndarray:
    """``value`` as a 1-D boolean array: bools, or numbers that are all 0 or 1.

    ``size`` (when given) is the length it must have, that of the indicators it goes with.
    """
    if value is None:
        raise InvalidParameterError(name, value, "must be an array of booleans, not None")
    arr = np.asarray(value)
    if arr.dtype.kind == "b":
        flags = arr
    elif arr.dtype.kind in "iuf":
        if not np.all((arr == 0) | (arr == 1)):
            bad = arr[~((arr == 0) | (arr == 1))].flat[0].item()
            raise InvalidParameterError(name, bad, "must be a boolean (or 0 or 1)")
        flags = arr == 1
    else:
        raise InvalidParameterError(name, value, "must be an array of booleans")
    if flags.ndim != 1 or flags.size == 0:
        raise InvalidParameterError(
            name, value, f"must be a non-empty 1-D array (its shape is {flags.shape})"
        )
    if size is not None and flags.size != size:
        raise InvalidParameterError(
            name, value, f"must have one entry per encounter ({size}), not {flags.size}"
        )
    return flags


def _weights(value, size: int) -> np.ndarray:
    """Importance-sampling weights: 1-D, one per encounter, finite, >= 0, not all zero."""
    w = positive_array("weights", value, allow_zero=True)
    if w.ndim != 1 or w.size != size:
        raise InvalidParameterError(
            "weights", value, f"must be a 1-D array of one weight per encounter ({size})"
        )
    if not np.any(w > 0):
        raise InvalidParameterError("weights", value, "must not all be zero")
    return w


def _kish(w: np.ndarray) -> float:
    """Kish's effective sample size (sum w)^2 / sum w^2 (scaled first, so it cannot overflow)."""
    scaled = w / np.max(w)
    return float(np.sum(scaled) ** 2 / np.sum(scaled**2))


def _frame(data: dict) -> str:
    """A two-column HTML table (field, value) of a result's dictionary."""
    shown = pd.DataFrame({"value": [str(v) for v in data.values()]}, index=list(data))
    return shown.to_html()


def proportion_interval(
    events, trials, confidence: float = 0.95, method: str = "wilson"
) -> tuple[float, float]:
    """A confidence interval of a binomial proportion: k events in n independent trials.

    Parameters
    ----------
    events : int
        Number of events k, ``0 <= k <= n``.
    trials : int
        Number of trials n, at least 1.
    confidence : float, default 0.95
        Confidence level 1 - alpha, strictly between 0 and 1.
    method : {"wilson", "clopper-pearson"}, default "wilson"
        Wilson's score interval, or Clopper-Pearson's exact interval.

    Returns
    -------
    tuple of float
        ``(lower, upper)``, within [0, 1]; ``lower = 0`` at k = 0 and ``upper = 1`` at k = n
        for both methods.

    Raises
    ------
    InvalidParameterError
        For events or trials that are not whole numbers, ``events > trials``, ``trials < 1``,
        a confidence outside (0, 1), or an unknown method.

    Notes
    -----
    With p = k/n and z = Phi^-1(1 - alpha/2), Wilson's interval is the set of proportions
    pi whose score test does not reject, |p - pi| <= z sqrt(pi (1 - pi) / n), solved for pi:

    .. math:: \\frac{p + z^2/(2n)}{1 + z^2/n} \\pm
              \\frac{z}{1 + z^2/n}\\sqrt{\\frac{p(1-p)}{n} + \\frac{z^2}{4n^2}}.

    Its coverage is close to 1 - alpha on average over pi, sometimes a little below.
    Clopper-Pearson's interval inverts the two one-sided binomial tests exactly; through the
    link between the binomial tail and the beta distribution its ends are beta quantiles,

    .. math:: L = B^{-1}(\\alpha/2;\\ k, n-k+1), \\qquad U = B^{-1}(1-\\alpha/2;\\ k+1, n-k),

    with L = 0 at k = 0 and U = 1 at k = n, so that at k = 0, U = 1 - (alpha/2)^(1/n). Its
    coverage is at least 1 - alpha for every pi (it is conservative).

    Examples
    --------
    >>> lo, hi = proportion_interval(0, 100, method="clopper-pearson")
    >>> lo, round(hi, 5), round(1 - 0.025 ** (1 / 100), 5)
    (0.0, 0.03622, 0.03622)
    >>> [round(x, 4) for x in proportion_interval(5, 100)]
    [0.0215, 0.1118]
    """
    n = whole_number("trials", trials, minimum=1)
    k = whole_number("events", events, minimum=0)
    if k > n:
        raise InvalidParameterError("events", events, f"must not exceed trials={n}")
    level = _confidence(confidence)
    check_choice("method", method, PROPORTION_METHODS)
    alpha = 1.0 - level
    if method == "clopper-pearson":
        lower = 0.0 if k == 0 else float(stats.beta.ppf(alpha / 2.0, k, n - k + 1))
        upper = 1.0 if k == n else float(stats.beta.ppf(1.0 - alpha / 2.0, k + 1, n - k))
        return lower, upper
    z = _z(level)
    p = k / n
    shrink = 1.0 + z * z / n
    center = (p + z * z / (2.0 * n)) / shrink
    half = z / shrink * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    lower = 0.0 if k == 0 else max(0.0, center - half)
    upper = 1.0 if k == n else min(1.0, center + half)
    return lower, upper


@dataclass(frozen=True)
class Estimate:
    """A probability estimate with its confidence interval.

    Attributes
    ----------
    value : float
        The estimate of the probability.
    lower, upper : float
        The confidence interval's ends, within [0, 1].
    confidence : float
        The interval's confidence level 1 - alpha.
    method : str
        ``"wilson"`` or ``"clopper-pearson"`` (a plain proportion), or ``"normal"`` (an
        importance-sampling mean with a normal interval).
    encounters : int
        n, the encounters the estimate counts (those set apart as failed excluded).
    effective_sample_size : float
        Kish's (sum w)^2 / sum w^2 over the counted encounters; n when unweighted. It says
        how far the proposal is from the model, not how good a rare-event estimate is (a
        proposal fitted to the event weighs the samples outside it unevenly): that is the
        relative error's measure.
    relative_error : float
        Standard error / value: inf when the value is 0.
    failed : int
        Encounters that failed to fly: counted as events (``failures="event"``) or left out of
        the count (``failures="exclude"``).
    events : int
        Counted encounters with the event (failed flights among them under ``"event"``).
    standard_error : float
        The estimate's standard error (its square the variance estimate of the Notes of
        :func:`estimate_probability`).
    failures : str
        What the failed flights were: ``"event"`` or ``"exclude"``.
    """

    value: float
    lower: float
    upper: float
    confidence: float
    method: str
    encounters: int
    effective_sample_size: float
    relative_error: float
    failed: int
    events: int
    standard_error: float
    failures: str

    def to_dict(self) -> dict:
        """The fields as a flat dictionary, in their declared order."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __str__(self) -> str:
        how = "as events" if self.failures == "event" else "excluded"
        failed = f", {self.failed} failed flights {how}" if self.failed else ""
        return (
            f"P = {self.value:.4g}, {self.confidence:.0%} interval "
            f"[{self.lower:.4g}, {self.upper:.4g}] ({self.method}; {self.events} events in "
            f"{self.encounters} encounters, effective sample size "
            f"{self.effective_sample_size:.4g}, relative error {self.relative_error:.3g}"
            f"{failed})"
        )

    def _repr_html_(self) -> str:
        return _frame(self.to_dict())


def _counted(indicator, weights, failed, failures, name: str = "indicator"):
    """The checked indicators, weights (or None) and failed mask, and the counted subset.

    Returns ``(events, weights, keep, failed_count)`` with the failed flights made events
    (``"event"``) or left out by ``keep`` (``"exclude"``).
    """
    events = _mask(name, indicator)
    n = events.size
    w = None if weights is None else _weights(weights, n)
    check_choice("failures", failures, FAILURE_POLICIES)
    fail = np.zeros(n, dtype=bool) if failed is None else _mask("failed", failed, n)
    keep = np.ones(n, dtype=bool)
    if failures == "event":
        events = events | fail
    else:
        keep = ~fail
        if not keep.any():
            raise InvalidParameterError(
                "failed", failed, "leaves no encounter to count with failures='exclude'"
            )
        if w is not None and not np.any(w[keep] > 0):
            raise InvalidParameterError(
                "weights", weights, "must not all be zero on the encounters that flew"
            )
    return events, w, keep, int(fail.sum())


def _method(method, weighted: bool) -> str:
    if weighted:
        if method is None:
            return _WEIGHTED_METHOD
        return check_choice("method", method, (_WEIGHTED_METHOD,))
    if method is None:
        return "wilson"
    return check_choice("method", method, PROPORTION_METHODS)


def estimate_probability(
    indicator,
    weights=None,
    *,
    failed=None,
    failures: str = "event",
    confidence: float = 0.95,
    method: str | None = None,
) -> Estimate:
    """The probability of an event from per-encounter indicators, with a confidence interval.

    Parameters
    ----------
    indicator : array_like of bool, shape (n,)
        I_i: whether encounter i had the event (0 and 1 are read as False and True).
    weights : array_like of float, shape (n,), optional
        Importance-sampling likelihood ratios w_i = p(x_i) / q(x_i) of the encounters drawn
        from a proposal q instead of the model p (mean 1 under q); finite, non-negative, not
        all zero. None: the encounters are drawn from the model itself.
    failed : array_like of bool, shape (n,), optional
        The encounters that failed to fly (a solver or a replay that did not finish).
    failures : {"event", "exclude"}, default "event"
        A failed flight is an event (conservative: it may have been one), or is left out of
        the numerator and of the denominator. Either way :attr:`Estimate.failed` counts them.
    confidence : float, default 0.95
        Confidence level, strictly between 0 and 1.
    method : str, optional
        Unweighted: ``"wilson"`` (default) or ``"clopper-pearson"``
        (:func:`proportion_interval`). Weighted: ``"normal"`` (the only one, the default).

    Returns
    -------
    Estimate
        The value, its interval, n, the effective sample size, the relative error, the
        failed flights.

    Raises
    ------
    InvalidParameterError
        For indicators that are not booleans, weights that are negative, non-finite, all zero
        or not one per encounter (naming ``weights``), a bad ``failed`` mask, an unknown
        ``failures`` or ``method``, or a confidence outside (0, 1).

    Notes
    -----
    Unweighted, the estimate is the proportion p = k/n of the counted encounters with the
    event, its standard error sqrt(p (1 - p) / n), its interval Wilson's or
    Clopper-Pearson's (:func:`proportion_interval`).

    Weighted, the estimate is the importance-sampling mean

    .. math:: \\hat P = \\frac{1}{n} \\sum_i w_i I_i,

    unbiased since E_q[w I] = E_p[I] = P (the self-normalised form sum w I / sum w would be
    biased for finite n). Its summands w_i I_i are not Bernoulli variables, so no binomial
    interval applies; they are independent and identically distributed, and the central
    limit theorem makes the mean normal for large n, with the variance estimated from their
    sample variance (divisor n - 1):

    .. math:: s^2 = \\frac{1}{n-1} \\sum_i (w_i I_i - \\hat P)^2, \\qquad
              \\hat P \\pm z \\frac{s}{\\sqrt n}, \\quad z = \\Phi^{-1}(1 - \\alpha/2).

    The ends are clipped to [0, 1] (a probability lies there; the clipping removes only
    impossible values, so the coverage is not reduced). With no event the sample variance is
    0 and the interval collapses to [0, 0]: the relative error (inf) says the run saw
    nothing, and a better proposal or more encounters are needed. The effective sample size
    is Kish's (sum w)^2 / sum w^2, n for equal weights.

    With ``failures="exclude"`` the estimate is that of the encounters that flew: it is the
    model's probability if failing to fly is independent of the event, which the conservative
    default does not assume.

    Examples
    --------
    >>> est = estimate_probability([True, False, False, False] * 25)
    >>> round(est.value, 3), est.encounters, est.method
    (0.25, 100, 'wilson')
    >>> est = estimate_probability([1, 0, 0, 0], failed=[0, 1, 0, 0], failures="exclude")
    >>> round(est.value, 4), est.encounters, est.failed
    (0.3333, 3, 1)
    >>> est = estimate_probability([1, 0, 1, 0], weights=[0.1, 2.0, 0.3, 1.6])
    >>> round(est.value, 3), est.method
    (0.1, 'normal')
    """
    events, w, keep, n_failed = _counted(indicator, weights, failed, failures)
    level = _confidence(confidence)
    chosen = _method(method, w is not None)
    hits = events[keep]
    n = int(hits.size)
    k = int(hits.sum())
    if w is None:
        value = k / n
        se = math.sqrt(value * (1.0 - value) / n)
        lower, upper = proportion_interval(k, n, level, chosen)
        ess = float(n)
    else:
        wk = w[keep]
        terms = np.where(hits, wk, 0.0)
        value = float(np.mean(terms))
        se = float(np.std(terms, ddof=1) / math.sqrt(n)) if n > 1 else math.inf
        half = _z(level) * se
        lower, upper = max(0.0, value - half), min(1.0, value + half)
        ess = _kish(wk)
    rel = se / value if value > 0 else math.inf
    return Estimate(
        value=float(value),
        lower=float(lower),
        upper=float(upper),
        confidence=level,
        method=chosen,
        encounters=n,
        effective_sample_size=ess,
        relative_error=float(rel),
        failed=n_failed,
        events=k,
        standard_error=float(se),
        failures=failures,
    )


@dataclass(frozen=True)
class RiskRatio:
    """A law's risk ratio P(event | equipped) / P(event | unequipped), on paired encounters.

    Attributes
    ----------
    ratio : float
        The estimate P_1 / P_0: 0 when no equipped flight had the event, nan when no unequipped
        flight had it (see ``status``).
    lower, upper : float
        The confidence interval's ends (nan where undefined).
    confidence : float
        The interval's confidence level.
    mitigated : Estimate
        P_1, the probability with the law (its own interval).
    unmitigated : Estimate
        P_0, the probability without it.
    encounters : int
        n, the pairs counted.
    log_standard_error : float
        The delta method's standard error of log(ratio) (nan where undefined).
    method : str
        How the interval was made: ``"delta-log"`` (the Notes of :func:`risk_ratio`),
        ``"bonferroni-clopper-pearson"`` (no equipped event, unweighted) or ``"none"``.
    status : str
        One of :data:`RISK_RATIO_STATUSES`.
    reason : str
        What the status means for this estimate, in words ("" when ``"ok"``).
    """

    ratio: float
    lower: float
    upper: float
    confidence: float
    mitigated: Estimate
    unmitigated: Estimate
    encounters: int
    log_standard_error: float
    method: str
    status: str
    reason: str

    def to_dict(self) -> dict:
        """Flat dictionary: the ratio's fields, then each estimate's as ``mitigated_*`` and
        ``unmitigated_*``."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for side in ("mitigated", "unmitigated"):
            est = d.pop(side)
            d.update({f"{side}_{k}": v for k, v in est.to_dict().items()})
        return d

    def __str__(self) -> str:
        head = (
            f"risk ratio = {self.ratio:.4g}, {self.confidence:.0%} interval "
            f"[{self.lower:.4g}, {self.upper:.4g}] ({self.method}; {self.encounters} paired "
            f"encounters; {self.status})"
        )
        why = f"\n  {self.reason}" if self.reason else ""
        return (
            f"{head}{why}\n  with the law:    {self.mitigated}"
            f"\n  without the law: {self.unmitigated}"
        )

    def _repr_html_(self) -> str:
        return _frame(self.to_dict())


def risk_ratio(
    mitigated,
    unmitigated,
    weights=None,
    *,
    failed=None,
    failures: str = "event",
    confidence: float = 0.95,
) -> RiskRatio:
    """The risk ratio of a law on paired encounters, with a delta-method confidence interval.

    Each encounter i is flown twice with common random numbers: with the law (X_i, whether it
    had the event) and without it (Y_i). The risk ratio is P(X = 1) / P(Y = 1).

    Parameters
    ----------
    mitigated : array_like of bool, shape (n,)
        X_i, the event with the law (equipped).
    unmitigated : array_like of bool, shape (n,)
        Y_i, the event without it (unequipped), for the same encounters in the same order.
    weights : array_like of float, shape (n,), optional
        The encounters' importance-sampling likelihood ratios (one per pair: both flights
        share the encounter), as in :func:`estimate_probability`.
    failed : array_like of bool, shape (n,), optional
        The equipped flights that failed to fly.
    failures : {"event", "exclude"}, default "event"
        A failed equipped flight is an event (conservative), or its pair is left out of both
        probabilities (the pairing kept).
    confidence : float, default 0.95
        Confidence level, strictly between 0 and 1.

    Returns
    -------
    RiskRatio
        The ratio, its interval, both probabilities as :class:`Estimate`, n and a status:
        ``"no_unmitigated_events"`` when no unequipped flight had the event (the ratio is
        undefined: nan, not an error), ``"no_mitigated_events"`` when no equipped one did
        (ratio 0).

    Raises
    ------
    InvalidParameterError
        For indicators that are not booleans or differ in length, bad weights (naming
        ``weights``), a bad ``failed`` mask or ``failures``, or a confidence outside (0, 1).

    Notes
    -----
    With P_1 = mean(w X) and P_0 = mean(w Y) (w = 1 unweighted), the ratio is R = P_1 / P_0,
    and the interval is built on log R = log P_1 - log P_0, closer to normal than R.
    The delta method linearises it about the true means,

    .. math:: \\log \\hat R - \\log R \\approx \\frac{\\hat P_1 - P_1}{P_1}
              - \\frac{\\hat P_0 - P_0}{P_0} = \\frac{1}{n}\\sum_i D_i,
              \\qquad D_i = \\frac{w_i X_i}{P_1} - \\frac{w_i Y_i}{P_0},

    a mean of independent terms of mean 0, so that

    .. math:: \\operatorname{Var}(\\log \\hat R) \\approx \\frac{1}{n}\\left(
              \\frac{\\sigma_{11}}{P_1^2} + \\frac{\\sigma_{00}}{P_0^2}
              - \\frac{2\\sigma_{10}}{P_1 P_0}\\right),

    with sigma_11 = Var(w X), sigma_00 = Var(w Y) and sigma_10 = Cov(w X, w Y): the pairing
    enters through the covariance, which is positive when the law leaves an encounter's
    outcome unchanged, and makes the paired interval narrower than that of two independent
    samples. The variance is estimated with the plug-in (divisor n) moments of the sample,
    i.e. mean(D_i^2) / n with the estimated P_1, P_0. Unweighted, with a pairs of (1, 1),
    b of (1, 0) and c of (0, 1), it reduces to the classical matched-pairs formula

    .. math:: \\widehat{\\operatorname{Var}}(\\log \\hat R) = \\frac{b + c}{(a + b)(a + c)},

    and the interval is exp(log R +- z SE). When no equipped flight had the event (P_1 = 0)
    log R is -inf and the delta method does not apply: the ratio is 0 and, unweighted, the
    upper end is Bonferroni's U_1 / L_0 with the Clopper-Pearson intervals of P_1 and P_0 at
    level 1 - alpha/2 each (coverage at least 1 - alpha whatever the pairing); weighted, it is
    nan. When P_0 = 0 the ratio is undefined (nan).

    Examples
    --------
    >>> x = [1, 0, 0, 0, 1, 0, 0, 0] * 25   # with the law
    >>> y = [1, 1, 1, 0, 1, 1, 0, 0] * 25   # without it
    >>> rr = risk_ratio(x, y)
    >>> round(rr.ratio, 3), rr.status, rr.encounters
    (0.4, 'ok', 200)
    >>> risk_ratio([0, 1, 0], [0, 0, 0]).status
    'no_unmitigated_events'
    """
    x, w, keep, _ = _counted(mitigated, weights, failed, failures, name="mitigated")
    y = _mask("unmitigated", unmitigated, x.size)
    level = _confidence(confidence)
    common = {"weights": w, "confidence": level}
    p1 = estimate_probability(x, failed=~keep, failures="exclude", **common)
    p0 = estimate_probability(y, failed=~keep, failures="exclude", **common)
    # the mitigated estimate reports the failed flights as the caller asked
    n_failed = 0 if failed is None else int(_mask("failed", failed, x.size).sum())
    p1 = dataclasses.replace(p1, failed=n_failed, failures=failures)
    n = p1.encounters
    base = {"confidence": level, "mitigated": p1, "unmitigated": p0, "encounters": n}
    nan = math.nan
    if p0.value == 0.0:
        return RiskRatio(
            ratio=nan,
            lower=nan,
            upper=nan,
            log_standard_error=nan,
            method="none",
            status="no_unmitigated_events",
            reason="no encounter had the event without the law: the ratio is undefined",
            **base,
        )
    if p1.value == 0.0:
        if w is None:
            half = 1.0 - (1.0 - level) / 2.0
            _, u1 = proportion_interval(0, n, half, "clopper-pearson")
            l0, _ = proportion_interval(p0.events, n, half, "clopper-pearson")
            upper, how = u1 / l0, "bonferroni-clopper-pearson"
        else:
            upper, how = nan, "none"
        return RiskRatio(
            ratio=0.0,
            lower=0.0,
            upper=upper,
            log_standard_error=nan,
            method=how,
            status="no_mitigated_events",
            reason="no encounter had the event with the law: log(ratio) is -inf, the delta "
            "method does not apply",
            **base,
        )
    wk = np.ones(n) if w is None else w[keep]
    d = wk * (x[keep] / p1.value - y[keep] / p0.value)
    se_log = math.sqrt(float(np.mean(d * d)) / n)
    ratio = p1.value / p0.value
    spread = math.exp(_z(level) * se_log)
    return RiskRatio(
        ratio=ratio,
        lower=ratio / spread,
        upper=ratio * spread,
        log_standard_error=se_log,
        method="delta-log",
        status="ok",
        reason="",
        **base,
    )
