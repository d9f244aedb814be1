"""Formatting shared by the sub-commands: JSON-safe values, flat tables, compact numbers."""

from __future__ import annotations

import math

import pandas as pd

__all__ = ["flat", "jsonable", "markdown", "trim"]


def jsonable(d: dict) -> dict:
    """``d`` with numpy scalars as Python numbers and NaN or inf as None (JSON has neither)."""
    out = {}
    for k, v in d.items():
        v = v.item() if hasattr(v, "item") else v
        out[k] = None if isinstance(v, float) and not math.isfinite(v) else v
    return out


def flat(table: pd.DataFrame) -> pd.DataFrame:
    """A two-level column table with ``a_b`` column names and its index as a column."""
    flat = table.copy()
    flat.columns = [f"{a}_{b}" if b else a for a, b in table.columns]
    return flat.reset_index()


def markdown(df: pd.DataFrame) -> str:
    """A table as GitHub Markdown, numbers to four significant digits, NaN blank."""

    def cell(v):
        if isinstance(v, float):
            return "" if math.isnan(v) else f"{v:.4g}"
        return str(v)

    head = "| " + " | ".join(df.columns) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    rows = ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, rule, *rows])


def trim(x: float) -> str:
    """Three decimals at most, trailing zeros dropped: 115, 104.7, -0.007."""
    text = f"{x:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text
