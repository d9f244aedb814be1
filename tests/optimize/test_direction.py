"""The avoidance direction in 3D chosen by Ipopt over the plane angle, against a grid."""

import math

import numpy as np
import pytest

from ccm_opt import InvalidParameterError
from ccm_opt.models import geometry
from ccm_opt.optimize.direction import MEASURES, optimal_direction

V, DD, R = 30.0, 150.0, 50.0


def case(offset):
    q = np.asarray(offset, dtype=float)
    return V, DD, R, math.sqrt(DD**2 - q @ q), q


def brute_force(offset, measure):
    """The measure on 3,601 plane angles, from the model's formulas (NaN where the plane
    misses the sphere or the offset geometry does not hold)."""
    q = np.asarray(offset, dtype=float)
    t, up, right = np.array([1.0, 0, 0]), np.array([0, 0, -1.0]), np.array([0, 1.0, 0])
    out = []
    for a in np.linspace(-math.pi, math.pi, 3601):
        n = math.cos(a) * up + math.sin(a) * right
        p, h = q @ np.cross(t, n), -(q @ n)
        if p * p >= R * R * (1 - 1e-6) or h * h >= (R * R - p * p) * (1 - 1e-6):
            out.append(math.nan)
            continue
        r_eff, dd_eff = math.sqrt(R * R - p * p), math.sqrt(DD * DD - p * p)
        if measure == "lateral_energy":
            out.append(float(geometry.energy_integral(V, dd_eff, r_eff, h)))
        elif measure == "duration":
            out.append(float(geometry.maneuver.named(V, dd_eff, r_eff, h)["total_duration"]))
        else:
            out.append(geometry.G0 * (r_eff - h) * n @ up)
    return np.array(out)


@pytest.mark.parametrize("measure", MEASURES)
@pytest.mark.parametrize("offset", [[0, 17.0, 0], [0, 10.0, -12.0], [0, -5.0, 30.0]])
def test_the_optimum_against_a_grid_of_angles(offset, measure):
    sol = optimal_direction(*case(offset), measure=measure)
    assert sol.status == "Solve_Succeeded"
    assert sol.stationarity < 1e-8 and sol.curvature >= 0
    values = brute_force(offset, measure)
    best, scale = np.nanmin(values), np.nanmax(np.abs(values))
    assert sol.value <= best + 1e-9 * scale  # no grid angle is better
    assert sol.value >= best - 1e-3 * scale  # and the grid comes within its spacing


def test_off_the_path_the_least_lateral_energy_turns_away_from_the_offset():
    q = np.array([0.0, 10.0, -12.0])  # east and up of the path
    sol = optimal_direction(*case(q))
    np.testing.assert_allclose(sol.direction, -q / np.linalg.norm(q), atol=1e-7)
    assert sol.value < min(v for v in sol.choices.values() if not math.isnan(v)) + 1e-9


def test_on_the_path_every_plane_costs_the_same_lateral_energy_and_diving_the_least_potential():
    lateral = optimal_direction(*case([0, 0, 0]))
    assert max(lateral.choices.values()) == pytest.approx(min(lateral.choices.values()))
    potential = optimal_direction(*case([0, 0, 0]), measure="potential_energy")
    assert abs(abs(potential.angle) - math.pi) < 1e-6 and potential.value < 0


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"measure": "noise"}, "measure"),
        ({"offset": [0, 60.0, 0]}, "offset"),
        ({"offset": [5.0, 10.0, 0]}, "offset"),
        ({"speed": 0.0}, "speed"),
    ],
)
def test_bad_input_is_refused_naming_it(kwargs, name):
    args = dict(
        zip(
            ("speed", "detection_distance", "r_sphere", "along", "offset"),
            case([0, 10.0, 0]),
            strict=True,
        )
    )
    with pytest.raises(InvalidParameterError) as err:
        optimal_direction(**{**args, **kwargs})
    assert err.value.parameter == name


@pytest.mark.parametrize("offset", [[0, 10.0, -12.0], [0, -20.0, 5.0], [0, 3.0, 25.0]])
def test_a_scenario_flies_the_optimal_plane_and_spends_no_more_than_any_other(offset):
    from ccm_opt import Obstacle, Scenario, simulate

    center = np.array([400.0, 0.0, 0.0]) + np.asarray(offset)
    flights = {}
    for avoid in ("optimal", "away", "horizontal", "vertical", 0.5, 2.0, -1.0, 3.0):
        s = Scenario([0, 0, 0], [V, 0, 0], Obstacle(center), R, DD, plane="3d", avoidance=avoid)
        flights[avoid] = simulate(s)
    best = flights.pop("optimal")
    assert best.status == "ok" and best.metrics().clearance > -1e-6 * R
    for other in flights.values():
        assert best.metrics().energy <= other.metrics().energy * (1 + 1e-6)
