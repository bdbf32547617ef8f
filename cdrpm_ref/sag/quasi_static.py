"""Quasi-static catenary cables in the time integration: the reference model's platform with
each cable's force taken, at every instant, from its static elastic catenary.

Each cable takes the catenary shape that has the drive's tension at its frame anchor A_i
(:func:`cdrpm_ref.sag.statics.forces_at_tensions`), its inertia neglected: the cable's
wrench on the platform replaces the straight cables' ``-tau_i u_i`` in the Newton-Euler
equations of :class:`cdrpm_ref.Model`, whose own cable terms (inertia, weight) are left out.
The weight of the cables enters through the catenary.

Valid while the cables' first transverse string modes (``sqrt(tau / rho) / 2L``,
:func:`cdrpm_ref.sag.statics.string_mode_frequencies`) are well above the platform's
motion and its modes: then a cable's shape follows its ends without lag. Where they overlap,
neither this model nor the straight bar holds (``docs/catenary.md``).

Frames and units: the fixed frame A with gravity along -z (the catenary needs it there); SI.
Each evaluation solves n catenaries (a few milliseconds for eight cables), so the model is a
reference for short runs, not a fast engine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.dynamics import CableState, Model
from cdrpm_ref.rotation import Array, quat_to_matrix
from cdrpm_ref.sag.statics import forces_at_tensions


@dataclass(frozen=True)
class QuasiStaticCatenary(Model):
    """:class:`cdrpm_ref.Model` with quasi-static elastic catenary cables.

    Args:
        robot: geometry, inertia and the cables' density rho [kg/m] (their weight per unit
            unstretched length is rho g).
        gravity: (3,) gravitational acceleration in A [m/s^2], along -z.
        cable_model: unused (the cables have no inertia here); kept for the interface.
        stiffness: EA of every cable [N], > 0.
    """

    stiffness: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self.robot.refuse_pulleys("the quasi-static catenary")
        if not (np.isfinite(self.stiffness) and self.stiffness > 0):
            raise CdrpmError(f"stiffness: {self.stiffness!r} N, EA must be > 0")
        g = self.gravity
        if abs(g[0]) > 0 or abs(g[1]) > 0 or not g[2] < 0:
            raise CdrpmError(f"gravity: {g.tolist()}, the catenary needs it along -z of A")

    def _cable_terms(self, cs: CableState) -> tuple[Array, Array]:
        """No cable inertia: zero effective masses (n, 3, 3) [kg] and biases (n, 3) [N]."""
        n = cs.u.shape[0]
        return np.zeros((n, 3, 3)), np.zeros((n, 3))

    def _cable_weight(self, cs: CableState) -> Array:
        """No straight-bar weight: the catenary carries it."""
        return np.zeros_like(cs.u)

    def correction(self, y: Array, tensions: Array) -> Array:
        """(6,) the catenaries' wrench at G in A less the straight cables' ``-tau u`` [N; N m]
        at state ``y`` under the drives' tensions [N] (each > 0)."""
        rot = quat_to_matrix(y[3:7])
        tau = np.asarray(tensions, dtype=float)
        wrench, _ = forces_at_tensions(
            self.robot, y[0:3], rot, tau, self.stiffness, float(-self.gravity[2])
        )
        geo = self.robot.geometry(y[0:3], rot)
        straight = -tau[:, None] * geo.u
        out: Array = wrench - np.concatenate(
            [straight.sum(axis=0), np.cross(geo.E, straight).sum(axis=0)]
        )
        return out

    def _with_correction(self, y: Array, tensions: Array, wrench: Array | None) -> Array:
        wd = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
        return wd + self.correction(y, tensions)

    def accelerations(self, y: Array, tensions: Array, wrench: Array | None = None) -> Array:
        """``[a_G [m/s^2]; alpha [rad/s^2]]`` in A with the catenaries' forces."""
        return super().accelerations(y, tensions, self._with_correction(y, tensions, wrench))

    def platform_residual(
        self, y: Array, accel: Array, tensions: Array, wrench: Array | None = None
    ) -> Array:
        """Newton-Euler residual [N; N m] with the catenaries' forces."""
        return super().platform_residual(
            y, accel, tensions, self._with_correction(y, tensions, wrench)
        )
