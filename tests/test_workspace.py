"""Workspaces: the geometric method (capacity margin, hyperplane test) against the LP method.

Hand-made cases with known answers on the KNTU CDRPM preset, the compiled kernel against the
plain numpy formulas, the margin's sign against the LP on seeded random robots and poses
(away from and right at the workspace boundary), and the margin's value against finite
shifts of the wrench box decided by the LP.

At the centre of the crossed preset every cable vector is a sign pattern of one vector:
``w~_j = [0.9 sx, 1.9 sy, 1.1 sz, 0.3 sy sz / l, -0.2 sx sz / l, 0.1 sx sy / l] / L`` with
``L = sqrt(0.9^2 + 1.9^2 + 1.1^2)`` m and ``(sx, sy, sz)`` the frame vertex of cable j. Its
rows are six orthogonal Walsh functions on the cube's vertices, so ``W~ 1 = 0`` and the
general solution of ``W~ tau = [0, 0, F, 0, 0, 0]`` is
``tau_j = F L sz_j / 8.8 + alpha + beta sx_j sy_j sz_j``: tensions within the limits exist
exactly when ``|F| <= 4.4 (tension_max - tension_min) / L`` [N].
"""

from __future__ import annotations

import numpy as np
import pytest

from bench.perf.workspace import benchmark_capacity_margin
from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.rigid.robot import VERTEX_SIGNS
from cdrpm_ref.rotation import quat_to_matrix, rotvec_to_quat
from cdrpm_ref.workspaces.geometric import (
    BOX_BAND,
    CLOSURE_BAND_RTOL,
    CRITERIA,
    RANK_RTOL,
    MarginTable,
    PoseArrays,
    PoseGrid,
    WorkspaceProblem,
    compute_margins,
    margins_chunk,
)
from cdrpm_ref.workspaces.lp import LpPose, compare, lp_workspace, tolerance_band
from cdrpm_ref.workspaces.reference import box_facet, closure_facet, scaled_structure_matrix

CROSSED = Robot.kntu_cdrpm("crossed")
PLAIN = Robot.kntu_cdrpm("plain")
BOX = np.r_[np.full(3, 10.0), np.full(3, 1.0)]  # +-10 N, +-1 N m
EYE = np.eye(3)
#: Cable length at the preset's centre [m].
L_CENTRE = float(np.sqrt(0.9**2 + 1.9**2 + 1.1**2))
#: Largest vertical cable force at the preset's centre (module docstring) [N].
F_MAX = 4.4 * float(CROSSED.tension_max[0] - CROSSED.tension_min[0]) / L_CENTRE
#: Round-off of a margin of the preset [N]: sums of 8 terms of up to 5000 N in double
#: precision, ~1e-12 N (the margin of a wrench on the boundary is measured at 5e-13 N).
ROUND_OFF = 1e-9


def _margin(problem: WorkspaceProblem, position: np.ndarray, rotation: np.ndarray) -> dict:
    margins, ratio = margins_chunk(
        problem, np.atleast_2d(position), rotation[None], np.zeros(1, dtype=np.int64)
    )
    return {c: float(m[0]) for c, m in margins.items()} | {"rank_ratio": float(ratio[0])}


def _rotation(rng: np.random.Generator, angle: float) -> np.ndarray:
    rv = rng.normal(size=3)
    rv *= rng.uniform(0.0, angle) / np.linalg.norm(rv)
    return quat_to_matrix(rotvec_to_quat(rv))


def _workspace_robot(rng: np.random.Generator) -> Robot:
    """A perturbed cube robot (8 cables, a random pairing) with 0-2 extra random cables,
    random limits (0-50 N to 300-3000 N) and mass (1-20 kg): a robot with a workspace."""
    half = rng.uniform(0.8, 2.5, 3)
    size = rng.uniform(0.05, 0.3, 3)
    pairing = [(1, 1, -1), (1, -1, 1), (-1, 1, 1), (-1, -1, -1), (1, 1, 1)][rng.integers(5)]
    frame = VERTEX_SIGNS * half + rng.normal(0.0, 0.05, (8, 3)) * half
    platform = VERTEX_SIGNS * np.array(pairing) * size + rng.normal(0.0, 0.01, (8, 3))
    extra = int(rng.integers(0, 3))
    if extra:
        more = rng.uniform(-1.0, 1.0, (extra, 3)) * half
        more /= np.max(np.abs(more) / half, axis=1, keepdims=True)
        frame = np.vstack([frame, more])
        platform = np.vstack([platform, rng.uniform(-1.0, 1.0, (extra, 3)) * size])
    return Robot(
        frame,
        platform,
        mass=float(rng.uniform(1.0, 20.0)),
        inertia=np.full(3, 0.05),
        tension_min=float(rng.uniform(0.0, 50.0)),
        tension_max=float(rng.uniform(300.0, 3000.0)),
    )


