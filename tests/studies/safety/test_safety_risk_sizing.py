"""Risk sizing: common encounters, the choice rule, a closed-form curve, statuses, bad input.

The test model flies level past a static intruder (the law's static geometry, ~0.03 s per
encounter at dt = 0.05 s). In level flight the law flies around the sphere's cross-section at
the own altitude, a circle of radius sqrt(r^2 - vmd^2), so the horizontal miss is that radius
when |hmd| is inside it and |hmd| otherwise. With an NMAC cylinder of radius H and half-height
V, encounter (hmd, vmd) has an NMAC at radius r exactly when

    |vmd| < V  and  |hmd| < H  and  r^2 < H^2 + vmd^2,

and, with hmd ~ U(-2H, 2H) and vmd ~ U(-V, V), V = H, P(r) = (1/2)(1 - sqrt(r^2 - H^2) / H)
for H <= r <= sqrt(2) H (1/2 below H, 0 above sqrt(2) H).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from scipy import stats

from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.geometry import G0
from ccm_opt.models.well_clear import NMACThresholds
from ccm_opt.optimize.radius import optimize_radius
from ccm_opt.studies.safety import risk_sizing
from ccm_opt.studies.safety.encounter_model import EncounterModel, Proposal
from ccm_opt.studies.safety.estimators import proportion_interval
from ccm_opt.studies.safety.risk_sizing import (
    SIZING_STATUSES,
    RiskSizing,
    size_for_risk,
)

H = 100.0  # the NMAC cylinder's radius and half-height of the closed form [m]
SPEED = 25.0
LEVEL = dict(
    own_vertical_rate=0.0,
    intruder_vertical_rate=0.0,
    turn_probability=0.0,
    vertical_change_probability=0.0,
    turn_rate=0.0,
    turn_start=0.0,
    vertical_rate_change=0.0,
    vertical_change_start=0.0,
    own_course=0.0,
    relative_course=0.0,
    intruder_speed=0.0,
)
CYLINDER = NMACThresholds(horizontal=H, vertical=H)
FAST = {"nmac": CYLINDER, "dt": 0.05}
CANDIDATES = (90.0, 105.0, 115.0, 125.0, 135.0, 150.0)
TARGET = 0.35


def static_model(**changes) -> EncounterModel:
    fields = dict(
        own_speed=SPEED,
        t_cpa=12.0,
        hmd=stats.uniform(-2 * H, 4 * H),
        vmd=stats.uniform(-H, 2 * H),
        r_sphere=120.0,
        detection_distance=250.0,
        **LEVEL,
    )
    return EncounterModel(**(fields | changes))


def closed_form_nmac(hmd, vmd, r):
    return (np.abs(vmd) < H) & (np.abs(hmd) < H) & (r * r < H * H + vmd * vmd)


def closed_form_probability(r):
    if r <= H:
        return 0.5
    if r >= math.sqrt(2) * H:
        return 0.0
    return 0.5 * (1.0 - math.sqrt(r * r - H * H) / H)


@pytest.fixture(scope="module")
def model():
    return static_model()


@pytest.fixture(scope="module")
def sizing(model):
    return size_for_risk(model, TARGET, seed=1, n=16, candidates=CANDIDATES, **FAST)


def _near_boundary(hmd, vmd, r, tol=1e-3):
    """Encounters within tol [m] of a boundary of the closed form (their last bit decides)."""
    return (
        (np.abs(np.abs(vmd) - H) < tol)
        | (np.abs(np.abs(hmd) - H) < tol)
        | (np.abs(np.sqrt(np.maximum(r * r - vmd * vmd, 0.0)) - H) < tol)
    )


def test_each_outcome_is_the_closed_form(sizing):
    p = sizing.sample.parameters
    hmd, vmd = p["hmd"].to_numpy(), p["vmd"].to_numpy()
    for r, assessment, estimate in zip(
        sizing.candidates, sizing.assessments, sizing.estimates, strict=True
    ):
        expected = closed_form_nmac(hmd, vmd, r)
        keep = ~_near_boundary(hmd, vmd, r)
        assert keep.sum() >= 15
        np.testing.assert_array_equal(assessment.table["nmac"].to_numpy()[keep], expected[keep])
        k = int(expected.sum())
        assert estimate.events == k and estimate.encounters == 16
        assert estimate.value == pytest.approx(k / 16, abs=1e-15)
        lower, upper = proportion_interval(k, 16, 0.95)
        assert estimate.upper == pytest.approx(upper, rel=1e-12)
        assert estimate.lower == pytest.approx(lower, rel=1e-12, abs=1e-15)


def test_the_curve_is_monotone_on_common_encounters(sizing):
    values = [e.value for e in sizing.estimates]
    uppers = [e.upper for e in sizing.estimates]
    assert all(b <= a for a, b in itertools.pairwise(values))
    assert all(b <= a for a, b in itertools.pairwise(uppers))
    assert sizing.monotone
    assert values[0] > 0.2 and values[-1] == 0.0  # the curve does go down


def test_the_smallest_candidate_meeting_the_target_is_chosen(sizing):
    p = sizing.sample.parameters
    counts = [
        int(closed_form_nmac(p["hmd"].to_numpy(), p["vmd"].to_numpy(), r).sum())
        for r in CANDIDATES
    ]
    uppers = [proportion_interval(k, 16, 0.95)[1] for k in counts]
    expected = next(r for r, u in zip(CANDIDATES, uppers, strict=True) if u <= TARGET)
    assert sizing.status == "ok" and sizing.chosen == expected
    j = CANDIDATES.index(sizing.chosen)
    assert 0 < j  # the rule is exercised: a candidate before it fails the target
    assert sizing.estimates[j].upper <= TARGET < sizing.estimates[j - 1].upper
    frame = sizing.to_dataframe()
    assert frame["chosen"].tolist() == [r == expected for r in CANDIDATES]
    assert frame["meets_target"].tolist() == [u <= TARGET for u in uppers]
    assert list(frame.columns[:4]) == ["r_sphere", "value", "lower", "upper"]


def test_every_candidate_flies_the_same_encounters(model, sizing):
    redrawn = model.sample(16, seed=1, method="sobol")
    assert sizing.sample.parameters.equals(redrawn.parameters)
    tables = [a.table for a in sizing.assessments]
    for table in tables[1:]:
        assert table["name"].tolist() == tables[0]["name"].tolist()
        # the straight flights do not depend on the radius: the same encounters, bit for bit
        np.testing.assert_array_equal(
            table["unmitigated_min_distance"].to_numpy(),
            tables[0]["unmitigated_min_distance"].to_numpy(),
        )
    for r, table in zip(CANDIDATES, tables, strict=True):
        assert (table["r_sphere"] == r).all()


def test_a_candidate_flown_again_gives_the_same_estimate(model, sizing):
    again = size_for_risk(model, TARGET, seed=1, n=16, candidates=[115.0, 135.0], **FAST)
    for r, estimate in zip(again.candidates, again.estimates, strict=True):
        assert estimate == sizing.estimates[CANDIDATES.index(r)]


def test_no_candidate_meeting_the_target_is_a_status(model):
    out = size_for_risk(model, 0.01, seed=0, n=4, candidates=[150.0], **FAST)
    # no event, yet Wilson's upper end at 0 of 4 is z^2 / (4 + z^2) ~ 0.49 > 0.01
    z = stats.norm.ppf(0.975)
    assert out.estimates[0].events == 0
    assert out.estimates[0].upper == pytest.approx(z * z / (4 + z * z), rel=1e-12)
    assert out.status == "no_candidate_meets_target" and math.isnan(out.chosen)
    assert out.status in SIZING_STATUSES
    assert not out.to_dataframe()["chosen"].any()
    assert "no_candidate_meets_target" in str(out)


def test_the_detection_distance_sets_apart_the_encounters_that_start_inside_it():
    m = static_model(t_cpa=stats.uniform(8.0, 8.0), vmd=0.0, r_sphere=110.0)
    out = size_for_risk(
        m, 0.5, seed=2, n=8, parameter="detection_distance", candidates=[150.0, 330.0], **FAST
    )
    p = out.sample.parameters
    # static intruder: the start range is |hmd n + v t_cpa| = sqrt((V t_cpa)^2 + hmd^2)
    start = np.hypot(SPEED * p["t_cpa"].to_numpy(), p["hmd"].to_numpy())
    inside = int((start <= 330.0).sum())
    assert 0 < inside < 8
    assert out.set_apart == inside and out.encounters == 8 - inside
    assert [len(a.table) for a in out.assessments] == [8 - inside] * 2
    assert [e.encounters for e in out.estimates] == [8 - inside] * 2


def test_no_encounter_to_fly_is_a_status_and_flies_nothing(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("flew")

    monkeypatch.setattr(risk_sizing, "assess_encounters", refuse)
    m = static_model(t_cpa=8.0)  # every start 200-225 m away
    out = size_for_risk(m, 0.1, seed=0, n=4, parameter="detection_distance", candidates=[300.0])
    assert out.status == "no_valid_encounters" and out.estimates == ()
    assert out.set_apart == 4 and out.encounters == 0 and math.isnan(out.chosen)


def test_the_thesis_radius_is_that_of_the_median_own_speed(monkeypatch):
    monkeypatch.setattr(risk_sizing, "assess_encounters", lambda *a, **k: None)
    m = static_model(own_speed=stats.uniform(20.0, 10.0), t_cpa=8.0, detection_distance=300.0)
    out = size_for_risk(m, 0.1, seed=0, n=2, parameter="detection_distance", candidates=[400.0])
    assert out.nominal_speed == pytest.approx(25.0, rel=1e-12)  # uniform on [20, 30]
    assert out.kkt_radius == optimize_radius(25.0, 300.0, 10.0, G0).r_sphere
    assert out.kkt_status == "Solve_Succeeded"
    unlimited = dataclasses.replace(m, a_max=math.inf)
    out = size_for_risk(
        unlimited, 0.1, seed=0, n=2, parameter="detection_distance", candidates=[400.0]
    )
    assert math.isnan(out.kkt_radius) and out.kkt_status == "no_acceleration_limit"


def test_weighted_encounters_give_a_normal_interval(model):
    wide = Proposal(hmd=stats.uniform(-2.5 * H, 5 * H))  # density 1/500 for the nominal 1/400
    out = size_for_risk(model, 0.5, seed=3, n=8, candidates=[90.0, 150.0], proposal=wide, **FAST)
    p = out.sample.parameters
    w = np.where(np.abs(p["hmd"].to_numpy()) <= 2 * H, 1.25, 0.0)
    hits = closed_form_nmac(p["hmd"].to_numpy(), p["vmd"].to_numpy(), 90.0)
    assert [e.method for e in out.estimates] == ["normal", "normal"]
    assert out.estimates[0].value == pytest.approx(np.mean(w * hits), rel=1e-12)
    assert out.estimates[0].upper > 0.5
    # no event at 150 m: the interval [0, 0] bounds nothing, so it does not meet the target
    assert out.estimates[1].events == 0 and out.estimates[1].upper == 0.0
    assert out.status == "no_candidate_meets_target"
    assert not out.to_dataframe()["meets_target"].any()


def test_results_render(sizing):
    page = sizing._repr_html_()
    assert "<table" in page and "RiskSizing" in page
    assert str(sizing).startswith(f"P(nmac) <= {TARGET:g} at 95% confidence: r_sphere = ")
    assert isinstance(sizing, RiskSizing)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sizing.chosen = 1.0


BAD = [
    ({"target": 0.0}, "target"),
    ({"target": 1.0}, "target"),
    ({"target": -0.1}, "target"),
    ({"target": "0.1"}, "target"),
    ({"confidence": 0.0}, "confidence"),
    ({"confidence": 1.0}, "confidence"),
    ({"parameter": "speed"}, "parameter"),
    ({"metric": "collision"}, "metric"),
    ({"method": "lhs"}, "method"),
    ({"failures": "ignore"}, "failures"),
    ({"candidates": [-1.0, 100.0]}, "candidates"),
    ({"candidates": [0.0, 100.0]}, "candidates"),
    ({"candidates": [130.0, 120.0]}, "candidates"),
    ({"candidates": [120.0, 120.0]}, "candidates"),
    ({"candidates": []}, "candidates"),
    ({"candidates": [[100.0, 120.0]]}, "candidates"),
    ({"candidates": [120.0, 250.0]}, "candidates"),  # not below the detection distance
    ({"candidates": [5.0, 120.0]}, "candidates"),  # not above the obstacle radius
    ({"candidates": [100.0], "parameter": "detection_distance"}, "candidates"),  # < r_sphere
    ({"n": 0}, "n"),
    ({"seed": -1}, "seed"),
    ({"model": "model"}, "model"),
]


@pytest.mark.parametrize(("change", "name"), BAD)
def test_bad_input_raises_before_any_flight(monkeypatch, model, change, name):
    def refuse(*args, **kwargs):
        raise AssertionError("flew")

    monkeypatch.setattr(risk_sizing, "assess_encounters", refuse)
    arguments = {"model": model, "target": 0.1, "seed": 0, "n": 4, "candidates": [120.0]}
    with pytest.raises(InvalidParameterError) as err:
        size_for_risk(**(arguments | change))
    assert err.value.parameter == name


def test_an_unknown_keyword_is_a_type_error(model):
    with pytest.raises(TypeError, match="radius"):
        size_for_risk(model, 0.1, seed=0, radius=3.0)


@pytest.mark.slow
def test_the_estimates_cover_the_closed_form_curve(model):
    candidates = (95.0, 105.0, 115.0, 125.0, 135.0, 145.0)
    out = size_for_risk(model, 0.1, seed=5, n=256, candidates=candidates, **FAST)
    for r, estimate in zip(candidates, out.estimates, strict=True):
        assert estimate.lower <= closed_form_probability(r) <= estimate.upper
    assert out.monotone
