"""What the report reads from a tolerance study's summary: Fig. 9 curves and ATS radii.

Radii are in metres; an anchor set is ``fixed`` (the frame's attachment points, r_ATS),
``moving`` (the platform's, s_ATS) or ``both``.
"""

from __future__ import annotations

from typing import Any

from bench.report.cells import fmt
from bench.report.load import ScenarioResults
from bench.report.paper import PAPER_ATS, PAPER_ATS_TARGET


def paper_ats(s: ScenarioResults, which: str) -> float | None:
    """The paper's allowed radius [m] for an anchor set: the summary's, else the scenario
    file's, else :data:`~bench.report.paper.PAPER_ATS`."""
    value = s.summary.get(f"paper_ats_{which}_m")
    if value is None and s.scenario is not None and s.scenario.tolerance is not None:
        value = getattr(s.scenario.tolerance, f"paper_ats_{which}")
    return float(value) if value is not None else PAPER_ATS.get(which)


def targets(s: ScenarioResults) -> tuple[float | None, float | None]:
    """The precision to retain, position [m] and orientation [rad]: the summary's, else the
    scenario file's, else the paper's."""
    p = s.summary.get("target_position_error_m")
    a = s.summary.get("target_orientation_error_rad")
    tol = s.scenario.tolerance if s.scenario is not None else None
    if p is None and tol is not None:
        p, a = tol.target_position_error, tol.target_orientation_error
    return (
        p if p is not None else PAPER_ATS_TARGET[0],
        a if a is not None else PAPER_ATS_TARGET[1],
    )


def ats_entries(s: ScenarioResults) -> dict[str, dict[str, Any]]:
    """Allowed radius per anchor set: the sweep's ``ats`` entries (``status`` found,
    below_bracket or above_bracket), else the flat ``ats_radius_<set>_m`` keys."""
    ats = s.summary.get("ats")
    if isinstance(ats, dict) and ats:
        return {str(k): v for k, v in ats.items() if isinstance(v, dict)}
    out = {}
    for which in ("fixed", "moving", "both"):
        r = s.summary.get(f"ats_radius_{which}_m")
        if r is not None:
            out[which] = {"status": "found", "radius_m": r}
    return out


def outside_bracket(entry: dict[str, Any]) -> str | None:
    """``< bound`` or ``> bound`` [m] for a radius the sweep's radii did not bracket, else
    ``None`` (the radius was found)."""
    if entry.get("status", "found") == "found":
        return None
    side = "<" if entry["status"] == "below_bracket" else ">"
    return f"{side} {fmt(entry.get('bound_m'), 'm', 3)}"


def _unit_of(component: str) -> str:
    """``rad`` for a rotation component (``rx``...), else ``m``."""
    return "rad" if component.startswith("r") else "m"


def _block_curves(block: Any, n: int) -> dict[str, Any]:
    """Percentile curves of one error block of ``bench.cases.tolerance.summarise``."""
    out: dict[str, Any] = {}
    if not isinstance(block, dict):
        return out
    for key, name in (("position_m", "position"), ("orientation_rad", "orientation")):
        stats = block.get(key)
        if isinstance(stats, dict) and isinstance(stats.get("p"), list) and len(stats["p"]) == n:
            out[name] = stats["p"]
    comps = block.get("components_p")
    if isinstance(comps, dict):
        out["components"] = {
            f"{c}_{_unit_of(c)}": v for c, v in comps.items() if isinstance(v, list) and len(v) == n
        }
    return out


def normalise_curves(raw: Any) -> dict[str, dict[str, Any]]:
    """Fig. 9 curves from a tolerance summary, keyed by anchor set.

    Two layouts are read. The sweep's (``bench.cases.tolerance.summarise``)::

        {set: {"radius_m": [...], "failed": [...],
               "tracking": {"position_m": {"p": [...]}, "orientation_rad": {"p": [...]},
                            "components_p": {"x": [...], ..., "rz": [...]}},
               "induced": {...same...}}}

    gives ``position`` / ``orientation`` from ``tracking`` (the error against the desired
    trajectory, as in the paper), ``position_induced`` / ``orientation_induced`` from
    ``induced`` (the error the tolerances add to the nominal closed loop) and the components
    from ``induced`` (else ``tracking``). A flat one::

        {set: {"radius_m": [...], "position_p95_m": [...], "orientation_p95_rad": [...],
               "components": {"x_m": [...], ..., "rz_rad": [...]}}}

    is read as is (any percentile). Lists whose length is not that of ``radius_m`` are
    dropped, and so are sets without radii.
    """
    if not isinstance(raw, dict):
        return {}
    out: dict[str, dict[str, Any]] = {}
    for name, curve in raw.items():
        if not isinstance(curve, dict) or not curve.get("radius_m"):
            continue
        n = len(curve["radius_m"])
        item: dict[str, Any] = {"radius_m": list(curve["radius_m"])}
        if "tracking" in curve or "induced" in curve:
            tracking = _block_curves(curve.get("tracking"), n)
            induced = _block_curves(curve.get("induced"), n)
            item.update({k: v for k, v in tracking.items() if k != "components"})
            for key in ("position", "orientation"):
                if key in induced:
                    item[f"{key}_induced"] = induced[key]
            comps = induced.get("components") or tracking.get("components")
            if comps:
                item["components"] = comps
            if isinstance(curve.get("failed"), list) and len(curve["failed"]) == n:
                item["failed"] = curve["failed"]
        else:
            for key, value in curve.items():
                if not isinstance(value, list) or len(value) != n:
                    continue
                if key.startswith("position") and key.endswith("_m"):
                    item.setdefault("position", value)
                elif key.startswith("orientation") and key.endswith("_rad"):
                    item.setdefault("orientation", value)
            comps = curve.get("components")
            if isinstance(comps, dict):
                item["components"] = {
                    k: v for k, v in comps.items() if isinstance(v, list) and len(v) == n
                }
        order = sorted(range(n), key=lambda k: float(item["radius_m"][k]))
        for key, value in list(item.items()):
            if isinstance(value, list):
                item[key] = [value[k] for k in order]
        if "components" in item:
            item["components"] = {k: [v[i] for i in order] for k, v in item["components"].items()}
        out[str(name)] = item
    return out
