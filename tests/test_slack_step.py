"""The default fixed step through slack events (``docs/elastic_cables.md``, *Fixed steps*):
the accuracy step where no cable goes slack, the step-doubling estimate where cables do, and a
case with larger slack excursions than the shipped ones, on which the accuracy step fails the
comparison's bound and the default passes it."""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path
from subprocess import CompletedProcess

import numpy as np
import pytest
from console import in_process, script

from bench.cases.elastic import held_winches
from bench.engines import make_engine
from bench.scenario import SCENARIO_ROOT, Scenario, load_scenario
from bench.scenario.elastic import modes_of
from cdrpm_ref import Model
from cdrpm_ref.elasticity.step import ACCURACY, SLACK_FRACTION, default_step, held_rk4, slack_step
from cdrpm_ref.rotation import orientation_error_many

FREE = SCENARIO_ROOT / "open_loop" / "elastic_free_vibration.toml"
SLACK = SCENARIO_ROOT / "open_loop" / "elastic_slack.toml"

#: The large-slack case: open_loop.elastic_slack released four times as far from the centre
#: (6 mm, 4 mm, 5.3 mm, against the equilibrium's z = -0.674 mm and a stretch of about 2 mm).
LARGE_POSITION = "position = [0.006, -0.004, 0.0053049292]  # m: 4 times the shipped release"


def _large_slack(tmp_path: Path, duration: float, mujoco: str = "{}") -> Path:
    """The large-slack case over ``duration`` [s], the reference by DOP853 and MuJoCo with
    the settings table ``mujoco``, written to ``tmp_path / large_slack.toml``."""
    text = SLACK.read_text()
    engines = (
        'engines = { reference = { method = "DOP853", rtol = 1e-12, atol = 1e-14 }, '
        f"mujoco = {mujoco} }}"
    )
    for pattern, repl in (
        (r"^position = .*$", LARGE_POSITION),
        (r"^duration = .*$", f"duration = {duration}"),
        (r"^engines = .*$", engines),
    ):
        text, count = re.subn(pattern, repl, text, flags=re.MULTILINE)
        assert count == 1, pattern
    tmp_path.mkdir(parents=True, exist_ok=True)
    out = tmp_path / "large_slack.toml"
    out.write_text(text)
    return out


def _accuracy_step(scenario: Scenario) -> float:
    """The accuracy step of a held-winch scenario from its stiffest mode, recomputed."""
    assert scenario.cables is not None
    assert scenario.unstretched_lengths is not None
    pose = np.concatenate([scenario.position, scenario.rotation_vector])
    plant = scenario.robot.replace(cable_density=0.0)  # stiffer per unit mass
    modes = modes_of(plant, scenario.gravity, scenario.cables, scenario.unstretched_lengths, pose)
    return default_step(float(2.0 * np.pi * modes.frequencies_hz.max()), scenario.time.sample_dt)


def test_taut_runs_keep_the_accuracy_step() -> None:
    """The free vibration never goes slack: every engine's default is the accuracy step
    ``omega_max dt <= 0.05``, unestimated."""
    s = load_scenario(FREE)
    assert s.fixed_step is not None
    assert s.fixed_step.smooth
    assert s.fixed_step.steps == ()
    h = _accuracy_step(s)
    assert s.fixed_step.step == pytest.approx(h, rel=1e-12)
    assert h <= ACCURACY / (2 * np.pi * 64.5) * (1 + 1e-3)  # the crossed preset's 64.5 Hz
    for name in s.engines:
        assert s.engine_settings[name]["timestep"] == s.fixed_step.step


def test_shipped_slack_keeps_its_step_on_the_estimate() -> None:
    """open_loop.elastic_slack goes slack, so its step is estimated; the estimate at the
    accuracy step is far inside half the 1e-5 bounds, and the step stays (1/9 ms)."""
    s = load_scenario(SLACK)
    est = s.fixed_step
    assert est is not None
    assert not est.smooth
    assert est.met
    assert est.steps == (est.accuracy_step,)
    assert est.step == pytest.approx(1e-3 / 9, rel=1e-12)
    assert est.position_errors[0] < 1e-2 * s.comparison.position_tolerance
    assert est.orientation_errors[0] < 0.05 * s.comparison.orientation_tolerance
    assert s.engine_settings["mujoco"]["timestep"] == est.step


