"""Compiled per-sample kernels: one plant state at a time, and the controller's side.

The equations are those of :class:`cdrpm_ref.rigid.dynamics.Model`, written per sample with scalar
temporaries so that numba compiles them to straight-line code with no allocation in a time
loop. Two rearrangements of the algebra, exact in real arithmetic, save work (results equal
``Model``'s to roundoff, not bit for bit):

* ``rho L_i P_i = (m_i / 3) I + c_i u_i u_i^T`` with ``m_i = rho L_i`` and
  ``c_i = m_i (kappa - 1/3)``, so the cables' part of the mass matrix is that of a point mass
  ``m_i / 3`` at each B_i plus ``c_i j_i^T j_i`` with ``j_i = [u_i, E_i x u_i]`` the row of
  the Jacobian: ``[[(m/3) I + c u u^T, -(m/3) [E]x + c u (E x u)^T], [sym,
  (m/3) (|E|^2 I - E E^T) + c (E x u)(E x u)^T]]``;
* the 6x6 mass matrix, symmetric positive definite, is solved by Cholesky (and so is the
  controller's Pott closed form in :mod:`cdrpm_ref.kernels.control`, ``W^+ = W^T (W W^T)^-1``,
  falling back to an SVD pseudo-inverse when ``W W^T`` is near singular: smallest Cholesky
  pivot below 1e-8 of its largest diagonal entry, W's condition number above about 1e4, where
  the normal equations would lose more than 1e-8 relative).

The per-cable and per-sample terms (the cable vector, its length and unit vector, the
Jacobian row, the cable's pull and inertia, its part of the mass matrix, the platform's
Newton–Euler right-hand side, the quaternion rate) are inlined scalar functions
(``inline="always"``) written once here; the scalar kernel below, the block kernels of
:mod:`cdrpm_ref.kernels.lanes` and :mod:`cdrpm_ref.kernels.control` and the Pinocchio engine's
stages call them, so every layout runs the same operations in the same order.

Public: :func:`derivative`, :func:`rk4_step_numba` and :func:`rk4_run_numba` (a fixed-step run
of one state under held tensions), re-exported by :mod:`cdrpm_ref.kernels.closed_loop`, whose block
kernel does the same arithmetic on blocks of samples. Functions are cached on disk
(``cache=True``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cdrpm_ref.rigid.dynamics import STATE_SIZE
from cdrpm_ref.rotation import Array, unit_quat_rows

# cache on disk; FMA contraction allowed (roundoff-level), no other fast-math; division by zero
# gives inf/nan as in numpy rather than an exception
_jit = njit(cache=True, fastmath={"contract"}, error_model="numpy", boundscheck=False)
_jit_inline = njit(
    cache=True, fastmath={"contract"}, error_model="numpy", boundscheck=False, inline="always"
)
_jit_parallel = njit(
    cache=True, fastmath={"contract"}, error_model="numpy", boundscheck=False, parallel=True
)


# ======================================================================= per sample
#: :func:`cdrpm_ref.rotation.unit_quat_rows` compiled and inlined into the kernels: the rows
#: of the rotation B -> A of a unit quaternion ``[w, x, y, z]``, a tuple of three 3-tuples.
quat_rows = _jit_inline(unit_quat_rows)


# ================================================================ per cable, per sample
# The terms of one cable and of the platform, written once as inlined scalar functions: the
# scalar kernel below, the block kernels of cdrpm_ref.kernels.lanes and cdrpm_ref.kernels.control
# and the Pinocchio engine's stages call them with scalars, so every layout runs the same
# operations in the same order. Vectors are passed and returned as their three components.

#: 1/3, a compile-time constant of the kernels.
THIRD = 1.0 / 3.0


@_jit_inline
def cross(
    ax: float, ay: float, az: float, bx: float, by: float, bz: float
) -> tuple[float, float, float]:
    """``a x b`` (units the product of a's and b's, in their common frame)."""
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@_jit_inline
def rotate(
    rows: tuple[tuple[float, float, float], ...], px: float, py: float, pz: float
) -> tuple[float, float, float]:
    """``R p`` for the rows of a rotation (as :data:`quat_rows` gives them): a platform anchor
    e_i in B [m] to E_i = R e_i in A."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rows
    return (
        r00 * px + r01 * py + r02 * pz,
        r10 * px + r11 * py + r12 * pz,
        r20 * px + r21 * py + r22 * pz,
    )


