"""Study figures of the avoidance maneuver (matplotlib): the variants of one encounter and the
avoidance-zone studies of Sec. 6.4.3.1 (Figs. 29-34), flown by the simulator.

Conventions and colors as in :mod:`ccm_opt.plots.style`; the figure set is in
:mod:`ccm_opt.plots.figure_set`.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..studies.comparisons import fly_maneuver_variants
from ..studies.thesis import fly_study_cases
from .style import (
    INFEASIBLE_COLOR,
    LIMIT_COLOR,
    REGION_COLORS,
    VARIANT_COLORS,
    VARIANT_LABELS,
    family_colors,
    figure,
    frame_maneuvers,
    track,
    track_circle,
    track_labels,
)

__all__ = [
    "plot_avoidance_zone_limits",
    "plot_detection_distance_accelerations",
    "plot_detection_distance_study",
    "plot_maneuver_variants",
    "plot_speed_study",
]


def _switch_markers(ax, traj, x, y, label=True):
    """A marker at each region switch, in the color of the region entered."""
    for k, event in enumerate(e for e in traj.events if e.region_to != e.region_from):
        i = int(np.searchsorted(traj.t, event.time, side="right")) - 1
        xi = x(traj, i) if callable(x) else x[i]
        yi = y(traj, i) if callable(y) else y[i]
        name = f"enters {'rejoined' if event.region_to == 4 else f'region {event.region_to}'}"
        ax.plot(
            xi,
            yi,
            "o",
            ms=5,
            color=REGION_COLORS[event.region_to],
            zorder=5,
            label=name if label and k < 4 else None,
        )


def _flights(trajectories, speeds, detection_distances, obstacle_radius, a_max_g):
    if trajectories is None:
        return fly_study_cases(speeds, detection_distances, obstacle_radius, a_max_g)
    trajectories = list(trajectories)
    if len(trajectories) != len(speeds):
        raise InvalidParameterError(
            "trajectories", len(trajectories), f"must be one flight per case ({len(speeds)})"
        )
    return trajectories


def _paths(ax, trajs, labels, limits=False):
    colors = family_colors(len(trajs))
    for k, (traj, label, color) in enumerate(zip(trajs, labels, colors, strict=True)):
        sc = traj.scenario
        x, y = track(sc, traj.position)
        ax.plot(x, y, color=color, lw=1.8, label=label)
        track_circle(ax, sc, traj.plan.centers[1], traj.r_sphere, color=color, ls=":", lw=1.2)
        if limits:
            sol = sc.radius_solution
            for r in (sol.r_min, sol.r_max):
                track_circle(ax, sc, sc.obstacle.center, r, color=color, lw=0.6, alpha=0.8)
        _switch_markers(ax, traj, x, y, label=k == len(trajs) - 1)
    sc = trajs[0].scenario
    ox, oy = track(sc, sc.obstacle.center)
    track_circle(ax, sc, sc.obstacle.center, sc.obstacle.radius, color="k", lw=1.5)
    ax.plot(ox, oy, "kx", label=f"obstacle (radius {sc.obstacle.radius:g} m)")
    xl = track_labels(sc)
    ax.set_xlabel(xl[0])
    ax.set_ylabel(xl[1])
    frame_maneuvers(ax, sc, trajs)
    ax.grid(alpha=0.3)


def _accelerations(ax, trajs, labels):
    colors = family_colors(len(trajs))

    def since(traj, i):
        return traj.t[i] - traj.event_time(1)

    def acc(traj, i):
        return traj.a_lat[i] / G0

    for k, (traj, label, color) in enumerate(zip(trajs, labels, colors, strict=True)):
        ax.plot(traj.t - traj.event_time(1), traj.a_lat / G0, color=color, lw=1.5, label=label)
        _switch_markers(ax, traj, since, acc, label=k == len(trajs) - 1)
    longest = max(t.event_time(4) - t.event_time(1) for t in trajs)
    ax.set_xlim(-0.1 * longest, 1.15 * longest)
    a_max = trajs[0].scenario.vehicle.a_max_g
    for sign in (1, -1):
        ax.axhline(sign * a_max, color=INFEASIBLE_COLOR, ls="--", lw=1)
    ax.set_xlabel("time since detection [s]")
    ax.set_ylabel("lateral acceleration [g]")
    ax.grid(alpha=0.3)


# --------------------------------------------------------------------------- Ch. 4
def plot_maneuver_variants(
    scenario, maneuvers=("curvature", "sharp"), dt: float = 0.01, *, trajectories=None
):
    """The sharp turn (Eq. 4.1) against the curvature maneuver (Ch. 4) on one scenario.

    Parameters
    ----------
    scenario : Scenario
        The encounter (e.g. ``ccm_opt.studies.thesis.scenario(1)``, Table 1).
    maneuvers : sequence of {"curvature", "sharp"}, default ("curvature", "sharp")
        The variants to overlay; the regions of the first are shaded.
    dt : float, default 0.01
        Output step of the replays [s] (when they are flown here).
    trajectories : dict of str to Trajectory, optional
        The replays to draw, by maneuver, as
        :func:`~ccm_opt.studies.comparisons.fly_maneuver_variants` returns them; default:
        flown by it for ``scenario``, ``maneuvers`` and ``dt``.

    Returns
    -------
    matplotlib Figure
        The paths in the plane of the maneuver, the lateral acceleration [g] and the flight
        direction in the plane [deg] against time. The sharp turn's instantaneous heading
        changes are the steps of the angle panel (impulses, absent from a_lat).

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.plots import plot_maneuver_variants
    >>> fig = plot_maneuver_variants(thesis.scenario(1))
    >>> len(fig.axes)
    3
    """
    if trajectories is None:
        trajectories = fly_maneuver_variants(scenario, maneuvers, dt)
    trajs = dict(trajectories)
    maneuvers = tuple(trajs)  # the ones given (the first's regions shaded)
    fig = figure((13, 5.5))
    grid = fig.add_gridspec(2, 2, width_ratios=[1.1, 1])
    ax_path = fig.add_subplot(grid[:, 0])
    ax_acc = fig.add_subplot(grid[0, 1])
    ax_ang = fig.add_subplot(grid[1, 1], sharex=ax_acc)
    for k, (m, traj) in enumerate(trajs.items()):
        style = dict(color=VARIANT_COLORS[m], lw=1.6, ls="-" if k == 0 else "--")
        x, y = track(scenario, traj.position)
        met = traj.metrics()
        label = (
            f"{VARIANT_LABELS[m]}: peak {met.peak_a_lat_max / G0:.2f} g, "
            f"{met.maneuver_duration:.2f} s"
        )
        ax_path.plot(x, y, label=label, **style)
        _switch_markers(ax_path, traj, x, y, label=k == 0)
        ax_acc.plot(traj.t, traj.a_lat / G0, **style)
        ax_ang.plot(traj.t, np.degrees(traj.plane_angle), **style)
    first = next(iter(trajs.values()))
    plan = first.plan
    track_circle(
        ax_path,
        scenario,
        plan.centers[1],
        plan.r_effective,
        color=REGION_COLORS[2],
        ls=":",
        lw=1,
        label=f"avoidance circle, r_sphere {first.r_sphere:g} m",
    )
    ox, oy = track(scenario, scenario.obstacle.center)
    ax_path.plot(ox, oy, "kx", label="obstacle")
    labels = track_labels(scenario)
    ax_path.set(xlabel=labels[0], ylabel=labels[1], title="path in the plane of the maneuver")
    frame_maneuvers(ax_path, scenario, list(trajs.values()), margin=0.3)
    fig.legend(
        *ax_path.get_legend_handles_labels(), fontsize="small", ncol=4, loc="outside lower center"
    )
    for region in (1, 2, 3):
        t = first.t[first.region == region]
        if t.size:
            for ax in (ax_acc, ax_ang):
                ax.axvspan(t[0], t[-1], color=REGION_COLORS[region], alpha=0.12, lw=0)
    name = "heading" if scenario.plane == "horizontal" else "elevation"
    ax_acc.set_ylabel("lateral acceleration [g]")
    ax_ang.set(xlabel="time [s]", ylabel=f"{name} [deg]")
    for ax in (ax_path, ax_acc, ax_ang):
        ax.grid(alpha=0.3)
    fig.suptitle(
        f"{scenario.name or 'scenario'}: sharp turn against curvature maneuver "
        f"(regions shaded for the {maneuvers[0]} maneuver)"
    )
    return fig


# --------------------------------------------------------------------------- Sec. 6.4.3.1
def plot_detection_distance_study(
    detection_distances=(300.0, 500.0, 1000.0),
    speed: float = 75.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
    view: str = "2d",
    *,
    trajectories=None,
):
    """Trajectories at the optimal radius for several detection distances (Figs. 29-30).

    Each case is the thesis's: straight flight from the origin along north, obstacle at
    [1100 0 0] m (Sec. 6.4.3.1), the radius chosen by :func:`ccm_opt.optimize_radius`.

    Parameters
    ----------
    detection_distances : sequence of float, default (300, 500, 1000)
        dd [m], the thesis's choice.
    speed, obstacle_radius, a_max_g : float
        V [m/s], r_obstacle [m] and a_max [g] (Table 4: 75, 50, 5).
    view : {"2d", "3d"}, default "2d"
        The plane of the maneuver (Fig. 29) or a 3D view of the same flights in NED
        (Fig. 30).

    trajectories : sequence of Trajectory, optional
        The flights to draw, one per case, as
        :func:`~ccm_opt.studies.thesis.fly_study_cases` returns them for these arguments;
        default: flown by it (the plot itself runs no replay).

    Returns
    -------
    matplotlib Figure
        Paths colored by case, each optimized avoidance zone dotted in its color.

    Raises
    ------
    InvalidParameterError
        For another ``view``, or a case without an admissible radius.

    Examples
    --------
    >>> from ccm_opt.plots import plot_detection_distance_study
    >>> fig = plot_detection_distance_study((300.0, 500.0))
    >>> fig.axes[0].get_xlabel()
    'along-track [m]'
    """
    if view not in ("2d", "3d"):
        raise InvalidParameterError("view", view, "must be '2d' or '3d'")
    dds = [float(d) for d in detection_distances]
    trajs = _flights(trajectories, [speed] * len(dds), dds, obstacle_radius, a_max_g)
    labels = [
        f"dd {dd:g} m: r_sphere {t.r_sphere:.1f} m" for dd, t in zip(dds, trajs, strict=True)
    ]
    title = (
        f"Trajectories for different detection distances (V {speed:g} m/s, "
        f"r_obstacle {obstacle_radius:g} m, a_max {a_max_g:g} g)"
    )
    if view == "2d":
        fig = figure((11, 4.8))
        ax = fig.add_subplot()
        _paths(ax, trajs, labels)
        ax.legend(fontsize="small", ncol=2)
        ax.set_title(title + ", Fig. 29")
        return fig
    fig = figure((10, 6.5))
    ax = fig.add_subplot(projection="3d")
    inside = [t.position[(t.region >= 1) & (t.region <= 3)] for t in trajs]
    north = np.concatenate([p[:, 0] for p in inside])
    reach = 1.15 * max(t.r_sphere for t in trajs)
    pad = 0.1 * (north.max() - north.min())
    lo, hi = north.min() - pad, north.max() + pad
    theta = np.linspace(0, 2 * np.pi, 181)
    for traj, label, color in zip(trajs, labels, family_colors(len(trajs)), strict=True):
        p = traj.position[(traj.position[:, 0] >= lo) & (traj.position[:, 0] <= hi)]
        ax.plot(p[:, 0], p[:, 1], -p[:, 2], color=color, lw=1.8, label=label)
        c = traj.plan.centers[1]
        ax.plot(
            c[0] + traj.r_sphere * np.cos(theta),
            c[1] + traj.r_sphere * np.sin(theta),
            np.full_like(theta, -c[2]),
            color=color,
            ls=":",
            lw=1,
        )
    sc = trajs[0].scenario
    u, w = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
    r, c = sc.obstacle.radius, np.asarray(sc.obstacle.center)
    ax.plot_wireframe(
        c[0] + r * np.cos(u) * np.sin(w),
        c[1] + r * np.sin(u) * np.sin(w),
        -c[2] + r * np.cos(w),
        color="k",
        lw=0.4,
    )
    ax.set(xlim=(lo, hi), ylim=(-reach, reach), zlim=(-0.5 * reach, 0.5 * reach))
    ax.set_box_aspect((hi - lo, 2 * reach, reach))
    ax.set(xlabel="North [m]", ylabel="East [m]", zlabel="Altitude [m]")
    ax.legend(fontsize="small")
    ax.set_title(title + ", Fig. 30")
    return fig


def plot_avoidance_zone_limits(
    detection_distance: float = 300.0,
    speed: float = 75.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
    *,
    trajectories=None,
):
    """The trajectory with the smallest and largest admissible avoidance zones (Fig. 31).

    Parameters
    ----------
    detection_distance, speed, obstacle_radius, a_max_g : float
        dd [m], V [m/s], r_obstacle [m] and a_max [g] (Fig. 31: 300, 75, 50, 5).

    trajectories : sequence of Trajectory, optional
        The flights to draw, one per case, as
        :func:`~ccm_opt.studies.thesis.fly_study_cases` returns them for these arguments;
        default: flown by it (the plot itself runs no replay).

    Returns
    -------
    matplotlib Figure
        The path at the optimal radius (dotted circle), the R_min and R_max circles of
        Eq. 6.13 and the admissible ring between them shaded.

    Raises
    ------
    InvalidParameterError
        For a case without an admissible radius.

    Examples
    --------
    >>> from ccm_opt.plots import plot_avoidance_zone_limits
    >>> fig = plot_avoidance_zone_limits()
    >>> "R_min" in fig.axes[0].get_title()
    True
    """
    from matplotlib.patches import Annulus

    (traj,) = _flights(trajectories, [speed], [detection_distance], obstacle_radius, a_max_g)
    sc, sol = traj.scenario, traj.scenario.radius_solution
    fig = figure((11, 5))
    ax = fig.add_subplot()
    ox, oy = track(sc, sc.obstacle.center)
    ax.add_patch(
        Annulus(
            (ox[0], oy[0]),
            sol.r_max,
            sol.r_max - sol.r_min,
            color=LIMIT_COLOR,
            alpha=0.12,
            lw=0,
            label="admissible avoidance zones",
        )
    )
    for r, ls, name in ((sol.r_min, "-.", "R_min"), (sol.r_max, "-", "R_max")):
        track_circle(
            ax,
            sc,
            sc.obstacle.center,
            r,
            color=LIMIT_COLOR,
            ls=ls,
            lw=1.5,
            label=f"{name} = {r:.1f} m",
        )
    x, y = track(sc, traj.position)
    ax.plot(x, y, color="k", lw=1.8, label="trajectory")
    zone = f"avoidance zone r_sphere = {traj.r_sphere:.1f} m ({sol.active})"
    track_circle(
        ax,
        sc,
        sc.obstacle.center,
        traj.r_sphere,
        color=REGION_COLORS[2],
        ls=":",
        lw=1.5,
        label=zone,
    )
    track_circle(ax, sc, sc.obstacle.center, sc.obstacle.radius, color="k", lw=1.5)
    _switch_markers(ax, traj, x, y)
    ax.plot(ox, oy, "kx", label=f"obstacle (radius {sc.obstacle.radius:g} m)")
    labels = track_labels(sc)
    ax.set(xlabel=labels[0], ylabel=labels[1])
    frame_maneuvers(ax, sc, [traj], margin=0.3)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.02, 0.5))
    ax.set_title(
        f"Trajectory and avoidance-zone limits R_min, R_max (dd {detection_distance:g}"
        f" m, V {speed:g} m/s), Fig. 31"
    )
    return fig


def plot_detection_distance_accelerations(
    detection_distances=(300.0, 500.0, 1000.0),
    speed: float = 75.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
    *,
    trajectories=None,
):
    """Lateral acceleration against time for several detection distances (Fig. 32).

    Parameters
    ----------
    detection_distances : sequence of float, default (300, 500, 1000)
        dd [m].
    speed, obstacle_radius, a_max_g : float
        V [m/s], r_obstacle [m], a_max [g].

    trajectories : sequence of Trajectory, optional
        The flights to draw, one per case, as
        :func:`~ccm_opt.studies.thesis.fly_study_cases` returns them for these arguments;
        default: flown by it (the plot itself runs no replay).

    Returns
    -------
    matplotlib Figure
        Signed lateral acceleration [g] from detection, one line per case, switches marked
        in the color of the region entered, +-a_max dashed.

    Raises
    ------
    InvalidParameterError
        For a case without an admissible radius.

    Examples
    --------
    >>> from ccm_opt.plots import plot_detection_distance_accelerations
    >>> fig = plot_detection_distance_accelerations((300.0, 1000.0))
    >>> fig.axes[0].get_ylabel()
    'lateral acceleration [g]'
    """
    dds = [float(d) for d in detection_distances]
    trajs = _flights(trajectories, [speed] * len(dds), dds, obstacle_radius, a_max_g)
    fig = figure((10, 4.5))
    ax = fig.add_subplot()
    _accelerations(ax, trajs, [f"dd {dd:g} m" for dd in dds])
    ax.legend(fontsize="small", ncol=2)
    ax.set_title(
        f"Lateral acceleration for different detection distances (V {speed:g} m/s), Fig. 32"
    )
    return fig


def plot_speed_study(
    speeds=(20.0, 40.0, 60.0, 70.0),
    detection_distance: float = 200.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
    *,
    trajectories=None,
):
    """Trajectories, avoidance-zone limits and accelerations for several speeds (Figs. 33-34).

    Parameters
    ----------
    speeds : sequence of float, default (20, 40, 60, 70)
        V [m/s] (Table 6's feasible ones are 20-70).
    detection_distance, obstacle_radius, a_max_g : float
        dd [m], r_obstacle [m], a_max [g] (Table 6: 200, 50, 5).

    trajectories : sequence of Trajectory, optional
        The flights to draw, one per case, as
        :func:`~ccm_opt.studies.thesis.fly_study_cases` returns them for these arguments;
        default: flown by it (the plot itself runs no replay).

    Returns
    -------
    matplotlib Figure
        Left: the paths (the same for every speed: the optimal radius 0.5235 dd does not
        depend on V) with each speed's R_min and R_max as thin circles in its color
        (Fig. 33). Right: the lateral acceleration against time since detection (Fig. 34):
        the slower, the longer the maneuver.

    Raises
    ------
    InvalidParameterError
        For a speed without an admissible radius.

    Examples
    --------
    >>> from ccm_opt.plots import plot_speed_study
    >>> fig = plot_speed_study((20.0, 70.0))
    >>> len(fig.axes)
    2
    """
    vs = [float(v) for v in speeds]
    trajs = _flights(trajectories, vs, [detection_distance] * len(vs), obstacle_radius, a_max_g)
    labels = [f"V {v:g} m/s" for v in vs]
    fig = figure((14, 5))
    ax_path, ax_acc = fig.subplots(1, 2, width_ratios=[1.2, 1])
    _paths(ax_path, trajs, labels, limits=True)
    ax_path.set_title("paths; thin circles: R_min and R_max of each speed (Fig. 33)")
    ax_path.legend(fontsize="small", ncol=2, loc="lower left")
    _accelerations(ax_acc, trajs, labels)
    ax_acc.set_title("lateral acceleration (Fig. 34)")
    ax_acc.legend(fontsize="small", ncol=2)
    fig.suptitle(
        f"Different speeds at dd {detection_distance:g} m (r_obstacle "
        f"{obstacle_radius:g} m, a_max {a_max_g:g} g)"
    )
    return fig
