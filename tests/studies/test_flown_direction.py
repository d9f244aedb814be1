"""The avoidance plane chosen on the flown replay: the ideal geometry, brute force, gravity."""

import math

import numpy as np
import pytest

import ccm_opt
from ccm_opt import G0, GravityPointMass, InvalidParameterError, Obstacle, Scenario, Vehicle
from ccm_opt.studies.flown_plane import FLOWN_MEASURES, flown_direction

V, R, DD = 30.0, 50.0, 150.0
TOL = {"abstol": 1e-12, "reltol": 1e-12}
DRAG = GravityPointMass(V, drag_coefficient=1e-3)
# the obstacle 12 m right of the path and 6 m above it: turning straight away from it is
# n = -q / |q|, down and left, the plane angle atan2(n . right, n . up) = atan2(-12, -6)
AWAY = math.atan2(-12.0, -6.0)


def encounter(center=(300.0, 12.0, -6.0), dynamics=None):
    s = Scenario([0, 0, 0], [V, 0, 0], Obstacle(list(center)), R, DD, plane="3d")
    return s if dynamics is None else s.replace(vehicle=Vehicle(dynamics=dynamics))


def wrapped(a):
    return math.remainder(a, 2 * math.pi)


def flown(s, angle, measure):
    """The measure of one replay, flown here without the study."""
    m = ccm_opt.simulate(s.replace(avoidance=float(angle)), **TOL).metrics()
    return getattr(m, FLOWN_MEASURES[measure])


@pytest.mark.parametrize("measure", ["lateral_energy", "duration"])
def test_the_ideal_point_mass_flies_the_ideal_answer(measure):
    # The ideal point mass flies the three arcs of Eq. 4.8 exactly, to the integrator's
    # tolerance (1e-12) and the switches' (1e-10 s): f_flown = f_ideal + eps with eps ~ 1e-10
    # |f| and smooth, so the minimisers differ by eps' / f'' ~ 1e-9 rad.
    sol = flown_direction(encounter(), measure)
    assert sol.status.startswith("Solve_Succeeded")
    assert abs(wrapped(sol.angle - sol.ideal.angle)) < 1e-6
    assert sol.value == pytest.approx(sol.ideal.value, rel=1e-8)
    assert sol.choices["ideal"] == pytest.approx(sol.value, rel=1e-12)
    assert sol.stationarity < 1e-6 and sol.curvature > 0
    # off the path the ideal answer turns straight away from the offset (optimal_direction)
    assert sol.angle == pytest.approx(AWAY, abs=1e-6)
    assert np.allclose(sol.direction, [0.0, -12.0, 6.0] / np.hypot(12.0, 6.0), atol=1e-6)


@pytest.mark.parametrize(
    ("dynamics", "measure"),
    [(None, "lateral_energy"), (DRAG, "duration"), (DRAG, "lateral_energy")],
    ids=["ideal-energy", "gravity-duration", "gravity-energy"],
)
def test_ipopt_is_no_worse_than_a_brute_force_grid(dynamics, measure):
    # 181 planes over the half circle of directions that turn away from the obstacle, each
    # flown with simulate directly; the answer lies within the grid spacing of the grid's
    # best and is no worse than it, beyond the replay's noise (1e-9 of the measure)
    s = encounter(dynamics=dynamics)
    edge = math.pi / 2 - 2e-3
    angles = AWAY + np.linspace(-edge, edge, 181)
    values = np.array([flown(s, a, measure) for a in angles])
    sol = flown_direction(s, measure)
    best = int(np.argmin(values))
    assert abs(wrapped(sol.angle - angles[best])) <= angles[1] - angles[0]
    assert sol.value <= values[best] + 1e-9 * abs(values[best])
    if best in (0, len(angles) - 1):  # the measure falls to the end of the directions flown
        assert "at a plane edge" in sol.status
    else:
        assert "edge" not in sol.status and sol.curvature > 0


def test_under_gravity_the_climb_is_paid_in_speed_and_the_dive_is_free_of_it():
    # On the path, theta names the side: 0 climbs over the obstacle, pi dives under it.
    s = encounter((300.0, 0.0, 0.0), DRAG)
    ke = flown_direction(s, "kinetic_energy_lost")
    pe = flown_direction(s, "potential_energy")
    # the climb holds potential energy and pays it in speed, the engine paying part
    # (V_trim balances the drag: slower, thrust exceeds it); the dive holds none and loses
    # only the drag of its extra speed on the way back up to the line
    assert 0 < ke.choices["up"] < pe.choices["up"]
    assert ke.choices["down"] < ke.choices["up"]
    assert pe.choices["down"] == 0.0 and pe.value == 0.0 < pe.choices["up"]
    assert pe.direction[2] >= 0  # the answer does not climb
    # a level turn trades no height: it costs what the ideal point mass pays, 0 of speed
    assert ke.value < 1e-6 * V**2 and abs(ke.direction[2]) < 1e-9
    assert ke.value <= min(ke.choices.values()) + 1e-6 * V**2


