"""Figures of a flight through a field of obstacles, and of a study over random fields.

The thesis's Sec. 7.1 asks for pop-up obstacles and a detection algorithm; these figures show
how the collision cone method copes with both.

:func:`plot_field` draws one flight of :class:`~ccm_opt.sim.guidance.clutter_law.ClutterGuidance`
seen from above (the plane of the maneuver, in the coordinates of
:func:`~ccm_opt.plots.replay_figures.plane_coordinates`): the path by region, every obstacle with
its avoidance sphere, the enclosing spheres, what the sensor saw at each detection; beside it the
clearance kept from each obstacle over time. :func:`plot_field_study` draws the success rate
and the energy of many such flights against the density of the field. matplotlib is imported
when a figure is drawn.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .._validation import check_flag
from ..errors import InvalidParameterError
from ..sim.obstacles import is_moving
from .replay_figures import plane_coordinates
from .style import (
    INFEASIBLE_COLOR,
    LIMIT_COLOR,
    REGION_COLORS,
    REGION_NAMES,
    family_colors,
    figure,
)

__all__ = ["field_footprints", "plot_field", "plot_field_study"]

_STUDY_COLUMNS = ("density", "kind", "sensor_range", "succeeded", "energy")
_KIND_STYLES = ("-", "--", ":", "-.")
_MANEUVER_MARKERS = {
    "avoid": ("^", REGION_COLORS[1]),
    "escape": ("v", REGION_COLORS[2]),
    "return": ("s", REGION_COLORS[3]),
}


def _check_trajectory(trajectory) -> None:
    """A CCM replay (read by its fields: the trajectory module defers its plots to this one)."""
    needed = ("scenario", "t", "position", "velocity", "region", "maneuvers", "sensor")
    if not (
        callable(getattr(trajectory, "obstacle_metrics", None))
        and all(hasattr(trajectory, name) for name in needed)
    ):
        raise InvalidParameterError(
            "trajectory", type(trajectory).__name__, "must be a Trajectory from simulate"
        )


def _obstacle_colors(n: int) -> list:
    """A qualitative color per obstacle (cycled): the obstacles are categories, not a family."""
    import matplotlib

    cmap = matplotlib.colormaps["Dark2"]
    return [cmap(k % cmap.N) for k in range(n)]


def _sample(traj, time: float) -> int:
    """Index of the last sample at or before ``time`` (the first sample for earlier times)."""
    k = int(np.searchsorted(traj.t, time, side="right")) - 1
    return min(max(k, 0), len(traj.t) - 1)


def _xy(scenario, points) -> np.ndarray:
    """Plan-view coordinates of NED points, (N, 2)."""
    x, y, _ = plane_coordinates(scenario, points)
    return np.column_stack([x, y])


def _direction_deg(scenario, point, velocity) -> float:
    """Angle of ``velocity`` at ``point`` in the plan view, from its x axis [deg]."""
    a, b = _xy(scenario, np.vstack([point, np.asarray(point) + np.asarray(velocity)]))
    return math.degrees(math.atan2(b[1] - a[1], b[0] - a[0]))


def _runs(region: np.ndarray) -> list[tuple[int, int, int]]:
    """(first, last, region) of each run of equal regions, in time order."""
    cuts = np.flatnonzero(np.diff(region)) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts - 1, [len(region) - 1]])
    return [(int(a), int(b), int(region[a])) for a, b in zip(starts, ends, strict=True)]


def field_footprints(trajectory) -> list[dict]:
    """Where and how the sensor saw each detected obstacle: one footprint per detection.

    Parameters
    ----------
    trajectory : Trajectory
        A replay from :func:`~ccm_opt.sim.replay.simulate` (one obstacle or several).

    Returns
    -------
    list of dict
        In order of detection, one per detected obstacle: ``obstacle`` (index into
        ``scenario.obstacles``), ``time`` [s], ``sample`` (index of the detection sample),
        ``center`` (the vehicle's plan-view position there, (2,) [m]), ``heading`` (angle of
        its velocity in the plan view from the x axis [deg]), ``range`` [m] and
        ``field_of_view`` [deg] of the footprint.

    Raises
    ------
    InvalidParameterError
        For anything but a :class:`~ccm_opt.sim.trajectory.Trajectory`.

    Notes
    -----
    The footprint is the set of relative positions ``r = c - p`` the sensor reports: a
    :class:`~ccm_opt.sim.sensors.Sensor` detects when ``|r| <= range`` and the bearing
    ``atan2(|v x r|, v . r) <= field_of_view / 2`` (a sector about the velocity ``v`` at the
    detection sample); the perfect sensor when ``|r| <= dd`` (a full circle of the scenario's
    ``detection_distance``, ``field_of_view`` 360).

    Examples
    --------
    >>> import ccm_opt
    >>> from ccm_opt.plots.field_figures import field_footprints
    >>> (fp,) = field_footprints(ccm_opt.simulate(ccm_opt.thesis.scenario(1)))
    >>> fp["obstacle"], fp["range"], fp["field_of_view"]
    (0, 75.0, 360.0)
    """
    _check_trajectory(trajectory)
    sc = trajectory.scenario
    sensor = trajectory.sensor
    reach = getattr(sensor, "range", None)
    if reach is None:  # the perfect sensor (or none recorded): the scenario's dd, all around
        reach, fov = float(sc.detection_distance), 360.0
    else:
        reach, fov = float(reach), float(sensor.field_of_view)
    table = trajectory.obstacle_metrics()
    seen = table[table["detected"]].sort_values("detection_time", kind="stable")
    prints = []
    for k, row in seen.iterrows():
        j = _sample(trajectory, float(row["detection_time"]))
        p = trajectory.position[j]
        prints.append(
            {
                "obstacle": int(k),
                "time": float(row["detection_time"]),
                "sample": j,
                "center": _xy(sc, p)[0],
                "heading": _direction_deg(sc, p, trajectory.velocity[j]),
                "range": reach,
                "field_of_view": fov,
            }
        )
    return prints


def _maneuver_starts(traj) -> list[tuple[str, float]]:
    """(kind, time) of each maneuver; a single-obstacle law's one maneuver at detection."""
    if traj.maneuvers:
        return [(m.kind, float(m.time)) for m in traj.maneuvers]
    plan = traj.plan
    if plan is not None and plan.needed:
        return [("avoid", float(plan.detection_time))]
    return []


