"""Reliability of the radius, joint and optimal-trajectory problems (issue 11): refusals before
any work, warm starts from the same encounter only, short status codes with the numbers in a
detail, quiet arithmetic at extreme inputs, progress bars and short reprs."""

from __future__ import annotations

import math
import re
import warnings
from decimal import Decimal, getcontext

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ccm_opt
from ccm_opt import G0, InvalidParameterError, Obstacle, Scenario, Vehicle
from ccm_opt._casadi import nlp_options
from ccm_opt.ocp import driver, methods
from ccm_opt.ocp.transcription import LocalSolution
from ccm_opt.optimize import joint, radius
from ccm_opt.optimize.results import STATUSES

A5 = 5 * G0


def encounter(r_obs=50.0, a_max=A5, dd=300.0, start=(0.0, 0.0, 0.0), r_sphere=157.0):
    return Scenario(
        list(start),
        [75, 0, 0],
        Obstacle([1100, 0, 0], r_obs),
        r_sphere,
        dd,
        vehicle=Vehicle(a_max=a_max),
    )


@pytest.fixture(scope="module")
def scenario():
    return encounter()


@pytest.fixture(scope="module")
def flown(scenario):
    return ccm_opt.simulate(scenario)


@pytest.fixture(scope="module")
def best(scenario, flown):
    return driver.optimal_avoidance(scenario, ccm=flown)


def no_work(monkeypatch):
    """Make every flight and every solver build fail loudly: a check must come first."""

    def refuse(*args, **kwargs):
        raise AssertionError("work started before the arguments were checked")

    monkeypatch.setattr(driver, "simulate", refuse)
    monkeypatch.setattr(methods, "solve_local", refuse)
    monkeypatch.setattr(radius, "_solver", refuse)
    monkeypatch.setattr(joint, "_solver", refuse)
    monkeypatch.setattr(joint, "optimize_speed_and_radius", refuse)


# ---------------------------------------------------------------------------------------------
# item 4: a CCM warm start belongs to the same encounter; feasibility is judged on the path


@pytest.mark.parametrize(
    ("other", "field"),
    [
        ({"start": (0.0, 0.0, 10.0)}, "start"),
        ({"r_obs": 40.0}, "obstacle.radius"),
        ({"a_max": 4 * G0}, "vehicle.a_max"),
        ({"dd": 320.0}, "detection_distance"),
    ],
)
def test_a_ccm_replay_of_another_encounter_is_refused(scenario, other, field, monkeypatch):
    foreign = ccm_opt.simulate(encounter(**other))
    no_work(monkeypatch)
    with pytest.raises(InvalidParameterError) as err:
        driver.optimal_avoidance(scenario, ccm=foreign)
    assert err.value.parameter == "ccm" and field in err.value.reason


@pytest.mark.parametrize("ccm", ["x", 3.0, object()])
def test_ccm_must_be_a_replay(scenario, ccm, monkeypatch):
    no_work(monkeypatch)
    with pytest.raises(InvalidParameterError) as err:
        driver.optimal_avoidance(scenario, ccm=ccm)
    assert err.value.parameter == "ccm"


def test_a_flight_path_is_not_a_ccm_replay(scenario, best):
    with pytest.raises(InvalidParameterError) as err:
        driver.optimal_avoidance(scenario, ccm=best.trajectory)  # the optimum's own path
    assert err.value.parameter == "ccm"


def test_a_replay_with_another_radius_is_the_same_encounter(scenario):
    # the radius chooses the CCM maneuver (whose rejoin point the optimum keeps), not the
    # encounter: compare_with_optimal warm-starts from the energy-optimal radius this way
    wider = ccm_opt.simulate(scenario.replace(r_sphere=180.0))
    sol = driver.optimal_avoidance(scenario, ccm=wider)
    assert sol.feasible and sol.ccm is wider


