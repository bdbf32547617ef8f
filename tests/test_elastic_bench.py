"""Elastic cables through the bench: the scenario keys and their refusals, the fixed steps,
the engines driven by winch lengths, the two winches of the PD loop, the shipped scenarios
end to end and the report's section (``docs/elastic_cables.md``, ``docs/scenarios.md``)."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from console import assert_run_refused

from bench.cases.elastic import law_counts, observed_order, pairwise_orders
from bench.cases.pd import PdLaw, run_closed_loop
from bench.cases.winch import commanded_lengths, encoder, run_position_winches, winch_figures
from bench.engines import ENGINES, make_engine
from bench.scenario import SCENARIO_ROOT, load_scenario
from cdrpm_ref import CdrpmError, Model, Robot
from cdrpm_ref.elasticity.law import (
    CLIP_EVENTS,
    SLACK_EVENTS,
    SLACK_INSTANTS,
    ElasticCables,
    LawCounts,
    cable_law,
    cable_lengths_and_rates,
    unstretched_lengths,
)
from cdrpm_ref.elasticity.law import SLACK as SLACK_ROW
from cdrpm_ref.elasticity.modal import modal_analysis
from cdrpm_ref.elasticity.step import ACCURACY, rk4_stability_limit

CLI = Path(sys.executable).parent / "cdrpm-bench"
FREE = SCENARIO_ROOT / "open_loop" / "elastic_free_vibration.toml"
SLACK = SCENARIO_ROOT / "open_loop" / "elastic_slack.toml"
DAMPED = SCENARIO_ROOT / "open_loop" / "elastic_damped.toml"
FORCE = SCENARIO_ROOT / "pd" / "elastic_six_dof_force.toml"
POSITION = SCENARIO_ROOT / "pd" / "elastic_six_dof_position.toml"
CORRECTION = SCENARIO_ROOT / "pd" / "elastic_tension_correction.toml"
STEPS = SCENARIO_ROOT / "open_loop" / "elastic_slack_steps.toml"
RIGID_PD = SCENARIO_ROOT / "pd" / "six_dof.toml"
EA = 1e5  # [N]


def _edited(tmp_path: Path, src: Path, *edits: tuple[str, str]) -> Path:
    """A copy of a shipped file with regex substitutions (each must match)."""
    text = src.read_text()
    for pattern, repl in edits:
        text, count = re.subn(pattern, repl, text, flags=re.MULTILINE)
        assert count, f"{pattern!r} not in {src.name}"
    out = tmp_path / "bad.toml"
    out.write_text(text)
    return out


LENGTHS = r"^unstretched_lengths = \[[^\]]*\]"


@pytest.mark.parametrize(
    ("src", "edits", "key", "words"),
    [
        (FREE, [(r"^cable_stiffness = 1e5", "cable_stiffness = -1e5")], "robot.cable_stiffness",
         "> 0"),
        (FREE, [(r"^cable_stiffness = 1e5", "cable_stiffness = 0.0")], "robot.cable_stiffness",
         "> 0"),
        (FREE, [(r"^\[open_loop\]", "[open_loop]\ntensions = [100.0, 100.0, 100.0, 100.0, "
                 "100.0, 100.0, 100.0, 100.0]")], "open_loop.tensions", "exactly one"),
        (FREE, [(LENGTHS, "")], "open_loop.tensions", "exactly one"),
        (FREE, [(LENGTHS, "unstretched_lengths = [2.37, 2.37, 2.37]")],
         "open_loop.unstretched_lengths", "3 values"),
        (FREE, [(LENGTHS, "unstretched_lengths = [2.37, 2.37, 2.37, 2.37, 2.37, 2.37, 2.37, "
                 "-1.0]")], "open_loop.unstretched_lengths[7]", "> 0"),
        (POSITION, [(r"^cable_stiffness = .*$", "")], "pd.winch", "elastic cables"),
        (SCENARIO_ROOT / "tolerance" / "ats_model.toml",
         [(r"^\[robot\]", "[robot]\ncable_stiffness = 1e5")], "robot.cable_stiffness",
         "rigid cables only"),
        (FREE, [(r"^engines = .*$", 'engines = { mujoco = { timestep = 0.01 } }'),
                (r"^sample_dt = 0.001", "sample_dt = 0.01")],
         "engines.mujoco.timestep", "stability limit"),
        (CORRECTION, [(r"^tension_gain = 0.2", "tension_gain = 1.5")], "pd.tension_gain",
         "[0, 1]"),
        (CORRECTION, [(r"^tension_gain = 0.2", "tension_gain = -0.1")], "pd.tension_gain",
         ">= 0"),
        (FORCE, [(r"^winch = .*$", 'winch = "force"\ntension_gain = 0.2')], "pd.tension_gain",
         'pd.winch = "position"'),
        (CORRECTION, [(r"^controller_cable_stiffness = 8e4", "controller_cable_stiffness = 0.0")],
         "pd.controller_cable_stiffness", "> 0"),
        (CORRECTION, [(r"^controller_cable_stiffness = 8e4",
                       "controller_cable_stiffness = [8e4, 8e4]")],
         "pd.controller_cable_stiffness", "2 values"),
        (STEPS, [(r"^step_divisions = .*$", "step_divisions = [1, 2]")],
         "comparison.step_divisions", "at least 3"),
        (STEPS, [(r"^engines = .*$", 'engines = { reference = { method = "RK4" }, mujoco = {} }')],
         "comparison.step_divisions", "DOP853"),
    ],
)  # fmt: skip
def test_bad_elastic_input_exits_2_with_one_line(
    tmp_path: Path, src: Path, edits: list[tuple[str, str]], key: str, words: str
) -> None:
    """Each refusal: exit status 2, one line naming the file and the key, nothing written."""
    assert_run_refused(_edited(tmp_path, src, *edits), tmp_path / "out", key, words)


@pytest.mark.parametrize(
    ("src", "edits", "key", "words"),
    [
        (CORRECTION, [(r"^tension_gain = 0.2", 'tension_gain = "high"')], "pd.tension_gain",
         "expected a number"),
        (FORCE, [(r"^winch = .*$", 'winch = "force"\ncontroller_cable_stiffness = 8e5')],
         "pd.controller_cable_stiffness", 'pd.winch = "position"'),
        (STEPS, [(r"^step_divisions = .*$", "step_divisions = [2, 3, 4]")],
         "comparison.step_divisions", "start at 1"),
        (STEPS, [(r"^step_divisions = .*$", "step_divisions = [1, 2, 2.5]")],
         "comparison.step_divisions[2]", "integer"),
        (POSITION, [(r"^\[comparison\]", "[comparison]\nstep_divisions = [1, 2, 4]")],
         "comparison.step_divisions", "held winches"),
    ],
)  # fmt: skip
def test_more_refusals_name_the_file_and_the_key(
    tmp_path: Path, src: Path, edits: list[tuple[str, str]], key: str, words: str
) -> None:
    """Further refusals of the correction's and the step study's keys, in process (the exit
    status and the single line are those of every ScenarioError, tested above)."""
    from bench.scenario.table import ScenarioError

    bad = _edited(tmp_path, src, *edits)
    with pytest.raises(ScenarioError) as caught:
        load_scenario(bad)
    assert caught.value.key == key
    assert "bad.toml" in str(caught.value)
    assert words in caught.value.problem


def test_the_refused_step_states_the_bound(tmp_path: Path) -> None:
    """The stability message gives RK4's bound for the stiffest mode, and a step just below
    it loads: the bound is 2 sqrt 2 / omega_max (undamped) of the massless plant."""
    robot = Robot.kntu_cdrpm("crossed", cable_density=0.0)
    s = load_scenario(FREE)
    modes = modal_analysis(Model(robot), s.cables, s.unstretched_lengths)  # type: ignore[arg-type]
    limit = rk4_stability_limit(1j * modes.angular_frequencies)
    step = float(1.01 * limit)
    with pytest.raises(CdrpmError, match=f"{limit:.6g} s"):
        load_scenario(
            _edited(tmp_path, FREE, (r"^engines = .*$", f"engines = {{ mujoco = {{ timestep "
                                      f"= {step!r} }} }}"),
                    (r"^sample_dt = 0.001", f"sample_dt = {step!r}"),
                    (r"^duration = 2.0", f"duration = {100 * step!r}"))
        )  # fmt: skip
    # a user step of half the limit is kept, though above the accuracy default
    ok = _edited(tmp_path, FREE, (r"^engines = .*$", "engines = { mujoco = { timestep = 1e-3 } }"))
    assert load_scenario(ok).engine_settings["mujoco"]["timestep"] == 1e-3 < limit


def test_default_step_comes_from_accuracy_and_divides_the_samples() -> None:
    """Unset fixed steps become the largest step with omega_max dt <= 0.05 that divides
    sample_dt (1/9 ms at 64.5 Hz on the massless plant); adaptive engines keep theirs."""
    s = load_scenario(FREE)
    robot = s.robot.replace(cable_density=0.0)
    omega = modal_analysis(Model(robot), s.cables, s.unstretched_lengths).angular_frequencies  # type: ignore[arg-type]
    fixed = [n for n in s.engines if ENGINES[n].fixed_step(s.engine_settings[n]) is not None]
    assert fixed == ["mujoco", "pinocchio"]  # the reference runs DOP853 in this file
    for name in fixed:
        dt = float(s.engine_settings[name]["timestep"])
        assert omega.max() * dt <= ACCURACY * (1 + 1e-12)
        k = s.time.sample_dt / dt
        assert abs(k - round(k)) < 1e-9
        assert omega.max() * s.time.sample_dt / (round(k) - 1) > ACCURACY
    # force-controlled winches: the plant is rigid, the engines keep their default steps
    assert load_scenario(FORCE).engine_settings["mujoco"]["timestep"] == 1e-4
    assert not load_scenario(FORCE).elastic_plant
    assert load_scenario(POSITION).elastic_plant


def test_coarse_samples_warn_but_load(tmp_path: Path) -> None:
    """sample_dt = 5 ms > 1/(4 f_max) = 3.9 ms for the 64.5 Hz mode: a warning, no error."""
    coarse = _edited(tmp_path, FREE, (r"^sample_dt = 0.001", "sample_dt = 0.005"))
    s = load_scenario(coarse)
    assert len(s.warnings) == 1
    assert "1/(4 f_max)" in s.warnings[0]
    assert load_scenario(FREE).warnings == ()


# --------------------------------------------------------------------------- the engines
def _hanging(amplitude: float) -> tuple[Robot, ElasticCables, np.ndarray, np.ndarray]:
    """The massless crossed preset on winches carrying 100 N at the centre, released at rest
    ``amplitude`` [m] above its equilibrium (the stretch at ~100 N is ~2.4 mm)."""
    robot = Robot.kntu_cdrpm("crossed", cable_density=0.0)
    cables = ElasticCables(EA)
    l0 = unstretched_lengths(robot.cable_lengths(np.zeros(3), np.eye(3)), np.full(8, 100.0), EA)
    y0 = modal_analysis(Model(robot), cables, l0).equilibrium.state()
    y0[0:3] += amplitude * np.array([0.3, -0.2, 0.9])
    return robot, cables, l0, y0


STEP = 1e-3 / 9  # [s]: omega_max dt = 0.045 at 64.5 Hz
RK4 = {
    "reference": {"method": "RK4", "timestep": STEP},
    "mujoco": {"timestep": STEP},
    "pinocchio": {"method": "RK4", "timestep": STEP},
}


@pytest.mark.parametrize("damping", [0.0, 20.0])
def test_every_engine_follows_the_law_while_taut(damping: float) -> None:
    """0.2 s of free vibration (1 mm, every cable taut), every engine by advance_winches at the
    same RK4 step: they agree to 1e-10 m / 1e-10 rad (roundoff of the same method on the same
    law; DOP853 on the reference is within RK4's 1e-10 m error at this step)."""
    robot, cables, l0, y0 = _hanging(1e-3)
    cables = ElasticCables(EA, damping)
    t = np.arange(1, 201) * 1e-3
    runs = {}
    for name, settings in {**RK4, "dop853": {"method": "DOP853"}}.items():
        engine = make_engine(
            "reference" if name == "dop853" else name, robot, [0, 0, -9.81], settings, cables
        )
        engine.reset(0.0, y0)
        runs[name] = engine.advance_winches(t, l0, np.zeros(8))
        assert engine.law_counts.counts[SLACK_INSTANTS].sum() == 0
        assert engine.law_counts.instants > 0
    moved = np.abs(runs["reference"][:, :3] - y0[:3]).max()
    assert moved > 5e-4, "the platform vibrates"
    for name, y in runs.items():
        tol = 1e-8 if name == "dop853" else 1e-10
        assert np.abs(y[:, :3] - runs["reference"][:, :3]).max() < tol, name
        assert np.abs(y[:, 3:7] - runs["reference"][:, 3:7]).max() < tol, name


def test_reference_dop853_on_winches_is_simulate_with_the_law() -> None:
    """The reference engine's DOP853 on the compiled elastic right-hand side against
    ``simulate`` with ``ElasticTensions`` (numpy), both at rtol 1e-12: 1e-11 m over 0.2 s of
    the slack case (two runs of one method on the same equations, tolerance-limited)."""
    from cdrpm_ref.elasticity.law import ElasticTensions
    from cdrpm_ref.rigid.integrate import simulate

    robot, cables, l0, y0 = _hanging(4e-3)
    t = np.arange(201) * 1e-3
    settings = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14}
    engine = make_engine("reference", robot, [0, 0, -9.81], settings, cables)
    engine.reset(0.0, y0)
    got = engine.advance_winches(t[1:], l0, np.zeros(8))
    law = ElasticTensions(robot, cables, l0)
    want = simulate(Model(robot), y0, t, law, rtol=1e-12, atol=1e-14).y[1:]
    assert engine.law_counts.counts[SLACK_INSTANTS].sum() > 0
    assert law.slack.sum() > 0
    assert np.abs(got[:, :3] - want[:, :3]).max() < 1e-11


