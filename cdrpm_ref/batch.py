"""Batched closed loops: S independent PD loops, vectorised over the samples (numpy reference).

Every sample is one closed loop of :mod:`bench.cases.pd`: the paper's joint-space PD with a
zero-order hold and a Pott closed-form feedforward, around the reference plant of
:mod:`cdrpm_ref.dynamics` (cable inertia included) integrated by classical RK4. The samples
share the platform (mass, inertia), the gains, the trajectory and the tension limits; each has
its own three geometries:

* ``force_geometry``: the plant's anchors, where the tensions act and the cables' inertia
  lives;
* ``measure_geometry``: the anchors the plant's cable lengths and rates are measured with
  (usually the force geometry);
* ``control_geometry``: the controller's model of the anchors, giving the desired lengths and
  rates and the inverse-dynamics feedforward.

This module is the readable reference: the same equations as :class:`cdrpm_ref.dynamics.Model`,
written on ``(S, ...)`` stacks with the same names. :mod:`cdrpm_ref.batch_numba` is the compiled
kernel, parallel over samples, that agrees with it to roundoff (``tests/test_batch.py``).

Control update at ``t_k = k * control_period``, for each sample (as ``PdLaw`` with
``force_distribution = "closed_form"``):

1. ``L, dL/dt`` of the plant state with the measure geometry (``dL/dt = J [v; omega]``);
2. ``L_d, dL_d/dt`` of ``desired_states[k]`` with the control geometry;
3. feedforward ``"inverse_dynamics"``: ``w`` = the controller model's inverse dynamics (cable
   density ``controller_cable_density``, control geometry, no disturbance) at
   ``desired_states[k], desired_accels[k]``; Pott's closed form ``tau_ff = tau_m + W^+ (w -
   W tau_m)`` with ``W = -J_d^T`` and ``tau_m = pretension``, then clipped into the limits (as
   :func:`cdrpm_ref.force_distribution.distribute` returns it); the update counts as infeasible
   when the clipped tensions miss ``w`` by more than
   :data:`cdrpm_ref.force_distribution.DEFAULT_TOL` in some component, i.e. when the closed
   form left the limits. Feedforward ``"none"``: ``tau_ff = pretension``;
4. ``tau = clip(tau_ff + kp (L - L_d) + kd (dL/dt - dL_d/dt))``, every clipped cable counted;
5. ``tau`` held for ``substeps`` RK4 steps of ``control_period / substeps``, the quaternion
   renormalised after each step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .dynamics import KAPPA, STATE_SIZE
from .errors import CdrpmError
from .force_distribution import DEFAULT_TOL
from .robot import Robot
from .rotation import Array, cross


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
BACKENDS = ("numpy", "numba")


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
            force, measure, control: the three geometries (see the class).
            substeps: RK4 steps per control period.
            cable_model: ``"stretching"`` or ``"inextensible"``.
            cable_density: the plant's rho [kg/m]; the robot's if None.
            controller_cable_density: the controller model's rho [kg/m]; the robot's if None.
            feedforward: overrides ``gains.feedforward`` when given.
        """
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


