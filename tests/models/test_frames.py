"""The plane angle about the velocity and the "away" plane (models.frames) against closed forms."""

import math

import numpy as np
import pytest

from ccm_opt.models.frames import avoidance_direction, away_angle, flight_frame, plane_angle

VELOCITIES = [[30.0, 0.0, 0.0], [20.0, -10.0, 5.0], [0.0, 0.0, -30.0]]


@pytest.mark.parametrize("velocity", VELOCITIES)
@pytest.mark.parametrize("theta", [0.0, 0.3, math.pi / 2, -2.0, math.pi - 1e-9])
def test_plane_angle_inverts_the_angle_of_avoidance_direction(velocity, theta):
    _, right, up = flight_frame(velocity)
    n = avoidance_direction(velocity, theta)
    assert plane_angle(n, right, up) == pytest.approx(theta, abs=1e-14)


@pytest.mark.parametrize("velocity", VELOCITIES)
def test_away_angle_names_the_away_direction(velocity):
    tangent, right, up = flight_frame(velocity)
    start = np.array([1.0, 2.0, 3.0])
    offset = 12.0 * right - 5.0 * up
    center = start + 200.0 * tangent + offset
    n = avoidance_direction(velocity, "away", start, center)
    assert away_angle(offset, right, up) == pytest.approx(plane_angle(n, right, up), abs=1e-14)
    assert away_angle(offset, right, up) == pytest.approx(math.atan2(-12.0, 5.0), abs=1e-14)


def test_away_angle_keeps_the_sign_of_a_negated_zero():
    # an obstacle straight above: the away plane is down, pi, reached from the negative side as
    # the written-out -(q . right) gives it (-0.0), not +pi from the negated vector's +0.0
    _, right, up = flight_frame([30.0, 0.0, 0.0])
    q = np.array([0.0, 0.0, -12.0])
    assert away_angle(q, right, up) == math.atan2(-float(q @ right), -float(q @ up))
    assert abs(away_angle(q, right, up)) == math.pi
