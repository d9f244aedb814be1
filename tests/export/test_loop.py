"""Software in the loop: the exported library compiled by the system compiler, loaded through
ctypes and checked against ccm_opt itself.

* the sizing against ``optimize_radius`` (Ipopt and its polish) to 1e-9 m, on random cases of
  every class (interior, lower, upper, infeasible; with and without a lead; both objectives);
* the law against :class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance` stepped alike
  (:func:`~ccm_opt.export.loop.python_law`) at 50 and 100 Hz: the same region at every step,
  the same command to 1e-12 relative, the same positions to 1e-9 m, on Tables 1-3 and random
  planar and 3D encounters, for each maneuver (curvature, sharp) and transition rule
  (heading, distance), the velocity jumps at the same steps by the same angles; and that
  loop against the replay's own discrete guidance loop;
* bad inputs in C, compiled with ``-O2 -fsanitize=address,undefined``: status codes, no
  undefined behaviour; and a C program (no Python) flying Table 1 at 100 Hz.

Without a C compiler every test here skips, naming why.
"""

import math
import os
import shutil
import subprocess
import textwrap

import numpy as np
import pytest

import ccm_opt
from ccm_opt import (
    G0,
    InvalidParameterError,
    Obstacle,
    Scenario,
    optimize_radius,
    optimize_radius_batch,
    simulate,
)
from ccm_opt.export import (
    ExportedLibrary,
    build_library,
    c_compiler,
    export_c,
    fly_sampled,
    law_parameters,
    python_law,
)
from ccm_opt.export.loop import STRICT_FLAGS
from ccm_opt.sim.dynamic_models import FirstOrderLag, SecondOrderLag
from ccm_opt.sim.guidance.planar import ReactiveGuidance
from ccm_opt.sim.scenario import resolve_radius
from ccm_opt.studies.thesis import scenario as thesis_scenario

CC = c_compiler()
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (gcc or cc) on the path")

SIZING_ATOL = 1e-9  # m
COMMAND_RTOL = 1e-12
POSITION_ATOL = 1e-9  # m
RATES = (50.0, 100.0)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return export_c(tmp_path_factory.mktemp("ccm")).directory


@pytest.fixture(scope="module")
def library(folder):
    return ExportedLibrary(build_library(folder))


# ------------------------------------------------------------------------------ building


