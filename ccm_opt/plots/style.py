"""The look shared by every figure: colors, the along-track frame of a maneuver, figures.

Conventions: accelerations in g, angles in degrees, lengths in m; the regions keep
:data:`REGION_COLORS` everywhere (a switch marker has the color of the region it enters, an
acceleration of region 2 the color of region 2); the admissible range of radii is
:data:`LIMIT_COLOR`, infeasible cases :data:`INFEASIBLE_COLOR`, and each avoidance variant
keeps its :data:`VARIANT_COLORS`. matplotlib is imported when a figure is drawn.
"""

from __future__ import annotations

import numpy as np

from ..sim.guidance.planar import plane_frame

__all__ = [
    "FAMILY_CMAP",
    "INFEASIBLE_COLOR",
    "LIMIT_COLOR",
    "REGION_COLORS",
    "REGION_NAMES",
    "VARIANT_COLORS",
    "VARIANT_LABELS",
    "family_colors",
    "figure",
    "frame_maneuvers",
    "track",
    "track_circle",
    "track_labels",
]

REGION_COLORS = {0: "#4d4d4d", 1: "#1f77b4", 2: "#d62728", 3: "#2ca02c", 4: "#7f7f7f"}
"""Color of each region: 0 cruise, 1-3 maneuver, 4 rejoined."""

REGION_NAMES = {0: "cruise", 1: "region 1", 2: "region 2", 3: "region 3", 4: "rejoined"}
"""Name of each region in legends."""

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
"""Color of each avoidance variant when several are overlaid."""

VARIANT_LABELS = {
    "curvature": "curvature maneuver (Ch. 4)",
    "sharp": "sharp turn (Eq. 4.1)",
    "ccm_thesis": "CCM, thesis radius (Eq. 6.14)",
    "ccm_energy": "CCM, energy radius (Eq. 6.8)",
    "optimal": "optimal avoidance",
}
"""Legend label of each avoidance variant."""

FAMILY_CMAP = "plasma"
"""Colormap of the cases of a study (dd or V); kept off the region colors."""


def figure(figsize):
    """A constrained-layout figure of the given size.

    Parameters
    ----------
    figsize : tuple of float
        Width and height [in].

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from ccm_opt.plots.style import figure
    >>> figure((4, 3)).get_size_inches().tolist()
    [4.0, 3.0]
    """
    import matplotlib.pyplot as plt

    return plt.figure(figsize=figsize, layout="constrained")


def family_colors(n: int) -> list:
    """``n`` colors of :data:`FAMILY_CMAP`, for the cases of a study (dd or V).

    Parameters
    ----------
    n : int
        How many cases.

    Returns
    -------
    list of RGBA tuples

    Examples
    --------
    >>> from ccm_opt.plots.style import family_colors
    >>> len(family_colors(3))
    3
    """
    import matplotlib

    cmap = matplotlib.colormaps[FAMILY_CMAP]
    return [cmap(x) for x in np.linspace(0.0, 0.8, n)] if n > 1 else [cmap(0.0)]


def track(scenario, points) -> tuple[np.ndarray, np.ndarray]:
    """Along-track and cross-track coordinates of NED points in the plane of the maneuver.

    Parameters
    ----------
    scenario : Scenario
        Fixes the start, the commanded direction and the side
        (:func:`~ccm_opt.sim.guidance.planar.plane_frame`).
    points : array_like (N, 3) or (3,)
        NED points [m].

    Returns
    -------
    along, cross : ndarray (N,)
        Distances from the start along the commanded direction and towards the side [m].

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.plots.style import track
    >>> along, cross = track(thesis.scenario(1), [[150.0, 150.0, 10.0]])
    >>> round(float(along[0]), 6), round(float(cross[0]), 6) + 0.0
    (212.132034, 0.0)
    """
    tangent, side = plane_frame(scenario)
    rel = np.atleast_2d(np.asarray(points, dtype=float)) - np.asarray(scenario.start)
    return rel @ tangent, rel @ side


def track_labels(scenario) -> tuple[str, str]:
    """Axis labels of :func:`track` coordinates for the scenario's plane.

    Parameters
    ----------
    scenario : Scenario
        Fixes the plane.

    Returns
    -------
    tuple of str
        The along-track and cross-track labels.

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.plots.style import track_labels
    >>> track_labels(thesis.scenario(2))[1]
    'cross-track, up [m]'
    """
    side = "right of the heading" if scenario.plane == "horizontal" else "up"
    return "along-track [m]", f"cross-track, {side} [m]"


def track_circle(ax, scenario, center, radius, **style):
    """Draw a circle of ``radius`` around ``center`` in :func:`track` coordinates.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    scenario : Scenario
        Fixes the coordinates.
    center : array_like (3,)
        NED centre [m].
    radius : float
        Radius [m].
    **style
        Passed to ``ax.plot``.

    Returns
    -------
    None

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> from ccm_opt import thesis
    >>> from ccm_opt.plots.style import track_circle
    >>> s = thesis.scenario(1)
    >>> track_circle(plt.figure().gca(), s, s.obstacle.center, 50.0, color="k")
    """
    theta = np.linspace(0.0, 2 * np.pi, 361)
    x, y = track(scenario, center)
    ax.plot(x[0] + radius * np.cos(theta), y[0] + radius * np.sin(theta), **style)


def frame_maneuvers(ax, scenario, trajs, margin=0.15):
    """Equal axes around the maneuvers of ``trajs`` (detection to rejoin, with a margin).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes, in :func:`track` coordinates.
    scenario : Scenario
        Fixes the coordinates.
    trajs : sequence of Trajectory
        The flights shown.
    margin : float, default 0.15
        Padding on each side, as a fraction of the span.

    Returns
    -------
    None

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import ccm_opt
    >>> from ccm_opt.plots.style import frame_maneuvers
    >>> s = ccm_opt.thesis.scenario(1)
    >>> ax = plt.figure().gca()
    >>> frame_maneuvers(ax, s, [ccm_opt.simulate(s)])
    >>> ax.get_aspect()
    1.0
    """
    ends = []
    for traj in trajs:
        inside = (traj.region >= 1) & (traj.region <= 3)
        if inside.any():
            ends.extend(track(scenario, traj.position[inside][[0, -1]])[0])
    if ends:
        lo, hi = min(ends), max(ends)
        pad = margin * (hi - lo)
        ax.set_xlim(lo - pad, hi + pad)
    ax.set_aspect("equal", adjustable="box")
