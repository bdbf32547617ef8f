"""The robot: anchors, inertia, cable density and tension limits, with the KNTU CDRPM preset.

Frames and units: see :mod:`cdrpm_ref.rigid.kinematics`. Everything is SI.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass, field

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.kinematics import (
    CableGeometry,
    cable_geometry,
    forward_kinematics_of,
    jacobian_from_geometry,
)
from cdrpm_ref.rigid.pulley import (
    Pulleys,
    direction_gradient,
    pulley_cables,
    pulley_geometry,
)
from cdrpm_ref.rotation import Array, quat_to_matrix, rotvec_to_quat

#: Vertex order of the frame and platform cubes: signs (sx, sy, sz), cable i uses vertex i.
VERTEX_SIGNS: Array = np.array(list(itertools.product((1.0, -1.0), repeat=3)))

#: Named pairings: platform vertex of cable i = frame vertex signs times these factors.
PAIRINGS: dict[str, tuple[float, float, float]] = {
    # frame (sx, sy, sz) -> platform (sx, sy, -sz): cables cross vertically (the preset)
    "crossed": (1.0, 1.0, -1.0),
    # frame (sx, sy, sz) -> platform (sx, sy, sz): rank 5 at the centre, no moment about y
    "plain": (1.0, 1.0, 1.0),
}


def _array(name: str, value: object, shape: tuple[int, ...] | None = None) -> Array:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CdrpmError(f"{name}: not an array of numbers ({exc})") from None
    if shape is not None and arr.shape != shape:
        raise CdrpmError(f"{name}: shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise CdrpmError(f"{name}: contains a non-finite number")
    return arr


#: Smallest relative singular value of the Jacobian counted as rank (six-cable robots).
RANK_TOL = 1e-9


def _limits(name: str, value: object, n: int) -> Array:
    """One number or (n,) numbers [N] as a read-only (n,) array."""
    arr = _array(name, value)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise CdrpmError(f"{name}: shape {arr.shape}, expected a number or ({n},)")
    return arr


@dataclass(frozen=True)
class Robot:
    """A cable-driven parallel robot with n >= 6 cables and a rigid platform.

    Robots with n >= 7 cables (fully and over-constrained) are accepted as they are; a robot
    with n = 6 (suspended under gravity, e.g. a crane) is accepted when its Jacobian has rank 6
    at the home pose. Whether tensions within the limits hold the platform there is a separate
    question, answered by :func:`cdrpm_ref.rigid.force_distribution.feasibility_margin` (the
    importer reports it), never a reason to refuse the robot.

    Args:
        frame_anchors: (n, 3) a_i, the cable exits on the frame, in the fixed frame A [m].
        platform_anchors: (n, 3) e_i (the paper's E_i, B_i) in the platform frame B, relative
            to the centre of mass G [m].
        mass: platform mass M [kg].
        inertia: platform inertia about G in B [kg m^2], a (3, 3) symmetric positive definite
            matrix or its (3,) diagonal.
        cable_density: rho, mass per unit length of every cable [kg/m].
        tension_min: lowest tension each drive gives [N], >= 0: one number for every cable or
            (n,) per cable; stored as a read-only (n,) array.
        tension_max: highest tension each drive gives [N], one number or (n,), each above its
            ``tension_min``; stored as a read-only (n,) array.
        home_position: (3,) position of G in A at the home pose [m] (the origin by default).
        home_rotation_vector: (3,) orientation of B relative to A at the home pose, axis times
            angle [rad] (aligned with A by default).
        name: a label for messages and files.
        cable_weight: whether the cables' weight acts (rho g per unit length on the straight
            bar, :mod:`cdrpm_ref.rigid.dynamics`); False by default, the paper's model, which keeps
            the cables' inertia but not their weight.
    """

    frame_anchors: Array
    platform_anchors: Array
    mass: float
    inertia: Array
    cable_density: float = 0.0
    tension_min: Array = 0.0  # type: ignore[assignment]  # a number is broadcast to (n,)
    tension_max: Array = 5000.0  # type: ignore[assignment]
    home_position: Array = field(default_factory=lambda: np.zeros(3))
    home_rotation_vector: Array = field(default_factory=lambda: np.zeros(3))
    name: str = field(default="custom", compare=False)
    cable_weight: bool = False
    pulleys: Pulleys | None = None

    def __post_init__(self) -> None:
        fa = _array("frame_anchors", self.frame_anchors)
        if fa.ndim != 2 or fa.shape[1] != 3:
            raise CdrpmError(f"frame_anchors: shape {fa.shape}, expected (n, 3)")
        n = fa.shape[0]
        if n < 6:
            raise CdrpmError(f"frame_anchors: {n} cables, a 6-DOF platform needs at least 6")
        pa = _array("platform_anchors", self.platform_anchors)
        if pa.shape != fa.shape:
            raise CdrpmError(
                f"platform_anchors: shape {pa.shape}, expected {fa.shape} like frame_anchors"
            )
        mass = float(_array("mass", self.mass, ()))
        if mass <= 0:
            raise CdrpmError(f"mass: {mass} kg, must be > 0")
        inertia = _array("inertia", self.inertia)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        if inertia.shape != (3, 3):
            raise CdrpmError(f"inertia: shape {inertia.shape}, expected (3,) or (3, 3)")
        if not np.allclose(inertia, inertia.T, rtol=1e-12, atol=1e-15):
            raise CdrpmError("inertia: not symmetric")
        principal = np.linalg.eigvalsh(inertia)
        if principal[0] <= 0:
            raise CdrpmError("inertia: not positive definite")
        if principal[0] + principal[1] < principal[2] * (1 - 1e-12):
            raise CdrpmError(
                "inertia: principal moments break the triangle inequality (no rigid body has "
                f"them: {principal.tolist()})"
            )
        if not isinstance(self.cable_weight, (bool, np.bool_)):
            raise CdrpmError(f"cable_weight: {self.cable_weight!r}, expected true or false")
        object.__setattr__(self, "cable_weight", bool(self.cable_weight))
        rho = float(_array("cable_density", self.cable_density, ()))
        if rho < 0:
            raise CdrpmError(f"cable_density: {rho} kg/m, must be >= 0")
        tmin = _limits("tension_min", self.tension_min, n)
        tmax = _limits("tension_max", self.tension_max, n)
        if np.any(tmin < 0):
            i = int(np.argmax(tmin < 0))
            raise CdrpmError(f"tension_min: {tmin[i]:g} N for cable {i}, a cable cannot push")
        if np.any(tmax <= tmin):
            i = int(np.argmax(tmax <= tmin))
            raise CdrpmError(
                f"tension_max: {tmax[i]:g} N for cable {i}, must exceed tension_min {tmin[i]:g} N"
            )
        home_p = _array("home_position", self.home_position, (3,))
        home_r = _array("home_rotation_vector", self.home_rotation_vector, (3,))
        home_rot = quat_to_matrix(rotvec_to_quat(home_r))
        pairs = np.hstack([fa, pa])
        for i, j in itertools.combinations(range(n), 2):
            if np.allclose(pairs[i], pairs[j], atol=1e-9, rtol=0):
                raise CdrpmError(f"frame_anchors/platform_anchors: cables {i} and {j} coincide")
        if self.pulleys is not None:
            if not isinstance(self.pulleys, Pulleys):
                raise CdrpmError(f"pulleys: {type(self.pulleys).__name__}, expected Pulleys")
            if self.pulleys.count != n:
                raise CdrpmError(f"pulleys: {self.pulleys.count} pulleys for {n} cables")
            try:
                geo = pulley_geometry(pulley_cables(self.pulleys, pa, home_p, home_rot))
            except CdrpmError as exc:
                raise CdrpmError(f"pulleys: at the home pose, {exc}") from None
        else:
            geo = cable_geometry(fa, pa, home_p, home_rot)
        zero = geo.length < 1e-9
        if np.any(zero):
            raise CdrpmError(
                f"frame_anchors/platform_anchors: cable {int(np.argmax(zero))} has its anchors "
                "coincident at the home pose (zero length)"
            )
        if n == 6:
            sv = np.linalg.svd(jacobian_from_geometry(geo), compute_uv=False)
            if sv[-1] <= RANK_TOL * sv[0]:
                raise CdrpmError(
                    "frame_anchors/platform_anchors: six cables whose Jacobian has rank < 6 at "
                    f"the home pose (singular values {sv.tolist()}): they do not constrain all six "
                    "degrees of freedom"
                )
        for name, value in [
            ("frame_anchors", fa),
            ("platform_anchors", pa),
            ("inertia", inertia),
            ("tension_min", tmin),
            ("tension_max", tmax),
            ("home_position", home_p),
            ("home_rotation_vector", home_r),
        ]:
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "cable_density", rho)

    # ----------------------------------------------------------------- presets
    @classmethod
    def kntu_cdrpm(
        cls, pairing: str | tuple[float, float, float] = "crossed", **overrides: object
    ) -> Robot:
        """Table I of the paper: frame half sizes (1, 2, 1) m, platform half size 0.1 m,
        5 kg, 0.033 kg m^2 about each axis, rho = 0.007 kg/m.

        Args:
            pairing: which platform vertex each frame vertex meets: ``"crossed"`` (the preset,
                frame (sx, sy, sz) to platform (sx, sy, -sz)), ``"plain"`` (same signs), or a
                tuple of sign factors applied to the frame vertex's signs.
            **overrides: any constructor field, e.g. ``cable_density=0.0``.
        """
        if isinstance(pairing, str):
            if pairing not in PAIRINGS:
                raise CdrpmError(f"pairing: {pairing!r}, expected one of {sorted(PAIRINGS)}")
            factors = np.array(PAIRINGS[pairing])
            name = f"kntu_cdrpm_{pairing}"
        else:
            factors = _array("pairing", pairing, (3,))
            if not np.all(np.abs(factors) == 1.0):
                raise CdrpmError("pairing: sign factors must be +1 or -1")
            name = "kntu_cdrpm_" + "".join("+" if f > 0 else "-" for f in factors)
        args: dict[str, object] = dict(
            frame_anchors=VERTEX_SIGNS * np.array([1.0, 2.0, 1.0]),
            platform_anchors=VERTEX_SIGNS * factors * 0.1,
            mass=5.0,
            inertia=np.array([0.033, 0.033, 0.033]),
            cable_density=0.007,
            tension_min=0.0,
            tension_max=5000.0,
            name=name,
        )
        args.update(overrides)
        return cls(**args)  # type: ignore[arg-type]

    def replace(self, **changes: object) -> Robot:
        """A copy with some fields changed (validated again by ``__post_init__``)."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    # -------------------------------------------------------------- kinematics
    @property
    def n_cables(self) -> int:
        """Number of cables n."""
        return int(self.frame_anchors.shape[0])

    def geometry(self, position: Array, rotation: Array) -> CableGeometry:
        """Cable vectors at a pose (position of G in A [m], rotation B -> A), or at a stack of
        poses ((N, 3), (N, 3, 3)).

        The one place the cables' geometry is computed: straight from ``frame_anchors``
        (eq. 2), or over the pulleys (:func:`cdrpm_ref.rigid.pulley.pulley_geometry`: lengths
        counted from F, free segments from the exit points).

        Raises:
            CdrpmError: with pulleys, an anchor on a swivel axis or inside a pulley.
        """
        if self.pulleys is None:
            return cable_geometry(self.frame_anchors, self.platform_anchors, position, rotation)
        cables = pulley_cables(self.pulleys, self.platform_anchors, position, rotation)
        return pulley_geometry(cables)

    def refuse_pulleys(self, what: str) -> None:
        """Refuse this robot, when its cables run over pulleys, for a computation that takes
        straight cables from fixed frame anchors only (the compiled kernels, catenaries).

        Args:
            what: the computation, for the message.

        Raises:
            CdrpmError: the robot has pulleys.
        """
        if self.pulleys is not None:
            raise CdrpmError(
                f"robot.pulleys: {what} takes straight cables from fixed frame anchors, and "
                "this robot's cables run over pulleys"
            )

    def direction_gradients(self, position: Array, rotation: Array) -> Array:
        """(n, 3, 3) derivatives du_i/dB_i [1/m] of the cables' unit vectors with respect to
        their platform anchors, in A, at a pose (position of G in A [m], rotation B -> A):
        ``(I - u u^T) / L`` for straight cables, and over a pulley the exit point and swivel
        following the anchor (:func:`cdrpm_ref.rigid.pulley.direction_gradient`)."""
        if self.pulleys is None:
            geo = self.geometry(position, rotation)
            uu = np.einsum("...i,...j->...ij", geo.u, geo.u)
            return np.asarray((np.eye(3) - uu) / geo.length[..., None, None])
        cables = pulley_cables(self.pulleys, self.platform_anchors, position, rotation)
        return direction_gradient(self.pulleys, cables.wrap)

    def cable_lengths(self, position: Array, rotation: Array) -> Array:
        """(n,) cable lengths [m] at a pose, eq. (2)."""
        return self.geometry(position, rotation).length

    def jacobian(self, position: Array, rotation: Array) -> Array:
        """(n, 6) Jacobian of eq. (6): ``dL/dt = J @ [v_G; omega]``, both in A."""
        return jacobian_from_geometry(self.geometry(position, rotation))

    def structure_matrix(self, position: Array, rotation: Array) -> Array:
        """(6, n) matrix W = -J^T mapping tensions [N] to the wrench at G in A [N; N m]."""
        return -self.jacobian(position, rotation).T

    @property
    def home_rotation(self) -> Array:
        """(3, 3) rotation B -> A at the home pose."""
        return quat_to_matrix(rotvec_to_quat(self.home_rotation_vector))

    @property
    def uniform_limits(self) -> bool:
        """True when every cable has the same tension_min and the same tension_max."""
        lo, hi = self.tension_min, self.tension_max
        return bool(np.all(lo == lo[0]) and np.all(hi == hi[0]))

    def scalar_limits(self, key: str = "tension_min") -> tuple[float, float]:
        """``(tension_min, tension_max)`` [N] as two numbers, for code that takes one limit
        for every cable (the batched closed loops).

        Args:
            key: the name of the limits in the caller's input, for the message.

        Raises:
            CdrpmError: the limits differ between cables.
        """
        if not self.uniform_limits:
            raise CdrpmError(
                f"{key}: per-cable tension limits, but this computation takes one tension_min "
                "and one tension_max for every cable"
            )
        return float(self.tension_min[0]), float(self.tension_max[0])

    def clip_tensions(self, tensions: Array) -> tuple[Array, int]:
        """Tensions [N] clipped to [tension_min, tension_max] cable by cable, and how many
        were clipped."""
        tau = np.asarray(tensions, dtype=float)
        clipped = np.minimum(np.maximum(tau, self.tension_min), self.tension_max)
        return clipped, int(np.count_nonzero(clipped != tau))

    def forward_kinematics(
        self,
        lengths: Array,
        guess_position: Array | None = None,
        guess_rotation: Array | None = None,
    ) -> tuple[Array, Array]:
        """Pose (position [m], rotation B -> A) from cable lengths [m] (counted from the
        pulleys' F when the robot has pulleys), from a guess (the home pose by default)."""
        gp = self.home_position if guess_position is None else guess_position
        gr = self.home_rotation if guess_rotation is None else guess_rotation
        return forward_kinematics_of(self.geometry, lengths, gp, gr)