# ============================================================ batched model equations
# Each function mirrors the method of cdrpm_ref.dynamics.Model of the same name, with a
# leading sample axis S on every array.
def quat_to_matrix_batch(q: Array) -> Array:
    """(S, 3, 3) rotations B -> A of (S, 4) quaternions ``[w, x, y, z]`` (normalised here)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def quat_derivative_batch(q: Array, omega: Array) -> Array:
    """(S, 4) ``dq/dt = 1/2 [0, omega] * q`` for omega [rad/s] in A."""
    qw, qv = q[:, :1], q[:, 1:]
    return 0.5 * np.concatenate(
        [-np.sum(omega * qv, axis=1, keepdims=True), qw * omega + cross(omega, qv)], axis=1
    )


@dataclass(frozen=True)
class _Cables:
    """Cable kinematics of S states (as :class:`cdrpm_ref.dynamics.CableState`), frame A."""

    E: Array  # (S, n, 3) [m]
    s: Array  # (S, n, 3) [m]
    length: Array  # (S, n) [m]
    u: Array  # (S, n, 3)
    rate: Array  # (S, n) [m/s]
    sdot_perp: Array  # (S, n, 3) [m/s]
    centripetal: Array  # (S, n, 3) [m/s^2]


def cable_state_batch(geometry: BatchGeometry, y: Array) -> _Cables:
    """Cable vectors and rates of (S, 13) states, as ``Model.cable_state``."""
    rot = quat_to_matrix_batch(y[:, 3:7])
    E = np.einsum("sij,snj->sni", rot, geometry.platform_anchors)
    s = y[:, None, 0:3] + E - geometry.frame_anchors
    length = np.sqrt(np.einsum("sni,sni->sn", s, s))
    u = s / length[..., None]
    w = y[:, None, 10:13]
    sdot = y[:, None, 7:10] + cross(w, E)
    rate = np.einsum("sni,sni->sn", sdot, u)
    return _Cables(
        E=E,
        s=s,
        length=length,
        u=u,
        rate=rate,
        sdot_perp=sdot - rate[..., None] * u,
        centripetal=cross(w, cross(w, E)),
    )


def cable_terms_batch(cs: _Cables, rho: float, kappa: float) -> tuple[Array, Array]:
    """Effective masses ``rho L_i P_i`` (S, n, 3, 3) [kg] and biases h_i (S, n, 3) [N]."""
    uu = np.einsum("sni,snj->snij", cs.u, cs.u)
    m = rho * cs.length
    mp = m[..., None, None] * (np.eye(3) / 3.0 + (kappa - 1.0 / 3.0) * uu)
    perp2 = np.einsum("sni,sni->sn", cs.sdot_perp, cs.sdot_perp)
    axial = (1.0 - kappa) * rho * cs.rate**2 + (kappa - 0.5) * rho * perp2
    h = axial[..., None] * cs.u + (rho / 3.0) * cs.rate[..., None] * cs.sdot_perp
    return mp, h


def _skew_batch(v: Array) -> Array:
    out = np.zeros((*v.shape, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _inertia_world(rot: Array, inertia: Array) -> Array:
    return np.einsum("sij,jk,slk->sil", rot, inertia, rot)


def accelerations_batch(
    loop: BatchClosedLoop, y: Array, tensions: Array, wrench: Array | None = None
) -> Array:
    """(S, 6) ``[a_G [m/s^2]; alpha [rad/s^2]]`` in A of the plant (force geometry, cable
    density ``loop.cable_density``) under (S, n) tensions [N] and a (6,) disturbance wrench
    at G in A [N; N m], as ``Model.accelerations``."""
    cs = cable_state_batch(loop.force_geometry, y)
    mp, h = cable_terms_batch(cs, loop.cable_density, loop.kappa)
    sk = _skew_batch(cs.E)
    rot = quat_to_matrix_batch(y[:, 3:7])
    inertia = _inertia_world(rot, loop.inertia)
    mm = np.zeros((y.shape[0], 6, 6))
    mm[:, :3, :3] = loop.mass * np.eye(3) + mp.sum(axis=1)
    top_right = -np.einsum("snij,snjk->sik", mp, sk)
    mm[:, :3, 3:] = top_right
    mm[:, 3:, :3] = np.swapaxes(top_right, 1, 2)
    mm[:, 3:, 3:] = inertia - np.einsum("snij,snjk,snkl->sil", sk, mp, sk)
    w = y[:, 10:13]
    b = tensions[..., None] * cs.u + np.einsum("snij,snj->sni", mp, cs.centripetal) + h
    wd = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
    rhs = np.empty((y.shape[0], 6))
    rhs[:, :3] = wd[:3] + loop.mass * loop.gravity - b.sum(axis=1)
    rhs[:, 3:] = wd[3:] - cross(w, np.einsum("sij,sj->si", inertia, w)) - cross(cs.E, b).sum(axis=1)
    return np.linalg.solve(mm, rhs[..., None])[..., 0]


def derivative_batch(
    loop: BatchClosedLoop, y: Array, tensions: Array, wrench: Array | None = None
) -> Array:
    """(S, 13) explicit right-hand side ``dy/dt`` of the plant, as ``Model.derivative``."""
    dy = np.empty_like(y)
    dy[:, 0:3] = y[:, 7:10]
    dy[:, 3:7] = quat_derivative_batch(y[:, 3:7], y[:, 10:13])
    dy[:, 7:13] = accelerations_batch(loop, y, tensions, wrench)
    return dy


def rk4_step_batch(
    loop: BatchClosedLoop, y: Array, h: float, tensions: Array, wrench: Array
) -> Array:
    """One classical RK4 step of length h [s] of (S, 13) states under held inputs, quaternion
    renormalised (as ``cdrpm_ref.integrate.rk4_step`` followed by the RK4 loop's
    normalisation)."""
    k1 = derivative_batch(loop, y, tensions, wrench)
    k2 = derivative_batch(loop, y + 0.5 * h * k1, tensions, wrench)
    k3 = derivative_batch(loop, y + 0.5 * h * k2, tensions, wrench)
    k4 = derivative_batch(loop, y + h * k3, tensions, wrench)
    out = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    out[:, 3:7] /= np.linalg.norm(out[:, 3:7], axis=1, keepdims=True)
    return out


def inverse_dynamics_batch(
    loop: BatchClosedLoop, y: Array, accel: Array, geometry: BatchGeometry, rho: float
) -> Array:
    """(S, 6) wrench ``[F; M]`` at G in A [N; N m] the cables must apply for acceleration
    ``[a_G; alpha]`` (S, 6) at (S, 13) states, with no disturbance, for the robot of the given
    geometry and cable density: ``Model.inverse_dynamics`` (``platform_residual`` with zero
    tensions)."""
    cs = cable_state_batch(geometry, y)
    mp, h = cable_terms_batch(cs, rho, loop.kappa)
    sdd = accel[:, None, :3] + cross(accel[:, None, 3:], cs.E) + cs.centripetal
    forces = -np.einsum("snij,snj->sni", mp, sdd) - h  # on_platform with tau = 0
    rot = quat_to_matrix_batch(y[:, 3:7])
    inertia = _inertia_world(rot, loop.inertia)
    w = y[:, 10:13]
    res = np.empty((y.shape[0], 6))
    res[:, :3] = loop.mass * accel[:, :3] - loop.mass * loop.gravity - forces.sum(axis=1)
    res[:, 3:] = (
        np.einsum("sij,sj->si", inertia, accel[:, 3:])
        + cross(w, np.einsum("sij,sj->si", inertia, w))
        - cross(cs.E, forces).sum(axis=1)
    )
    return res


def jacobian_batch(cs: _Cables) -> Array:
    """(S, n, 6) Jacobians ``[u_i^T, (E_i x u_i)^T]`` (eq. 6) on ``[v; omega]`` in A."""
    return np.concatenate([cs.u, cross(cs.E, cs.u)], axis=-1)


def closed_form_batch(W: Array, wrench: Array, ref: Array) -> Array:
    """(S, n) ``ref + W^+ (w - W ref)``, Pott's closed form, for (S, 6, n) structure matrices,
    (S, 6) wrenches [N; N m] and (S, n) reference tensions [N], with the pseudo-inverse
    truncated at NumPy's numerical rank, as ``force_distribution._closed_form_raw``."""
    U, sv, Vt = np.linalg.svd(W, full_matrices=False)
    cutoff = sv[:, :1] * max(W.shape[1:]) * np.finfo(float).eps
    inv = np.where(sv > cutoff, 1.0 / np.where(sv > cutoff, sv, 1.0), 0.0)
    r = wrench - np.einsum("sij,sj->si", W, ref)
    coeff = np.einsum("sji,sj->si", U, r) * inv
    return ref + np.einsum("sji,sj->si", Vt, coeff)