def test_a_converged_path_that_hits_the_obstacle_is_not_feasible(scenario, flown, monkeypatch):
    # what a wrong problem gives: Ipopt "succeeds" on the straight line through the obstacle
    def straight(speed, a_max, obstacle, r_obs, length, dims, guess, n, *args, **kwargs):
        zeros = np.zeros((dims, n + 1))
        return LocalSolution(
            x=np.linspace(0.0, length, n + 1),
            y=zeros,
            q=zeros,
            u=zeros,
            energy=0.0,
            duration=length / speed,
            status="Solve_Succeeded",
            success=True,
            iterations=1,
            stats={},
            lam_dynamics=zeros,
        )

    monkeypatch.setattr(methods, "solve_local", straight)
    sol = driver.optimal_avoidance(scenario, ccm=flown)
    assert not sol.feasible and sol.status == "Constraints_Violated"
    assert "inside its radius 50 m" in sol.detail
    assert sol.min_distance == pytest.approx(0.0, abs=1e-6)  # through the center
    assert sol.clearance == pytest.approx(-50.0, abs=1e-6)


def test_a_good_path_passes_the_checks(best):
    assert best.feasible and best.status == "Solve_Succeeded" and best.detail == ""
    assert best.status in driver.STATUSES


# ---------------------------------------------------------------------------------------------
# item 11: every argument of optimal_avoidance checked, Ipopt options vetted, before any work


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"max_duration": "5"}, "max_duration"),
        ({"max_duration": True}, "max_duration"),
        ({"max_duration": math.nan}, "max_duration"),
        ({"n_intervals": 40.0}, "n_intervals"),
        ({"clearance_samples": "8"}, "clearance_samples"),
        ({"progress": "yes"}, "progress"),
        ({"max_iter": -3}, "ipopt_options"),
    ],
)
def test_bad_arguments_are_refused_before_any_work(scenario, kwargs, name, monkeypatch):
    no_work(monkeypatch)
    with pytest.raises(InvalidParameterError) as err:
        driver.optimal_avoidance(scenario, **kwargs)
    assert err.value.parameter == name


def test_numpy_integers_are_whole_numbers(scenario, flown, best):
    # the defaults given as numpy integers (40 intervals, 16 clearance samples each)
    sol = driver.optimal_avoidance(
        scenario, ccm=flown, n_intervals=np.int64(40), clearance_samples=np.int32(16)
    )
    assert sol.feasible and sol.energy == best.energy


# ---------------------------------------------------------------------------------------------
# item 12: unknown keywords are TypeErrors naming the function's own keywords, before a solve

CALLS = {
    "optimize_radius": (ccm_opt.optimize_radius, (75.0, 300.0, 50.0, A5), "grid_step"),
    "optimize_radius_batch": (ccm_opt.optimize_radius_batch, (75.0, 300.0, 50.0, A5), "threads"),
    "optimize_speed_and_radius": (
        ccm_opt.optimize_speed_and_radius,
        (300.0, 50.0, A5, 20.0, 200.0),
        "time_weight",
    ),
    "pareto_front": (ccm_opt.pareto_front, (300.0, 50.0, A5, 20.0, 100.0), "n_points"),
    "optimal_avoidance": (driver.optimal_avoidance, (encounter(),), "n_intervals"),
    "compare_with_optimal": (driver.compare_with_optimal, (encounter(),), "n_intervals"),
}


@pytest.mark.parametrize("function", list(CALLS))
def test_a_misspelled_keyword_is_a_type_error_before_any_solve(function, monkeypatch):
    call, args, own = CALLS[function]
    no_work(monkeypatch)
    with pytest.raises(TypeError) as err:
        call(*args, n=0)
    text = str(err.value)
    assert text.startswith(f"{function}() got an unexpected keyword argument 'n'")
    assert own in text and "ipopt option" in text


@pytest.mark.parametrize("method", ["closed_form", "grid"])
def test_a_misspelled_keyword_is_a_type_error_with_every_method(method):
    with pytest.raises(TypeError, match=r"'gird_step'.*grid_step"):
        ccm_opt.optimize_radius(75.0, 300.0, 50.0, A5, method=method, gird_step=1.0)
    with pytest.raises(InvalidParameterError) as err:  # a real Ipopt option, misplaced
        ccm_opt.optimize_radius(75.0, 300.0, 50.0, A5, method=method, tol=1e-9)
    assert err.value.parameter == "ipopt_options"


def test_the_pareto_front_names_n_points():
    with pytest.raises(TypeError, match="n_points"):
        ccm_opt.pareto_front(300.0, 50.0, A5, 20.0, 100.0, n=0)


