"""Blocks of samples in structure-of-arrays layout: the plant's block kernels.

A block holds :data:`LANES` samples; every per-block array is flat, entry ``r`` of lane ``ln``
at ``r * LANES + ln``, so that the rows of one array are a compile-time distance apart and the
loop vectoriser needs no alias check between them. Every hot loop runs over the lanes
innermost with a straight-line body (no branch: ``min``/``max`` for limits, a comparison's
value for counts; the 6x6 Cholesky solve unrolled into scalars, :func:`_solve6`), so the
compiler turns the arithmetic of the lanes into packed vector instructions. Sums over the
cables accumulate in the rows of a scratch array ``sc`` (``_ROWS`` rows).

The equations and their order of operations are those of the per-sample kernels of
:mod:`cdrpm_ref.kernels.sample` (:class:`cdrpm_ref.rigid.dynamics.Model` rearranged): the block
right-hand side is ``Model.derivative`` for each lane, the block RK4 step the per-sample one.
Frames and state layout are those of :mod:`cdrpm_ref.rigid.dynamics`.
"""

from __future__ import annotations

import numpy as np

from cdrpm_ref.kernels.sample import _jit, _jit_inline, quat_rows
from cdrpm_ref.rigid.dynamics import STATE_SIZE
from cdrpm_ref.rotation import Array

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
    (normalised here), from :data:`cdrpm_ref.kernels.sample.quat_rows`."""
    inv = 1.0 / np.sqrt(w * w + x * x + y * y + z * z)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = quat_rows(
        w * inv, x * inv, y * inv, z * inv
    )
    return r00, r01, r02, r10, r11, r12, r20, r21, r22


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
    ``r_ij`` and the (3, 3) inertia in B, as :func:`cdrpm_ref.kernels.sample._inertia_world`."""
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
    :func:`cdrpm_ref.kernels.sample._cholesky_solve6`). Returns ``x`` (6), the smallest pivot and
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
    as :func:`cdrpm_ref.kernels.sample._rk4_step` for each lane; ``work`` is (3, 13 LANES)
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
