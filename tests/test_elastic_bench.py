"""Elastic cables through the bench: the scenario keys and their refusals, the fixed steps,
the engines driven by winch lengths, the two winches of the PD loop, the shipped scenarios
end to end and the report's section (``docs/elastic_cables.md``, ``docs/scenarios.md``)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench.cases.elastic import law_counts
from bench.cases.pd import PdLaw, run_closed_loop
from bench.cases.winch import commanded_lengths, encoder
from bench.engines import ENGINES, make_engine
from bench.scenario import SCENARIO_ROOT, load_scenario
from cdrpm_ref import CdrpmError, Model, Robot
from cdrpm_ref.elastic import ElasticCables, unstretched_lengths
from cdrpm_ref.elastic_modal import modal_analysis
from cdrpm_ref.elastic_step import ACCURACY, rk4_stability_limit

CLI = Path(sys.executable).parent / "cdrpm-bench"
FREE = SCENARIO_ROOT / "open_loop" / "elastic_free_vibration.toml"
SLACK = SCENARIO_ROOT / "open_loop" / "elastic_slack.toml"
DAMPED = SCENARIO_ROOT / "open_loop" / "elastic_damped.toml"
FORCE = SCENARIO_ROOT / "pd" / "elastic_six_dof_force.toml"
POSITION = SCENARIO_ROOT / "pd" / "elastic_six_dof_position.toml"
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
    ],
)  # fmt: skip
def test_bad_elastic_input_exits_2_with_one_line(
    tmp_path: Path, src: Path, edits: list[tuple[str, str]], key: str, words: str
) -> None:
    """Each refusal: exit status 2, one line naming the file and the key, nothing written."""
    bad = _edited(tmp_path, src, *edits)
    out = tmp_path / "out"
    proc = subprocess.run(
        [str(CLI), "run", str(bad), "--out", str(out)], capture_output=True, text=True
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1, lines
    assert "bad.toml" in lines[0], lines
    assert key in lines[0], lines
    assert words in lines[0]
    assert not out.exists(), "nothing is written for bad input"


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
        assert engine.slack_counts.sum() == 0
        assert engine.law_evaluations > 0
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
    from cdrpm_ref.elastic import ElasticTensions
    from cdrpm_ref.integrate import simulate

    robot, cables, l0, y0 = _hanging(4e-3)
    t = np.arange(201) * 1e-3
    settings = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14}
    engine = make_engine("reference", robot, [0, 0, -9.81], settings, cables)
    engine.reset(0.0, y0)
    got = engine.advance_winches(t[1:], l0, np.zeros(8))
    law = ElasticTensions(robot, cables, l0)
    want = simulate(Model(robot), y0, t, law, rtol=1e-12, atol=1e-14).y[1:]
    assert engine.slack_counts.sum() > 0
    assert law.slack.sum() > 0
    assert np.abs(got[:, :3] - want[:, :3]).max() < 1e-11


def test_slack_is_counted_by_every_engine() -> None:
    """Released 4 mm above the equilibrium, the upper cables go slack within 0.2 s; every
    engine counts slack evaluations and stops pulling: the law's tension there is 0."""
    robot, cables, l0, y0 = _hanging(4e-3)
    t = np.arange(1, 201) * 1e-3
    for name, settings in RK4.items():
        engine = make_engine(name, robot, [0, 0, -9.81], settings, cables)
        engine.reset(0.0, y0)
        engine.advance_winches(t, l0, np.zeros(8))
        counts = law_counts(engine)
        assert sum(counts["slack_evaluations"]) > 0, name
        steps = int(round(0.2 / STEP))  # MuJoCo counts per step, the others per RK stage
        assert counts["law_evaluations"] == steps * (1 if name == "mujoco" else 4), name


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


# --------------------------------------------------------------- shipped scenarios, e2e
@pytest.fixture(scope="module")
def shipped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Every shipped elastic scenario and pd.six_dof, run once into one results folder."""
    from bench.run import run_scenario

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
    # through slack events RK4 is at least first order in the step: MuJoCo at 1/18 ms is at
    # least 2x closer to DOP853 than at 1/9 ms (measured 3.7x in position, 3.3x in rotation)
    full = _summary(shipped, "open_loop.elastic_slack")["comparisons"]["mujoco_vs_reference"]
    half = _summary(shipped, "open_loop.elastic_slack_half_step")["comparisons"]
    for key in ("max_position_error_m", "max_orientation_error_rad"):
        assert half["mujoco_vs_reference"][key] <= full[key] / 2, key
    free = _summary(shipped, "open_loop.elastic_free_vibration")["modal"]["measured"]
    assert all(m["checked"] and m["largest_relative_gap"] < 2e-3 for m in free.values())
    slack = _summary(shipped, "open_loop.elastic_slack")
    for name in ("reference", "mujoco", "pinocchio"):
        assert sum(slack["engines"][name]["slack_events"]) > 0, name
        assert sum(slack["engines"][name]["slack_evaluations"]) > 0, name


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
    assert kinds.count("table") >= 6
    headings = [b["text"] for b in sec.blocks if b["kind"] == "heading"]
    assert headings == [
        "Frequencies and mode shapes",
        "Engine agreement",
        "Slack and clips",
        "What the stretch does to the pose",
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