@_jit_inline
def rotate_back(
    rows: tuple[tuple[float, float, float], ...], px: float, py: float, pz: float
) -> tuple[float, float, float]:
    """``R^T p`` for the rows of a rotation B -> A: a vector in A to B."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rows
    return rotate(((r00, r10, r20), (r01, r11, r21), (r02, r12, r22)), px, py, pz)


@_jit_inline
def unit_vector(sx: float, sy: float, sz: float) -> tuple[float, float, float, float]:
    """Length [m] and unit vector of a cable vector ``s`` [m] (any frame): ``(|s|, s / |s|)``,
    one division."""
    length = np.sqrt(sx * sx + sy * sy + sz * sz)
    inv = 1.0 / length
    return length, sx * inv, sy * inv, sz * inv


@_jit_inline
def cable_vector(
    rows: tuple[tuple[float, float, float], ...],
    gx: float,
    gy: float,
    gz: float,
    px: float,
    py: float,
    pz: float,
    ax: float,
    ay: float,
    az: float,
) -> tuple[float, float, float, float, float, float, float]:
    """Cable i at the pose ``(g, R)``: ``E_i = R e_i`` [m], the length ``L_i = |s_i|`` [m] of
    ``s_i = g + E_i - a_i`` (A_i to B_i) and its unit vector ``u_i``, all in A; the platform
    anchor ``p = e_i`` in B, the frame anchor ``a = a_i`` and G ``g`` in A [m]. Returns
    ``(E, L, u)``."""
    ex, ey, ez = rotate(rows, px, py, pz)
    length, ux, uy, uz = unit_vector(gx + ex - ax, gy + ey - ay, gz + ez - az)
    return ex, ey, ez, length, ux, uy, uz


@_jit_inline
def jacobian_row(
    ex: float, ey: float, ez: float, ux: float, uy: float, uz: float
) -> tuple[float, float, float, float, float, float]:
    """Row i of the Jacobian ``dL_i/dt = j_i [v; omega]``: ``j_i = [u_i, E_i x u_i]`` (u
    dimensionless, E [m], frame A)."""
    jx, jy, jz = cross(ex, ey, ez, ux, uy, uz)
    return ux, uy, uz, jx, jy, jz


@_jit_inline
def twist_rate(
    j0: float,
    j1: float,
    j2: float,
    j3: float,
    j4: float,
    j5: float,
    vx: float,
    vy: float,
    vz: float,
    wx: float,
    wy: float,
    wz: float,
) -> float:
    """``j [v; omega]`` [m/s]: a Jacobian row (:func:`jacobian_row`) times the platform's twist
    (v [m/s], omega [rad/s], in A)."""
    return j0 * vx + j1 * vy + j2 * vz + j3 * wx + j4 * wy + j5 * wz


@_jit_inline
def cable_motion(
    ex: float,
    ey: float,
    ez: float,
    ux: float,
    uy: float,
    uz: float,
    vx: float,
    vy: float,
    vz: float,
    wx: float,
    wy: float,
    wz: float,
) -> tuple[float, float, float, float, float, float, float]:
    """The motion of cable i's end B_i (frame A): ``q = omega x E_i`` [m/s], the rate ``dL_i/dt
    = (v + q) . u_i`` [m/s] and the velocity across the cable ``p = v + q - (dL/dt) u_i``
    [m/s]. Returns ``(q, dL/dt, p)``."""
    qx, qy, qz = cross(wx, wy, wz, ex, ey, ez)
    sdx, sdy, sdz = vx + qx, vy + qy, vz + qz
    rate = sdx * ux + sdy * uy + sdz * uz
    return qx, qy, qz, rate, sdx - rate * ux, sdy - rate * uy, sdz - rate * uz


@_jit_inline
def cable_coefficients(rho: float, kappa: float) -> tuple[float, float, float, float]:
    """The cable model's constants: ``kappa - 1/3``, ``(1 - kappa) rho``, ``(kappa - 1/2) rho``
    [kg/m] and ``rho / 3`` [kg/m], for :func:`cable_force` (rho [kg/m])."""
    return kappa - THIRD, (1.0 - kappa) * rho, (kappa - 0.5) * rho, rho * THIRD


@_jit_inline
def cable_force(
    coefficients: tuple[float, float, float, float],
    rho: float,
    tension: float,
    length: float,
    ux: float,
    uy: float,
    uz: float,
    rate: float,
    px: float,
    py: float,
    pz: float,
    ax: float,
    ay: float,
    az: float,
) -> tuple[float, float, float, float, float]:
    """The cable's pull and inertia on the platform, without its weight (frame A).

    ``b_i = (tau_i + axial + c_i u.a) u_i + (m_i / 3) a + (rho / 3) (dL/dt) p``, with ``m_i =
    rho L_i`` [kg], ``c_i = m_i (kappa - 1/3)`` [kg] and ``axial = (1 - kappa) rho (dL/dt)^2 +
    (kappa - 1/2) rho |p|^2`` [N]; the platform feels ``-b_i``. ``a`` [m/s^2] is the
    acceleration of B_i that the terms use: ``omega x (omega x E_i)`` in the plant's right-hand
    side (the rest of it is solved for through the mass matrix), the whole ``dv + alpha x E_i +
    omega x (omega x E_i)`` in inverse dynamics. ``coefficients`` from
    :func:`cable_coefficients`; tension [N], length [m], rate [m/s], ``p`` from
    :func:`cable_motion`. Returns ``(m_i / 3, c_i, b_i)``.
    """
    kc, ka, kb, rho3 = coefficients
    m = rho * length
    mt = m * THIRD
    c = m * kc
    axial = ka * rate * rate + kb * (px * px + py * py + pz * pz)
    hr = rho3 * rate
    ta = tension + axial + c * (ux * ax + uy * ay + uz * az)
    return (
        mt,
        c,
        ta * ux + mt * ax + hr * px,
        ta * uy + mt * ay + hr * py,
        ta * uz + mt * az + hr * pz,
    )


@_jit_inline
def mass_terms(
    mt: float,
    c: float,
    ex: float,
    ey: float,
    ez: float,
    ux: float,
    uy: float,
    uz: float,
    jx: float,
    jy: float,
    jz: float,
) -> tuple[float, ...]:
    """Cable i's part of the 6x6 mass matrix as the 32 sums :func:`mass_matrix` takes:
    ``m/3``, ``(m/3) E`` (3), ``(m/3) E E^T`` (xx yy zz xy xz yz), ``(m/3) |E|^2``, ``c u u^T``
    (xx yy zz xy xz yz), ``c u (E x u)^T`` (9, row-major) and ``c (E x u)(E x u)^T`` (xx yy zz xy
    xz yz); ``mt = m_i / 3`` and ``c_i`` [kg] from :func:`cable_force`, E [m], u, ``j = E x u``
    [m], frame A (module docstring for the rearrangement)."""
    cux, cuy, cuz = c * ux, c * uy, c * uz
    cjx, cjy, cjz = c * jx, c * jy, c * jz
    return (
        mt, mt * ex, mt * ey, mt * ez,
        mt * ex * ex, mt * ey * ey, mt * ez * ez, mt * ex * ey, mt * ex * ez, mt * ey * ez,
        mt * (ex * ex + ey * ey + ez * ez),
        cux * ux, cuy * uy, cuz * uz, cux * uy, cux * uz, cuy * uz,
        cux * jx, cux * jy, cux * jz, cuy * jx, cuy * jy, cuy * jz, cuz * jx, cuz * jy, cuz * jz,
        cjx * jx, cjy * jy, cjz * jz, cjx * jy, cjx * jz, cjy * jz,
    )  # fmt: skip


@_jit_inline
def rotation_rows(w: float, x: float, y: float, z: float) -> tuple[tuple[float, float, float], ...]:
    """Rows of the rotation B -> A of the quaternion ``[w, x, y, z]``, normalised here."""
    inv = 1.0 / np.sqrt(w * w + x * x + y * y + z * z)
    return quat_rows(w * inv, x * inv, y * inv, z * inv)


@_jit_inline
def inertia_entries(
    rows: tuple[tuple[float, float, float], ...], inertia: Array
) -> tuple[float, float, float, float, float, float]:
    """Entries 00 01 02 11 12 22 of ``R I R^T`` [kg m^2] (symmetric) for the rows of the
    rotation B -> A and the (3, 3) inertia about G in B."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rows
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
def sym_times(
    ia: tuple[float, float, float, float, float, float], x: float, y: float, z: float
) -> tuple[float, float, float]:
    """``I x`` for a symmetric 3x3 ``I`` given as its entries 00 01 02 11 12 22
    (:func:`inertia_entries`): the angular momentum ``I_A omega`` [kg m^2/s], or ``I_A alpha``."""
    i00, i01, i02, i11, i12, i22 = ia
    return i00 * x + i01 * y + i02 * z, i01 * x + i11 * y + i12 * z, i02 * x + i12 * y + i22 * z


