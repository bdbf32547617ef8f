"""The compiled closed-loop kernel of :func:`cdrpm_ref.batch.run_batch`, vectorised across samples.

The equations are those of :class:`cdrpm_ref.dynamics.Model` and the PD law of
:mod:`cdrpm_ref.batch` (the same as the per-sample kernels of :mod:`cdrpm_ref.batch_sample`,
which hold the algebra's two rearrangements: the cables' mass matrix through the Jacobian rows,
and Cholesky solves). Here they run on blocks of :data:`LANES` samples in structure-of-arrays
layout, so that the compiler turns the arithmetic of the ``LANES`` samples into packed vector
instructions:

* every per-block array is flat, entry ``r`` of lane ``ln`` at ``r * LANES + ln``, so that the
  rows of one array are a compile-time distance apart and the loop vectoriser needs no alias
  check between them;
* every hot loop runs over the lanes innermost, with straight-line bodies: no branch (tension
  limits by ``min``/``max``, clip counts by a comparison's value), the 6x6 Cholesky solve
  unrolled into scalars (:func:`_solve6`); sums over the cables accumulate in the scratch rows;
* a sample that does not fill its block is padded with copies of the block's last sample,
  computed and dropped;
* the only branch per lane is the controller's rare pseudo-inverse fallback (a structure
  matrix whose normal equations are near singular), taken after the vector loops for the lanes
  that need it (:func:`_pinv_lane`);
* the controller's side runs on the same block code whether each sample has its own control
  geometry (lanes are samples, at one desired state) or all share one (lanes are control
  instants: :func:`_tables`, once per run).

Floating-point options are those of the per-sample kernels: FMA contraction only, no other
fast-math (results equal the scalar kernel's to roundoff, ``tests/test_batch.py``). Blocks run
in a ``prange`` loop (numba's threading layer, ``NUMBA_NUM_THREADS`` threads). Functions are
cached on disk: the first call in a fresh environment compiles them (:func:`warm_up` does it and
returns the time); later processes load them.

The single-sample integrator is :func:`rk4_run_numba` (re-exported from
:mod:`cdrpm_ref.batch_sample`).
"""

from __future__ import annotations

import time

import numpy as np
from numba import prange

from .batch_sample import (
    _jit,
    _jit_inline,
    _jit_parallel,
    derivative,
    rk4_run_numba,
    rk4_step_numba,
)
from .batch_types import BatchClosedLoop, BatchGeometry, BatchResult
from .dynamics import KAPPA, STATE_SIZE
from .force_distribution import DEFAULT_TOL
from .rotation import Array

__all__ = [
    "LANES",
    "block_derivatives",
    "derivative",
    "rk4_run_numba",
    "rk4_step_numba",
    "run_batch_numba",
    "warm_up",
]

#: Samples per block. LLVM's loop vectoriser treats a loop of fewer than 16 iterations as tiny
#: and then allows no run-time alias check, which the lane loops need (they read the state and
#: anchors and write the scratch): with 16 lanes they vectorise, as 4 registers of 4 doubles
#: (LLVM's preferred 256-bit width on this CPU family) or 2 of 8.
LANES = 16
L = LANES

# rows of the block scratch ``sc`` (each LANES wide)
_ROT = 0  # 9: rotation B -> A, row-major
_IA = 9  # 6: R I R^T, entries 00 01 02 11 12 22
_ACC = 15  # accumulators over the cables (see _derivative_block / _control_block)
_N_ACC = 38
# the controller's rows after its 27 accumulators: wrench w, right-hand side r, solution x,
# miss, and whether the normal equations are well conditioned (1.0) or not (0.0)
_W = _ACC + 27
_R = _W + 6
_X = _R + 6
_M = _X + 6
_OK = _M + 6
_ROWS = max(_ACC + _N_ACC, _OK + 1)


