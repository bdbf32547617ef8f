"""The scenario schema (bench/scenario/) and every shipped scenario file."""

from __future__ import annotations

import dataclasses
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from bench.scenario import (
    DEFAULT_RADII,
    ENGINES,
    SCENARIO_ROOT,
    Scenario,
    ScenarioError,
    describe_scenario,
    find_scenarios,
    load_scenario,
    scenario_id,
)
from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.rotation import quat_to_rotvec

SHIPPED = find_scenarios(SCENARIO_ROOT)

#: Every engine's settings when a scenario sets none, as docs/scenarios.md documents them
#: (the engines own them: bench/engines/*.py ``SETTINGS``).
ENGINE_DEFAULTS = {
    "reference": {
        "method": "DOP853",
        "rtol": 1e-10,
        "atol": 1e-12,
        "timestep": 1e-4,
        "cable_model": "stretching",
    },
    "mujoco": {"integrator": "RK4", "timestep": 1e-4},
    "pinocchio": {"method": "DOP853", "rtol": 1e-10, "atol": 1e-12, "timestep": 1e-4},
}

EIGHT = "[100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]"

#: The smallest valid open-loop file: everything else takes its default.
OPEN_LOOP = f"""
kind = "open_loop"
description = "test"
[robot]
preset = "kntu_cdrpm"
[open_loop]
tensions = {EIGHT}
[time]
duration = 1.0
"""

#: The smallest valid closed-loop file.
PD = """
kind = "pd"
description = "test"
[robot]
preset = "kntu_cdrpm"
[pd]
[trajectory]
centre = [0.01, -0.02, 0.03, 0.01, 0.02, -0.03]
amplitude = [0.05, 0.0, 0.0, 0.0, 0.0, 0.05]
frequency = [0.5, 0.0, 0.0, 0.0, 0.0, 0.3]
phase = [0.3, 0.0, 0.0, 0.0, 0.0, 1.0]
[time]
duration = 1.0
"""

TOLERANCE = PD.replace('kind = "pd"', 'kind = "tolerance"') + "[tolerance]\n"


