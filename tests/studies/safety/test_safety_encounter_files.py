"""Encounters read from files: unit conversions, round trips, DAIDALUS files, the pairing."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.geodesy import ecef_to_ned_rotation, geodetic_to_ned, ned_to_geodetic
from ccm_opt.sim.obstacles import Obstacle, Track
from ccm_opt.studies.safety.encounter_files import (
    DAA_UNITS,
    FPM,
    KNOT,
    NAUTICAL_MILE,
    DaaScenario,
    PairedEncounter,
    WaypointFile,
    WaypointTrajectory,
    pair_encounter,
    read_daa,
    read_waypoints,
)

DATA = Path(__file__).parents[2] / "data" / "safety"
HEADER = "ID,Time,lat,lon,alt_AGL_ft,speed_kts,heading_deg,dh_fpm,alt_MSL_ft"


# -- units ----------------------------------------------------------------------------------------


def test_unit_constants_against_hand_values():
    assert KNOT * 3600.0 == pytest.approx(1852.0, rel=1e-15)
    assert 100 * KNOT == pytest.approx(51.444444444444, abs=1e-11)  # 185.2 km/h
    assert 1000 * FPM == pytest.approx(5.08, rel=1e-14)  # 304.8 m per 60 s
    assert NAUTICAL_MILE == 1852.0


@pytest.mark.parametrize(
    ("unit", "kind", "size"),
    [
        ("deg", "angle", math.pi / 180),
        ("rad", "angle", 1.0),
        ("ft", "length", 0.3048),
        ("m", "length", 1.0),
        ("nmi", "length", 1852.0),
        ("nm", "length", 1852.0),
        ("knot", "speed", 0.514444444444444),
        ("m/s", "speed", 1.0),
        ("fpm", "speed", 0.00508),
        ("ft/min", "speed", 0.00508),
        ("s", "time", 1.0),
        ("none", "none", 1.0),
    ],
)
def test_daa_units_against_hand_values(unit, kind, size):
    assert DAA_UNITS[unit][0] == kind
    assert DAA_UNITS[unit][1] == pytest.approx(size, rel=1e-14)


# -- waypoint files -------------------------------------------------------------------------------


def test_waypoint_file_read_with_units_and_altitude_named():
    file = read_waypoints(DATA / "two_aircraft.csv")
    assert isinstance(file, WaypointFile)
    assert file.ids == ("1", "2") and len(file) == 2
    assert file.altitude_column == "alt_MSL_ft" and file[0].altitude_reference == "MSL"
    assert file.origin == pytest.approx((0.0, 0.0, 2600 * 0.3048))
    one, two = file["1"], file["2"]
    np.testing.assert_array_equal(one.t, [0.0, 1.0, 2.0])
    # 200 kt north, level: (102.888..., 0, 0) m/s
    np.testing.assert_allclose(one.velocity, [[200 * 1852 / 3600, 0.0, 0.0]] * 3, atol=1e-12)
    # 120 kt along the path, descending 600 ft/min (3.048 m/s), heading east
    v, hdot = 120 * 1852 / 3600, 600 * 0.3048 / 60
    np.testing.assert_allclose(two.velocity[0], [0.0, math.sqrt(v**2 - hdot**2), hdot], atol=1e-12)
    assert two.speed[0] == pytest.approx(math.sqrt(v**2 - hdot**2), rel=1e-14)
    assert two.heading[0] == pytest.approx(math.pi / 2, abs=1e-15)
    assert two.vertical_rate[0] == pytest.approx(-hdot, rel=1e-14)
    # positions: the package's one conversion, about the first waypoint
    ref = geodetic_to_ned(0.01, -0.005, 3100 * 0.3048, 0.0, 0.0, 2600 * 0.3048)
    np.testing.assert_allclose(two.ned[0], ref, atol=1e-9)
    # 0.0009302 deg of latitude at the equator is 102.86 m (110574 m per degree)
    assert one.ned[1, 0] == pytest.approx(0.0009302 * 110574.3, abs=0.05)
    frame = file.to_dataframe()
    assert list(frame.columns) == [
        "id",
        "t",
        "north",
        "east",
        "down",
        "v_north",
        "v_east",
        "v_down",
    ]
    assert len(frame) == 6
    assert "alt_MSL_ft" in file._repr_html_() and "'2'" in repr(file)
    assert isinstance(one.track(), Track)


def test_waypoint_file_agl_on_request():
    file = read_waypoints(DATA / "two_aircraft.csv", altitude="agl")
    assert file.altitude_column == "alt_AGL_ft" and file[1].altitude_reference == "AGL"
    assert file.origin[2] == pytest.approx(2500 * 0.3048)
    origin = (0.0, 0.0, 2500 * 0.3048)
    ref = [
        geodetic_to_ned(0.01, lon, ft * 0.3048, *origin)
        for lon, ft in [(-0.005, 3000), (-0.004446, 2990)]
    ]
    np.testing.assert_allclose(file[1].ned[:2], ref, atol=1e-9)
    # 10 ft (3.048 m) lost in a second, less the fall of the Earth's surface below the
    # tangent plane, (e1**2 - e0**2) / (2 R) = -0.0051 m as it flies towards the origin
    drop = file[1].ned[1, 2] - file[1].ned[0, 2]
    e0, e1 = file[1].ned[:2, 1]
    assert drop == pytest.approx(3.048 + (e1**2 - e0**2) / (2 * 6.378e6), abs=1e-4)


def test_waypoint_file_round_trip_over_50_km(tmp_path):
    origin = (47.25, 8.5, 600.0)
    t = np.arange(0.0, 301.0, 1.0)
    # a climbing turn that ends about 50 km away
    psi = 0.3 + 0.004 * t
    ned = np.column_stack(
        [np.cumsum(170 * np.cos(psi)), np.cumsum(170 * np.sin(psi)), -0.8 * t - 30.0]
    )
    assert np.hypot(ned[-1, 0], ned[-1, 1]) > 4.5e4
    lat, lon, h = ned_to_geodetic(ned, *origin)
    speed_kts = 170.0 / (1852 / 3600)
    rows = [HEADER]
    for k in range(t.size):
        fields = [t[k], lat[k], lon[k], 0.0, speed_kts, math.degrees(psi[k])]
        fields += [0.8 * 60 / 0.3048, h[k] / 0.3048]
        rows.append("7," + ",".join(repr(float(x)) for x in fields))
    path = tmp_path / "turn.csv"
    path.write_text("\n".join(rows) + "\n")
    tr = read_waypoints(path, origin=origin)["7"]
    assert np.abs(tr.ned - ned).max() < 1e-3
    np.testing.assert_allclose(tr.heading, np.angle(np.exp(1j * psi)), atol=1e-12)
    np.testing.assert_allclose(tr.vertical_rate, 0.8, rtol=1e-12)
    np.testing.assert_allclose(np.hypot(tr.speed, 0.8), 170.0, rtol=1e-12)


def test_waypoint_file_default_origin_is_the_first_waypoint(tmp_path):
    path = tmp_path / "two.csv"
    path.write_text(
        "ID,Time,lat,lon,alt_AGL_ft,speed_kts,heading_deg,dh_fpm\n"
        "b,5,10,20,100,0,0,0\nb,6,10,20,100,0,0,0\n"
    )
    file = read_waypoints(path)
    assert file.altitude_column == "alt_AGL_ft"
    assert file.origin == pytest.approx((10.0, 20.0, 30.48))
    np.testing.assert_allclose(file["b"].ned, 0.0, atol=1e-9)


# -- DAIDALUS files -------------------------------------------------------------------------------


def test_daa_geodetic_read():
    daa = read_daa(DATA / "head_on_geodetic.daa")
    assert isinstance(daa, DaaScenario)
    assert daa.frame == "geodetic" and daa.origin == pytest.approx((37.0, -76.0, 914.4))
    own, (traffic,) = daa.ownship, daa.intruders
    assert (own.id, traffic.id) == ("Own", "Traffic")
    np.testing.assert_array_equal(own.t, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(own.ned[0], 0.0, atol=1e-9)
    ref = geodetic_to_ned(37.049304, -76.001, 3491.7 * 0.3048, 37.0, -76.0, 914.4)
    np.testing.assert_allclose(traffic.ned[1], ref, atol=1e-9)
    # trk 180 deg, 150 kt, 500 ft/min down: (-77.1667, 0, +2.54) m/s in its own axes,
    # turned into the origin's by ecef_to_ned_rotation (the package's rotation)
    local = np.array([-150 * 1852 / 3600, 0.0, 2.54])
    turn = ecef_to_ned_rotation(37.0, -76.0) @ ecef_to_ned_rotation(37.05, -76.001).T
    np.testing.assert_allclose(traffic.velocity[0], turn @ local, atol=1e-12)
    assert np.linalg.norm(traffic.velocity[0]) == pytest.approx(np.linalg.norm(local))
    # 0.000928 deg north of the origin on its meridian: north there dips by that angle
    v, delta = 100 * 1852 / 3600, math.radians(0.000928)
    np.testing.assert_allclose(
        own.velocity[2], [v * math.cos(delta), 0.0, v * math.sin(delta)], atol=1e-12
    )
    # the positions advance by the stated speed, to the file's 6 decimals of a degree
    step = np.diff(own.ned[:, 0])
    np.testing.assert_allclose(step, 100 * 1852 / 3600, atol=0.15)
    frame = daa.to_dataframe()
    assert set(frame["role"]) == {"ownship", "intruder"} and len(frame) == 6
    assert "Traffic" in daa._repr_html_() and "geodetic" in repr(daa)


def test_daa_euclidean_read():
    daa = read_daa(DATA / "crossing_euclidean.daa")
    assert daa.frame == "euclidean"
    assert daa.origin == pytest.approx((0.0, 0.0, 304.8))
    assert [i.id for i in daa.intruders] == ["Left", "Right"]
    nmi, ft, kt = 1852.0, 0.3048, 1852 / 3600
    left, right = daa.intruders
    # sx east, sy north, sz up; about the ownship's first position
    np.testing.assert_allclose(left.ned[0], [1.0 * nmi, -2.0 * nmi, -200 * ft], atol=1e-9)
    np.testing.assert_allclose(right.ned[0], [1.5 * nmi, 2.5 * nmi, 200 * ft], atol=1e-9)
    np.testing.assert_allclose(daa.ownship.ned[1], [0.25 * nmi, 0.0, 0.0], atol=1e-9)
    # vx east, vy north, vz up
    np.testing.assert_allclose(right.velocity[0], [-30 * kt, -90 * kt, -300 * ft / 60], atol=1e-12)
    np.testing.assert_array_equal(left.t, [10.0, 20.0])
    # the stated velocities are the slopes between the states (7 decimals of a nmi)
    for tr in (daa.ownship, left, right):
        slope = np.diff(tr.ned, axis=0)[0] / 10.0
        np.testing.assert_allclose(slope, tr.velocity[0], atol=1e-4)


def test_daa_geodetic_positions_with_velocity_components():
    """The layout of DAIDALUS's own H1 scenario: comma-separated, a bare unit, lat/lon + vx/vy."""
    daa = read_daa(DATA / "geodetic_components.daa")
    assert daa.frame == "geodetic"
    own, (intruder,) = daa.ownship, daa.intruders
    kt = 1852 / 3600
    np.testing.assert_allclose(own.velocity[0], [180 * kt, 0.0, 0.0], atol=1e-12)
    # on the origin's meridian, 0.45 deg of latitude north, flying south level: its local
    # axes are the origin's turned by delta = 0.45 deg about east, so its level velocity
    # (-v, 0, 0) is (-v cos(delta), 0, -v sin(delta)) in the origin's: it climbs there
    v, delta = 540 * kt, math.radians(34.35 - 33.9)
    np.testing.assert_allclose(
        intruder.velocity[0], [-v * math.cos(delta), 0.0, -v * math.sin(delta)], atol=1e-9
    )
    # ... as its positions do (6 decimals of a degree: 0.11 m a second)
    slope = np.diff(intruder.ned, axis=0)[0]
    np.testing.assert_allclose(slope, intruder.velocity[0], atol=0.3)
    assert abs(slope[2] - intruder.velocity[0][2]) < 0.05 * abs(intruder.velocity[0][2])


