"""The avoidance radius for a vehicle that lags: the lag's loss as a constraint (Ipopt)."""

import math

import numpy as np
import pytest

import ccm_opt
from ccm_opt import G0, FirstOrderLag, InvalidParameterError, Obstacle, ReactiveGuidance, Scenario
from ccm_opt.models.geometry import r2
from ccm_opt.models.lag import lag_clearance_loss
from ccm_opt.optimize.vehicle import VEHICLE_CONSTRAINTS, optimize_radius_for_vehicle

CASES = [(30.0, 150.0, 40.0), (75.0, 300.0, 50.0), (30.0, 150.0, 10.0), (50.0, 400.0, 120.0)]


@pytest.mark.parametrize("objective", ["thesis", "energy"])
@pytest.mark.parametrize("case", CASES)
def test_no_lag_is_the_thesis_problem(case, objective):
    mine = optimize_radius_for_vehicle(*case, 5 * G0, 0.0, objective)
    today = ccm_opt.optimize_radius(*case, 5 * G0, objective=objective)
    assert mine.feasible == today.feasible
    assert mine.r_sphere == pytest.approx(today.r_sphere, rel=1e-9)


def brute_force(v, dd, ro, am, lead, objective):
    """The least cost on a 400,001-point grid of the feasible radii."""
    rs = np.linspace(1e-6, dd, 400_001)
    loss = np.ravel(lag_clearance_loss(v, lead, dd, rs)[0])
    with np.errstate(divide="ignore"):  # R2 = 0 at R = dd: an infinite acceleration
        ok = (v**2 / rs <= am) & (v**2 / np.ravel(r2(dd, rs)) <= am) & (rs - loss >= ro)
    cost = np.ravel(ccm_opt.OBJECTIVES[objective](v, dd, rs, 0.0))
    k = np.flatnonzero(ok)[np.argmin(cost[ok])]
    return rs[k], rs[1] - rs[0]


@pytest.mark.parametrize("objective", ["thesis", "energy"])
@pytest.mark.parametrize("case", CASES)
def test_with_a_lag_against_brute_force_and_its_certificate(case, objective):
    sol = optimize_radius_for_vehicle(*case, 5 * G0, 0.2, objective)
    assert sol.feasible and sol.status == "Solve_Succeeded"
    best, step = brute_force(*case, 5 * G0, 0.2, objective)
    assert sol.r_sphere == pytest.approx(best, abs=2 * step)
    assert sol.kept >= case[2] * (1 - 1e-9)
    assert sol.stationarity < 1e-8
    assert set(sol.multipliers) == set(VEHICLE_CONSTRAINTS)
    assert all(m >= 0 for m in sol.multipliers.values())


def test_the_lag_constraint_binds_with_its_price():
    # the energy objective wants the smallest radius: the lagged obstacle constraint sets it
    v, dd, ro, am, lead = 30.0, 150.0, 40.0, 5 * G0, 0.2
    sol = optimize_radius_for_vehicle(v, dd, ro, am, lead, "energy")
    assert sol.kept == pytest.approx(ro, rel=1e-9) and sol.multipliers["obstacle_lagged"] > 0
    # the price is the cost's sensitivity to the radius that must be kept (envelope theorem)
    up = optimize_radius_for_vehicle(v, dd, ro + 1e-3, am, lead, "energy")
    assert (up.cost - sol.cost) / 1e-3 == pytest.approx(sol.multipliers["obstacle_lagged"],
                                                       rel=1e-3)  # fmt: skip


def test_the_lagging_vehicle_flown_at_that_radius_keeps_the_obstacle_to_second_order():
    v, dd, ro, am, tau = 30.0, 150.0, 40.0, 5 * G0, 0.02
    sol = optimize_radius_for_vehicle(v, dd, ro, am, tau, "energy")
    s = Scenario([0, 0, 0], [v, 0, 0], Obstacle([400, 0, 0], ro), sol.r_sphere, dd)
    flown = ccm_opt.simulate(s, guidance=ReactiveGuidance(s, dynamics=FirstOrderLag(tau)))
    first_order = v * tau  # what an unsized radius would lose, at most
    assert abs(flown.metrics().separation) < 0.05 * first_order


def test_infeasible_limits_are_a_result():
    sol = optimize_radius_for_vehicle(75.0, 100.0, 50.0, 5 * G0, 0.1)
    assert not sol.feasible and sol.status == "Infeasible_Limits" and math.isnan(sol.r_sphere)


@pytest.mark.parametrize(
    ("args", "name"),
    [((0.0, 150.0, 40.0, 49.0, 0.1), "speed"), ((30.0, 150.0, 40.0, 49.0, -0.1), "lead"),
     ((30.0, 30.0, 40.0, 49.0, 0.1), "detection_distance"),
     ((30.0, 150.0, 40.0, 0.0, 0.1), "a_max")],
)  # fmt: skip
def test_bad_input_is_refused_naming_it(args, name):
    with pytest.raises(InvalidParameterError) as err:
        optimize_radius_for_vehicle(*args)
    assert err.value.parameter == name
    with pytest.raises(InvalidParameterError):
        optimize_radius_for_vehicle(30.0, 150.0, 40.0, 49.0, 0.1, objective="time")


def test_an_optimal_sphere_for_a_lagging_vehicle_is_sized_with_the_lag():
    lag = FirstOrderLag(0.02)
    vehicle = ccm_opt.Vehicle(a_max=5 * G0, dynamics=lag)
    s = Scenario([0, 0, 0], [30, 0, 0], Obstacle([400, 0, 0], 40.0), "optimal", 150.0,
                 vehicle=vehicle, objective="energy")  # fmt: skip
    sized = ccm_opt.resolve_radius(s)
    expected = optimize_radius_for_vehicle(30.0, 150.0, 40.0, 5 * G0, lag.lead, "energy")
    assert sized.r_sphere == pytest.approx(expected.r_sphere, rel=1e-12)
    assert sized.r_sphere > 40.0  # larger than the obstacle: the lag's loss is paid for
    flown = ccm_opt.simulate(s)  # the scenario's vehicle flies its own lag
    assert flown.metrics().separation > -0.05 * 30.0 * 0.02