def _random_problem(rng: np.random.Generator) -> WorkspaceProblem:
    """A random robot and a random box: half widths up to 100 N / 10 N m, each zero with
    probability 0.3, centres offset by ~10 N / 10 N m half the time."""
    robot = _workspace_robot(rng)
    half = rng.uniform(0.0, 1.0, 6) * np.r_[np.full(3, 100.0), np.full(3, 10.0)]
    half *= rng.random(6) < 0.7
    centre = rng.normal(0.0, 10.0, 6) * (rng.random(6) < 0.5)
    return WorkspaceProblem(robot, wrench_min=centre - half, wrench_max=centre + half)


# ------------------------------------------------------------------------ known answers
def test_symmetric_centre_columns_are_walsh_patterns() -> None:
    """The centre's scaled structure matrix is the one of the module docstring."""
    problem = WorkspaceProblem(CROSSED)
    ml = problem.length
    Ws = scaled_structure_matrix(problem, np.zeros(3), EYE)
    sx, sy, sz = VERTEX_SIGNS.T
    expected = (
        np.array(
            [
                0.9 * sx,
                1.9 * sy,
                1.1 * sz,
                0.3 * sy * sz / ml,
                -0.2 * sx * sz / ml,
                0.1 * sx * sy / ml,
            ]
        )
        / L_CENTRE
    )
    assert np.max(np.abs(Ws - expected)) < 1e-15  # dimensionless, round-off
    assert np.max(np.abs(Ws @ np.ones(8))) < 1e-15


@pytest.mark.parametrize(("factor", "inside"), [(1.0 - 1e-6, True), (1.0 + 1e-6, False)])
def test_symmetric_centre_vertical_capacity(factor: float, inside: bool) -> None:
    """A weight of F_MAX (1 -+ 1e-6) at the centre is just inside / just outside, by both
    methods, and the margin is at most the distance to the known boundary point."""
    gravity = np.array([0.0, 0.0, -F_MAX * factor / CROSSED.mass])
    problem = WorkspaceProblem(CROSSED, gravity=gravity, criteria=("static",))
    margin = _margin(problem, np.zeros(3), EYE)["static"]
    assert (margin > 0) == inside
    lp, _ = LpPose(problem).solve(np.zeros(3), EYE)
    assert lp["static"] == inside
    # the boundary point [0, 0, F_MAX, 0, 0, 0] is F_MAX * 1e-6 ~ 9.3e-3 N away
    assert abs(margin) <= F_MAX * 1e-6 + ROUND_OFF


def test_symmetric_centre_boundary_point_has_zero_margin() -> None:
    """At a weight of exactly F_MAX the wrench lies on the zonotope's boundary."""
    gravity = np.array([0.0, 0.0, -F_MAX / CROSSED.mass])
    problem = WorkspaceProblem(CROSSED, gravity=gravity, criteria=("static",))
    assert abs(_margin(problem, np.zeros(3), EYE)["static"]) < ROUND_OFF


def test_symmetric_centre_all_criteria_inside() -> None:
    """The preset's centre is in every workspace, by both methods; closure's least
    tensions are the uniform ones (W~ 1 = 0), so its LP has the answer tau = 1."""
    problem = WorkspaceProblem(CROSSED, wrench_min=-BOX, wrench_max=BOX)
    margins = _margin(problem, np.zeros(3), EYE)
    lp, ratio = LpPose(problem).solve(np.zeros(3), EYE)
    for c in CRITERIA:
        assert margins[c] > 1000.0, c  # N: thousands of N inside at 5000 N limits
        assert lp[c], c
    assert ratio >= RANK_RTOL
    # the box moves the margin by at most its reach: 10 N per force axis, 1 N m / l per
    # moment axis, so by at most |half| (Euclidean) in the metric
    static = margins["static"]
    reach = float(np.linalg.norm(BOX * problem.scale))
    assert static - reach - ROUND_OFF <= margins["wrench_feasible"] <= static