def test_every_engine_counts_the_same_slack() -> None:
    """Released 4 mm above the equilibrium, cables go slack and re-tension within 0.2 s. Every
    engine counts the law at the same instants (its RK4 steps, or DOP853's grid of the same
    timestep): the same slack events per cable, the same slack time (to one instant per
    slack event's two ends), the same number of instants, and no clip."""
    robot, cables, l0, y0 = _hanging(4e-3)
    t = np.arange(1, 201) * 1e-3
    dop853 = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14, "timestep": STEP}
    counted = {}
    for name, settings in [
        *RK4.items(),
        ("reference DOP853", dop853),
        ("pinocchio DOP853", dop853),
    ]:
        engine = make_engine(name.split()[0], robot, [0, 0, -9.81], settings, cables)
        engine.reset(0.0, y0)
        engine.advance_winches(t[:100], l0, np.zeros(8))  # two calls: transitions across them
        engine.advance_winches(t[100:], l0, np.zeros(8))
        counted[name] = law_counts(engine)
    first = counted["reference"]
    assert sum(first["slack_events"]) >= 2, first
    for name, c in counted.items():
        assert c["law_instants"] == int(round(0.2 / STEP)), name
        assert c["slack_events"] == first["slack_events"], name
        bound = 2 * np.array(first["slack_events"]) * STEP + 1e-12
        assert np.all(np.abs(np.subtract(c["slack_time_s"], first["slack_time_s"])) <= bound), name
        assert sum(c["clip_events"]) == 0, name
        assert c["slack_instants"] == first["slack_instants"], name


