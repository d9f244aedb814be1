"""Figures of the thesis's maneuver flown by vehicles that lag (Sec. 7.1).

:func:`plot_lag_study` draws a :func:`~ccm_opt.studies.dynamics.lag_study` table: the clearance
a first-order lag costs, against ``tau V / R_sphere``, beside its first-order prediction
``V tau sin(chi1)`` (:data:`~ccm_opt.models.lag.lag_clearance_loss`), and what is left with
the anticipating law (or the time lost). :func:`plot_lagged_replay` draws the flights
themselves: the ideal point mass and each vehicle model, with the plain and the anticipating
law, in the plane of the maneuver and as clearance over time.

Coordinates are those of :func:`~ccm_opt.plots.style.track` (along-track and cross-track from
the start); lengths in m, times in s. matplotlib is imported when a figure is drawn.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np
import pandas as pd

from .._validation import check_output_path
from ..errors import InvalidParameterError
from ..sim.guidance.planar import ReactiveGuidance
from ..sim.obstacles import is_moving
from ..sim.replay import simulate
from ..sim.scenario import Scenario, resolve_radius
from ..sim.vehicles import PointMass, VehicleDynamics
from .style import family_colors, figure, frame_maneuvers, track, track_circle, track_labels

__all__ = ["model_label", "plot_lag_study", "plot_lagged_replay"]

_IMAGE_SUFFIXES = (".png", ".pdf", ".svg")
_STUDY_COLUMNS = ("scenario", "tau_v_over_r", "clearance_loss", "relative_loss",
                  "predicted_loss")  # fmt: skip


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
            "table", str(rows["scenario"].iloc[0]),
            "needs an r_sphere column, or a non-zero relative_loss to recover it",
        )  # fmt: skip
    return float(np.median(loss[ok] / rel[ok]))


def plot_lag_study(table, path=None):
    """The clearance a lagging vehicle loses, against ``tau V / R_sphere``, and its prediction.

    Parameters
    ----------
    table : pandas.DataFrame
        A :func:`~ccm_opt.studies.dynamics.lag_study` table: the columns ``scenario``,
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
    >>> from ccm_opt.plots.dynamics import plot_lag_study
    >>> from ccm_opt.studies.dynamics import lag_study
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
        ax_loss.plot(x, predicted, "-", color=color, lw=1.2, gid="prediction",
                     label=f"{name}: V tau sin(chi1) / r_sphere")  # fmt: skip
        if anticipated:
            ahead = rows["anticipated_loss"].to_numpy(dtype=float) / radii[name]
            ax_right.plot(x, rel, "o", color=color, ms=4, alpha=0.35, gid="replay",
                          label=f"{name}: the law as it is")  # fmt: skip
            ax_right.plot(x, ahead, "s-", color=color, ms=5, lw=1, gid="anticipated",
                          label=f"{name}: anticipate=True")  # fmt: skip
            right_values.extend([*rel, *ahead])
        else:
            lost = rows["time_lost"].to_numpy(dtype=float)
            ax_right.plot(x, lost, "o-", color=color, ms=5, lw=1, gid="time_lost",
                          label=str(name))  # fmt: skip
    ax_loss.axhline(0.0, color="k", lw=0.6)
    ax_loss.set(xlabel="tau V / r_sphere [-]", ylabel="clearance lost / r_sphere [-]",
                title="clearance lost to a first-order lag")  # fmt: skip
    if anticipated:
        values = np.asarray(right_values, dtype=float)
        values = values[np.isfinite(values)]
        if values.size and (values > 0).all():
            ax_right.set_xscale("log")
            ax_right.set_yscale("log")
        ax_right.set(xlabel="tau V / r_sphere [-]", ylabel="clearance lost / r_sphere [-]",
                     title="anticipating the lag: what is left")  # fmt: skip
    else:
        ax_right.set(xlabel="tau V / r_sphere [-]", ylabel="time lost to the lag [s]",
                     title="time lost against the ideal point mass")  # fmt: skip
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
        A dataclass model (:mod:`~ccm_opt.sim.dynamics`) or any object.

    Returns
    -------
    str
        ``"FirstOrderLag(tau=0.05)"``; the class name alone for a model with every field at
        its default, and ``str(model)`` for an object that is not a dataclass.

    Examples
    --------
    >>> from ccm_opt import CoordinatedTurn
    >>> from ccm_opt.plots.dynamics import model_label
    >>> model_label(CoordinatedTurn(roll_rate_max=1.0, load_factor_max=3.0))
    'CoordinatedTurn(roll_rate_max=1, load_factor_max=3)'
    """
    if not dataclasses.is_dataclass(model):
        return str(model)
    parts = []
    for f in dataclasses.fields(model):
        value = getattr(model, f.name)
        if f.default is dataclasses.MISSING or value != f.default:
            parts.append(f"{f.name}={value:g}" if isinstance(value, float) else
                         f"{f.name}={value!r}")  # fmt: skip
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


def plot_lagged_replay(scenario, models, path=None):
    """The reactive maneuver flown by the ideal point mass and by vehicles that lag.

    Parameters
    ----------
    scenario : Scenario
        A horizontal-plane encounter with one static obstacle (``r_sphere`` numeric or
        ``"optimal"``).
    models : VehicleDynamics, sequence or mapping of str to VehicleDynamics
        The vehicle models (:mod:`~ccm_opt.sim.dynamics`), each flown with
        ``ReactiveGuidance(scenario, dynamics=model)`` and with ``anticipate=True``; a mapping
        gives their labels (default :func:`model_label`).
    path : str or Path, optional
        Image file (.png, .pdf or .svg) to save the figure to.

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
        acceleration; naming ``path`` for a file that cannot be written (before any replay).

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
    >>> from ccm_opt.plots.dynamics import plot_lagged_replay
    >>> fig = plot_lagged_replay(thesis.scenario(1), [FirstOrderLag(0.1)])
    >>> sorted({ln.get_gid() for ln in fig.axes[0].get_lines()} - {None})
    ['anticipated', 'avoidance', 'ideal', 'plain']
    """
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError("scenario", scenario, "must be a Scenario")
    if scenario.plane != "horizontal":
        raise InvalidParameterError("scenario", scenario.plane, "must fly the horizontal plane")
    if scenario.obstacle is None or is_moving(scenario.obstacle):
        raise InvalidParameterError("scenario", scenario.name, "needs one static obstacle")
    chosen = _models(models)
    out = _output(path)
    s = resolve_radius(scenario)
    ideal = simulate(s, guidance=ReactiveGuidance(s, dynamics=PointMass()))
    flights = {
        label: (simulate(s, guidance=ReactiveGuidance(s, dynamics=m)),
                simulate(s, guidance=ReactiveGuidance(s, dynamics=m, anticipate=True)))
        for label, m in chosen.items()
    }  # fmt: skip

    fig = figure((13, 5))
    ax_p, ax_c = fig.subplots(1, 2, width_ratios=[1.3, 1])
    r = float(s.r_sphere)
    track_circle(ax_p, s, s.obstacle.center, r, color="0.35", lw=1, ls=":", gid="avoidance",
                 label=f"avoidance circle, r_sphere {r:g} m")  # fmt: skip
    if s.obstacle.radius > 0:
        track_circle(ax_p, s, s.obstacle.center, s.obstacle.radius, color="k", lw=1)
    ax_p.plot(*track(s, ideal.position), color="k", lw=1.6, gid="ideal",
              label="ideal point mass")  # fmt: skip
    ax_c.plot(ideal.t, ideal.obstacle_distance - r, color="k", lw=1.6, gid="ideal",
              label=f"ideal point mass (min {_least_clearance(ideal)} m)")  # fmt: skip
    trajs = [ideal]
    for (label, (plain, ahead)), color in zip(flights.items(), family_colors(len(flights)),
                                              strict=True):  # fmt: skip
        for traj, ls, gid, what in ((plain, "-", "plain", ""),
                                    (ahead, "--", "anticipated", ", anticipating")):  # fmt: skip
            ax_p.plot(*track(s, traj.position), color=color, lw=1.3, ls=ls, gid=gid,
                      label=f"{label}{what}")  # fmt: skip
            ax_c.plot(traj.t, traj.obstacle_distance - r, color=color, lw=1.3, ls=ls, gid=gid,
                      label=f"{label}{what} (min {_least_clearance(traj)} m)")  # fmt: skip
            trajs.append(traj)
    along, cross = track_labels(s)
    ax_p.set(xlabel=along, ylabel=cross,
             title=f"{s.name or 'scenario'}: the reactive law on lagging vehicles")  # fmt: skip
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
    ax_c.set(xlabel="time [s]", ylabel="clearance |p - c| - r_sphere [m]",
             title="clearance near the maneuver")  # fmt: skip
    ax_c.grid(alpha=0.3)
    ax_c.legend(fontsize=7, loc="upper center")
    if out is not None:
        fig.savefig(out, dpi=120)
    return fig
