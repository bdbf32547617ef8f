"""The Pinocchio engine: the platform built from the generated MJCF, cables as an external
force, forward dynamics by ABA (inverse dynamics by RNEA, mass matrix by CRBA)."""

from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from typing import ClassVar

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

import bench.engines.conventions as cv
import bench.engines.pinocchio_stages as st
import bench.robots.mjcf as mjcf
from cdrpm_ref import CdrpmError, IntegrationError, Robot
from cdrpm_ref.elasticity.law import ElasticCables, LawResult
from cdrpm_ref.kernels.data import kernel_array
from cdrpm_ref.rigid.pulley import Wrap, wrap
from cdrpm_ref.rotation import Array, quat_to_matrix

from .base import Choice, Engine, Positive, Setting, dop853_counted


def _world_sites(xml: str) -> dict[str, Array]:
    """Positions [m] of the sites placed directly in ``<worldbody>``, by name.

    Pinocchio's MJCF parser keeps the sites of moving bodies as frames but drops those of the
    world body, so the frame anchors are read from the same MJCF text here.
    """
    root = ET.fromstring(xml)
    out: dict[str, Array] = {}
    for site in root.findall("./worldbody/site"):
        out[site.attrib["name"]] = np.array([float(x) for x in site.attrib["pos"].split()])
    return out


def build_model(xml: str) -> pin.Model:
    """A Pinocchio model from MJCF text (``pin.buildModelFromMJCF`` reads only files).

    The world sites are added as frames on the universe joint, so that every anchor of the
    robot lives in the Pinocchio model.
    """
    handle, path = tempfile.mkstemp(suffix=".xml", prefix="cdrpm_")
    try:
        with os.fdopen(handle, "w") as f:
            f.write(xml)
        model = pin.buildModelFromMJCF(path)
    finally:
        os.unlink(path)
    for name, pos in _world_sites(xml).items():
        model.addFrame(pin.Frame(name, 0, 0, pin.SE3(np.eye(3), pos), pin.FrameType.OP_FRAME))
    return model