def test_law_counts_count_transitions_and_time() -> None:
    """LawCounts: events are taut-to-slack (or into-clip) transitions from the start state on,
    across calls; each instant stands for its step; a cable slack at the start is no event."""
    counts = LawCounts(2)
    counts.start([False, True], [False, False])
    counts.add([0.1, 0.1, 0.2], [[True, True], [False, True], [True, False]],
               [[False, False], [False, True], [False, True]])  # fmt: skip
    counts.add([0.1], [[True, True]], [[True, False]])
    np.testing.assert_array_equal(counts.counts[SLACK_EVENTS], [2, 1])
    np.testing.assert_array_equal(counts.counts[SLACK_INSTANTS], [3, 3])
    np.testing.assert_allclose(counts.times[SLACK_ROW], [0.4, 0.3])
    np.testing.assert_array_equal(counts.counts[CLIP_EVENTS], [1, 1])
    assert counts.instants == 4
    assert counts.time_s == pytest.approx(0.5)
    counts.restart()
    with pytest.raises(CdrpmError, match="start"):
        counts.add([0.1], [[True, True]], [[False, False]])


def test_winch_tensions_are_each_engines_own_law() -> None:
    """The force sensor of every engine reads the law at its own state: the same tensions as
    the law from the reference kinematics (to 1e-9 N), slack cables at zero."""
    robot, cables, l0, y0 = _hanging(4e-3)
    rate = np.linspace(-1e-3, 1e-3, 8)
    distances, speeds = cable_lengths_and_rates(robot, y0)
    want = cable_law(distances, speeds, l0, rate, EA, 0.0, robot.tension_max)
    assert want.slack.any()
    assert not want.slack.all()
    for name, settings in RK4.items():
        engine = make_engine(name, robot, [0, 0, -9.81], settings, cables)
        engine.reset(0.0, y0)
        np.testing.assert_allclose(engine.winch_tensions(l0, rate), want.tensions, atol=1e-9)
        rigid = make_engine(name, robot, [0, 0, -9.81], settings)
        with pytest.raises(CdrpmError, match="elastic cables"):
            rigid.winch_tensions(l0, rate)


