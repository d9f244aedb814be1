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
    ccm-opt export --out DIR [--law planar] [--lead S] [--no-sizing]
    ccm-opt assess --model FILE.toml --encounters N --seed S --output table.parquet
                   [--method sobol|random] [--maneuver curvature|sharp] [--confidence C]
                   [--failures event|exclude] [--no-proposal] [--t-final T] [--dt DT]
                   [--engine auto|batch|single] [--transition heading|distance]
                   [--store DIR [--resume]] [--chunk-size N]
    ccm-opt --version

Exit codes (:mod:`ccm_opt.cli._exit`): 0 done (a flight flown to its end, whatever its
status: a collision is a result); 2 invalid input, refused before any work, the message naming
the flag and the value; 3 a flight that did not complete (``simulate``: the status
``Integrator_Failed``, ``Guidance_Stalled`` or ``Simulation_Incomplete``); 130 interrupted
(``sweep`` and ``assess``, their finished chunks kept).

An error of the library names its parameter (``detection_distance``, ``a_max`` in m/s^2);
at the command line it is said with the flag that set it (``--detection-distance``,
``--a-max-g`` in g): :func:`flag_error`.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from .._version import __version__
from ..errors import CCMError, InvalidParameterError
from ..models.geometry import G0
from ._exit import EPILOG, EXIT_INVALID
from .assess import add_assess_command
from .compare import add_compare_command
from .export import add_export_command
from .figures import add_figures_command
from .optimize import add_optimize_command
from .reproduce import add_reproduce_command
from .simulate import add_simulate_command
from .sweep import add_sweep_command

__all__ = ["FLAG_ALIASES", "flag_error", "main"]

FLAG_ALIASES = {
    "a_max": ("a_max_g", G0),
    "range": ("sensor_range", 1.0),
    "rate": ("sensor_rate", 1.0),
    "obstacle.radius": ("obstacle_radius", 1.0),
    "path": ("scenario", 1.0),  # the scenario file load_scenario reads
}
"""Library parameters set by a flag of another name: ``{parameter: (flag's dest, unit)}``,
the library's value being the flag's times ``unit`` (``--a-max-g`` is in g). Used only when
the flag was given; a parameter of the same name as a flag (``detection_distance``,
``--detection-distance``) needs no entry."""

_NOT_FLAGS = ("command", "run", "func")  # what set_defaults adds to the parsed arguments


def flag_error(err: InvalidParameterError, args: argparse.Namespace) -> InvalidParameterError:
    """``err`` said with the command-line flag that set its parameter, when a flag did.

    The library names its own parameters; a user of ``ccm-opt`` typed flags. A parameter is
    the flag's when the sub-command has a flag of its name (``t_final`` is ``--t-final``) or
    of :data:`FLAG_ALIASES` that was given; its value is then shown in the flag's unit.

    Parameters
    ----------
    err : InvalidParameterError
        As the library raised it.
    args : argparse.Namespace
        The parsed arguments of the sub-command (every flag of it, given or defaulted).

    Returns
    -------
    InvalidParameterError
        Naming ``--flag`` with the value in the flag's unit and the same reason; ``err``
        itself when no flag set the parameter (a field of a scenario file, say).

    Examples
    --------
    >>> import argparse
    >>> from ccm_opt.cli.command import flag_error
    >>> from ccm_opt.errors import InvalidParameterError
    >>> args = argparse.Namespace(speed=75.0, a_max_g=0.0, command="optimize")
    >>> str(flag_error(InvalidParameterError("a_max", 0.0, "must be positive"), args))
    '--a-max-g=0.0: must be positive'
    >>> str(flag_error(InvalidParameterError("start", (0, 0), "must be three numbers"), args))
    'start=(0, 0): must be three numbers'
    """
    given = vars(args)
    name = err.parameter
    if name in FLAG_ALIASES:
        dest, unit = FLAG_ALIASES[name]
        if given.get(dest) is None:
            return err
    elif name in given and name not in _NOT_FLAGS:
        dest, unit = name, 1.0
    else:
        return err
    value = err.value
    if unit != 1.0 and isinstance(value, int | float) and not isinstance(value, bool):
        value = float(f"{value / unit:.12g}")  # back in the flag's unit, without the ulp
    return InvalidParameterError(f"--{dest.replace('_', '-')}", value, err.reason)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ccm-opt",
        description="Collision cone method: optimal avoidance radius, thesis tables, replays.",
        epilog=EPILOG,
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
        add_export_command,
        add_assess_command,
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
        0 on success; 2 for invalid input (the message goes to standard error, naming the
        flag and the value: :func:`flag_error`); 3 when ``simulate``'s flight did not
        complete; 130 for a ``sweep`` or an ``assess`` stopped by Ctrl-C
        (:mod:`ccm_opt.cli._exit`).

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
    except InvalidParameterError as err:
        said = flag_error(err, args)
        missing = said is not err and said.value is None  # a flag that was not given
        text = f"{said.parameter} is not given: {said.reason}" if missing else str(said)
        print(f"ccm-opt: error: {text}", file=sys.stderr)
        return EXIT_INVALID
    except CCMError as err:
        print(f"ccm-opt: error: {err}", file=sys.stderr)
        return EXIT_INVALID
    except BrokenPipeError:  # output piped into a pager or `head` that closed early
        sys.stdout = open(os.devnull, "w")  # the interpreter flushes stdout at exit
        return 0
