"""The MuJoCo engine: the generated MJCF (massless spatial tendons), stepped by MuJoCo."""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import mujoco
import numpy as np

import bench.engines.conventions as cv
import bench.robots.mjcf as mjcf
from cdrpm_ref import CdrpmError, IntegrationError, Robot
from cdrpm_ref.elasticity.law import ElasticCables, LawResult
from cdrpm_ref.kernels.data import kernel_array
from cdrpm_ref.rotation import Array, quat_to_matrix

from .base import Choice, Engine, Positive, Setting

_INTEGRATORS = {
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}


def warning_counts(data: mujoco.MjData) -> Array:
    """(mjNWARNING,) MuJoCo's warning counters of a data object (all zero when clean)."""
    return np.array(data.warning.number, dtype=int)


def dense_tendon_jacobian(model: mujoco.MjModel, data: mujoco.MjData) -> Array:
    """(ntendon, nv) dense ``ten_J`` on ``qvel``, whichever layout this MuJoCo uses.

    MuJoCo >= 3.6 stores ``ten_J`` sparse, with its row and column indices in the model;
    older versions store it dense.
    """
    out = np.zeros((model.ntendon, model.nv))
    if hasattr(model, "ten_J_rownnz"):
        mujoco.mju_sparse2dense(
            out, data.ten_J, model.ten_J_rownnz, model.ten_J_rowadr, model.ten_J_colind
        )
    else:
        out[:] = np.asarray(data.ten_J).reshape(model.ntendon, model.nv)
    return out


