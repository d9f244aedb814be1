"""Figures of the thesis's maneuver flown by vehicles that lag (Sec. 7.1).

:func:`plot_lag_study` draws a :func:`~ccm_opt.studies.lags.lag_study` table: the clearance
a first-order lag costs, against ``tau V / R_sphere``, beside its first-order prediction
``V tau sin(chi1)`` (:data:`~ccm_opt.models.lag.lag_clearance_loss`), and what is left with
the anticipating law (or the time lost). :func:`plot_lagged_replay` draws the flights
themselves: the ideal point mass and each vehicle model, with the plain and the anticipating
law, in the plane of the maneuver and as clearance over time. :func:`plot_sphere_keeping` draws
:func:`~ccm_opt.sim.keeping.keep_sphere`: the least distance flown against the planning margin,
and the flights with and without it. :func:`plot_flown_direction` draws
:func:`~ccm_opt.studies.flown_plane.flown_direction`: the flown measure and clearance against the
avoidance plane's angle, for the vehicle and for the ideal point mass.

Coordinates are those of :func:`~ccm_opt.plots.style.track` (along-track and cross-track from
the start); lengths in m, times in s. matplotlib is imported when a figure is drawn.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from .._validation import check_instance, check_output_path
from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..sim.keeping import flown_min_distance
from ..sim.obstacles import is_moving
from ..sim.scenario import Scenario
from ..sim.vehicles import Vehicle, VehicleDynamics
from ..studies.flown_plane import FlownDirectionCurves, flown_direction_curves
from ..studies.lags import (
    KeepingFlights,
    LaggedReplays,
    fly_lagged_replays,
    fly_sphere_keeping,
)
from .style import family_colors, figure, frame_maneuvers, track, track_circle, track_labels

__all__ = [
    "model_label",
    "plot_flown_direction",
    "plot_lag_study",
    "plot_lagged_replay",
    "plot_sphere_keeping",
]

_IMAGE_SUFFIXES = (".png", ".pdf", ".svg")
_STUDY_COLUMNS = ("scenario", "tau_v_over_r", "clearance_loss", "relative_loss", "predicted_loss")


def _output(path):
    return None if path is None else check_output_path("path", path, _IMAGE_SUFFIXES)


def _numbers(table, column) -> np.ndarray:
    try:
        values = table[column].to_numpy(dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError("table", column, "must hold numbers") from None
    return values


def _r_sphere(rows) -> float:
    """The scenario's avoidance radius: its ``r_sphere`` column, else ``loss / relative``."""
    if "r_sphere" in rows:
        return float(rows["r_sphere"].iloc[0])
    loss = rows["clearance_loss"].to_numpy(dtype=float)
    rel = rows["relative_loss"].to_numpy(dtype=float)
    ok = np.isfinite(loss) & np.isfinite(rel) & (rel != 0)
    if not ok.any():
        raise InvalidParameterError(
            "table",
            str(rows["scenario"].iloc[0]),
            "needs an r_sphere column, or a non-zero relative_loss to recover it",
        )
    return float(np.median(loss[ok] / rel[ok]))


