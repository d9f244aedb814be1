"""The exported C library: one law step and one sizing in nanoseconds, its size and stack.

The library :func:`ccm_opt.export.export_c` writes is compiled with ``-O2`` (and
``-fstack-usage``, which reports each function's stack frame) into a timing program that
calls ``ccm_law_step`` on the states of Table 1 flown at 100 Hz, ``ccm_law3d_step`` (the
geometric 3D law, which chooses its plane in flight) on those of Table 3, and
``ccm_size_radius`` on random cases, 10^6 calls each (1000 batches of 1000, the median batch's
time per call). The baselines, measured in the same run: ccm_opt's own law stepped in Python
(:func:`ccm_opt.export.python_law`) on the same states, the planar C step (for the 3D law's
cost of choosing its plane), and ``optimize_radius`` (one Ipopt run and its polish per case,
and the closed form); ratios are how many times faster the C is (for the planar step beside
the 3D one: its time over the 3D step's).
The notes give the library's object size (``.text + .data + .bss`` of its objects) and the
largest stack frame of its functions.

The intruder law (``ccm_intruder_step``) is timed on its own program: a crossing encounter
of :func:`~ccm_opt.studies.encounters.intruder_scenario` (40 m/s at 90 deg) flown at 100 Hz,
the detection step (the planner's run, :func:`~ccm_opt.sim.guidance.intruder.plan_intruder`
in C) and the mean of the flight's other steps, each the median of 200 flights; the
baselines are ccm_opt's planner at that detection and its law stepped in Python
(:func:`~ccm_opt.export.python_intruder_law`) on the same samples. Its note gives the size
of ``ccm_intruder.o`` and of the generated formulas it calls. The plan is also timed over 100
random level encounters detected at the start (the C law's first step, through ctypes,
against ``plan_intruder``; medians): the planner's cost in C is what bounds any engine that
flies this law.
"""

from __future__ import annotations

import re
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import ccm_opt
from ccm_opt.export import (
    ExportedLibrary,
    build_library,
    c_compiler,
    export_c,
    fly_sampled,
    intruder_law_parameters,
    law_parameters,
    python_intruder_law,
    python_law,
)
from ccm_opt.sim.guidance.intruder import plan_intruder
from ccm_opt.sim.obstacles import Obstacle
from ccm_opt.sim.scenario import Scenario
from ccm_opt.sim.vehicles import Vehicle
from ccm_opt.studies.encounters import intruder_scenario
from ccm_opt.studies.thesis import scenario

TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "ccm.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int compare(const void *a, const void *b)
{
    double x = *(const double *) a, y = *(const double *) b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    FILE *f = fopen(argv[1], "r");
    static double states[4000][6], states3[4000][6];
    static double batches[1000];
    int n = 0, n3 = 0, b, i;
    double obstacle[3] = {150.0, 150.0, 10.0}, sink = 0.0;
    ccm_law_params p;
    ccm_law_state s;
    ccm_law3d_params p3;
    ccm_law3d_state s3;
    double obstacle3[3] = {@OBST0@, @OBST1@, @OBST2@};
    ccm_command c;
    ccm_sizing_case k;
    ccm_sizing_result r;
    (void) argc;
    while (n < 4000 && fscanf(f, "%lf %lf %lf %lf %lf %lf", &states[n][0], &states[n][1],
                              &states[n][2], &states[n][3], &states[n][4], &states[n][5]) == 6)
        ++n;
    fclose(f);
    f = fopen(argv[2], "r");
    while (n3 < 4000 && fscanf(f, "%lf %lf %lf %lf %lf %lf", &states3[n3][0], &states3[n3][1],
                               &states3[n3][2], &states3[n3][3], &states3[n3][4],
                               &states3[n3][5]) == 6)
        ++n3;
    fclose(f);
    p.r_sphere = 50.0; p.detection_distance = 75.0;
    p.path_origin[0] = 0.0; p.path_origin[1] = 0.0; p.path_origin[2] = 10.0;
    p.side[0] = @SIDE0@; p.side[1] = @SIDE1@; p.side[2] = @SIDE2@;
    p.turn = 1; p.speed_min = 1.0; p.lead = 0.0;
    p.maneuver = CCM_MANEUVER_CURVATURE; p.transition = CCM_TRANSITION_HEADING;
    for (b = 0; b < 1000; ++b) {
        double t0;
        ccm_law_init(&s, &p);
        t0 = now();
        for (i = 0; i < 1000; ++i) {
            int j = (b * 1000 + i) % n;
            if (j == 0) ccm_law_init(&s, &p);
            ccm_law_step(&s, 0.01 * j, states[j], states[j] + 3, obstacle, &c);
            sink += c.turn_rate[2];
        }
        batches[b] = (now() - t0) / 1000;
    }
    qsort(batches, 1000, sizeof batches[0], compare);
    printf("step %.3f\n", 1e9 * batches[500]);
    memset(&p3, 0, sizeof p3); /* the away choice: the thesis's turn on Table 3's path */
    p3.r_sphere = 50.0; p3.detection_distance = 75.0;
    p3.path_origin[0] = @START0@; p3.path_origin[1] = @START1@; p3.path_origin[2] = @START2@;
    p3.turn = 1; p3.speed_min = 1.0;
    for (b = 0; b < 1000; ++b) {
        double t0;
        ccm_law3d_init(&s3, &p3);
        t0 = now();
        for (i = 0; i < 1000; ++i) {
            int j = (b * 1000 + i) % n3;
            if (j == 0) ccm_law3d_init(&s3, &p3);
            ccm_law3d_step(&s3, 0.01 * j, states3[j], states3[j] + 3, obstacle3, &c);
            sink += c.turn_rate[2];
        }
        batches[b] = (now() - t0) / 1000;
    }
    qsort(batches, 1000, sizeof batches[0], compare);
    printf("step3d %.3f\n", 1e9 * batches[500]);
    k.obstacle_radius = 50.0; k.a_max = 5 * 9.80665; k.lead = 0.0;
    k.objective = CCM_OBJECTIVE_THESIS;
    for (b = 0; b < 1000; ++b) {
        double t0 = now();
        for (i = 0; i < 1000; ++i) {
            k.speed = 20.0 + 0.08 * i;
            k.detection_distance = 150.0 + 0.85 * i;
            k.lead = (i % 3 == 0) ? 0.05 : 0.0;
            ccm_size_radius(&k, &r);
            sink += r.r_min;
        }
        batches[b] = (now() - t0) / 1000;
    }
    qsort(batches, 1000, sizeof batches[0], compare);
    printf("sizing %.3f\n", 1e9 * batches[500]);
    printf("sink %g\n", sink);
    return 0;
}
"""


TIMER_INTRUDER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "ccm.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int compare(const void *a, const void *b)
{
    double x = *(const double *) a, y = *(const double *) b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    FILE *f = fopen(argv[1], "r");
    static double rows[8000][13];
    static double plans[200], flights[200];
    int n = 0, b, j, c, detect = -1;
    double sink = 0.0;
    ccm_intruder_params p;
    ccm_intruder_state s;
    ccm_command cmd;
    (void) argc;
    while (n < 8000) {
        for (c = 0; c < 13; ++c) {
            if (fscanf(f, "%lf", &rows[n][c]) != 1) break;
        }
        if (c < 13) break;
        ++n;
    }
    fclose(f);
    p.r_sphere = @RS@; p.detection_distance = @DD@;
    p.path_origin[0] = 0.0; p.path_origin[1] = 0.0; p.path_origin[2] = 0.0;
    p.side[0] = 0.0; p.side[1] = 1.0; p.side[2] = 0.0;
    p.turn = 1; p.a_max = @AMAX@; p.speed_min = 1.0;
    p.maneuver = CCM_MANEUVER_CURVATURE; p.transition = CCM_TRANSITION_HEADING;
    for (b = 0; b < 200; ++b) {
        double t0, t1, plan = 0.0;
        ccm_intruder_init(&s, &p);
        t0 = now();
        for (j = 0; j < n; ++j) {
            int before = s.decided;
            double ts = now();
            ccm_intruder_step(&s, rows[j][0], rows[j] + 1, rows[j] + 4, rows[j] + 7,
                              rows[j] + 10, &cmd);
            if (!before && s.decided) {
                plan = now() - ts;
                detect = j;
            }
            sink += cmd.turn_rate[2];
        }
        t1 = now();
        plans[b] = plan;
        flights[b] = (t1 - t0 - plan) / (n - 1);
    }
    qsort(plans, 200, sizeof plans[0], compare);
    qsort(flights, 200, sizeof flights[0], compare);
    printf("plan %.3f step %.3f detect %d sink %g\n", 1e9 * plans[100], 1e9 * flights[100],
           detect, sink);
    return 0;
}
"""


