"""Newton-Euler dynamics of the platform with slender-bar cables of varying mass.

State vector ``y`` (13,), every entry in the fixed frame A:
``[g (3) position of G [m], q (4) quaternion B->A scalar first, v (3) velocity of G [m/s],
omega (3) angular velocity [rad/s]]``. Its derivative ``yp`` holds ``[v, dq/dt, a_G, alpha]``.

Cable model (derivation in ``docs/cable_dynamics.md``). Cable i is a straight bar from the
fixed pivot A_i to the platform point B_i, of mass rho L_i, with ``s_i = B_i - A_i`` and
``u_i = s_i / L_i``. A point at fraction lambda of its length moves with

* ``"stretching"`` (the paper's eq. 8, the default): ``lambda ds/dt``, a uniformly stretching
  bar; mass enters at A_i with zero velocity;
* ``"inextensible"``: ``dL/dt u + lambda L omega_i x u``, a cable paid out at A_i that
  moves axially at dL/dt everywhere; mass enters at A_i with velocity ``dL/dt u``.

Its momentum balance (eq. 9, with the momentum that enters at A_i) and its angular momentum
balance about A_i give the force of cable i on the platform,

    F_Bi = -tau_i u_i - rho L_i P_i d2s_i/dt2 - h_i,
    P_i = kappa u u^T + (1/3) (I - u u^T),    kappa = 1/2 (stretching) or 1 (inextensible),
    h_i = [(1 - kappa) rho Ldot^2 + (kappa - 1/2) rho |sdot_perp|^2] u + (rho/3) Ldot sdot_perp,

with ``d2s/dt2 = a_G + alpha x E + omega x (omega x E)``. When the robot's ``cable_weight`` is
set, each cable's weight rho L_i g also acts on it, and F_Bi gains

    W_i = (rho L_i / 2) (g + (g . u_i) u_i),

the whole axial component of the weight (the drive imposes the tension at A_i) and half its
transverse one (moments about the pivot A_i): minus the gradient over B_i of the potential
energy ``-(rho / 2) L_i g . s_i`` of the cable and of the mass it paid out at A_i's height.
The platform obeys

    M a_G = F_D + M g + sum F_Bi,
    I_A alpha + omega x I_A omega = tau_D + sum E_i x F_Bi,

with I_A = R I_B R^T. These are linear in ``(a_G, alpha)``: :meth:`Model.mass_matrix` assembles
them explicitly, while :meth:`Model.residual` evaluates them implicitly as eq. (13).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array, cross, quat_derivative, quat_to_matrix, skew

CableModel = Literal["stretching", "inextensible"]
KAPPA: dict[str, float] = {"stretching": 0.5, "inextensible": 1.0}
STATE_SIZE = 13


@dataclass(frozen=True)
class CableState:
    """Cable kinematics at one platform state, all in frame A.

    Attributes:
        E: (n, 3) platform anchors relative to G [m].
        s: (n, 3) cable vectors A_i -> B_i [m].
        length: (n,) L_i [m].
        u: (n, 3) unit vectors A_i -> B_i.
        sdot: (n, 3) velocities of B_i [m/s].
        rate: (n,) dL_i/dt [m/s].
        sdot_perp: (n, 3) part of sdot normal to u_i [m/s].
        centripetal: (n, 3) omega x (omega x E_i) [m/s^2].
    """

    E: Array
    s: Array
    length: Array
    u: Array
    sdot: Array
    rate: Array
    sdot_perp: Array
    centripetal: Array


@dataclass(frozen=True)
class CableForces:
    """Forces of the cables at one state and acceleration, all in frame A.

    Attributes:
        on_platform: (n, 3) F_Bi, force of cable i on the platform [N].
        inertial: (n, 3) the part of F_Bi due to the cable's inertia [N].
        axial_inertial: (n,) ``inertial . u_i`` [N] (negative: it adds to the tension).
        radial_inertial: (n,) norm of the part of ``inertial`` normal to the cable [N], the
            quantity of the paper's Fig. 6.
        pivot_reaction: (n, 3) transverse force of the pivot A_i on cable i [N].
    """

    on_platform: Array
    inertial: Array
    axial_inertial: Array
    radial_inertial: Array
    pivot_reaction: Array


def split_state(y: Array) -> tuple[Array, Array, Array, Array]:
    """``(g [m], q wxyz, v [m/s], omega [rad/s])`` views of a state vector."""
    return y[0:3], y[3:7], y[7:10], y[10:13]


def make_state(position: Array, quat: Array, velocity: Array, omega: Array) -> Array:
    """Stack a state vector; see the module docstring for the layout."""
    q = np.asarray(quat, dtype=float)
    return np.concatenate([position, q / np.linalg.norm(q), velocity, omega]).astype(float)


@dataclass(frozen=True)
class Model:
    """The reference model: a robot, gravity and a cable model.

    Args:
        robot: geometry, inertia, cable density and tension limits.
        gravity: (3,) gravitational acceleration in A [m/s^2].
        cable_model: ``"stretching"`` (eq. 8, default) or ``"inextensible"``.
    """

    robot: Robot
    gravity: Array = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    cable_model: CableModel = "stretching"

    def __post_init__(self) -> None:
        g = np.asarray(self.gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise CdrpmError(f"gravity: expected 3 finite numbers, got {self.gravity!r}")
        object.__setattr__(self, "gravity", g)
        if self.cable_model not in KAPPA:
            raise CdrpmError(f"cable_model: {self.cable_model!r}, expected one of {list(KAPPA)}")
        if self.robot.pulleys is not None and self.robot.cable_density > 0.0:
            raise CdrpmError(
                f"cable_density: {self.robot.cable_density:g} kg/m on cables over pulleys, whose "
                "mass this model does not take (the bar pivots at a fixed frame anchor); "
                "cables over pulleys are massless here (cable_density = 0)"
            )

    @property
    def kappa(self) -> float:
        """Axial effective-mass factor: 1/2 (stretching) or 1 (inextensible)."""
        return KAPPA[self.cable_model]

    # ------------------------------------------------------------- kinematics
    def cable_state(self, y: Array) -> CableState:
        """Cable vectors and rates at a state."""
        g, q, v, w = split_state(y)
        rot = quat_to_matrix(q)
        geo = self.robot.geometry(g, rot)
        sdot = v + cross(w, geo.E)
        rate = np.einsum("ij,ij->i", sdot, geo.u)
        return CableState(
            E=geo.E,
            s=geo.s,
            length=geo.length,
            u=geo.u,
            sdot=sdot,
            rate=rate,
            sdot_perp=sdot - rate[:, None] * geo.u,
            centripetal=cross(w, cross(w, geo.E)),
        )

    def inertia_world(self, y: Array) -> Array:
        """Platform inertia about G in A [kg m^2]."""
        rot = quat_to_matrix(y[3:7])
        inertia: Array = rot @ self.robot.inertia @ rot.T
        return inertia

    # --------------------------------------------------------- cable inertia
    def _cable_terms(self, cs: CableState) -> tuple[Array, Array]:
        """Effective masses ``rho L_i P_i`` (n, 3, 3) [kg] and biases h_i (n, 3) [N].

        Implements eq. (7), corrected: the bar's moment of inertia about A_i is
        ``rho L^3 / 3`` (printed ``rho L / 3``), so its effective mass across the cable at B_i
        is ``I_A / L^2 = rho L / 3``; see docs/cable_dynamics.md.
        """
        rho, k = self.robot.cable_density, self.kappa
        uu = np.einsum("ij,ik->ijk", cs.u, cs.u)
        m = rho * cs.length
        mp = m[:, None, None] * (np.eye(3) / 3.0 + (k - 1.0 / 3.0) * uu)
        perp2 = np.einsum("ij,ij->i", cs.sdot_perp, cs.sdot_perp)
        axial = (1.0 - k) * rho * cs.rate**2 + (k - 0.5) * rho * perp2
        h = axial[:, None] * cs.u + (rho / 3.0) * cs.rate[:, None] * cs.sdot_perp
        return mp, h

    def _cable_weight(self, cs: CableState) -> Array:
        """(n, 3) W_i, the weight's part of F_Bi in A [N]; zeros without ``cable_weight``."""
        if not self.robot.cable_weight:
            return np.zeros_like(cs.u)
        m = self.robot.cable_density * cs.length
        gu = cs.u @ self.gravity
        weight: Array = 0.5 * m[:, None] * (self.gravity[None, :] + gu[:, None] * cs.u)
        return weight

    # -------------------------------------------------------- explicit form
    def mass_matrix(self, y: Array) -> Array:
        """(6, 6) symmetric mass matrix of ``[a_G; alpha]`` with the cables' inertia [kg, kg m,
        kg m^2]."""
        cs = self.cable_state(y)
        mp, _ = self._cable_terms(cs)
        return self._mass_matrix(y, cs, mp)

    def _mass_matrix(self, y: Array, cs: CableState, mp: Array) -> Array:
        sk = skew(cs.E)
        mm = np.zeros((6, 6))
        mm[:3, :3] = self.robot.mass * np.eye(3) + mp.sum(axis=0)
        top_right = -np.einsum("nij,njk->ik", mp, sk)
        mm[:3, 3:] = top_right
        mm[3:, :3] = top_right.T
        mm[3:, 3:] = self.inertia_world(y) - np.einsum("nij,njk,nkl->il", sk, mp, sk)
        return mm

    def accelerations(self, y: Array, tensions: Array, wrench: Array | None = None) -> Array:
        """``[a_G (3) [m/s^2]; alpha (3) [rad/s^2]]`` in A under tensions [N] and a disturbance
        wrench ``[F_D; tau_D]`` at G in A [N; N m]."""
        cs = self.cable_state(y)
        mp, h = self._cable_terms(cs)
        mm = self._mass_matrix(y, cs, mp)
        w = y[10:13]
        inertia = self.inertia_world(y)
        b = np.asarray(tensions)[:, None] * cs.u + np.einsum("nij,nj->ni", mp, cs.centripetal) + h
        b -= self._cable_weight(cs)
        wd = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
        rhs = np.empty(6)
        rhs[:3] = wd[:3] + self.robot.mass * self.gravity - b.sum(axis=0)
        rhs[3:] = wd[3:] - cross(w, inertia @ w) - cross(cs.E, b).sum(axis=0)
        return np.linalg.solve(mm, rhs)

    def derivative(self, y: Array, tensions: Array, wrench: Array | None = None) -> Array:
        """Explicit right-hand side ``dy/dt`` (13,)."""
        dy = np.empty(STATE_SIZE)
        dy[0:3] = y[7:10]
        dy[3:7] = quat_derivative(y[3:7], y[10:13])
        dy[7:13] = self.accelerations(y, tensions, wrench)
        return dy

    # -------------------------------------------------------- implicit form
    def cable_forces(
        self, y: Array, accel: Array, tensions: Array, cs: CableState | None = None
    ) -> CableForces:
        """Forces of the cables at a state and platform acceleration ``[a_G; alpha]`` in A
        (``cs``: the state's :meth:`cable_state`, when the caller has it).

        Implements eq. (9): the cable's momentum balance, with the momentum that enters at
        A_i, and its angular momentum balance about A_i.
        Implements eq. (10), corrected:
        ``F_Bi = -tau_i u_i - rho L_i P_i d2s_i/dt2 - h_i``, every term a force, the axial
        one along ``u_i`` (printed with a scalar term, a ``rho L^2 / 2`` prefactor and a
        bracket of mixed units); see docs/cable_dynamics.md.
        """
        cs = self.cable_state(y) if cs is None else cs
        mp, h = self._cable_terms(cs)
        sdd = accel[:3] + cross(accel[3:], cs.E) + cs.centripetal
        inertial = -np.einsum("nij,nj->ni", mp, sdd) - h
        tau_u = np.asarray(tensions)[:, None] * cs.u
        weight = self._cable_weight(cs)
        on_platform = -tau_u + inertial + weight
        axial = np.einsum("ij,ij->i", inertial, cs.u)
        radial = np.linalg.norm(inertial - axial[:, None] * cs.u, axis=1)
        # pivot reaction from the cable's momentum balance:
        # dp/dt = -F_B - tau u + R + flux (+ rho L g with cable_weight)
        rho, k = self.robot.cable_density, self.kappa
        m = rho * cs.length
        udot = cs.sdot_perp / cs.length[:, None]
        q_sdot = 0.5 * cs.sdot + (k - 0.5) * cs.rate[:, None] * cs.u
        q_sdd = 0.5 * sdd + (k - 0.5) * np.einsum("ij,ij->i", cs.u, sdd)[:, None] * cs.u
        dq_sdot = (k - 0.5) * (
            udot * cs.rate[:, None] + cs.u * np.einsum("ij,ij->i", udot, cs.sdot)[:, None]
        )
        dp = rho * cs.rate[:, None] * q_sdot + m[:, None] * (dq_sdot + q_sdd)
        flux = (2 * k - 1) * rho * (cs.rate**2)[:, None] * cs.u
        pivot = dp + on_platform + tau_u - flux
        if self.robot.cable_weight:
            pivot -= m[:, None] * self.gravity[None, :]
        return CableForces(on_platform, inertial, axial, radial, pivot)

    def residual(self, y: Array, yp: Array, tensions: Array, wrench: Array | None = None) -> Array:
        """Implicit form (13), ``F(y, y', w_D, tau)`` (13,): zero along a solution.

        Implements eq. (13): the kinematic rows and eqs. (11)-(12) with the cable forces at
        the accelerations in ``y'``; integrated by IDA (``cdrpm_ref.rigid.integrate``).
        """
        res = np.empty(STATE_SIZE)
        res[0:3] = yp[0:3] - y[7:10]
        res[3:7] = yp[3:7] - quat_derivative(y[3:7], y[10:13])
        res[7:13] = self.platform_residual(y, yp[7:13], tensions, wrench)
        return res

    def platform_residual(
        self, y: Array, accel: Array, tensions: Array, wrench: Array | None = None
    ) -> Array:
        """Newton-Euler residual (11)-(12), ``[M a - sum F; I alpha + w x I w - sum M]``
        [N; N m], with the cable forces evaluated at the given acceleration.

        Implements eq. (11), as printed: ``M a_G = F_D + M g + sum F_Bi``.
        Implements eq. (12), corrected: ``I_A alpha + omega x I_A omega = tau_D + sum E_i x
        F_Bi`` (printed with ``- sum E_i x F_Bi`` and without the gyroscopic term); see
        docs/cable_dynamics.md.
        """
        forces = self.cable_forces(y, accel, tensions).on_platform
        cs_e = self.robot.platform_anchors @ quat_to_matrix(y[3:7]).T
        w = y[10:13]
        inertia = self.inertia_world(y)
        wd = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
        res = np.empty(6)
        res[:3] = (
            self.robot.mass * accel[:3]
            - wd[:3]
            - self.robot.mass * self.gravity
            - forces.sum(axis=0)
        )
        res[3:] = (
            inertia @ accel[3:] + cross(w, inertia @ w) - wd[3:] - cross(cs_e, forces).sum(axis=0)
        )
        return res

    # ------------------------------------------------------ inverse dynamics
    def inverse_dynamics(self, y: Array, accel: Array, wrench: Array | None = None) -> Array:
        """Wrench ``[F; M]`` at G in A [N; N m] the cable tensions must apply so that the
        platform, at state ``y``, has acceleration ``[a_G; alpha]`` under the disturbance
        wrench, the cables' inertia included. Tensions then solve ``W tau = wrench`` with
        ``W = robot.structure_matrix``."""
        zero = np.zeros(self.robot.n_cables)
        return self.platform_residual(y, accel, zero, wrench)

    # ---------------------------------------------------- energy and momenta
    def energy(self, y: Array, tensions: Array) -> float:
        """Platform energy under constant tensions [J]: kinetic + gravity + sum tau_i L_i,
        plus the cables' potential energy ``-(rho / 2) sum L_i g . s_i`` with
        ``cable_weight`` (:meth:`cable_potential`).

        Conserved when rho = 0 and the tensions are constant.
        """
        g, _, v, w = split_state(y)
        kinetic = 0.5 * self.robot.mass * v @ v + 0.5 * w @ self.inertia_world(y) @ w
        lengths = self.cable_state(y).length
        potential = self.cable_potential(y) if self.robot.cable_weight else 0.0
        return float(
            kinetic - self.robot.mass * self.gravity @ g + np.dot(tensions, lengths) + potential
        )

    def cable_potential(self, y: Array) -> float:
        """Potential energy [J] of the cables' weight, counting the mass each winch paid out
        at its pivot A_i's height: ``-rho L_i g . (A_i + s_i / 2) + rho L_i g . A_i`` summed,
        ``-(rho / 2) sum L_i g . s_i`` (whether or not ``cable_weight`` is set)."""
        cs = self.cable_state(y)
        return float(-0.5 * self.robot.cable_density * np.sum(cs.length * (cs.s @ self.gravity)))

    def cable_momenta(self, y: Array) -> tuple[Array, Array]:
        """Each cable's linear momentum [kg m/s] and angular momentum about A_i [kg m^2/s],
        (n, 3) each, in A, from the velocity field of the cable model.

        Implements eq. (8), as printed for the stretching bar: ``p = rho L v_c`` with
        ``v_c = (dL/dt u + L omega_i x u) / 2 = ds/dt / 2`` (kappa = 1/2).
        """
        cs = self.cable_state(y)
        m = self.robot.cable_density * cs.length
        k = self.kappa
        p = m[:, None] * (0.5 * cs.sdot + (k - 0.5) * cs.rate[:, None] * cs.u)
        angular = (m / 3.0)[:, None] * cross(cs.s, cs.sdot)
        return p, angular
