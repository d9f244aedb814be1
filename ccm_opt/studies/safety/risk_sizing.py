"""Avoidance radii and detection distances sized for a risk: the smallest that is safe enough.

The thesis sizes the avoidance radius for one case, by the cost of the maneuver
(:func:`~ccm_opt.optimize.radius.optimize_radius`, Sec. 6.4.1). A safety case asks another
question: over the encounters the vehicle will meet, which radius (or detection distance) keeps
the probability of a bad outcome (an NMAC, a loss of well-clear, the sphere entered) below a
target, with a stated confidence? :func:`size_for_risk` flies one encounter sample at each
candidate value and picks the smallest candidate whose upper confidence bound meets the target;
:class:`RiskSizing` holds the curve, the choice and, beside it, the thesis's radius of the
nominal case.

Notes
-----
*Common random numbers.* Every candidate flies the same encounters: one
:class:`~ccm_opt.studies.safety.encounter_model.EncounterSample` is drawn, and each candidate's
scenarios are those of the model with only the sized field replaced
(``dataclasses.replace(model, r_sphere=c)``), so that encounter ``i`` is the same geometry, the
same speeds and the same intruder at every candidate. Write ``I_i(c)`` for its indicator of the
metric at candidate ``c`` and ``w_i`` for its weight (1 without a proposal); the estimate is
``P(c) = (1/n) sum_i w_i I_i(c)``. Two consequences:

- Where each encounter's outcome is monotone in ``c`` (``I_i(c') <= I_i(c)`` for ``c' > c``:
  a larger sphere flown around a static or slow intruder keeps every separation the smaller one
  kept), every summand is monotone and so is ``P``, exactly, in every sample: the estimated curve
  cannot cross the target twice by chance. Independent samples per candidate would make it
  monotone in expectation only, and the smallest candidate meeting the target could be one whose
  sample was lucky. With a maneuvering intruder or an acceleration limit an encounter's outcome
  need not be monotone (a larger sphere changes the path); the curve is then monotone only where
  the outcomes are, and :attr:`RiskSizing.monotone` says whether the upper bounds were.
- The comparison of two candidates is sharper: with ``D_i = w_i (I_i(c) - I_i(c'))``,
  ``Var(P(c) - P(c')) = [Var(w I(c)) + Var(w I(c')) - 2 Cov(w I(c), w I(c'))] / n``; the same
  encounters make the covariance large and positive (an encounter that is safe at ``c`` is safe
  at ``c'`` too), where independent samples have none. In the monotone case ``D_i`` is 0 or
  ``w_i``, non-zero only on the encounters that the larger value saves: the difference is
  measured on them alone, with none of the noise of the rest of the sample.

*The choice.* ``chosen = min{c_j : U_j <= target}`` with ``U_j`` the upper end of the two-sided
``confidence`` interval of :func:`~ccm_opt.studies.safety.estimators.estimate_probability`
(Wilson's without a proposal, the normal one with weights), so that ``P(c_j) <= U_j`` holds
with a probability of about ``(1 + confidence) / 2``, one-sided, for that candidate (both
intervals are approximate: Wilson's coverage is close to its level, the normal one's holds for
large ``n``). A weighted estimate without any event has the degenerate interval [0, 0]
(:func:`~ccm_opt.studies.safety.estimators.estimate_probability`): it says that the sample saw
nothing, not that the risk is small, and such a candidate does not meet the target. The bound is
pointwise: the candidate is chosen after looking at the others, and a guarantee over all the
candidates at once would take a correction (Bonferroni: each of the ``m`` intervals at the
level ``1 - (1 - confidence) / m``). Without a proposal the counts are binomial on the same
``n`` at every candidate, Wilson's upper end increases with the count, and so monotone counts
give monotone bounds.

*Which encounters.* The encounters flown are those whose status is ``"ok"`` under the model
with the largest detection distance sized (:data:`~ccm_opt.studies.safety.encounter_model.
ENCOUNTER_STATUSES`): an encounter that starts inside a candidate detection distance cannot be
flown at that candidate, and it is set apart at all of them so that the sample stays common.
The estimates are over the flown encounters (:attr:`RiskSizing.set_apart` counts the others).

*The thesis's radius.* :attr:`RiskSizing.kkt_radius` is ``optimize_radius(V, dd, r_obstacle,
a_max)`` (Sec. 6.4.1, Eqs. 6.9-6.21, the KKT method) of the nominal case: ``V`` the median of
the model's own ground speed (the number when fixed), ``dd`` the model's detection distance,
``r_obstacle`` and ``a_max`` the model's. It is the static-obstacle case the thesis solves (the
intruder's speed is not in it; without wind the own ground speed is the airspeed the law flies):
the energy-optimal radius, to be compared with the radius the risk asks for.
"""

