"""Compiled fixed-step RK4 of the reference model on elastic cables, the law at every stage.

The same equations as :func:`cdrpm_ref.elasticity.step.rk4_staged` with
:class:`cdrpm_ref.elasticity.law.ElasticTensions` (the law of :mod:`cdrpm_ref.elasticity.law`
evaluated at each of RK4's four stages, so the method keeps its order and stability region),
compiled with the plant's right-hand side :func:`cdrpm_ref.kernels.closed_loop.derivative`
(cable inertia included). States are in the reference layout of :mod:`cdrpm_ref.rigid.dynamics`,
frame A, SI units.

The winch lengths move linearly over one call: ``l(t0 + s) = l_start + l_rate s`` [m] for
``s`` [s] from the call's start. The law is counted at the end of every step, as every engine
counts it (:class:`cdrpm_ref.elasticity.law.LawCounts`, :func:`count_instant`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cdrpm_ref.kernels.closed_loop import derivative
from cdrpm_ref.kernels.sample import quat_rows
from cdrpm_ref.rotation import Array

_jit = njit(cache=True, fastmath={"contract"}, error_model="numpy", boundscheck=False)


#: What :func:`law_tension` found: the cable taut in its linear range, slack, or clipped.
TAUT, SLACK_CODE, CLIPPED_CODE = 0, 1, 2


@njit(cache=True, fastmath={"contract"}, error_model="numpy", boundscheck=False, inline="always")
def law_tension(
    i: int,
    length: float,
    rate: float,
    l0: Array,
    l0_rate: Array,
    ea: Array,
    c: Array,
    tension_max: Array,
    tau: Array,
) -> int:
    """The law of :func:`cdrpm_ref.elasticity.law.cable_law` for cable i at distance ``length`` [m]
    and rate ``rate`` [m/s]: writes ``tau[i]`` [N] and returns :data:`TAUT`,
    :data:`SLACK_CODE` or :data:`CLIPPED_CODE`. The one compiled form of the law, for every
    engine that carries it from its own kinematics."""
    if length <= l0[i]:
        tau[i] = 0.0
        return SLACK_CODE
    raw = ea[i] / l0[i] * (length - l0[i]) + c[i] * (rate - l0_rate[i])
    if raw < 0.0:
        tau[i] = 0.0
        return CLIPPED_CODE
    if raw > tension_max[i]:
        tau[i] = tension_max[i]
        return CLIPPED_CODE
    tau[i] = raw
    return TAUT


@_jit
def cable_kinematics(fa: Array, pa: Array, y: Array, lengths: Array, rates: Array) -> None:
    """Distances A_i B_i ``lengths`` (n,) [m] and their rates ``rates`` (n,) [m/s] at the
    state y (13,), written in place."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = quat_rows(y[3], y[4], y[5], y[6])
    for i in range(fa.shape[0]):
        ex = r00 * pa[i, 0] + r01 * pa[i, 1] + r02 * pa[i, 2]
        ey = r10 * pa[i, 0] + r11 * pa[i, 1] + r12 * pa[i, 2]
        ez = r20 * pa[i, 0] + r21 * pa[i, 1] + r22 * pa[i, 2]
        sx, sy, sz = y[0] + ex - fa[i, 0], y[1] + ey - fa[i, 1], y[2] + ez - fa[i, 2]
        length = np.sqrt(sx * sx + sy * sy + sz * sz)
        wx, wy, wz = y[10], y[11], y[12]
        vx = y[7] + wy * ez - wz * ey
        vy = y[8] + wz * ex - wx * ez
        vz = y[9] + wx * ey - wy * ex
        lengths[i] = length
        rates[i] = (sx * vx + sy * vy + sz * vz) / length


@_jit
def law_at_state(
    fa: Array,
    pa: Array,
    y: Array,
    l0: Array,
    l0_rate: Array,
    ea: Array,
    c: Array,
    tension_max: Array,
    tau: Array,
) -> None:
    """Tensions ``tau`` (n,) [N] of :func:`cdrpm_ref.elasticity.law.cable_law` at the state y (13,),
    from the distances A_i B_i and their rates."""
    n = fa.shape[0]
    lengths = np.empty(n)
    rates = np.empty(n)
    cable_kinematics(fa, pa, y, lengths, rates)
    for i in range(n):
        law_tension(i, lengths[i], rates[i], l0, l0_rate, ea, c, tension_max, tau)


@_jit
def count_instant(
    lengths: Array,
    rates: Array,
    l0: Array,
    l0_rate: Array,
    ea: Array,
    c: Array,
    tension_max: Array,
    h: float,
    last: Array,
    counts: Array,
    times: Array,
) -> None:
    """Count one instant of :class:`cdrpm_ref.elasticity.law.LawCounts` (the end of a step of h [s])
    from the distances (n,) [m] and rates (n,) [m/s] there: ``counts`` (4, n), ``times``
    (2, n) [s] and ``last`` (2, n), the arrays of a :class:`~cdrpm_ref.elasticity.law.LawCounts`,
    updated in place."""
    n = lengths.shape[0]
    tau = np.empty(n)
    for i in range(n):
        code = law_tension(i, lengths[i], rates[i], l0, l0_rate, ea, c, tension_max, tau)
        slack = 1 if code == SLACK_CODE else 0
        clipped = 1 if code == CLIPPED_CODE else 0
        counts[0, i] += slack
        counts[1, i] += slack * (1 - last[0, i])
        counts[2, i] += clipped
        counts[3, i] += clipped * (1 - last[1, i])
        times[0, i] += h * slack
        times[1, i] += h * clipped
        last[0, i] = slack
        last[1, i] = clipped


