"""The performance section, from ``perf/perf.json`` (written by ``cdrpm-bench perf``).

The document is laid out from its own keys, so a ratio, target, timing or limit added to it
shows here without a change to this module:

- ``ratios`` and ``targets``: one table of every ratio (value, target, met) and a figure of
  the ratios against their targets;
- ``timings``: every measurement (a mapping with ``median_s``) as a row: its median in the
  time unit that suits it, the spread of its repeats and its other fields; a list of records
  in it (the calibration runs) as a table of its own; the other scalars as settings;
- ``provenance``: the commit with the state of its work tree, the machine, the libraries;
- ``notes``: a list;
- every other key (``flops``, ``limits``, ``compile``, ``memory``, ``workload``...): scalars in
  a key/value table, a mapping of records as one table (a row per record), a list of records
  as a table, a list of long strings as a list.

Units come from the keys' suffixes (:func:`bench.report.cells.key_unit`): ``_s`` durations in
s, ms or µs, ``_bytes`` in MiB, ``_m`` in m. No value is printed as a container
(:mod:`bench.report.cells` refuses it).
"""

from __future__ import annotations

import re
from typing import Any

import bench.report.figures as fg
from bench.report.cells import (
    cell,
    commit_text,
    fmt,
    key_unit,
    seconds,
    table,
    value_text,
    verdict,
)
from bench.report.page import Report, Section

#: A string longer than this [characters] is a paragraph, not a table cell.
_LONG = 120

_TARGET = re.compile(r"^\s*(<=|>=|≤|≥|<|>)\s*([-+]?[0-9.]+(?:[eE][-+]?\d+)?)\s*$")


def perf(report: Report) -> Section:
    """The performance section, when perf.json exists."""
    sec = Section("Performance", "perf", newpage=True)
    doc = report.inputs.perf
    if doc is None:
        sec.missing("Not measured yet: no perf/perf.json beside these results.")
        report.absent.append("performance (perf/perf.json)")
        return sec
    if not isinstance(doc, dict):
        sec.text(f"From {report.inputs.perf_path}.")
        _generic(sec, "perf.json", doc)
        return sec
    mode = doc.get("mode")
    sec.text(
        f"From {report.inputs.perf_path}"
        + (f" (`cdrpm-bench perf`, {mode} run)" if isinstance(mode, str) else "")
        + ". Every ratio is measured against a baseline timed in the same run; medians over "
        "the repeats."
    )
    if isinstance(doc.get("provenance"), dict):
        sec.table(provenance_table(doc["provenance"]))
    ratio_blocks(sec, doc.get("ratios"), doc.get("targets"))
    if isinstance(doc.get("timings"), dict):
        timing_blocks(sec, doc["timings"])
    # a named key of another shape than expected is laid out generically, not dropped
    laid_out = {"mode", "ratios", "targets", "notes"}
    laid_out |= {k for k in ("provenance", "timings") if isinstance(doc.get(k), dict)}
    loose = []
    for key, value in doc.items():
        if key in laid_out:
            continue
        if _is_flat(value) and not (isinstance(value, str) and len(value) > _LONG):
            loose.append([cell(key, "code"), _field(value, key, False)])
            continue
        sec.heading(key.replace("_", " ").capitalize())
        _generic(sec, key, value, top=True)
    if loose:
        sec.heading("Other values")
        sec.table(table(["", ""], loose, "Top-level values of perf.json", "keyvalue"))
    if doc.get("notes"):
        sec.heading("Notes")
        _generic(sec, "notes", doc["notes"], top=True)
    return sec


def parse_target(text: Any) -> tuple[str, float] | None:
    """``"<= 0.5"`` -> ``("<=", 0.5)``; None for anything else."""
    match = _TARGET.match(text) if isinstance(text, str) else None
    if match is None:
        return None
    op = {"≤": "<=", "≥": ">="}.get(match.group(1), match.group(1))
    return op, float(match.group(2))


def _target_text(target: Any) -> str:
    """``"<= 0.5"`` -> ``"≤ 0.5"``; ``none`` when the ratio has no target."""
    if target is None:
        return "none"
    return str(target).replace("<=", "≤").replace(">=", "≥")


def ratio_rows(ratios: Any, targets: Any) -> list[dict[str, Any]]:
    """Every ratio, those with a target first: name, value, target text, parsed target, met,
    and any other field of its target entry."""
    ratios = ratios if isinstance(ratios, dict) else {}
    targets = targets if isinstance(targets, dict) else {}
    out = []
    for name in [*targets, *(k for k in ratios if k not in targets)]:
        entry = targets.get(name)
        entry = entry if isinstance(entry, dict) else {}
        value = ratios.get(name, entry.get("value"))
        if isinstance(value, dict):  # a ratio given as ``{value, target, met}``
            entry = {**value, **entry}
            value = value.get("value")
        met = entry.get("met")
        extra = {k: v for k, v in entry.items() if k not in ("target", "value", "met")}
        out.append(
            {
                "name": name,
                "value": value if isinstance(value, int | float) else None,
                "target": entry.get("target"),
                "parsed": parse_target(entry.get("target")),
                "met": met if isinstance(met, bool) else None,
                "extra": extra,
            }
        )
    return out


