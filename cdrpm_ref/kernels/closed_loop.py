"""The compiled closed-loop kernel of :func:`cdrpm_ref.kernels.batch.run_batch`, vectorised across
samples.

The equations are those of :class:`cdrpm_ref.rigid.dynamics.Model` and the PD law of
:mod:`cdrpm_ref.kernels.batch`. They run on blocks of :data:`LANES` samples in structure-of-arrays
layout, the lanes innermost, so that the compiler turns the arithmetic of a block into packed
vector instructions:

* :mod:`cdrpm_ref.kernels.lanes`: the layout, the plant's block right-hand side and RK4 step,
  and the measured lengths and rates with the PD law and its clip;
* :mod:`cdrpm_ref.kernels.control`: the controller's side (desired lengths and rates, inverse
  dynamics and Pott's closed form), for samples with their own control geometries or for the
  control instants of a shared one (its tables, once per run);
* this module: the closed loops, one block per ``prange`` iteration (numba's threading layer,
  ``NUMBA_NUM_THREADS`` threads), and the entry points.

A sample count that does not fill the last block is padded with copies of the last sample,
computed and dropped. Floating-point options are those of the per-sample kernels of
:mod:`cdrpm_ref.kernels.sample`: FMA contraction only, no other fast-math; the results equal
the scalar kernel's bit for bit (``tests/test_batch.py`` holds them). Functions are cached on
disk: the first call in a fresh environment compiles them (:func:`warm_up` does it and returns
the time); later processes load them.

The single-sample integrator is :func:`rk4_run_numba` (from :mod:`cdrpm_ref.kernels.sample`):
``steps`` RK4 steps of one state under held tensions, returning the final state.
"""

from __future__ import annotations

import time

import numpy as np
from numba import prange

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.kernels.control import _control_block, _tables
from cdrpm_ref.kernels.data import (
    BatchClosedLoop,
    BatchGeometry,
    BatchResult,
    kernel_array,
)
from cdrpm_ref.kernels.lanes import (
    _ROWS,
    LANES,
    L,
    _derivative_block,
    _measure_pd_block,
    _rk4_block,
)
from cdrpm_ref.kernels.sample import (
    _jit,
    _jit_parallel,
    derivative,
    rk4_run_numba,
    rk4_step_numba,
)
from cdrpm_ref.rigid.dynamics import KAPPA, STATE_SIZE, Model
from cdrpm_ref.rotation import Array

__all__ = [
    "LANES",
    "block_derivatives",
    "derivative",
    "law_table",
    "rk4_run_numba",
    "rk4_step_numba",
    "run_batch_numba",
    "warm_up",
]


