"""Random obstacle fields: drawn from a seed, counted by density, flown and reduced to a row."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ccm_opt
from ccm_opt import G0, InvalidParameterError, Obstacle, Scenario, Sensor, Vehicle, simulate
from ccm_opt.sim.obstacles import is_moving
from ccm_opt.studies.fields import (
    FIELD_COLUMNS,
    FIELD_KINDS,
    MAX_FIELD_OBSTACLES,
    case_seed,
    check_field_size,
    field_sensor,
    field_study,
    fly_field,
    random_field,
)

R, DD, V = 50.0, 150.0, 30.0
LENGTH, WIDTH = 2000.0, 600.0


def field(*obstacles, a_max=math.inf) -> Scenario:
    return Scenario(
        [0, 0, 0],
        [V, 0, 0],
        obstacles=list(obstacles),
        r_sphere=R,
        detection_distance=DD,
        vehicle=Vehicle(a_max=a_max),
    )


def crossing_point(obstacle, speed=V):
    """Where a constant-velocity obstacle is when the commanded flight (north at V from the
    origin) is abeam of it: c0_x + u_x t = V t."""
    c0, u = np.asarray(obstacle.center), obstacle.velocity(0.0)
    t = c0[0] / (speed - u[0])
    return c0 + u * t, t


# ------------------------------------------------------------------------------ the draw
@pytest.mark.parametrize("kind", FIELD_KINDS)
def test_the_same_seed_gives_an_equal_field(kind):
    a = random_field(6.0, kind=kind, seed=11, pop_up_fraction=0.3)
    assert a == random_field(6.0, kind=kind, seed=11, pop_up_fraction=0.3)
    assert a != random_field(6.0, kind=kind, seed=12, pop_up_fraction=0.3)
    assert a.name == f"field-{kind}-d6-s11"


def test_a_seed_sequence_is_used_as_it_is_never_spawned_from():
    seed = np.random.SeedSequence([4, 2])
    a = random_field(8.0, kind="mixed", seed=seed)
    assert seed.n_children_spawned == 0
    assert a == random_field(8.0, kind="mixed", seed=seed)
    assert a == random_field(8.0, kind="mixed", seed=np.random.SeedSequence([4, 2]))
    assert a.name == "field-mixed-d8-s4-2"


def test_case_seed_is_a_function_of_its_two_integers():
    assert case_seed(3, 5).entropy == [3, 5]
    states = {tuple(case_seed(3, 5).generate_state(4)) for _ in range(3)}
    assert len(states) == 1
    assert tuple(case_seed(3, 6).generate_state(4)) not in states
    assert tuple(case_seed(4, 5).generate_state(4)) not in states
    assert random_field(9.0, seed=case_seed(3, 5)) == random_field(9.0, seed=case_seed(3, 5))
    for args, name in [((-1, 0), "base_seed"), ((0, 1.5), "case"), ((True, 0), "base_seed")]:
        with pytest.raises(InvalidParameterError) as err:
            case_seed(*args)
        assert err.value.parameter == name


@pytest.mark.parametrize("density", [2.0, 10.0])
def test_counts_follow_the_density_within_poisson_bounds(density):
    lam = density * LENGTH * WIDTH / 1e6
    counts = np.array([random_field(density, seed=s).obstacle_count for s in range(300)])
    # max(1, N): the mean of max(1, N) is lam + P(N = 0) = lam + exp(-lam)
    mean = lam + math.exp(-lam)
    assert abs(counts.mean() - mean) < 4.0 * math.sqrt(lam / len(counts))
    assert counts.min() >= 1
    # the variance of a Poisson count is its mean; 5 standard errors of the sample variance
    assert abs(counts.var(ddof=1) - lam) < 5.0 * math.sqrt((lam + 2 * lam**2) / len(counts))


def test_an_empty_density_still_has_one_obstacle():
    assert {random_field(0.0, seed=s).obstacle_count for s in range(20)} == {1}


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_static_centres_are_in_the_corridor_ahead(plane):
    axis = 1 if plane == "horizontal" else 2
    for s in range(20):
        f = random_field(12.0, seed=s, plane=plane, length=1500.0, width=400.0)
        assert f.plane == plane and f.start == (0.0, 0.0, 0.0) and f.velocity == (V, 0.0, 0.0)
        c = np.array([ob.center for ob in f.obstacles])
        assert np.all((c[:, 0] >= 2 * DD) & (c[:, 0] <= 1500.0))
        assert np.all(np.abs(c[:, axis]) <= 200.0) and np.all(c[:, 3 - axis] == 0.0)
        assert not any(is_moving(ob) for ob in f.obstacles)
        assert all(ob.radius == 10.0 and ob.pop_up_time is None for ob in f.obstacles)


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_moving_obstacles_cross_the_corridor_ahead_when_the_flight_is_abeam(plane):
    axis = 1 if plane == "horizontal" else 2
    speeds = []
    for s in range(15):
        f = random_field(10.0, kind="moving", seed=s, plane=plane, intruder_speed=(4.0, 12.0))
        for ob in f.obstacles:
            assert is_moving(ob)
            u = ob.velocity(0.0)
            assert u[3 - axis] == 0.0  # in the plane of the corridor
            speeds.append(float(np.linalg.norm(u)))
            p, t = crossing_point(ob)
            assert t > 0 and 2 * DD - 1e-9 <= p[0] <= LENGTH + 1e-9
            assert abs(p[axis]) <= WIDTH / 2 + 1e-9
            assert np.linalg.norm(ob.position(0.0)) > R  # the start is outside every sphere
    assert 4.0 <= min(speeds) and max(speeds) <= 12.0
    assert max(speeds) - min(speeds) > 4.0  # drawn over the range, not a constant


def test_mixed_fields_move_about_half_their_obstacles():
    flags = [
        is_moving(ob)
        for s in range(40)
        for ob in random_field(10.0, kind="mixed", seed=s).obstacles
    ]
    n = len(flags)  # binomial(n, 1/2): within 4 standard deviations
    assert abs(sum(flags) - n / 2) < 4 * math.sqrt(n / 4)


def test_fields_of_one_seed_are_nested_and_the_kinds_share_their_draws():
    for s in range(10):
        sparse, dense = random_field(3.0, seed=s), random_field(15.0, seed=s)
        small, large = sorted((sparse, dense), key=lambda f: f.obstacle_count)
        assert large.obstacles[: small.obstacle_count] == small.obstacles
        static = random_field(8.0, seed=s)
        mixed = random_field(8.0, kind="mixed", seed=s)
        assert static.obstacle_count == mixed.obstacle_count
        for a, b in zip(static.obstacles, mixed.obstacles, strict=True):
            if not is_moving(b):  # a draw moving or not: the static ones sit at the same point
                assert a == b


def test_pop_up_fraction_picks_that_many_obstacles_and_times_within_the_flight():
    for s in range(10):
        f = random_field(10.0, seed=s, pop_up_fraction=0.5)
        times = [ob.pop_up_time for ob in f.obstacles if ob.pop_up_time is not None]
        assert len(times) == math.floor(0.5 * f.obstacle_count + 0.5)
        assert all(0.0 < t <= LENGTH / V for t in times)
    every = random_field(10.0, seed=1, pop_up_fraction=1.0)
    assert all(ob.pop_up_time is not None for ob in every.obstacles)
    # the obstacles themselves do not change with the pop-ups
    plain = random_field(10.0, seed=1)
    assert [ob.center for ob in every.obstacles] == [ob.center for ob in plain.obstacles]


@pytest.mark.parametrize(
    ("change", "parameter"),
    [
        ({"density": -1.0}, "density"),
        ({"density": math.inf}, "density"),
        ({"density": "5"}, "density"),
        ({"kind": "flying"}, "kind"),
        ({"plane": "3d"}, "plane"),
        ({"length": 0.0}, "length"),
        ({"length": 250.0}, "length"),  # not beyond 2 dd
        ({"width": -5.0}, "width"),
        ({"speed": 0.0}, "speed"),
        ({"r_sphere": 10.0}, "r_sphere"),  # not above the obstacle radius
        ({"detection_distance": 50.0}, "detection_distance"),
        ({"obstacle_radius": -1.0}, "obstacle_radius"),
        ({"a_max": 0.0}, "a_max"),
        ({"intruder_speed": (10.0, 5.0)}, "intruder_speed"),
        ({"intruder_speed": (5.0, 30.0)}, "intruder_speed"),  # not below the speed
        ({"intruder_speed": (-1.0, 5.0)}, "intruder_speed"),
        ({"intruder_speed": 5.0}, "intruder_speed"),
        ({"pop_up_fraction": 1.5}, "pop_up_fraction"),
        ({"pop_up_fraction": -0.1}, "pop_up_fraction"),
        ({"seed": -3}, "seed"),
        ({"seed": 2.5}, "seed"),
        ({"seed": True}, "seed"),
    ],
)
def test_bad_input_is_named(change, parameter):
    args = {"density": 5.0, **change}
    with pytest.raises(InvalidParameterError) as err:
        random_field(args.pop("density"), **args)
    assert err.value.parameter == parameter


@pytest.mark.parametrize("density", [1e7, math.nextafter(1000.0 / 1.2, math.inf)])
def test_a_field_above_the_size_limit_is_refused_before_any_draw(density):
    # 1e7 per km^2 would be twelve million obstacles in the default corridor; the second is
    # a unit above the limit's density (1000 / 1.2 km^2): both are refused at once, naming it
    with pytest.raises(InvalidParameterError, match="MAX_FIELD_OBSTACLES") as err:
        random_field(density)
    assert err.value.parameter == "density"
    with pytest.raises(InvalidParameterError, match="MAX_FIELD_OBSTACLES") as err:
        ccm_opt.studies.sweeps.sweep_fields([1.0, density], seeds=2)
    assert err.value.parameter == "density"


def test_the_size_limit_admits_its_own_density():
    assert check_field_size(MAX_FIELD_OBSTACLES / 1.2) == pytest.approx(MAX_FIELD_OBSTACLES)
    assert check_field_size(0.0) == 0.0


# ------------------------------------------------------------------------------ the row
def _detection_distance_at(traj, k):
    """Distance from the vehicle to obstacle k's centre at the sample of its detection."""
    t_det = traj.encounters[k].detection_time
    j = int(np.flatnonzero(np.isclose(traj.t, t_det, rtol=0, atol=1e-9))[0])
    return float(np.linalg.norm(traj.position[j] - traj.scenario.obstacles[k].position(t_det)))


