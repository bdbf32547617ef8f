"""Integrators for the reference model: SUNDIALS IDA on the implicit form (13), scipy's DOP853
and a fixed-step RK4 on the explicit form.

Tensions [N] and the disturbance wrench ``[F_D; tau_D]`` [N; N m] (at G, in A) are either
constant arrays or callables ``f(t, y)`` of time [s] and state. Tensions are used as given: a
caller that needs the drives' limits applies :meth:`Robot.clip_tensions` and counts the clips.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.dynamics import STATE_SIZE, Model
from cdrpm_ref.rotation import Array

Input = Array | Callable[[float, Array], Array]
Method = Literal["DOP853", "RK4", "IDA"]


class IntegrationError(RuntimeError):
    """An integrator failed (step size underflow, convergence failure, non-finite state)."""


@dataclass
class Trajectory:
    """Samples of a simulation.

    Attributes:
        t: (N,) sample times [s].
        y: (N, 13) states, quaternions normalised; layout in :mod:`cdrpm_ref.rigid.dynamics`.
        method: integrator used.
        stats: integrator counters (``nfev``, ``wall_time_s``, ...).
    """

    t: Array
    y: Array
    method: str
    stats: dict[str, float] = field(default_factory=dict)


def _as_callable(value: Input | None, size: int) -> Callable[[float, Array], Array]:
    if value is None:
        zero = np.zeros(size)
        return lambda t, y: zero
    if callable(value):
        return value
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise CdrpmError(f"expected {size} values, got shape {arr.shape}")
    return lambda t, y: arr


def _normalise(y: Array) -> Array:
    y = np.array(y, dtype=float)
    y[..., 3:7] /= np.linalg.norm(y[..., 3:7], axis=-1, keepdims=True)
    return y


def simulate(
    model: Model,
    y0: Array,
    t_eval: Array,
    tensions: Input,
    wrench: Input | None = None,
    method: Method = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    dt: float = 1e-3,
    max_step: float = np.inf,
) -> Trajectory:
    """Integrate the reference model from ``y0`` at ``t_eval[0]`` and sample at ``t_eval``.

    Args:
        model: the reference model.
        y0: (13,) initial state.
        t_eval: (N,) increasing sample times [s].
        tensions: (n,) constant tensions [N] or ``f(t, y) -> (n,)``.
        wrench: (6,) disturbance wrench [N; N m] or ``f(t, y) -> (6,)``; zero if None.
        method: ``"DOP853"`` (explicit, adaptive), ``"RK4"`` (explicit, fixed ``dt``) or
            ``"IDA"`` (implicit form (13), variable-order BDF).
        rtol: relative tolerance (DOP853, IDA).
        atol: absolute tolerance (DOP853, IDA), same units as the state.
        dt: RK4 step [s]; every sample interval must be a whole number of steps.
        max_step: largest step for the adaptive methods [s].

    Returns:
        The sampled trajectory.

    Raises:
        IntegrationError: the integrator failed or the state became non-finite.
    """
    t_eval = np.asarray(t_eval, dtype=float)
    if t_eval.ndim != 1 or t_eval.size < 2 or np.any(np.diff(t_eval) <= 0):
        raise CdrpmError("t_eval: expected at least 2 strictly increasing times")
    tau_f = _as_callable(tensions, model.robot.n_cables)
    wr_f = _as_callable(wrench, 6)
    y0 = _normalise(np.asarray(y0, dtype=float))
    if y0.shape != (STATE_SIZE,):
        raise CdrpmError(f"y0: shape {y0.shape}, expected ({STATE_SIZE},)")
    start = time.perf_counter()
    if method == "DOP853":
        traj = _dop853(model, y0, t_eval, tau_f, wr_f, rtol, atol, max_step)
    elif method == "RK4":
        traj = _rk4(model, y0, t_eval, tau_f, wr_f, dt)
    elif method == "IDA":
        traj = _ida(model, y0, t_eval, tau_f, wr_f, rtol, atol, max_step)
    else:
        raise CdrpmError(f"method: {method!r}, expected DOP853, RK4 or IDA")
    traj.stats["wall_time_s"] = time.perf_counter() - start
    if not np.all(np.isfinite(traj.y)):
        raise IntegrationError(f"{method}: the state became non-finite")
    return traj


def _dop853(
    model: Model,
    y0: Array,
    t_eval: Array,
    tau_f: Callable[[float, Array], Array],
    wr_f: Callable[[float, Array], Array],
    rtol: float,
    atol: float,
    max_step: float,
) -> Trajectory:
    from scipy.integrate import solve_ivp

    def rhs(t: float, y: Array) -> Array:
        return model.derivative(y, tau_f(t, y), wr_f(t, y))

    sol = solve_ivp(
        rhs,
        (t_eval[0], t_eval[-1]),
        y0,
        method="DOP853",
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
        max_step=max_step,
    )
    if not sol.success:
        raise IntegrationError(f"DOP853: {sol.message}")
    return Trajectory(t_eval.copy(), _normalise(sol.y.T), "DOP853", {"nfev": float(sol.nfev)})


def rk4_step(model: Model, t: float, y: Array, h: float, tensions: Array, wrench: Array) -> Array:
    """One classical RK4 step of length ``h`` [s] under constant inputs (zero-order hold)."""
    k1 = model.derivative(y, tensions, wrench)
    k2 = model.derivative(y + 0.5 * h * k1, tensions, wrench)
    k3 = model.derivative(y + 0.5 * h * k2, tensions, wrench)
    k4 = model.derivative(y + h * k3, tensions, wrench)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _rk4(
    model: Model,
    y0: Array,
    t_eval: Array,
    tau_f: Callable[[float, Array], Array],
    wr_f: Callable[[float, Array], Array],
    dt: float,
) -> Trajectory:
    """Fixed-step RK4; the inputs are sampled at the start of each step and held."""
    steps_per = np.diff(t_eval) / dt
    counts = np.rint(steps_per).astype(int)
    if np.any(np.abs(steps_per - counts) > 1e-9 * np.maximum(1.0, steps_per)) or np.any(counts < 1):
        raise CdrpmError(f"dt: {dt} s does not divide every sample interval")
    out = np.empty((t_eval.size, STATE_SIZE))
    out[0] = y = y0
    t = t_eval[0]
    nfev = 0
    for k, count in enumerate(counts):
        h = (t_eval[k + 1] - t_eval[k]) / count
        for _ in range(count):
            y = rk4_step(model, t, y, h, tau_f(t, y), wr_f(t, y))
            y[3:7] /= np.linalg.norm(y[3:7])
            t += h
            nfev += 4
        t = t_eval[k + 1]
        out[k + 1] = y
    return Trajectory(t_eval.copy(), out, "RK4", {"nfev": float(nfev), "dt": dt})


def _ida(
    model: Model,
    y0: Array,
    t_eval: Array,
    tau_f: Callable[[float, Array], Array],
    wr_f: Callable[[float, Array], Array],
    rtol: float,
    atol: float,
    max_step: float,
) -> Trajectory:
    """SUNDIALS IDA on the implicit residual (13); y'(0) made consistent from the explicit
    form so that no initial-condition correction is needed."""
    from sksundae.ida import IDA

    def resfn(t: float, y: Array, yp: Array, res: Array) -> None:
        res[:] = model.residual(y, yp, tau_f(t, y), wr_f(t, y))

    yp0 = model.derivative(y0, tau_f(t_eval[0], y0), wr_f(t_eval[0], y0))
    options: dict[str, object] = dict(rtol=rtol, atol=atol, max_num_steps=100_000)
    if np.isfinite(max_step):
        options["max_step"] = max_step
    solver = IDA(resfn, **options)
    sol = solver.solve(t_eval, y0, yp0)
    if not sol.success or sol.y.shape[0] != t_eval.size:
        raise IntegrationError(f"IDA: {sol.message}")
    return Trajectory(
        t_eval.copy(),
        _normalise(sol.y),
        "IDA",
        {"nfev": float(sol.nfev), "njev": float(sol.njev)},
    )