def test_the_ideal_climb_holds_g_r_sphere_at_its_top():
    # Over an obstacle on the path the region-2 arc's top is r_sphere above the line: the
    # peak potential energy is G0 R, to the sampling error G0 (V**2 / R) dt**2 / 8 of a peak
    sol = flown_direction(encounter((300.0, 0.0, 0.0)), "potential_energy")
    sampling = G0 * V**2 / R * 0.01**2 / 8
    assert sol.choices["up"] == pytest.approx(G0 * R, abs=sampling + 1e-9)
    assert sol.value == 0.0 and sol.direction[2] >= 0


def test_under_gravity_the_least_lateral_energy_leaves_the_ideal_choice():
    s = encounter(dynamics=DRAG)
    sol = flown_direction(s, "lateral_energy")
    ideal_point_mass = flown_direction(encounter(), "lateral_energy")
    # a level turn trades no height: the horizontal plane costs what it costs the ideal mass
    assert sol.choices["left"] == pytest.approx(ideal_point_mass.choices["left"], rel=1e-9)
    # the ideal answer flown under gravity costs more than on the ideal mass, and the flown
    # optimum less than every fixed choice
    assert sol.choices["ideal"] > sol.ideal.value
    assert sol.value <= min(sol.choices.values())
    assert abs(wrapped(sol.angle - sol.ideal.angle)) > math.radians(10)


@pytest.mark.parametrize(
    ("change", "name"),
    [
        ({"measure": "comfort"}, "measure"),
        ({"grid": 3}, "grid"),
        ({"step": 0.5}, "step"),
        ({"guidance": object()}, "guidance"),
        ({"form": "thesis"}, "form"),
    ],
)
def test_bad_arguments_are_refused_naming_them(change, name):
    with pytest.raises(InvalidParameterError) as err:
        flown_direction(encounter(), **change)
    assert err.value.parameter == name


def test_bad_scenarios_are_refused_naming_the_field():
    planar = Scenario([0, 0, 0], [V, 0, 0], Obstacle([300, 0, 0]), R, DD)
    field = planar.replace(obstacles=[Obstacle([300, 0, 0]), Obstacle([700, 5, 0])])
    moving = encounter().replace(obstacle=Obstacle([300, 12, -6], velocity=[-5, 0, 0]))
    clear = encounter((300.0, 60.0, 0.0))
    cases = [
        ("nothing", "scenario"),
        (planar, "scenario.plane"),
        (field, "scenario"),
        (moving, "scenario.obstacle"),
        (clear, "scenario"),
    ]
    for scenario, name in cases:
        with pytest.raises(InvalidParameterError) as err:
            flown_direction(scenario)
        assert err.value.parameter == name


def test_the_curves_are_the_replays_at_the_angles_they_flew():
    from ccm_opt.studies.flown_plane import flown_direction_curves

    s = encounter()
    result = flown_direction(s, "duration", grid=8)
    curves = flown_direction_curves(s, result=result, angles=4)
    assert curves.result is result and curves.scenario.r_sphere == R
    x, f, _ = curves.vehicle
    assert len(x) == 4 and np.all(np.diff(x) >= 0)
    assert np.all(np.abs(np.radians(x) - curves.middle) < math.pi / 2)  # the far half circle
    # each point is one replay: the point mass flown at that angle, the study's measure
    k = 1
    assert f[k] == pytest.approx(flown(s, math.radians(x[k]), "duration"), rel=1e-9)
    assert [name for name, _, _ in curves.choices] == ["up", "right", "down", "left", "away"]
    assert {name: v for name, _, v in curves.choices} == {
        k: v for k, v in result.choices.items() if k != "ideal"
    }


def test_the_curves_refuse_a_result_of_another_measure_naming_it():
    from ccm_opt.studies.flown_plane import flown_direction_curves

    result = flown_direction(encounter(), "duration", grid=8)
    with pytest.raises(InvalidParameterError, match="result"):
        flown_direction_curves(encounter(), "lateral_energy", result=result)