def _intruder_rows(quick: bool) -> list[dict]:
    """The intruder law's detection step and other steps in C, against ccm_opt's."""
    cc = c_compiler()
    s = intruder_scenario(np.pi / 2, 40.0)
    step = python_intruder_law(s)
    flight = fly_sampled(step, s, 100.0)
    centers = s.obstacle.position(flight.t)
    u = np.broadcast_to(s.obstacle.velocity(0.0), centers.shape)
    rows = np.column_stack([flight.t, flight.position, flight.velocity, centers, u])
    detect = int(np.argmax(flight.region > 0))
    with tempfile.TemporaryDirectory() as tmp:
        folder = export_c(Path(tmp) / "lib", laws=("intruder",), sizing=False).directory
        p = intruder_law_parameters(s)
        text = TIMER_INTRUDER
        for key, value in (("@RS@", p["r_sphere"]), ("@DD@", p["detection_distance"])):
            text = text.replace(key, repr(float(value)))
        text = text.replace("@AMAX@", repr(float(p["a_max"])))
        (folder / "timer.c").write_text(text)
        np.savetxt(folder / "rows.txt", rows)
        sources = [str(q) for q in sorted(folder.glob("ccm_*.c"))]
        binary = folder / "timer"
        command = [cc, "-std=c99", "-O2", "-ffp-contract=off", f"-I{folder}", "-o"]
        subprocess.run(
            [*command, str(binary), str(folder / "timer.c"), *sources, "-lm"], check=True
        )
        out = subprocess.run(
            [str(binary), str(folder / "rows.txt")], capture_output=True, text=True, check=True
        ).stdout.split()
        plan_ns, step_ns = float(out[1]), float(out[3])
        size, stack = _object_size(folder, cc)
    repeats = 1 if quick else 3
    py_plan, py_step = [], []
    x = rows[detect]
    for _ in range(repeats):
        t0 = time.perf_counter()
        plan_intruder(s, x[1:4], x[4:7], time=x[0])
        py_plan.append(time.perf_counter() - t0)
        step = python_intruder_law(s)
        t0 = time.perf_counter()
        for r in rows:
            step(r[0], r[1:4], r[4:7], r[7:10])
        py_step.append((time.perf_counter() - t0 - py_plan[-1]) / (len(rows) - 1))
    py_plan_ns = 1e9 * statistics.median(py_plan)
    py_step_ns = 1e9 * statistics.median(py_step)
    note = f"ccm_intruder.o and its formulas {size} B, largest stack frame {stack} B"
    return [
        _row("export: intruder law, detection", "C ccm_intruder_step", 200, plan_ns, 1.0, note),
        _row(
            "export: intruder law, detection",
            "plan_intruder (Python)",
            repeats,
            py_plan_ns,
            py_plan_ns / plan_ns,
            "",
        ),
        _row(
            "export: intruder law, other steps",
            "C ccm_intruder_step",
            200 * (len(rows) - 1),
            step_ns,
            1.0,
            "crossing at 90 deg, 40 m/s, 100 Hz",
        ),
        _row(
            "export: intruder law, other steps",
            "Python law, stepped",
            repeats * (len(rows) - 1),
            py_step_ns,
            py_step_ns / step_ns,
            "",
        ),
    ]