def test_fly_field_row_against_the_trajectory_by_brute_force():
    f = field(
        Obstacle([400, 10, 0], 10.0),
        Obstacle([900, -15, 0], 10.0),
        Obstacle([600, 120, 0], 10.0),
        Obstacle([1300, 30, 0], 10.0, velocity=[-10, 0, 0]),
        Obstacle([1500, -60, 0], 10.0, pop_up_time=40),
    )
    row = fly_field(f)
    traj = simulate(f)
    assert list(row) == list(FIELD_COLUMNS)
    assert (row["status"], row["detail"]) == (traj.status, traj.detail)
    assert row["n_obstacles"] == 5
    assert row["n_detected"] == sum(e.detected for e in traj.encounters)
    assert row["n_maneuvers"] == sum(m.kind != "return" for m in traj.maneuvers) >= 2
    assert row["integrator_calls"] == traj.integrator_calls
    # every distance from the samples to every obstacle where it is, by hand
    centers = np.stack([ob.position(traj.t) for ob in f.obstacles], axis=1)
    dist = np.linalg.norm(traj.position[:, None, :] - centers, axis=2).min(axis=0)
    radii = traj.obstacle_metrics()["radius"].to_numpy()
    assert row["min_clearance"] == pytest.approx(float(np.min(dist - radii)), abs=1e-9)
    assert row["min_separation"] == pytest.approx(float(np.min(dist - 10.0)), abs=1e-9)
    a = np.linalg.norm(np.cross(traj.turn_rate, traj.velocity), axis=1)
    assert row["energy"] == pytest.approx(float(np.trapezoid(a**2, traj.t)), rel=1e-9)
    # time lost: the maneuvers' duration minus the straight flight over the same progress
    t_det = min(e.time for e in traj.events if e.region_from == 0 and e.region_to == 1)
    t_end = max(e.time for e in traj.events if e.region_to == 4 and e.region_from != 4)
    i0, i1 = np.searchsorted(traj.t, t_det), np.searchsorted(traj.t, t_end)
    lost = (t_end - t_det) - (traj.position[i1, 0] - traj.position[i0, 0]) / V
    assert row["time_lost"] == pytest.approx(lost, abs=1e-6)
    assert traj.metrics().settled and row["time_lost"] == pytest.approx(
        traj.metrics().time_lost, abs=1e-6
    )
    assert row["first_detection_range"] == pytest.approx(DD, abs=1e-6)  # the perfect sensor
    assert row["succeeded"] is (traj.status == "ok")


