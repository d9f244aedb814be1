"""What a lagging vehicle does to the thesis's maneuver: the clearance loss and its asymptote."""

import math

import numpy as np
import pytest

import ccm_opt
from ccm_opt import FirstOrderLag, InvalidParameterError, Obstacle, ReactiveGuidance, Scenario
from ccm_opt.models.geometry import r2, tangent_angles
from ccm_opt.models.lag import lag_clearance_loss
from ccm_opt.studies.lags import LAG_COLUMNS, lag_study

ENCOUNTERS = [  # V, dd, r_sphere, lateral offset of the obstacle [m]
    (42.43, 75.0, 50.0, 0.0),
    (30.0, 150.0, 50.0, 0.0),
    (60.0, 300.0, 100.0, 20.0),
    (30.0, 120.0, 50.0, -15.0),
]


def encounter(v, dd, r, side):
    along = math.sqrt(dd**2 - side**2)
    return Scenario([0, 0, 0], [v, 0, 0], Obstacle([along + 200.0, side, 0]), r, dd)


def measured_loss(s, tau):
    ideal = ccm_opt.simulate(s).metrics().clearance
    law = ReactiveGuidance(s, dynamics=FirstOrderLag(tau))
    return ideal - ccm_opt.simulate(s, guidance=law).metrics().clearance


def test_the_coefficient_is_the_sine_of_region_1s_turn():
    # on the path sin(chi1) = 2 dd r / (dd^2 + r^2); off it along / (R2 + r)
    _, k = lag_clearance_loss(30.0, 0.1, 150.0, 50.0)
    assert float(k) == pytest.approx(2 * 150 * 50 / (150**2 + 50**2), rel=1e-14)
    dd, r, h = 300.0, 100.0, 20.0
    rr = float(r2(dd, r, h))
    chi1 = float(tangent_angles(rr, r, h)[0])
    assert float(lag_clearance_loss(60.0, 0.1, dd, r, h)[1]) == pytest.approx(math.sin(chi1))
    assert float(lag_clearance_loss(60.0, 0.1, dd, r, h)[1]) == pytest.approx(
        math.sqrt(dd**2 - h**2) / (rr + r), rel=1e-12
    )


@pytest.mark.parametrize("case", ENCOUNTERS)
def test_the_replay_loses_what_the_asymptote_says_to_second_order(case):
    v, dd, r, side = case
    s = encounter(v, dd, r, side)
    plan = ccm_opt.simulate(s).plan
    taus = (1e-3, 2e-3)
    errors = []
    for tau in taus:
        predicted = float(lag_clearance_loss(v, tau, plan.dd_effective, r, plan.offset)[0])
        loss = measured_loss(s, tau)
        assert loss == pytest.approx(predicted, rel=3e-3)
        errors.append(abs(loss - predicted))
    # the error is second order: doubling tau multiplies it by about four
    assert 2.5 < errors[1] / errors[0] < 5.5


def test_lag_study_tabulates_the_loss_against_tau_v_over_r():
    table = lag_study([ccm_opt.thesis.scenario(1), encounter(30.0, 150.0, 50.0, 0.0)], [0.01, 0.1])
    assert list(table.columns) == ["scenario", *LAG_COLUMNS] and len(table) == 4
    first = table.iloc[0]
    assert first.tau_v_over_r == pytest.approx(0.01 * ccm_opt.thesis.scenario(1).speed / 50)
    assert first.relative_loss == pytest.approx(first.clearance_loss / 50)
    # the loss grows with the lag, less than linearly once tau is not small
    for _, group in table.groupby("scenario", sort=False):
        assert np.all(np.diff(group["clearance_loss"]) > 0)
        assert np.all(group["clearance_loss"] <= group["predicted_loss"] * (1 + 1e-3))
    assert (table["status"] == "Sphere_Violated").all()  # the thesis's law does not anticipate


@pytest.mark.parametrize(
    ("args", "name"),
    [(("x", [0.1]), "scenarios[0]"), ((None, [0.0]), "taus"), ((None, [-1.0]), "taus")],
)
def test_lag_study_refuses_bad_input_naming_it(args, name):
    scenario = ccm_opt.thesis.scenario(1) if args[0] is None else args[0]
    with pytest.raises(InvalidParameterError) as err:
        lag_study([scenario], args[1])
    assert err.value.parameter == name


def test_anticipating_the_ideal_vehicle_changes_nothing():
    s = ccm_opt.thesis.scenario(1)
    a = ccm_opt.simulate(s)
    b = ccm_opt.simulate(s, guidance=ReactiveGuidance(s, anticipate=True))
    assert np.array_equal(a.position, b.position) and a.events == b.events


@pytest.mark.parametrize("case", ENCOUNTERS[:3])
def test_anticipation_makes_the_lag_loss_second_order(case):
    # planned from where the lagging vehicle will be a lead on, each region ended a lead
    # early: the first-order loss V tau sin(chi1) is gone, what is left grows as tau**2
    v, dd, r, side = case
    s = encounter(v, dd, r, side)
    ideal = ccm_opt.simulate(s).metrics().clearance
    losses = []
    for tau in (2e-3, 4e-3):
        law = ReactiveGuidance(s, dynamics=FirstOrderLag(tau), anticipate=True)
        flown = ccm_opt.simulate(s, guidance=law)
        losses.append(ideal - flown.metrics().clearance)
        first_order = float(lag_clearance_loss(v, tau, dd, r)[0])
        assert abs(losses[-1]) < 0.05 * first_order
        assert flown.metrics().final_heading_error < 1e-3
    assert 3.0 < losses[1] / losses[0] < 5.0


def test_anticipate_must_be_a_bool():
    with pytest.raises(InvalidParameterError) as err:
        ReactiveGuidance(ccm_opt.thesis.scenario(1), anticipate="yes")
    assert err.value.parameter == "anticipate"


def test_the_command_line_flies_a_lagging_vehicle(capsys):
    from ccm_opt.cli import main

    assert (
        main(["simulate", "--scenario", "thesis-1", "--dynamics", "lag:0.05", "--anticipate"]) == 0
    )
    out = capsys.readouterr().out
    assert "vehicle    FirstOrderLag(tau=0.05), anticipating (lead 0.05 s)" in out
    expected = (
        ccm_opt.simulate(
            ccm_opt.thesis.scenario(1),
            guidance=ReactiveGuidance(
                ccm_opt.thesis.scenario(1), dynamics=FirstOrderLag(0.05), anticipate=True
            ),
        )
        .metrics()
        .clearance
    )
    assert f"{expected:.6g}"[:6] in out


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--dynamics", "wobble:1"], "--dynamics"),
        (["--dynamics", "lag:1,2"], "--dynamics"),
        (["--dynamics", "lag:x"], "--dynamics"),
        (["--dynamics", "lag:-1"], "tau"),
        (["--anticipate"], "--anticipate"),
    ],
)
def test_the_command_line_refuses_bad_dynamics_naming_the_flag(argv, flag, capsys):
    from ccm_opt.cli import main

    assert main(["simulate", "--scenario", "thesis-1", *argv]) == 2
    assert flag in capsys.readouterr().err