def control_reference_batch(
    loop: BatchClosedLoop, desired_state: Array, desired_accel: Array
) -> tuple[Array, Array, Array, Array]:
    """The controller's side of one control update, for every sample.

    Args:
        loop: the loops.
        desired_state: (13,) desired state, frame A.
        desired_accel: (6,) desired ``[a_G; alpha]`` in A [m/s^2; rad/s^2].

    Returns:
        ``(L_d (S, n) [m], dL_d/dt (S, n) [m/s], tau_ff (S, n) [N], infeasible (S,) bool)``;
        tau_ff is within the limits.
    """
    S, n = loop.n_samples, loop.n_cables
    yd = np.broadcast_to(desired_state, (S, STATE_SIZE))
    cs = cable_state_batch(loop.control_geometry, yd)
    jac = jacobian_batch(cs)
    rates = np.einsum("snj,sj->sn", jac, yd[:, 7:13])
    if loop.feedforward == "none":
        return cs.length, rates, np.full((S, n), loop.pretension), np.zeros(S, dtype=bool)
    ad = np.broadcast_to(desired_accel, (S, 6))
    wrench = inverse_dynamics_batch(
        loop, yd, ad, loop.control_geometry, loop.controller_cable_density
    )
    W = -np.swapaxes(jac, 1, 2)
    raw = closed_form_batch(W, wrench, np.full((S, n), loop.pretension))
    tau_ff = np.clip(raw, loop.tension_min, loop.tension_max)
    miss = np.einsum("sij,sj->si", W, tau_ff) - wrench
    infeasible = np.max(np.abs(miss), axis=1) > DEFAULT_TOL
    return cs.length, rates, tau_ff, infeasible