def test_rank_deficient_centre_is_outside_for_both_methods() -> None:
    """The plain pairing's centre has rank 5: every margin <= 0, every flag 0, counted."""
    problem = WorkspaceProblem(PLAIN, wrench_min=-BOX, wrench_max=BOX)
    poses = PoseArrays(np.zeros((1, 3)), EYE)
    table = compute_margins(problem, poses, progress=False)
    lp = lp_workspace(problem, poses, progress=False)
    assert table.rank_ratio[0] < 1e-14  # round-off level: an exactly rank-5 matrix
    assert bool(table.rank_deficient()[0])
    assert bool(lp.rank_deficient()[0])
    for c in CRITERIA:
        assert table.margins[c][0] <= 0.0, c
        assert not table.flags(c)[0], c
        assert not lp.flags[c][0], c
    agreement = compare(problem, table, lp)
    assert all(a.rank_deficient == 1 and a.disagree == 0 for a in agreement.values())
    # the plain pairing loses rank 6 off the centre too, at identity orientation
    off = _margin(problem, np.array([0.3, 0.5, -0.2]), EYE)
    assert off["rank_ratio"] < RANK_RTOL


@pytest.mark.parametrize("angle", [1e-10, 1e-9, 1e-8, 1e-6, 1e-4, 1e-2])
def test_near_rank_deficient_poses(angle: float) -> None:
    """The plain pairing turned by ``angle`` [rad] about random axes: rank ratios from below
    to far above the threshold, structure matrices DAQP may refuse as singular. Neither
    method fails, and they agree outside the band."""
    rng = np.random.default_rng(29)
    problem = WorkspaceProblem(PLAIN, wrench_min=-BOX, wrench_max=BOX)
    axes = rng.normal(size=(100, 3))
    axes *= angle / np.linalg.norm(axes, axis=1, keepdims=True)
    poses = PoseArrays(
        rng.uniform(-0.7, 0.7, (100, 3)) * np.array([1.0, 2.0, 1.0]),
        np.array([quat_to_matrix(rotvec_to_quat(a)) for a in axes]),
    )
    table = compute_margins(problem, poses, progress=False)
    lp = lp_workspace(problem, poses, progress=False)
    for c, a in compare(problem, table, lp).items():
        assert a.disagree == 0, (c, a)
        assert a.rank_mismatch == 0, (c, a)


def test_just_outside_the_feasible_region() -> None:
    """The wrench_feasible boundary along +x, found by bisection with the LP alone, is where
    the margin changes sign: 1e-7 m either side, both methods agree."""
    problem = WorkspaceProblem(
        CROSSED, wrench_min=-BOX, wrench_max=BOX, criteria=("wrench_feasible",)
    )
    lp = LpPose(problem)
    lo, hi = 0.0, 1.0  # m: the centre is inside, the frame anchors at |x| = 1 m outside
    for _ in range(40):  # to 1e-12 m
        mid = 0.5 * (lo + hi)
        if lp.solve(np.array([mid, 0.0, 0.0]), EYE)[0]["wrench_feasible"]:
            lo = mid
        else:
            hi = mid
    for dx, inside in [(-1e-7, True), (1e-7, False)]:
        p = np.array([lo + dx, 0.0, 0.0])
        margin = _margin(problem, p, EYE)["wrench_feasible"]
        assert (margin > 0) == inside
        assert lp.solve(p, EYE)[0]["wrench_feasible"] == inside
        # 1e-7 m from the boundary: a small margin (the wrench set moves ~1e4 N/m there)
        assert abs(margin) < 1e-2


@pytest.mark.parametrize(("factor", "inside"), [(1.0 - 1e-6, True), (1.0 + 1e-6, False)])
def test_zero_width_box_at_the_symmetric_centre(factor: float, inside: bool) -> None:
    """A zero-width box (one vertex, one LP) pushing down with F_MAX (1 -+ 1e-6) minus the
    weight puts the cables' vertical force just inside / just outside the known capacity."""
    push = np.zeros(6)
    push[2] = -(F_MAX * factor - CROSSED.mass * 9.81)  # external force, downwards [N]
    problem = WorkspaceProblem(CROSSED, wrench_min=push, wrench_max=push)
    assert len(problem.box_vertices("wrench_feasible")) == 1
    margin = _margin(problem, np.zeros(3), EYE)["wrench_feasible"]
    assert (margin > 0) == inside
    assert abs(margin) <= F_MAX * 1e-6 + ROUND_OFF
    assert LpPose(problem).solve(np.zeros(3), EYE)[0]["wrench_feasible"] == inside