def test_fly_field_of_one_obstacle_counts_its_plan():
    row = fly_field(ccm_opt.thesis.scenario(1))
    assert (row["status"], row["succeeded"], row["n_obstacles"], row["n_maneuvers"]) == (
        "ok",
        True,
        1,
        1,
    )
    assert row["min_clearance"] == pytest.approx(0.0, abs=1e-6)  # the CCM keeps r_sphere
    assert row["first_detection_range"] == pytest.approx(75.0, abs=1e-9)  # Table 1's dd
    assert row["time_lost"] > 0


def test_a_straight_flight_succeeds_and_loses_nothing():
    row = fly_field(field(Obstacle([600, 200, 0], 10.0), Obstacle([1200, -250, 0], 10.0)))
    assert row["status"] == "No_Detection" and row["succeeded"]
    assert row["n_maneuvers"] == row["n_detected"] == 0 and row["time_lost"] == 0.0
    assert row["energy"] == 0.0 and math.isnan(row["first_detection_range"])
    # the commanded line passes 200 m from the nearer one
    assert row["min_separation"] == pytest.approx(190.0, abs=1e-9)


def test_an_obstacle_seen_too_late_is_no_success():
    # it pops up 30 m ahead of a vehicle that turns at 1 g: no radius avoids it
    f = field(
        Obstacle([600, 0, 0], 10.0, pop_up_time=19.0), Obstacle([1500, 400, 0], 10.0), a_max=G0
    )
    row = fly_field(f)
    assert not row["succeeded"]
    assert row["first_detection_range"] == pytest.approx(600.0 - 19.0 * V, abs=1e-6)
    assert row["min_clearance"] < 0


