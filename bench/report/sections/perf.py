"""The performance table, from ``perf/perf.json``."""

from __future__ import annotations

from typing import Any

from bench.report.cells import cell, fmt, num, table
from bench.report.page import Report, Section


def perf(report: Report) -> Section:
    """The performance table, when perf.json exists."""
    sec = Section("Performance", "perf")
    perf = report.inputs.perf
    if perf is None:
        sec.missing("Not measured yet: no perf/perf.json beside these results.")
        report.absent.append("performance (perf/perf.json)")
        return sec
    sec.text(f"From {report.inputs.perf_path}.")
    for caption, t in perf_tables(perf):
        t["caption"] = caption
        sec.table(t)
    return sec


def perf_tables(perf: Any) -> list[tuple[str, dict[str, Any]]]:
    """Tables from perf.json: ``{"rows": [{...}, ...]}``, a list of flat dicts, or a dict of
    them; any other shape becomes a key/value table."""
    if isinstance(perf, dict) and isinstance(perf.get("rows"), list):
        records, rest = perf["rows"], {k: v for k, v in perf.items() if k != "rows"}
    elif isinstance(perf, list):
        records, rest = perf, {}
    elif isinstance(perf, dict) and perf and all(isinstance(v, dict) for v in perf.values()):
        records, rest = [{"case": k, **v} for k, v in perf.items()], {}
    else:
        records, rest = [], perf if isinstance(perf, dict) else {"value": perf}
    out = []
    records = [r for r in records if isinstance(r, dict)]
    if records:
        headers: list[str] = []
        for r in records:
            headers += [k for k in r if k not in headers and not isinstance(r[k], dict | list)]
        rows = [[_perf_cell(r.get(h), h) for h in headers] for r in records]
        out.append(("Performance", table(headers, rows)))
    flat = [
        [cell(str(k)), _perf_cell(v, str(k))] for k, v in rest.items() if not isinstance(v, list)
    ]
    if flat:
        out.append(("Settings and machine", table(["key", "value"], flat)))
    return out


def _perf_cell(value: Any, key: str) -> dict[str, Any]:
    """A cell for one perf.json value; a number takes its unit from the key's suffix
    (``wall_s`` -> s)."""
    if isinstance(value, bool) or value is None:
        return cell(fmt(value))
    if isinstance(value, int | float):
        unit = key.rsplit("_", 1)[-1] if "_" in key else ""
        unit = unit if unit in ("s", "ms", "us", "Hz", "m", "rad", "N") else ""
        return num(value, unit, 4)
    if isinstance(value, dict):
        return cell(", ".join(f"{k} {v}" for k, v in value.items()))
    return cell(str(value))
