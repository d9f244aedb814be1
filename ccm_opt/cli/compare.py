"""``ccm-opt compare``: the CCM maneuver against the optimal avoidance trajectory."""

from __future__ import annotations

import argparse
import json
import math

import pandas as pd

from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..ocp.driver import compare_with_optimal
from ..sim.obstacles import Obstacle
from ..sim.vehicles import Vehicle
from ..studies.thesis import optimality_gap
from ._format import jsonable, trim
from .simulate import scenario_from_name

__all__ = ["add_compare_command", "run_compare"]


def add_compare_command(subparsers) -> None:
    """Register ``ccm-opt compare`` on an ``argparse`` sub-parser collection.

    ``ccm-opt compare (--scenario NAME|FILE.toml | --table 5|7) [--obstacle-radius R]
    [--a-max-g G] [--space plane|3d] [--format text|csv|json]``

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
    >>> from ccm_opt.cli.compare import add_compare_command
    >>> parser = argparse.ArgumentParser(prog="ccm-opt")
    >>> add_compare_command(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["compare", "--table", "5"])
    >>> args.table, args.space, args.format
    (5, 'plane', 'text')
    """
    cmp_ = subparsers.add_parser(
        "compare",
        help="CCM (thesis and energy radii) against the optimal avoidance trajectory",
    )
    which = cmp_.add_mutually_exclusive_group(required=True)
    which.add_argument("--scenario", help="thesis-1, thesis-2 or a TOML file")
    which.add_argument("--table", type=int, choices=[5, 7], help="the energy ratios on a grid")
    cmp_.add_argument("--obstacle-radius", type=float, help="override the obstacle radius [m]")
    cmp_.add_argument("--a-max-g", type=float, help="override the vehicle's a_max [g]")
    cmp_.add_argument("--space", choices=["plane", "3d"], default="plane")
    cmp_.add_argument("--format", choices=["text", "csv", "json"], default="text")
    cmp_.set_defaults(run=run_compare)


def run_compare(args: argparse.Namespace) -> int:
    """Run ``ccm-opt compare`` for parsed ``args``: print the table; return 0.

    Parameters
    ----------
    args : argparse.Namespace
        As parsed by the parser of :func:`add_compare_command`.

    Returns
    -------
    int
        0: a scenario prints :func:`~ccm_opt.compare_with_optimal` (with the obstacle radius
        or ``a_max`` overridden on request), a table number
        :func:`~ccm_opt.studies.thesis.optimality_gap` over its grid.

    Examples
    --------
    >>> import argparse
    >>> from ccm_opt.cli.compare import add_compare_command, run_compare
    >>> parser = argparse.ArgumentParser(prog="ccm-opt")
    >>> add_compare_command(parser.add_subparsers(dest="command"))
    >>> args = ["compare", "--scenario", "thesis-1", "--a-max-g", "5", "--obstacle-radius",
    ...         "10", "--format", "csv"]
    >>> run_compare(parser.parse_args(args))  # doctest: +ELLIPSIS
    ,r_sphere,energy,energy_ratio,...
    0
    """
    if args.table is not None:
        table = optimality_gap(args.table, space=args.space)
    else:
        scenario = scenario_from_name(args.scenario)
        if args.obstacle_radius is not None:
            obstacle = Obstacle(scenario.obstacle.center, args.obstacle_radius)
            scenario = scenario.replace(obstacle=obstacle)
        if args.a_max_g is not None:
            vehicle = Vehicle(
                args.a_max_g * G0, scenario.vehicle.speed_min, scenario.vehicle.speed_max
            )
            scenario = scenario.replace(vehicle=vehicle)
        _check_sizable(scenario, args.scenario)
        table = compare_with_optimal(scenario, space=args.space)
    if args.format == "csv":
        print(table.to_csv().rstrip("\n"))
    elif args.format == "json":
        rows = table.reset_index().to_dict(orient="records")
        print(json.dumps([jsonable(r) for r in rows], indent=2))
    else:
        with pd.option_context("display.width", 200, "display.max_colwidth", 70):
            print(table.to_string(float_format=trim))
    return 0


def _check_sizable(scenario, name: str) -> None:
    """The flags a scenario needs before the CCM radii can be sized, named together."""
    missing = []
    if not math.isfinite(scenario.vehicle.a_max):
        missing.append("--a-max-g G (the scenario's vehicle has no a_max)")
    if scenario.obstacle.radius <= 0:
        missing.append("--obstacle-radius R > 0 (the scenario's obstacle is a point)")
    if missing:
        raise InvalidParameterError(
            "--scenario",
            name,
            "comparing with the optimal trajectory needs " + " and ".join(missing),
        )
