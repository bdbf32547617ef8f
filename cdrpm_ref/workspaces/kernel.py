"""Compiled kernel of :mod:`cdrpm_ref.workspaces.geometric`: hyperplane margins, parallel over
poses.

Everything here works in the scaled wrench space of :mod:`cdrpm_ref.workspaces.geometric`: a wrench
``[F; M]`` at G in the fixed frame A [N; N m] is mapped to ``[F; M / moment_length]`` [N], and
the structure matrix to ``W~ = diag(1, 1, 1, 1/l, 1/l, 1/l) W`` (dimensionless: N of scaled
wrench per N of tension).

Per pose, the kernel

1. builds the columns ``w~_j = -[u_j; (E_j x u_j) / l]`` of ``W~`` (the structure matrix of
   :meth:`cdrpm_ref.Robot.structure_matrix`, scaled);
2. measures its rank: ``|r_66| / |r_11|`` of a Householder QR with column pivoting
   (Businger-Golub), the rank-revealing ratio that both workspace methods share;
3. for every set of 5 columns, computes the unit normal ``d`` of the hyperplane they span,
   by a Householder QR shared along the lexicographic tree of the sets (see
   :func:`pose_margins`), skipping sets that span no hyperplane;
4. from each normal, the capacity margin of every required wrench box and the hyperplane test
   of wrench closure (formulas in :func:`margins_kernel`).

Functions are cached on disk (``cache=True``); :func:`warm_up` compiles them and returns the
time it took.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit, prange

from cdrpm_ref.rotation import Array

# as in cdrpm_ref.kernels.closed_loop: cached, FMA contraction allowed (round-off level),
# numpy's error model
_jit = njit(cache=True, fastmath={"contract"}, error_model="numpy", boundscheck=False)
_jit_parallel = njit(
    cache=True, fastmath={"contract"}, error_model="numpy", boundscheck=False, parallel=True
)


@_jit
def scaled_columns(
    frame_anchors: Array,
    platform_anchors: Array,
    position: Array,
    rotation: Array,
    inv_moment_length: float,
    cols: Array,
) -> None:
    """Fill (6, n) ``cols`` with the scaled structure matrix ``W~`` at one pose.

    Args:
        frame_anchors: (n, 3) a_j in A [m].
        platform_anchors: (n, 3) e_j in B, relative to G [m].
        position: (3,) position of G in A [m].
        rotation: (3, 3) rotation B -> A.
        inv_moment_length: 1 / moment_length [1/m].
        cols: (6, n) output, dimensionless.
    """
    n = frame_anchors.shape[0]
    for j in range(n):
        e0, e1, e2 = platform_anchors[j, 0], platform_anchors[j, 1], platform_anchors[j, 2]
        E0 = rotation[0, 0] * e0 + rotation[0, 1] * e1 + rotation[0, 2] * e2
        E1 = rotation[1, 0] * e0 + rotation[1, 1] * e1 + rotation[1, 2] * e2
        E2 = rotation[2, 0] * e0 + rotation[2, 1] * e1 + rotation[2, 2] * e2
        s0 = position[0] + E0 - frame_anchors[j, 0]
        s1 = position[1] + E1 - frame_anchors[j, 1]
        s2 = position[2] + E2 - frame_anchors[j, 2]
        inv = 1.0 / np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        u0, u1, u2 = s0 * inv, s1 * inv, s2 * inv
        cols[0, j] = -u0
        cols[1, j] = -u1
        cols[2, j] = -u2
        cols[3, j] = -(E1 * u2 - E2 * u1) * inv_moment_length
        cols[4, j] = -(E2 * u0 - E0 * u2) * inv_moment_length
        cols[5, j] = -(E0 * u1 - E1 * u0) * inv_moment_length


@_jit
def pivoted_qr(a: Array, steps: int, vs: Array, betas: Array) -> float:
    """Householder QR with column pivoting of (6, m) ``a``, in place, for ``steps`` columns.

    Args:
        a: (6, m) matrix, overwritten (columns permuted, R above the diagonal).
        steps: number of Householder steps, <= min(6, m).
        vs: (steps, 6) output, the Householder vectors (row k uses entries k..5).
        betas: (steps,) output, ``2 / |v_k|^2`` (0 for a zero column).

    Returns:
        ``|r_ss| / |r_11|`` with ``s = steps``: 0 when the first ``steps`` pivoted columns are
        linearly dependent, about ``sigma_s / sigma_1`` otherwise (0 for a zero matrix).
    """
    m = a.shape[1]
    r11 = 0.0
    rlast = 0.0
    for k in range(steps):
        best = k
        best_norm = -1.0
        for j in range(k, m):
            nrm = 0.0
            for i in range(k, 6):
                nrm += a[i, j] * a[i, j]
            if nrm > best_norm:
                best_norm = nrm
                best = j
        if best != k:
            for i in range(6):
                tmp = a[i, k]
                a[i, k] = a[i, best]
                a[i, best] = tmp
        norm = np.sqrt(best_norm)
        alpha = -norm if a[k, k] >= 0.0 else norm
        for i in range(6):
            vs[k, i] = 0.0
        vnorm2 = 0.0
        for i in range(k, 6):
            vs[k, i] = a[i, k]
        vs[k, k] -= alpha
        for i in range(k, 6):
            vnorm2 += vs[k, i] * vs[k, i]
        beta = 2.0 / vnorm2 if vnorm2 > 0.0 else 0.0
        betas[k] = beta
        for j in range(k + 1, m):
            dot = 0.0
            for i in range(k, 6):
                dot += vs[k, i] * a[i, j]
            dot *= beta
            for i in range(k, 6):
                a[i, j] -= dot * vs[k, i]
        a[k, k] = alpha
        for i in range(k + 1, 6):
            a[i, k] = 0.0
        if k == 0:
            r11 = norm
        rlast = norm
    return rlast / r11 if r11 > 0.0 else 0.0


@_jit
def rank_ratio(cols: Array, work: Array, vs: Array, betas: Array) -> float:
    """Rank-revealing ratio ``|r_66| / |r_11|`` of the (6, n) scaled structure matrix.

    Args:
        cols: (6, n) ``W~`` (left unchanged).
        work: (6, n) scratch.
        vs: (6, 6) scratch.
        betas: (6,) scratch.
    """
    for i in range(6):
        for j in range(cols.shape[1]):
            work[i, j] = cols[i, j]
    return pivoted_qr(work, 6, vs, betas)


@_jit
def _reflect(x: Array, k: int, v: Array) -> tuple[float, float]:
    """Householder vector ``v`` (entries k..5) that maps ``x[k:]`` onto ``e_k``; returns
    ``(beta, |x[k:]|)`` with ``beta = 2 / |v|^2`` (0 for a zero vector)."""
    nrm2 = 0.0
    for i in range(k, 6):
        nrm2 += x[i] * x[i]
    norm = np.sqrt(nrm2)
    alpha = -norm if x[k] >= 0.0 else norm
    vn2 = 0.0
    for i in range(6):
        v[i] = x[i] if i >= k else 0.0
    v[k] -= alpha
    for i in range(k, 6):
        vn2 += v[i] * v[i]
    return (2.0 / vn2 if vn2 > 0.0 else 0.0), norm


@_jit
def _apply(v: Array, beta: float, k: int, x: Array) -> None:
    """``x <- (I - beta v v^T) x`` for a Householder vector with entries k..5."""
    dot = 0.0
    for i in range(k, 6):
        dot += v[i] * x[i]
    dot *= beta
    for i in range(k, 6):
        x[i] -= dot * v[i]


@_jit
def pose_margins(
    cols: Array,
    mid: Array,
    half: Array,
    top: Array,
    set_centre: Array,
    set_half: Array,
    want_closure: bool,
    combo_rtol: float,
    out_sets: Array,
    vs: Array,
    betas: Array,
    rs: Array,
    x: Array,
    q5: Array,
    q6: Array,
) -> float:
    """Capacity margins of every wrench box and the closure margin, at one pose.

    The 5-column sets are visited in lexicographic order as a tree: the Householder QR of
    the first 4 columns of a set is shared by every set that starts with them, and leaves the
    plane ``span(q5, q6)`` orthogonal to them; the 5th column ``c`` then gives the normal
    ``d = (alpha q6 - beta q5) / r55`` with ``(alpha, beta) = (q5 . c, q6 . c)`` and
    ``r55 = |(alpha, beta)|``. A set spans no hyperplane when ``min_k |r_kk|`` (a bound from
    above on its smallest singular value) is below ``combo_rtol`` times the largest column
    norm; it is skipped.

    Args:
        cols: (6, n) scaled structure matrix ``W~``.
        mid: (n,) mid tensions ``(tension_min + tension_max) / 2`` [N].
        half: (n,) half ranges ``(tension_max - tension_min) / 2`` [N].
        top: (n,) tension_max [N], the scale of the closure margin.
        set_centre: (S, 6) centres of the required (cable) wrench boxes, scaled [N].
        set_half: (S, 6) their half widths, scaled [N], >= 0.
        want_closure: compute the closure margin (else return +inf).
        combo_rtol: threshold of a set that spans no hyperplane (see above).
        out_sets: (S,) output, capacity margins [N] (+inf if no 5 columns span a hyperplane).
        vs: (4, 6) scratch.
        betas: (4,) scratch.
        rs: (4,) scratch.
        x: (6,) scratch.
        q5: (6,) scratch.
        q6: (6,) scratch.

    Returns:
        The closure margin [N] (+inf if no 5 columns span a hyperplane).
    """
    n = cols.shape[1]
    n_sets = set_centre.shape[0]
    for s in range(n_sets):
        out_sets[s] = np.inf
    closure = np.inf
    # zonotope centre c = W~ mid, and the largest column norm
    cen = np.zeros(6)
    colmax = 0.0
    for j in range(n):
        nrm = 0.0
        for i in range(6):
            cen[i] += cols[i, j] * mid[j]
            nrm += cols[i, j] * cols[i, j]
        colmax = max(colmax, np.sqrt(nrm))
    floor = combo_rtol * colmax
    combo = np.empty(5, dtype=np.int64)
    for i0 in range(n - 4):
        for i in range(6):
            x[i] = cols[i, i0]
        betas[0], rs[0] = _reflect(x, 0, vs[0])
        combo[0] = i0
        for i1 in range(i0 + 1, n - 3):
            for i in range(6):
                x[i] = cols[i, i1]
            _apply(vs[0], betas[0], 0, x)
            betas[1], rs[1] = _reflect(x, 1, vs[1])
            combo[1] = i1
            for i2 in range(i1 + 1, n - 2):
                for i in range(6):
                    x[i] = cols[i, i2]
                _apply(vs[0], betas[0], 0, x)
                _apply(vs[1], betas[1], 1, x)
                betas[2], rs[2] = _reflect(x, 2, vs[2])
                combo[2] = i2
                for i3 in range(i2 + 1, n - 1):
                    for i in range(6):
                        x[i] = cols[i, i3]
                    for k in range(3):
                        _apply(vs[k], betas[k], k, x)
                    betas[3], rs[3] = _reflect(x, 3, vs[3])
                    combo[3] = i3
                    rmin4 = min(min(rs[0], rs[1]), min(rs[2], rs[3]))
                    if not rmin4 >= floor:
                        continue
                    for i in range(6):
                        q5[i] = 0.0
                        q6[i] = 0.0
                    q5[4] = 1.0
                    q6[5] = 1.0
                    for k in range(3, -1, -1):
                        _apply(vs[k], betas[k], k, q5)
                        _apply(vs[k], betas[k], k, q6)
                    for i4 in range(i3 + 1, n):
                        combo[4] = i4
                        alpha = 0.0
                        beta = 0.0
                        for i in range(6):
                            alpha += q5[i] * cols[i, i4]
                            beta += q6[i] * cols[i, i4]
                        r5 = np.sqrt(alpha * alpha + beta * beta)
                        if not r5 >= floor:
                            continue
                        inv = 1.0 / r5
                        d0 = (alpha * q6[0] - beta * q5[0]) * inv
                        d1 = (alpha * q6[1] - beta * q5[1]) * inv
                        d2 = (alpha * q6[2] - beta * q5[2]) * inv
                        d3 = (alpha * q6[3] - beta * q5[3]) * inv
                        d4 = (alpha * q6[4] - beta * q5[4]) * inv
                        d5 = (alpha * q6[5] - beta * q5[5]) * inv
                        support = 0.0
                        plus = -np.inf
                        minus = -np.inf
                        t = 0
                        for j in range(n):
                            if t < 5 and combo[t] == j:
                                t += 1
                                continue
                            aj = (
                                d0 * cols[0, j]
                                + d1 * cols[1, j]
                                + d2 * cols[2, j]
                                + d3 * cols[3, j]
                                + d4 * cols[4, j]
                                + d5 * cols[5, j]
                            )
                            support += half[j] * abs(aj)
                            v = aj * top[j]
                            plus = max(plus, v)
                            minus = max(minus, -v)
                        dc = (
                            d0 * cen[0]
                            + d1 * cen[1]
                            + d2 * cen[2]
                            + d3 * cen[3]
                            + d4 * cen[4]
                            + d5 * cen[5]
                        )
                        for s in range(n_sets):
                            db = (
                                d0 * set_centre[s, 0]
                                + d1 * set_centre[s, 1]
                                + d2 * set_centre[s, 2]
                                + d3 * set_centre[s, 3]
                                + d4 * set_centre[s, 4]
                                + d5 * set_centre[s, 5]
                            )
                            reach = (
                                abs(d0) * set_half[s, 0]
                                + abs(d1) * set_half[s, 1]
                                + abs(d2) * set_half[s, 2]
                                + abs(d3) * set_half[s, 3]
                                + abs(d4) * set_half[s, 4]
                                + abs(d5) * set_half[s, 5]
                            )
                            value = support - abs(db - dc) - reach
                            if value < out_sets[s]:
                                out_sets[s] = value
                        if want_closure:
                            value = min(plus, minus)
                            if value < closure:
                                closure = value
    return closure


@_jit
def _one_pose(
    p: int,
    frame_anchors: Array,
    platform_anchors: Array,
    positions: Array,
    rotations: Array,
    rotation_index: Array,
    mid: Array,
    half: Array,
    tension_max: Array,
    inv_moment_length: float,
    set_centre: Array,
    set_half: Array,
    want_closure: bool,
    rank_rtol: float,
    combo_rtol: float,
    out_sets: Array,
    out_closure: Array,
    out_rank: Array,
) -> None:
    """Pose ``p`` of :func:`margins_kernel` (same arguments, plus mid tensions and half
    ranges [N])."""
    n = frame_anchors.shape[0]
    cols = np.empty((6, n))
    work_n = np.empty((6, n))
    vs6 = np.empty((6, 6))
    betas6 = np.empty(6)
    vs = np.empty((4, 6))
    betas = np.empty(4)
    rs = np.empty(4)
    x = np.empty(6)
    q5 = np.empty(6)
    q6 = np.empty(6)
    scaled_columns(
        frame_anchors,
        platform_anchors,
        positions[p],
        rotations[rotation_index[p]],
        inv_moment_length,
        cols,
    )
    ratio = rank_ratio(cols, work_n, vs6, betas6)
    out_rank[p] = ratio
    closure = pose_margins(
        cols,
        mid,
        half,
        tension_max,
        set_centre,
        set_half,
        want_closure,
        combo_rtol,
        out_sets[p],
        vs,
        betas,
        rs,
        x,
        q5,
        q6,
    )
    if not ratio >= rank_rtol:
        for s in range(set_centre.shape[0]):
            out_sets[p, s] = min(out_sets[p, s], 0.0)
        closure = min(closure, 0.0)
    out_closure[p] = closure


@_jit_parallel
def margins_kernel(
    frame_anchors: Array,
    platform_anchors: Array,
    positions: Array,
    rotations: Array,
    rotation_index: Array,
    tension_min: Array,
    tension_max: Array,
    inv_moment_length: float,
    set_centre: Array,
    set_half: Array,
    want_closure: bool,
    rank_rtol: float,
    combo_rtol: float,
    out_sets: Array,
    out_closure: Array,
    out_rank: Array,
) -> None:
    """Hyperplane-shifting margins at many poses, parallel over poses (``prange``).

    For every 5-column set spanning a hyperplane with unit normal ``d`` (scaled wrench
    space), with ``a_j = d . w~_j``, ``c = W~ mid`` and a required box of centre ``b`` and
    half widths ``r``:

    * capacity margin ``min_d  sum_j half_j |a_j| - |d . (b - c)| - sum_i |d_i| r_i`` [N]:
      the distance from the box's worst vertex to the nearer of the two parallel facets of
      the available wrench zonotope with that normal;
    * closure margin ``min_d  min(max_j a_j top_j, max_j -a_j top_j)`` over the columns j not
      in the set [N]: how far the columns reach, at tension_max, across the hyperplane on its
      weaker side.

    A pose whose rank ratio is below ``rank_rtol`` has rank < 6: both margins are then
    clipped to at most 0 (infeasible by convention).

    Args:
        frame_anchors: (n, 3) a_j in A [m].
        platform_anchors: (n, 3) e_j in B, relative to G [m].
        positions: (N, 3) positions of G in A [m].
        rotations: (K, 3, 3) rotations B -> A.
        rotation_index: (N,) int, the rotation of each pose.
        tension_min: (n,) lowest tensions [N].
        tension_max: (n,) highest tensions [N].
        inv_moment_length: 1 / moment_length [1/m].
        set_centre: (S, 6) required cable wrench box centres, scaled [N].
        set_half: (S, 6) their half widths, scaled [N].
        want_closure: compute the closure margin.
        rank_rtol: rank threshold on the rank ratio.
        combo_rtol: 5 columns span no hyperplane when ``min_k |r_kk|`` of their QR is below
            this times the largest column norm (see :func:`pose_margins`).
        out_sets: (N, S) output, capacity margins [N].
        out_closure: (N,) output, closure margins [N] (+inf when not wanted).
        out_rank: (N,) output, rank ratios (dimensionless).
    """
    n_poses = positions.shape[0]
    mid = 0.5 * (tension_min + tension_max)
    half = 0.5 * (tension_max - tension_min)
    for p in prange(n_poses):
        _one_pose(
            p,
            frame_anchors,
            platform_anchors,
            positions,
            rotations,
            rotation_index,
            mid,
            half,
            tension_max,
            inv_moment_length,
            set_centre,
            set_half,
            want_closure,
            rank_rtol,
            combo_rtol,
            out_sets,
            out_closure,
            out_rank,
        )


#: :func:`margins_kernel` on one thread, for a few poses, where starting the thread pool costs
#: more than the work: the same body compiled without ``parallel`` (``prange`` runs as
#: ``range``).
margins_kernel_serial = _jit(margins_kernel.py_func)


def warm_up() -> float:
    """Compile (or load from the cache) both kernels on a tiny problem; returns the time [s]."""
    start = time.perf_counter()
    signs = np.array([[sx, sy, sz] for sx in (1.0, -1.0) for sy in (1.0, -1.0) for sz in (1, -1)])
    fa = signs * np.array([1.0, 2.0, 1.0])
    pa = signs * np.array([1.0, 1.0, -1.0]) * 0.1
    out = np.empty((1, 1))
    for kernel in (margins_kernel, margins_kernel_serial):
        kernel(
            fa,
            pa,
            np.zeros((1, 3)),
            np.eye(3)[None],
            np.zeros(1, dtype=np.int64),
            np.zeros(8),
            np.full(8, 1.0),
            10.0,
            np.zeros((1, 6)),
            np.zeros((1, 6)),
            True,
            1e-9,
            1e-9,
            out,
            np.empty(1),
            np.empty(1),
        )
    return time.perf_counter() - start