def test_daa_units_without_brackets_and_parameters_skipped(tmp_path):
    path = tmp_path / "plain.daa"
    path.write_text(
        "lookahead_time = 60 [s]\n"
        "NAME x y z trk gs vs time\n"
        "- m m m rad m/s ft/min s\n"
        "a 0 0 0 0 10 0 0\nb 100 0 0 3.14159 10 0 0\n"
        "a 0 10 0 0 10 0 1\nb 100 -10 0 3.14159 10 0 1\n"
    )
    daa = read_daa(path)
    np.testing.assert_allclose(daa.intruders[0].ned[0], [0.0, 100.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(daa.ownship.velocity[0], [10.0, 0.0, 0.0], atol=1e-12)


# -- pairing --------------------------------------------------------------------------------------


def _trajectory(name, t, ned):
    ned = np.asarray(ned, dtype=float)
    return WaypointTrajectory(name, np.asarray(t, float), ned, np.zeros_like(ned), "euclidean")


def _separation(enc, own, t):
    own_pos = Track(own.t - own.t[0], own.ned).position(t)
    d = enc.intruder.position(t) - own_pos
    return np.hypot(d[:, 0], d[:, 1]), -d[:, 2]


CASES = [
    # own waypoints, intruder waypoints (times 0, 40, 120, 200), hmd, vmd, t_cpa, side, angle
    (
        [[0, 0, 0], [2000, 0, 0], [6000, 0, -100], [9000, 3000, -100]],
        [[0, 0, 0], [0, 1800, 0], [500, 5000, 0], [500, 9000, 0]],
        152.4,
        30.48,
        80.0,
        "right",
        None,
    ),
    (
        [[100, 0, 0], [2100, 300, 0], [6100, 900, 0], [9000, 3000, 0]],
        [[0, 0, 50], [-1000, 2000, 0], [-3000, 6000, 0], [-5000, 9000, 0]],
        500.0,
        -60.0,
        90.0,
        "left",
        math.radians(150),
    ),
    (
        [[0, 0, 0], [1000, 1000, 0], [3000, 3000, 0], [4000, 4000, 0]],
        [[0, 0, 0], [0, 2400, 0], [0, 7200, 0], [0, 9600, 0]],
        0.0,
        0.0,
        100.0,
        "right",
        math.radians(-40),
    ),
    (
        [[0, 0, 0], [2000, 0, 0], [6000, 0, 0], [10000, 0, 0]],
        [[0, 0, 0], [4000, 0, 0], [12000, 0, 0], [20000, 0, 0]],
        300.0,
        10.0,
        60.0,
        "left",
        0.0,
    ),  # overtaking from behind
]


@pytest.mark.parametrize(("own_w", "int_w", "hmd", "vmd", "t_cpa", "side", "angle"), CASES)
def test_pairing_against_brute_force(own_w, int_w, hmd, vmd, t_cpa, side, angle):
    times = [0.0, 40.0, 120.0, 200.0]
    own = _trajectory("own", [t + 5.0 for t in times], own_w)
    intruder = _trajectory("intruder", [t + 5.0 for t in times], int_w)
    enc = pair_encounter(
        own, intruder, hmd=hmd, vmd=vmd, t_cpa=t_cpa + 5.0, side=side, approach_angle=angle
    )
    assert isinstance(enc, PairedEncounter)
    assert enc.time_offset == 5.0 and enc.t_cpa == t_cpa
    # the separation on a fine grid over the straight segments about the CPA
    grid = np.linspace(40.0, 120.0, 80_001)  # 1 ms apart
    horizontal, _ = _separation(enc, own, grid)
    k = int(np.argmin(horizontal))
    assert abs(grid[k] - t_cpa) <= 1e-3 + 1e-9 or (hmd == 0.0 and horizontal[k] < 1e-6)
    h_cpa, v_cpa = _separation(enc, own, np.array([t_cpa]))
    assert abs(h_cpa[0] - hmd) < 1e-6
    assert abs(v_cpa[0] - vmd) < 1e-6
    assert horizontal.min() >= hmd - 1e-6
    # the closed form of two straight lines agrees: t* = t_cpa - (dp . dv) / |dv|^2
    own_track = Track(own.t - 5.0, own.ned)
    dp = (enc.intruder.position(t_cpa) - own_track.position(t_cpa))[:2]
    dv = (enc.intruder.velocity(t_cpa) - own_track.velocity(t_cpa))[:2]
    assert abs(dp @ dv) / (dv @ dv) < 1e-9
    # the side: the miss vector against the own vehicle's course
    course = own_track.velocity(t_cpa)[:2]
    cross = course[0] * dp[1] - course[1] * dp[0]  # > 0: to the right (east of north)
    if hmd > 0 and abs(cross) > 1e-6:
        assert (cross > 0) == (side == "right")
    if angle is not None:
        chi_o = math.atan2(course[1], course[0])
        w = enc.intruder.velocity(t_cpa)
        diff = math.atan2(w[1], w[0]) - chi_o
        assert math.cos(diff - angle) == pytest.approx(1.0, abs=1e-12)
    # the own vehicle's start, for a Scenario
    assert enc.own_start == tuple(float(x) for x in own_w[0])
    v0 = (np.asarray(own_w[1], float) - own_w[0]) / 40.0
    np.testing.assert_allclose(enc.own_velocity, v0, atol=1e-12)
    assert enc.own_speed == pytest.approx(np.linalg.norm(v0), rel=1e-14)
    assert enc.own_heading == pytest.approx(math.atan2(v0[1], v0[0]), abs=1e-14)
    # usable as an obstacle's motion; a rigid motion keeps the intruder's segment lengths
    obstacle = enc.obstacle(radius=10.0)
    assert isinstance(obstacle, Obstacle) and obstacle.motion is enc.intruder
    np.testing.assert_allclose(
        np.linalg.norm(np.diff(enc.intruder.waypoints, axis=0), axis=1),
        np.linalg.norm(np.diff(np.asarray(int_w, float), axis=0), axis=1),
        rtol=1e-12,
    )
    assert "HMD" in repr(enc) and "<table>" in enc._repr_html_()
    assert enc.to_dict()["hmd"] == hmd


def test_pairing_head_on_side_convention():
    t = [0.0, 100.0]
    own = _trajectory("own", t, [[0, 0, 0], [5000, 0, 0]])
    intruder = _trajectory("intruder", t, [[9000, 0, 0], [4000, 0, 0]])
    right = pair_encounter(own, intruder, hmd=200.0, vmd=50.0, t_cpa=50.0)
    np.testing.assert_allclose(right.intruder.position(50.0), [2500.0, 200.0, -50.0], atol=1e-9)
    left = pair_encounter(own, intruder, hmd=200.0, vmd=-50.0, t_cpa=50.0, side="left")
    np.testing.assert_allclose(left.intruder.position(50.0), [2500.0, -200.0, 50.0], atol=1e-9)
    assert right.rotation == 0.0 and right.relative_speed == pytest.approx(100.0)


def test_pairing_parallel_same_velocity_keeps_separation():
    t = [0.0, 100.0]
    own = _trajectory("own", t, [[0, 0, 0], [5000, 0, 0]])
    intruder = _trajectory("intruder", t, [[0, 3000, 0], [5000, 3000, 0]])
    enc = pair_encounter(own, intruder, hmd=400.0, vmd=0.0, t_cpa=20.0)
    assert enc.relative_speed == 0.0
    horizontal, _ = _separation(enc, own, np.linspace(0, 100, 11))
    np.testing.assert_allclose(horizontal, 400.0, atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"hmd": -1.0, "vmd": 0.0, "t_cpa": 50.0}, "hmd"),
        ({"hmd": 1.0, "vmd": math.nan, "t_cpa": 50.0}, "vmd"),
        ({"hmd": 1.0, "vmd": 0.0, "t_cpa": 101.0}, "t_cpa"),
        ({"hmd": 1.0, "vmd": 0.0, "t_cpa": 50.0, "side": "up"}, "side"),
        ({"hmd": 1.0, "vmd": 0.0, "t_cpa": 50.0, "approach_angle": math.inf}, "approach_angle"),
    ],
)
def test_pairing_refuses_bad_arguments(kwargs, name):
    t = [0.0, 100.0]
    own = _trajectory("own", t, [[0, 0, 0], [5000, 0, 0]])
    intruder = _trajectory("intruder", t, [[9000, 0, 0], [4000, 0, 0]])
    with pytest.raises(InvalidParameterError) as err:
        pair_encounter(own, intruder, **kwargs)
    assert err.value.parameter == name