def _draw_plan(ax, traj, colors, footprints: bool) -> None:
    """The top view of :func:`plot_field` on ``ax``."""
    from matplotlib.colors import to_rgb
    from matplotlib.patches import Circle, Wedge

    sc = traj.scenario
    table = traj.obstacle_metrics()
    t_end = float(traj.t[-1])
    xy = _xy(sc, traj.position)
    # the path, one line per region (NaN elsewhere, so that separate maneuvers stay apart)
    for region in np.unique(traj.region):
        mask = traj.region == region
        ax.plot(
            np.where(mask, xy[:, 0], np.nan),
            np.where(mask, xy[:, 1], np.nan),
            color=REGION_COLORS[int(region)],
            lw=1.8,
            label=REGION_NAMES[int(region)],
            gid="path",
            zorder=4,
        )
    start = np.asarray(sc.start)
    line = _xy(sc, np.vstack([start, start + np.asarray(sc.velocity) * t_end]))
    ax.plot(line[:, 0], line[:, 1], ":", color="k", lw=0.8, label="commanded trajectory")
    r_sphere = float(sc.r_sphere)
    arrow_time = sc.detection_distance / sc.speed  # the time the vehicle flies dd in
    times = np.linspace(0.0, t_end, 200)
    for k, ob in enumerate(sc.obstacles):
        row = table.loc[k]
        color = colors[k]
        moving = is_moving(ob)
        popped = ob.pop_up_time is not None and math.isfinite(ob.pop_up_time)
        when = float(row["min_distance_time"]) if moving else 0.0
        where = _xy(sc, ob.position(when))[0]
        radius = float(row["radius"])
        if moving:
            shown = times[times >= ob.pop_up_time] if popped else times
            track = _xy(sc, ob.position(shown))
            ax.plot(track[:, 0], track[:, 1], color=color, lw=0.8, alpha=0.35, gid="track")
            tip = _xy(sc, ob.position(when) + ob.velocity(when) * arrow_time)[0]
            ax.annotate(
                "",
                xy=tip,
                xytext=where,
                gid="velocity",
                arrowprops={"arrowstyle": "->", "color": color, "lw": 1.2},
            )
        if ob.radius > 0:
            ax.add_patch(Circle(where, ob.radius, color="0.35", alpha=0.8, lw=0, gid="obstacle"))
        else:
            ax.plot(*where, "x", color="0.2", ms=5)
        ax.add_patch(
            Circle(where, radius, fill=False, ls="--", lw=1.1, color=color, gid="avoidance")
        )
        if not math.isclose(radius, r_sphere):  # re-sized at a late detection
            ax.add_patch(
                Circle(
                    where,
                    r_sphere,
                    fill=False,
                    ls=":",
                    lw=0.8,
                    color=INFEASIBLE_COLOR,
                    gid="asked",
                )
            )
        if popped:
            ax.add_patch(
                Circle(
                    where,
                    radius,
                    fill=False,
                    hatch="////",
                    lw=0,
                    color=color,
                    alpha=0.5,
                    gid="pop-up",
                )
            )
        text = str(k)
        if popped:
            text += f" (pop-up {ob.pop_up_time:g} s)"
        if moving:
            text += f" (at {when:.1f} s)"
        if not math.isclose(radius, r_sphere):
            text += f" R {radius:.1f} m"
        ax.annotate(
            text,
            where,
            xytext=(4, 4),
            textcoords="offset points",
            color=color,
            fontsize=8,
            fontweight="bold",
            gid="label",
            zorder=6,
        )
    drawn = set()
    for m in traj.maneuvers:
        if m.kind != "avoid" or len(m.threats) < 2 or not math.isfinite(m.radius):
            continue
        key = (tuple(np.round(m.center, 6)), round(float(m.radius), 6))
        if key in drawn:
            continue
        drawn.add(key)
        c = _xy(sc, m.center)[0]
        members = ", ".join(str(k) for k in m.threats)
        ax.add_patch(
            Circle(
                c,
                m.radius,
                fill=False,
                ls="-.",
                lw=1.3,
                color=LIMIT_COLOR,
                gid="enclosing",
                label=f"enclosing sphere of {members}",
            )
        )
    prints = field_footprints(traj)
    blue = to_rgb(REGION_COLORS[1])
    if footprints:
        for fp in prints:
            half = 0.5 * fp["field_of_view"]
            ax.add_patch(
                Wedge(
                    fp["center"],
                    fp["range"],
                    fp["heading"] - half,
                    fp["heading"] + half,
                    facecolor=(*blue, 0.05),
                    edgecolor=(*blue, 0.45),
                    lw=0.6,
                    gid="footprint",
                )
            )
    if prints:
        points = np.array([fp["center"] for fp in prints])
        ax.plot(
            points[:, 0],
            points[:, 1],
            "o",
            color=REGION_COLORS[1],
            ms=5,
            mfc="white",
            label="detection",
            gid="detection",
            zorder=5,
        )
    starts = _maneuver_starts(traj)
    for kind, (marker, color) in _MANEUVER_MARKERS.items():
        at = [_sample(traj, t) for name, t in starts if name == kind]
        if at:
            ax.plot(
                xy[at, 0],
                xy[at, 1],
                marker,
                color=color,
                ms=6,
                ls="none",
                label=f"{kind} starts",
                gid="maneuver",
                zorder=5,
            )
    labels = plane_coordinates(sc, start)[2]
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    (x0, y0), (x1, y1) = _view(traj, prints)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.1), ncol=4, frameon=False)


