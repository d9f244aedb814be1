"""Study figures (matplotlib): the radius optimisation, the joint problem, CCM against the
optimal trajectory, sweeps; and the figure set written by ``ccm-opt figures``.

The replay of one scenario (Figs. 11-20) is drawn by :mod:`ccm_opt.plotting`; this module
draws the studies built on it, every figure computed from the public API when it is called:

* the avoidance-zone optimisation of Sec. 6.4.3.1: trajectories for several detection
  distances in 2D and 3D (Figs. 29-30), the trajectory between the smallest and largest
  admissible zones (Fig. 31), lateral accelerations (Fig. 32) and the speed study
  (Figs. 33-34); Tables 5 and 7 with their bounds, active constraints and multipliers;
* the joint speed-radius problem of Sec. 6.4.2: the cost over (V, R_sphere), direct
  experimentation against Ipopt, the energy/time Pareto front;
* the CCM maneuver against the optimal avoidance trajectory, and sweep heat maps.

The conventions are those of :mod:`ccm_opt.plotting`: accelerations in g, angles in degrees,
lengths in m; the regions keep :data:`~ccm_opt.plotting.REGION_COLORS` everywhere (a switch
marker has the colour of the region it enters, an acceleration of region 2 the colour of
region 2); the admissible range of radii is :data:`LIMIT_COLOR`, infeasible cases
:data:`INFEASIBLE_COLOR`, and each avoidance variant keeps its :data:`VARIANT_COLORS`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .errors import InvalidParameterError
from .geometry import G0
from .plotting import REGION_COLORS, plot_replay

__all__ = [
    "FIGURES",
    "INFEASIBLE_COLOR",
    "LIMIT_COLOR",
    "VARIANT_COLORS",
    "add_figures_command",
    "plot_avoidance_zone_limits",
    "plot_ccm_vs_optimal",
    "plot_cost_curves",
    "plot_detection_distance_accelerations",
    "plot_detection_distance_study",
    "plot_experiment_vs_ipopt",
    "plot_joint_landscape",
    "plot_maneuver_variants",
    "plot_optimality_gap",
    "plot_pareto_front",
    "plot_radius_optimisation",
    "plot_speed_study",
    "plot_sweep_heatmap",
    "run_figures_command",
    "write_figures",
]

LIMIT_COLOR = "#8c564b"
"""The admissible range of avoidance radii [R_min, R_max] and its bounding circles."""

INFEASIBLE_COLOR = "#bdbdbd"
"""Cases with no admissible radius (the thesis's "No Solution"), and the a_max lines."""

VARIANT_COLORS = {
    "curvature": "#000000",
    "sharp": "#ff7f0e",
    "ccm_thesis": "#ff7f0e",
    "ccm_energy": "#9467bd",
    "optimal": "#000000",
}
"""Colour of each avoidance variant when several are overlaid."""

_VARIANT_LABELS = {
    "curvature": "curvature maneuver (Ch. 4)",
    "sharp": "sharp turn (Eq. 4.1)",
    "ccm_thesis": "CCM, thesis radius (Eq. 6.14)",
    "ccm_energy": "CCM, energy radius (Eq. 6.8)",
    "optimal": "optimal avoidance",
}
_FAMILY_CMAP = "plasma"  # the cases of a study (dd or V); kept off the region colours
_OBSTACLE_AT = 1100.0  # Sec. 6.4.3.1: "the obstacle is on [1100 0 0] m"


# --------------------------------------------------------------------------- helpers
def _figure(figsize):
    import matplotlib.pyplot as plt

    return plt.figure(figsize=figsize, layout="constrained")


def _family_colors(n: int) -> list:
    import matplotlib

    cmap = matplotlib.colormaps[_FAMILY_CMAP]
    return [cmap(x) for x in np.linspace(0.0, 0.8, n)] if n > 1 else [cmap(0.0)]


def _track(scenario, points) -> tuple[np.ndarray, np.ndarray]:
    """Along-track and cross-track coordinates of NED points in the plane of the maneuver."""
    from .guidance import plane_frame

    tangent, side = plane_frame(scenario)
    rel = np.atleast_2d(np.asarray(points, dtype=float)) - np.asarray(scenario.start)
    return rel @ tangent, rel @ side


def _track_labels(scenario) -> tuple[str, str]:
    side = "right of the heading" if scenario.plane == "horizontal" else "up"
    return "along-track [m]", f"cross-track, {side} [m]"


def _circle(ax, scenario, center, radius, **style):
    theta = np.linspace(0.0, 2 * np.pi, 361)
    x, y = _track(scenario, center)
    ax.plot(x[0] + radius * np.cos(theta), y[0] + radius * np.sin(theta), **style)


def _frame(ax, scenario, trajs, margin=0.15):
    """Equal axes around the maneuvers of ``trajs`` (detection to rejoin, with a margin)."""
    ends = []
    for traj in trajs:
        inside = (traj.region >= 1) & (traj.region <= 3)
        if inside.any():
            ends.extend(_track(scenario, traj.position[inside][[0, -1]])[0])
    if ends:
        lo, hi = min(ends), max(ends)
        pad = margin * (hi - lo)
        ax.set_xlim(lo - pad, hi + pad)
    ax.set_aspect("equal", adjustable="box")


def _switch_markers(ax, traj, x, y, label=True):
    """A marker at each region switch, in the colour of the region entered."""
    for k, event in enumerate(e for e in traj.events if e.region_to != e.region_from):
        i = int(np.searchsorted(traj.t, event.time, side="right")) - 1
        xi = x(traj, i) if callable(x) else x[i]
        yi = y(traj, i) if callable(y) else y[i]
        name = f"enters {'rejoined' if event.region_to == 4 else f'region {event.region_to}'}"
        ax.plot(xi, yi, "o", ms=5, color=REGION_COLORS[event.region_to], zorder=5,
                label=name if label and k < 4 else None)  # fmt: skip


def _study_scenario(speed, detection_distance, obstacle_radius, a_max_g):
    """A case of Sec. 6.4.3.1: from the origin along north, the obstacle at 1100 m north,
    the radius chosen by :func:`ccm_opt.optimize_radius`."""
    from .scenario import Obstacle, Scenario, Vehicle

    return Scenario(
        (0.0, 0.0, 0.0),
        (float(speed), 0.0, 0.0),
        Obstacle((_OBSTACLE_AT, 0.0, 0.0), float(obstacle_radius)),
        "optimal",
        float(detection_distance),
        vehicle=Vehicle(a_max=a_max_g * G0),
        name=f"V {speed:g} m/s, dd {detection_distance:g} m",
    )


def _fly_study(speeds, detection_distances, obstacle_radius, a_max_g):
    from .simulate import simulate

    out = []
    for v, dd in zip(speeds, detection_distances, strict=True):
        sc = _study_scenario(v, dd, obstacle_radius, a_max_g)
        out.append(simulate(sc, dt=2 * dd / v / 400))
    return out


def _paths(ax, trajs, labels, limits=False):
    colors = _family_colors(len(trajs))
    for k, (traj, label, color) in enumerate(zip(trajs, labels, colors, strict=True)):
        sc = traj.scenario
        x, y = _track(sc, traj.position)
        ax.plot(x, y, color=color, lw=1.8, label=label)
        _circle(ax, sc, traj.plan.centers[1], traj.r_sphere, color=color, ls=":", lw=1.2)
        if limits:
            sol = sc.radius_solution
            for r in (sol.r_min, sol.r_max):
                _circle(ax, sc, sc.obstacle.center, r, color=color, lw=0.6, alpha=0.8)
        _switch_markers(ax, traj, x, y, label=k == len(trajs) - 1)
    sc = trajs[0].scenario
    ox, oy = _track(sc, sc.obstacle.center)
    _circle(ax, sc, sc.obstacle.center, sc.obstacle.radius, color="k", lw=1.5)
    ax.plot(ox, oy, "kx", label=f"obstacle (radius {sc.obstacle.radius:g} m)")
    xl = _track_labels(sc)
    ax.set_xlabel(xl[0])
    ax.set_ylabel(xl[1])
    _frame(ax, sc, trajs)
    ax.grid(alpha=0.3)


def _accelerations(ax, trajs, labels):
    colors = _family_colors(len(trajs))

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
def plot_maneuver_variants(scenario, maneuvers=("curvature", "sharp"), dt: float = 0.01):
    """The sharp turn (Eq. 4.1) against the curvature maneuver (Ch. 4) on one scenario.

    Parameters
    ----------
    scenario : Scenario
        The encounter (e.g. ``ccm_opt.thesis.scenario(1)``, Table 1).
    maneuvers : sequence of {"curvature", "sharp"}, default ("curvature", "sharp")
        The variants to fly and overlay; the regions of the first are shaded.
    dt : float, default 0.01
        Output step of the replays [s].

    Returns
    -------
    matplotlib Figure
        The paths in the plane of the maneuver, the lateral acceleration [g] and the flight
        direction in the plane [deg] against time. The sharp turn's instantaneous heading
        changes are the steps of the angle panel (impulses, absent from a_lat).

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.figures import plot_maneuver_variants
    >>> fig = plot_maneuver_variants(thesis.scenario(1))
    >>> len(fig.axes)
    3
    """
    from .simulate import simulate

    trajs = {m: simulate(scenario, m, dt=dt) for m in maneuvers}
    fig = _figure((13, 5.5))
    grid = fig.add_gridspec(2, 2, width_ratios=[1.1, 1])
    ax_path = fig.add_subplot(grid[:, 0])
    ax_acc = fig.add_subplot(grid[0, 1])
    ax_ang = fig.add_subplot(grid[1, 1], sharex=ax_acc)
    for k, (m, traj) in enumerate(trajs.items()):
        style = dict(color=VARIANT_COLORS[m], lw=1.6, ls="-" if k == 0 else "--")
        x, y = _track(scenario, traj.position)
        met = traj.metrics()
        label = (f"{_VARIANT_LABELS[m]}: peak {met.peak_a_lat_max / G0:.2f} g, "
                 f"{met.maneuver_duration:.2f} s")  # fmt: skip
        ax_path.plot(x, y, label=label, **style)
        _switch_markers(ax_path, traj, x, y, label=k == 0)
        ax_acc.plot(traj.t, traj.a_lat / G0, **style)
        ax_ang.plot(traj.t, np.degrees(traj.plane_angle), **style)
    first = next(iter(trajs.values()))
    plan = first.plan
    _circle(ax_path, scenario, plan.centers[1], plan.r_effective, color=REGION_COLORS[2],
            ls=":", lw=1, label=f"avoidance circle, r_sphere {scenario.r_sphere:g} m")  # fmt: skip
    ox, oy = _track(scenario, scenario.obstacle.center)
    ax_path.plot(ox, oy, "kx", label="obstacle")
    labels = _track_labels(scenario)
    ax_path.set(xlabel=labels[0], ylabel=labels[1], title="path in the plane of the maneuver")
    _frame(ax_path, scenario, list(trajs.values()), margin=0.3)
    fig.legend(*ax_path.get_legend_handles_labels(), fontsize="small", ncol=4,
               loc="outside lower center")  # fmt: skip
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
    fig.suptitle(f"{scenario.name or 'scenario'}: sharp turn against curvature maneuver "
                 f"(regions shaded for the {maneuvers[0]} maneuver)")  # fmt: skip
    return fig


# --------------------------------------------------------------------------- Sec. 6.4.3.1
def plot_detection_distance_study(
    detection_distances=(300.0, 500.0, 1000.0),
    speed: float = 75.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
    view: str = "2d",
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

    Returns
    -------
    matplotlib Figure
        Paths coloured by case, each optimised avoidance zone dotted in its colour.

    Raises
    ------
    InvalidParameterError
        For another ``view``, or a case without an admissible radius.

    Examples
    --------
    >>> from ccm_opt.figures import plot_detection_distance_study
    >>> fig = plot_detection_distance_study((300.0, 500.0))
    >>> fig.axes[0].get_xlabel()
    'along-track [m]'
    """
    if view not in ("2d", "3d"):
        raise InvalidParameterError("view", view, "must be '2d' or '3d'")
    dds = [float(d) for d in detection_distances]
    trajs = _fly_study([speed] * len(dds), dds, obstacle_radius, a_max_g)
    labels = [f"dd {dd:g} m: r_sphere {t.r_sphere:.1f} m"
              for dd, t in zip(dds, trajs, strict=True)]  # fmt: skip
    title = (f"Trajectories for different detection distances (V {speed:g} m/s, "
             f"r_obstacle {obstacle_radius:g} m, a_max {a_max_g:g} g)")  # fmt: skip
    if view == "2d":
        fig = _figure((11, 4.8))
        ax = fig.add_subplot()
        _paths(ax, trajs, labels)
        ax.legend(fontsize="small", ncol=2)
        ax.set_title(title + ", Fig. 29")
        return fig
    fig = _figure((10, 6.5))
    ax = fig.add_subplot(projection="3d")
    inside = [t.position[(t.region >= 1) & (t.region <= 3)] for t in trajs]
    north = np.concatenate([p[:, 0] for p in inside])
    reach = 1.15 * max(t.r_sphere for t in trajs)
    pad = 0.1 * (north.max() - north.min())
    lo, hi = north.min() - pad, north.max() + pad
    theta = np.linspace(0, 2 * np.pi, 181)
    for traj, label, color in zip(trajs, labels, _family_colors(len(trajs)), strict=True):
        p = traj.position[(traj.position[:, 0] >= lo) & (traj.position[:, 0] <= hi)]
        ax.plot(p[:, 0], p[:, 1], -p[:, 2], color=color, lw=1.8, label=label)
        c = traj.plan.centers[1]
        ax.plot(c[0] + traj.r_sphere * np.cos(theta), c[1] + traj.r_sphere * np.sin(theta),
                np.full_like(theta, -c[2]), color=color, ls=":", lw=1)  # fmt: skip
    sc = trajs[0].scenario
    u, w = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
    r, c = sc.obstacle.radius, np.asarray(sc.obstacle.center)
    ax.plot_wireframe(c[0] + r * np.cos(u) * np.sin(w), c[1] + r * np.sin(u) * np.sin(w),
                      -c[2] + r * np.cos(w), color="k", lw=0.4)  # fmt: skip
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
):
    """The trajectory with the smallest and largest admissible avoidance zones (Fig. 31).

    Parameters
    ----------
    detection_distance, speed, obstacle_radius, a_max_g : float
        dd [m], V [m/s], r_obstacle [m] and a_max [g] (Fig. 31: 300, 75, 50, 5).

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
    >>> from ccm_opt.figures import plot_avoidance_zone_limits
    >>> fig = plot_avoidance_zone_limits()
    >>> "R_min" in fig.axes[0].get_title()
    True
    """
    from matplotlib.patches import Annulus

    (traj,) = _fly_study([speed], [detection_distance], obstacle_radius, a_max_g)
    sc, sol = traj.scenario, traj.scenario.radius_solution
    fig = _figure((11, 5))
    ax = fig.add_subplot()
    ox, oy = _track(sc, sc.obstacle.center)
    ax.add_patch(Annulus((ox[0], oy[0]), sol.r_max, sol.r_max - sol.r_min, color=LIMIT_COLOR,
                         alpha=0.12, lw=0, label="admissible avoidance zones"))  # fmt: skip
    for r, ls, name in ((sol.r_min, "-.", "R_min"), (sol.r_max, "-", "R_max")):
        _circle(ax, sc, sc.obstacle.center, r, color=LIMIT_COLOR, ls=ls, lw=1.5,
                label=f"{name} = {r:.1f} m")  # fmt: skip
    x, y = _track(sc, traj.position)
    ax.plot(x, y, color="k", lw=1.8, label="trajectory")
    _circle(ax, sc, sc.obstacle.center, traj.r_sphere, color=REGION_COLORS[2], ls=":", lw=1.5,
            label=f"avoidance zone r_sphere = {traj.r_sphere:.1f} m ({sol.active})")  # fmt: skip
    _circle(ax, sc, sc.obstacle.center, sc.obstacle.radius, color="k", lw=1.5)
    _switch_markers(ax, traj, x, y)
    ax.plot(ox, oy, "kx", label=f"obstacle (radius {sc.obstacle.radius:g} m)")
    labels = _track_labels(sc)
    ax.set(xlabel=labels[0], ylabel=labels[1])
    _frame(ax, sc, [traj], margin=0.3)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.02, 0.5))
    ax.set_title(f"Trajectory and avoidance-zone limits R_min, R_max (dd {detection_distance:g}"
                 f" m, V {speed:g} m/s), Fig. 31")  # fmt: skip
    return fig


def plot_detection_distance_accelerations(
    detection_distances=(300.0, 500.0, 1000.0),
    speed: float = 75.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
):
    """Lateral acceleration against time for several detection distances (Fig. 32).

    Parameters
    ----------
    detection_distances : sequence of float, default (300, 500, 1000)
        dd [m].
    speed, obstacle_radius, a_max_g : float
        V [m/s], r_obstacle [m], a_max [g].

    Returns
    -------
    matplotlib Figure
        Signed lateral acceleration [g] from detection, one line per case, switches marked
        in the colour of the region entered, +-a_max dashed.

    Raises
    ------
    InvalidParameterError
        For a case without an admissible radius.

    Examples
    --------
    >>> from ccm_opt.figures import plot_detection_distance_accelerations
    >>> fig = plot_detection_distance_accelerations((300.0, 1000.0))
    >>> fig.axes[0].get_ylabel()
    'lateral acceleration [g]'
    """
    dds = [float(d) for d in detection_distances]
    trajs = _fly_study([speed] * len(dds), dds, obstacle_radius, a_max_g)
    fig = _figure((10, 4.5))
    ax = fig.add_subplot()
    _accelerations(ax, trajs, [f"dd {dd:g} m" for dd in dds])
    ax.legend(fontsize="small", ncol=2)
    ax.set_title(f"Lateral acceleration for different detection distances (V {speed:g} m/s), "
                 "Fig. 32")  # fmt: skip
    return fig


def plot_speed_study(
    speeds=(20.0, 40.0, 60.0, 70.0),
    detection_distance: float = 200.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
):
    """Trajectories with their avoidance-zone limits, and accelerations, for several speeds
    (Figs. 33-34).

    Parameters
    ----------
    speeds : sequence of float, default (20, 40, 60, 70)
        V [m/s] (Table 6's feasible ones are 20-70).
    detection_distance, obstacle_radius, a_max_g : float
        dd [m], r_obstacle [m], a_max [g] (Table 6: 200, 50, 5).

    Returns
    -------
    matplotlib Figure
        Left: the paths (the same for every speed: the optimal radius 0.5235 dd does not
        depend on V) with each speed's R_min and R_max as thin circles in its colour
        (Fig. 33). Right: the lateral acceleration against time since detection (Fig. 34):
        the slower, the longer the maneuver.

    Raises
    ------
    InvalidParameterError
        For a speed without an admissible radius.

    Examples
    --------
    >>> from ccm_opt.figures import plot_speed_study
    >>> fig = plot_speed_study((20.0, 70.0))
    >>> len(fig.axes)
    2
    """
    vs = [float(v) for v in speeds]
    trajs = _fly_study(vs, [detection_distance] * len(vs), obstacle_radius, a_max_g)
    labels = [f"V {v:g} m/s" for v in vs]
    fig = _figure((14, 5))
    ax_path, ax_acc = fig.subplots(1, 2, width_ratios=[1.2, 1])
    _paths(ax_path, trajs, labels, limits=True)
    ax_path.set_title("paths; thin circles: R_min and R_max of each speed (Fig. 33)")
    ax_path.legend(fontsize="small", ncol=2, loc="lower left")
    _accelerations(ax_acc, trajs, labels)
    ax_acc.set_title("lateral acceleration (Fig. 34)")
    ax_acc.legend(fontsize="small", ncol=2)
    fig.suptitle(f"Different speeds at dd {detection_distance:g} m (r_obstacle "
                 f"{obstacle_radius:g} m, a_max {a_max_g:g} g)")  # fmt: skip
    return fig


def _infeasible_spans(x, ok) -> list[tuple[float, float]]:
    """Intervals of ``x`` without a solution, widened by half a step."""
    spans, start = [], None
    half = 0.5 * (x[1] - x[0]) if len(x) > 1 else 0.5
    for xi, good in zip(x, ok, strict=True):
        if not good and start is None:
            start = xi
        if good and start is not None:
            spans.append((start - half, xi - half))
            start = None
    if start is not None:
        spans.append((start - half, x[-1]))
    return spans


def plot_radius_optimisation(table: int = 5, n_points: int = 181):
    """Tables 5 or 7 as curves: radius and bounds, accelerations, active constraints and
    multipliers across the grid, the thesis's printed rows on top.

    Parameters
    ----------
    table : {5, 7}, default 5
        Table 5 (detection distance 100-1000 m at 75 m/s) or Table 7 (speed 20-100 m/s at
        dd = 200 m), with Tables 4 and 6's r_obstacle = 50 m and a_max = 5 g.
    n_points : int, default 181
        Points of the continuous curves (solved in one batch by
        :func:`ccm_opt.optimize_radius_batch`).

    Returns
    -------
    matplotlib Figure
        Three panels against the table's parameter: the optimal radius inside the admissible
        range [R_min, R_max] (no range: shaded as infeasible), the region-2 and region-1/3
        accelerations [g] with a_max, and the multipliers lambda_1 (lower bound) and
        lambda_2 (upper bound) of Eq. 6.14 [g^2/m] with the active bound marked.

    Raises
    ------
    InvalidParameterError
        For a table other than 5 or 7.

    Examples
    --------
    >>> from ccm_opt.figures import plot_radius_optimisation
    >>> fig = plot_radius_optimisation(7, n_points=41)
    >>> len(fig.axes)
    3
    """
    from .optimize import optimize_radius_batch
    from .thesis import TABLE4, TABLE5, TABLE6, TABLE7

    if table not in (5, 7):
        raise InvalidParameterError("table", table, "the result tables are 5 and 7")
    p, rows = (TABLE4, TABLE5) if table == 5 else (TABLE6, TABLE7)
    key = "detection_distance" if table == 5 else "speed"
    x = np.linspace(p[key][0], p[key][-1], n_points)
    a_max = p["a_max_g"] * G0
    if table == 5:
        sol = optimize_radius_batch(p["speed"], x, p["obstacle_radius"], a_max)
    else:
        sol = optimize_radius_batch(x, p["detection_distance"], p["obstacle_radius"], a_max)
    ok = sol["feasible"].to_numpy()

    def shown(column, scale=1.0):
        return np.where(ok, sol[column].to_numpy() / scale, np.nan)

    fig = _figure((14, 4.6))
    ax_r, ax_a, ax_m = fig.subplots(1, 3)
    ax_r.fill_between(x, shown("r_min"), shown("r_max"), color=LIMIT_COLOR, alpha=0.15, lw=0,
                      label="admissible [R_min, R_max]")  # fmt: skip
    ax_r.plot(x, shown("r_min"), color=LIMIT_COLOR, ls="-.", lw=1)
    ax_r.plot(x, shown("r_max"), color=LIMIT_COLOR, lw=1)
    ax_r.plot(x, shown("r_sphere"), color="k", lw=1.6, label="r_sphere (Ipopt)")
    ax_a.plot(x, shown("a_region2", G0), color=REGION_COLORS[2], lw=1.6, label="region 2")
    ax_a.plot(x, shown("a_region13", G0), color=REGION_COLORS[1], lw=1.6,
              label="regions 1 & 3")  # fmt: skip
    ax_a.axhline(p["a_max_g"], color=INFEASIBLE_COLOR, ls="--", lw=1, label="a_max")
    for col, name, ls in (("lambda_lower", "lambda_1 (R >= R_min)", "-."),
                          ("lambda_upper", "lambda_2 (R <= R_max)", "-")):  # fmt: skip
        ax_m.plot(x, shown(col, G0**2), color=LIMIT_COLOR, ls=ls, lw=1.6, label=name)
    for state, marker in (("lower", "v"), ("upper", "^")):
        sel = (sol["active"] == state).to_numpy()
        if sel.any():
            ax_m.plot(x[sel], np.zeros(sel.sum()), marker, color=LIMIT_COLOR, ms=4, ls="none",
                      label=f"active: {state} bound")  # fmt: skip
    printed = [(k, r) for k, r in rows.items() if r is not None]
    tx = np.array([k for k, _ in printed], dtype=float)
    tr = np.array([r for _, r in printed], dtype=float)
    ax_r.plot(tx, tr[:, 2], "o", mfc="none", color="k", label="thesis r_sphere")
    ax_r.plot(tx, tr[:, 0], "_", color=LIMIT_COLOR, ms=10, mew=2, label="thesis min / max")
    ax_r.plot(tx, tr[:, 1], "_", color=LIMIT_COLOR, ms=10, mew=2)
    ax_a.plot(tx, tr[:, 3], "o", mfc="none", color=REGION_COLORS[2], label="thesis")
    ax_a.plot(tx, tr[:, 4], "o", mfc="none", color=REGION_COLORS[1])
    unit = "detection distance dd [m]" if table == 5 else "speed V [m/s]"
    for ax in (ax_r, ax_a, ax_m):
        for k, (a, b) in enumerate(_infeasible_spans(x, ok)):
            ax.axvspan(a, b, color=INFEASIBLE_COLOR, alpha=0.35, lw=0,
                       label="no solution" if k == 0 else None)  # fmt: skip
        ax.set_xlabel(unit)
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    ax_r.set(ylabel="radius [m]", title="avoidance radius and its bounds (Eq. 6.13)")
    ax_a.set(ylabel="lateral acceleration [g]", title="accelerations (Eq. 3.6)")
    ax_m.set(ylabel="multiplier [g^2/m]", title="multipliers of the radius bounds (Eq. 6.14)")
    fixed = f"V {p['speed']:g} m/s" if table == 5 else f"dd {p['detection_distance']:g} m"
    none = ", ".join(f"{k:g}" for k, r in rows.items() if r is None)
    fig.suptitle(f"Table {table}: avoidance-zone optimisation ({fixed}, r_obstacle "
                 f"{p['obstacle_radius']:g} m, a_max {p['a_max_g']:g} g); thesis rows as "
                 f"circles, 'No Solution' at {none}")  # fmt: skip
    return fig


def plot_cost_curves(
    speed: float = 75.0,
    detection_distance: float = 300.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
):
    """The thesis cost (Eq. 6.14) and the energy integral (Eq. 6.8) against the radius.

    Parameters
    ----------
    speed, detection_distance, obstacle_radius, a_max_g : float
        V [m/s], dd [m], r_obstacle [m], a_max [g].

    Returns
    -------
    matplotlib Figure
        Both costs over ``(r_obstacle, dd)``, the admissible range shaded, each objective's
        optimum (:func:`ccm_opt.optimize_radius`) marked: the thesis cost has an interior
        minimum near 0.5235 dd, the energy grows with the radius and takes R_min.

    Examples
    --------
    >>> from ccm_opt.figures import plot_cost_curves
    >>> fig = plot_cost_curves()
    >>> len(fig.axes)
    2
    """
    from . import geometry
    from .optimize import optimize_radius

    rs = np.linspace(obstacle_radius * 1.001, detection_distance * 0.999, 400)
    a_max = a_max_g * G0
    curves = {
        "thesis": (geometry.pointwise_cost(speed, detection_distance, rs) / G0**2,
                   "L (Eq. 6.14) [g^2]", VARIANT_COLORS["ccm_thesis"]),
        "energy": (geometry.energy_integral(speed, detection_distance, rs) / G0**2,
                   "J (Eq. 6.8) [g^2 s]", VARIANT_COLORS["ccm_energy"]),
    }  # fmt: skip
    fig = _figure((12, 4.3))
    for ax, (objective, (values, label, color)) in zip(fig.subplots(1, 2), curves.items(),
                                                       strict=True):  # fmt: skip
        sol = optimize_radius(speed, detection_distance, obstacle_radius, a_max,
                              objective=objective)  # fmt: skip
        if sol.feasible:
            ax.axvspan(sol.r_min, sol.r_max, color=LIMIT_COLOR, alpha=0.15, lw=0,
                       label=f"admissible [{sol.r_min:.1f}, {sol.r_max:.1f}] m")  # fmt: skip
        ax.plot(rs, values, color=color, lw=1.8, label=label)
        if sol.feasible:
            ax.plot(sol.r_sphere, np.interp(sol.r_sphere, rs, values), "*", color=color, ms=13,
                    mec="k", label=f"optimum {sol.r_sphere:.1f} m ({sol.active})")  # fmt: skip
        ax.set(xlabel="avoidance radius r_sphere [m]", ylabel=label, yscale="log",
               title=f"objective {objective!r}")  # fmt: skip
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize="small")
    fig.suptitle(f"Cost against radius: V {speed:g} m/s, dd {detection_distance:g} m, "
                 f"r_obstacle {obstacle_radius:g} m, a_max {a_max_g:g} g")  # fmt: skip
    return fig


# --------------------------------------------------------------------------- Sec. 6.4.2
def plot_joint_landscape(
    detection_distance: float = 200.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
    v_stall: float = 20.0,
    v_max: float = 200.0,
    n: int = 161,
):
    """The thesis cost over (V, R_sphere) with the infeasible region, the fixed-speed
    optimum of each speed and the joint optimum on V = V_stall (Sec. 6.4.2).

    Parameters
    ----------
    detection_distance, obstacle_radius, a_max_g : float
        dd [m], r_obstacle [m], a_max [g].
    v_stall, v_max : float
        The speed limits [m/s] (the thesis's 20 and 200).
    n : int, default 161
        Grid points per axis.

    Returns
    -------
    matplotlib Figure
        Contours of log10 L [g^2]; cases beyond a limit (Eqs. 6.9-6.13) hatched; the radius
        :func:`ccm_opt.optimize_radius` picks at each feasible speed; the joint optimum of
        :func:`ccm_opt.optimize_speed_and_radius` with its multiplier lambda_3.

    Examples
    --------
    >>> from ccm_opt.figures import plot_joint_landscape
    >>> fig = plot_joint_landscape(n=41)
    >>> fig.axes[0].get_xlabel()
    'speed V [m/s]'
    """
    from . import geometry
    from .joint import optimize_speed_and_radius
    from .optimize import optimize_radius_batch

    a_max = a_max_g * G0
    v = np.linspace(v_stall, v_max, n)
    r = np.linspace(obstacle_radius, detection_distance * 0.999, n)
    vv, rr = np.meshgrid(v, r)
    cost = geometry.pointwise_cost(vv, detection_distance, rr) / G0**2
    lo, hi, _, _ = geometry.radius_bounds(vv, detection_distance, obstacle_radius, a_max)
    feasible = (rr >= lo - 1e-9) & (rr <= hi + 1e-9)
    fig = _figure((10, 5.5))
    ax = fig.add_subplot()
    log = np.log10(cost)
    levels = np.arange(np.floor(log.min()), np.ceil(log.max()) + 0.01, 0.25)
    cs = ax.contourf(vv, rr, log, levels=levels, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="log10 L [g^2] (Eq. 6.14)")
    ax.contourf(vv, rr, (~feasible).astype(float), levels=[0.5, 1.5], colors="none",
                hatches=["//"])  # fmt: skip
    ax.contour(vv, rr, feasible.astype(float), levels=[0.5], colors=[LIMIT_COLOR],
               linewidths=1.5)  # fmt: skip
    sol = optimize_radius_batch(v, detection_distance, obstacle_radius, a_max)
    ok = sol["feasible"].to_numpy()
    ax.plot(v[ok], sol["r_sphere"][ok], color="w", lw=2, label="optimal radius at each speed")
    joint = optimize_speed_and_radius(detection_distance, obstacle_radius, a_max, v_stall, v_max)
    ax.plot(joint.speed, joint.r_sphere, "*", color="w", mec="k", ms=18,
            label=f"joint optimum V {joint.speed:.1f} m/s, R {joint.r_sphere:.1f} m, "
                  f"lambda_3 {joint.multipliers.v_stall:.3g}")  # fmt: skip
    ax.plot([], [], color=LIMIT_COLOR, label="edge of the admissible region (Eq. 6.13)")
    ax.fill_between([], [], hatch="//", facecolor="none", label="beyond a limit")
    ax.set(xlabel="speed V [m/s]", ylabel="avoidance radius r_sphere [m]",
           title=f"Joint speed-radius problem (dd {detection_distance:g} m, r_obstacle "
                 f"{obstacle_radius:g} m, a_max {a_max_g:g} g): the optimum is on "
                 "V_stall")  # fmt: skip
    ax.legend(fontsize="small", loc="upper right")
    return fig


def plot_experiment_vs_ipopt(result):
    """Direct experimentation (simulated cases) against Ipopt's radius, speed by speed.

    Parameters
    ----------
    result : ExperimentResult
        From :func:`ccm_opt.direct_experimentation`.

    Returns
    -------
    matplotlib Figure
        The measured cost of every simulated radius (joined: within the limits; faint: beyond
        a limit), the grid's best radius (square) and, for the thesis cost,
        :func:`ccm_opt.optimize_radius`'s optimum (star) for each speed.

    Examples
    --------
    >>> import numpy as np, ccm_opt
    >>> from ccm_opt.figures import plot_experiment_vs_ipopt
    >>> res = ccm_opt.direct_experimentation([40.0, 60.0], np.arange(60.0, 181.0, 20.0),
    ...                                      200.0, 50.0, 5 * ccm_opt.G0)
    >>> fig = plot_experiment_vs_ipopt(res)
    >>> fig.axes[0].get_xlabel()
    'avoidance radius r_sphere [m]'
    """
    from .optimize import optimize_radius

    cases = result.cases
    thesis_cost = result.objective == "thesis"
    scale = G0**2 if thesis_cost else 1.0
    unit = "L [g^2]" if thesis_cost else f"{result.objective} cost [SI]"
    fig = _figure((10, 5))
    ax = fig.add_subplot()
    speeds = sorted(cases["speed"].unique())
    for speed, color in zip(speeds, _family_colors(len(speeds)), strict=True):
        c = cases[cases["speed"] == speed]
        ok = c["feasible"].to_numpy()
        ax.plot(c["r_sphere"][ok], c["cost"][ok] / scale, ".-", color=color, ms=4, lw=1,
                label=f"V {speed:g} m/s")  # fmt: skip
        ax.plot(c["r_sphere"][~ok], c["cost"][~ok] / scale, ".", color=color, alpha=0.25, ms=3)
        best = c[c["best"]]
        if len(best):
            ax.plot(best["r_sphere"], best["cost"] / scale, "s", color=color, mfc="none", ms=9)
        if thesis_cost:
            sol = optimize_radius(speed, result.detection_distance, result.obstacle_radius,
                                  result.a_max)  # fmt: skip
            if sol.feasible:
                ax.plot(sol.r_sphere, sol.cost / scale, "*", color=color, mec="k", ms=13)
    ax.plot([], [], "s", color="k", mfc="none", label="best simulated radius")
    if thesis_cost:
        ax.plot([], [], "*", color="w", mec="k", ms=12, label="Ipopt optimum")
    ax.plot([], [], ".", color="k", alpha=0.25, label="beyond a limit")
    ax.set(xlabel="avoidance radius r_sphere [m]", ylabel=f"measured {unit}", yscale="log",
           title=f"Direct experimentation against Ipopt (dd {result.detection_distance:g} m, "
                 f"r_obstacle {result.obstacle_radius:g} m, a_max "
                 f"{result.a_max / G0:g} g)")  # fmt: skip
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize="small", ncol=2)
    return fig


def plot_pareto_front(front):
    """Energy against maneuver time over speed (:func:`ccm_opt.pareto_front`).

    Parameters
    ----------
    front : pandas.DataFrame
        The front, one row per speed.

    Returns
    -------
    matplotlib Figure
        Left: energy [g^2 s] against duration [s], points coloured by speed, the
        minimum-energy end (V = V_stall, the thesis's boundary optimum) starred. Right: the
        radius and the price on time ``w = -dJ/dT`` [g^2] along the front.

    Examples
    --------
    >>> import ccm_opt
    >>> from ccm_opt.figures import plot_pareto_front
    >>> front = ccm_opt.pareto_front(300.0, 50.0, 5 * ccm_opt.G0, 20.0, 100.0, n_points=5)
    >>> len(plot_pareto_front(front).axes)  # the front, its colour bar, radius, price
    4
    """
    fig = _figure((13, 4.8))
    ax, ax_r = fig.subplots(1, 2)
    energy = front["energy"] / G0**2
    sc = ax.scatter(front["duration"], energy, c=front["speed"], cmap=_FAMILY_CMAP, zorder=3)
    ax.plot(front["duration"], energy, color="k", lw=0.8, zorder=2)
    first = front.iloc[0]
    ax.plot(first["duration"], first["energy"] / G0**2, "*", color="w", mec="k", ms=16,
            zorder=4, label=f"minimum energy: V = V_stall = {first['speed']:g} m/s")  # fmt: skip
    fig.colorbar(sc, ax=ax, label="speed V [m/s]")
    ax.set(xlabel="maneuver duration T [s]", ylabel="energy J [g^2 s] (Eq. 6.8)", yscale="log",
           title="energy/time Pareto front")  # fmt: skip
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize="small")
    ax_r.plot(front["speed"], front["r_sphere"], color=LIMIT_COLOR, lw=1.6, label="r_sphere")
    ax_r.set(xlabel="speed V [m/s]", ylabel="avoidance radius r_sphere [m]",
             title="radius and price on time along the front")  # fmt: skip
    ax_w = ax_r.twinx()
    ax_w.plot(front["speed"], front["time_weight"] / G0**2, color="k", ls="--", lw=1.2,
              label="w = -dJ/dT")  # fmt: skip
    ax_w.set_ylabel("price on time w [g^2]")
    ax_r.grid(alpha=0.3)
    lines = ax_r.get_lines() + ax_w.get_lines()
    ax_r.legend(lines, [ln.get_label() for ln in lines], fontsize="small", loc="upper left")
    fig.suptitle(f"Joint problem with a price on time (dd {first['detection_distance']:g} m, "
                 f"r_obstacle {first['obstacle_radius']:g} m, a_max "
                 f"{first['a_max'] / G0:g} g)")  # fmt: skip
    return fig


# --------------------------------------------------------------------------- optimal
def plot_ccm_vs_optimal(scenario, **options):
    """CCM at the thesis's and at the energy-optimal radius against the optimal trajectory.

    Parameters
    ----------
    scenario : Scenario
        The encounter, with a finite ``vehicle.a_max`` and an obstacle radius > 0 (they size
        both CCM radii, as in :func:`ccm_opt.compare_with_optimal`).
    **options
        Passed to :func:`ccm_opt.optimal_avoidance`.

    Returns
    -------
    matplotlib Figure
        The three paths in the plane of the maneuver, and their lateral accelerations [g]
        against the along-track distance from detection; the legend gives each energy.

    Raises
    ------
    InvalidParameterError
        As :func:`ccm_opt.optimal_avoidance`, or when the vehicle's limits leave no radius.

    Examples
    --------
    >>> import ccm_opt
    >>> from ccm_opt.figures import plot_ccm_vs_optimal
    >>> s = ccm_opt.Scenario([0, 0, 0], [75, 0, 0], ccm_opt.Obstacle([1100, 0, 0], 50.0),
    ...                      "optimal", 300.0, vehicle=ccm_opt.Vehicle(a_max=5 * ccm_opt.G0))
    >>> len(plot_ccm_vs_optimal(s).axes)
    2
    """
    from .optimal import optimal_avoidance
    from .simulate import simulate

    flights = {}
    for label, objective in (("ccm_thesis", "thesis"), ("ccm_energy", "energy")):
        flights[label] = simulate(scenario.replace(r_sphere="optimal", objective=objective))
    best = optimal_avoidance(scenario, ccm=flights["ccm_thesis"], **options)
    if best.trajectory is not None:
        flights["optimal"] = best.trajectory
    energies = {k: t.metrics().energy for k, t in flights.items()}
    if best.feasible:
        energies["optimal"] = best.energy
    fig = _figure((14, 5))
    ax_p, ax_a = fig.subplots(1, 2, width_ratios=[1.3, 1])
    ref = flights["ccm_thesis"]
    s0 = _track(scenario, ref.plan.detection_point)[0][0]
    for label, traj in flights.items():
        color = VARIANT_COLORS[label]
        ls = {"optimal": "-", "ccm_energy": "--", "ccm_thesis": "-."}[label]
        x, y = _track(scenario, traj.position)
        text = f"{_VARIANT_LABELS[label]}: J {energies[label] / G0**2:.2f} g^2 s"
        if label != "optimal":
            text += f", r_sphere {traj.r_sphere:.1f} m"
        ax_p.plot(x, y, color=color, ls=ls, lw=1.8, label=text)
        ax_a.plot(x - s0, traj.a_lat / G0, color=color, ls=ls, lw=1.6)
        if label != "optimal":
            _circle(ax_p, scenario, traj.plan.centers[1], traj.r_sphere, color=color, ls=":",
                    lw=0.8)  # fmt: skip
    _circle(ax_p, scenario, scenario.obstacle.center, scenario.obstacle.radius, color="k",
            lw=1.5)  # fmt: skip
    ox, oy = _track(scenario, scenario.obstacle.center)
    ax_p.plot(ox, oy, "kx", label=f"obstacle (radius {scenario.obstacle.radius:g} m)")
    labels = _track_labels(scenario)
    ax_p.set(xlabel=labels[0], ylabel=labels[1], title="paths (dotted: CCM avoidance zones)")
    _frame(ax_p, scenario, list(flights.values()), margin=0.1)
    fig.legend(*ax_p.get_legend_handles_labels(), fontsize="small", ncol=2,
               loc="outside lower center")  # fmt: skip
    for sign in (1, -1):
        ax_a.axhline(sign * scenario.vehicle.a_max_g, color=INFEASIBLE_COLOR, ls="--", lw=1)
    span = 2 * scenario.detection_distance
    ax_a.set(xlim=(-0.1 * span, 1.1 * span), xlabel="along-track distance from detection [m]",
             ylabel="lateral acceleration [g]",
             title="lateral acceleration (dashed: a_max)")  # fmt: skip
    for ax in (ax_p, ax_a):
        ax.grid(alpha=0.3)
    ratio = energies["ccm_thesis"] / energies.get("optimal", math.nan)
    fig.suptitle(f"{scenario.name or 'scenario'}: CCM against the optimal avoidance trajectory "
                 f"(CCM at the thesis radius spends {ratio:.1f} x the optimum's "
                 "energy)")  # fmt: skip
    return fig


def plot_optimality_gap(gap):
    """How many times the optimal energy each CCM variant spends, across a thesis grid.

    Parameters
    ----------
    gap : pandas.DataFrame
        From :func:`ccm_opt.thesis.optimality_gap`.

    Returns
    -------
    matplotlib Figure
        The energy ratios ``ratio_ccm_thesis`` and ``ratio_ccm_energy`` against the grid's
        parameter ("No Solution" rows shaded).

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.figures import plot_optimality_gap
    >>> fig = plot_optimality_gap(thesis.optimality_gap(7))
    >>> fig.axes[0].get_yscale()
    'log'
    """
    fig = _figure((9, 4.5))
    ax = fig.add_subplot()
    x = gap.index.to_numpy(dtype=float)
    for key, marker in (("ccm_thesis", "o"), ("ccm_energy", "s")):
        ax.plot(x, gap[f"ratio_{key}"], marker=marker, color=VARIANT_COLORS[key], lw=1.5,
                label=_VARIANT_LABELS[key])  # fmt: skip
    ax.axhline(1.0, color=VARIANT_COLORS["optimal"], lw=1, label="optimal avoidance")
    missing = gap["ratio_ccm_thesis"].isna().to_numpy()
    step = np.diff(x).min() if len(x) > 1 else 1.0
    for k, xi in enumerate(x[missing]):
        ax.axvspan(xi - step / 2, xi + step / 2, color=INFEASIBLE_COLOR, alpha=0.35, lw=0,
                   label="no solution" if k == 0 else None)  # fmt: skip
    name = gap.index.name or "parameter"
    unit = "[m]" if name == "detection_distance" else "[m/s]"
    ax.set(xlabel=f"{name.replace('_', ' ')} {unit}", ylabel="energy / optimal energy [-]",
           yscale="log", title="Energy of CCM over the optimal avoidance energy")  # fmt: skip
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize="small")
    return fig


# --------------------------------------------------------------------------- sweeps
_AXIS_UNITS = {"speed": "[m/s]", "detection_distance": "[m]", "r_sphere": "[m]",
               "obstacle_radius": "[m]", "a_max": "[m/s^2]"}  # fmt: skip


def plot_sweep_heatmap(result, value: str = "r_sphere", x=None, y=None, select=None,
                       scale: float = 1.0, label: str | None = None, ax=None):  # fmt: skip
    """A sweep column as a heat map over two of its axes; infeasible cases grey.

    Parameters
    ----------
    result : SweepResult
        From :func:`ccm_opt.sweep`.
    value : str, default "r_sphere"
        A numeric column.
    x, y : str, optional
        Axes for the horizontal and vertical directions; default the first two of
        ``result.dims``.
    select : dict, optional
        A value for every other axis with more than one value (e.g. ``{"a_max": 5 * G0}``);
        the nearest grid value is taken.
    scale : float, default 1
        The column is divided by it (e.g. ``G0`` for g).
    label : str, optional
        Colour-bar label, with its unit (default: the column's name).
    ax : matplotlib Axes, optional
        Where to draw (a new figure by default).

    Returns
    -------
    matplotlib Figure

    Raises
    ------
    InvalidParameterError
        For an unknown column or axis, or an axis left without a selected value.

    Examples
    --------
    >>> import numpy as np, ccm_opt
    >>> from ccm_opt.figures import plot_sweep_heatmap
    >>> res = ccm_opt.sweep(np.arange(20.0, 101.0, 20.0), np.arange(100.0, 501.0, 100.0),
    ...                     50.0, 5 * ccm_opt.G0)
    >>> fig = plot_sweep_heatmap(res)
    >>> fig.axes[0].get_xlabel()
    'speed [m/s]'
    """
    import matplotlib

    data = result.data
    if value not in data.columns:
        raise InvalidParameterError("value", value, f"is not a column; {list(data.columns)}")
    dims = list(result.dims)
    x = dims[0] if x is None else x
    y = (dims[1] if len(dims) > 1 else None) if y is None else y
    for name, axis in (("x", x), ("y", y)):
        if axis not in result.axes:
            raise InvalidParameterError(name, axis, f"must be one of {list(result.axes)}")
    select = dict(select or {})
    mask = np.ones(len(data), dtype=bool)
    for axis in dims:
        if axis in (x, y):
            continue
        if axis not in select:
            raise InvalidParameterError("select", select, f"needs a value for axis {axis!r}")
        grid = result.axes[axis]
        select[axis] = grid[np.argmin(np.abs(grid - select[axis]))]
        mask &= data[axis].to_numpy() == select[axis]
    sub = data[mask]
    shape = dict(index=result.axes[y], columns=result.axes[x])
    table = sub.pivot_table(index=y, columns=x, values=value, aggfunc="first").reindex(**shape)
    ok = sub.assign(ok=sub["feasible"].astype(float)).pivot_table(
        index=y, columns=x, values="ok", aggfunc="first").reindex(**shape)  # fmt: skip
    z = np.where(ok.to_numpy() > 0.5, table.to_numpy(dtype=float) / scale, np.nan)
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad=INFEASIBLE_COLOR)
    if ax is None:
        fig = _figure((8, 5.5))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    mesh = ax.pcolormesh(result.axes[x], result.axes[y], np.ma.masked_invalid(z), cmap=cmap,
                         shading="nearest")  # fmt: skip
    fig.colorbar(mesh, ax=ax, label=label or value)
    ax.set_xlabel(f"{x.replace('_', ' ')} {_AXIS_UNITS[x]}")
    ax.set_ylabel(f"{y.replace('_', ' ')} {_AXIS_UNITS[y]}")
    fixed = ", ".join(f"{k} {v:g}" for k, v in select.items())
    ax.set_title(f"{label or value}" + (f" ({fixed})" if fixed else "") + "; grey: infeasible")
    return fig


# --------------------------------------------------------------------------- the set
def _replay(number: int):
    from .simulate import simulate
    from .thesis import scenario

    return plot_replay(simulate(scenario(number)))


def _ccm_vs_optimal_table5():
    from .scenario import Obstacle, Scenario, Vehicle

    s = Scenario((0, 0, 0), (75, 0, 0), Obstacle((_OBSTACLE_AT, 0, 0), 50.0), "optimal", 300.0,
                 vehicle=Vehicle(a_max=5 * G0), name="Table 5, dd 300 m")  # fmt: skip
    return plot_ccm_vs_optimal(s)


def _sharp_vs_curvature():
    from .thesis import scenario

    return plot_maneuver_variants(scenario(1))


def _experiment_vs_ipopt():
    from .experiment import direct_experimentation

    res = direct_experimentation([30.0, 50.0, 70.0], np.arange(50.0, 200.0, 2.0), 200.0, 50.0,
                                 5 * G0)  # fmt: skip
    return plot_experiment_vs_ipopt(res)


def _pareto():
    from .joint import pareto_front

    return plot_pareto_front(pareto_front(200.0, 50.0, 5 * G0, 20.0, 200.0))


def _gap():
    from .thesis import optimality_gap

    return plot_optimality_gap(optimality_gap(5))


def _heatmap():
    from .sweep import sweep

    res = sweep(np.arange(20.0, 201.0, 5.0), np.arange(100.0, 1001.0, 25.0), 50.0, 5 * G0)
    fig = plot_sweep_heatmap(res, "r_sphere", label="optimal r_sphere [m]")
    fig.axes[0].set_title("Optimal avoidance radius over speed and detection distance "
                          "(r_obstacle 50 m, a_max 5 g); grey: no solution")  # fmt: skip
    return fig


FIGURES = {
    "replay_table1": (lambda: _replay(1), "Table 1 replay, Figs. 11-15"),
    "replay_table2": (lambda: _replay(2), "Table 2 replay, Figs. 16-20"),
    "sharp_vs_curvature": (_sharp_vs_curvature, "sharp turn against curvature maneuver"),
    "radius_table5": (lambda: plot_radius_optimisation(5), "Tables 4-5 as curves"),
    "radius_table7": (lambda: plot_radius_optimisation(7), "Tables 6-7 as curves"),
    "detection_distance_2d": (plot_detection_distance_study, "Fig. 29"),
    "detection_distance_3d": (lambda: plot_detection_distance_study(view="3d"), "Fig. 30"),
    "avoidance_zone_limits": (plot_avoidance_zone_limits, "Fig. 31"),
    "detection_distance_accelerations": (plot_detection_distance_accelerations, "Fig. 32"),
    "speed_study": (plot_speed_study, "Figs. 33-34"),
    "cost_curves": (plot_cost_curves, "thesis cost and energy against the radius"),
    "joint_landscape": (plot_joint_landscape, "joint speed-radius problem"),
    "experiment_vs_ipopt": (_experiment_vs_ipopt, "direct experimentation against Ipopt"),
    "pareto_front": (_pareto, "energy/time Pareto front"),
    "ccm_vs_optimal": (_ccm_vs_optimal_table5, "CCM against the optimal trajectory"),
    "optimality_gap": (_gap, "CCM energy over the optimum on Table 5's grid"),
    "sweep_heatmap": (_heatmap, "optimal radius over a (V, dd) sweep"),
}
"""Name -> (builder returning a Figure, what it shows) of the figure set."""

_FORMATS = ("png", "pdf", "svg")


def _metadata(fmt: str) -> dict:
    """Reproducible files: no creation date and no version stamp."""
    if fmt == "pdf":
        return {"CreationDate": None, "Producer": None, "Creator": "ccm_opt"}
    if fmt == "svg":
        return {"Date": None, "Creator": "ccm_opt"}
    return {"Software": "ccm_opt"}


def write_figures(out, formats=("png",), names=None, dpi: int = 100) -> list[Path]:
    """Compute the figure set and write it to a directory (``ccm-opt figures``).

    Parameters
    ----------
    out : str or path-like
        Directory (created if needed).
    formats : sequence of {"png", "pdf", "svg"}, default ("png",)
        File formats; each figure is written once per format.
    names : sequence of str, optional
        Which figures of :data:`FIGURES` (default all).
    dpi : int, default 100
        Resolution of the raster formats.

    Returns
    -------
    list of pathlib.Path
        The files written, ``<out>/<name>.<format>``, in the order of :data:`FIGURES`.

    Raises
    ------
    InvalidParameterError
        For an unknown format or figure name, or a non-positive dpi (before any work).

    Examples
    --------
    >>> import tempfile
    >>> from ccm_opt.figures import write_figures
    >>> paths = write_figures(tempfile.mkdtemp(), formats=("png", "pdf"),
    ...                       names=["radius_table7"])
    >>> [p.name for p in paths]
    ['radius_table7.png', 'radius_table7.pdf']
    """
    import matplotlib.pyplot as plt

    formats = [formats] if isinstance(formats, str) else list(formats)
    if not formats:
        raise InvalidParameterError("formats", formats, "needs at least one format")
    for fmt in formats:
        if fmt not in _FORMATS:
            raise InvalidParameterError("formats", fmt, f"must be among {list(_FORMATS)}")
    chosen = list(FIGURES) if names is None else list(names)
    for name in chosen:
        if name not in FIGURES:
            raise InvalidParameterError("names", name, f"is not a figure; {list(FIGURES)}")
    if isinstance(dpi, bool) or not isinstance(dpi, int | float) or not dpi > 0:
        raise InvalidParameterError("dpi", dpi, "must be a positive number")
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name in [n for n in FIGURES if n in chosen]:
        fig = FIGURES[name][0]()
        try:
            for fmt in formats:
                path = folder / f"{name}.{fmt}"
                fig.savefig(path, dpi=dpi, metadata=_metadata(fmt))
                written.append(path)
        finally:
            plt.close(fig)
    return written


# --------------------------------------------------------------------------- command line
def add_figures_command(subparsers) -> None:
    """Register ``ccm-opt figures`` on an ``argparse`` sub-parser collection.

    ``ccm-opt figures --out DIR [--pdf] [--only NAME ...] [--dpi DPI] | --list``

    Parameters
    ----------
    subparsers
        The object returned by ``ArgumentParser.add_subparsers``.

    Examples
    --------
    >>> import argparse
    >>> from ccm_opt.figures import add_figures_command
    >>> parser = argparse.ArgumentParser(prog="ccm-opt")
    >>> add_figures_command(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["figures", "--out", "figs", "--pdf"])
    >>> args.out, args.pdf, args.dpi
    ('figs', True, 100)
    """
    p = subparsers.add_parser(
        "figures",
        help="write the figure set of the notebooks and the README (PNG, PDF on request)",
        description="Compute the study figures from the API and write them to a directory.",
    )
    p.add_argument("--out", help="output directory (required unless --list)")
    p.add_argument("--pdf", action="store_true", help="write a PDF beside each PNG")
    p.add_argument("--only", nargs="+", choices=list(FIGURES), metavar="NAME",
                   help="only these figures (see --list)")  # fmt: skip
    p.add_argument("--dpi", type=int, default=100, help="PNG resolution (default 100)")
    p.add_argument("--list", action="store_true", help="list the figures and exit")
    p.set_defaults(run=run_figures_command, func=run_figures_command)


def run_figures_command(args) -> int:
    """Run ``ccm-opt figures`` for parsed ``args``; print the files written; exit code.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser :func:`add_figures_command` extends.

    Returns
    -------
    int
        0 on success.

    Raises
    ------
    InvalidParameterError
        Without ``--out`` (and without ``--list``).

    Examples
    --------
    >>> import argparse
    >>> from ccm_opt.figures import add_figures_command, run_figures_command
    >>> parser = argparse.ArgumentParser(prog="ccm-opt")
    >>> add_figures_command(parser.add_subparsers(dest="command"))
    >>> run_figures_command(parser.parse_args(["figures", "--list"]))  # doctest: +ELLIPSIS
    replay_table1 ...
    0
    """
    if args.list:
        width = max(map(len, FIGURES))
        for name, (_, what) in FIGURES.items():
            print(f"{name:<{width}}  {what}")
        return 0
    if not args.out:
        raise InvalidParameterError("--out", None, "give the output directory (or --list)")
    import matplotlib

    matplotlib.use("Agg")
    formats = ("png", "pdf") if args.pdf else ("png",)
    for path in write_figures(args.out, formats, names=args.only, dpi=args.dpi):
        print(path)
    return 0
