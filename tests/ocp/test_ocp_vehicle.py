"""The optimal avoidance for the vehicle's own dynamics: a yardstick between the ideal and CCM."""

import math

import casadi as ca
import numpy as np
import pytest

import ccm_opt
from ccm_opt import (
    ConstantVelocity,
    FirstOrderLag,
    GravityPointMass,
    InvalidParameterError,
    Obstacle,
    Scenario,
    SecondOrderLag,
    Vehicle,
)
from ccm_opt.ocp.driver import GAP_RTOL, compare_with_optimal, optimal_avoidance

G0 = ccm_opt.G0
N = 20  # a small mesh: each solve takes about a second


def table5(dd=300.0, dynamics=None, plane="horizontal", speed=75.0):
    """Table 5's encounter (Sec. 6.4.3.1): the obstacle 1100 m ahead, 50 m, 5 g."""
    vehicle = Vehicle(a_max=5 * G0) if dynamics is None else Vehicle(5 * G0, dynamics=dynamics)
    return Scenario(
        [0, 0, 0],
        [speed, 0, 0],
        Obstacle([dd + 400.0, 0, 0], 50.0),
        "optimal",
        dd,
        plane=plane,
        vehicle=vehicle,
    )


@pytest.fixture(scope="module")
def ideal_300():
    return optimal_avoidance(table5(), n_intervals=N)


def reflown(model, x0, t, command, per=16, before=None):
    """The model flown by CVODES under the command, linear on each interval from
    ``command[k]`` to ``before[k + 1]`` (its value from the left at the next node; ``command``
    when it does not jump): the states at the nodes and at ``per`` points of every interval
    (brute force, independent of the module's own re-flight)."""
    before = command if before is None else before
    x, p, s = ca.SX.sym("x", model.state_size), ca.SX.sym("p", 7), ca.SX.sym("s")
    u = p[0:3] + s * (p[3:6] - p[0:3])
    ode = {"x": x, "p": p, "t": s, "ode": p[6] * model.rhs(x, u)}
    grid = list(np.arange(1, per + 1) / per)
    step = ca.integrator("step", "cvodes", ode, 0.0, grid, {"abstol": 1e-12, "reltol": 1e-12})
    nodes, dense, state = [x0], [x0], np.asarray(x0, dtype=float)
    for k in range(len(t) - 1):
        par = np.concatenate([command[k], before[k + 1], [t[k + 1] - t[k]]])
        out = np.asarray(step(x0=state, p=par)["xf"]).T
        dense.extend(out)
        state = out[-1]
        nodes.append(state)
    return np.array(nodes), np.array(dense)


def test_a_fast_lag_tends_to_the_point_mass_optimum(ideal_300):
    # The lag's optimum exceeds the ideal's by O(tau): the vehicle flies the command about
    # tau late and must bring its lagged acceleration to rest at the rejoin; measured, the
    # gap is 0.15 tau/s relative (1.6e-3 at tau = 0.01 s, 1.5e-2 at 0.1 s), 1.5e-4 at
    # tau = 1e-3 s. The two transcriptions (along-track cubic, time-domain collocation)
    # also differ by their discretization, 2e-4 relative at 20 intervals: hence 1e-3.
    best = optimal_avoidance(table5(dynamics=FirstOrderLag(1e-3)), n_intervals=N)
    assert best.feasible, best.detail
    assert best.energy == pytest.approx(ideal_300.energy, rel=1e-3)
    assert best.duration == pytest.approx(ideal_300.duration, rel=1e-3)


def test_the_gap_to_the_point_mass_is_first_order_in_tau(ideal_300):
    gaps = [
        optimal_avoidance(table5(dynamics=FirstOrderLag(tau)), n_intervals=N).energy
        - ideal_300.energy
        for tau in (0.02, 0.04)
    ]
    assert 0 < gaps[0] < gaps[1]
    assert 1.6 < gaps[1] / gaps[0] < 2.4  # linear in tau: doubling tau doubles it


@pytest.mark.parametrize(
    ("dd", "dynamics"),
    [(300.0, FirstOrderLag(0.3)), (500.0, FirstOrderLag(0.5)), (300.0, SecondOrderLag(6.0, 0.7))],
)
def test_the_lag_optimum_lies_between_the_ideal_and_the_ccm_replay(dd, dynamics):
    scenario = table5(dd, dynamics)
    best = optimal_avoidance(scenario, n_intervals=N, warm_start="ccm")  # no inner ideal solve
    assert best.feasible, best.detail
    ideal = optimal_avoidance(table5(dd), n_intervals=N)
    # restricted (the same end point, the lag at rest there): not below the ideal optimum,
    # to the ideal's own discretization (below 1e-3 at 20 intervals)
    assert best.energy >= ideal.energy * (1 - 1e-3)
    # the CCM replay of the same lagging vehicle flies a path the optimum could: the yardstick
    flown = ccm_opt.simulate(scenario).metrics().energy
    assert best.energy <= flown
    # and the replay of the optimum measures the energy the transcription reports
    assert best.trajectory.metrics().energy == pytest.approx(best.energy, rel=1e-4)


def test_both_warm_starts_reach_the_same_optimum():
    scenario = table5(dynamics=FirstOrderLag(0.3))
    cold = optimal_avoidance(scenario, n_intervals=N)
    ccm = optimal_avoidance(scenario, n_intervals=N, warm_start="ccm")
    assert cold.feasible and ccm.feasible
    # the free lengths of the end intervals make the problem non-convex in them: the two
    # starts may stop at optima a few 1e-4 apart (3.8e-4 here, the CCM start above), inside
    # both estimated gaps' sum
    assert ccm.energy == pytest.approx(cold.energy, rel=cold.estimated_gap + ccm.estimated_gap)


