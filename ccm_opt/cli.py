"""The ``ccm-opt`` command line: a thin layer over the public API.

Subcommands::

    ccm-opt optimize --speed 75 --detection-distance 300 [--obstacle-radius 50]
                     [--a-max-g 5] [--objective thesis|energy] [--method kkt] [--json]
    ccm-opt reproduce [--table 5|7|all] [--method kkt|closed_form|grid]
                      [--format text|csv|json|markdown]
    ccm-opt simulate --scenario thesis-1|thesis-2|thesis-3|FILE.toml
                     [--maneuver curvature|sharp] [--form geometric|thesis] [--compare]
                     [--directions] [--plot out.png] [--csv out.csv]
    ccm-opt sweep --speed 20:100:10 --detection-distance 100:1000:100 [--r-sphere 50:500:1]
                  [--mode kkt|experiment] [--obstacle-radius 50] [--a-max-g 5] [--objective ...]
                  [--store DIR [--resume]] [--workers N | --scheduler tcp://host:8786]
                  [--chunk-size N] [--output table.csv|.parquet|.json] [--no-progress]
    ccm-opt compare (--scenario NAME|FILE.toml | --table 5|7) [--obstacle-radius R]
                    [--a-max-g G] [--space plane|3d] [--format text|csv|json]
    ccm-opt figures --out DIR [--pdf] [--only NAME ...] [--dpi 100] | --list
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence

import pandas as pd

from . import geometry, optimize, thesis
from .errors import CCMError

__all__ = ["main"]

_TITLES = {
    5: "Table 5: avoidance radius against detection distance (V = 75 m/s, r_obstacle = 50 m, "
    "a_max = 5 g)",
    7: "Table 7: avoidance radius against speed (dd = 200 m, r_obstacle = 50 m, a_max = 5 g)",
}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ccm-opt",
        description="Collision cone method: optimal avoidance radius, thesis tables, replays.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    opt = sub.add_parser("optimize", help="optimal avoidance radius for one case (Sec. 6.4.1)")
    opt.add_argument("--speed", type=float, required=True, help="speed V [m/s]")
    opt.add_argument(
        "--detection-distance", type=float, required=True, help="detection distance dd [m]"
    )
    opt.add_argument("--obstacle-radius", type=float, default=50.0, help="[m] (default 50)")
    opt.add_argument("--a-max-g", type=float, default=5.0, help="acceleration limit [g] (5)")
    opt.add_argument("--objective", choices=list(optimize.OBJECTIVES), default="thesis")
    opt.add_argument("--method", choices=list(optimize.METHODS), default="kkt")
    opt.add_argument("--json", action="store_true", help="print the solution as JSON")
    opt.set_defaults(run=_run_optimize)

    rep = sub.add_parser("reproduce", help="the thesis's Tables 5 and 7 beside ours")
    rep.add_argument("--table", choices=["5", "7", "all"], default="all")
    rep.add_argument("--method", choices=list(optimize.METHODS), default="kkt")
    rep.add_argument("--format", choices=["text", "csv", "json", "markdown"], default="text")
    rep.set_defaults(run=_run_reproduce)

    from .simulate import add_simulate_command

    add_simulate_command(sub)

    from .sweep import add_sweep_command

    add_sweep_command(sub)

    from .figures import add_figures_command

    add_figures_command(sub)

    cmp_ = sub.add_parser(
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
    cmp_.set_defaults(run=_run_compare)
    return parser


def _run_optimize(args: argparse.Namespace) -> int:
    sol = optimize.optimize_radius(
        args.speed,
        args.detection_distance,
        args.obstacle_radius,
        args.a_max_g * geometry.G0,
        objective=args.objective,
        method=args.method,
    )
    if args.json:
        print(json.dumps(_jsonable(sol.to_dict()), indent=2))
        return 0
    g = geometry.G0
    if not sol.feasible:
        print(f"status      {sol.status}\nfeasible    False")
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


def _jsonable(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        v = v.item() if hasattr(v, "item") else v
        out[k] = None if isinstance(v, float) and not math.isfinite(v) else v
    return out


def _flat(table: pd.DataFrame) -> pd.DataFrame:
    flat = table.copy()
    flat.columns = [f"{a}_{b}" if b else a for a, b in table.columns]
    return flat.reset_index()


def _markdown(df: pd.DataFrame) -> str:
    def cell(v):
        if isinstance(v, float):
            return "" if math.isnan(v) else f"{v:.4g}"
        return str(v)

    head = "| " + " | ".join(df.columns) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    rows = ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, rule, *rows])


def _trim(x: float) -> str:
    """Three decimals at most, trailing zeros dropped: 115, 104.7, -0.007."""
    text = f"{x:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _text(number: int, table: pd.DataFrame, method: str) -> str:
    shown = table.drop(columns=["note"], level=0)
    body = shown.to_string(float_format=_trim, na_rep="-")
    agree = int(table[("agrees", "")].sum())
    lines = [f"{_TITLES[number]} - method {method}", body, f"{agree}/{len(table)} rows agree "
             "within the printed digits"]  # fmt: skip
    for key, note in table[("note", "")].items():
        if note:
            lines.append(f"  {table.index.name} = {key}: {note}")
    return "\n".join(lines)


def _run_reproduce(args: argparse.Namespace) -> int:
    numbers = [5, 7] if args.table == "all" else [int(args.table)]
    tables = {n: thesis.reproduce_table(n, method=args.method) for n in numbers}
    if args.format == "json":
        payload = {
            f"table{n}": [_jsonable(r) for r in _flat(t).to_dict(orient="records")]
            for n, t in tables.items()
        }
        print(json.dumps(payload, indent=2))
        return 0
    parts = []
    for n, t in tables.items():
        if args.format == "csv":
            parts.append(_flat(t).to_csv(index=False).rstrip("\n"))
        elif args.format == "markdown":
            parts.append(f"**{_TITLES[n]}** (method {args.method})\n\n{_markdown(_flat(t))}")
        else:
            parts.append(_text(n, t, args.method))
    print("\n\n".join(parts))
    return 0


def _run_compare(args: argparse.Namespace) -> int:
    from .optimal import compare_with_optimal
    from .scenario import Obstacle, Vehicle
    from .simulate import scenario_from_name

    if args.table is not None:
        table = thesis.optimality_gap(args.table, space=args.space)
    else:
        scenario = scenario_from_name(args.scenario)
        if args.obstacle_radius is not None:
            obstacle = Obstacle(scenario.obstacle.center, args.obstacle_radius)
            scenario = scenario.replace(obstacle=obstacle)
        if args.a_max_g is not None:
            vehicle = Vehicle(args.a_max_g * geometry.G0, scenario.vehicle.speed_min,
                              scenario.vehicle.speed_max)  # fmt: skip
            scenario = scenario.replace(vehicle=vehicle)
        table = compare_with_optimal(scenario, space=args.space)
    if args.format == "csv":
        print(table.to_csv().rstrip("\n"))
    elif args.format == "json":
        rows = table.reset_index().to_dict(orient="records")
        print(json.dumps([_jsonable(r) for r in rows], indent=2))
    else:
        with pd.option_context("display.width", 200, "display.max_colwidth", 70):
            print(table.to_string(float_format=_trim))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ccm-opt``; returns the process exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 on success, 2 for invalid input (the message goes to standard error).

    Examples
    --------
    >>> from ccm_opt.cli import main
    >>> main(["optimize", "--speed", "75", "--detection-distance", "300", "--json"]) == 0
    ... # doctest: +ELLIPSIS
    {...
    True
    """
    args = _parser().parse_args(argv)
    try:
        return args.run(args)
    except CCMError as err:
        print(f"ccm-opt: error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into a pager or `head` that closed early
        sys.stdout = open(os.devnull, "w")  # the interpreter flushes stdout at exit
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
