"""Elastic cables in the runners: the open loop on winches held still, its modal summary, and
the frequencies measured from each engine's trajectory.

With ``[open_loop] unstretched_lengths`` the engines are driven by their winches
(:meth:`bench.engines.base.Engine.advance_winches`, lengths held, rate zero) and the tensions
follow the cable law inside each engine. The summary's ``modal`` entry holds the static pose
those lengths hold (found by the bench, :func:`cdrpm_ref.elasticity.modal.equilibrium`), the six
natural frequencies about it [Hz] and their mode shapes, and, per engine, the frequencies
measured from its trajectory (each modal coordinate fitted by one sinusoid) against the modal
ones of its plant (without cable mass for the engines that carry none). With
``[comparison] step_divisions`` the summary's ``step_study`` entry holds every fixed-step
engine (and the reference by RK4) at the divided steps against the reference's adaptive run,
and the observed order of convergence (:func:`step_study`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from bench.cases.comparison import MASSLESS
from bench.engines import ENGINES
from bench.engines.base import Engine
from bench.scenario import Scenario
from bench.scenario.elastic import modes_of
from bench.store.results import read_run
from cdrpm_ref.elasticity.law import ElasticTensions, tension_history
from cdrpm_ref.elasticity.modal import ElasticModes, pose_deviation
from cdrpm_ref.rigid.analysis import measured_frequency
from cdrpm_ref.rotation import Array

#: Largest relative gap [-] between a measured and a modal frequency that passes.
FREQUENCY_TOLERANCE = 2e-3


def modal_frequencies(modes: ElasticModes, t: Array, states: Array) -> Array:
    """(6,) frequencies [Hz] measured from a trajectory (N, 13): each modal coordinate of its
    deviation from the equilibrium fitted by one sinusoid."""
    eta = modes.modal_coordinates(pose_deviation(states, modes.equilibrium))
    return np.array([measured_frequency(t, eta[:, k]) for k in range(6)])


def held_winches(scenario: Scenario, engine: Engine) -> tuple[Array, dict[str, Any]]:
    """States (N, 13) of one engine on winches held at the scenario's unstretched lengths
    from its initial state, and its counts of the law (:func:`law_counts`)."""
    assert scenario.unstretched_lengths is not None
    t = scenario.time.times()
    l0 = np.asarray(scenario.unstretched_lengths, dtype=float)
    engine.reset(0.0, scenario.initial_state())
    states = np.vstack(
        [
            engine.state(),
            engine.advance_winches(t[1:], l0, np.zeros(l0.size), scenario.disturbance),
        ]
    )
    return states, law_counts(engine)


def cables_entry(scenario: Scenario) -> dict[str, Any]:
    """The summary's ``cables`` entry: EA [N] and c [N s/m] per cable, the winch kind, and on
    held winches the estimate behind the default fixed step (``fixed_step``: steps [s],
    estimated errors [m], [rad]; :class:`cdrpm_ref.elasticity.step.SlackStep`)."""
    assert scenario.cables is not None
    ea, c = scenario.cables.per_cable(scenario.robot.n_cables)
    winch = "held" if scenario.unstretched_lengths is not None else None
    if scenario.pd is not None:
        winch = scenario.pd.winch
    out: dict[str, Any] = {
        "stiffness_N": ea.tolist(),
        "damping_N_s_m": c.tolist(),
        "winch": winch if winch is not None else "force",
        "elastic_plant": scenario.elastic_plant,
    }
    if scenario.fixed_step is not None:
        out["fixed_step"] = scenario.fixed_step.summary()
    return out


def law_counts(engine: Engine) -> dict[str, Any]:
    """An engine's counts of the cable law at the ends of its steps
    (:class:`cdrpm_ref.elasticity.law.LawCounts`): per cable, slack and clip events, the instants
    and the time [s] slack and clipped; the instants counted and the time they cover [s]."""
    return engine.law_counts.summary()


def sampled_law(scenario: Scenario, t: Array, states: Array, winch: Any) -> Array:
    """Tensions (N, n) [N] of the law at the samples of a trajectory (the plant's geometry)."""
    assert scenario.cables is not None
    law = ElasticTensions(scenario.robot, scenario.cables, winch)
    return tension_history(law, t, states).tensions


def modal_summary(scenario: Scenario, folder: Any, engines: dict[str, Any]) -> dict[str, Any]:
    """The summary's ``modal`` entry of an elastic open loop on held winches.

    Args:
        scenario: the scenario (elastic cables, ``unstretched_lengths``).
        folder: its results folder, where the engine runs are stored.
        engines: the summary's ``engines`` entry (names of the runs and their errors).
    """
    assert scenario.cables is not None
    assert scenario.unstretched_lengths is not None
    pose = np.concatenate([scenario.position, scenario.rotation_vector])
    l0 = np.asarray(scenario.unstretched_lengths)
    robot = scenario.robot
    modes = modes_of(robot, scenario.gravity, scenario.cables, l0, pose)
    massless = (
        modes_of(robot.replace(cable_density=0.0), scenario.gravity, scenario.cables, l0, pose)
        if robot.cable_density > 0
        else modes
    )
    eq = modes.equilibrium
    centre = robot.cable_lengths(np.zeros(3), np.eye(3))
    out: dict[str, Any] = {
        "equilibrium": {
            "position_m": eq.position.tolist(),
            "rotation_vector_rad": eq.rotvec.tolist(),
            "tensions_N": eq.tensions.tolist(),
            "residual": eq.residual,
        },
        "frequencies_hz": modes.frequencies_hz.tolist(),
        "frequencies_massless_hz": massless.frequencies_hz.tolist(),
        "mode_shapes": modes.mode_shapes.T.tolist(),
        "stretch_at_equilibrium_m": (robot.cable_lengths(eq.position, eq.rotation) - l0).tolist(),
        "centre_lengths_m": centre.tolist(),
        "sample_warning": list(scenario.warnings),
        "measured": {},
    }
    passed = True
    for name, entry in engines.items():
        if entry.get("error"):
            continue
        run = read_run(folder, name)
        base = "reference" if name == MASSLESS else name
        own = modes if (ENGINES[base].cable_mass and name != MASSLESS) else massless
        got = modal_frequencies(own, run.t, run.states)
        rel = np.abs(got / own.frequencies_hz - 1.0)
        # the free vibration is linear only while every cable is taut and undamped; the fit
        # is reported always, checked then
        slackened = any(entry.get("slack_events", [1]))
        checked = scenario.cables.undamped and not slackened
        why = "" if checked else ("slack events" if slackened else "damped")
        ok = bool(np.all(rel < FREQUENCY_TOLERANCE))
        out["measured"][name] = {
            "frequencies_hz": got.tolist(),
            "modal_hz": own.frequencies_hz.tolist(),
            "largest_relative_gap": float(rel.max()),
            "tolerance": FREQUENCY_TOLERANCE,
            "checked": bool(checked),
            "not_checked_because": why,
            "passed": ok if checked else None,
        }
        passed = passed and (ok or not checked)
    out["frequencies_passed"] = passed
    return out


def observed_order(steps: Array, errors: Array) -> float:
    """The observed order of convergence: the least-squares slope of ``log(error)`` against
    ``log(step)`` (steps [s], errors in any unit); NaN when an error is not > 0."""
    h, e = np.asarray(steps, dtype=float), np.asarray(errors, dtype=float)
    if np.any(~(e > 0)):
        return float("nan")
    return float(np.polyfit(np.log(h), np.log(e), 1)[0])


def pairwise_orders(steps: Array, errors: Array) -> list[float]:
    """``log(e_k / e_{k+1}) / log(h_k / h_{k+1})`` between consecutive steps [s]."""
    h, e = np.asarray(steps, dtype=float), np.asarray(errors, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.log(e[:-1] / e[1:]) / np.log(h[:-1] / h[1:])
    return [float(v) for v in out]


def step_study(scenario: Scenario, folder: Any, engines: dict[str, Any]) -> dict[str, Any]:
    """The summary's ``step_study`` entry (``comparison.step_divisions``): every fixed-step
    engine, and the reference by RK4, at ``timestep / d`` for each division d, each against
    the reference's adaptive run (at rho = 0 for the engines without cable mass), and the
    observed order of convergence of the largest position [m] and orientation [rad]
    differences over the compared window.

    Args:
        scenario: an open loop on held winches with ``step_divisions``.
        folder: its results folder, where the adaptive runs are stored.
        engines: the summary's ``engines`` entry (settings and errors of the stored runs).
    """
    from bench.engines import make_engine
    from bench.store.results import EngineRun, compare

    assert scenario.cables is not None
    cmp = scenario.comparison
    divisions = list(cmp.step_divisions)
    out: dict[str, Any] = {"divisions": divisions, "engines": {}}
    if engines.get("reference", {}).get("error"):
        out["error"] = "the reference's run failed"
        return out
    truths = {n: read_run(folder, n) for n in ("reference", MASSLESS) if n in engines}
    studied = ["reference"] + [
        n
        for n in scenario.engines
        if n != "reference"
        and ENGINES[n].fixed_step(scenario.engine_settings[n]) is not None
        and n in engines
        and not engines[n].get("error")
    ]
    t = scenario.time.times()
    for name in studied:
        settings = dict(scenario.engine_settings[name])
        if name == "reference":
            settings["method"] = "RK4"
        step = float(settings["timestep"])
        against = MASSLESS if (MASSLESS in truths and not ENGINES[name].cable_mass) else "reference"
        rows = []
        for d in divisions:
            start = time.perf_counter()
            if d == 1 and name != "reference":  # the scenario's own run
                states = read_run(folder, name).states
                counts = {k: engines[name].get(k, []) for k in ("slack_events", "slack_time_s")}
            else:
                engine = make_engine(
                    name, scenario.robot, scenario.gravity, {**settings, "timestep": step / d},
                    scenario.cables,
                )  # fmt: skip
                states, counts = held_winches(scenario, engine)
            run = EngineRun(name, t, states, np.zeros((t.size, 0)), 0, 0.0, {})
            diff = compare(run, truths[against], np.inf, np.inf, cmp.compare_until)
            rows.append(
                {
                    "division": d,
                    "timestep_s": step / d,
                    "max_position_error_m": diff["max_position_error_m"],
                    "max_orientation_error_rad": diff["max_orientation_error_rad"],
                    "slack_events": int(sum(counts["slack_events"])),
                    "slack_time_s": float(sum(counts["slack_time_s"])),
                    "wall_time_s": time.perf_counter() - start,
                }
            )
        h = np.array([r["timestep_s"] for r in rows])
        pos = np.array([r["max_position_error_m"] for r in rows])
        rot = np.array([r["max_orientation_error_rad"] for r in rows])
        out["engines"][name] = {
            "method": "RK4",
            "against": against,
            "compared_until_s": float(min(cmp.compare_until, t[-1])),
            "steps": rows,
            "order_position": observed_order(h, pos),
            "order_orientation": observed_order(h, rot),
            "pairwise_order_position": pairwise_orders(h, pos),
            "pairwise_order_orientation": pairwise_orders(h, rot),
        }
    return out
