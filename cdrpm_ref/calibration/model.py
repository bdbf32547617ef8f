"""The calibration model: reading = geometric length + offset, its parameters and Jacobians.

A cable's encoder reading is ``y_i = |A_i - (p + R b_i)| + o_i`` [m]: the geometric length of
the point model (:func:`cdrpm_ref.rigid.kinematics.cable_geometry`) plus a length offset o_i
[m] (what the encoder reads when the geometric length is zero). Frame anchors A_i are in the
fixed frame A [m], platform anchors b_i in the platform frame B [m]; a pose is the position p
of G in A [m] and the unit quaternion ``[qw, qx, qy, qz]`` of B in A (``v_A = R v_B``).

The parameters are three groups, :data:`GROUPS`: ``frame_anchors`` (n, 3), ``platform_anchors``
(n, 3) and ``offsets`` (n,). A calibration estimates some groups and holds the others at the
drawing's values; its parameter vector lists the estimated coordinates, group by group in the
order of :data:`GROUPS`, cable by cable, x y z within an anchor. Every parameter is a length
[m], so every column of the Jacobians below is in m/m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.kinematics import CableGeometry, cable_geometry, jacobian_from_geometry
from cdrpm_ref.rigid.pulley import Pulleys, pulley_cables, pulley_geometry
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array, quat_to_matrix_many, skew

#: The parameter groups, in the order of the parameter vector.
GROUPS = ("frame_anchors", "platform_anchors", "offsets")

#: How a group's coordinate is named in messages.
_GROUP_NAMES = {
    "frame_anchors": "frame anchor",
    "platform_anchors": "platform anchor",
    "offsets": "offset",
}
_AXES = "xyz"


def _finite(name: str, value: object, shape: tuple[int | None, ...]) -> Array:
    """``value`` as a float array of ``shape`` (None: any size), finite, or a CdrpmError."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CdrpmError(f"{name}: not an array of numbers ({exc})") from None
    if arr.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)
    ):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise CdrpmError(f"{name}: shape {arr.shape}, expected {want}")
    if not np.all(np.isfinite(arr)):
        raise CdrpmError(f"{name}: contains a non-finite number")
    return arr


