"""``ccm-opt export``: write the guidance law and the radius sizing as a C99 library."""

from __future__ import annotations

from ..errors import InvalidParameterError
from ..export import LAWS, export_c

__all__ = ["add_export_command", "run_export_command"]

_FLAGS = {"directory": "--out", "laws": "--law", "lead": "--lead", "sizing": "--no-sizing"}
"""The flag that sets each parameter of :func:`~ccm_opt.export.export_c`."""


def add_export_command(subparsers) -> None:
    """Register ``ccm-opt export`` on an ``argparse`` sub-parser collection.

    ``ccm-opt export --out DIR [--law planar|3d|intruder ...] [--lead S] [--no-sizing]``

    ``--law 3d`` writes the geometric 3D law (``ccm_law3d_*``, which chooses its plane in
    flight) with the planar step it is built on; ``--law planar 3d`` names both.
    ``--law intruder`` writes the law against an intruder at constant velocity
    (``ccm_intruder_*``, its planner included), on its own.

    There is no ``--maneuver`` or ``--transition``: the library holds every maneuver and
    transition rule, chosen per flight in ``ccm_law_params`` (see
    :func:`~ccm_opt.export.export_c`, Notes).

    Parameters
    ----------
    subparsers
        The object returned by ``ArgumentParser.add_subparsers``.

    Returns
    -------
    None
        The ``export`` sub-command is added, running :func:`run_export_command`.

    Examples
    --------
    >>> import argparse
    >>> from ccm_opt.cli.export import add_export_command
    >>> parser = argparse.ArgumentParser(prog="ccm-opt")
    >>> add_export_command(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["export", "--out", "lib"])
    >>> args.out, args.law, args.lead, args.no_sizing
    ('lib', ['planar'], 0.0, False)
    """
    p = subparsers.add_parser(
        "export",
        help="write the guidance law and the radius sizing as a dependency-free C99 library",
        description=(
            "Write ccm.h, the CasADi-generated formulas, the law's step and the sizing, a "
            "Makefile and a CMakeLists.txt to a directory (see the guide 'Flying the law'). "
            "The maneuver (curvature or sharp) and the transition rule (heading or "
            "distance) are chosen per flight in ccm_law_params, not here."
        ),
    )
    p.add_argument("--out", required=True, help="output directory (created if needed)")
    p.add_argument(
        "--law",
        nargs="*",
        choices=list(LAWS),
        default=["planar"],
        help=(
            "the laws to export: planar (a plane given per flight), 3d (the geometric 3D "
            "law, which chooses its plane in flight; brings the planar step along), "
            "intruder (the law against an intruder at constant velocity, its planner "
            "included) (default: planar; none with --law alone)"
        ),
    )
    p.add_argument(
        "--lead",
        type=float,
        default=0.0,
        help="lead the law is exported for [s] (the header's CCM_DEFAULT_LEAD)",
    )
    p.add_argument("--no-sizing", action="store_true", help="leave out the radius sizing")
    p.set_defaults(run=run_export_command, func=run_export_command)


def run_export_command(args) -> int:
    """Run ``ccm-opt export`` for parsed ``args``; print the files written; exit code.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser :func:`add_export_command` extends.

    Returns
    -------
    int
        0 on success.

    Raises
    ------
    InvalidParameterError
        Naming the flag (``--out``, ``--law``, ``--lead``), before any file is written.

    Examples
    --------
    >>> import argparse, tempfile
    >>> from ccm_opt.cli.export import add_export_command, run_export_command
    >>> parser = argparse.ArgumentParser(prog="ccm-opt")
    >>> add_export_command(parser.add_subparsers(dest="command"))
    >>> out = tempfile.mkdtemp()
    >>> run_export_command(parser.parse_args(["export", "--out", out]))  # doctest: +ELLIPSIS
    /.../ccm.h
    ...
    0
    """
    try:
        files = export_c(args.out, laws=tuple(args.law), sizing=not args.no_sizing, lead=args.lead)
    except InvalidParameterError as err:
        flag = _FLAGS.get(err.parameter, err.parameter)
        raise InvalidParameterError(flag, err.value, err.reason) from None
    for path in (files.header, *files.sources, *files.build):
        print(path)
    return 0
