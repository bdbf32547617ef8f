"""Force distribution (redundancy resolution): cable tensions that produce a wanted wrench.

An over-constrained robot has n cables for m = 6 degrees of freedom, so the wrench equation
``W @ tau = w`` has an (n - m)-dimensional family of solutions; a force distribution picks one
with every tension inside ``[tension_min, tension_max]``.

Frames and units: ``W`` is :meth:`cdrpm_ref.Robot.structure_matrix` (``-J^T``, shape (m, n)),
mapping tensions ``tau`` [N] to the wrench ``w = [F; M]`` the cables apply to the platform at its
centre of mass G, in the fixed frame A (force [N], moment [N m]). ``w`` is what the cables must
supply: to hold the platform still against gravity ``(0, 0, -9.81) m/s^2`` it is
``[0, 0, M g, 0, 0, 0]``.

Methods (``distribute(..., method=...)``):

- ``"closed_form"``: Pott's closed-form method, ``tau = tau_m + W^+ (w - W tau_m)`` with
  ``tau_m = (tension_min + tension_max) / 2``: the solution nearest to the mean tension in the
  Euclidean norm, found with one pseudo-inverse and no iteration. It ignores the limits, so it
  fails whenever that nearest solution leaves the box.
- ``"improved_closed_form"``: Pott's improved closed form (A. Pott, "An improved force
  distribution algorithm for over-constrained cable-driven parallel robots", Computational
  Kinematics 2013, pp. 139-146): while a tension leaves its limits, fix the most violating cable
  at the violated limit, move its contribution to the wanted wrench and repeat the closed form
  with the remaining cables; infeasible once fewer than m cables are left. At most n - m + 1
  pseudo-inverses.
- ``"qp"``: the quadratic program ``min ||tau - tau_ref||^2 s.t. W tau = w,
  tension_min <= tau <= tension_max``, solved exactly by an active-set method. It finds a
  solution whenever one exists; when the closed form is in the limits and ``tau_ref`` is the mean
  it returns the closed form (the same problem with no bound active).

The QP solver is DAQP (``daqp`` on PyPI): an MIT-licensed dual active-set solver for small dense
QPs, with native box bounds and equality rows, wheels for CPython 3.11 x86_64 and no dependency
beyond NumPy (quadprog is GPL, proxsuite a much larger build aimed at sparse and batched
problems).

Pretension: all three methods measure from ``pretension`` (``tau_m`` / ``tau_ref``); by default
it is the mean ``(tension_min + tension_max) / 2``, Pott's definition, so that the three methods
solve the same problem whenever no limit is active and can be compared. A controller that wants
low tensions passes a low one, e.g. ``tension_min + 0.1 * (tension_max - tension_min)``.

Infeasible wrenches: every function returns a :class:`Distribution` with ``feasible=False``
rather than raising; the caller decides (counts it, or calls
:meth:`Distribution.raise_if_infeasible`, which raises :class:`InfeasibleWrench`, a
:class:`~cdrpm_ref.errors.CdrpmError`). Returned tensions are always inside the limits (clipped
into them when infeasible), never negative. Bad input raises :class:`~cdrpm_ref.errors.CdrpmError`
naming the argument.

:func:`wrench_feasible` decides feasibility independently of these methods by a linear program
(SciPy's HiGHS); :func:`feasibility_margin` says by how much [N].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rotation import Array

if TYPE_CHECKING:
    from cdrpm_ref.rigid.robot import Robot

Method = Literal["qp", "closed_form", "improved_closed_form"]

#: The method names :func:`distribute` accepts.
METHODS: tuple[Method, ...] = ("qp", "closed_form", "improved_closed_form")

#: Default accepted |W tau - w| per component [N or N m]. Round-off at 5000 N tensions is
#: about 1e-12 N, so 1e-6 is far above numerical noise and far below anything a drive resolves.
DEFAULT_TOL = 1e-6


class InfeasibleWrench(CdrpmError):
    """No tensions within the limits produce the wanted wrench (at this pose, by this method)."""


@dataclass(frozen=True, eq=False)  # arrays: compare fields explicitly
class Distribution:
    """The result of a force distribution.

    Attributes:
        tensions: (n,) cable tensions [N], always within ``[tension_min, tension_max]``. When
            infeasible, the method's best in-limit attempt (clipped into the limits; for the QP,
            the in-limit tensions whose wrench is nearest to ``w`` in the least-squares sense).
        feasible: True if ``tensions`` reproduce the wanted wrench to ``tol``.
        method: the method that produced them (one of :data:`METHODS`).
        residual: (m,) ``W @ tensions - w``, force rows [N] then moment rows [N m], in A.
        iterations: closed-form solves (``"closed_form"``: 1; ``"improved_closed_form"``: 1 plus
            cables fixed at a limit) or QP solver iterations (``"qp"``).
        message: why it is infeasible, or ``"ok"``.
    """

    tensions: Array
    feasible: bool
    method: str
    residual: Array
    iterations: int
    message: str = "ok"

    @property
    def residual_norm(self) -> float:
        """Largest component of ``|W @ tensions - w|`` [N or N m]."""
        return float(np.max(np.abs(self.residual))) if self.residual.size else 0.0

    def raise_if_infeasible(self) -> Distribution:
        """Return self if feasible, else raise :class:`InfeasibleWrench`."""
        if not self.feasible:
            raise InfeasibleWrench(
                f"wrench: infeasible by {self.method} ({self.message}; "
                f"residual {self.residual_norm:.3g} N or N m)"
            )
        return self


# ------------------------------------------------------------------------------------ input
def _matrix(W: object) -> Array:
    try:
        arr = np.array(W, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CdrpmError(f"W: not an array of numbers ({exc})") from None
    if arr.ndim != 2 or arr.shape[0] < 1:
        raise CdrpmError(f"W: shape {arr.shape}, expected (m, n)")
    m, n = arr.shape
    if n < m:
        raise CdrpmError(f"W: shape {arr.shape}, needs at least as many cables n as rows m")
    if not np.all(np.isfinite(arr)):
        raise CdrpmError("W: contains a non-finite number")
    return arr


def _vector(name: str, value: object, size: int, scalar_ok: bool) -> Array:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CdrpmError(f"{name}: not an array of numbers ({exc})") from None
    if arr.ndim == 0 and scalar_ok:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        expected = f"a number or ({size},)" if scalar_ok else f"({size},)"
        raise CdrpmError(f"{name}: shape {arr.shape}, expected {expected}")
    if not np.all(np.isfinite(arr)):
        raise CdrpmError(f"{name}: contains a non-finite number")
    return arr


def _inputs(
    W: object, wrench: object, tension_min: object, tension_max: object
) -> tuple[Array, Array, Array, Array]:
    Wa = _matrix(W)
    m, n = Wa.shape
    w = _vector("wrench", wrench, m, scalar_ok=False)
    lo = _vector("tension_min", tension_min, n, scalar_ok=True)
    hi = _vector("tension_max", tension_max, n, scalar_ok=True)
    if np.any(lo < 0):
        raise CdrpmError(f"tension_min: {lo.min()} N, a cable cannot push (must be >= 0)")
    if np.any(hi <= lo):
        i = int(np.argmax(hi <= lo))
        raise CdrpmError(f"tension_max: {hi[i]} N for cable {i}, must exceed tension_min {lo[i]} N")
    return Wa, w, lo, hi


def _tol(tol: object) -> float:
    try:
        value = float(tol)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise CdrpmError(f"tol: {tol!r}, expected a number") from None
    if not (np.isfinite(value) and value > 0):
        raise CdrpmError(f"tol: {value}, must be a finite number > 0")
    return value


# ---------------------------------------------------------------------------------- methods
def _finish(
    W: Array,
    w: Array,
    lo: Array,
    hi: Array,
    raw: Array,
    method: str,
    iterations: int,
    tol: float,
    failure: str | None,
) -> Distribution:
    """Clip into the limits, compute the residual and decide feasibility."""
    tau = np.clip(raw, lo, hi)
    residual = W @ tau - w
    res = float(np.max(np.abs(residual)))
    feasible = failure is None and res <= tol
    if feasible:
        message = "ok"
    elif failure is not None:
        message = failure
    else:
        message = (
            f"residual {res:.3g} N or N m once limit violations of up to "
            f"{float(np.max(np.abs(raw - tau))):.3g} N are clipped"
        )
    tau.setflags(write=False)
    residual.setflags(write=False)
    return Distribution(tau, bool(feasible), method, residual, iterations, message)


def _svd(W: Array) -> tuple[Array, Array, Array]:
    """Thin SVD of W truncated to its numerical rank (NumPy's ``pinv`` cut-off)."""
    U, S, Vt = np.linalg.svd(W, full_matrices=False)
    rank = int(np.sum(S > S[0] * max(W.shape) * np.finfo(float).eps)) if S[0] > 0 else 0
    return U[:, :rank], S[:rank], Vt[:rank]


def _closed_form_raw(W: Array, w: Array, ref: Array) -> Array:
    """``ref + W^+ (w - W ref)``: the solution of ``W tau = w`` nearest to ``ref`` (the
    least-squares one when ``w`` is outside the range of ``W``)."""
    U, S, Vt = _svd(W)
    return np.asarray(ref + Vt.T @ ((U.T @ (w - W @ ref)) / S))


def _closed_form(W: Array, w: Array, lo: Array, hi: Array, ref: Array, tol: float) -> Distribution:
    raw = _closed_form_raw(W, w, ref)
    return _finish(W, w, lo, hi, raw, "closed_form", 1, tol, None)


def _improved_closed_form(
    W: Array, w: Array, lo: Array, hi: Array, ref: Array, tol: float
) -> Distribution:
    m, n = W.shape
    # A violation below this is round-off, not a reason to fix a cable [N]; it is clipped, and
    # moves the wrench by at most |column| * 1e-3 tol.
    slack = 1e-3 * tol
    free = np.ones(n, dtype=bool)
    raw = ref.copy()
    iterations = 0
    failure: str | None = None
    while True:
        iterations += 1
        Wf = W[:, free]
        rhs = w - W[:, ~free] @ raw[~free]
        raw[free] = _closed_form_raw(Wf, rhs, ref[free])
        below = np.where(free, lo - raw, -np.inf)
        above = np.where(free, raw - hi, -np.inf)
        worst = np.maximum(below, above)
        i = int(np.argmax(worst))
        if worst[i] <= slack:
            break
        if int(free.sum()) - 1 < m:
            failure = (
                f"cable {i} violates a limit by {worst[i]:.3g} N with only {int(free.sum())} "
                f"cables left free for {m} wrench components"
            )
            break
        raw[i] = lo[i] if below[i] >= above[i] else hi[i]
        free[i] = False
    return _finish(W, w, lo, hi, raw, "improved_closed_form", iterations, tol, failure)


def _row_space(W: Array, w: Array) -> tuple[Array, Array, float]:
    """Equality rows ``U_r^T W tau = U_r^T w`` of full rank, and |part of w outside range(W)|."""
    Ur, _, _ = _svd(W)
    outside = w - Ur @ (Ur.T @ w)
    return Ur.T @ W, Ur.T @ w, float(np.max(np.abs(outside)))


def _nearest_in_box(W: Array, w: Array, lo: Array, hi: Array) -> Array:
    """In-limit tensions whose wrench is nearest to ``w`` (least squares, bounded)."""
    from scipy.optimize import lsq_linear

    return np.asarray(lsq_linear(W, w, bounds=(lo, hi), method="bvls").x, dtype=float)


def _qp(W: Array, w: Array, lo: Array, hi: Array, ref: Array, tol: float) -> Distribution:
    import daqp

    m, n = W.shape
    A, b, outside = _row_space(W, w)
    if outside > tol:
        raw = _nearest_in_box(W, w, lo, hi)
        return _finish(
            W, w, lo, hi, raw, "qp", 0, tol, f"wrench outside the range of W by {outside:.3g}"
        )
    r = A.shape[0]
    sense = np.concatenate([np.zeros(n, dtype=np.int32), np.full(r, 5, dtype=np.int32)])
    x, _, exitflag, info = daqp.solve(
        np.eye(n),
        -ref,
        np.ascontiguousarray(A),
        np.concatenate([hi, b]),
        np.concatenate([lo, b]),
        sense,
        # bound violation accepted by DAQP before it activates the bound [N]; clipping then
        # moves the wrench by less than |column| * 1e-3 tol
        primal_tol=1e-3 * tol,
    )
    iterations = int(info["iterations"])
    if exitflag != 1:
        raw = _nearest_in_box(W, w, lo, hi)
        return _finish(W, w, lo, hi, raw, "qp", iterations, tol, f"DAQP exit flag {exitflag}")
    return _finish(W, w, lo, hi, np.asarray(x, dtype=float), "qp", iterations, tol, None)


_SOLVERS = {"qp": _qp, "closed_form": _closed_form, "improved_closed_form": _improved_closed_form}


# ------------------------------------------------------------------------------- public API
def distribute(
    W: Array,
    wrench: Array,
    tension_min: float | Array,
    tension_max: float | Array,
    method: Method = "qp",
    pretension: float | Array | None = None,
    tol: float = DEFAULT_TOL,
) -> Distribution:
    """Cable tensions within the limits that produce the wanted wrench.

    Args:
        W: (m, n) structure matrix, ``W @ tau`` = wrench at G in A (m = 6 for the spatial
            robot, n >= m cables); see :meth:`cdrpm_ref.Robot.structure_matrix`.
        wrench: (m,) wanted wrench ``[F; M]`` the cables apply at G, in A [N; N m].
        tension_min: lowest tension [N], a number or (n,) per cable, >= 0.
        tension_max: highest tension [N], a number or (n,) per cable, > ``tension_min``.
        method: ``"qp"``, ``"closed_form"`` or ``"improved_closed_form"`` (module docstring).
        pretension: tensions the solution stays nearest to [N], a number or (n,); the mean
            ``(tension_min + tension_max) / 2`` by default.
        tol: accepted |W tau - w| per component [N or N m] for a feasible answer.

    Returns:
        A :class:`Distribution`; ``feasible=False`` (with in-limit tensions) when the method
        finds no tensions within the limits that produce the wrench.

    Raises:
        CdrpmError: bad input, naming the argument.
    """
    Wa, w, lo, hi = _inputs(W, wrench, tension_min, tension_max)
    if method not in _SOLVERS:
        raise CdrpmError(f"method: {method!r}, expected one of {list(METHODS)}")
    n = Wa.shape[1]
    if pretension is None:
        ref = 0.5 * (lo + hi)
    else:
        ref = _vector("pretension", pretension, n, scalar_ok=True)
    return _SOLVERS[method](Wa, w, lo, hi, ref, _tol(tol))


def distribute_at_pose(
    robot: Robot,
    position: Array,
    rotation: Array,
    wrench: Array,
    method: Method = "qp",
    pretension: float | Array | None = None,
    tol: float = DEFAULT_TOL,
) -> Distribution:
    """:func:`distribute` with the robot's structure matrix and tension limits at a pose.

    Args:
        robot: the robot (its ``tension_min``, ``tension_max`` [N] are the limits).
        position: (3,) position of G in A [m].
        rotation: (3, 3) rotation matrix B -> A.
        wrench: (6,) wanted wrench ``[F; M]`` the cables apply at G, in A [N; N m].
        method: as in :func:`distribute`.
        pretension: as in :func:`distribute` [N].
        tol: as in :func:`distribute` [N or N m].
    """
    W = robot.structure_matrix(np.asarray(position, dtype=float), np.asarray(rotation, float))
    return distribute(
        W, wrench, robot.tension_min, robot.tension_max, method, pretension=pretension, tol=tol
    )


def wrench_feasible(
    W: Array, wrench: Array, tension_min: float | Array, tension_max: float | Array
) -> bool:
    """Whether some tensions within the limits produce the wrench exactly (an LP, HiGHS).

    Args:
        W: (m, n) structure matrix, wrench at G in A per tension (see :func:`distribute`).
        wrench: (m,) wanted wrench at G in A [N; N m].
        tension_min: lowest tension [N], a number or (n,), >= 0.
        tension_max: highest tension [N], a number or (n,), > ``tension_min``.

    Returns:
        True if ``{tau : W tau = w, tension_min <= tau <= tension_max}`` is non-empty, to
        HiGHS's primal feasibility tolerance (1e-7, in N and N m).

    Raises:
        CdrpmError: bad input, naming the argument.
    """
    from scipy.optimize import linprog

    Wa, w, lo, hi = _inputs(W, wrench, tension_min, tension_max)
    n = Wa.shape[1]
    res = linprog(
        np.zeros(n), A_eq=Wa, b_eq=w, bounds=list(zip(lo, hi, strict=True)), method="highs"
    )
    return bool(res.status == 0)


def feasibility_margin(
    W: Array, wrench: Array, tension_min: float | Array, tension_max: float | Array
) -> float:
    """How far inside the limits the wrench can be produced [N] (an LP, HiGHS).

    The largest ``s`` such that some ``tau`` with ``W tau = w`` has
    ``tension_min + s <= tau <= tension_max - s`` for every cable. Positive: feasible with
    every tension at least ``s`` from its limits; negative: infeasible, and the limits would
    have to widen by ``-s`` on each side; ``-inf``: ``w`` is outside the range of ``W`` and no
    tensions at all produce it. At most ``min(tension_max - tension_min) / 2``.

    Args:
        W: (m, n) structure matrix, wrench at G in A per tension (see :func:`distribute`).
        wrench: (m,) wanted wrench at G in A [N; N m].
        tension_min: lowest tension [N], a number or (n,), >= 0.
        tension_max: highest tension [N], a number or (n,), > ``tension_min``.

    Raises:
        CdrpmError: bad input, naming the argument.
        RuntimeError: HiGHS stopped without an answer (iteration limit, numerical trouble).
    """
    from scipy.optimize import linprog

    Wa, w, lo, hi = _inputs(W, wrench, tension_min, tension_max)
    m, n = Wa.shape
    eye = np.eye(n)
    ones = np.ones((n, 1))
    # variables [tau (n), s]: maximise s s.t. W tau = w, tau - s >= lo, tau + s <= hi
    res = linprog(
        np.r_[np.zeros(n), -1.0],
        A_ub=np.block([[-eye, ones], [eye, ones]]),
        b_ub=np.r_[-lo, hi],
        A_eq=np.hstack([Wa, np.zeros((m, 1))]),
        b_eq=w,
        bounds=[(None, None)] * (n + 1),
        method="highs",
    )
    if res.status == 2:
        return float("-inf")
    if res.status != 0:
        raise RuntimeError(f"feasibility_margin: HiGHS failed ({res.message})")
    return float(-res.fun)