def _detected_encounters(n: int) -> list:
    """Random level encounters detected at the start (within dd, closing): any crossing,
    intruders from at rest to faster than the vehicle, misses in and outside the sphere,
    a_max from 2 g to 6 g (some cannot be won, and their plan also searches the detection
    distance that would have sufficed)."""
    rng = np.random.default_rng(659)
    cases = []
    for _ in range(n):
        speed, rs = rng.uniform(40.0, 90.0), rng.uniform(100.0, 200.0)
        dd = rs * rng.uniform(2.5, 5.0)
        heading = rng.uniform(-np.pi, np.pi)
        u = rng.uniform(0.0, 1.3) * speed * np.array([np.cos(heading), np.sin(heading), 0.0])
        w = np.array([speed, 0.0, 0.0]) - u
        w /= np.linalg.norm(w)
        rel = dd * rng.uniform(0.6, 0.99) * w + rng.uniform(-1.2, 1.2) * rs * np.array(
            [-w[1], w[0], 0.0]
        )
        if np.linalg.norm(rel) >= dd:
            rel *= 0.99 * dd / np.linalg.norm(rel)
        cases.append(
            Scenario(
                (0.0, 0.0, 0.0),
                (speed, 0.0, 0.0),
                obstacle=Obstacle(tuple(rel), 0.3 * rs, velocity=tuple(u)),
                r_sphere=rs,
                detection_distance=dd,
                vehicle=Vehicle(a_max=float(rng.uniform(2.0, 6.0) * ccm_opt.G0)),
            )
        )
    return cases


def _planner_rows(quick: bool) -> list[dict]:
    """The intruder law's plan over random encounters detected at the start: the C law's
    first step (its planner, called through ctypes) and ``plan_intruder``, medians."""
    cases = _detected_encounters(20 if quick else 100)
    with tempfile.TemporaryDirectory() as tmp:
        folder = export_c(Path(tmp) / "lib", laws=("intruder",), sizing=False).directory
        library = ExportedLibrary(build_library(folder))
        c_ns, py_ns = [], []
        for s in cases:
            law = library.intruder(intruder_law_parameters(s))
            x, v = np.array(s.start), np.array(s.velocity)
            c, u = np.asarray(s.obstacle.position(0.0)), np.asarray(s.obstacle.velocity(0.0))
            t0 = time.perf_counter()
            law.step(0.0, x, v, c, u)
            c_ns.append(1e9 * (time.perf_counter() - t0))
            t0 = time.perf_counter()
            plan_intruder(s, x, v, time=0.0)
            py_ns.append(1e9 * (time.perf_counter() - t0))
    c_med, py_med = statistics.median(c_ns), statistics.median(py_ns)
    spread = f"C: 90th percentile {np.percentile(c_ns, 90) / 1e6:.2f} ms"
    name = f"export: intruder law's plan, {len(cases)} random encounters detected at the start"
    return [
        _row(name, "C ccm_intruder_step (first step)", len(cases), c_med, 1.0, spread),
        _row(name, "plan_intruder (Python)", len(cases), py_med, py_med / c_med, ""),
    ]


def _object_size(folder: Path, cc: str) -> tuple[int, int]:
    """Bytes of the library's objects (text + data + bss) and its largest stack frame."""
    sources = sorted(folder.glob("ccm_*.c"))
    subprocess.run(
        [cc, "-std=c99", "-O2", "-ffp-contract=off", "-fstack-usage", "-c", *map(str, sources)],
        cwd=folder,
        check=True,
    )
    objects = [str(folder / (p.stem + ".o")) for p in sources]
    sizes = subprocess.run(["size", *objects], capture_output=True, text=True, check=True)
    total = sum(int(line.split()[3]) for line in sizes.stdout.splitlines()[1:])
    frames = [
        int(m.group(1))
        for su in folder.glob("*.su")
        for m in re.finditer(r"\t(\d+)\t", su.read_text())
    ]
    return total, max(frames)