def test_observed_order_is_the_log_log_slope() -> None:
    """The fitted order of e = C h^p is p; between steps it is p too."""
    h = 1e-4 / np.array([1, 2, 3, 4, 6, 8])
    assert observed_order(h, 3e3 * h**2) == pytest.approx(2.0, abs=1e-12)
    np.testing.assert_allclose(pairwise_orders(h, 7.0 * h), 1.0, atol=1e-12)
    assert np.isnan(observed_order(h, np.zeros(6)))


def test_winches_need_elastic_cables() -> None:
    """A rigid engine refuses winch lengths; lengths that would reach 0 are refused."""
    robot = Robot.kntu_cdrpm("crossed")
    for name in ENGINES:
        engine = make_engine(name, robot, [0, 0, -9.81], RK4[name])
        with pytest.raises(CdrpmError, match="elastic cables"):
            engine.advance_winches([1e-3], np.full(8, 2.3), np.zeros(8))
    engine = make_engine("reference", robot, [0, 0, -9.81], RK4["reference"], ElasticCables(EA))
    with pytest.raises(CdrpmError, match="> 0 m"):
        engine.advance_winches([1e-3], np.full(8, 2.3), np.full(8, -1e4))


# ------------------------------------------------------------------------ the two winches
def test_force_winch_changes_only_the_measured_length() -> None:
    """Force control: the engine is rigid (the drive imposes tau), the encoder reads
    l = L / (1 + tau / EA). With EA = 1e18 N (a stretch of 2.4e-16 m at 100 N, below the
    roundoff of a 2.4 m length) the closed loop is the rigid one to 1e-13 m; at EA = 1e6 N
    the loop servoes the stretch and the pose moves by about the stretch (tenths of a mm)
    within 0.3 s."""
    s = load_scenario(RIGID_PD)
    assert s.pd is not None
    assert s.trajectory is not None
    model = Model(s.robot, s.gravity)
    t = np.arange(301) * 1e-3
    ends = {}
    for ea in (None, 1e18, 1e6):
        engine = make_engine("reference", s.robot, s.gravity, RK4["reference"] | {"timestep": 1e-4})
        engine.reset(0.0, s.initial_state())
        law = PdLaw(model, s.pd.kp, s.pd.kd, "inverse_dynamics", "closed_form", 100.0)
        measure = None if ea is None else encoder(ElasticCables(ea), s.robot.n_cables)
        run = run_closed_loop(engine, law, s.trajectory, t, 1e-3, s.disturbance, None, measure)
        ends[ea] = run.states
    assert np.abs(ends[1e18][:, :3] - ends[None][:, :3]).max() < 1e-13
    shift = np.abs(ends[1e6][:, :3] - ends[None][:, :3]).max()
    assert 2e-5 < shift < 5e-4, f"{shift:.3g} m"
    lengths, tau = np.array([2.4, 2.5]), np.array([100.0, 200.0])
    read, _ = encoder(ElasticCables(1e5), 2)(lengths, np.zeros(2), tau)
    np.testing.assert_allclose(read * (1 + tau / 1e5), lengths, rtol=1e-15)


