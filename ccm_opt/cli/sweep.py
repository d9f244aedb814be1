"""``ccm-opt sweep``: a grid of cases solved or flown, optionally checkpointed and parallel."""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass

import numpy as np

from .._validation import check_output_path
from ..models.geometry import G0
from ..models.objectives import OBJECTIVES
from ..studies.sweeps import MAX_CASES, MODES, check_grid_size, sweep

__all__ = ["add_sweep_command", "run_sweep_command"]

_OUTPUTS = (".csv", ".parquet", ".json")  # the tables --output writes


# ------------------------------------------------------------------------------ command line
@dataclass(frozen=True)
class _Grid:
    """A grid as written on the command line: its size is known before its values are made
    (a range of a billion points is refused by its count, not by the memory it would take)."""

    text: str
    count: int
    start: float = 0.0
    step: float = 0.0
    listed: tuple[float, ...] | None = None

    def values(self, scale: float = 1.0) -> np.ndarray:
        if self.listed is not None:
            return np.asarray(self.listed) * scale
        return (self.start + np.arange(self.count) * self.step) * scale


def _grid_values(text: str) -> _Grid:
    """``"50"``, ``"20,30,45"`` or an inclusive range ``"start:stop:step"``."""
    try:
        if ":" in text:
            start, stop, step = (float(x) for x in text.split(":"))
            if not step > 0 or stop < start:
                raise ValueError("a range needs start <= stop and a positive step")
            span = (stop - start) / step * (1 + 1e-12)
            if not math.isfinite(span):
                raise ValueError("the step is too small for the span")
            return _Grid(text, math.floor(span) + 1, start, step)
        listed = tuple(float(x) for x in text.split(",") if x.strip())
        return _Grid(text, len(listed), listed=listed)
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
    >>> args.speed.values().tolist(), args.a_max_g.values().tolist()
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
    cmd.add_argument("--obstacle-radius", type=_grid_values, default="50", help="[m] (50)")
    cmd.add_argument("--a-max-g", type=_grid_values, default="5", help="limit [g] (5)")
    cmd.add_argument("--objective", choices=list(OBJECTIVES), default="thesis")
    cmd.add_argument("--time-weight", type=float, help="price on time [m^2/s^4]")
    cmd.add_argument("--store", help="checkpoint directory (manifest + Parquet chunks)")
    cmd.add_argument("--resume", action="store_true", help="carry on the sweep in --store")
    cmd.add_argument("--workers", type=int, help="local worker processes (default serial)")
    cmd.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786")
    cmd.add_argument("--chunk-size", type=int, help="cases per chunk")
    cmd.add_argument(
        "--max-cases",
        type=int,
        default=MAX_CASES,
        help=f"refuse a grid of more cases than this ({MAX_CASES:,})",
    )
    cmd.add_argument("--output", help="write the table: " + ", ".join(_OUTPUTS))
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
        ``--store`` (one line on standard error says so).

    Raises
    ------
    InvalidParameterError
        Before any work: an ``--output`` whose folder does not exist or cannot be written
        or whose suffix is not one of ``.csv``, ``.parquet``, ``.json``; a grid of more than
        ``--max-cases`` cases (counted, not made); and whatever :func:`~ccm_opt.sweep`
        refuses.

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
        return _run(args)
    except KeyboardInterrupt:
        kept = f"; finished chunks are in {args.store}: rerun with --resume" if args.store else ""
        print(f"ccm-opt: sweep interrupted{kept}", file=sys.stderr)
        return 130


def _run(args) -> int:
    out = check_output_path("--output", args.output, _OUTPUTS) if args.output else None
    grids = {
        "speed": args.speed,
        "detection_distance": args.detection_distance,
        "r_sphere": args.r_sphere,
        "obstacle_radius": args.obstacle_radius,
        "a_max": args.a_max_g,
    }
    given = {k: g for k, g in grids.items() if g is not None}
    counts, texts = {k: g.count for k, g in given.items()}, {k: g.text for k, g in given.items()}
    check_grid_size(counts, args.max_cases, texts)  # before any grid is made
    res = sweep(
        grids["speed"].values(),
        grids["detection_distance"].values(),
        grids["obstacle_radius"].values(),
        grids["a_max"].values(G0),
        None if args.r_sphere is None else args.r_sphere.values(),
        mode=args.mode,
        objective=args.objective,
        time_weight=args.time_weight,
        store=args.store,
        resume=args.resume,
        workers=args.workers,
        scheduler=args.scheduler,
        chunk_size=args.chunk_size,
        progress=False if args.no_progress else None,
        max_cases=args.max_cases,
    )
    data = res.data
    print(
        f"sweep ({res.mode}): {len(data)} cases, {int(data['feasible'].sum())} feasible, "
        f"{res.chunks_computed} chunks computed, {res.chunks_reused} reused, "
        f"{res.seconds:.3g} s" + (f", store {res.store}" if res.store else "") + " (SI units)"
    )
    if out is not None:
        suffix = out.suffix.lower()
        if suffix == ".parquet":
            data.to_parquet(out, index=False)
        elif suffix == ".json":
            data.to_json(out, orient="records", indent=1)
        else:
            data.to_csv(out, index=False)
        print(f"table written to {out}")
    elif len(data) <= 50:
        shown = [
            c
            for c in (
                *res.axes,
                "feasible",
                "r_sphere",
                "r_sphere_opt",
                "limit",
                "active",
                "a_region2",
                "a_region13",
                "cost",
                "best",
            )
            if c in data
        ]
        print(
            data[list(dict.fromkeys(shown))].to_string(index=False, float_format="{:.6g}".format)
        )
    return 0