def _t_view(traj) -> float:
    """End of what the figures show: ``dd / V`` after the last event or closest approach."""
    sc = traj.scenario
    times = [e.time for e in traj.events] + traj.obstacle_metrics()["min_distance_time"].tolist()
    return min(float(traj.t[-1]), max(times) + sc.detection_distance / sc.speed)


def _view(traj, prints, margin: float = 0.04) -> np.ndarray:
    """Lower-left and upper-right corners of the top view: what happens, not the cruise after.

    The path up to ``dd / V`` after the last event or closest approach, every obstacle where
    it is drawn with its avoidance sphere, and the footprints.
    """
    sc = traj.scenario
    table = traj.obstacle_metrics()
    xy = _xy(sc, traj.position[traj.t <= _t_view(traj)])
    boxes = [xy.min(axis=0), xy.max(axis=0)]
    for k, ob in enumerate(sc.obstacles):
        when = float(table.loc[k, "min_distance_time"]) if is_moving(ob) else 0.0
        c = _xy(sc, ob.position(when))[0]
        reach = max(float(table.loc[k, "radius"]), float(sc.r_sphere))
        boxes += [c - reach, c + reach]
    for fp in prints:
        boxes += [fp["center"] - fp["range"], fp["center"] + fp["range"]]
    lo, hi = np.min(boxes, axis=0), np.max(boxes, axis=0)
    pad = margin * (hi - lo).max()
    return np.array([lo - pad, hi + pad])