# ------------------------------------------------------------------------------ sensors
@pytest.mark.parametrize(("fov", "seen"), [(60.0, False), (360.0, True)])
def test_an_obstacle_never_in_the_footprint_is_never_detected(fov, seen):
    # 120 m to the side: within 150 m only 90 m or less before abeam, at a bearing of
    # atan(120 / 90) = 53 deg or more, outside a 60 deg field of view (+-30 deg)
    f = field(Obstacle([600, 120, 0], 10.0), Obstacle([1200, 300, 0], 10.0))
    traj = simulate(f, sensor=Sensor(range=151.0, field_of_view=fov, rate=10.0))
    table = traj.obstacle_metrics()
    assert not table.loc[1, "detected"]  # 300 m to the side: never within 151 m
    assert table.loc[0, "detected"] is np.bool_(seen) or table.loc[0, "detected"] == seen
    if seen:  # within 151 m from 91.7 m before abeam (t = 16.94 s): the update at 17.0 s
        assert table.loc[0, "detection_time"] == pytest.approx(17.0, abs=1e-9)
    else:
        assert math.isnan(table.loc[0, "detection_time"])
        assert not any("detected" in e.name for e in traj.events)
    narrow = simulate(f, sensor=Sensor(range=100.0, field_of_view=60.0, rate=10.0))
    assert not narrow.obstacle_metrics()["detected"].any()


@pytest.mark.parametrize(
    ("sensor", "at_dd", "popped"),
    [
        (None, (905.0 - DD) / V, 27.03),
        (Sensor(range=150.0, field_of_view=120.0, rate=10.0), 25.2, 27.1),
    ],
)
def test_a_pop_up_obstacle_is_not_detected_before_its_pop_up_time(sensor, at_dd, popped):
    # on the path, 905 m ahead: within 150 m from t = 25.17 s (a 10 Hz sensor sees it at its
    # next update, 25.2 s), but hidden until 27.03 s (the perfect sensor sees it then, the
    # 10 Hz sensor at 27.1 s)
    other = Obstacle([1500, 400, 0], 10.0)
    seen = simulate(field(Obstacle([905, 0, 0], 10.0), other, a_max=5 * G0), sensor=sensor)
    assert seen.obstacle_metrics().loc[0, "detection_time"] == pytest.approx(at_dd, abs=1e-9)
    f = field(Obstacle([905, 0, 0], 10.0, pop_up_time=27.03), other, a_max=5 * G0)
    traj = simulate(f, sensor=sensor)
    row = traj.obstacle_metrics().loc[0]
    assert row.detected and row.detection_time == pytest.approx(popped, abs=1e-9)
    assert row.detection_range == pytest.approx(905.0 - popped * V, abs=1e-6)
    assert min(e.time for e in traj.events if "obstacle 0 detected" in e.name) >= 27.03


