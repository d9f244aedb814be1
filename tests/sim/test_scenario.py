"""Scenario objects: validation naming the field, TOML round trips, thesis presets, sizing."""

from __future__ import annotations

import math

import numpy as np
import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

from ccm_opt import Obstacle, Scenario, Vehicle, load_scenario, resolve_radius
from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.geometry import G0
from ccm_opt.studies.thesis import scenario as thesis_scenario


def base(**changes):
    data = dict(
        start=(0.0, 0.0, 10.0),
        velocity=(30.0, 30.0, 0.0),
        obstacle=Obstacle((150.0, 150.0, 10.0)),
        r_sphere=50.0,
        detection_distance=75.0,
    )
    data.update(changes)
    return Scenario(**data)


def test_thesis_tables():
    one, two = thesis_scenario(1), thesis_scenario(2)
    assert one.start == (0.0, 0.0, 10.0) and one.velocity == (30.0, 30.0, 0.0)
    assert one.obstacle.center == (150.0, 150.0, 10.0) and one.plane == "horizontal"
    assert two.start == (0.0, 0.0, 0.0) and two.velocity == (30.0, 0.0, 30.0)
    assert two.obstacle.center == (150.0, 0.0, 150.0) and two.plane == "vertical"
    for s in (one, two):
        assert (s.r_sphere, s.detection_distance) == (50.0, 75.0)
        assert s.speed == pytest.approx(30 * math.sqrt(2))
    assert (one.turn, two.turn) == ("right", "up")


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        (dict(r_sphere=0.0), "r_sphere"),
        (dict(r_sphere=math.nan), "r_sphere"),
        (dict(obstacle=Obstacle((150, 150, 10), radius=50.0)), "r_sphere"),
        (dict(detection_distance=50.0), "detection_distance"),
        (dict(detection_distance=math.nan), "detection_distance"),
        (dict(velocity=(0.0, 0.0, 0.0)), "velocity"),
        (dict(velocity=(30.0, math.nan, 0.0)), "velocity"),
        (dict(velocity=(30.0, 30.0, 1.0)), "velocity"),  # climbing, horizontal plane
        (dict(velocity=(0.0, 0.0, 30.0), plane="vertical"), "velocity"),
        (dict(start=(150.0, 120.0, 10.0)), "start"),
        (dict(start=(math.nan, 0.0, 10.0)), "start"),
        (dict(start=(0.0, 0.0)), "start"),
        (dict(plane="oblique"), "plane"),
        (dict(turn="up"), "turn"),
        (dict(vehicle=Vehicle(speed_max=40.0)), "velocity"),
        (dict(r_sphere="best"), "r_sphere"),
        (dict(r_sphere="optimal"), "r_sphere"),  # no a_max to size against
        (dict(obstacle=(150, 150, 10)), "obstacle"),
    ],
)
def test_cannot_be_flown(changes, field):
    with pytest.raises(InvalidParameterError) as err:
        base(**changes)
    assert err.value.parameter == field
    assert isinstance(err.value, ValueError)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(a_max=0.0), "a_max"),
        (dict(a_max=math.nan), "a_max"),
        (dict(speed_min=-1.0), "speed_min"),
        (dict(speed_min=50.0, speed_max=40.0), "speed_min"),
    ],
)
def test_vehicle_validation(kwargs, field):
    with pytest.raises(InvalidParameterError) as err:
        Vehicle(**kwargs)
    assert err.value.parameter == field


def test_obstacle_validation():
    with pytest.raises(InvalidParameterError) as err:
        Obstacle((0, 0, 0), radius=-1.0)
    assert err.value.parameter == "obstacle.radius"


def test_toml_round_trip(tmp_path):
    s = base(vehicle=Vehicle(a_max=5 * G0, speed_min=20.0), name="study", turn="left")
    path = s.to_toml(tmp_path / "s.toml")
    assert Scenario.from_toml(path) == s
    assert "a_max" in path.read_text()


def test_toml_unknown_and_missing_fields(tmp_path):
    path = tmp_path / "bad.toml"
    good = thesis_scenario(1).to_toml(tmp_path / "ok.toml").read_text()
    path.write_text("speed = 3\n" + good)
    with pytest.raises(InvalidParameterError) as err:
        load_scenario(path)
    assert err.value.parameter == "speed"
    path.write_text(good + "mass = 3\n")  # lands in the [vehicle] table
    with pytest.raises(InvalidParameterError) as err:
        load_scenario(path)
    assert err.value.parameter == "vehicle.mass"
    path.write_text("start = [0, 0, 0]\nvelocity = [1, 0, 0]\n[obstacle]\ncenter = [9, 0, 0]\n")
    with pytest.raises(InvalidParameterError) as err:
        load_scenario(path)
    assert err.value.parameter == "r_sphere"
    path.write_text("start = [0, 0")
    with pytest.raises(InvalidParameterError) as err:
        load_scenario(path)
    assert err.value.parameter == "path"
    with pytest.raises(InvalidParameterError):
        load_scenario(tmp_path / "missing.toml")