class MujocoEngine(Engine):
    """MuJoCo on the MJCF that :func:`bench.robots.mjcf.robot_mjcf` writes for the engine's robot.

    Cable lengths and the Jacobian come from MuJoCo (``ten_length``, ``ten_J``); the tensions
    go in as ``ctrl`` (gain -1 actuators on the tendons), the disturbance wrench as the
    platform's ``xfrc_applied``. The tendons carry no mass.

    Over pulleys (``robot.pulleys``) MuJoCo wraps each tendon around its pulley's cylinder
    (:func:`bench.robots.mjcf.robot_mjcf`); before every step the engine sets each swivel hinge
    to the model's swivel angle and rate and each side site at the arc's midpoint
    (:func:`bench.robots.mjcf.swivel_state`), and the lengths it reports are ``ten_length``
    minus the entry segments, counted from F.

    Settings:
        integrator: ``"RK4"`` (default), ``"Euler"``, ``"implicit"`` or ``"implicitfast"``.
        timestep: MuJoCo's step [s] (1e-4); every output interval must be a whole number of
            steps.

    Args:
        robot: the robot; its ``cable_density`` is not representable and is ignored.
        gravity: (3,) gravitational acceleration in A [m/s^2], written to ``opt.gravity``.
        settings: the settings above; None for the defaults.

    Raises:
        IntegrationError: (from :meth:`advance`) MuJoCo raised a warning, e.g. a bad
            acceleration that would make it silently reset the state.
    """

    name: ClassVar[str] = "mujoco"
    SETTINGS: ClassVar[Mapping[str, Setting]] = {
        "integrator": Choice("RK4", tuple(_INTEGRATORS), "MuJoCo integrator"),
        "timestep": Positive(1e-4, "s", "MuJoCo time step"),
    }
    cable_mass: ClassVar[bool] = False

    @classmethod
    def fixed_step(cls, settings: Mapping[str, object] | None = None) -> float | None:
        """``timestep`` [s]: every MuJoCo integrator steps at a fixed rate."""
        return float(cls.resolve(settings)["timestep"])

    def __init__(
        self,
        robot: Robot,
        gravity: Array,
        settings: Mapping[str, object] | None = None,
        cables: ElasticCables | None = None,
    ) -> None:
        super().__init__(robot, gravity, settings, cables)
        if cables is not None:
            robot.refuse_pulleys("mujoco's elastic tendons")
        # elastic cables: written with the winch lengths of the centre pose, moved by
        # advance_winches before every step
        centre = robot.cable_lengths(np.zeros(3), np.eye(3)) if cables is not None else None
        self.xml = mjcf.robot_mjcf(
            robot,
            "cdrpm",
            gravity=self.gravity,
            timestep=float(self.settings["timestep"]),
            integrator=str(self.settings["integrator"]),
            elastic=cables,
            unstretched_lengths=centre,
        )
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.model.opt.gravity[:] = self.gravity
        self.model.opt.timestep = float(self.settings["timestep"])
        self.model.opt.integrator = _INTEGRATORS[str(self.settings["integrator"])]
        self.data = mujoco.MjData(self.model)
        m = self.model
        obj = mujoco.mjtObj
        self._body = mujoco.mj_name2id(m, obj.mjOBJ_BODY, "platform")
        joint = mujoco.mj_name2id(m, obj.mjOBJ_JOINT, "platform")
        self._qadr = int(m.jnt_qposadr[joint])
        self._vadr = int(m.jnt_dofadr[joint])
        names = mjcf.cable_names(robot)
        self._tendons = np.array([mujoco.mj_name2id(m, obj.mjOBJ_TENDON, c) for c in names])
        self._actuators = np.array([mujoco.mj_name2id(m, obj.mjOBJ_ACTUATOR, c) for c in names])
        if np.any(self._tendons < 0) or np.any(self._actuators < 0) or self._body < 0:
            raise CdrpmError("mujoco: the generated model lacks a named body, tendon or actuator")
        self._entry = mjcf.entry_lengths(robot)
        if robot.pulleys is not None:
            pulleys = mjcf.pulley_names(robot)
            hinges = [mujoco.mj_name2id(m, obj.mjOBJ_JOINT, p) for p in pulleys]
            self._swivel_q = np.array([m.jnt_qposadr[j] for j in hinges])
            self._swivel_v = np.array([m.jnt_dofadr[j] for j in hinges])
            self._sides = np.array(
                [mujoco.mj_name2id(m, obj.mjOBJ_SITE, f"{p}_side") for p in pulleys]
            )
        if cables is not None and not cables.undamped:
            self._elastic_actuators = np.array(
                [mujoco.mj_name2id(m, obj.mjOBJ_ACTUATOR, f"{c}_elastic") for c in names]
            )
        self.reset(0.0, np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.zeros(6)]))

    # --------------------------------------------------------------- helpers
    def _qpos(self) -> Array:
        return np.array(self.data.qpos[self._qadr : self._qadr + 7])

    def _qvel(self) -> Array:
        return np.array(self.data.qvel[self._vadr : self._vadr + 6])

    def _set_swivels(self) -> None:
        """The pulleys' hinges, their rates and the side sites from the platform's state
        (a robot with pulleys only)."""
        y = self.state()
        angle, rate, sides = mjcf.swivel_state(self.robot, y[0:3], quat_to_matrix(y[3:7]), y[7:13])
        self.data.qpos[self._swivel_q] = angle
        self.data.qvel[self._swivel_v] = rate
        self.model.site_pos[self._sides] = sides

    def _set_inputs(self, tensions: Array, wrench: Array) -> None:
        self.data.ctrl[self._actuators] = tensions
        self.data.xfrc_applied[self._body] = cv.reference_to_mujoco_wrench(wrench)

    def _check_warnings(self, what: str) -> None:
        if self.data.warning.number.any():  # the cheap look, at every advance
            counts = warning_counts(self.data)
            names = [mujoco.mjtWarning(i).name for i in np.flatnonzero(counts)]
            raise IntegrationError(f"mujoco: {what} raised warnings {names}")

    # ------------------------------------------------------------ interface
    def _reset(self, state: Array) -> None:
        mujoco.mj_resetData(self.model, self.data)
        qpos, qvel = cv.reference_to_mujoco_state(state)
        self.data.qpos[self._qadr : self._qadr + 7] = qpos
        self.data.qvel[self._vadr : self._vadr + 6] = qvel
        self.data.time = self._t
        if self.robot.pulleys is not None:
            self._set_swivels()
        mujoco.mj_forward(self.model, self.data)

    def _step_counts(self, t_out: Array) -> list[int]:
        """Whole MuJoCo steps to each output time, in Python floats (a closed loop asks for
        one output time a period, where numpy's per-call cost is a fair part of a step);
        refuses an interval that is not a whole number of steps."""
        dt = float(self.model.opt.timestep)
        counts, start = [], self._t
        for t_k in t_out.tolist():
            interval = (t_k - start) / dt
            count = round(interval)
            if abs(interval - count) > 1e-9 * max(1.0, interval):
                raise CdrpmError(f"mujoco.timestep: {dt} s does not divide every output interval")
            counts.append(count)
            start = t_k
        return counts

    def _advance(self, t_out: Array, tensions: Array, wrench: Array) -> Array:
        counts = self._step_counts(t_out)
        self._set_inputs(tensions, wrench)
        out = np.empty((t_out.size, 13))
        model, data = self.model, self.data
        swivels = self.robot.pulleys is not None
        for k, (count, t_k) in enumerate(zip(counts, t_out.tolist(), strict=True)):
            if swivels:  # the swivels set from the platform before every step
                for _ in range(count):
                    self._set_swivels()
                    mujoco.mj_step(model, data)
            else:
                mujoco.mj_step(model, data, count)
            data.time = t_k  # no drift from summing dt
            out[k] = self.state()
        self._check_warnings("advance")
        if swivels:
            self._set_swivels()
        # leave position-dependent quantities (ten_length, ten_J, ...) at the final state
        mujoco.mj_forward(model, data)
        return out

    def _set_winches(self, lengths: Array, rates: Array) -> None:
        """Winch lengths l_i [m] and rates [m/s] into the compiled model, as
        :func:`bench.robots.mjcf.set_unstretched_lengths` writes them (indices cached)."""
        if self.cables is not None and self.cables.undamped:
            self.model.tendon_lengthspring[self._tendons, 1] = lengths
            self.model.tendon_stiffness[self._tendons] = self._ea / lengths
        else:
            bias = mjcf.elastic_bias(self._ea, self._c, lengths, rates)
            self.model.actuator_biasprm[self._elastic_actuators, :3] = bias

    def _advance_winches(
        self, t_out: Array, lengths_start: Array, lengths_rate: Array, wrench: Array
    ) -> Array:
        """MuJoCo's own elements carry the law (tendon springs with a dead band, or affine-bias
        actuators with damping); the winch lengths are written before every step at the
        step's middle (second order; see ``docs/elastic_cables.md``). The law is counted at
        the end of every step from MuJoCo's tendon lengths and velocities there."""
        from cdrpm_ref.elasticity.compiled import count_instant

        dt = float(self.model.opt.timestep)
        t0 = self._t
        counts = self._step_counts(t_out)
        n = self.robot.n_cables
        self._set_inputs(np.zeros(n), wrench)
        moving = bool(np.any(lengths_rate != 0.0))
        tmax = kernel_array(self.robot.tension_max)
        rate = kernel_array(lengths_rate)
        out = np.empty((t_out.size, 13))
        elapsed = 0.0
        law = self.law_counts
        last, tally, times = law.last, law.counts, law.times
        ea, c = self._ea, self._c
        if not moving:
            self._set_winches(lengths_start, lengths_rate)
        held = kernel_array(lengths_start)
        model, data, tendons = self.model, self.data, self._tendons
        step, fwd_position, fwd_velocity = (
            mujoco.mj_step, mujoco.mj_fwdPosition, mujoco.mj_fwdVelocity
        )  # fmt: skip
        for k, (count, t_k) in enumerate(zip(counts, t_out, strict=True)):
            h = (float(t_k) - t0 - elapsed) / count if count else dt
            for j in range(int(count)):
                s = elapsed + j * h
                if moving:
                    self._set_winches(lengths_start + lengths_rate * (s + 0.5 * h), lengths_rate)
                step(model, data)
                # the tendons at the step's end (mj_step leaves those of its last stage)
                fwd_position(model, data)
                fwd_velocity(model, data)
                l_end = lengths_start + lengths_rate * (s + h) if moving else held
                count_instant(data.ten_length[tendons], data.ten_velocity[tendons], l_end,
                              rate, ea, c, tmax, h, last, tally, times)  # fmt: skip
            law.instants += int(count)
            law.time_s += float(t_k) - t0 - elapsed
            elapsed = float(t_k) - t0
            self.data.time = float(t_k)
            out[k] = cv.mujoco_to_reference_state(self._qpos(), self._qvel())
        self._check_warnings("advance_winches")
        mujoco.mj_forward(self.model, self.data)
        return out

    def _winch_law(self, lengths: Array, rates: Array) -> LawResult:
        """The law at the current state from MuJoCo's tendon lengths and velocities."""
        from cdrpm_ref.elasticity.law import cable_law

        mujoco.mj_fwdPosition(self.model, self.data)
        mujoco.mj_fwdVelocity(self.model, self.data)
        return cable_law(
            np.array(self.data.ten_length[self._tendons]),
            np.array(self.data.ten_velocity[self._tendons]),
            lengths, rates, self._ea, self._c, self.robot.tension_max,
        )  # fmt: skip

    def state(self) -> Array:
        """(13,) current reference state, from ``qpos`` and ``qvel``."""
        return cv.mujoco_to_reference_state(self._qpos(), self._qvel())

    def cable_lengths(self) -> Array:
        """(n,) ``ten_length`` [m] at the current state (minus the entry segments over
        pulleys: counted from F)."""
        mujoco.mj_fwdPosition(self.model, self.data)
        return np.array(self.data.ten_length[self._tendons]) - self._entry

    def measure(self) -> tuple[Array, Array]:
        """``ten_length`` [m] and ``ten_velocity`` [m/s] at the current state, MuJoCo's own
        (``mj_forward`` has run at every reset and at the end of every advance)."""
        return (
            np.array(self.data.ten_length[self._tendons]) - self._entry,
            np.array(self.data.ten_velocity[self._tendons]),
        )

    def jacobian(self) -> Array:
        """(n, 6) ``ten_J`` at the current state, converted to act on ``[v; omega]`` in A."""
        mujoco.mj_fwdPosition(self.model, self.data)
        jac = dense_tendon_jacobian(self.model, self.data)[self._tendons]
        return cv.mujoco_to_reference_jacobian(self._qpos(), jac[:, self._vadr : self._vadr + 6])

    def mass_matrix(self) -> Array:
        """(6, 6) MuJoCo's joint-space inertia (``mj_fullM``), converted to ``[a_G; alpha]``
        in A."""
        mujoco.mj_fwdPosition(self.model, self.data)
        full = np.zeros((self.model.nv, self.model.nv))
        try:  # MuJoCo >= 3.6: mj_fullM(m, d, dst)
            mujoco.mj_fullM(self.model, self.data, full)
        except TypeError:  # older: mj_fullM(m, dst, qM)
            mujoco.mj_fullM(self.model, full, self.data.qM)
        block = full[self._vadr : self._vadr + 6, self._vadr : self._vadr + 6]
        return cv.mujoco_to_reference_mass_matrix(self._qpos(), block)

    def accelerations(self, tensions: Array, wrench: Array | None = None) -> Array:
        """``[a_G [m/s^2]; alpha [rad/s^2]]`` in A from ``mj_forward``'s ``qacc``; ctrl and
        ``xfrc_applied`` are left set to these inputs."""
        wd = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
        self._set_inputs(np.asarray(tensions, dtype=float), wd)
        if self.robot.pulleys is not None:
            self._set_swivels()
        mujoco.mj_forward(self.model, self.data)
        qacc = np.array(self.data.qacc[self._vadr : self._vadr + 6])
        return cv.mujoco_to_reference_acceleration(self._qpos(), qacc)
