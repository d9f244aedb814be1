"""Vehicle dynamics: replays of Table 1's encounter by each vehicle model against the ideal
point mass.

Each model of :mod:`ccm_opt.sim.dynamics` flies :func:`ccm_opt.thesis.scenario` 1 under the
thesis's law (``ReactiveGuidance(scenario, dynamics=model)``), and the first-order lag also
under the anticipating law (``anticipate=True``). Medians of repeated replays after the first
(which builds the integrators); the ratio is a model's time over the point mass's (its longer
state, and its stiffer response, cost integrator steps).
"""

from __future__ import annotations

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


def run(quick: bool = False) -> list[dict]:
    """Replays per second of each model, and its clearance, against the point mass."""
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
        rows.append({
            "benchmark": "dynamics", "method": f"simulate, Table 1, {name}", "cases": 1,
            "seconds": seconds, "rate": 1 / seconds, "ratio": seconds / base,
            "note": f"clearance {traj.metrics().clearance:.3g} m, {traj.integrator_calls} "
                    f"integrator calls, {traj.status}",
        })  # fmt: skip
    return rows