@_jit_inline
def mass_matrix(
    mass: float, ia: tuple[float, float, float, float, float, float], m: tuple[float, ...]
) -> tuple[float, ...]:
    """Lower triangle (row by row, 21 entries) of the 6x6 mass matrix [kg, kg m, kg m^2] of
    the platform and its cables in A: the platform's ``diag(mass I, I_A)`` (``ia`` from
    :func:`inertia_entries`) plus the 32 sums of :func:`mass_terms` over the cables, ``m``:
    ``[[(m/3) I + c u u^T, -(m/3) [E]x + c u j^T], [sym, (m/3) (|E|^2 I - E E^T) + c j j^T]]``."""
    ia00, ia01, ia02, ia11, ia12, ia22 = ia
    mt0 = mass + m[0]
    return (
        mt0 + m[11],
        m[14], mt0 + m[12],
        m[15], m[16], mt0 + m[13],
        m[17], -m[3] + m[20], m[2] + m[23], ia00 + m[10] - m[4] + m[26],
        m[3] + m[18], m[21], -m[1] + m[24], ia01 - m[7] + m[29], ia11 + m[10] - m[5] + m[27],
        -m[2] + m[19], m[1] + m[22], m[25], ia02 - m[8] + m[30], ia12 - m[9] + m[31],
        ia22 + m[10] - m[6] + m[28],
    )  # fmt: skip