from __future__ import annotations

import dataclasses
import html
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ..._validation import (
    check_choice,
    check_instance,
    positive_array,
    real_number,
    whole_number,
)
from ...errors import InvalidParameterError
from ...optimize.radius import optimize_radius
from .encounter_model import EncounterModel, EncounterSample
from .estimators import FAILURE_POLICIES, Estimate, estimate_probability
from .measurement import EncounterAssessment, assess_encounters

__all__ = [
    "SIZED_PARAMETERS",
    "SIZING_METRICS",
    "SIZING_STATUSES",
    "RiskSizing",
    "size_for_risk",
]

SIZED_PARAMETERS = ("r_sphere", "detection_distance")
"""The fields of an :class:`~ccm_opt.studies.safety.encounter_model.EncounterModel` that
:func:`size_for_risk` sizes."""

SIZING_METRICS = ("nmac", "loss_of_well_clear", "sphere_violated")
"""The outcomes whose probability :func:`size_for_risk` bounds (columns of
:attr:`~ccm_opt.studies.safety.measurement.EncounterAssessment.table`)."""

SIZING_STATUSES = {
    "ok": "a candidate's upper confidence bound meets the target: the smallest is chosen",
    "no_candidate_meets_target": "no candidate's upper confidence bound is at most the target "
    "(more encounters tighten the bounds; larger candidates lower the risk; a weighted "
    "estimate without an event bounds nothing)",
    "no_valid_encounters": "no encounter of the sample can be flown at every candidate "
    "(each starts inside the largest detection distance, or has another status than ok)",
}
"""What a :class:`RiskSizing`'s ``status`` says."""

_FLIGHT_OPTIONS = (
    "maneuver",
    "nmac",
    "well_clear",
    "engine",
    "t_final",
    "dt",
    "transition",
    "guidance",
)
_DEFAULT_CANDIDATES = 8