def plot_lag_study(table, path=None):
    """The clearance a lagging vehicle loses, against ``tau V / R_sphere``, and its prediction.

    Parameters
    ----------
    table : pandas.DataFrame
        A :func:`~ccm_opt.studies.lags.lag_study` table: the columns ``scenario``,
        ``tau_v_over_r``, ``clearance_loss`` [m], ``relative_loss`` and ``predicted_loss``
        [m]; then either ``anticipated_loss`` (the clearance lost with
        ``ReactiveGuidance(..., anticipate=True)`` [m]) or ``time_lost`` [s]. An ``r_sphere``
        column [m] is used if present; otherwise each scenario's radius is
        ``clearance_loss / relative_loss``.
    path : str or Path, optional
        Image file (.png, .pdf or .svg) to save the figure to.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels, a color per scenario. Left: ``relative_loss`` of the replays (markers,
        gid ``"replay"``) and the first-order prediction ``predicted_loss / R_sphere``
        (lines, gid ``"prediction"``). Right, with ``anticipated_loss``: the anticipating
        law's ``anticipated_loss / R_sphere`` (gid ``"anticipated"``) beside the plain law's
        (faint, gid ``"replay"``), on log axes when every value is positive (the slopes are
        the orders in ``tau``); without it: ``time_lost`` (gid ``"time_lost"``).

    Raises
    ------
    InvalidParameterError
        Naming ``table``: not a DataFrame, no rows, a missing column, values that are not
        numbers, or a radius that cannot be recovered. Naming ``path``: a file that cannot be
        written or of another format (before any drawing).

    Notes
    -----
    To first order in ``tau`` a first-order lag delays the maneuver by ``V tau`` and the flown
    path comes ``V tau sin(chi1)`` inside the sphere (``chi1`` the turn of region 1, Eqs.
    4.17-4.18, with R2 of Eq. 4.8), so relative to the sphere the loss is
    ``(tau V / R_sphere) sin(chi1)``: on the left, a straight line through the origin of
    slope ``sin(chi1)`` per scenario, which the replays follow until the second-order terms
    show. The anticipating law removes the first-order term, so on log axes its losses rise
    with slope 2 where the plain law's rise with slope 1.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from ccm_opt import thesis
    >>> from ccm_opt.plots.dynamics_figures import plot_lag_study
    >>> from ccm_opt.studies.lags import lag_study
    >>> fig = plot_lag_study(lag_study(thesis.scenario(1), [0.01, 0.02]))
    >>> [ax.get_ylabel() for ax in fig.axes]  # the anticipating law's loss on the right
    ['clearance lost / r_sphere [-]', 'clearance lost / r_sphere [-]']
    """
    if not isinstance(table, pd.DataFrame):
        raise InvalidParameterError("table", type(table).__name__, "must be a pandas.DataFrame")
    anticipated = "anticipated_loss" in table.columns
    need = [*_STUDY_COLUMNS, "anticipated_loss" if anticipated else "time_lost"]
    missing = [c for c in need if c not in table.columns]
    if missing:
        raise InvalidParameterError("table", list(table.columns), f"needs the columns {missing}")
    if table.empty:
        raise InvalidParameterError("table", "empty", "needs at least one row")
    for column in need[1:]:
        _numbers(table, column)
    x_all = _numbers(table, "tau_v_over_r")
    if not (np.isfinite(x_all) & (x_all > 0)).all():
        raise InvalidParameterError("table", "tau_v_over_r", "must be positive and finite")
    names = list(dict.fromkeys(table["scenario"]))
    radii = {name: _r_sphere(table[table["scenario"] == name]) for name in names}
    out = _output(path)

    fig = figure((12, 4.8))
    ax_loss, ax_right = fig.subplots(1, 2)
    right_values = []
    for name, color in zip(names, family_colors(len(names)), strict=True):
        rows = table[table["scenario"] == name].sort_values("tau_v_over_r", kind="stable")
        x = rows["tau_v_over_r"].to_numpy(dtype=float)
        rel = rows["relative_loss"].to_numpy(dtype=float)
        predicted = rows["predicted_loss"].to_numpy(dtype=float) / radii[name]
        ax_loss.plot(x, rel, "o", color=color, ms=5, gid="replay", label=f"{name}: replays")
        ax_loss.plot(
            x,
            predicted,
            "-",
            color=color,
            lw=1.2,
            gid="prediction",
            label=f"{name}: V tau sin(chi1) / r_sphere",
        )
        if anticipated:
            ahead = rows["anticipated_loss"].to_numpy(dtype=float) / radii[name]
            ax_right.plot(
                x,
                rel,
                "o",
                color=color,
                ms=4,
                alpha=0.35,
                gid="replay",
                label=f"{name}: the law as it is",
            )
            ax_right.plot(
                x,
                ahead,
                "s-",
                color=color,
                ms=5,
                lw=1,
                gid="anticipated",
                label=f"{name}: anticipate=True",
            )
            right_values.extend([*rel, *ahead])
        else:
            lost = rows["time_lost"].to_numpy(dtype=float)
            ax_right.plot(x, lost, "o-", color=color, ms=5, lw=1, gid="time_lost", label=str(name))
    ax_loss.axhline(0.0, color="k", lw=0.6)
    ax_loss.set(
        xlabel="tau V / r_sphere [-]",
        ylabel="clearance lost / r_sphere [-]",
        title="clearance lost to a first-order lag",
    )
    if anticipated:
        values = np.asarray(right_values, dtype=float)
        values = values[np.isfinite(values)]
        if values.size and (values > 0).all():
            ax_right.set_xscale("log")
            ax_right.set_yscale("log")
        ax_right.set(
            xlabel="tau V / r_sphere [-]",
            ylabel="clearance lost / r_sphere [-]",
            title="anticipating the lag: what is left",
        )
    else:
        ax_right.set(
            xlabel="tau V / r_sphere [-]",
            ylabel="time lost to the lag [s]",
            title="time lost against the ideal point mass",
        )
    for ax in (ax_loss, ax_right):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if out is not None:
        fig.savefig(out, dpi=120)
    return fig


