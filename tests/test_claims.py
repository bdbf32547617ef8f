"""The report's "Paper claims" section: its rules read the stored numbers.

That the PDF built from the committed results holds every claim with a status is checked in
``tests/test_report.py``, on the one report it builds from them. The rule checks feed the
claims synthetic summaries on either side of the paper's bounds, so that a status that did not
follow the numbers would fail.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path

import pytest

from bench.report.claims_table import (
    CLAIMS,
    NOT_REPRODUCED,
    NOT_TESTED,
    PARTLY,
    REFUTED,
    REPRODUCED,
    STATUSES,
)
from bench.report.load import Inputs, ScenarioResults, collect
from bench.report.page import Report
from bench.report.sections.claims import claims, verdicts

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "reports"


def _need(ok: bool, what: str) -> None:
    if not ok:
        if os.environ.get("CI"):
            pytest.fail(f"{what} is required in CI")
        pytest.skip(f"{what} not installed")


def _committed_inputs() -> Inputs:
    return collect([COMMITTED / "results"])


def test_there_are_at_least_15_claims_with_known_statuses() -> None:
    assert len(CLAIMS) >= 15
    assert len({c.key for c in CLAIMS}) == len(CLAIMS)
    found = verdicts(Report(_committed_inputs()))
    assert all(v.status in STATUSES for _, v in found), found
    assert all(v.evidence for _, v in found)
    # the claims the section must hold
    keys = {c.key for c in CLAIMS}
    must = {"table_i", "pairing", "eq2", "eq6", "eq7", "eq10", "eq12", "gyroscopic"}
    must |= {"runge_kutta", "static", "fig4", "radial", "tension", "tracking", "ats", "ratio"}
    must |= {"z_orientation", "cable_weight", "platform_points", "factor_rationale", "eq19"}
    must |= {"pd_vibration", "tool_offset", "overconstraint", "target_vs_tracking"}
    assert must <= keys, must - keys


def _with(inputs: Inputs, scenario_id: str, change: dict[str, object]) -> Inputs:
    """The inputs with one stored summary's entries replaced."""
    out = copy.copy(inputs)
    out.scenarios = []
    for s in inputs.scenarios:
        summary = copy.deepcopy(s.summary)
        if s.id == scenario_id:
            summary.update(change)
        out.scenarios.append(ScenarioResults(s.folder, summary))
    return out


def _status(inputs: Inputs, key: str) -> str:
    return dict(verdicts(Report(inputs)))[key].status


def test_statuses_follow_the_stored_numbers() -> None:
    """Move a stored figure across the paper's bound and the status turns with it."""
    inputs = _committed_inputs()
    six = next(s for s in inputs.scenarios if s.id == "pd.six_dof").summary
    # tracking: 0.2 mm in one engine is outside the paper's 0.1 mm
    tracking = copy.deepcopy(six["tracking"])
    assert _status(_with(inputs, "pd.six_dof", {"tracking": tracking}), "tracking") == REPRODUCED
    tracking["mujoco"]["max_tracking_position_error_m"] = 2e-4  # [m]
    assert _status(_with(inputs, "pd.six_dof", {"tracking": tracking}), "tracking") == REFUTED
    # radial force: 0.2 % of the tension is above the paper's 0.1 %
    inertia = copy.deepcopy(six["cable_inertia"])
    inertia["max_radial_to_tension_ratio"] = 2e-3
    assert _status(_with(inputs, "pd.six_dof", {"cable_inertia": inertia}), "radial") == REFUTED
    # 340 N reached: the tension claim becomes checkable and holds
    inertia = copy.deepcopy(six["cable_inertia"])
    inertia["peak_tension_N"] = 345.0
    assert _status(_with(inputs, "pd.six_dof", {"cable_inertia": inertia}), "tension") == REPRODUCED
    # the weight's 0.099 N is below 0.1 % of the 100 N tension but above the cables' inertial
    # forces; with inertial forces above it both readings justify the omission
    inertia = copy.deepcopy(six["cable_inertia"])
    inertia["max_radial_inertial_N"] = 0.5  # [N]
    changed = _with(inputs, "pd.six_dof", {"cable_inertia": inertia})
    assert _status(inputs, "cable_weight") == PARTLY
    assert _status(changed, "cable_weight") == REPRODUCED
    # a tracking error of 2e-5 m, above the 1.5e-5 m target, leaves the target unreachable
    tracking = copy.deepcopy(six["tracking"])
    assert _status(inputs, "target_vs_tracking") == PARTLY
    tracking["mujoco"]["max_tracking_position_error_m"] = 2e-5  # [m]
    changed = _with(inputs, "pd.six_dof", {"tracking": tracking})
    assert _status(changed, "target_vs_tracking") == REFUTED