def test_make_builds_the_static_library(folder, tmp_path):
    make = subprocess.run(["make", "--version"], capture_output=True, check=False)
    if make.returncode != 0:
        pytest.skip("no make")
    work = tmp_path / "lib"
    work.mkdir()
    for item in folder.iterdir():
        if item.suffix in (".c", ".h") or item.name in ("Makefile", "CMakeLists.txt"):
            (work / item.name).write_text(item.read_text())
    done = subprocess.run(
        ["make", f"CC={CC}"], cwd=work, capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    assert "warning" not in done.stderr
    assert (work / "libccm.a").is_file()


def test_cmake_builds_the_target(folder, tmp_path):
    cmake = shutil.which("cmake")
    if cmake is None:
        pytest.skip("no cmake")
    build = tmp_path / "build"
    env = {**os.environ, "CC": CC}
    for command in ([cmake, "-S", str(folder), "-B", str(build)], [cmake, "--build", str(build)]):
        done = subprocess.run(command, capture_output=True, text=True, check=False, env=env)
        assert done.returncode == 0, done.stdout + done.stderr
        assert "warning" not in (done.stdout + done.stderr).lower()
    assert list(build.glob("libccm.*"))


def test_the_objects_hold_no_mutable_data(folder, tmp_path):
    """No global variable anywhere: the objects' .data and .bss are empty (the sparsity
    tables CasADi writes are constants)."""
    size = subprocess.run(["size", "--version"], capture_output=True, check=False)
    if size.returncode != 0:
        pytest.skip("no size program")
    objects = []
    for source in sorted(folder.glob("ccm_*.c")):
        obj = tmp_path / (source.stem + ".o")
        subprocess.run([CC, *STRICT_FLAGS, "-O2", "-c", "-o", str(obj), str(source)], check=True)
        objects.append(str(obj))
    table = subprocess.run(["size", *objects], capture_output=True, text=True, check=True)
    for line in table.stdout.splitlines()[1:]:
        text, data, bss = (int(x) for x in line.split()[:3])
        assert text > 0 and data == 0 and bss == 0, line


def test_every_function_needs_little_stack(folder, tmp_path):
    """The stack a call needs is small and static (no alloca, no variable-length array):
    ``-fstack-usage`` reports every frame as ``static`` and below 2 KiB."""
    for source in sorted(folder.glob("ccm_*.c")):
        obj = tmp_path / (source.stem + ".o")
        subprocess.run(
            [CC, *STRICT_FLAGS, "-O2", "-fstack-usage", "-c", "-o", str(obj), str(source)],
            check=True,
        )
    frames = [
        line.split("\t") for su in tmp_path.glob("*.su") for line in su.read_text().splitlines()
    ]
    assert frames
    for where, size, kind in frames:
        assert kind == "static" and int(size) < 2048, (where, size, kind)


def test_a_compile_that_warns_is_refused(folder, tmp_path):
    bad = tmp_path / "bad"
    bad.mkdir()
    for item in folder.iterdir():
        if item.suffix in (".c", ".h"):
            (bad / item.name).write_text(item.read_text())
    (bad / "ccm_extra.c").write_text("int ccm_extra(int unused) { return 0; }\n")
    with pytest.raises(RuntimeError, match="unused"):
        build_library(bad)


# ------------------------------------------------------------------------------ sizing


def random_cases(n, seed):
    """Cases of every class: about one in five infeasible, bounds active on either side, a
    third with a lead (some too long for the lag's loss to be small), both objectives."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(10, 150, n)
    dd = rng.uniform(100, 1500, n)
    ro = np.where(rng.uniform(size=n) < 0.1, 0.0, rng.uniform(5, 99, n))
    a_max = rng.uniform(1, 10, n) * G0
    lead = np.where(rng.uniform(size=n) < 0.33, rng.uniform(0, 3, n), 0.0)
    return v, dd, ro, a_max, lead


def sizing_gaps(library, n, seed, objective):
    v, dd, ro, a_max, lead = random_cases(n, seed)
    ref = optimize_radius_batch(v, dd, ro, a_max, objective=objective, lead=lead, threads=1)
    gaps, classes = [], set()
    for i in range(n):
        got = library.size_radius(v[i], dd[i], ro[i], a_max[i], lead[i], objective)
        row = ref.iloc[i]
        assert got.active == row["active"], (i, got, row.to_dict())
        classes.add(got.active)
        if row["feasible"]:
            assert got.status == "CCM_OK"
            gaps.append(abs(got.r_sphere - row["r_sphere"]))
            assert abs(got.r_min - row["r_min"]) <= SIZING_ATOL
            assert abs(got.r_max - row["r_max"]) <= SIZING_ATOL
            assert abs(got.r2 - row["r2"]) <= 1e-9 * max(1.0, row["r2"])
        else:
            assert got.status == "CCM_INFEASIBLE"
            assert math.isnan(got.r_sphere)
    return max(gaps), classes


@pytest.mark.parametrize("objective", ["thesis", "energy"])
def test_sizing_equals_optimize_radius_on_random_cases(library, objective):
    worst, classes = sizing_gaps(library, 300, 27, objective)
    assert worst <= SIZING_ATOL
    # the thesis cost's upper bound is never active: R_max < 0.5235 dd needs V**2 / a_max >
    # 0.695 dd, beyond the feasible 0.577 dd; the energy's optimum is always the lower bound
    expected = {"interior", "lower", "infeasible"} if objective == "thesis" else set()
    assert classes == expected or objective == "energy"
    if objective == "energy":
        assert classes == {"lower", "infeasible"}


@pytest.mark.slow
def test_sizing_equals_optimize_radius_on_ten_thousand_cases(library):
    worst, classes = sizing_gaps(library, 10_000, 2027, "thesis")
    assert worst <= SIZING_ATOL
    assert classes == {"interior", "lower", "infeasible"}


@pytest.mark.parametrize(
    "case",
    [
        (75.0, 300.0, 50.0, 5 * G0, 0.0),  # Table 5: interior
        (75.0, 200.0, 50.0, 5 * G0, 0.0),  # Table 5: on the lower bound
        (75.0, 100.0, 50.0, 5 * G0, 0.0),  # Table 5: infeasible
        (30.0, 150.0, 40.0, 5 * G0, 0.2),  # a lagging vehicle
    ],
)
def test_sizing_equals_the_single_case_solver(library, case):
    ref = optimize_radius(*case[:4], lead=case[4])
    got = library.size_radius(*case)
    assert got.active == ref.active
    if ref.feasible:
        assert abs(got.r_sphere - ref.r_sphere) <= SIZING_ATOL
        assert got.converged
    else:
        assert got.status == "CCM_INFEASIBLE"


@pytest.mark.parametrize(
    ("case", "status"),
    [
        ((float("nan"), 300.0, 50.0, 5 * G0, 0.0, "thesis"), "CCM_ERR_NONFINITE"),
        ((75.0, float("inf"), 50.0, 5 * G0, 0.0, "thesis"), "CCM_ERR_NONFINITE"),
        ((75.0, 300.0, 50.0, 5 * G0, float("-inf"), "thesis"), "CCM_ERR_NONFINITE"),
        ((0.0, 300.0, 50.0, 5 * G0, 0.0, "thesis"), "CCM_ERR_RANGE"),
        ((-75.0, 300.0, 50.0, 5 * G0, 0.0, "thesis"), "CCM_ERR_RANGE"),
        ((75.0, 1e60, 50.0, 5 * G0, 0.0, "thesis"), "CCM_ERR_RANGE"),
        ((75.0, 300.0, -1.0, 5 * G0, 0.0, "thesis"), "CCM_ERR_RANGE"),
        ((75.0, 300.0, 50.0, 5 * G0, -0.1, "thesis"), "CCM_ERR_RANGE"),
        ((75.0, 300.0, 50.0, 5 * G0, 0.0, 7), "CCM_ERR_RANGE"),
        ((75.0, 50.0, 50.0, 5 * G0, 0.0, "thesis"), "CCM_ERR_DETECTION"),
        ((30.0, 150.0, 40.0, 5 * G0, 3.0, "energy"), "CCM_INFEASIBLE"),  # 2 V lead >= dd
    ],
)
def test_bad_sizing_inputs_give_a_status(library, case, status):
    assert library.size_radius(*case).status == status


# ------------------------------------------------------------------------------ the law


VARIANTS = [("curvature", "distance"), ("sharp", "heading"), ("sharp", "distance")]
"""The maneuvers and transition rules besides the default (curvature, heading)."""
JUMPS = {("curvature", "distance"): 1, ("sharp", "heading"): 2, ("sharp", "distance"): 2}
"""Velocity jumps of a whole maneuver: the settling; the sharp turn's two (the second the
settling under the distance rule)."""


def compare_flights(library, scenario, rate, maneuver="curvature", transition="heading"):
    """Fly the exported law and ccm_opt's at ``rate``; return the worst gaps (region
    mismatches counting the steps whose velocity jump differs)."""
    variant = {"maneuver": maneuver, "transition": transition}
    law = library.law(law_parameters(scenario, **variant))
    exported = fly_sampled(law, scenario, rate)
    own = fly_sampled(python_law(scenario, **variant), scenario, rate)
    mismatches = int(np.sum(exported.region != own.region))
    mismatches += int(np.sum(exported.reset != own.reset))
    assert np.max(np.abs(exported.jump - own.jump)) <= COMMAND_RTOL * math.pi
    scale = np.maximum(np.linalg.norm(own.turn_rate, axis=1), 1e-300)[:, None]
    command = float(np.max(np.abs(exported.turn_rate - own.turn_rate) / scale))
    position = float(np.max(np.abs(exported.position - own.position)))
    return mismatches, command, position, own


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("table", [1, 2, 3])
def test_the_law_flies_as_ccm_opts_on_the_thesis_tables(library, table, rate):
    s = thesis_scenario(table)
    mismatches, command, position, own = compare_flights(library, s, rate)
    assert mismatches == 0
    assert command <= COMMAND_RTOL
    assert position <= POSITION_ATOL
    assert set(own.region.tolist()) == {0, 1, 2, 3, 4}  # the whole maneuver was flown


def random_encounter(rng, plane):
    """A static obstacle ahead, off the path by less or more than the sphere."""
    speed = rng.uniform(15, 60)
    r_sphere = rng.uniform(30, 80)
    dd = r_sphere * rng.uniform(1.3, 3.0)
    heading = rng.uniform(-math.pi, math.pi)
    if plane == "horizontal":
        direction = np.array([math.cos(heading), math.sin(heading), 0.0])
        across = np.array([-math.sin(heading), math.cos(heading), 0.0])
        lift = np.zeros(3)
    else:
        gamma = rng.uniform(-0.6, 0.6)
        direction = np.array(
            [
                math.cos(gamma) * math.cos(heading),
                math.cos(gamma) * math.sin(heading),
                -math.sin(gamma),
            ]
        )
        across = np.cross(direction, [0.0, 0.0, 1.0])
        across /= np.linalg.norm(across)
        lift = np.cross(direction, across)
    start = rng.uniform(-100, 100, 3)
    # one in five starts within dd (detected at the first step, or on a later one if the
    # offset puts it outside)
    ahead = dd * rng.uniform(0.8, 0.99) if rng.uniform() < 0.2 else dd + rng.uniform(20, 300)
    offset = rng.uniform(-1.2, 1.2) * r_sphere
    out_of_plane = rng.uniform(-0.5, 0.5) * r_sphere if plane == "3d" else 0.0
    center = start + ahead * direction + offset * across + out_of_plane * lift
    return Scenario(
        tuple(start),
        tuple(speed * direction),
        obstacle=Obstacle(tuple(center)),
        r_sphere=r_sphere,
        detection_distance=dd,
        plane=plane,
    )


def random_flights(library, plane, n, seed, **variant):
    rng = np.random.default_rng(seed)
    worst = [0, 0.0, 0.0]
    for _ in range(n):
        s = random_encounter(rng, plane)
        for rate in RATES:
            mismatches, command, position, _ = compare_flights(library, s, rate, **variant)
            worst = [max(worst[0], mismatches), max(worst[1], command), max(worst[2], position)]
    return worst


@pytest.mark.parametrize("plane", ["horizontal", "3d"])
def test_the_law_flies_as_ccm_opts_on_random_encounters(library, plane):
    mismatches, command, position = random_flights(library, plane, 10, 4)
    assert mismatches == 0
    assert command <= COMMAND_RTOL
    assert position <= POSITION_ATOL


@pytest.mark.slow
@pytest.mark.parametrize("plane", ["horizontal", "3d"])
def test_the_law_flies_as_ccm_opts_on_two_hundred_encounters(library, plane):
    mismatches, command, position = random_flights(library, plane, 100, 5)
    assert (mismatches, command <= COMMAND_RTOL, position <= POSITION_ATOL) == (0, True, True)


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("table", [1, 2, 3])
@pytest.mark.parametrize(("maneuver", "transition"), VARIANTS)
def test_the_variants_fly_as_ccm_opts_on_the_thesis_tables(
    library, maneuver, transition, table, rate
):
    """The sharp turn and the distance rule: the same regions, commands and positions, and
    the velocity jumps at the same steps by the same angles."""
    s = thesis_scenario(table)
    found = compare_flights(library, s, rate, maneuver, transition)
    mismatches, command, position, own = found
    assert mismatches == 0
    assert command <= COMMAND_RTOL
    assert position <= POSITION_ATOL
    assert set(own.region.tolist()) == {0, 1, 2, 3, 4}
    assert int(own.reset.sum()) == JUMPS[maneuver, transition]
    if maneuver == "sharp":  # regions 1 and 3 straight, the first jump at detection
        assert not np.any(own.turn_rate[np.isin(own.region, (1, 3))])
        first = int(np.argmax(own.region == 1))
        assert own.reset[first] and own.jump[first] > 0


@pytest.mark.parametrize("plane", ["horizontal", "3d"])
@pytest.mark.parametrize(("maneuver", "transition"), VARIANTS)
def test_the_variants_fly_as_ccm_opts_on_random_encounters(library, maneuver, transition, plane):
    found = random_flights(library, plane, 4, 6, maneuver=maneuver, transition=transition)
    assert found[0] == 0
    assert found[1] <= COMMAND_RTOL
    assert found[2] <= POSITION_ATOL


@pytest.mark.slow
@pytest.mark.parametrize("plane", ["horizontal", "3d"])
@pytest.mark.parametrize(("maneuver", "transition"), VARIANTS)
def test_the_variants_fly_as_ccm_opts_on_sixty_encounters(library, maneuver, transition, plane):
    """Thirty encounters per plane for each variant (the law's own two hundred are above):
    the variants share the state machine and differ at two switches, and the suite stays
    lean."""
    found = random_flights(library, plane, 30, 7, maneuver=maneuver, transition=transition)
    assert (found[0], found[1] <= COMMAND_RTOL, found[2] <= POSITION_ATOL) == (0, True, True)


def test_a_variant_c_does_not_know_is_refused(library):
    params = law_parameters(thesis_scenario(1))
    with pytest.raises(InvalidParameterError, match="maneuver='instant'"):
        library.law({**params, "maneuver": "instant"})
    for field, number in (("maneuver", 2), ("transition", -1)):
        with pytest.raises(InvalidParameterError, match="CCM_ERR_RANGE"):
            library.law({**params, field: number})  # C's own check


def test_two_flights_interleaved_are_two_flights(library):
    """Reentrant: the state is the caller's, so two laws stepped in turn fly as each alone."""
    one, two = thesis_scenario(1), thesis_scenario(3)

    def alone(s):
        law = library.law(law_parameters(s))
        return fly_sampled(law, s, 50.0)

    alone = [alone(one), alone(two)]
    laws = [library.law(law_parameters(s)) for s in (one, two)]
    states = [(np.asarray(s.start, float), np.asarray(s.velocity, float)) for s in (one, two)]
    for k in range(min(f.t.size for f in alone)):
        for i, s in enumerate((one, two)):
            _, region, omega, _, after, _ = laws[i].step(k / 50.0, *states[i], s.obstacle.center)
            assert after is None
            assert region == alone[i].region[k]
            assert np.array_equal(omega, alone[i].turn_rate[k])
            if k + 1 < alone[i].t.size:
                states[i] = (alone[i].position[k + 1], alone[i].velocity[k + 1])


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("table", [1, 2, 3])
def test_the_stepped_law_is_the_replays_discrete_loop(table, rate):
    """The loop the exported law is checked in is the replay's own at a guidance rate: the
    same region at every step, positions within the integrator's error."""
    s = thesis_scenario(table)
    own = fly_sampled(python_law(s), s, rate)
    replay = simulate(s, guidance_rate=rate, dt=1.0 / rate, abstol=1e-12, reltol=1e-12)
    tick = np.round(replay.t * rate).astype(int)
    last = {k: i for i, k in enumerate(tick)}  # at a switch, the sample after it
    steps = np.arange(own.t.size)
    assert set(steps.tolist()) <= set(last)  # the replay may end between steps
    rows = np.array([last[k] for k in steps])
    assert np.array_equal(replay.region[rows], own.region)
    assert np.max(np.abs(replay.position[rows] - own.position)) <= 1e-8


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("table", [1, 2, 3])
@pytest.mark.parametrize(("maneuver", "transition"), VARIANTS)
def test_the_stepped_variants_are_the_replays_discrete_loop(maneuver, transition, table, rate):
    """The loop's velocity jumps are the replay's: the stepped law and the replay's discrete
    loop with the same variant fly the same regions and positions."""
    s = thesis_scenario(table)
    variant = {"maneuver": maneuver, "transition": transition}
    own = fly_sampled(python_law(s, **variant), s, rate)
    guidance = ReactiveGuidance(resolve_radius(s), **variant)
    replay = simulate(
        s, guidance=guidance, guidance_rate=rate, dt=1.0 / rate, abstol=1e-12, reltol=1e-12
    )
    last = {k: i for i, k in enumerate(np.round(replay.t * rate).astype(int))}
    rows = np.array([last[k] for k in range(own.t.size)])
    assert np.array_equal(replay.region[rows], own.region)
    assert np.max(np.abs(replay.position[rows] - own.position)) <= 1e-8


LAGS = {"first-order lag": FirstOrderLag(0.1), "second-order lag": SecondOrderLag(8.0, 0.7)}


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("table", [1, 3])
@pytest.mark.parametrize("lag", sorted(LAGS))
def test_the_anticipating_law_flies_as_ccm_opts(library, lag, table, rate):
    """With a lead (Sec. 7.1) the law plans from a lead ahead and ends each region on its
    signal a lead ahead, the rate from the measured acceleration: as ccm_opt's anticipating
    law, and that loop as the replay's with the same law and vehicle."""
    s, dynamics = thesis_scenario(table), LAGS[lag]
    law = library.law(law_parameters(s, lead=dynamics.lead))
    exported = fly_sampled(law, s, rate, dynamics=dynamics)
    own = fly_sampled(python_law(s, dynamics, anticipate=True), s, rate, dynamics=dynamics)
    assert np.array_equal(exported.region, own.region)
    scale = np.maximum(np.linalg.norm(own.turn_rate, axis=1), 1e-300)[:, None]
    assert np.max(np.abs(exported.turn_rate - own.turn_rate) / scale) <= COMMAND_RTOL
    assert np.max(np.abs(exported.position - own.position)) <= POSITION_ATOL
    assert set(own.region.tolist()) == {0, 1, 2, 3, 4}
    guidance = ReactiveGuidance(resolve_radius(s), dynamics=dynamics, anticipate=True)
    replay = simulate(
        s, guidance=guidance, guidance_rate=rate, dt=1.0 / rate, abstol=1e-12, reltol=1e-12
    )
    last = {k: i for i, k in enumerate(np.round(replay.t * rate).astype(int))}
    rows = np.array([last[k] for k in range(own.t.size)])
    assert np.array_equal(replay.region[rows], own.region)
    assert np.max(np.abs(replay.position[rows] - own.position)) <= 1e-6


@pytest.mark.parametrize(("maneuver", "transition"), VARIANTS)
@pytest.mark.parametrize("lag", sorted(LAGS))
def test_the_anticipating_variants_fly_as_ccm_opts(library, lag, maneuver, transition):
    """A lead with the sharp turn or the distance rule (its signal a lead ahead): the jumps
    set the vehicle model's velocity states, as the replay's switch does."""
    s, dynamics = thesis_scenario(1), LAGS[lag]
    variant = {"maneuver": maneuver, "transition": transition}
    law = library.law(law_parameters(s, lead=dynamics.lead, **variant))
    exported = fly_sampled(law, s, 50.0, dynamics=dynamics)
    own = fly_sampled(python_law(s, dynamics, True, **variant), s, 50.0, dynamics=dynamics)
    assert np.array_equal(exported.region, own.region)
    assert np.array_equal(exported.reset, own.reset)
    assert int(own.reset.sum()) == JUMPS[maneuver, transition]
    scale = np.maximum(np.linalg.norm(own.turn_rate, axis=1), 1e-300)[:, None]
    assert np.max(np.abs(exported.turn_rate - own.turn_rate) / scale) <= COMMAND_RTOL
    assert np.max(np.abs(exported.position - own.position)) <= POSITION_ATOL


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
    ccm_law_params p;
    ccm_law_state s;
    ccm_command c;
    ccm_sizing_case k;
    ccm_sizing_result r;
    double pos[3] = {0.0, 0.0, 10.0}, vel[3] = {30.0, 30.0, 0.0}, obs[3] = {150.0, 150.0, 10.0};
    double nan3[3] = {NAN, 0.0, 0.0}, slow[3] = {0.1, 0.0, 0.0};
    p.r_sphere = 50.0;
    p.detection_distance = 75.0;
    p.path_origin[0] = 0.0; p.path_origin[1] = 0.0; p.path_origin[2] = 10.0;
    p.side[0] = -sqrt(0.5); p.side[1] = sqrt(0.5); p.side[2] = 0.0;
    p.turn = 1;
    p.speed_min = 1.0;
    p.lead = 0.0;
    p.maneuver = CCM_MANEUVER_CURVATURE;
    p.transition = CCM_TRANSITION_HEADING;
    memset(&s, 0xA5, sizeof s);  /* garbage: not initialised */
    expect("step before init", ccm_law_step(&s, 0.0, pos, vel, obs, &c), CCM_ERR_STATE);
    expect("init null state", ccm_law_init(NULL, &p), CCM_ERR_NULL);
    expect("init null params", ccm_law_init(&s, NULL), CCM_ERR_NULL);
    p.detection_distance = 40.0;
    expect("dd below the sphere", ccm_law_init(&s, &p), CCM_ERR_DETECTION);
    p.detection_distance = NAN;
    expect("nan dd", ccm_law_init(&s, &p), CCM_ERR_NONFINITE);
    p.detection_distance = 75.0;
    p.turn = 0;
    expect("turn 0", ccm_law_init(&s, &p), CCM_ERR_RANGE);
    p.turn = 1;
    p.side[2] = 1.0;
    expect("side not unit", ccm_law_init(&s, &p), CCM_ERR_RANGE);
    p.side[2] = 0.0;
    p.speed_min = 0.0;
    expect("speed_min 0", ccm_law_init(&s, &p), CCM_ERR_RANGE);
    p.speed_min = 1.0;
    p.lead = NAN;
    expect("nan lead", ccm_law_init(&s, &p), CCM_ERR_NONFINITE);
    p.lead = -0.1;
    expect("negative lead", ccm_law_init(&s, &p), CCM_ERR_RANGE);
    p.lead = 0.0;
    p.maneuver = 2;
    expect("unknown maneuver", ccm_law_init(&s, &p), CCM_ERR_RANGE);
    p.maneuver = CCM_MANEUVER_SHARP;
    p.transition = -1;
    expect("unknown transition", ccm_law_init(&s, &p), CCM_ERR_RANGE);
    p.transition = CCM_TRANSITION_DISTANCE;
    expect("init the sharp turn", ccm_law_init(&s, &p), CCM_OK);
    pos[0] = 150.0 - 74.0 * sqrt(0.5); pos[1] = 150.0 - 74.0 * sqrt(0.5);
    expect("the sharp turn at detection", ccm_law_step(&s, 0.0, pos, vel, obs, &c), CCM_OK);
    expect("region 1", c.region, CCM_REGION_1);
    expect("a velocity jump", c.velocity_reset, 1);
    expect("the speed kept",
           fabs(sqrt(c.velocity[0] * c.velocity[0] + c.velocity[1] * c.velocity[1] +
                     c.velocity[2] * c.velocity[2]) - sqrt(1800.0)) < 1e-9, 1);
    expect("region 1 straight", c.turn_rate[2] == 0.0 && c.acceleration[0] == 0.0, 1);
    pos[0] = 0.0; pos[1] = 0.0;
    p.maneuver = CCM_MANEUVER_CURVATURE;
    p.transition = CCM_TRANSITION_HEADING;
    expect("init the curvature maneuver", ccm_law_init(&s, &p), CCM_OK);
    expect("no jump in cruise", ccm_law_step(&s, 0.0, pos, vel, obs, &c), CCM_OK);
    expect("no reset", c.velocity_reset == 0 && c.velocity_jump == 0.0 &&
                       c.velocity[0] == vel[0], 1);
    p.lead = 0.1;
    expect("init with a lead", ccm_law_init(&s, &p), CCM_OK);
    expect("a lead needs the acceleration", ccm_law_step(&s, 0.0, pos, vel, obs, &c),
           CCM_ERR_NULL);
    expect("nan acceleration", ccm_law_step_measured(&s, 0.0, pos, vel, nan3, obs, &c),
           CCM_ERR_NONFINITE);
    p.lead = 0.0;
    expect("init", ccm_law_init(&s, &p), CCM_OK);
    expect("null position", ccm_law_step(&s, 0.0, NULL, vel, obs, &c), CCM_ERR_NULL);
    expect("null velocity", ccm_law_step(&s, 0.0, pos, NULL, obs, &c), CCM_ERR_NULL);
    expect("null obstacle", ccm_law_step(&s, 0.0, pos, vel, NULL, &c), CCM_ERR_NULL);
    expect("null command", ccm_law_step(&s, 0.0, pos, vel, obs, NULL), CCM_ERR_NULL);
    expect("null state", ccm_law_step(NULL, 0.0, pos, vel, obs, &c), CCM_ERR_NULL);
    expect("nan time", ccm_law_step(&s, NAN, pos, vel, obs, &c), CCM_ERR_NONFINITE);
    expect("inf time", ccm_law_step(&s, INFINITY, pos, vel, obs, &c), CCM_ERR_NONFINITE);
    expect("nan position", ccm_law_step(&s, 0.0, nan3, vel, obs, &c), CCM_ERR_NONFINITE);
    expect("nan velocity", ccm_law_step(&s, 0.0, pos, nan3, obs, &c), CCM_ERR_NONFINITE);
    expect("nan obstacle", ccm_law_step(&s, 0.0, pos, vel, nan3, &c), CCM_ERR_NONFINITE);
    expect("too slow", ccm_law_step(&s, 0.0, pos, slow, obs, &c), CCM_ERR_SPEED);
    expect("refusals leave the state", (int) s.steps, 0);
    expect("a good step", ccm_law_step(&s, 0.0, pos, vel, obs, &c), CCM_OK);
    expect("cruise", c.region, CCM_REGION_CRUISE);
    /* a vehicle inside the sphere at detection: no arcs, flown straight */
    pos[0] = 140.0; pos[1] = 140.0;
    expect("init again", ccm_law_init(&s, &p), CCM_OK);
    expect("inside the sphere", ccm_law_step(&s, 0.0, pos, vel, obs, &c), CCM_CANNOT_AVOID);
    expect("straight", c.region, CCM_REGION_CRUISE);
    /* detected flying along params.side: no plane of the maneuver, flown straight */
    pos[0] = 150.0 + 70.0 * sqrt(0.5); pos[1] = 150.0 - 70.0 * sqrt(0.5);
    vel[0] = -30.0 * sqrt(0.5); vel[1] = 30.0 * sqrt(0.5);
    expect("init a third time", ccm_law_init(&s, &p), CCM_OK);
    expect("along the side", ccm_law_step(&s, 0.0, pos, vel, obs, &c), CCM_CANNOT_AVOID);
    expect("no turn", c.turn_rate[2] == 0.0, 1);
    expect("sizing null case", ccm_size_radius(NULL, &r), CCM_ERR_NULL);
    k.speed = 75.0; k.detection_distance = 300.0; k.obstacle_radius = 50.0;
    k.a_max = 5 * 9.80665; k.lead = 0.0; k.objective = CCM_OBJECTIVE_THESIS;
    expect("sizing null result", ccm_size_radius(&k, NULL), CCM_ERR_NULL);
    expect("sizing", ccm_size_radius(&k, &r), CCM_OK);
    k.speed = NAN;
    expect("sizing nan", ccm_size_radius(&k, &r), CCM_ERR_NONFINITE);
    k.speed = 1e-300;
    expect("sizing tiny", ccm_size_radius(&k, &r), CCM_ERR_RANGE);
    k.speed = 75.0; k.objective = -1;
    expect("sizing objective", ccm_size_radius(&k, &r), CCM_ERR_RANGE);
    k.objective = CCM_OBJECTIVE_THESIS; k.detection_distance = 40.0;
    expect("sizing dd", ccm_size_radius(&k, &r), CCM_ERR_DETECTION);
    printf("%d failures\n", failures);
    return failures != 0;
}
"""

TABLE1 = r"""
#include <math.h>
#include <stdio.h>
#include "ccm.h"

