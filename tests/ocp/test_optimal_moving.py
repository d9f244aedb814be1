"""The optimal avoidance trajectory against a moving obstacle (issue 13, item 6).

Every check here uses its own arithmetic for the obstacle's motion (``c0 + u t``, or a
linear interpolation of the track's waypoints), never the code under test.
"""

import math

import numpy as np
import pytest

import ccm_opt
from ccm_opt import InvalidParameterError, Obstacle, Scenario, Vehicle
from ccm_opt.ocp import driver
from ccm_opt.ocp.driver import clearance_margin, compare_with_optimal, optimal_avoidance
from ccm_opt.sim.obstacles import Track

G0 = ccm_opt.G0
A_MAX = 5 * G0
HEAD_ON = ([1600.0, 0.0, 0.0], [-30.0, 0.0, 0.0])
CROSSING = ([1200.0, -400.0, 0.0], [0.0, 25.0, 0.0])  # on the path at x = 1200 m at t = 16 s
TRACK = ([0.0, 8.0, 40.0], [[1500.0, -100.0, 0.0], [1300.0, -100.0, 0.0], [1300.0, 300.0, 0.0]])


def encounter(obstacle, dd=400.0, r_sphere=157.0, a_max=A_MAX, speed=75.0):
    return Scenario([0, 0, 0], [speed, 0, 0], obstacle, r_sphere, dd, vehicle=Vehicle(a_max=a_max))


def densify(traj, per=8):
    """The maneuver's samples with ``per`` points linearly between each pair: the dense path
    on which the clearance is measured (the chord dips less than the path's margin)."""
    inside = (traj.region >= 1) & (traj.region <= 3)
    t, p = traj.t[inside], traj.position[inside]
    f = np.linspace(0.0, 1.0, per, endpoint=False)
    tt = (t[:-1, None] + f * np.diff(t)[:, None]).ravel()
    pp = (p[:-1, None, :] + f[:, None] * np.diff(p, axis=0)[:, None, :]).reshape(-1, 3)
    return np.append(tt, t[-1]), np.vstack([pp, p[-1]])


def check_path(scenario, best, center_of_t):
    """Clear of the moving obstacle, within a_max, at speed V, back on the commanded line."""
    assert best.feasible, best.detail
    traj = best.trajectory
    t, p = densify(traj)
    dist = np.linalg.norm(p - center_of_t(t), axis=1)
    r_obs = scenario.obstacle.radius
    assert dist.min() >= r_obs * (1 - 1e-6)
    assert best.resimulated_min_distance >= r_obs * (1 - 1e-6)
    # and the same through the metrics, measured against the obstacle where it is
    assert traj.metrics().clearance >= -1e-6 * r_obs
    assert np.all(np.abs(traj.a_lat) <= scenario.vehicle.a_max * (1 + 1e-6))
    # the clock is right: distance flown over time is the speed (the obstacle's position
    # depends on it)
    inside = (traj.region >= 1) & (traj.region <= 3)
    ti, pi = traj.t[inside], traj.position[inside]
    keep = np.diff(ti) > 0
    step = np.linalg.norm(np.diff(pi, axis=0), axis=1)[keep] / np.diff(ti)[keep]
    assert np.allclose(step, scenario.speed, rtol=1e-4)
    m = traj.metrics()
    assert m.rejoin_offset <= 1e-6 and m.rejoin_heading_error <= 1e-6
    assert best.rejoin_error <= 1e-4


def constant(center, velocity):
    c0, u = np.asarray(center), np.asarray(velocity)
    return lambda t: c0 + np.outer(t, u)


@pytest.mark.parametrize(("center", "velocity"), [HEAD_ON, CROSSING])
def test_constant_velocity_intruders_are_avoided(center, velocity):
    scenario = encounter(Obstacle(center, 50.0, velocity=velocity))
    best = optimal_avoidance(scenario)
    check_path(scenario, best, constant(center, velocity))
    assert best.energy > 0 and best.multipliers["clearance"].max() > 0  # touches it
    assert 0.0 <= best.clearance < 0.05  # grazes it, by the margin between samples


def test_head_on_path_at_rest_would_not_clear_the_moving_obstacle():
    """The static optimum around where the intruder is at detection is the wrong answer."""
    center, velocity = HEAD_ON
    moving = optimal_avoidance(encounter(Obstacle(center, 50.0, velocity=velocity)))
    _, p = densify(moving.trajectory)
    t_det = moving.trajectory.event_time(1)
    frozen = np.asarray(center) + np.asarray(velocity) * t_det
    # passing the moving intruder, the path comes within its radius of where it was
    assert np.linalg.norm(p - frozen, axis=1).min() < 50.0


def test_a_turning_intruder_on_a_track():
    times, waypoints = TRACK
    scenario = encounter(Obstacle(None, 50.0, motion=Track(times, waypoints)))
    best = optimal_avoidance(scenario)
    w = np.asarray(waypoints)

    def center(t):  # dead reckoning beyond the last waypoint, as a track predictor does
        inner = np.column_stack([np.interp(t, times, w[:, i]) for i in range(3)])
        late = np.asarray(t) > times[-1]
        v_last = (w[-1] - w[-2]) / (times[-1] - times[-2])
        inner[late] = w[-1] + np.outer(np.asarray(t)[late] - times[-1], v_last)
        return inner

    check_path(scenario, best, center)