def model_label(model) -> str:
    """A short name of a vehicle model: its class and the fields set away from their defaults.

    Parameters
    ----------
    model : VehicleDynamics
        A dataclass model (:mod:`~ccm_opt.sim.dynamic_models`) or any object.

    Returns
    -------
    str
        ``"FirstOrderLag(tau=0.05)"``; the class name alone for a model with every field at
        its default, and ``str(model)`` for an object that is not a dataclass.

    Examples
    --------
    >>> from ccm_opt import CoordinatedTurn
    >>> from ccm_opt.plots.dynamics_figures import model_label
    >>> model_label(CoordinatedTurn(roll_rate_max=1.0, load_factor_max=3.0))
    'CoordinatedTurn(roll_rate_max=1, load_factor_max=3)'
    """
    if not dataclasses.is_dataclass(model):
        return str(model)
    parts = []
    for f in dataclasses.fields(model):
        value = getattr(model, f.name)
        if f.default is dataclasses.MISSING or value != f.default:
            parts.append(
                f"{f.name}={value:g}" if isinstance(value, float) else f"{f.name}={value!r}"
            )
    name = type(model).__name__
    return f"{name}({', '.join(parts)})" if parts else name


def _models(models) -> dict:
    if isinstance(models, Mapping):
        pairs = [(str(k), m) for k, m in models.items()]
    elif isinstance(models, VehicleDynamics):
        pairs = [(model_label(models), models)]
    elif isinstance(models, list | tuple):
        pairs = [(model_label(m), m) for m in models]
    else:
        raise InvalidParameterError(
            "models", models, "must be a vehicle model, a sequence or a mapping of them"
        )
    if not pairs:
        raise InvalidParameterError("models", models, "needs at least one vehicle model")
    for label, m in pairs:
        if not isinstance(m, VehicleDynamics) or m.command_size != 3:
            raise InvalidParameterError(
                "models", label, "must be a VehicleDynamics taking an acceleration (3)"
            )
    return dict(pairs)


def _least_clearance(traj) -> str:
    """The flight's least clearance to the centimetre, without a signed zero."""
    return f"{round(traj.metrics().clearance, 2) + 0.0:+.2f}"


def _planar_single(scenario) -> None:
    check_instance("scenario", scenario, Scenario, "a Scenario")
    if scenario.plane != "horizontal":
        raise InvalidParameterError("scenario", scenario.plane, "must fly the horizontal plane")
    if scenario.obstacle is None or is_moving(scenario.obstacle):
        raise InvalidParameterError("scenario", scenario.name, "needs one static obstacle")


