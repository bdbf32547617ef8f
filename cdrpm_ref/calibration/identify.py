"""Kinematic calibration: identifiability, external calibration and self-calibration.

The model, the parameters and their layout are in :mod:`cdrpm_ref.calibration.model`: reading
[m] = geometric length [m] + offset [m], frame anchors in A, platform anchors in B, poses of
B in A as positions [m] and unit quaternions ``[w, x, y, z]``.

- :func:`calibrate_external`: the poses are measured. Weighted nonlinear least squares on the
  readings; the pose noise is propagated into the weights through the pose Jacobian, each
  pose's n readings getting the covariance ``s_L^2 I + J_pose S_pose J_pose^T``.
- :func:`calibrate_self`: only the readings; the poses are estimated with the parameters,
  the gauge held by a 3-2-1 datum on each estimated anchor set (:func:`gauge_coordinates`).
- :func:`identifiability`: rank, condition, singular values, the weakest combinations and
  the observability indices of a design, before any data.

Every statistic is computed on the weighted Jacobian with its columns scaled to unit norm
(the standard column scaling, which makes the numbers independent of how the parameters are
measured). A design whose scaled Jacobian has rank below the number of parameters is
refused with a :class:`CdrpmError` naming what it cannot observe.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse
from scipy.optimize import least_squares

from cdrpm_ref.calibration.model import (
    GROUPS,
    KinematicParameters,
    Layout,
    _finite,
    check_poses,
    coordinate_name,
    describe_combination,
    left_jacobian,
    mean_cable_directions,
    pose_geometry,
    pose_jacobian,
)
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.kinematics import CableGeometry
from cdrpm_ref.rotation import Array, quat_multiply_many, quat_to_matrix_many, rotvec_to_quat_many

#: Smallest singular value of the column-scaled weighted Jacobian, relative to its largest,
#: counted in the rank.
RANK_TOL = 1e-9

#: How many of the weakest combinations :class:`Identifiability` names.
N_WEAK = 3
#: Jacobians of at most this many entries (rows x columns) take dense exact trust-region
#: steps in self-calibration (an SVD each); larger ones LSMR on the sparse form. The two cost
#: the same near 2.6e5 entries (8 cables, 44 parameters, 70 poses: 0.33 s against 0.34 s, one
#: BLAS thread); at 40 poses the SVD is 5 times faster, at 200 poses (2e6 entries) 7 times
#: slower.
DENSE_ENTRIES = 250_000

#: How many unobservable combinations a refusal names before "and k more".
_N_NAMED = 3


@dataclass(frozen=True)
class Identifiability:
    """What a design observes: statistics of the column-scaled weighted Jacobian.

    Attributes:
        names: (p,) the estimated coordinates.
        singular_values: (p,) singular values of the scaled Jacobian, largest first
            (dimensionless: the weighted residuals are in standard deviations, the columns
            of unit norm).
        rank: singular values above :data:`RANK_TOL` times the largest.
        condition: largest over smallest singular value (inf when rank-deficient).
        o1: Sun and Hollerbach's O1, the geometric mean of the singular values over the
            square root of the number of readings.
        o3: Sun and Hollerbach's O3, the smallest singular value.
        weak: the :data:`N_WEAK` weakest combinations in words, weakest first
            (:func:`cdrpm_ref.calibration.model.describe_combination`).
        weak_directions: (k, p) those combinations in the parameters [m], unit norm.
        unobservable: when rank-deficient, one combination per missing rank, each a
            coordinate against those it cannot be told from (empty when of full rank).
        column_norms: (p,) norms of the weighted Jacobian's columns [1/m].
    """

    names: tuple[str, ...]
    singular_values: Array
    rank: int
    condition: float
    o1: float
    o3: float
    weak: tuple[str, ...]
    weak_directions: Array
    unobservable: tuple[str, ...]
    column_norms: Array
    _vt: Array

    @property
    def size(self) -> int:
        """Number p of estimated coordinates."""
        return len(self.names)

    def covariance(self) -> Array:
        """(p, p) covariance of the estimate [m^2], ``(J^T W J)^-1``, computed from the SVD of
        the scaled Jacobian; NaN when rank-deficient."""
        if self.rank < self.size:
            return np.full((self.size, self.size), np.nan)
        scaled = self._vt.T / self.singular_values**2 @ self._vt
        return np.asarray(scaled / np.outer(self.column_norms, self.column_norms))

    def refuse_if_deficient(self) -> None:
        """Raise a CdrpmError naming what the design cannot observe, if rank-deficient."""
        if not self.unobservable:
            return
        named = "; ".join(self.unobservable[:_N_NAMED])
        more = len(self.unobservable) - _N_NAMED
        tail = f" (and {more} more)" if more > 0 else ""
        raise CdrpmError(
            f"calibration design: rank {self.rank} of {self.size}, cannot observe {named}{tail}"
        )


def analyse(jw: Array, layout: Layout, cable_directions: Array) -> Identifiability:
    """Identifiability of a weighted Jacobian ``jw`` (m, p) [1/m] with the given layout.

    Args:
        jw: derivative of the weighted residuals (in standard deviations) with respect to
            the estimated coordinates [m].
        layout: which coordinates the columns are.
        cable_directions: (2, n, 3) mean cable directions, for naming combinations.
    """
    names = layout.names()
    norms = np.linalg.norm(jw, axis=0)
    dead = norms == 0.0
    safe = np.where(dead, 1.0, norms)
    scaled = jw / safe
    _, sv, vt = np.linalg.svd(scaled, full_matrices=False)
    rank = int(np.sum(sv > RANK_TOL * sv[0])) if sv[0] > 0 else 0
    condition = float(sv[0] / sv[-1]) if sv[-1] > 0 and rank == sv.size else float("inf")
    with np.errstate(divide="ignore"):
        o1 = float(np.exp(np.mean(np.log(sv))) / np.sqrt(jw.shape[0]))
    directions = vt[::-1][: min(N_WEAK, sv.size)] / safe
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    weak = tuple(describe_combination(layout, d, cable_directions) for d in directions)
    unobservable: tuple[str, ...] = ()
    if rank < sv.size:
        unobservable = _dependencies(scaled, safe, rank, layout, cable_directions, dead)
    return Identifiability(
        names=names,
        singular_values=sv,
        rank=rank,
        condition=condition,
        o1=o1,
        o3=float(sv[-1]),
        weak=weak,
        weak_directions=directions,
        unobservable=unobservable,
        column_norms=norms,
        _vt=vt,
    )


def _dependencies(
    scaled: Array, norms: Array, rank: int, layout: Layout, cable_directions: Array, dead: Array
) -> tuple[str, ...]:
    """One combination per missing rank of a column-scaled Jacobian: QR with column pivoting
    puts the dependent columns last, and each is written against the independent columns
    that reproduce it (least squares), as the null direction ``e_j - sum_k x_k e_k``."""
    _, _, piv = scipy.linalg.qr(scaled, mode="economic", pivoting=True)
    indep, dep = piv[:rank], piv[rank:]
    out = []
    for j in dep:
        if dead[j]:
            out.append(f"{layout.names()[j]} (no reading depends on it)")
            continue
        x = np.linalg.lstsq(scaled[:, indep], scaled[:, j], rcond=None)[0]
        v = np.zeros(layout.size)
        v[j] = 1.0
        v[indep] = -x
        out.append(describe_combination(layout, v / norms, cable_directions))
    return tuple(out)


# ------------------------------------------------------------------------------- weights
def whitening(
    geo_jacobian: Array, reading_noise: float, pose_noise: float, angle_noise: float
) -> Array:
    """(N, n, n) matrices ``L_k^-1`` that whiten each pose's readings.

    The readings of pose k have the covariance ``C_k = s_L^2 I + J_k S J_k^T`` [m^2], with J_k
    the (n, 6) pose Jacobian (:func:`cdrpm_ref.calibration.model.pose_jacobian`) and
    ``S = diag(s_p^2 I_3, s_a^2 I_3)``: the measured position off by independent errors of
    standard deviation ``pose_noise`` s_p [m] per axis of A, the measured orientation by a
    small rotation about G whose rotation vector in A has ``angle_noise`` s_a [rad] per axis.
    ``C_k = L_k L_k^T`` (Cholesky) and ``L_k^-1 (y_k - f_k)`` has unit covariance.
    """
    n_poses, n, _ = geo_jacobian.shape
    var = np.array([pose_noise**2] * 3 + [angle_noise**2] * 3)
    cov = reading_noise**2 * np.eye(n) + np.einsum(
        "kia,a,kja->kij", geo_jacobian, var, geo_jacobian
    )
    chol = np.linalg.cholesky(cov)
    return np.asarray(np.linalg.inv(chol))


def _noise(name: str, value: float, positive: bool) -> float:
    """A noise level [m or rad]: finite, > 0 when ``positive``, else >= 0."""
    v = float(_finite(name, value, ()))
    if v < 0 or (positive and v == 0):
        bound = "> 0" if positive else ">= 0"
        raise CdrpmError(f"{name}: {v:g}, must be {bound}")
    return v


def _readings(readings: Array, n_poses: int, n: int) -> Array:
    """(N, n) readings [m], checked."""
    return _finite("readings", readings, (n_poses, n))


@dataclass(frozen=True)
class Calibration:
    """An identified robot.

    Attributes:
        parameters: every parameter, the estimated ones replaced by the estimate [m].
        names: (p,) the estimated coordinates.
        estimate: (p,) their values [m].
        std: (p,) their standard deviations [m], from the stated noise.
        covariance: (p, p) their covariance [m^2], ``(J^T W J)^-1`` at the estimate.
        residual_rms: RMS of the readings minus the predicted readings [m].
        variance_factor: weighted sum of squared residuals over the degrees of freedom
            (readings minus unknowns); near 1 when the stated noise is right, and the
            covariance scaled by it is the a-posteriori covariance.
        identifiability: the statistics of the design at the estimate.
        positions: (N, 3) poses used [m]: the measured ones (external) or the estimated ones
            (self-calibration).
        quaternions: (N, 4) orientations used, B in A.
        gauge: the coordinates held to fix the gauge (empty for external calibration).
        evaluations: residual evaluations the solver took.
    """

    parameters: KinematicParameters
    names: tuple[str, ...]
    estimate: Array
    std: Array
    covariance: Array
    residual_rms: float
    variance_factor: float
    identifiability: Identifiability
    positions: Array
    quaternions: Array
    gauge: tuple[str, ...]
    evaluations: int


def _external_problem(
    drawing: KinematicParameters,
    layout: Layout,
    positions: Array,
    quaternions: Array,
    whiten: Array,
) -> tuple[Array, Array]:
    """Weighted Jacobian (N n, p) and cable directions of the external problem at the drawing."""
    rot = quat_to_matrix_many(quaternions)
    geo = pose_geometry(drawing, positions, quaternions)
    jw = np.einsum("kij,kjp->kip", whiten, layout.jacobian(geo, rot))
    return jw.reshape(-1, layout.size), mean_cable_directions(geo, rot)


def identifiability(
    drawing: KinematicParameters,
    positions: Array,
    quaternions: Array,
    groups: tuple[str, ...] | list[str],
    reading_noise: float,
    pose_noise: float = 0.0,
    angle_noise: float = 0.0,
    self_calibration: bool = False,
) -> Identifiability:
    """Identifiability of a pose design, at the drawing's parameters.

    Args:
        drawing: the drawing's parameters [m].
        positions: (N, 3) positions of G in A [m].
        quaternions: (N, 4) unit quaternions of B in A.
        groups: the estimated groups, a subset of :data:`cdrpm_ref.calibration.model.GROUPS`.
        reading_noise: standard deviation of a reading [m], > 0.
        pose_noise: of a measured position, per axis [m] (external only).
        angle_noise: of a measured orientation, per axis of a rotation vector in A [rad].
        self_calibration: the poses unknown (estimated with the parameters, the gauge held by
            :func:`gauge_coordinates`) rather than measured.
    """
    positions, quaternions = check_poses(positions, quaternions)
    sl = _noise("reading_noise", reading_noise, True)
    if self_calibration:
        layout = Layout.of(groups, drawing.n_cables, gauge_coordinates(drawing, groups))
        _check_self_counts(layout, positions.shape[0])
        return _self_identifiability(drawing, layout, positions, quaternions, sl)
    layout = Layout.of(groups, drawing.n_cables)
    geo = pose_geometry(drawing, positions, quaternions)
    w = whitening(
        pose_jacobian(geo),
        sl,
        _noise("pose_noise", pose_noise, False),
        _noise("angle_noise", angle_noise, False),
    )
    jw, directions = _external_problem(drawing, layout, positions, quaternions, w)
    return analyse(jw, layout, directions)


def calibrate_external(
    drawing: KinematicParameters,
    positions: Array,
    quaternions: Array,
    readings: Array,
    groups: tuple[str, ...] | list[str],
    reading_noise: float,
    pose_noise: float = 0.0,
    angle_noise: float = 0.0,
) -> Calibration:
    """Identify the parameters from measured poses and the readings there.

    Weighted nonlinear least squares (``scipy.optimize.least_squares``, Levenberg-Marquardt,
    the analytic Jacobian of :meth:`Layout.jacobian`), started at the drawing. Each pose's
    readings are whitened by :func:`whitening`, evaluated once at the drawing's parameters and
    the measured poses.

    Args:
        drawing: the drawing's parameters, the start and the value of every held group [m].
        positions: (N, 3) measured positions of G in A [m].
        quaternions: (N, 4) measured unit quaternions of B in A.
        readings: (N, n) the encoder readings at those poses [m].
        groups: the estimated groups.
        reading_noise: standard deviation of a reading [m], > 0.
        pose_noise: standard deviation of a measured position, per axis of A [m].
        angle_noise: standard deviation of a measured orientation, per axis of its rotation
            vector in A [rad].

    Raises:
        CdrpmError: bad input, or a design that cannot observe every estimated coordinate.
    """
    positions, quaternions = check_poses(positions, quaternions)
    n_poses, n = positions.shape[0], drawing.n_cables
    y = _readings(readings, n_poses, n)
    sl = _noise("reading_noise", reading_noise, True)
    sp = _noise("pose_noise", pose_noise, False)
    sa = _noise("angle_noise", angle_noise, False)
    layout = Layout.of(groups, n)
    rot = quat_to_matrix_many(quaternions)
    w = whitening(pose_jacobian(pose_geometry(drawing, positions, quaternions)), sl, sp, sa)
    jw0, directions0 = _external_problem(drawing, layout, positions, quaternions, w)
    analyse(jw0, layout, directions0).refuse_if_deficient()

    def state(x: Array) -> tuple[KinematicParameters, CableGeometry]:
        params = layout.parameters(x, drawing)
        return params, pose_geometry(params, positions, quaternions)

    def residual(x: Array) -> Array:
        params, geo = state(x)
        f = geo.length + params.offsets
        return np.asarray(np.einsum("kij,kj->ki", w, f - y).ravel())

    def jacobian(x: Array) -> Array:
        _, geo = state(x)
        jw = np.einsum("kij,kjp->kip", w, layout.jacobian(geo, rot))
        return np.asarray(jw.reshape(-1, layout.size))

    x0 = layout.vector(drawing)
    sol = least_squares(residual, x0, jac=jacobian, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    params, geo = state(sol.x)
    ident = analyse(jacobian(sol.x), layout, mean_cable_directions(geo, rot))
    ident.refuse_if_deficient()
    cov = ident.covariance()
    raw = (geo.length + params.offsets) - y
    dof = y.size - layout.size
    return Calibration(
        parameters=params,
        names=layout.names(),
        estimate=np.asarray(sol.x),
        std=np.sqrt(np.diag(cov)),
        covariance=cov,
        residual_rms=float(np.sqrt(np.mean(raw**2))),
        variance_factor=float(sol.fun @ sol.fun / dof) if dof > 0 else float("nan"),
        identifiability=ident,
        positions=positions,
        quaternions=quaternions,
        gauge=(),
        evaluations=int(sol.nfev),
    )


# ------------------------------------------------------------------------ self-calibration
def gauge_coordinates(
    drawing: KinematicParameters, groups: tuple[str, ...] | list[str]
) -> tuple[tuple[str, int, int], ...]:
    """The coordinates self-calibration holds at the drawing's values: a 3-2-1 datum.

    Lengths alone do not change when the frame anchors and every pose move by one rigid
    motion, nor when the platform anchors and every pose's platform frame move by another:
    six unobservable directions for each anchor set estimated. The datum of coordinate
    metrology fixes them: of the set's anchors 0, 1 and j (the first not in line with 0 and
    1), hold every coordinate of anchor 0 (the translation), the two coordinates of anchor 1
    across its largest coordinate difference from anchor 0 (the two rotations that move it),
    and the coordinate of anchor j along the largest component of the normal to the plane of
    the three (the rotation about the line 0-1). The frame is then the drawing's wherever the
    three anchors are built where drawn, and the estimate is the built robot written in it.

    Returns:
        ``(group, cable, axis)`` of each held coordinate; nothing for the offsets.
    """
    held: list[tuple[str, int, int]] = []
    for group in ("frame_anchors", "platform_anchors"):
        if group not in groups:
            continue
        pts = drawing.group(group)
        d1 = pts[1] - pts[0]
        drop = int(np.argmax(np.abs(d1)))
        normals = np.cross(d1, pts[2:] - pts[0])
        sizes = np.linalg.norm(normals, axis=1)
        ok = sizes > 1e-9 * float(np.linalg.norm(d1)) ** 2
        if not np.any(ok):
            raise CdrpmError(f"{group}: every anchor lies on one line, no datum fixes the gauge")
        j = int(np.argmax(ok))
        axis = int(np.argmax(np.abs(normals[j])))
        held += [(group, 0, a) for a in range(3)]
        held += [(group, 1, a) for a in range(3) if a != drop]
        held.append((group, j + 2, axis))
    return tuple(held)


def _check_self_counts(layout: Layout, n_poses: int) -> None:
    """Refuse self-calibration of too few cables or too few poses."""
    n = layout.n_cables
    if n <= 6:
        raise CdrpmError(f"readings: {n} cables; self-calibration needs more than 6")
    if n_poses * (n - 6) < layout.size:
        need = -(-layout.size // (n - 6))
        raise CdrpmError(
            f"poses: {n_poses} poses give {n_poses * (n - 6)} readings beyond their own 6 "
            f"unknowns each, fewer than the {layout.size} parameters; at least {need} poses"
        )


def _self_jacobians(
    params: KinematicParameters, layout: Layout, positions: Array, quaternions: Array
) -> tuple[Array, Array, Array, CableGeometry]:
    """Parameter Jacobian (N, n, p), pose Jacobian (N, n, 6), rotations, geometry."""
    rot = quat_to_matrix_many(quaternions)
    geo = pose_geometry(params, positions, quaternions)
    return layout.jacobian(geo, rot), pose_jacobian(geo), rot, geo


def _project_out_poses(jpar: Array, jpose: Array) -> Array:
    """(N n, p) parameter Jacobian with each pose's span removed: ``(I - Q_k Q_k^T) J_k``, Q_k
    an orthonormal basis of pose k's (n, 6) Jacobian. Its Gram matrix is the Schur complement
    of the poses in the normal equations, whose inverse is the parameters' covariance."""
    q, _ = np.linalg.qr(jpose)
    proj = jpar - q @ np.einsum("kia,kip->kap", q, jpar)
    return np.asarray(proj.reshape(-1, jpar.shape[-1]))