def test_toml_validates_like_the_constructor(tmp_path):
    path = tmp_path / "s.toml"
    text = (
        thesis_scenario(1).to_toml(path).read_text().replace("r_sphere = 50.0", "r_sphere = 80.0")
    )
    path.write_text(text)
    with pytest.raises(InvalidParameterError) as err:
        load_scenario(path)
    assert err.value.parameter == "detection_distance"


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        (dict(velocity=(1e200, 0.0, 0.0)), "velocity"),  # squared, the norm overflowed to inf
        (dict(velocity=(1e-200, 0.0, 0.0)), "velocity"),  # squared, it underflowed to zero
        (dict(velocity=(1e51, 0.0, 0.0)), "velocity"),
        (dict(r_sphere=1e300), "r_sphere"),
        (dict(r_sphere=1e-60), "r_sphere"),
        (dict(detection_distance=1e300), "detection_distance"),
        (dict(start=(0.0, 1e60, 10.0)), "start"),
        (dict(obstacle=Obstacle((1e300, 150.0, 10.0))), "obstacle.center"),
        (dict(obstacle=Obstacle((150, 150, 10), radius=1e-60)), "obstacle.radius"),
        (dict(obstacle=Obstacle((150, 150, 10), velocity=(-1e60, 0, 0))), "obstacle.velocity"),
        (
            dict(obstacle=None, obstacles=[Obstacle((300, 10, 10)), Obstacle((1e300, 0, 10))]),
            "obstacles[1].center",
        ),
    ],
)
def test_numbers_beyond_the_input_range_are_refused(changes, field):
    # INPUT_RANGE (1e-50 to 1e50, SI units) holds for a scenario as for the radius problem
    with pytest.raises(InvalidParameterError, match="INPUT_RANGE") as err:
        base(**changes)
    assert err.value.parameter == field


def test_a_tiny_velocity_is_measured_not_called_zero():
    with pytest.raises(InvalidParameterError) as err:
        base(velocity=(1e-200, 0.0, 0.0))
    assert "zero" not in err.value.reason and "1e-200" in err.value.reason
    with pytest.raises(InvalidParameterError, match="must not be zero"):
        base(velocity=(0.0, -0.0, 0.0))


def test_the_ends_of_the_input_range_are_accepted():
    # a speed of 1e-50 m/s and lengths of 1e50 m build (the zone checks, not the range, decide)
    slow = base(velocity=(1e-50, 1e-50, 0.0), start=(0.0, 0.0, 1e50))
    assert slow.speed == pytest.approx(math.sqrt(2) * 1e-50)
    assert base(obstacle=Obstacle((150.0, 150.0, 10.0), radius=0.0)).obstacle.radius == 0.0


@pytest.mark.parametrize(
    ("key", "value"),
    [("velocity", [1e200, 0.0, 0.0]), ("velocity", [1e-200, 0.0, 0.0]), ("r_sphere", 1e300)],
)
def test_toml_files_meet_the_input_range(tmp_path, key, value):
    data = thesis_scenario(1).to_dict()
    data[key] = value
    path = tmp_path / "huge.toml"
    path.write_text(tomli_w.dumps(data))
    with pytest.raises(InvalidParameterError, match="INPUT_RANGE") as err:
        load_scenario(path)
    assert err.value.parameter == key


@settings(max_examples=40, deadline=None)
@given(
    start=st.tuples(*[st.floats(-1e3, 1e3)] * 2),
    heading=st.floats(-math.pi, math.pi),
    speed=st.floats(1.0, 300.0),
    r_sphere=st.floats(1.0, 500.0),
    ratio=st.floats(1.01, 10.0),
)
def test_toml_round_trip_random(tmp_path_factory, start, heading, speed, r_sphere, ratio):
    velocity = (speed * math.cos(heading), speed * math.sin(heading), 0.0)
    center = (start[0] + 2 * ratio * r_sphere, start[1], -50.0)
    s = Scenario((*start, -50.0), velocity, Obstacle(center), r_sphere, ratio * r_sphere)
    path = tmp_path_factory.mktemp("toml") / "s.toml"
    assert load_scenario(s.to_toml(path)) == s


def test_replace_revalidates():
    s = thesis_scenario(1)
    assert s.replace(r_sphere=60.0).r_sphere == 60.0
    with pytest.raises(InvalidParameterError):
        s.replace(detection_distance=10.0)


