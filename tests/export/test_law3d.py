"""The exported geometric 3D law (``ccm_law3d_*``) in the loop, and alone in C.

* its plane: the avoidance direction it chooses at detection, against closed forms (the
  obstacle's offset from the line of flight; the thesis's turn for an obstacle on the path,
  up where Eqs. 5.2-5.3 give none; a named plane) and against
  :func:`~ccm_opt.sim.guidance.planar.plane_frame`;
* in the loop against :class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance` on
  ``plane="3d"`` scenarios stepped alike (:func:`~ccm_opt.export.loop.python_law`) at 50
  and 100 Hz: the same region at every step, the same command to 1e-12 relative, the same
  positions to 1e-9 m, on random encounters in every direction of flight for each choice of
  the plane, each maneuver and transition rule, and with a lead; the flight stays in the
  plane it chose;
* bad inputs in C under ``-O2 -fsanitize=address,undefined``: status codes, no undefined
  behaviour.

Without a C compiler every test here skips, naming why.
"""

import math
import shutil
import subprocess
import textwrap

import numpy as np
import pytest

from ccm_opt import InvalidParameterError, Obstacle, Scenario
from ccm_opt.export import (
    ExportedLibrary,
    build_library,
    c_compiler,
    export_c,
    fly_sampled,
    law3d_parameters,
    python_law,
)
from ccm_opt.export.loop import STRICT_FLAGS
from ccm_opt.models import frames
from ccm_opt.sim.dynamic_models import FirstOrderLag
from ccm_opt.sim.guidance.planar import ON_PATH_TOL, plane_frame
from ccm_opt.studies.thesis import scenario as thesis_scenario

CC = c_compiler()
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (gcc or cc) on the path")

COMMAND_RTOL = 1e-12
POSITION_ATOL = 1e-9  # m
RATES = (50.0, 100.0)
VARIANTS = [("curvature", "distance"), ("sharp", "heading"), ("sharp", "distance")]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return export_c(tmp_path_factory.mktemp("ccm3d"), laws=("3d",), sizing=False).directory


@pytest.fixture(scope="module")
def library(folder):
    return ExportedLibrary(build_library(folder))


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def direction_of(heading, elevation):
    """NED unit vector of a heading and an elevation (positive nose-up)."""
    return np.array(
        [
            math.cos(elevation) * math.cos(heading),
            math.cos(elevation) * math.sin(heading),
            -math.sin(elevation),
        ]
    )


def random_encounter(rng, avoidance="away"):
    """A static obstacle ahead in any direction of flight (climbs and dives to 80 deg),
    offset from the path by less or more than the sphere in a random direction."""
    speed = rng.uniform(15, 60)
    r_sphere = rng.uniform(30, 80)
    dd = r_sphere * rng.uniform(1.3, 3.0)
    t = direction_of(rng.uniform(-math.pi, math.pi), rng.uniform(-1.4, 1.4))
    across = unit(np.cross(t, rng.normal(size=3)))
    start = rng.uniform(-100, 100, 3)
    # one in five starts within dd (detected at the first step, or later if the offset
    # puts it outside)
    ahead = dd * rng.uniform(0.8, 0.99) if rng.uniform() < 0.2 else dd + rng.uniform(20, 300)
    offset = rng.uniform(0.0, 1.2) * r_sphere
    center = start + ahead * t + offset * across
    if avoidance == "angle":
        avoidance = float(rng.uniform(-math.pi, math.pi))
    elif avoidance == "vector":
        avoidance = tuple(float(x) for x in rng.normal(size=3))
    turn = None
    if avoidance in ("horizontal", "vertical"):
        turn = {"horizontal": ("right", "left"), "vertical": ("up", "down")}[avoidance]
        turn = turn[int(rng.integers(2))]
    return Scenario(
        tuple(start),
        tuple(speed * t),
        obstacle=Obstacle(tuple(center)),
        r_sphere=r_sphere,
        detection_distance=dd,
        plane="3d",
        avoidance=avoidance,
        turn=turn,
    )


