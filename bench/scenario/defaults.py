"""The schema's defaults that depend on the robot's size: PD gains, the comparison's position
tolerance and the tolerance study's radii (``docs/scenarios.md``, "Defaults relative to the
robot").

Each default is the KNTU CDRPM preset's number (the paper's robot, for which the bench was
first sized) scaled by a ratio of the scenario's robot to the preset; the ratios are computed
by the same code for both, so on the preset every ratio is exactly 1.0 and every default is the
preset's number, bit for bit:

* the characteristic lengths: ``frame_size``, the diagonal of the frame anchors' bounding box
  [m] (``sqrt(24)`` = 4.899 m on the preset), and ``platform_size``, the same for the platform
  anchors in B [m] (``sqrt(0.12)`` = 0.3464 m);
* the PD gains: the extreme eigenvalues ``lambda_min``, ``lambda_max`` [1/kg] of
  ``M^-1 J^T J`` at the home pose, M the platform's rigid-body mass matrix (mass and inertia
  about G in A, no cable), J the Jacobian. With per-cable gains and the inverse-dynamics
  feedforward the closed loop's error obeys ``M e'' + kd J^T J e' + kp J^T J e = 0``: mode i
  has ``omega_i^2 = kp lambda_i`` and damping rate ``kd lambda_i``. The defaults keep the
  preset's fastest damping rate ``kd lambda_max`` [1/s] (the closed-loop bandwidth, 1163 1/s,
  which the 1 kHz zero-order hold carries: ``kd lambda_max / control_rate = 1.16 < 2``) and
  its slowest mode's damping ratio ``kd sqrt(lambda_min / kp) / 2 = 0.385``.

A robot scaled in length by s at constant density (anchors s, mass s^3, inertia s^5) has its
``lambda`` divided by s^3 exactly, so its default gains are the preset's times s^3, its
position tolerance and radii times s; the orientation tolerance, an angle, does not scale.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import scipy.linalg

from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array

#: The preset's PD gains: kp [N/m], kd [N s/m] (this bench's choice, the paper gives none).
KP_PRESET = 3.5e4
KD_PRESET = 300.0
#: The preset's comparison tolerances: position [m], orientation [rad] (the latter for every
#: robot: an angle does not scale with size).
POSITION_TOLERANCE_PRESET = 1e-8
ORIENTATION_TOLERANCE = 1e-8
#: The 1-2-5 series from 1e-6 m to 5e-2 m: the preset's tolerance-sphere radii [m].
RADII_PRESET: tuple[float, ...] = tuple(m * 10.0**e for e in range(-6, -1) for m in (1.0, 2.0, 5.0))
#: Below this fraction of lambda_max, lambda_min counts as zero (a rank-deficient J at home).
SINGULAR = 1e-9


def frame_size(robot: Robot) -> float:
    """Diagonal of the frame anchors' bounding box in A [m]."""
    return float(np.linalg.norm(np.ptp(robot.frame_anchors, axis=0)))


def platform_size(robot: Robot) -> float:
    """Diagonal of the platform anchors' bounding box in B [m]."""
    return float(np.linalg.norm(np.ptp(robot.platform_anchors, axis=0)))


def gain_eigenvalues(robot: Robot) -> tuple[float, float]:
    """``(lambda_min, lambda_max)`` [1/kg]: the extreme eigenvalues of ``M^-1 J^T J`` at the
    home pose, M = diag(m I3, R I R^T) the platform's mass matrix at G in A [kg, kg m^2] and J
    the (n, 6) Jacobian on ``[v_G; omega]`` in A (a symmetric-definite pencil: real, sorted)."""
    rot = robot.home_rotation
    mass = np.zeros((6, 6))
    mass[:3, :3] = robot.mass * np.eye(3)
    mass[3:, 3:] = rot @ robot.inertia @ rot.T
    jac = robot.jacobian(robot.home_position, rot)
    lam = scipy.linalg.eigh(jac.T @ jac, mass, eigvals_only=True)
    return float(lam[0]), float(lam[-1])


@cache
def _preset() -> tuple[float, float, float, float]:
    """The preset's ``lambda_min``, ``lambda_max`` [1/kg], frame and platform sizes [m]."""
    robot = Robot.kntu_cdrpm()
    lo, hi = gain_eigenvalues(robot)
    return lo, hi, frame_size(robot), platform_size(robot)


def pd_gains(robot: Robot) -> tuple[float | None, float]:
    """The default ``(kp [N/m], kd [N s/m])`` of ``[pd]`` for a robot:
    ``kd = KD_PRESET lambda_max,0 / lambda_max`` and
    ``kp = KP_PRESET (lambda_min / lambda_min,0) (kd / KD_PRESET)^2``, the ``,0`` values the
    preset's (module docstring). kp is None when ``lambda_min`` is zero (J of rank < 6 at
    home): no stiffness holds that direction, so there is no default."""
    lo0, hi0, _, _ = _preset()
    lo, hi = gain_eigenvalues(robot)
    kd = KD_PRESET * (hi0 / hi)
    if lo <= SINGULAR * hi:
        return None, kd
    return KP_PRESET * (lo / lo0) * (kd / KD_PRESET) ** 2, kd


def position_tolerance(robot: Robot) -> float:
    """The default ``[comparison] position_tolerance`` [m]:
    ``POSITION_TOLERANCE_PRESET frame_size / frame_size,0``."""
    return POSITION_TOLERANCE_PRESET * (frame_size(robot) / _preset()[2])


def radii(robot: Robot, anchor_set: str) -> Array:
    """The default tolerance-sphere radii [m] of ``[tolerance]``: :data:`RADII_PRESET` times
    ``frame_size / frame_size,0`` for ``"fixed"`` (``radii_fixed``, the frame anchors) and
    ``platform_size / platform_size,0`` for ``"moving"`` (``radii_moving``)."""
    _, _, frame0, platform0 = _preset()
    ratio = (
        frame_size(robot) / frame0 if anchor_set == "fixed" else platform_size(robot) / platform0
    )
    return np.array(RADII_PRESET) * ratio
