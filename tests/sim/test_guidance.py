"""The reactive guidance law: signals, the plan at detection, planes, off-path obstacles."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from ccm_opt import Obstacle
from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.geometry import arc_centers, sharp_maneuver, sharp_turn_point, three_arc_point
from ccm_opt.models.kinematics import rotate_about_axis, rotation_heading, turn_acceleration
from ccm_opt.sim.guidance import ReactiveGuidance, plan_maneuver, plane_frame, reference_path
from ccm_opt.sim.guidance.base import ParameterLayout
from ccm_opt.sim.guidance.planar import turn_command
from ccm_opt.sim.guidance.signals import guidance_signals
from ccm_opt.sim.vehicles import PointMass
from ccm_opt.studies.thesis import scenario as thesis_scenario

V = 30 * math.sqrt(2)


def detection_point(s):
    """Table geometry by hand: the obstacle is on the path, dd before it."""
    center, start = np.asarray(s.obstacle.center), np.asarray(s.start)
    u = (center - start) / np.linalg.norm(center - start)
    return center - s.detection_distance * u


@pytest.mark.parametrize("number", [1, 2])
def test_plan_matches_eq_4_8_to_4_19(number):
    s = thesis_scenario(number)
    plan = plan_maneuver(s, detection_point(s), s.velocity)
    dd, rs = 75.0, 50.0
    r2 = (dd**2 - rs**2) / (2 * rs)  # Eq. 4.8
    delta = math.asin(r2 / (r2 + rs))  # Eq. 4.18
    assert plan.needed and plan.offset == pytest.approx(0.0, abs=1e-9)
    assert plan.r2 == pytest.approx(r2, rel=1e-12)
    assert plan.chi1 == pytest.approx(math.pi / 2 - delta, rel=1e-12)  # Eq. 4.17
    assert plan.ell == pytest.approx(rs * math.sin(delta), rel=1e-12)  # Eq. 4.19
    np.testing.assert_allclose(plan.a_lat, [V**2 / r2, V**2 / rs, V**2 / r2], rtol=1e-12)
    rates = [np.linalg.norm(law.turn_rate) for law in plan.laws]
    np.testing.assert_allclose(rates, [V / r2, V / rs, V / r2], rtol=1e-12)  # Eq. 4.7
    # region 1 and 3 turn away from the obstacle, region 2 the other way
    signs = [np.sign(np.dot(law.turn_rate, plan.normal)) for law in plan.laws]
    assert signs == [1.0, -1.0, 1.0]
    np.testing.assert_allclose(plan.centers[1], s.obstacle.center, atol=1e-9)


def test_planes_and_default_turn_side():
    one, two = thesis_scenario(1), thesis_scenario(2)
    _, right = plane_frame(one)
    t2, up = plane_frame(two)
    np.testing.assert_allclose(right, [-1 / math.sqrt(2), 1 / math.sqrt(2), 0.0], atol=1e-15)
    assert up[2] < 0 and abs(up @ t2) < 1e-15 and up[1] == 0.0  # up is -down in NED
    n1 = plan_maneuver(one, detection_point(one), one.velocity).avoid_direction
    n2 = plan_maneuver(two, detection_point(two), two.velocity).avoid_direction
    np.testing.assert_allclose(n1, right, atol=1e-12)
    np.testing.assert_allclose(n2, up, atol=1e-12)
    left = plan_maneuver(one.replace(turn="left"), detection_point(one), one.velocity)
    np.testing.assert_allclose(left.avoid_direction, -right, atol=1e-12)
    down = plan_maneuver(two.replace(turn="down"), detection_point(two), two.velocity)
    np.testing.assert_allclose(down.avoid_direction, -up, atol=1e-12)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_off_path_turns_away_and_uses_offset_r2(side):
    s = thesis_scenario(1)
    _, right = plane_frame(s)
    h = 20.0
    center = np.asarray(s.obstacle.center) + side * h * right
    s = s.replace(obstacle=Obstacle(center))
    rel_d = 100.0
    pos = center - side * h * right - rel_d * np.asarray(s.velocity) / V
    plan = plan_maneuver(s, pos, s.velocity)
    assert plan.needed
    np.testing.assert_allclose(plan.avoid_direction, -side * right, atol=1e-12)
    assert plan.offset == pytest.approx(h, rel=1e-12)
    dd2 = rel_d**2 + h**2
    assert plan.r2 == pytest.approx((dd2 - 50.0**2) / (2 * (50.0 - h)), rel=1e-12)  # NOTES


def test_path_clear_needs_no_maneuver():
    s = thesis_scenario(1)
    _, right = plane_frame(s)
    s = s.replace(obstacle=Obstacle(np.asarray(s.obstacle.center) + 60.0 * right))
    plan = plan_maneuver(s, [60.0, 60.0, 10.0], s.velocity)
    assert not plan.needed and plan.miss_distance == pytest.approx(60.0)
    assert plan.laws == ()


def test_out_of_plane_obstacle_cuts_a_smaller_circle():
    s = thesis_scenario(1)
    s = s.replace(obstacle=Obstacle((150.0, 150.0, 40.0)))  # 30 m below the level path
    plan = plan_maneuver(s, detection_point(thesis_scenario(1)), s.velocity)
    assert plan.needed
    assert plan.r_effective == pytest.approx(40.0)  # sqrt(50**2 - 30**2)
    assert abs(plan.out_of_plane) == pytest.approx(30.0)


def test_signals_against_hand_values():
    pos, vel, obs = np.array([0.0, 10, 0]), np.array([30.0, 0, 0]), np.array([100.0, 0, 0])
    det, rr, off, head = guidance_signals(pos, vel, obs, 75.0, [0, 0, 0], [0, 1, 0], 4.0)
    dist = math.hypot(100, 10)
    assert det == pytest.approx(dist - 75.0)
    assert rr == pytest.approx(-30 * 100 / dist)  # Eq. 4.16: closing
    assert off == pytest.approx(6.0)
    assert head == 0.0


def test_rhs_and_rotation_are_the_kinematics():
    v = np.array([30.0, 10.0, 0.0])
    a = turn_acceleration(v, [0.0, 0.0, 0.5])
    assert a @ v == pytest.approx(0.0) and np.linalg.norm(a) == pytest.approx(
        0.5 * np.linalg.norm(v)
    )
    x, omega = ca.SX.sym("x", 6), ca.SX.sym("omega", 3)  # the point mass under the turn
    planar = ca.Function("planar", [x, omega], [PointMass().rhs(x, turn_command.casadi(x, omega))])
    rhs = planar(np.r_[1.0, 2.0, 3.0, v], [0.0, 0.0, 0.5]).full().ravel()
    np.testing.assert_allclose(rhs, np.r_[v, a])
    np.testing.assert_allclose(
        rotate_about_axis(v, [0, 0, 1.0], 0.3), rotation_heading(0.3) @ v, atol=1e-12
    )


def test_state_machine_sequence():
    s = thesis_scenario(1)
    g = ReactiveGuidance(s)
    x = np.r_[detection_point(s), s.velocity]
    assert g.detects(x)
    names = []
    for region in range(4):
        assert g.region == region
        event, x = g.switch(1.0 + region, x)
        names.append(event.name)
    assert g.region == 4 and g.law().signal is None
    assert names[0] == "detection"
    with pytest.raises(InvalidParameterError):
        g.switch(9.0, x)


def test_distance_rule_ends_region_3_on_the_detection_signal():
    """Sec. 5.1's first rule through the seam: region 3's law, its threshold, the settle."""
    s = thesis_scenario(1)
    g = ReactiveGuidance(s, transition="distance")
    x = np.r_[detection_point(s), s.velocity]
    for _ in range(3):
        event, x = g.switch(1.0, x)
    law = g.law()
    assert g.region == 3 and (law.signal, law.direction) == ("detection", 1)
    assert np.linalg.norm(law.turn_rate) == pytest.approx(V / 31.25)  # V / R2 (Eq. 4.7)
    q = g.signal_parameters()
    assert q[3] == g.plan.detection_distance == pytest.approx(75.0)
    # the settle at a velocity 0.2 rad off the commanded direction, towards n: a jump of -0.2
    t, n = g.plan.tangent, g.plan.avoid_direction
    turned = 30 * math.sqrt(2) * (math.cos(0.2) * t + math.sin(0.2) * n)
    event, after = g.switch(5.0, np.r_[detection_point(s), turned])
    assert event.name == "settled at the detection distance" and g.region == 4
    assert event.heading_jump == pytest.approx(-0.2, abs=1e-12)
    np.testing.assert_allclose(after[3:6], s.velocity, atol=1e-12)
    np.testing.assert_allclose(after[:3], detection_point(s), atol=0)  # not moved


def test_sharp_plan_alpha_is_eq_4_1():
    s = thesis_scenario(1)
    plan = plan_maneuver(s, detection_point(s), s.velocity, "sharp")
    assert plan.alpha == pytest.approx(math.asin(50.0 / 75.0), rel=1e-12)
    assert [np.linalg.norm(law.turn_rate) for law in plan.laws][::2] == [0.0, 0.0]
    alpha, lt, ell, *_ = sharp_maneuver(V, 75.0, 50.0)
    assert lt == pytest.approx(math.sqrt(75.0**2 - 50.0**2))
    assert ell == pytest.approx(50.0 * math.cos(alpha))


@pytest.mark.parametrize("h", [0.0, 15.0])
@pytest.mark.parametrize("point", [three_arc_point, sharp_turn_point])
def test_closed_form_paths_touch_the_avoidance_circle(point, h):
    s = np.linspace(0.0, 300.0, 20001)
    xy, _, region = point(s, 75.0, 50.0, h)
    _, c2, _ = arc_centers(75.0, 50.0, h)
    dist = np.linalg.norm(xy - c2, axis=1)
    assert dist.min() == pytest.approx(50.0, abs=1e-6)
    np.testing.assert_allclose(dist[region == 2], 50.0, atol=1e-9)
    chords = np.linalg.norm(np.diff(xy, axis=0), axis=1) / (s[1] - s[0])
    assert chords.max() < 1 + 1e-9 and chords.min() > 0.9  # continuous (sharp: corners)
    if point is three_arc_point:  # and smooth: the heading has no jump
        np.testing.assert_allclose(chords, 1.0, atol=1e-6)


def test_reference_path_on_path_at_both_ends():
    s = thesis_scenario(2)
    pos, region, _ = reference_path(s, [0.0, 1.0, 30.0])
    assert region.tolist() == [0, 0, 4]
    rel = pos[2] - np.asarray(s.start)
    t = np.asarray(s.velocity) / V
    assert np.linalg.norm(rel - (rel @ t) * t) < 1e-9
    with pytest.raises(InvalidParameterError):
        reference_path(s, [0.0], "loop")


def test_a_parameter_layout_packs_and_unpacks_by_name():
    """The named layout of a law's parameters: parts in order, scalars as scalars, the same
    slices for CasADi symbols as for numbers, and a wrong set of names refused."""
    layout = ParameterLayout(("center", 3), ("dd", 1), ("n", 3))
    q = layout.pack(n=[0.0, 1.0, 0.0], center=[1.0, 2.0, 3.0], dd=75.0)
    assert q.tolist() == [1.0, 2.0, 3.0, 75.0, 0.0, 1.0, 0.0] and layout.size == 7
    parts = layout.unpack(q)
    assert parts["dd"] == 75.0 and parts["n"].tolist() == [0.0, 1.0, 0.0]
    sym = ca.SX.sym("q", layout.size)
    f = ca.Function("f", [sym], [layout.unpack(sym)["center"] * layout.unpack(sym)["dd"]])
    assert f(q).full().ravel().tolist() == [75.0, 150.0, 225.0]
    assert layout.extend(("lead", 1)).unpack(np.append(q, 0.5))["lead"] == 0.5
    with pytest.raises(KeyError, match="dd"):
        layout.pack(center=[0, 0, 0], n=[0, 0, 1])
    # a part of the wrong length is refused, a scalar is not spread over a vector's slots,
    # and a column packs as its values
    for bad in ([1.0, 2.0], 0.0, [1.0, 2.0, 3.0, 4.0]):
        with pytest.raises(ValueError, match="'center'"):
            layout.pack(center=bad, dd=1.0, n=[0, 0, 1])
    with pytest.raises(ValueError):
        layout.pack(center=[0, 0, 0], dd=[1.0, 2.0], n=[0, 0, 1])
    column = layout.pack(center=np.array([[1.0], [2.0], [3.0]]), dd=np.array([75.0]), n=[0, 1, 0])
    assert column.tolist() == q.tolist()
