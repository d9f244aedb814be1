"""What the vehicle's dynamics do to the thesis's maneuver: the lag study (Sec. 7.1).

:func:`lag_study` flies the reactive law unchanged on vehicles that lag
(:class:`~ccm_opt.sim.dynamic_models.FirstOrderLag`) and measures what they lose against the ideal
point mass: the clearance (against its first-order prediction,
:data:`~ccm_opt.models.lag.lag_clearance_loss`), the time and the energy.
:func:`fly_lagged_replays` flies the flights themselves (the ideal point mass and each vehicle,
plain and anticipating), and :func:`fly_sphere_keeping` each vehicle's
:func:`~ccm_opt.sim.keeping.keep_sphere` margin with the margins around it; the plots of
:mod:`ccm_opt.plots.dynamics_figures` draw them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .._validation import check_flag, check_instance, positive_array
from ..errors import InvalidParameterError
from ..models.lag import lag_clearance_loss
from ..sim.dynamic_models import FirstOrderLag
from ..sim.guidance.planar import ReactiveGuidance
from ..sim.keeping import SphereKeeping, flown_min_distance, keep_sphere
from ..sim.obstacles import is_moving
from ..sim.replay import simulate
from ..sim.scenario import Scenario, resolve_radius
from ..sim.trajectory import Trajectory
from ..sim.vehicles import PointMass, Vehicle, VehicleDynamics

__all__ = [
    "LAG_COLUMNS",
    "KeepingFlights",
    "LaggedReplays",
    "fly_lagged_replays",
    "fly_sphere_keeping",
    "lag_study",
]

LAG_COLUMNS = (
    "r_sphere",
    "tau",
    "tau_v_over_r",
    "clearance_loss",
    "predicted_loss",
    "relative_loss",
    "anticipated_loss",
    "time_lost",
    "energy",
    "energy_ideal",
    "final_offset",
    "status",
)
"""The columns of :func:`lag_study`, after ``scenario``."""


def lag_study(scenarios, taus, *, anticipate: bool = True, **simulate_kw) -> pd.DataFrame:
    """Fly each scenario's reactive maneuver on first-order-lag vehicles; one row per lag.

    Parameters
    ----------
    scenarios : Scenario or sequence of Scenario
        Single-obstacle encounters (static obstacle, horizontal or vertical plane).
    taus : float or 1-D array_like
        Time constants of the lag [s], > 0.
    anticipate : bool, default True
        Also fly the anticipating law (``ReactiveGuidance(..., anticipate=True)``) and
        report its loss (``anticipated_loss``; NaN when False).
    **simulate_kw
        Passed to :func:`~ccm_opt.sim.replay.simulate` (``dt``, ``t_final``, ...).

    Returns
    -------
    pandas.DataFrame
        One row per (scenario, tau): ``scenario`` (its name or index), ``r_sphere`` [m],
        ``tau`` [s],
        ``tau_v_over_r`` (``tau V / R_sphere``), ``clearance_loss`` (the ideal replay's
        clearance minus the lagged one's [m]), ``predicted_loss``
        (:data:`~ccm_opt.models.lag.lag_clearance_loss`, first order in ``tau`` [m]),
        ``relative_loss`` (``clearance_loss / R_sphere``), ``anticipated_loss`` (the same
        loss of the anticipating law [m]: second order in ``tau``), ``time_lost`` (its time
        lost minus the ideal's [s], NaN without a rejoin), ``energy`` and ``energy_ideal`` (Eq. 6.8
        over the flight [m^2/s^3]), ``final_offset`` (distance from the commanded line at
        the end [m]: the lag's heading overshoot after region 3) and ``status``.

    Raises
    ------
    InvalidParameterError
        For something that is not a scenario, a field, a moving obstacle, or a ``tau`` that
        is not positive and finite.

    Notes
    -----
    The law is the thesis's, unchanged: it switches on the flown state and does not know the
    vehicle lags. The loss grows as ``V tau sin(chi1)`` for small ``tau`` (the derivation is
    in :data:`~ccm_opt.models.lag.lag_clearance_loss`); where the maneuver is long against
    ``tau`` the two agree to second order.

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.studies.lags import lag_study
    >>> row = lag_study(thesis.scenario(1), [0.01]).iloc[0]
    >>> round(float(row.clearance_loss), 3), round(float(row.predicted_loss), 3)
    (0.39, 0.392)
    """
    if isinstance(scenarios, Scenario):
        scenarios = [scenarios]
    scenarios = list(scenarios)
    for k, s in enumerate(scenarios):
        check_instance(f"scenarios[{k}]", s, Scenario, "a Scenario")
        if is_moving(s.single_obstacle("lag_study()")):
            raise InvalidParameterError(f"scenarios[{k}]", s.name, "needs a static obstacle")
    taus = np.atleast_1d(positive_array("taus", taus)).ravel()
    check_flag("anticipate", anticipate, numpy=False)
    rows = []
    for k, s in enumerate(scenarios):
        s = resolve_radius(s)
        ideal = simulate(s, **simulate_kw)
        m0 = ideal.metrics()
        plan = ideal.plan
        dd = plan.dd_effective if plan is not None else s.detection_distance
        h = plan.offset if plan is not None else 0.0
        for tau in taus:
            law = ReactiveGuidance(s, dynamics=FirstOrderLag(float(tau)))
            traj = simulate(s, guidance=law, **simulate_kw)
            m = traj.metrics()
            loss = m0.clearance - m.clearance
            predicted = float(lag_clearance_loss(s.speed, tau, dd, plan.r_effective, h)[0])
            ahead = math.nan
            if anticipate:
                law = ReactiveGuidance(s, dynamics=FirstOrderLag(float(tau)), anticipate=True)
                ahead = m0.clearance - simulate(s, guidance=law, **simulate_kw).metrics().clearance
            rows.append(
                {
                    "scenario": s.name or k,
                    "r_sphere": s.r_sphere,
                    "tau": float(tau),
                    "tau_v_over_r": float(tau) * s.speed / s.r_sphere,
                    "clearance_loss": loss,
                    "predicted_loss": predicted,
                    "relative_loss": loss / s.r_sphere,
                    "anticipated_loss": ahead,
                    "time_lost": m.time_lost - m0.time_lost
                    if math.isfinite(m.time_lost)
                    else math.nan,
                    "energy": m.energy,
                    "energy_ideal": m0.energy,
                    "final_offset": m.final_offset,
                    "status": traj.status,
                }
            )
    table = pd.DataFrame(rows, columns=["scenario", *LAG_COLUMNS])
    return table.astype({"status": "category"}) if len(table) else table


@dataclass(frozen=True)
class LaggedReplays:
    """The reactive maneuver flown by the ideal point mass and by vehicles that lag.

    Attributes
    ----------
    scenario : Scenario
        The encounter flown, its radius resolved (a number).
    ideal : Trajectory
        ``ReactiveGuidance(scenario, dynamics=PointMass())`` flown.
    flights : dict of str to (Trajectory, Trajectory)
        By label, the vehicle model flown with the law as it is and with ``anticipate=True``.
    """

    scenario: Scenario
    ideal: Trajectory
    flights: dict


def fly_lagged_replays(scenario: Scenario, models: Mapping[str, VehicleDynamics]) -> LaggedReplays:
    """Fly the reactive law on the ideal point mass and on each vehicle model, plain and ahead.

    Parameters
    ----------
    scenario : Scenario
        An encounter with one static obstacle (``r_sphere`` numeric or ``"optimal"``).
    models : mapping of str to VehicleDynamics
        The vehicle models by label (:mod:`~ccm_opt.sim.dynamic_models`), each flown with
        ``ReactiveGuidance(scenario, dynamics=model)`` and with ``anticipate=True``.

    Returns
    -------
    LaggedReplays
        The resolved scenario, the ideal replay and each model's two replays (what
        :func:`~ccm_opt.plots.dynamics_figures.plot_lagged_replay` draws).

    Raises
    ------
    InvalidParameterError
        Naming ``scenario`` for something that is not a scenario, and for every check of
        :func:`~ccm_opt.sim.replay.simulate`.

    Notes
    -----
    To first order in the lag the flown path is the commanded one delayed by ``V lead``
    and comes ``V lead sin(chi1)`` inside the sphere
    (:data:`~ccm_opt.models.lag.lag_clearance_loss`, Eqs. 4.17-4.18).

    Examples
    --------
    >>> from ccm_opt import FirstOrderLag, thesis
    >>> from ccm_opt.studies.lags import fly_lagged_replays
    >>> flown = fly_lagged_replays(thesis.scenario(1), {"lag 0.1 s": FirstOrderLag(0.1)})
    >>> sorted(flown.flights), flown.ideal.status
    (['lag 0.1 s'], 'ok')
    """
    check_instance("scenario", scenario, Scenario, "a Scenario")
    s = resolve_radius(scenario)
    ideal = simulate(s, guidance=ReactiveGuidance(s, dynamics=PointMass()))
    flights = {
        label: (
            simulate(s, guidance=ReactiveGuidance(s, dynamics=m)),
            simulate(s, guidance=ReactiveGuidance(s, dynamics=m, anticipate=True)),
        )
        for label, m in models.items()
    }
    return LaggedReplays(s, ideal, flights)


@dataclass(frozen=True)
class KeepingFlights:
    """One vehicle's :func:`~ccm_opt.sim.keeping.keep_sphere` answer and the margins around it.

    Attributes
    ----------
    kept : SphereKeeping
        :func:`~ccm_opt.sim.keeping.keep_sphere` of the vehicle.
    plain : Trajectory
        The flight without a margin.
    cut : float
        ``r_sphere - d(0)`` [m], the depth the law flies into the sphere without a margin.
    least_distances : tuple of (float, float)
        ``(margin, d(margin))`` [m] for each margin flown: the fractions asked of
        ``kept.margin`` (only ``(0, d(0))`` when that margin is 0).
    """

    kept: SphereKeeping
    plain: Trajectory
    cut: float
    least_distances: tuple


def fly_sphere_keeping(
    scenario: Scenario,
    vehicles: Mapping[str, Vehicle],
    fractions: Sequence[float] = (0.0, 0.5, 1.0, 1.5),
    *,
    anticipate: bool = True,
) -> dict:
    """Each vehicle's margin that keeps the sphere, and the least distance at margins around it.

    Parameters
    ----------
    scenario : Scenario
        A single static obstacle (``r_sphere`` numeric or ``"optimal"``), in any plane.
    vehicles : mapping of str to Vehicle
        The vehicles by label, each flown in place of the scenario's.
    fractions : sequence of float, default (0, 0.5, 1, 1.5)
        The margins flown, as fractions (>= 0) of each vehicle's keep_sphere margin.
    anticipate : bool, default True
        Fly the anticipating law (``ReactiveGuidance(..., anticipate=True)``); False the
        thesis's.

    Returns
    -------
    dict of str to KeepingFlights
        By label (what :func:`~ccm_opt.plots.dynamics_figures.plot_sphere_keeping` draws).

    Raises
    ------
    InvalidParameterError
        Naming ``scenario`` for something that is not a scenario, and every check of
        :func:`~ccm_opt.sim.keeping.keep_sphere`.

    Notes
    -----
    With ``d(m)`` the least distance kept when the law plans on ``r_sphere + m``,
    ``d(m) ~ d(0) + m``, so the margin that keeps the sphere is about the cut
    (:func:`~ccm_opt.sim.keeping.keep_sphere`, Notes). Every margin is flown at
    keep_sphere's output step.

    Examples
    --------
    >>> import dataclasses
    >>> from ccm_opt import FirstOrderLag, thesis
    >>> from ccm_opt.studies.lags import fly_sphere_keeping
    >>> s = thesis.scenario(1)
    >>> v = dataclasses.replace(s.vehicle, dynamics=FirstOrderLag(0.05))
    >>> case = fly_sphere_keeping(s, {"lag": v}, (0.0, 1.0))["lag"]
    >>> len(case.least_distances), case.kept.status
    (2, 'ok')
    """
    check_instance("scenario", scenario, Scenario, "a Scenario")
    s = resolve_radius(scenario)
    r = float(s.r_sphere)
    cases = {}
    for label, vehicle in vehicles.items():
        sv = s.replace(vehicle=vehicle)
        kept = keep_sphere(sv, anticipate=anticipate)
        dt = float(np.median(np.diff(kept.trajectory.t)))  # keep_sphere's output step

        def fly(margin, sv=sv, dt=dt):
            law = ReactiveGuidance(sv, anticipate=anticipate, margin=margin)
            return simulate(sv, guidance=law, dt=dt)

        plain = kept.trajectory if kept.margin == 0.0 else fly(0.0)
        cut = r - flown_min_distance(plain)
        if kept.margin > 0:
            flown = [
                (f * kept.margin, plain if f * kept.margin == 0.0 else fly(f * kept.margin))
                for f in fractions
            ]
        else:
            flown = [(0.0, plain)]
        grid = tuple((m, flown_min_distance(t)) for m, t in flown)
        cases[label] = KeepingFlights(kept, plain, cut, grid)
    return cases
