"""Figures of ccm_opt (matplotlib): the replayed maneuver as in the thesis's Figs. 11-27, 30.

Every function takes a :class:`~ccm_opt.sim.trajectory.Trajectory` and an optional matplotlib
``Axes`` (or ``Figure``) to draw into, and returns what it drew on. Regions are shaded with
the same colors in every figure; accelerations are shown in g and angles in degrees, the
units of the thesis's figures. 3D scenarios have their own figures: the path in space with
the avoidance sphere (Figs. 22 and 30) and heading, elevation and the downrange, crossrange
and vertical velocities against time (Figs. 23-27).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..models.frames import flight_frame
from ..models.geometry import G0
from ..sim.guidance.planar import plane_frame
from .style import REGION_COLORS, REGION_NAMES

__all__ = [
    "plane_coordinates",
    "plot_replay",
    "plot_time_histories",
    "plot_time_histories_3d",
    "plot_trajectory",
    "plot_trajectory_3d",
]


def _axes(ax):
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    return ax


def plane_coordinates(scenario, points) -> tuple[np.ndarray, np.ndarray, tuple[str, str]]:
    """2-D coordinates of NED points in the plane of the maneuver, for plotting.

    Parameters
    ----------
    scenario : Scenario
        Fixes the plane.
    points : array_like (N, 3)
        NED points [m].

    Returns
    -------
    x, y : ndarray (N,)
        East and North (horizontal plane), distance along the commanded heading from the
        start and altitude ``-down`` (vertical plane), or distances from the start along the
        commanded direction and the avoidance side of
        :func:`~ccm_opt.sim.guidance.plane_frame` (3D: the avoidance plane seen face-on) [m].
    labels : tuple of str
        Axis labels.

    Examples
    --------
    >>> from ccm_opt.plots.replay_figures import plane_coordinates
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> x, y, labels = plane_coordinates(thesis_scenario(3), [[0.0, 0.0, 0.0]])
    >>> labels
    ('along commanded path [m]', 'towards avoidance side [m]')
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    if scenario.plane == "3d":
        tangent, side = plane_frame(scenario)
        rel = p - np.asarray(scenario.start)
        return (
            rel @ tangent,
            rel @ side,
            ("along commanded path [m]", "towards avoidance side [m]"),
        )
    if scenario.plane == "horizontal":
        return p[:, 1], p[:, 0], ("East [m]", "North [m]")
    tangent = np.asarray(scenario.velocity[:2], dtype=float)
    tangent /= np.linalg.norm(tangent)
    along = (p[:, :2] - np.asarray(scenario.start[:2])) @ tangent
    return along, -p[:, 2], ("Downrange [m]", "Altitude [m]")


def _label(traj) -> str:
    """What a title says of the flight: a CCM replay's maneuver, or a flight path's radius."""
    if hasattr(traj, "maneuver"):
        return f"{traj.maneuver} maneuver, {traj.form} form, r_sphere {traj.r_sphere:g} m"
    return f"flight path, clearance radius {traj.clearance_radius:g} m"


def _form(traj) -> str:
    return f"{traj.form} form" if hasattr(traj, "form") else "flight path"


def _plane_circle(ax, scenario, center, radius, **style):
    theta = np.linspace(0.0, 2 * np.pi, 361)
    cx, cy, _ = plane_coordinates(scenario, center)
    ax.plot(cx[0] + radius * np.cos(theta), cy[0] + radius * np.sin(theta), **style)


def plot_trajectory(traj, ax=None):
    """The flown path with the avoidance circle and the auxiliary arcs (Figs. 11 and 16).

    Parameters
    ----------
    traj : Trajectory
        A replay from :func:`~ccm_opt.sim.replay.simulate`.
    ax : matplotlib Axes, optional
        Where to draw (a new figure by default).

    Returns
    -------
    matplotlib Axes

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from ccm_opt.plots.replay_figures import plot_trajectory
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> from ccm_opt.sim.replay import simulate
    >>> plot_trajectory(simulate(thesis_scenario(1), dt=0.1)).get_xlabel()
    'East [m]'
    """
    ax = _axes(ax)
    sc = traj.scenario
    x, y, labels = plane_coordinates(sc, traj.position)
    for region in np.unique(traj.region):
        mask = traj.region == region
        ax.plot(
            x[mask],
            y[mask],
            color=REGION_COLORS[int(region)],
            lw=2,
            label=REGION_NAMES[int(region)],
        )
    start = np.asarray(sc.start)
    far = start + np.asarray(sc.velocity) * traj.t[-1]
    cx, cy, _ = plane_coordinates(sc, np.vstack([start, far]))
    ax.plot(cx, cy, ":", color="k", lw=1, label="commanded trajectory")
    center = np.asarray(sc.obstacle.center)
    if sc.obstacle.radius > 0:
        _plane_circle(ax, sc, center, sc.obstacle.radius, color="k", lw=1.5)
    ox, oy, _ = plane_coordinates(sc, center)
    ax.plot(ox, oy, "kx", label="obstacle")
    plan = getattr(traj, "plan", None)  # a CCM replay's; a flight path may have none
    if plan is not None and plan.needed:
        _plane_circle(
            ax,
            sc,
            plan.centers[1],
            plan.r_effective,
            color=REGION_COLORS[2],
            ls="--",
            lw=1,
            label="avoidance circle",
        )
        if traj.maneuver == "curvature":
            for k in (0, 2):
                _plane_circle(
                    ax, sc, plan.centers[k], plan.r2, color=REGION_COLORS[k + 1], ls=":", lw=1
                )
        dx, dy, _ = plane_coordinates(sc, plan.detection_point)
        ax.plot(dx, dy, "o", color=REGION_COLORS[1], label="detection")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{sc.name or 'scenario'}: {_label(traj)}")
    ax.legend(fontsize="small")
    return ax