@pytest.mark.parametrize("value", [[1e-3], {"a": 1}, np.array([1e-3])])
def test_an_option_of_the_wrong_kind_names_the_option(value):
    # not "unhashable type" from the cache of vetted options
    with pytest.raises(InvalidParameterError) as err:
        ccm_opt.optimize_radius(75.0, 300.0, 50.0, A5, dual_inf_tol=value)
    assert err.value.parameter == "ipopt_options" and "dual_inf_tol" in err.value.reason


def test_options_are_cached_in_a_canonical_form():
    plain = nlp_options("ipopt", {"print_level": 0}, {"tol": 1e-9, "max_iter": 50})
    numpy = nlp_options(
        "ipopt", {"print_level": 0}, {"tol": np.float64(1e-9), "max_iter": np.int64(50)}
    )
    # the registry's silence (print_level, sb) under the problem's defaults and the user's
    assert plain == numpy == (("max_iter", 50), ("print_level", 0), ("sb", "yes"), ("tol", 1e-9))
    assert all(type(v) in (int, float, str) for _, v in numpy)  # no numpy scalar kept


# ---------------------------------------------------------------------------------------------
# item 14: no overflow leaks, no digits lost in R_max


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"speed": 1e308}, "speed"),
        ({"speed": 1e-60}, "speed"),
        ({"a_max": 1e-300}, "a_max"),
        ({"a_max": 1e200}, "a_max"),
        ({"detection_distance": 1e300}, "detection_distance"),
    ],
)
def test_inputs_outside_the_range_are_refused_quietly(kwargs, name):
    args = {"speed": 75.0, "detection_distance": 300.0, "obstacle_radius": 50.0, "a_max": A5}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InvalidParameterError) as err:
            ccm_opt.optimize_radius(**{**args, **kwargs})
    assert err.value.parameter == name and "INPUT_RANGE" in err.value.reason


def r_max_exact(v, dd, a_max):
    """-k + sqrt(k**2 + dd**2) with k = V**2 / a_max, in 60-digit decimal arithmetic."""
    getcontext().prec = 60
    k = Decimal(v) ** 2 / Decimal(a_max)
    return float(-k + (k * k + Decimal(dd) ** 2).sqrt())


@pytest.mark.parametrize("a_max", [1e-10, 1e-6, 1e-2, A5, 1e6])
def test_r_max_keeps_its_digits(a_max):
    r_max = ccm_opt.geometry.radius_bounds(75.0, 300.0, 50.0, a_max)[3]
    assert r_max == pytest.approx(r_max_exact(75.0, 300.0, a_max), rel=1e-14)


def test_a_tiny_a_max_reports_the_radius_it_allows():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = ccm_opt.optimize_radius(75.0, 300.0, 50.0, 1e-10)
    assert sol.status == "Infeasible_Limits"
    shown = float(re.search(r"r_sphere <= (\S+) m", sol.detail).group(1))
    assert shown == pytest.approx(r_max_exact(75.0, 300.0, 1e-10), rel=1e-5)  # 8e-10 m, not 0


@st.composite
def extreme_cases(draw):
    """Any magnitudes of INPUT_RANGE, the obstacle smaller than the detection distance."""
    v, e_dd, a_max = (draw(st.floats(-50.0, 50.0)) for _ in range(3))
    e_dd = max(e_dd, -49.0)
    e_ro = draw(st.floats(-50.0, e_dd - 0.5))
    return 10.0**v, 10.0**e_dd, 10.0**e_ro, 10.0**a_max


@settings(max_examples=25, deadline=None)
@given(case=extreme_cases(), method=st.sampled_from(radius.METHODS[:2]))
def test_any_case_in_the_range_is_an_answer_without_warnings(case, method):
    v, dd, ro, a_max = case
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = ccm_opt.optimize_radius(v, dd, ro, a_max, method=method)
    assert sol.status in STATUSES
    if sol.feasible:
        assert sol.r_min <= sol.r_sphere <= sol.r_max and math.isfinite(sol.cost)
    else:
        assert sol.status == "Infeasible_Limits" and "inf" not in sol.detail


