"""Table cells and the text of numbers: what every section puts in its tables.

A cell is ``{"text": ..., "cls": ...}`` for the template; a table is headers, rows of cells
(or ``{"group": title}`` rows) and a caption.

No cell holds a serialised container. :func:`cell` refuses a dict, list or other non-string
text, and a string that reads like a printed Python or JSON container (``{'``, ``["``, ``[1.5,
...``); :func:`table` checks every cell again, naming the column. Either is a
:class:`~bench.report.load.ReportError` while the page is built: a nested value must be laid
out by its section (as its own table, or joined by :func:`value_text`), never printed whole.
"""

from __future__ import annotations

import math
import re
from typing import Any

from bench.report.load import ReportError

#: Text that reads like a printed container: a brace or bracket opening a quoted key, a
#: nested container, or a comma-separated run of numbers.
_SERIALISED = re.compile(r"[\[{(]\s*['\"\[{]|\[\s*[-+]?\d[\d.eE+-]*\s*,|\{\s*\}|\[\s*\]")

#: Key suffixes and the unit they name, longest first (``cable_density_kg_m`` is kg/m).
_SUFFIX_UNITS = (
    ("_N_per_m", "N/m"),
    ("_per_s2", "1/s²"),
    ("_kg_m", "kg/m"),
    ("_bytes", "bytes"),
    ("_mhz", "MHz"),
    ("_hz", "Hz"),
    ("_rad", "rad"),
    ("_s", "s"),
    ("_m", "m"),
    ("_N", "N"),
)

#: Time units by size, for :func:`seconds`.
_TIME_UNITS = ((1.0, "s"), (1e-3, "ms"), (1e-6, "µs"), (1e-9, "ns"))


def fmt(x: Any, unit: str = "", sig: int = 2) -> str:
    """A number with its unit: ``1.8e-10 m``, ``0.86327 s``; a dash when absent."""
    if x is None or isinstance(x, bool):
        return "—" if x is None else ("yes" if x else "no")
    if isinstance(x, dict | list | tuple | set):
        raise ReportError(f"a {type(x).__name__} given as a number: {str(x)[:60]}")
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


def seconds(x: Any, sig: int = 3) -> str:
    """A duration [s] in the unit that suits its size, to ``sig`` digits or to the unit when
    larger: ``1.9 s``, ``339 µs``, ``21.8 ms``, ``1441 s``."""
    if x is None or isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        return fmt(x, "s")
    size = abs(float(x))
    scale, unit = next(((s, u) for s, u in _TIME_UNITS if size >= s), _TIME_UNITS[-1])
    if size == 0:
        scale, unit = 1.0, "s"
    value = float(x) / scale
    text = f"{value:.0f}" if abs(value) >= 10 ** (sig - 1) else f"{value:.{sig}g}"
    return f"{text} {unit}".replace("-", "−")


def mebibytes(x: Any) -> str:
    """A size [bytes] in MiB: ``334 MiB``."""
    if x is None or isinstance(x, bool) or not isinstance(x, int | float):
        return fmt(x)
    return f"{float(x) / 2**20:.4g} MiB"


def key_unit(key: str) -> tuple[str, str]:
    """A result key split into its label and the unit its suffix names:
    ``"max_tracking_error_m"`` -> ``("max tracking error", "m")``; no unit -> ``""``."""
    for suffix, unit in _SUFFIX_UNITS:
        if key.endswith(suffix) and len(key) > len(suffix):
            return key[: -len(suffix)].replace("_", " "), unit
    return key.replace("_", " "), ""


def scalar_text(value: Any, unit: str = "", sig: int = 3) -> str:
    """One scalar in a unit: durations [s] scaled (s, ms, µs), sizes [bytes] in MiB, whole
    numbers without a decimal point, other numbers to ``sig`` digits, strings as they are."""
    if isinstance(value, dict | list | tuple | set):
        raise ReportError(f"a {type(value).__name__} given as a scalar: {str(value)[:60]}")
    if value is None or isinstance(value, bool) or isinstance(value, str):
        return fmt(value) if not isinstance(value, str) else value
    if not isinstance(value, int | float):
        return str(value)
    if unit == "s":
        return seconds(value, sig)
    if unit == "bytes":
        return mebibytes(value)
    if math.isfinite(value) and float(value).is_integer() and abs(value) < 1e12:
        return f"{int(value)} {unit}".strip().replace("-", "−")
    return fmt(value, unit, sig)


def value_text(value: Any, key: str = "", sig: int = 3) -> str:
    """The text of a stored value for a cell, its unit taken from the key's suffix.

    Scalars as :func:`scalar_text`; a list of scalars joined by commas, a list of such lists by
    semicolons (``1000, 10 s; 500, 10 s``).

    Raises:
        ReportError: the value is (or holds) a dict: it belongs in a table of its own.
    """
    unit = key_unit(key)[1]
    if isinstance(value, list | tuple):
        if all(isinstance(v, list | tuple) for v in value) and value:
            return "; ".join(", ".join(scalar_text(x, "", sig) for x in v) for v in value)
        return ", ".join(scalar_text(v, unit, sig) for v in value) if value else "—"
    return scalar_text(value, unit, sig)


def check_text(text: Any, where: str = "") -> str:
    """The text of a cell, checked: a string that holds no serialised container.

    Raises:
        ReportError: ``text`` is not a string, or reads like a printed dict or list.
    """
    place = f" ({where})" if where else ""
    if not isinstance(text, str):
        shown = str(text).replace("\n", " ")[:60]
        raise ReportError(f"table cell{place} holds a {type(text).__name__}, not text: {shown}")
    if _SERIALISED.search(text):
        shown = text.replace("\n", " ")[:60]
        raise ReportError(f"table cell{place} holds a serialised container: {shown}")
    return text


def cell(text: str, cls: str | None = None) -> dict[str, Any]:
    """One table cell (text, CSS class); refuses a container or its printed text."""
    return {"text": check_text(text), "cls": cls}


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
    rows after them. Every cell is checked (:func:`check_text`), naming its column."""
    for row in rows:
        if isinstance(row, dict):
            check_text(row.get("group"), f"{caption or 'table'}: group row")
            continue
        for k, c in enumerate(row):
            column = headers[k] if k < len(headers) and headers[k] else f"column {k + 1}"
            if not isinstance(c, dict) or "text" not in c:
                raise ReportError(f"{caption or 'table'}: {column}: not a cell: {str(c)[:60]}")
            check_text(c["text"], f"{caption or 'table'}: {column}")
    return {"headers": headers, "rows": rows, "caption": caption, "cls": cls}


def anchor(text: str) -> str:
    """An HTML id from a label."""
    return "".join(c if c.isalnum() else "-" for c in text.lower()).strip("-")


def commit_text(commit: Any, modified: Any) -> str:
    """A commit and the state of the work tree it was measured from: ``2e67d71 (clean work
    tree)`` only when ``modified`` is False; True says modified; None or absent says the state
    was not recorded."""
    if modified is False:
        state = "clean work tree"
    elif modified is True:
        state = "modified work tree: uncommitted changes to tracked files"
    else:
        state = "work-tree state not recorded"
    return f"{commit if commit else 'unknown commit'} ({state})"
