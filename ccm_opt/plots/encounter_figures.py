"""Figures of encounters with a moving obstacle: the flights beside the intruder's track, the
separation over time, and the detection range an encounter needs against closing speed.

Coordinates are those of :func:`~ccm_opt.plots.style.track` (along-track and cross-track in
the plane of the maneuver, from the start). A moving obstacle is drawn where it is at the
instant that matters: its sphere at each flight's closest approach, with a marker on its track
at the same instant, so that what is compared is the separation the vehicle kept from the
obstacle *where it was*. matplotlib is imported when a figure is drawn.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..errors import InvalidParameterError
from .style import family_colors, figure, track, track_circle, track_labels

__all__ = ["plot_detection_range", "plot_intruder_encounter", "separation"]


def separation(path) -> np.ndarray:
    """Distance from the vehicle to the obstacle's centre where it is at each sample [m].

    Parameters
    ----------
    path : FlightPath
        A replay or an optimal trajectory (``t``, ``position`` and ``scenario``).

    Returns
    -------
    ndarray (N,)
        ``|p(t_k) - c(t_k)|``, with ``c`` the obstacle's motion model.

    Examples
    --------
    >>> import ccm_opt
    >>> from ccm_opt.plots.encounter_figures import separation
    >>> traj = ccm_opt.simulate(ccm_opt.thesis.scenario(1))
    >>> round(float(separation(traj).min()), 6)
    50.0
    """
    return path.obstacle_distance


def plot_intruder_encounter(paths: Mapping, title: str | None = None):
    """Flights past a moving obstacle: paths and track (left), separation over time (right).

    Parameters
    ----------
    paths : mapping of str to FlightPath
        The flights to compare, by label, all of one scenario (e.g. the extended CCM, the
        collision-cone law and the optimal trajectory).
    title : str, optional
        Figure title (default: the scenario's name).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InvalidParameterError
        For no flights, or flights of different encounters.

    Examples
    --------
    >>> import ccm_opt
    >>> from ccm_opt.plots.encounter_figures import plot_intruder_encounter
    >>> s = ccm_opt.thesis.scenario(1)
    >>> len(plot_intruder_encounter({"CCM": ccm_opt.simulate(s)}).axes)
    2
    """
    if not paths:
        raise InvalidParameterError("paths", paths, "needs at least one flight")
    flights = list(paths.values())
    scenario = flights[0].scenario
    for label, p in paths.items():
        if p.scenario.obstacle != scenario.obstacle or p.scenario.start != scenario.start:
            raise InvalidParameterError("paths", label, "is a flight of another encounter")
    fig = figure((13, 5))
    ax_p, ax_d = fig.subplots(1, 2, width_ratios=[1.4, 1])
    colors = family_colors(len(paths))
    t_end = max(float(p.t[-1]) for p in flights)
    t = np.linspace(0.0, t_end, 400)
    ax_p.plot(
        *track(scenario, scenario.obstacle.position(t)),
        color="0.5",
        lw=1,
        ls="--",
        label="obstacle's track",
    )
    obstacle = scenario.obstacle
    near_along, near_t = [], []  # where and when the flights pass the obstacle, for framing
    for (label, path), color in zip(paths.items(), colors, strict=True):
        ax_p.plot(*track(scenario, path.position), color=color, lw=1.6, label=label)
        gap = separation(path)
        k = int(np.argmin(gap))
        where = obstacle.position(float(path.t[k]))
        ax_p.plot(*track(scenario, where), "o", color=color, ms=4)
        ax_p.plot(*track(scenario, path.position[k]), "x", color=color, ms=6)
        track_circle(ax_p, scenario, where, scenario.r_sphere, color=color, lw=0.8, ls=":")
        if obstacle.radius > 0:
            track_circle(ax_p, scenario, where, obstacle.radius, color=color, lw=0.6)
        ax_d.plot(path.t, gap, color=color, lw=1.4, label=f"{label} (min {gap[k]:.1f} m)")
        near_along.append(float(track(scenario, path.position[k])[0][0]))
        close = path.t[gap < 3 * scenario.r_sphere]
        near_t.extend([float(close[0]), float(close[-1])] if close.size else [])
    ax_d.axhline(scenario.r_sphere, color="k", lw=0.8, ls=":", label="r_sphere")
    if obstacle.radius > 0:
        ax_d.axhline(obstacle.radius, color="k", lw=0.8, label="obstacle radius")
    along, cross = track_labels(scenario)
    ax_p.set(xlabel=along, ylabel=cross, title=title or scenario.name or "encounter")
    span = 6 * scenario.r_sphere
    ax_p.set_xlim(min(near_along) - span, max(near_along) + span)
    ax_p.set_ylim(-0.6 * span, 0.6 * span)
    ax_p.set_aspect("equal", adjustable="box")
    if near_t:
        pad = 0.5 * (max(near_t) - min(near_t))
        ax_d.set_xlim(max(0.0, min(near_t) - pad), max(near_t) + pad)
    ax_p.legend(fontsize=8, loc="best")
    upper = 3 * scenario.r_sphere
    ax_d.set(
        xlabel="time [s]",
        ylabel="distance to the obstacle's centre [m]",
        ylim=(0.0, upper),
        title="separation, the obstacle where it is",
    )
    ax_d.legend(fontsize=8, loc="lower right")
    ax_d.grid(alpha=0.3)
    return fig


def plot_detection_range(table, static_range: float | None = None):
    """The detection range an encounter needs, against the closing speed.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per encounter with the columns ``closing_speed`` [m/s],
        ``detection_distance_needed`` [m] and ``encounter`` (the class, one curve each).
    static_range : float, optional
        The static obstacle's need (``sqrt(3) V**2 / a_max``), drawn as a reference.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InvalidParameterError
        For a table without those columns.

    Examples
    --------
    >>> import pandas as pd
    >>> from ccm_opt.plots.encounter_figures import plot_detection_range
    >>> t = pd.DataFrame({"encounter": ["head-on"] * 2, "closing_speed": [80.0, 100.0],
    ...                   "detection_distance_needed": [200.0, 260.0]})
    >>> len(plot_detection_range(t).axes)
    1
    """
    need = {"closing_speed", "detection_distance_needed", "encounter"}
    if not need <= set(getattr(table, "columns", ())):
        raise InvalidParameterError("table", type(table).__name__, f"needs the columns {need}")
    fig = figure((7, 4.5))
    ax = fig.gca()
    groups = list(table.groupby("encounter", sort=False))
    for (name, rows), color in zip(groups, family_colors(len(groups)), strict=True):
        rows = rows.sort_values("closing_speed")
        ax.plot(
            rows["closing_speed"],
            rows["detection_distance_needed"],
            "o-",
            color=color,
            ms=3,
            label=str(name),
        )
    if static_range is not None:
        ax.axhline(static_range, color="k", lw=0.8, ls=":", label="static obstacle")
    ax.set(
        xlabel="closing speed at detection |v - u| [m/s]",
        ylabel="detection range needed [m]",
        title="the detection range an intruder needs",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig
