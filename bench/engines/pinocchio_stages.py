"""Compiled arithmetic of the Pinocchio engine around ``pin.aba``: the cable wrench, the
quaternion rate and the RK4 stage combinations.

Pinocchio computes the platform's acceleration (``pin.aba``, called from Python by
:class:`bench.engines.pinocchio.PinocchioEngine`); everything else of a right-hand side is
plain arithmetic on Pinocchio's state ``x = [q (7: position [m], quaternion xyzw), v (6:
linear [m/s] and angular [rad/s] velocity in the joint frame B)]``, done here so that a stage
costs one compiled call and one ``pin.aba``.

Every function works in place on one work array ``w`` (:data:`ROWS` x 13) so that a call
unpacks few arguments:

* ``w[X]``: the state at the start of the step;
* ``w[STAGE]``: the state of the current stage, its quaternion normalised (``q`` is
  ``w[STAGE, 0:7]``, ``v`` is ``w[STAGE, 7:13]``, what ``pin.aba`` takes);
* ``w[FORCE, 0:6]``: the cable and disturbance wrench ``[f [N]; n [N m]]`` on the platform
  in B about G at that stage (Pinocchio's external force on the free flyer, local frame);
* ``w[RATE, 0:7]``: ``dq/dt`` at that stage (``R v`` [m/s] and the quaternion rate [1/s]);
* ``w[SUM]``: the weighted sum of the stage derivatives ``k1 + 2 k2 + 2 k3`` so far;
* ``w[RAW]``: the stage state before the quaternion's normalisation.

The anchors come as ``anchors`` (2n, 3): the frame anchors a_i in A [m], then the platform
anchors e_i in B about G [m], as the Pinocchio model holds them. ``inputs`` (n + 6,) holds the
held tensions [N] and the disturbance ``[F [N]; torque [N m]]`` at G in A.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cdrpm_ref.elasticity.compiled import count_instant, law_tension
from cdrpm_ref.kernels.sample import (
    cable_motion,
    cross,
    quat_rows,
    rotate,
    rotate_back,
    unit_vector,
)
from cdrpm_ref.rotation import Array

#: Rows of the work array.
X, STAGE, FORCE, RATE, SUM, RAW = 0, 1, 2, 3, 4, 5
ROWS = 6

_jit = njit(cache=True, error_model="numpy", boundscheck=False)
_jit_inline = njit(cache=True, error_model="numpy", boundscheck=False, inline="always")


@_jit_inline
def _cable_in_b(
    rows: tuple[tuple[float, float, float], ...],
    gx: float,
    gy: float,
    gz: float,
    anchors: Array,
    n: int,
    i: int,
) -> tuple[float, float, float, float, float, float, float]:
    """Cable i in B at G ``g`` [m] (in A) with the rotation rows B -> A: the platform anchor
    ``e_i`` [m], the unit vector of ``s_i = e_i - R^T (a_i - g)`` (A_i to B_i) and its length
    [m]."""
    ex, ey, ez = anchors[n + i, 0], anchors[n + i, 1], anchors[n + i, 2]
    dx, dy, dz = rotate_back(rows, anchors[i, 0] - gx, anchors[i, 1] - gy, anchors[i, 2] - gz)
    length, ux, uy, uz = unit_vector(ex - dx, ey - dy, ez - dz)
    return ex, ey, ez, ux, uy, uz, length


@_jit
def _stage_terms(w: Array, anchors: Array, inputs: Array) -> None:
    """From ``w[RAW]``: the normalised stage state, its wrench and its ``dq/dt``."""
    raw = w[RAW]
    n = anchors.shape[0] // 2
    qx, qy, qz, qw = raw[3], raw[4], raw[5], raw[6]
    norm = np.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    for j in range(13):
        w[STAGE, j] = raw[j]
    x, y, z, s = qx / norm, qy / norm, qz / norm, qw / norm
    w[STAGE, 3], w[STAGE, 4], w[STAGE, 5], w[STAGE, 6] = x, y, z, s
    # rotation B -> A of the normalised quaternion (as cdrpm_ref.rotation.quat_to_matrix)
    rows = quat_rows(s, x, y, z)
    gx, gy, gz = raw[0], raw[1], raw[2]
    fx = fy = fz = nx = ny = nz = 0.0
    for i in range(n):
        ex, ey, ez, ux, uy, uz, _ = _cable_in_b(rows, gx, gy, gz, anchors, n, i)
        t = -inputs[i]
        px, py, pz = t * ux, t * uy, t * uz  # pull on the platform, in B
        fx += px
        fy += py
        fz += pz
        mx, my, mz = cross(ex, ey, ez, px, py, pz)
        nx += mx
        ny += my
        nz += mz
    d = inputs[n:]
    # disturbance to B: R^T F, R^T torque
    f0, f1, f2 = rotate_back(rows, d[0], d[1], d[2])
    m0, m1, m2 = rotate_back(rows, d[3], d[4], d[5])
    w[FORCE, 0], w[FORCE, 1], w[FORCE, 2] = fx + f0, fy + f1, fz + f2
    w[FORCE, 3], w[FORCE, 4], w[FORCE, 5] = nx + m0, ny + m1, nz + m2
    vx, vy, vz, wx, wy, wz = raw[7], raw[8], raw[9], raw[10], raw[11], raw[12]
    w[RATE, 0], w[RATE, 1], w[RATE, 2] = rotate(rows, vx, vy, vz)
    # dq/dt = 1/2 q * [0, w_B] (Hamilton product, xyzw order), on the raw quaternion
    w[RATE, 3] = 0.5 * (qw * wx + qy * wz - qz * wy)
    w[RATE, 4] = 0.5 * (qw * wy + qz * wx - qx * wz)
    w[RATE, 5] = 0.5 * (qw * wz + qx * wy - qy * wx)
    w[RATE, 6] = -0.5 * (qx * wx + qy * wy + qz * wz)


@_jit
def prepare(w: Array, anchors: Array, inputs: Array) -> None:
    """The first stage (and a right-hand side) at the state ``w[X]``; clears ``w[SUM]``."""
    for j in range(13):
        w[RAW, j] = w[X, j]
        w[SUM, j] = 0.0
    _stage_terms(w, anchors, inputs)


@_jit
def derivative(w: Array, ddq: Array, out: Array) -> None:
    """``out = [dq/dt, dv/dt]`` (13,) of the prepared stage, with ``ddq = pin.aba(...)``."""
    for j in range(7):
        out[j] = w[RATE, j]
    for j in range(6):
        out[7 + j] = ddq[j]


@_jit_inline
def _sum_and_move(w: Array, ddq: Array, weight: float, offset: float) -> None:
    """Add ``weight`` times the current stage's derivative to ``w[SUM]``; the next stage's
    raw state ``w[RAW] = w[X] + offset * k`` (``offset`` [s]: h/2 or h)."""
    for j in range(13):
        k = w[RATE, j] if j < 7 else ddq[j - 7]
        w[SUM, j] += weight * k
        w[RAW, j] = w[X, j] + offset * k


@_jit
def next_stage(
    w: Array, ddq: Array, weight: float, offset: float, anchors: Array, inputs: Array
) -> None:
    """Add ``weight`` times the current stage's derivative to ``w[SUM]`` and prepare the stage
    at ``w[X] + offset * k`` (``offset`` [s]: h/2 or h)."""
    _sum_and_move(w, ddq, weight, offset)
    _stage_terms(w, anchors, inputs)


@_jit_inline
def _law_terms(
    w: Array, anchors: Array, winch: Array, elapsed: float, ea: Array, c: Array,
    tension_max: Array, inputs: Array,
) -> None:  # fmt: skip
    """The law's tensions at the raw stage state ``w[RAW]`` into ``inputs[:n]``, the winches
    paid out at ``l0 = winch[0] + winch[1] elapsed`` (``winch`` (2, n): start lengths [m] and
    rates [m/s]; ``elapsed`` [s] since the start), then the stage's terms."""
    n = anchors.shape[0] // 2
    l0 = np.empty(n)
    for i in range(n):
        l0[i] = winch[0, i] + winch[1, i] * elapsed
    elastic_tensions(w[RAW], anchors, l0, winch[1], ea, c, tension_max, inputs)
    _stage_terms(w, anchors, inputs)


@_jit
def law_prepare(
    w: Array, anchors: Array, winch: Array, elapsed: float, ea: Array, c: Array,
    tension_max: Array, inputs: Array,
) -> None:  # fmt: skip
    """:func:`prepare` with the elastic law's tensions at ``w[X]`` (:func:`_law_terms`)."""
    for j in range(13):
        w[RAW, j] = w[X, j]
        w[SUM, j] = 0.0
    _law_terms(w, anchors, winch, elapsed, ea, c, tension_max, inputs)


@_jit
def law_next_stage(
    w: Array, ddq: Array, weight: float, offset: float, anchors: Array, winch: Array,
    elapsed: float, ea: Array, c: Array, tension_max: Array, inputs: Array,
) -> None:  # fmt: skip
    """:func:`next_stage` with the elastic law's tensions at the new stage, ``elapsed`` [s]
    after the start (:func:`_law_terms`)."""
    _sum_and_move(w, ddq, weight, offset)
    _law_terms(w, anchors, winch, elapsed, ea, c, tension_max, inputs)


@_jit
def finish(w: Array, ddq: Array, h: float) -> None:
    """End the step of length h [s]: ``x += h/6 (k1 + 2 k2 + 2 k3 + k4)``, quaternion
    renormalised, in ``w[X]``."""
    for j in range(13):
        k = w[RATE, j] if j < 7 else ddq[j - 7]
        w[X, j] = w[X, j] + (h / 6.0) * (w[SUM, j] + k)
    norm = np.sqrt(w[X, 3] ** 2 + w[X, 4] ** 2 + w[X, 5] ** 2 + w[X, 6] ** 2)
    for j in range(3, 7):
        w[X, j] /= norm