# ======================================================================= the loops
@_jit_parallel
def _loops(
    fa_f: Array,
    pa_f: Array,
    fa_m: Array,
    pa_m: Array,
    fa_c: Array,
    pa_c: Array,
    mass: float,
    inertia: Array,
    rho: float,
    kappa: float,
    rho_c: float,
    gravity: Array,
    tmin: float,
    tmax: float,
    kp: float,
    kd: float,
    h: float,
    substeps: int,
    feedforward: int,
    pretension: float,
    shared: bool,
    len_tab: Array,
    rate_tab: Array,
    ff_tab: Array,
    infeas_tab: Array,
    ys: Array,
    ad: Array,
    y0: Array,
    wrench: Array,
    sample_every: int,
    states: Array,
    tensions: Array,
    clips: Array,
    infeasible: Array,
) -> None:
    """S closed loops in blocks of LANES samples, one block per ``prange`` iteration.

    Block arrays are (blocks, n, 3, LANES) anchors and (blocks, 13 LANES) initial states; with
    a shared control geometry the controller's side comes from the (K + 1, n) tables of
    :func:`_tables`, otherwise each block computes it at every update. Outputs are (S, N, 13),
    (S, N, n), (S,), (S,); see :func:`cdrpm_ref.kernels.batch.run_batch` for the rest.
    """
    S = states.shape[0]
    n = fa_f.shape[1]
    K = ys.shape[0] - 1
    for b in prange(fa_f.shape[0]):
        sc = np.zeros(_ROWS * L)
        work = np.zeros((3, STATE_SIZE * L))
        jac = np.zeros(6 * n * L)
        y = y0[b].copy()
        yd = np.empty(STATE_SIZE * L)
        add = np.empty(6 * L)
        length_d = np.empty(n * L)
        rate_d = np.empty(n * L)
        tau_ff = np.empty(n * L)
        tau = np.empty(n * L)
        n_clips = np.zeros(L, dtype=np.int64)
        n_infeasible = np.zeros(L, dtype=np.int64)
        flag = np.zeros(L, dtype=np.int64)
        lanes = min(L, S - b * L)
        for k in range(K + 1):
            if shared:
                for i in range(n):
                    for ln in range(L):
                        length_d[i * L + ln] = len_tab[k, i]
                        rate_d[i * L + ln] = rate_tab[k, i]
                        tau_ff[i * L + ln] = ff_tab[k, i]
                for ln in range(L):
                    n_infeasible[ln] += infeas_tab[k]
            else:
                for r in range(STATE_SIZE):
                    for ln in range(L):
                        yd[r * L + ln] = ys[k, r]
                for r in range(6):
                    for ln in range(L):
                        add[r * L + ln] = ad[k, r]
                _control_block(
                    fa_c[b], pa_c[b], mass, inertia, rho_c, kappa, gravity, feedforward,
                    pretension, tmin, tmax, yd, add, length_d, rate_d, tau_ff, flag, jac, sc,
                )  # fmt: skip
                for ln in range(L):
                    n_infeasible[ln] += flag[ln]
            _measure_pd_block(
                fa_m[b], pa_m[b], y, length_d, rate_d, tau_ff, kp, kd, tmin, tmax, tau,
                n_clips, sc,
            )  # fmt: skip
            if k % sample_every == 0:
                j = k // sample_every
                for ln in range(lanes):
                    for r in range(STATE_SIZE):
                        states[b * L + ln, j, r] = y[r * L + ln]
                    for i in range(n):
                        tensions[b * L + ln, j, i] = tau[i * L + ln]
            if k == K:
                break
            for _ in range(substeps):
                _rk4_block(
                    fa_f[b], pa_f[b], mass, inertia, rho, kappa, gravity, y, h, tau,
                    wrench, work, sc,
                )  # fmt: skip
        for ln in range(lanes):
            clips[b * L + ln] = n_clips[ln]
            infeasible[b * L + ln] = n_infeasible[ln]


@_jit
def _derivatives(
    fa: Array,
    pa: Array,
    mass: float,
    inertia: Array,
    rho: float,
    kappa: float,
    gravity: Array,
    y: Array,
    h: float,
    tensions: Array,
    wrench: Array,
    out: Array,
) -> None:
    """:func:`_derivative_block` (h = 0) or one :func:`_rk4_block` step (h > 0) of every
    block: (blocks, n, 3, LANES) anchors, (blocks, 13 LANES) states, (blocks, n LANES)
    tensions, into (blocks, 13 LANES) ``out``."""
    sc = np.zeros(_ROWS * L)
    work = np.zeros((3, STATE_SIZE * L))
    for b in range(fa.shape[0]):
        if h > 0.0:
            out[b] = y[b]
            _rk4_block(
                fa[b], pa[b], mass, inertia, rho, kappa, gravity, out[b], h, tensions[b],
                wrench, work, sc,
            )  # fmt: skip
        else:
            _derivative_block(
                fa[b], pa[b], mass, inertia, rho, kappa, gravity, y[b], tensions[b], wrench,
                out[b], sc,
            )  # fmt: skip


