"""The ``ccm-opt`` command line: a thin layer over the public API.

Subcommands::

    ccm-opt optimize --speed 75 --detection-distance 300 [--obstacle-radius 50]
                     [--a-max-g 5] [--objective thesis|energy] [--method kkt] [--json]
    ccm-opt reproduce [--table 5|7|all] [--method kkt|closed_form|grid]
                      [--format text|csv|json|markdown]
    ccm-opt simulate --scenario thesis-1|thesis-2|thesis-3|intruder-CLASS|FILE.toml
                     [--guidance ccm|cone] [--maneuver curvature|sharp]
                     [--form geometric|thesis] [--transition heading|distance] [--compare]
                     [--directions] [--plot out.png] [--csv out.csv]
    ccm-opt sweep --speed 20:100:10 --detection-distance 100:1000:100 [--r-sphere 50:500:1]
                  [--mode kkt|experiment] [--obstacle-radius 50] [--a-max-g 5] [--objective ...]
                  [--store DIR [--resume]] [--workers N | --scheduler tcp://host:8786]
                  [--chunk-size N] [--max-cases N] [--output table.csv|.parquet|.json]
                  [--no-progress]
    ccm-opt compare (--scenario NAME|FILE.toml | --table 5|7) [--obstacle-radius R]
                    [--a-max-g G] [--space plane|3d] [--format text|csv|json]
    ccm-opt figures --out DIR [--pdf] [--only NAME ...] [--dpi 100] | --list
    ccm-opt --version
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from .._version import __version__
from ..errors import CCMError
from .compare import add_compare_command
from .figures import add_figures_command
from .optimize import add_optimize_command
from .reproduce import add_reproduce_command
from .simulate import add_simulate_command
from .sweep import add_sweep_command

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ccm-opt",
        description="Collision cone method: optimal avoidance radius, thesis tables, replays.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (
        add_optimize_command,
        add_reproduce_command,
        add_simulate_command,
        add_sweep_command,
        add_figures_command,
        add_compare_command,
    ):
        add(sub)
    return parser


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