def test_3d_search_against_an_intruder_does_no_worse_than_the_plane():
    center, velocity = HEAD_ON
    scenario = encounter(Obstacle(center, 50.0, velocity=velocity))
    plane = optimal_avoidance(scenario)
    space = optimal_avoidance(scenario, space="3d")
    check_path(scenario, space, constant(center, velocity))
    assert space.energy <= plane.energy * (1 + 1e-6)


def test_static_limit_zero_velocity_is_todays_problem():
    rest = optimal_avoidance(encounter(Obstacle([1100, 0, 0], 50.0)))
    zero = optimal_avoidance(encounter(Obstacle([1100, 0, 0], 50.0, velocity=[0, 0, 0])))
    assert zero.energy == pytest.approx(rest.energy, rel=1e-9)
    assert np.allclose(zero.trajectory.position, rest.trajectory.position, rtol=0, atol=1e-9)


def test_static_limit_of_the_moving_formulation():
    """A barely moving obstacle goes through the moving transcription (time states, its own
    detection and rejoin, the moving margin): it lands on the static answer."""
    # on one mesh each: the estimate of the gap takes the first order for any moving
    # obstacle (optimal_avoidance, Notes), and could refine the creeping one alone
    rest = optimal_avoidance(encounter(Obstacle([1100, 0, 0], 50.0)), gap_rtol=math.inf)
    creep = optimal_avoidance(
        encounter(Obstacle([1100, 0, 0], 50.0, velocity=[1e-9, 0, 0])), gap_rtol=math.inf
    )
    assert rest.n_intervals == creep.n_intervals == 40
    assert "tau" in creep.multipliers or "time" in creep.multipliers
    assert creep.feasible and rest.feasible
    assert creep.energy == pytest.approx(rest.energy, rel=1e-5)
    assert creep.duration == pytest.approx(rest.duration, rel=1e-7)
    # detection 400 m short of the obstacle, rejoin as far past it: today's points
    assert creep.trajectory.event_time(1) == pytest.approx(rest.trajectory.event_time(1))


def test_detection_is_the_first_time_within_range_by_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(20):
        center = rng.uniform([700, -600, -50], [2000, 600, 50])
        velocity = rng.uniform(-60, 60, 3)
        obstacle = Obstacle(center, 30.0, velocity=velocity)
        v = np.array([75.0, 0.0, 0.0])
        pieces = driver._relative_pieces(obstacle, np.zeros(3), v, 0.0, math.inf)
        t_det = driver._first_within(pieces, 400.0)
        t = np.linspace(0.0, 200.0, 400001)
        d = np.linalg.norm(center + np.outer(t, velocity) - np.outer(t, v), axis=1)
        within = np.flatnonzero(d <= 400.0)
        if within.size == 0:
            assert math.isnan(t_det)
        else:
            assert t_det == pytest.approx(t[within[0]], abs=1e-3)
        miss, _ = driver._closest(pieces)
        assert miss == pytest.approx(d.min(), abs=1e-3)