optimize = pytest.importorskip("ccm_opt.optimize")
ROCK = Obstacle((150.0, 150.0, 10.0), radius=10.0)  # optimize_radius needs a physical radius


def test_radius_from_solution():
    sol = optimize.optimize_radius(30 * math.sqrt(2), 75.0, 10.0, 10 * G0)
    s = thesis_scenario(1, r_sphere=sol, obstacle=ROCK)
    assert s.r_sphere == sol.r_sphere and s.radius_solution is sol
    assert s.radius_source.startswith("optimize_radius(objective='thesis'")
    with pytest.raises(InvalidParameterError) as err:
        s.replace(r_sphere=40.0)
    assert err.value.parameter == "r_sphere"
    assert s.replace(r_sphere=40.0, radius_solution=None).radius_source == "given"


def test_radius_optimal_uses_vehicle_limits():
    vehicle = Vehicle(a_max=10 * G0)
    s = resolve_radius(thesis_scenario(1, r_sphere="optimal", vehicle=vehicle, obstacle=ROCK))
    sol = optimize.optimize_radius(s.speed, 75.0, 10.0, vehicle.a_max)
    assert s.r_sphere == pytest.approx(sol.r_sphere, rel=1e-9)
    assert s.radius_solution.feasible


def test_radius_optimal_infeasible_raises():
    s = thesis_scenario(1, r_sphere="optimal", vehicle=Vehicle(a_max=1.0), obstacle=ROCK)
    with pytest.raises(InvalidParameterError) as err:
        resolve_radius(s)
    assert err.value.parameter == "r_sphere"


def test_radius_optimal_from_toml(tmp_path):
    path = tmp_path / "opt.toml"
    text = thesis_scenario(1).to_toml(path).read_text()
    text = text.replace("r_sphere = 50.0", 'r_sphere = "optimal"')
    text = text.replace("a_max = inf", f"a_max = {10 * G0!r}")
    text = text.replace("radius = 0.0", "radius = 10.0")
    path.write_text(text)
    s = resolve_radius(load_scenario(path))
    assert s.radius_solution is not None and np.isfinite(s.r_sphere)


def test_thesis_table_3_and_unknown_tables():
    s = thesis_scenario(3)
    assert s.plane == "3d" and s.avoidance == "away" and s.detection_distance == 100.0
    with pytest.raises(InvalidParameterError) as err:
        thesis_scenario(4)
    assert err.value.parameter == "number"


def test_scenario_runs_no_solver(monkeypatch):
    import ccm_opt.sim.scenario as module

    monkeypatch.setattr(module, "optimize_radius", lambda *a, **k: pytest.fail("solver ran"))
    s = thesis_scenario(1, r_sphere="optimal", vehicle=Vehicle(a_max=10 * G0), obstacle=ROCK)
    assert s.r_sphere == "optimal" and s.radius_solution is None
    assert s.radius_source == "optimize_radius(objective='thesis') when flown"


def test_optimal_radius_follows_a_replace():
    # the energy radius is R_min = V**2 / a_max: it moves with the speed
    s = thesis_scenario(
        1, r_sphere="optimal", vehicle=Vehicle(a_max=10 * G0), obstacle=ROCK, objective="energy"
    )
    faster = s.replace(velocity=(40.0, 40.0, 0.0))
    sol = optimize.optimize_radius(40.0 * math.sqrt(2), 75.0, 10.0, 10 * G0, objective="energy")
    assert faster.r_sphere == "optimal"
    assert resolve_radius(faster).r_sphere == pytest.approx(sol.r_sphere, rel=1e-12)
    assert resolve_radius(faster).r_sphere != pytest.approx(resolve_radius(s).r_sphere)


def test_a_solution_sized_for_another_case_is_refused():
    sized = resolve_radius(
        thesis_scenario(1, r_sphere="optimal", vehicle=Vehicle(a_max=10 * G0), obstacle=ROCK)
    )
    with pytest.raises(InvalidParameterError) as err:
        sized.replace(velocity=(40.0, 40.0, 0.0))
    assert err.value.parameter == "radius_solution" and "speed" in str(err.value)
    again = sized.replace(velocity=(40.0, 40.0, 0.0), r_sphere="optimal", radius_solution=None)
    assert resolve_radius(again).radius_solution.speed == pytest.approx(40.0 * math.sqrt(2))


def test_optimal_radius_round_trips_through_toml(tmp_path):
    s = thesis_scenario(1, r_sphere="optimal", vehicle=Vehicle(a_max=10 * G0), obstacle=ROCK)
    assert load_scenario(s.to_toml(tmp_path / "s.toml")) == s
