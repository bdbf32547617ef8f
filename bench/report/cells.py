"""Table cells and the text of numbers: what every section puts in its tables.

A cell is ``{"text": ..., "cls": ...}`` for the template; a table is headers, rows of cells
(or ``{"group": title}`` rows) and a caption.
"""

from __future__ import annotations

import math
from typing import Any


def fmt(x: Any, unit: str = "", sig: int = 2) -> str:
    """A number with its unit: ``1.8e-10 m``, ``0.86327 s``; a dash when absent."""
    if x is None or isinstance(x, bool):
        return "—" if x is None else ("yes" if x else "no")
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(v):
        return "—"
    if math.isinf(v):
        text = "∞" if v > 0 else "−∞"
    elif v == 0:
        text = "0"
    elif 1e-3 <= abs(v) < 1e5:
        text = f"{v:.{max(sig, 1)}g}" if sig > 3 else f"{v:.4g}"
    else:
        mant, exp = f"{v:.{max(sig - 1, 0)}e}".split("e")
        if "." in mant:
            mant = mant.rstrip("0").rstrip(".")
        text = f"{mant}e{int(exp)}"
    text = text.replace("-", "−")
    return f"{text} {unit}".strip()


def cell(text: str, cls: str | None = None) -> dict[str, Any]:
    """One table cell (text, CSS class)."""
    return {"text": text, "cls": cls}


def num(x: Any, unit: str = "", sig: int = 2) -> dict[str, Any]:
    """A numeric cell."""
    return cell(fmt(x, unit, sig), "num")


def verdict(passed: bool | None) -> dict[str, Any]:
    """A PASS / FAIL / info cell."""
    if passed is None:
        return cell("info", "info")
    return cell("PASS", "pass") if passed else cell("FAIL", "fail")


def table(headers: list[str], rows: list[Any], caption: str = "", cls: str = "") -> dict[str, Any]:
    """A table for the template: rows of cells, or ``{"group": title}`` rows that head the
    rows after them."""
    return {"headers": headers, "rows": rows, "caption": caption, "cls": cls}


def anchor(text: str) -> str:
    """An HTML id from a label."""
    return "".join(c if c.isalnum() else "-" for c in text.lower()).strip("-")