def write(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# ----------------------------------------------------------------- shipped files
@pytest.mark.parametrize("path", SHIPPED, ids=[scenario_id(p) for p in SHIPPED])
def test_every_shipped_file_loads(path: Path) -> None:
    s = load_scenario(path)
    assert isinstance(s.robot, Robot)
    assert s.id == ".".join(path.relative_to(SCENARIO_ROOT).with_suffix("").parts)
    if path.relative_to(SCENARIO_ROOT).parts[0] != "library":  # library/<robot>/ holds any
        assert s.kind == path.parent.name  # open_loop/, pd/, tolerance/ hold their own kind
    assert s.description
    if s.kind == "workspace":  # no engine, no time: tests/test_workspace_scenario.py
        assert s.workspace is not None
        assert s.engines == ()
        assert s.tolerance is None
        assert len(s.workspace.grid()) > 0
        return
    if s.kind == "calibration":  # no engine, no time: tests/test_calibration_scenario.py
        assert s.calibration is not None
        assert s.engines == ()
        assert s.tolerance is None
        if s.calibration.simulate is not None:
            assert s.calibration.validation is not None
            assert s.calibration.validation.scenario.kind == "pd"
        return
    if s.kind == "pulleys":  # no engine: tests/test_pulley_study.py
        assert s.pulley_study is not None
        assert s.robot.pulleys is not None
        assert s.trajectory is not None
        assert s.engines == ()
        assert 1 <= s.pulley_study.poses <= s.time.n_samples
        return
    assert s.workspace is None
    assert set(s.engines) <= set(ENGINES)
    assert s.initial_state().shape == (13,)
    t = s.time.times()
    assert t[0] == 0.0
    assert t[-1] == s.time.duration
    np.testing.assert_allclose(np.diff(t), s.time.sample_dt, rtol=1e-9)
    assert 0 < s.comparison.compare_until <= s.time.duration
    if s.kind == "open_loop":
        # exactly one of the two: constant tensions, or winch lengths held still
        held = s.tensions if s.unstretched_lengths is None else s.unstretched_lengths
        assert (s.tensions is None) != (s.unstretched_lengths is None)
        assert held is not None
        assert held.shape == (s.robot.n_cables,)
        assert s.pd is None
        assert s.trajectory is None
        assert s.tolerance is None
    else:
        assert s.tensions is None
        assert s.pd is not None
        assert s.trajectory is not None
        # closed loop starts on the trajectory, at rest
        np.testing.assert_allclose(s.position, s.trajectory.centre[:3], atol=0)
        np.testing.assert_allclose(s.trajectory.components(0.0, 1), 0.0, atol=1e-15)
    assert (s.tolerance is not None) == (s.kind == "tolerance")


def test_the_required_scenarios_are_shipped() -> None:
    ids = {scenario_id(p) for p in SHIPPED}
    assert {
        "open_loop.static_balance",
        "open_loop.free_vibration_crossed",
        "open_loop.free_vibration_plain",
        "open_loop.six_dof",
        "open_loop.disturbance",
        "pd.circle_xy",
        "pd.six_dof",
        "tolerance.ats_assembly",
        "tolerance.ats_model",
        "tolerance.ats_directions",
    } <= ids


def test_shipped_physics_choices() -> None:
    static = load_scenario(SCENARIO_ROOT / "open_loop" / "static_balance.toml")
    np.testing.assert_array_equal(static.gravity, 0.0)
    # the crossed equilibrium is unstable (e-fold 0.12 s): compared over 1 s only
    assert static.robot.name == "kntu_cdrpm_crossed"
    assert static.comparison.compare_until == 1.0
    crossed = load_scenario(SCENARIO_ROOT / "open_loop" / "free_vibration_crossed.toml")
    plain = load_scenario(SCENARIO_ROOT / "open_loop" / "free_vibration_plain.toml")
    assert crossed.robot.name == "kntu_cdrpm_crossed"
    assert plain.robot.name == "kntu_cdrpm_plain"
    assert crossed.comparison.compare_until < crossed.time.duration
    assert plain.comparison.compare_until == plain.time.duration
    six = load_scenario(SCENARIO_ROOT / "open_loop" / "six_dof.toml")
    assert six.tensions is not None
    assert np.ptp(six.tensions) > 0
    dist = load_scenario(SCENARIO_ROOT / "open_loop" / "disturbance.toml")
    assert np.all(dist.disturbance != 0.0)


def test_pd_six_dof_moves_all_six_components_near_half_a_metre_per_second_squared() -> None:
    s = load_scenario(SCENARIO_ROOT / "pd" / "six_dof.toml")
    assert s.trajectory is not None
    t = np.linspace(0.0, s.time.duration, 60001)
    acc = np.abs(s.trajectory.components(t, 2)).max(axis=0)
    # translation: A (2 pi f)^2 in [0.49, 0.51] m/s^2; the 2 s ramp adds at most 8 % (0.545)
    assert np.all((acc[:3] > 0.49) & (acc[:3] < 0.55)), acc
    pose = s.trajectory.components(t, 0)
    angles = np.degrees(np.abs(pose[:, 3:]).max(axis=0))
    np.testing.assert_allclose(angles, 3.0, rtol=1e-3)  # "a few degrees": 3 degrees each


# -------------------------------------------------------------------- ids, finding
def test_ids_come_from_paths(tmp_path: Path) -> None:
    assert scenario_id(SCENARIO_ROOT / "pd" / "figure8.toml") == "pd.figure8"
    assert scenario_id(SCENARIO_ROOT / "open_loop" / "a" / "b.toml") == "open_loop.a.b"
    nested = tmp_path / "scenarios" / "pd" / "x.toml"
    assert scenario_id(nested) == "pd.x"
    assert scenario_id(tmp_path / "loose.toml") == "loose"


def test_find_scenarios_recurses_sorted_and_deduplicates(tmp_path: Path) -> None:
    for rel in ("b/z.toml", "a/y.toml", "a/x.toml", "c.toml", "notes.txt"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("")
    found = find_scenarios([tmp_path, tmp_path / "c.toml"])
    assert [p.relative_to(tmp_path).as_posix() for p in found] == [
        "a/x.toml",
        "a/y.toml",
        "b/z.toml",
        "c.toml",
    ]
    assert find_scenarios(tmp_path / "c.toml") == [tmp_path / "c.toml"]
    with pytest.raises(ScenarioError, match="no such file or folder"):
        find_scenarios([tmp_path / "missing"])


# ------------------------------------------------------------------------ defaults
def test_defaults_are_applied(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, OPEN_LOOP))
    assert isinstance(s, Scenario)
    assert s.engines == ENGINES
    np.testing.assert_array_equal(s.gravity, [0.0, 0.0, -9.81])
    for arr in (s.position, s.rotation_vector, s.velocity, s.angular_velocity, s.disturbance):
        np.testing.assert_array_equal(arr, 0.0)
    np.testing.assert_array_equal(s.initial_state(), [0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    assert s.time.sample_dt == 1e-3
    assert s.time.n_samples == 1001
    assert s.comparison.position_tolerance == 1e-8
    assert s.comparison.orientation_tolerance == 1e-8
    assert s.comparison.compare_until == 1.0
    assert s.comparison.massless_reference is True
    assert s.engine_settings == ENGINE_DEFAULTS
    assert s.cable_model == "stretching"
    preset = Robot.kntu_cdrpm("crossed")  # the preset's default pairing
    np.testing.assert_array_equal(s.robot.platform_anchors, preset.platform_anchors)
    assert s.robot.name == "kntu_cdrpm_crossed"
    np.testing.assert_array_equal(s.robot.tension_min, np.zeros(8))
    np.testing.assert_array_equal(s.robot.tension_max, np.full(8, 5000.0))
    assert s.robot.cable_density == 0.007


def test_closed_loop_defaults(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, TOLERANCE))
    assert s.pd is not None
    assert s.trajectory is not None
    assert s.tolerance is not None
    assert (s.pd.kp, s.pd.kd, s.pd.control_rate, s.pd.pretension) == (3.5e4, 300.0, 1e3, 100.0)
    assert s.pd.feedforward == "inverse_dynamics"
    assert s.pd.force_distribution == "closed_form"
    assert s.pd.control_period == pytest.approx(1e-3, rel=1e-15)
    assert s.trajectory.ramp == "septic"
    assert s.trajectory.ramp_time == 2.0
    tol = s.tolerance
    assert (tol.mode, tol.samples, tol.seed, tol.percentile) == ("assembly", 200, 0, 95.0)
    np.testing.assert_array_equal(tol.radii_fixed, DEFAULT_RADII)
    assert tol.radii_fixed[0] == 1e-6
    assert tol.radii_fixed[-1] == pytest.approx(5e-2)
    assert tol.which == ("fixed", "moving")
    assert tol.target_position_error == 1.5e-5
    assert tol.target_orientation_error == pytest.approx(math.radians(0.005), rel=1e-15)
    # the initial state is the trajectory's start, at rest
    y0 = s.initial_state()
    np.testing.assert_allclose(y0[:3], [0.01, -0.02, 0.03], atol=0)
    np.testing.assert_allclose(quat_to_rotvec(y0[3:7]), [0.01, 0.02, -0.03], atol=1e-15)
    np.testing.assert_array_equal(y0[7:], 0.0)


def test_preset_keys_are_overridden(tmp_path: Path) -> None:
    text = OPEN_LOOP.replace(
        'preset = "kntu_cdrpm"',
        'preset = "kntu_cdrpm"\npairing = "plain"\ncable_density = 0.0\nmass = 6.0\n'
        "inertia = [[0.04, 0.001, 0.0], [0.001, 0.05, 0.0], [0.0, 0.0, 0.06]]\n"
        "tension_max = 1000.0",
    )
    s = load_scenario(write(tmp_path, text))
    assert s.robot.cable_density == 0.0
    assert s.robot.mass == 6.0
    np.testing.assert_array_equal(s.robot.tension_max, np.full(8, 1000.0))
    assert s.robot.inertia[0, 1] == 0.001
    assert s.robot.name == "kntu_cdrpm_plain"
    np.testing.assert_array_equal(
        s.robot.platform_anchors, Robot.kntu_cdrpm("plain").platform_anchors
    )


def test_a_robot_without_preset(tmp_path: Path) -> None:
    preset = Robot.kntu_cdrpm("plain")
    rows = lambda a: str(np.asarray(a).tolist())  # noqa: E731
    text = OPEN_LOOP.replace(
        'preset = "kntu_cdrpm"',
        f"frame_anchors = {rows(preset.frame_anchors)}\n"
        f"platform_anchors = {rows(preset.platform_anchors)}\n"
        'mass = 5.0\ninertia = [0.033, 0.033, 0.033]\nname = "mine"',
    )
    s = load_scenario(write(tmp_path, text))
    assert s.robot.name == "mine"
    assert s.robot.cable_density == 0.0
    np.testing.assert_array_equal(s.robot.frame_anchors, preset.frame_anchors)


def test_engines_as_a_table_of_settings(tmp_path: Path) -> None:
    text = OPEN_LOOP + (
        '[engines.mujoco]\nintegrator = "Euler"\ntimestep = 5e-4\n'
        '[engines.reference]\nmethod = "IDA"\ncable_model = "inextensible"\n'
    )
    s = load_scenario(write(tmp_path, text))
    assert s.engines == ("mujoco", "reference")  # file order
    assert s.engine_settings["mujoco"] == {"integrator": "Euler", "timestep": 5e-4}
    assert s.engine_settings["reference"]["method"] == "IDA"
    assert s.engine_settings["reference"]["rtol"] == 1e-10
    assert s.cable_model == "inextensible"
    assert s.engine_settings["pinocchio"] == ENGINE_DEFAULTS["pinocchio"]


def test_scenario_is_frozen_and_read_only(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, OPEN_LOOP))
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.kind = "pd"  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        s.gravity[2] = 0.0


# ---------------------------------------------------------------------- trajectory
def test_trajectory_starts_at_rest_and_derivatives_match_differences(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, PD))
    traj = s.trajectory
    assert traj is not None
    np.testing.assert_array_equal(traj.components(0.0), traj.centre)
    for order in (1, 2, 3):  # septic ramp: velocity, acceleration and jerk vanish at t = 0
        np.testing.assert_array_equal(traj.components(0.0, order), 0.0)
    # central differences, h = 1e-5 s: truncation h^2 |x'''| ~ 1e-10, roundoff 1e-16 / h
    h = 1e-5
    t = np.array([0.37, 1.2, 1.999, 2.7])  # inside the ramp, near its end, after it
    for order in (1, 2, 3):
        fd = (traj.components(t + h, order - 1) - traj.components(t - h, order - 1)) / (2 * h)
        np.testing.assert_allclose(traj.components(t, order), fd, rtol=0, atol=1e-8)
    # C3 across the end of the ramp: only the 4th derivative jumps, so the jerk changes by
    # O(eps) over [T - eps, T + eps], eps = 1e-9 s
    end, eps = traj.ramp_time, 1e-9
    for order in (0, 1, 2, 3):
        before, after = traj.components(end - eps, order), traj.components(end + eps, order)
        np.testing.assert_allclose(before, after, rtol=0, atol=1e-7)
    # after the ramp, plain sinusoids
    t_after = 2.5
    w = 2 * np.pi * traj.frequency
    expected = traj.centre + traj.amplitude * np.sin(w * t_after + traj.phase)
    np.testing.assert_allclose(traj.components(t_after), expected, rtol=0, atol=1e-15)
    assert traj.components(t, 2).shape == (4, 6)


