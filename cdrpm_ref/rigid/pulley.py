"""Swivelling pulleys: the cable's wrap, its length from the pulley and the Jacobian.

A swivelling pulley on the frame guides one cable. It is given, as in CASPR's
``base_rotating_pulley``, by its ``fixed_location`` F (a point of the frame, in A [m]), its
``cable_entry_vector`` v (the direction the cable travels as it arrives at F, in A; normalised
here) and its ``pulley_radius`` R [m]. The pulley swivels about the line through F along v, so
that its plane holds the platform anchor B; in that plane the cable runs along v into F, wraps
around the pulley's circle in the direction of travel and leaves it at the exit point P along
the tangent that reaches B. The derivation, the singular configurations and the checks are in
``docs/pulleys.md``.

Frames and units: A is fixed, B is attached to the platform at its centre of mass G; every
point and vector is in A [m], every angle in radians. In the pulley plane the unit vectors are
v and w (w the unit component of B - F perpendicular to v), and angles around the centre
C = F + R w count from F in the direction of travel, from v towards w. Arrays stack any
leading axes (poses) in front of the cable axis: points are (..., n, 3), scalars (..., n).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.kinematics import CableGeometry, jacobian_from_geometry
from cdrpm_ref.rotation import Array, cross

TWO_PI = 2.0 * math.pi
#: The largest float below 2 pi: wrap angles stay in [0, 2 pi) after rounding.
BELOW_TWO_PI = math.nextafter(TWO_PI, 0.0)
#: B is on the swivel axis when its distance from it is below this many times |B - F| (the
#: perpendicular component of B - F is known to a few roundoffs of |B - F|, and below that
#: level its direction, the pulley's swivel, is noise).
AXIS_ROUNDOFF = 8.0 * float(np.finfo(float).eps)


def _vectors(value: object, field_name: str, n: int | None) -> Array:
    """(n, 3) finite floats from ``value``, or a CdrpmError naming ``field_name``."""
    try:
        arr = np.array(value, dtype=float, ndmin=2)
    except (TypeError, ValueError):
        raise CdrpmError(f"{field_name}: expected numbers, got {value!r}") from None
    if arr.ndim != 2 or arr.shape[1] != 3 or (n is not None and arr.shape[0] != n):
        want = "(3,) or (n, 3)" if n is None else f"({n}, 3), one row per cable"
        raise CdrpmError(f"{field_name}: expected shape {want}, got {arr.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
    if bad.size:
        i = int(bad[0])
        raise CdrpmError(f"{field_name} of cable {i}: not finite ({arr[i].tolist()})")
    return arr


def _reference_directions(v: Array) -> Array:
    """(n, 3) unit vectors perpendicular to each unit v: the axis of A least aligned with v
    (the first one on a tie) with its component along v removed."""
    axis = np.eye(3)[np.argmin(np.abs(v), axis=1)]
    w0 = axis - np.sum(axis * v, axis=1, keepdims=True) * v
    return np.asarray(w0 / np.linalg.norm(w0, axis=1, keepdims=True))


@dataclass(frozen=True)
class Pulleys:
    """Swivelling pulleys, one per cable, in frame A.

    Built from CASPR's parameters; every input is checked, and a bad one raises a
    :class:`CdrpmError` naming the field and the cable.

    Attributes:
        fixed_location: (n, 3) F, the point where the cable arrives on the pulley [m].
        cable_entry_vector: (n, 3) v, the unit direction the cable travels as it arrives at F
            (the input is normalised); the pulley swivels about the line through F along v.
        pulley_radius: (n,) R [m], > 0.
        reference: (n, 3) w0, the unit vector perpendicular to v from which the swivel angle
            counts (derived: the axis of A least aligned with v, made perpendicular to it).
        binormal: (n, 3) v x w0, the swivel angle's quarter turn (derived).
    """

    fixed_location: Array
    cable_entry_vector: Array
    pulley_radius: Array
    reference: Array = field(init=False, repr=False)
    binormal: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        f = _vectors(self.fixed_location, "fixed_location", None)
        n = f.shape[0]
        v = _vectors(self.cable_entry_vector, "cable_entry_vector", n)
        scale = np.max(np.abs(v), axis=1)  # divided out first: no overflow in the norm
        bad = np.flatnonzero(~(scale > 0.0))
        if bad.size:
            i = int(bad[0])
            raise CdrpmError(f"cable_entry_vector of cable {i}: zero length ({v[i].tolist()})")
        v = v / scale[:, None]
        try:
            radius = np.array(self.pulley_radius, dtype=float, ndmin=1)
        except (TypeError, ValueError):
            raise CdrpmError(
                f"pulley_radius: expected numbers, got {self.pulley_radius!r}"
            ) from None
        if radius.shape == (1,) and n > 1:
            radius = np.full(n, radius[0])
        if radius.shape != (n,):
            raise CdrpmError(f"pulley_radius: expected shape ({n},), got {radius.shape}")
        bad = np.flatnonzero(~(radius > 0.0) | ~np.isfinite(radius))
        if bad.size:
            i = int(bad[0])
            raise CdrpmError(
                f"pulley_radius of cable {i}: must be a finite length > 0 m "
                f"(got {float(radius[i])!r})"
            )
        v = v / np.linalg.norm(v, axis=1, keepdims=True)
        object.__setattr__(self, "fixed_location", f)
        object.__setattr__(self, "cable_entry_vector", v)
        object.__setattr__(self, "pulley_radius", radius)
        object.__setattr__(self, "reference", _reference_directions(v))
        object.__setattr__(self, "binormal", cross(v, self.reference))

    @property
    def count(self) -> int:
        """Number of pulleys (cables)."""
        return int(self.fixed_location.shape[0])


@dataclass(frozen=True)
class Wrap:
    """The cables' paths over their pulleys at one or many poses, all in frame A.

    Shapes: (..., n, 3) for points and vectors, (..., n) for scalars, the leading axes those
    of the anchors given.

    Attributes:
        anchor: B, the platform anchors [m].
        swivel: w, the unit in-plane vector from F towards the centre (perpendicular to v).
        swivel_angle: angle of w about v from the pulley's reference w0 [rad], in (-pi, pi].
        centre: C = F + R w [m].
        exit: P, where the cable leaves the pulley [m].
        wrap_angle: theta, the angle from F to P around C in the direction of travel [rad],
            in [0, 2 pi).
        free_length: |B - P|, the straight segment from the exit point to the anchor [m].
        length: the cable length counted from F, R theta + |B - P| [m].
        u: unit vector (B - P) / |B - P|, the direction of the free segment; the tension
            pulls the platform along -u.
    """

    anchor: Array
    swivel: Array
    swivel_angle: Array
    centre: Array
    exit: Array
    wrap_angle: Array
    free_length: Array
    length: Array
    u: Array


def _plane_coordinates(pulleys: Pulleys, anchors: Array) -> tuple[Array, Array, Array]:
    """Coordinates of B in the pulley plane: ``(along, perp, perp_vector)``, with
    ``along = (B - F) . v`` [m], ``perp_vector`` the component of B - F perpendicular to v
    [m] and ``perp`` its norm, the distance of B from the swivel axis [m]."""
    rel = anchors - pulleys.fixed_location
    along = np.einsum("...i,...i->...", rel, pulleys.cable_entry_vector)
    perp_vector = rel - along[..., None] * pulleys.cable_entry_vector
    return along, np.linalg.norm(perp_vector, axis=-1), perp_vector


def _free_length_squared(along: Array, perp: Array, radius: Array) -> Array:
    """|B - C|^2 - R^2 = |B - P|^2 [m^2] from the plane coordinates, without the difference
    of two nearly equal squares: ``along^2 + perp (perp - 2 R)``."""
    return np.asarray(along * along + perp * (perp - 2.0 * radius))


def singularity_distances(pulleys: Pulleys, anchors: Array) -> tuple[Array, Array]:
    """How far each anchor is from the pulley's singular configurations.

    Args:
        pulleys: the n pulleys.
        anchors: (..., n, 3) platform anchors B in A [m].

    Returns:
        ``(axis, clearance)``, both (..., n) [m]: ``axis`` the distance of B from the swivel
        axis (the line through F along v; at 0 the swivel angle is undefined) and
        ``clearance = |B - C| - R`` (at 0 or below, B is on or inside the pulley's circle and
        no tangent leaves the pulley towards it).
    """
    anchors = np.asarray(anchors, dtype=float)
    along, perp, _ = _plane_coordinates(pulleys, anchors)
    radius = pulleys.pulley_radius
    d2 = _free_length_squared(along, perp, radius)
    centre_distance = np.sqrt(np.maximum(d2 + radius * radius, 0.0))
    return perp, d2 / (centre_distance + radius)


def _where(index: tuple[int, ...], anchors: Array) -> str:
    """Names the cable (last index) and, for stacked anchors, the pose (the leading ones)."""
    cable = index[-1]
    pose = index[:-1]
    b = ", ".join(f"{x:.6g}" for x in anchors[index])
    at = f" at pose {pose[0] if len(pose) == 1 else pose}" if pose else ""
    return f"cable {cable}{at} (anchor B = ({b}) m)"


def wrap(pulleys: Pulleys, anchors: Array) -> Wrap:
    """The cables' paths over their pulleys for given platform anchors.

    The wrap angle is ``atan2`` of the sine and cosine of the angle from F to P, both
    written without cancellation (``docs/pulleys.md``): it is exact to roundoff over the
    whole range [0, 2 pi), where an ``acos`` of the dot product of the radii to F and P
    would fold angles beyond pi back into [0, pi] and lose half its digits near 0 and pi.

    Args:
        pulleys: the n pulleys.
        anchors: (..., n, 3) platform anchors B in A [m].

    Returns:
        The :class:`Wrap` of every cable at every pose.

    Raises:
        CdrpmError: an anchor is not finite, lies on its pulley's swivel axis or on or
            inside its pulley's circle; the message names the cable and the pose.
    """
    anchors = np.asarray(anchors, dtype=float)
    if anchors.ndim < 2 or anchors.shape[-2:] != (pulleys.count, 3):
        raise CdrpmError(f"anchors: expected shape (..., {pulleys.count}, 3), got {anchors.shape}")
    finite = np.isfinite(anchors)
    if not finite.all():  # (the test first: argwhere costs more than the common case)
        bad = np.argwhere(~np.all(finite, axis=-1))
        raise CdrpmError(f"{_where(tuple(int(k) for k in bad[0]), anchors)}: not finite")
    f, v, radius = pulleys.fixed_location, pulleys.cable_entry_vector, pulleys.pulley_radius
    along, perp, perp_vector = _plane_coordinates(pulleys, anchors)
    d2 = _free_length_squared(along, perp, radius)
    reach = np.linalg.norm(anchors - f, axis=-1)
    near_axis = perp <= AXIS_ROUNDOFF * reach
    if near_axis.any():
        k = tuple(int(x) for x in np.argwhere(near_axis)[0])
        raise CdrpmError(
            f"{_where(k, anchors)}: on the swivel axis of its pulley (distance "
            f"{perp[k]:.3g} m), the swivel angle is undefined"
        )
    outside = d2 > 0.0
    if not outside.all():
        k = tuple(int(x) for x in np.argwhere(~outside)[0])
        clearance = singularity_distances(pulleys, anchors)[1][k]
        raise CdrpmError(
            f"{_where(k, anchors)}: on or inside its pulley's circle (|B - C| - R = "
            f"{clearance:.3g} m), no tangent leaves the pulley towards it"
        )
    w = perp_vector / perp[..., None]
    free = np.sqrt(d2)
    # along - free without cancellation when along > 0: (along^2 - free^2) / (along + free)
    ahead = along > 0.0
    behind_exit = np.where(
        ahead, perp * (2.0 * radius - perp) / np.where(ahead, along + free, 1.0), along - free
    )
    # |B - C|^2 (sin, cos) of theta: see docs/pulleys.md
    sine = free * perp + radius * behind_exit
    cosine = free * along - radius * (perp - radius)
    theta = np.arctan2(sine, cosine)
    theta = np.minimum(np.where(theta < 0.0, theta + TWO_PI, theta), BELOW_TWO_PI)
    scale = np.hypot(sine, cosine)
    s, c = sine / scale, cosine / scale
    centre = f + radius[..., None] * w
    # the radius to P is sin(theta) v - cos(theta) w, the tangent cos(theta) v + sin(theta) w
    exit_point = centre + radius[..., None] * (s[..., None] * v - c[..., None] * w)
    u = c[..., None] * v + s[..., None] * w
    swivel_angle = np.arctan2(
        np.einsum("...i,...i->...", w, pulleys.binormal),
        np.einsum("...i,...i->...", w, pulleys.reference),
    )
    return Wrap(
        anchor=anchors,
        swivel=w,
        swivel_angle=swivel_angle,
        centre=centre,
        exit=exit_point,
        wrap_angle=theta,
        free_length=free,
        length=radius * theta + free,
        u=u,
    )


@dataclass(frozen=True)
class PulleyCables:
    """Cables over pulleys at one or many platform poses, in frame A.

    Attributes:
        wrap: the cables' paths (:class:`Wrap`), shapes (..., n, 3) and (..., n).
        E: (..., n, 3) platform anchors relative to G, ``R_B e_i`` [m].
    """

    wrap: Wrap
    E: Array

    @property
    def length(self) -> Array:
        """(..., n) cable lengths counted from F [m]."""
        return self.wrap.length


def pulley_cables(
    pulleys: Pulleys, platform_anchors: Array, position: Array, rotation: Array
) -> PulleyCables:
    """The cables over their pulleys at platform poses.

    Args:
        pulleys: the n pulleys.
        platform_anchors: (n, 3) e_i, the anchors in B [m].
        position: (..., 3) OG in A [m], one row per pose.
        rotation: (..., 3, 3) rotation matrices B -> A, one per pose.

    Returns:
        The anchors ``E_i = R e_i`` and the wraps at B_i = G + E_i, shapes (..., n, 3).

    Raises:
        CdrpmError: arrays of the wrong shapes, naming them; or as :func:`wrap`, naming the
            cable and the pose.
    """
    e = np.asarray(platform_anchors, dtype=float)
    rot = np.asarray(rotation, dtype=float)
    pos = np.asarray(position, dtype=float)
    if e.shape != (pulleys.count, 3):
        raise CdrpmError(
            f"platform_anchors: expected shape ({pulleys.count}, 3), one row per pulley, "
            f"got {e.shape}"
        )
    if pos.shape[-1:] != (3,) or rot.shape != (*pos.shape, 3):
        raise CdrpmError(
            f"position and rotation: expected shapes (..., 3) and (..., 3, 3), got {pos.shape} "
            f"and {rot.shape}"
        )
    big_e = np.einsum("...ij,nj->...ni", rot, e)
    return PulleyCables(wrap=wrap(pulleys, pos[..., None, :] + big_e), E=big_e)


def pulley_geometry(cables: PulleyCables) -> CableGeometry:
    """The cables over their pulleys as the robot's :class:`CableGeometry`, in frame A.

    ``E`` the anchors relative to G [m], ``s = B - P`` the free segments from the exit points
    [m], ``length`` the lengths counted from F, ``R theta + |B - P|`` [m], and ``u`` the unit
    vectors P -> B; shapes (..., n, 3) and (..., n). The point model's Jacobian of this
    geometry (:func:`cdrpm_ref.rigid.kinematics.jacobian_from_geometry`) is the pulley
    Jacobian, and the tension pulls the platform along ``-u``.
    """
    w = cables.wrap
    return CableGeometry(E=cables.E, s=w.anchor - w.exit, length=w.length, u=w.u)


def direction_gradient(pulleys: Pulleys, got: Wrap) -> Array:
    """(..., n, 3, 3) derivative of each free segment's direction u with respect to its
    anchor B [1/m], the exit point and the swivel following B.

    In the pulley plane the tangent turns as a free segment about P would: ``n n^T / d``,
    with ``n = -sin(theta) v + cos(theta) w`` the in-plane normal to u and ``d = |B - P|``.
    Across the plane, moving B by ``delta`` along ``b = v x w`` swivels the plane by
    ``delta / p`` (p the distance of B from the swivel axis), which turns ``u = cos(theta) v
    + sin(theta) w`` by ``sin(theta) delta / p`` along b: ``(sin(theta) / p) b b^T``. At
    R = 0 both terms make the point model's ``(I - u u^T) / d``. Frames: A.

    Args:
        pulleys: the n pulleys.
        got: their wraps (:func:`wrap`) at one or many poses.

    Returns:
        The symmetric gradients, one per cable and pose.
    """
    v = np.broadcast_to(pulleys.cable_entry_vector, got.u.shape)
    w = got.swivel
    sine = np.einsum("...i,...i->...", got.u, w)
    cosine = np.einsum("...i,...i->...", got.u, v)
    normal = cosine[..., None] * w - sine[..., None] * v
    binormal = cross(v, w)
    perp = np.einsum("...i,...i->...", got.anchor - pulleys.fixed_location, w)
    in_plane = np.einsum("...i,...j->...ij", normal, normal) / got.free_length[..., None, None]
    across = np.einsum("...i,...j->...ij", binormal, binormal) * (sine / perp)[..., None, None]
    return np.asarray(in_plane + across)


def pulley_jacobian(cables: PulleyCables) -> Array:
    """(..., n, 6) Jacobian of the lengths counted from F, ``dl/dt = J [v_G; omega]``.

    It is the point model's Jacobian (:func:`cdrpm_ref.rigid.kinematics.jacobian_from_geometry`)
    with the exit point P in place of the frame anchor: rows ``[u_i^T, (E_i x u_i)^T]``, u_i
    the unit vector P_i -> B_i, because the length is stationary with respect to where the
    cable leaves the pulley and to the swivel (the envelope argument of ``docs/pulleys.md``).
    The twist ``[v_G [m/s]; omega [rad/s]]`` is in A.
    """
    w = cables.wrap
    shape = w.u.shape
    free = CableGeometry(
        E=cables.E.reshape(-1, 3),
        s=(w.anchor - w.exit).reshape(-1, 3),
        length=w.free_length.reshape(-1),
        u=w.u.reshape(-1, 3),
    )
    return jacobian_from_geometry(free).reshape(*shape[:-1], 6)


def pulley_length_rates(cables: PulleyCables, twist: Array) -> Array:
    """(..., n) rates of the lengths counted from F [m/s]: ``u_i . v_Bi``.

    Args:
        cables: the cables at the poses.
        twist: (..., 6) ``[v_G [m/s]; omega [rad/s]]`` in A, one per pose.

    Returns:
        The rates, with ``v_Bi = v_G + omega x E_i`` the anchors' velocities in A.
    """
    twist = np.asarray(twist, dtype=float)
    velocity = twist[..., None, :3] + cross(twist[..., None, 3:], cables.E)
    return np.asarray(np.einsum("...i,...i->...", cables.wrap.u, velocity))
