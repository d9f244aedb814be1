"""Obstacle motion (sim/obstacles.py): constant velocity and a piecewise-linear track, checked
against closed forms and numpy's own interpolation; refused input naming the field; frozen and
hashable; TOML round trips; a zero motion replays exactly as a static obstacle."""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ccm_opt
from ccm_opt import (
    ConstantVelocity,
    InvalidParameterError,
    Obstacle,
    Scenario,
    Static,
    Track,
    load_scenario,
    save_scenario,
    simulate,
)
from ccm_opt.studies.thesis import scenario as thesis_scenario

SETTINGS = settings(max_examples=50, deadline=None)


# ------------------------------------------------------------------ constant velocity
@pytest.mark.parametrize("t", [2.5, [0.0, 1.0, -3.0], [[0.0, 1.0], [2.0, 4.0]]])
def test_constant_velocity_is_u_t_in_every_shape(t):
    u = np.array([-20.0, 5.0, 1.5])
    motion = ConstantVelocity(u)
    t = np.asarray(t)
    assert motion.displacement(t).shape == motion.velocity(t).shape == (*t.shape, 3)
    np.testing.assert_array_equal(motion.displacement(t), t[..., None] * u)
    np.testing.assert_array_equal(motion.velocity(t), np.broadcast_to(u, (*t.shape, 3)))
    rock = Obstacle([1100.0, 0.0, 0.0], 20.0, velocity=u)
    np.testing.assert_array_equal(rock.position(t), [1100.0, 0.0, 0.0] + t[..., None] * u)


def test_velocity_keyword_builds_the_constant_velocity_model():
    u = (-25.0, 0.0, 0.0)
    a, b = (
        Obstacle([1100, 0, 0], 20.0, velocity=u),
        Obstacle([1100, 0, 0], 20.0, ConstantVelocity(u)),
    )
    assert a == b and hash(a) == hash(b) and a.motion == ConstantVelocity([-25, 0, 0])
    assert Obstacle([1, 2, 3]).motion == Static()  # static stays the default
    assert Obstacle([1, 2, 3], velocity=(0, 0, 0)) != Obstacle([1, 2, 3])  # kept as given


@pytest.mark.parametrize(
    ("build", "parameter"),
    [
        (lambda: Obstacle([0, 0, 0], velocity=[np.nan, 0, 0]), "obstacle.velocity"),
        (lambda: Obstacle([0, 0, 0], velocity=[np.inf, 0, 0]), "obstacle.velocity"),
        (lambda: Obstacle([0, 0, 0], velocity=[1.0, 2.0]), "obstacle.velocity"),
        (lambda: Obstacle([0, 0, 0], velocity="fast"), "obstacle.velocity"),
        (lambda: Obstacle([0, 0, 0], velocity=[1, 0, 0], motion=Static()), "obstacle.velocity"),
        (lambda: ConstantVelocity([True, 0, 0]), "obstacle.velocity"),
        (lambda: Obstacle(None), "obstacle.center"),
        (lambda: Obstacle([0, 0, 0], motion=ConstantVelocity), "obstacle.motion"),
    ],
)
def test_bad_constant_velocity_is_refused_by_name(build, parameter):
    with pytest.raises(InvalidParameterError) as err:
        build()
    assert err.value.parameter == parameter


# ------------------------------------------------------------------------------ track
@st.composite
def tracks(draw):
    """Times (strictly increasing, some before 0) and NED waypoints."""
    n = draw(st.integers(2, 6))
    steps = [draw(st.floats(0.5, 30.0)) for _ in range(n - 1)]
    times = draw(st.floats(-20.0, 5.0)) + np.concatenate([[0.0], np.cumsum(steps)])
    points = np.array([[draw(st.floats(-2000.0, 2000.0)) for _ in range(3)] for _ in range(n)])
    return times, points


@SETTINGS
@given(tracks(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20))
def test_track_interpolates_like_numpy_between_its_waypoints(track, fractions):
    times, points = track
    motion = Track(times, points)
    t = times[0] + np.asarray(fractions) * (times[-1] - times[0])
    expected = np.stack([np.interp(t, times, points[:, i]) for i in range(3)], axis=-1)
    scale = np.abs(points).max() + 1.0
    np.testing.assert_allclose(motion.position(t), expected, rtol=0, atol=1e-12 * scale)
    np.testing.assert_array_equal(motion.position(times), points)  # exactly at their times
    assert np.all(motion.displacement(0.0) == 0.0)