def test_force_winch_encoder_makes_the_paper_gains_chatter_on_soft_cables() -> None:
    """The encoder's reading moves with the held tension (gain kp L / EA = 0.83 per cable per
    period at EA = 1e5 N); with kd = 300 N s/m the 1 kHz loop then chatters into the tension
    limits within 0.5 s (clips counted), while at EA = 1e6 N (gain 0.083) no clip occurs."""
    s = load_scenario(RIGID_PD)
    assert s.pd is not None
    assert s.trajectory is not None
    t = np.arange(501) * 1e-3
    clips = {}
    for ea in (1e5, 1e6):
        engine = make_engine("reference", s.robot, s.gravity, RK4["reference"] | {"timestep": 1e-4})
        engine.reset(0.0, s.initial_state())
        law = PdLaw(Model(s.robot, s.gravity), s.pd.kp, s.pd.kd, "inverse_dynamics",
                    "closed_form", 100.0)  # fmt: skip
        measure = encoder(ElasticCables(ea), s.robot.n_cables)
        clips[ea] = run_closed_loop(
            engine, law, s.trajectory, t, 1e-3, s.disturbance, None, measure
        ).clips
    assert clips[1e5] > 100, clips
    assert clips[1e6] == 0, clips


def test_position_winch_commands_invert_the_law() -> None:
    """l_cmd = L_d / (1 + tau_ff / EA): at the desired pose at rest the law gives back
    tau_ff (to 1e-9 N on ~100 N: roundoff of EA / l (L - l) at EA = 1e5 N)."""
    robot = Robot.kntu_cdrpm("crossed")
    cables = ElasticCables(EA)
    rng = np.random.default_rng(3)
    lengths = robot.cable_lengths(np.zeros(3), np.eye(3))[None, :] + rng.uniform(0, 0.1, (4, 8))
    tau = rng.uniform(20.0, 300.0, (4, 8))
    cmd = commanded_lengths(cables, lengths, tau)
    np.testing.assert_allclose(EA / cmd * (lengths - cmd), tau, atol=1e-9)


