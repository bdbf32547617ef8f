"""Physically odd robot geometry in a scenario: what runs with a warning, and what is refused.

A robot whose frame anchors coincide, two of whose cables coincide end to end, whose frame or
platform anchors lie on one line, or whose platform starts outside the box of its frame
anchors (the box extended downwards along gravity: a suspended platform hangs below its
anchors) is still a mechanism the engines can simulate, so the scenario runs; its summary's
``warnings`` say what is odd, and the command prints each on stderr. Platform anchors shared
by several cables are a design of their own (IPAnema 1, SEGESTA) and draw no warning. A cable
of zero length at the initial pose (a platform anchor on its frame anchor) has no direction:
no engine can apply its tension, and the scenario is refused.

Distances count as zero below :data:`COINCIDENT` times the size of the frame (the largest
side of its anchors' box, in m).
"""

from __future__ import annotations

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array, quat_to_matrix, rotvec_to_quat

from .table import Table

#: Distances [m] below this fraction of the frame's size count as zero.
COINCIDENT = 1e-9


def _size(robot: Robot) -> float:
    """The largest side of the frame anchors' box [m] (1 m when they all coincide)."""
    side = float(np.ptp(robot.frame_anchors, axis=0).max())
    return side if side > 0 else 1.0


def _coincident(points: Array, tol: float) -> list[tuple[int, int]]:
    """Pairs ``(i, j)``, i < j, of points (n, 3) closer than ``tol`` [m]."""
    gaps = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    i, j = np.nonzero(np.triu(gaps <= tol, k=1))
    return list(zip(i.tolist(), j.tolist(), strict=True))


def _on_one_line(points: Array) -> bool:
    """Whether points (n, 3), not all coincident, lie on one line."""
    sv = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    return bool(sv[0] > 0 and sv[1] <= COINCIDENT * sv[0])


def _vector(v: Array) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"


def _below_the_box(points: Array, low: Array, high: Array, gravity: Array) -> Array:
    """(n,) bool: each point lies outside the box ``[low, high]`` (3,) [m] extended along
    ``gravity`` (3,): no ``t >= 0`` puts ``point - t g`` inside the box."""
    g = np.asarray(gravity, dtype=float)
    out = np.zeros(len(points), dtype=bool)
    for k, p in enumerate(points):
        t_lo, t_hi = 0.0, np.inf
        for i in range(3):
            if g[i] == 0.0:
                if not low[i] <= p[i] <= high[i]:
                    t_lo, t_hi = 1.0, 0.0
                continue
            a, b = (p[i] - high[i]) / g[i], (p[i] - low[i]) / g[i]
            t_lo, t_hi = max(t_lo, min(a, b)), min(t_hi, max(a, b))
        out[k] = t_lo > t_hi
    return out


def geometry_warnings(
    robot: Robot, gravity: Array, position: Array | None, rotation_vector: Array | None
) -> tuple[str, ...]:
    """What is odd about the robot, for the summary's ``warnings``.

    Args:
        robot: the robot.
        gravity: (3,) gravitational acceleration in A [m/s^2].
        position: (3,) initial position of G in A [m], or None for a scenario without an
            initial pose (a workspace): the anchors alone are checked.
        rotation_vector: (3,) initial orientation B -> A [rad], or None likewise.

    Returns:
        One message per oddity: coincident frame anchors, cables that coincide end to end
        (cable numbers from 1), frame or platform anchors on one line, and platform anchors
        outside the frame anchors' box (extended along gravity) at the initial pose.
    """
    tol = COINCIDENT * _size(robot)
    out = []
    frame = _coincident(robot.frame_anchors, tol)
    twins = set(frame) & set(_coincident(robot.platform_anchors, tol))
    for pairs, what in (
        (frame, "their frame anchors coincide"),
        (sorted(twins), "they coincide end to end: one cable counted twice"),
    ):
        if pairs:
            shown = ", ".join(f"{i + 1} and {j + 1}" for i, j in pairs[:4])
            more = f" and {len(pairs) - 4} more pairs" if len(pairs) > 4 else ""
            out.append(f"robot.frame_anchors: cables {shown}{more}: {what}")
    for name, points in (("frame", robot.frame_anchors), ("platform", robot.platform_anchors)):
        if _on_one_line(points):
            out.append(
                f"robot.{name}_anchors: every anchor lies on one line: the cables give no "
                "moment about it" + (" at G" if name == "platform" else "")
            )
    if position is None or rotation_vector is None:
        return tuple(out)
    rotation = quat_to_matrix(rotvec_to_quat(rotation_vector))
    world = np.asarray(position) + robot.platform_anchors @ rotation.T
    low, high = robot.frame_anchors.min(axis=0) - tol, robot.frame_anchors.max(axis=0) + tol
    outside = np.flatnonzero(_below_the_box(world, low, high, gravity))
    if outside.size:
        k = int(outside[0])
        out.append(
            f"initial.position: at the initial pose {outside.size} platform anchor(s) lie "
            f"outside the box of the frame anchors ({_vector(low + tol)} to "
            f"{_vector(high - tol)} m, extended along gravity), the first, of cable {k + 1}, "
            f"at {_vector(world[k])} m"
        )
    return tuple(out)