# -- bad files ------------------------------------------------------------------------------------

GOOD_ROW = "1,{t},40.0,-75.0,1000,100,90,0,1000"


def _csv(*rows):
    return "\n".join([HEADER, *rows]) + "\n"


WAYPOINT_CASES = {
    "missing column": (
        "ID,Time,lat,lon,alt_MSL_ft,speed_kts,heading_deg\n1,0,40,-75,1000,100,90\n"
        "1,1,40,-75,1000,100,90\n",
        r"line 1: missing column 'dh_fpm'",
    ),
    "time backwards": (
        _csv(GOOD_ROW.format(t=0), GOOD_ROW.format(t=2), GOOD_ROW.format(t=1)),
        r"line 4, column 2 \(Time\): times of '1' must strictly increase",
    ),
    "time repeated": (
        _csv(GOOD_ROW.format(t=0), GOOD_ROW.format(t=0)),
        r"line 3, column 2 \(Time\)",
    ),
    "single waypoint": (
        _csv(GOOD_ROW.format(t=0), GOOD_ROW.format(t=1), "2,0,40,-75,1000,100,90,0,1000"),
        r"line 4, column 1 \(ID\): has a single waypoint",
    ),
    "latitude": (
        _csv(GOOD_ROW.format(t=0), "1,1,90.5,-75.0,1000,100,90,0,1000"),
        r"line 3, column 3 \(lat\): must lie between -90 and 90 degrees",
    ),
    "longitude": (
        _csv("1,0,40.0,-180.01,1000,100,90,0,1000", GOOD_ROW.format(t=1)),
        r"line 2, column 4 \(lon\): must lie between -180 and 180 degrees",
    ),
    "not a number": (
        _csv(GOOD_ROW.format(t=0), "1,1,40.0,-75.0,1000,fast,90,0,1000"),
        r"line 3, column 6 \(speed_kts\): is not a number",
    ),
    "not finite": (
        _csv(GOOD_ROW.format(t=0), "1,1,40.0,-75.0,1000,100,nan,0,1000"),
        r"line 3, column 7 \(heading_deg\): must be finite",
    ),
    "short row": (
        _csv(GOOD_ROW.format(t=0), "1,1,40.0,-75.0"),
        r"line 3, column 5 \(alt_AGL_ft\): has 4 fields where the header names 9 columns",
    ),
    "climb beyond the speed": (
        _csv(GOOD_ROW.format(t=0), "1,1,40.0,-75.0,1000,10,90,2000,1000"),
        r"line 3, column 8 \(dh_fpm\): climbs faster",
    ),
    "negative speed": (
        _csv(GOOD_ROW.format(t=0), "1,1,40.0,-75.0,1000,-5,90,0,1000"),
        r"line 3, column 6 \(speed_kts\)",
    ),
    "header only": (HEADER + "\n", r"line 1: no data after the header"),
    "empty": ("", r"line 1: the file is empty"),
    "blank": ("\n  \n", r"line 1: the file is empty"),
}