def run(quick: bool = False) -> list[dict]:
    cc = c_compiler()
    if cc is None:
        return []
    s, s3 = scenario(1), scenario(3)
    flight = fly_sampled(python_law(s), s, 100.0)
    states = np.hstack([flight.position, flight.velocity])
    flight3 = fly_sampled(python_law(s3), s3, 100.0)
    states3 = np.hstack([flight3.position, flight3.velocity])
    with tempfile.TemporaryDirectory() as tmp:
        folder = export_c(Path(tmp) / "lib", laws=("planar", "3d")).directory
        text = TIMER
        for i, x in enumerate(law_parameters(s)["side"]):
            text = text.replace(f"@SIDE{i}@", repr(x))
        for i in range(3):
            text = text.replace(f"@START{i}@", repr(float(s3.start[i])))
            text = text.replace(f"@OBST{i}@", repr(float(s3.obstacle.center[i])))
        (folder / "timer.c").write_text(text)
        np.savetxt(folder / "states.txt", states)
        np.savetxt(folder / "states3.txt", states3)
        sources = [str(p) for p in sorted(folder.glob("ccm_*.c"))]
        binary = folder / "timer"
        subprocess.run(
            [
                cc,
                "-std=c99",
                "-O2",
                "-ffp-contract=off",
                f"-I{folder}",
                "-o",
                str(binary),
                str(folder / "timer.c"),
                *sources,
                "-lm",
            ],
            check=True,
        )
        out = subprocess.run(
            [str(binary), str(folder / "states.txt"), str(folder / "states3.txt")],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        step_ns, step3_ns, sizing_ns = float(out[1]), float(out[3]), float(out[5])
        size, stack = _object_size(folder, cc)
    # the baselines: the Python law on the same states, optimize_radius per case
    repeats = 1 if quick else 3
    py_times = []
    for _ in range(repeats):
        step = python_law(s)
        t0 = time.perf_counter()
        for k, x in enumerate(states):
            step(0.01 * k, x[:3], x[3:], s.obstacle.center)
        py_times.append((time.perf_counter() - t0) / len(states))
    py_step_ns = 1e9 * statistics.median(py_times)
    py3_times = []
    for _ in range(repeats):
        step = python_law(s3)
        t0 = time.perf_counter()
        for k, x in enumerate(states3):
            step(0.01 * k, x[:3], x[3:], s3.obstacle.center)
        py3_times.append((time.perf_counter() - t0) / len(states3))
    py3_step_ns = 1e9 * statistics.median(py3_times)
    n = 50 if quick else 200
    v = np.linspace(20.0, 100.0, n)
    dd = np.linspace(150.0, 1000.0, n)
    t0 = time.perf_counter()
    for i in range(n):
        ccm_opt.optimize_radius(v[i], dd[i], 50.0, 5 * ccm_opt.G0)
    kkt_ns = 1e9 * (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for i in range(n):
        ccm_opt.optimize_radius(v[i], dd[i], 50.0, 5 * ccm_opt.G0, method="closed_form")
    closed_ns = 1e9 * (time.perf_counter() - t0) / n
    note = f"library objects {size} B, largest stack frame {stack} B"
    return [
        _row("export: law step", "C ccm_law_step", 10**6, step_ns, 1.0, note),
        _row(
            "export: law step",
            "Python law, stepped",
            len(states),
            py_step_ns,
            py_step_ns / step_ns,
            "",
        ),
        _row(
            "export: 3D law step",
            "C ccm_law3d_step",
            10**6,
            step3_ns,
            1.0,
            "Table 3, its plane chosen in flight (the thesis's turn)",
        ),
        _row(
            "export: 3D law step",
            "C ccm_law_step (Table 1)",
            10**6,
            step_ns,
            step_ns / step3_ns,
            "the planar step, its plane given",
        ),
        _row(
            "export: 3D law step",
            "Python law, stepped (Table 3)",
            len(states3),
            py3_step_ns,
            py3_step_ns / step3_ns,
            "",
        ),
        _row("export: sizing", "C ccm_size_radius", 10**6, sizing_ns, 1.0, note),
        _row("export: sizing", "optimize_radius (kkt)", n, kkt_ns, kkt_ns / sizing_ns, ""),
        _row(
            "export: sizing",
            "optimize_radius (closed_form)",
            n,
            closed_ns,
            closed_ns / sizing_ns,
            "",
        ),
        *_intruder_rows(quick),
        *_planner_rows(quick),
    ]


def _row(benchmark, method, cases, ns, ratio, note) -> dict:
    seconds = ns * 1e-9 * cases
    return {
        "benchmark": benchmark,
        "method": method,
        "cases": cases,
        "seconds": seconds,
        "rate": 1e9 / ns,
        "ratio": ratio,
        "note": f"{ns:.1f} ns per call; {note}".rstrip("; "),
    }


if __name__ == "__main__":
    for row in run():
        print(row)
