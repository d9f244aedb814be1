"""``ccm-opt figures``: write the figure set of the notebooks and the README."""

from __future__ import annotations

from ..errors import InvalidParameterError
from ..plots.figure_set import FIGURES, write_figures

__all__ = ["add_figures_command", "run_figures_command"]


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
    >>> from ccm_opt.cli.figures import add_figures_command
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
    p.add_argument(
        "--only",
        nargs="+",
        choices=list(FIGURES),
        metavar="NAME",
        help="only these figures (see --list)",
    )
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
    >>> from ccm_opt.cli.figures import add_figures_command, run_figures_command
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