class PinocchioEngine(Engine):
    """The rigid platform in Pinocchio, from the same MJCF as the MuJoCo engine.

    The state is integrated in Pinocchio's own coordinates ``x = [q (7, xyzw), v (6, local)]``;
    each right-hand side evaluation computes the cable wrench from the anchors of the Pinocchio
    model, passes it (and the disturbance) to ``pin.aba`` as an external force in the joint's
    local frame, and returns ``[dq/dt, dv/dt]``. The cables carry no mass. The arithmetic
    around ``pin.aba`` (cable wrench, quaternion rate, RK4 stages) is compiled
    (:mod:`bench.engines.pinocchio_stages`); the dynamics are Pinocchio's.

    Over pulleys (``robot.pulleys``) the model is the platform alone (no swivel bodies), and
    each cable's exit point, length and direction come from the reference's wrap
    (:func:`cdrpm_ref.rigid.pulley.wrap`) at the platform anchors of Pinocchio's frames: the
    tension pulls along P - B. DOP853 only (the compiled RK4 stages take straight cables).

    Settings:
        method: ``"DOP853"`` (scipy, adaptive; default) or ``"RK4"`` (fixed step).
        rtol: relative tolerance of DOP853 (1e-10).
        atol: absolute tolerance of DOP853, in state units (1e-12).
        timestep: RK4 step [s] (1e-4); every output interval must be a whole number of steps.

    Args:
        robot: the robot; its ``cable_density`` is ignored.
        gravity: (3,) gravitational acceleration in A [m/s^2], set as ``model.gravity``.
        settings: the settings above; None for the defaults.
    """

    name: ClassVar[str] = "pinocchio"
    SETTINGS: ClassVar[Mapping[str, Setting]] = {
        "method": Choice("DOP853", ("DOP853", "RK4"), "integrator"),
        "rtol": Positive(1e-10, "", "relative tolerance (DOP853)"),
        "atol": Positive(1e-12, "", "absolute tolerance (DOP853), state units"),
        "timestep": Positive(1e-4, "s", "RK4 step"),
    }
    cable_mass: ClassVar[bool] = False

    @classmethod
    def fixed_step(cls, settings: Mapping[str, object] | None = None) -> float | None:
        """``timestep`` [s] under ``method = "RK4"``; None for the adaptive methods."""
        resolved = cls.resolve(settings)
        return float(resolved["timestep"]) if resolved["method"] == "RK4" else None

    def __init__(
        self,
        robot: Robot,
        gravity: Array,
        settings: Mapping[str, object] | None = None,
        cables: ElasticCables | None = None,
    ) -> None:
        super().__init__(robot, gravity, settings, cables)
        self.pulleys = robot.pulleys
        if cables is not None:
            robot.refuse_pulleys("pinocchio's elastic cables")
        if self.pulleys is not None and self.settings["method"] == "RK4":
            raise CdrpmError(
                'pinocchio.method: "RK4" runs compiled stages of straight cables, not over '
                "pulleys (use DOP853)"
            )
        self.xml = mjcf.robot_mjcf(robot, "cdrpm", gravity=self.gravity, pulleys=False)
        model = build_model(self.xml)
        model.gravity = pin.Motion(self.gravity, np.zeros(3))
        if model.njoints != 2 or model.nq != 7 or model.nv != 6:
            raise CdrpmError("pinocchio: expected one free-flyer joint in the generated MJCF")
        if not model.jointPlacements[1].isIdentity() or np.any(model.inertias[1].lever != 0.0):
            raise CdrpmError("pinocchio: the free flyer's frame must be at G, aligned with B")
        self.model = model
        self.data = model.createData()
        frame_sites, platform_sites = mjcf.site_names(robot)
        self._frame_ids = [model.getFrameId(s) for s in frame_sites]
        self._platform_ids = [model.getFrameId(s) for s in platform_sites]
        if max(self._frame_ids + self._platform_ids) >= model.nframes:
            raise CdrpmError("pinocchio: the model lacks an anchor frame")
        for fid in self._platform_ids:
            if model.frames[fid].parentJoint != 1:
                raise CdrpmError("pinocchio: a platform anchor is not on the free flyer")
        # anchors as the Pinocchio model holds them: a_i in A, e_i in the joint frame (= B)
        self._a = np.array([model.frames[f].placement.translation for f in self._frame_ids])
        self._e = np.array([model.frames[f].placement.translation for f in self._platform_ids])
        self._fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            self._fext.append(pin.Force.Zero())
        self._zero_tau = np.zeros(6)
        self._x = np.concatenate([np.zeros(3), [0.0, 0.0, 0.0, 1.0], np.zeros(6)])

    # ------------------------------------------------------------- dynamics
    def _local_wrench(self, q: Array, tensions: Array, wrench: Array) -> Array:
        """Cable + disturbance wrench ``[f; n]`` on the platform in B about G [N; N m]."""
        rot = quat_to_matrix(cv.xyzw_to_wxyz(q[3:7]))
        if self.pulleys is not None:
            # P_i -> B_i in B, the exit points from the wrap at the anchors in A
            u = wrap(self.pulleys, q[0:3] + self._e @ rot.T).u @ rot
        else:
            s = self._e - (self._a - q[0:3]) @ rot  # cable vectors A_i -> B_i, in B
            u = s / np.sqrt(np.einsum("ij,ij->i", s, s))[:, None]
        pull = -tensions[:, None] * u
        out = cv.reference_to_pinocchio_wrench(q, wrench)
        out[0:3] += pull.sum(axis=0)
        out[3:6] += np.cross(self._e, pull).sum(axis=0)
        return out

    def _ddq(self, q: Array, v: Array, tensions: Array, wrench: Array) -> Array:
        f = self._local_wrench(q, tensions, wrench)
        self._fext[1] = pin.Force(f[0:3], f[3:6])
        return np.asarray(pin.aba(self.model, self.data, q, v, self._zero_tau, self._fext))

    def _stage_setup(self, tensions: Array, wrench: Array) -> None:
        """Work arrays of the compiled stages (:mod:`bench.engines.pinocchio_stages`) for
        held tensions [N] and disturbance ``[F; torque]`` at G in A [N; N m]."""
        if getattr(self, "_work", None) is None:
            self._work = np.zeros((st.ROWS, 13))
            self._anchors = np.ascontiguousarray(np.vstack([self._a, self._e]), dtype=float)
            self._inputs = np.zeros(self.robot.n_cables + 6)
            self._stage_q = self._work[st.STAGE, 0:7]
            self._stage_v = self._work[st.STAGE, 7:13]
            self._stage_force = self._work[st.FORCE, 0:6]
            self._platform_force = self._fext[1]  # a reference into the vector, set in place
        self._inputs[: self.robot.n_cables] = tensions
        self._inputs[self.robot.n_cables :] = wrench

    def _stage_aba(self) -> Array:
        """``pin.aba`` at the prepared stage, the stage's wrench as the free flyer's external
        force in its local frame."""
        self._platform_force.vector = self._stage_force
        return pin.aba(self.model, self.data, self._stage_q, self._stage_v, self._zero_tau,
                       self._fext)  # fmt: skip

    def _rhs(self, x: Array) -> Array:
        """``[dq/dt, dv/dt]`` (13,) at Pinocchio's state x under the inputs of
        :meth:`_stage_setup`; the quaternion is normalised for ``pin.aba``."""
        w = self._work
        w[st.X] = x
        st.prepare(w, self._anchors, self._inputs)
        if self.pulleys is not None:  # the wrench over the pulleys in place of the straight one
            n = self.robot.n_cables
            inputs = self._inputs
            self._stage_force[:] = self._local_wrench(w[st.STAGE, 0:7], inputs[:n], inputs[n:])
        dx = np.empty(13)
        st.derivative(w, self._stage_aba(), dx)
        return dx

    def _rk4_steps(self, count: int, h: float) -> None:
        """``count`` RK4 steps of h [s] from ``self._work[X]``, in place."""
        w, anchors, inputs = self._work, self._anchors, self._inputs
        prepare, next_stage, finish, aba = st.prepare, st.next_stage, st.finish, self._stage_aba
        half = 0.5 * h
        for _ in range(count):
            prepare(w, anchors, inputs)
            next_stage(w, aba(), 1.0, half, anchors, inputs)
            next_stage(w, aba(), 2.0, half, anchors, inputs)
            next_stage(w, aba(), 2.0, h, anchors, inputs)
            finish(w, aba(), h)

    # ------------------------------------------------------------ interface
    def _reset(self, state: Array) -> None:
        q, v = cv.reference_to_pinocchio_state(state)
        self._x = np.concatenate([q, v])

    def _advance(self, t_out: Array, tensions: Array, wrench: Array) -> Array:
        self._stage_setup(tensions, wrench)
        if self.settings["method"] == "DOP853":
            xs = self._dop853(t_out)
        else:
            xs = self._rk4(t_out)
        if not np.all(np.isfinite(xs)):
            raise IntegrationError(f"pinocchio {self.settings['method']}: non-finite state")
        xs[:, 3:7] /= np.linalg.norm(xs[:, 3:7], axis=1, keepdims=True)
        self._x = xs[-1].copy()
        return np.array([cv.pinocchio_to_reference_state(x[0:7], x[7:13]) for x in xs])

    def _dop853(self, t_out: Array) -> Array:
        sol = solve_ivp(
            lambda t, x: self._rhs(x),
            (self._t, float(t_out[-1])),
            self._x,
            method="DOP853",
            t_eval=t_out,
            rtol=float(self.settings["rtol"]),
            atol=float(self.settings["atol"]),
        )
        if not sol.success:
            raise IntegrationError(f"pinocchio DOP853: {sol.message}")
        return np.array(sol.y.T)

    def _fixed_steps(self, t_out: Array) -> tuple[Array, Array]:
        """The output interval's edges from the current time [s] and the ``timestep``
        setting's steps in each; a timestep that does not divide an interval is refused."""
        dt = float(self.settings["timestep"])
        edges = np.concatenate([[self._t], t_out])
        intervals = np.diff(edges) / dt
        counts = np.rint(intervals).astype(int)
        if np.any(np.abs(intervals - counts) > 1e-9 * np.maximum(1.0, intervals)):
            raise CdrpmError(f"pinocchio.timestep: {dt} s does not divide every output interval")
        return edges, counts

    def _rk4(self, t_out: Array) -> Array:
        edges, counts = self._fixed_steps(t_out)
        self._work[st.X] = self._x
        out = np.empty((t_out.size, 13))
        for k, count in enumerate(counts):
            self._rk4_steps(int(count), (edges[k + 1] - edges[k]) / count)
            out[k] = self._work[st.X]
        return out

    def _advance_winches(
        self, t_out: Array, lengths_start: Array, lengths_rate: Array, wrench: Array
    ) -> Array:
        """The elastic law from Pinocchio's own kinematics at every right-hand side
        (:func:`bench.engines.pinocchio_stages.elastic_tensions`), then ``pin.aba``: RK4 with
        the law at every stage, or DOP853; the law counted at the end of every RK4 step, or on
        the grid of the ``timestep`` setting under DOP853 (from its dense output)."""
        n = self.robot.n_cables
        self._stage_setup(np.zeros(n), wrench)
        t0 = self._t
        tmax = kernel_array(self.robot.tension_max)
        rate = kernel_array(lengths_rate)
        law = self.law_counts
        anchors, ea, c, inputs = self._anchors, self._ea, self._c, self._inputs

        def rhs(t: float, x: Array) -> Array:
            l0 = lengths_start + rate * (t - t0)
            st.elastic_tensions(x, anchors, l0, rate, ea, c, tmax, inputs)
            return self._rhs(x)

        def count(t: float, x: Array, h: float) -> None:
            l0 = lengths_start + rate * (t - t0)
            st.count_law(x, anchors, l0, rate, ea, c, tmax, h, law.last, law.counts, law.times)
            law.instants += 1
            law.time_s += h

        if self.settings["method"] == "DOP853":
            xs, _ = dop853_counted(
                rhs, t0, self._x, t_out, float(self.settings["rtol"]),
                float(self.settings["atol"]), float(self.settings["timestep"]), count,
            )  # fmt: skip
        else:
            winch = kernel_array(np.vstack([lengths_start, rate]))
            xs = self._rk4_law(t_out, winch, tmax, count)
        if not np.all(np.isfinite(xs)):
            raise IntegrationError(f"pinocchio {self.settings['method']}: non-finite state")
        xs[:, 3:7] /= np.linalg.norm(xs[:, 3:7], axis=1, keepdims=True)
        self._x = xs[-1].copy()
        return np.array([cv.pinocchio_to_reference_state(x[0:7], x[7:13]) for x in xs])

    def _winch_law(self, lengths: Array, rates: Array) -> LawResult:
        """The law at the current state from Pinocchio's coordinates
        (:func:`bench.engines.pinocchio_stages.cable_kinematics`)."""
        from cdrpm_ref.elasticity.law import cable_law

        n = self.robot.n_cables
        if getattr(self, "_work", None) is None:  # the anchors' array, made on first use
            self._stage_setup(np.zeros(n), np.zeros(6))
        distances, speeds = np.empty(n), np.empty(n)
        st.cable_kinematics(self._x, self._anchors, distances, speeds)
        return cable_law(
            distances, speeds, lengths, rates, self._ea, self._c, self.robot.tension_max
        )

    def _rk4_law(
        self,
        t_out: Array,
        winch: Array,
        tmax: Array,
        count: Callable[[float, Array, float], None],
    ) -> Array:
        """Classical RK4 on Pinocchio's state with the elastic law at every stage, its winches
        paid out at ``winch[0] + winch[1] (t - t0)`` (``winch`` (2, n): lengths [m] at the
        run's start t0 [s] and rates [m/s]; ``tmax`` (n,) the tension limits [N]), the
        quaternion renormalised after every step, then ``count(t, x, h)`` at the step's end;
        each stage is one compiled call and one ``pin.aba``
        (:mod:`bench.engines.pinocchio_stages`)."""
        t0 = self._t
        edges, counts = self._fixed_steps(t_out)
        w, anchors, inputs, aba = self._work, self._anchors, self._inputs, self._stage_aba
        ea, c = self._ea, self._c
        prepare, next_stage, finish = st.law_prepare, st.law_next_stage, st.finish
        w[st.X] = self._x
        out = np.empty((t_out.size, 13))
        for k, steps in enumerate(counts):
            h = (edges[k + 1] - edges[k]) / steps
            half = 0.5 * h
            for j in range(int(steps)):
                t = edges[k] + j * h
                prepare(w, anchors, winch, t - t0, ea, c, tmax, inputs)
                next_stage(
                    w, aba(), 1.0, half, anchors, winch, (t + half) - t0, ea, c, tmax, inputs
                )
                next_stage(
                    w, aba(), 2.0, half, anchors, winch, (t + half) - t0, ea, c, tmax, inputs
                )
                next_stage(w, aba(), 2.0, h, anchors, winch, (t + h) - t0, ea, c, tmax, inputs)
                finish(w, aba(), h)
                count(t + h, w[st.X], h)
            out[k] = w[st.X]
        return out

    def state(self) -> Array:
        """(13,) current reference state."""
        return cv.pinocchio_to_reference_state(self._x[0:7], self._x[7:13])

    def pinocchio_state(self) -> tuple[Array, Array]:
        """Current ``(q (7,) [m, xyzw], v (6,) [m/s, rad/s] in B)`` in Pinocchio's layout."""
        return self._x[0:7].copy(), self._x[7:13].copy()

    def _kinematics(self, velocity: bool = False) -> Array:
        q = self._x[0:7]
        if velocity:  # the frames' velocities too (getFrameVelocity)
            pin.forwardKinematics(self.model, self.data, q, self._x[7:13])
        else:
            pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return q

    def _cable_vectors(self, velocity: bool = False) -> Array:
        self._kinematics(velocity)
        b = np.array([self.data.oMf[f].translation for f in self._platform_ids])
        a = np.array([self.data.oMf[f].translation for f in self._frame_ids])
        return b - a

    def _pulley_wrap(self, velocity: bool = False) -> Wrap:
        """The wrap over the pulleys at the platform anchors of Pinocchio's frames (``oMf``)."""
        assert self.pulleys is not None
        self._kinematics(velocity)
        b = np.array([self.data.oMf[f].translation for f in self._platform_ids])
        return wrap(self.pulleys, b)

    def cable_lengths(self) -> Array:
        """(n,) cable lengths [m] from Pinocchio's frame placements (``oMf``); over pulleys,
        counted from F at those anchors."""
        if self.pulleys is not None:
            return np.array(self._pulley_wrap().length)
        return np.linalg.norm(self._cable_vectors(), axis=1)

    def measure(self) -> tuple[Array, Array]:
        """Lengths [m] from Pinocchio's frame placements and rates [m/s] from its frame
        velocities: ``u_i . v_Bi``, the LOCAL_WORLD_ALIGNED linear velocity of each platform
        anchor (one forward pass, no Jacobian)."""
        if self.pulleys is not None:  # over pulleys, u_i . v_Bi (docs/pulleys.md)
            got = self._pulley_wrap(velocity=True)
            return np.array(got.length), np.einsum("ij,ij->i", got.u, self._anchor_velocities())
        s = self._cable_vectors(velocity=True)
        vb = self._anchor_velocities()
        lengths = np.linalg.norm(s, axis=1)
        return lengths, np.einsum("ij,ij->i", s, vb) / lengths

    def _anchor_velocities(self) -> Array:
        """(n, 3) the platform anchors' linear velocities [m/s] in A (LOCAL_WORLD_ALIGNED),
        after a forward pass with velocities."""
        world = pin.LOCAL_WORLD_ALIGNED
        return np.array(
            [
                pin.getFrameVelocity(self.model, self.data, f, world).linear
                for f in self._platform_ids
            ]
        )

    def jacobian(self) -> Array:
        """(n, 6) Jacobian on ``[v; omega]`` in A, from Pinocchio's frame Jacobians:
        row i is ``u_i^T J_Bi S`` with ``J_Bi`` the LOCAL_WORLD_ALIGNED linear Jacobian of
        platform anchor i and ``v_pin = S [v; omega]``."""
        if self.pulleys is not None:
            u = self._pulley_wrap().u  # P_i -> B_i
        else:
            s = self._cable_vectors()
            u = s / np.linalg.norm(s, axis=1, keepdims=True)
        q = self._x[0:7]
        pin.computeJointJacobians(self.model, self.data, q)
        rows = []
        for ui, fid in zip(u, self._platform_ids, strict=True):
            jf = pin.getFrameJacobian(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)
            rows.append(ui @ jf[0:3])
        jac_pin = np.array(rows)  # acts on Pinocchio's v
        rot = quat_to_matrix(cv.xyzw_to_wxyz(q[3:7]))
        return np.hstack([jac_pin[:, 0:3] @ rot.T, jac_pin[:, 3:6] @ rot.T])

    def mass_matrix(self) -> Array:
        """(6, 6) CRBA mass matrix, converted to ``[a_G; alpha]`` in A [kg, kg m^2]."""
        q = self._x[0:7]
        upper = np.triu(np.asarray(pin.crba(self.model, self.data, q)))
        return cv.pinocchio_to_reference_mass_matrix(q, upper + np.triu(upper, 1).T)

    def nonlinear_effects(self) -> Array:
        """(6,) bias wrench ``b`` [N; N m] in A with ``M [a_G; alpha] + b = applied wrench``:
        Pinocchio's ``nonLinearEffects`` minus the part that only reflects its local velocity
        coordinates, ``b = S^T (nle - M_pin c)`` with ``c = [w_B x v_B; 0]``."""
        q, v = self._x[0:7], self._x[7:13]
        upper = np.triu(np.asarray(pin.crba(self.model, self.data, q)))
        m_pin = upper + np.triu(upper, 1).T
        nle = np.asarray(pin.nonLinearEffects(self.model, self.data, q, v))
        c = np.concatenate([np.cross(v[3:6], v[0:3]), np.zeros(3)])
        return cv.pinocchio_to_reference_wrench(q, nle - m_pin @ c)

    def inverse_dynamics(self, accel: Array, wrench: Array | None = None) -> Array:
        """Wrench [N; N m] at G in A the cables must apply for the acceleration
        ``[a_G; alpha]`` in A under a disturbance wrench, by RNEA (like
        :meth:`cdrpm_ref.Model.inverse_dynamics` at rho = 0)."""
        q, v = self._x[0:7], self._x[7:13]
        wd = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
        f = cv.reference_to_pinocchio_wrench(q, wd)
        fext = pin.StdVec_Force()
        fext.append(pin.Force.Zero())
        fext.append(pin.Force(f[0:3], f[3:6]))
        dv = cv.reference_to_pinocchio_acceleration(q, v, accel)
        tau = np.asarray(pin.rnea(self.model, self.data, q, v, dv, fext))
        return cv.pinocchio_to_reference_wrench(q, tau)

    def accelerations(self, tensions: Array, wrench: Array | None = None) -> Array:
        """``[a_G [m/s^2]; alpha [rad/s^2]]`` in A by ABA at the current state."""
        q, v = self._x[0:7].copy(), self._x[7:13]
        q[3:7] /= np.linalg.norm(q[3:7])
        wd = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
        dv = self._ddq(q, v, np.asarray(tensions, dtype=float), wd)
        return cv.pinocchio_to_reference_acceleration(q, v, dv)
