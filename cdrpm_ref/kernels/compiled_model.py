"""The reference model with the compiled explicit right-hand side.

:class:`CompiledModel` is :class:`cdrpm_ref.rigid.dynamics.Model` whose :meth:`derivative` (the
explicit form ``dy/dt``) runs in the compiled single-sample kernel
(:func:`cdrpm_ref.kernels.sample.derivative`: the same equations, equal to ``Model``'s to
round-off, cable weight included); every other method (the implicit residual that IDA
integrates, the cable forces, the mass matrix) is ``Model``'s own. An adaptive explicit
integrator (``simulate(method="DOP853")``) given one then evaluates the dynamics at compiled
speed. Frames and units as in :mod:`cdrpm_ref.rigid.dynamics`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from cdrpm_ref.kernels.data import kernel_array
from cdrpm_ref.kernels.sample import derivative as _derivative
from cdrpm_ref.rigid.dynamics import STATE_SIZE, Model
from cdrpm_ref.rotation import Array

#: A model as the compiled kernels take it: frame anchors (n, 3) in A [m], platform anchors
#: (n, 3) in B [m], mass [kg], inertia (3, 3) about G in B [kg m^2], rho [kg/m], kappa and
#: gravity (3,) in A [m/s^2], as contiguous float copies.
KernelInputs = tuple[Array, Array, float, Array, float, float, Array]


def kernel_inputs(model: Model) -> KernelInputs:
    """A model's robot and cable model as the compiled kernels take them.

    Raises:
        CdrpmError: the robot's cables run over pulleys (the kernels take straight cables).
    """
    robot = model.robot
    robot.refuse_pulleys("the compiled model")
    return (
        np.array(robot.frame_anchors, dtype=float, order="C"),
        np.array(robot.platform_anchors, dtype=float, order="C"),
        float(robot.mass),
        np.array(robot.inertia, dtype=float, order="C"),
        float(robot.cable_density),
        float(model.kappa),
        np.array(model.gravity, dtype=float, order="C"),
    )


@dataclass(frozen=True)
class CompiledModel(Model):
    """:class:`Model` with the compiled explicit right-hand side (module docstring)."""

    @cached_property
    def _kernel(self) -> tuple[KernelInputs, tuple[Array, Array, Array]]:
        """The kernel's model inputs and its scratch arrays."""
        return kernel_inputs(self), (np.empty((3, 3)), np.empty((3, 3)), np.empty((6, 6)))

    def derivative(self, y: Array, tensions: Array, wrench: Array | None = None) -> Array:
        """Explicit right-hand side ``dy/dt`` (13,), compiled: state in the reference layout,
        tensions [N], disturbance wrench at G in A [N; N m] (zero if None)."""
        inputs, (rot, inertia_a, mm) = self._kernel
        dy = np.empty(STATE_SIZE)
        wr = np.zeros(6) if wrench is None else kernel_array(wrench)
        _derivative(
            *inputs,
            kernel_array(y),
            kernel_array(tensions),
            wr,
            dy,
            rot,
            inertia_a,
            mm,
            1.0 if self.robot.cable_weight else 0.0,
        )
        return dy
