"""The LP method of :mod:`cdrpm_ref.workspaces.geometric`, one pose at a time, by DAQP, and the two
methods compared pose by pose.

At a pose, with the structure matrix ``W`` of :meth:`cdrpm_ref.Robot.structure_matrix` (built
by numpy, independently of the compiled kernel) scaled to the metric, ``W~ = S W`` with
``S = diag(1, 1, 1, 1/l, 1/l, 1/l)``:

* a box criterion holds when every vertex ``v`` of the required (cable) wrench box is
  producible: ``{tau : W~ tau = S v, tension_min <= tau <= tension_max}`` is not empty (the
  box lies in the convex wrench zonotope exactly when its vertices do);
* wrench closure holds when ``{tau : W~ tau = 0, tau >= 1 N}`` is not empty: a strictly
  positive tension vector in the null space (any such vector scales to ``tau >= 1``).

Each feasibility problem is solved as DAQP's least-distance problem ``min |tau - tau_0|^2``
over that set (``tau_0`` the mid tensions, or 0 for closure): strictly convex, so DAQP's
dual active-set method needs no proximal iterations, and its exit flag is 1 exactly when
the set is non-empty (to :data:`cdrpm_ref.workspaces.geometric.LP_PRIMAL_TOL` on the bounds) and -1
when it is empty. The problem is set up once per pose and only the equality right-hand side
changes from vertex to vertex.

A pose of rank < 6 (:data:`cdrpm_ref.workspaces.geometric.RANK_RTOL` on the same rank ratio as the
geometric method, computed on this ``W~``) is infeasible for every criterion and no LP is
solved there.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from cdrpm_ref.rotation import Array
from cdrpm_ref.workspaces.geometric import (
    BOX_BAND,
    BOX_CRITERIA,
    CLOSURE_BAND_RTOL,
    LP_PRIMAL_TOL,
    LP_SING_TOL,
    RANK_RTOL,
    MarginTable,
    WorkspaceProblem,
    _progress_enabled,
)
from cdrpm_ref.workspaces.kernel import rank_ratio
from cdrpm_ref.workspaces.poses import Poses

#: DAQP exit flags: optimal, optimal with soft constraints (never set here), infeasible.
_OPTIMAL = (1, 2)
_INFEASIBLE = -1
#: DAQP's infinity (its DAQP_INF), an absent upper bound [N].
_INF = 1e30
#: An answer is verified to this relative accuracy: bounds violated by at most
#: ``2 LP_PRIMAL_TOL + VERIFY_RTOL max|tau|`` [N], ``|W~ tau - v| <= VERIFY_RTOL sum|tau|``
#: [N]. Near the closure boundary the tensions reach 1e8 N for a 1 N lower bound and the
#: active-set solution carries a relative round-off of up to ~1e-9 (measured); a wrong
#: "optimal" answer from a singular factorisation misses by orders of magnitude more.
VERIFY_RTOL = 1e-8


class LpPose:
    """Solve the LP criteria of a problem at one pose after another.

    Attributes:
        trouble: criterion -> LPs that DAQP ended with another exit flag (cycling, iteration
            limit), or whose "optimal" tensions fail the check (:data:`VERIFY_RTOL`), and
            poses whose equality rows DAQP refuses as dependent (a rank ratio just above
            :data:`~cdrpm_ref.workspaces.geometric.RANK_RTOL`); all counted as infeasible.
    """

    def __init__(self, problem: WorkspaceProblem) -> None:
        self.problem = problem
        robot = problem.robot
        n = robot.n_cables
        self.n = n
        self.scale = problem.scale
        self.vertices = {c: problem.box_vertices(c) * self.scale for c in BOX_CRITERIA}
        self.lo = np.full(n, robot.tension_min)
        self.hi = np.full(n, robot.tension_max)
        self.mid = 0.5 * (self.lo + self.hi)
        self.sense = np.r_[np.zeros(n, dtype=np.int32), np.full(6, 5, dtype=np.int32)]
        self.trouble: Counter[str] = Counter()
        self._work = (np.empty((6, n)), np.empty((6, 6)), np.empty(6))

    def _model(self, W: Array, lo: Array, hi: Array, ref: Array, rhs: Array) -> object | None:
        """A DAQP model of the pose, or None when DAQP refuses the equality rows as
        dependent (exit flag -6: ``W~`` is rank 6 by the convention but singular to it)."""
        import daqp

        model = daqp.Model()
        model.settings = {"primal_tol": LP_PRIMAL_TOL, "sing_tol": LP_SING_TOL}
        flag, _ = model.setup(
            np.eye(self.n),
            -ref,
            W,
            np.concatenate((hi, rhs)),
            np.concatenate((lo, rhs)),
            self.sense.copy(),
        )
        return model if flag >= 0 else None

    def _feasible(
        self, model: object, criterion: str, W: Array, lo: Array, hi: Array, rhs: Array
    ) -> bool:
        model.update(  # type: ignore[attr-defined]
            bupper=np.concatenate((hi, rhs)),
            blower=np.concatenate((lo, rhs)),
            sense=self.sense.copy(),
        )
        x, _, flag, _ = model.solve()  # type: ignore[attr-defined]
        if flag == _INFEASIBLE:
            return False
        if flag in _OPTIMAL:
            x = np.asarray(x)
            slack = 2.0 * LP_PRIMAL_TOL + VERIFY_RTOL * float(np.max(np.abs(x)))
            bounds_ok = np.all(x >= lo - slack) and np.all(x <= hi + slack)
            residual = float(np.max(np.abs(W @ x - rhs)))
            if bounds_ok and residual <= VERIFY_RTOL * float(np.sum(np.abs(x))):
                return True
        self.trouble[criterion] += 1
        return False

    def solve(self, position: Array, rotation: Array) -> tuple[dict[str, bool], float]:
        """The LP answer of every criterion at one pose.

        Args:
            position: (3,) position of G in A [m].
            rotation: (3, 3) rotation B -> A.

        Returns:
            criterion -> in the workspace, and the rank ratio of ``W~``.
        """
        problem = self.problem
        W = problem.robot.structure_matrix(np.asarray(position), np.asarray(rotation))
        Ws = np.ascontiguousarray(self.scale[:, None] * W)
        ratio = float(rank_ratio(Ws, *self._work))
        answer = dict.fromkeys(problem.criteria, False)
        if not ratio >= RANK_RTOL:
            return answer, ratio
        boxes = [c for c in problem.criteria if c in BOX_CRITERIA]
        if boxes:
            first = self.vertices[boxes[0]][0]
            model = self._model(Ws, self.lo, self.hi, self.mid, first)
            for c in boxes:
                if model is None:
                    self.trouble[c] += 1
                    continue
                answer[c] = all(
                    self._feasible(model, c, Ws, self.lo, self.hi, v) for v in self.vertices[c]
                )
        if "wrench_closure" in problem.criteria:
            ones = np.ones(self.n)
            top = np.full(self.n, _INF)
            zero = np.zeros(6)
            model = self._model(Ws, ones, top, np.zeros(self.n), zero)
            if model is None:
                self.trouble["wrench_closure"] += 1
                return answer, ratio
            answer["wrench_closure"] = self._feasible(model, "wrench_closure", Ws, ones, top, zero)
        return answer, ratio


# ------------------------------------------------------------------------------ LP method
@dataclass(eq=False)
class LpTable:
    """Answers of the LP method over a pose sequence.

    Attributes:
        criteria: the criteria, in :data:`CRITERIA` order.
        flags: criterion -> (N,) bool, in the workspace by LP.
        rank_ratio: (N,) rank ratio of the scaled structure matrix (numpy-built).
        solver_trouble: criterion -> number of LPs DAQP ended with neither "optimal" nor
            "infeasible" (counted as infeasible).
    """

    criteria: tuple[str, ...]
    flags: dict[str, Array]
    rank_ratio: Array
    solver_trouble: dict[str, int]

    def rank_deficient(self) -> Array:
        """(N,) bool: rank < 6 by the convention."""
        return np.asarray(~(self.rank_ratio >= RANK_RTOL))


def lp_workspace(problem: WorkspaceProblem, poses: Poses, progress: bool | None = None) -> LpTable:
    """The LP method over a pose sequence (DAQP, one pose at a time).

    Args:
        problem: the workspace problem.
        poses: the poses.
        progress: show a tqdm bar; None for "when stderr is a terminal".
    """
    from tqdm import tqdm

    from cdrpm_ref.workspaces.lp import LpPose

    n = len(poses)
    solver = LpPose(problem)
    flags = {c: np.zeros(n, dtype=bool) for c in problem.criteria}
    ratio = np.empty(n)
    step = 4096
    with tqdm(
        total=n,
        desc="workspace LP",
        unit="pose",
        unit_scale=True,
        disable=not _progress_enabled(progress),
        leave=False,
    ) as bar:
        for start in range(0, n, step):
            stop = min(n, start + step)
            positions, rotations, index = poses.chunk(start, stop)
            for i in range(stop - start):
                answer, ratio[start + i] = solver.solve(positions[i], rotations[index[i]])
                for c in problem.criteria:
                    flags[c][start + i] = answer[c]
            bar.update(stop - start)
    return LpTable(problem.criteria, flags, ratio, dict(solver.trouble))


# ----------------------------------------------------------------------------- comparison
@dataclass(frozen=True)
class Agreement:
    """The two methods compared on one criterion.

    Attributes:
        criterion: the criterion.
        poses: poses compared.
        inside: poses in the workspace by the margin (margin > 0).
        inside_lp: poses in the workspace by LP.
        in_band: poses with |margin| <= band [N], where the methods may differ.
        disagree_in_band: poses in the band that the methods decide differently.
        disagree: poses outside the band that the methods decide differently (a bug).
        rank_deficient: poses of rank < 6 by the margin's rank test.
        rank_mismatch: poses whose rank is decided differently by the two methods.
        band: the tolerance band [N].
    """

    criterion: str
    poses: int
    inside: int
    inside_lp: int
    in_band: int
    disagree_in_band: int
    disagree: int
    rank_deficient: int
    rank_mismatch: int
    band: float


def tolerance_band(problem: WorkspaceProblem, criterion: str) -> float:
    """The band [N] around margin 0 where the two methods may disagree, per criterion:
    :data:`BOX_BAND` for the box criteria, :data:`CLOSURE_BAND_RTOL` * tension_max for
    closure."""
    if criterion == "wrench_closure":
        return CLOSURE_BAND_RTOL * float(np.max(problem.robot.tension_max))
    return BOX_BAND


def compare(problem: WorkspaceProblem, margins: MarginTable, lp: LpTable) -> dict[str, Agreement]:
    """Pose-by-pose comparison of the two methods, per criterion.

    Args:
        problem: the workspace problem (for the tolerance bands).
        margins: the geometric method's table (its computed poses are compared).
        lp: the LP method's table over the same poses.
    """
    n = margins.done
    out = {}
    rank_m = margins.rank_deficient()
    rank_l = lp.rank_deficient()[:n]
    for c in margins.criteria:
        band = tolerance_band(problem, c)
        m = margins.margins[c][:n]
        flag = m > 0.0
        flag_lp = lp.flags[c][:n]
        near = np.abs(m) <= band
        differ = flag != flag_lp
        out[c] = Agreement(
            criterion=c,
            poses=n,
            inside=int(flag.sum()),
            inside_lp=int(flag_lp.sum()),
            in_band=int(near.sum()),
            disagree_in_band=int((differ & near).sum()),
            disagree=int((differ & ~near).sum()),
            rank_deficient=int(rank_m.sum()),
            rank_mismatch=int((rank_m != rank_l).sum()),
            band=band,
        )
    return out