def _correction_inputs(duration: float) -> tuple[object, object, Robot, np.ndarray]:
    """The corrected scenario's plant (massless), law table and start over ``duration`` [s]."""
    from bench.cases.pd import LawTable

    s = load_scenario(CORRECTION)
    assert s.pd is not None
    assert s.trajectory is not None
    robot = s.robot.replace(cable_density=0.0)
    law = PdLaw(Model(robot, s.gravity), s.pd.kp, s.pd.kd, s.pd.feedforward,
                s.pd.force_distribution, s.pd.pretension)  # fmt: skip
    grid = 1e-3 * np.arange(int(round(duration / 1e-3)) + 1)
    table: LawTable = law.table(s.trajectory, grid)
    return s, table, robot, grid


def test_tension_correction_removes_the_tension_error() -> None:
    """The controller believes EA = 8e4 N on cables of 1e5 N: without the correction the
    tensions stay about 25 % above tau_ff; with the integral correction (gain 0.2: too much
    tension, pay out more) the error over the second half of 0.1 s falls below 1 % of it. A
    correction of the wrong sign would make it grow instead."""
    s, table, robot, grid = _correction_inputs(0.1)
    believed = ElasticCables(8e4)
    errors = {}
    for gain in (0.0, 0.2):
        engine = make_engine("reference", robot, s.gravity, RK4["reference"], s.cables)
        engine.reset(0.0, s.initial_state())
        run = run_position_winches(engine, table, believed, grid, 1e-3, np.zeros(6), None, gain)
        want = np.array([s.initial_state()] * grid.size)  # figures: only the tensions matter
        errors[gain] = winch_figures(grid, run.tension_errors, grid, run.states, want)
    off, on = errors[0.0], errors[0.2]
    assert off["tension_error_second_half_N"] > 15.0, off
    assert on["tension_error_second_half_N"] < 1e-2 * off["tension_error_second_half_N"], on
    # the start is the same: the correction acts from the first instant on
    assert on["tension_error_N"] == pytest.approx(off["tension_error_N"], rel=0.2)


def test_gain_zero_is_the_uncorrected_loop_to_the_bit() -> None:
    """With gain 0 the loop pays out l_cmd = L_d / (1 + tau_ff / EA) alone, exactly the
    commands precomputed and interpolated linearly, as before the correction existed."""
    s, table, robot, grid = _correction_inputs(0.02)
    believed = ElasticCables(8e4)
    for name in ("reference", "mujoco", "pinocchio"):
        engine = make_engine(name, robot, s.gravity, RK4[name], s.cables)
        engine.reset(0.0, s.initial_state())
        run = run_position_winches(engine, table, believed, grid, 1e-3, np.zeros(6), None, 0.0)
        plain = make_engine(name, robot, s.gravity, RK4[name], s.cables)
        plain.reset(0.0, s.initial_state())
        commands = commanded_lengths(believed, np.asarray(table.lengths),
                                     np.asarray(table.feedforward))  # fmt: skip
        states = [plain.state()]
        for k in range(grid.size - 1):
            rate = (commands[k + 1] - commands[k]) / (grid[k + 1] - grid[k])
            states.append(plain.advance_winches(grid[k + 1 : k + 2], commands[k], rate)[0])
        np.testing.assert_array_equal(run.states, np.array(states), err_msg=name)
        np.testing.assert_array_equal(run.winch.lengths, commands, err_msg=name)


def test_the_controller_takes_its_own_stiffness() -> None:
    """controller_cable_stiffness is the controller's EA (8e4 N in the shipped file), the
    plant keeps the file's (1e5 N); without the key the controller takes the plant's."""
    from bench.cases.pd import controller_cables

    s = load_scenario(CORRECTION)
    assert s.pd is not None
    assert s.pd.tension_gain == 0.2
    np.testing.assert_array_equal(controller_cables(s).per_cable(8)[0], np.full(8, 8e4))
    np.testing.assert_array_equal(s.cables.per_cable(8)[0], np.full(8, 1e5))  # type: ignore[union-attr]
    plain = load_scenario(POSITION)
    assert controller_cables(plain) is plain.cables
    assert plain.pd is not None
    assert plain.pd.tension_gain == 0.0


