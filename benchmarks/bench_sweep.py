"""Sweeps: the KKT mode and simulated direct experimentation, serial and on 2 local workers.

* KKT: 100,000 cases (50 speeds x 50 detection distances x 10 obstacle radii x 4 limits),
  by ``ccm_opt.sweep`` serially and with ``workers=2``, beside the same cases solved by one
  ``optimize_radius_batch`` call (no chunking, no store: the floor of the sweep's overhead).
* Direct experimentation: 10,000 cases (20 speeds x 5 detection distances x 100 radii), each a
  full simulation, by ``ccm_opt.sweep(mode="experiment")`` serially and with ``workers=2``,
  beside the loop a user would write: ``simulate`` and ``Trajectory.metrics()`` per case,
  and the time the serial sweep spends inside its CasADi integrator calls alone: any engine
  whose results are those of the single-case replay to 1e-9 m makes the same calls (an
  integrator on another path differs by the replay's own error, about 1e-7 m), so twice that
  rate bounds what 2 workers can reach.

Times are wall times of one run, including the start-up of the worker processes (forked
from a forkserver that imports ccm_opt; each worker builds its own solvers). ``ratio`` is
the (cold) 2-worker sweep's rate over the row's rate.
"""

from __future__ import annotations

import contextlib
import time

import numpy as np

import ccm_opt
from ccm_opt.sim.replay import segment, simulate
from ccm_opt.studies.experiment import case_scenario
from ccm_opt.studies.sweeps import sweep

G0 = ccm_opt.G0


def kkt_grid(quick: bool) -> dict:
    n = 16 if quick else 50
    return dict(
        speed=np.linspace(20.0, 100.0, n),
        detection_distance=np.linspace(150.0, 1000.0, n),
        obstacle_radius=np.linspace(10.0, 100.0, 10),
        a_max=np.array([2.0, 4.0, 6.0, 8.0]) * G0,
    )


def experiment_grid(quick: bool) -> dict:
    return dict(
        speed=np.linspace(20.0, 100.0, 5 if quick else 20),
        detection_distance=np.array([300.0, 400.0, 500.0, 600.0, 700.0]),
        obstacle_radius=50.0,
        a_max=5 * G0,
        r_sphere=np.linspace(60.0, 290.0, 20 if quick else 100),
    )


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def _loop_of_simulate(grid: dict) -> int:
    """The user's way: one scenario, one replay, its metrics, per case."""
    count = 0
    for v in grid["speed"]:
        for dd in grid["detection_distance"]:
            for rs in grid["r_sphere"]:
                traj = simulate(case_scenario(float(v), float(dd), float(rs)), dt=0.01)
                traj.metrics()
                count += 1
    return count


@contextlib.contextmanager
def _integrator_clock():
    """Sum the wall time spent inside the replay's integrator calls (its one call site)."""
    spent = [0.0]
    call = segment._Run.integrate

    def timed(self, *args):
        start = time.perf_counter()
        try:
            return call(self, *args)
        finally:
            spent[0] += time.perf_counter() - start

    segment._Run.integrate = timed
    try:
        yield spent
    finally:
        segment._Run.integrate = call


def _rows(name: str, n: int, ways: list[tuple], t_best: float) -> list[dict]:
    """Rows of one benchmark; ``ratio`` is the cold 2-worker sweep's rate over the row's."""
    return [
        dict(
            benchmark=name,
            method=method,
            cases=cases,
            seconds=seconds,
            rate=cases / seconds,
            ratio=(n / t_best) / (cases / seconds),
            note=note,
        )
        for method, cases, seconds, note in ways
    ]


def run(quick: bool = False) -> list[dict]:
    """Cases per second of each way; 100,000 KKT and 10,000 simulated cases (fewer if quick).

    The first 2-worker sweep of the process is "cold": it starts the forkserver (which
    imports ccm_opt) and its workers build their solvers. The second reuses the forkserver
    (a pool's workers are new processes; they still build their solvers)."""
    kkt = kkt_grid(quick)
    sweep(**{k: v[:3] if np.ndim(v) else v for k, v in kkt.items()})  # this process's solvers
    mesh = [g.ravel() for g in np.meshgrid(*kkt.values(), indexing="ij")]
    batch, t_batch = _timed(lambda: ccm_opt.optimize_radius_batch(*mesh))
    serial, t_serial = _timed(lambda: sweep(**kkt))
    cold, t_cold = _timed(lambda: sweep(**kkt, workers=2))
    warm, t_warm = _timed(lambda: sweep(**kkt, workers=2))
    n = len(batch)
    same = serial.data.equals(cold.data) and serial.data.equals(warm.data)
    feasible = int(serial.data["feasible"].sum())
    rows = _rows(
        "sweep kkt",
        n,
        [
            ("sweep, 2 workers (cold)", n, t_cold, f"same as serial: {same}; {feasible} feasible"),
            ("sweep, 2 workers (warm forkserver)", n, t_warm, "second 2-worker sweep"),
            ("sweep, serial", n, t_serial, "chunks of 4096 cases, one NLP each"),
            (
                "optimize_radius_batch (one call)",
                n,
                t_batch,
                "no chunks, no store; default threads",
            ),
        ],
        t_cold,
    )

    exp = experiment_grid(quick)
    sweep(**{**exp, "r_sphere": exp["r_sphere"][:2], "speed": exp["speed"][:1]}, mode="experiment")
    serial, t_serial = _timed(lambda: sweep(**exp, mode="experiment"))
    two, t_two = _timed(lambda: sweep(**exp, mode="experiment", workers=2))
    n = len(serial)
    same = serial.data.equals(two.data)
    sub = {**exp, "speed": exp["speed"][:2], "detection_distance": exp["detection_distance"][:2]}
    m, t_loop = _timed(lambda: _loop_of_simulate(sub))
    with _integrator_clock() as spent:
        _, t_clocked = _timed(lambda: sweep(**exp, mode="experiment"))
    feasible = int(serial.data["feasible"].sum())
    rows += _rows(
        "sweep experiment",
        n,
        [
            ("sweep, 2 workers", n, t_two, f"identical to serial: {same}; {feasible} feasible"),
            ("sweep, serial", n, t_serial, "chunks of 250 cases"),
            ("loop of simulate + metrics()", m, t_loop, f"{m} of the cases; default dt 0.01 s"),
            (
                "the serial sweep's integrator calls alone",
                n,
                spent[0],
                f"{100 * spent[0] / t_clocked:.0f} % of that sweep; with 2 workers at most "
                f"{2 * n / spent[0]:,.0f} cases/s for an engine making the same calls",
            ),
        ],
        t_two,
    )
    return rows


if __name__ == "__main__":
    for row in run():
        print(row)
