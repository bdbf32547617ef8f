"""The reference engine: :mod:`cdrpm_ref` (cable mass included), explicit or IDA."""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from cdrpm_ref import CdrpmError, IntegrationError, Model, Robot, simulate
from cdrpm_ref.elasticity.law import (
    ElasticCables,
    ElasticTensions,
    LawResult,
    WinchLengths,
    cable_law,
    cable_lengths_and_rates,
    tension_history,
)
from cdrpm_ref.kernels.compiled_model import CompiledModel, KernelInputs, kernel_inputs
from cdrpm_ref.kernels.data import kernel_array
from cdrpm_ref.rigid.kinematics import jacobian_from_geometry
from cdrpm_ref.rotation import Array, quat_to_matrix
from cdrpm_ref.sag.quasi_static import QuasiStaticCatenary

from .base import Choice, Engine, Positive, Setting, count_grid, dop853_counted


class ReferenceEngine(Engine):
    """The reference Newton-Euler model with slender-bar cables of density ``rho``.

    Settings:
        method: ``"DOP853"`` (default), ``"RK4"`` (fixed step) or ``"IDA"`` (implicit form).
            DOP853 evaluates the explicit form in the compiled kernel
            (:class:`cdrpm_ref.kernels.compiled_model.CompiledModel`: ``Model``'s equations, equal
            to round-off), or ``Model``'s own for a robot with pulleys (the kernel takes
            straight cables); IDA integrates ``Model``'s own implicit residual.
        rtol: relative tolerance of DOP853 and IDA (1e-10).
        atol: absolute tolerance of DOP853 and IDA, in state units (1e-12).
        timestep: RK4 step [s] (1e-4); every output interval must be a whole number of steps.
            RK4 runs in the compiled kernel of :mod:`cdrpm_ref.kernels.closed_loop` (the same
            equations as :class:`cdrpm_ref.Model`, to roundoff), a call per output interval.
        cable_model: ``"stretching"`` (the paper's eq. 8, default), ``"inextensible"``, or
            ``"catenary"``: quasi-static elastic catenaries at the drives' tensions, cable
            inertia neglected (:class:`cdrpm_ref.sag.quasi_static.QuasiStaticCatenary`; needs the
            cables' EA, valid while their string modes are well above the platform's modes);
            RK4 then runs in numpy, the catenaries solved at every stage.

    Args:
        robot: the robot; its ``cable_density`` is modelled, and the cables' weight when its
            ``cable_weight`` is set.
        gravity: (3,) gravitational acceleration in A [m/s^2].
        settings: the settings above; None for the defaults.
        cables: elastic cables (their EA [N]) for ``cable_model = "catenary"``, else unused.

    Raises:
        CdrpmError: ``cable_model = "catenary"`` with rigid cables (no ``cables``).
    """

    name: ClassVar[str] = "reference"
    SETTINGS: ClassVar[Mapping[str, Setting]] = {
        "method": Choice("DOP853", ("DOP853", "RK4", "IDA"), "integrator"),
        "rtol": Positive(1e-10, "", "relative tolerance (DOP853, IDA)"),
        "atol": Positive(1e-12, "", "absolute tolerance (DOP853, IDA), state units"),
        "timestep": Positive(1e-4, "s", "RK4 step"),
        "cable_model": Choice(
            "stretching", ("stretching", "inextensible", "catenary"), "cable velocity field"
        ),
    }
    cable_mass: ClassVar[bool] = True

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
        self.catenary = self.settings["cable_model"] == "catenary"
        if self.catenary:
            if cables is None:
                raise CdrpmError(
                    'reference.cable_model: "catenary" needs elastic cables (their EA), '
                    "the cables are rigid"
                )
            ea, _ = cables.per_cable(robot.n_cables)
            if not np.all(ea == ea[0]):
                raise CdrpmError("reference.cable_model: the catenary takes one EA for every cable")
            self.model: Model = QuasiStaticCatenary(robot, self.gravity, stiffness=float(ea[0]))
        else:
            self.model = Model(robot, self.gravity, str(self.settings["cable_model"]))  # type: ignore[arg-type]
        # DOP853 evaluates the explicit form compiled (Model's own over pulleys, which the
        # compiled kernel does not take); IDA integrates Model's implicit residual
        self.explicit: Model = (
            self.model
            if self.catenary or robot.pulleys is not None
            else CompiledModel(robot, self.gravity, self.model.cable_model)
        )
        self._y = np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.zeros(6)])

    def _reset(self, state: Array) -> None:
        self._y = state.copy()

    def _advance(self, t_out: Array, tensions: Array, wrench: Array) -> Array:
        s = self.settings
        if s["method"] == "RK4" and not self.catenary:
            return self._advance_rk4(t_out, tensions, wrench)
        traj = simulate(
            self.explicit if s["method"] == "DOP853" else self.model,
            self._y,
            np.concatenate([[self._t], t_out]),
            tensions,
            wrench,
            method=str(s["method"]),  # type: ignore[arg-type]
            rtol=float(s["rtol"]),
            atol=float(s["atol"]),
            dt=float(s["timestep"]),
        )
        self._y = traj.y[-1].copy()
        return traj.y[1:].copy()

    def _advance_rk4(self, t_out: Array, tensions: Array, wrench: Array) -> Array:
        """Fixed-step RK4 by the compiled single-sample kernel
        (:func:`cdrpm_ref.kernels.closed_loop.rk4_run_numba`, cable inertia included): the steps of
        one output interval run in one call, with the step ``interval / count`` and the
        quaternion renormalised after every step, as ``simulate(method="RK4")`` does in numpy.
        """
        from cdrpm_ref.kernels.closed_loop import rk4_run_numba

        dt = float(self.settings["timestep"])
        edges = np.concatenate([[self._t], t_out])
        intervals = np.diff(edges) / dt
        counts = np.rint(intervals).astype(int)
        if np.any(np.abs(intervals - counts) > 1e-9 * np.maximum(1.0, intervals)) or np.any(
            counts < 1
        ):
            raise CdrpmError(f"reference.timestep: {dt} s does not divide every output interval")
        fa, pa, mass, inertia, rho, kappa, gravity = self._kernel_inputs()
        weight = 1.0 if self.model.robot.cable_weight else 0.0
        tau = kernel_array(tensions)
        wr = kernel_array(wrench)
        out = np.empty((t_out.size, 13))
        y = kernel_array(self._y)
        for k in range(t_out.size):
            h = (edges[k + 1] - edges[k]) / counts[k]
            y = rk4_run_numba(
                fa, pa, mass, inertia, rho, kappa, gravity, y, h, tau, wr, int(counts[k]), weight
            )
            out[k] = y
        if not np.all(np.isfinite(y)):
            raise IntegrationError("reference RK4: non-finite state")
        self._y = y.copy()
        return out

    def _advance_winches(
        self, t_out: Array, lengths_start: Array, lengths_rate: Array, wrench: Array
    ) -> Array:
        """The elastic law at every stage: the compiled RK4 of :mod:`cdrpm_ref.elasticity.compiled`
        under ``method = "RK4"``, else ``simulate`` with :class:`ElasticTensions` (DOP853 and
        IDA evaluate the law at every right-hand side). The law is counted at the end of every
        RK4 step, and on the grid of the ``timestep`` setting under DOP853 and IDA."""
        assert self.cables is not None
        if self.settings["method"] == "RK4":
            return self._winches_rk4(t_out, lengths_start, lengths_rate, wrench)
        if self.settings["method"] == "DOP853":
            return self._winches_dop853(t_out, lengths_start, lengths_rate, wrench)
        t0 = self._t
        winch = WinchLengths(
            np.array([t0, float(t_out[-1])]),
            np.vstack([lengths_start, lengths_start + lengths_rate * (t_out[-1] - t0)]),
        )
        law = ElasticTensions(self.robot, self.cables, winch)
        s = self.settings
        step = float(s["timestep"])
        grid = count_grid(t0, float(t_out[-1]), step)
        # the outputs and the counting grid in one increasing list (a grid instant within
        # 1e-9 of a step of an output is that output)
        above = np.clip(np.searchsorted(t_out, grid), 0, t_out.size - 1)
        below = np.clip(above - 1, 0, t_out.size - 1)
        nearest = np.where(np.abs(t_out[below] - grid) < np.abs(t_out[above] - grid), below, above)
        instants = np.where(np.abs(t_out[nearest] - grid) <= 1e-9 * step, t_out[nearest], grid)
        times = np.union1d(t_out, instants)
        traj = simulate(
            self.explicit if s["method"] == "DOP853" else self.model,
            self._y,
            np.concatenate([[t0], times]),
            law,
            wrench,
            method=str(s["method"]),  # type: ignore[arg-type]
            rtol=float(s["rtol"]),
            atol=float(s["atol"]),
        )
        states = traj.y[1:]
        if grid.size:
            masks = tension_history(law, instants, states[np.searchsorted(times, instants)])
            self.law_counts.add(np.full(grid.size, step), masks.slack, masks.clipped)
        self._y = traj.y[-1].copy()
        return states[np.searchsorted(times, t_out)].copy()

    def _winch_law(self, lengths: Array, rates: Array) -> LawResult:
        """The law at the current state, from the reference kinematics of the plant."""
        assert self.cables is not None
        distances, speeds = cable_lengths_and_rates(self.robot, self._y)
        return cable_law(
            distances, speeds, lengths, rates, self._ea, self._c, self.robot.tension_max
        )

    def _winches_dop853(
        self, t_out: Array, lengths_start: Array, lengths_rate: Array, wrench: Array
    ) -> Array:
        """DOP853 (scipy) on the compiled right-hand side
        :func:`cdrpm_ref.elasticity.compiled.elastic_derivative` (the same equations as
        ``simulate`` with :class:`ElasticTensions`, to roundoff), the law counted at the end
        on the grid of the ``timestep`` setting (from the dense output), quaternions normalised
        at the outputs."""
        from cdrpm_ref.elasticity.compiled import count_at_state, elastic_derivative

        fa, pa, mass, inertia, rho, kappa, gravity = self._kernel_inputs()
        rate = kernel_array(lengths_rate)
        wr = kernel_array(wrench)
        tmax = kernel_array(self.robot.tension_max)
        t0 = self._t
        counts = self.law_counts
        # winches held (rate 0): l0 + 0 (t - t0) is l0 to the bit, computed once (read only)
        held = None if np.any(rate != 0.0) else np.array(lengths_start, dtype=float)

        def rhs(t: float, y: Array) -> Array:
            l0 = held if held is not None else lengths_start + rate * (t - t0)
            return elastic_derivative(
                fa, pa, mass, inertia, rho, kappa, gravity, y, l0, rate, self._ea, self._c,
                tmax, wr,
            )  # fmt: skip

        def count(t: float, y: Array, h: float) -> None:
            l0 = held if held is not None else lengths_start + rate * (t - t0)
            count_at_state(fa, pa, y, l0, rate, self._ea, self._c, tmax, h, counts.last,
                           counts.counts, counts.times)  # fmt: skip
            counts.instants += 1
            counts.time_s += h

        ys, _ = dop853_counted(
            rhs, t0, self._y, t_out, float(self.settings["rtol"]), float(self.settings["atol"]),
            float(self.settings["timestep"]), count,
        )  # fmt: skip
        ys[:, 3:7] /= np.linalg.norm(ys[:, 3:7], axis=1, keepdims=True)
        self._y = ys[-1].copy()
        return ys

    def _winches_rk4(
        self, t_out: Array, lengths_start: Array, lengths_rate: Array, wrench: Array
    ) -> Array:
        from cdrpm_ref.elasticity.compiled import rk4_elastic_run

        dt = float(self.settings["timestep"])
        edges = np.concatenate([[self._t], t_out])
        intervals = np.diff(edges) / dt
        counts = np.rint(intervals).astype(int)
        if np.any(np.abs(intervals - counts) > 1e-9 * np.maximum(1.0, intervals)) or np.any(
            counts < 1
        ):
            raise CdrpmError(f"reference.timestep: {dt} s does not divide every output interval")
        fa, pa, mass, inertia, rho, kappa, gravity = self._kernel_inputs()
        wr = kernel_array(wrench)
        rate = kernel_array(lengths_rate)
        law = self.law_counts
        out = np.empty((t_out.size, 13))
        y = kernel_array(self._y)
        tmax = kernel_array(self.robot.tension_max)
        for k in range(t_out.size):
            h = (edges[k + 1] - edges[k]) / counts[k]
            l_k = kernel_array(lengths_start + rate * (edges[k] - edges[0]))
            y = rk4_elastic_run(
                fa, pa, mass, inertia, rho, kappa, gravity, y, h, int(counts[k]), l_k, rate,
                self._ea, self._c, tmax, wr, law.last, law.counts, law.times,
            )  # fmt: skip
            law.instants += int(counts[k])
            law.time_s += float(edges[k + 1] - edges[k])
            out[k] = y
        if not np.all(np.isfinite(y)):
            raise IntegrationError("reference RK4: non-finite state")
        self._y = y.copy()
        return out

    def _kernel_inputs(self) -> KernelInputs:
        """The robot and model as the compiled kernel takes them (contiguous float copies)."""
        cached = getattr(self, "_kernel_cache", None)
        if cached is None:
            cached = self._kernel_cache = kernel_inputs(self.model)
        return cached

    def state(self) -> Array:
        """(13,) current reference state."""
        return self._y.copy()

    def cable_lengths(self) -> Array:
        """(n,) cable lengths [m] at the current state, eq. (2)."""
        return self.robot.cable_lengths(self._y[0:3], quat_to_matrix(self._y[3:7]))

    def jacobian(self) -> Array:
        """(n, 6) Jacobian of eq. (6) at the current state, on ``[v; omega]`` in A."""
        return self.robot.jacobian(self._y[0:3], quat_to_matrix(self._y[3:7]))

    def measure(self) -> tuple[Array, Array]:
        """Lengths [m] and ``J @ [v; omega]`` [m/s] from one cable geometry at the current
        state (what :meth:`cable_lengths` and :meth:`jacobian` give, computed once)."""
        geo = self.robot.geometry(self._y[0:3], quat_to_matrix(self._y[3:7]))
        return geo.length, jacobian_from_geometry(geo) @ self._y[7:13]

    def mass_matrix(self) -> Array:
        """(6, 6) mass matrix of ``[a_G; alpha]`` in A with the cables' inertia."""
        return self.model.mass_matrix(self._y)

    def accelerations(self, tensions: Array, wrench: Array | None = None) -> Array:
        """``[a_G [m/s^2]; alpha [rad/s^2]]`` in A at the current state, cable inertia
        included."""
        return self.model.accelerations(self._y, np.asarray(tensions, dtype=float), wrench)
