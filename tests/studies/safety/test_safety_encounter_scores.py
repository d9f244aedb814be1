"""The rare-event score of flown encounters: the NMAC margin against brute force and against the
NMAC flag, and the cross-entropy method over a flown model against a closed form."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.well_clear import NMAC_THRESHOLDS, NMACThresholds
from ccm_opt.studies.safety import (
    UNFLOWN_SCORE,
    EncounterModel,
    assess_encounters,
    cross_entropy,
    encounter_metrics,
    encounter_score,
    nmac_margin,
    unmitigated_flight,
)

H, V = NMAC_THRESHOLDS.horizontal, NMAC_THRESHOLDS.vertical
LEVEL_HEAD_ON = dict(
    own_speed=25.0,
    intruder_speed=30.0,
    relative_course=np.pi,
    own_course=0.0,
    own_vertical_rate=0.0,
    intruder_vertical_rate=0.0,
    turn_probability=0.0,
    turn_rate=0.0,
    turn_start=0.0,
    vertical_change_probability=0.0,
    vertical_rate_change=0.0,
    vertical_change_start=0.0,
    t_cpa=50.0,
)


def _straight_model(**changes) -> EncounterModel:
    """The default model without maneuvers: straight intruders that climb and descend."""
    fixed = dict(turn_probability=0.0, turn_rate=0.0, turn_start=0.0)
    fixed |= dict(vertical_change_probability=0.0, vertical_rate_change=0.0)
    fixed |= dict(vertical_change_start=0.0, hmd=stats.uniform(-2 * H, 4 * H))
    return EncounterModel(**(fixed | changes))


def _encounters(model, n, seed):
    sample = model.sample(n, seed=seed, method="random")
    return [sc for sc in model.scenarios(sample) if sc is not None]


def _brute_margin(scenario, t_end: float) -> float:
    """``min_t max(|r_h|/H, |r_z|/V) - 1`` of the straight flights, by a grid and a golden
    section about its least (the measure is convex in t for straight motions)."""
    p0, v0 = np.asarray(scenario.start, float), np.asarray(scenario.velocity, float)
    ob = scenario.obstacle

    def g(t):
        r = ob.position(t) - (p0 + np.multiply.outer(t, v0))
        return np.maximum(np.hypot(r[..., 0], r[..., 1]) / H, np.abs(r[..., 2]) / V)

    grid = np.linspace(0.0, t_end, 20_001)
    k = int(np.argmin(g(grid)))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    for _ in range(120):  # the bracket shrinks to rounding
        a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        if g(np.array([a]))[0] < g(np.array([b]))[0]:
            hi = b
        else:
            lo = a
    return float(min(g(np.array([0.5 * (lo + hi)]))[0], g(grid).min())) - 1.0


def test_the_nmac_margin_of_straight_flights_is_the_brute_force_least():
    for sc in _encounters(_straight_model(), 24, seed=3):
        flight = unmitigated_flight(sc, t_final=100.0, dt=0.7)
        assert nmac_margin(sc, flight) == pytest.approx(_brute_margin(sc, 100.0), abs=1e-8)


def test_the_margin_is_below_zero_exactly_with_an_nmac():
    model = _straight_model(vmd=stats.uniform(-2 * V, 4 * V))
    signs = []
    for sc in _encounters(model, 60, seed=4):
        flight = unmitigated_flight(sc, t_final=100.0, dt=0.5)
        margin = nmac_margin(sc, flight)
        if abs(margin) > 1e-9:
            signs.append((margin < 0, encounter_metrics(sc, flight).nmac))
    assert all(a == b for a, b in signs)
    assert 5 < sum(a for a, _ in signs) < len(signs) - 5  # both outcomes represented


def test_the_margin_of_the_laws_flights_has_the_sign_of_their_nmac():
    model = _straight_model(hmd=stats.uniform(-H, 2 * H), vmd=stats.uniform(-V, 2 * V))
    cases = _encounters(model, 6, seed=5)
    table = assess_encounters(cases, t_final=70.0, dt=0.1).table
    score = encounter_score(model, t_final=70.0, dt=0.1)
    sample = model.sample(6, seed=5, method="random")
    values = score(sample.unit_normal)[sample.valid]
    assert score.flights == len(cases)
    for value, flagged, unmitigated in zip(
        values, table["nmac"], table["unmitigated_nmac"], strict=True
    ):
        assert (value < 0) == flagged
        assert unmitigated  # every one an NMAC unequipped: |hmd| < H, |vmd| < V


def test_a_thinner_cylinder_moves_the_margin_as_its_definition_says():
    sc = _encounters(_straight_model(vmd=0.0, own_vertical_rate=0.0,
                                     intruder_vertical_rate=0.0), 1, seed=6)[0]  # fmt: skip
    flight = unmitigated_flight(sc, t_final=100.0, dt=0.5)
    wide = nmac_margin(sc, flight)
    narrow = nmac_margin(sc, flight, nmac=NMACThresholds(horizontal=H / 2, vertical=V))
    assert narrow + 1 == pytest.approx(2 * (wide + 1), rel=1e-12)  # level: horizontal only


def test_the_sphere_score_has_the_sign_of_the_sphere_entered():
    model = _straight_model(hmd=stats.uniform(-1.5 * H, 3 * H))
    score = encounter_score(model, event="sphere", mitigated=False, t_final=100.0, dt=0.5)
    sample = model.sample(40, seed=7, method="random")
    values = score(sample.unit_normal)
    for k, sc in enumerate(model.scenarios(sample)):
        if sc is None:
            assert values[k] == UNFLOWN_SCORE
            continue
        violated = encounter_metrics(sc, unmitigated_flight(sc, 100.0, 0.5)).sphere_violated
        if abs(values[k]) > 1e-9:
            assert (values[k] < 0) == violated


def test_cross_entropy_over_the_flown_model_meets_the_closed_form():
    """Level head-on encounters: the vertical separation is vmd throughout and the least
    horizontal one is |hmd|, so P(NMAC) = P(|hmd| < H) P(|vmd| < V), about 5e-4."""
    hmd, vmd = stats.norm(900.0, 250.0), stats.norm(0.0, 60.0)
    model = EncounterModel(hmd=hmd, vmd=vmd, **LEVEL_HEAD_ON)
    exact = (hmd.cdf(H) - hmd.cdf(-H)) * (vmd.cdf(V) - vmd.cdf(-V))
    score = encounter_score(model, mitigated=False, dt=1.0)
    res = cross_entropy(score, score.dimension, seed=8, samples_per_level=300,
                        final_samples=1500)  # fmt: skip
    assert res.status == "ok" and res.replays == score.flights
    assert abs(res.value - exact) < 3 * res.estimate.standard_error
    assert res.estimate.relative_error < 0.2
    assert res.replays < 10_000  # plain Monte Carlo: about 70,000 for the same error


def test_an_invalid_encounter_scores_the_unflown_score_and_is_not_flown():
    model = EncounterModel(**(LEVEL_HEAD_ON | dict(t_cpa=2.0)), hmd=0.0, vmd=stats.norm(0, 1))
    score = encounter_score(model, mitigated=False)
    assert score(np.zeros((3, score.dimension))).tolist() == [UNFLOWN_SCORE] * 3
    assert score.flights == 0 and "0 flights" in repr(score)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(event="loss"), "event"),
        (dict(mitigated=1), "mitigated"),
        (dict(failures="ignore"), "failures"),
        (dict(nmac=(152.4, 30.48)), "nmac"),
        (dict(maneuver="loop"), "maneuver"),
        (dict(engine="gpu"), "engine"),
        (dict(dt=0.0), "dt"),
        (dict(t_final=-1.0), "t_final"),
    ],
)
def test_bad_input_is_refused_before_any_flight(kwargs, name):
    with pytest.raises(InvalidParameterError, match=name):
        encounter_score(EncounterModel(), **kwargs)
    with pytest.raises(InvalidParameterError, match="model"):
        encounter_score("a model")