def _check_pose_ranks(jpose: Array) -> None:
    """Refuse a pose where the lengths do not fix the pose (rank < 6)."""
    sv = np.linalg.svd(jpose, compute_uv=False)
    bad = sv[:, -1] <= RANK_TOL * sv[:, 0]
    if np.any(bad):
        k = int(np.argmax(bad))
        raise CdrpmError(
            f"poses: row {k} is singular (its cable Jacobian has rank < 6), the lengths "
            "cannot fix it"
        )


def _self_identifiability(
    params: KinematicParameters, layout: Layout, positions: Array, quaternions: Array, sl: float
) -> Identifiability:
    jpar, jpose, rot, geo = _self_jacobians(params, layout, positions, quaternions)
    _check_pose_ranks(jpose)
    jw = _project_out_poses(jpar, jpose) / sl
    return analyse(jw, layout, mean_cable_directions(geo, rot))


def calibrate_self(
    drawing: KinematicParameters,
    readings: Array,
    guess_positions: Array,
    guess_quaternions: Array,
    groups: tuple[str, ...] | list[str],
    reading_noise: float,
) -> Calibration:
    """Identify the parameters and the poses from the readings alone (n > 6 cables).

    The unknowns are the estimated coordinates, less the gauge of :func:`gauge_coordinates`,
    and each pose as a displacement dp [m] of G in A and a rotation vector t [rad] in A
    (``q = exp(t) q_guess``). ``scipy.optimize.least_squares`` (trust region reflective on the
    analytic Jacobian: the parameter columns dense, each pose's six columns touching its own n
    readings, the rotation columns through :func:`cdrpm_ref.calibration.model.left_jacobian`;
    exact steps while it has at most :data:`DENSE_ENTRIES` entries, LSMR on its sparse form
    beyond) starts at the drawing and the guesses.

    Args:
        drawing: the drawing's parameters, the start, the held values and the datum [m].
        readings: (N, n) encoder readings [m].
        guess_positions: (N, 3) starting positions of G in A [m], e.g. the commanded ones.
        guess_quaternions: (N, 4) starting unit quaternions of B in A.
        groups: the estimated groups.
        reading_noise: standard deviation of a reading [m], > 0.

    Raises:
        CdrpmError: bad input, too few cables or poses, a singular pose, a design that
            cannot observe every estimated coordinate, or cables over pulleys (their entry
            vectors, held in A, tie the frame's orientation that the datum takes as free).
    """
    if drawing.pulleys is not None:
        raise CdrpmError(
            "self-calibration over pulleys: the pulleys' entry vectors, held in A, tie the "
            "orientation of the frame that the datum takes as free; calibrate them externally"
        )
    p0, q0 = check_poses(guess_positions, guess_quaternions, "guess")
    n_poses, n = p0.shape[0], drawing.n_cables
    y = _readings(readings, n_poses, n)
    sl = _noise("reading_noise", reading_noise, True)
    layout = Layout.of(groups, n, gauge_coordinates(drawing, groups))
    _check_self_counts(layout, n_poses)
    _self_identifiability(drawing, layout, p0, q0, sl).refuse_if_deficient()
    p = layout.size
    rows_par = np.repeat(np.arange(n_poses * n), p)
    cols_par = np.tile(np.arange(p), n_poses * n)
    rows_pose = np.repeat(np.arange(n_poses * n), 6)
    cols_pose = p + 6 * np.repeat(np.arange(n_poses), n * 6) + np.tile(np.arange(6), n_poses * n)
    rows = np.concatenate([rows_par, rows_pose])
    cols = np.concatenate([cols_par, cols_pose])
    shape = (n_poses * n, p + 6 * n_poses)

    def state(x: Array) -> tuple[KinematicParameters, Array, Array, Array]:
        dpose = x[p:].reshape(n_poses, 6)
        quats = quat_multiply_many(rotvec_to_quat_many(dpose[:, 3:]), q0)
        return layout.parameters(x[:p], drawing), p0 + dpose[:, :3], quats, dpose[:, 3:]

    def residual(x: Array) -> Array:
        params, pos, quats, _ = state(x)
        f = pose_geometry(params, pos, quats).length + params.offsets
        return np.asarray(((f - y) / sl).ravel())

    def jacobian(x: Array) -> scipy.sparse.csr_matrix:
        params, pos, quats, theta = state(x)
        jpar, jpose, _, _ = _self_jacobians(params, layout, pos, quats)
        jpose = jpose.copy()
        jpose[..., 3:] = np.einsum("kia,kab->kib", jpose[..., 3:], left_jacobian(theta))
        data = np.concatenate([jpar.ravel(), jpose.ravel()]) / sl
        return scipy.sparse.csr_matrix((data, (rows, cols)), shape=shape)

    x0 = np.concatenate([layout.vector(drawing), np.zeros(6 * n_poses)])
    # a dense exact step (one SVD) while the Jacobian is small; LSMR on the sparse one beyond
    dense = shape[0] * shape[1] <= DENSE_ENTRIES
    sol = least_squares(
        residual,
        x0,
        jac=(lambda x: jacobian(x).toarray()) if dense else jacobian,
        method="trf",
        tr_solver="exact" if dense else "lsmr",
        x_scale="jac",
        xtol=1e-12,
        ftol=1e-10,
        gtol=1e-12,
        max_nfev=200,
        tr_options={} if dense else {"atol": 1e-12, "btol": 1e-12},
    )
    params, pos, quats, _ = state(sol.x)
    ident = _self_identifiability(params, layout, pos, quats, sl)
    ident.refuse_if_deficient()
    cov = ident.covariance()
    raw = sol.fun * sl
    dof = y.size - sol.x.size
    return Calibration(
        parameters=params,
        names=layout.names(),
        estimate=np.asarray(sol.x[:p]),
        std=np.sqrt(np.diag(cov)),
        covariance=cov,
        residual_rms=float(np.sqrt(np.mean(raw**2))),
        variance_factor=float(sol.fun @ sol.fun / dof) if dof > 0 else float("nan"),
        identifiability=ident,
        positions=pos,
        quaternions=quats,
        gauge=tuple(coordinate_name(g, i, a) for g, i, a in layout.held),
        evaluations=int(sol.nfev),
    )


__all__ = [
    "GROUPS",
    "Calibration",
    "Identifiability",
    "analyse",
    "calibrate_external",
    "calibrate_self",
    "gauge_coordinates",
    "identifiability",
    "whitening",
]
