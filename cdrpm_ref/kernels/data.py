"""The data of batched closed loops: S robots' anchors, the loops, and their results.

:mod:`cdrpm_ref.kernels.batch` runs them (and re-exports these names);
:mod:`cdrpm_ref.kernels.closed_loop` holds the compiled kernel. Frames and state layout are those
of :mod:`cdrpm_ref.rigid.dynamics`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.dynamics import KAPPA
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array


class PdGains(Protocol):
    """What :meth:`BatchClosedLoop.for_robot` reads of a PD controller."""

    @property
    def kp(self) -> float:
        """Proportional gain [N/m]."""
        ...

    @property
    def kd(self) -> float:
        """Derivative gain [N s/m]."""
        ...

    @property
    def feedforward(self) -> str:
        """``"inverse_dynamics"`` or ``"none"``."""
        ...

    @property
    def pretension(self) -> float:
        """Pretension of the distribution [N]."""
        ...

    @property
    def control_period(self) -> float:
        """Zero-order-hold period [s]."""
        ...


FEEDFORWARDS = ("inverse_dynamics", "none")


# ================================================================== kernel inputs
# Numba compiles one specialisation of a kernel per combination of argument types, and a
# read-only array is a type of its own: a kernel called once with the robot's (read-only)
# anchors and once with a copy of them compiles twice, seconds of LLVM work each. The
# convention that keeps one specialisation: every array a kernel is given is C-contiguous,
# float64 and writable. ``cdrpm_ref.kernels.compiled_model.kernel_inputs`` copies the robot's
# read-only arrays once per model; per-call inputs (states, tensions, wrenches, lengths) go
# through :func:`kernel_array`.


def kernel_array(a: object) -> Array:
    """``a`` as a kernel's per-call input: a C-contiguous, writable float64 array (``a``
    itself when it already is one, else a copy); values and units unchanged."""
    return np.require(a, dtype=float, requirements=("C", "W"))


# =============================================================================== data
@dataclass(frozen=True)
class BatchGeometry:
    """Anchors of S robots with n cables each.

    Attributes:
        frame_anchors: (S, n, 3) a_i, the cable exits on the frame, in A [m].
        platform_anchors: (S, n, 3) e_i in B, relative to the centre of mass G [m].
    """

    frame_anchors: Array
    platform_anchors: Array

    def __post_init__(self) -> None:
        fa = np.ascontiguousarray(self.frame_anchors, dtype=float)
        pa = np.ascontiguousarray(self.platform_anchors, dtype=float)
        if fa.ndim != 3 or fa.shape[2] != 3:
            raise CdrpmError(f"frame_anchors: shape {fa.shape}, expected (S, n, 3)")
        if pa.shape != fa.shape:
            raise CdrpmError(f"platform_anchors: shape {pa.shape}, expected {fa.shape}")
        if not (np.all(np.isfinite(fa)) and np.all(np.isfinite(pa))):
            raise CdrpmError("frame_anchors/platform_anchors: contain a non-finite number")
        object.__setattr__(self, "frame_anchors", fa)
        object.__setattr__(self, "platform_anchors", pa)

    @property
    def n_samples(self) -> int:
        """Number of samples S."""
        return int(self.frame_anchors.shape[0])

    @property
    def n_cables(self) -> int:
        """Number of cables n."""
        return int(self.frame_anchors.shape[1])

    @classmethod
    def tile(cls, frame_anchors: Array, platform_anchors: Array, n_samples: int) -> BatchGeometry:
        """S copies of one robot's anchors ((n, 3) a_i in A and e_i in B [m])."""
        fa = np.asarray(frame_anchors, dtype=float)
        pa = np.asarray(platform_anchors, dtype=float)
        return cls(np.tile(fa, (n_samples, 1, 1)), np.tile(pa, (n_samples, 1, 1)))

    def is_shared(self) -> bool:
        """True if every sample has exactly the anchors of the first."""
        return bool(
            np.all(self.frame_anchors == self.frame_anchors[:1])
            and np.all(self.platform_anchors == self.platform_anchors[:1])
        )