def test_field_sensor_maps_none_and_zero_to_the_perfect_sensor():
    assert field_sensor(None) is None and field_sensor(0.0) is None
    s = field_sensor(200.0)
    assert (s.range, s.field_of_view, s.rate) == (200.0, 120.0, 10.0)
    with pytest.raises(InvalidParameterError) as err:
        field_sensor(-1.0)
    assert err.value.parameter == "sensor_range"


# ------------------------------------------------------------------------------ the study
def test_field_study_flies_every_combination_on_the_same_fields():
    table = field_study(
        [2.0, 6.0],
        kinds=("static", "mixed"),
        sensor_ranges=(None, 200.0),
        seeds=[0, 1],
        length=900.0,
        width=300.0,
    )
    assert len(table) == 2 * 2 * 2 * 2
    first = table.iloc[0]
    assert (first.density, first.kind, first.sensor_range, first.seed) == (2.0, "static", 0.0, 0)
    for (density, kind, seed), group in table.groupby(["density", "kind", "seed"]):
        assert set(group["sensor_range"]) == {0.0, 200.0}
        f = random_field(density, kind=kind, seed=seed, length=900.0, width=300.0)
        assert set(group["name"]) == {f.name} and set(group["n_obstacles"]) == {f.obstacle_count}
    perfect = table[table["sensor_range"] == 0.0].iloc[1]
    f = random_field(
        perfect.density, kind=perfect.kind, seed=int(perfect.seed), length=900.0, width=300.0
    )
    assert perfect.status == simulate(f).status
    with pytest.raises(InvalidParameterError):
        field_study([2.0], kinds=("static", "bad"))
    with pytest.raises(TypeError):
        field_study([2.0], lenght=900.0)


# ------------------------------------------------------------------------------ property
def check_clear_and_settled(density, seed):
    """Static field, perfect sensor, no acceleration limit: where every threat is feasible
    (the law reports no shortfall: a cluster seen too late to fly around is
    ``Clutter_Infeasible``), the flight keeps every sphere and, if it maneuvered, ends
    settled on the commanded line."""
    f = random_field(
        density,
        seed=seed,
        detection_distance=150.0,
        r_sphere=50.0,
        obstacle_radius=10.0,
        a_max=math.inf,
    )
    traj = simulate(f)
    reproducer = f"random_field({density!r}, seed={seed}, a_max=math.inf): {traj.detail}"
    if traj.status == "Clutter_Infeasible":
        return traj
    assert traj.status in ("ok", "No_Maneuver", "No_Detection"), reproducer
    clearance = traj.obstacle_metrics()["clearance"]
    assert (clearance >= -1e-6 * 50.0).all(), reproducer
    maneuvered = any(m.kind != "return" for m in traj.maneuvers) or (
        not traj.maneuvers and traj.plan is not None and traj.plan.needed
    )
    if maneuvered:
        assert traj.metrics().settled, reproducer
    return traj


@settings(
    max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(density=st.floats(2.0, 8.0), seed=st.integers(0, 2**32 - 1))
def test_static_fields_with_the_perfect_sensor_are_flown_clear_and_settled(density, seed):
    check_clear_and_settled(density, seed)


# Fields the property once failed on: an overlapping neighbour detected during a maneuver
# (now planned at detection, as a threat of the line the maneuver rejoins), and a vehicle
# inside the enclosing sphere of a pair (now flown around the threat alone, on the side that
# keeps the neighbour).
REGRESSIONS = [(3.8235081740716312, 2089991253), (5.719540758270808, 1836257896)]


@pytest.mark.parametrize(("density", "seed"), REGRESSIONS)
def test_fields_the_property_once_failed_on(density, seed):
    assert check_clear_and_settled(density, seed).status == "ok"


def test_a_cluster_seen_too_late_is_reported_not_hidden():
    # four obstacles within 100 m of one another, the last seen at 64 m from the group's
    # centre, inside its 162 m enclosing sphere: no three arcs keep every sphere
    traj = check_clear_and_settled(3.0, 384637)
    assert traj.status == "Clutter_Infeasible" and "inside one" in traj.detail