def compare(library, scenario, rate, maneuver="curvature", transition="heading"):
    """Fly the exported 3D law and ccm_opt's at ``rate``: (region or jump mismatches,
    worst relative command gap, worst position gap [m], ccm_opt's flight, the C law)."""
    variant = {"maneuver": maneuver, "transition": transition}
    law = library.law3d(law3d_parameters(scenario, **variant))
    exported = fly_sampled(law, scenario, rate)
    own = fly_sampled(python_law(scenario, **variant), scenario, rate)
    mismatches = int(np.sum(exported.region != own.region))
    mismatches += int(np.sum(exported.reset != own.reset))
    mismatches += int(np.sum(np.abs(exported.jump - own.jump) > COMMAND_RTOL * math.pi))
    scale = np.maximum(np.linalg.norm(own.turn_rate, axis=1), 1e-300)[:, None]
    command = float(np.max(np.abs(exported.turn_rate - own.turn_rate) / scale))
    position = float(np.max(np.abs(exported.position - own.position)))
    return mismatches, command, position, own, law


def random_flights(library, avoidance, n, seed, **variant):
    """The worst gaps over ``n`` random encounters flown at both rates, and how many flew
    the whole maneuver (so that the comparison is not only of straight flights)."""
    rng = np.random.default_rng(seed)
    worst, maneuvers = [0, 0.0, 0.0], 0
    for _ in range(n):
        s = random_encounter(rng, avoidance)
        for rate in RATES:
            mismatches, command, position, own, _ = compare(library, s, rate, **variant)
            worst = [max(worst[0], mismatches), max(worst[1], command), max(worst[2], position)]
        maneuvers += set(own.region.tolist()) == {0, 1, 2, 3, 4}
    return (*worst, maneuvers)


# ------------------------------------------------------------------------------ building


