"""``ccm-opt sweep``: a grid of cases solved or flown, optionally checkpointed and parallel."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..models.geometry import G0
from ..models.objectives import OBJECTIVES
from ..studies.sweeps import MODES, sweep

__all__ = ["add_sweep_command", "run_sweep_command"]


# ------------------------------------------------------------------------------ command line
def _grid_values(text: str) -> list[float]:
    """``"50"``, ``"20,30,45"`` or an inclusive range ``"start:stop:step"``."""
    try:
        if ":" in text:
            start, stop, step = (float(x) for x in text.split(":"))
            if not step > 0 or stop < start:
                raise ValueError("a range needs start <= stop and a positive step")
            count = math.floor((stop - start) / step * (1 + 1e-12)) + 1
            return [start + k * step for k in range(count)]
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected a number, a list a,b,c or a range start:stop:step ({err})"
        ) from None


def add_sweep_command(subparsers) -> None:
    """Add ``ccm-opt sweep`` to the sub-commands of the ``ccm-opt`` parser.

    Parameters
    ----------
    subparsers
        The object returned by ``ArgumentParser.add_subparsers``.

    Returns
    -------
    None

    Examples
    --------
    >>> import argparse
    >>> from ccm_opt.cli.sweep import add_sweep_command
    >>> parser = argparse.ArgumentParser(prog="ccm-opt")
    >>> add_sweep_command(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["sweep", "--speed", "20:40:10", "--detection-distance", "300"])
    >>> args.speed, args.a_max_g
    ([20.0, 30.0, 40.0], [5.0])
    """
    grid = "a number, a list a,b,c or an inclusive range start:stop:step"
    cmd = subparsers.add_parser(
        "sweep",
        help="sweep a grid of cases (KKT solve or simulated direct experimentation)",
        description="Sweep the Cartesian product of grids; each grid is " + grid + ".",
    )
    cmd.add_argument("--mode", choices=list(MODES), default="kkt")
    cmd.add_argument("--speed", type=_grid_values, required=True, help="V [m/s]")
    cmd.add_argument("--detection-distance", type=_grid_values, required=True, help="dd [m]")
    cmd.add_argument("--r-sphere", type=_grid_values, help="avoidance radii [m]")
    cmd.add_argument("--obstacle-radius", type=_grid_values, default=[50.0], help="[m] (50)")
    cmd.add_argument("--a-max-g", type=_grid_values, default=[5.0], help="limit [g] (5)")
    cmd.add_argument("--objective", choices=list(OBJECTIVES), default="thesis")
    cmd.add_argument("--time-weight", type=float, help="price on time [m^2/s^4]")
    cmd.add_argument("--store", help="checkpoint directory (manifest + Parquet chunks)")
    cmd.add_argument("--resume", action="store_true", help="carry on the sweep in --store")
    cmd.add_argument("--workers", type=int, help="local worker processes (default serial)")
    cmd.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786")
    cmd.add_argument("--chunk-size", type=int, help="cases per chunk")
    cmd.add_argument("--output", help="write the table: .csv, .parquet or .json")
    cmd.add_argument("--no-progress", action="store_true", help="no progress bar")
    cmd.set_defaults(run=run_sweep_command)


def run_sweep_command(args) -> int:
    """Run ``ccm-opt sweep`` from parsed arguments; returns the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        As parsed by the parser of :func:`add_sweep_command`.

    Returns
    -------
    int
        0 after printing a summary (and the table, for a small sweep; ``--output`` writes
        the table); 130 when Ctrl-C stopped the sweep, the finished chunks kept in
        ``--store``.

    Examples
    --------
    >>> import argparse
    >>> from ccm_opt.cli.sweep import add_sweep_command, run_sweep_command
    >>> parser = argparse.ArgumentParser(prog="ccm-opt")
    >>> add_sweep_command(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["sweep", "--speed", "75", "--detection-distance", "300",
    ...                           "--no-progress"])
    >>> run_sweep_command(args)  # doctest: +ELLIPSIS
    sweep (kkt): 1 cases, 1 feasible, ...
    0
    """
    try:
        res = sweep(
            args.speed, args.detection_distance, args.obstacle_radius,
            [a * G0 for a in args.a_max_g], args.r_sphere, mode=args.mode,
            objective=args.objective, time_weight=args.time_weight, store=args.store,
            resume=args.resume, workers=args.workers, scheduler=args.scheduler,
            chunk_size=args.chunk_size, progress=False if args.no_progress else None,
        )  # fmt: skip
    except KeyboardInterrupt:
        kept = f"; finished chunks are in {args.store}: rerun with --resume" if args.store else ""
        print(f"ccm-opt: sweep interrupted{kept}", file=sys.stderr)
        return 130
    data = res.data
    print(
        f"sweep ({res.mode}): {len(data)} cases, {int(data['feasible'].sum())} feasible, "
        f"{res.chunks_computed} chunks computed, {res.chunks_reused} reused, "
        f"{res.seconds:.3g} s" + (f", store {res.store}" if res.store else "") + " (SI units)"
    )
    if args.output:
        out = Path(args.output)
        suffix = out.suffix.lower()
        if suffix == ".parquet":
            data.to_parquet(out, index=False)
        elif suffix == ".json":
            data.to_json(out, orient="records", indent=1)
        else:
            data.to_csv(out, index=False)
        print(f"table written to {out}")
    elif len(data) <= 50:
        shown = [c for c in (*res.axes, "feasible", "r_sphere", "r_sphere_opt", "limit", "active",
                             "a_region2", "a_region13", "cost", "best") if c in data]  # fmt: skip
        print(
            data[list(dict.fromkeys(shown))].to_string(index=False, float_format="{:.6g}".format)
        )
    return 0