# --------------------------------------------------------------- shipped scenarios, e2e
@pytest.fixture(scope="module")
def shipped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Every shipped elastic scenario and pd.six_dof, run once into one results folder."""
    from bench.runner.run import run_scenario

    out = tmp_path_factory.mktemp("elastic") / "results"
    files = sorted((SCENARIO_ROOT / "open_loop").glob("elastic_*.toml"))
    files += sorted((SCENARIO_ROOT / "pd").glob("elastic_*.toml"))
    for f in files:
        run_scenario(load_scenario(f), out, None, True, None)
    return out


def _summary(results: Path, scenario_id: str) -> dict:  # type: ignore[type-arg]
    return json.loads((results / scenario_id / "summary.json").read_text())


@pytest.mark.slow
def test_shipped_open_loops_agree_and_hold_their_modes(shipped: Path) -> None:
    """Free vibration (taut), damped (taut) and slack: every engine agrees with the reference
    within the file's bounds (1e-8 while taut, 1e-5 through slack), the summary holds the
    equilibrium and six ascending frequencies, and the measured ones are within 0.2 % where
    the vibration is linear (taut, undamped)."""
    for name in ("elastic_free_vibration", "elastic_damped", "elastic_slack"):
        s = _summary(shipped, f"open_loop.{name}")
        assert s["passed"], name
        modal = s["modal"]
        assert len(modal["equilibrium"]["position_m"]) == 3
        assert len(modal["equilibrium"]["rotation_vector_rad"]) == 3
        f = np.array(modal["frequencies_hz"])
        assert f.shape == (6,)
        assert np.all(np.diff(f) > 0)
        assert f[0] > 0
        assert set(s["comparisons"]) == {"mujoco_vs_reference", "pinocchio_vs_reference"}
    free = _summary(shipped, "open_loop.elastic_free_vibration")["modal"]["measured"]
    assert all(m["checked"] and m["largest_relative_gap"] < 2e-3 for m in free.values())


@pytest.mark.slow
def test_slack_counts_agree_across_engines(shipped: Path) -> None:
    """On open_loop.elastic_slack (2 s, cables slacken and re-tension) the engines of one plant
    (MuJoCo, Pinocchio, the massless reference by DOP853) count the same slack events per
    cable, at the same instants (the grid of one step), the same slack time to one instant
    per event's two ends, and no clip; the reference's plant, with cable mass, slackens
    too."""
    engines = _summary(shipped, "open_loop.elastic_slack")["engines"]
    base = engines["reference_massless"]
    step = base["settings"]["timestep"]
    assert sum(base["slack_events"]) >= 10
    for name in ("mujoco", "pinocchio"):
        e = engines[name]
        assert e["settings"]["timestep"] == step, name
        assert e["law_instants"] == base["law_instants"], name
        assert e["slack_events"] == base["slack_events"], name
        bound = 2 * np.array(base["slack_events"]) * step + 1e-12
        assert np.all(np.abs(np.subtract(e["slack_time_s"], base["slack_time_s"])) <= bound)
        assert sum(e["clip_events"]) == 0, name
    assert sum(engines["reference"]["slack_events"]) > 0


@pytest.mark.slow
def test_step_study_through_slack_is_second_order(shipped: Path) -> None:
    """open_loop.elastic_slack_steps: the reference by RK4, MuJoCo and Pinocchio at dt / d,
    d = 1, 2, 3, 4, 6, 8, each against DOP853. The undamped law is continuous with a kink
    where a cable slackens: the step holding a kink errs by O(dt^2), so the fitted order is
    about 2 (measured 2.0 to 2.4), far from RK4's 4 and from the first order a jump would
    give. Every step sees the same slack events."""
    s = _summary(shipped, "open_loop.elastic_slack_steps")
    study = s["step_study"]
    assert study["divisions"] == [1, 2, 3, 4, 6, 8]
    assert set(study["engines"]) == {"reference", "mujoco", "pinocchio"}
    for name, e in study["engines"].items():
        assert 1.6 < e["order_position"] < 2.8, (name, e["order_position"])
        assert 1.6 < e["order_orientation"] < 2.8, (name, e["order_orientation"])
        assert len(e["pairwise_order_position"]) == 5
        events = {r["slack_events"] for r in e["steps"]}
        assert len(events) == 1, (name, events)
        assert events.pop() >= 2
        errors = [r["max_position_error_m"] for r in e["steps"]]
        assert errors[-1] < errors[0] / 20, name
    mujoco = study["engines"]["mujoco"]
    assert mujoco["against"] == "reference_massless"
    first = s["comparisons"]["mujoco_vs_reference"]
    assert mujoco["steps"][0]["max_position_error_m"] == first["max_position_error_m"]


@pytest.mark.slow
def test_tension_correction_on_every_engine(shipped: Path) -> None:
    """pd.elastic_tension_correction (controller EA 20 % low, gain 0.2): on every engine the
    correction cuts the tension error over the second half below 1 % of the uncorrected run's
    and the position error too; the engines agree on the corrected run (the file's bounds)
    and on both runs' figures (MuJoCo and Pinocchio against the massless reference, 1e-3)."""
    s = _summary(shipped, "pd.elastic_tension_correction")
    assert s["passed"]
    assert all(c["passed"] for c in s["comparisons"].values())
    engines = s["engines"]
    for name in ("reference", "mujoco", "pinocchio", "reference_massless"):
        on = engines[name]["winch"]
        off = on["without_correction"]
        assert on["tension_gain"] == 0.2
        assert on["controller_stiffness_N"] == [8e4] * 8
        assert off["tension_error_second_half_N"] > 20.0, name
        assert on["tension_error_second_half_N"] < 1e-2 * off["tension_error_second_half_N"]
        assert on["position_error_second_half_m"] < off["position_error_second_half_m"], name
    base = engines["reference_massless"]["winch"]
    for name in ("mujoco", "pinocchio"):
        on = engines[name]["winch"]
        for got, want in ((on, base), (on["without_correction"], base["without_correction"])):
            for key in ("tension_error_second_half_N", "position_error_m", "orientation_error_rad"):
                assert got[key] == pytest.approx(want[key], rel=1e-3), (name, key)


@pytest.mark.slow
def test_shipped_closed_loops(shipped: Path) -> None:
    """Position winches track the six-DOF trajectory on every engine within the paper's
    0.1 mm / 0.05 degree; force winches at EA = 1e6 N move the pose by the encoder's
    stretch (> 10 x the rigid loop's error); the convergence files give a log-log slope of
    -1 +- 0.1 in position (first order in 1/EA)."""
    pos = _summary(shipped, "pd.elastic_six_dof_position")
    assert pos["passed"]
    assert all(m["passed"] for m in pos["tracking"].values())
    force = _summary(shipped, "pd.elastic_six_dof_force")
    err = force["tracking"]["reference"]["max_tracking_position_error_m"]
    stretch = force["stretch"]["reference"]["max_stretch_m"]
    assert 0.1 * stretch < err < stretch
    points = []
    for tag in ("1e5", "3e5", "1e6"):
        s = _summary(shipped, f"pd.elastic_convergence_ea{tag}")
        points.append((s["cables"]["stiffness_N"][0], s["tracking"]["reference"]))
    ea = np.array([p[0] for p in points])
    error = np.array([p[1]["max_tracking_position_error_m"] for p in points])
    slope = np.polyfit(np.log(ea), np.log(error), 1)[0]
    assert -1.1 < slope < -0.9, f"slope {slope:.3f}"


@pytest.mark.slow
def test_report_section_reads_the_stored_results(shipped: Path) -> None:
    """The "Elastic cables" section: frequencies, a mode-shape figure, agreement, slack
    counts and the pose against the paper's targets, from the stored summaries only."""
    from bench.report.load import collect
    from bench.report.page import Report
    from bench.report.sections.elastic import elastic

    report = Report(collect([shipped]))
    sec = elastic(report)
    assert sec is not None
    assert sec.title == "Elastic cables"
    kinds = [b["kind"] for b in sec.blocks]
    assert kinds.count("figure") == 1
    assert kinds.count("table") >= 8
    headings = [b["text"] for b in sec.blocks if b["kind"] == "heading"]
    assert headings == [
        "Frequencies and mode shapes",
        "Engine agreement",
        "Slack and clips",
        "What the stretch does to the pose",
        "Correction on measured tensions",
    ]
    assert elastic(Report(collect([shipped / "pd.elastic_six_dof_force"]))) is not None


def test_report_without_elastic_runs_names_the_gap(tmp_path: Path) -> None:
    """No elastic summary: no section, and the gap is named."""
    from bench.report.load import Inputs
    from bench.report.page import Report
    from bench.report.sections.elastic import elastic

    report = Report(Inputs([], [], None, None, []))
    assert elastic(report) is None
    assert any("elastic" in a for a in report.absent)
