"""Sec. 5.1's two transition rules: region 3 ended by the commanded heading regained, or by the
vehicle a detection distance away from the obstacle again (``transition="distance"``).

The planar and geometric 3D maneuvers are checked against the closed form of the three arcs
(the rules end region 3 at the same point: on the commanded line, 2 dd past the detection
point, ``2 chi1 (R2 + R_sphere) / V`` after detection); the thesis form, whose coupled rates
leave the vehicle off the line, against the distance crossing found independently on the
samples of its heading-rule replay."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

from ccm_opt import Obstacle, Scenario
from ccm_opt.cli.simulate import add_simulate_command
from ccm_opt.errors import InvalidParameterError
from ccm_opt.sim.guidance import TRANSITIONS, ReactiveGuidance, ThesisGuidance
from ccm_opt.sim.replay import simulate
from ccm_opt.sim.trajectory import SETTLE_TOL
from ccm_opt.studies.thesis import scenario as thesis_scenario

SETTLED = "settled at the detection distance"


def _closed_form(dd, r_sphere, speed):
    """Detection to rejoin of the three arcs, by hand: Eq. 4.8, then chi1 of Eqs. 4.17-4.18."""
    r2 = (dd**2 - r_sphere**2) / (2 * r_sphere)
    chi1 = math.acos(r2 / (r2 + r_sphere))
    return 2 * chi1 * (r2 + r_sphere) / speed


def _settle_state(traj):
    """Time, position and velocity of the last sample of region 3 (just before the settle)."""
    k = np.flatnonzero(traj.region == 3)[-1]
    return traj.t[k], traj.position[k], traj.velocity[k]


# ------------------------------------------------------------------ planar and geometric 3D
@pytest.mark.parametrize(
    ("number", "maneuver"), [(1, "curvature"), (2, "curvature"), (3, "curvature"), (1, "sharp")]
)
def test_distance_rule_settles_on_the_line_two_dd_past_detection(number, maneuver):
    s = thesis_scenario(number)
    dd, rs, speed = s.detection_distance, s.r_sphere, s.speed
    traj = simulate(s, maneuver, transition="distance")
    assert traj.status == "ok" and traj.transition == "distance"
    assert traj.events[-1].name == SETTLED and traj.events[-1].region_to == 4
    t_det = traj.event_time(1)
    t_end, p_end, _ = _settle_state(traj)
    assert t_end == traj.events[-1].time
    if maneuver == "curvature":
        expected = _closed_form(dd, rs, speed)
    else:  # the sharp turn: two tangents of length sqrt(dd^2 - R^2) and an arc of 2 alpha
        expected = (2 * math.sqrt(dd**2 - rs**2) + 2 * math.asin(rs / dd) * rs) / speed
    assert t_end - t_det == pytest.approx(expected, abs=1e-8)
    # where it settles: a detection distance from the obstacle, on the commanded line, 2 dd
    # along it from the detection point (the mirror image of the detection point)
    tangent = np.asarray(s.velocity) / speed
    center = np.asarray(s.obstacle.center)
    assert np.linalg.norm(p_end - center) == pytest.approx(dd, abs=1e-7)
    np.testing.assert_allclose(p_end, traj.plan.detection_point + 2 * dd * tangent, atol=1e-6)
    m = traj.metrics()
    assert m.settled and m.final_offset <= SETTLE_TOL * dd and m.final_heading_error < 1e-12
    np.testing.assert_allclose(traj.velocity[-1], s.velocity, atol=1e-9)


@pytest.mark.parametrize("number", [1, 2, 3])
def test_both_rules_fly_the_same_maneuver_in_the_plane(number):
    """The thesis: the distance rule "works on a 2D motion" (and in the geometric 3D form)."""
    s = thesis_scenario(number)
    heading, distance = simulate(s), simulate(s, transition="distance")
    assert heading.transition == "heading" and heading.events[-1].name != SETTLED
    np.testing.assert_allclose(
        [e.time for e in distance.events], [e.time for e in heading.events], atol=1e-9
    )
    # the jump of the settle is the heading error the integrator leaves at the crossing
    assert abs(distance.events[-1].heading_jump) < 1e-8
    a, b = heading.metrics(), distance.metrics()
    assert b.energy == pytest.approx(a.energy, rel=1e-9)
    assert b.maneuver_duration == pytest.approx(a.maneuver_duration, abs=1e-9)
    assert b.rejoin_offset == pytest.approx(a.rejoin_offset, abs=1e-8)


def test_off_path_obstacle_settles_at_the_mirror_of_detection():
    """Offset h: the maneuver is symmetric about the normal through the obstacle."""
    center = [300.0, -20.0, 0.0]
    s = Scenario([0.0, 0.0, 0.0], [40.0, 0.0, 0.0], Obstacle(center), 60.0, 150.0)
    traj = simulate(s, transition="distance")
    assert traj.status == "ok"
    along = 300.0 - math.sqrt(150.0**2 - 20.0**2)  # detection point on the line
    assert traj.plan.detection_point[0] == pytest.approx(along, abs=1e-6)
    _, p_end, _ = _settle_state(traj)
    np.testing.assert_allclose(p_end, [600.0 - along, 0.0, 0.0], atol=1e-6)
    assert traj.events[-1].time - traj.event_time(1) == pytest.approx(
        simulate(s).metrics().maneuver_duration, abs=1e-9
    )


def test_start_inside_dd_settles_at_the_distance_of_detection():
    """The threshold is the distance at detection ("a detection distance away ... again")."""
    s = thesis_scenario(1)
    start = (150 - 60 / math.sqrt(2), 150 - 60 / math.sqrt(2), 10.0)
    traj = simulate(s.replace(start=start), transition="distance")
    assert traj.status == "ok" and traj.plan.detection_distance == pytest.approx(60.0)
    _, p_end, _ = _settle_state(traj)
    np.testing.assert_allclose(
        p_end, [150 + 60 / math.sqrt(2), 150 + 60 / math.sqrt(2), 10.0], atol=1e-6
    )
    assert traj.events[-1].time == pytest.approx(_closed_form(60.0, 50.0, s.speed), abs=1e-8)


def test_a_late_discrete_settle_is_not_rejoined():
    """A 20 Hz loop sees the distance late: settled on the heading, off the line, and said so."""
    s = thesis_scenario(1)
    traj = simulate(s, guidance_rate=20.0, transition="distance")
    t_end = traj.events[-1].time
    assert traj.events[-1].name == SETTLED and t_end * 20.0 == pytest.approx(round(t_end * 20.0))
    m = traj.metrics()
    assert m.final_heading_error < 1e-12 and m.final_offset > SETTLE_TOL * 75.0
    assert traj.status == "Not_Rejoined" and "off the commanded line" in traj.detail


# ------------------------------------------------------------------ the thesis form (Table 3)
@pytest.fixture(scope="module")
def table3():
    s = thesis_scenario(3)
    return s, simulate(s, form="thesis"), simulate(s, form="thesis", transition="distance")


def test_thesis_form_settles_where_its_distance_first_returns_to_dd(table3):
    s, heading, distance = table3
    center, dd = np.asarray(s.obstacle.center), s.detection_distance
    # independent: the distance crossing on the heading rule's samples (same flight up to
    # there), a cubic spline through them and a bracketing root
    t3 = heading.event_time(3)
    mask = (heading.region == 3) & (heading.t > t3)
    t, p = heading.t[mask], heading.position[mask]
    spline = CubicSpline(t, p)
    gap = np.linalg.norm(p - center, axis=1) - dd
    k = int(np.flatnonzero(gap > 0)[0])
    root = brentq(lambda u: np.linalg.norm(spline(u) - center) - dd, t[k - 1], t[k], xtol=1e-13)
    t_end, p_end, v_end = _settle_state(distance)
    assert t_end == pytest.approx(root, abs=1e-9)  # event_tol 1e-10 s
    np.testing.assert_allclose(p_end, spline(t_end), atol=1e-7)
    assert distance.events[-1].name == SETTLED
    # the settle: commanded heading and elevation from where it is, a jump of the angle the
    # velocity makes with the commanded direction, then straight and parallel to the line
    tangent = np.asarray(s.velocity) / s.speed
    angle = math.atan2(np.linalg.norm(np.cross(v_end, tangent)), v_end @ tangent)
    assert abs(distance.events[-1].heading_jump) == pytest.approx(angle, abs=1e-12)
    assert angle > math.radians(10)
    np.testing.assert_allclose(distance.velocity[-1], s.velocity, atol=1e-9)
    rel = p_end - np.asarray(s.start)
    offset = np.linalg.norm(rel - (rel @ tangent) * tangent)
    m = distance.metrics()
    assert m.final_offset == pytest.approx(offset, abs=1e-9) and offset > 1.0
    assert m.maneuver_complete and not m.settled
    for flag in ("settled at the detection distance by a jump", "off the commanded line"):
        assert flag in distance.detail
    assert distance.status == "Sphere_Violated"  # the graver trouble comes first, as before
    # no turn after the settle: the energy is the heading rule's up to the crossing (the two
    # replays share their samples until then; the last one interpolated at the crossing)
    upto = heading.t <= t_end
    a2 = heading.a_lat**2
    end = CubicSpline(t, a2[mask])(t_end)
    early = np.trapezoid(np.append(a2[upto], end), np.append(heading.t[upto], t_end))
    assert m.energy == pytest.approx(early, rel=1e-9)
    assert m.energy < heading.metrics().energy


def test_transition_is_checked_and_recorded():
    s = thesis_scenario(1)
    assert TRANSITIONS == ("heading", "distance")
    with pytest.raises(InvalidParameterError) as err:
        simulate(s, transition="position")
    assert err.value.parameter == "transition"
    for law in (ReactiveGuidance, ThesisGuidance):
        with pytest.raises(InvalidParameterError, match="transition"):
            law(s, transition="position")
    law = ReactiveGuidance(s, transition="distance")
    traj = simulate(s, guidance=law)
    assert traj.transition == "distance" and traj.events[-1].name == SETTLED
    assert "distance transition" in repr(traj) and "transition" not in repr(simulate(s))


def test_cli_transition(capsys):
    parser = argparse.ArgumentParser()
    add_simulate_command(parser.add_subparsers())
    args = parser.parse_args(["simulate", "--scenario", "thesis-1", "--transition", "distance"])
    assert args.run(args) == 0
    out = capsys.readouterr().out
    assert "curvature, geometric form, distance transition" in out and SETTLED in out
    args = parser.parse_args(["simulate", "--scenario", "thesis-1"])
    assert args.run(args) == 0
    assert "transition" not in capsys.readouterr().out
    with pytest.raises(SystemExit):
        parser.parse_args(["simulate", "--scenario", "thesis-1", "--transition", "position"])