@dataclass(frozen=True)
class BatchClosedLoop:
    """S independent PD closed loops sharing platform, gains and trajectory.

    Attributes:
        mass: platform mass M [kg].
        inertia: (3, 3) platform inertia about G in B [kg m^2].
        cable_density: rho of the plant's cables [kg/m].
        gravity: (3,) gravitational acceleration in A [m/s^2].
        cable_model: ``"stretching"`` or ``"inextensible"`` (plant and controller model).
        tension_min: lowest tension [N].
        tension_max: highest tension [N].
        force_geometry: plant: where the tensions act and the cables' inertia.
        measure_geometry: plant: the measured cable lengths and rates the PD reads.
        control_geometry: controller: desired lengths and rates and its feedforward model.
        controller_cable_density: rho of the controller's inverse-dynamics model [kg/m].
        kp: proportional gain [N/m].
        kd: derivative gain [N s/m].
        control_period: zero-order-hold period [s].
        substeps: RK4 steps per control period.
        feedforward: ``"inverse_dynamics"`` or ``"none"``.
        pretension: tau_m of Pott's closed form, and the feedforward of ``"none"`` [N].
    """

    mass: float
    inertia: Array
    cable_density: float
    gravity: Array
    cable_model: str
    tension_min: float
    tension_max: float
    force_geometry: BatchGeometry
    measure_geometry: BatchGeometry
    control_geometry: BatchGeometry
    controller_cable_density: float
    kp: float
    kd: float
    control_period: float
    substeps: int
    feedforward: str
    pretension: float

    def __post_init__(self) -> None:
        inertia = np.array(self.inertia, dtype=float)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T, rtol=1e-12, atol=0):
            raise CdrpmError(f"inertia: shape {inertia.shape}, expected a symmetric (3, 3)")
        gravity = np.array(self.gravity, dtype=float)
        if gravity.shape != (3,):
            raise CdrpmError(f"gravity: shape {gravity.shape}, expected (3,)")
        object.__setattr__(self, "inertia", inertia)
        object.__setattr__(self, "gravity", gravity)
        if self.cable_model not in KAPPA:
            raise CdrpmError(f"cable_model: {self.cable_model!r}, expected one of {list(KAPPA)}")
        if self.feedforward not in FEEDFORWARDS:
            raise CdrpmError(f"feedforward: {self.feedforward!r}, expected one of {FEEDFORWARDS}")
        if not self.mass > 0:
            raise CdrpmError(f"mass: {self.mass} kg, must be > 0")
        if self.cable_density < 0 or self.controller_cable_density < 0:
            raise CdrpmError("cable_density/controller_cable_density: must be >= 0 kg/m")
        if not (0 <= self.tension_min < self.tension_max):
            raise CdrpmError(
                f"tension_min/tension_max: {self.tension_min}, {self.tension_max} N, expected "
                "0 <= tension_min < tension_max"
            )
        if not self.control_period > 0:
            raise CdrpmError(f"control_period: {self.control_period} s, must be > 0")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise CdrpmError(f"substeps: {self.substeps}, expected an integer >= 1")
        shapes = {
            g.frame_anchors.shape
            for g in (self.force_geometry, self.measure_geometry, self.control_geometry)
        }
        if len(shapes) != 1:
            raise CdrpmError(
                f"force/measure/control_geometry: shapes {sorted(shapes)} differ, expected one "
                "(S, n, 3)"
            )

    @classmethod
    def for_robot(
        cls,
        robot: Robot,
        gravity: Array,
        gains: PdGains,
        force: BatchGeometry,
        measure: BatchGeometry,
        control: BatchGeometry,
        *,
        substeps: int = 1,
        cable_model: str = "stretching",
        cable_density: float | None = None,
        controller_cable_density: float | None = None,
        feedforward: str | None = None,
    ) -> BatchClosedLoop:
        """The loops of a robot (mass, inertia, limits) under a PD controller's gains.

        Args:
            robot: platform mass [kg], inertia [kg m^2], tension limits [N], rho [kg/m].
            gravity: (3,) gravitational acceleration in A [m/s^2].
            gains: ``kp`` [N/m], ``kd`` [N s/m], ``control_period`` [s], ``feedforward``,
                ``pretension`` [N] (e.g. a scenario's ``PdController``).
            force: the plant's force geometry (``force_geometry`` of the class).
            measure: the plant's measurement geometry (``measure_geometry``).
            control: the controller's geometry (``control_geometry``).
            substeps: RK4 steps per control period.
            cable_model: ``"stretching"`` or ``"inextensible"``.
            cable_density: the plant's rho [kg/m]; the robot's if None.
            controller_cable_density: the controller model's rho [kg/m]; the robot's if None.
            feedforward: overrides ``gains.feedforward`` when given.

        Raises:
            CdrpmError: the robot's ``cable_weight`` is set (the batched loops carry the
                cables' inertia but not their weight), or its cables run over pulleys.
        """
        robot.refuse_pulleys("the batched closed loop")
        if robot.cable_weight:
            raise CdrpmError(
                "robot.cable_weight: true, but the batched closed loops model no cable weight"
            )
        return cls(
            mass=robot.mass,
            inertia=np.array(robot.inertia),
            cable_density=robot.cable_density if cable_density is None else cable_density,
            gravity=np.array(gravity),
            cable_model=cable_model,
            tension_min=robot.scalar_limits("robot.tension_min")[0],
            tension_max=robot.scalar_limits("robot.tension_min")[1],
            force_geometry=force,
            measure_geometry=measure,
            control_geometry=control,
            controller_cable_density=(
                robot.cable_density
                if controller_cable_density is None
                else controller_cable_density
            ),
            kp=gains.kp,
            kd=gains.kd,
            control_period=gains.control_period,
            substeps=substeps,
            feedforward=gains.feedforward if feedforward is None else feedforward,
            pretension=gains.pretension,
        )

    @property
    def n_samples(self) -> int:
        """Number of samples S."""
        return self.force_geometry.n_samples

    @property
    def n_cables(self) -> int:
        """Number of cables n."""
        return self.force_geometry.n_cables

    @property
    def kappa(self) -> float:
        """Axial effective-mass factor of the cable model: 1/2 or 1."""
        return KAPPA[self.cable_model]


@dataclass
class BatchResult:
    """Samples of S closed loops.

    Attributes:
        states: (S, N, 13) plant states at the sample instants (reference layout, frame A).
        tensions: (S, N, n) tensions applied from those instants [N].
        clips: (S,) tension clips (one per cable per control update).
        infeasible: (S,) control updates whose closed-form feedforward left the limits.
    """

    states: Array
    tensions: Array
    clips: Array
    infeasible: Array