def _shade(ax, traj):
    for region in (1, 2, 3):
        mask = traj.region == region
        if mask.any():
            t = traj.t[mask]
            ax.axvspan(t[0], t[-1], color=REGION_COLORS[region], alpha=0.12, lw=0)


def _velocity_components(traj):
    sc = traj.scenario
    tangent, side = plane_frame(sc)
    if sc.plane == "3d":
        return (traj.velocity @ tangent, "along commanded"), (traj.velocity @ side, "sideways")
    if sc.plane == "horizontal":
        return (traj.velocity @ tangent, "downrange"), (traj.velocity @ side, "crossrange")
    horizontal = np.hypot(traj.velocity[:, 0], traj.velocity[:, 1])
    return (horizontal, "downrange (horizontal)"), (-traj.velocity[:, 2], "vertical (up)")


def plot_time_histories(traj, fig=None):
    """Lateral acceleration, heading or elevation, and velocity components against time.

    The panels of Figs. 12-15 (horizontal plane) and 17-20 (vertical plane), each region
    shaded.

    Parameters
    ----------
    traj : Trajectory
        A replay.
    fig : matplotlib Figure, optional
        Where to draw (a new figure by default).

    Returns
    -------
    list of matplotlib Axes
        Four axes: a_lat [g], heading or elevation [deg], two velocity components [m/s].

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from ccm_opt.plots.replay_figures import plot_time_histories
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> from ccm_opt.sim.replay import simulate
    >>> len(plot_time_histories(simulate(thesis_scenario(2), dt=0.1)))
    4
    """
    import matplotlib.pyplot as plt

    if fig is None:
        fig = plt.figure(figsize=(9, 7))
    axes = fig.subplots(2, 2, sharex=True).ravel()
    t = traj.t
    angle = traj.plane_angle
    name = "heading" if traj.scenario.plane == "horizontal" else "elevation"
    (v1, n1), (v2, n2) = _velocity_components(traj)
    panels = [
        (traj.a_lat / G0, "lateral acceleration [g]"),
        (np.degrees(angle), f"{name} [deg]"),
        (v1, f"{n1} velocity [m/s]"),
        (v2, f"{n2} velocity [m/s]"),
    ]
    for ax, (values, label) in zip(axes, panels, strict=True):
        _shade(ax, traj)
        ax.plot(t, values, color="k", lw=1.2)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[2:]:
        ax.set_xlabel("time [s]")
    for event in traj.events:
        if event.heading_jump:
            axes[1].annotate(
                f"jump {np.degrees(event.heading_jump):+.1f} deg",
                (event.time, np.degrees(angle).mean()),
                fontsize="small",
            )
    return list(axes)