@dataclass(frozen=True, eq=False, repr=False)
class RiskSizing:
    """A risk against a sized parameter, and the smallest value that meets its target.

    Attributes
    ----------
    parameter : str
        The sized field, ``"r_sphere"`` or ``"detection_distance"`` [m].
    metric : str
        The outcome bounded: ``"nmac"``, ``"loss_of_well_clear"`` or ``"sphere_violated"``.
    candidates : tuple of float
        The values flown [m], increasing.
    estimates : tuple of Estimate
        One per candidate: ``P(metric)`` with its ``confidence`` interval (empty when no
        encounter could be flown).
    chosen : float
        The smallest candidate whose upper bound is at most ``target`` [m]; NaN when none.
    status : str
        A key of :data:`SIZING_STATUSES`.
    target : float
        The probability the upper bound must not exceed.
    confidence : float
        The two-sided confidence level of the intervals.
    kkt_radius : float
        The thesis's optimal radius of the nominal case [m] (module notes); NaN when the case
        has none (``kkt_status`` says why).
    kkt_status : str
        The radius solution's status, or ``"no_acceleration_limit"`` for ``a_max = inf``.
    nominal_speed : float
        The speed of that case [m/s]: the median of the model's own ground speed.
    encounters : int
        Encounters flown at each candidate (the same ones).
    set_apart : int
        Encounters of the sample not flown (their status, module notes).
    monotone : bool
        Whether the upper bounds do not increase from one candidate to the next.
    sample : EncounterSample
        The common encounters.
    assessments : tuple of EncounterAssessment
        The flights of each candidate (their tables).
    method : str
        How the sample was drawn, ``"sobol"`` or ``"random"``.
    seed : int
        Its seed.

    Examples
    --------
    >>> from scipy import stats
    >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
    >>> from ccm_opt.studies.safety.risk_sizing import size_for_risk
    >>> model = EncounterModel(own_speed=25.0, intruder_speed=0.0, own_course=0.0,
    ...     relative_course=0.0, own_vertical_rate=0.0, intruder_vertical_rate=0.0,
    ...     hmd=stats.uniform(-200, 400), vmd=0.0, t_cpa=12.0, turn_probability=0.0,
    ...     vertical_change_probability=0.0, detection_distance=250.0)
    >>> sizing = size_for_risk(model, 0.6, seed=0, n=4, candidates=[160.0], dt=0.05)
    >>> sizing.to_dataframe()[["r_sphere", "events", "encounters", "chosen"]].values.tolist()
    [[160.0, 0, 4, True]]
    """

    parameter: str
    metric: str
    candidates: tuple[float, ...]
    estimates: tuple[Estimate, ...]
    chosen: float
    status: str
    target: float
    confidence: float
    kkt_radius: float
    kkt_status: str
    nominal_speed: float
    encounters: int
    set_apart: int
    monotone: bool
    sample: EncounterSample
    assessments: tuple[EncounterAssessment, ...]
    method: str
    seed: int

    def to_dataframe(self) -> pd.DataFrame:
        """One row per candidate: the value, the estimate, its bounds and counts, and whether
        the upper bound meets the target.

        Returns
        -------
        pandas.DataFrame
            Columns ``<parameter>, value, lower, upper, events, encounters, failed,
            meets_target, chosen``; ``meets_target`` is ``upper <= target``, never for a
            weighted estimate without an event (module notes).
        """
        columns = [
            self.parameter,
            "value",
            "lower",
            "upper",
            "events",
            "encounters",
            "failed",
            "meets_target",
            "chosen",
        ]
        rows = [
            {
                self.parameter: c,
                "value": e.value,
                "lower": e.lower,
                "upper": e.upper,
                "events": e.events,
                "encounters": e.encounters,
                "failed": e.failed,
                "meets_target": _meets(e, self.target),
                "chosen": c == self.chosen,
            }
            for c, e in zip(self.candidates, self.estimates, strict=False)
        ]
        return pd.DataFrame(rows, columns=columns)

    def __str__(self) -> str:
        chosen = (
            f"{self.parameter} = {self.chosen:.6g} m"
            if self.status == "ok"
            else f"no {self.parameter} chosen ({self.status})"
        )
        return (
            f"P({self.metric}) <= {self.target:g} at {self.confidence:.0%} confidence: {chosen}; "
            f"{len(self.candidates)} candidates, {self.encounters} encounters each "
            f"({self.set_apart} set apart); thesis radius {self.kkt_radius:.6g} m at "
            f"V = {self.nominal_speed:.6g} m/s"
        )

    def __repr__(self) -> str:
        return f"<RiskSizing {self}>"

    def _repr_html_(self) -> str:
        head = f"<p><b>RiskSizing</b> {html.escape(str(self))}</p>"
        return head + self.to_dataframe().to_html(index=False)

    def plot(self, ax=None):
        """The risk curve with its band, the target, the choice and the thesis's radius
        (:func:`~ccm_opt.plots.safety_figures.risk_curve_figure`).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from ...plots.safety_figures import risk_curve_figure  # drawn on request only

        return risk_curve_figure(self, ax=ax)


def _meets(estimate: Estimate, target: float) -> bool:
    """Whether an estimate's upper bound is at most the target (a weighted estimate without
    an event has the empty interval [0, 0], which bounds nothing: it does not meet it)."""
    if estimate.method == "normal" and estimate.events == 0:
        return False
    return estimate.upper <= target


def _candidates(model: EncounterModel, parameter: str, candidates) -> tuple[float, ...]:
    """The checked candidates (increasing, each a valid value of the model's field), or the
    default grid of the docstring."""
    if candidates is None:
        k = np.arange(1, _DEFAULT_CANDIDATES + 1)
        if parameter == "r_sphere":
            low, high = model.obstacle_radius, model.detection_distance
            values = low + (high - low) * k / (_DEFAULT_CANDIDATES + 1)
        else:
            low, high = model.r_sphere, 2.0 * model.detection_distance
            values = low + (high - low) * k / _DEFAULT_CANDIDATES
        return tuple(float(v) for v in values)
    arr = positive_array("candidates", candidates)
    if arr.ndim != 1 or arr.size < 1:
        raise InvalidParameterError(
            "candidates", candidates, "must be a 1-D sequence of at least one value"
        )
    if np.any(np.diff(arr) <= 0):
        raise InvalidParameterError("candidates", candidates, "must be strictly increasing")
    for c in arr:
        try:
            dataclasses.replace(model, **{parameter: float(c)})
        except InvalidParameterError as err:
            raise InvalidParameterError(
                "candidates", float(c), f"is not a valid {parameter} of the model: {err.reason}"
            ) from None
    return tuple(float(c) for c in arr)


def _nominal_radius(model: EncounterModel) -> tuple[float, str, float]:
    """The thesis's KKT radius of the model's nominal case, its status and the speed."""
    marginal = model.own_speed
    speed = marginal if isinstance(marginal, float) else float(marginal.median())
    if math.isinf(model.a_max):
        return math.nan, "no_acceleration_limit", speed
    try:
        solution = optimize_radius(
            speed, model.detection_distance, model.obstacle_radius, model.a_max
        )
    except InvalidParameterError as err:  # a speed of 0 or one outside the solver's range
        return math.nan, f"not_solved: {err}", speed
    return float(solution.r_sphere), solution.status, speed


def size_for_risk(
    model: EncounterModel,
    target: float,
    *,
    seed: int,
    confidence: float = 0.95,
    parameter: str = "r_sphere",
    candidates=None,
    n: int = 256,
    metric: str = "nmac",
    method: str = "sobol",
    proposal=None,
    failures: str = "event",
    **flight: Any,
) -> RiskSizing:
    """The smallest avoidance radius (or detection distance) whose risk is below a target.

    Parameters
    ----------
    model : EncounterModel
        The encounters; its ``r_sphere`` or ``detection_distance`` is replaced by each
        candidate, its other fields are flown as they are.
    target : float
        The largest acceptable probability of ``metric``, strictly between 0 and 1.
    seed : int
        Keyword: the seed of the one encounter sample (:meth:`EncounterModel.sample`).
    confidence : float, default 0.95
        Two-sided confidence level of the intervals, strictly between 0 and 1.
    parameter : {"r_sphere", "detection_distance"}, default "r_sphere"
        The field sized.
    candidates : array_like of float, optional
        The values to fly [m]: positive, strictly increasing, each one the model accepts
        (a radius above ``obstacle_radius`` and below ``detection_distance``; a detection
        distance above ``r_sphere``). Default: 8 values evenly spaced strictly between the
        obstacle radius and the detection distance (``r_sphere``), or from above ``r_sphere``
        up to twice the model's detection distance (``detection_distance``).
    n : int, default 256
        Encounters drawn, >= 1 (a power of 2 keeps a Sobol' sample balanced).
    metric : {"nmac", "loss_of_well_clear", "sphere_violated"}, default "nmac"
        The outcome whose probability is bounded (the law's flight, not the straight one).
    method : {"sobol", "random"}, default "sobol"
        How the sample is drawn.
    proposal : Proposal, optional
        Importance sampling of the encounters; the weights restore the model.
    failures : {"event", "exclude"}, default "event"
        What a flight that failed is (:func:`~ccm_opt.studies.safety.estimators.
        estimate_probability`): an event (conservative) or left out of the count.
    **flight
        Options of :func:`~ccm_opt.studies.safety.measurement.assess_encounters`:
        ``maneuver``, ``nmac`` (the NMAC cylinder), ``well_clear``, ``engine``, ``t_final``,
        ``dt``, ``transition``, ``guidance``.

    Returns
    -------
    RiskSizing
        The candidates, an estimate per candidate, the chosen value and its status, the
        thesis's radius of the nominal case.

    Raises
    ------
    InvalidParameterError
        Before any flight: a model that is not an EncounterModel, a target or confidence
        outside (0, 1), an unknown parameter, metric, method or failure policy, candidates that
        are not positive, not strictly increasing or not valid values of the model's field,
        ``n < 1``, a bad seed or proposal, and as ``assess_encounters`` refuses its options.
    TypeError
        For a keyword that is none of the above nor a flight option, before any flight.

    Notes
    -----
    With ``I_i(c)`` the metric of encounter ``i`` flown at candidate ``c``, ``w_i`` its weight
    and ``U(c)`` the upper end of the interval of ``P(c) = (1/n) sum_i w_i I_i(c)``:

    .. math:: c^* = \\min\\{c_j : U(c_j) \\le \\text{target}\\}.

    The encounters are common to every candidate; the module notes derive why that makes the
    estimated curve monotone where each encounter's outcome is, and the difference between two
    candidates' estimates carries only the encounters whose outcome they change. No candidate
    meeting the target is a result (``status="no_candidate_meets_target"``, ``chosen`` NaN),
    not an error.

    Examples
    --------
    >>> from ccm_opt.models.well_clear import NMACThresholds
    >>> from scipy import stats
    >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
    >>> from ccm_opt.studies.safety.risk_sizing import size_for_risk
    >>> level = dict(own_vertical_rate=0.0, intruder_vertical_rate=0.0, turn_probability=0.0,
    ...              vertical_change_probability=0.0, turn_rate=0.0, turn_start=0.0,
    ...              vertical_rate_change=0.0, vertical_change_start=0.0)
    >>> model = EncounterModel(own_speed=25.0, intruder_speed=0.0, own_course=0.0,
    ...                        relative_course=0.0, t_cpa=12.0, hmd=stats.uniform(-200, 400),
    ...                        vmd=stats.uniform(-100, 200), r_sphere=120.0,
    ...                        detection_distance=250.0, **level)
    >>> cylinder = NMACThresholds(horizontal=100.0, vertical=100.0)
    >>> sizing = size_for_risk(model, 0.5, seed=1, n=8, candidates=[90.0, 150.0],
    ...                        nmac=cylinder, dt=0.05)
    >>> sizing.status, sizing.chosen, [e.events for e in sizing.estimates]
    ('ok', 150.0, [4, 0])
    """
    unknown = sorted(set(flight) - set(_FLIGHT_OPTIONS))
    if unknown:
        raise TypeError(f"size_for_risk() got unexpected keyword arguments {unknown}")
    check_instance("model", model, EncounterModel, "an EncounterModel")
    target = real_number("target", target)
    if not 0.0 < target < 1.0:
        raise InvalidParameterError("target", target, "must lie strictly between 0 and 1")
    confidence = real_number("confidence", confidence)
    if not 0.0 < confidence < 1.0:
        raise InvalidParameterError("confidence", confidence, "must lie strictly between 0 and 1")
    check_choice("parameter", parameter, SIZED_PARAMETERS)
    check_choice("metric", metric, SIZING_METRICS)
    check_choice("method", method, ("sobol", "random"))
    check_choice("failures", failures, FAILURE_POLICIES)
    n = whole_number("n", n)
    seed = whole_number("seed", seed, minimum=0)
    values = _candidates(model, parameter, candidates)

    sample = model.sample(n, seed=seed, method=method, proposal=proposal)
    # the encounters every candidate can fly: those ok at the largest detection distance
    pool = model
    if parameter == "detection_distance":
        pool = dataclasses.replace(model, detection_distance=values[-1])
    flown = np.array([s is not None for s in pool.scenarios(sample)], dtype=bool)
    weights = None if proposal is None else np.asarray(sample.weights)[flown]
    kkt_radius, kkt_status, speed = _nominal_radius(model)
    common = {
        "parameter": parameter,
        "metric": metric,
        "candidates": values,
        "target": target,
        "confidence": confidence,
        "kkt_radius": kkt_radius,
        "kkt_status": kkt_status,
        "nominal_speed": speed,
        "encounters": int(flown.sum()),
        "set_apart": int((~flown).sum()),
        "sample": sample,
        "method": method,
        "seed": seed,
    }
    if not flown.any():
        return RiskSizing(
            estimates=(),
            chosen=math.nan,
            status="no_valid_encounters",
            monotone=True,
            assessments=(),
            **common,
        )

    estimates, assessments = [], []
    for c in values:
        scenarios = dataclasses.replace(model, **{parameter: c}).scenarios(sample)
        cases = [s for s, keep in zip(scenarios, flown, strict=True) if keep]
        assessment = assess_encounters(cases, **flight)
        table = assessment.table
        estimates.append(
            estimate_probability(
                table[metric].to_numpy(dtype=bool),
                weights,
                failed=table["failed"].to_numpy(dtype=bool),
                failures=failures,
                confidence=confidence,
            )
        )
        assessments.append(assessment)
    upper = np.array([e.upper for e in estimates])
    meets = np.flatnonzero([_meets(e, target) for e in estimates])
    return RiskSizing(
        estimates=tuple(estimates),
        chosen=values[meets[0]] if meets.size else math.nan,
        status="ok" if meets.size else "no_candidate_meets_target",
        monotone=bool(np.all(np.diff(upper) <= 0)),
        assessments=tuple(assessments),
        **common,
    )
