"""The results the study figures draw, computed by the studies: each is its solver's answer."""

import numpy as np
import pytest

import ccm_opt
from ccm_opt import G0, InvalidParameterError
from ccm_opt.studies.comparisons import fly_ccm_and_optimal
from ccm_opt.studies.thesis import (
    TABLE6,
    fly_study_cases,
    joint_landscape,
    radius_curves,
    radius_optima,
    speed_optima,
    study_scenario,
)


def test_the_study_cases_are_the_study_scenarios_flown():
    (traj,) = fly_study_cases([75.0], [300.0])
    again = ccm_opt.simulate(study_scenario(75.0, 300.0), dt=2 * 300.0 / 75.0 / 400)
    np.testing.assert_array_equal(traj.position, again.position)


def test_the_radius_curves_are_the_batch_over_the_tables_range():
    curves = radius_curves(7, n_points=5)
    np.testing.assert_array_equal(curves.x, np.linspace(20.0, 100.0, 5))
    one = ccm_opt.optimize_radius(60.0, TABLE6["detection_distance"], 50.0, 5 * G0)
    assert curves.solutions["r_sphere"].iloc[2] == pytest.approx(one.r_sphere, rel=1e-9)


def test_radius_curves_refuse_another_table_naming_it():
    with pytest.raises(InvalidParameterError, match="table"):
        radius_curves(6)


def test_the_optima_are_optimize_radius_by_objective_and_by_speed():
    optima = radius_optima(75.0, 300.0, 50.0, 5.0)
    assert list(optima) == ["thesis", "energy"]
    energy = ccm_opt.optimize_radius(75.0, 300.0, 50.0, 5 * G0, objective="energy")
    assert optima["energy"].r_sphere == pytest.approx(energy.r_sphere, rel=1e-12)
    by_speed = speed_optima([40.0, 60.0], 200.0, 50.0, 5 * G0)
    assert list(by_speed) == [40.0, 60.0]
    assert by_speed[40.0].r_sphere == pytest.approx(0.5235 * 200.0, rel=1e-3)


def test_the_joint_landscape_has_its_optimum_on_v_stall():
    land = joint_landscape(n=5)
    np.testing.assert_array_equal(land.speeds, np.linspace(20.0, 200.0, 5))
    assert len(land.solutions) == 5
    assert land.joint.speed == pytest.approx(20.0)


def test_ccm_and_the_optimum_are_flown_and_the_optimum_spends_less():
    s = ccm_opt.Scenario(
        [0, 0, 0],
        [75, 0, 0],
        ccm_opt.Obstacle([1100, 0, 0], 50.0),
        "optimal",
        300.0,
        vehicle=ccm_opt.Vehicle(a_max=5 * G0),
    )
    flown = fly_ccm_and_optimal(s)
    assert list(flown.flights) == ["ccm_thesis", "ccm_energy", "optimal"]
    assert flown.optimal.feasible
    assert flown.optimal.energy < flown.flights["ccm_energy"].metrics().energy
