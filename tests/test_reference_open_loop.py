"""Open-loop behaviour of the reference model: static balance, free vibration, energy,
implicit against explicit integration, the cable-mass effect, inverse-forward dynamics."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from cdrpm_ref import Model, Robot, simulate
from cdrpm_ref.elasticity.step import RK4_IMAGINARY_LIMIT, rk4_amplification, rk4_stability_limit
from cdrpm_ref.kernels.compiled_model import CompiledModel
from cdrpm_ref.rigid.analysis import measured_period
from cdrpm_ref.rigid.dynamics import make_state
from cdrpm_ref.rigid.stiffness import (
    geometric_stiffness,
    modes,
    vertical_equilibrium,
    vertical_period,
    vertical_stiffness,
)
from cdrpm_ref.rotation import orientation_error, rotvec_to_quat

TAU = np.full(8, 100.0)
REST = make_state(np.zeros(3), [1, 0, 0, 0], np.zeros(3), np.zeros(3))
#: RK4's stability limit on the negative real axis (dt |lambda|), for a purely damped mode
REAL_AXIS_LIMIT = 2.785
#: non-symmetric tensions that move all six degrees of freedom of the plain variant
SIX_DOF_TAU = np.array([100, 120, 90, 110, 105, 95, 115, 85.0])


def _at_rest(z: float) -> np.ndarray:
    return make_state([0.0, 0.0, z], [1, 0, 0, 0], np.zeros(3), np.zeros(3))


@pytest.mark.parametrize(("pairing", "duration"), [("crossed", 1.0), ("plain", 5.0)])
def test_static_balance(pairing: str, duration: float) -> None:
    """100 N in every cable, no gravity, at the centre: the wrench vanishes and the platform
    stays put. The crossed preset's equilibrium is unstable (roundoff grows e-fold in about
    0.12 s), so it is held to 1 s; the plain variant is stable and held to 5 s."""
    model = Model(Robot.kntu_cdrpm(pairing), gravity=np.zeros(3))
    acc = model.accelerations(REST, TAU)
    assert np.max(np.abs(model.inverse_dynamics(REST, np.zeros(6)) + 0)) == 0.0
    wrench = model.robot.structure_matrix(np.zeros(3), np.eye(3)) @ TAU
    assert np.max(np.abs(wrench)) < 1e-12  # N, N m: symmetric cancellation, roundoff 1e-14
    assert np.max(np.abs(acc)) < 1e-12
    t = np.linspace(0.0, duration, 101)
    traj = simulate(model, REST, t, TAU)
    assert np.max(np.abs(traj.y[:, :3])) < 1e-9
    assert max(orientation_error(q, REST[3:7]) for q in traj.y[:, 3:7]) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("pairing", ["crossed", "plain"])
def test_free_vibration_period(pairing: str) -> None:
    """Released from rest at the centre under gravity and 100 N per cable (rho = 0), z
    oscillates with no damping at the period of the energy quadrature (within 0.1 %); at
    small amplitude about z0 the period is 2 pi sqrt(M / k_zz) from the geometric stiffness
    (within 0.1 %). The other five degrees of freedom stay at rest to roundoff over these
    ~3 periods (the crossed preset's growth, e-fold per 0.12 s, reaches ~1e-7 rad)."""
    model = Model(Robot.kntu_cdrpm(pairing, cable_density=0.0))
    exact, z_turn = vertical_period(model, TAU)
    t = np.arange(0.0, 3.2 * exact, 1e-4)
    traj = simulate(model, REST, t, TAU)
    z, vz = traj.y[:, 2], traj.y[:, 9]
    assert measured_period(t, vz) == pytest.approx(exact, rel=1e-3)
    # no damping: every minimum reaches the turning point of the energy quadrature
    assert np.min(z) == pytest.approx(z_turn, abs=1e-6)
    assert np.max(z[t > exact / 2]) == pytest.approx(0.0, abs=1e-6)
    others = np.delete(traj.y[:, :3], 2, axis=1)
    assert np.max(np.abs(others)) < 1e-6

    z0 = vertical_equilibrium(model, TAU)
    linear = 2 * np.pi * np.sqrt(model.robot.mass / vertical_stiffness(model, z0, TAU))
    small = simulate(model, _at_rest(z0 + 1e-3), np.arange(0.0, 2.2 * linear, 1e-4), TAU)
    assert measured_period(small.t, small.y[:, 9]) == pytest.approx(linear, rel=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("pairing", ["crossed", "plain"])
def test_cable_mass_lengthens_the_period(pairing: str) -> None:
    """With rho = 0.007 kg/m the cables add effective mass: at small amplitude the period
    matches 2 pi / sqrt(lambda_z) of M^-1 K with the cables' mass matrix (within 0.1 %), and
    it is longer than the massless one (independent figures: ~0.8675 s against 0.8633 s for
    the crossed preset at full amplitude)."""
    model = Model(Robot.kntu_cdrpm(pairing))
    massless = Model(Robot.kntu_cdrpm(pairing, cable_density=0.0))
    z0 = vertical_equilibrium(model, TAU)
    ev = modes(model, np.array([0, 0, z0]), np.array([1.0, 0, 0, 0]), TAU)
    z_mode = int(np.argmax(np.abs(ev.eigenvectors[2])))
    predicted = 2 * np.pi / np.sqrt(ev.eigenvalues[z_mode])
    small = simulate(model, _at_rest(z0 + 1e-3), np.arange(0.0, 2.2 * predicted, 1e-4), TAU)
    assert measured_period(small.t, small.y[:, 9]) == pytest.approx(predicted, rel=1e-3)
    t = np.arange(0.0, 2.2, 1e-4)
    full = measured_period(t, simulate(model, REST, t, TAU).y[:, 9])
    exact, _ = vertical_period(massless, TAU)
    print(
        f"{pairing}: period rho=0.007 {full:.5f} s, rho=0 {exact:.5f} s, "
        f"+{100 * (full / exact - 1):.3f} %"
    )
    assert full > exact * 1.001


@pytest.mark.slow
def test_energy_is_conserved_without_cable_mass() -> None:
    """With rho = 0, constant non-symmetric tensions, gravity, the plain variant (bounded
    motion): E = 1/2 M v^2 + 1/2 w.I w - M g.x + sum tau L drifts < 1e-7 J over 10 s with
    DOP853 at rtol 1e-11 (E ~ 1e3 J, so ~1e-10 relative: the integrator's local error);
    IDA's drift at rtol 1e-8 is reported and bounded."""
    model = Model(Robot.kntu_cdrpm("plain", cable_density=0.0))
    # DOP853 on the compiled right-hand side (the same equations to roundoff, tests/
    # test_compiled_model.py); IDA on the model's own implicit residual
    compiled = CompiledModel(model.robot, model.gravity, model.cable_model)
    t = np.linspace(0.0, 10.0, 201)
    traj = simulate(compiled, REST, t, SIX_DOF_TAU, rtol=1e-11, atol=1e-13)
    energy = np.array([model.energy(y, SIX_DOF_TAU) for y in traj.y])
    drift = float(np.max(np.abs(energy - energy[0])))
    print(f"DOP853 rtol 1e-11: energy drift {drift:.2e} J over 10 s")
    assert drift < 1e-7
    # the motion is real: it has kinetic energy of the order of joules
    assert np.max(np.abs(traj.y[:, 7:10])) > 0.1
    # IDA (BDF, not symplectic) at rtol 1e-8: measured 2.0e-7 J; at rtol 1e-10, 1.3e-8 J
    ida = simulate(model, REST, t, SIX_DOF_TAU, method="IDA", rtol=1e-8, atol=1e-10)
    ida_drift = max(abs(model.energy(y, SIX_DOF_TAU) - energy[0]) for y in ida.y)
    print(f"IDA rtol 1e-8: energy drift {ida_drift:.2e} J over 10 s")
    assert ida_drift < 1e-6


@pytest.mark.slow
def test_ida_agrees_with_explicit() -> None:
    """IDA on the implicit residual (13) and DOP853 on the explicit mass-matrix form agree to
    1e-7 m and 1e-7 rad over 5 s with rho = 0.007, on the plain variant (all eigenvalues of
    M^-1 K positive) under tensions that move all six degrees of freedom. Also: a fixed-step
    RK4 at 1 kHz agrees to 1e-6 m, so Runge-Kutta does integrate this model once the
    accelerations are solved for (the paper says it cannot)."""
    model = Model(Robot.kntu_cdrpm("plain"))
    # the explicit methods on the compiled right-hand side (the same equations to roundoff,
    # tests/test_compiled_model.py): the implicit residual and the explicit form are then
    # two separate computations of the model
    compiled = CompiledModel(model.robot, model.gravity, model.cable_model)
    t = np.linspace(0.0, 5.0, 501)
    ida = simulate(model, REST, t, SIX_DOF_TAU, method="IDA", rtol=1e-10, atol=1e-12)
    dop = simulate(compiled, REST, t, SIX_DOF_TAU, method="DOP853", rtol=1e-11, atol=1e-13)
    rk4 = simulate(compiled, REST, t, SIX_DOF_TAU, method="RK4", dt=1e-3)
    for other, tol in ((ida, 1e-7), (rk4, 1e-6)):
        pos = float(np.max(np.abs(other.y[:, :3] - dop.y[:, :3])))
        ang = max(
            orientation_error(a, b) for a, b in zip(other.y[:, 3:7], dop.y[:, 3:7], strict=True)
        )
        print(f"{other.method}: {pos:.2e} m, {ang:.2e} rad, {other.stats['wall_time_s']:.2f} s")
        assert pos < tol
        assert ang < tol
    # every degree of freedom moves: more than 1 cm and 5 mrad
    assert np.all(np.ptp(dop.y[:, :3], axis=0) > 1e-2)
    rv = np.array([2 * q[1:] for q in dop.y[:, 3:7]])
    assert np.all(np.ptp(rv, axis=0) > 5e-3)


@pytest.mark.slow
def test_cable_mass_effect_and_continuity() -> None:
    """Cable density rho = 0.007 against rho = 0 on the six-DOF case: a real difference (mm
    over 2 s), and continuity as rho -> 0: the difference scales linearly with rho (first
    order in the added mass), so a tenth of rho gives a tenth of it within 2 %."""
    t = np.linspace(0.0, 2.0, 201)
    runs = {
        rho: simulate(Model(Robot.kntu_cdrpm("plain", cable_density=rho)), REST, t, SIX_DOF_TAU)
        for rho in (0.0, 7e-3, 7e-4, 7e-5)
    }
    diff = {rho: float(np.max(np.abs(runs[rho].y[:, :3] - runs[0.0].y[:, :3]))) for rho in runs}
    print("position difference from rho = 0 [m]:", diff)
    assert diff[7e-3] > 1e-4
    assert diff[7e-4] / diff[7e-3] == pytest.approx(0.1, rel=0.02)
    assert diff[7e-5] / diff[7e-4] == pytest.approx(0.1, rel=0.02)
    # the inextensible reading (cable paid out at A_i, axial speed dL/dt everywhere): it
    # doubles the axial effective mass (rho L instead of rho L / 2), so it changes the
    # motion by a fraction of the whole cable-mass effect
    inext = Model(Robot.kntu_cdrpm("plain", cable_density=7e-3), cable_model="inextensible")
    d_inext = float(
        np.max(np.abs(simulate(inext, REST, t, SIX_DOF_TAU).y[:, :3] - runs[7e-3].y[:, :3]))
    )
    print(f"inextensible against stretching at rho = 0.007: {d_inext:.2e} m")
    assert 1e-2 * diff[7e-3] < d_inext < diff[7e-3]


def _prescribed(t: float) -> tuple[np.ndarray, np.ndarray]:
    """A smooth 2 s trajectory: state (13,) and acceleration (6,) in A. Position a sum of
    sines (~0.5 m/s^2), rotation about a fixed axis n by phi(t), so omega = phi' n and
    alpha = phi'' n exactly."""
    w = 2 * np.pi * np.array([0.5, 0.7, 0.6])
    amp = 0.5 / w**2
    p = amp * np.sin(w * t)
    v = amp * w * np.cos(w * t)
    a = -amp * w**2 * np.sin(w * t)
    n = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)
    wf = 2 * np.pi * 0.8
    phi, dphi, ddphi = (
        0.05 * np.sin(wf * t),
        0.05 * wf * np.cos(wf * t),
        -0.05 * wf**2 * np.sin(wf * t),
    )
    y = make_state(p, rotvec_to_quat(phi * n), v, dphi * n)
    return y, np.concatenate([a, ddphi * n])


@pytest.mark.slow
def test_inverse_then_forward_dynamics() -> None:
    """The wrench inverse dynamics computes for a prescribed 2 s trajectory (cable inertia
    included, gravity and a disturbance), fed forward as a wrench with no cable tension,
    gives the trajectory back within 1e-6 m (DOP853 at rtol 1e-11: the error is integration
    error, growing at most quadratically since a pure wrench feed has no stiffness)."""
    model = Model(Robot.kntu_cdrpm("plain"))
    disturbance = np.array([1.0, -2.0, 0.5, 0.1, 0.0, -0.05])

    def feed(t: float, y: np.ndarray) -> np.ndarray:
        yd, ad = _prescribed(t)
        return model.inverse_dynamics(yd, ad, disturbance) + disturbance

    t = np.linspace(0.0, 2.0, 101)
    traj = simulate(model, _prescribed(0.0)[0], t, np.zeros(8), feed, rtol=1e-11, atol=1e-13)
    want = np.array([_prescribed(tk)[0] for tk in t])
    assert np.max(np.abs(traj.y[:, :3] - want[:, :3])) < 1e-6
    assert (
        max(orientation_error(a, b) for a, b in zip(traj.y[:, 3:7], want[:, 3:7], strict=True))
        < 1e-6
    )


def _rk4_imaginary_boundary() -> float:
    """Where RK4's amplification |R(i x)| first reaches 1 for x > 0, found numerically
    (brentq on |R(i x)| - 1 over a bracket that holds one crossing): dt omega for an undamped
    mode of angular frequency omega."""
    return float(
        brentq(lambda x: abs(rk4_amplification(1j * x)) - 1.0, 2.0, 3.0, xtol=1e-14, rtol=1e-14)
    )


def test_rk4_limit_on_the_imaginary_axis_is_2_sqrt_2() -> None:
    """An undamped oscillator's eigenvalues are +- i omega, so its RK4 limit is where
    |R(i x)| = 1: 2 sqrt 2 = 2.8284 (|R(i x)|^2 = 1 - x^6/72 + x^8/576), not the real-axis
    2.785. The boundary found from the amplification, the module's constant and
    ``rk4_stability_limit`` agree to 1e-3 (dimensionless dt omega; root-finding error 1e-14),
    and the real-axis value is 0.043 away from it, so the test tells the two apart."""
    boundary = _rk4_imaginary_boundary()
    assert abs(boundary - 2.0 * np.sqrt(2.0)) < 1e-3
    assert abs(RK4_IMAGINARY_LIMIT - boundary) < 1e-3
    assert abs(rk4_stability_limit([1j, -1j]) - boundary) < 1e-3  # omega = 1 rad/s
    # the real-axis limit, the value this bench used to quote, is not the oscillator's
    assert abs(rk4_stability_limit([-1.0]) - boundary) > 1e-3
    assert abs(REAL_AXIS_LIMIT - boundary) > 1e-3
    # and just inside the boundary RK4 damps, just outside it amplifies
    assert abs(rk4_amplification(1j * (boundary - 1e-3))) < 1.0
    assert abs(rk4_amplification(1j * (boundary + 1e-3))) > 1.0


def test_rk4_stability_limit_is_where_runge_kutta_fails() -> None:
    """Where the paper's 'Runge-Kutta cannot be used' holds: a fixed-step explicit method is
    bounded only while dt sqrt(lambda_max) <= 2 sqrt 2 (RK4's stability limit on the imaginary
    axis, where the undamped modes' eigenvalues +- i sqrt(lambda) lie). At 5000 N per cable
    the plain variant's stiffest mode predicts the limit; RK4 at 0.99 of it stays bounded over
    1 s, at 1.01 it blows up. The 1 % margin is below the 1.5 % between the imaginary-axis and
    the real-axis (2.785) limits: with 2.785 the step at 1.01 would be stable and this fails."""
    robot = Robot.kntu_cdrpm("plain", cable_density=0.0)
    model = Model(robot, gravity=np.zeros(3))
    tau = np.full(8, 5000.0)
    k = geometric_stiffness(robot, np.zeros(3), np.eye(3), tau)
    lam = np.max(np.linalg.eigvals(np.linalg.solve(model.mass_matrix(REST), k)).real)
    dt_limit = rk4_stability_limit([1j * np.sqrt(lam), -1j * np.sqrt(lam)])
    y0 = make_state(
        [1e-4, -1e-4, 1e-4], rotvec_to_quat([1e-4, 1e-4, -1e-4]), np.zeros(3), np.zeros(3)
    )
    amplitude = {}
    for factor in (0.99, 1.01):
        dt = factor * dt_limit
        steps = int(np.ceil(1.0 / dt))
        traj = simulate(model, y0, dt * np.arange(steps + 1), tau, method="RK4", dt=dt)
        # the stiffest mode is a rotation: watch the angular velocity [rad/s]
        amplitude[factor] = float(np.max(np.abs(traj.y[:, 10:13])))
    # bounded: the initial 1e-4 rad excites ~1e-4 * sqrt(lam) ~ 0.04 rad/s; unbounded: the
    # growth factor |R(i 2.857)| ~ 1.07 per step over ~140 steps (~1e4) swamps it
    assert amplitude[0.99] < 0.1
    assert amplitude[1.01] > 1e3 * amplitude[0.99]