# ----------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("text", "key", "problem"),
    [
        ('colour = "red"\n' + OPEN_LOOP, "colour", "unknown key"),
        (OPEN_LOOP + "[initial]\nspeed = 1.0\n", "initial.speed", "unknown key"),
        (OPEN_LOOP.replace("[robot]", "[robot]\ncolor = 1"), "robot.color", "unknown key"),
        (OPEN_LOOP + "[engines.mujoco]\nsubsteps = 2\n", "engines.mujoco.substeps", "unknown"),
        (OPEN_LOOP + "[comparison]\ntolerance = 1.0\n", "comparison.tolerance", "unknown"),
        (
            OPEN_LOOP + "[initial]\nposition = [0.0, 0.0]\n",
            "initial.position",
            "2 values, expected 3",
        ),
        (
            OPEN_LOOP + "[disturbance]\ntorque = [0.0, 0.0, 0.0, 1.0]\n",
            "disturbance.torque",
            "4 values, expected 3",
        ),
        ("gravity = [0.0, -9.81]\n" + OPEN_LOOP, "gravity", "2 values, expected 3"),
        (OPEN_LOOP.replace("duration = 1.0", "duration = -1.0"), "time.duration", "must be > 0"),
        (
            OPEN_LOOP.replace("duration = 1.0", "duration = 1.0005"),
            "time.duration",
            "not a whole number of sample_dt",
        ),
        ('engines = ["reference", "bullet"]\n' + OPEN_LOOP, "engines[1]", "expected one of"),
        (OPEN_LOOP + "[engines.bullet]\n", "engines.bullet", "unknown engine"),
        (
            'engines = ["mujoco", "mujoco"]\n' + OPEN_LOOP,
            "engines",
            "repeats a value",
        ),
        (
            OPEN_LOOP.replace(EIGHT, "[100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]"),
            "open_loop.tensions",
            "7 values, expected 8",
        ),
        (
            OPEN_LOOP.replace(EIGHT, "[6000.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]"),
            "open_loop.tensions[0]",
            "outside",
        ),
        (
            OPEN_LOOP.replace(EIGHT, '["a", 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]'),
            "open_loop.tensions[0]",
            "expected a number",
        ),
        (
            OPEN_LOOP.replace("[robot]", '[robot]\nmass = "five"'),
            "robot.mass",
            "the string 'five', expected a number",
        ),
        (
            OPEN_LOOP.replace("[robot]", "[robot]\nmass = true"),
            "robot.mass",
            "expected a number",
        ),
        (OPEN_LOOP.replace("[robot]", "[robot]\nmass = -1.0"), "robot.mass", "must be > 0"),
        (
            OPEN_LOOP.replace("[robot]", "[robot]\ninertia = [0.033, -0.033, 0.033]"),
            "robot.inertia",
            "not positive definite",
        ),
        (
            OPEN_LOOP.replace("[robot]", '[robot]\npairing = "twisted"'),
            "robot.pairing",
            "expected one of",
        ),
        (
            OPEN_LOOP.replace('preset = "kntu_cdrpm"', 'pairing = "plain"'),
            "robot.pairing",
            "only with preset",
        ),
        (
            OPEN_LOOP.replace('preset = "kntu_cdrpm"', "mass = 5.0"),
            "robot.frame_anchors",
            "missing",
        ),
        (
            OPEN_LOOP.replace(
                "[robot]", "[robot]\nframe_anchors = [[1.0, 2.0, 1.0], [1.0, 2.0], [0.0, 0.0, 0.0]]"
            ),
            "robot.frame_anchors[1]",
            "2 values, expected 3",
        ),
        (OPEN_LOOP.replace("[open_loop]", "[open_loopx]"), "open_loopx", "unknown key"),
        (OPEN_LOOP.replace('kind = "open_loop"', 'kind = "closed"'), "kind", "expected one of"),
        (OPEN_LOOP.replace('description = "test"', ""), "description", "missing"),
        (OPEN_LOOP + "[pd]\n", "pd", 'only for kind = "pd" or "tolerance"'),
        (OPEN_LOOP + "[comparison]\ncompare_until = 2.0\n", "comparison.compare_until", "beyond"),
        (
            OPEN_LOOP + "[engines.mujoco]\ntimestep = 3e-4\n",
            "engines.mujoco.timestep",
            "not a whole number of steps",
        ),
        (
            OPEN_LOOP + '[engines.reference]\nmethod = "Euler"\n',
            "engines.reference.method",
            "expected one of",
        ),
        (OPEN_LOOP + "[engines.pinocchio]\nrtol = 0.0\n", "engines.pinocchio.rtol", "> 0"),
        (PD.replace("[pd]", ""), "pd", "missing"),
        (PD + f"[open_loop]\ntensions = {EIGHT}\n", "open_loop", 'only for kind = "open_loop"'),
        (PD + "[tolerance]\n", "tolerance", 'only for kind = "tolerance"'),
        (PD.replace("[pd]", "[pd]\nkp = -1.0"), "pd.kp", "must be > 0"),
        (PD.replace("[pd]", "[pd]\npretension = 6000.0"), "pd.pretension", "strictly between"),
        (PD.replace("[pd]", "[pd]\ncontrol_rate = 300.0"), "pd.control_rate", "whole number"),
        (
            PD.replace("[pd]", '[pd]\nforce_distribution = "lsq"'),
            "pd.force_distribution",
            "expected one of",
        ),
        (
            PD.replace("phase = [0.3,", "phase = [0.3, 0.0,"),
            "trajectory.phase",
            "7 values, expected 6",
        ),
        (
            PD.replace("frequency = [0.5,", "frequency = [-0.5,"),
            "trajectory.frequency[0]",
            "must be >= 0",
        ),
        (PD.replace("[trajectory]", '[trajectory]\nramp = "cubic"'), "trajectory.ramp", "one of"),
        (TOLERANCE.replace("[tolerance]", ""), "tolerance", "missing"),
        (TOLERANCE + 'axes = ["x"]\n', "tolerance.axes", "unknown key"),
        (TOLERANCE + "samples = 2.5\n", "tolerance.samples", "expected an integer"),
        (TOLERANCE + "radii_fixed = [1e-3, 1e-4]\n", "tolerance.radii_fixed", "increasing"),
        (TOLERANCE + "percentile = 120.0\n", "tolerance.percentile", "<= 100"),
        (
            TOLERANCE + 'which = ["both"]\nradii_moving = [1e-3]\n',
            "tolerance.radii_moving",
            "1 values, expected 15",
        ),
    ],
)
def test_bad_input_names_file_and_key(tmp_path: Path, text: str, key: str, problem: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    message = str(err)
    assert "\n" not in message
    assert err.file == str(path)
    assert err.key == key, message
    assert message.startswith(f"{path}: {key}: "), message
    assert problem in message, message
    assert isinstance(err, CdrpmError)
    assert isinstance(err, ValueError)


def test_the_documented_message_format(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        OPEN_LOOP.replace(EIGHT, "[100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]"),
    )
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value) == f"{path}: open_loop.tensions: 7 values, expected 8"