@pytest.mark.parametrize(("length", "time"), [(1e20, 1.0), (1e-20, 1e-20), (1e-15, 1e10)])
@pytest.mark.parametrize("objective", ["thesis", "energy"])
def test_the_optimum_scales_with_the_units(length, time, objective):
    # in units of `length` metres and `time` seconds the case is Table 5's 300 m row, so
    # the radius is that row's times `length` (Eq. 6.13 and both costs are homogeneous)
    base = ccm_opt.optimize_radius(75.0, 300.0, 50.0, A5, objective=objective)
    speed, accel = length / time, length / time**2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = ccm_opt.optimize_radius(
            75.0 * speed, 300.0 * length, 50.0 * length, A5 * accel, objective=objective
        )
    assert sol.success and sol.active == base.active
    assert sol.r_sphere == pytest.approx(base.r_sphere * length, rel=1e-9)


# ---------------------------------------------------------------------------------------------
# item 16: short codes, details, progress, a short repr, one meaning of clearance


def test_batch_status_is_a_few_categorical_codes():
    v = np.linspace(20.0, 150.0, 400)  # from easy to impossible at dd = 200 m
    df = ccm_opt.optimize_radius_batch(v, 200.0, 50.0, A5, threads=1)
    assert isinstance(df["status"].dtype, pd.CategoricalDtype)
    # the case is infeasible when V**2 / a_max exceeds R_max (Eq. 6.13), which it does
    # beyond V = sqrt(a_max dd / sqrt(3)) at dd = 200 m and r_obstacle = 50 m
    infeasible = (v**2 / A5 > 200.0 / math.sqrt(3)).tolist()
    assert (df["status"] == "Infeasible_Limits").tolist() == infeasible
    infeasible = df["status"] == "Infeasible_Limits"
    assert df["status"].value_counts().to_dict() == {
        "Solve_Succeeded": (~infeasible).sum(),
        "Infeasible_Limits": infeasible.sum(),
    }
    # the numbers of each case are in its detail, which has as many values as cases
    assert df.loc[infeasible, "detail"].nunique() == infeasible.sum() > 100
    assert (df.loc[~infeasible, "detail"] == "").all()
    assert list(df.columns).index("detail") == list(df.columns).index("status") + 1


def test_a_solution_frame_has_a_categorical_status():
    frame = ccm_opt.optimize_radius(75.0, 100.0, 50.0, A5).to_dataframe()
    assert isinstance(frame["status"].dtype, pd.CategoricalDtype)
    assert frame["status"].iloc[0] == "Infeasible_Limits"


def test_batch_progress_bar(capsys):
    ccm_opt.optimize_radius_batch(75.0, np.arange(200.0, 1200.0, 100.0), 50.0, A5, progress=True)
    shown = capsys.readouterr().err
    assert "optimize_radius_batch" in shown and "10/10" in shown
    ccm_opt.optimize_radius_batch(75.0, 300.0, 50.0, A5)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("progress", ["yes", 1, None])
def test_batch_progress_is_a_bool(progress):
    with pytest.raises(InvalidParameterError) as err:
        ccm_opt.optimize_radius_batch(75.0, 300.0, 50.0, A5, progress=progress)
    assert err.value.parameter == "progress"


def test_optimal_progress_counts_ipopt_iterations(scenario, flown, capsys):
    sol = driver.optimal_avoidance(scenario, ccm=flown, progress=True)
    shown = capsys.readouterr().err
    counts = [int(n) for n in re.findall(r"iterations\): (\d+)it ", shown)]
    assert "Ipopt iterations" in shown and counts
    # one call at each iteration, the starting point included
    assert sol.iterations <= counts[-1] <= sol.iterations + 3


def test_optimal_repr_is_short(best):
    text = repr(best)
    assert len(text) < 200 and "array" not in text
    for part in ("Solve_Succeeded", f"{best.energy:.6g}", "n_intervals=40"):
        assert part in text


def test_old_clearance_names_are_deprecated_aliases(best):
    with pytest.warns(DeprecationWarning, match="min_distance"):
        assert best.min_clearance == best.min_distance
    with pytest.warns(DeprecationWarning, match="resimulated_min_distance"):
        assert best.resimulated_clearance == best.resimulated_min_distance
    # clearance means what metrics().clearance means: past the (physical) radius
    assert best.clearance == pytest.approx(best.trajectory.metrics().clearance, abs=1e-9)
    assert best.clearance == pytest.approx(best.min_distance - 50.0)
