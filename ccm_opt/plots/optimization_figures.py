"""Study figures of the optimization (matplotlib): Tables 5 and 7 with their bounds and
multipliers, the cost curves, the joint speed-radius problem, direct experimentation against
Ipopt, the energy/time Pareto front, CCM against the optimal trajectory and sweep heat maps.

Conventions and colors as in :mod:`ccm_opt.plots.study_figures`; the figure set is in
:mod:`ccm_opt.plots.figure_set`.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidParameterError
from ..models import geometry
from ..models.geometry import G0
from ..studies.comparisons import CcmAgainstOptimal, fly_ccm_and_optimal
from ..studies.thesis import (
    TABLE4,
    TABLE5,
    TABLE6,
    TABLE7,
    JointLandscape,
    RadiusCurves,
    joint_landscape,
    radius_curves,
    radius_optima,
    speed_optima,
)
from .style import (
    FAMILY_CMAP,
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
    "plot_ccm_vs_optimal",
    "plot_cost_curves",
    "plot_experiment_vs_ipopt",
    "plot_joint_landscape",
    "plot_optimality_gap",
    "plot_pareto_front",
    "plot_radius_optimization",
    "plot_sweep_heatmap",
]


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


def plot_radius_optimization(table: int = 5, n_points: int = 181, *, curves=None):
    """Tables 5 or 7 as curves, the thesis's printed rows on top (Eqs. 6.13-6.14).

    Radius and bounds, accelerations, active constraints and multipliers across the grid.
    The figure draws the curves it is given; without them it has
    :func:`~ccm_opt.studies.thesis.radius_curves` solve them (the plot runs no solver).

    Parameters
    ----------
    table : {5, 7}, default 5
        Table 5 (detection distance 100-1000 m at 75 m/s) or Table 7 (speed 20-100 m/s at
        dd = 200 m), with Tables 4 and 6's r_obstacle = 50 m and a_max = 5 g.
    n_points : int, default 181
        Points of the continuous curves (solved in one batch by
        :func:`ccm_opt.optimize_radius_batch`).
    curves : RadiusCurves, optional
        The solved grid, as :func:`~ccm_opt.studies.thesis.radius_curves` returns it (its
        ``table`` is drawn); default: solved by it for ``table`` and ``n_points``.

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
        For a table other than 5 or 7, or ``curves`` that are not RadiusCurves.

    Examples
    --------
    >>> from ccm_opt.plots import plot_radius_optimization
    >>> fig = plot_radius_optimization(7, n_points=41)
    >>> len(fig.axes)
    3
    """
    if curves is None:
        curves = radius_curves(table, n_points)
    elif not isinstance(curves, RadiusCurves):
        raise InvalidParameterError("curves", type(curves).__name__, "must be RadiusCurves")
    table, x, sol = curves.table, curves.x, curves.solutions
    p, rows = (TABLE4, TABLE5) if table == 5 else (TABLE6, TABLE7)
    ok = sol["feasible"].to_numpy()

    def shown(column, scale=1.0):
        return np.where(ok, sol[column].to_numpy() / scale, np.nan)

    fig = figure((14, 4.6))
    ax_r, ax_a, ax_m = fig.subplots(1, 3)
    ax_r.fill_between(
        x,
        shown("r_min"),
        shown("r_max"),
        color=LIMIT_COLOR,
        alpha=0.15,
        lw=0,
        label="admissible [R_min, R_max]",
    )
    ax_r.plot(x, shown("r_min"), color=LIMIT_COLOR, ls="-.", lw=1)
    ax_r.plot(x, shown("r_max"), color=LIMIT_COLOR, lw=1)
    ax_r.plot(x, shown("r_sphere"), color="k", lw=1.6, label="r_sphere (Ipopt)")
    ax_a.plot(x, shown("a_region2", G0), color=REGION_COLORS[2], lw=1.6, label="region 2")
    ax_a.plot(x, shown("a_region13", G0), color=REGION_COLORS[1], lw=1.6, label="regions 1 & 3")
    ax_a.axhline(p["a_max_g"], color=INFEASIBLE_COLOR, ls="--", lw=1, label="a_max")
    for col, name, ls in (
        ("lambda_lower", "lambda_1 (R >= R_min)", "-."),
        ("lambda_upper", "lambda_2 (R <= R_max)", "-"),
    ):
        ax_m.plot(x, shown(col, G0**2), color=LIMIT_COLOR, ls=ls, lw=1.6, label=name)
    for state, marker in (("lower", "v"), ("upper", "^")):
        sel = (sol["active"] == state).to_numpy()
        if sel.any():
            ax_m.plot(
                x[sel],
                np.zeros(sel.sum()),
                marker,
                color=LIMIT_COLOR,
                ms=4,
                ls="none",
                label=f"active: {state} bound",
            )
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
            ax.axvspan(
                a,
                b,
                color=INFEASIBLE_COLOR,
                alpha=0.35,
                lw=0,
                label="no solution" if k == 0 else None,
            )
        ax.set_xlabel(unit)
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    ax_r.set(ylabel="radius [m]", title="avoidance radius and its bounds (Eq. 6.13)")
    ax_a.set(ylabel="lateral acceleration [g]", title="accelerations (Eq. 3.6)")
    ax_m.set(ylabel="multiplier [g^2/m]", title="multipliers of the radius bounds (Eq. 6.14)")
    fixed = f"V {p['speed']:g} m/s" if table == 5 else f"dd {p['detection_distance']:g} m"
    none = ", ".join(f"{k:g}" for k, r in rows.items() if r is None)
    fig.suptitle(
        f"Table {table}: avoidance-zone optimization ({fixed}, r_obstacle "
        f"{p['obstacle_radius']:g} m, a_max {p['a_max_g']:g} g); thesis rows as "
        f"circles, 'No Solution' at {none}"
    )
    return fig


def plot_cost_curves(
    speed: float = 75.0,
    detection_distance: float = 300.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
    *,
    optima=None,
):
    """The thesis cost (Eq. 6.14) and the energy integral (Eq. 6.8) against the radius.

    The costs are evaluated from their formulas; the optima are those given, else
    :func:`~ccm_opt.studies.thesis.radius_optima` solves them (the plot runs no solver).

    Parameters
    ----------
    speed, detection_distance, obstacle_radius, a_max_g : float
        V [m/s], dd [m], r_obstacle [m], a_max [g].
    optima : dict of str to RadiusSolution, optional
        ``"thesis"`` and ``"energy"``, as :func:`~ccm_opt.studies.thesis.radius_optima`
        returns them for this encounter; default: solved by it.

    Returns
    -------
    matplotlib Figure
        Both costs over ``(r_obstacle, dd)``, the admissible range shaded, each objective's
        optimum (:func:`ccm_opt.optimize_radius`) marked: the thesis cost has an interior
        minimum near 0.5235 dd, the energy grows with the radius and takes R_min.

    Examples
    --------
    >>> from ccm_opt.plots import plot_cost_curves
    >>> fig = plot_cost_curves()
    >>> len(fig.axes)
    2
    """
    if optima is None:
        optima = radius_optima(speed, detection_distance, obstacle_radius, a_max_g)
    rs = np.linspace(obstacle_radius * 1.001, detection_distance * 0.999, 400)
    curves = {
        "thesis": (
            geometry.pointwise_cost(speed, detection_distance, rs) / G0**2,
            "L (Eq. 6.14) [g^2]",
            VARIANT_COLORS["ccm_thesis"],
        ),
        "energy": (
            geometry.energy_integral(speed, detection_distance, rs) / G0**2,
            "J (Eq. 6.8) [g^2 s]",
            VARIANT_COLORS["ccm_energy"],
        ),
    }
    fig = figure((12, 4.3))
    for ax, (objective, (values, label, color)) in zip(
        fig.subplots(1, 2), curves.items(), strict=True
    ):
        sol = optima[objective]
        if sol.feasible:
            ax.axvspan(
                sol.r_min,
                sol.r_max,
                color=LIMIT_COLOR,
                alpha=0.15,
                lw=0,
                label=f"admissible [{sol.r_min:.1f}, {sol.r_max:.1f}] m",
            )
        ax.plot(rs, values, color=color, lw=1.8, label=label)
        if sol.feasible:
            ax.plot(
                sol.r_sphere,
                np.interp(sol.r_sphere, rs, values),
                "*",
                color=color,
                ms=13,
                mec="k",
                label=f"optimum {sol.r_sphere:.1f} m ({sol.active})",
            )
        ax.set(
            xlabel="avoidance radius r_sphere [m]",
            ylabel=label,
            yscale="log",
            title=f"objective {objective!r}",
        )
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize="small")
    fig.suptitle(
        f"Cost against radius: V {speed:g} m/s, dd {detection_distance:g} m, "
        f"r_obstacle {obstacle_radius:g} m, a_max {a_max_g:g} g"
    )
    return fig


# --------------------------------------------------------------------------- Sec. 6.4.2
def plot_joint_landscape(
    detection_distance: float = 200.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
    v_stall: float = 20.0,
    v_max: float = 200.0,
    n: int = 161,
    *,
    landscape=None,
):
    """The joint speed-radius problem over (V, R_sphere) (Sec. 6.4.2, Eq. 6.22).

    The thesis cost over (V, R_sphere) with the infeasible region, the fixed-speed
    optimum of each speed and the joint optimum on V = V_stall (Sec. 6.4.2). The optima are
    those given, else :func:`~ccm_opt.studies.thesis.joint_landscape` solves them (the plot
    runs no solver).

    Parameters
    ----------
    detection_distance, obstacle_radius, a_max_g : float
        dd [m], r_obstacle [m], a_max [g].
    v_stall, v_max : float
        The speed limits [m/s] (the thesis's 20 and 200).
    n : int, default 161
        Grid points per axis.
    landscape : JointLandscape, optional
        The optima, as :func:`~ccm_opt.studies.thesis.joint_landscape` returns them for
        these arguments (its speeds are the grid's); default: solved by it.

    Returns
    -------
    matplotlib Figure
        Contours of log10 L [g^2]; cases beyond a limit (Eqs. 6.9-6.13) hatched; the radius
        :func:`ccm_opt.optimize_radius` picks at each feasible speed; the joint optimum of
        :func:`ccm_opt.optimize_speed_and_radius` with its multiplier lambda_3.

    Examples
    --------
    >>> from ccm_opt.plots import plot_joint_landscape
    >>> fig = plot_joint_landscape(n=41)
    >>> fig.axes[0].get_xlabel()
    'speed V [m/s]'
    """
    if landscape is None:
        landscape = joint_landscape(
            detection_distance, obstacle_radius, a_max_g, v_stall, v_max, n
        )
    elif not isinstance(landscape, JointLandscape):
        raise InvalidParameterError(
            "landscape", type(landscape).__name__, "must be a JointLandscape"
        )
    a_max = a_max_g * G0
    v = landscape.speeds
    r = np.linspace(obstacle_radius, detection_distance * 0.999, n)
    vv, rr = np.meshgrid(v, r)
    cost = geometry.pointwise_cost(vv, detection_distance, rr) / G0**2
    lo, hi, _, _ = geometry.radius_bounds(vv, detection_distance, obstacle_radius, a_max)
    feasible = (rr >= lo - 1e-9) & (rr <= hi + 1e-9)
    fig = figure((10, 5.5))
    ax = fig.add_subplot()
    log = np.log10(cost)
    levels = np.arange(np.floor(log.min()), np.ceil(log.max()) + 0.01, 0.25)
    cs = ax.contourf(vv, rr, log, levels=levels, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="log10 L [g^2] (Eq. 6.14)")
    ax.contourf(
        vv, rr, (~feasible).astype(float), levels=[0.5, 1.5], colors="none", hatches=["//"]
    )
    ax.contour(vv, rr, feasible.astype(float), levels=[0.5], colors=[LIMIT_COLOR], linewidths=1.5)
    sol = landscape.solutions
    ok = sol["feasible"].to_numpy()
    ax.plot(v[ok], sol["r_sphere"][ok], color="w", lw=2, label="optimal radius at each speed")
    joint = landscape.joint
    ax.plot(
        joint.speed,
        joint.r_sphere,
        "*",
        color="w",
        mec="k",
        ms=18,
        label=f"joint optimum V {joint.speed:.1f} m/s, R {joint.r_sphere:.1f} m, "
        f"lambda_3 {joint.multipliers.v_stall:.3g}",
    )
    ax.plot([], [], color=LIMIT_COLOR, label="edge of the admissible region (Eq. 6.13)")
    ax.fill_between([], [], hatch="//", facecolor="none", label="beyond a limit")
    ax.set(
        xlabel="speed V [m/s]",
        ylabel="avoidance radius r_sphere [m]",
        title=f"Joint speed-radius problem (dd {detection_distance:g} m, r_obstacle "
        f"{obstacle_radius:g} m, a_max {a_max_g:g} g): the optimum is on "
        "V_stall",
    )
    ax.legend(fontsize="small", loc="upper right")
    return fig


def plot_experiment_vs_ipopt(result, *, optima=None):
    """Direct experimentation (simulated cases) against Ipopt's radius, speed by speed.

    Ipopt's radii are those given, else :func:`~ccm_opt.studies.thesis.speed_optima`
    solves them (the plot runs no solver).

    Parameters
    ----------
    result : ExperimentResult
        From :func:`ccm_opt.direct_experimentation`.
    optima : dict of float to RadiusSolution, optional
        By speed, as :func:`~ccm_opt.studies.thesis.speed_optima` returns them for the
        speeds, detection distance, obstacle radius and ``a_max`` of ``result`` (used for
        the thesis cost only); default: solved by it.

    Returns
    -------
    matplotlib Figure
        The measured cost of every simulated radius (joined: within the limits; faint: beyond
        a limit), the grid's best radius (square) and, for the thesis cost,
        :func:`ccm_opt.optimize_radius`'s optimum (star) for each speed.

    Examples
    --------
    >>> import numpy as np, ccm_opt
    >>> from ccm_opt.plots import plot_experiment_vs_ipopt
    >>> res = ccm_opt.direct_experimentation([40.0, 60.0], np.arange(60.0, 181.0, 20.0),
    ...                                      200.0, 50.0, 5 * ccm_opt.G0)
    >>> fig = plot_experiment_vs_ipopt(res)
    >>> fig.axes[0].get_xlabel()
    'avoidance radius r_sphere [m]'
    """
    cases = result.cases
    thesis_cost = result.objective == "thesis"
    if optima is None and thesis_cost:
        optima = speed_optima(
            sorted(cases["speed"].unique()),
            result.detection_distance,
            result.obstacle_radius,
            result.a_max,
        )
    scale = G0**2 if thesis_cost else 1.0
    unit = "L [g^2]" if thesis_cost else f"{result.objective} cost [SI]"
    fig = figure((10, 5))
    ax = fig.add_subplot()
    speeds = sorted(cases["speed"].unique())
    for speed, color in zip(speeds, family_colors(len(speeds)), strict=True):
        c = cases[cases["speed"] == speed]
        ok = c["feasible"].to_numpy()
        ax.plot(
            c["r_sphere"][ok],
            c["cost"][ok] / scale,
            ".-",
            color=color,
            ms=4,
            lw=1,
            label=f"V {speed:g} m/s",
        )
        ax.plot(c["r_sphere"][~ok], c["cost"][~ok] / scale, ".", color=color, alpha=0.25, ms=3)
        best = c[c["best"]]
        if len(best):
            ax.plot(best["r_sphere"], best["cost"] / scale, "s", color=color, mfc="none", ms=9)
        if thesis_cost:
            sol = optima[speed]
            if sol.feasible:
                ax.plot(sol.r_sphere, sol.cost / scale, "*", color=color, mec="k", ms=13)
    ax.plot([], [], "s", color="k", mfc="none", label="best simulated radius")
    if thesis_cost:
        ax.plot([], [], "*", color="w", mec="k", ms=12, label="Ipopt optimum")
    ax.plot([], [], ".", color="k", alpha=0.25, label="beyond a limit")
    ax.set(
        xlabel="avoidance radius r_sphere [m]",
        ylabel=f"measured {unit}",
        yscale="log",
        title=f"Direct experimentation against Ipopt (dd {result.detection_distance:g} m, "
        f"r_obstacle {result.obstacle_radius:g} m, a_max "
        f"{result.a_max / G0:g} g)",
    )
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
        Left: energy [g^2 s] against duration [s], points colored by speed, the
        minimum-energy end (V = V_stall, the thesis's boundary optimum) starred. Right: the
        radius and the price on time ``w = -dJ/dT`` [g^2] along the front.

    Examples
    --------
    >>> import ccm_opt
    >>> from ccm_opt.plots import plot_pareto_front
    >>> front = ccm_opt.pareto_front(300.0, 50.0, 5 * ccm_opt.G0, 20.0, 100.0, n_points=5)
    >>> len(plot_pareto_front(front).axes)  # the front, its color bar, radius, price
    4
    """
    fig = figure((13, 4.8))
    ax, ax_r = fig.subplots(1, 2)
    energy = front["energy"] / G0**2
    sc = ax.scatter(front["duration"], energy, c=front["speed"], cmap=FAMILY_CMAP, zorder=3)
    ax.plot(front["duration"], energy, color="k", lw=0.8, zorder=2)
    first = front.iloc[0]
    ax.plot(
        first["duration"],
        first["energy"] / G0**2,
        "*",
        color="w",
        mec="k",
        ms=16,
        zorder=4,
        label=f"minimum energy: V = V_stall = {first['speed']:g} m/s",
    )
    fig.colorbar(sc, ax=ax, label="speed V [m/s]")
    ax.set(
        xlabel="maneuver duration T [s]",
        ylabel="energy J [g^2 s] (Eq. 6.8)",
        yscale="log",
        title="energy/time Pareto front",
    )
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize="small")
    ax_r.plot(front["speed"], front["r_sphere"], color=LIMIT_COLOR, lw=1.6, label="r_sphere")
    ax_r.set(
        xlabel="speed V [m/s]",
        ylabel="avoidance radius r_sphere [m]",
        title="radius and price on time along the front",
    )
    ax_w = ax_r.twinx()
    ax_w.plot(
        front["speed"],
        front["time_weight"] / G0**2,
        color="k",
        ls="--",
        lw=1.2,
        label="w = -dJ/dT",
    )
    ax_w.set_ylabel("price on time w [g^2]")
    ax_r.grid(alpha=0.3)
    lines = ax_r.get_lines() + ax_w.get_lines()
    ax_r.legend(lines, [ln.get_label() for ln in lines], fontsize="small", loc="upper left")
    fig.suptitle(
        f"Joint problem with a price on time (dd {first['detection_distance']:g} m, "
        f"r_obstacle {first['obstacle_radius']:g} m, a_max "
        f"{first['a_max'] / G0:g} g)"
    )
    return fig


# --------------------------------------------------------------------------- optimal
def plot_ccm_vs_optimal(scenario, *, flown=None, **options):
    """CCM at the thesis's and at the energy-optimal radius against the optimal trajectory.

    The figure draws the flights it is given (``flown``); without them it has
    :func:`~ccm_opt.studies.comparisons.fly_ccm_and_optimal` fly and solve them (the plot
    itself runs no replay and no solver).

    Parameters
    ----------
    scenario : Scenario
        The encounter, with a finite ``vehicle.a_max`` and an obstacle radius > 0 (they size
        both CCM radii, as in :func:`ccm_opt.compare_with_optimal`).
    flown : CcmAgainstOptimal, optional
        As :func:`~ccm_opt.studies.comparisons.fly_ccm_and_optimal` returns it for
        ``scenario``; default: flown by it with ``options``.
    **options
        Passed to :func:`ccm_opt.optimal_avoidance` (not with ``flown``).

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
    >>> from ccm_opt.plots import plot_ccm_vs_optimal
    >>> s = ccm_opt.Scenario([0, 0, 0], [75, 0, 0], ccm_opt.Obstacle([1100, 0, 0], 50.0),
    ...                      "optimal", 300.0, vehicle=ccm_opt.Vehicle(a_max=5 * ccm_opt.G0))
    >>> len(plot_ccm_vs_optimal(s).axes)
    2
    """
    if flown is None:
        flown = fly_ccm_and_optimal(scenario, **options)
    elif not isinstance(flown, CcmAgainstOptimal) or options:
        raise InvalidParameterError(
            "flown", type(flown).__name__, "must be a CcmAgainstOptimal, given without options"
        )
    best, flights = flown.optimal, dict(flown.flights)
    energies = {k: t.metrics().energy for k, t in flights.items()}
    if best.feasible:
        energies["optimal"] = best.energy
    fig = figure((14, 5))
    ax_p, ax_a = fig.subplots(1, 2, width_ratios=[1.3, 1])
    ref = flights["ccm_thesis"]
    s0 = track(scenario, ref.plan.detection_point)[0][0]
    for label, traj in flights.items():
        color = VARIANT_COLORS[label]
        ls = {"optimal": "-", "ccm_energy": "--", "ccm_thesis": "-."}[label]
        x, y = track(scenario, traj.position)
        text = f"{VARIANT_LABELS[label]}: J {energies[label] / G0**2:.2f} g^2 s"
        if label != "optimal":
            text += f", r_sphere {traj.r_sphere:.1f} m"
        ax_p.plot(x, y, color=color, ls=ls, lw=1.8, label=text)
        ax_a.plot(x - s0, traj.a_lat / G0, color=color, ls=ls, lw=1.6)
        if label != "optimal":
            track_circle(
                ax_p, scenario, traj.plan.centers[1], traj.r_sphere, color=color, ls=":", lw=0.8
            )
    track_circle(
        ax_p, scenario, scenario.obstacle.center, scenario.obstacle.radius, color="k", lw=1.5
    )
    ox, oy = track(scenario, scenario.obstacle.center)
    ax_p.plot(ox, oy, "kx", label=f"obstacle (radius {scenario.obstacle.radius:g} m)")
    labels = track_labels(scenario)
    ax_p.set(xlabel=labels[0], ylabel=labels[1], title="paths (dotted: CCM avoidance zones)")
    frame_maneuvers(ax_p, scenario, list(flights.values()), margin=0.1)
    fig.legend(
        *ax_p.get_legend_handles_labels(), fontsize="small", ncol=2, loc="outside lower center"
    )
    for sign in (1, -1):
        ax_a.axhline(sign * scenario.vehicle.a_max_g, color=INFEASIBLE_COLOR, ls="--", lw=1)
    span = 2 * scenario.detection_distance
    ax_a.set(
        xlim=(-0.1 * span, 1.1 * span),
        xlabel="along-track distance from detection [m]",
        ylabel="lateral acceleration [g]",
        title="lateral acceleration (dashed: a_max)",
    )
    for ax in (ax_p, ax_a):
        ax.grid(alpha=0.3)
    ratio = energies["ccm_thesis"] / energies.get("optimal", math.nan)
    fig.suptitle(
        f"{scenario.name or 'scenario'}: CCM against the optimal avoidance trajectory "
        f"(CCM at the thesis radius spends {ratio:.1f} x the optimum's "
        "energy)"
    )
    return fig


def plot_optimality_gap(gap):
    """How many times the optimal energy each CCM variant spends, across a thesis grid.

    Parameters
    ----------
    gap : pandas.DataFrame
        From :func:`ccm_opt.studies.thesis.optimality_gap`.

    Returns
    -------
    matplotlib Figure
        The energy ratios ``ratio_ccm_thesis`` and ``ratio_ccm_energy`` against the grid's
        parameter ("No Solution" rows shaded).

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.plots import plot_optimality_gap
    >>> fig = plot_optimality_gap(thesis.optimality_gap(7))
    >>> fig.axes[0].get_yscale()
    'log'
    """
    fig = figure((9, 4.5))
    ax = fig.add_subplot()
    x = gap.index.to_numpy(dtype=float)
    for key, marker in (("ccm_thesis", "o"), ("ccm_energy", "s")):
        ax.plot(
            x,
            gap[f"ratio_{key}"],
            marker=marker,
            color=VARIANT_COLORS[key],
            lw=1.5,
            label=VARIANT_LABELS[key],
        )
    ax.axhline(1.0, color=VARIANT_COLORS["optimal"], lw=1, label="optimal avoidance")
    missing = gap["ratio_ccm_thesis"].isna().to_numpy()
    step = np.diff(x).min() if len(x) > 1 else 1.0
    for k, xi in enumerate(x[missing]):
        ax.axvspan(
            xi - step / 2,
            xi + step / 2,
            color=INFEASIBLE_COLOR,
            alpha=0.35,
            lw=0,
            label="no solution" if k == 0 else None,
        )
    name = gap.index.name or "parameter"
    unit = "[m]" if name == "detection_distance" else "[m/s]"
    ax.set(
        xlabel=f"{name.replace('_', ' ')} {unit}",
        ylabel="energy / optimal energy [-]",
        yscale="log",
        title="Energy of CCM over the optimal avoidance energy",
    )
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize="small")
    return fig