def test_missing_file_and_bad_toml(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(ScenarioError, match="no such file") as info:
        load_scenario(missing)
    assert str(info.value).startswith(f"{missing}: ")
    assert info.value.key is None
    broken = write(tmp_path, 'kind = "open_loop"\nengines = ["reference"]\n[engines.mujoco]\n')
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(broken)


def test_scenario_error_pickles() -> None:
    err = ScenarioError("a.toml", "time.duration", "-1 s, must be > 0")
    back = pickle.loads(pickle.dumps(err))
    assert str(back) == str(err) == "a.toml: time.duration: -1 s, must be > 0"
    assert (back.file, back.key, back.problem) == (err.file, err.key, err.problem)


# ------------------------------------------------------------------ per-cable limits
def test_per_cable_limits_are_read_and_checked(tmp_path: Path) -> None:
    limits = "[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]"
    text = OPEN_LOOP.replace(
        'preset = "kntu_cdrpm"', f'preset = "kntu_cdrpm"\ntension_min = {limits}'
    )
    s = load_scenario(write(tmp_path, text))
    np.testing.assert_array_equal(s.robot.tension_min, np.arange(8.0))
    # a tension under its own cable's minimum names the cable
    low = text.replace(
        f"tensions = {EIGHT}", "tensions = [100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 6.5]"
    )
    with pytest.raises(ScenarioError, match=r"open_loop.tensions\[7\]: 6.5 N"):
        load_scenario(write(tmp_path, low))
    wrong = OPEN_LOOP.replace(
        'preset = "kntu_cdrpm"', 'preset = "kntu_cdrpm"\ntension_max = [1.0, 2.0]'
    )
    with pytest.raises(ScenarioError, match="robot.tension_max: shape"):
        load_scenario(write(tmp_path, wrong))


def test_tolerance_study_refuses_per_cable_limits(tmp_path: Path) -> None:
    """The batched closed loops take one limit pair: non-uniform limits are refused at load,
    naming the key, and by the batch's plant builder."""
    text = TOLERANCE.replace(
        'preset = "kntu_cdrpm"',
        'preset = "kntu_cdrpm"\ntension_max = [' + "5000.0, " * 7 + "4000.0]",
    )
    with pytest.raises(ScenarioError, match="robot.tension_min: per-cable tension limits"):
        load_scenario(write(tmp_path, text))
    robot = Robot.kntu_cdrpm(tension_max=np.r_[np.full(7, 5000.0), 4000.0])
    with pytest.raises(CdrpmError, match="robot.tension_min: per-cable"):
        robot.scalar_limits("robot.tension_min")
    assert Robot.kntu_cdrpm().scalar_limits() == (0.0, 5000.0)


def test_robot_file_errors_name_the_robot_file(tmp_path: Path) -> None:
    (tmp_path / "robots").mkdir()
    robot_file = tmp_path / "robots" / "robot.toml"
    robot_file.write_text('[robot]\npreset = "kntu_cdrpm"\nmass = -1.0\n')
    text = OPEN_LOOP.replace('preset = "kntu_cdrpm"', 'file = "robots/robot.toml"')
    with pytest.raises(ScenarioError, match=r"robots/robot.toml: robot.mass: -1.0 kg, must be > 0"):
        load_scenario(write(tmp_path, text))
    robot_file.write_text('[robot]\nfile = "other.toml"\n')
    with pytest.raises(ScenarioError, match="robot.file: a robot file cannot name another"):
        load_scenario(write(tmp_path, text))
    robot_file.write_text('[robot]\npreset = "kntu_cdrpm"\nmass = 7.0\n')
    s = load_scenario(write(tmp_path, text.replace('file = "robots', 'mass = 8.0\nfile = "robots')))
    assert s.robot.mass == 8.0  # the scenario's key beside file wins


def test_the_listing_reads_what_the_full_load_builds() -> None:
    """``describe_scenario`` (what ``list`` shows, read without building) gives every shipped
    file's id, kind and description as ``load_scenario`` does; its errors name the key."""
    files = find_scenarios()
    assert len(files) > 50
    for path in files:
        s = load_scenario(path)
        assert describe_scenario(path) == (s.id, s.kind, s.description), path


def test_the_listing_refuses_a_file_without_kind(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text('description = "no kind"\n')
    with pytest.raises(ScenarioError, match="kind"):
        describe_scenario(path)
    path.write_text('kind = "sideways"\ndescription = "x"\n')
    with pytest.raises(ScenarioError, match="kind"):
        describe_scenario(path)
