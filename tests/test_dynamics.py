"""The Newton-Euler model: explicit against implicit form, cable balances, inverse dynamics."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_robot, random_state

from cdrpm_ref import Model, Robot, simulate
from cdrpm_ref.rigid.dynamics import make_state


@pytest.mark.parametrize("cable_model", ["stretching", "inextensible"])
def test_explicit_solves_implicit(rng: np.random.Generator, cable_model: str) -> None:
    # The mass matrix assembled by hand and the residual (13) evaluated with the forces are
    # two codings of one equation: the accelerations of one zero the other to roundoff,
    # ~1e-13 of the force scale (hundreds of N).
    for _ in range(20):
        robot = random_robot(rng, cable_density=float(rng.uniform(0.0, 0.5)))
        model = Model(robot, cable_model=cable_model)  # type: ignore[arg-type]
        y = random_state(rng)
        tau = rng.uniform(0.0, 300.0, robot.n_cables)
        wrench = rng.normal(0.0, 10.0, 6)
        acc = model.accelerations(y, tau, wrench)
        res = model.platform_residual(y, acc, tau, wrench)
        assert np.max(np.abs(res)) < 1e-11 * max(1.0, float(np.max(tau)))
        mm = model.mass_matrix(y)
        assert np.allclose(mm, mm.T, rtol=0, atol=1e-14)
        assert np.min(np.linalg.eigvalsh(mm)) > 0


def test_inverse_dynamics_inverts_forward(rng: np.random.Generator) -> None:
    # the wrench inverse dynamics asks for, applied with zero tensions, gives the same
    # accelerations back, to roundoff (1e-9 m/s^2 on accelerations of ~10 m/s^2)
    for _ in range(10):
        robot = random_robot(rng)
        model = Model(robot)
        y = random_state(rng)
        acc = rng.normal(0.0, 2.0, 6)
        disturbance = rng.normal(0.0, 5.0, 6)
        wrench = model.inverse_dynamics(y, acc, disturbance)
        back = model.accelerations(y, np.zeros(robot.n_cables), wrench + disturbance)
        assert np.max(np.abs(back - acc)) < 1e-9


def test_gyroscopic_term_conserves_angular_momentum() -> None:
    """A free spin (rho = 0, no tension, no gravity) of a non-isotropic platform keeps its
    angular momentum I_A omega in A; dropping omega x I omega would break this at O(1)."""
    robot = Robot.kntu_cdrpm(cable_density=0.0, inertia=[0.02, 0.033, 0.05])
    model = Model(robot, gravity=np.zeros(3))
    y0 = make_state(np.zeros(3), [1, 0, 0, 0], np.zeros(3), [2.0, 0.3, -1.0])
    t = np.linspace(0.0, 2.0, 21)
    traj = simulate(model, y0, t, np.zeros(8), rtol=1e-12, atol=1e-14)
    h = np.array([model.inertia_world(y) @ y[10:13] for y in traj.y])
    # DOP853 at rtol 1e-12 over 2 s: drift ~1e-11 kg m^2/s on |H| ~ 0.07
    assert np.max(np.abs(h - h[0])) < 1e-9


@pytest.mark.parametrize("weight", [False, True], ids=["no weight", "weight"])
@pytest.mark.parametrize("cable_model", ["stretching", "inextensible"])
def test_cable_balances_against_finite_differences(cable_model: str, weight: bool) -> None:
    """Along a simulated trajectory, each cable's Euler equation about A_i, its axial Newton
    equation and its pivot reaction hold against central differences of its momentum and
    angular momentum computed from the velocity field; with ``cable_weight`` the weight
    rho L_i g at the bar's midpoint enters both balances (``docs/cable_dynamics.md``)."""
    robot = Robot.kntu_cdrpm("plain", cable_density=0.5, cable_weight=weight)  # heavy cables
    model = Model(robot, cable_model=cable_model)  # type: ignore[arg-type]
    g = model.gravity if weight else np.zeros(3)
    tau = np.array([100, 140, 80, 120, 110, 90, 130, 70.0])
    y0 = make_state([0.02, -0.03, 0.01], [1, 0.02, -0.01, 0.03], [0.3, -0.2, 0.4], [1, -2, 0.5])
    h = 1e-3
    t = np.arange(0.0, 0.5 + h / 2, h)
    traj = simulate(model, y0, t, tau, rtol=1e-13, atol=1e-15)
    momenta = [model.cable_momenta(y) for y in traj.y]
    for k in range(50, t.size - 2, 70):
        # fourth-order central differences: (-f(2h) + 8 f(h) - 8 f(-h) + f(-2h)) / 12 h
        dp, dh = (
            (-momenta[k + 2][j] + 8 * momenta[k + 1][j] - 8 * momenta[k - 1][j] + momenta[k - 2][j])
            / (12 * h)
            for j in (0, 1)
        )
        y = traj.y[k]
        acc = model.accelerations(y, tau)
        forces = model.cable_forces(y, acc, tau)
        cs = model.cable_state(y)
        # the weight rho L g at the midpoint (zero without cable_weight)
        w = (robot.cable_density * cs.length)[:, None] * g
        # Euler about A_i: dH/dt = s_i x (-F_Bi) + (s_i / 2) x rho L g
        euler = dh - np.cross(cs.s, -forces.on_platform) - np.cross(0.5 * cs.s, w)
        # Newton: dp/dt = -F_B - tau u + R + flux + rho L g, flux = rho Ldot v(lambda = 0)
        v0 = 0.0 if cable_model == "stretching" else 1.0
        flux = robot.cable_density * cs.rate[:, None] * (v0 * cs.rate[:, None] * cs.u)
        newton = dp - (-forces.on_platform - tau[:, None] * cs.u + forces.pivot_reaction + flux + w)
        # h = 1e-3 s, fourth order: truncation ~h^4 f^(5) / 30, measured up to 1.4e-7 of the
        # terms (~10 N); the second-order stencil gave 1.7e-3 at this h, falling as h^2 (a
        # model error would not fall); integration error at rtol 1e-13 is below 1e-10
        scale = max(float(np.max(np.abs(dh))), float(np.max(np.abs(dp))))
        assert np.max(np.abs(euler)) < 1e-6 * scale
        assert np.max(np.abs(newton)) < 1e-6 * scale
        # the pivot carries only a transverse reaction
        axial = np.einsum("ij,ij->i", forces.pivot_reaction, cs.u)
        assert np.max(np.abs(axial)) < 1e-10
        # and the inertial force is a real fraction of the motion: the test is not vacuous
        assert np.max(forces.radial_inertial) > 1e-2
        if weight:  # nor is the weight's part of the balance (rho L g ~ 10 N here)
            assert np.max(np.abs(np.cross(0.5 * cs.s, w))) > 1e-1 * scale