# --------------------------------------------------------------------------- sweeps
_AXIS_UNITS = {
    "speed": "[m/s]",
    "detection_distance": "[m]",
    "r_sphere": "[m]",
    "obstacle_radius": "[m]",
    "a_max": "[m/s^2]",
}


def plot_sweep_heatmap(
    result,
    value: str = "r_sphere",
    x=None,
    y=None,
    select=None,
    scale: float = 1.0,
    label: str | None = None,
    ax=None,
):
    """A sweep column as a heat map over two of its axes; infeasible cases grey.

    Parameters
    ----------
    result : SweepResult
        From :func:`ccm_opt.studies.sweeps`.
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
        Color-bar label, with its unit (default: the column's name).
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
    >>> from ccm_opt.plots import plot_sweep_heatmap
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
    ok = (
        sub.assign(ok=sub["feasible"].astype(float))
        .pivot_table(index=y, columns=x, values="ok", aggfunc="first")
        .reindex(**shape)
    )
    z = np.where(ok.to_numpy() > 0.5, table.to_numpy(dtype=float) / scale, np.nan)
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad=INFEASIBLE_COLOR)
    if ax is None:
        fig = figure((8, 5.5))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    mesh = ax.pcolormesh(
        result.axes[x], result.axes[y], np.ma.masked_invalid(z), cmap=cmap, shading="nearest"
    )
    fig.colorbar(mesh, ax=ax, label=label or value)
    ax.set_xlabel(f"{x.replace('_', ' ')} {_AXIS_UNITS[x]}")
    ax.set_ylabel(f"{y.replace('_', ' ')} {_AXIS_UNITS[y]}")
    fixed = ", ".join(f"{k} {v:g}" for k, v in select.items())
    ax.set_title(f"{label or value}" + (f" ({fixed})" if fixed else "") + "; grey: infeasible")
    return fig


# --------------------------------------------------------------------------- the set
