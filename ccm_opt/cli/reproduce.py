"""``ccm-opt reproduce``: the thesis's Tables 5 and 7 solved again, beside its numbers."""

from __future__ import annotations

import argparse
import json

import pandas as pd

from ..optimize.radius import METHODS
from ..studies.thesis import QUANTITIES, printed_rounding, reproduce_table
from ._format import flat, jsonable, markdown, trim

__all__ = ["add_reproduce_command", "run_reproduce"]

_TITLES = {
    5: "Table 5: avoidance radius against detection distance (V = 75 m/s, r_obstacle = 50 m, "
    "a_max = 5 g)",
    7: "Table 7: avoidance radius against speed (dd = 200 m, r_obstacle = 50 m, a_max = 5 g)",
}


def add_reproduce_command(subparsers) -> None:
    """Register ``ccm-opt reproduce`` on an ``argparse`` sub-parser collection.

    ``ccm-opt reproduce [--table 5|7|all] [--method kkt|closed_form|grid]
    [--format text|csv|json|markdown]``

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
    >>> from ccm_opt.cli.reproduce import add_reproduce_command
    >>> parser = argparse.ArgumentParser(prog="ccm-opt")
    >>> add_reproduce_command(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["reproduce", "--table", "7"])
    >>> args.table, args.method, args.format
    ('7', 'kkt', 'text')
    """
    rep = subparsers.add_parser("reproduce", help="the thesis's Tables 5 and 7 beside ours")
    rep.add_argument("--table", choices=["5", "7", "all"], default="all")
    rep.add_argument("--method", choices=list(METHODS), default="kkt")
    rep.add_argument("--format", choices=["text", "csv", "json", "markdown"], default="text")
    rep.set_defaults(run=run_reproduce)


def _rows(keys) -> str:
    return ", ".join(str(k) for k in keys) or "-"


def _text(number: int, table: pd.DataFrame, method: str) -> str:
    # the per-cell verdicts are listed below the table, with their figures
    cell_verdicts = [c for c in table.columns if c[1] in ("agrees", "reason")]
    shown = table[[c for c in table.columns if c[0] != "note" and c not in cell_verdicts]]
    body = shown.to_string(float_format=trim, na_rep="-")
    lines = [
        f"{_TITLES[number]} - method {method}",
        body,
        "Printed digits (rule; rows that only rounding, only truncation, neither rule gives):",
    ]
    for q, rule in printed_rounding(number).iterrows():
        if rule["rule"] in ("ceil", "floor"):
            lines.append(f"  {q:<13} {rule['rule']:<7} {rule['source']}")
        else:
            lines.append(
                f"  {q:<13} {rule['rule']:<7} rounded {_rows(rule['rounded'])}; truncated "
                f"{_rows(rule['truncated'])}; neither {_rows(rule['unexplained'])}"
            )
    agree = int(table[("agrees", "")].sum())
    compared = table[("solution", "thesis")] & table[("solution", "ours")]
    bad = int((~table.loc[compared, [(q, "agrees") for q in QUANTITIES]]).to_numpy().sum())
    lines.append(
        f"{agree}/{len(table)} rows agree to the printed digits; {bad} of "
        f"{int(compared.sum()) * len(QUANTITIES)} cells do not:"
    )
    for key, note in table[("note", "")].items():
        if note:
            lines.append(f"  {table.index.name} = {key}: {note}")
    return "\n".join(lines)


def run_reproduce(args: argparse.Namespace) -> int:
    """Run ``ccm-opt reproduce`` for parsed ``args``: print the tables; return 0.

    Parameters
    ----------
    args : argparse.Namespace
        As parsed by the parser of :func:`add_reproduce_command`.

    Returns
    -------
    int
        0: each table is :func:`~ccm_opt.studies.thesis.reproduce_table`, printed as aligned
        text followed by the rule of each column's printed digits
        (:func:`~ccm_opt.studies.thesis.printed_rounding`) and every disagreeing cell with
        its reason and figures, or as CSV, JSON or Markdown with flat column names (each
        cell's ``_agrees`` and ``_reason`` included).

    Examples
    --------
    >>> import argparse
    >>> from ccm_opt.cli.reproduce import add_reproduce_command, run_reproduce
    >>> parser = argparse.ArgumentParser(prog="ccm-opt")
    >>> add_reproduce_command(parser.add_subparsers(dest="command"))
    >>> run_reproduce(parser.parse_args(["reproduce", "--table", "7"]))  # doctest: +ELLIPSIS
    Table 7: avoidance radius against speed ...
    0
    """
    numbers = [5, 7] if args.table == "all" else [int(args.table)]
    tables = {n: reproduce_table(n, method=args.method) for n in numbers}
    if args.format == "json":
        payload = {
            f"table{n}": [jsonable(r) for r in flat(t).to_dict(orient="records")]
            for n, t in tables.items()
        }
        print(json.dumps(payload, indent=2))
        return 0
    parts = []
    for n, t in tables.items():
        if args.format == "csv":
            parts.append(flat(t).to_csv(index=False).rstrip("\n"))
        elif args.format == "markdown":
            parts.append(f"**{_TITLES[n]}** (method {args.method})\n\n{markdown(flat(t))}")
        else:
            parts.append(_text(n, t, args.method))
    print("\n\n".join(parts))
    return 0
