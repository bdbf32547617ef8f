"""A CASPR model (:mod:`bench.robots.caspr.parse`) as the bench's :class:`cdrpm_ref.Robot`.

Frames: the bench's fixed frame A is CASPR's base frame, unchanged (frame anchors keep their
coordinates). The bench's platform frame B has its origin at the centre of mass G and its axes
along CASPR's link frame. Conversions:

* platform attachments: ``attachment_reference="joint"`` points are in the link frame relative
  to the joint origin, so ``e_i = r_PA - com_location``; ``"com"`` points are already relative
  to G (CASPR's ``CableAttachmentPoint``);
* orientation: ``SPATIAL_EULER_XYZ`` gives ``R = Rx(alpha) Ry(beta) Rz(gamma)`` (CASPR's
  ``SphericalEulerXYZ.RelRotationMatrix``), mapping link coordinates to base coordinates:
  intrinsic rotations about x, then the new y, then the new z (equivalently extrinsic z, y, x),
  which is SciPy's ``Rotation.from_euler("XYZ", ...)`` (upper case: intrinsic);
* position: G in A is ``parent_location + q[0:3] + R com_location``;
* inertia: the tensor about G in the link frame, kept as CASPR writes it (its ``Ixy`` is the
  tensor entry, so no sign change);
* tension limits: per-cable ``force_min`` and ``force_max`` [N];
* cables are ideal in CASPR: massless, so ``cable_density = 0``;
* ``base_rotating_pulley``: the robot's pulleys (:class:`cdrpm_ref.rigid.pulley.Pulleys`, the
  same parameters: F = ``fixed_location``, v = ``cable_entry_vector``, R = ``pulley_radius``),
  and F as the frame anchor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from bench.robots.caspr.parse import CasprError, CasprModel
from bench.robots.names import name_problem
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.force_distribution import distribute, feasibility_margin
from cdrpm_ref.rigid.pulley import Pulleys
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array

#: Gravity of CASPR's models and of the bench's scenarios [m/s^2], along -z of the base frame.
GRAVITY = 9.81


def euler_xyz_matrix(angles: Array) -> Array:
    """(3, 3) ``Rx(alpha) Ry(beta) Rz(gamma)`` for CASPR's XYZ Euler angles [rad]: maps link
    (platform) coordinates to base coordinates."""
    return np.asarray(Rotation.from_euler("XYZ", np.asarray(angles, dtype=float)).as_matrix())


@dataclass(frozen=True)
class Workspace:
    """The box the robot works in, from CASPR's joint bounds.

    Attributes:
        position_min: (3,) lower corner of G's positions in A [m]: CASPR's translation bounds
            of the joint origin, plus the parent location, plus the COM offset at the home
            orientation.
        position_max: (3,) upper corner [m].
        euler_min: (3,) lower XYZ Euler angles (CASPR's convention, see the module) [rad].
        euler_max: (3,) upper XYZ Euler angles [rad].
    """

    position_min: Array
    position_max: Array
    euler_min: Array
    euler_max: Array


@dataclass(frozen=True)
class Balance:
    """Whether tensions within the limits hold the platform at rest at home under gravity.

    Attributes:
        margin: :func:`feasibility_margin` [N]: > 0 held with every tension that far inside
            its limits, < 0 not held, -inf: no tensions at all give the wrench.
        tensions: (n,) the QP force distribution's tensions [N], within the limits (the
            nearest it gets when the balance is infeasible).
        held: ``margin >= 0``.
    """

    margin: float
    tensions: Array
    held: bool


@dataclass(frozen=True)
class Converted:
    """A CASPR model converted: the robot, its workspace box, the balance at home."""

    robot: Robot
    workspace: Workspace
    balance: Balance


def robot_name(prefix: str) -> str:
    """A file-safe lower-case name from the files' prefix (``IPAnema_1`` -> ``ipanema_1``):
    every character but ASCII letters and digits becomes ``_``."""
    name = "".join(c if c.isascii() and c.isalnum() else "_" for c in prefix.lower()).strip("_")
    return name or "caspr_robot"


def home_balance(robot: Robot, gravity: float = GRAVITY) -> Balance:
    """The static balance at the robot's home pose: the cables give ``[0, 0, M g, 0, 0, 0]``.

    Args:
        robot: the robot (home pose, limits [N], mass [kg]).
        gravity: magnitude of gravity along -z of A [m/s^2].
    """
    W = robot.structure_matrix(robot.home_position, robot.home_rotation)
    wrench = np.array([0.0, 0.0, robot.mass * gravity, 0.0, 0.0, 0.0])
    margin = feasibility_margin(W, wrench, robot.tension_min, robot.tension_max)
    dist = distribute(W, wrench, robot.tension_min, robot.tension_max, method="qp")
    return Balance(margin=margin, tensions=dist.tensions, held=bool(margin >= 0.0))


def convert(model: CasprModel) -> Converted:
    """The robot, workspace box and home balance of a CASPR model.

    Raises:
        CasprError: the model is not a robot the bench accepts (e.g. fewer than 6 cables, a
            six-cable Jacobian of rank < 6 at home, limits out of order, or files whose prefix
            gives no robot name, see :data:`bench.robots.names.NAME_RULE`), naming the file.
    """
    link = model.link
    name = robot_name(model.prefix)
    problem = name_problem(name)
    if problem is not None:  # the robot's name, from the file's name
        raise CasprError(model.bodies_file, "file name", problem)
    rot = euler_xyz_matrix(link.q_initial[3:6])
    offset = link.parent_location + rot @ link.com
    home = link.q_initial[0:3] + offset
    frame = np.array([c.base for c in model.cables])
    platform = np.array(
        [c.platform - link.com if c.reference == "joint" else c.platform for c in model.cables]
    )
    pulleys = None
    if model.cables[0].pulley is not None:
        over = [c.pulley for c in model.cables if c.pulley is not None]
        try:
            pulleys = Pulleys(
                np.array([p.fixed_location for p in over]),
                np.array([p.entry_vector for p in over]),
                np.array([p.radius for p in over]),
            )
        except CdrpmError as exc:
            raise CasprError(model.cables_file, "<base_rotating_pulley>", str(exc)) from None
    try:
        robot = Robot(
            pulleys=pulleys,
            frame_anchors=frame,
            platform_anchors=platform,
            mass=link.mass,
            inertia=link.inertia,
            cable_density=0.0,
            tension_min=np.array([c.force_min for c in model.cables]),
            tension_max=np.array([c.force_max for c in model.cables]),
            home_position=home,
            home_rotation_vector=Rotation.from_matrix(rot).as_rotvec(),
            name=name,
        )
    except CdrpmError as exc:
        field, _, problem = str(exc).partition(": ")
        where = {
            "mass": "<mass>",
            "inertia": "<inertia>",
            "tension_min": "<force_min>",
            "tension_max": "<force_max>",
            "pulleys": "<base_rotating_pulley>",
        }.get(field)
        file = model.bodies_file if field in ("mass", "inertia") else model.cables_file
        raise CasprError(file, where or field, problem or str(exc)) from None
    if link.q_min is not None and link.q_max is not None:
        lo, hi = link.q_min, link.q_max
        workspace = Workspace(lo[0:3] + offset, hi[0:3] + offset, lo[3:6], hi[3:6])
    else:
        # no joint bounds in the file: the box of the frame anchors, any orientation
        workspace = Workspace(
            frame.min(axis=0), frame.max(axis=0), np.full(3, -np.pi), np.full(3, np.pi)
        )
    return Converted(robot=robot, workspace=workspace, balance=home_balance(robot))