@pytest.mark.parametrize("case", WAYPOINT_CASES)
def test_bad_waypoint_files_name_file_line_and_column(tmp_path, case):
    text, pattern = WAYPOINT_CASES[case]
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InvalidParameterError, match=re.escape(str(path)) + ", " + pattern):
        read_waypoints(path)


def test_missing_waypoint_file_is_our_error_naming_the_path(tmp_path):
    path = tmp_path / "nowhere.csv"
    with pytest.raises(InvalidParameterError, match=re.escape(str(path)) + " does not exist"):
        read_waypoints(path)
    with pytest.raises(InvalidParameterError, match="is not a file"):
        read_daa(tmp_path)


def test_bad_waypoint_arguments(tmp_path):
    path = tmp_path / "good.csv"
    path.write_text(_csv(GOOD_ROW.format(t=0), GOOD_ROW.format(t=1)))
    with pytest.raises(InvalidParameterError, match="altitude"):
        read_waypoints(path, altitude="geoid")
    with pytest.raises(InvalidParameterError, match="latitude"):
        read_waypoints(path, origin=(95.0, 0.0, 0.0))
    with pytest.raises(InvalidParameterError, match="line 1: missing column 'alt_AGL_ft'"):
        no_agl = tmp_path / "no_agl.csv"
        no_agl.write_text(
            "ID,Time,lat,lon,alt_MSL_ft,speed_kts,heading_deg,dh_fpm\n"
            "1,0,40,-75,1000,100,90,0\n1,1,40,-75,1000,100,90,0\n"
        )
        read_waypoints(no_agl, altitude="agl")