def test_make_builds_the_3d_library_warning_free(folder, tmp_path):
    """The Makefile the export writes builds the 3D law under -Werror, and the objects hold
    no mutable data and small static stack frames."""
    if shutil.which("make") is None:
        pytest.skip("no make program")
    build = tmp_path / "build"
    shutil.copytree(folder, build)
    done = subprocess.run(
        ["make", f"CC={CC}", "-C", str(build)], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    assert "warning" not in (done.stdout + done.stderr).lower()
    assert (build / "ccm_3d.o").is_file() and (build / "libccm.a").is_file()
    obj = tmp_path / "ccm_3d.o"
    command = [CC, *STRICT_FLAGS, "-O2", "-fstack-usage", "-c", "-o", str(obj)]
    subprocess.run([*command, str(folder / "ccm_3d.c")], check=True, cwd=tmp_path)
    for line in (tmp_path / "ccm_3d.su").read_text().splitlines():
        _, size, kind = line.split("\t")
        assert kind == "static" and int(size) < 2048, line
    if shutil.which("size"):
        table = subprocess.run(["size", str(obj)], capture_output=True, text=True, check=True)
        text, data, bss = (int(x) for x in table.stdout.splitlines()[1].split()[:3])
        assert text > 0 and data == 0 and bss == 0


# ------------------------------------------------------------------------------ the plane


def chosen_side(library, scenario):
    """The avoidance direction the C law chose (flown at 50 Hz to the end)."""
    law = library.law3d(law3d_parameters(scenario))
    fly_sampled(law, scenario, 50.0)
    return law.side


def on_path(velocity, dd=75.0, r_sphere=50.0):
    """A scenario whose obstacle lies on the commanded line, dd + 50 m ahead."""
    start = np.array([10.0, -20.0, -30.0])
    center = start + (dd + 50.0) * unit(velocity)
    return Scenario(
        tuple(start),
        tuple(velocity),
        obstacle=Obstacle(tuple(center)),
        r_sphere=r_sphere,
        detection_distance=dd,
        plane="3d",
    )


def test_the_header_tolerances_are_the_python_laws(folder):
    """The C constants of the plane's choice are the values ccm_opt's own choice uses."""
    header = (folder / "ccm.h").read_text()
    assert f"#define CCM_ZERO_ANGLE_TOL {frames.ZERO_ANGLE_TOL!r}" in header
    assert f"#define CCM_NO_TURN_TOL {frames._NO_TURN_TOL!r}" in header
    assert f"#define CCM_ON_PATH_TOL {frames._ON_PATH_TOL!r}" in header
    assert frames._ON_PATH_TOL == ON_PATH_TOL
    assert "#define CCM_PARALLEL_TOL 1e-09" in header
    assert sorted(p.name for p in folder.glob("ccm_*.c")) == [
        "ccm_3d.c",
        "ccm_generated.c",
        "ccm_planar.c",
    ]


def test_an_offset_obstacle_is_avoided_away_from_its_offset(library):
    """The closed form: n = -(r - (r.t) t) / |...| for the obstacle's offset r_perp."""
    t = direction_of(0.7, 0.4)
    across = unit(np.cross(t, [0.3, -1.0, 0.2]))
    start = np.array([0.0, 0.0, -100.0])
    s = Scenario(
        tuple(start),
        tuple(30.0 * t),
        obstacle=Obstacle(tuple(start + 200.0 * t + 20.0 * across)),
        r_sphere=50.0,
        detection_distance=75.0,
        plane="3d",
    )
    np.testing.assert_allclose(chosen_side(library, s), -across, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("velocity", "side"),
    [
        # level, heading north: the thesis's first fix (1 for tan(phi)) turns up
        ((30.0, 0.0, 0.0), (0.0, 0.0, -1.0)),
        # level, heading south: Eqs. 5.2-5.3 give no turn at all; up
        ((-30.0, 0.0, 0.0), (0.0, 0.0, -1.0)),
        # level, heading east: mu_dot = V sin(mu) / R only, to the right of the heading (south)
        ((0.0, 30.0, 0.0), (-1.0, 0.0, 0.0)),
    ],
)
def test_an_obstacle_on_the_path_takes_the_thesis_turn(library, velocity, side):
    """On the path the thesis's Eqs. 5.2-5.3 choose: phi_dot up + mu_dot cos(phi) right."""
    np.testing.assert_allclose(chosen_side(library, on_path(velocity)), side, atol=1e-12)


def test_the_thesis_turn_on_table_3(library):
    """Table 3 (heading 60 deg, elevation 30 deg, the obstacle on the path): at unit
    curvature phi_dot = V cos(phi) cos(mu) tan(phi) = V sin(phi) cos(mu), mu_dot = V sin(mu),
    so n is proportional to sin(phi) cos(mu) up + sin(mu) cos(phi) right."""
    phi, mu = math.radians(30), math.radians(60)
    right = np.array([-math.sin(mu), math.cos(mu), 0.0])
    up = np.cross(right, direction_of(mu, phi))
    want = unit(math.sin(phi) * math.cos(mu) * up + math.sin(mu) * math.cos(phi) * right)
    np.testing.assert_allclose(chosen_side(library, thesis_scenario(3)), want, atol=1e-12)


@pytest.mark.parametrize("avoidance", ["horizontal", "vertical", 0.9, (0.2, -1.0, 0.5)])
def test_a_named_plane_is_the_scenarios(library, avoidance):
    """A named plane is the scenario's own (plane_frame), whatever the obstacle's side."""
    t = direction_of(-2.0, -0.3)
    start = np.zeros(3)
    s = Scenario(
        tuple(start),
        tuple(25.0 * t),
        obstacle=Obstacle(tuple(start + 180.0 * t + [5.0, 5.0, 5.0])),
        r_sphere=50.0,
        detection_distance=90.0,
        plane="3d",
        avoidance=avoidance,
    )
    side = chosen_side(library, s)
    np.testing.assert_allclose(side, plane_frame(s)[1], atol=1e-12)
    assert abs(side @ t) < 1e-12


def test_the_choices_of_a_plane_are_refused_or_checked(library):
    s = thesis_scenario(3)
    with pytest.raises(InvalidParameterError, match="avoidance='optimal'"):
        law3d_parameters(
            Scenario(
                s.start,
                s.velocity,
                obstacle=s.obstacle,
                r_sphere=50.0,
                detection_distance=75.0,
                plane="3d",
                avoidance="optimal",
            )
        )
    params = law3d_parameters(s)
    with pytest.raises(InvalidParameterError, match="avoidance='sideways'"):
        library.law3d({**params, "avoidance": "sideways"})
    for change, said in (
        ({"avoidance": 5}, "CCM_ERR_RANGE"),
        ({"avoidance": "vector", "direction": (0.0, 0.0, 0.0)}, "CCM_ERR_RANGE"),
        ({"angle": math.nan}, "CCM_ERR_NONFINITE"),
        ({"turn": 0}, "CCM_ERR_RANGE"),
        ({"detection_distance": 40.0}, "CCM_ERR_DETECTION"),
    ):
        with pytest.raises(InvalidParameterError, match=said):
            library.law3d({**params, **change})


def test_a_library_without_the_3d_law_says_so(tmp_path):
    planar = ExportedLibrary(build_library(export_c(tmp_path, sizing=False).directory))
    with pytest.raises(InvalidParameterError, match="without ccm_law3d_init"):
        planar.law3d(law3d_parameters(thesis_scenario(3)))


def test_a_vector_along_the_velocity_names_no_plane(library):
    """A fixed direction the vehicle flies along at detection: flown straight,
    CCM_CANNOT_AVOID, never NaN commands."""
    s = thesis_scenario(3)
    law = library.law3d({**law3d_parameters(s), "avoidance": "vector", "direction": s.velocity})
    flight = fly_sampled(law, s, 50.0)
    assert not np.any(flight.turn_rate) and set(flight.region.tolist()) == {0}
    assert law.step(99.0, s.start, s.velocity, s.obstacle.center)[0] == "CCM_CANNOT_AVOID"
    assert not np.any(law.side)


# ------------------------------------------------------------------------------ in the loop


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("table", [1, 2, 3])
def test_the_3d_law_flies_as_ccm_opts_on_the_thesis_tables(library, table, rate):
    """Tables 1 and 2 as the named planes horizontal and vertical, Table 3 in 3D."""
    mismatches, command, position, own, _ = compare(library, thesis_scenario(table), rate)
    assert (mismatches, command <= COMMAND_RTOL, position <= POSITION_ATOL) == (0, True, True)
    assert set(own.region.tolist()) == {0, 1, 2, 3, 4}


@pytest.mark.parametrize(
    "velocity",
    [(0.0, 0.0, 30.0), (0.0, 0.0, -30.0), (-30.0, 0.0, 0.0), (1e-3, 0.0, -30.0)],
    ids=["diving", "climbing", "south", "near-vertical"],
)
def test_the_3d_law_flies_as_ccm_opts_on_the_path_in_every_direction(library, velocity):
    """The singular directions of the heading and the thesis's turn, the obstacle on the
    path: the same plane as ccm_opt's and the same flight."""
    s = on_path(velocity)
    for rate in RATES:
        mismatches, command, position, own, law = compare(library, s, rate)
        assert (mismatches, command <= COMMAND_RTOL, position <= POSITION_ATOL) == (0, True, True)
        assert set(own.region.tolist()) == {0, 1, 2, 3, 4}
        np.testing.assert_allclose(law.side, plane_frame(s)[1], atol=1e-12)


def test_the_3d_law_flies_as_ccm_opts_on_thirty_random_encounters(library):
    """Thirty encounters in every direction of flight, the plane through the velocity and
    the obstacle; eight of each kind of plane and variant in the slow test below."""
    mismatches, command, position, maneuvers = random_flights(library, "away", 30, 11)
    assert mismatches == 0
    assert command <= COMMAND_RTOL
    assert position <= POSITION_ATOL
    assert maneuvers >= 10


@pytest.mark.parametrize("avoidance", ["angle", "vector", "horizontal", "vertical"])
def test_the_named_planes_fly_as_ccm_opts_on_random_encounters(library, avoidance):
    """Three encounters per named plane here (the planar step is the away choice's); eight
    in the slow test below."""
    mismatches, command, position, maneuvers = random_flights(library, avoidance, 3, 12)
    assert (mismatches, command <= COMMAND_RTOL, position <= POSITION_ATOL) == (0, True, True)
    assert maneuvers >= 1


@pytest.mark.parametrize(("maneuver", "transition"), VARIANTS)
def test_the_variants_fly_as_ccm_opts_in_3d(library, maneuver, transition):
    found = random_flights(library, "away", 3, 13, maneuver=maneuver, transition=transition)
    assert (found[0], found[1] <= COMMAND_RTOL, found[2] <= POSITION_ATOL) == (0, True, True)
    assert found[3] >= 1


@pytest.mark.slow
@pytest.mark.parametrize("avoidance", ["away", "angle", "vector", "horizontal", "vertical"])
@pytest.mark.parametrize(("maneuver", "transition"), [("curvature", "heading"), *VARIANTS])
def test_the_3d_law_flies_as_ccm_opts_on_eight_encounters_of_each_kind(
    library, avoidance, maneuver, transition
):
    # 5 planes x 5 variants x 8: two hundred random 3D encounters, each at both rates
    found = random_flights(library, avoidance, 8, 14, maneuver=maneuver, transition=transition)
    assert (found[0], found[1] <= COMMAND_RTOL, found[2] <= POSITION_ATOL) == (0, True, True)
    assert found[3] >= 1


def test_the_flight_stays_in_the_plane_it_chose(library):
    """An independent check of the plane: every position after detection lies in the plane
    through the detection point spanned by t and n (its normal b = t x n), to rounding."""
    rng = np.random.default_rng(15)
    for _ in range(5):
        s = random_encounter(rng)
        law = library.law3d(law3d_parameters(s))
        flight = fly_sampled(law, s, 100.0)
        planar = law.state.planar
        if planar.region == 0:
            continue
        b = np.array(planar.normal[:])
        point = np.array(planar.detection_point[:])
        np.testing.assert_allclose(b @ np.array(planar.tangent[:]), 0.0, atol=1e-12)
        assert np.max(np.abs((flight.position - point) @ b)) <= 1e-9


def anticipated(library, s, rate):
    """The exported and ccm_opt's anticipating laws flown with a first-order lag: the same
    regions, commands and positions, the whole maneuver flown."""
    lag = FirstOrderLag(0.1)
    law = library.law3d(law3d_parameters(s, lead=lag.lead))
    exported = fly_sampled(law, s, rate, dynamics=lag)
    own = fly_sampled(python_law(s, lag, anticipate=True), s, rate, dynamics=lag)
    assert np.array_equal(exported.region, own.region)
    scale = np.maximum(np.linalg.norm(own.turn_rate, axis=1), 1e-300)[:, None]
    assert np.max(np.abs(exported.turn_rate - own.turn_rate) / scale) <= COMMAND_RTOL
    assert np.max(np.abs(exported.position - own.position)) <= POSITION_ATOL
    assert set(own.region.tolist()) == {0, 1, 2, 3, 4}


def test_the_anticipating_3d_law_flies_as_ccm_opts(library):
    """A first-order lag anticipated (Sec. 7.1) on Table 3: planned a lead ahead in the
    plane chosen at detection, each region ended a lead early (the vehicle model integrated
    by CVODES makes these flights slow: more below)."""
    anticipated(library, thesis_scenario(3), 50.0)


@pytest.mark.slow
@pytest.mark.parametrize("rate", RATES)
def test_the_anticipating_3d_law_flies_as_ccm_opts_on_random_encounters(library, rate):
    rng = np.random.default_rng(16)
    found = 0
    for avoidance in ("away", "away", "away", "angle", "vector"):
        s = random_encounter(rng, avoidance)
        law = library.law3d(law3d_parameters(s))
        if set(fly_sampled(law, s, rate).region.tolist()) == {0, 1, 2, 3, 4}:
            anticipated(library, s, rate)
            found += 1
    assert found >= 2


def test_two_3d_flights_interleaved_are_two_flights(library):
    """Reentrant: the state is the caller's."""
    one, two = thesis_scenario(3), on_path((0.0, 30.0, 0.0))
    alone = [fly_sampled(library.law3d(law3d_parameters(s)), s, 50.0) for s in (one, two)]
    laws = [library.law3d(law3d_parameters(s)) for s in (one, two)]
    flights = [iter(a.position) for a in alone]
    for k in range(min(a.t.size for a in alone)):
        for law, flight, s, a in zip(laws, flights, (one, two), alone, strict=True):
            pos = next(flight)
            got = law.step(k / 50.0, pos, a.velocity[k], s.obstacle.center, None)
            assert got[1] == a.region[k]
            np.testing.assert_array_equal(got[2], a.turn_rate[k])


# ------------------------------------------------------------------------------ C alone

BAD_INPUTS = r"""
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "ccm.h"

static int failures = 0;
static void expect(const char *what, int got, int want)
{
    if (got != want) {
        printf("FAIL %s: %d instead of %d\n", what, got, want);
        failures += 1;
    }
}

int main(void)
{
    ccm_law3d_params p, q;
    ccm_law3d_state s, before;
    ccm_command c;
    double pos[3] = {0.0, 0.0, 0.0}, vel[3] = {@V0@, @V1@, @V2@};
    double obs[3] = {@C0@, @C1@, @C2@}, nan3[3] = {NAN, 0.0, 0.0}, slow[3] = {0.1, 0.0, 0.0};
    double least = 1e300, d[3];
    int k, i, regions = 0;
    memset(&p, 0, sizeof p); /* a zeroed struct: the away choice, curvature, heading */
    memset(&s, 0, sizeof s);
    p.r_sphere = 50.0;
    p.detection_distance = 75.0;
    p.turn = 1;
    p.speed_min = 1.0;
    expect("null state", ccm_law3d_init(NULL, &p), CCM_ERR_NULL);
    expect("null params", ccm_law3d_init(&s, NULL), CCM_ERR_NULL);
    q = p; q.angle = NAN;
    expect("nan angle", ccm_law3d_init(&s, &q), CCM_ERR_NONFINITE);
    q = p; q.direction[1] = INFINITY;
    expect("infinite direction", ccm_law3d_init(&s, &q), CCM_ERR_NONFINITE);
    q = p; q.avoidance = 5;
    expect("unknown avoidance", ccm_law3d_init(&s, &q), CCM_ERR_RANGE);
    q = p; q.avoidance = -1;
    expect("negative avoidance", ccm_law3d_init(&s, &q), CCM_ERR_RANGE);
    q = p; q.avoidance = CCM_AVOID_VECTOR;
    expect("zero direction", ccm_law3d_init(&s, &q), CCM_ERR_RANGE);
    q = p; q.r_sphere = NAN;
    expect("nan radius", ccm_law3d_init(&s, &q), CCM_ERR_NONFINITE);
    q = p; q.maneuver = 7;
    expect("unknown maneuver", ccm_law3d_init(&s, &q), CCM_ERR_RANGE);
    q = p; q.detection_distance = 10.0;
    expect("dd below the sphere", ccm_law3d_init(&s, &q), CCM_ERR_DETECTION);
    expect("not initialised", ccm_law3d_step(&s, 0.0, pos, vel, obs, &c), CCM_ERR_STATE);
    expect("init", ccm_law3d_init(&s, &p), CCM_OK);
    before = s;
    expect("null position", ccm_law3d_step(&s, 0.0, NULL, vel, obs, &c), CCM_ERR_NULL);
    expect("null command", ccm_law3d_step(&s, 0.0, pos, vel, obs, NULL), CCM_ERR_NULL);
    expect("nan position", ccm_law3d_step(&s, 0.0, nan3, vel, obs, &c), CCM_ERR_NONFINITE);
    expect("nan velocity", ccm_law3d_step(&s, 0.0, pos, nan3, obs, &c), CCM_ERR_NONFINITE);
    expect("nan obstacle", ccm_law3d_step(&s, 0.0, pos, vel, nan3, &c), CCM_ERR_NONFINITE);
    expect("nan time", ccm_law3d_step(&s, NAN, pos, vel, obs, &c), CCM_ERR_NONFINITE);
    expect("too slow", ccm_law3d_step(&s, 0.0, pos, slow, obs, &c), CCM_ERR_SPEED);
    q = p; q.lead = 0.5;
    {
        ccm_law3d_state lagged;
        expect("init lead", ccm_law3d_init(&lagged, &q), CCM_OK);
        expect("lead without acceleration", ccm_law3d_step(&lagged, 0.0, pos, vel, obs, &c),
               CCM_ERR_NULL);
    }
    expect("state untouched", memcmp(&s, &before, sizeof s), 0);
    /* a whole flight of the on-path encounter at 100 Hz, on exact straight segments and
     * arcs of each held command */
    for (k = 0; k < @STEPS@; ++k) {
        double w, axis[3], along, perp[3], side[3], a, tau = 0.01, v[3];
        expect("step", ccm_law3d_step(&s, k * 0.01, pos, vel, obs, &c), CCM_OK);
        regions |= 1 << c.region;
        for (i = 0; i < 3; ++i) {
            d[i] = pos[i] - obs[i];
        }
        least = fmin(least, sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
        w = sqrt(c.turn_rate[0] * c.turn_rate[0] + c.turn_rate[1] * c.turn_rate[1] +
                 c.turn_rate[2] * c.turn_rate[2]);
        if (w == 0.0) {
            for (i = 0; i < 3; ++i) {
                pos[i] += tau * vel[i];
            }
            continue;
        }
        for (i = 0; i < 3; ++i) {
            axis[i] = c.turn_rate[i] / w;
        }
        along = axis[0] * vel[0] + axis[1] * vel[1] + axis[2] * vel[2];
        for (i = 0; i < 3; ++i) {
            perp[i] = vel[i] - along * axis[i];
        }
        side[0] = axis[1] * perp[2] - axis[2] * perp[1];
        side[1] = axis[2] * perp[0] - axis[0] * perp[2];
        side[2] = axis[0] * perp[1] - axis[1] * perp[0];
        a = w * tau;
        for (i = 0; i < 3; ++i) {
            pos[i] += tau * along * axis[i] + (sin(a) * perp[i] + (1.0 - cos(a)) * side[i]) / w;
            v[i] = along * axis[i] + cos(a) * perp[i] + sin(a) * side[i];
        }
        for (i = 0; i < 3; ++i) {
            vel[i] = v[i];
        }
    }
    printf("least %.12f regions %d side %.15f %.15f %.15f\n", least, regions, s.side[0],
           s.side[1], s.side[2]);
    printf("%d failures\n", failures);
    return failures != 0;
}
"""


def test_bad_inputs_and_a_flight_in_c_under_the_sanitizers(folder, tmp_path):
    """A C program alone, compiled under the strict flags with the sanitizers: every bad
    input a status code, the state untouched, and Table 3's encounter flown at 100 Hz with
    the thesis's plane, every region, the least distance to the centre the sphere's."""
    flags = ["-O2", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
    probe = subprocess.run(
        [CC, "-fsanitize=address,undefined", "-x", "c", "-", "-o", str(tmp_path / "probe")],
        input="int main(void) { return 0; }\n",
        capture_output=True,
        text=True,
        check=False,
    )
    if probe.returncode != 0:
        pytest.skip(f"{CC} cannot link the sanitizers: {probe.stderr.strip()[:200]}")
    s = thesis_scenario(3)
    start = np.asarray(s.start)
    text = BAD_INPUTS.replace("@STEPS@", "2001")
    for i in range(3):
        text = text.replace(f"@V{i}@", repr(float(s.velocity[i])))
        text = text.replace(f"@C{i}@", repr(float(s.obstacle.center[i] - start[i])))
    source = tmp_path / "program.c"
    source.write_text(textwrap.dedent(text))
    binary = tmp_path / "program"
    sources = [str(p) for p in sorted(folder.glob("ccm_*.c"))]
    command = [CC, *STRICT_FLAGS, *flags, f"-I{folder}", "-o", str(binary), str(source)]
    done = subprocess.run([*command, *sources, "-lm"], capture_output=True, text=True, check=False)
    assert done.returncode == 0 and not done.stderr.strip(), done.stderr
    run = subprocess.run([str(binary)], capture_output=True, text=True, check=False, timeout=60)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.strip().endswith("0 failures")
    assert "runtime error" not in run.stderr and "AddressSanitizer" not in run.stderr
    words = run.stdout.split()
    assert int(words[3]) == 0b11111
    np.testing.assert_allclose(
        [float(w) for w in words[5:8]], plane_frame(s)[1], rtol=0, atol=1e-12
    )
    # sampled at 100 Hz the closest sample is within V / 100 of the closest point
    assert float(words[1]) == pytest.approx(
        s.r_sphere, abs=float(np.linalg.norm(s.velocity)) / 100
    )