def test_step_doubling_estimates_the_error_through_slack(tmp_path: Path) -> None:
    """On 0.5 s of the large-slack case (the massless plant MuJoCo carries), each estimated
    error of RK4 at the accuracy step and its halvings is within a factor 2 of the actual
    one against DOP853 (rtol 1e-12), in position and orientation, and the chosen step's
    actual error is within half the tolerances."""
    s = load_scenario(_large_slack(tmp_path, 0.5))
    assert s.cables is not None
    assert s.unstretched_lengths is not None
    plant = s.robot.replace(cable_density=0.0)
    model = Model(plant, s.gravity)
    t = s.time.times()
    lengths = np.asarray(s.unstretched_lengths)
    h = _accuracy_step(s)
    est = slack_step(
        model, s.cables, lengths, s.initial_state(), t, s.disturbance, h, 1e-5, 1e-5
    )  # fmt: skip
    assert not est.smooth
    assert len(est.steps) >= 2, "the accuracy step must be halved here"
    truth_engine = make_engine(
        "reference", plant, s.gravity, {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14,
                                        "timestep": h}, s.cables,
    )  # fmt: skip
    truth, counts = held_winches(s, truth_engine)
    assert sum(counts["slack_events"]) >= 50
    for step, pos, rot in zip(est.steps, est.position_errors, est.orientation_errors, strict=True):
        run, _ = held_rk4(model, s.cables, lengths, s.initial_state(), t, s.disturbance, step)
        actual_pos = float(np.linalg.norm(run[:, :3] - truth[:, :3], axis=1).max())
        actual_rot = float(orientation_error_many(run[:, 3:7], truth[:, 3:7]).max())
        assert 0.5 < pos / actual_pos < 2.0, (step, pos, actual_pos)
        assert 0.5 < rot / actual_rot < 2.0, (step, rot, actual_rot)
        if step == est.step:
            assert actual_pos <= SLACK_FRACTION * 1e-5
            assert actual_rot <= SLACK_FRACTION * 1e-5


def _run(path: Path, out: Path, command: Callable[..., CompletedProcess[str]]) -> tuple[int, dict]:  # type: ignore[type-arg]
    """Run a scenario by ``command`` (:func:`console.script` or :func:`console.in_process`);
    its exit status and summary."""
    proc = command("run", str(path), "--out", str(out))
    assert "Traceback" not in proc.stderr, proc.stderr
    (summary,) = (out / "results").glob("*/summary.json")
    return proc.returncode, json.loads(summary.read_text())


@pytest.mark.slow
def test_large_slack_default_step_meets_the_bound_where_the_accuracy_step_fails(
    tmp_path: Path,
) -> None:
    """1 s of the large-slack case (over 150 slack events): MuJoCo at the accuracy step, set
    in the file, fails the 1e-5 m and 1e-5 rad bounds against the massless DOP853 run (exit
    1); at its default, the estimated step, it passes (exit 0), and the default is the step
    the estimate chose, recorded in the summary."""
    # the file at its defaults, loaded once: its estimate is the default the run must take
    new_path = _large_slack(tmp_path / "new", 1.0)
    scenario = load_scenario(new_path)
    h = _accuracy_step(scenario)
    assert scenario.fixed_step is not None
    assert scenario.fixed_step.accuracy_step == pytest.approx(h, rel=1e-12)
    # the accuracy step set in the file: the old default, through the console script
    old_path = _large_slack(tmp_path / "old", 1.0, f"{{ timestep = {h!r} }}")
    status, old = _run(old_path, tmp_path / "old" / "out", script)
    cmp_old = old["comparisons"]["mujoco_vs_reference"]
    assert old["engines"]["mujoco"]["settings"]["timestep"] == h
    assert status == 1, cmp_old
    assert not cmp_old["passed"]
    assert cmp_old["max_position_error_m"] > 1e-5
    assert cmp_old["max_orientation_error_rad"] > 1e-5
    assert sum(old["engines"]["mujoco"]["slack_events"]) > 150

    # the default step: the same command's main in this process (the exit status as the
    # console script gives it is checked on the run above)
    status, new = _run(new_path, tmp_path / "new" / "out", in_process)
    cmp_new = new["comparisons"]["mujoco_vs_reference"]
    fixed = new["cables"]["fixed_step"]
    step = new["engines"]["mujoco"]["settings"]["timestep"]
    assert status == 0, cmp_new
    assert cmp_new["passed"]
    assert step == fixed["step_s"] == scenario.engine_settings["mujoco"]["timestep"]
    assert step < h
    assert fixed["accuracy_step_s"] == pytest.approx(h, rel=1e-12)
    assert not fixed["smooth"]
    assert fixed["met"]
    assert fixed["estimated_steps_s"][-1] == step
    assert fixed["estimated_position_errors_m"][-1] <= SLACK_FRACTION * 1e-5
    assert fixed["estimated_orientation_errors_rad"][-1] <= SLACK_FRACTION * 1e-5
    # the estimate at the accuracy step against what the run at it measured
    assert 0.5 < fixed["estimated_position_errors_m"][0] / cmp_old["max_position_error_m"] < 2
    assert 0.5 < fixed["estimated_orientation_errors_rad"][0] / cmp_old[
        "max_orientation_error_rad"] < 2  # fmt: skip
    # every engine counts at the same instants: the reference's grid is the same step
    assert new["engines"]["reference"]["settings"]["timestep"] == step
    for name in ("reference", "mujoco"):
        assert new["engines"][name]["law_instants"] == round(1.0 / step)
