"""Direct experimentation: simulated cases measured on the trajectory, against the closed form
and against the optimizer (to the grid's resolution)."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pandas as pd
import pytest

import ccm_opt
from ccm_opt import geometry
from ccm_opt.errors import InvalidParameterError
from ccm_opt.studies.experiment import COLUMNS, LIMITS, direct_experimentation, simulate_cases

G0 = ccm_opt.G0
A_MAX = 5 * G0
REL = 1e-7  # the replay's integrator runs at 1e-10; measured values agree far below this


def _close(measured, exact, rel=REL):
    return abs(measured - exact) <= rel * abs(exact)


@pytest.mark.parametrize(
    ("speed", "dd", "rs"), [(75.0, 300.0, 157.0), (30.0, 75.0, 50.0), (20.0, 200.0, 104.0)]
)
def test_measured_values_match_the_closed_form(speed, dd, rs):
    row = simulate_cases(speed, dd, rs, 10.0, 1e6).iloc[0]
    _, _, _, duration, a_lat, *_ = geometry.maneuver(speed, dd, rs)
    assert row["status"] == "Simulated" and row["feasible"]
    assert _close(row["a_region2"], a_lat[1]) and _close(row["a_region13"], a_lat[0])
    assert _close(row["cost"], geometry.pointwise_cost(speed, dd, rs))
    assert _close(row["energy"], geometry.energy_integral(speed, dd, rs), 1e-6)
    assert _close(row["duration"], duration.sum(), 1e-6)
    assert _close(row["min_distance"], rs, 1e-6)
    assert list(simulate_cases(speed, dd, rs, 10.0, 1e6).columns) == COLUMNS


def test_energy_objectives_measure_the_integral_and_the_price_on_time():
    energy = simulate_cases(40.0, 300.0, 150.0, 50.0, A_MAX, objective="energy").iloc[0]
    priced = simulate_cases(
        40.0, 300.0, 150.0, 50.0, A_MAX, objective="energy_time", time_weight=100.0
    ).iloc[0]
    assert energy["cost"] == energy["energy"]
    assert _close(priced["cost"], energy["energy"] + 100.0 * energy["duration"], 1e-12)
    assert _close(energy["cost"], geometry.energy_integral(40.0, 300.0, 150.0), 1e-6)


@pytest.mark.parametrize(
    ("rs", "limit", "status"),
    [
        (100.0, "a_region2", "Infeasible_Limits"),  # V^2/R = 56 m/s^2 > 5 g
        (230.0, "a_region13", "Infeasible_Limits"),  # above R_max = 206.5 m
        (40.0, "a_region2,obstacle", "Infeasible_Limits"),  # inside the obstacle too
        (300.0, "detection", "Not_Flown"),
        (400.0, "detection", "Not_Flown"),
    ],
)
def test_limits_are_measured_and_named(rs, limit, status):
    row = simulate_cases(75.0, 300.0, rs, 50.0, A_MAX).iloc[0]
    assert not row["feasible"]
    assert row["limit"] == limit
    assert row["status"] == status
    for name in limit.split(","):
        assert LIMITS[name] in row["detail"]


def test_obstacle_limit_is_the_closest_approach_on_the_trajectory():
    # a_max out of the way: only the physical radius can be broken
    rows = simulate_cases(30.0, 300.0, [49.0, 50.0, 51.0], 50.0, 1e6)
    assert rows["limit"].tolist() == ["obstacle", "", ""]
    assert rows["min_distance"].tolist() == pytest.approx([49.0, 50.0, 51.0], rel=1e-8)


@pytest.fixture(scope="module")
def table7_like():
    """Speeds across Table 7's range (dd = 200 m), radii on a 1 m grid around the bounds."""
    speeds = [20.0, 60.0, 75.0, 90.0]
    return direct_experimentation(speeds, np.arange(50.0, 201.0), 200.0, 50.0, A_MAX)


def test_best_radius_agrees_with_the_optimizer_to_the_grid_resolution(table7_like):
    best = table7_like.best_per_speed
    for speed, row in best.iterrows():
        kkt = ccm_opt.optimize_radius(speed, 200.0, 50.0, A_MAX)
        grid = ccm_opt.optimize_radius(speed, 200.0, 50.0, A_MAX, method="grid")
        assert bool(row["feasible"]) == kkt.feasible
        if not kkt.feasible:
            assert math.isnan(row["r_sphere"]) and row["n_feasible"] == 0
            continue
        assert row["r_sphere"] == grid.r_sphere  # the same 1 m grid point
        assert abs(row["r_sphere"] - kkt.r_sphere) <= 1.0
        assert row["cost"] >= kkt.cost * (1 - 1e-9)  # the optimum is at least as cheap
        assert _close(row["cost"], grid.cost)
        if kkt.active == "lower":
            assert row["r_sphere"] == math.ceil(kkt.r_min)


