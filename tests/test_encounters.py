"""Intruder encounter classes: the straight flights collide (or miss by ``miss``) at the
collision point, checked by brute force on the two lines."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ccm_opt import InvalidParameterError
from ccm_opt.studies.encounters import ENCOUNTER_CLASSES, intruder_scenario


def closest(s, t_end):
    t = np.linspace(0.0, t_end, 400_001)
    vehicle = np.asarray(s.start) + np.outer(t, s.velocity)
    gap = np.linalg.norm(s.obstacle.position(t) - vehicle, axis=1)
    k = int(np.argmin(gap))
    return t[k], gap[k], t[1] - t[0]


@settings(max_examples=25, deadline=None)
@given(
    theta=st.floats(-math.pi, math.pi),
    ratio=st.floats(0.0, 2.0),
    miss=st.floats(-300.0, 300.0),
)
def test_the_straight_flights_meet_at_the_collision_point(theta, ratio, miss):
    v = 75.0
    u = ratio * v
    closing = math.hypot(v - u * math.cos(theta), u * math.sin(theta))
    if closing < 1.0:
        return  # nearly the vehicle's own velocity: covered by the refusal test
    s = intruder_scenario(theta, u, speed=v, miss=miss)
    t_c = 1.25 * s.detection_distance / closing
    t, gap, dt = closest(s, 2 * t_c)
    assert t == pytest.approx(t_c, abs=2 * dt)
    assert gap == pytest.approx(abs(miss), abs=closing * dt + 1e-9)
    start_range = np.linalg.norm(np.subtract(s.obstacle.position(0.0), s.start))
    assert start_range > s.detection_distance
    np.testing.assert_allclose(np.linalg.norm(s.obstacle.velocity(0.0)), u, atol=1e-12)


@pytest.mark.parametrize("name", list(ENCOUNTER_CLASSES))
def test_the_classes_fly_their_crossing_angle(name):
    s = intruder_scenario(name, 30.0)
    u = s.obstacle.velocity(0.0)
    angle = math.acos(np.clip(u @ np.asarray(s.velocity) / (30.0 * s.speed), -1, 1))
    assert angle == pytest.approx(abs(ENCOUNTER_CLASSES[name]), abs=1e-12)
    assert s.plane == "horizontal" and name in s.name


def test_a_static_intruder_is_the_thesis_obstacle_on_the_path():
    s = intruder_scenario("head-on", 0.0, speed=75.0, detection_distance=400.0)
    assert s.obstacle.velocity(3.0).tolist() == [0.0, 0.0, 0.0]
    assert s.obstacle.center == pytest.approx((500.0, 0.0, 0.0))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(crossing_angle="sideways", intruder_speed=10.0), "crossing_angle"),
        (dict(crossing_angle=0.0, intruder_speed=75.0), "intruder_speed"),
        (dict(crossing_angle=1.0, intruder_speed=-1.0), "intruder_speed"),
        (dict(crossing_angle=math.nan, intruder_speed=10.0), "crossing_angle"),
        (dict(crossing_angle=math.pi, intruder_speed=10.0, lead_time=1.0), "lead_time"),
        (dict(crossing_angle=math.pi, intruder_speed="10"), "intruder_speed"),
    ],
)
def test_bad_encounters_are_refused(kwargs, name):
    with pytest.raises(InvalidParameterError, match=f"^{name}="):
        intruder_scenario(**kwargs)
