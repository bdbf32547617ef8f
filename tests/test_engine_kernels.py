"""The compiled integration paths of the engines, against their readable counterparts.

* The reference engine's fixed-step RK4 (the compiled single-sample kernel, cable inertia
  included) equals ``cdrpm_ref.simulate(method="RK4")`` (numpy) to roundoff.
* The Pinocchio engine's compiled stage arithmetic gives the accelerations of its public
  ``accelerations`` (the cable wrench written in numpy, then ``pin.aba``) to roundoff.
* On the shipped PD scenarios, the reference engine with the scenario's settings (compiled
  RK4 across the control periods) stays within 1e-9 m of DOP853 restarted at every period.

Random cases are seeded.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from engine_helpers import GRAVITY, random_robot, random_state

from bench.cases.pd import PdLaw, run_closed_loop
from bench.engines import conventions as cv
from bench.engines import make_engine
from bench.scenario import SCENARIO_ROOT, load_scenario
from cdrpm_ref import Model, simulate

#: The compiled kernel and numpy differ in the order of their sums (module docstring of
#: cdrpm_ref.kernels.closed_loop): ~1e-16 relative per evaluation, grown over 160 steps of a state
#: that reaches ~30 (m, m/s, rad/s) here; measured ~5e-15, so 1e-12 in state units leaves a
#: margin of about 200.
RK4_ROUNDOFF = 1e-12
#: ABA and the cable wrench in compiled and numpy arithmetic: a few ulps of the largest
#: acceleration (measured ~2e-16 relative), 1e-13 relative leaves a margin of about 500.
ACCEL_ROUNDOFF = 1e-13
#: What the shipped PD scenarios ask of the reference's fixed step against DOP853 [m].
PD_STEP_ERROR = 1e-9


@pytest.mark.parametrize("cable_model", ["stretching", "inextensible"])
@pytest.mark.parametrize("seed", [0, 1])
def test_reference_rk4_kernel_equals_numpy_rk4(cable_model: str, seed: int) -> None:
    rng = np.random.default_rng(500 + seed)
    # heavy cables (0.05 kg/m): the cable-inertia terms of the kernel count
    robot = replace(random_robot(rng), cable_density=0.05)
    y0 = random_state(rng)
    tau = rng.uniform(10.0, 60.0, size=robot.n_cables)
    wrench = rng.normal(size=6)
    t = np.array([0.0, 0.005, 0.01, 0.02, 0.04])
    settings = {"method": "RK4", "timestep": 2.5e-4, "cable_model": cable_model}
    engine = make_engine("reference", robot, GRAVITY, settings)
    engine.reset(0.0, y0)
    got = engine.advance(t[1:], tau, wrench)
    model = Model(robot, GRAVITY, cable_model)  # type: ignore[arg-type]
    want = simulate(model, y0, t, tau, wrench, method="RK4", dt=2.5e-4).y[1:]
    assert np.max(np.abs(got - want)) < RK4_ROUNDOFF
    assert np.array_equal(engine.state(), got[-1])
    assert np.max(np.abs(got[-1] - y0)) > 1e-3  # the platform moved: the check can fail


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pinocchio_compiled_stages_equal_its_accelerations(seed: int) -> None:
    rng = np.random.default_rng(600 + seed)
    robot = random_robot(rng)
    engine = make_engine("pinocchio", robot, GRAVITY, {"method": "RK4", "timestep": 1e-3})
    engine.reset(0.0, random_state(rng))
    tau = rng.uniform(50.0, 400.0, size=robot.n_cables)
    wrench = rng.normal(size=6)
    q, v = engine.pinocchio_state()  # type: ignore[attr-defined]
    engine._stage_setup(tau, wrench)  # type: ignore[attr-defined]
    dx = engine._rhs(np.concatenate([q, v]))  # type: ignore[attr-defined]
    got = cv.pinocchio_to_reference_acceleration(q, v, dx[7:13])
    want = engine.accelerations(tau, wrench)
    assert np.max(np.abs(got - want)) < ACCEL_ROUNDOFF * max(1.0, np.max(np.abs(want)))


def _pd_run(scenario_name: str, settings: dict[str, object] | None) -> tuple[np.ndarray, dict]:
    scenario = load_scenario(SCENARIO_ROOT / "pd" / f"{scenario_name}.toml")
    assert scenario.pd is not None
    assert scenario.trajectory is not None
    pd = scenario.pd
    chosen = scenario.engine_settings["reference"] if settings is None else settings
    engine = make_engine("reference", scenario.robot, scenario.gravity, chosen)
    engine.reset(0.0, scenario.initial_state())
    law = PdLaw(
        Model(scenario.robot, scenario.gravity, scenario.cable_model),  # type: ignore[arg-type]
        pd.kp,
        pd.kd,
        pd.feedforward,
        pd.force_distribution,
        pd.pretension,
    )
    run = run_closed_loop(
        engine, law, scenario.trajectory, scenario.time.times(), pd.control_period,
        scenario.disturbance,
    )  # fmt: skip
    return run.states, dict(engine.settings)


@pytest.mark.slow
@pytest.mark.parametrize("scenario_name", ["circle_xy", "six_dof"])
def test_shipped_pd_step_matches_dop853(scenario_name: str) -> None:
    fixed, settings = _pd_run(scenario_name, None)
    assert settings["method"] == "RK4"
    adaptive, _ = _pd_run(scenario_name, {"method": "DOP853", "rtol": 1e-10, "atol": 1e-12})
    error = np.max(np.linalg.norm(fixed[:, :3] - adaptive[:, :3], axis=1))
    assert error < PD_STEP_ERROR, f"{scenario_name}: {error:.2e} m"
