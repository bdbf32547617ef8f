"""Static poses of the robot with every cable a heavy elastic catenary.

Two problems, both for a platform at rest under its own weight (and an optional external
wrench), each cable solved by :mod:`cdrpm_ref.sag.catenary` between its frame anchor a_i and the
platform point B_i = G + R e_i:

- :func:`forward_statics`: the pose that given unstretched lengths (what the winches hold)
  settle at. As the cable density tends to zero it becomes the elastic straight-cable statics,
  each cable pulling ``EA / l (L - l)`` along its chord.
- :func:`distribute_with_sag`: the tensions at the frame anchors (what the drives see) and the
  unstretched lengths that hold a given pose, the tensions within the robot's limits and
  nearest to a pretension, as :func:`cdrpm_ref.rigid.force_distribution.distribute` does for
  straight cables.

Frames and units: the fixed frame A, z up, gravity ``g`` [m/s^2] along -z (the catenary needs
it there); the cables' weight per unit unstretched length is ``robot.cable_density * g``
[N/m]; EA [N] is one number for every cable or one per cable. Wrenches are at the centre of
mass G, in A, [N; N m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import cdrpm_ref.sag.catenary as catenary
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.force_distribution import DEFAULT_TOL, Method, distribute
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array, quat_to_matrix, rotvec_to_quat, skew

#: Newton iterations of the forward statics before it gives up.
MAX_ITERATIONS = 100


@dataclass(frozen=True, eq=False)  # arrays: compare fields explicitly
class SagStatics:
    """A static pose with catenary cables.

    Attributes:
        position: (3,) position of G in A [m].
        rotation: (3, 3) rotation matrix B -> A.
        unstretched_lengths: (n,) cable lengths at zero tension [m].
        force_b: (n, 3) force of each cable on the platform at B_i, in A [N].
        force_a: (n, 3) force of each cable on its frame anchor, in A [N].
        iterations: iterations of the outer solver.
    """

    position: Array
    rotation: Array
    unstretched_lengths: Array
    force_b: Array
    force_a: Array
    iterations: int

    @property
    def tensions_a(self) -> Array:
        """(n,) tension magnitudes at the frame anchors [N] (what the drives carry)."""
        return np.asarray(np.linalg.norm(self.force_a, axis=1))

    @property
    def tensions_b(self) -> Array:
        """(n,) tension magnitudes at the platform anchors [N]."""
        return np.asarray(np.linalg.norm(self.force_b, axis=1))


def _per_cable(name: str, value: object, n: int, unit: str) -> Array:
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise CdrpmError(f"{name}: expected a number or {n} numbers [{unit}]") from None
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise CdrpmError(f"{name}: every value must be finite and > 0 [{unit}]")
    return arr


def _gravity(gravity: float | Array) -> float:
    g = np.asarray(gravity, dtype=float)
    if g.shape == (3,):
        if g[0] != 0.0 or g[1] != 0.0 or not g[2] <= 0.0:
            raise CdrpmError(f"gravity: {g.tolist()} m/s^2, the catenary needs it along -z of A")
        return float(-g[2])
    if g.shape != () or not np.isfinite(g) or g < 0:
        raise CdrpmError(f"gravity: {gravity!r}, expected a magnitude >= 0 [m/s^2] or (0, 0, -g)")
    return float(g)


def _cables(
    robot: Robot, position: Array, rotation: Array, lengths: Array, ea: Array, w: float
) -> tuple[Array, list[catenary.CableEnds]]:
    robot.refuse_pulleys("the elastic catenary")
    arms = robot.platform_anchors @ rotation.T
    points = position + arms
    sols = [
        catenary.solve(robot.frame_anchors[i], points[i], lengths[i], ea[i], w)
        for i in range(robot.n_cables)
    ]
    return arms, sols


def platform_wrench(arms: Array, force_b: Array) -> Array:
    """(6,) wrench [N; N m] at G, in A, of forces (n, 3) [N] applied at the arms (n, 3) [m]."""
    return np.concatenate([force_b.sum(axis=0), np.cross(arms, force_b).sum(axis=0)])


def forward_statics(
    robot: Robot,
    unstretched_lengths: Array,
    ea: float | Array,
    gravity: float | Array = 9.81,
    wrench: Array | None = None,
    guess_position: Array | None = None,
    guess_rotation: Array | None = None,
) -> SagStatics:
    """The pose the platform rests at when the winches hold given unstretched lengths.

    Newton's method on the platform's force and moment balance, with the cables' exact
    stiffness (:attr:`cdrpm_ref.sag.catenary.CableEnds.stiffness_b`) and the geometric terms of
    the moments, each step turning the platform by the exponential of its rotation increment,
    and a backtracking line search on the residual.

    Args:
        robot: anchors, platform mass and cable density (rho, per unstretched length).
        unstretched_lengths: (n,) lengths at zero tension between A_i and B_i [m], > 0.
        ea: EA [N], one number or (n,), > 0.
        gravity: g [m/s^2] along -z of A, or the vector (0, 0, -g).
        wrench: (6,) external wrench on the platform at G, in A [N; N m]; none by default.
        guess_position: (3,) starting position of G [m]; the centre by default.
        guess_rotation: (3, 3) starting rotation B -> A; the identity by default.

    Returns:
        A :class:`SagStatics`.

    Raises:
        CdrpmError: bad input naming the argument, or no convergence.
    """
    n = robot.n_cables
    lengths = _per_cable("unstretched_lengths", unstretched_lengths, n, "m")
    ea_ = _per_cable("ea", ea, n, "N")
    g = _gravity(gravity)
    w = robot.cable_density * g
    load = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
    if load.shape != (6,) or not np.all(np.isfinite(load)):
        raise CdrpmError("wrench: expected 6 finite numbers [N; N m]")
    load = load + np.array([0.0, 0.0, -robot.mass * g, 0.0, 0.0, 0.0])
    position = np.zeros(3) if guess_position is None else np.asarray(guess_position, float)
    rotation = np.eye(3) if guess_rotation is None else np.asarray(guess_rotation, float)
    # moments weigh like forces at the platform's size (its largest anchor radius)
    size = float(np.max(np.linalg.norm(robot.platform_anchors, axis=1)))
    weights = np.array([1.0, 1.0, 1.0, 1.0 / size, 1.0 / size, 1.0 / size])

    def evaluate(p: Array, rot: Array) -> tuple[Array, Array, list[catenary.CableEnds]]:
        arms, sols = _cables(robot, p, rot, lengths, ea_, w)
        fb = np.array([s.force_b for s in sols])
        return platform_wrench(arms, fb) + load, arms, sols

    residual, arms, sols = evaluate(position, rotation)
    scale = robot.mass * g + float(np.abs(load).max()) + sum(s.tension_b for s in sols)
    tol = 1e-12 * scale
    for it in range(MAX_ITERATIONS):
        norm = float(np.linalg.norm(residual * weights))
        if norm <= tol:
            return _result(position, rotation, lengths, sols, it)
        jac = _balance_jacobian(arms, sols)
        try:
            step = np.linalg.solve(jac, -residual)
        except np.linalg.LinAlgError:
            step = np.linalg.lstsq(jac, -residual, rcond=None)[0]
        t = 1.0
        for _ in range(40):
            p_new = position + t * step[:3]
            r_new = quat_to_matrix(rotvec_to_quat(t * step[3:])) @ rotation
            res_new, arms_new, sols_new = evaluate(p_new, r_new)
            if np.linalg.norm(res_new * weights) < (1.0 - 1e-4 * t) * norm:
                break
            t *= 0.5
        else:
            break
        position, rotation, residual, arms, sols = p_new, r_new, res_new, arms_new, sols_new
    if float(np.linalg.norm(residual * weights)) <= 1e3 * tol:
        return _result(position, rotation, lengths, sols, MAX_ITERATIONS)
    raise CdrpmError(
        "unstretched_lengths: no static pose found near the guess (force and moment residual "
        f"{np.linalg.norm(residual * weights):.3g} N)"
    )


def _balance_jacobian(arms: Array, sols: list[catenary.CableEnds]) -> Array:
    """(6, 6) derivative of the cables' wrench at G [N; N m] with respect to the platform's
    displacement and small rotation in A [m; rad]: cable stiffness and geometric terms."""
    jac = np.zeros((6, 6))
    for e, s in zip(arms, sols, strict=True):
        k, ex, fx = s.stiffness_b, skew(e), skew(s.force_b)
        jac[:3, :3] += k
        jac[:3, 3:] -= k @ ex
        jac[3:, :3] += ex @ k
        jac[3:, 3:] += fx @ ex - ex @ k @ ex
    return jac


def platform_stiffness(
    robot: Robot, statics: SagStatics, ea: float | Array, gravity: float | Array = 9.81
) -> Array:
    """(6, 6) stiffness of the platform at a static pose, winch lengths held [N/m, N, N m/rad].

    ``K = -d(wrench of the cables at G) / d(displacement; small rotation)``, both in A, with
    every cable a catenary (the cables' own stiffness and the geometric terms of the moments).

    Args:
        robot: as for :func:`forward_statics`.
        statics: the pose and unstretched lengths, e.g. from :func:`forward_statics`.
        ea: EA [N], one number or (n,).
        gravity: g [m/s^2] along -z of A, or (0, 0, -g).
    """
    ea_ = _per_cable("ea", ea, robot.n_cables, "N")
    w = robot.cable_density * _gravity(gravity)
    arms, sols = _cables(
        robot, statics.position, statics.rotation, statics.unstretched_lengths, ea_, w
    )
    return -_balance_jacobian(arms, sols)


def platform_frequencies(
    robot: Robot, statics: SagStatics, ea: float | Array, gravity: float | Array = 9.81
) -> Array:
    """(6,) frequencies [Hz] of the platform's small oscillations about a static pose.

    The eigenvalues ``lambda`` of ``M^-1 K`` (M the platform's mass and inertia about G in A,
    K :func:`platform_stiffness`; the cables' inertia is left out), as
    ``sign(lambda) sqrt(|lambda|) / (2 pi)``, ascending: a negative value marks an unstable
    direction.
    """
    stiffness = platform_stiffness(robot, statics, ea, gravity)
    mass = np.zeros((6, 6))
    mass[:3, :3] = robot.mass * np.eye(3)
    mass[3:, 3:] = statics.rotation @ robot.inertia @ statics.rotation.T
    lam = np.linalg.eigvals(np.linalg.solve(mass, stiffness)).real
    return np.sort(np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * np.pi))


def _result(
    position: Array, rotation: Array, lengths: Array, sols: list[catenary.CableEnds], it: int
) -> SagStatics:
    return SagStatics(
        position=position,
        rotation=rotation,
        unstretched_lengths=lengths,
        force_b=np.array([s.force_b for s in sols]),
        force_a=np.array([s.force_a for s in sols]),
        iterations=it,
    )


def distribute_with_sag(
    robot: Robot,
    position: Array,
    rotation: Array,
    ea: float | Array,
    gravity: float | Array = 9.81,
    wrench: Array | None = None,
    method: Method = "qp",
    pretension: float | Array | None = None,
    tol: float = DEFAULT_TOL,
) -> SagStatics:
    """Tensions at the frame anchors, within the limits, that hold a pose with sagging cables.

    Starting from the straight-cable distribution, each step finds the unstretched length
    that gives each cable its tension at A (:func:`cdrpm_ref.sag.catenary.unstretched_length`),
    the wrench the catenaries then apply, and each cable's exact ``d wrench / d tension``;
    the next tensions solve :func:`~cdrpm_ref.rigid.force_distribution.distribute` with those
    columns as the structure matrix and the wanted wrench corrected by the linearisation. At
    its fixed point the wrench is the wanted one exactly and the tensions are the nearest to
    the pretension among those that hold it (to first order): the straight-cable problem,
    with sag.

    Args:
        robot: anchors, mass, cable density and tension limits (on the tension at A [N]).
        position: (3,) position of G in A [m].
        rotation: (3, 3) rotation matrix B -> A.
        ea: EA [N], one number or (n,), > 0.
        gravity: g [m/s^2] along -z of A, or the vector (0, 0, -g).
        wrench: (6,) wrench the cables must apply at G, in A [N; N m]; by default the one that
            holds the platform's weight, ``(0, 0, M g, 0, 0, 0)``.
        method: as in :func:`~cdrpm_ref.rigid.force_distribution.distribute`.
        pretension: as in :func:`~cdrpm_ref.rigid.force_distribution.distribute` [N].
        tol: accepted wrench error per component [N or N m].

    Returns:
        A :class:`SagStatics` at the given pose.

    Raises:
        CdrpmError: bad input naming the argument; :class:`InfeasibleWrench` when no
            tensions within the limits hold the pose.
    """
    n = robot.n_cables
    ea_ = _per_cable("ea", ea, n, "N")
    g = _gravity(gravity)
    w = robot.cable_density * g
    p = np.asarray(position, dtype=float)
    rot = np.asarray(rotation, dtype=float)
    wanted = (
        np.array([0.0, 0.0, robot.mass * g, 0.0, 0.0, 0.0])
        if wrench is None
        else np.asarray(wrench, dtype=float)
    )
    if wanted.shape != (6,) or not np.all(np.isfinite(wanted)):
        raise CdrpmError("wrench: expected 6 finite numbers [N; N m]")
    arms = robot.platform_anchors @ rot.T
    points = p + arms
    lo, hi = robot.tension_min, robot.tension_max

    dist = distribute(
        robot.structure_matrix(p, rot), wanted, lo, hi, method, pretension=pretension, tol=tol
    )
    dist.raise_if_infeasible()
    tau = dist.tensions
    near = None  # each iteration's solves start from the last one's
    for it in range(1, MAX_ITERATIONS + 1):
        lengths, sols = _at_tensions(robot, points, tau, ea_, w, near)
        near = _result(p, rot, lengths, sols, it)
        fb = np.array([s.force_b for s in sols])
        actual = platform_wrench(arms, fb)
        columns = np.zeros((6, n))
        for i, s in enumerate(sols):
            t_a = s.force_a / s.tension_a
            rate = float(t_a @ s.force_a_per_length)  # d tension_a / d l, < 0 on the taut side
            g_i = s.force_b_per_length / rate
            columns[:3, i] = g_i
            columns[3:, i] = np.cross(arms[i], g_i)
        if np.max(np.abs(actual - wanted)) <= tol and it > 1:
            return _result(p, rot, lengths, sols, it)
        dist = distribute(
            columns,
            wanted - actual + columns @ tau,
            lo,
            hi,
            method,
            pretension=pretension,
            tol=tol,
        )
        dist.raise_if_infeasible()
        tau = dist.tensions
    raise CdrpmError("tol: the distribution with sag did not converge")


def _at_tensions(
    robot: Robot,
    points: Array,
    tau: Array,
    ea: Array,
    w: float,
    near: SagStatics | None = None,
) -> tuple[Array, list[catenary.CableEnds]]:
    """Each cable's taut-side length for its tension at A and its solution there; ``near``
    (the statics of a nearby pose or tensions) starts every solve (the same answer to
    round-off, in fewer iterations)."""
    robot.refuse_pulleys("the elastic catenary")
    lengths = np.empty(robot.n_cables)
    sols = []
    for i in range(robot.n_cables):
        a, b = robot.frame_anchors[i], points[i]
        guess, start = None, None
        if near is not None:
            guess = float(near.unstretched_lengths[i])
            start = catenary.start_of(near.force_b[i])
        lengths[i], last = catenary.length_at_tension(a, b, float(tau[i]), float(ea[i]), w,
                                                      "A", guess, start)  # fmt: skip
        sols.append(catenary.solve_near(a, b, lengths[i], float(ea[i]), w, last or start))
    return lengths, sols


def forces_at_tensions(
    robot: Robot,
    position: Array,
    rotation: Array,
    tensions: Array,
    ea: float | Array,
    gravity: float | Array = 9.81,
    near: SagStatics | None = None,
) -> tuple[Array, SagStatics]:
    """The catenaries' wrench on the platform when the drives hold given tensions at A.

    The quasi-static cable model: each cable takes the static catenary shape that has the
    drive's tension at its frame anchor (the taut-side length,
    :func:`cdrpm_ref.sag.catenary.unstretched_length`), its inertia neglected; valid while the
    cables' first string modes (:func:`string_mode_frequencies`) are well above the
    platform's motion (``docs/catenary.md``).

    Args:
        robot: anchors and cable density (rho, per unstretched length).
        position: (3,) position of G in A [m].
        rotation: (3, 3) rotation matrix B -> A.
        tensions: (n,) tension magnitudes at the frame anchors [N], > 0.
        ea: EA [N], one number or (n,), > 0.
        gravity: g [m/s^2] along -z of A, or (0, 0, -g).
        near: the statics of a nearby pose or tensions (the last control period's) to start
            the solves from; the answer is the same to round-off, in fewer iterations.

    Returns:
        ``(wrench, statics)``: the (6,) wrench of the cables at G in A [N; N m] and a
        :class:`SagStatics` with the lengths and end forces.

    Raises:
        CdrpmError: bad input naming the argument, or a tension below the least a cable can
            have at that pose (naming ``tension``).
    """
    n = robot.n_cables
    tau = _per_cable("tensions", tensions, n, "N")
    ea_ = _per_cable("ea", ea, n, "N")
    w = robot.cable_density * _gravity(gravity)
    p = np.asarray(position, dtype=float)
    rot = np.asarray(rotation, dtype=float)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise CdrpmError(f"position: expected 3 finite numbers [m], got {p.tolist()}")
    if rot.shape != (3, 3) or not np.isfinite(rot).all():
        raise CdrpmError("rotation: expected a finite (3, 3) rotation matrix")
    arms = robot.platform_anchors @ rot.T
    lengths, sols = _at_tensions(robot, p + arms, tau, ea_, w, near)
    statics = _result(p, rot, lengths, sols, 0)
    return platform_wrench(arms, statics.force_b), statics


def string_mode_frequencies(robot: Robot, statics: SagStatics) -> Array:
    """(n,) first transverse string mode f_1 [Hz] of each cable at a static pose.

    ``sqrt(tau / rho) / (2 L)`` with tau the mean of the tensions at the two ends [N], rho
    the robot's cable density [kg/m] and L the chord from A_i to B_i [m] (infinite for
    massless cables); see :func:`cdrpm_ref.sag.catenary.string_mode_frequency` for its validity.
    """
    robot.refuse_pulleys("the string modes of straight chords")
    points = statics.position + robot.platform_anchors @ statics.rotation.T
    chords = np.linalg.norm(points - robot.frame_anchors, axis=1)
    tension = 0.5 * (statics.tensions_a + statics.tensions_b)
    return catenary.string_mode_frequency(tension, robot.cable_density, chords)