DAA_HEAD = "NAME lat lon alt trk gs vs time\n[none] [deg] [deg] [ft] [deg] [knot] [fpm] [s]\n"
DAA_ROWS = (
    "a, 40, -75, 1000, 0, 100, 0, 0\nb, 40.1, -75, 1000, 180, 100, 0, 0\n"
    "a, 40.001, -75, 1000, 0, 100, 0, 1\nb, 40.099, -75, 1000, 180, 100, 0, 1\n"
)

DAA_CASES = {
    "unknown unit": (
        DAA_HEAD.replace("[knot]", "[furlong/fortnight]") + DAA_ROWS,
        r"line 2, column 6 \(gs\): is not a known unit",
    ),
    "wrong dimension": (
        DAA_HEAD.replace("[ft] [deg]", "[ft] [ft]") + DAA_ROWS,
        r"line 2, column 5 \(trk\): is a unit of length",
    ),
    "no units line": (
        DAA_HEAD.splitlines()[0] + "\n" + DAA_ROWS,
        r"line 2: the line after the column names must give their units",
    ),
    "missing velocity": (
        "NAME lat lon alt trk gs time\n[none] [deg] [deg] [ft] [deg] [knot] [s]\n"
        "a 40 -75 1000 0 100 0\n",
        r"line 1: missing columns: the velocity is 'trk gs vs' or 'vx vy vz'",
    ),
    "missing position": (
        "NAME lat lon trk gs vs time\n[none] [deg] [deg] [deg] [knot] [fpm] [s]\n"
        "a 40 -75 0 100 0 0\n",
        r"line 1: missing columns: the position is 'lat lon alt' or 'sx sy sz'",
    ),
    "latitude": (
        DAA_HEAD + DAA_ROWS.replace("40.099", "-90.2"),
        r"line 6, column 2 \(lat\): must lie between -90 and 90 degrees",
    ),
    "time backwards": (
        DAA_HEAD + DAA_ROWS.replace("0, 1\nb", "0, -1\nb"),
        r"line 5, column 8 \(time\): times of 'a' must strictly increase",
    ),
    "single state": (
        DAA_HEAD + DAA_ROWS + "c, 40, -75.1, 1000, 90, 100, 0, 1\n",
        r"line 7, column 1 \(NAME\): has a single waypoint",
    ),
    "not a number": (
        DAA_HEAD + DAA_ROWS.replace("40.1,", "forty,"),
        r"line 4, column 2 \(lat\): is not a number",
    ),
    "one aircraft": (
        DAA_HEAD + "a, 40, -75, 1000, 0, 100, 0, 0\na, 40.001, -75, 1000, 0, 100, 0, 1\n",
        r"line 3, column 1 \(NAME\): is the only aircraft",
    ),
    "empty": ("# nothing but a comment\n", r"line 1: the file is empty"),
}