def moving_curves(rng, n, ds, kappa, rho, ratio, jump, steps=400):
    """Planar curves of length ``ds`` and curvature <= kappa, starting ``rho`` from a centre
    that moves at ``ratio`` times the vehicle's speed and turns once (by ``jump`` times
    it) at a random point; returns the distances along each curve (n, steps + 1)."""
    h = ds / steps
    k = np.repeat(rng.uniform(-kappa, kappa, (n, 4)), steps // 4, axis=1)
    k[: n // 3] = kappa * np.sign(rng.uniform(-1, 1, (n // 3, 1)))
    phi0 = rng.uniform(0, 2 * np.pi, (n, 1))
    phi = phi0 + np.concatenate([np.zeros((n, 1)), np.cumsum(k * h, axis=1)], axis=1)
    mid = 0.5 * (phi[:, 1:] + phi[:, :-1])
    chord = h * np.sinc(k * h / (2 * np.pi))
    xy = np.concatenate(
        [
            np.zeros((n, 1, 2)),
            np.cumsum(np.stack([chord * np.cos(mid), chord * np.sin(mid)], axis=2), axis=1),
        ],
        axis=1,
    )
    theta = rng.uniform(0, 2 * np.pi, (n, 1))
    start = rho * np.concatenate([np.cos(theta), np.sin(theta)], axis=1)[:, None, :]
    # the centre: speed ratio * V in a random direction, then a turn by jump * V
    a1, a2 = rng.uniform(0, 2 * np.pi, (2, n, 1))
    u1 = ratio * np.concatenate([np.cos(a1), np.sin(a1)], axis=1)
    du = jump * np.concatenate([np.cos(a2), np.sin(a2)], axis=1)
    u2 = u1 + du
    norm = np.linalg.norm(u2, axis=1, keepdims=True)  # keep the speed within the ratio
    u2 = np.where(norm > ratio, u2 * ratio / np.maximum(norm, 1e-300), u2)
    s = np.linspace(0.0, ds, steps + 1)[None, :, None]
    s_turn = rng.uniform(0, ds, (n, 1, 1))
    moved = u1[:, None, :] * np.minimum(s, s_turn) + u2[:, None, :] * np.maximum(s - s_turn, 0)
    return np.linalg.norm(start + xy - moved, axis=2)


@pytest.mark.parametrize(
    ("spacing", "slope", "kappa", "radius", "ratio", "jump"),
    [
        (2.5, 0.0, 0.0, 50.0, 0.4, 0.0),
        (2.5, 0.4, 49.03 / 75**2, 50.0, 0.8, 0.0),
        (3.0, 0.3, 0.02, 10.0, 1.2, 0.0),
        (2.5, 0.2, 0.01, 20.0, 0.5, 0.6),
    ],
)
def test_moving_margin_bound_holds_by_brute_force(spacing, slope, kappa, radius, ratio, jump):
    m = clearance_margin(spacing, slope, kappa, radius, ratio, jump)
    ds = spacing * math.sqrt(1 + slope**2)
    rho = radius + m
    d = moving_curves(np.random.default_rng(5), 6000, ds, kappa, rho, ratio, jump)
    ends_out = d[:, -1] >= rho
    assert ends_out.sum() > 500
    dip = rho - d[ends_out].min(axis=1)
    assert dip.max() <= m + 1e-12
    # the static margin is not enough against a moving centre
    assert dip.max() > clearance_margin(spacing, slope, kappa, radius)


def test_moving_margin_reduces_to_the_static_one():
    assert clearance_margin(2.5, 0.3, 0.01, 50.0, 0.0, 0.0) == clearance_margin(
        2.5, 0.3, 0.01, 50.0
    )
    assert clearance_margin(2.5, 0.3, 0.01, 50.0, 1e-12, 0.0) == pytest.approx(
        clearance_margin(2.5, 0.3, 0.01, 50.0), rel=1e-9
    )


@pytest.mark.parametrize("name", ["obstacle_speed_ratio", "turn_ratio"])
def test_moving_margin_bad_input(name):
    with pytest.raises(InvalidParameterError, match=name):
        clearance_margin(1.0, 0.1, 0.01, 50.0, **{name: -1.0})


def test_an_intruder_that_cannot_be_escaped_is_a_status():
    # a head-on intruder detected late, with a tenth of a g: no path within a_max
    center, velocity = HEAD_ON
    scenario = encounter(
        Obstacle(center, 50.0, velocity=velocity), dd=250.0, r_sphere=60.0, a_max=0.1 * G0
    )
    best = optimal_avoidance(scenario)
    assert not best.feasible and best.trajectory is None and math.isnan(best.energy)
    assert best.status in driver.STATUSES and "Succeeded" not in best.status
    assert "along-track" in best.detail


def test_an_intruder_that_misses_is_nothing_to_avoid():
    scenario = encounter(Obstacle([1500, 0, 0], 20.0, velocity=[-30, 40, 0]), r_sphere=60.0)
    with pytest.raises(InvalidParameterError, match="nothing to avoid"):
        optimal_avoidance(scenario)


def test_an_unknown_motion_model_is_refused():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Circling:
        def displacement(self, t):
            t = np.asarray(t, dtype=float)
            return 100 * np.stack([np.cos(t) - 1, np.sin(t), 0 * t], axis=-1)

        def velocity(self, t):
            t = np.asarray(t, dtype=float)
            return 100 * np.stack([-np.sin(t), np.cos(t), 0 * t], axis=-1)

    scenario = encounter(Obstacle([1200, 0, 0], 50.0, motion=Circling()))
    with pytest.raises(InvalidParameterError, match=r"obstacle\.motion"):
        optimal_avoidance(scenario)


def test_compare_with_optimal_runs_for_an_intruder():
    center, velocity = HEAD_ON
    table = compare_with_optimal(encounter(Obstacle(center, 50.0, velocity=velocity)))
    assert list(table.index) == ["ccm_thesis", "ccm_energy", "optimal"]
    assert np.isfinite(table.loc["optimal", "energy"])
    assert 0.0 <= table.loc["optimal", "clearance"] < 0.05


@pytest.mark.slow
def test_against_a_moving_obstacle_the_default_is_within_gap_rtol_of_a_fine_mesh():
    # A crossing intruder at 25 m/s: the error falls at about first order in the interval
    # (146.017, 145.902, 145.814 m^2/s^3 at 20, 40, 320 intervals), so the estimate takes
    # p = 1, finds the first mesh's gap above gap_rtol and refines; the reference, 320
    # intervals, does not use the estimate
    from ccm_opt.studies.encounters import intruder_scenario

    scenario = intruder_scenario("crossing", 25.0)
    best = optimal_avoidance(scenario)
    assert best.feasible, best.detail
    reference = optimal_avoidance(scenario, n_intervals=320, gap_rtol=math.inf).energy
    measured = best.energy / reference - 1
    assert 0.0 <= measured <= driver.GAP_RTOL
    assert measured <= best.estimated_gap <= driver.GAP_RTOL  # on the safe side
