"""The exported intruder law (``ccm_intruder_*``) alone in C, at detection and in the loop.

* its planner against :func:`~ccm_opt.sim.guidance.intruder.plan_intruder` at detection, on
  random level encounters with an intruder at constant velocity (the cone test's decision,
  feasibility, the planning radius, the side, the passage point and time, the predicted
  distance), the intruder at rest included;
* in the loop against :class:`~ccm_opt.sim.guidance.intruder.IntruderGuidance` stepped alike
  (:func:`~ccm_opt.export.loop.python_intruder_law`) at 50 and 100 Hz on random level
  encounters of :func:`~ccm_opt.studies.encounters.intruder_scenario`: the same region and
  jump at every step, the commands to 1e-12 relative, the positions to 1e-9 m, for each
  maneuver and transition rule; that stepped law is the replay's own discrete guidance loop
  (:func:`~ccm_opt.sim.replay.simulate` with ``guidance_rate``);
* bad inputs in C under ``-O2 -fsanitize=address,undefined``: status codes, no undefined
  behaviour, a whole flight;
* the export: the header's constants are the planner's, the library with every law builds
  (a formula two laws use generated once), the objects hold no mutable data.

Without a C compiler every test here skips, naming why.
"""

import math
import shutil
import subprocess
import textwrap

import numpy as np
import pytest

from ccm_opt import InvalidParameterError, Obstacle, Scenario, Vehicle, simulate
from ccm_opt.export import (
    LAWS,
    ExportedLibrary,
    build_library,
    c_compiler,
    export_c,
    fly_sampled,
    intruder_law_parameters,
    python_intruder_law,
)
from ccm_opt.export.loop import STRICT_FLAGS
from ccm_opt.sim.guidance import intruder
from ccm_opt.sim.obstacles import Track
from ccm_opt.sim.replay import default_t_final
from ccm_opt.studies.encounters import intruder_scenario

CC = c_compiler()
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (gcc or cc) on the path")

COMMAND_RTOL = 1e-12
POSITION_ATOL = 1e-9  # m
RATES = (50.0, 100.0)
FLIGHT_BOUND = 80.0  # s: every switch of the random encounters falls before it (checked)
G0 = 9.80665
VARIANTS = [
    ("curvature", "heading"),
    ("curvature", "distance"),
    ("sharp", "heading"),
    ("sharp", "distance"),
]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return export_c(tmp_path_factory.mktemp("ccmintr"), laws=("intruder",), sizing=False).directory


@pytest.fixture(scope="module")
def library(folder):
    return ExportedLibrary(build_library(folder))


def random_encounter(rng):
    """A level intruder encounter: any crossing angle, intruders from at rest to faster than
    the vehicle, straight-flight misses inside and outside the sphere, a_max from 2 g to 6 g
    (some encounters cannot be won)."""
    speed = rng.uniform(40.0, 90.0)
    r_sphere = rng.uniform(100.0, 200.0)
    return intruder_scenario(
        float(rng.uniform(-math.pi, math.pi)),
        float(rng.uniform(0.0, 1.3) * speed),
        speed=speed,
        detection_distance=r_sphere * rng.uniform(2.5, 5.0),
        r_sphere=r_sphere,
        obstacle_radius=0.3 * r_sphere,
        a_max=float(rng.uniform(2.0, 6.0) * G0),
        miss=float(rng.uniform(-1.2, 1.2) * r_sphere),
    )