@pytest.mark.parametrize("case", DAA_CASES)
def test_bad_daa_files_name_file_line_and_column(tmp_path, case):
    text, pattern = DAA_CASES[case]
    path = tmp_path / "bad.daa"
    path.write_text(text)
    with pytest.raises(InvalidParameterError, match=re.escape(str(path)) + ", " + pattern):
        read_daa(path)


def test_paired_encounter_is_a_scenario():
    from ccm_opt.sim.scenario import Scenario

    t = [0.0, 100.0]
    own = _trajectory("own", t, [[0, 0, 0], [5000, 0, 0]])
    intruder = _trajectory("intruder", t, [[9000, 0, 0], [4000, 0, 0]])
    enc = pair_encounter(own, intruder, hmd=200.0, vmd=0.0, t_cpa=50.0)
    scenario = Scenario(
        start=enc.own_start,
        velocity=enc.own_velocity,
        obstacle=enc.obstacle(20.0),
        r_sphere=150.0,
        detection_distance=1500.0,
    )
    # the own vehicle flies straight at 50 m/s: at t_cpa it is 200 m west of the intruder
    own_at_cpa = np.asarray(scenario.start) + 50.0 * np.asarray(scenario.velocity)
    np.testing.assert_allclose(
        scenario.obstacle.position(50.0) - own_at_cpa, [0.0, 200.0, 0.0], atol=1e-9
    )


