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

from bench.report.claims_table import CLAIMS, REFUTED, REPRODUCED, STATUSES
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
    must |= {"z_orientation", "cable_weight"}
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
    # the cables' inertial forces above the weight's 0.099 N: the omission would be justified
    inertia = copy.deepcopy(six["cable_inertia"])
    inertia["max_radial_inertial_N"] = 0.5  # [N]
    changed = _with(inputs, "pd.six_dof", {"cable_inertia": inertia})
    assert _status(inputs, "cable_weight") == REFUTED
    assert _status(changed, "cable_weight") == REPRODUCED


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
    assert _status(far, "ats") == REFUTED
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