def plot_lagged_replay(scenario=None, models=None, path=None, *, replays=None):
    """The reactive maneuver flown by the ideal point mass and by vehicles that lag.

    The figure draws the flights it is given (``replays``); given a scenario and models
    instead, it has :func:`~ccm_opt.studies.lags.fly_lagged_replays` fly them (the plot
    itself runs no replay).

    Parameters
    ----------
    scenario : Scenario, optional
        A horizontal-plane encounter with one static obstacle (``r_sphere`` numeric or
        ``"optimal"``); not with ``replays``.
    models : VehicleDynamics, sequence or mapping of str to VehicleDynamics, optional
        The vehicle models (:mod:`~ccm_opt.sim.dynamic_models`), each flown with
        ``ReactiveGuidance(scenario, dynamics=model)`` and with ``anticipate=True``; a mapping
        gives their labels (default :func:`model_label`). With ``scenario``.
    path : str or Path, optional
        Image file (.png, .pdf or .svg) to save the figure to.
    replays : LaggedReplays, optional
        The flights to draw, as :func:`~ccm_opt.studies.lags.fly_lagged_replays` returns
        them; default: flown by it for ``scenario`` and ``models``.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels. Left, the plan view in the plane of the maneuver: the ideal replay
        (black, gid ``"ideal"``), each model's with the law as it is (solid, gid ``"plain"``)
        and anticipating (dashed, gid ``"anticipated"``), a color per model, and the
        avoidance circle (gid ``"avoidance"``). Right, the clearance ``|p - c| - R_sphere``
        of the same flights against time, near the maneuver, with the zero line.

    Raises
    ------
    InvalidParameterError
        Naming ``scenario`` for something that is not a horizontal-plane scenario with one
        static obstacle; naming ``models`` for no model or one that does not take an
        acceleration; naming ``path`` for a file that cannot be written (before any replay);
        naming ``replays`` for something that is not a LaggedReplays, or given with a
        scenario or models.

    Notes
    -----
    The law switches on the flown state (Sec. 4.2), so a lag shows as a path that starts each
    region late: to first order in the lag it is the commanded one delayed by ``V lead``
    along the line, and comes ``V lead sin(chi1)`` inside the sphere
    (:data:`~ccm_opt.models.lag.lag_clearance_loss`, Eqs. 4.17-4.18). The anticipating law
    plans from where the vehicle will be a ``lead`` after detection and ends each region a
    lead early. The plan view shows the shape; centimetres of clearance show on the right.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from ccm_opt import FirstOrderLag, thesis
    >>> from ccm_opt.plots.dynamics_figures import plot_lagged_replay
    >>> fig = plot_lagged_replay(thesis.scenario(1), [FirstOrderLag(0.1)])
    >>> sorted({ln.get_gid() for ln in fig.axes[0].get_lines()} - {None})
    ['anticipated', 'avoidance', 'ideal', 'plain']
    """
    if replays is None:
        _planar_single(scenario)
        chosen = _models(models)
        out = _output(path)
        replays = fly_lagged_replays(scenario, chosen)
    else:
        check_instance("replays", replays, LaggedReplays, "a LaggedReplays (fly_lagged_replays)")
        if scenario is not None or models is not None:
            raise InvalidParameterError(
                "replays", "LaggedReplays", "is drawn as flown: give no scenario or models"
            )
        _planar_single(replays.scenario)
        out = _output(path)
    s, ideal, flights = replays.scenario, replays.ideal, replays.flights

    fig = figure((13, 5))
    ax_p, ax_c = fig.subplots(1, 2, width_ratios=[1.3, 1])
    r = float(s.r_sphere)
    track_circle(
        ax_p,
        s,
        s.obstacle.center,
        r,
        color="0.35",
        lw=1,
        ls=":",
        gid="avoidance",
        label=f"avoidance circle, r_sphere {r:g} m",
    )
    if s.obstacle.radius > 0:
        track_circle(ax_p, s, s.obstacle.center, s.obstacle.radius, color="k", lw=1)
    ax_p.plot(*track(s, ideal.position), color="k", lw=1.6, gid="ideal", label="ideal point mass")
    ax_c.plot(
        ideal.t,
        ideal.obstacle_distance - r,
        color="k",
        lw=1.6,
        gid="ideal",
        label=f"ideal point mass (min {_least_clearance(ideal)} m)",
    )
    trajs = [ideal]
    for (label, (plain, ahead)), color in zip(
        flights.items(), family_colors(len(flights)), strict=True
    ):
        for traj, ls, gid, what in (
            (plain, "-", "plain", ""),
            (ahead, "--", "anticipated", ", anticipating"),
        ):
            ax_p.plot(
                *track(s, traj.position),
                color=color,
                lw=1.3,
                ls=ls,
                gid=gid,
                label=f"{label}{what}",
            )
            ax_c.plot(
                traj.t,
                traj.obstacle_distance - r,
                color=color,
                lw=1.3,
                ls=ls,
                gid=gid,
                label=f"{label}{what} (min {_least_clearance(traj)} m)",
            )
            trajs.append(traj)
    along, cross = track_labels(s)
    ax_p.set(
        xlabel=along,
        ylabel=cross,
        title=f"{s.name or 'scenario'}: the reactive law on lagging vehicles",
    )
    frame_maneuvers(ax_p, s, trajs)
    ax_p.legend(fontsize=8, loc="best")

    inside = np.concatenate([t.t[(t.region >= 1) & (t.region <= 3)] for t in trajs])
    if inside.size:
        lo, hi = float(inside.min()), float(inside.max())
        pad = 0.15 * (hi - lo)
        ax_c.set_xlim(lo - pad, hi + pad)
        window = [t.obstacle_distance[(t.t >= lo - pad) & (t.t <= hi + pad)] - r for t in trajs]
        least = min(float(w.min()) for w in window if w.size)
        top = max(float(w.max()) for w in window if w.size)
        upper = min(top, max(4.0 * abs(least), 0.1 * r))
        span = upper - least
        ax_c.set_ylim(least - 0.1 * span, upper + 0.05 * span)
    ax_c.axhline(0.0, color="k", lw=0.6)
    ax_c.set(
        xlabel="time [s]",
        ylabel="clearance |p - c| - r_sphere [m]",
        title="clearance near the maneuver",
    )
    ax_c.grid(alpha=0.3)
    ax_c.legend(fontsize=7, loc="upper center")
    if out is not None:
        fig.savefig(out, dpi=120)
    return fig


_MARGIN_FRACTIONS = (0.0, 0.5, 1.0, 1.5)