def test_zero_box_is_the_static_criterion() -> None:
    """A box of zero width at zero gives the static criterion's margin exactly."""
    rng = np.random.default_rng(3)
    problem = WorkspaceProblem(CROSSED, wrench_min=np.zeros(6), wrench_max=np.zeros(6))
    for _ in range(20):
        p = rng.uniform(-0.8, 0.8, 3) * np.array([1.0, 2.0, 1.0])
        m = _margin(problem, p, _rotation(rng, 0.3))
        assert m["wrench_feasible"] == m["static"]


# ------------------------------------------------------------------ kernel vs reference
def test_kernel_matches_numpy_reference() -> None:
    """Compiled margins equal the plain numpy formulas (SVD normals, every vertex)."""
    rng = np.random.default_rng(11)
    for _ in range(10):
        problem = _random_problem(rng)
        ext = np.max(np.abs(problem.robot.frame_anchors), axis=0)
        for _ in range(10):
            p = rng.uniform(-0.6, 0.6, 3) * ext
            R = _rotation(rng, 0.5)
            m = _margin(problem, p, R)
            # [N]: the two differ by round-off of sums of <= 10 terms of up to tension_max
            # (measured 2e-15 tension_max); 1e-12 tension_max is far above, far below a bug
            tol = 1e-12 * float(np.max(problem.robot.tension_max))
            for c in ("static", "wrench_feasible"):
                ref = box_facet(problem, c, p, R).margin
                assert abs(m[c] - ref) <= tol, (c, m[c], ref)
            ref = closure_facet(problem, p, R).margin
            assert abs(m["wrench_closure"] - ref) <= tol


# ------------------------------------------------------------------ sign against the LP
@pytest.mark.slow
def test_sign_against_lp_on_random_poses() -> None:
    """10 000 seeded poses of 100 random robots: the methods agree outside the tolerance
    band, and both sides of every workspace's boundary are well represented."""
    rng = np.random.default_rng(20261215)
    totals = {c: np.zeros(4, dtype=int) for c in CRITERIA}
    for _ in range(100):
        problem = _random_problem(rng)
        ext = np.max(np.abs(problem.robot.frame_anchors), axis=0)
        positions = rng.uniform(-0.8, 0.8, (100, 3)) * ext
        rotations = np.array([_rotation(rng, 0.5) for _ in range(100)])
        poses = PoseArrays(positions, rotations)
        table = compute_margins(problem, poses, progress=False)
        lp = lp_workspace(problem, poses, progress=False)
        for c, a in compare(problem, table, lp).items():
            assert a.disagree == 0, (c, a)
            assert a.rank_mismatch == 0, (c, a)
            totals[c] += [a.poses, a.inside, a.in_band, a.disagree_in_band]
    for c, (n, inside, in_band, _) in totals.items():
        assert n == 10_000
        assert 0.15 * n < inside < 0.85 * n, (c, inside)  # both sides represented
        assert in_band < 0.01 * n, (c, in_band)


def _boundary_poses(
    problem: WorkspaceProblem, criterion: str, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray] | None:
    """Poses at 1e-14 to 1e-4 (relative to the frame size) either side of the boundary of
    ``criterion`` on a random ray from the centre, found by bisection on the margin."""
    ext = np.max(np.abs(problem.robot.frame_anchors), axis=0)
    R = _rotation(rng, 0.5)
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    ts = np.linspace(0.0, 2.0 * float(np.max(ext)), 2001)
    index = np.zeros(len(ts), dtype=np.int64)
    m = margins_chunk(problem, ts[:, None] * d, R[None], index)[0][criterion]
    if m[0] <= 0 or np.all(m > 0):
        return None
    i = int(np.argmax(m <= 0))
    lo, hi = ts[i - 1], ts[i]
    for _ in range(55):
        mid = 0.5 * (lo + hi)
        one = margins_chunk(problem, (mid * d)[None], R[None], index[:1])[0][criterion][0]
        lo, hi = (mid, hi) if one > 0 else (lo, mid)
    offsets = np.logspace(-14, -4, 11) * float(np.max(ext))
    return (lo + np.r_[-offsets, offsets])[:, None] * d, R