def test_the_command_reflown_reproduces_the_states_and_keeps_the_obstacle():
    lag = FirstOrderLag(0.5)
    scenario = table5(dynamics=lag)
    best = optimal_avoidance(scenario, n_intervals=24)
    assert best.feasible, best.detail
    z = best.vehicle
    nodes, dense = reflown(lag, z.states[0], z.t, z.command, before=z.command_before)
    assert np.max(np.linalg.norm(nodes[:, 0:3] - z.states[:, 0:3], axis=1)) <= 1e-6
    r = scenario.obstacle.radius
    distance = np.linalg.norm(dense[:, 0:3] - np.asarray(scenario.obstacle.center), axis=1)
    assert distance.min() >= r * (1 - 1e-6)
    # the end: on the commanded line at the rejoin point, flying along it, the lag at rest
    end = nodes[-1]
    line = np.array([1.0, 0.0, 0.0])
    assert np.linalg.norm(np.cross(end[3:6], line)) / np.linalg.norm(end[3:6]) <= 1e-6
    assert abs(end[1]) <= 1e-6 and abs(end[2]) <= 1e-6
    assert np.linalg.norm(end[6:9]) <= 1e-6 * scenario.vehicle.a_max
    # the limits: |u| <= a_max at the nodes, and the flown |a_lat| on the dense samples
    for u in (z.command, z.command_before):
        assert np.max(np.linalg.norm(u, axis=1)) <= scenario.vehicle.a_max * (1 + 1e-6)
    assert np.max(np.linalg.norm(dense[:, 6:9], axis=1)) <= scenario.vehicle.a_max * (1 + 1e-6)


def test_in_3d_with_gravity_the_climb_is_paid_in_speed():
    scenario = table5(dynamics=GravityPointMass(75.0), plane="3d")
    best = optimal_avoidance(scenario, n_intervals=N, space="3d")
    assert best.feasible, best.detail
    assert best.clearance >= -1e-6 * scenario.obstacle.radius
    assert best.resimulated_min_distance >= scenario.obstacle.radius * (1 - 1e-6)
    m = best.trajectory.metrics()
    # without drag V**2 / 2 + g h is constant: the kinetic energy lost is the potential held
    assert m.kinetic_energy_lost == pytest.approx(m.potential_energy_peak, rel=1e-6)
    v = best.trajectory.velocity
    total = 0.5 * np.sum(v**2, axis=1) - G0 * best.trajectory.position[:, 2]
    assert np.ptp(total) < 1e-6 * 75.0**2
    assert best.energy <= ccm_opt.simulate(scenario).metrics().energy


def test_compare_with_optimal_measures_the_gap_for_the_lagging_vehicle():
    table = compare_with_optimal(table5(dynamics=FirstOrderLag(0.3)), n_intervals=N)
    assert table.loc["optimal", "note"] == "Solve_Succeeded"
    assert table.loc["optimal", "energy"] < table["energy"].iloc[:2].min()
    assert table.loc["optimal", "clearance"] >= 0.0


@pytest.mark.parametrize(
    ("make", "kwargs", "name"),
    [
        (
            lambda s: s.replace(
                obstacle=Obstacle([700.0, 0, 0], 50.0, ConstantVelocity([-5, 0, 0])),
                r_sphere=200.0,
                radius_solution=None,
            ),
            {},
            "scenario.obstacle",
        ),
        (lambda s: s, {"n_intervals": 2}, "n_intervals"),
        (lambda s: s, {"space": "4d"}, "space"),
    ],
)
def test_bad_input_is_refused_naming_it(make, kwargs, name):
    scenario = make(table5(dynamics=FirstOrderLag(0.3)))
    with pytest.raises(InvalidParameterError) as err:
        optimal_avoidance(scenario, **kwargs)
    assert err.value.parameter == name


def test_a_model_not_commanded_by_an_acceleration_is_refused():
    class Rates(FirstOrderLag):  # a lag commanded by two rates: not a NED acceleration
        command_size = 2

    scenario = table5(dynamics=Rates(0.3))
    with pytest.raises(InvalidParameterError) as err:
        optimal_avoidance(scenario)
    assert err.value.parameter == "vehicle.dynamics"
    assert math.isfinite(scenario.vehicle.a_max)


@pytest.mark.parametrize("model", [ccm_opt.JerkLimited(200.0, 0.05), ccm_opt.CoordinatedTurn(1.0)])
def test_a_model_with_clipped_response_is_refused_before_any_work(model):
    s = ccm_opt.thesis.scenario(1, vehicle=ccm_opt.Vehicle(dynamics=model))
    with pytest.raises(InvalidParameterError, match=r"vehicle\.dynamics"):
        ccm_opt.optimal_avoidance(s)


@pytest.mark.slow
def test_the_lag_default_is_within_gap_rtol_of_a_finer_optimum():
    # FirstOrderLag(0.1) on Table 5's dd = 300 m: the command a lag needs jumps (a bang at
    # a_max after detection and before the rejoin); with the free end intervals the default
    # mesh is within gap_rtol of the optimum on twice the intervals, a solve that does not use
    # the estimate, and the estimate (from 20 intervals, not yet asymptotic) errs on the safe
    # side: its gap is larger than the one measured
    scenario = table5(dynamics=FirstOrderLag(0.1))
    best = optimal_avoidance(scenario)
    assert best.feasible, best.detail
    finer = optimal_avoidance(scenario, n_intervals=80, gap_rtol=math.inf)
    assert finer.feasible, finer.detail
    measured = best.energy / finer.energy - 1
    assert 0.0 <= measured <= GAP_RTOL
    assert measured <= best.estimated_gap <= GAP_RTOL