def test_ats_rules_read_the_radii() -> None:
    inputs = _committed_inputs()
    assert inputs.tolerance, "committed tolerance studies missing"
    study = inputs.tolerance[0]
    summary = copy.deepcopy(study.summary)
    summary["ats"] = {
        "fixed": {"status": "found", "radius_m": 0.011},
        "moving": {"status": "found", "radius_m": 0.0028},
    }
    summary["sensitivity_ratio"] = 0.011 / 0.0028
    near = copy.copy(inputs)
    near.tolerance = [ScenarioResults(study.folder, summary)]
    assert _status(near, "ats") == REPRODUCED
    assert _status(near, "ratio") == REPRODUCED
    summary = copy.deepcopy(summary)
    summary["ats"]["fixed"]["radius_m"] = 1.3e-5
    summary["ats"]["moving"]["radius_m"] = 1.2e-5
    summary["sensitivity_ratio"] = 1.3 / 1.2
    far = copy.copy(inputs)
    far.tolerance = [ScenarioResults(study.folder, summary)]
    assert _status(far, "ats") == NOT_REPRODUCED
    assert _status(far, "ratio") == REFUTED


def test_absent_results_make_a_claim_not_testable() -> None:
    inputs = _committed_inputs()
    bare = copy.copy(inputs)
    bare.demo = None
    found = dict(verdicts(Report(bare)))
    assert found["runge_kutta"].status == "not testable"
    assert "reference_demo.json" in found["runge_kutta"].evidence


def test_section_lays_out_one_row_per_claim() -> None:
    sec = claims(Report(_committed_inputs()))
    tables = [b["table"] for b in sec.blocks if b["kind"] == "table"]
    assert len(tables) == 1
    assert len(tables[0]["rows"]) == len(CLAIMS)
    assert [r[0]["text"] for r in tables[0]["rows"]] == [f"C{k + 1}" for k in range(len(CLAIMS))]
    assert any(b["kind"] == "figure" and b["uri"].startswith("data:image/svg") for b in sec.blocks)


def test_pd_scenarios_call_the_gain_the_bench_s_choice() -> None:
    """The paper gives no gain: every scenario's kp line says the value is this bench's."""
    files = sorted((ROOT / "bench" / "scenarios").rglob("*.toml"))
    lines = [(f, ln) for f in files for ln in f.read_text().splitlines() if ln.startswith("kp")]
    assert lines, "no scenario sets kp"
    for f, ln in lines:
        assert "this bench's choice" in ln, f"{f.name}: {ln}"
        assert "as in the paper" not in ln, f"{f.name}: {ln}"


def _reading(name: str, mode: str, ratio: float, band: tuple[float, float], **over: object) -> dict:
    """A readings-study row: the file's settings in ``mode`` but for ``over``; radii [m]."""
    row: dict[str, object] = {
        "reading": name, "mode": mode, "displacement": "independent", "error_metric": "max",
        "error_window_start_s": 0.0, "statistic": "percentile", "error_reference": "nominal",
        "start": "nominal", "samples": 32, "kp_n_m": 3.5e4, "pretension_n": 100.0,
        "feedforward": "inverse_dynamics", "trajectory": "file", "pairing": "file",
        "r_ats_m": 1e-5 * ratio, "r_status": "found", "s_ats_m": 1e-5, "s_status": "found",
        "ratio": ratio, "ratio_band_low": band[0], "ratio_band_high": band[1],
        "binding_fixed": "orientation", "binding_moving": "orientation",
        "direction_fixed": "rz", "direction_moving": "rz", "distance_decades": 3.0,
    }  # fmt: skip
    row.update(over)
    return row


