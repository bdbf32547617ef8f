"""The PD law's time-only table (:meth:`bench.cases.pd.PdLaw.table`) and the closed loop that
uses it: the readable table gives the same tensions, to the bit, as the law evaluated at every
control instant (it is the same computation, done before the loop); the compiled closed form
gives the readable table's numbers to round-off; one table is shared by the engines of a
scenario."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bench.cases.pd import PdLaw, run_closed_loop
from bench.engines import make_engine
from bench.scenario import SCENARIO_ROOT, Scenario, load_scenario
from cdrpm_ref import Model


def _scenario() -> Scenario:
    return load_scenario(SCENARIO_ROOT / "pd" / "six_dof.toml")


def _law(scenario: Scenario, **change: object) -> PdLaw:
    assert scenario.pd is not None
    pd = scenario.pd
    law = PdLaw(
        Model(scenario.robot, scenario.gravity, scenario.cable_model),  # type: ignore[arg-type]
        pd.kp,
        pd.kd,
        pd.feedforward,
        pd.force_distribution,
        pd.pretension,
    )
    return replace(law, **change) if change else law  # type: ignore[arg-type]


def test_table_equals_the_law_at_every_instant() -> None:
    scenario = _scenario()
    assert scenario.trajectory is not None
    grid = 1e-3 * np.arange(301)  # through the ramp's first 0.3 s
    tabled, direct = _law(scenario, compiled_table=False), _law(scenario)
    assert not tabled.compiled
    table = tabled.table(scenario.trajectory, grid)
    rng = np.random.default_rng(7)
    n = scenario.robot.n_cables
    for k in range(0, grid.size, 20):
        lengths = table.lengths[k] + rng.normal(scale=1e-4, size=n)  # m, a tracking error
        rates = table.rates[k] + rng.normal(scale=1e-3, size=n)  # m/s
        want = direct(float(grid[k]), scenario.trajectory, lengths, rates)
        got = tabled.feedback(
            table.feedforward[k], table.lengths[k], table.rates[k], lengths, rates,
            bool(table.feasible[k]),
        )  # fmt: skip
        assert np.array_equal(got, want), k
    assert (tabled.clips, tabled.infeasible) == (direct.clips, direct.infeasible)


@pytest.mark.parametrize("feedforward", ["inverse_dynamics", "none"])
@pytest.mark.parametrize("cable_model", ["stretching", "inextensible"])
def test_the_compiled_table_equals_the_readable_one(feedforward: str, cable_model: str) -> None:
    scenario = _scenario()
    assert scenario.trajectory is not None
    model = Model(scenario.robot, scenario.gravity, cable_model)  # type: ignore[arg-type]
    grid = 1e-3 * np.arange(3001)  # the 2 s ramp and 1 s beyond
    fast = _law(scenario, model=model, feedforward=feedforward)
    slow = _law(scenario, model=model, feedforward=feedforward, compiled_table=False)
    assert fast.compiled
    got, want = fast.table(scenario.trajectory, grid), slow.table(scenario.trajectory, grid)
    assert got is not want
    np.testing.assert_allclose(got.lengths, want.lengths, rtol=0, atol=1e-13)  # m
    np.testing.assert_allclose(got.rates, want.rates, rtol=0, atol=1e-13)  # m/s
    np.testing.assert_allclose(got.feedforward, want.feedforward, rtol=0, atol=1e-9)  # N
    np.testing.assert_array_equal(got.feasible, want.feasible)
    assert np.ptp(want.feedforward) > (1.0 if feedforward == "inverse_dynamics" else -1.0)


def test_the_table_is_readable_where_the_kernel_does_not_apply() -> None:
    scenario = _scenario()
    robot = scenario.robot
    per_cable = replace(robot, tension_max=robot.tension_max + np.arange(robot.n_cables))
    model = Model(per_cable, scenario.gravity)
    assert not _law(scenario, model=model).compiled
    assert not _law(scenario, distribution="qp").compiled
    weighed = Model(replace(robot, cable_weight=True), scenario.gravity)
    assert not _law(scenario, model=weighed).compiled
    assert _law(scenario).compiled


def test_one_table_per_controller_input() -> None:
    scenario = _scenario()
    assert scenario.trajectory is not None
    grid = 1e-3 * np.arange(11)
    first = _law(scenario).table(scenario.trajectory, grid)
    assert _law(scenario, kp=1.0).table(scenario.trajectory, grid) is first  # gains: feedback
    assert _law(scenario, pretension=120.0).table(scenario.trajectory, grid) is not first
    assert _law(scenario).table(scenario.trajectory, grid[:-1]) is not first
    heavier = replace(scenario.robot, mass=scenario.robot.mass + 1.0)
    other = _law(scenario, model=Model(heavier, scenario.gravity))
    table = other.table(scenario.trajectory, grid)
    assert table is not first
    assert not np.array_equal(table.feedforward, first.feedforward)


def test_closed_loop_equals_the_law_called_every_period() -> None:
    scenario = _scenario()
    assert scenario.pd is not None
    assert scenario.trajectory is not None
    pd, traj = scenario.pd, scenario.trajectory
    t = 1e-3 * np.arange(51)
    settings = scenario.engine_settings["mujoco"]
    engine = make_engine("mujoco", scenario.robot, scenario.gravity, settings)
    engine.reset(0.0, scenario.initial_state())
    tabled = _law(scenario, compiled_table=False)
    run = run_closed_loop(engine, tabled, traj, t, pd.control_period, scenario.disturbance)
    # the loop written out with the law evaluated at each instant
    law = _law(scenario)
    engine.reset(0.0, scenario.initial_state())
    y = engine.state()
    states, tensions = [y], []
    for k in range(t.size):
        tau = law(float(t[k]), traj, *engine.measure())
        tensions.append(tau)
        if k + 1 < t.size:
            y = engine.advance(t[k + 1 : k + 2], tau, scenario.disturbance)[0]
            states.append(y)
    assert np.array_equal(run.states, np.array(states))
    assert np.array_equal(run.tensions, np.array(tensions))
    assert (run.clips, run.infeasible) == (law.clips, law.infeasible)
    assert 0.0 < run.law_feedback_s < run.wall_s