@pytest.mark.slow
def test_sign_against_lp_at_the_boundary() -> None:
    """Poses within 1e-14 to 1e-4 of the boundary (margins from ~1e-12 N up): every
    disagreement lies inside the stated band, and the band holds few poses of its own."""
    rng = np.random.default_rng(5)
    seen = {c: 0 for c in CRITERIA}
    for _ in range(20):
        problem = _random_problem(rng)
        for c in CRITERIA:
            found = _boundary_poses(problem, c, rng)
            if found is None:
                continue
            positions, R = found
            poses = PoseArrays(positions, R)
            table = compute_margins(problem, poses, progress=False)
            lp = lp_workspace(problem, poses, progress=False)
            a = compare(problem, table, lp)[c]
            assert a.disagree == 0, (c, a, table.margins[c], lp.flags[c])
            seen[c] += a.poses
    assert all(n >= 100 for n in seen.values()), seen


# ------------------------------------------------------- value against finite shifts
def _lp_feasible_shifted(
    problem: WorkspaceProblem, criterion: str, p: np.ndarray, R: np.ndarray, shift: np.ndarray
) -> bool:
    """LP feasibility of the required box moved by ``shift`` (scaled wrench space, N)."""
    centre, half = problem.required_box(criterion)
    moved = centre + shift / problem.scale  # back to [N; N m]
    shifted = WorkspaceProblem(
        problem.robot,
        gravity=np.zeros(3),
        wrench_min=-moved - half,
        wrench_max=-moved + half,
        criteria=("wrench_feasible",),
        moment_length=problem.length,
    )
    return LpPose(shifted).solve(p, R)[0]["wrench_feasible"]


def test_margin_is_the_lp_shift_to_failure() -> None:
    """Inside: the box can move by the margin along the worst facet's normal before the LP
    fails (bisection on the LP agrees with the margin to the band), and by 0.999 of it along
    random directions without failing. Outside: a move of 0.999 |margin| towards the
    workspace leaves it infeasible (|margin| bounds the distance from below)."""
    rng = np.random.default_rng(17)
    checked = {"inside": 0, "outside": 0}
    for _ in range(12):
        problem = _random_problem(rng)
        ext = np.max(np.abs(problem.robot.frame_anchors), axis=0)
        for _ in range(3):
            p = rng.uniform(-0.6, 0.6, 3) * ext
            R = _rotation(rng, 0.4)
            c = "wrench_feasible"
            facet = box_facet(problem, c, p, R)
            m = facet.margin
            if facet.rank_deficient or abs(m) < 1e-3:
                continue
            if m > 0:
                lo, hi = 0.0, 2.0 * m
                for _ in range(40):  # to 2 m 2^-40, below 1e-9 N for m < 1e3 N
                    mid = 0.5 * (lo + hi)
                    if _lp_feasible_shifted(problem, c, p, R, mid * facet.normal):
                        lo = mid
                    else:
                        hi = mid
                # the LP accepts 1e-9 N bound violations: ~2e-8 N in the wrench
                assert abs(lo - m) < BOX_BAND, (lo, m)
                for _ in range(5):
                    u = rng.normal(size=6)
                    u /= np.linalg.norm(u)
                    assert _lp_feasible_shifted(problem, c, p, R, 0.999 * m * u)
                checked["inside"] += 1
            else:
                assert not _lp_feasible_shifted(problem, c, p, R, 0.999 * m * facet.normal)
                checked["outside"] += 1
    assert checked["inside"] >= 5, checked
    assert checked["outside"] >= 5, checked


def _lp_feasible_inflated(
    problem: WorkspaceProblem, criterion: str, p: np.ndarray, R: np.ndarray, delta: float
) -> bool:
    """LP feasibility of the required box grown by ``delta`` [N] on every side (scaled)."""
    centre, half = problem.required_box(criterion)
    grown = half + delta / problem.scale
    inflated = WorkspaceProblem(
        problem.robot,
        gravity=np.zeros(3),
        wrench_min=-centre - grown,
        wrench_max=-centre + grown,
        criteria=("wrench_feasible",),
        moment_length=problem.length,
    )
    return LpPose(inflated).solve(p, R)[0]["wrench_feasible"]


