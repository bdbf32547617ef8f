"""Elastic cables about a static equilibrium: stiffness, the pose winch lengths hold, and modes.

Pose perturbations are ``[dg; dtheta]`` as in :mod:`cdrpm_ref.rigid.stiffness`: a displacement of G
in A [m] and a small rotation about axes of A [rad] (``R -> exp(skew(dtheta)) R``). Twists are
``[v_G; omega]`` in A. With winches held still (or servoed to fixed lengths), a taut cable's
tension depends on the pose through ``dtau_i/dL_i = EA_i / l_i``, so the stiffness is

    K = J^T diag(EA_i / l_i) J  (taut cables)  +  K_geometric(tau),

the first part from the cables stretching, the second from their tensions turning with the
pose (:func:`cdrpm_ref.rigid.stiffness.geometric_stiffness`). Damping adds ``C = J^T diag(c_i) J``
on the twist. The undamped modes solve ``K phi = omega^2 M phi`` with M the mass matrix of
:meth:`cdrpm_ref.Model.mass_matrix` (the cables' inertia included when rho > 0).
Derivation: ``docs/elastic_cables.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from cdrpm_ref.elasticity.law import ElasticCables, cable_law
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.dynamics import Model, make_state
from cdrpm_ref.rigid.kinematics import jacobian_from_geometry
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rigid.stiffness import geometric_stiffness
from cdrpm_ref.rotation import Array, matrix_to_quat, quat_to_matrix, quat_to_rotvec, rotvec_to_quat


@dataclass(frozen=True)
class ElasticState:
    """The cables at one pose at rest under fixed winch lengths.

    Attributes:
        tensions: (n,) tau_i [N].
        taut: (n,) True where the cable is taut and its tension is not clipped (it stiffens).
        wrench: (6,) wrench of the tensions at G in A [N; N m].
        stiffness: (6, 6) K [N/m, N, N m/rad], elastic plus geometric.
        damping: (6, 6) C = J^T diag(c) J over the taut cables [N s/m, N s, N m s/rad].
    """

    tensions: Array
    taut: Array
    wrench: Array
    stiffness: Array
    damping: Array


def elastic_state(
    robot: Robot, cables: ElasticCables, position: Array, rotation: Array, unstretched: Array
) -> ElasticState:
    """Tensions, wrench, stiffness and damping at a pose at rest.

    Args:
        robot: geometry and ``tension_max`` [N].
        cables: EA [N] and c [N s/m].
        position: (3,) position of G in A [m].
        rotation: (3, 3) rotation B -> A.
        unstretched: (n,) winch lengths l_i [m], held still.
    """
    n = robot.n_cables
    ea, c = cables.per_cable(n)
    l0 = np.asarray(unstretched, dtype=float)
    if l0.shape != (n,):
        raise CdrpmError(f"unstretched_lengths: {l0.size} values, expected {n} (one per cable)")
    geo = robot.geometry(np.asarray(position, dtype=float), np.asarray(rotation, dtype=float))
    law = cable_law(geo.length, np.zeros(n), l0, np.zeros(n), ea, c, robot.tension_max)
    taut = ~law.slack & ~law.clipped
    jac = jacobian_from_geometry(geo)
    jt = jac[taut]
    k_elastic = jt.T @ ((ea / l0)[taut][:, None] * jt)
    k_geometric = geometric_stiffness(robot, position, rotation, law.tensions)
    damping = jt.T @ (c[taut][:, None] * jt)
    return ElasticState(
        tensions=law.tensions,
        taut=taut,
        wrench=-jac.T @ law.tensions,
        stiffness=k_elastic + k_geometric,
        damping=damping,
    )


@dataclass(frozen=True)
class Equilibrium:
    """A static pose held by fixed winch lengths under gravity.

    Attributes:
        position: (3,) G in A [m].
        rotvec: (3,) rotation vector of B in A [rad].
        quat: (4,) the same rotation, ``[w, x, y, z]``.
        tensions: (n,) tau_i there [N].
        residual: largest |net wrench| component there [N or N m].
        iterations: Newton iterations used.
    """

    position: Array
    rotvec: Array
    quat: Array
    tensions: Array
    residual: float
    iterations: int

    @property
    def rotation(self) -> Array:
        """(3, 3) rotation matrix B -> A."""
        return quat_to_matrix(self.quat)

    def state(self) -> Array:
        """(13,) the pose at rest as a state vector."""
        return make_state(self.position, self.quat, np.zeros(3), np.zeros(3))


def equilibrium(
    model: Model,
    cables: ElasticCables,
    unstretched: Array,
    guess_position: Array | None = None,
    guess_rotvec: Array | None = None,
    tol: float = 1e-12,
    max_iterations: int = 50,
) -> Equilibrium:
    """The pose [position; rotation vector] where the cables' wrench balances gravity.

    Newton on the six pose coordinates with the analytic stiffness (the Jacobian of minus the
    net wrench), rotations applied on the left in A, from the centre pose by default.

    Args:
        model: robot and gravity [m/s^2] (the cables' weight is neglected, as in the model).
        cables: EA [N], c [N s/m] (damping plays no part at rest).
        unstretched: (n,) winch lengths l_i [m].
        guess_position: (3,) start for G in A [m].
        guess_rotvec: (3,) start for the rotation [rad].
        tol: convergence bound on the net wrench [N, N m], relative to the platform's weight.
        max_iterations: Newton iterations allowed.

    Raises:
        CdrpmError: no convergence (e.g. the lengths leave too few cables taut).
    """
    robot = model.robot
    position = np.zeros(3) if guess_position is None else np.array(guess_position, dtype=float)
    rv = np.zeros(3) if guess_rotvec is None else np.asarray(guess_rotvec, dtype=float)
    rotation = quat_to_matrix(rotvec_to_quat(rv))
    weight = np.concatenate([robot.mass * model.gravity, np.zeros(3)])
    scale = max(1.0, float(np.linalg.norm(weight)))

    def net_wrench(p: Array, rot: Array) -> tuple[ElasticState, Array]:
        state = elastic_state(robot, cables, p, rot, unstretched)
        return state, state.wrench + weight

    state, net = net_wrench(position, rotation)
    for iteration in range(max_iterations + 1):
        residual = float(np.abs(net).max())
        if residual <= tol * scale:
            quat = matrix_to_quat(rotation)
            return Equilibrium(
                position, quat_to_rotvec(quat), quat, state.tensions, residual, iteration
            )
        try:
            step = np.linalg.solve(state.stiffness, net)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(step)):
            break
        # backtracking: halve the Newton step until the net wrench shrinks (far from the
        # equilibrium the taut set changes and a full step can overshoot)
        for _ in range(40):
            p_new = position + step[:3]
            r_new = quat_to_matrix(rotvec_to_quat(step[3:])) @ rotation
            state_new, net_new = net_wrench(p_new, r_new)
            if np.linalg.norm(net_new) < np.linalg.norm(net):
                break
            step = 0.5 * step
        else:
            break
        position, rotation, state, net = p_new, r_new, state_new, net_new
    raise CdrpmError(
        "unstretched_lengths: no static equilibrium found from the guess "
        f"(net wrench {float(np.abs(net).max()):.3g} after {max_iterations} iterations)"
    )


@dataclass(frozen=True)
class ElasticModes:
    """Small oscillations about an equilibrium held by fixed winch lengths.

    Attributes:
        equilibrium: the pose and its tensions.
        stiffness: (6, 6) K there, symmetrised [N/m, N, N m/rad].
        damping: (6, 6) C there [N s/m, N s, N m s/rad].
        mass: (6, 6) M there [kg, kg m, kg m^2].
        eigenvalues: (6,) omega^2 of ``K phi = omega^2 M phi``, ascending [s^-2]; a negative
            one is an unstable direction.
        mode_shapes: (6, 6) columns phi_k ``[dg [m]; dtheta [rad]]`` with ``phi^T M phi = I``.
        asymmetry: largest |K - K^T| / largest |K| before symmetrising (zero at an exact
            equilibrium, where the net moment vanishes).
    """

    equilibrium: Equilibrium
    stiffness: Array
    damping: Array
    mass: Array
    eigenvalues: Array
    mode_shapes: Array
    asymmetry: float

    @property
    def stable(self) -> bool:
        """True when every eigenvalue is positive."""
        return bool(np.all(self.eigenvalues > 0))

    @property
    def angular_frequencies(self) -> Array:
        """(6,) omega_k [rad/s], NaN for an unstable direction."""
        with np.errstate(invalid="ignore"):
            return np.where(self.eigenvalues > 0, np.sqrt(self.eigenvalues), np.nan)

    @property
    def frequencies_hz(self) -> Array:
        """(6,) natural frequencies f_k = omega_k / (2 pi) [Hz], ascending."""
        return self.angular_frequencies / (2.0 * np.pi)

    def state_matrix(self) -> Array:
        """(12, 12) linearised first-order system on ``[dpose; twist]``:
        ``[[0, I], [-M^-1 K, -M^-1 C]]`` [SI]."""
        a = np.zeros((12, 12))
        a[:6, 6:] = np.eye(6)
        a[6:, :6] = -np.linalg.solve(self.mass, self.stiffness)
        a[6:, 6:] = -np.linalg.solve(self.mass, self.damping)
        return a

    def modal_coordinates(self, deviation: Array) -> Array:
        """(..., 6) eta = phi^T M x of pose deviations x (..., 6) ``[dg [m]; dtheta [rad]]``."""
        return np.asarray(np.asarray(deviation) @ (self.mass @ self.mode_shapes))


def modal_analysis(
    model: Model,
    cables: ElasticCables,
    unstretched: Array,
    guess_position: Array | None = None,
    guess_rotvec: Array | None = None,
) -> ElasticModes:
    """Equilibrium, stiffness and undamped modes for fixed winch lengths ``unstretched`` (n,)
    [m]; see :func:`equilibrium` for the other arguments."""
    eq = equilibrium(model, cables, unstretched, guess_position, guess_rotvec)
    state = elastic_state(model.robot, cables, eq.position, eq.rotation, unstretched)
    k = state.stiffness
    asym = float(np.abs(k - k.T).max() / np.abs(k).max())
    k = 0.5 * (k + k.T)
    mass = model.mass_matrix(eq.state())
    mass = 0.5 * (mass + mass.T)
    vals, vecs = scipy.linalg.eigh(k, mass)
    return ElasticModes(eq, k, state.damping, mass, vals, vecs, asym)


def pose_deviation(y: Array, reference: Equilibrium) -> Array:
    """(N, 6) ``[g - g_eq [m]; rotation vector of R R_eq^T [rad]]`` of states y (N, 13)."""
    from cdrpm_ref.rotation import quat_multiply

    y = np.atleast_2d(y)
    conj = np.concatenate([[reference.quat[0]], -reference.quat[1:]])
    rot = np.array([quat_to_rotvec(quat_multiply(q, conj)) for q in y[:, 3:7]])
    return np.hstack([y[:, 0:3] - reference.position, rot])


def main(argv: list[str] | None = None) -> int:
    """Command line: the preset's equilibrium and frequencies on elastic cables whose winches
    carry a uniform pretension at the centre."""
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m cdrpm_ref.elasticity.modal",
        description="Equilibrium and natural frequencies of the KNTU preset on elastic cables.",
    )
    parser.add_argument("--pairing", default="crossed", help="crossed (the preset) or plain")
    parser.add_argument("--stiffness", type=float, default=1e5, help="EA [N]")
    parser.add_argument("--pretension", type=float, default=100.0, help="tension at centre [N]")
    parser.add_argument("--rho", type=float, default=0.0, help="cable density [kg/m]")
    args = parser.parse_args(argv)
    from cdrpm_ref.elasticity.law import unstretched_lengths

    robot = Robot.kntu_cdrpm(pairing=args.pairing, cable_density=args.rho)
    lengths = robot.cable_lengths(np.zeros(3), np.eye(3))
    l0 = unstretched_lengths(lengths, args.pretension, args.stiffness)
    modes = modal_analysis(Model(robot), ElasticCables(args.stiffness), l0)
    eq = modes.equilibrium
    print(f"L_i at the centre [m]: {np.array2string(lengths, precision=8)}")
    print(f"equilibrium position [m]: {np.array2string(eq.position, precision=9)}")
    print(f"equilibrium rotation vector [rad]: {np.array2string(eq.rotvec, precision=3)}")
    print(f"tensions [N]: {np.array2string(eq.tensions, precision=6)}")
    print(f"frequencies [Hz]: {np.array2string(modes.frequencies_hz, precision=7)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
