"""What the vehicle's dynamics do to the thesis's maneuver: the lag study (Sec. 7.1).

:func:`lag_study` flies the reactive law unchanged on vehicles that lag
(:class:`~ccm_opt.sim.dynamic_models.FirstOrderLag`) and measures what they lose against the ideal
point mass: the clearance (against its first-order prediction,
:data:`~ccm_opt.models.lag.lag_clearance_loss`), the time and the energy.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .._validation import check_flag, check_instance, positive_array
from ..errors import InvalidParameterError
from ..models.lag import lag_clearance_loss
from ..sim.dynamic_models import FirstOrderLag
from ..sim.guidance.planar import ReactiveGuidance
from ..sim.obstacles import is_moving
from ..sim.replay import simulate
from ..sim.scenario import Scenario, resolve_radius

__all__ = ["LAG_COLUMNS", "lag_study"]

LAG_COLUMNS = (
    "r_sphere", "tau", "tau_v_over_r", "clearance_loss", "predicted_loss", "relative_loss",
    "anticipated_loss", "time_lost", "energy", "energy_ideal", "final_offset", "status",
)  # fmt: skip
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
            rows.append({
                "scenario": s.name or k, "r_sphere": s.r_sphere, "tau": float(tau),
                "tau_v_over_r": float(tau) * s.speed / s.r_sphere, "clearance_loss": loss,
                "predicted_loss": predicted, "relative_loss": loss / s.r_sphere,
                "anticipated_loss": ahead,
                "time_lost": m.time_lost - m0.time_lost if math.isfinite(m.time_lost)
                else math.nan,
                "energy": m.energy, "energy_ideal": m0.energy, "final_offset": m.final_offset,
                "status": traj.status,
            })  # fmt: skip
    table = pd.DataFrame(rows, columns=["scenario", *LAG_COLUMNS])
    return table.astype({"status": "category"}) if len(table) else table
