"""Blocks of samples in structure-of-arrays layout: the plant's block kernels.

A block holds :data:`LANES` samples; every per-block array is flat, entry ``r`` of lane ``ln``
at ``r * LANES + ln``, so that the rows of one array are a compile-time distance apart and the
loop vectoriser needs no alias check between them. Every hot loop runs over the lanes
innermost with a straight-line body (no branch: ``min``/``max`` for limits, a comparison's
value for counts; the 6x6 Cholesky solve unrolled into scalars, :func:`_solve6`), so the
compiler turns the arithmetic of the lanes into packed vector instructions. Sums over the
cables accumulate in the rows of a scratch array ``sc`` (``_ROWS`` rows).

The equations are the inlined per-cable and per-sample functions of
:mod:`cdrpm_ref.kernels.sample` (:class:`cdrpm_ref.rigid.dynamics.Model` rearranged), called
lane by lane: the block right-hand side is the scalar kernel's for each lane, bit for bit, the
block RK4 step the per-sample one. Inlined, they leave the lane loops straight-line code that
LLVM still vectorises.
Frames and state layout are those of :mod:`cdrpm_ref.rigid.dynamics`.
"""

from __future__ import annotations

import numpy as np

from cdrpm_ref.kernels.sample import (
    _jit,
    _jit_inline,
    cable_coefficients,
    cable_force,
    cable_motion,
    cable_vector,
    cross,
    inertia_entries,
    jacobian_row,
    mass_matrix,
    mass_terms,
    platform_rhs,
    quat_rate,
    rotation_rows,
    twist_rate,
)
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
def _rows(sc: Array, ln: int) -> tuple[tuple[float, float, float], ...]:
    """Rows of lane ``ln``'s rotation B -> A from the scratch rows ``_ROT``."""
    return (
        (sc[(_ROT + 0) * L + ln], sc[(_ROT + 1) * L + ln], sc[(_ROT + 2) * L + ln]),
        (sc[(_ROT + 3) * L + ln], sc[(_ROT + 4) * L + ln], sc[(_ROT + 5) * L + ln]),
        (sc[(_ROT + 6) * L + ln], sc[(_ROT + 7) * L + ln], sc[(_ROT + 8) * L + ln]),
    )


@_jit_inline
def _inertia(sc: Array, ln: int) -> tuple[float, float, float, float, float, float]:
    """Lane ``ln``'s ``R I R^T`` entries 00 01 02 11 12 22 from the scratch rows ``_IA``."""
    return (
        sc[(_IA + 0) * L + ln], sc[(_IA + 1) * L + ln], sc[(_IA + 2) * L + ln],
        sc[(_IA + 3) * L + ln], sc[(_IA + 4) * L + ln], sc[(_IA + 5) * L + ln],
    )  # fmt: skip