def _vehicles(scenario, models) -> dict:
    """Label -> the vehicle flown: the scenario's with each model, or a Vehicle as given."""
    if isinstance(models, Mapping):
        pairs = [(str(k), m) for k, m in models.items()]
    elif isinstance(models, VehicleDynamics | Vehicle):
        pairs = [(None, models)]
    elif isinstance(models, list | tuple):
        pairs = [(None, m) for m in models]
    else:
        raise InvalidParameterError(
            "models", models, "must be a vehicle model or a Vehicle, a sequence or a mapping"
        )
    if not pairs:
        raise InvalidParameterError("models", models, "needs at least one vehicle model")
    chosen = {}
    for label, m in pairs:
        if isinstance(m, Vehicle):
            vehicle = m
        elif isinstance(m, VehicleDynamics):
            vehicle = dataclasses.replace(scenario.vehicle, dynamics=m)
        else:
            raise InvalidParameterError(
                "models", label or m, "must be a VehicleDynamics or a Vehicle"
            )
        if vehicle.dynamics.command_size != 3:
            raise InvalidParameterError(
                "models", label or vehicle.dynamics, "must take an acceleration (3)"
            )
        if label is None:
            label = model_label(vehicle.dynamics)
            if isinstance(m, Vehicle) and math.isfinite(vehicle.a_max):
                label += f", a_max {vehicle.a_max / G0:.3g} g"
        chosen[label] = vehicle
    return chosen