def _title(traj) -> str:
    sc = traj.scenario
    sensor = traj.sensor
    if sensor is None or sensor.ideal:
        seen = f"perfect sensor (dd {sc.detection_distance:g} m)"
    else:
        seen = getattr(sensor, "describe", lambda: type(sensor).__name__)()
    return (
        f"{sc.name or 'field'}: {sc.obstacle_count} obstacles, r_sphere {sc.r_sphere:g} m, "
        f"{seen}; status {traj.status}"
    )


def _draw_clearance(ax, traj, colors) -> None:
    """Clearance from each obstacle over time: distance minus the radius in force."""
    sc = traj.scenario
    table = traj.obstacle_metrics()
    for first, last, region in _runs(traj.region):
        if 1 <= region <= 3 and last > first:
            ax.axvspan(traj.t[first], traj.t[last], color=REGION_COLORS[region], alpha=0.1, lw=0)
    lowest = 0.0
    for k, ob in enumerate(sc.obstacles):
        row = table.loc[k]
        gap = traj.obstacle_distances[:, k] - float(row["radius"])
        if ob.pop_up_time is not None and math.isfinite(ob.pop_up_time):
            gap = np.where(traj.t >= ob.pop_up_time, gap, np.nan)  # not there before
        least = float(np.nanmin(gap))
        lowest = min(lowest, least)
        label = f"{k}: min {round(least, 1) + 0.0:g} m"
        ax.plot(traj.t, gap, color=colors[k], lw=1.2, label=label, gid="clearance")
        if row["detected"]:
            j = _sample(traj, float(row["detection_time"]))
            ax.plot(traj.t[j], gap[j], "o", color=colors[k], ms=4, mfc="white")
    ax.axhline(0.0, color="k", lw=0.9)
    r_sphere = float(sc.r_sphere)
    ax.set_ylim(lowest - 0.1 * r_sphere, 3.0 * r_sphere)
    ax.set_xlim(float(traj.t[0]), _t_view(traj))
    ax.set(
        xlabel="time [s]",
        ylabel="clearance: distance minus radius in force [m]",
        title="clearance (o: detection)",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right", ncol=2)


def plot_field(trajectory, path=None, ax=None, footprints: bool = True):
    """A flight through a field of obstacles: the top view and the clearance over time.

    Parameters
    ----------
    trajectory : Trajectory
        A replay from :func:`~ccm_opt.sim.replay.simulate`, typically of a scenario with
        several obstacles (one obstacle works too).
    path : str or Path, optional
        Image file to save the figure to.
    ax : matplotlib Axes, optional
        Draw only the top view, into these axes (default: a new figure with the top view and
        the clearance panel).
    footprints : bool, default True
        Draw the sensor's footprint at each detection.

    Returns
    -------
    matplotlib.figure.Figure
        Top view (the plane of the maneuver as in
        :func:`~ccm_opt.plots.replay_figures.plane_coordinates`: East right and North up in the
        horizontal plane, downrange and altitude ``-down`` in the vertical plane): the path
        by region; each obstacle's physical radius (filled) and the avoidance radius in force
        (dashed; the asked ``r_sphere`` dotted when a late detection re-sized it), a moving
        obstacle where it is at its closest approach with its faint track over the flight and
        an arrow of its velocity, a pop-up obstacle hatched with its time; the enclosing
        spheres of the maneuvers with several threats (dash-dot); the sensor's footprint at
        each detection (:func:`field_footprints`), markers at detections and maneuver starts;
        the obstacles' indices. Second panel: each obstacle's clearance against time.

    Raises
    ------
    InvalidParameterError
        For anything but a :class:`~ccm_opt.sim.trajectory.Trajectory`.

    Notes
    -----
    The clearance from obstacle ``k`` is ``|p(t) - c_k(t)| - R_k``: the distance to its
    centre where it is (:attr:`~ccm_opt.sim.trajectory.FlightPath.obstacle_distances`) minus
    the avoidance radius in force (``obstacle_metrics().radius``: ``r_sphere``, or the radius
    re-sized at a late detection); below 0 the flight entered that sphere. A pop-up obstacle
    has no clearance before it appears. A velocity arrow spans ``u dd / V``: how far the
    obstacle moves while the vehicle flies the detection distance.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from ccm_opt import Obstacle, Scenario, simulate
    >>> from ccm_opt.plots.field_figures import plot_field
    >>> field = Scenario([0, 0, 0], [0, 30, 0], obstacles=[Obstacle([10, 400, 0]),
    ...                  Obstacle([-15, 900, 0], velocity=[2, 0, 0])], r_sphere=50.0,
    ...                  detection_distance=150.0)
    >>> len(plot_field(simulate(field)).axes)
    2
    """
    _check_trajectory(trajectory)
    check_flag("footprints", footprints, numpy=False)
    colors = _obstacle_colors(trajectory.scenario.obstacle_count)
    if ax is not None:
        _draw_plan(ax, trajectory, colors, footprints)
        ax.set_title(_title(trajectory), fontsize="medium")
        fig = ax.figure
    else:
        (x0, y0), (x1, y1) = _view(trajectory, field_footprints(trajectory))
        aspect = (x1 - x0) / (y1 - y0)  # the top view keeps its shape
        if aspect > 1.6:  # a wide field: the top view above the clearance
            height = float(np.clip(12.0 / aspect, 2.0, 6.0))
            fig = figure((13.0, height + 5.0))
            plan, clear = fig.subplots(2, 1, height_ratios=[height + 1.2, 3.8])
        else:
            wide = max(aspect, 0.3)
            fig = figure((5.0 * wide + 6.0, 6.5))
            plan, clear = fig.subplots(1, 2, width_ratios=[wide, 1.0])
        _draw_plan(plan, trajectory, colors, footprints)
        plan.set_title("top view", fontsize="medium")
        _draw_clearance(clear, trajectory, colors)
        fig.suptitle(_title(trajectory))
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def _perfect(value) -> bool:
    """A ``sensor_range`` meaning the perfect sensor: None, NaN, 0 or inf (a sweep's axis)."""
    if value is None:
        return True
    value = float(value)
    return not math.isfinite(value) or value == 0.0


def _sensor_label(value) -> str:
    return "perfect sensor" if _perfect(value) else f"sensor range {float(value):g} m"


def _sensor_order(value) -> float:
    return -math.inf if _perfect(value) else float(value)  # the perfect sensor first


def plot_field_study(table, path=None):
    """Success rate and median energy of flights through random fields, against density.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per flight with the columns ``density`` (obstacles per km^2), ``kind``
        (of the field: static, moving, mixed), ``sensor_range`` [m] (None, NaN, 0 or inf for
        the perfect sensor), ``succeeded`` (bool) and ``energy`` [m^2/s^3]; other columns are
        ignored.
    path : str or Path, optional
        Image file to save the figure to.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels against density, one line per (kind, sensor range): the share of the
        flights that succeeded [%], and the median energy of those that succeeded. A color
        per sensor range, a line style per kind.

    Raises
    ------
    InvalidParameterError
        For a table that is not a DataFrame with those columns, or has no rows.

    Notes
    -----
    At each density the success rate is ``n_succeeded / n`` and the energy the median of
    ``integral of a_lat**2 dt`` (Eq. 6.8) over the flights that succeeded: a failed flight's
    energy measures no avoidance. A density where none succeeded has no energy point.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import pandas as pd
    >>> from ccm_opt.plots.field_figures import plot_field_study
    >>> t = pd.DataFrame({"density": [2.0, 2.0, 4.0, 4.0], "kind": ["static"] * 4,
    ...                   "sensor_range": [None] * 4, "succeeded": [True, True, True, False],
    ...                   "energy": [10.0, 30.0, 40.0, 99.0]})
    >>> fig = plot_field_study(t)
    >>> fig.axes[0].get_lines()[0].get_ydata().tolist()
    [100.0, 50.0]
    """
    if not isinstance(table, pd.DataFrame):
        raise InvalidParameterError("table", type(table).__name__, "must be a pandas.DataFrame")
    missing = [c for c in _STUDY_COLUMNS if c not in table.columns]
    if missing:
        raise InvalidParameterError("table", list(table.columns), f"needs the columns {missing}")
    if table.empty:
        raise InvalidParameterError("table", "empty", "needs at least one flight")
    data = pd.DataFrame(
        {
            "density": table["density"].astype(float).to_numpy(),
            "kind": table["kind"].astype(str).to_numpy(),
            "sensor": [_sensor_label(v) for v in table["sensor_range"].astype(object)],
            "order": [_sensor_order(v) for v in table["sensor_range"].astype(object)],
            "succeeded": table["succeeded"].astype(bool).to_numpy(),
            "energy": table["energy"].astype(float).to_numpy(),
        }
    )
    kinds = list(dict.fromkeys(data["kind"]))
    sensors = list(dict.fromkeys(data.sort_values("order", kind="stable")["sensor"]))
    colors = dict(zip(sensors, family_colors(len(sensors)), strict=True))
    fig = figure((12, 4.8))
    ax_rate, ax_energy = fig.subplots(1, 2)
    for i, kind in enumerate(kinds):
        for sensor in sensors:
            rows = data[(data["kind"] == kind) & (data["sensor"] == sensor)]
            if rows.empty:
                continue
            by = rows.groupby("density", sort=True)
            rate = 100.0 * by["succeeded"].mean()
            good = rows[rows["succeeded"]].groupby("density", sort=True)["energy"].median()
            energy = good.reindex(rate.index)
            style = {
                "color": colors[sensor],
                "ls": _KIND_STYLES[i % len(_KIND_STYLES)],
                "marker": "o",
                "ms": 4,
                "label": f"{kind}, {sensor}",
            }
            ax_rate.plot(rate.index.to_numpy(), rate.to_numpy(), **style)
            ax_energy.plot(energy.index.to_numpy(), energy.to_numpy(dtype=float), **style)
    ax_rate.set(
        xlabel="obstacle density [per km^2]",
        ylabel="flights that succeeded [%]",
        ylim=(-3.0, 103.0),
        title="success rate",
    )
    ax_energy.set(
        xlabel="obstacle density [per km^2]",
        ylabel="median energy, integral of a_lat^2 dt [m^2/s^3]",
        title="energy of the flights that succeeded",
    )
    for ax in (ax_rate, ax_energy):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