# ============================================================================== API
def _blocks(a: Array) -> Array:
    """(S, ...) per-sample data as (blocks, ..., LANES), the last block padded with copies of
    the last sample."""
    S = a.shape[0]
    nb = -(-S // L)
    pad = np.concatenate([a, np.repeat(a[-1:], nb * L - S, axis=0)], axis=0)
    out = pad.reshape(nb, L, *a.shape[1:])
    return np.ascontiguousarray(np.moveaxis(out, 1, -1))


def _lanes(blocks: Array, S: int, width: int) -> Array:
    """(blocks, width LANES) flat block rows back to (S, width) per-sample rows."""
    per_sample = blocks.reshape(blocks.shape[0], width, L).transpose(0, 2, 1)
    return np.ascontiguousarray(per_sample.reshape(-1, width)[:S])


def block_derivatives(
    loop: BatchClosedLoop, y: Array, tensions: Array, wrench: Array, h: float = 0.0
) -> Array:
    """The block kernel's plant on S states at once, for tests and checks.

    Args:
        loop: the loops; the plant is its force geometry, mass, inertia, density and model.
        y: (S, 13) states, frame A.
        tensions: (S, n) tensions [N].
        wrench: (6,) disturbance ``[F; torque]`` at G in A [N; N m].
        h: 0 for the right-hand sides ``dy/dt``, or a step [s] for one RK4 step each
            (quaternions renormalised).

    Returns:
        (S, 13) ``dy/dt`` (as ``Model.derivative``) or the states after the step.
    """
    S = loop.n_samples
    yb = _blocks(kernel_array(y)).reshape(-1, STATE_SIZE * L)
    tb = _blocks(kernel_array(tensions)).reshape(yb.shape[0], -1)
    out = np.empty_like(yb)
    geo = loop.force_geometry
    _derivatives(
        _blocks(geo.frame_anchors),
        _blocks(geo.platform_anchors),
        float(loop.mass),
        loop.inertia,
        float(loop.cable_density),
        float(loop.kappa),
        loop.gravity,
        yb,
        float(h),
        tb,
        kernel_array(wrench),
        out,
    )
    return _lanes(out, S, STATE_SIZE)


def run_batch_numba(
    loop: BatchClosedLoop,
    desired_states: Array,
    desired_accels: Array,
    y0: Array,
    wrench: Array,
    sample_every: int,
) -> BatchResult:
    """:func:`cdrpm_ref.kernels.batch.run_batch` on the block kernel; inputs already checked there
    ((K + 1, 13), (K + 1, 6), (S, 13) normalised, (6,), sample_every >= 1)."""
    S, n = loop.n_samples, loop.n_cables
    K = desired_states.shape[0] - 1
    N = K // sample_every + 1
    states = np.empty((S, N, STATE_SIZE))
    tensions = np.empty((S, N, n))
    clips = np.zeros(S, dtype=np.int64)
    infeasible = np.zeros(S, dtype=np.int64)
    ff = 1 if loop.feedforward == "inverse_dynamics" else 0
    fc, pc = loop.control_geometry.frame_anchors, loop.control_geometry.platform_anchors
    shared = loop.control_geometry.is_shared()
    rows = K + 1 if shared else 1
    len_tab = np.empty((rows, n))
    rate_tab = np.empty((rows, n))
    ff_tab = np.empty((rows, n))
    infeas_tab = np.zeros(rows, dtype=np.int64)
    if shared:
        _tables(
            _blocks(fc[:1])[0],
            _blocks(pc[:1])[0],
            float(loop.mass),
            loop.inertia,
            float(loop.controller_cable_density),
            float(loop.kappa),
            loop.gravity,
            ff,
            float(loop.pretension),
            float(loop.tension_min),
            float(loop.tension_max),
            desired_states,
            desired_accels,
            len_tab,
            rate_tab,
            ff_tab,
            infeas_tab,
        )
    y_blocks = _blocks(kernel_array(y0)).reshape(-1, STATE_SIZE * L)
    _loops(
        _blocks(loop.force_geometry.frame_anchors),
        _blocks(loop.force_geometry.platform_anchors),
        _blocks(loop.measure_geometry.frame_anchors),
        _blocks(loop.measure_geometry.platform_anchors),
        _blocks(fc),
        _blocks(pc),
        float(loop.mass),
        loop.inertia,
        float(loop.cable_density),
        float(loop.kappa),
        float(loop.controller_cable_density),
        loop.gravity,
        float(loop.tension_min),
        float(loop.tension_max),
        float(loop.kp),
        float(loop.kd),
        loop.control_period / loop.substeps,
        int(loop.substeps),
        ff,
        float(loop.pretension),
        shared,
        len_tab,
        rate_tab,
        ff_tab,
        infeas_tab,
        desired_states,
        desired_accels,
        y_blocks,
        kernel_array(wrench),
        int(sample_every),
        states,
        tensions,
        clips,
        infeasible,
    )
    return BatchResult(states, tensions, clips, infeasible)


def law_table(
    model: Model,
    feedforward: str,
    pretension: float,
    desired_states: Array,
    desired_accels: Array,
) -> tuple[Array, Array, Array, Array]:
    """The PD law's time-only terms on a control grid, compiled: the closed form of
    :func:`cdrpm_ref.rigid.force_distribution.distribute` (``method="closed_form"``) on the
    controller's model, as :func:`_tables` computes them for a shared control geometry.

    Args:
        model: the controller's model: its robot's anchors (A, B [m]), mass [kg], inertia
            about G in B [kg m^2], one tension_min and one tension_max [N], rho [kg/m] (no
            cable weight), its gravity in A [m/s^2] and cable model.
        feedforward: ``"inverse_dynamics"`` or ``"none"`` (then ``pretension`` everywhere).
        pretension: the tension the closed form stays nearest to [N].
        desired_states: (K + 1, 13) desired states (reference layout).
        desired_accels: (K + 1, 6) desired ``[a_G; alpha]`` in A [m/s^2; rad/s^2].

    Returns:
        (K + 1, n) desired lengths [m], (K + 1, n) their rates [m/s], (K + 1, n) feedforward
        tensions clipped to the limits [N], and (K + 1,) booleans: the feedforward wrench was
        feasible.

    Raises:
        CdrpmError: per-cable tension limits, or cable weight (which the kernel has not).
    """
    robot = model.robot
    robot.refuse_pulleys("the compiled law table")
    if robot.cable_weight:
        raise CdrpmError("robot.cable_weight: true, but the compiled law table has no cable weight")
    tmin, tmax = robot.scalar_limits("robot.tension_min")
    ys = kernel_array(desired_states)
    ad = kernel_array(desired_accels)
    rows, n = ys.shape[0], robot.n_cables
    lengths, rates, tau_ff = (np.empty((rows, n)) for _ in range(3))
    infeasible = np.zeros(rows, dtype=np.int64)
    _tables(
        _blocks(np.asarray(robot.frame_anchors, dtype=float)[None])[0],
        _blocks(np.asarray(robot.platform_anchors, dtype=float)[None])[0],
        float(robot.mass),
        np.array(robot.inertia, dtype=float),
        float(robot.cable_density),
        float(model.kappa),
        np.array(model.gravity, dtype=float),
        1 if feedforward == "inverse_dynamics" else 0,
        float(pretension),
        tmin,
        tmax,
        ys,
        ad,
        lengths,
        rates,
        tau_ff,
        infeasible,
    )
    return lengths, rates, tau_ff, infeasible == 0


def warm_up(scalar: bool = True) -> float:
    """Compile (or load from the cache) every kernel on a tiny problem; returns the wall time
    [s] it took (the compile time in a fresh environment, the cache load time after).

    Args:
        scalar: also the single-sample RK4 kernels (the reference engine's); False for the
            batch kernels alone, when another process compiles the engine's at the same time.
    """
    from cdrpm_ref.rigid.robot import Robot

    start = time.perf_counter()
    robot = Robot.kntu_cdrpm()
    geo = BatchGeometry.tile(robot.frame_anchors, robot.platform_anchors, 2)
    other = BatchGeometry(geo.frame_anchors + np.array([1e-3, 0.0, 0.0]), geo.platform_anchors)
    ys = np.tile(np.r_[0.0, 0.0, 0.0, 1.0, np.zeros(9)], (3, 1))
    ad = np.zeros((3, 6))
    g = np.array([0.0, 0.0, -9.81])
    for control in (geo, other):
        loop = BatchClosedLoop(
            robot.mass,
            robot.inertia,
            robot.cable_density,
            g,
            "stretching",
            *robot.scalar_limits(),
            geo,
            geo,
            control,
            robot.cable_density,
            3.5e4,
            300.0,
            1e-3,
            1,
            "inverse_dynamics",
            100.0,
        )
        run_batch_numba(loop, ys, ad, np.tile(ys[0], (2, 1)), np.zeros(6), 1)
    if not scalar:
        return time.perf_counter() - start
    tau = np.full(robot.n_cables, 100.0)
    fa, pa = kernel_array(robot.frame_anchors), kernel_array(robot.platform_anchors)
    inertia = kernel_array(robot.inertia)
    args = (fa, pa, robot.mass, inertia, robot.cable_density, KAPPA["stretching"], g)
    rk4_run_numba(*args, ys[0], 1e-3, tau, np.zeros(6), 2, 0.0)
    return time.perf_counter() - start
