"""The flights of the lag figures, flown by the study: the ideal, plain and anticipating."""

import dataclasses

import numpy as np
import pytest

import ccm_opt
from ccm_opt import FirstOrderLag, InvalidParameterError, thesis
from ccm_opt.sim.guidance.planar import ReactiveGuidance
from ccm_opt.sim.keeping import flown_min_distance, keep_sphere
from ccm_opt.studies.lags import fly_lagged_replays, fly_sphere_keeping


def test_the_lagged_replays_are_the_three_flights_of_each_model():
    s = thesis.scenario(1)
    lag = FirstOrderLag(0.1)
    flown = fly_lagged_replays(s, {"lag": lag})
    plain, ahead = flown.flights["lag"]
    again = ccm_opt.simulate(
        flown.scenario, guidance=ReactiveGuidance(flown.scenario, dynamics=lag)
    )
    np.testing.assert_array_equal(plain.position, again.position)
    # the lag cuts into the sphere, anticipating gives most of it back
    assert plain.metrics().clearance < ahead.metrics().clearance
    assert flown.ideal.metrics().clearance > plain.metrics().clearance


def test_the_lagged_replays_refuse_something_that_is_not_a_scenario():
    with pytest.raises(InvalidParameterError, match="scenario"):
        fly_lagged_replays("Table 1", {"lag": FirstOrderLag(0.1)})


def test_sphere_keeping_flies_the_margins_around_keep_spheres_answer():
    s = thesis.scenario(1)
    vehicle = dataclasses.replace(s.vehicle, dynamics=FirstOrderLag(0.05))
    case = fly_sphere_keeping(s, {"lag": vehicle}, (0.0, 1.0))["lag"]
    kept = keep_sphere(s.replace(vehicle=vehicle))
    assert case.kept.margin == kept.margin > 0
    (m0, d0), (m1, d1) = case.least_distances
    assert (m0, m1) == (0.0, kept.margin)
    assert d0 == flown_min_distance(case.plain)
    assert case.cut == pytest.approx(s.r_sphere - d0)
    assert d1 == pytest.approx(s.r_sphere, rel=1e-6)  # the answer keeps the sphere
