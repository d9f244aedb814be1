"""``ccm-opt optimize``: the optimal avoidance radius of one case (Sec. 6.4.1)."""

from __future__ import annotations

import argparse
import json

from ..models.geometry import G0
from ..models.objectives import OBJECTIVES
from ..optimize.radius import METHODS, optimize_radius
from ._format import jsonable

__all__ = ["add_optimize_command", "run_optimize"]


def add_optimize_command(subparsers) -> None:
    """Register ``ccm-opt optimize`` on an ``argparse`` sub-parser collection.

    ``ccm-opt optimize --speed V --detection-distance DD [--obstacle-radius R] [--a-max-g G]
    [--objective thesis|energy|energy_time] [--method kkt|closed_form|grid] [--json]``

    Parameters
    ----------
    subparsers : argparse sub-parser collection
        From ``ArgumentParser.add_subparsers()``.

    Returns
    -------
    None

    Examples
    --------
    >>> import argparse
    >>> from ccm_opt.cli.optimize import add_optimize_command
    >>> parser = argparse.ArgumentParser(prog="ccm-opt")
    >>> add_optimize_command(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["optimize", "--speed", "75", "--detection-distance", "300"])
    >>> args.obstacle_radius, args.a_max_g, args.method
    (50.0, 5.0, 'kkt')
    """
    opt = subparsers.add_parser(
        "optimize", help="optimal avoidance radius for one case (Sec. 6.4.1)"
    )
    opt.add_argument("--speed", type=float, required=True, help="speed V [m/s]")
    opt.add_argument(
        "--detection-distance", type=float, required=True, help="detection distance dd [m]"
    )
    opt.add_argument("--obstacle-radius", type=float, default=50.0, help="[m] (default 50)")
    opt.add_argument("--a-max-g", type=float, default=5.0, help="acceleration limit [g] (5)")
    opt.add_argument("--objective", choices=list(OBJECTIVES), default="thesis")
    opt.add_argument("--method", choices=list(METHODS), default="kkt")
    opt.add_argument("--json", action="store_true", help="print the solution as JSON")
    opt.set_defaults(run=run_optimize)


def run_optimize(args: argparse.Namespace) -> int:
    """Run ``ccm-opt optimize`` for parsed ``args``: print the solution; return 0.

    Parameters
    ----------
    args : argparse.Namespace
        As parsed by the parser of :func:`add_optimize_command`.

    Returns
    -------
    int
        0: the radius, its admissible range, the accelerations in m/s^2 and g, the cost,
        the multipliers and the KKT residual are printed (with ``--json``,
        :meth:`~ccm_opt.RadiusSolution.to_dict`).

    Examples
    --------
    >>> import argparse
    >>> from ccm_opt.cli.optimize import add_optimize_command, run_optimize
    >>> parser = argparse.ArgumentParser(prog="ccm-opt")
    >>> add_optimize_command(parser.add_subparsers(dest="command"))
    >>> run_optimize(parser.parse_args(["optimize", "--speed", "75", "--detection-distance",
    ...                                 "300"]))  # doctest: +ELLIPSIS
    status      Solve_Succeeded
    ...
    0
    """
    sol = optimize_radius(
        args.speed,
        args.detection_distance,
        args.obstacle_radius,
        args.a_max_g * G0,
        objective=args.objective,
        method=args.method,
    )
    if args.json:
        print(json.dumps(jsonable(sol.to_dict()), indent=2))
        return 0
    g = G0
    if not sol.feasible:
        print(f"status      {sol.status}\ndetail      {sol.detail}\nfeasible    False")
        return 0
    lines = [
        f"status      {sol.status}",
        f"feasible    {sol.feasible}   active bound: {sol.active}",
        f"r_sphere    {sol.r_sphere:.4f} m   (admissible {sol.r_min:.4f} .. {sol.r_max:.4f} m)",
        f"r2          {sol.r2:.4f} m",
        f"a_region2   {sol.a_region2:.4f} m/s^2 = {sol.a_region2 / g:.4f} g",
        f"a_region13  {sol.a_region13:.4f} m/s^2 = {sol.a_region13 / g:.4f} g",
        f"cost        {sol.cost:.6g} ({sol.objective})"
        + (f" = {sol.cost_g2:.4f} g^2" if sol.objective == "thesis" else ""),
        "multipliers " + ", ".join(f"{k}={v:.4g}" for k, v in vars(sol.multipliers).items()),
        f"KKT         max residual {sol.kkt.max_residual:.2e}"
        + (" (satisfied)" if sol.kkt.satisfied() else ""),
    ]
    print("\n".join(lines))
    return 0