def _fractions(margins) -> np.ndarray:
    try:
        values = np.asarray(margins, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError("margins", margins, "must be numbers") from None
    if values.ndim != 1 or values.size == 0 or not (np.isfinite(values) & (values >= 0)).all():
        raise InvalidParameterError(
            "margins", margins, "must be a non-empty sequence of finite numbers >= 0"
        )
    return np.unique(values)


def plot_sphere_keeping(
    scenario, models=None, margins=_MARGIN_FRACTIONS, *, anticipate=True, path=None, flights=None
):
    """The planning margin that keeps the sphere, for each vehicle, and the flights with it.

    The figure draws the flights it is given (``flights``); given models instead, it has
    :func:`~ccm_opt.studies.lags.fly_sphere_keeping` fly them (the plot itself runs no
    replay and no shooting).

    Parameters
    ----------
    scenario : Scenario
        A single static obstacle (``r_sphere`` numeric or ``"optimal"``), in any plane.
    models : VehicleDynamics or Vehicle, sequence or mapping of str to them, optional
        The vehicles: a model is flown on the scenario's vehicle (its ``a_max``), a
        :class:`~ccm_opt.sim.vehicles.Vehicle` as it is (a model with its own ``a_max``); a
        mapping gives their labels (default :func:`model_label`). Not with ``flights``.
    margins : sequence of float, default (0, 0.5, 1, 1.5)
        The margins flown on the left, as fractions of each vehicle's
        :func:`~ccm_opt.sim.keeping.keep_sphere` margin (>= 0).
    anticipate : bool, default True
        Fly the anticipating law (``ReactiveGuidance(..., anticipate=True)``), as
        :func:`~ccm_opt.sim.keeping.keep_sphere` does by default; False the thesis's.
    path : str or Path, optional
        Image file (.png, .pdf or .svg) to save the figure to.
    flights : dict of str to KeepingFlights, optional
        The flights to draw, by label, as :func:`~ccm_opt.studies.lags.fly_sphere_keeping`
        returns them for ``scenario``; default: flown by it for ``models``, ``margins`` and
        ``anticipate``.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels, a color per vehicle, in units of each vehicle's ``cut``, the depth
        ``r_sphere - d(0)`` the law flies into the sphere without a margin
        (:func:`~ccm_opt.sim.keeping.flown_min_distance`). Left: ``(d(m) - r_sphere) / cut``
        against ``m / cut`` for the margins flown (gid ``"least_distance"``), the line
        ``d'(m) = 1`` through ``(0, -1)`` (gid ``"unit_slope"``) and keep_sphere's answer
        (gid ``"answer"``: a star where the sphere is kept, a cross where it cannot be). Right:
        ``(|p - c| - r_sphere) / cut`` near the closest approach, without the margin
        (dashed, gid ``"no_margin"``) and with keep_sphere's (solid, gid ``"margin"``). A
        vehicle that keeps the sphere as planned (keep_sphere's margin 0, status ``"ok"``)
        is named in the legend only (gid ``"kept_as_planned"``).

    Raises
    ------
    InvalidParameterError
        Naming ``scenario`` for something that is not a scenario with one static obstacle;
        ``models`` for no model, or one that is not a vehicle model taking an acceleration;
        ``margins`` for an empty sequence or one with a negative or non-finite fraction;
        ``path`` for a file that cannot be written (all before any replay); ``flights`` for
        an empty mapping, one not of KeepingFlights, or given with models; and every check
        of :func:`~ccm_opt.sim.keeping.keep_sphere`.

    Notes
    -----
    With ``d(m)`` the least distance kept when the law plans on ``r_sphere + m``, widening
    the plan moves the maneuver outwards by about as much: ``d(m) ~ d(0) + m``, so the
    margin that keeps the sphere is about the cut, ``m* ~ r_sphere - d(0)``
    (:func:`~ccm_opt.sim.keeping.keep_sphere`, Notes). In units of the cut every vehicle
    for which that holds lies on the line ``y = x - 1`` on the left and crosses zero near
    ``x = 1``; a vehicle the margin cannot help (a roll too slow for Table 1's 5.87 g within
    0.87 s, a plan beyond ``a_max``) stays near ``y = -1``.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from ccm_opt import FirstOrderLag, thesis
    >>> from ccm_opt.plots.dynamics_figures import plot_sphere_keeping
    >>> fig = plot_sphere_keeping(thesis.scenario(1), [FirstOrderLag(0.05)])
    >>> (answer,) = [ln for ln in fig.axes[0].get_lines() if ln.get_gid() == "answer"]
    >>> x, y = float(answer.get_xdata()[0]), float(answer.get_ydata()[0])
    >>> round(x, 2), abs(y) < 1e-6  # the margin is the cut, and the sphere is kept
    (1.0, True)
    """
    check_instance("scenario", scenario, Scenario, "a Scenario")
    if scenario.obstacle is None or is_moving(scenario.obstacle):
        raise InvalidParameterError("scenario", scenario.name, "needs one static obstacle")
    if flights is None:
        vehicles = _vehicles(scenario, models)
        fractions = _fractions(margins)
        out = _output(path)
        flights = fly_sphere_keeping(scenario, vehicles, fractions, anticipate=anticipate)
    else:
        if models is not None:
            raise InvalidParameterError(
                "flights", "KeepingFlights", "are drawn as flown: give no models"
            )
        if not isinstance(flights, Mapping) or not flights:
            raise InvalidParameterError("flights", flights, "must be a non-empty mapping")
        for label, case in flights.items():
            check_instance(f"flights[{label!r}]", case, KeepingFlights, "a KeepingFlights")
        out = _output(path)
    s = scenario
    r = float(next(iter(flights.values())).kept.r_sphere)
    cases = {
        label: (case.kept, case.plain, case.cut, case.least_distances)
        for label, case in flights.items()
    }

    fig = figure((13, 5))
    ax_d, ax_t = fig.subplots(1, 2)
    x_top, lows = 1.0, [-1.0]
    for (label, (kept, plain, cut, grid)), color in zip(
        cases.items(), family_colors(len(cases)), strict=True
    ):
        if kept.kept and kept.margin == 0.0:  # nothing to close: no cut to scale by
            ax_d.plot(
                [],
                [],
                " ",
                gid="kept_as_planned",
                label=f"{label}: kept as planned (least distance "
                f"{flown_min_distance(plain):.6g} m)",
            )
            continue
        m, d = (np.array(v) for v in zip(*grid, strict=True))
        ax_d.plot(
            m / cut,
            (d - r) / cut,
            "o-",
            color=color,
            ms=4,
            lw=1.2,
            gid="least_distance",
            label=f"{label}: cut {cut:.3g} m, margin {kept.margin:.3g} m "
            f"({kept.status}, {kept.iterations} replays)",
        )
        ok = kept.status == "ok"
        ax_d.plot(
            [kept.margin / cut],
            [(kept.min_distance - r) / cut],
            "*" if ok else "X",
            color=color,
            ms=13 if ok else 10,
            mec="k",
            mew=0.6,
            ls="none",
            gid="answer",
        )
        x_top = max(x_top, float(np.max(m / cut)))
        t0 = float(plain.t[np.argmin(plain.obstacle_distance)])
        window = 0.5 * r / s.speed
        for traj, ls, gid, what in (
            (plain, "--", "no_margin", "no margin"),
            (kept.trajectory, "-", "margin", f"margin {kept.margin:.3g} m"),
        ):
            near = np.abs(traj.t - t0) <= window
            y = (traj.obstacle_distance[near] - r) / cut
            ax_t.plot(
                traj.t[near] - t0, y, color=color, ls=ls, lw=1.3, gid=gid, label=f"{label}, {what}"
            )
            if y.size:
                lows.append(float(y.min()))
    ax_d.plot(
        [0.0, x_top],
        [-1.0, x_top - 1.0],
        color="0.5",
        lw=1,
        ls=":",
        gid="unit_slope",
        label="d'(m) = 1: the margin equals the cut",
    )
    law = "anticipating law" if anticipate else "thesis's law"
    for ax in (ax_d, ax_t):
        ax.axhline(0.0, color="k", lw=0.6)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    ax_d.set(
        xlabel="planning margin / cut [-]",
        ylabel="(least distance - r_sphere) / cut [-]",
        title=f"{s.name or 'scenario'}: the margin by shooting ({law})",
    )
    ax_t.set_ylim(min(lows) - 0.15, 1.0)
    ax_t.set(
        xlabel="time from the closest approach without margin [s]",
        ylabel="(|p - c| - r_sphere) / cut [-]",
        title="near the closest approach: without and with the margin",
    )
    if out is not None:
        fig.savefig(out, dpi=120)
    return fig


_MEASURE_UNITS = {
    "lateral_energy": "m^2/s^3",
    "potential_energy": "J/kg",
    "kinetic_energy_lost": "J/kg",
    "duration": "s",
}


def plot_flown_direction(
    scenario=None,
    measure=None,
    *,
    result=None,
    angles=36,
    path=None,
    curves=None,
    **simulate_kw,
):
    """The flown measure against the avoidance plane's angle, for the vehicle and the ideal.

    The figure draws the curves it is given (``curves``); given a scenario instead, it has
    :func:`~ccm_opt.studies.flown_plane.flown_direction_curves` fly them (the plot itself
    runs no replay and no optimization).

    Parameters
    ----------
    scenario : Scenario, optional
        A 3D single-obstacle encounter (``plane="3d"``, a static obstacle), whose
        ``vehicle.dynamics`` is flown, as in
        :func:`~ccm_opt.studies.flown_plane.flown_direction`; not with ``curves``.
    measure : str, optional
        A key of :data:`~ccm_opt.studies.flown_plane.FLOWN_MEASURES`; default the
        ``result``'s, else ``"lateral_energy"``.
    result : FlownDirection, optional
        :func:`~ccm_opt.studies.flown_plane.flown_direction` of this scenario and measure, if
        computed already (it is computed otherwise).
    angles : int, default 36
        Planes flown for the curves (at least 4): over the half circle of directions that
        turn away from an obstacle off the path, over the whole circle for one on it.
    path : str or Path, optional
        Image file (.png, .pdf or .svg) to save the figure to.
    curves : FlownDirectionCurves, optional
        What to draw, as :func:`~ccm_opt.studies.flown_plane.flown_direction_curves`
        returns it; default: flown by it for ``scenario``, ``measure``, ``result``,
        ``angles`` and ``simulate_kw``.
    **simulate_kw
        Passed to :func:`~ccm_opt.sim.replay.simulate` for every replay (and to
        flown_direction); ``abstol`` and ``reltol`` default to 1e-12, as there.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels against the plane angle flown ``theta`` [deg] (0 up, 90 right). Top: the
        measure flown on the vehicle (gid ``"vehicle"``) and on the ideal point mass (dashed,
        gid ``"ideal"``), NaN where a replay failed; the flown optimum (gid
        ``"flown_optimum"``), the ideal optimum of
        :func:`~ccm_opt.optimize.direction.optimal_direction` flown on the vehicle (gid
        ``"ideal_optimum"``) and on the point mass (gid ``"ideal_optimum_point_mass"``), and
        the fixed choices up, right, down, left and away flown on the vehicle (gid
        ``"choices"``, each named; choices that fly the same maneuver share a name,
        ``"up = down"``). Bottom: the clearance to the avoidance sphere of the same
        replays (negative inside it), with the flown optimum's.

    Raises
    ------
    InvalidParameterError
        Naming ``scenario`` (not a scenario, or not a 3D one with one static obstacle),
        ``measure``, ``result`` (not a FlownDirection, or of another measure), ``angles``
        (below 4), ``guidance`` or ``form`` (the law is the geometric one of each plane) or
        ``path``, before any replay; ``curves`` for something that is not a
        FlownDirectionCurves, or given with anything else to fly; and every check of
        flown_direction.

    Notes
    -----
    Off the path the replay turns to the obstacle's far side: ``theta`` and ``theta + pi``
    fly the same maneuver, and the planes flown are those within 90 deg of turning straight
    away from the obstacle's offset ``q`` (``theta_away = atan2(-q . right, -q . up)``).
    Each point is drawn at the angle the replay flew (its plan's avoidance direction), so a
    fixed choice such as ``"up"`` sits where its far side is. On the ideal point mass the
    replay flies the geometry of Eq. 4.8 and the dashed curve is the ideal measure; on a
    vehicle with gravity the same turn-rate command ``a = omega x v`` flies an arc of
    radius ``V / |omega|``, tighter where a climb slows the vehicle, which the clearance
    panel shows.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from ccm_opt import Obstacle, Scenario
    >>> from ccm_opt.plots.dynamics_figures import plot_flown_direction
    >>> s = Scenario([0, 0, 0], [30, 0, 0], Obstacle([300, 12, -6]), 50.0, 150.0, plane="3d")
    >>> fig = plot_flown_direction(s, angles=8)
    >>> sorted({ln.get_gid() for ln in fig.axes[0].get_lines()} - {None})
    ['choices', 'flown_optimum', 'ideal', 'ideal_optimum', 'ideal_optimum_point_mass', 'vehicle']
    """
    if curves is None:
        out = _output(path)
        curves = flown_direction_curves(
            scenario, measure, result=result, angles=angles, **simulate_kw
        )
    else:
        check_instance("curves", curves, FlownDirectionCurves, "a FlownDirectionCurves")
        if scenario is not None or measure is not None or result is not None or simulate_kw:
            raise InvalidParameterError(
                "curves", "FlownDirectionCurves", "is drawn as flown: give nothing to fly"
            )
        out = _output(path)
    s, result, middle = curves.scenario, curves.result, curves.middle
    measure = result.measure

    fig = figure((10, 8))
    ax_f, ax_c = fig.subplots(2, 1, sharex=True)
    vehicle = model_label(s.vehicle.dynamics)
    for (x, f, c), gid, style, label in (
        (curves.vehicle, "vehicle", {"color": "C0", "lw": 1.6}, vehicle),
        (curves.ideal, "ideal", {"color": "k", "lw": 1.2, "ls": "--"}, "ideal point mass"),
    ):
        ax_f.plot(x, f, gid=gid, label=label, **style)
        ax_c.plot(x, c, gid=gid, label=label, **style)

    x_best = math.degrees(middle + math.remainder(result.angle - middle, 2 * math.pi))
    ax_f.plot(
        [x_best],
        [result.value],
        "*",
        color="C3",
        ms=15,
        mec="k",
        mew=0.6,
        gid="flown_optimum",
        label=f"flown optimum {x_best:.1f} deg: {result.value:.4g} ({result.flown_status})",
    )
    ax_c.plot(
        [x_best],
        [result.clearance],
        "*",
        color="C3",
        ms=15,
        mec="k",
        mew=0.6,
        gid="flown_optimum",
        label=f"flown optimum: {result.clearance:.3g} m",
    )
    x_ideal, c_ideal = curves.ideal_optimum
    ax_f.plot(
        [x_ideal],
        [result.choices["ideal"]],
        "D",
        color="C2",
        ms=8,
        mec="k",
        mew=0.6,
        gid="ideal_optimum",
        label=f"ideal optimum ({result.ideal.measure}) flown on the vehicle: "
        f"{result.choices['ideal']:.4g}",
    )
    x_pm, f_pm = curves.point_mass_optimum
    ax_f.plot(
        [x_pm],
        [f_pm],
        "D",
        color="none",
        ms=8,
        mec="C2",
        mew=1.4,
        gid="ideal_optimum_point_mass",
        label=f"ideal optimum on the point mass: {f_pm:.4g}",
    )
    ax_c.plot(
        [x_ideal],
        [c_ideal],
        "D",
        color="C2",
        ms=8,
        mec="k",
        mew=0.6,
        gid="ideal_optimum",
        label=f"ideal optimum: {c_ideal:.3g} m",
    )
    marks = curves.choices
    ax_f.plot(
        [m[1] for m in marks],
        [m[2] for m in marks],
        "o",
        color="C1",
        ms=6,
        mec="k",
        mew=0.5,
        ls="none",
        gid="choices",
        label="fixed choices flown on the vehicle",
    )
    named: list[list] = []  # choices flown as the same maneuver share one name
    for name, x, v in marks:
        same = [g for g in named if abs(g[1] - x) < 1e-6 and np.isclose(g[2], v, rtol=1e-9)]
        if same:
            same[0][0] += f" = {name}"
        else:
            named.append([name, x, v])
    for name, x, v in named:
        if math.isfinite(v):
            ax_f.annotate(name, (x, v), textcoords="offset points", xytext=(4, 6), fontsize=8)

    unit = _MEASURE_UNITS[measure]
    ax_f.set(
        ylabel=f"flown {measure.replace('_', ' ')} [{unit}]",
        title=f"{s.name or 'encounter'}: the avoidance plane on {vehicle}",
    )
    ax_c.axhline(0.0, color="k", lw=0.6)
    ax_c.set(
        xlabel="plane angle flown theta [deg] (0 up, 90 right)",
        ylabel="clearance to the sphere [m]",
    )
    for ax in (ax_f, ax_c):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    if out is not None:
        fig.savefig(out, dpi=120)
    return fig