@_jit_inline
def platform_rhs(
    mass: float,
    gravity: Array,
    wrench: Array,
    ia: tuple[float, float, float, float, float, float],
    wx: float,
    wy: float,
    wz: float,
    bx: float,
    by: float,
    bz: float,
    tx: float,
    ty: float,
    tz: float,
) -> tuple[float, float, float, float, float, float]:
    """The Newton–Euler right-hand side of the platform in A (the mass matrix times ``[dv;
    alpha]``): ``[w_F + mass g - sum b_i; w_M - omega x I_A omega - sum E_i x b_i]`` [N; N m],
    with the disturbance ``wrench`` (6,) at G [N; N m], gravity (3,) [m/s^2], ``ia`` from
    :func:`inertia_entries`, omega [rad/s] and the cable sums ``b``, ``t`` of
    :func:`cable_force` [N, N m]."""
    lx, ly, lz = sym_times(ia, wx, wy, wz)
    gx, gy, gz = cross(wx, wy, wz, lx, ly, lz)
    return (
        wrench[0] + mass * gravity[0] - bx,
        wrench[1] + mass * gravity[1] - by,
        wrench[2] + mass * gravity[2] - bz,
        wrench[3] - gx - tx,
        wrench[4] - gy - ty,
        wrench[5] - gz - tz,
    )