def detected_encounter(rng, at_rest=False):
    """A level encounter whose vehicle starts within dd, closing: the plan is made at the
    first step, at t = 0, from the start."""
    speed = rng.uniform(40.0, 90.0)
    r_sphere = rng.uniform(100.0, 200.0)
    dd = r_sphere * rng.uniform(2.5, 5.0)
    heading = rng.uniform(-math.pi, math.pi)
    u = 0.0 if at_rest else rng.uniform(0.0, 1.3) * speed
    u = u * np.array([math.cos(heading), math.sin(heading), 0.0])
    w = np.array([speed, 0.0, 0.0]) - u
    w /= np.linalg.norm(w)
    across = np.array([-w[1], w[0], 0.0])
    rel = dd * rng.uniform(0.6, 0.99) * w + rng.uniform(-1.2, 1.2) * r_sphere * across
    if np.linalg.norm(rel) >= dd:
        rel *= 0.99 * dd / np.linalg.norm(rel)
    start = rng.uniform(-500.0, 500.0, 3) * np.array([1.0, 1.0, 0.0])
    return Scenario(
        tuple(start),
        (speed, 0.0, 0.0),
        obstacle=Obstacle(tuple(start + rel), 0.3 * r_sphere, velocity=tuple(u)),
        r_sphere=r_sphere,
        detection_distance=dd,
        vehicle=Vehicle(a_max=float(rng.uniform(2.0, 6.0) * G0)),
    )


def compare(library, scenario, rate, maneuver="curvature", transition="heading"):
    """Fly the exported intruder law and ccm_opt's at ``rate``: (region, reset or jump
    mismatches, worst relative command gap, worst position gap [m], ccm_opt's flight and
    guidance, the C law)."""
    variant = {"maneuver": maneuver, "transition": transition}
    law = library.intruder(intruder_law_parameters(scenario, **variant))
    # the flights end at FLIGHT_BOUND at most (the replay's default end lets a law that keeps
    # looking fly on for minutes, straight and alike); the last region change must fall
    # well before it, so that the whole maneuver is compared
    end = min(default_t_final(scenario), FLIGHT_BOUND)
    exported = fly_sampled(law, scenario, rate, t_final=end)
    step = python_intruder_law(scenario, **variant)
    own = fly_sampled(step, scenario, rate, t_final=end)
    changed = np.flatnonzero(np.diff(own.region))
    assert end < FLIGHT_BOUND or not changed.size or own.t[changed[-1]] < end - 5.0
    mismatches = int(np.sum(exported.region != own.region))
    mismatches += int(np.sum(exported.reset != own.reset))
    mismatches += int(np.sum(np.abs(exported.jump - own.jump) > COMMAND_RTOL * math.pi))
    scale = np.maximum(np.linalg.norm(own.turn_rate, axis=1), 1e-300)[:, None]
    command = float(np.max(np.abs(exported.turn_rate - own.turn_rate) / scale))
    position = float(np.max(np.abs(exported.position - own.position)))
    return mismatches, command, position, own, step.guidance, law


def random_flights(library, n, seed, **variant):
    """The worst gaps over ``n`` random encounters at both rates, and how many flew the
    whole maneuver and how many could not keep the sphere (so that the comparison covers
    maneuvers, clear paths and lost encounters)."""
    rng = np.random.default_rng(seed)
    worst, maneuvers, lost = [0, 0.0, 0.0], 0, 0
    for _ in range(n):
        s = random_encounter(rng)
        for rate in RATES:
            mismatches, command, position, own, guidance, law = compare(
                library, s, rate, **variant
            )
            worst = [max(worst[0], mismatches), max(worst[1], command), max(worst[2], position)]
            plan = guidance.plan
            if plan is not None and plan.needed:  # the status says what ccm_opt's review says
                lost_here = law.plan["status"] == "CCM_CANNOT_KEEP_SPHERE"
                assert lost_here == (not plan.feasible)
        maneuvers += set(own.region.tolist()) == {0, 1, 2, 3, 4}
        lost += law.plan["status"] == "CCM_CANNOT_KEEP_SPHERE"
    return (*worst, maneuvers, lost)


# ------------------------------------------------------------------------------ the export