def plot_replay(traj, path=None):
    """One figure with the trajectory and the time histories; saved to ``path`` if given.

    Parameters
    ----------
    traj : Trajectory
        A replay; a 3D scenario gets :func:`plot_trajectory_3d` and
        :func:`plot_time_histories_3d`, a planar one :func:`plot_trajectory` and
        :func:`plot_time_histories`.
    path : str or Path, optional
        Image file to save the figure to.

    Returns
    -------
    matplotlib Figure

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from ccm_opt.plots.replay_figures import plot_replay
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> from ccm_opt.sim.replay import simulate
    >>> len(plot_replay(simulate(thesis_scenario(3), dt=0.1)).axes)
    7
    """
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(14, 7), layout="constrained")
    left, right = fig.subfigures(1, 2, width_ratios=[1, 1.3])
    if traj.scenario.plane == "3d":
        plot_trajectory_3d(traj, left.add_subplot(projection="3d"))
        plot_time_histories_3d(traj, right)
    else:
        plot_trajectory(traj, left.subplots())
        plot_time_histories(traj, right)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def _up(points):
    """NED points as (North, East, altitude) for 3D axes."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    return p[:, 0], p[:, 1], -p[:, 2]


def plot_trajectory_3d(trajs, ax=None, labels: Sequence[str] | None = None):
    """Paths in space with the avoidance sphere (Fig. 22; several paths as in Fig. 30).

    Parameters
    ----------
    trajs : Trajectory or sequence of Trajectory
        One replay (drawn by region) or several (one color each, e.g. the two forms, or the
        detection distances of Fig. 30).
    ax : matplotlib 3D Axes, optional
        Where to draw (``projection="3d"``; a new figure by default).
    labels : sequence of str, optional
        Legend entries for several paths (default: scenario name and form).

    Returns
    -------
    matplotlib Axes (3D)
        North and East on the horizontal axes, altitude ``-down`` up.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from ccm_opt.plots.replay_figures import plot_trajectory_3d
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> from ccm_opt.sim.replay import simulate
    >>> s = thesis_scenario(3)
    >>> ax = plot_trajectory_3d([simulate(s, dt=0.1), simulate(s, dt=0.1, form="thesis")])
    >>> ax.get_zlabel()
    'altitude [m]'
    """
    import matplotlib.pyplot as plt

    many = not hasattr(trajs, "position")
    trajs = list(trajs) if many else [trajs]
    if ax is None:
        ax = plt.figure(figsize=(8, 7)).add_subplot(projection="3d")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, traj in enumerate(trajs):
        if many:
            name = labels[k] if labels else f"{traj.scenario.name or 'scenario'} ({_form(traj)})"
            ax.plot(*_up(traj.position), color=colors[k % len(colors)], lw=2, label=name)
            continue
        for region in np.unique(traj.region):
            mask = traj.region == region
            ax.plot(
                *_up(traj.position[mask]),
                color=REGION_COLORS[int(region)],
                lw=2,
                label=REGION_NAMES[int(region)],
            )
    drawn = set()
    for traj in trajs:
        sc = traj.scenario
        key = (sc.obstacle.center, sc.r_sphere)
        if key in drawn:
            continue
        drawn.add(key)
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 37), np.linspace(0, np.pi, 19))
        c = np.asarray(sc.obstacle.center)
        sphere = c + sc.r_sphere * np.stack(
            [np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1
        )
        ax.plot_wireframe(
            sphere[..., 0], sphere[..., 1], -sphere[..., 2], color="0.6", lw=0.4, alpha=0.6
        )
        ax.plot(*_up(c), "kx")
        start = np.asarray(sc.start)
        line = np.vstack([start, start + np.asarray(sc.velocity) * traj.t[-1]])
        ax.plot(*_up(line), ":", color="k", lw=1)
        if getattr(traj, "plan", None) is not None:
            ax.plot(*_up(traj.plan.detection_point), "o", color=REGION_COLORS[1])
    everything = np.vstack([t.position for t in trajs])
    north, east, alt = _up(everything)
    spans = [np.ptp(north), np.ptp(east), np.ptp(alt)]
    ax.set_box_aspect([max(s, 1e-6 * max(spans)) for s in spans])
    ax.set_xlabel("North [m]")
    ax.set_ylabel("East [m]")
    ax.set_zlabel("altitude [m]")
    first = trajs[0]
    ax.set_title(
        f"{first.scenario.name or 'scenario'}: "
        + (f"r_sphere {first.r_sphere:g} m" if many else _label(first))
    )
    ax.legend(fontsize="small")
    return ax


def _heading_elevation_velocities(traj):
    """Heading and elevation [deg] and downrange, crossrange, up velocities [m/s] (3D)."""
    _, right, _ = flight_frame(traj.scenario.velocity)
    down_range = np.array([right[1], -right[0], 0.0])  # the commanded heading, horizontal
    v = traj.velocity
    return (
        np.degrees(np.unwrap(traj.heading)),
        np.degrees(traj.elevation),
        v @ down_range,
        v @ right,
        -v[:, 2],
    )


def plot_time_histories_3d(traj, fig=None):
    """Lateral acceleration, heading, elevation and velocities against time (Figs. 23-27).

    Parameters
    ----------
    traj : Trajectory
        A replay (any plane; meant for 3D).
    fig : matplotlib Figure, optional
        Where to draw (a new figure by default).

    Returns
    -------
    list of matplotlib Axes
        Six axes: a_lat [g], heading [deg] (Fig. 23), elevation [deg] (Fig. 24), and the
        downrange (along the commanded heading, Fig. 25), crossrange (to its right, Fig. 26)
        and vertical (up, Fig. 27) velocities [m/s], each region shaded.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from ccm_opt.plots.replay_figures import plot_time_histories_3d
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> from ccm_opt.sim.replay import simulate
    >>> len(plot_time_histories_3d(simulate(thesis_scenario(3), dt=0.1, form="thesis")))
    6
    """
    import matplotlib.pyplot as plt

    if fig is None:
        fig = plt.figure(figsize=(9, 9))
    axes = fig.subplots(3, 2, sharex=True).ravel()
    heading, elevation, down, cross, up = _heading_elevation_velocities(traj)
    panels = [
        (np.abs(traj.a_lat) / G0, "lateral acceleration [g]"),
        (heading, "heading [deg]"),
        (elevation, "elevation [deg]"),
        (down, "downrange velocity [m/s]"),
        (cross, "crossrange velocity [m/s]"),
        (up, "vertical velocity (up) [m/s]"),
    ]
    for ax, (values, label) in zip(axes, panels, strict=True):
        _shade(ax, traj)
        ax.plot(traj.t, values, color="k", lw=1.2)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[4:]:
        ax.set_xlabel("time [s]")
    axes[0].set_title(_form(traj), fontsize="small")
    return list(axes)