@pytest.mark.parametrize(
    ("t", "ned", "name"),
    [
        ([0.0], [[0, 0, 0]], "t"),
        ([0.0, 0.0], [[0, 0, 0], [1, 0, 0]], "t"),
        ([0.0, 1.0], [[0, 0, 0]], "ned"),
        ([0.0, 1.0], [[0, 0, 0], [np.nan, 0, 0]], "ned"),
    ],
)
def test_trajectory_refuses_bad_arrays(t, ned, name):
    with pytest.raises(InvalidParameterError) as err:
        WaypointTrajectory("a", t, ned, np.zeros((len(t), 3)), "euclidean")
    assert err.value.parameter == name


def test_trajectory_arrays_are_read_only():
    tr = _trajectory("a", [0.0, 1.0], [[0, 0, 0], [1, 0, 0]])
    with pytest.raises(ValueError):
        tr.ned[0, 0] = 5.0


def test_pairing_refuses_what_is_not_a_trajectory():
    tr = _trajectory("a", [0.0, 1.0], [[0, 0, 0], [1, 0, 0]])
    with pytest.raises(InvalidParameterError) as err:
        pair_encounter(tr, "intruder.csv", hmd=1.0, vmd=0.0, t_cpa=0.5)
    assert err.value.parameter == "intruder"
    still = _trajectory("b", [0.0, 1.0], [[0, 0, 0], [0, 0, 0]])
    with pytest.raises(InvalidParameterError, match="must move on its first segment"):
        pair_encounter(still, tr, hmd=1.0, vmd=0.0, t_cpa=0.5)