@_jit_inline
def quat_rate(
    qw: float, qx: float, qy: float, qz: float, wx: float, wy: float, wz: float
) -> tuple[float, float, float, float]:
    """``dq/dt = 1/2 [0, omega] * q`` [1/s] of the quaternion ``[w, x, y, z]`` (B -> A) under
    omega [rad/s] in A."""
    return (
        -0.5 * (wx * qx + wy * qy + wz * qz),
        0.5 * (qw * wx + wy * qz - wz * qy),
        0.5 * (qw * wy + wz * qx - wx * qz),
        0.5 * (qw * wz + wx * qy - wy * qx),
    )


@_jit
def _cholesky_solve6(a: Array, b: Array) -> bool:
    """Solve ``a x = b`` in place (b <- x) for a (6, 6) symmetric positive definite ``a``
    (its lower triangle overwritten by the Cholesky factor, the diagonal by the factor's
    reciprocal diagonal). False if a pivot is not positive."""
    for j in range(6):
        d = a[j, j]
        for k in range(j):
            d -= a[j, k] * a[j, k]
        if not d > 0.0:
            return False
        r = 1.0 / np.sqrt(d)
        a[j, j] = r
        for i in range(j + 1, 6):
            v = a[i, j]
            for k in range(j):
                v -= a[i, k] * a[j, k]
            a[i, j] = v * r
    for i in range(6):
        v = b[i]
        for k in range(i):
            v -= a[i, k] * b[k]
        b[i] = v * a[i, i]
    for i in range(5, -1, -1):
        v = b[i]
        for k in range(i + 1, 6):
            v -= a[k, i] * b[k]
        b[i] = v * a[i, i]
    return True


@_jit_inline
def _rotation(y: Array, rot: Array) -> tuple[tuple[float, float, float], ...]:
    """Rotation B -> A of the quaternion ``y[3:7]`` (normalised here): its rows, also written
    into (3, 3) ``rot``."""
    rows = rotation_rows(y[3], y[4], y[5], y[6])
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rows
    rot[0, 0], rot[0, 1], rot[0, 2] = r00, r01, r02
    rot[1, 0], rot[1, 1], rot[1, 2] = r10, r11, r12
    rot[2, 0], rot[2, 1], rot[2, 2] = r20, r21, r22
    return rows


@_jit_inline
def _add(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, ...]:
    """Entry by entry ``a + b`` of two 38-tuples: the sums over the cables of
    :func:`derivative` (``b_i`` (3), ``E_i x b_i`` (3), :func:`mass_terms` (32))."""
    return (
        a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5],
        a[6] + b[6], a[7] + b[7], a[8] + b[8], a[9] + b[9], a[10] + b[10], a[11] + b[11],
        a[12] + b[12], a[13] + b[13], a[14] + b[14], a[15] + b[15], a[16] + b[16],
        a[17] + b[17], a[18] + b[18], a[19] + b[19], a[20] + b[20], a[21] + b[21],
        a[22] + b[22], a[23] + b[23], a[24] + b[24], a[25] + b[25], a[26] + b[26],
        a[27] + b[27], a[28] + b[28], a[29] + b[29], a[30] + b[30], a[31] + b[31],
        a[32] + b[32], a[33] + b[33], a[34] + b[34], a[35] + b[35], a[36] + b[36],
        a[37] + b[37],
    )  # fmt: skip