def ratio_blocks(sec: Section, ratios: Any, targets: Any) -> None:
    """The ratios against their targets: a sentence, the table and the figure."""
    rows = ratio_rows(ratios, targets)
    if not rows:
        sec.missing("No ratios in this perf.json.")
        return
    sec.heading("Ratios against their targets")
    judged = [r for r in rows if r["met"] is not None]
    missed = [r["name"] for r in judged if not r["met"]]
    if judged:
        sec.text(
            f"{sum(1 for r in judged if r['met'])} of {len(judged)} targets met"
            + (f"; not met: {', '.join(missed)}." if missed else ".")
        )
    extra_keys: list[str] = []
    for r in rows:
        extra_keys += [k for k in r["extra"] if k not in extra_keys]
    body = [
        [
            cell(r["name"], "code"),
            cell(fmt(r["value"], "", 3), "num"),
            cell(_target_text(r["target"]), "nowrap"),
            verdict(r["met"]) if r["target"] is not None else cell("—"),
            *(_field(r["extra"].get(k), k) for k in extra_keys),
        ]
        for r in rows
    ]
    sec.table(
        table(
            ["ratio", "value", "target", "met", *extra_keys],
            body,
            "Ratios (dimensionless), those with a target first",
        )
    )
    sec.figure(
        fg.ratios(
            [r["name"] for r in rows],
            [r["value"] for r in rows],
            [r["parsed"] for r in rows],
            "Ratios against their targets",
        ),
        "Bar chart of every performance ratio on a log axis with its target marked",
        "Each ratio on a log axis; the black mark is its target, green where it is met, red "
        "where not, grey where the ratio has no target; the dotted line is 1.",
    )


def provenance_table(prov: dict[str, Any]) -> dict[str, Any]:
    """Where and from what the performance was measured, the work-tree state stated."""
    state = commit_text(prov.get("commit"), prov.get("worktree_modified"))
    rows = [[cell("commit", "key"), cell(state)]]
    for key, value in prov.items():
        if key in ("commit", "worktree_modified"):
            continue
        if isinstance(value, dict):
            text = ", ".join(f"{k} {value_text(v, k)}" for k, v in sorted(value.items()))
        else:
            text = value_text(value, key)
        rows.append([cell(key, "key"), cell(text)])
    return table(["", ""], rows, "Measured on", cls="keyvalue")


def timing_blocks(sec: Section, timings: dict[str, Any]) -> None:
    """Absolute medians: one row per measurement; record lists and settings after."""
    measured: list[list[dict[str, Any]]] = []
    settings: list[list[dict[str, Any]]] = []
    records: list[tuple[str, list[dict[str, Any]]]] = []
    _walk_timings(timings, "", measured, settings, records)
    sec.heading("Absolute medians")
    if measured:
        sec.table(
            table(
                ["measurement", "median", "repeats", "detail"],
                measured,
                "Medians over the repeats (timings in perf.json), wall time",
            )
        )
    for path, items in records:
        sec.table(_records_table(items, f"{path} (timings)"))
    if settings:
        sec.table(table(["setting", "value"], settings, "Settings of the timed runs", "keyvalue"))


def _walk_timings(
    node: dict[str, Any],
    path: str,
    measured: list[list[dict[str, Any]]],
    settings: list[list[dict[str, Any]]],
    records: list[tuple[str, list[dict[str, Any]]]],
) -> None:
    for key, value in node.items():
        where = f"{path}.{key}" if path else key
        if isinstance(value, dict) and "median_s" in value:
            measured.append(_measurement(where, value))
            rest = {k: v for k, v in value.items() if isinstance(v, dict) or _is_records(v)}
            _walk_timings(rest, where, measured, settings, records)
        elif isinstance(value, dict):
            _walk_timings(value, where, measured, settings, records)
        elif _is_records(value):
            records.append((where, value))
        elif _is_flat(value):
            settings.append([cell(where, "code"), _field(value, key, False)])
        else:
            settings.append([cell(where, "code"), cell(f"{len(value)} entries")])


