"""The planning margin by shooting: a vehicle with dynamics keeps the sphere where it can."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ccm_opt
from ccm_opt import (
    CoordinatedTurn,
    FirstOrderLag,
    InvalidParameterError,
    JerkLimited,
    Obstacle,
    ReactiveGuidance,
    Scenario,
    SecondOrderLag,
    Vehicle,
    keep_sphere,
    thesis,
)
from ccm_opt.sim.keeping import KEEPING_STATUSES, UNFINISHED, flown_min_distance


def encounter(v, dd, r, side, model, a_max=math.inf):
    along = math.sqrt(dd**2 - side**2)
    vehicle = Vehicle(a_max=a_max, dynamics=model)
    return Scenario(
        [0, 0, 0], [v, 0, 0], Obstacle([along + 200.0, side, 0]), r, dd, vehicle=vehicle
    )


def finely_flown(s, k, factor=10):
    """The least sampled distance of the same law flown with a step ``factor`` times finer."""
    law = ReactiveGuidance(s, anticipate=True, margin=k.margin)
    dt = s.r_sphere / (500 * factor * s.speed)
    traj = ccm_opt.simulate(s, guidance=law, dt=dt)
    return float(traj.obstacle_distances[:, 0].min())


def test_the_ideal_vehicle_needs_no_margin():
    s = thesis.scenario(1)
    k = keep_sphere(s)
    assert (k.status, k.margin, k.iterations) == ("ok", 0.0, 1)
    assert k.min_distance == pytest.approx(s.r_sphere, rel=1e-9)


def test_the_margin_with_a_zero_width_is_the_law_of_today():
    s = encounter(30.0, 150.0, 50.0, 10.0, FirstOrderLag(0.05))
    plain = ccm_opt.simulate(s, guidance=ReactiveGuidance(s, anticipate=True))
    zero = ccm_opt.simulate(s, guidance=ReactiveGuidance(s, anticipate=True, margin=0.0))
    np.testing.assert_array_equal(plain.position, zero.position)


def test_a_lag_on_table_1_is_closed_in_a_few_replays():
    s = thesis.scenario(1, vehicle=Vehicle(dynamics=FirstOrderLag(0.05)))
    # without it the anticipating law cuts 0.083 m into the sphere (second order)
    cut = s.r_sphere - flown_min_distance(
        ccm_opt.simulate(
            s, guidance=ReactiveGuidance(s, anticipate=True), dt=s.r_sphere / (500 * s.speed)
        )
    )
    assert 0.05 < cut < 0.12
    k = keep_sphere(s)
    assert k.status == "ok" and k.iterations <= 4
    assert k.margin == pytest.approx(cut, rel=0.05)  # d'(m) = 1 + O(lead / T)
    assert finely_flown(s, k) >= s.r_sphere * (1 - 1e-6)
    assert k.trajectory.metrics().min_distance >= s.r_sphere * (1 - 1e-6)


def test_the_refined_distance_agrees_with_a_finer_replay():
    s = encounter(40.0, 160.0, 60.0, -12.0, SecondOrderLag(15.0, 0.8))
    law = ReactiveGuidance(s, anticipate=True)
    coarse = flown_min_distance(ccm_opt.simulate(s, guidance=law, dt=60.0 / (500 * 40.0)))
    law = ReactiveGuidance(s, anticipate=True)
    fine = ccm_opt.simulate(s, guidance=law, dt=60.0 / (20_000 * 40.0))
    assert coarse == pytest.approx(float(fine.obstacle_distances[:, 0].min()), abs=1e-9 * 60)


def test_the_thesiss_law_is_closed_too():
    s = encounter(30.0, 150.0, 50.0, 0.0, FirstOrderLag(0.05))
    k = keep_sphere(s, anticipate=False)
    # the first-order loss V tau sin(chi1), sin(chi1) = 2 dd R / (dd^2 + R^2) = 0.6
    assert k.status == "ok"
    assert k.margin == pytest.approx(30 * 0.05 * 0.6, rel=0.05)


def test_a_vehicle_that_cannot_turn_in_time_is_reported_with_its_shortfall():
    # Table 1 asks 5.87 g within 0.87 s; rolling at 1 rad/s the vehicle cuts ~37 m in
    s = thesis.scenario(1, vehicle=Vehicle(dynamics=CoordinatedTurn(1.0)))
    k = keep_sphere(s)
    assert k.status == "Cannot_Keep_Sphere"
    assert k.shortfall == pytest.approx(s.r_sphere - k.min_distance)
    assert k.shortfall > 30.0
    assert k.trajectory.status != "ok"


def test_a_limit_on_the_acceleration_bounds_the_margin():
    # the widened sphere needs more acceleration in regions 1 and 3 (R2 shrinks)
    s = encounter(30.0, 150.0, 50.0, 0.0, FirstOrderLag(0.2), a_max=2.0 * 9.80665)
    plan = ccm_opt.simulate(s).plan
    assert max(plan.a_lat) < 2.0 * 9.80665  # the ideal plan is within the limit
    k = keep_sphere(s)
    assert k.status in KEEPING_STATUSES
    if k.status == "Cannot_Keep_Sphere":
        law = ReactiveGuidance(s, anticipate=True, margin=k.margin + 2e-4 * s.r_sphere)
        ccm_opt.simulate(s, guidance=law)
        assert max(law.plan.a_lat) > 2.0 * 9.80665


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"rtol": 0.0}, "rtol"),
        ({"rtol": 0.01}, "rtol"),
        ({"max_iter": 1}, "max_iter"),
        ({"guidance": None}, "guidance"),
    ],
)
def test_bad_input_is_refused_by_name(kwargs, name):
    s = thesis.scenario(1, vehicle=Vehicle(dynamics=FirstOrderLag(0.05)))
    with pytest.raises(InvalidParameterError, match=name):
        keep_sphere(s, **kwargs)


def test_a_moving_obstacle_or_a_field_is_refused():
    from ccm_opt import ConstantVelocity

    s = Scenario(
        [0, 0, 0],
        [30, 0, 0],
        Obstacle([300, 0, 0], motion=ConstantVelocity([-5, 0, 0])),
        50.0,
        150.0,
    )
    with pytest.raises(InvalidParameterError, match=r"scenario\.obstacle"):
        keep_sphere(s)
    field = Scenario(
        [0, 0, 0],
        [30, 0, 0],
        None,
        20.0,
        80.0,
        obstacles=[Obstacle([300, 0, 0]), Obstacle([600, 50, 0])],
    )
    with pytest.raises(InvalidParameterError, match="scenario"):
        keep_sphere(field)
    with pytest.raises(InvalidParameterError, match="margin"):
        ReactiveGuidance(thesis.scenario(1), margin=-1.0)


MODELS = st.one_of(
    st.builds(FirstOrderLag, st.floats(0.005, 0.1)),
    st.builds(SecondOrderLag, st.floats(10.0, 40.0), st.floats(0.6, 1.2)),
    st.builds(JerkLimited, st.floats(1500.0, 5000.0), st.floats(0.005, 0.05)),
)


@settings(max_examples=12, deadline=None, derandomize=True)
@given(
    v=st.floats(20.0, 70.0),
    ratio=st.floats(1.5, 4.0),
    r=st.floats(30.0, 120.0),
    side=st.floats(-0.8, 0.8),
    model=MODELS,
)
def test_property_where_the_result_says_kept_the_flown_path_keeps_the_sphere(
    v, ratio, r, side, model
):
    s = encounter(v, ratio * r, r, side * r, model)
    k = keep_sphere(s)
    assert k.status in KEEPING_STATUSES
    if k.status == "ok":
        # an independent replay, ten times finer, without the refinement
        assert finely_flown(s, k) >= r * (1 - 1e-6)
        assert k.margin >= 0.0
    else:
        assert k.shortfall == pytest.approx(r - k.min_distance) and k.shortfall > 0


def test_the_command_line_flies_the_margin(capsys):
    from ccm_opt.cli import main

    assert (
        main(
            [
                "simulate",
                "--scenario",
                "thesis-1",
                "--dynamics",
                "lag:0.05",
                "--anticipate",
                "--keep-sphere",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    k = keep_sphere(thesis.scenario(1), dynamics=FirstOrderLag(0.05))
    assert f"margin     {k.margin:.6g} m planned beyond r_sphere (ok" in out
    assert main(["simulate", "--scenario", "thesis-1", "--keep-sphere"]) == 2
    assert "--keep-sphere" in capsys.readouterr().err


def test_a_margin_that_changes_nothing_is_reported_not_divided_by():
    # Table 2 turns in the vertical plane; a bank-to-turn flies no vertical acceleration, so
    # no margin moves the flight: the secant's slope is zero
    s = thesis.scenario(2, vehicle=Vehicle(dynamics=CoordinatedTurn(3.0, 6.0)))
    for anticipate in (True, False):
        k = keep_sphere(s, anticipate=anticipate)
        assert k.status == "Cannot_Keep_Sphere" and k.shortfall > 0.9 * s.r_sphere


def test_a_replay_cut_short_by_t_final_keeps_nothing():
    # t_final = 4 s ends the flight in region 1: the closest approach is not flown
    s = thesis.scenario(1, vehicle=Vehicle(dynamics=FirstOrderLag(0.05)))
    k = keep_sphere(s, t_final=4.0)
    assert k.status == "Simulation_Incomplete" and not k.kept
    assert k.status in KEEPING_STATUSES and k.status in UNFINISHED
    assert (k.margin, k.iterations) == (0.0, 1)
    assert math.isnan(k.min_distance) and math.isnan(k.shortfall)
    assert "t_final=4 s came before the rejoin" in k.detail
    assert k.to_dict()["detail"] == k.detail


def test_a_flight_stopped_before_its_rejoin_is_not_measured_either():
    # 5.5 s: past the least sample so far, but region 2 may still come closer (a lag cuts in
    # where the arcs join): only a finished maneuver shows its closest approach
    s = thesis.scenario(1, vehicle=Vehicle(dynamics=FirstOrderLag(0.05)))
    assert keep_sphere(s, t_final=5.5).status == "Simulation_Incomplete"
    assert keep_sphere(s).status == "ok"


def test_a_failed_replay_keeps_nothing_and_prints_nothing(capfd):
    s = thesis.scenario(1, vehicle=Vehicle(dynamics=FirstOrderLag(1e-6)))
    # the point mass's Adams forced onto a microsecond lag runs out of steps
    k = keep_sphere(s, linear_multistep_method="adams", nonlinear_solver_iteration="functional")
    assert k.status == "Integrator_Failed" and not k.kept
    assert k.trajectory.status == "Integrator_Failed"
    assert math.isnan(k.min_distance) and "CV_TOO_MUCH_WORK" in k.detail
    assert capfd.readouterr().err == ""
    fine = keep_sphere(s)  # its own integrator (BDF) flies it
    assert fine.status == "ok" and fine.min_distance == pytest.approx(s.r_sphere, rel=1e-7)


def test_the_command_line_exits_3_when_the_margin_was_not_flown(capsys):
    from ccm_opt.cli import main
    from ccm_opt.cli._exit import EXIT_INCOMPLETE

    code = main(
        [
            "simulate",
            "--scenario",
            "thesis-1",
            "--dynamics",
            "lag:0.05",
            "--keep-sphere",
            "--t-final",
            "4",
        ]
    )
    assert code == EXIT_INCOMPLETE == 3
    out, err = capsys.readouterr()
    assert "(Simulation_Incomplete, least distance nan m" in out
    assert "stopped before its closest approach" in out
    assert "exit code 3" in err


def test_a_bank_limit_below_the_plan_is_said_where_it_matters():
    # load factor 5: g sqrt(24) = 4.90 g at most, while Table 1's arcs ask more
    s = thesis.scenario(1, vehicle=Vehicle(dynamics=CoordinatedTurn(3.0, 5.0)))
    k = keep_sphere(s)
    assert k.status == "Cannot_Keep_Sphere" and k.iterations == 1  # no margin lowers the ask
    limit = 9.80665 * math.sqrt(24.0)
    assert f"(limit {limit:.4g} m/s^2)" in k.detail
    assert k.trajectory.a_lat_peak <= limit * (1 + 1e-9)  # what it flew: within its bank
    # Table 2 in the vertical plane: the bank-to-turn vehicle flies none of the plan
    s = thesis.scenario(2, vehicle=Vehicle(dynamics=CoordinatedTurn(3.0, 6.0)))
    k = keep_sphere(s)
    assert k.status == "Cannot_Keep_Sphere"
    assert k.detail.endswith("where the vehicle flew up to 0 m/s^2")