@SETTINGS
@given(tracks(), st.floats(0.01, 500.0))
def test_track_continues_at_its_end_velocities(track, dt):
    times, points = track
    motion = Track(times, points)
    first = (points[1] - points[0]) / (times[1] - times[0])
    last = (points[-1] - points[-2]) / (times[-1] - times[-2])
    scale = np.abs(points).max() + np.abs([first, last]).max() * (dt + 1.0)
    np.testing.assert_allclose(
        motion.position([times[0] - dt, times[-1] + dt]),
        [points[0] - dt * first, points[-1] + dt * last],
        rtol=0,
        atol=1e-12 * scale,
    )
    np.testing.assert_array_equal(motion.velocity([times[0] - dt, times[-1] + dt]), [first, last])


@SETTINGS
@given(tracks(), st.floats(0.02, 0.98))
def test_track_velocity_is_the_derivative_of_its_position(track, fraction):
    times, points = track
    motion = Track(times, points)
    k = len(times) // 2 - 1
    t = times[k] + fraction * (times[k + 1] - times[k])  # inside segment k
    h = 1e-3 * (times[k + 1] - times[k]) * min(fraction, 1 - fraction)
    fd = (motion.position(t + h) - motion.position(t - h)) / (2 * h)
    speed = np.abs(points).max() / (times[k + 1] - times[k])
    np.testing.assert_allclose(motion.velocity(t), fd, rtol=1e-6, atol=1e-6 * speed)
    # right-continuous: at a waypoint, the segment that starts there
    exact = (points[k + 1] - points[k]) / (times[k + 1] - times[k])
    np.testing.assert_array_equal(motion.velocity(times[k]), exact)


def test_track_shapes_follow_t():
    motion = Track([0, 10, 20], [[1000, 0, 0], [800, 0, 0], [800, 200, 0]])
    for t in (3.0, np.linspace(0, 30, 7), np.linspace(0, 30, 6).reshape(2, 3)):
        assert motion.displacement(t).shape == motion.velocity(t).shape == (*np.shape(t), 3)
    assert motion.displacement(0.0).tolist() == [0.0, 0.0, 0.0]


def test_obstacle_on_a_track_starts_where_the_track_is_at_t0():
    track = Track([-10.0, 30.0], [[0.0, 0.0, 0.0], [400.0, 0.0, 0.0]])  # 10 m/s north
    rock = Obstacle(None, 5.0, motion=track)
    assert rock.center == (100.0, 0.0, 0.0)
    assert Obstacle((100.0, 0.0, 0.0), 5.0, track) == rock
    np.testing.assert_array_equal(rock.position([-10.0, 30.0]), track.waypoints)
    with pytest.raises(InvalidParameterError) as err:
        Obstacle((0.0, 0.0, 0.0), motion=track)  # the first waypoint is not the centre at 0
    assert err.value.parameter == "obstacle.center" and "100" in str(err.value)


@pytest.mark.parametrize(
    ("times", "waypoints", "parameter"),
    [
        ([0, 5, 5], [[0, 0, 0]] * 3, "obstacle.track.times"),  # not strictly increasing
        ([0, 5, 3], [[0, 0, 0]] * 3, "obstacle.track.times"),
        ([0], [[0, 0, 0]], "obstacle.track.times"),  # fewer than two waypoints
        ([], [], "obstacle.track.times"),
        ([0, np.nan], [[0, 0, 0]] * 2, "obstacle.track.times"),
        ([0, np.inf], [[0, 0, 0]] * 2, "obstacle.track.times"),
        ([[0, 1], [2, 3]], [[0, 0, 0]] * 4, "obstacle.track.times"),
        (["0", "1"], [[0, 0, 0]] * 2, "obstacle.track.times"),
        ([0, 1e-320], [[0, 0, 0], [1e10, 0, 0]], "obstacle.track.times"),  # overflows
        ([0, 1], [[0, 0, 0], [np.nan, 0, 0]], "obstacle.track.waypoints"),
        ([0, 1], [[0, 0, 0], [np.inf, 0, 0]], "obstacle.track.waypoints"),
        ([0, 1], [[0, 0], [1, 0]], "obstacle.track.waypoints"),  # not NED points
        ([0, 1, 2], [[0, 0, 0]] * 2, "obstacle.track.waypoints"),  # one per time
        ([0, 1], [[0, 0, 0], [1, 0]], "obstacle.track.waypoints"),  # ragged
        ([0, 1], [[0, 0, 0], [True, 0, 0]], "obstacle.track.waypoints"),
    ],
)
def test_bad_track_is_refused_by_name(times, waypoints, parameter):
    with pytest.raises(InvalidParameterError) as err:
        Track(times, waypoints)
    assert err.value.parameter == parameter


