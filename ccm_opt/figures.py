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

from pathlib import Path

import numpy as np

from .errors import InvalidParameterError
from .geometry import G0
from .optimisation_plots import (
    plot_ccm_vs_optimal,
    plot_cost_curves,
    plot_experiment_vs_ipopt,
    plot_joint_landscape,
    plot_optimality_gap,
    plot_pareto_front,
    plot_radius_optimisation,
    plot_sweep_heatmap,
)
from .plotting import plot_replay
from .study_plots import (
    INFEASIBLE_COLOR,
    LIMIT_COLOR,
    VARIANT_COLORS,
    plot_avoidance_zone_limits,
    plot_detection_distance_accelerations,
    plot_detection_distance_study,
    plot_maneuver_variants,
    plot_speed_study,
)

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


def _replay(number: int):
    from .simulate import simulate
    from .thesis import scenario

    return plot_replay(simulate(scenario(number)))


def _ccm_vs_optimal_table5():
    from .thesis import study_scenario

    return plot_ccm_vs_optimal(study_scenario(75.0, 300.0).replace(name="Table 5, dd 300 m"))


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

    Returns
    -------
    None
        The ``figures`` sub-command is added, running :func:`run_figures_command`.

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
