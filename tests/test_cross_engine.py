"""Open-loop trajectories on all three engines (agreement, energy), and the cable-mass effect.

Every engine runs at its validation-grade defaults unless a test says otherwise: the
reference and Pinocchio under DOP853 at rtol 1e-10 / atol 1e-12, MuJoCo under RK4 at
dt = 1e-4 s. All runs are at rho = 0 (MuJoCo's tendons and the Pinocchio platform carry no
cable mass) except the one that measures the cable-mass effect.

Tolerances, and what sets them (measured figures in the comments are from this machine):

* position 1e-8 m, orientation 1e-8 rad, velocity 1e-7 m/s (the validation grade).
  The largest term is DOP853's global error at rtol 1e-10 (~2e-10 m, ~1e-9 m/s on the free
  vibration); MuJoCo's RK4 at 1e-4 s is ~1e-13 m (fourth order: 4e-11 m at 1e-3 s, shown by
  :func:`test_convergence_order`). Pinocchio and the reference, both DOP853 on the same ODE,
  take nearly the same steps and agree far better than either's error.
* Unstable motion. Under constant equal tensions the crossed preset's equilibrium is unstable
  (smallest eig(M^-1 K) = -65 s^-2): roundoff in the rotation grows e-fold every ~0.12 s, from
  ~1e-16 to 4e-11 rad at 1.5 s, 3e-9 rad at 2 s and 1e-2 rad at 4 s. Runs on the crossed preset
  therefore stop at 1.5 s (1 s for the cases that tumble), where roundoff has not yet grown
  past the tolerance; :func:`test_roundoff_growth_sets_the_horizon` measures the rate. The
  stable plain pairing is run for 2 s.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import numpy as np
import pytest
from engine_helpers import GRAVITY, centre_state, trajectory_errors

from bench.engines import make_engine
from cdrpm_ref import Model, Robot
from cdrpm_ref.rigid.stiffness import vertical_equilibrium
from cdrpm_ref.rotation import Array, orientation_error, quat_to_rotvec

POSITION_TOL = 1e-8  # [m]
ORIENTATION_TOL = 1e-8  # [rad]
VELOCITY_TOL = 1e-7  # [m/s] and [rad/s]
SAMPLE_DT = 0.01  # [s] output grid
ENGINES = ("reference", "mujoco", "pinocchio")

#: Period [s] of the preset's vertical free vibration at rho = 0 (FIGURES.md, exact
#: quadrature) and, approximately, at rho = 0.007 kg/m.
PERIOD_RIGID = 0.863268
PERIOD_CABLE_MASS = 0.8675

_RNG_TENSIONS = tuple(100.0 + np.random.default_rng(1).uniform(-10.0, 10.0, 8))  # [N], seed 1


@dataclass(frozen=True)
class Case:
    """An open-loop case: robot pairing, start, constant inputs and compared horizon."""

    pairing: str
    duration: float  # [s]
    tensions: tuple[float, ...]  # [N]
    wrench: tuple[float, ...] = (0.0,) * 6  # [N; N m] at G in A
    start: str = "centre"  # "centre" (level, at rest, G at O) or "equilibrium" (z0)
    moves_all: bool = False  # every one of the six coordinates must move


CASES: dict[str, Case] = {
    # at rest at the vertical equilibrium z0 = -0.185 m under 100 N: nothing moves
    "static_balance": Case("crossed", 1.5, (100.0,) * 8, start="equilibrium"),
    # the paper's Fig. 4: released at the centre, a vertical oscillation of period 0.863 s
    "free_vibration": Case("crossed", 1.5, (100.0,) * 8),
    # 100 N +- 10 N (seeded): on the stable plain pairing all six coordinates oscillate
    "nonsymmetric_plain": Case("plain", 2.0, _RNG_TENSIONS, moves_all=True),
    # the same tensions on the crossed preset: the platform tips over about y within 1 s
    "nonsymmetric_crossed": Case("crossed", 1.0, _RNG_TENSIONS, moves_all=True),
    # 100 N and a constant disturbance wrench
    "disturbance_wrench": Case(
        "crossed", 1.0, (100.0,) * 8, wrench=(2.0, -3.0, 5.0, 0.3, -0.2, 0.4), moves_all=True
    ),
}


def case_robot(case: Case, rho: float = 0.0) -> Robot:
    return Robot.kntu_cdrpm(case.pairing, cable_density=rho)


def initial_state(case: Case) -> Array:
    if case.start == "equilibrium":
        model = Model(case_robot(case), GRAVITY)
        return centre_state(
            np.array([0.0, 0.0, vertical_equilibrium(model, np.array(case.tensions))])
        )
    return centre_state()


def grid(duration: float, sample_dt: float = SAMPLE_DT) -> Array:
    """Output times [s] after 0, every ``sample_dt`` [s] up to ``duration`` [s]."""
    return np.arange(1, int(round(duration / sample_dt)) + 1) * sample_dt


@functools.cache
def run(
    case_name: str,
    engine: str,
    settings: tuple[tuple[str, object], ...] = (),
    rho: float = 0.0,
    duration: float | None = None,
    sample_dt: float = SAMPLE_DT,
) -> tuple[Array, float]:
    """States (k, 13) on the case's grid and the wall time [s] of one engine's run (one
    ``advance`` call over the whole grid, inputs constant)."""
    case = CASES[case_name]
    eng = make_engine(engine, case_robot(case, rho), GRAVITY, dict(settings))
    eng.reset(0.0, initial_state(case))
    times = grid(case.duration if duration is None else duration, sample_dt)
    start = time.perf_counter()
    states = eng.advance(times, np.array(case.tensions), np.array(case.wrench))
    return states, time.perf_counter() - start


def _report(title: str, rows: dict[str, dict[str, float]]) -> None:
    print(f"\n{title}")
    for name, errs in rows.items():
        print(f"  {name:28s} " + "  ".join(f"{k} {v:.2e}" for k, v in errs.items()))


# ---------------------------------------------------------------- engines agree in open loop
@pytest.mark.parametrize("case_name", list(CASES))
def test_open_loop_engines_agree(case_name: str) -> None:
    case = CASES[case_name]
    runs = {name: run(case_name, name) for name in ENGINES}
    ref = runs["reference"][0]
    rows: dict[str, dict[str, float]] = {}
    for a, b in [("mujoco", "reference"), ("pinocchio", "reference"), ("mujoco", "pinocchio")]:
        rows[f"{a} vs {b}"] = trajectory_errors(runs[a][0], runs[b][0])
    _report(
        f"{case_name} ({case.pairing}, {case.duration} s; wall "
        + ", ".join(f"{n} {runs[n][1]:.2f} s" for n in ENGINES)
        + ")",
        rows,
    )
    for pair, errs in rows.items():
        assert errs["position_m"] < POSITION_TOL, (pair, errs)
        assert errs["orientation_rad"] < ORIENTATION_TOL, (pair, errs)
        assert errs["velocity_m_s"] < VELOCITY_TOL, (pair, errs)
        assert errs["omega_rad_s"] < VELOCITY_TOL, (pair, errs)
    if case.start == "equilibrium":
        y0 = initial_state(case)
        for name in ENGINES:
            # residual force at z0 ~1e-14 N, grown e^(1.5/0.12) by the instability: ~1e-10 m
            drift = np.abs(runs[name][0][:, 0:3] - y0[0:3]).max()
            assert drift < 1e-9, (name, drift)
    if case.moves_all:
        rotvec = np.array([quat_to_rotvec(q) for q in ref[:, 3:7]])
        ranges = np.concatenate([np.ptp(ref[:, 0:3], axis=0), np.ptp(rotvec, axis=0)])
        print(
            f"  ranges of x y z [m], rotation vector [rad]: {np.array2string(ranges, precision=4)}"
        )
        assert np.all(ranges > 1e-3), ranges  # every degree of freedom moves by > 1 mm or mrad


def test_reference_ida_agrees() -> None:
    """The reference's implicit form under IDA (rtol 1e-10) against MuJoCo: ~2e-9 m over the
    free vibration (IDA's variable-order BDF is less accurate than DOP853 at the same rtol)."""
    ida, wall = run("free_vibration", "reference", (("method", "IDA"),))
    errs = trajectory_errors(ida, run("free_vibration", "mujoco")[0])
    _report(f"free_vibration, reference IDA vs mujoco (IDA wall {wall:.2f} s)", {"IDA": errs})
    assert errs["position_m"] < POSITION_TOL
    assert errs["orientation_rad"] < ORIENTATION_TOL


@pytest.mark.slow
def test_convergence_order() -> None:
    """Fixed-step errors against a tight reference solution (DOP853, rtol 1e-13) on the
    tumbling crossed case over 1 s: RK4 converges at fourth order in every engine (observed
    order within 4 +- 0.3 between successive halvings); MuJoCo's semi-implicit Euler at first
    order. The errors stay well above roundoff (~1e-11 rad here) on these step sizes."""
    tight = (("rtol", 1e-13), ("atol", 1e-15))
    truth = run("nonsymmetric_crossed", "reference", tight, 0.0, None, 0.1)[0]
    studies = {
        "mujoco RK4": ("mujoco", "integrator", "RK4", (4e-3, 2e-3, 1e-3, 5e-4), 4.0),
        "pinocchio RK4": ("pinocchio", "method", "RK4", (4e-3, 2e-3, 1e-3), 4.0),
        "reference RK4": ("reference", "method", "RK4", (4e-3, 2e-3, 1e-3), 4.0),
        "mujoco Euler": ("mujoco", "integrator", "Euler", (1e-3, 5e-4, 2.5e-4), 1.0),
    }
    print("\nconvergence on nonsymmetric_crossed, 1 s, errors against DOP853 rtol 1e-13")
    for label, (engine, key, value, steps, order) in studies.items():
        errors = []
        for dt in steps:
            settings = ((key, value), ("timestep", dt))
            states = run("nonsymmetric_crossed", engine, settings, 0.0, None, 0.1)[0]
            errs = trajectory_errors(states, truth)
            errors.append(errs["position_m"])
            print(
                f"  {label:14s} dt {dt:.1e} s: position {errs['position_m']:.2e} m, "
                f"orientation {errs['orientation_rad']:.2e} rad"
            )
        observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
        print(f"  {label:14s} observed orders {np.array2string(observed, precision=2)}")
        assert np.all(np.abs(observed - order) < 0.3), (label, observed)
    default = trajectory_errors(run("nonsymmetric_crossed", "mujoco", (), 0.0, None, 0.1)[0], truth)
    print(f"  mujoco RK4 at the default 1e-4 s: position {default['position_m']:.1e} m")
    assert default["position_m"] < 1e-12  # 4e-11 m at 1e-3 s, / 10^4


def test_roundoff_growth_sets_the_horizon() -> None:
    """On the crossed free vibration the engines' orientation difference starts at roundoff
    and grows e-fold every ~0.12 s (the unstable mode, eig -65 s^-2 gives 1/sqrt(65) =
    0.124 s): measured between 1 s and 3 s; still < 1e-8 rad at the 1.5 s horizon used above,
    and not after about 2.5 s."""
    mj = run("free_vibration", "mujoco", (), 0.0, 3.0)[0]
    ref = run("free_vibration", "reference", (), 0.0, 3.0)[0]
    t = grid(3.0)
    diff = np.array([orientation_error(a, b) for a, b in zip(mj[:, 3:7], ref[:, 3:7], strict=True)])
    window = (t >= 1.0) & (t <= 3.0)
    rate = np.polyfit(t[window], np.log(diff[window]), 1)[0]  # [1/s]
    at = {s: float(diff[np.argmin(np.abs(t - s))]) for s in (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)}
    print(
        f"\nroundoff growth, crossed free vibration: e-fold every {1 / rate:.3f} s; "
        + ", ".join(f"{s} s: {v:.1e} rad" for s, v in at.items())
    )
    assert 0.09 < 1.0 / rate < 0.17
    assert at[1.5] < ORIENTATION_TOL < at[3.0]


# ------------------------------------------------------------------- energy and convergence
@pytest.mark.slow
def test_energy_drift_over_10_s() -> None:
    """Energy (kinetic + gravity + sum tau_i L_i, conserved at rho = 0 under constant
    tensions) over 10 s of six-degree-of-freedom motion on the stable plain pairing.

    Bound 1e-8 J: the energy is ~1.9e3 J (tension potential) and its roundoff ~1e-12 J; the
    validation-grade integrators drift ~1e-11 J. MuJoCo's Euler at 1e-3 s, for contrast,
    drifts ~2e-2 J, which shows the measure sees a drift when there is one.
    """
    case = CASES["nonsymmetric_plain"]
    model = Model(case_robot(case), GRAVITY)
    tau = np.array(case.tensions)
    e0 = model.energy(initial_state(case), tau)
    runs: dict[str, tuple[str, tuple[tuple[str, object], ...]]] = {n: (n, ()) for n in ENGINES}
    runs["mujoco Euler 1e-3 s"] = ("mujoco", (("integrator", "Euler"), ("timestep", 1e-3)))
    drifts = {}
    print(f"\nenergy drift over 10 s, nonsymmetric_plain (E0 = {e0:.3f} J)")
    for label, (engine, settings) in runs.items():
        states, wall = run("nonsymmetric_plain", engine, settings, 0.0, 10.0)
        energy = np.array([model.energy(y, tau) for y in states])
        drifts[label] = float(np.abs(energy - e0).max())
        print(f"  {label:22s} max |E - E0| {drifts[label]:.2e} J  (wall {wall:.2f} s)")
    for name in ENGINES:
        assert drifts[name] < 1e-8, (name, drifts[name])
    assert drifts["mujoco Euler 1e-3 s"] > 1e-4


# ------------------------------------------------------------------- cable mass, rho = 0.007
def test_cable_mass_effect_on_the_free_vibration() -> None:
    """The reference at rho = 0.007 kg/m against MuJoCo (massless tendons) on the free
    vibration: not an error but the cables' inertia, which lengthens the period from 0.8633 s
    to about 0.8675 s. To first order the vertical difference grows as
    A (2 pi / T0 - 2 pi / T1) t with A = |z0| = 0.185 m the amplitude: ~1.0e-2 m at 1.5 s."""
    case = CASES["free_vibration"]
    massless = run("free_vibration", "mujoco")[0]
    heavy, wall = run("free_vibration", "reference", (), 0.007)
    rigid_ref = run("free_vibration", "reference")[0]
    t = grid(case.duration)
    z0 = vertical_equilibrium(Model(case_robot(case), GRAVITY), np.array(case.tensions))
    diff = float(np.abs(heavy[:, 2] - massless[:, 2]).max())
    estimate = abs(z0) * 2.0 * np.pi * (1.0 / PERIOD_RIGID - 1.0 / PERIOD_CABLE_MASS) * t[-1]

    def period(states: Array) -> float:
        vz = states[:, 9]
        k = np.flatnonzero((vz[:-1] < 0.0) & (vz[1:] >= 0.0))  # upward crossings of v_z = 0
        crossings = t[k] - vz[k] * SAMPLE_DT / (vz[k + 1] - vz[k])
        return float(np.diff(crossings)[0])

    periods = {"rho 0 mujoco": period(massless), "rho 0.007 reference": period(heavy)}
    print(
        f"\ncable mass: max |dz| over {t[-1]} s = {diff:.3e} m (estimate {estimate:.3e} m); "
        f"periods {periods}; other coordinates differ by "
        f"{np.abs(heavy[:, [0, 1]] - massless[:, [0, 1]]).max():.1e} m; "
        f"rigid engines agree to {np.abs(rigid_ref[:, 2] - massless[:, 2]).max():.1e} m"
    )
    assert 0.7 * estimate < diff < 1.3 * estimate
    assert abs(periods["rho 0 mujoco"] - PERIOD_RIGID) < 1e-5  # linear interpolation of v_z
    assert abs(periods["rho 0.007 reference"] - PERIOD_CABLE_MASS) < 1e-3  # "about" 0.8675 s