@_jit
def derivative(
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
    rot: Array,
    inertia_a: Array,
    mm: Array,
    weight: float,
) -> None:
    """Explicit right-hand side ``dy/dt`` (13,) of one plant state, as ``Model.derivative``.

    Args:
        fa: (n, 3) frame anchors a_i in A [m].
        pa: (n, 3) platform anchors e_i in B about G [m].
        mass: platform mass [kg].
        inertia: (3, 3) inertia about G in B [kg m^2].
        rho: cable density [kg/m].
        kappa: axial effective-mass factor (1/2 stretching, 1 inextensible).
        gravity: (3,) [m/s^2] in A.
        y: (13,) state, frame A.
        tensions: (n,) [N].
        wrench: (6,) disturbance ``[F; torque]`` at G in A [N; N m].
        dy: (13,) output.
        rot: (3, 3) scratch.
        inertia_a: (3, 3) scratch.
        mm: (6, 6) scratch.
        weight: 1.0 when the cables' weight acts (``Robot.cable_weight``), 0.0 otherwise.
    """
    rows = _rotation(y, rot)
    ia = inertia_entries(rows, inertia)
    ia00, ia01, ia02, ia11, ia12, ia22 = ia
    inertia_a[0, 0], inertia_a[1, 1], inertia_a[2, 2] = ia00, ia11, ia22
    inertia_a[0, 1] = inertia_a[1, 0] = ia01
    inertia_a[0, 2] = inertia_a[2, 0] = ia02
    inertia_a[1, 2] = inertia_a[2, 1] = ia12
    coefficients = cable_coefficients(rho, kappa)
    grx, gry, grz = gravity[0], gravity[1], gravity[2]
    vx, vy, vz = y[7], y[8], y[9]
    wx, wy, wz = y[10], y[11], y[12]
    sums: tuple[float, ...] = (0.0,) * 38  # sum b_i, sum E_i x b_i, sum of mass_terms
    for i in range(fa.shape[0]):
        ex, ey, ez, length, ux, uy, uz = cable_vector(
            rows, y[0], y[1], y[2], pa[i, 0], pa[i, 1], pa[i, 2], fa[i, 0], fa[i, 1], fa[i, 2]
        )
        qx, qy, qz, rate, px, py, pz = cable_motion(ex, ey, ez, ux, uy, uz, vx, vy, vz, wx, wy, wz)
        cx, cy, cz = cross(wx, wy, wz, qx, qy, qz)  # centripetal omega x (omega x E)
        mt, c, bix, biy, biz = cable_force(
            coefficients, rho, tensions[i], length, ux, uy, uz, rate, px, py, pz, cx, cy, cz
        )
        if weight != 0.0:
            # minus the weight's part of F_Bi: (m / 2) (g + (g . u) u)
            wm = 0.5 * weight * (rho * length)
            gu = grx * ux + gry * uy + grz * uz
            bix -= wm * (grx + gu * ux)
            biy -= wm * (gry + gu * uy)
            biz -= wm * (grz + gu * uz)
        _, _, _, jx, jy, jz = jacobian_row(ex, ey, ez, ux, uy, uz)
        tx, ty, tz = cross(ex, ey, ez, bix, biy, biz)
        sums = _add(
            sums,
            (bix, biy, biz, tx, ty, tz) + mass_terms(mt, c, ex, ey, ez, ux, uy, uz, jx, jy, jz),
        )
    (a00, a10, a11, a20, a21, a22, a30, a31, a32, a33, a40, a41, a42, a43, a44,
     a50, a51, a52, a53, a54, a55) = mass_matrix(mass, ia, sums[6:])  # fmt: skip
    mm[0, 0], mm[1, 1], mm[2, 2], mm[3, 3], mm[4, 4], mm[5, 5] = a00, a11, a22, a33, a44, a55
    mm[1, 0] = mm[0, 1] = a10
    mm[2, 0] = mm[0, 2] = a20
    mm[2, 1] = mm[1, 2] = a21
    mm[3, 0] = mm[0, 3] = a30
    mm[3, 1] = mm[1, 3] = a31
    mm[3, 2] = mm[2, 3] = a32
    mm[4, 0] = mm[0, 4] = a40
    mm[4, 1] = mm[1, 4] = a41
    mm[4, 2] = mm[2, 4] = a42
    mm[4, 3] = mm[3, 4] = a43
    mm[5, 0] = mm[0, 5] = a50
    mm[5, 1] = mm[1, 5] = a51
    mm[5, 2] = mm[2, 5] = a52
    mm[5, 3] = mm[3, 5] = a53
    mm[5, 4] = mm[4, 5] = a54
    bx, by, bz, tx, ty, tz = sums[:6]
    dy[7], dy[8], dy[9], dy[10], dy[11], dy[12] = platform_rhs(
        mass, gravity, wrench, ia, wx, wy, wz, bx, by, bz, tx, ty, tz
    )
    if not _cholesky_solve6(mm, dy[7:13]):
        for i in range(7, 13):
            dy[i] = np.nan
    dy[0], dy[1], dy[2] = vx, vy, vz
    dy[3], dy[4], dy[5], dy[6] = quat_rate(y[3], y[4], y[5], y[6], wx, wy, wz)


