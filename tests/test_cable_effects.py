"""The cable_effects kind: its statics against the reference model, a short run through the
command line, its report section, and its refusals."""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from console import assert_run_refused, in_process

from bench.cases import cable_effects as ce
from bench.report.load import collect
from bench.report.page import Report
from bench.report.sections.cable_effects import cable_effects
from bench.scenario import SCENARIO_ROOT, load_scenario
from cdrpm_ref import Model
from cdrpm_ref.rigid.dynamics import make_state
from cdrpm_ref.rotation import rotvec_to_quat

KNTU = SCENARIO_ROOT / "cable_effects" / "kntu_cdrpm.toml"
CLI = Path(sys.executable).parent / "cdrpm-bench"


def test_weight_statics_hold_the_reference_model_at_rest() -> None:
    """The study's static pose with the weight is a rest point of Model with cable_weight
    (its own formula for the weight's wrench against the model's), and the rigid cables hold
    home exactly: the law's feedforward balances the platform there."""
    sc = load_scenario(KNTU)
    assert sc.cable_effects is not None
    assert sc.pd is not None
    assert sc.trajectory is not None
    robot = sc.robot.replace(cable_density=sc.cable_effects.density)
    home = np.zeros(6)
    tau_ff = ce._home_feedforward(robot.replace(cable_density=0.0), sc.gravity, home, 100.0)
    models = ce.cable_models(robot, sc.gravity, sc.cable_effects.stiffness)
    rigid, _ = ce.static_pose(robot, sc.gravity, models["rigid"], home, tau_ff, sc.pd.kp)
    assert np.max(np.abs(rigid)) < 1e-12  # m, rad: roundoff of the solver
    pose, tau = ce.static_pose(robot, sc.gravity, models["weight"], home, tau_ff, sc.pd.kp)
    y = make_state(pose[:3], rotvec_to_quat(pose[3:6]), np.zeros(3), np.zeros(3))
    acc = Model(robot.replace(cable_weight=True), sc.gravity).accelerations(y, tau)
    # solver residual 1e-9 of ~100 N over 5 kg: accelerations below 1e-7 m/s^2, while the
    # weight alone (0.79 N) would give 0.16 m/s^2
    assert np.max(np.abs(acc)) < 1e-7
    # the offset is the weight's: some 10 micrometres down, against the 15 um target
    assert 5e-6 < -pose[2] < 3e-5


def _short(tmp_path: Path, **window: float) -> Path:
    text = KNTU.read_text().replace('pd_scenario = "../pd/six_dof.toml"', "")
    text = text.replace("bead_chain = true", "")
    text = re.sub(r"(?m)^duration = .*$", f"duration = {window.get('duration', 0.05)}", text)
    pd = (SCENARIO_ROOT / "pd" / "six_dof.toml").as_posix()
    path = tmp_path / "effects.toml"
    path.write_text(f'pd_scenario = "{pd}"\n' + text)
    return path


@pytest.mark.slow
def test_a_short_study_through_the_command_line(tmp_path: Path) -> None:
    scenario = _short(tmp_path)
    out = tmp_path / "out"
    proc = subprocess.run(
        [str(CLI), "run", str(scenario), "--out", str(out)], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    folder = out / "results" / "effects"
    with (folder / "effects.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["effect"] for r in rows] == list(ce.EFFECTS)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["kind"] == "cable_effects"
    # weight: static 13 um below home on the preset, under the 15 um target; the
    # uncompensated stretch (EA = 1e5 N, 100 N): 0.67 mm, far above it
    weight = summary["effects"]["weight"]
    assert 5e-6 < weight["static_position_m"] < 1.5e-5
    assert weight["exceeds"] == []
    assert "target" in summary["effects"]["elasticity"]["exceeds"]
    assert summary["effects"]["inertia"]["static_position_m"] == 0.0
    section = cable_effects(Report(collect([out])))
    assert section is not None
    kinds = [b["kind"] for b in section.blocks]
    assert "table" in kinds
    assert "figure" in kinds


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (("density = 0.007", "density = -0.007"), "cables.density"),
        (("stiffness = 1e5", "stiffness = 0.0"), "cables.stiffness"),
        (("[window]", "bogus = 1\n[window]"), "bogus"),
        (("start = 2.0", "start = -1.0"), "window.start"),
    ],
)
def test_bad_input_exits_2_naming_file_and_key(
    tmp_path: Path, edit: tuple[str, str], key: str
) -> None:
    text = _short(tmp_path).read_text()
    assert edit[0] in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(edit[0], edit[1]))
    assert_run_refused(bad, tmp_path / "out", key)


def test_a_pd_scenario_of_another_kind_is_refused(tmp_path: Path) -> None:
    text = _short(tmp_path).read_text()
    other = (SCENARIO_ROOT / "open_loop" / "six_dof.toml").as_posix()
    bad = tmp_path / "bad.toml"
    bad.write_text(re.sub(r'pd_scenario = ".*"', f'pd_scenario = "{other}"', text))
    proc = in_process("run", str(bad), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    assert "pd_scenario" in proc.stderr
    assert not (tmp_path / "out").exists()
