"""Workspaces: where the platform can be held, by two independent methods.

Criteria (:data:`CRITERIA`), at a pose (position of G in the fixed frame A [m], rotation
B -> A):

* ``"static"``: the cables hold the platform against gravity alone with tensions in
  ``[tension_min, tension_max]``;
* ``"wrench_feasible"``: they also resist every external wrench of the box
  ``[wrench_min, wrench_max]`` [N; N m] (at G, in A) on top of gravity;
* ``"wrench_closure"``: positive tensions produce any wrench (limits ignored).

Sign convention: an external wrench ``w_e`` and gravity act on the platform, so the cables
must supply ``W tau = -w_e - [M g; 0]``. The required (cable) wrench set is the box of centre
``[-M g; 0] - (wrench_min + wrench_max) / 2`` and half widths ``(wrench_max - wrench_min) / 2``.

Metric: a moment counts as a force times ``moment_length`` [m] (default: the largest
distance of a platform anchor from G), i.e. ``[F; M]`` [N; N m] is measured as
``[F; M / moment_length]`` [N]. Every margin is in N in that metric.

Methods:
* geometric (:func:`compute_margins`, compiled kernel :mod:`cdrpm_ref.workspaces.kernel`):
  capacity margin by hyperplane shifting for ``static`` and ``wrench_feasible``, the
  hyperplane test for ``wrench_closure``; a pose is in a workspace when its margin is > 0;
* LP (:func:`cdrpm_ref.workspaces.lp.lp_workspace`): feasibility of every vertex of
  the required box, and a strictly positive null vector of the structure matrix, by DAQP.

Rank convention: a pose whose structure matrix has rank < 6 (rank ratio below
:data:`RANK_RTOL`, see :func:`cdrpm_ref.workspaces.kernel.rank_ratio`) is outside every
workspace for both methods; its margins are at most 0. Definitions, formulas and the
tolerance band: ``docs/workspace.md``.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.kernels.data import kernel_array
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array
from cdrpm_ref.workspaces.poses import MAX_POSES, PoseArrays, PoseGrid, Poses

__all__ = [
    "BOX_BAND",
    "CLOSURE_BAND_RTOL",
    "CRITERIA",
    "MAX_POSES",
    "MarginTable",
    "PoseArrays",
    "PoseGrid",
    "Poses",
    "WorkspaceProblem",
    "compute_margins",
    "margins_chunk",
]

#: The workspace criteria, in output order.
CRITERIA: tuple[str, ...] = ("wrench_feasible", "wrench_closure", "static")
#: Criteria decided by the capacity margin of a required wrench box.
BOX_CRITERIA: tuple[str, ...] = ("wrench_feasible", "static")

#: A pose has rank < 6 when ``|r_66| / |r_11|`` of the pivoted QR of the scaled structure
#: matrix is below this. Round-off gives ~1e-16 at an exactly rank-5 pose (the plain
#: pairing's centre); 1e-9 is far above that and far below any real pose, where a 6th
#: direction with a billionth of the authority of the first is no authority at all.
RANK_RTOL = 1e-9
#: 5 columns span a hyperplane when ``min_k |r_kk|`` of their QR is at least this times the
#: largest column norm of ``W~``
#: (same reasoning as :data:`RANK_RTOL`: exactly dependent columns give ~1e-16).
COMBO_RTOL = 1e-9
#: DAQP's primal feasibility tolerance [N] on the tension bounds of the LP method: five
#: decades above the round-off of 5000 N tensions (~1e-12 N), so that an exactly feasible
#: vertex is never refused, and small enough that the LP's answer is exact to 1e-9 N.
LP_PRIMAL_TOL = 1e-9
#: DAQP's singularity tolerance on the pivots of its active-set factorisation (default
#: 3.7e-11). Near the closure boundary the LP's tensions (>= 1 N) grow like 1 / (relative
#: closure margin) and those pivots shrink with them: at the default DAQP refuses poses whose
#: relative margin is below ~1e-5, at 1e-16 it decides them down to ~3e-8 (measured on random
#: robots). Answers are verified (:mod:`cdrpm_ref.workspaces.lp`), so a false "feasible" from a
#: singular factorisation is caught.
LP_SING_TOL = 1e-16
#: Tolerance band of the box criteria [N]: poses with ``|margin| <=`` this may be decided
#: differently by the two methods and are counted apart. The LP accepts tensions 1e-9 N
#: outside the limits, a wrench error of at most 1e-9 N * sum_j |w~_j| <= 1.7e-8 N for
#: n <= 12 cables of column norm <= sqrt(2); the margins carry round-off of about
#: eps * n * tension_max ~ 1e-11 N. Measured on random robots: disagreements only below
#: 3e-10 N. 1e-6 N leaves fifty times the bound and is far below any force a drive resolves.
BOX_BAND = 1e-6
#: Tolerance band of wrench closure, relative to tension_max. Near the closure boundary the
#: LP's least tensions with every tension >= 1 N grow like tension_max / margin, and DAQP stops
#: resolving them at ratios of ~1e8: measured on random robots, it refuses closure poses up to
#: a margin of 3.5e-8 tension_max and none beyond. 1e-6 tension_max leaves thirty times that.
CLOSURE_BAND_RTOL = 1e-6
#: Chunks of fewer poses run on one thread (starting the pool costs ~0.1-30 ms, the
#: work ~20 us per pose).
SERIAL_BELOW = 256
#: Default number of poses per chunk of the geometric method (about 2 s at 3e4 poses/s).
CHUNK_SIZE = 1 << 16


# ------------------------------------------------------------------------------- the problem
def _vector6(name: str, value: object) -> Array:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CdrpmError(f"{name}: not an array of numbers ({exc})") from None
    if arr.shape != (6,):
        raise CdrpmError(f"{name}: shape {arr.shape}, expected 6 numbers [N, N, N, N m, N m, N m]")
    if not np.all(np.isfinite(arr)):
        raise CdrpmError(f"{name}: contains a non-finite number")
    return arr


def default_moment_length(robot: Robot) -> float:
    """The largest distance of a platform anchor from G [m]."""
    return float(np.max(np.linalg.norm(robot.platform_anchors, axis=1)))


def combos_of(n: int) -> tuple[Array, Array]:
    """Every set of 5 of ``n`` columns, (C, 5), and the other columns of each, (C, n - 5)."""
    combos = np.array(list(itertools.combinations(range(n), 5)), dtype=np.int64)
    others = np.array(
        [[j for j in range(n) if j not in set(c)] for c in combos.tolist()], dtype=np.int64
    )
    return combos, others.reshape(len(combos), n - 5)


@dataclass(frozen=True, eq=False)
class WorkspaceProblem:
    """What a workspace is computed for: a robot, gravity, a wrench box and the criteria.

    Args:
        robot: the robot (its anchors and tension limits [N]).
        gravity: (3,) gravitational acceleration in A [m/s^2].
        wrench_min: (6,) lower corner of the external wrench box [N; N m] at G in A, or None
            (with ``wrench_max``) for gravity alone.
        wrench_max: (6,) upper corner, >= ``wrench_min`` component-wise.
        criteria: which of :data:`CRITERIA` to compute (kept in :data:`CRITERIA` order).
        moment_length: length [m] that turns a moment into a force; None for the default
            :func:`default_moment_length`.
    """

    robot: Robot
    gravity: Array = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    wrench_min: Array | None = None
    wrench_max: Array | None = None
    criteria: tuple[str, ...] = CRITERIA
    moment_length: float | None = None

    def __post_init__(self) -> None:
        try:
            g = np.array(self.gravity, dtype=float)
        except (TypeError, ValueError) as exc:
            raise CdrpmError(f"gravity: not an array of numbers ({exc})") from None
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise CdrpmError(f"gravity: {g.tolist()}, expected 3 finite numbers [m/s^2]")
        object.__setattr__(self, "gravity", g)
        if (self.wrench_min is None) != (self.wrench_max is None):
            missing = "wrench_max" if self.wrench_max is None else "wrench_min"
            raise CdrpmError(f"{missing}: missing (give both wrench_min and wrench_max, or none)")
        if self.wrench_min is not None:
            lo = _vector6("wrench_min", self.wrench_min)
            hi = _vector6("wrench_max", self.wrench_max)
            bad = np.flatnonzero(lo > hi)
            if bad.size:
                i = int(bad[0])
                raise CdrpmError(
                    f"wrench_min: component {i} ({lo[i]}) exceeds wrench_max ({hi[i]})"
                )
            object.__setattr__(self, "wrench_min", lo)
            object.__setattr__(self, "wrench_max", hi)
        crit = tuple(self.criteria)
        unknown = [c for c in crit if c not in CRITERIA]
        if unknown:
            raise CdrpmError(f"criteria: unknown {unknown[0]!r}, expected some of {list(CRITERIA)}")
        if not crit:
            raise CdrpmError("criteria: empty, expected some of " + str(list(CRITERIA)))
        object.__setattr__(self, "criteria", tuple(c for c in CRITERIA if c in crit))
        if self.moment_length is None:
            length = default_moment_length(self.robot)
            if not length > 0:
                raise CdrpmError("moment_length: every platform anchor is at G, give one")
        else:
            try:
                length = float(self.moment_length)
            except (TypeError, ValueError):
                raise CdrpmError(f"moment_length: {self.moment_length!r}, not a number") from None
            if not (np.isfinite(length) and length > 0):
                raise CdrpmError(f"moment_length: {length} m, must be a finite number > 0")
        object.__setattr__(self, "moment_length", length)

    @property
    def length(self) -> float:
        """The moment length [m] in use."""
        assert self.moment_length is not None
        return float(self.moment_length)

    @property
    def scale(self) -> Array:
        """(6,) weights that map ``[F; M]`` [N; N m] to the metric's ``[F; M / l]`` [N]."""
        return np.concatenate([np.ones(3), np.full(3, 1.0 / self.length)])

    def required_box(self, criterion: str) -> tuple[Array, Array]:
        """Centre and half widths (6,) of the cable wrench box of a box criterion [N; N m].

        Args:
            criterion: ``"static"`` or ``"wrench_feasible"`` (the latter equals the former when
                the problem has no wrench box).
        """
        if criterion not in BOX_CRITERIA:
            raise CdrpmError(f"criterion: {criterion!r} has no wrench box")
        weight = np.r_[-self.robot.mass * self.gravity, np.zeros(3)]
        if criterion == "static" or self.wrench_min is None:
            return weight, np.zeros(6)
        assert self.wrench_max is not None
        return (
            weight - 0.5 * (self.wrench_min + self.wrench_max),
            0.5 * (self.wrench_max - self.wrench_min),
        )

    def box_vertices(self, criterion: str) -> Array:
        """(V, 6) distinct vertices of the cable wrench box [N; N m]; V = 2^k for k widths > 0."""
        centre, half = self.required_box(criterion)
        wide = np.flatnonzero(half > 0)
        signs = np.array(list(itertools.product((-1.0, 1.0), repeat=wide.size)))
        vertices = np.tile(centre, (len(signs), 1))
        vertices[:, wide] += signs * half[wide]
        return vertices

    def digest(self) -> str:
        """A hash of everything the margins depend on (robot, gravity, box, metric,
        criteria, tolerances), to tell a stored partial result of this problem."""
        r = self.robot
        payload = {
            "frame": r.frame_anchors.tolist(),
            "platform": r.platform_anchors.tolist(),
            "mass": r.mass,
            "limits": [r.tension_min.tolist(), r.tension_max.tolist()],
            "gravity": self.gravity.tolist(),
            "box": None
            if self.wrench_min is None or self.wrench_max is None
            else [self.wrench_min.tolist(), self.wrench_max.tolist()],
            "criteria": list(self.criteria),
            "moment_length": self.length,
            "tolerances": [RANK_RTOL, COMBO_RTOL],
            **(
                {}
                if r.pulleys is None
                else {
                    "pulleys": [
                        r.pulleys.fixed_location.tolist(),
                        r.pulleys.cable_entry_vector.tolist(),
                        r.pulleys.pulley_radius.tolist(),
                    ]
                }
            ),
        }
        return hashlib.sha256(json.dumps(payload).encode()).hexdigest()[:16]