/* the point mass under a held turn-rate vector: v' = omega x v, by fixed-step RK4 */
static void rhs(const double x[6], const double w[3], double dx[6])
{
    dx[0] = x[3]; dx[1] = x[4]; dx[2] = x[5];
    dx[3] = w[1] * x[5] - w[2] * x[4];
    dx[4] = w[2] * x[3] - w[0] * x[5];
    dx[5] = w[0] * x[4] - w[1] * x[3];
}

static void rk4(double x[6], const double w[3], double h)
{
    double k1[6], k2[6], k3[6], k4[6], y[6];
    int i;
    rhs(x, w, k1);
    for (i = 0; i < 6; ++i) y[i] = x[i] + 0.5 * h * k1[i];
    rhs(y, w, k2);
    for (i = 0; i < 6; ++i) y[i] = x[i] + 0.5 * h * k2[i];
    rhs(y, w, k3);
    for (i = 0; i < 6; ++i) y[i] = x[i] + h * k3[i];
    rhs(y, w, k4);
    for (i = 0; i < 6; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

int main(void)
{
    const double rate = 100.0, obs[3] = {150.0, 150.0, 10.0};
    const int substeps = 20, steps = @STEPS@;
    double x[6] = {0.0, 0.0, 10.0, 30.0, 30.0, 0.0}, least = INFINITY;
    ccm_law_params p;
    ccm_law_state s;
    ccm_command c;
    int k, j, regions = 0, jumps = 0;
    p.r_sphere = 50.0;
    p.detection_distance = 75.0;
    p.path_origin[0] = 0.0; p.path_origin[1] = 0.0; p.path_origin[2] = 10.0;
    p.side[0] = @SIDE0@; p.side[1] = @SIDE1@; p.side[2] = @SIDE2@;
    p.turn = 1;
    p.speed_min = 1.0;
    p.lead = 0.0;
    p.maneuver = @MANEUVER@;
    p.transition = @TRANSITION@;
    if (ccm_law_init(&s, &p) != CCM_OK) return 2;
    for (k = 0; k < steps; ++k) {
        double d = sqrt((x[0] - obs[0]) * (x[0] - obs[0]) + (x[1] - obs[1]) * (x[1] - obs[1]) +
                        (x[2] - obs[2]) * (x[2] - obs[2]));
        if (d < least) least = d;
        if (ccm_law_step(&s, k / rate, x, x + 3, obs, &c) != CCM_OK) return 3;
        regions |= 1 << c.region;
        if (c.velocity_reset) { /* the law's velocity jump, then the period from it */
            x[3] = c.velocity[0]; x[4] = c.velocity[1]; x[5] = c.velocity[2];
            jumps += 1;
        }
        for (j = 0; j < substeps; ++j) rk4(x, c.turn_rate, 1.0 / (rate * substeps));
    }
    printf("least distance %.12f regions %d jumps %d\n", least, regions, jumps);
    return 0;
}
"""


def compile_program(folder, tmp_path, text, flags):
    source = tmp_path / "program.c"
    source.write_text(textwrap.dedent(text))
    binary = tmp_path / "program"
    sources = [str(p) for p in sorted(folder.glob("ccm_*.c"))]
    command = [CC, *STRICT_FLAGS, *flags, f"-I{folder}", "-o", str(binary), str(source)]
    done = subprocess.run([*command, *sources, "-lm"], capture_output=True, text=True, check=False)
    assert done.returncode == 0 and not done.stderr.strip(), done.stderr
    return binary


def test_bad_inputs_in_c_give_status_codes_under_the_sanitizers(folder, tmp_path):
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
    binary = compile_program(folder, tmp_path, BAD_INPUTS, flags)
    run = subprocess.run([str(binary)], capture_output=True, text=True, check=False, timeout=60)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.strip().endswith("0 failures")
    assert "runtime error" not in run.stderr and "AddressSanitizer" not in run.stderr


@pytest.mark.parametrize(
    ("maneuver", "transition"), [("curvature", "heading"), ("sharp", "distance")]
)
def test_a_c_program_flies_table_1_at_100_hz(folder, tmp_path, maneuver, transition):
    s = thesis_scenario(1)
    params = law_parameters(s)
    t_final = ccm_opt.sim.replay.default_t_final(s)
    steps = math.floor(t_final * 100 + 1e-9) + 1
    text = TABLE1.replace("@STEPS@", str(steps))
    text = text.replace("@MANEUVER@", f"CCM_MANEUVER_{maneuver.upper()}")
    text = text.replace("@TRANSITION@", f"CCM_TRANSITION_{transition.upper()}")
    for i in range(3):
        text = text.replace(f"@SIDE{i}@", repr(params["side"][i]))
    binary = compile_program(folder, tmp_path, text, ["-O2"])
    run = subprocess.run([str(binary)], capture_output=True, text=True, check=True, timeout=60)
    least = float(run.stdout.split()[2])
    assert int(run.stdout.split()[4]) == 0b11111  # every region flown
    assert int(run.stdout.split()[6]) == (2 if maneuver == "sharp" else 0)
    guidance = ReactiveGuidance(resolve_radius(s), maneuver=maneuver, transition=transition)
    replay = simulate(s, guidance=guidance, guidance_rate=100.0, dt=0.01)
    # the same law; RK4 against CVODES, each far below a micrometre
    assert least == pytest.approx(replay.metrics().min_distance, abs=1e-6)
