"""The controller's side of a control update on a block of lanes (:mod:`cdrpm_ref.kernels.lanes`).

Steps 2 and 3 of the PD law of :mod:`cdrpm_ref.kernels.batch`: desired lengths and rates, inverse
dynamics of the controller's model and Pott's closed form, clipped, with the infeasibility
flag. Lanes are samples with their own control geometries at one desired state, or control
instants of one shared geometry (:func:`_tables`). The normal equations are solved by the
unrolled Cholesky; the rare lanes whose normal equations are near singular take the truncated
SVD pseudo-inverse (:func:`_pinv_lane`) after the vector loops.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from cdrpm_ref.kernels.lanes import (
    _ACC,
    _M,
    _OK,
    _R,
    _ROWS,
    _W,
    _X,
    L,
    _rotations_block,
    _rows,
    _solve6,
)
from cdrpm_ref.kernels.sample import (
    _jit,
    _jit_parallel,
    cable_coefficients,
    cable_force,
    cable_motion,
    cable_vector,
    cross,
    inertia_entries,
    jacobian_row,
    sym_times,
    twist_rate,
)
from cdrpm_ref.rigid.dynamics import STATE_SIZE
from cdrpm_ref.rigid.force_distribution import DEFAULT_TOL
from cdrpm_ref.rotation import Array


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
    geometry and desired state (steps 2 and 3 of :mod:`cdrpm_ref.kernels.batch`).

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
            :data:`cdrpm_ref.rigid.force_distribution.DEFAULT_TOL` (an infeasible update), else 0.
        jac: (6 n LANES,) scratch: the Jacobian rows.
        sc: (_ROWS LANES,) scratch.
    """
    n = fa.shape[0]
    _rotations_block(yd, sc)
    coefficients = cable_coefficients(rho, kappa)
    # accumulators: F (3), M (3), the Gram matrix J^T J (21, lower triangle row by row)
    for j in range(_ACC * L, (_ACC + 27) * L):
        sc[j] = 0.0
    for i in range(n):
        for ln in range(L):
            vx, vy, vz = yd[7 * L + ln], yd[8 * L + ln], yd[9 * L + ln]
            wx, wy, wz = yd[10 * L + ln], yd[11 * L + ln], yd[12 * L + ln]
            ex, ey, ez, length, ux, uy, uz = cable_vector(
                _rows(sc, ln), yd[0 * L + ln], yd[1 * L + ln], yd[2 * L + ln],
                pa[i, 0, ln], pa[i, 1, ln], pa[i, 2, ln], fa[i, 0, ln], fa[i, 1, ln], fa[i, 2, ln],
            )  # fmt: skip
            j0, j1, j2, jx, jy, jz = jacobian_row(ex, ey, ez, ux, uy, uz)
            length_d[i * L + ln] = length
            rate_d[i * L + ln] = twist_rate(j0, j1, j2, jx, jy, jz, vx, vy, vz, wx, wy, wz)
            b = i * 6 * L + ln
            jac[b + 0 * L] = ux
            jac[b + 1 * L] = uy
            jac[b + 2 * L] = uz
            jac[b + 3 * L] = jx
            jac[b + 4 * L] = jy
            jac[b + 5 * L] = jz
            qx, qy, qz, rate, px, py, pz = cable_motion(
                ex, ey, ez, ux, uy, uz, vx, vy, vz, wx, wy, wz
            )
            # s'' = a + alpha x E + omega x (omega x E)
            alx, aly, alz = cross(ad[3 * L + ln], ad[4 * L + ln], ad[5 * L + ln], ex, ey, ez)
            cx, cy, cz = cross(wx, wy, wz, qx, qy, qz)
            _, _, bx, by, bz = cable_force(
                coefficients, rho, 0.0, length, ux, uy, uz, rate, px, py, pz,
                ad[0 * L + ln] + alx + cx, ad[1 * L + ln] + aly + cy, ad[2 * L + ln] + alz + cz,
            )  # fmt: skip
            # force of the cable on the platform with tau = 0: -b_i
            bix, biy, biz = -bx, -by, -bz
            tx, ty, tz = cross(ex, ey, ez, bix, biy, biz)
            a = _ACC * L + ln
            sc[a + 0 * L] += bix
            sc[a + 1 * L] += biy
            sc[a + 2 * L] += biz
            sc[a + 3 * L] += tx
            sc[a + 4 * L] += ty
            sc[a + 5 * L] += tz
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
        ia = inertia_entries(_rows(sc, ln), inertia)
        wx, wy, wz = yd[10 * L + ln], yd[11 * L + ln], yd[12 * L + ln]
        lx, ly, lz = sym_times(ia, wx, wy, wz)
        ix, iy, iz = sym_times(ia, ad[3 * L + ln], ad[4 * L + ln], ad[5 * L + ln])
        gx_, gy_, gz_ = cross(wx, wy, wz, lx, ly, lz)
        a = _ACC * L + ln
        sc[(_W + 0) * L + ln] = mass * ad[0 * L + ln] - gx - sc[a + 0 * L]
        sc[(_W + 1) * L + ln] = mass * ad[1 * L + ln] - gy - sc[a + 1 * L]
        sc[(_W + 2) * L + ln] = mass * ad[2 * L + ln] - gz - sc[a + 2 * L]
        sc[(_W + 3) * L + ln] = ix + gx_ - sc[a + 3 * L]
        sc[(_W + 4) * L + ln] = iy + gy_ - sc[a + 4 * L]
        sc[(_W + 5) * L + ln] = iz + gz_ - sc[a + 5 * L]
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