def refuse_zero_cables(
    top: Table, robot: Robot, position: Array, rotation_vector: Array, key: str
) -> None:
    """Refuse an initial pose at which a cable has zero length (no direction), or, over
    pulleys, a platform anchor on its pulley's swivel axis or on or inside its pulley.

    Raises:
        ScenarioError: naming ``key`` and the first such cable.
    """
    rotation = quat_to_matrix(rotvec_to_quat(rotation_vector))
    with np.errstate(invalid="ignore", divide="ignore"):  # the directions of such cables
        try:
            lengths = robot.cable_lengths(np.asarray(position), rotation)
        except CdrpmError as exc:  # over pulleys: an anchor on a swivel axis or in a pulley
            raise top.error(key, f"at the initial pose, {exc}") from None
    short = np.flatnonzero(lengths <= COINCIDENT * _size(robot))
    if short.size:
        k = int(short[0])
        raise top.error(
            key,
            f"cable {k + 1} has length {lengths[k]:.3g} m at the initial pose (its platform "
            "anchor on its frame anchor): it has no direction to pull along",
        )


#: The scenario kinds that run a robot with pulleys (the others run compiled kernels); the
#: ``pulleys`` kind (:mod:`bench.scenario.pulleys`) studies one and needs its pulleys.
PULLEY_KINDS = ("open_loop", "pulleys")


def refuse_pulleys(
    top: Table, robot: Robot, kind: str, elastic: bool, settings: dict[str, dict[str, object]]
) -> None:
    """Refuse what a robot with pulleys cannot run: another kind than the open loop (the
    closed loops and studies run compiled kernels of straight cables), elastic cables, cable
    mass (the cable is massless over its pulley), the reference and Pinocchio engines' compiled
    RK4.

    Raises:
        ScenarioError: naming the key, when the robot has pulleys.
    """
    if robot.pulleys is None:
        return
    key = "robot.pulley_fixed_locations"
    if kind not in PULLEY_KINDS:
        raise top.error(
            key,
            f'pulleys with kind = "{kind}": its compiled kernels take straight cables from '
            f"fixed frame anchors (pulleys run in kind = {' or '.join(PULLEY_KINDS)})",
        )
    if elastic:
        raise top.error("robot.cable_stiffness", "elastic cables over pulleys are not modelled")
    if robot.cable_density > 0.0:
        raise top.error(
            "robot.cable_density",
            f"{robot.cable_density:g} kg/m over pulleys: the cable's mass on its free segment "
            "is not modelled, cables over pulleys are massless (cable_density = 0)",
        )
    for engine, resolved in settings.items():  # the engines whose RK4 runs compiled
        if resolved.get("method") == "RK4":
            raise top.error(
                f"engines.{engine}.method",
                '"RK4" runs a compiled kernel of straight cables, not over pulleys (use DOP853)',
            )