def measure_batch(geometry: BatchGeometry, y: Array) -> tuple[Array, Array]:
    """(S, n) cable lengths [m] and rates ``J [v; omega]`` [m/s] of (S, 13) states."""
    cs = cable_state_batch(geometry, y)
    return cs.length, np.einsum("snj,sj->sn", jacobian_batch(cs), y[:, 7:13])


# ================================================================================ loop
def _check_inputs(
    loop: BatchClosedLoop,
    desired_states: Array,
    desired_accels: Array,
    y0: Array,
    wrench: Array,
    sample_every: int,
) -> tuple[Array, Array, Array, Array]:
    S = loop.n_samples
    ys = np.ascontiguousarray(desired_states, dtype=float)
    ad = np.ascontiguousarray(desired_accels, dtype=float)
    if ys.ndim != 2 or ys.shape[1] != STATE_SIZE or ys.shape[0] < 1:
        raise CdrpmError(f"desired_states: shape {ys.shape}, expected (K + 1, {STATE_SIZE})")
    if ad.shape != (ys.shape[0], 6):
        raise CdrpmError(f"desired_accels: shape {ad.shape}, expected ({ys.shape[0]}, 6)")
    y = np.array(np.broadcast_to(np.asarray(y0, dtype=float), (S, STATE_SIZE)))
    norm = np.linalg.norm(y[:, 3:7], axis=1, keepdims=True)
    if np.any(norm < 1e-12):
        raise CdrpmError("y0: a quaternion is zero")
    y[:, 3:7] /= norm
    wr = np.asarray(wrench, dtype=float)
    if wr.shape != (6,):
        raise CdrpmError(f"wrench: shape {wr.shape}, expected (6,)")
    if int(sample_every) != sample_every or sample_every < 1:
        raise CdrpmError(f"sample_every: {sample_every}, expected an integer >= 1")
    for name, arr in (("desired_states", ys), ("desired_accels", ad), ("y0", y), ("wrench", wr)):
        if not np.all(np.isfinite(arr)):
            raise CdrpmError(f"{name}: contains a non-finite number")
    return ys, ad, y, wr


def run_batch(
    loop: BatchClosedLoop,
    desired_states: Array,
    desired_accels: Array,
    y0: Array,
    wrench: Array,
    sample_every: int,
    backend: str = "numpy",
) -> BatchResult:
    """Run S closed loops over the control instants ``t_k = k * control_period``, k = 0..K.

    Args:
        loop: the loops (plant, controller and gains).
        desired_states: (K + 1, 13) desired state at each control instant, frame A.
        desired_accels: (K + 1, 6) desired ``[a_G; alpha]`` in A [m/s^2; rad/s^2].
        y0: (13,) or (S, 13) initial plant states at t = 0; quaternions normalised here.
        wrench: (6,) constant disturbance ``[F [N]; torque [N m]]`` at G in A on the plant.
        sample_every: keep the instants with ``k % sample_every == 0``.
        backend: ``"numpy"`` (this module) or ``"numba"`` (:mod:`cdrpm_ref.batch_numba`).

    Returns:
        The samples, ``N = K // sample_every + 1`` per loop, and the counters.

    Raises:
        CdrpmError: bad shapes, a non-finite input, or an unknown backend.
    """
    if backend not in BACKENDS:
        raise CdrpmError(f"backend: {backend!r}, expected one of {BACKENDS}")
    ys, ad, y, wr = _check_inputs(loop, desired_states, desired_accels, y0, wrench, sample_every)
    if backend == "numba":
        from .batch_numba import run_batch_numba

        return run_batch_numba(loop, ys, ad, y, wr, int(sample_every))
    S, n = loop.n_samples, loop.n_cables
    K = ys.shape[0] - 1
    N = K // sample_every + 1
    states = np.empty((S, N, STATE_SIZE))
    tensions = np.empty((S, N, n))
    clips = np.zeros(S, dtype=np.int64)
    infeasible = np.zeros(S, dtype=np.int64)
    h = loop.control_period / loop.substeps
    for k in range(K + 1):
        length_d, rate_d, tau_ff, infeas = control_reference_batch(loop, ys[k], ad[k])
        length, rate = measure_batch(loop.measure_geometry, y)
        raw = tau_ff + loop.kp * (length - length_d) + loop.kd * (rate - rate_d)
        tau = np.clip(raw, loop.tension_min, loop.tension_max)
        clips += np.count_nonzero(tau != raw, axis=1)
        infeasible += infeas
        if k % sample_every == 0:
            states[:, k // sample_every] = y
            tensions[:, k // sample_every] = tau
        if k == K:
            break
        for _ in range(loop.substeps):
            y = rk4_step_batch(loop, y, h, tau, wr)
    return BatchResult(states, tensions, clips, infeasible)
