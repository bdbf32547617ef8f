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


@_jit_inline
def _rotation(y: Array, rot: Array) -> None:
    """Rotation B -> A of the quaternion ``y[3:7]`` (normalised here) into (3, 3) ``rot``."""
    w, x, yy, z = y[3], y[4], y[5], y[6]
    inv = 1.0 / np.sqrt(w * w + x * x + yy * yy + z * z)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = quat_rows(
        w * inv, x * inv, yy * inv, z * inv
    )
    rot[0, 0], rot[0, 1], rot[0, 2] = r00, r01, r02
    rot[1, 0], rot[1, 1], rot[1, 2] = r10, r11, r12
    rot[2, 0], rot[2, 1], rot[2, 2] = r20, r21, r22


@_jit_inline
def _inertia_world(rot: Array, inertia: Array, out: Array) -> None:
    """``R I_B R^T`` [kg m^2] into (3, 3) ``out`` (symmetric: the upper triangle is
    computed and mirrored)."""
    for i in range(3):
        a0 = rot[i, 0] * inertia[0, 0] + rot[i, 1] * inertia[1, 0] + rot[i, 2] * inertia[2, 0]
        a1 = rot[i, 0] * inertia[0, 1] + rot[i, 1] * inertia[1, 1] + rot[i, 2] * inertia[2, 1]
        a2 = rot[i, 0] * inertia[0, 2] + rot[i, 1] * inertia[1, 2] + rot[i, 2] * inertia[2, 2]
        for j in range(i, 3):
            v = a0 * rot[j, 0] + a1 * rot[j, 1] + a2 * rot[j, 2]
            out[i, j] = v
            out[j, i] = v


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
def _derivative_inline(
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
    """Body of :func:`derivative`, inlined into the RK4 step."""
    n = fa.shape[0]
    _rotation(y, rot)
    _inertia_world(rot, inertia, inertia_a)
    third = 1.0 / 3.0
    kc = kappa - third
    ka = (1.0 - kappa) * rho
    kb = (kappa - 0.5) * rho
    rho3 = rho * third
    gx, gy, gz = y[0], y[1], y[2]
    grx, gry, grz = gravity[0], gravity[1], gravity[2]
    vx, vy, vz = y[7], y[8], y[9]
    wx, wy, wz = y[10], y[11], y[12]
    # accumulators: mass matrix blocks and right-hand side
    m3 = 0.0  # sum m_i / 3
    mex = mey = mez = 0.0  # sum (m_i / 3) E_i
    pxx = pyy = pzz = pxy = pxz = pyz = 0.0  # sum (m_i / 3) E E^T
    pe2 = 0.0  # sum (m_i / 3) |E|^2
    cuxx = cuyy = cuzz = cuxy = cuxz = cuyz = 0.0  # sum c u u^T
    c00 = c01 = c02 = c10 = c11 = c12 = c20 = c21 = c22 = 0.0  # sum c u j^T
    jxx = jyy = jzz = jxy = jxz = jyz = 0.0  # sum c j j^T
    bx = by = bz = 0.0  # sum b_i
    tx = ty = tz = 0.0  # sum E_i x b_i
    for i in range(n):
        ex = rot[0, 0] * pa[i, 0] + rot[0, 1] * pa[i, 1] + rot[0, 2] * pa[i, 2]
        ey = rot[1, 0] * pa[i, 0] + rot[1, 1] * pa[i, 1] + rot[1, 2] * pa[i, 2]
        ez = rot[2, 0] * pa[i, 0] + rot[2, 1] * pa[i, 1] + rot[2, 2] * pa[i, 2]
        sx = gx + ex - fa[i, 0]
        sy = gy + ey - fa[i, 1]
        sz = gz + ez - fa[i, 2]
        length = np.sqrt(sx * sx + sy * sy + sz * sz)
        inv = 1.0 / length
        ux, uy, uz = sx * inv, sy * inv, sz * inv
        # w x E and the velocity of B_i
        qx = wy * ez - wz * ey
        qy = wz * ex - wx * ez
        qz = wx * ey - wy * ex
        sdx, sdy, sdz = vx + qx, vy + qy, vz + qz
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
        ta = tensions[i] + axial + c * uc
        # b_i = tau u + rho L P centripetal + h
        bix = ta * ux + mt * cx + hr * px
        biy = ta * uy + mt * cy + hr * py
        biz = ta * uz + mt * cz + hr * pz
        if weight != 0.0:
            # minus the weight's part of F_Bi: (m / 2) (g + (g . u) u)
            wm = 0.5 * weight * m
            gu = grx * ux + gry * uy + grz * uz
            bix -= wm * (grx + gu * ux)
            biy -= wm * (gry + gu * uy)
            biz -= wm * (grz + gu * uz)
        bx += bix
        by += biy
        bz += biz
        tx += ey * biz - ez * biy
        ty += ez * bix - ex * biz
        tz += ex * biy - ey * bix
        # mass matrix
        jx = ey * uz - ez * uy
        jy = ez * ux - ex * uz
        jz = ex * uy - ey * ux
        m3 += mt
        mex += mt * ex
        mey += mt * ey
        mez += mt * ez
        pxx += mt * ex * ex
        pyy += mt * ey * ey
        pzz += mt * ez * ez
        pxy += mt * ex * ey
        pxz += mt * ex * ez
        pyz += mt * ey * ez
        pe2 += mt * (ex * ex + ey * ey + ez * ez)
        cux, cuy, cuz = c * ux, c * uy, c * uz
        cuxx += cux * ux
        cuyy += cuy * uy
        cuzz += cuz * uz
        cuxy += cux * uy
        cuxz += cux * uz
        cuyz += cuy * uz
        c00 += cux * jx
        c01 += cux * jy
        c02 += cux * jz
        c10 += cuy * jx
        c11 += cuy * jy
        c12 += cuy * jz
        c20 += cuz * jx
        c21 += cuz * jy
        c22 += cuz * jz
        cjx, cjy, cjz = c * jx, c * jy, c * jz
        jxx += cjx * jx
        jyy += cjy * jy
        jzz += cjz * jz
        jxy += cjx * jy
        jxz += cjx * jz
        jyz += cjy * jz
    mt0 = mass + m3
    mm[0, 0] = mt0 + cuxx
    mm[1, 1] = mt0 + cuyy
    mm[2, 2] = mt0 + cuzz
    mm[0, 1] = mm[1, 0] = cuxy
    mm[0, 2] = mm[2, 0] = cuxz
    mm[1, 2] = mm[2, 1] = cuyz
    # top right: -(skew(sum (m/3) E)) + sum c u j^T
    mm[0, 3] = c00
    mm[0, 4] = mez + c01
    mm[0, 5] = -mey + c02
    mm[1, 3] = -mez + c10
    mm[1, 4] = c11
    mm[1, 5] = mex + c12
    mm[2, 3] = mey + c20
    mm[2, 4] = -mex + c21
    mm[2, 5] = c22
    for i in range(3):
        for j in range(3):
            mm[3 + j, i] = mm[i, 3 + j]
    mm[3, 3] = inertia_a[0, 0] + pe2 - pxx + jxx
    mm[4, 4] = inertia_a[1, 1] + pe2 - pyy + jyy
    mm[5, 5] = inertia_a[2, 2] + pe2 - pzz + jzz
    mm[3, 4] = mm[4, 3] = inertia_a[0, 1] - pxy + jxy
    mm[3, 5] = mm[5, 3] = inertia_a[0, 2] - pxz + jxz
    mm[4, 5] = mm[5, 4] = inertia_a[1, 2] - pyz + jyz
    lx = inertia_a[0, 0] * wx + inertia_a[0, 1] * wy + inertia_a[0, 2] * wz
    ly = inertia_a[1, 0] * wx + inertia_a[1, 1] * wy + inertia_a[1, 2] * wz
    lz = inertia_a[2, 0] * wx + inertia_a[2, 1] * wy + inertia_a[2, 2] * wz
    dy[7] = wrench[0] + mass * gravity[0] - bx
    dy[8] = wrench[1] + mass * gravity[1] - by
    dy[9] = wrench[2] + mass * gravity[2] - bz
    dy[10] = wrench[3] - (wy * lz - wz * ly) - tx
    dy[11] = wrench[4] - (wz * lx - wx * lz) - ty
    dy[12] = wrench[5] - (wx * ly - wy * lx) - tz
    if not _cholesky_solve6(mm, dy[7:13]):
        for i in range(7, 13):
            dy[i] = np.nan
    dy[0], dy[1], dy[2] = vx, vy, vz
    qw, qx_, qy_, qz_ = y[3], y[4], y[5], y[6]
    dy[3] = -0.5 * (wx * qx_ + wy * qy_ + wz * qz_)
    dy[4] = 0.5 * (qw * wx + wy * qz_ - wz * qy_)
    dy[5] = 0.5 * (qw * wy + wz * qx_ - wx * qz_)
    dy[6] = 0.5 * (qw * wz + wx * qy_ - wy * qx_)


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
    weight: float = 0.0,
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
    _derivative_inline(
        fa, pa, mass, inertia, rho, kappa, gravity, y, tensions, wrench, dy, rot, inertia_a, mm,
        weight,
    )  # fmt: skip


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
    _derivative_inline(
        fa, pa, mass, inertia, rho, kappa, gravity, y, tensions, wrench, k, rot, inertia_a, mm,
        weight,
    )  # fmt: skip
    for j in range(STATE_SIZE):
        acc[j] = k[j]
        yt[j] = y[j] + 0.5 * h * k[j]
    _derivative_inline(
        fa, pa, mass, inertia, rho, kappa, gravity, yt, tensions, wrench, k, rot, inertia_a, mm,
        weight,
    )  # fmt: skip
    for j in range(STATE_SIZE):
        acc[j] += 2.0 * k[j]
        yt[j] = y[j] + 0.5 * h * k[j]
    _derivative_inline(
        fa, pa, mass, inertia, rho, kappa, gravity, yt, tensions, wrench, k, rot, inertia_a, mm,
        weight,
    )  # fmt: skip
    for j in range(STATE_SIZE):
        acc[j] += 2.0 * k[j]
        yt[j] = y[j] + h * k[j]
    _derivative_inline(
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


@_jit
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
    weight: float = 0.0,
) -> Array:
    """One classical RK4 step of one plant state (cable inertia included), as
    ``cdrpm_ref.rigid.integrate.rk4_step`` followed by the quaternion's renormalisation.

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
    weight: float = 0.0,
) -> Array:
    """``steps`` RK4 steps of :func:`rk4_step_numba` under held inputs (a fixed-step open-loop
    run without a call per step); returns the final (13,) state."""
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