# ----------------------------------------------------------------------- geometric method
@dataclass(eq=False)
class MarginTable:
    """Margins of the geometric method over a pose sequence, possibly partial.

    Attributes:
        criteria: the criteria, in :data:`CRITERIA` order.
        margins: criterion -> (N,) margin [N]; NaN beyond ``done``.
        rank_ratio: (N,) rank ratio of the scaled structure matrix; NaN beyond ``done``.
        done: poses computed, from the first.
        digest: hash of the problem and the poses it belongs to.
    """

    criteria: tuple[str, ...]
    margins: dict[str, Array]
    rank_ratio: Array
    done: int
    digest: str

    @classmethod
    def empty(cls, criteria: Iterable[str], n: int, digest: str) -> MarginTable:
        """A table of ``n`` poses with nothing computed."""
        crit = tuple(criteria)
        return cls(crit, {c: np.full(n, np.nan) for c in crit}, np.full(n, np.nan), 0, digest)

    def __len__(self) -> int:
        return int(len(self.rank_ratio))

    @property
    def complete(self) -> bool:
        """Whether every pose is computed."""
        return self.done == len(self)

    def flags(self, criterion: str) -> Array:
        """(done,) bool: in the workspace of ``criterion`` (margin > 0)."""
        return np.asarray(self.margins[criterion][: self.done] > 0.0)

    def rank_deficient(self) -> Array:
        """(done,) bool: rank < 6 by the convention (ratio below :data:`RANK_RTOL`)."""
        return np.asarray(~(self.rank_ratio[: self.done] >= RANK_RTOL))

    def save(self, path: Path) -> None:
        """Store the table atomically (``.npz``), partial or complete."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp.npz")
        meta = {"criteria": list(self.criteria), "done": self.done, "digest": self.digest}
        arrays: dict[str, Any] = {f"margin_{c}": m for c, m in self.margins.items()}
        arrays["rank_ratio"] = self.rank_ratio
        arrays["meta"] = np.array(json.dumps(meta))
        np.savez(tmp, **arrays)
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: Path, digest: str | None = None) -> MarginTable | None:
        """A stored table, or None if absent, unreadable or of another digest."""
        path = Path(path)
        if not path.exists():
            return None
        try:
            with np.load(path) as data:
                meta = json.loads(str(data["meta"]))
                table = cls(
                    tuple(meta["criteria"]),
                    {c: np.array(data[f"margin_{c}"]) for c in meta["criteria"]},
                    np.array(data["rank_ratio"]),
                    int(meta["done"]),
                    str(meta["digest"]),
                )
        except (OSError, KeyError, ValueError):
            return None
        if digest is not None and table.digest != digest:
            return None
        return table


def _kernel_inputs(problem: WorkspaceProblem) -> dict[str, Any]:
    robot = problem.robot
    robot.refuse_pulleys("the compiled capacity-margin kernel")
    n = robot.n_cables
    boxes = [c for c in problem.criteria if c in BOX_CRITERIA]
    scale = problem.scale
    centres = np.zeros((len(boxes), 6))
    halves = np.zeros((len(boxes), 6))
    for i, c in enumerate(boxes):
        centre, half = problem.required_box(c)
        centres[i], halves[i] = centre * scale, half * scale
    return {
        "frame_anchors": kernel_array(robot.frame_anchors),
        "platform_anchors": kernel_array(robot.platform_anchors),
        "tension_min": np.full(n, robot.tension_min),
        "tension_max": np.full(n, robot.tension_max),
        "inv_moment_length": 1.0 / problem.length,
        "set_centre": centres,
        "set_half": halves,
        "want_closure": "wrench_closure" in problem.criteria,
        "boxes": boxes,
    }


def margins_chunk(
    problem: WorkspaceProblem, positions: Array, rotations: Array, rotation_index: Array
) -> tuple[dict[str, Array], Array]:
    """Margins [N] and rank ratios of one chunk of poses (a pure function, for Dask).

    Args:
        problem: the workspace problem.
        positions: (m, 3) positions of G in A [m].
        rotations: (K, 3, 3) rotations B -> A.
        rotation_index: (m,) int, the rotation of each pose.

    Returns:
        criterion -> (m,) margin [N], and (m,) rank ratios.
    """
    from cdrpm_ref.workspaces.kernel import margins_kernel, margins_kernel_serial

    inputs = _kernel_inputs(problem)
    boxes = inputs.pop("boxes")
    m = len(positions)
    out_sets = np.empty((m, len(boxes)))
    out_closure = np.empty(m)
    out_rank = np.empty(m)
    kernel = margins_kernel if m >= SERIAL_BELOW else margins_kernel_serial
    kernel(
        inputs["frame_anchors"],
        inputs["platform_anchors"],
        kernel_array(positions),
        kernel_array(rotations),
        np.ascontiguousarray(rotation_index, dtype=np.int64),
        inputs["tension_min"],
        inputs["tension_max"],
        inputs["inv_moment_length"],
        inputs["set_centre"],
        inputs["set_half"],
        inputs["want_closure"],
        RANK_RTOL,
        COMBO_RTOL,
        out_sets,
        out_closure,
        out_rank,
    )
    margins = {c: out_sets[:, i] for i, c in enumerate(boxes)}
    if inputs["want_closure"]:
        margins["wrench_closure"] = out_closure
    return {c: margins[c] for c in problem.criteria}, out_rank


def _progress_enabled(progress: bool | None) -> bool:
    return sys.stderr.isatty() if progress is None else progress


def compute_margins(
    problem: WorkspaceProblem,
    poses: Poses,
    chunk_size: int = CHUNK_SIZE,
    partial: MarginTable | None = None,
    on_chunk: Callable[[MarginTable], None] | None = None,
    progress: bool | None = None,
) -> MarginTable:
    """The geometric method over a pose sequence, chunk by chunk, resumable.

    Args:
        problem: the workspace problem.
        poses: the poses (:class:`PoseGrid`, :class:`PoseArrays` or any :class:`Poses`).
        chunk_size: poses per kernel call.
        partial: a stored table of this problem and these poses to resume from (ignored,
            with a fresh start, when its digest or length differ).
        on_chunk: called with the table after every chunk (e.g. ``table.save(path)``).
        progress: show a tqdm bar; None for "when stderr is a terminal".

    Returns:
        The complete :class:`MarginTable`.
    """
    from tqdm import tqdm

    if chunk_size < 1:
        raise CdrpmError(f"chunk_size: {chunk_size}, must be >= 1")
    n = len(poses)
    digest = problem.digest() + poses.digest()
    if partial is not None and partial.digest == digest and len(partial) == n:
        table = partial
    else:
        table = MarginTable.empty(problem.criteria, n, digest)
    with tqdm(
        total=n,
        initial=table.done,
        desc="workspace margins",
        unit="pose",
        unit_scale=True,
        disable=not _progress_enabled(progress),
        leave=False,
    ) as bar:
        while table.done < n:
            start = table.done
            stop = min(n, start + chunk_size)
            margins, ratio = margins_chunk(problem, *poses.chunk(start, stop))
            for c in table.criteria:
                table.margins[c][start:stop] = margins[c]
            table.rank_ratio[start:stop] = ratio
            table.done = stop
            bar.update(stop - start)
            if on_chunk is not None:
                on_chunk(table)
    return table