@_jit
def count_at_state(
    fa: Array,
    pa: Array,
    y: Array,
    l0: Array,
    l0_rate: Array,
    ea: Array,
    c: Array,
    tension_max: Array,
    h: float,
    last: Array,
    counts: Array,
    times: Array,
) -> None:
    """:func:`count_instant` at the state y (13,) of the reference layout."""
    n = fa.shape[0]
    lengths = np.empty(n)
    rates = np.empty(n)
    cable_kinematics(fa, pa, y, lengths, rates)
    count_instant(lengths, rates, l0, l0_rate, ea, c, tension_max, h, last, counts, times)


@_jit
def rk4_elastic_run(
    fa: Array,
    pa: Array,
    mass: float,
    inertia: Array,
    rho: float,
    kappa: float,
    gravity: Array,
    y: Array,
    h: float,
    steps: int,
    l_start: Array,
    l_rate: Array,
    ea: Array,
    c: Array,
    tension_max: Array,
    wrench: Array,
    last: Array,
    counts: Array,
    times: Array,
) -> Array:
    """``steps`` RK4 steps of h [s] from y (13,) under the elastic law at every stage, the law
    counted at the end of every step (:func:`count_at_state`).

    Args:
        fa: (n, 3) frame anchors a_i in A [m].
        pa: (n, 3) platform anchors e_i in B about G [m].
        mass: platform mass [kg].
        inertia: (3, 3) inertia about G in B [kg m^2].
        rho: cable density [kg/m].
        kappa: axial effective-mass factor (1/2 stretching, 1 inextensible).
        gravity: (3,) [m/s^2] in A.
        y: (13,) start state (not changed).
        h: step [s].
        steps: number of steps.
        l_start: (n,) winch lengths at the start [m].
        l_rate: (n,) their constant rate [m/s].
        ea: (n,) EA [N].
        c: (n,) damping [N s/m].
        tension_max: (n,) highest tensions [N].
        wrench: (6,) disturbance at G in A [N; N m].
        last: (2, n) int, the slack and clip masks at the last counted instant.
        counts: (4, n) int, the instants and events counted per cable.
        times: (2, n) the slack and clipped times per cable [s]. These three are the arrays
            of a :class:`cdrpm_ref.elasticity.law.LawCounts`, updated in place at every step's end.

    Returns:
        (13,) the state after the steps, quaternion renormalised after every step.
    """
    n = fa.shape[0]
    out = y.copy()
    k = np.empty(13)
    acc = np.empty(13)
    yt = np.empty(13)
    tau = np.empty(n)
    l0 = np.empty(n)
    rot = np.empty((3, 3))
    inertia_a = np.empty((3, 3))
    mm = np.empty((6, 6))
    for step in range(steps):
        s0 = step * h
        for stage in range(4):
            if stage == 0:
                for j in range(13):
                    yt[j] = out[j]
                s = s0
            elif stage == 3:
                for j in range(13):
                    yt[j] = out[j] + h * k[j]
                s = s0 + h
            else:
                for j in range(13):
                    yt[j] = out[j] + 0.5 * h * k[j]
                s = s0 + 0.5 * h
            for i in range(n):
                l0[i] = l_start[i] + l_rate[i] * s
            law_at_state(fa, pa, yt, l0, l_rate, ea, c, tension_max, tau)
            derivative(
                fa, pa, mass, inertia, rho, kappa, gravity, yt, tau, wrench, k, rot, inertia_a,
                mm, 0.0,
            )  # fmt: skip
            weight = 1.0 if stage == 0 or stage == 3 else 2.0
            for j in range(13):
                if stage == 0:
                    acc[j] = k[j]
                else:
                    acc[j] += weight * k[j]
        for j in range(13):
            out[j] = out[j] + (h / 6.0) * acc[j]
        norm = np.sqrt(out[3] ** 2 + out[4] ** 2 + out[5] ** 2 + out[6] ** 2)
        for j in range(3, 7):
            out[j] /= norm
        for i in range(n):
            l0[i] = l_start[i] + l_rate[i] * (s0 + h)
        count_at_state(fa, pa, out, l0, l_rate, ea, c, tension_max, h, last, counts, times)
    return out


@_jit
def elastic_derivative(
    fa: Array,
    pa: Array,
    mass: float,
    inertia: Array,
    rho: float,
    kappa: float,
    gravity: Array,
    y: Array,
    l0: Array,
    l0_rate: Array,
    ea: Array,
    c: Array,
    tension_max: Array,
    wrench: Array,
) -> Array:
    """``dy/dt`` (13,) of the plant at state y under the elastic law with winch lengths l0
    (n,) [m] and rates (n,) [m/s] (a right-hand side for an adaptive integrator)."""
    n = fa.shape[0]
    tau = np.empty(n)
    dy = np.empty(13)
    law_at_state(fa, pa, y, l0, l0_rate, ea, c, tension_max, tau)
    derivative(
        fa, pa, mass, inertia, rho, kappa, gravity, y, tau, wrench, dy, np.empty((3, 3)),
        np.empty((3, 3)), np.empty((6, 6)), 0.0,
    )  # fmt: skip
    return dy