def test_margin_bounds_the_lp_uniform_inflation() -> None:
    """Growing the box by delta on every side (a cube of half delta, in the metric) keeps it
    feasible up to delta* = min over facets of m_k / |n_k|_1, found by bisection on the LP
    alone; since 1 <= |n|_1 <= sqrt(6) for a unit normal, margin / sqrt(6) <= delta* <= margin."""
    rng = np.random.default_rng(31)
    checked = 0
    for _ in range(12):
        problem = _random_problem(rng)
        ext = np.max(np.abs(problem.robot.frame_anchors), axis=0)
        p = rng.uniform(-0.5, 0.5, 3) * ext
        R = _rotation(rng, 0.4)
        m = _margin(problem, p, R)["wrench_feasible"]
        if m < 1e-3:
            continue
        lo, hi = 0.0, 2.0 * m
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if _lp_feasible_inflated(problem, "wrench_feasible", p, R, mid):
                lo = mid
            else:
                hi = mid
        # band: the LP's acceptance of 1e-9 N bound violations, as in the shift test
        assert m / np.sqrt(6.0) - BOX_BAND <= lo <= m + BOX_BAND, (lo, m)
        checked += 1
    assert checked >= 5


def test_closure_margin_scales_with_tension_max() -> None:
    """The closure margin is defined at tension_max: doubling it doubles the margin and
    keeps the LP's answer (closure ignores the limits)."""
    rng = np.random.default_rng(23)
    problem = _random_problem(rng)
    doubled = WorkspaceProblem(
        problem.robot.replace(tension_max=2.0 * problem.robot.tension_max),
        criteria=("wrench_closure",),
    )
    for _ in range(10):
        p = rng.uniform(-0.5, 0.5, 3)
        R = _rotation(rng, 0.3)
        a = _margin(problem, p, R)["wrench_closure"]
        b = _margin(doubled, p, R)["wrench_closure"]
        assert abs(b - 2.0 * a) <= ROUND_OFF * max(1.0, abs(a))
        if abs(a) > tolerance_band(problem, "wrench_closure"):
            assert LpPose(doubled).solve(p, R)[0]["wrench_closure"] == (a > 0)


# ----------------------------------------------------------------- chunks and resume
class _Interrupt(Exception):
    pass


def test_resume_from_a_stored_partial_table(tmp_path) -> None:
    """An interrupted run resumes from its stored chunks and ends with the same table; a
    table of another problem is not resumed."""
    problem = WorkspaceProblem(CROSSED, wrench_min=-BOX, wrench_max=BOX)
    grid = PoseGrid((-0.8, 0.8, 5), (-1.6, 1.6, 6), (-0.8, 0.8, 7), [[0, 0, 0], [0, 0, 0.2]])
    whole = compute_margins(problem, grid, progress=False)
    path = tmp_path / "margins.npz"
    calls = []

    def save_then_stop(table: MarginTable) -> None:
        table.save(path)
        calls.append(table.done)
        if len(calls) == 2:
            raise _Interrupt

    with pytest.raises(_Interrupt):
        compute_margins(problem, grid, chunk_size=50, on_chunk=save_then_stop, progress=False)
    partial = MarginTable.load(path, problem.digest() + grid.digest())
    assert partial is not None
    assert partial.done == 100
    assert not partial.complete
    resumed_at: list[int] = []
    table = compute_margins(
        problem,
        grid,
        chunk_size=50,
        partial=partial,
        on_chunk=lambda t: resumed_at.append(t.done),
        progress=False,
    )
    assert resumed_at[0] == 150
    assert table.complete
    for c in CRITERIA:
        np.testing.assert_array_equal(table.margins[c], whole.margins[c])
    other = WorkspaceProblem(CROSSED)
    assert MarginTable.load(path, other.digest() + grid.digest()) is None


def test_chunk_function_survives_pickling() -> None:
    """margins_chunk's arguments pickle (as they must to reach a Dask worker) and give the
    same margins after the round trip."""
    import pickle

    problem = WorkspaceProblem(CROSSED, wrench_min=-BOX, wrench_max=BOX)
    grid = PoseGrid((-0.5, 0.5, 3), (-1.0, 1.0, 3), (-0.5, 0.5, 3), [[0.0, 0.1, 0.0]])
    args = (problem, *grid.chunk(0, len(grid)))
    here, _ = margins_chunk(*args)
    there, _ = margins_chunk(*pickle.loads(pickle.dumps(args)))
    for c in CRITERIA:
        np.testing.assert_array_equal(here[c], there[c])