def test_laws_name_the_intruder_law_and_the_header_its_constants(folder):
    """``"intruder"`` is a law of the export; the header's planner constants are the values
    ccm_opt's planner uses (its private constants, read here to hold the two together), and
    it declares the new calls."""
    assert "intruder" in LAWS
    header = (folder / "ccm.h").read_text()
    assert f"#define CCM_INTRUDER_SCAN {intruder._SCAN!r}" in header
    assert f"#define CCM_INTRUDER_PER_REGION {intruder._PER_REGION!r}" in header
    assert f"#define CCM_INTRUDER_FIXED_POINT_TOL {intruder._FIXED_POINT_TOL!r}" in header
    assert f"#define CCM_INTRUDER_FIXED_POINT_MAX {intruder._FIXED_POINT_MAX!r}" in header
    assert "int ccm_intruder_step(ccm_intruder_state *state" in header
    assert "CCM_CANNOT_KEEP_SPHERE = 4" in header
    assert sorted(p.name for p in folder.glob("ccm_*.c")) == ["ccm_generated.c", "ccm_intruder.c"]


def test_every_law_in_one_library_builds(tmp_path):
    """The planar and intruder laws in one library: the formulas they share are generated
    once, and it compiles under the strict flags with both laws' calls."""
    files = export_c(tmp_path, laws=("planar", "intruder"), sizing=False)
    assert len(set(files.functions)) == len(files.functions)
    assert {"ccm_gen_maneuver", "ccm_gen_three_arc_point"} <= set(files.functions)
    lib = ExportedLibrary(build_library(files.directory, flags=("-O0",)))
    assert hasattr(lib.cdll, "ccm_law_step") and hasattr(lib.cdll, "ccm_intruder_step")


