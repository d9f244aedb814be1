"""The joint speed-radius problem (Sec. 6.4.2): the boundary optimum of the thesis's costs, a
well-posed priced problem, the Pareto front and the refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ccm_opt
from ccm_opt import geometry
from ccm_opt.errors import InvalidParameterError

G0 = ccm_opt.G0
A_MAX = 5 * G0
TOL = 1e-6  # the certificate's residuals, relative; Ipopt runs at tol 1e-10


@pytest.mark.parametrize(
    ("objective", "dd"),
    [
        ("thesis", 200.0),
        ("thesis", 400.0),
        ("thesis", 1000.0),
        ("energy", 200.0),
        ("energy", 400.0),
        # a bound with a tiny multiplier (Ipopt alone stops 9e-5 m inside it; polished)
        ("energy", 1000.0),
    ],
)
def test_thesis_costs_sit_on_the_stall_speed_with_a_positive_multiplier(objective, dd):
    sol = ccm_opt.optimize_speed_and_radius(dd, 50.0, A_MAX, 20.0, 200.0, objective=objective)
    assert sol.success and sol.feasible
    assert sol.speed == pytest.approx(20.0, rel=1e-7)
    assert "v_stall" in sol.active and sol.multipliers.v_stall > 0
    assert sol.multipliers.v_max == 0
    assert sol.kkt.satisfied(TOL) and sol.unique
    assert "boundary V = v_stall" in sol.note and "lambda_3" in sol.note
    # at the stall speed the radius is the fixed-speed problem's answer
    fixed = ccm_opt.optimize_radius(20.0, dd, 50.0, A_MAX, objective=objective)
    assert sol.r_sphere == pytest.approx(fixed.r_sphere, rel=1e-6)


def test_stall_multiplier_is_the_speed_derivative_of_the_cost():
    sol = ccm_opt.optimize_speed_and_radius(300.0, 50.0, A_MAX, 20.0, 200.0)
    # interior radius: stationarity in V alone gives lambda_3 = dcost/dV = 4 cost / V
    assert sol.active == ("v_stall",)
    assert sol.multipliers.v_stall == pytest.approx(4 * sol.cost / sol.speed, rel=1e-6)
    assert sol.r_sphere == pytest.approx(0.523464 * 300.0, rel=1e-5)


def test_energy_objective_also_pins_the_radius_on_its_lower_bound():
    sol = ccm_opt.optimize_speed_and_radius(200.0, 50.0, A_MAX, 20.0, 200.0, objective="energy")
    assert set(sol.active) == {"obstacle", "v_stall"}
    assert sol.multipliers.obstacle > 0 and math.isnan(sol.reduced_hessian_eig)
    assert sol.r_sphere == pytest.approx(50.0, rel=1e-6)


WEIGHTS = [100.0, 300.0, 1000.0, 3000.0, 10000.0]


@pytest.fixture(scope="module")
def priced():
    return [
        ccm_opt.optimize_speed_and_radius(300.0, 50.0, A_MAX, 20.0, 200.0, "energy_time", w)
        for w in WEIGHTS
    ]


def test_a_price_on_time_gives_an_interior_unique_speed(priced):
    for sol in priced:
        assert sol.success and sol.unique and sol.kkt.satisfied(TOL)
        assert 20.0 * (1 + 1e-6) < sol.speed < 200.0 * (1 - 1e-6)
        assert "v_stall" not in sol.active and "v_max" not in sol.active
        assert sol.multipliers.v_stall == 0 and sol.multipliers.v_max == 0
        assert sol.cost == pytest.approx(sol.energy + sol.time_weight * sol.duration, rel=1e-9)


def test_speed_grows_with_the_price_on_time(priced):
    speeds = [sol.speed for sol in priced]
    assert np.all(np.diff(speeds) > 0)


def test_priced_optimum_is_a_minimum_along_the_speed():
    w = 1000.0
    sol = ccm_opt.optimize_speed_and_radius(300.0, 50.0, A_MAX, 20.0, 200.0, "energy_time", w)
    for dv in (-0.5, 0.5):
        v = sol.speed + dv
        r = ccm_opt.optimize_radius(v, 300.0, 50.0, A_MAX, "energy_time", time_weight=w)
        assert r.cost > sol.cost


def test_pareto_front_trades_energy_for_time():
    front = ccm_opt.pareto_front(300.0, 50.0, A_MAX, 20.0, 100.0, n_points=8)
    assert len(front) == 8
    assert np.all(np.diff(front["speed"]) > 0)
    assert np.all(np.diff(front["energy"]) > 0)
    assert np.all(np.diff(front["duration"]) < 0)
    assert front["unique"].all()
    # each point flies the smallest admissible radius of its speed
    r_min = geometry.radius_bounds(front["speed"].to_numpy(), 300.0, 50.0, A_MAX)[0]
    np.testing.assert_allclose(front["r_sphere"], r_min, rtol=1e-6)
    assert front["speed"].iloc[0] == pytest.approx(20.0, rel=1e-6)


def test_infeasible_problem_is_a_result_not_an_error():
    sol = ccm_opt.optimize_speed_and_radius(100.0, 50.0, 1 * G0, 60.0, 200.0)
    assert not sol.feasible and not sol.success
    assert sol.status == "Infeasible_Limits" and math.isnan(sol.speed)
    assert "v_stall = 60 m/s" in sol.detail


@pytest.mark.parametrize(
    ("args", "kwargs", "parameter"),
    [
        ((40.0, 50.0, A_MAX, 20.0, 200.0), {}, "detection_distance"),
        ((300.0, -1.0, A_MAX, 20.0, 200.0), {}, "obstacle_radius"),
        ((300.0, 50.0, math.nan, 20.0, 200.0), {}, "a_max"),
        ((300.0, 50.0, A_MAX, 20.0, 10.0), {}, "v_max"),
        ((300.0, 50.0, A_MAX, [20.0, 30.0], 200.0), {}, "v_stall"),
        ((300.0, 50.0, A_MAX, 20.0, 200.0), {"objective": "speed"}, "objective"),
        ((300.0, 50.0, A_MAX, 20.0, 200.0), {"objective": "energy_time"}, "time_weight"),
        ((300.0, 50.0, A_MAX, 20.0, 200.0), {"time_weight": 5.0}, "time_weight"),
        ((300.0, 50.0, A_MAX, 20.0, 200.0), {"max_iter": -3}, "ipopt_options"),
    ],
)
def test_bad_input_is_refused(args, kwargs, parameter):
    with pytest.raises(InvalidParameterError) as err:
        ccm_opt.optimize_speed_and_radius(*args, **kwargs)
    assert err.value.parameter == parameter


def test_an_option_ipopt_does_not_have_is_a_type_error():
    with pytest.raises(TypeError, match="no_such_option"):
        ccm_opt.optimize_speed_and_radius(300.0, 50.0, A_MAX, 20.0, 200.0, no_such_option=3)


@pytest.mark.parametrize("n_points", [1, 2.5, True])
def test_pareto_front_needs_two_points(n_points):
    with pytest.raises(InvalidParameterError) as err:
        ccm_opt.pareto_front(300.0, 50.0, A_MAX, 20.0, 100.0, n_points=n_points)
    assert err.value.parameter == "n_points"


def test_pareto_front_refuses_an_infeasible_speed_range():
    with pytest.raises(InvalidParameterError) as err:
        ccm_opt.pareto_front(100.0, 50.0, 1 * G0, 60.0, 200.0)
    assert err.value.parameter == "v_stall"