@_jit_inline
def _mass_sums(sc: Array, ln: int) -> tuple[float, ...]:
    """Lane ``ln``'s 32 sums of :func:`cdrpm_ref.kernels.sample.mass_terms`, rows ``_ACC + 6``
    on."""
    a = (_ACC + 6) * L + ln
    return (
        sc[a + 0 * L], sc[a + 1 * L], sc[a + 2 * L], sc[a + 3 * L], sc[a + 4 * L], sc[a + 5 * L],
        sc[a + 6 * L], sc[a + 7 * L], sc[a + 8 * L], sc[a + 9 * L], sc[a + 10 * L],
        sc[a + 11 * L], sc[a + 12 * L], sc[a + 13 * L], sc[a + 14 * L], sc[a + 15 * L],
        sc[a + 16 * L], sc[a + 17 * L], sc[a + 18 * L], sc[a + 19 * L], sc[a + 20 * L],
        sc[a + 21 * L], sc[a + 22 * L], sc[a + 23 * L], sc[a + 24 * L], sc[a + 25 * L],
        sc[a + 26 * L], sc[a + 27 * L], sc[a + 28 * L], sc[a + 29 * L], sc[a + 30 * L],
        sc[a + 31 * L],
    )  # fmt: skip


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
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation_rows(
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
    _rotations_block(y, sc)
    for ln in range(L):
        ia00, ia01, ia02, ia11, ia12, ia22 = inertia_entries(_rows(sc, ln), inertia)
        sc[(_IA + 0) * L + ln] = ia00
        sc[(_IA + 1) * L + ln] = ia01
        sc[(_IA + 2) * L + ln] = ia02
        sc[(_IA + 3) * L + ln] = ia11
        sc[(_IA + 4) * L + ln] = ia12
        sc[(_IA + 5) * L + ln] = ia22
    for j in range(_ACC * L, (_ACC + _N_ACC) * L):
        sc[j] = 0.0
    coefficients = cable_coefficients(rho, kappa)
    for i in range(fa.shape[0]):
        for ln in range(L):
            ex, ey, ez, length, ux, uy, uz = cable_vector(
                _rows(sc, ln), y[0 * L + ln], y[1 * L + ln], y[2 * L + ln],
                pa[i, 0, ln], pa[i, 1, ln], pa[i, 2, ln], fa[i, 0, ln], fa[i, 1, ln], fa[i, 2, ln],
            )  # fmt: skip
            wx, wy, wz = y[10 * L + ln], y[11 * L + ln], y[12 * L + ln]
            qx, qy, qz, rate, px, py, pz = cable_motion(
                ex, ey, ez, ux, uy, uz, y[7 * L + ln], y[8 * L + ln], y[9 * L + ln], wx, wy, wz
            )
            cx, cy, cz = cross(wx, wy, wz, qx, qy, qz)  # centripetal omega x (omega x E)
            mt, c, bix, biy, biz = cable_force(
                coefficients, rho, tensions[i * L + ln], length, ux, uy, uz, rate, px, py, pz,
                cx, cy, cz,
            )  # fmt: skip
            tx, ty, tz = cross(ex, ey, ez, bix, biy, biz)
            _, _, _, jx, jy, jz = jacobian_row(ex, ey, ez, ux, uy, uz)
            m = mass_terms(mt, c, ex, ey, ez, ux, uy, uz, jx, jy, jz)
            a = _ACC * L + ln
            sc[a + 0 * L] += bix
            sc[a + 1 * L] += biy
            sc[a + 2 * L] += biz
            sc[a + 3 * L] += tx
            sc[a + 4 * L] += ty
            sc[a + 5 * L] += tz
            # constant indices: each product of mass_terms fuses with its sum (FMA)
            sc[a + 6 * L] += m[0]
            sc[a + 7 * L] += m[1]
            sc[a + 8 * L] += m[2]
            sc[a + 9 * L] += m[3]
            sc[a + 10 * L] += m[4]
            sc[a + 11 * L] += m[5]
            sc[a + 12 * L] += m[6]
            sc[a + 13 * L] += m[7]
            sc[a + 14 * L] += m[8]
            sc[a + 15 * L] += m[9]
            sc[a + 16 * L] += m[10]
            sc[a + 17 * L] += m[11]
            sc[a + 18 * L] += m[12]
            sc[a + 19 * L] += m[13]
            sc[a + 20 * L] += m[14]
            sc[a + 21 * L] += m[15]
            sc[a + 22 * L] += m[16]
            sc[a + 23 * L] += m[17]
            sc[a + 24 * L] += m[18]
            sc[a + 25 * L] += m[19]
            sc[a + 26 * L] += m[20]
            sc[a + 27 * L] += m[21]
            sc[a + 28 * L] += m[22]
            sc[a + 29 * L] += m[23]
            sc[a + 30 * L] += m[24]
            sc[a + 31 * L] += m[25]
            sc[a + 32 * L] += m[26]
            sc[a + 33 * L] += m[27]
            sc[a + 34 * L] += m[28]
            sc[a + 35 * L] += m[29]
            sc[a + 36 * L] += m[30]
            sc[a + 37 * L] += m[31]
    for ln in range(L):
        a = _ACC * L + ln
        ia = _inertia(sc, ln)
        wx, wy, wz = y[10 * L + ln], y[11 * L + ln], y[12 * L + ln]
        f0, f1, f2, f3, f4, f5 = platform_rhs(
            mass, gravity, wrench, ia, wx, wy, wz,
            sc[a + 0 * L], sc[a + 1 * L], sc[a + 2 * L],
            sc[a + 3 * L], sc[a + 4 * L], sc[a + 5 * L],
        )  # fmt: skip
        (a00, a10, a11, a20, a21, a22, a30, a31, a32, a33, a40, a41, a42, a43, a44,
         a50, a51, a52, a53, a54, a55) = mass_matrix(mass, ia, _mass_sums(sc, ln))  # fmt: skip
        x0, x1, x2, x3, x4, x5, _, _ = _solve6(
            a00, a10, a11, a20, a21, a22, a30, a31, a32, a33, a40, a41, a42, a43, a44,
            a50, a51, a52, a53, a54, a55, f0, f1, f2, f3, f4, f5,
        )  # fmt: skip
        dy[7 * L + ln] = x0
        dy[8 * L + ln] = x1
        dy[9 * L + ln] = x2
        dy[10 * L + ln] = x3
        dy[11 * L + ln] = x4
        dy[12 * L + ln] = x5
        dy[0 * L + ln] = y[7 * L + ln]
        dy[1 * L + ln] = y[8 * L + ln]
        dy[2 * L + ln] = y[9 * L + ln]
        dq0, dq1, dq2, dq3 = quat_rate(
            y[3 * L + ln], y[4 * L + ln], y[5 * L + ln], y[6 * L + ln], wx, wy, wz
        )
        dy[3 * L + ln] = dq0
        dy[4 * L + ln] = dq1
        dy[5 * L + ln] = dq2
        dy[6 * L + ln] = dq3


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
            ex, ey, ez, length, ux, uy, uz = cable_vector(
                _rows(sc, ln), y[0 * L + ln], y[1 * L + ln], y[2 * L + ln],
                pa[i, 0, ln], pa[i, 1, ln], pa[i, 2, ln], fa[i, 0, ln], fa[i, 1, ln], fa[i, 2, ln],
            )  # fmt: skip
            j0, j1, j2, j3, j4, j5 = jacobian_row(ex, ey, ez, ux, uy, uz)
            rate = twist_rate(
                j0, j1, j2, j3, j4, j5, y[7 * L + ln], y[8 * L + ln], y[9 * L + ln],
                y[10 * L + ln], y[11 * L + ln], y[12 * L + ln],
            )  # fmt: skip
            j = i * L + ln
            raw = tau_ff[j] + kp * (length - length_d[j]) + kd * (rate - rate_d[j])
            t = min(max(raw, tmin), tmax)
            clips[ln] += np.int64(t != raw)
            tau[j] = t