def test_make_builds_the_intruder_library_warning_free(folder, tmp_path):
    """The Makefile builds the intruder law under -Werror; its object holds no mutable data
    and its stack frames are static and small (the planner streams its samples)."""
    if shutil.which("make") is None:
        pytest.skip("no make program")
    build = tmp_path / "build"
    shutil.copytree(folder, build)
    done = subprocess.run(
        ["make", f"CC={CC}", "-C", str(build)], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    assert "warning" not in (done.stdout + done.stderr).lower()
    assert (build / "ccm_intruder.o").is_file() and (build / "libccm.a").is_file()
    obj = tmp_path / "ccm_intruder.o"
    command = [CC, *STRICT_FLAGS, "-O2", "-fstack-usage", "-c", "-o", str(obj)]
    subprocess.run([*command, str(folder / "ccm_intruder.c")], check=True, cwd=tmp_path)
    for line in (tmp_path / "ccm_intruder.su").read_text().splitlines():
        _, size, kind = line.split("\t")
        assert kind == "static" and int(size) < 4096, line
    if shutil.which("size"):
        table = subprocess.run(["size", str(obj)], capture_output=True, text=True, check=True)
        text, data, bss = (int(x) for x in table.stdout.splitlines()[1].split()[:3])
        assert text > 0 and data == 0 and bss == 0


def test_parameters_refuse_what_the_law_cannot_fly():
    """Bad variants are refused by name; a track (the law would re-plan at its waypoints,
    which the loop does not fly) is refused by the Python stepper."""
    s = intruder_scenario("head-on", 25.0)
    with pytest.raises(InvalidParameterError, match="maneuver"):
        intruder_law_parameters(s, maneuver="instant")
    with pytest.raises(InvalidParameterError, match="speed_min"):
        intruder_law_parameters(s, speed_min=0.0)
    track = Track([0.0, 10.0, 20.0], [(800.0, 0.0, 0.0), (600.0, 0.0, 0.0), (500.0, 100.0, 0.0)])
    moving = s.replace(obstacle=Obstacle(None, 50.0, motion=track))
    with pytest.raises(InvalidParameterError, match="constant velocity"):
        python_intruder_law(moving)


# ------------------------------------------------------------------------------ the planner


def c_plan(library, scenario, maneuver="curvature"):
    """The C law's plan at its first step, at t = 0 from the start, and its status."""
    law = library.intruder(intruder_law_parameters(scenario, maneuver=maneuver))
    status, region, *_ = law.step(
        0.0,
        scenario.start,
        scenario.velocity,
        scenario.obstacle.position(0.0),
        scenario.obstacle.velocity(0.0),
    )
    return status, region, law


def check_plan(library, scenario, maneuver):
    """The C plan is plan_intruder's: its decisions exactly, its numbers to rounding."""
    status, region, law = c_plan(library, scenario, maneuver)
    plan = intruder.plan_intruder(scenario, scenario.start, scenario.velocity, maneuver)
    assert region == (1 if plan.needed else 0)
    if not plan.needed:
        assert status == "CCM_OK" and law.state.decided == 1
        return plan
    got = law.plan
    assert got["feasible"] == plan.feasible
    assert status == ("CCM_OK" if plan.feasible else "CCM_CANNOT_KEEP_SPHERE")
    # the same side (a unit vector, to rounding)
    assert float(got["avoid_direction"] @ plan.avoid_direction) > 0.999
    np.testing.assert_allclose(got["avoid_direction"], plan.avoid_direction, rtol=0, atol=1e-15)
    scale = float(scenario.r_sphere)
    assert abs(got["planning_radius"] - plan.planning_radius) <= 1e-12 * scale
    assert np.max(np.abs(got["passage_point"] - plan.passage_point)) <= 1e-12 * scale
    assert abs(got["passage_time"] - plan.passage_time) <= 1e-12 * max(plan.passage_time, 1.0)
    assert abs(got["predicted_distance"] - plan.predicted_distance) <= 1e-12 * scale
    laws = plan.laws
    for k in range(3):
        want = np.asarray(laws[k].turn_rate)
        gap = np.max(np.abs(np.array(law.state.turn_rate[k][:]) - want))
        assert gap <= COMMAND_RTOL * max(np.linalg.norm(want), 1e-300)
    return plan


@pytest.mark.parametrize("maneuver", ["curvature", "sharp"])
def test_the_c_planner_is_plan_intruder(library, maneuver):
    """On 8 random encounters detected at the first step, the C planner decides as
    plan_intruder does (needed, feasible, side) and plans the same radius, passage point
    and time, predicted distance and turn rates to 1e-12 (most exactly)."""
    rng = np.random.default_rng(2026 if maneuver == "curvature" else 7)
    plans = [check_plan(library, detected_encounter(rng), maneuver) for _ in range(8)]
    assert sum(p.needed for p in plans) >= 4
    assert sum(p.needed and p.planning_radius > 1.001 * 200.0 for p in plans) >= 2


def test_the_c_planner_at_rest_is_the_static_geometry(library):
    """An intruder at rest: the planning radius is r_sphere, the passage point its centre,
    the predicted distance r_sphere exactly (the thesis's geometry), as plan_intruder."""
    rng = np.random.default_rng(11)
    needed = 0
    for _ in range(6):
        s = detected_encounter(rng, at_rest=True)
        plan = check_plan(library, s, "curvature")
        needed += plan.needed
        if plan.needed:
            _, _, law = c_plan(library, s)
            assert law.plan["planning_radius"] == s.r_sphere
            assert law.plan["predicted_distance"] == s.r_sphere
            np.testing.assert_array_equal(law.plan["passage_point"], s.obstacle.center)
    assert needed >= 2


@pytest.mark.slow
def test_the_c_planner_on_three_hundred_encounters(library):
    """300 random encounters (half of them sharp turns): every decision and number of
    plan_intruder."""
    rng = np.random.default_rng(1000)
    plans = [
        check_plan(library, detected_encounter(rng), ("curvature", "sharp")[k % 2])
        for k in range(300)
    ]
    assert sum(not p.feasible for p in plans if p.needed) >= 10


@pytest.mark.slow
def test_a_lost_encounter_flies_the_best_plan_and_says_so(library):
    """A fast head-on intruder at 2 g: no plan keeps the sphere; the C law flies the best
    plan (the same as ccm_opt's) and returns CCM_CANNOT_KEEP_SPHERE, as ccm_opt's review
    reports Cannot_Keep_Sphere."""
    s = intruder_scenario("head-on", 80.0, a_max=2 * G0, detection_distance=500.0)
    mismatches, command, position, _, guidance, law = compare(library, s, 50.0)
    assert mismatches == 0 and command <= COMMAND_RTOL and position <= POSITION_ATOL
    assert law.plan["status"] == "CCM_CANNOT_KEEP_SPHERE" and not law.plan["feasible"]
    assert [code for code, _ in guidance.review(None)] == ["Cannot_Keep_Sphere"]
    plan = guidance.plan
    assert abs(law.plan["predicted_distance"] - plan.predicted_distance) <= 1e-12 * s.r_sphere
    # lost by the clearance, or by the turn beyond a_max
    assert plan.predicted_distance < s.r_sphere or max(plan.a_lat) > s.vehicle.a_max


# ------------------------------------------------------------------------------ the loop


@pytest.mark.parametrize(("maneuver", "transition"), VARIANTS)
def test_the_exported_intruder_law_flies_as_ccm_opt_on_a_few_encounters(
    library, maneuver, transition
):
    """An encounter of each variant (a crossing angle, an intruder speed and a miss of its
    own) at 50 Hz: the whole maneuver, the same region and jump at every step, commands to
    1e-12, positions to 1e-9 m."""
    k = VARIANTS.index((maneuver, transition))
    encounters = ((2.4, 30.0, 20.0), (-1.3, 55.0, -40.0), (0.6, 20.0, 0.0), (3.0, 90.0, 60.0))
    angle, speed, miss = encounters[k]
    s = intruder_scenario(angle, speed, miss=miss)
    mismatches, command, position, own, _, _ = compare(
        library, s, 50.0, maneuver=maneuver, transition=transition
    )
    assert set(own.region.tolist()) == {0, 1, 2, 3, 4}
    assert mismatches == 0
    assert command <= COMMAND_RTOL
    assert position <= POSITION_ATOL


@pytest.mark.parametrize(("maneuver", "transition"), VARIANTS)
def test_the_stepped_intruder_law_is_the_replays_discrete_loop(maneuver, transition):
    """The loop the exported law is checked in is the replay's own at a guidance rate
    (:func:`~ccm_opt.sim.replay.simulate` with ``guidance_rate``, the law
    :class:`~ccm_opt.sim.guidance.intruder.IntruderGuidance`): the same region at every
    step, the positions within the integrator's error."""
    k = VARIANTS.index((maneuver, transition))
    angle, speed, miss = ((2.4, 30.0, 20.0), (-1.3, 55.0, -40.0), (0.6, 20.0, 0.0))[k % 3]
    s = intruder_scenario(angle, speed, miss=miss)
    variant = {"maneuver": maneuver, "transition": transition}
    rate = 50.0
    own = fly_sampled(python_intruder_law(s, **variant), s, rate)
    guidance = intruder.IntruderGuidance(s, **variant)
    replay = simulate(
        s, guidance=guidance, guidance_rate=rate, dt=1.0 / rate, abstol=1e-12, reltol=1e-12
    )
    # the replay's samples on the guidance grid (at a switch, the sample after it)
    on_grid = np.abs(replay.t * rate - np.round(replay.t * rate)) <= 1e-9
    last = {round(float(t) * rate): i for i, t in enumerate(replay.t) if on_grid[i]}
    steps = [k for k in range(own.t.size) if k in last]
    assert len(steps) >= own.t.size - 1  # the replay may end between steps
    rows = np.array([last[k] for k in steps])
    assert np.array_equal(replay.region[rows], own.region[steps])
    assert set(own.region.tolist()) == {0, 1, 2, 3, 4}
    assert np.max(np.abs(replay.position[rows] - own.position[steps])) <= 1e-8


def test_the_crossing_classes_fly_every_region_and_keep_the_sphere(library):
    """The named encounter classes at their default speeds: the whole maneuver, the same
    flight as ccm_opt's, and r_sphere kept from the moving intruder to the sampling (the
    closest sample within a period's closing of the plan)."""
    for name in ("crossing",):
        s = intruder_scenario(name, 30.0)
        mismatches, command, position, own, _, law = compare(library, s, 100.0)
        assert (mismatches, command <= COMMAND_RTOL, position <= POSITION_ATOL) == (0, True, True)
        assert set(own.region.tolist()) == {0, 1, 2, 3, 4}
        assert law.plan["feasible"]
        centers = s.obstacle.position(own.t)
        least = float(np.min(np.linalg.norm(own.position - centers, axis=1)))
        closing = float(np.linalg.norm(s.velocity)) + 30.0
        assert least >= s.r_sphere - closing / 100.0


@pytest.mark.slow
@pytest.mark.parametrize(("maneuver", "transition"), VARIANTS)
def test_fifty_random_encounters_fly_as_ccm_opt_in_every_variant(library, maneuver, transition):
    """The issue's proof: 50 random level encounters of each variant at 50 and 100 Hz: the
    same regions at every step, commands to 1e-12 relative, positions to 1e-9 m (50 of the
    curvature maneuver under the heading rule, 6 of each other variant); most fly the whole
    maneuver."""
    n = 50 if (maneuver, transition) == ("curvature", "heading") else 6
    mismatches, command, position, maneuvers, lost = random_flights(
        library, n, seed=50, maneuver=maneuver, transition=transition
    )
    assert mismatches == 0
    assert command <= COMMAND_RTOL
    assert position <= POSITION_ATOL
    assert maneuvers >= n // 2
    if n == 50:
        assert lost >= 1  # an encounter that cannot be won is flown alike too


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
    ccm_intruder_params p, q;
    ccm_intruder_state s, before;
    ccm_command c;
    double pos[3] = {0.0, 0.0, 0.0}, vel[3] = {@V@, 0.0, 0.0};
    double c0[3] = {@C0@, @C1@, 0.0}, u[3] = {@U0@, @U1@, 0.0}, obs[3];
    double nan3[3] = {NAN, 0.0, 0.0}, inf3[3] = {0.0, INFINITY, 0.0}, slow[3] = {0.1, 0.0, 0.0};
    double least = 1e300, d[3];
    int k, i, regions = 0, status;
    memset(&p, 0, sizeof p); /* a zeroed struct: curvature, heading */
    memset(&s, 0, sizeof s);
    p.r_sphere = @RS@;
    p.detection_distance = @DD@;
    p.side[1] = 1.0;
    p.turn = 1;
    p.a_max = @AMAX@;
    p.speed_min = 1.0;
    expect("null state", ccm_intruder_init(NULL, &p), CCM_ERR_NULL);
    expect("null params", ccm_intruder_init(&s, NULL), CCM_ERR_NULL);
    q = p; q.r_sphere = NAN;
    expect("nan radius", ccm_intruder_init(&s, &q), CCM_ERR_NONFINITE);
    q = p; q.a_max = INFINITY;
    expect("infinite a_max", ccm_intruder_init(&s, &q), CCM_ERR_NONFINITE);
    q = p; q.a_max = 0.0;
    expect("zero a_max", ccm_intruder_init(&s, &q), CCM_ERR_RANGE);
    q = p; q.side[1] = 2.0;
    expect("side not unit", ccm_intruder_init(&s, &q), CCM_ERR_RANGE);
    q = p; q.turn = 0;
    expect("turn 0", ccm_intruder_init(&s, &q), CCM_ERR_RANGE);
    q = p; q.maneuver = 7;
    expect("unknown maneuver", ccm_intruder_init(&s, &q), CCM_ERR_RANGE);
    q = p; q.transition = -1;
    expect("unknown transition", ccm_intruder_init(&s, &q), CCM_ERR_RANGE);
    q = p; q.detection_distance = 10.0;
    expect("dd below the sphere", ccm_intruder_init(&s, &q), CCM_ERR_DETECTION);
    expect("not initialised", ccm_intruder_step(&s, 0.0, pos, vel, c0, u, &c), CCM_ERR_STATE);
    expect("init", ccm_intruder_init(&s, &p), CCM_OK);
    before = s;
    expect("null position", ccm_intruder_step(&s, 0.0, NULL, vel, c0, u, &c), CCM_ERR_NULL);
    expect("null intruder", ccm_intruder_step(&s, 0.0, pos, vel, NULL, u, &c), CCM_ERR_NULL);
    expect("null velocity", ccm_intruder_step(&s, 0.0, pos, vel, c0, NULL, &c), CCM_ERR_NULL);
    expect("null command", ccm_intruder_step(&s, 0.0, pos, vel, c0, u, NULL), CCM_ERR_NULL);
    expect("nan position", ccm_intruder_step(&s, 0.0, nan3, vel, c0, u, &c), CCM_ERR_NONFINITE);
    expect("nan velocity", ccm_intruder_step(&s, 0.0, pos, nan3, c0, u, &c), CCM_ERR_NONFINITE);
    expect("inf intruder", ccm_intruder_step(&s, 0.0, pos, vel, inf3, u, &c), CCM_ERR_NONFINITE);
    expect("nan intruder velocity", ccm_intruder_step(&s, 0.0, pos, vel, c0, nan3, &c),
           CCM_ERR_NONFINITE);
    expect("nan time", ccm_intruder_step(&s, NAN, pos, vel, c0, u, &c), CCM_ERR_NONFINITE);
    expect("too slow", ccm_intruder_step(&s, 0.0, pos, slow, c0, u, &c), CCM_ERR_SPEED);
    expect("state untouched", memcmp(&s, &before, sizeof s), 0);
    /* a whole flight at 100 Hz on exact straight segments and arcs of each held command,
     * the intruder's estimate its true position */
    for (k = 0; k < @STEPS@; ++k) {
        double w, axis[3], along, perp[3], side[3], a, tau = 0.01, v[3];
        for (i = 0; i < 3; ++i) {
            obs[i] = c0[i] + u[i] * (k * 0.01);
        }
        status = ccm_intruder_step(&s, k * 0.01, pos, vel, obs, u, &c);
        expect("step", status, CCM_OK);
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
    printf("least %.12f regions %d radius %.12f\n", least, regions, s.planning_radius);
    printf("%d failures\n", failures);
    return failures != 0;
}
"""


def test_bad_inputs_and_a_flight_in_c_under_the_sanitizers(folder, tmp_path):
    """A C program alone, compiled under the strict flags with the sanitizers: every bad
    input a status code, the state untouched, and a crossing encounter flown at 100 Hz
    through every region, the planner run under the sanitizers, r_sphere kept from the
    moving intruder to the sampling."""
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
    s = intruder_scenario("crossing", 40.0)
    u = s.obstacle.velocity(0.0)
    speed = float(s.velocity[0])
    values = {
        "@STEPS@": "3001",
        "@V@": repr(speed),
        "@C0@": repr(float(s.obstacle.center[0])),
        "@C1@": repr(float(s.obstacle.center[1])),
        "@U0@": repr(float(u[0])),
        "@U1@": repr(float(u[1])),
        "@RS@": repr(float(s.r_sphere)),
        "@DD@": repr(float(s.detection_distance)),
        "@AMAX@": repr(float(s.vehicle.a_max)),
    }
    text = BAD_INPUTS
    for key, value in values.items():
        text = text.replace(key, value)
    source = tmp_path / "program.c"
    source.write_text(textwrap.dedent(text))
    binary = tmp_path / "program"
    sources = [str(p) for p in sorted(folder.glob("ccm_*.c"))]
    command = [CC, *STRICT_FLAGS, *flags, f"-I{folder}", "-o", str(binary), str(source)]
    done = subprocess.run([*command, *sources, "-lm"], capture_output=True, text=True, check=False)
    assert done.returncode == 0 and not done.stderr.strip(), done.stderr
    run = subprocess.run([str(binary)], capture_output=True, text=True, check=False, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.strip().endswith("0 failures")
    assert "runtime error" not in run.stderr and "AddressSanitizer" not in run.stderr
    words = run.stdout.split()
    assert int(words[3]) == 0b11111
    assert s.r_sphere <= float(words[5]) <= s.detection_distance
    closing = speed + float(np.linalg.norm(u))
    assert float(words[1]) >= s.r_sphere - closing / 100.0
