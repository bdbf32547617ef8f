"""Quasi-static catenary cables in the time integration (the reference engine's
``cable_model = "catenary"``)."""

from __future__ import annotations

import numpy as np
import pytest

from bench.engines import make_engine
from bench.engines.reference import ReferenceEngine
from cdrpm_ref import CdrpmError, Model, Robot
from cdrpm_ref.elasticity.law import ElasticCables
from cdrpm_ref.rigid.dynamics import make_state
from cdrpm_ref.sag.quasi_static import QuasiStaticCatenary

GRAVITY = np.array([0.0, 0.0, -9.81])
TAU = np.array([100, 140, 80, 120, 110, 90, 130, 70.0])
Y = make_state([0.02, -0.03, 0.01], [1, 0.02, -0.01, 0.03], [0.1, -0.2, 0.1], [0.3, -0.2, 0.5])


def test_weightless_catenaries_are_the_massless_straight_cables() -> None:
    # rho = 1e-12 kg/m: the catenary's force at B is the tension along the chord to ~1e-12
    # relative (end_forces reaches the straight cable to 1e-9 as the weight vanishes)
    robot = Robot.kntu_cdrpm(cable_density=1e-12)
    model = QuasiStaticCatenary(robot, GRAVITY, stiffness=1e5)
    bare = Model(robot.replace(cable_density=0.0), GRAVITY)
    got, want = model.accelerations(Y, TAU), bare.accelerations(Y, TAU)
    assert np.allclose(got, want, rtol=0, atol=1e-9 * np.max(np.abs(want)))


def test_catenaries_carry_about_the_straight_bars_weight() -> None:
    """At the preset's density the catenaries' extra wrench is the straight bars' weight
    W_i = (rho L / 2)(g + (g . u) u) to within the sag's shape terms, O(w L / tau) ~ 1e-3."""
    robot = Robot.kntu_cdrpm()
    model = QuasiStaticCatenary(robot, GRAVITY, stiffness=1e5)
    heavy = Model(robot.replace(cable_weight=True), GRAVITY)
    cs = heavy.cable_state(Y)
    weight = heavy._cable_weight(cs)
    want = np.concatenate([weight.sum(axis=0), np.cross(cs.E, weight).sum(axis=0)])
    got = model.correction(Y, TAU)
    assert np.linalg.norm(got - want) < 1e-2 * np.linalg.norm(want)
    assert np.linalg.norm(want) > 0.5  # 0.79 N on the preset: not vacuous


def test_explicit_solves_implicit_with_catenaries() -> None:
    # the residual (13) at the explicit accelerations: roundoff of ~100 N forces
    model = QuasiStaticCatenary(Robot.kntu_cdrpm(cable_density=0.05), GRAVITY, stiffness=1e5)
    acc = model.accelerations(Y, TAU)
    assert np.max(np.abs(model.platform_residual(Y, acc, TAU))) < 1e-10


def test_the_engine_needs_elastic_cables_and_its_integrators_agree() -> None:
    robot = Robot.kntu_cdrpm()
    with pytest.raises(CdrpmError, match="cable_model"):
        make_engine("reference", robot, GRAVITY, {"cable_model": "catenary"})
    t = np.array([0.01, 0.02])
    finals = {}
    for method in ("RK4", "DOP853"):
        engine = ReferenceEngine(
            robot, GRAVITY, {"cable_model": "catenary", "method": method, "timestep": 1e-3},
            cables=ElasticCables(1e5),
        )  # fmt: skip
        engine.reset(0.0, Y)
        finals[method] = engine.advance(t, TAU, np.zeros(6))[-1]
    # RK4 at 1 ms over 20 ms of smooth motion: global error ~h^4 |y^(5)| T ~ 1e-12 m
    assert np.max(np.abs(finals["RK4"][:3] - finals["DOP853"][:3])) < 1e-9