@_jit
def _rk4_step(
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
    rot: Array,
    inertia_a: Array,
    mm: Array,
    weight: float,
) -> None:
    """One RK4 step of ``y`` in place, quaternion renormalised; ``work`` is (3, 13) scratch;
    ``weight`` as in :func:`derivative`."""
    k, yt, acc = work[0], work[1], work[2]
    derivative(
        fa, pa, mass, inertia, rho, kappa, gravity, y, tensions, wrench, k, rot, inertia_a, mm,
        weight,
    )  # fmt: skip
    for j in range(STATE_SIZE):
        acc[j] = k[j]
        yt[j] = y[j] + 0.5 * h * k[j]
    derivative(
        fa, pa, mass, inertia, rho, kappa, gravity, yt, tensions, wrench, k, rot, inertia_a, mm,
        weight,
    )  # fmt: skip
    for j in range(STATE_SIZE):
        acc[j] += 2.0 * k[j]
        yt[j] = y[j] + 0.5 * h * k[j]
    derivative(
        fa, pa, mass, inertia, rho, kappa, gravity, yt, tensions, wrench, k, rot, inertia_a, mm,
        weight,
    )  # fmt: skip
    for j in range(STATE_SIZE):
        acc[j] += 2.0 * k[j]
        yt[j] = y[j] + h * k[j]
    derivative(
        fa, pa, mass, inertia, rho, kappa, gravity, yt, tensions, wrench, k, rot, inertia_a, mm,
        weight,
    )  # fmt: skip
    for j in range(STATE_SIZE):
        y[j] = y[j] + (h / 6.0) * (acc[j] + k[j])
    norm = np.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + y[6] * y[6])
    for j in range(3, 7):
        y[j] /= norm


@_jit
def _scratch() -> tuple[Array, Array, Array, Array]:
    return np.empty((3, STATE_SIZE)), np.empty((3, 3)), np.empty((3, 3)), np.empty((6, 6))


def rk4_step_numba(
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
    weight: float,
) -> Array:
    """One classical RK4 step of one plant state (cable inertia included), as
    ``cdrpm_ref.rigid.integrate.rk4_step`` followed by the quaternion's renormalisation:
    :func:`rk4_run_numba` of one step, called from Python.

    Args:
        fa: (n, 3) frame anchors a_i in A [m].
        pa: (n, 3) platform anchors e_i in B about G [m].
        mass: platform mass [kg].
        inertia: (3, 3) inertia about G in B [kg m^2].
        rho: cable density [kg/m].
        kappa: axial effective-mass factor (1/2 stretching, 1 inextensible).
        gravity: (3,) [m/s^2] in A.
        y: (13,) state, frame A (not changed).
        h: step [s].
        tensions: (n,) held tensions [N].
        wrench: (6,) held disturbance at G in A [N; N m].
        weight: 1.0 when the cables' weight acts (``Robot.cable_weight``), 0.0 otherwise.

    Returns:
        (13,) the state after the step.
    """
    return rk4_run_numba(
        fa, pa, mass, inertia, rho, kappa, gravity, y, h, tensions, wrench, 1, weight
    )


@_jit
def rk4_run_numba(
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
    steps: int,
    weight: float,
) -> Array:
    """``steps`` classical RK4 steps, each renormalising the quaternion, under held inputs
    (a fixed-step open-loop run without a call per step); returns the final (13,) state.
    Arguments as :func:`rk4_step_numba`."""
    work, rot, inertia_a, mm = _scratch()
    out = y.copy()
    for _ in range(steps):
        _rk4_step(
            fa,
            pa,
            mass,
            inertia,
            rho,
            kappa,
            gravity,
            out,
            h,
            tensions,
            wrench,
            work,
            rot,
            inertia_a,
            mm,
            weight,
        )
    return out