def test_feasible_radii_are_the_admissible_range(table7_like):
    cases = table7_like.cases
    for speed, group in cases.groupby("speed"):
        lo, hi, _, _ = geometry.radius_bounds(speed, 200.0, 50.0, A_MAX)
        expected = (group["r_sphere"] >= lo) & (group["r_sphere"] <= hi)
        assert (group["feasible"] == expected).all()


def test_best_overall_is_the_slowest_speed_for_the_thesis_cost(table7_like):
    best = table7_like.best
    assert best["speed"] == 20.0 and best["r_sphere"] == 105.0
    assert table7_like.cases["best"].sum() == 3  # one per feasible speed (90 m/s has none)


def test_energy_objective_picks_the_smallest_admissible_radius():
    res = direct_experimentation(
        [40.0, 60.0], np.arange(45.0, 90.0), 300.0, 50.0, A_MAX, objective="energy"
    )
    for speed, row in res.best_per_speed.iterrows():
        sol = ccm_opt.optimize_radius(speed, 300.0, 50.0, A_MAX, objective="energy")
        assert row["r_sphere"] == math.ceil(sol.r_sphere - 1e-9)


def test_a_failing_simulation_is_recorded_and_the_others_go_on(monkeypatch):
    """On the single-case replay (the batch engine records a failure as a status)."""
    sim = importlib.import_module("ccm_opt.studies.experiment")  # where the cases are flown

    real = sim.simulate

    def flaky(scenario, *args, **kwargs):
        if scenario.r_sphere == 160.0:
            raise RuntimeError("integrator blew up")
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(sim, "simulate", flaky)
    rows = simulate_cases(75.0, 300.0, [150.0, 160.0, 170.0], 50.0, A_MAX, engine="single")
    assert rows["status"].tolist() == ["Simulated", "Failed", "Simulated"]
    assert rows["detail"].tolist() == ["", "RuntimeError: integrator blew up", ""]
    assert not rows["feasible"][1]


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"speeds": []}, "speeds"),
        ({"speeds": [75.0, np.nan]}, "speeds"),
        ({"radii": [150.0, -1.0]}, "radii"),
        ({"radii": [150.0, 150.0]}, "radii"),
        ({"radii": [[150.0]]}, "radii"),
        ({"detection_distance": 40.0}, "detection_distance"),
        ({"detection_distance": [300.0, 400.0]}, "detection_distance"),
        ({"a_max": math.inf}, "a_max"),
        ({"objective": "fuel"}, "objective"),
        ({"objective": "energy_time"}, "time_weight"),
        ({"time_weight": 3.0}, "time_weight"),
        ({"limit_tol": -1.0}, "limit_tol"),
    ],
)
def test_bad_input_is_refused_before_any_simulation(kwargs, parameter):
    args = {
        "speeds": [75.0],
        "radii": [150.0],
        "detection_distance": 300.0,
        "obstacle_radius": 50.0,
        "a_max": A_MAX,
        **kwargs,
    }
    with pytest.raises(InvalidParameterError) as err:
        direct_experimentation(**args)
    assert err.value.parameter == parameter


def test_unknown_integrator_option_is_refused():
    with pytest.raises(TypeError, match="no_such_option"):
        simulate_cases(75.0, 300.0, 150.0, 50.0, A_MAX, no_such_option=1)


def test_the_engines_give_the_same_rows_to_the_integrators_tolerance():
    cases = (np.array([40.0, 75.0, 120.0]), 300.0, np.array([120.0, 157.0, 299.0]), 50.0, A_MAX)
    batch = simulate_cases(*cases)
    single = simulate_cases(*cases, engine="single")
    pd.testing.assert_frame_equal(
        batch.drop(
            columns=["a_region2", "a_region13", "min_distance", "energy", "duration", "cost"]
        ),
        single.drop(
            columns=["a_region2", "a_region13", "min_distance", "energy", "duration", "cost"]
        ),
    )
    for key in ("a_region2", "a_region13", "min_distance", "energy", "duration", "cost"):
        np.testing.assert_allclose(batch[key], single[key], rtol=1e-6, atol=1e-6)


def test_integrator_options_choose_the_single_case_replay_and_refuse_the_batch():
    with pytest.raises(InvalidParameterError, match="engine"):
        simulate_cases(75.0, 300.0, 157.0, 50.0, A_MAX, engine="batch", reltol=1e-8)
    with pytest.raises(InvalidParameterError, match="engine"):
        simulate_cases(75.0, 300.0, 157.0, 50.0, A_MAX, engine="both")
    row = simulate_cases(75.0, 300.0, 157.0, 50.0, A_MAX, reltol=1e-8)
    assert row["status"].tolist() == ["Simulated"]