@_jit
def cable_kinematics(x: Array, anchors: Array, lengths: Array, rates: Array) -> None:
    """Distances A_i B_i ``lengths`` (n,) [m] and their rates ``rates`` (n,) [m/s] at
    Pinocchio's state x (13,), written in place.

    They come from Pinocchio's coordinates: the cable vector in B is
    ``s_i = e_i - R^T (a_i - g)``, and the velocity of B_i in B is ``v + w x e_i``.
    """
    n = anchors.shape[0] // 2
    qx, qy, qz, qw = x[3], x[4], x[5], x[6]
    norm = np.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    rows = quat_rows(qw / norm, qx / norm, qy / norm, qz / norm)
    vx, vy, vz, wx, wy, wz = x[7], x[8], x[9], x[10], x[11], x[12]
    for i in range(n):
        ex, ey, ez, ux, uy, uz, length = _cable_in_b(rows, x[0], x[1], x[2], anchors, n, i)
        lengths[i] = length
        rates[i] = cable_motion(ex, ey, ez, ux, uy, uz, vx, vy, vz, wx, wy, wz)[3]


@_jit
def elastic_tensions(
    x: Array,
    anchors: Array,
    l0: Array,
    l0_rate: Array,
    ea: Array,
    c: Array,
    tension_max: Array,
    inputs: Array,
) -> None:
    """The elastic cable law of :func:`cdrpm_ref.elasticity.law.cable_law` at Pinocchio's state x
    (13,), from :func:`cable_kinematics`, written as the tensions ``inputs[:n]`` [N]."""
    n = anchors.shape[0] // 2
    lengths = np.empty(n)
    rates = np.empty(n)
    cable_kinematics(x, anchors, lengths, rates)
    for i in range(n):
        law_tension(i, lengths[i], rates[i], l0, l0_rate, ea, c, tension_max, inputs)


@_jit
def count_law(
    x: Array,
    anchors: Array,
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
    """Count the law at Pinocchio's state x (13,), the end of a step of h [s]
    (:func:`cdrpm_ref.elasticity.compiled.count_instant`; the arrays of a
    :class:`cdrpm_ref.elasticity.law.LawCounts`, updated in place)."""
    n = anchors.shape[0] // 2
    lengths = np.empty(n)
    rates = np.empty(n)
    cable_kinematics(x, anchors, lengths, rates)
    count_instant(lengths, rates, l0, l0_rate, ea, c, tension_max, h, last, counts, times)