# ======================================================================== per lane
@_jit_inline
def _rotation_entries(
    w: float, x: float, y: float, z: float
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """Row-major entries of the rotation B -> A of the quaternion ``[w, x, y, z]``
    (normalised here), as :func:`cdrpm_ref.batch_sample._rotation`."""
    inv = 1.0 / np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w * inv, x * inv, y * inv, z * inv
    return (
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )


@_jit_inline
def _inertia_entries(
    r00: float,
    r01: float,
    r02: float,
    r10: float,
    r11: float,
    r12: float,
    r20: float,
    r21: float,
    r22: float,
    inertia: Array,
) -> tuple[float, float, float, float, float, float]:
    """Entries 00 01 02 11 12 22 of ``R I R^T`` [kg m^2] for the row-major rotation entries
    ``r_ij`` and the (3, 3) inertia in B, as :func:`cdrpm_ref.batch_sample._inertia_world`."""
    i00, i01, i02 = inertia[0, 0], inertia[0, 1], inertia[0, 2]
    i10, i11, i12 = inertia[1, 0], inertia[1, 1], inertia[1, 2]
    i20, i21, i22 = inertia[2, 0], inertia[2, 1], inertia[2, 2]
    a0 = r00 * i00 + r01 * i10 + r02 * i20
    a1 = r00 * i01 + r01 * i11 + r02 * i21
    a2 = r00 * i02 + r01 * i12 + r02 * i22
    e00 = a0 * r00 + a1 * r01 + a2 * r02
    e01 = a0 * r10 + a1 * r11 + a2 * r12
    e02 = a0 * r20 + a1 * r21 + a2 * r22
    a0 = r10 * i00 + r11 * i10 + r12 * i20
    a1 = r10 * i01 + r11 * i11 + r12 * i21
    a2 = r10 * i02 + r11 * i12 + r12 * i22
    e11 = a0 * r10 + a1 * r11 + a2 * r12
    e12 = a0 * r20 + a1 * r21 + a2 * r22
    a0 = r20 * i00 + r21 * i10 + r22 * i20
    a1 = r20 * i01 + r21 * i11 + r22 * i21
    a2 = r20 * i02 + r21 * i12 + r22 * i22
    return e00, e01, e02, e11, e12, a0 * r20 + a1 * r21 + a2 * r22  # fmt: skip


@_jit_inline
def _solve6(
    a00: float,
    a10: float,
    a11: float,
    a20: float,
    a21: float,
    a22: float,
    a30: float,
    a31: float,
    a32: float,
    a33: float,
    a40: float,
    a41: float,
    a42: float,
    a43: float,
    a44: float,
    a50: float,
    a51: float,
    a52: float,
    a53: float,
    a54: float,
    a55: float,
    b0: float,
    b1: float,
    b2: float,
    b3: float,
    b4: float,
    b5: float,
) -> tuple[float, float, float, float, float, float, float, float]:
    """``x = A^-1 b`` for a symmetric positive definite 6x6 ``A`` (its lower triangle
    ``a_ij``, i >= j) by Cholesky, unrolled (the operations and their order of
    :func:`cdrpm_ref.batch_sample._cholesky_solve6`). Returns ``x`` (6), the smallest pivot and
    the largest reciprocal square root of a pivot; a pivot <= 0 gives NaN, never an exception.
    """  # noqa: D417
    d0 = a00
    r0 = 1.0 / np.sqrt(d0)
    l10 = a10 * r0
    l20 = a20 * r0
    l30 = a30 * r0
    l40 = a40 * r0
    l50 = a50 * r0
    d1 = a11 - l10 * l10
    r1 = 1.0 / np.sqrt(d1)
    l21 = (a21 - l20 * l10) * r1
    l31 = (a31 - l30 * l10) * r1
    l41 = (a41 - l40 * l10) * r1
    l51 = (a51 - l50 * l10) * r1
    d2 = a22 - l20 * l20 - l21 * l21
    r2 = 1.0 / np.sqrt(d2)
    l32 = (a32 - l30 * l20 - l31 * l21) * r2
    l42 = (a42 - l40 * l20 - l41 * l21) * r2
    l52 = (a52 - l50 * l20 - l51 * l21) * r2
    d3 = a33 - l30 * l30 - l31 * l31 - l32 * l32
    r3 = 1.0 / np.sqrt(d3)
    l43 = (a43 - l40 * l30 - l41 * l31 - l42 * l32) * r3
    l53 = (a53 - l50 * l30 - l51 * l31 - l52 * l32) * r3
    d4 = a44 - l40 * l40 - l41 * l41 - l42 * l42 - l43 * l43
    r4 = 1.0 / np.sqrt(d4)
    l54 = (a54 - l50 * l40 - l51 * l41 - l52 * l42 - l53 * l43) * r4
    d5 = a55 - l50 * l50 - l51 * l51 - l52 * l52 - l53 * l53 - l54 * l54
    r5 = 1.0 / np.sqrt(d5)
    z0 = b0 * r0
    z1 = (b1 - l10 * z0) * r1
    z2 = (b2 - l20 * z0 - l21 * z1) * r2
    z3 = (b3 - l30 * z0 - l31 * z1 - l32 * z2) * r3
    z4 = (b4 - l40 * z0 - l41 * z1 - l42 * z2 - l43 * z3) * r4
    z5 = (b5 - l50 * z0 - l51 * z1 - l52 * z2 - l53 * z3 - l54 * z4) * r5
    x5 = z5 * r5
    x4 = (z4 - l54 * x5) * r4
    x3 = (z3 - l43 * x4 - l53 * x5) * r3
    x2 = (z2 - l32 * x3 - l42 * x4 - l52 * x5) * r2
    x1 = (z1 - l21 * x2 - l31 * x3 - l41 * x4 - l51 * x5) * r1
    x0 = (z0 - l10 * x1 - l20 * x2 - l30 * x3 - l40 * x4 - l50 * x5) * r0
    dmin = min(min(min(d0, d1), min(d2, d3)), min(d4, d5))
    rmax = max(max(max(r0, r1), max(r2, r3)), max(r4, r5))
    return x0, x1, x2, x3, x4, x5, dmin, rmax  # fmt: skip


# ======================================================================== per block
@_jit
def _rotations_block(y: Array, sc: Array) -> None:
    """Rotations of the block's quaternions (rows 3-6 of the flat (13 LANES) state ``y``) into
    the scratch rows ``_ROT``."""
    for ln in range(L):
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = _rotation_entries(
            y[3 * L + ln], y[4 * L + ln], y[5 * L + ln], y[6 * L + ln]
        )
        sc[(_ROT + 0) * L + ln] = r00
        sc[(_ROT + 1) * L + ln] = r01
        sc[(_ROT + 2) * L + ln] = r02
        sc[(_ROT + 3) * L + ln] = r10
        sc[(_ROT + 4) * L + ln] = r11
        sc[(_ROT + 5) * L + ln] = r12
        sc[(_ROT + 6) * L + ln] = r20
        sc[(_ROT + 7) * L + ln] = r21
        sc[(_ROT + 8) * L + ln] = r22


@_jit
def _derivative_block(
    fa: Array,
    pa: Array,
    mass: float,
    inertia: Array,
    rho: float,
    kappa: float,
    gravity: Array,
    y: Array,
    tensions: Array,
    wrench: Array,
    dy: Array,
    sc: Array,
) -> None:
    """``dy/dt`` of a block of plant states, as ``Model.derivative`` for each lane.

    Args:
        fa: (n, 3, LANES) frame anchors a_i in A [m].
        pa: (n, 3, LANES) platform anchors e_i in B about G [m].
        mass: platform mass [kg].
        inertia: (3, 3) inertia about G in B [kg m^2].
        rho: cable density [kg/m].
        kappa: axial effective-mass factor (1/2 stretching, 1 inextensible).
        gravity: (3,) [m/s^2] in A.
        y: (13 LANES,) flat states, frame A.
        tensions: (n LANES,) flat tensions [N].
        wrench: (6,) disturbance ``[F; torque]`` at G in A [N; N m].
        dy: (13 LANES,) flat output.
        sc: (_ROWS LANES,) scratch.
    """
    n = fa.shape[0]
    _rotations_block(y, sc)
    for ln in range(L):
        r00, r01, r02 = sc[(_ROT + 0) * L + ln], sc[(_ROT + 1) * L + ln], sc[(_ROT + 2) * L + ln]
        r10, r11, r12 = sc[(_ROT + 3) * L + ln], sc[(_ROT + 4) * L + ln], sc[(_ROT + 5) * L + ln]
        r20, r21, r22 = sc[(_ROT + 6) * L + ln], sc[(_ROT + 7) * L + ln], sc[(_ROT + 8) * L + ln]
        ia00, ia01, ia02, ia11, ia12, ia22 = _inertia_entries(
            r00, r01, r02, r10, r11, r12, r20, r21, r22, inertia
        )
        sc[(_IA + 0) * L + ln] = ia00
        sc[(_IA + 1) * L + ln] = ia01
        sc[(_IA + 2) * L + ln] = ia02
        sc[(_IA + 3) * L + ln] = ia11
        sc[(_IA + 4) * L + ln] = ia12
        sc[(_IA + 5) * L + ln] = ia22
    for j in range(_ACC * L, (_ACC + _N_ACC) * L):
        sc[j] = 0.0
    third = 1.0 / 3.0
    kc = kappa - third
    ka = (1.0 - kappa) * rho
    kb = (kappa - 0.5) * rho
    rho3 = rho * third
    for i in range(n):
        for ln in range(L):
            r00 = sc[(_ROT + 0) * L + ln]
            r01 = sc[(_ROT + 1) * L + ln]
            r02 = sc[(_ROT + 2) * L + ln]
            r10 = sc[(_ROT + 3) * L + ln]
            r11 = sc[(_ROT + 4) * L + ln]
            r12 = sc[(_ROT + 5) * L + ln]
            r20 = sc[(_ROT + 6) * L + ln]
            r21 = sc[(_ROT + 7) * L + ln]
            r22 = sc[(_ROT + 8) * L + ln]
            px_, py_, pz_ = pa[i, 0, ln], pa[i, 1, ln], pa[i, 2, ln]
            ex = r00 * px_ + r01 * py_ + r02 * pz_
            ey = r10 * px_ + r11 * py_ + r12 * pz_
            ez = r20 * px_ + r21 * py_ + r22 * pz_
            sx = y[0 * L + ln] + ex - fa[i, 0, ln]
            sy = y[1 * L + ln] + ey - fa[i, 1, ln]
            sz = y[2 * L + ln] + ez - fa[i, 2, ln]
            length = np.sqrt(sx * sx + sy * sy + sz * sz)
            inv = 1.0 / length
            ux, uy, uz = sx * inv, sy * inv, sz * inv
            wx, wy, wz = y[10 * L + ln], y[11 * L + ln], y[12 * L + ln]
            # w x E and the velocity of B_i
            qx = wy * ez - wz * ey
            qy = wz * ex - wx * ez
            qz = wx * ey - wy * ex
            sdx, sdy, sdz = y[7 * L + ln] + qx, y[8 * L + ln] + qy, y[9 * L + ln] + qz
            rate = sdx * ux + sdy * uy + sdz * uz
            px, py, pz = sdx - rate * ux, sdy - rate * uy, sdz - rate * uz
            # centripetal w x (w x E)
            cx = wy * qz - wz * qy
            cy = wz * qx - wx * qz
            cz = wx * qy - wy * qx
            m = rho * length
            mt = m * third
            c = m * kc
            perp2 = px * px + py * py + pz * pz
            axial = ka * rate * rate + kb * perp2
            hr = rho3 * rate
            uc = ux * cx + uy * cy + uz * cz
            ta = tensions[i * L + ln] + axial + c * uc
            # b_i = tau u + rho L P centripetal + h
            bix = ta * ux + mt * cx + hr * px
            biy = ta * uy + mt * cy + hr * py
            biz = ta * uz + mt * cz + hr * pz
            jx = ey * uz - ez * uy
            jy = ez * ux - ex * uz
            jz = ex * uy - ey * ux
            cux, cuy, cuz = c * ux, c * uy, c * uz
            cjx, cjy, cjz = c * jx, c * jy, c * jz
            a = _ACC * L + ln
            sc[a + 0 * L] += bix
            sc[a + 1 * L] += biy
            sc[a + 2 * L] += biz
            sc[a + 3 * L] += ey * biz - ez * biy
            sc[a + 4 * L] += ez * bix - ex * biz
            sc[a + 5 * L] += ex * biy - ey * bix
            sc[a + 6 * L] += mt
            sc[a + 7 * L] += mt * ex
            sc[a + 8 * L] += mt * ey
            sc[a + 9 * L] += mt * ez
            sc[a + 10 * L] += mt * ex * ex
            sc[a + 11 * L] += mt * ey * ey
            sc[a + 12 * L] += mt * ez * ez
            sc[a + 13 * L] += mt * ex * ey
            sc[a + 14 * L] += mt * ex * ez
            sc[a + 15 * L] += mt * ey * ez
            sc[a + 16 * L] += mt * (ex * ex + ey * ey + ez * ez)
            sc[a + 17 * L] += cux * ux
            sc[a + 18 * L] += cuy * uy
            sc[a + 19 * L] += cuz * uz
            sc[a + 20 * L] += cux * uy
            sc[a + 21 * L] += cux * uz
            sc[a + 22 * L] += cuy * uz
            sc[a + 23 * L] += cux * jx
            sc[a + 24 * L] += cux * jy
            sc[a + 25 * L] += cux * jz
            sc[a + 26 * L] += cuy * jx
            sc[a + 27 * L] += cuy * jy
            sc[a + 28 * L] += cuy * jz
            sc[a + 29 * L] += cuz * jx
            sc[a + 30 * L] += cuz * jy
            sc[a + 31 * L] += cuz * jz
            sc[a + 32 * L] += cjx * jx
            sc[a + 33 * L] += cjy * jy
            sc[a + 34 * L] += cjz * jz
            sc[a + 35 * L] += cjx * jy
            sc[a + 36 * L] += cjx * jz
            sc[a + 37 * L] += cjy * jz
    fgx = wrench[0] + mass * gravity[0]
    fgy = wrench[1] + mass * gravity[1]
    fgz = wrench[2] + mass * gravity[2]
    for ln in range(L):
        a = _ACC * L + ln
        bx, by, bz = sc[a + 0 * L], sc[a + 1 * L], sc[a + 2 * L]
        tx, ty, tz = sc[a + 3 * L], sc[a + 4 * L], sc[a + 5 * L]
        m3 = sc[a + 6 * L]
        mex, mey, mez = sc[a + 7 * L], sc[a + 8 * L], sc[a + 9 * L]
        pxx, pyy, pzz = sc[a + 10 * L], sc[a + 11 * L], sc[a + 12 * L]
        pxy, pxz, pyz = sc[a + 13 * L], sc[a + 14 * L], sc[a + 15 * L]
        pe2 = sc[a + 16 * L]
        ia00, ia01, ia02 = sc[(_IA + 0) * L + ln], sc[(_IA + 1) * L + ln], sc[(_IA + 2) * L + ln]
        ia11, ia12, ia22 = sc[(_IA + 3) * L + ln], sc[(_IA + 4) * L + ln], sc[(_IA + 5) * L + ln]
        wx, wy, wz = y[10 * L + ln], y[11 * L + ln], y[12 * L + ln]
        mt0 = mass + m3
        lx = ia00 * wx + ia01 * wy + ia02 * wz
        ly = ia01 * wx + ia11 * wy + ia12 * wz
        lz = ia02 * wx + ia12 * wy + ia22 * wz
        x0, x1, x2, x3, x4, x5, _, _ = _solve6(
            mt0 + sc[a + 17 * L],
            sc[a + 20 * L],
            mt0 + sc[a + 18 * L],
            sc[a + 21 * L],
            sc[a + 22 * L],
            mt0 + sc[a + 19 * L],
            # rows 3-5, columns 0-2: the transpose of the top-right block
            # [[c00, mez + c01, -mey + c02], [-mez + c10, c11, mex + c12],
            #  [mey + c20, -mex + c21, c22]]
            sc[a + 23 * L],
            -mez + sc[a + 26 * L],
            mey + sc[a + 29 * L],
            ia00 + pe2 - pxx + sc[a + 32 * L],
            mez + sc[a + 24 * L],
            sc[a + 27 * L],
            -mex + sc[a + 30 * L],
            ia01 - pxy + sc[a + 35 * L],
            ia11 + pe2 - pyy + sc[a + 33 * L],
            -mey + sc[a + 25 * L],
            mex + sc[a + 28 * L],
            sc[a + 31 * L],
            ia02 - pxz + sc[a + 36 * L],
            ia12 - pyz + sc[a + 37 * L],
            ia22 + pe2 - pzz + sc[a + 34 * L],
            fgx - bx,
            fgy - by,
            fgz - bz,
            wrench[3] - (wy * lz - wz * ly) - tx,
            wrench[4] - (wz * lx - wx * lz) - ty,
            wrench[5] - (wx * ly - wy * lx) - tz,
        )
        dy[7 * L + ln] = x0
        dy[8 * L + ln] = x1
        dy[9 * L + ln] = x2
        dy[10 * L + ln] = x3
        dy[11 * L + ln] = x4
        dy[12 * L + ln] = x5
        dy[0 * L + ln] = y[7 * L + ln]
        dy[1 * L + ln] = y[8 * L + ln]
        dy[2 * L + ln] = y[9 * L + ln]
        qw, qx, qy, qz = y[3 * L + ln], y[4 * L + ln], y[5 * L + ln], y[6 * L + ln]
        dy[3 * L + ln] = -0.5 * (wx * qx + wy * qy + wz * qz)
        dy[4 * L + ln] = 0.5 * (qw * wx + wy * qz - wz * qy)
        dy[5 * L + ln] = 0.5 * (qw * wy + wz * qx - wx * qz)
        dy[6 * L + ln] = 0.5 * (qw * wz + wx * qy - wy * qx)


@_jit
def _rk4_block(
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
    work: Array,
    sc: Array,
) -> None:
    """One RK4 step of a block of states ``y`` (13 LANES,) in place, quaternions renormalised,
    as :func:`cdrpm_ref.batch_sample._rk4_step` for each lane; ``work`` is (3, 13 LANES)
    scratch."""
    k, yt, acc = work[0], work[1], work[2]
    size = STATE_SIZE * L
    for j in range(size):
        yt[j] = y[j]
    for stage in range(4):
        _derivative_block(fa, pa, mass, inertia, rho, kappa, gravity, yt, tensions, wrench, k, sc)
        if stage == 0:
            for j in range(size):
                acc[j] = k[j]
                yt[j] = y[j] + 0.5 * h * k[j]
        elif stage == 1:
            for j in range(size):
                acc[j] += 2.0 * k[j]
                yt[j] = y[j] + 0.5 * h * k[j]
        elif stage == 2:
            for j in range(size):
                acc[j] += 2.0 * k[j]
                yt[j] = y[j] + h * k[j]
        else:
            for j in range(size):
                y[j] = y[j] + (h / 6.0) * (acc[j] + k[j])
    for ln in range(L):
        qw, qx, qy, qz = y[3 * L + ln], y[4 * L + ln], y[5 * L + ln], y[6 * L + ln]
        norm = np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        y[3 * L + ln] = qw / norm
        y[4 * L + ln] = qx / norm
        y[5 * L + ln] = qy / norm
        y[6 * L + ln] = qz / norm


@_jit
def _measure_pd_block(
    fa: Array,
    pa: Array,
    y: Array,
    length_d: Array,
    rate_d: Array,
    tau_ff: Array,
    kp: float,
    kd: float,
    tmin: float,
    tmax: float,
    tau: Array,
    clips: Array,
    sc: Array,
) -> None:
    """The PD law on a block: measured lengths and rates of the states ``y`` (13 LANES,) with
    the anchors (n, 3, LANES), then ``tau = clip(tau_ff + kp (L - L_d) + kd (dL/dt -
    dL_d/dt))`` into (n LANES,) ``tau`` [N], every clipped cable counted in (LANES,) ``clips``.
    ``length_d`` [m], ``rate_d`` [m/s] and ``tau_ff`` [N] are flat (n LANES,)."""
    _rotations_block(y, sc)
    for i in range(fa.shape[0]):
        for ln in range(L):
            r00 = sc[(_ROT + 0) * L + ln]
            r01 = sc[(_ROT + 1) * L + ln]
            r02 = sc[(_ROT + 2) * L + ln]
            r10 = sc[(_ROT + 3) * L + ln]
            r11 = sc[(_ROT + 4) * L + ln]
            r12 = sc[(_ROT + 5) * L + ln]
            r20 = sc[(_ROT + 6) * L + ln]
            r21 = sc[(_ROT + 7) * L + ln]
            r22 = sc[(_ROT + 8) * L + ln]
            px_, py_, pz_ = pa[i, 0, ln], pa[i, 1, ln], pa[i, 2, ln]
            ex = r00 * px_ + r01 * py_ + r02 * pz_
            ey = r10 * px_ + r11 * py_ + r12 * pz_
            ez = r20 * px_ + r21 * py_ + r22 * pz_
            sx = y[0 * L + ln] + ex - fa[i, 0, ln]
            sy = y[1 * L + ln] + ey - fa[i, 1, ln]
            sz = y[2 * L + ln] + ez - fa[i, 2, ln]
            length = np.sqrt(sx * sx + sy * sy + sz * sz)
            ux, uy, uz = sx / length, sy / length, sz / length
            jx = ey * uz - ez * uy
            jy = ez * ux - ex * uz
            jz = ex * uy - ey * ux
            rate = (
                ux * y[7 * L + ln]
                + uy * y[8 * L + ln]
                + uz * y[9 * L + ln]
                + jx * y[10 * L + ln]
                + jy * y[11 * L + ln]
                + jz * y[12 * L + ln]
            )
            j = i * L + ln
            raw = tau_ff[j] + kp * (length - length_d[j]) + kd * (rate - rate_d[j])
            t = min(max(raw, tmin), tmax)
            clips[ln] += np.int64(t != raw)
            tau[j] = t


@_jit
def _pinv_lane(
    jac: Array, sc: Array, ln: int, pretension: float, tmin: float, tmax: float, tau_ff: Array
) -> None:
    """The closed form of lane ``ln`` by the truncated SVD pseudo-inverse (NumPy's numerical
    rank), for a structure matrix whose normal equations are near singular: ``tau_ff =
    clip(tau_m + W^+ r)`` [N] with ``W = -J^T`` from the (6 n LANES,) Jacobian rows and ``r``
    from the scratch rows ``_R``; the miss ``-w - J^T tau_ff`` into the rows ``_M``."""
    n = jac.shape[0] // (6 * L)
    wmat = np.empty((6, n))
    for i in range(n):
        for a in range(6):
            wmat[a, i] = -jac[(i * 6 + a) * L + ln]
    pinv = np.linalg.pinv(wmat, rcond=max(6, n) * 2.220446049250313e-16)
    for i in range(n):
        acc = 0.0
        for a in range(6):
            acc += pinv[i, a] * sc[(_R + a) * L + ln]
        tau_ff[i * L + ln] = min(max(pretension + acc, tmin), tmax)
    for a in range(6):
        acc = -sc[(_W + a) * L + ln]
        for i in range(n):
            acc -= jac[(i * 6 + a) * L + ln] * tau_ff[i * L + ln]
        sc[(_M + a) * L + ln] = acc


@_jit
def _control_block(
    fa: Array,
    pa: Array,
    mass: float,
    inertia: Array,
    rho: float,
    kappa: float,
    gravity: Array,
    feedforward: int,
    pretension: float,
    tmin: float,
    tmax: float,
    yd: Array,
    ad: Array,
    length_d: Array,
    rate_d: Array,
    tau_ff: Array,
    flag: Array,
    jac: Array,
    sc: Array,
) -> None:
    """The controller's side of one update on a block of lanes, each with its own control
    geometry and desired state (steps 2 and 3 of :mod:`cdrpm_ref.batch`).

    Args:
        fa: (n, 3, LANES) frame anchors of the controller's model, in A [m].
        pa: (n, 3, LANES) platform anchors of the controller's model, in B about G [m].
        mass: platform mass [kg].
        inertia: (3, 3) inertia about G in B [kg m^2].
        rho: the controller model's cable density [kg/m].
        kappa: axial effective-mass factor (1/2 stretching, 1 inextensible).
        gravity: (3,) [m/s^2] in A.
        feedforward: 1 for ``"inverse_dynamics"``, 0 for ``"none"`` (``tau_ff = tau_m``).
        pretension: tau_m [N].
        tmin: lowest tension [N].
        tmax: highest tension [N].
        yd: (13 LANES,) flat desired states, frame A.
        ad: (6 LANES,) flat desired accelerations in A [m/s^2; rad/s^2].
        length_d: (n LANES,) output: desired lengths [m].
        rate_d: (n LANES,) output: desired rates ``J_d [v_d; omega_d]`` [m/s].
        tau_ff: (n LANES,) output: Pott's closed form ``tau_m - J_d (J_d^T J_d)^-1 (w +
            J_d^T tau_m)`` clipped into the limits [N], by the pseudo-inverse where the normal
            equations are near singular (smallest Cholesky pivot below 1e-8 of the largest
            diagonal entry).
        flag: (LANES,) output: 1 where the clipped feedforward misses the wrench by more than
            :data:`cdrpm_ref.force_distribution.DEFAULT_TOL` (an infeasible update), else 0.
        jac: (6 n LANES,) scratch: the Jacobian rows.
        sc: (_ROWS LANES,) scratch.
    """
    n = fa.shape[0]
    _rotations_block(yd, sc)
    third = 1.0 / 3.0
    kc = kappa - third
    ka = (1.0 - kappa) * rho
    kb = (kappa - 0.5) * rho
    rho3 = rho / 3.0
    # accumulators: F (3), M (3), the Gram matrix J^T J (21, lower triangle row by row)
    for j in range(_ACC * L, (_ACC + 27) * L):
        sc[j] = 0.0
    for i in range(n):
        for ln in range(L):
            r00 = sc[(_ROT + 0) * L + ln]
            r01 = sc[(_ROT + 1) * L + ln]
            r02 = sc[(_ROT + 2) * L + ln]
            r10 = sc[(_ROT + 3) * L + ln]
            r11 = sc[(_ROT + 4) * L + ln]
            r12 = sc[(_ROT + 5) * L + ln]
            r20 = sc[(_ROT + 6) * L + ln]
            r21 = sc[(_ROT + 7) * L + ln]
            r22 = sc[(_ROT + 8) * L + ln]
            vx, vy, vz = yd[7 * L + ln], yd[8 * L + ln], yd[9 * L + ln]
            wx, wy, wz = yd[10 * L + ln], yd[11 * L + ln], yd[12 * L + ln]
            px_, py_, pz_ = pa[i, 0, ln], pa[i, 1, ln], pa[i, 2, ln]
            ex = r00 * px_ + r01 * py_ + r02 * pz_
            ey = r10 * px_ + r11 * py_ + r12 * pz_
            ez = r20 * px_ + r21 * py_ + r22 * pz_
            sx = yd[0 * L + ln] + ex - fa[i, 0, ln]
            sy = yd[1 * L + ln] + ey - fa[i, 1, ln]
            sz = yd[2 * L + ln] + ez - fa[i, 2, ln]
            length = np.sqrt(sx * sx + sy * sy + sz * sz)
            ux, uy, uz = sx / length, sy / length, sz / length
            jx = ey * uz - ez * uy
            jy = ez * ux - ex * uz
            jz = ex * uy - ey * ux
            length_d[i * L + ln] = length
            rate_d[i * L + ln] = ux * vx + uy * vy + uz * vz + jx * wx + jy * wy + jz * wz
            b = i * 6 * L + ln
            jac[b + 0 * L] = ux
            jac[b + 1 * L] = uy
            jac[b + 2 * L] = uz
            jac[b + 3 * L] = jx
            jac[b + 4 * L] = jy
            jac[b + 5 * L] = jz
            a0, a1, a2 = ad[0 * L + ln], ad[1 * L + ln], ad[2 * L + ln]
            a3, a4, a5 = ad[3 * L + ln], ad[4 * L + ln], ad[5 * L + ln]
            qx = wy * ez - wz * ey
            qy = wz * ex - wx * ez
            qz = wx * ey - wy * ex
            sdx, sdy, sdz = vx + qx, vy + qy, vz + qz
            rate = sdx * ux + sdy * uy + sdz * uz
            px, py, pz = sdx - rate * ux, sdy - rate * uy, sdz - rate * uz
            # s'' = a + alpha x E + w x (w x E)
            ddx = a0 + (a4 * ez - a5 * ey) + (wy * qz - wz * qy)
            ddy = a1 + (a5 * ex - a3 * ez) + (wz * qx - wx * qz)
            ddz = a2 + (a3 * ey - a4 * ex) + (wx * qy - wy * qx)
            m = rho * length
            mt = m / 3.0
            c = m * kc
            perp2 = px * px + py * py + pz * pz
            axial = ka * rate * rate + kb * perp2
            hr = rho3 * rate
            ta = axial + c * (ux * ddx + uy * ddy + uz * ddz)
            # force of the cable on the platform with tau = 0: -(rho L P s'') - h
            bix = -(ta * ux + mt * ddx + hr * px)
            biy = -(ta * uy + mt * ddy + hr * py)
            biz = -(ta * uz + mt * ddz + hr * pz)
            a = _ACC * L + ln
            sc[a + 0 * L] += bix
            sc[a + 1 * L] += biy
            sc[a + 2 * L] += biz
            sc[a + 3 * L] += ey * biz - ez * biy
            sc[a + 4 * L] += ez * bix - ex * biz
            sc[a + 5 * L] += ex * biy - ey * bix
            sc[a + 6 * L] += ux * ux
            sc[a + 7 * L] += uy * ux
            sc[a + 8 * L] += uy * uy
            sc[a + 9 * L] += uz * ux
            sc[a + 10 * L] += uz * uy
            sc[a + 11 * L] += uz * uz
            sc[a + 12 * L] += jx * ux
            sc[a + 13 * L] += jx * uy
            sc[a + 14 * L] += jx * uz
            sc[a + 15 * L] += jx * jx
            sc[a + 16 * L] += jy * ux
            sc[a + 17 * L] += jy * uy
            sc[a + 18 * L] += jy * uz
            sc[a + 19 * L] += jy * jx
            sc[a + 20 * L] += jy * jy
            sc[a + 21 * L] += jz * ux
            sc[a + 22 * L] += jz * uy
            sc[a + 23 * L] += jz * uz
            sc[a + 24 * L] += jz * jx
            sc[a + 25 * L] += jz * jy
            sc[a + 26 * L] += jz * jz
    if feedforward == 0:
        for j in range(n * L):
            tau_ff[j] = pretension
        for ln in range(L):
            flag[ln] = 0
        return
    gx, gy, gz = mass * gravity[0], mass * gravity[1], mass * gravity[2]
    # the wrench w of inverse dynamics into rows _W, and r = w + J^T tau_m into rows _R
    for ln in range(L):
        ia00, ia01, ia02, ia11, ia12, ia22 = _inertia_entries(
            sc[(_ROT + 0) * L + ln], sc[(_ROT + 1) * L + ln], sc[(_ROT + 2) * L + ln],
            sc[(_ROT + 3) * L + ln], sc[(_ROT + 4) * L + ln], sc[(_ROT + 5) * L + ln],
            sc[(_ROT + 6) * L + ln], sc[(_ROT + 7) * L + ln], sc[(_ROT + 8) * L + ln],
            inertia,
        )  # fmt: skip
        wx, wy, wz = yd[10 * L + ln], yd[11 * L + ln], yd[12 * L + ln]
        a3, a4, a5 = ad[3 * L + ln], ad[4 * L + ln], ad[5 * L + ln]
        lx = ia00 * wx + ia01 * wy + ia02 * wz
        ly = ia01 * wx + ia11 * wy + ia12 * wz
        lz = ia02 * wx + ia12 * wy + ia22 * wz
        a = _ACC * L + ln
        sc[(_W + 0) * L + ln] = mass * ad[0 * L + ln] - gx - sc[a + 0 * L]
        sc[(_W + 1) * L + ln] = mass * ad[1 * L + ln] - gy - sc[a + 1 * L]
        sc[(_W + 2) * L + ln] = mass * ad[2 * L + ln] - gz - sc[a + 2 * L]
        w3 = ia00 * a3 + ia01 * a4 + ia02 * a5 + (wy * lz - wz * ly)
        w4 = ia01 * a3 + ia11 * a4 + ia12 * a5 + (wz * lx - wx * lz)
        w5 = ia02 * a3 + ia12 * a4 + ia22 * a5 + (wx * ly - wy * lx)
        sc[(_W + 3) * L + ln] = w3 - sc[a + 3 * L]
        sc[(_W + 4) * L + ln] = w4 - sc[a + 4 * L]
        sc[(_W + 5) * L + ln] = w5 - sc[a + 5 * L]
    for j in range(6 * L):
        sc[_R * L + j] = sc[_W * L + j]
    for i in range(n):
        for j in range(6 * L):
            sc[_R * L + j] += jac[i * 6 * L + j] * pretension
    # Cholesky solve of (J^T J) x = r into rows _X, and whether it is well conditioned
    for ln in range(L):
        a = _ACC * L + ln
        g00, g11, g22 = sc[a + 6 * L], sc[a + 8 * L], sc[a + 11 * L]
        g33, g44, g55 = sc[a + 15 * L], sc[a + 20 * L], sc[a + 26 * L]
        x0, x1, x2, x3, x4, x5, dmin, rmax = _solve6(
            g00,
            sc[a + 7 * L],
            g11,
            sc[a + 9 * L],
            sc[a + 10 * L],
            g22,
            sc[a + 12 * L],
            sc[a + 13 * L],
            sc[a + 14 * L],
            g33,
            sc[a + 16 * L],
            sc[a + 17 * L],
            sc[a + 18 * L],
            sc[a + 19 * L],
            g44,
            sc[a + 21 * L],
            sc[a + 22 * L],
            sc[a + 23 * L],
            sc[a + 24 * L],
            sc[a + 25 * L],
            g55,
            sc[(_R + 0) * L + ln],
            sc[(_R + 1) * L + ln],
            sc[(_R + 2) * L + ln],
            sc[(_R + 3) * L + ln],
            sc[(_R + 4) * L + ln],
            sc[(_R + 5) * L + ln],
        )
        diag_max = max(max(max(0.0, g00), max(g11, g22)), max(max(g33, g44), g55))
        # the smallest pivot is 1 / rmax^2: near singular below 1e-8 of the largest diagonal
        good = (dmin > 0.0) & (1e-8 * diag_max * rmax * rmax < 1.0)
        sc[_OK * L + ln] = 1.0 if good else 0.0
        sc[(_X + 0) * L + ln] = x0
        sc[(_X + 1) * L + ln] = x1
        sc[(_X + 2) * L + ln] = x2
        sc[(_X + 3) * L + ln] = x3
        sc[(_X + 4) * L + ln] = x4
        sc[(_X + 5) * L + ln] = x5
    # tau_ff = tau_m - J x, clipped; the miss -w - J^T tau_ff accumulates in rows _M
    for j in range(6 * L):
        sc[_M * L + j] = -sc[_W * L + j]
    for i in range(n):
        for ln in range(L):
            b = i * 6 * L + ln
            j0, j1, j2 = jac[b + 0 * L], jac[b + 1 * L], jac[b + 2 * L]
            j3, j4, j5 = jac[b + 3 * L], jac[b + 4 * L], jac[b + 5 * L]
            acc = 0.0
            acc += j0 * sc[(_X + 0) * L + ln]
            acc += j1 * sc[(_X + 1) * L + ln]
            acc += j2 * sc[(_X + 2) * L + ln]
            acc += j3 * sc[(_X + 3) * L + ln]
            acc += j4 * sc[(_X + 4) * L + ln]
            acc += j5 * sc[(_X + 5) * L + ln]
            t = min(max(pretension - acc, tmin), tmax)
            tau_ff[i * L + ln] = t
            sc[(_M + 0) * L + ln] -= j0 * t
            sc[(_M + 1) * L + ln] -= j1 * t
            sc[(_M + 2) * L + ln] -= j2 * t
            sc[(_M + 3) * L + ln] -= j3 * t
            sc[(_M + 4) * L + ln] -= j4 * t
            sc[(_M + 5) * L + ln] -= j5 * t
    for ln in range(L):  # rare: a near-singular W (e.g. the plain pairing at the centre)
        if sc[_OK * L + ln] == 0.0:
            _pinv_lane(jac, sc, ln, pretension, tmin, tmax, tau_ff)
    for ln in range(L):
        worst = 0.0
        for r in range(6):
            worst = max(worst, abs(sc[(_M + r) * L + ln]))
        flag[ln] = np.int64(worst > DEFAULT_TOL)


# ======================================================================= the loops
@_jit_parallel
def _tables(
    fa: Array,
    pa: Array,
    mass: float,
    inertia: Array,
    rho: float,
    kappa: float,
    gravity: Array,
    feedforward: int,
    pretension: float,
    tmin: float,
    tmax: float,
    ys: Array,
    ad: Array,
    len_tab: Array,
    rate_tab: Array,
    ff_tab: Array,
    infeas_tab: Array,
) -> None:
    """The controller's side of every control instant for one control geometry shared by all
    samples ((n, 3, LANES) copies of it), LANES instants per block: (K + 1, n) desired
    lengths [m], rates [m/s] and feedforward [N], (K + 1,) infeasible flags."""
    K1, n = ys.shape[0], fa.shape[0]
    for b in prange(-(-K1 // L)):
        sc = np.zeros(_ROWS * L)
        jac = np.zeros(6 * n * L)
        yd = np.empty(STATE_SIZE * L)
        add = np.empty(6 * L)
        length_d = np.empty(n * L)
        rate_d = np.empty(n * L)
        tau_ff = np.empty(n * L)
        flag = np.zeros(L, dtype=np.int64)
        for ln in range(L):
            k = min(b * L + ln, K1 - 1)
            for r in range(STATE_SIZE):
                yd[r * L + ln] = ys[k, r]
            for r in range(6):
                add[r * L + ln] = ad[k, r]
        _control_block(
            fa, pa, mass, inertia, rho, kappa, gravity, feedforward, pretension, tmin, tmax,
            yd, add, length_d, rate_d, tau_ff, flag, jac, sc,
        )  # fmt: skip
        for ln in range(min(L, K1 - b * L)):
            k = b * L + ln
            for i in range(n):
                len_tab[k, i] = length_d[i * L + ln]
                rate_tab[k, i] = rate_d[i * L + ln]
                ff_tab[k, i] = tau_ff[i * L + ln]
            infeas_tab[k] = flag[ln]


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
    (S, N, n), (S,), (S,); see :func:`cdrpm_ref.batch.run_batch` for the rest.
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
    yb = _blocks(np.ascontiguousarray(y, dtype=float)).reshape(-1, STATE_SIZE * L)
    tb = _blocks(np.ascontiguousarray(tensions, dtype=float)).reshape(yb.shape[0], -1)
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
        np.ascontiguousarray(wrench, dtype=float),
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
    """:func:`cdrpm_ref.batch.run_batch` on the block kernel; inputs already checked there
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
    y_blocks = _blocks(np.ascontiguousarray(y0, dtype=float)).reshape(-1, STATE_SIZE * L)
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
        np.ascontiguousarray(wrench, dtype=float),
        int(sample_every),
        states,
        tensions,
        clips,
        infeasible,
    )
    return BatchResult(states, tensions, clips, infeasible)


def warm_up() -> float:
    """Compile (or load from the cache) every kernel on a tiny problem; returns the wall time
    [s] it took (the compile time in a fresh environment, the cache load time after)."""
    from .robot import Robot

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
            robot.tension_min,
            robot.tension_max,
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
    tau = np.full(robot.n_cables, 100.0)
    args = (robot.frame_anchors, robot.platform_anchors, robot.mass, robot.inertia)
    kappa = KAPPA["stretching"]
    rk4_step_numba(*args, robot.cable_density, kappa, g, ys[0], 1e-3, tau, np.zeros(6))
    rk4_run_numba(*args, robot.cable_density, kappa, g, ys[0], 1e-3, tau, np.zeros(6), 2)
    return time.perf_counter() - start