@dataclass(frozen=True)
class KinematicParameters:
    """The kinematic parameters of a robot: anchors and length offsets.

    Attributes:
        frame_anchors: (n, 3) A_i in the fixed frame A [m]; over pulleys, their fixed
            locations F (the pulley points: the ``frame_anchors`` group identifies them).
        platform_anchors: (n, 3) b_i in the platform frame B, relative to G [m].
        offsets: (n,) o_i, reading minus geometric length [m].
        pulleys: the swivelling pulleys the cables run over (their entry vectors and radii
            are held; their fixed locations are ``frame_anchors``), or None for straight
            cables from the frame anchors.
    """

    frame_anchors: Array
    platform_anchors: Array
    offsets: Array
    pulleys: Pulleys | None = None

    def __post_init__(self) -> None:
        fa = _finite("frame_anchors", self.frame_anchors, (None, 3))
        n = fa.shape[0]
        pa = _finite("platform_anchors", self.platform_anchors, (n, 3))
        off = _finite("offsets", self.offsets, (n,))
        for name, value in (("frame_anchors", fa), ("platform_anchors", pa), ("offsets", off)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        if self.pulleys is not None:  # the pulleys at these fixed locations
            if self.pulleys.count != n:
                raise CdrpmError(f"pulleys: {self.pulleys.count} pulleys for {n} cables")
            p = self.pulleys
            object.__setattr__(self, "pulleys", Pulleys(fa, p.cable_entry_vector, p.pulley_radius))

    @classmethod
    def drawing(
        cls, frame_anchors: Array, platform_anchors: Array, pulleys: Pulleys | None = None
    ) -> KinematicParameters:
        """The drawing's parameters: the given anchors [m] (with ``pulleys``, their fixed
        locations F are the frame anchors) and zero offsets."""
        fa = np.asarray(frame_anchors, dtype=float)
        return cls(fa, platform_anchors, np.zeros(fa.shape[:1]), pulleys)

    @classmethod
    def of_robot(cls, robot: Robot) -> KinematicParameters:
        """A robot's drawing: its anchors [m] (over pulleys, the pulleys' fixed locations as
        the frame anchors), its pulleys, zero offsets."""
        if robot.pulleys is None:
            return cls.drawing(robot.frame_anchors, robot.platform_anchors)
        return cls.drawing(robot.pulleys.fixed_location, robot.platform_anchors, robot.pulleys)

    def on(self, robot: Robot) -> Robot:
        """``robot`` with these anchors [m] and these pulleys (at these fixed locations), or
        straight cables when these parameters have none."""
        return robot.replace(
            frame_anchors=self.frame_anchors,
            platform_anchors=self.platform_anchors,
            pulleys=self.pulleys,
        )

    def with_values(
        self, frame_anchors: Array, platform_anchors: Array, offsets: Array
    ) -> KinematicParameters:
        """These parameters with new values [m], the same pulleys' entry vectors and radii."""
        return KinematicParameters(frame_anchors, platform_anchors, offsets, self.pulleys)

    @property
    def n_cables(self) -> int:
        """Number of cables n."""
        return int(self.frame_anchors.shape[0])

    def group(self, name: str) -> Array:
        """The (n, 3) or (n,) array of a group of :data:`GROUPS`."""
        return np.asarray(getattr(self, name))


#: A pose's quaternion whose norm is off 1 by more than this is refused.
QUATERNION_TOLERANCE = 1e-6


def non_unit_quaternion(quaternions: Array) -> tuple[int, float] | None:
    """The first row of (N, 4) quaternions whose norm is off 1 by more than
    :data:`QUATERNION_TOLERANCE`, with that norm; None when every one is a unit quaternion."""
    norm = np.linalg.norm(quaternions, axis=1)
    bad = np.abs(norm - 1.0) > QUATERNION_TOLERANCE
    if not np.any(bad):
        return None
    k = int(np.argmax(bad))
    return k, float(norm[k])


def check_poses(positions: Array, quaternions: Array, field: str = "poses") -> tuple[Array, Array]:
    """Poses as (N, 3) positions [m] and (N, 4) unit quaternions ``[w, x, y, z]`` (B in A).

    Quaternions are normalised; one whose norm is off 1 by more than
    :data:`QUATERNION_TOLERANCE` is refused, as is any non-finite entry or a wrong shape, with
    a CdrpmError naming ``field``.
    """
    p = _finite(f"{field} positions", positions, (None, 3))
    q = _finite(f"{field} quaternions", quaternions, (p.shape[0], 4))
    off = non_unit_quaternion(q)
    if off is not None:
        raise CdrpmError(f"{field} quaternions: row {off[0]} has norm {off[1]:.9g}, expected 1")
    return p, q / np.linalg.norm(q, axis=1)[:, None]


def pose_geometry(
    params: KinematicParameters, positions: Array, quaternions: Array
) -> CableGeometry:
    """Cable vectors at N poses, fields (N, n, 3) and (N, n), in A [m]: straight from the
    frame anchors, or over the pulleys (lengths from F, wrap included; ``u`` along the free
    segments, :func:`cdrpm_ref.rigid.pulley.pulley_geometry`)."""
    rot = quat_to_matrix_many(quaternions)
    if params.pulleys is not None:
        cables = pulley_cables(params.pulleys, params.platform_anchors, positions, rot)
        return pulley_geometry(cables)
    return cable_geometry(params.frame_anchors, params.platform_anchors, positions, rot)


def predicted_readings(params: KinematicParameters, positions: Array, quaternions: Array) -> Array:
    """(N, n) readings [m] at N poses: geometric length plus offset."""
    return pose_geometry(params, positions, quaternions).length + params.offsets


def pose_jacobian(geo: CableGeometry) -> Array:
    """(N, n, 6) derivative of the readings [m] with respect to the pose ``[dp; dtheta]``: a
    displacement dp of G in A [m] and a small rotation dtheta of the platform about G, in A
    [rad] (``R -> exp(skew(dtheta)) R``). It is the kinematic Jacobian of eq. (6)."""
    return jacobian_from_geometry(geo)


def left_jacobian(theta: Array) -> Array:
    """(N, 3, 3) left Jacobian of SO(3) at rotation vectors ``theta`` (N, 3) [rad].

    ``exp(theta + d) = exp(skew(J_l d)) exp(theta)`` to first order in d: J_l maps a change of
    the rotation vector to the small rotation it makes, in the frame the vector is written in.
    ``J_l = I + (1 - cos t)/t^2 S + (t - sin t)/t^3 S^2`` with ``S = skew(theta)``, ``t = |theta|``,
    its coefficients taken from their series below t = 1e-4.
    """
    theta = np.asarray(theta, dtype=float)
    t = np.linalg.norm(theta, axis=-1)
    small = t < 1e-4
    ts = np.where(small, 1.0, t)
    c1 = np.where(small, 0.5 - t**2 / 24.0, (1.0 - np.cos(ts)) / ts**2)
    c2 = np.where(small, 1.0 / 6.0 - t**2 / 120.0, (ts - np.sin(ts)) / ts**3)
    s = skew(theta)
    return np.asarray(np.eye(3) + c1[..., None, None] * s + c2[..., None, None] * (s @ s))


@dataclass(frozen=True)
class Layout:
    """Which coordinates a calibration estimates, and their place in the parameter vector.

    Attributes:
        groups: the estimated groups, in the order of :data:`GROUPS`.
        n_cables: n.
        group_of: (p,) index into :data:`GROUPS` of each estimated coordinate.
        cable_of: (p,) cable of each estimated coordinate.
        axis_of: (p,) axis (0, 1, 2 for x, y, z; 0 for an offset) of each coordinate.
        held: the coordinates of the estimated groups held fixed (the gauge), as
            ``(group, cable, axis)``.
    """

    groups: tuple[str, ...]
    n_cables: int
    group_of: Array
    cable_of: Array
    axis_of: Array
    held: tuple[tuple[str, int, int], ...] = ()

    @classmethod
    def of(
        cls,
        groups: tuple[str, ...] | list[str],
        n: int,
        held: tuple[tuple[str, int, int], ...] = (),
    ) -> Layout:
        """The layout of ``groups`` (a non-empty subset of :data:`GROUPS`) for n cables, less
        the ``held`` coordinates."""
        groups = tuple(groups)
        unknown = [g for g in groups if g not in GROUPS]
        if unknown or not groups or len(set(groups)) != len(groups):
            raise CdrpmError(
                f"groups: {list(groups)}, expected a non-empty subset of {list(GROUPS)} "
                "without repeats"
            )
        ordered = tuple(g for g in GROUPS if g in groups)
        held_set = set(held)
        rows = [
            (GROUPS.index(g), i, a)
            for g in ordered
            for i in range(n)
            for a in range(1 if g == "offsets" else 3)
            if (g, i, a) not in held_set
        ]
        arr = np.array(rows, dtype=int).reshape(-1, 3)
        return cls(ordered, n, arr[:, 0], arr[:, 1], arr[:, 2], tuple(held))

    @property
    def size(self) -> int:
        """Number p of estimated coordinates."""
        return int(self.group_of.size)

    def names(self) -> tuple[str, ...]:
        """One name per estimated coordinate, e.g. ``frame anchor 3 x``, ``offset 3``."""
        return tuple(
            coordinate_name(GROUPS[g], int(i), int(a))
            for g, i, a in zip(self.group_of, self.cable_of, self.axis_of, strict=True)
        )

    def vector(self, params: KinematicParameters) -> Array:
        """(p,) estimated coordinates of ``params`` [m]."""
        full = _full(params)
        return np.asarray(full[self.cable_of, self._column()])

    def parameters(self, x: Array, base: KinematicParameters) -> KinematicParameters:
        """``base`` with the estimated coordinates replaced by ``x`` (p,) [m]."""
        full = _full(base)
        full[self.cable_of, self._column()] = x
        return base.with_values(full[:, 0:3], full[:, 3:6], full[:, 6])

    def jacobian(self, geo: CableGeometry, rotations: Array) -> Array:
        """(N, n, p) derivative of the readings at N poses with respect to the estimated
        coordinates: ``-u_i`` for A_i, ``R^T u_i`` for b_i, 1 for o_i (m/m). Over pulleys
        the same with ``u_i`` along the free segment: the length's derivative by the anchor
        is ``u_i`` (the envelope argument, ``docs/pulleys.md``), and moving F and B together
        leaves the length unchanged (the entry vector and radius held), so by F it is
        ``-u_i``."""
        u = geo.u
        n_poses = u.shape[0]
        full = np.concatenate(
            [-u, np.einsum("kji,kcj->kci", rotations, u), np.ones((n_poses, u.shape[1], 1))],
            axis=-1,
        )
        out = np.zeros((n_poses, self.n_cables, self.size))
        out[:, self.cable_of, np.arange(self.size)] = full[:, self.cable_of, self._column()]
        return out

    def _column(self) -> Array:
        """Column of each estimated coordinate in the (n, 7) table ``[A_i, b_i, o_i]``."""
        return np.asarray(3 * self.group_of + self.axis_of)


def _full(params: KinematicParameters) -> Array:
    """(n, 7) table ``[A_i, b_i, o_i]`` [m], a writable copy."""
    return np.concatenate(
        [params.frame_anchors, params.platform_anchors, params.offsets[:, None]], axis=1
    )


def coordinate_name(group: str, cable: int, axis: int) -> str:
    """``frame anchor 3 x``, ``platform anchor 0 z``, ``offset 5``."""
    if group == "offsets":
        return f"offset {cable}"
    return f"{_GROUP_NAMES[group]} {cable} {_AXES[axis]}"


def describe_combination(
    layout: Layout,
    direction: Array,
    cable_directions: Array,
    min_share: float = 0.1,
    max_terms: int = 6,
) -> str:
    """A parameter combination in words, e.g. ``+0.71 frame anchor 3 along its cable +0.71
    offset 3``.

    The direction (p,) is normalised and split into blocks, one per anchor (its three
    coordinates) or offset; blocks holding less than ``min_share`` of the norm are left out.
    An anchor block is named along its cable when within 5 degrees of the mean cable
    direction at the poses (the unit vector A_i -> B_i; in A for a frame anchor, in B for a
    platform anchor), along an axis when within 5 degrees of one, and along its unit vector
    otherwise; its coefficient is the block's norm, signed.

    Args:
        layout: the layout of ``direction``.
        direction: (p,) a combination of the estimated coordinates.
        cable_directions: (2, n, 3) mean unit cable directions, in A for frame anchors (row 0)
            and in B for platform anchors (row 1).
        min_share: the smallest block norm named, relative to the whole.
        max_terms: the most blocks named, the largest; the others are counted.
    """
    v = np.asarray(direction, dtype=float)
    v = v / np.linalg.norm(v)
    blocks: dict[tuple[int, int], Array] = {}
    for c, (g, i, a) in enumerate(
        zip(layout.group_of, layout.cable_of, layout.axis_of, strict=True)
    ):
        blocks.setdefault((int(g), int(i)), np.zeros(3))[int(a)] = v[c]
    cos5 = np.cos(np.radians(5.0))
    terms = []
    for (g, i), b in sorted(blocks.items(), key=lambda kv: -np.linalg.norm(kv[1])):
        size = float(np.linalg.norm(b))
        if size < min_share:
            continue
        name = _GROUP_NAMES[GROUPS[g]]
        if GROUPS[g] == "offsets":
            terms.append(f"{b[0]:+.2f} {name} {i}")
            continue
        unit = b / size
        cable = cable_directions[g, i]
        axis = int(np.argmax(np.abs(unit)))
        if abs(unit @ cable) >= cos5:
            sign = np.sign(unit @ cable)
            terms.append(f"{sign * size:+.2f} {name} {i} along its cable")
        elif abs(unit[axis]) >= cos5:
            terms.append(f"{np.sign(unit[axis]) * size:+.2f} {name} {i} {_AXES[axis]}")
        else:
            vec = ", ".join(f"{c:.2f}" for c in unit)
            terms.append(f"{size:+.2f} {name} {i} along ({vec})")
    if len(terms) > max_terms:
        return " ".join(terms[:max_terms]) + f" (and {len(terms) - max_terms} smaller terms)"
    return " ".join(terms)


def mean_cable_directions(geo: CableGeometry, rotations: Array) -> Array:
    """(2, n, 3) mean unit cable directions A_i -> B_i over N poses: in A (row 0) and in B
    (row 1), each normalised."""
    in_a = geo.u.mean(axis=0)
    in_b = np.einsum("kji,kcj->kci", rotations, geo.u).mean(axis=0)
    out = np.stack([in_a, in_b])
    return np.asarray(out / np.linalg.norm(out, axis=-1, keepdims=True))