def test_reading_claims_follow_the_ratio_bands_and_bindings() -> None:
    """The platform-points claim counts the readings whose ratio band lies above 1; the
    factor-4 rationale reads each mode's first reading; the orientation claim counts the
    readings where position binds first."""
    inputs = _committed_inputs()
    assert any(s.id == "tolerance_readings" for s in inputs.scenarios)
    above = [
        _reading("a", "assembly", 2.0, (1.5, 2.5)),
        _reading("m", "model", 2.0, (1.5, 2.5)),
        _reading("d", "directions", 20.0, (15.0, 25.0)),
    ]
    every = _with(inputs, "tolerance_readings", {"readings": above})
    assert _status(every, "platform_points") == REPRODUCED
    assert _status(every, "factor_rationale") == REPRODUCED
    mixed = [_reading("a", "assembly", 1.1, (0.8, 1.4)), *above[1:]]
    mixed.append(_reading("c", "directions", 0.9, (0.7, 0.95), displacement="common"))
    some = _with(inputs, "tolerance_readings", {"readings": mixed})
    assert _status(some, "platform_points") == PARTLY
    assert "in 2 of 4 readings" in dict(verdicts(Report(some)))["platform_points"].evidence
    assert _status(some, "factor_rationale") == PARTLY
    # a reading whose radii fell below the searched range has no ratio and is not counted
    low = _reading("w", "assembly", 1.0, (1.0, 1.0), r_status="below_bracket")
    low.update(ratio=None, ratio_band_low=None, ratio_band_high=None)
    counted = _with(inputs, "tolerance_readings", {"readings": [*mixed, low]})
    assert "in 2 of 4 readings" in dict(verdicts(Report(counted)))["platform_points"].evidence
    # orientation binds everywhere in the synthetic rows; position binding makes it partly
    bound = [_reading("a", "assembly", 1.1, (0.8, 1.4), binding_fixed="position"), *above[1:]]
    turned = _with(inputs, "tolerance_readings", {"readings": bound})
    text = dict(verdicts(Report(turned)))["z_orientation"].evidence
    assert "position binds first for the frame anchors in 1 and for the platform anchors in 0" in (
        text
    )
    assert _status(turned, "z_orientation") == PARTLY


def test_claims_without_stored_evidence_say_not_tested() -> None:
    found = dict(verdicts(Report(_committed_inputs())))
    for key in ("pd_vibration", "tool_offset", "overconstraint"):
        assert found[key].status == NOT_TESTED, key
        assert "no stored" in found[key].evidence, key


def test_readings_table_prints_below_range_for_undefined_ratios() -> None:
    from bench.report.sections.readings import readings_section

    inputs = _committed_inputs()
    low = _reading("worst", "assembly", 1.0, (1.0, 1.0), r_status="below_bracket")
    low.update(s_status="below_bracket", ratio=None, distance_decades=None)
    low.update(ratio_band_low=None, ratio_band_high=None, peak_tension_n=130.0)
    base = _reading("base", "assembly", 1.1, (0.8, 1.4), peak_tension_n=130.0)
    changed = _with(inputs, "tolerance_readings", {"readings": [base, low]})
    sec = readings_section(Report(changed))
    assert sec is not None
    rows = next(b["table"]["rows"] for b in sec.blocks if b["kind"] == "table")
    worst = next(r for r in rows if r[0]["text"] == "worst")
    assert worst[3]["text"] == "below range"  # ratio
    assert worst[5]["text"] == "below range"  # distance
    assert "1 reading(s) with a radius outside the searched range are left out" in str(sec.blocks)