@pytest.mark.parametrize("seed", range(8))
def test_pairing_random_geometries_against_brute_force(seed):
    rng = np.random.default_rng(seed)
    times = np.array([0.0, 30.0, 90.0, 130.0])

    def random_path(speed):
        heading = rng.uniform(-np.pi, np.pi, 3)
        climb = rng.uniform(-5, 5, 3)
        steps = np.column_stack([np.cos(heading), np.sin(heading), np.zeros(3)]) * speed
        steps[:, 2] = climb
        return np.vstack([rng.uniform(-1e4, 1e4, 3), steps * np.diff(times)[:, None]]).cumsum(0)

    own = _trajectory("own", times, random_path(rng.uniform(20, 80)))
    intruder = _trajectory("intruder", times, random_path(rng.uniform(20, 150)))
    hmd, vmd = rng.uniform(0, 1500), rng.uniform(-300, 300)
    t_cpa = rng.uniform(35, 85)
    side = ("right", "left")[seed % 2]
    angle = None if seed < 4 else rng.uniform(-np.pi, np.pi)
    enc = pair_encounter(
        own, intruder, hmd=hmd, vmd=vmd, t_cpa=t_cpa, side=side, approach_angle=angle
    )
    grid = np.linspace(30.0, 90.0, 60_001)
    horizontal, _ = _separation(enc, own, grid)
    assert abs(grid[int(np.argmin(horizontal))] - t_cpa) <= 1e-3 + 1e-9
    h_cpa, v_cpa = _separation(enc, own, np.array([t_cpa]))
    assert abs(h_cpa[0] - hmd) < 1e-6 and abs(v_cpa[0] - vmd) < 1e-6