def test_motion_models_are_frozen_and_hashable():
    a = Track(np.array([0.0, 10.0]), np.array([[0.0, 0, 0], [100.0, 0, 0]]))
    b = Track([0, 10], [[0, 0, 0], [100, 0, 0]])
    assert a == b and hash(a) == hash(b) and len({a, b, ConstantVelocity([10, 0, 0])}) == 2
    a.position(5.0)  # the cached arrays are not part of the value
    assert a == b and hash(a) == hash(b)
    for model, name in ((a, "times"), (ConstantVelocity([1, 0, 0]), "vector")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(model, name, None)
    scenario = thesis_scenario(1).replace(obstacle=Obstacle((150, 150, 10), velocity=(1, 0, 0)))
    assert hash(scenario) == hash(scenario.replace())  # scenarios stay cacheable


def test_reprs_stay_short():
    times = np.arange(100.0)
    track = Track(times, np.stack([times * 10, times, np.zeros(100)], axis=1))
    assert repr(track) == "Track(100 waypoints, t = 0..99 s, (0, 0, 0) -> (990, 99, 0))"
    assert len(repr(Obstacle(None, 5.0, motion=track))) < 130
    assert repr(Obstacle([1, 2, 3], velocity=[4, 5, 6])) == (
        "Obstacle(center=(1.0, 2.0, 3.0), radius=0.0, "
        "motion=ConstantVelocity(vector=(4.0, 5.0, 6.0)))"
    )
    assert (
        repr(Obstacle([1, 2, 3]))
        == "Obstacle(center=(1.0, 2.0, 3.0), radius=0.0, motion=Static())"
    )


def test_a_track_can_be_replaced_only_consistently():
    rock = Obstacle(None, motion=Track([0, 10], [[100, 0, 0], [0, 0, 0]]))
    assert dataclasses.replace(rock, radius=3.0).radius == 3.0
    with pytest.raises(InvalidParameterError) as err:
        dataclasses.replace(rock, center=(50.0, 0.0, 0.0))
    assert err.value.parameter == "obstacle.center"


# ------------------------------------------------------------------------------- TOML
INTRUDERS = {
    "straight": Obstacle((150.0, 150.0, 10.0), 5.0, velocity=(-3.0, 2.0, 0.5)),
    "at rest": Obstacle((150.0, 150.0, 10.0), velocity=(0.0, 0.0, 0.0)),
    "turning": Obstacle(
        None,
        5.0,
        motion=Track([-5.0, 10.0, 30.0], [[170, 150, 10], [140, 150, 10], [140, 90, 10]]),
    ),
}


@pytest.mark.parametrize("name", INTRUDERS)
def test_moving_obstacles_round_trip_through_toml(name, tmp_path):
    scenario = thesis_scenario(1).replace(obstacle=INTRUDERS[name])
    path = save_scenario(scenario, tmp_path / "intruder.toml")
    assert load_scenario(path) == scenario
    assert Scenario.from_dict(scenario.to_dict()) == scenario
    text = path.read_text()
    motion = scenario.obstacle.motion
    assert ("[obstacle.track]" in text) == isinstance(motion, Track)
    assert ("velocity = [" in text.split("[obstacle]")[1]) == isinstance(motion, ConstantVelocity)


def test_static_obstacle_is_written_as_before():
    assert set(thesis_scenario(1).to_dict()["obstacle"]) == {"center", "radius"}


def _intruder_file(tmp_path: pathlib.Path, obstacle: str) -> pathlib.Path:
    path = tmp_path / "intruder.toml"
    path.write_text(
        "start = [0.0, 0.0, 10.0]\nvelocity = [30.0, 30.0, 0.0]\nr_sphere = 50.0\n"
        f"detection_distance = 75.0\n\n{obstacle}\n",
        encoding="utf-8",
    )
    return path


def test_track_read_by_hand_without_a_center(tmp_path):
    path = _intruder_file(
        tmp_path,
        "[obstacle]\nradius = 5.0\n\n[obstacle.track]\ntimes = [0, 10]\n"
        "waypoints = [[150, 150, 10], [100, 150, 10]]",
    )
    obstacle = load_scenario(path).obstacle
    assert obstacle.center == (150.0, 150.0, 10.0)
    assert obstacle.velocity(3.0).tolist() == [-5.0, 0.0, 0.0]


@pytest.mark.parametrize(
    ("obstacle", "parameter"),
    [
        ("[obstacle]\ncenter = [150, 150, 10]\nvelocity = [1, 0]", "obstacle.velocity"),
        (
            "[obstacle]\ncenter = [150, 150, 10]\nvelocity = [1, 0, 0]\n\n[obstacle.track]\n"
            "times = [0, 1]\nwaypoints = [[150, 150, 10], [151, 150, 10]]",
            "obstacle.track",
        ),
        ("[obstacle]\ncenter = [150, 150, 10]\ntrack = [0, 1]", "obstacle.track"),
        (
            "[obstacle.track]\ntimes = [0, 1]\nwaypoints = [[150, 150, 10], [151, 150, 10]]\n"
            "speed = 3",
            "obstacle.track.speed",
        ),
        ("[obstacle.track]\ntimes = [0, 1]", "obstacle.track.waypoints"),
        (
            "[obstacle.track]\ntimes = [1, 0]\nwaypoints = [[150, 150, 10], [151, 150, 10]]",
            "obstacle.track.times",
        ),
        (
            "[obstacle]\ncenter = [0, 0, 0]\n\n[obstacle.track]\ntimes = [0, 1]\n"
            "waypoints = [[150, 150, 10], [151, 150, 10]]",
            "obstacle.center",
        ),
        ("[obstacle]\nradius = 1.0", "obstacle.center"),
        ("[obstacle]\ncenter = [150, 150, 10]\nspin = 1", "obstacle.spin"),
    ],
)
def test_bad_moving_obstacles_in_files_are_refused_by_name(tmp_path, obstacle, parameter):
    with pytest.raises(InvalidParameterError) as err:
        load_scenario(_intruder_file(tmp_path, obstacle))
    assert err.value.parameter == parameter


@dataclasses.dataclass(frozen=True)
class Hover:
    """A user-defined motion: at rest, but not a built-in model."""

    def displacement(self, t):
        return np.zeros((*np.shape(t), 3))

    def velocity(self, t):
        return np.zeros((*np.shape(t), 3))


def test_user_defined_motion_has_no_toml_form(tmp_path):
    scenario = thesis_scenario(1).replace(obstacle=Obstacle((150, 150, 10), motion=Hover()))
    with pytest.raises(InvalidParameterError, match="built-in motion models") as err:
        save_scenario(scenario, tmp_path / "hover.toml")
    assert err.value.parameter == "obstacle.motion"
    assert not (tmp_path / "hover.toml").exists()


def test_intruder_inside_the_sphere_at_the_start_is_refused():
    track = Track([0, 10], [[20, 20, 10], [300, 300, 10]])
    with pytest.raises(InvalidParameterError) as err:
        thesis_scenario(1).replace(obstacle=Obstacle(None, motion=track))
    assert err.value.parameter == "start"


# ---------------------------------------------------------------- replays: static limit
@pytest.mark.parametrize("number", [1, 2])
def test_a_motion_at_rest_replays_exactly_as_a_static_obstacle(number):
    static = thesis_scenario(number)
    center = static.obstacle.center
    at_rest = [
        Obstacle(center, velocity=(0.0, 0.0, 0.0)),
        Obstacle(center, motion=Track([-5.0, 3.0, 40.0], [center] * 3)),
    ]
    reference = simulate(static)
    for obstacle in at_rest:
        traj = simulate(static.replace(obstacle=obstacle))
        assert traj.events == reference.events and traj.status == reference.status == "ok"
        np.testing.assert_array_equal(traj.t, reference.t)
        np.testing.assert_array_equal(traj.position, reference.position)
        assert traj.metrics() == reference.metrics()


def test_metrics_follow_the_obstacle_along_its_track():
    times = np.array([-10.0, 4.0, 60.0])
    points = np.array([[180.0, 150.0, 10.0], [160.0, 150.0, 10.0], [160.0, 60.0, 10.0]])
    scenario = thesis_scenario(1).replace(obstacle=Obstacle(None, motion=Track(times, points)))
    traj = simulate(scenario)
    assert traj.t[-1] < times[-1]
    where = np.stack([np.interp(traj.t, times, points[:, i]) for i in range(3)], axis=-1)
    dist = np.linalg.norm(traj.position - where, axis=1)
    m = traj.metrics()
    assert m.min_distance == pytest.approx(dist.min(), rel=1e-12)
    assert m.clearance == pytest.approx(dist.min() - scenario.r_sphere, rel=1e-9, abs=1e-9)


def test_public_names():
    for name in ("ConstantVelocity", "Track", "collision_cone"):
        assert name in ccm_opt.__all__
    assert ccm_opt.sim.Track is Track and ccm_opt.sim.ConstantVelocity is ConstantVelocity
    assert isinstance(Track([0, 1], [[0, 0, 0], [1, 0, 0]]), ccm_opt.ObstacleMotion)
    assert isinstance(ConstantVelocity([1, 0, 0]), ccm_opt.ObstacleMotion)
