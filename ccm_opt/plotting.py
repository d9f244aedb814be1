"""Figures of ccm_opt (matplotlib): the replayed maneuver as in the thesis's Figs. 11-20.

Every function takes a :class:`~ccm_opt.simulate.Trajectory` and an optional matplotlib
``Axes`` (or ``Figure``) to draw into, and returns what it drew on. Regions are shaded with
the same colours in every figure; accelerations are shown in g and angles in degrees, the
units of the thesis's figures.
"""

from __future__ import annotations

import numpy as np

from .geometry import G0
from .guidance import plane_frame

__all__ = [
    "REGION_COLORS",
    "plane_coordinates",
    "plot_replay",
    "plot_time_histories",
    "plot_trajectory",
]

REGION_COLORS = {0: "#4d4d4d", 1: "#1f77b4", 2: "#d62728", 3: "#2ca02c", 4: "#7f7f7f"}
"""Colour of each region: 0 cruise, 1-3 maneuver, 4 rejoined."""

_REGION_NAMES = {0: "cruise", 1: "region 1", 2: "region 2", 3: "region 3", 4: "rejoined"}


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
        East and North (horizontal plane), or distance along the commanded heading from the
        start and altitude ``-down`` (vertical plane) [m].
    labels : tuple of str
        Axis labels.
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    if scenario.plane == "horizontal":
        return p[:, 1], p[:, 0], ("East [m]", "North [m]")
    tangent = np.asarray(scenario.velocity[:2], dtype=float)
    tangent /= np.linalg.norm(tangent)
    along = (p[:, :2] - np.asarray(scenario.start[:2])) @ tangent
    return along, -p[:, 2], ("Downrange [m]", "Altitude [m]")


def _circle(ax, scenario, center, radius, **style):
    theta = np.linspace(0.0, 2 * np.pi, 361)
    cx, cy, _ = plane_coordinates(scenario, center)
    ax.plot(cx[0] + radius * np.cos(theta), cy[0] + radius * np.sin(theta), **style)


def plot_trajectory(traj, ax=None):
    """The flown path with the avoidance circle and the auxiliary arcs (Figs. 11 and 16).

    Parameters
    ----------
    traj : Trajectory
        A replay from :func:`~ccm_opt.simulate.simulate`.
    ax : matplotlib Axes, optional
        Where to draw (a new figure by default).

    Returns
    -------
    matplotlib Axes
    """
    ax = _axes(ax)
    sc = traj.scenario
    x, y, labels = plane_coordinates(sc, traj.position)
    for region in np.unique(traj.region):
        mask = traj.region == region
        ax.plot(x[mask], y[mask], color=REGION_COLORS[int(region)], lw=2,
                label=_REGION_NAMES[int(region)])  # fmt: skip
    start = np.asarray(sc.start)
    far = start + np.asarray(sc.velocity) * traj.t[-1]
    cx, cy, _ = plane_coordinates(sc, np.vstack([start, far]))
    ax.plot(cx, cy, ":", color="k", lw=1, label="commanded trajectory")
    center = np.asarray(sc.obstacle.center)
    if sc.obstacle.radius > 0:
        _circle(ax, sc, center, sc.obstacle.radius, color="k", lw=1.5)
    ox, oy, _ = plane_coordinates(sc, center)
    ax.plot(ox, oy, "kx", label="obstacle")
    plan = traj.plan
    if plan is not None and plan.needed:
        _circle(ax, sc, plan.centers[1], plan.r_effective, color=REGION_COLORS[2], ls="--",
                lw=1, label="avoidance circle")  # fmt: skip
        if traj.maneuver == "curvature":
            for k in (0, 2):
                _circle(ax, sc, plan.centers[k], plan.r2, color=REGION_COLORS[k + 1], ls=":",
                        lw=1)  # fmt: skip
        dx, dy, _ = plane_coordinates(sc, plan.detection_point)
        ax.plot(dx, dy, "o", color=REGION_COLORS[1], label="detection")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(
        f"{sc.name or 'scenario'}: {traj.maneuver} maneuver, r_sphere {traj.r_sphere:g} m"
    )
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
            axes[1].annotate(f"jump {np.degrees(event.heading_jump):+.1f} deg",
                             (event.time, np.degrees(angle).mean()), fontsize="small")  # fmt: skip
    return list(axes)


def plot_replay(traj, path=None):
    """One figure with the trajectory and the time histories; saved to ``path`` if given.

    Returns
    -------
    matplotlib Figure
    """
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(14, 7), layout="constrained")
    left, right = fig.subfigures(1, 2, width_ratios=[1, 1.3])
    plot_trajectory(traj, left.subplots())
    plot_time_histories(traj, right)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
