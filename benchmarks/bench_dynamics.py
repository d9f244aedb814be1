"""Vehicle dynamics: replays of Table 1's encounter by each vehicle model against the ideal
point mass.

Each model of :mod:`ccm_opt.sim.dynamic_models` flies :func:`ccm_opt.thesis.scenario` 1 under the
thesis's law (``ReactiveGuidance(scenario, dynamics=model)``), and the first-order lag also
under the anticipating law (``anticipate=True``). Medians of repeated replays after the first
(which builds the integrators); the ratio is a model's time over the point mass's (its longer
state, and its stiffer response, cost integrator steps).

The lag sweep flies ``FirstOrderLag(tau)`` from tau = 1e-6 s to 1 s, and the microsecond
second-order and jerk-limited models, in interleaved rounds with the point mass (one replay
of each per round, so that a busy machine slows all of them alike); its ratios are medians
over those rounds, and each row names the integrator the replay chose for the model (BDF
with Newton iteration below :data:`~ccm_opt.sim.vehicles.STIFF_TIME_CONSTANT`, Adams with
functional iteration above it, as for the point mass) and the time of its first replay, which
builds the model's integrators (the point mass's are built by then: its first replay there
is a warm one).
"""

from __future__ import annotations

import statistics
import time

from benchmarks import median_seconds
from ccm_opt import (
    CoordinatedTurn,
    FirstOrderLag,
    JerkLimited,
    ReactiveGuidance,
    SecondOrderLag,
    simulate,
    thesis,
)

SWEEP = (1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1, 1.0)
"""The lags of the sweep [s]."""


def _row(name: str, seconds: float, ratio: float, traj, extra: str = "") -> dict:
    options = traj.integrator_options
    scheme = f"{options['linear_multistep_method']}/{options['nonlinear_solver_iteration']}"
    return {
        "benchmark": "dynamics",
        "method": f"simulate, Table 1, {name}",
        "cases": 1,
        "seconds": seconds,
        "rate": 1 / seconds,
        "ratio": ratio,
        "note": f"{scheme}, clearance {traj.metrics().clearance:.3g} m, "
        f"{traj.integrator_calls} integrator calls, {traj.status}{extra}",
    }


def _sweep(s, repeats: int) -> list[dict]:
    """The lag sweep, in interleaved rounds with the point mass (module notes)."""
    models = {"point mass (the thesis's)": None}
    models.update({f"FirstOrderLag(tau={tau:g})": FirstOrderLag(tau) for tau in SWEEP})
    models["SecondOrderLag(wn=1e6, zeta=0.7)"] = SecondOrderLag(1e6, 0.7)
    models["JerkLimited(jerk_max=1e9, tau=1e-6)"] = JerkLimited(1e9, 1e-6)

    def flight(model):
        if model is None:
            return lambda: simulate(s)
        return lambda: simulate(s, guidance=ReactiveGuidance(s, dynamics=model))

    flights = {name: flight(model) for name, model in models.items()}
    first, trajectories = {}, {}
    for name, fly in flights.items():  # the first replay of each builds its integrators
        t0 = time.perf_counter()
        trajectories[name] = fly()
        first[name] = time.perf_counter() - t0
    times = {name: [] for name in flights}
    for _ in range(repeats):
        for name, fly in flights.items():
            t0 = time.perf_counter()
            fly()
            times[name].append(time.perf_counter() - t0)
    base = times["point mass (the thesis's)"]
    rows = []
    for name in flights:
        ratio = statistics.median(t / b for t, b in zip(times[name], base, strict=True))
        rows.append(
            _row(
                f"lag sweep, {name}",
                statistics.median(times[name]),
                ratio,
                trajectories[name],
                f", first replay {first[name]:.3g} s",
            )
        )
    return rows


def run(quick: bool = False) -> list[dict]:
    """Replays per second of each model, and its clearance, against the point mass; then the
    lag sweep from tau = 1e-6 s to 1 s (module notes)."""
    repeats = 3 if quick else 21
    s = thesis.scenario(1)
    flights = {
        "point mass (the thesis's)": lambda: simulate(s),
        "FirstOrderLag(tau=0.05)": lambda: simulate(
            s, guidance=ReactiveGuidance(s, dynamics=FirstOrderLag(0.05))
        ),
        "FirstOrderLag(tau=0.05), anticipating": lambda: simulate(
            s, guidance=ReactiveGuidance(s, dynamics=FirstOrderLag(0.05), anticipate=True)
        ),
        "SecondOrderLag(wn=20, zeta=0.7)": lambda: simulate(
            s, guidance=ReactiveGuidance(s, dynamics=SecondOrderLag(20.0, 0.7))
        ),
        "JerkLimited(jerk_max=200, tau=0.05)": lambda: simulate(
            s, guidance=ReactiveGuidance(s, dynamics=JerkLimited(200.0, 0.05))
        ),
        "CoordinatedTurn(roll_rate_max=3)": lambda: simulate(
            s, guidance=ReactiveGuidance(s, dynamics=CoordinatedTurn(3.0))
        ),
    }
    rows, base = [], None
    for name, fly in flights.items():
        traj = fly()  # build once
        seconds = median_seconds(fly, repeats)
        base = seconds if base is None else base
        rows.append(_row(name, seconds, seconds / base, traj))
    return rows + _sweep(s, repeats)