def test_grid_order_and_orientations() -> None:
    """Pose k of a grid is (orientation, x, y, z) = unravel_index(k), z fastest."""
    grid = PoseGrid((0.0, 0.2, 3), (-0.1, 0.1, 2), (0.5, 0.5, 1), [[0, 0, 0], [0.1, 0, 0]])
    positions, rotations, index = grid.chunk(0, len(grid))
    assert len(grid) == 12
    assert positions.shape == (12, 3)
    np.testing.assert_allclose(positions[1], [0.0, 0.1, 0.5], atol=1e-15)
    np.testing.assert_allclose(positions[2], [0.1, -0.1, 0.5], atol=1e-15)
    assert index.tolist() == [0] * 6 + [1] * 6
    np.testing.assert_allclose(grid.rotation_vectors(6, 7), [[0.1, 0.0, 0.0]])
    np.testing.assert_allclose(rotations[1], quat_to_matrix(rotvec_to_quat([0.1, 0, 0])))


# ------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"wrench_min": [1, 0, 0, 0, 0, 0], "wrench_max": np.zeros(6)}, "wrench_min"),
        ({"wrench_min": np.zeros(6)}, "wrench_max"),
        ({"wrench_min": np.zeros(5), "wrench_max": np.zeros(5)}, "wrench_min"),
        ({"criteria": ("wrench_feasible", "reachable")}, "criteria"),
        ({"criteria": ()}, "criteria"),
        ({"moment_length": -0.1}, "moment_length"),
        ({"gravity": [0, 0]}, "gravity"),
    ],
)
def test_bad_problem(kwargs: dict, field: str) -> None:
    with pytest.raises(CdrpmError) as info:
        WorkspaceProblem(CROSSED, **kwargs)
    message = str(info.value)
    assert message.startswith(field + ":")
    assert "\n" not in message


@pytest.mark.parametrize(
    ("axis", "field"),
    [
        ((0.0, 1.0, 0), "x"),
        ((1.0, 0.0, 5), "x"),
        ((0.0, 1.0, 2.5), "x"),
        ((0.0, 1.0), "x"),
        ((0.0, 1.0, 1), "x"),
    ],
)
def test_bad_grid(axis: tuple, field: str) -> None:
    with pytest.raises(CdrpmError) as info:
        PoseGrid(axis, (0.0, 0.0, 1), (0.0, 0.0, 1))  # type: ignore[arg-type]
    assert str(info.value).startswith(field + ":")


def test_large_grid_needs_allow_large() -> None:
    """More than 1e8 poses need an explicit allow_large; nothing is allocated either way."""
    axis = (0.0, 1.0, 1000)
    with pytest.raises(CdrpmError, match=r"^allow_large: the grid has 1e\+09 poses"):
        PoseGrid(axis, axis, axis)
    assert len(PoseGrid(axis, axis, axis, allow_large=True)) == 10**9


def test_bands_are_stated() -> None:
    """The band of each criterion, as documented [N]."""
    problem = WorkspaceProblem(CROSSED)
    assert tolerance_band(problem, "static") == BOX_BAND
    assert tolerance_band(problem, "wrench_closure") == CLOSURE_BAND_RTOL * 5000.0


# ------------------------------------------------------------------------- benchmark
def test_benchmark_reports_speed_and_agreement() -> None:
    """A small run of the benchmark: figures present, positive, methods agree."""
    out = benchmark_capacity_margin(n_poses=8000, lp_poses=20, seed=1)
    assert out["poses"] == 8000
    assert out["lp_poses"] == 20
    assert out["box_vertices"] == 64
    assert out["margin_poses_per_s"] > 0
    assert out["lp_poses_per_s"] > 0
    assert out["speedup_vs_lp"] == pytest.approx(out["margin_poses_per_s"] / out["lp_poses_per_s"])
    assert out["seconds_per_million_poses"] == pytest.approx(1e6 / out["margin_poses_per_s"])
    assert out["threads"] >= 1
    assert out["disagree"] == 0