def _measurement(path: str, entry: dict[str, Any]) -> list[dict[str, Any]]:
    """A measurement's row: path, median (per what its ``unit`` names), repeats, detail."""
    median = seconds(entry["median_s"])
    unit = entry.get("unit")
    if isinstance(unit, str) and unit.startswith("s/"):
        median += f" per {unit[2:]}"
    repeats = entry.get("repeats_s")
    if isinstance(repeats, list) and repeats and all(_is_number(r) for r in repeats):
        spread = f"{len(repeats)}: {seconds(min(repeats))} to {seconds(max(repeats))}"
    else:
        spread = "—"
    detail = [
        f"{key_unit(k)[0]} {value_text(v, k)}"
        for k, v in entry.items()
        if k not in ("median_s", "repeats_s", "unit") and _is_flat(v)
    ]
    return [
        cell(path, "code"),
        cell(median, "num"),
        cell(spread, "nowrap"),
        cell(", ".join(detail) or "—"),
    ]


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _is_scalar(value: Any) -> bool:
    return value is None or isinstance(value, str | int | float | bool)


def _is_flat(value: Any) -> bool:
    """A scalar, a list of scalars, or a list of such lists: text for one cell."""
    if _is_scalar(value):
        return True
    if isinstance(value, list):
        return all(_is_scalar(v) for v in value) or all(
            isinstance(v, list) and all(_is_scalar(x) for x in v) for v in value
        )
    return False


def _is_records(value: Any) -> bool:
    """A non-empty list of mappings."""
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _field(value: Any, key: str, align: bool = True) -> dict[str, Any]:
    """One flat value's cell; numbers right-aligned in a column (``align``), not in a
    key/value table."""
    return cell(value_text(value, key), "num" if align and _is_number(value) else None)


def _records_table(items: list[dict[str, Any]], caption: str, first: str = "") -> dict[str, Any]:
    """A list of mappings as a table: a column per key (the first mapping's order); a nested
    value becomes a count."""
    keys: list[str] = []
    for item in items:
        keys += [k for k in item if k not in keys]
    rows = []
    for item in items:
        row = []
        for k in keys:
            v = item.get(k)
            row.append(_field(v, k) if _is_flat(v) else cell(f"{len(v or ())} entries"))
        rows.append(row)
    headers = [_header(k) for k in keys]
    if first:  # the first column names the records: keys as the document spells them
        headers[0] = first
        for row in rows:
            row[0] = cell(row[0]["text"], "code")
    return table(headers, rows, caption)


def _header(key: str) -> str:
    """A column heading with its unit: ``error_m`` -> ``error [m]``."""
    label, unit = key_unit(key)
    unit = {"bytes": "MiB", "s": ""}.get(unit, unit)
    return f"{label} [{unit}]" if unit else label


def _pairs(items: list[tuple[str, Any]], caption: str) -> dict[str, Any]:
    """A key/value table of flat values, the keys as the document spells them."""
    return table(
        ["", ""], [[cell(k, "code"), _field(v, k, False)] for k, v in items], caption, "keyvalue"
    )


def _generic(sec: Section, name: str, value: Any, top: bool = False) -> None:
    """Any value of the document, laid out by its shape (see the module's docstring); a
    top-level key (``top``) is the heading above, so its own table has no caption."""
    caption = "" if top else name
    if _is_records(value):
        sec.table(_records_table(value, caption))
        return
    if isinstance(value, list):
        long = [v for v in value if isinstance(v, str) and len(v) > _LONG // 2]
        if long and len(long) == len(value):
            sec.blocks.append({"kind": "list", "items": list(value)})
        elif _is_flat(value):
            sec.table(_pairs([(name, value)], ""))
        else:  # a mixed list: each entry by its own shape
            for k, item in enumerate(value):
                _generic(sec, f"{name} {k + 1}", item)
        return
    if not isinstance(value, dict):
        if isinstance(value, str) and len(value) > _LONG:
            sec.text(value)
        else:
            sec.table(_pairs([(name, value)], ""))
        return
    pairs = []
    paragraphs = []
    for key, v in value.items():
        if isinstance(v, str) and len(v) > _LONG:
            paragraphs.append(f"{key}: {v}")
        elif _is_flat(v):
            pairs.append((key, v))
    if pairs:
        sec.table(_pairs(pairs, caption))
    for text in paragraphs:
        sec.text(text)
    nested = {k: v for k, v in value.items() if isinstance(v, dict)}
    if nested and all(all(_is_flat(x) for x in v.values()) for v in nested.values()):
        sec.table(_records_table([{"": k, **v} for k, v in nested.items()], caption, name))
    else:
        for key, v in nested.items():
            _generic(sec, f"{name}.{key}", v)
    for key, v in value.items():
        if _is_records(v):
            sec.table(_records_table(v, f"{name}.{key}"))
        elif isinstance(v, list) and not _is_flat(v):
            _generic(sec, f"{name}.{key}", v)
