"""The one engine interface: load a robot, reset to a state, advance under given tensions and
a disturbance wrench, read the state back.

Everything crosses this interface in the reference layout (:mod:`cdrpm_ref.rigid.dynamics`): states
``y = [g [m], q wxyz B->A, v [m/s], omega [rad/s]]`` (13,), all in the fixed frame A; tensions
[N] in cable order; wrenches ``[F [N]; torque [N m]]`` at G in A; Jacobians acting on
``[v; omega]`` in A. Each engine converts to its own conventions once, at this boundary
(:mod:`bench.engines.conventions`).

Tensions reach :meth:`Engine.advance` already inside ``[tension_min, tension_max]``: the
runner clips them and counts the clips, in one place. An engine holds tensions and wrench
constant over one call (zero-order hold) and integrates continuously through all the output
times of that call.

An engine given elastic cables (:class:`cdrpm_ref.elasticity.law.ElasticCables`) at construction can
instead be driven by its winches: :meth:`Engine.advance_winches` moves the unstretched lengths
l_i [m] linearly over the call, and the tensions follow the cable law of
:mod:`cdrpm_ref.elasticity.law` inside the engine, from its own kinematics. Every engine counts the
law the same way, at the end of each of its steps (:attr:`Engine.law_counts`, a
:class:`cdrpm_ref.elasticity.law.LawCounts`: slack and clip events and times per cable), and
:meth:`Engine.winch_tensions` reads the tensions at its current state, as a force sensor at
each winch would.
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.elasticity.law import ElasticCables, LawCounts, LawResult
from cdrpm_ref.rigid.dynamics import STATE_SIZE
from cdrpm_ref.rotation import Array

SettingValue = str | float


@dataclass(frozen=True)
class Choice:
    """A setting that takes one of a few names.

    Attributes:
        default: value used when the scenario sets nothing.
        choices: the accepted values.
        doc: one line for the report and the schema.
    """

    default: str
    choices: tuple[str, ...]
    doc: str = ""

    def check(self, value: object) -> str:
        """The value if it is one of the choices, else :class:`CdrpmError` saying why."""
        if not isinstance(value, str) or value not in self.choices:
            raise CdrpmError(f"{value!r}, expected one of {', '.join(self.choices)}")
        return value


@dataclass(frozen=True)
class Positive:
    """A setting that is a finite number > 0 (a tolerance or a time step).

    Attributes:
        default: value used when the scenario sets nothing.
        unit: its unit, for messages and the report.
        doc: one line for the report and the schema.
    """

    default: float
    unit: str = ""
    doc: str = ""

    def check(self, value: object) -> float:
        """The value as a float if finite and > 0, else :class:`CdrpmError` saying why."""
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise CdrpmError(f"{value!r}, expected a number")
        number = float(value)
        if not (math.isfinite(number) and number > 0):
            unit = f" {self.unit}" if self.unit else ""
            raise CdrpmError(f"{number:g}{unit}, must be finite and > 0")
        return number


Setting = Choice | Positive


class SettingError(CdrpmError):
    """An unknown or bad engine setting.

    Attributes:
        engine: the engine's name.
        key: the setting at fault.
        problem: what is wrong with it.
    """

    def __init__(self, engine: str, key: str, problem: str) -> None:
        self.engine = engine
        self.key = key
        self.problem = problem
        super().__init__(f"{engine}.{key}: {problem}")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.engine, self.key, self.problem))


def resolve_settings(
    engine: str, schema: Mapping[str, Setting], given: Mapping[str, object] | None
) -> dict[str, SettingValue]:
    """Defaults overridden by the given settings, each checked against the schema.

    Args:
        engine: engine name, for messages.
        schema: accepted keys and their types.
        given: the scenario's settings for this engine, or None.

    Returns:
        Every key of the schema with its effective value.

    Raises:
        SettingError: an unknown key or a bad value; the message names the engine and the key.
    """
    given = {} if given is None else dict(given)
    for key in given:
        if key not in schema:
            raise SettingError(engine, key, f"unknown setting, expected some of {sorted(schema)}")
    out: dict[str, SettingValue] = {}
    for key, spec in schema.items():
        try:
            out[key] = spec.check(given.get(key, spec.default))
        except CdrpmError as exc:
            raise SettingError(engine, key, str(exc)) from None
    return out


class Engine(ABC):
    """A simulator of the platform under cable tensions, behind one small interface.

    Subclasses set :attr:`name`, :attr:`SETTINGS` and :attr:`cable_mass`, override
    :meth:`fixed_step` when some settings make them step at a fixed rate, and implement the
    abstract methods; the public methods here check shapes and times once for all engines.

    Args:
        robot: the robot (geometry [m], mass [kg], inertia [kg m^2], limits [N]).
        gravity: (3,) gravitational acceleration in A [m/s^2].
        settings: engine settings (see each engine's :attr:`SETTINGS`); None for defaults.
        cables: elastic cables (EA [N], c [N s/m]) for :meth:`advance_winches`; None for
            rigid cables driven by tensions only.

    Raises:
        CdrpmError: an unknown setting key or a bad value, or gravity not 3 finite numbers.
    """

    #: Engine name, as in the registry.
    name: ClassVar[str] = ""
    #: Accepted settings and their defaults (validation grade).
    SETTINGS: ClassVar[Mapping[str, Setting]] = {}
    #: Whether the engine models the cables' mass (``Robot.cable_density``).
    cable_mass: ClassVar[bool] = False

    def __init__(
        self,
        robot: Robot,
        gravity: Array,
        settings: Mapping[str, object] | None = None,
        cables: ElasticCables | None = None,
    ) -> None:
        g = np.array(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise CdrpmError(f"gravity: expected 3 finite numbers, got {gravity!r}")
        self.robot = robot
        self.gravity = g
        self.settings: dict[str, SettingValue] = self.resolve(settings)
        self._t = 0.0
        self.cables = cables
        n = robot.n_cables
        if cables is not None:
            self._ea, self._c = cables.per_cable(n)
        #: the cable law counted at the end of every step of :meth:`advance_winches`.
        self.law_counts = LawCounts(n)

    # --------------------------------------------------------------- settings
    @classmethod
    def resolve(cls, settings: Mapping[str, object] | None = None) -> dict[str, SettingValue]:
        """This engine's settings: :attr:`SETTINGS`' defaults overridden by ``settings``.

        Raises:
            SettingError: an unknown key or a bad value.
        """
        return resolve_settings(cls.name, cls.SETTINGS, settings)

    @classmethod
    def fixed_step(cls, settings: Mapping[str, object] | None = None) -> float | None:
        """The fixed step [s] (the ``timestep`` setting) this engine advances by under these
        settings, or None when it adapts its step (then any output interval is reachable).

        Every output interval of :meth:`advance` must then be a whole number of steps; the
        scenario loader checks its grids against it. This default is for adaptive engines.

        Raises:
            SettingError: an unknown key or a bad value.
        """
        cls.resolve(settings)
        return None

    # ----------------------------------------------------------------- public
    @property
    def time(self) -> float:
        """Current simulation time [s]."""
        return self._t

    def reset(self, t: float, state: Array) -> None:
        """Put the platform in a state at a time.

        Args:
            t: time [s].
            state: (13,) reference state; the quaternion is normalised here.
        """
        y = np.array(state, dtype=float)
        if y.shape != (STATE_SIZE,) or not np.all(np.isfinite(y)):
            raise CdrpmError(f"state: expected {STATE_SIZE} finite numbers, got shape {y.shape}")
        norm = float(np.linalg.norm(y[3:7]))
        if norm < 1e-12:
            raise CdrpmError("state: the quaternion is zero")
        y[3:7] /= norm
        self._t = float(t)
        self.law_counts.restart()
        self._reset(y)

    def advance(self, t_out: Array, tensions: Array, wrench: Array | None = None) -> Array:
        """Integrate to each output time under constant inputs.

        Args:
            t_out: (k,) strictly increasing absolute times [s], all after :attr:`time`.
            tensions: (n,) cable tensions [N], already within the robot's limits.
            wrench: (6,) disturbance ``[F [N]; torque [N m]]`` at G in A; zero if None.

        Returns:
            (k, 13) reference states at ``t_out``; the engine ends at ``t_out[-1]``.
        """
        times = self._check_times(t_out)
        tau = np.asarray(tensions, dtype=float)
        if tau.shape != (self.robot.n_cables,) or not np.isfinite(tau).all():
            raise CdrpmError(
                f"tensions: expected {self.robot.n_cables} finite numbers, got shape {tau.shape}"
            )
        wr = self._check_wrench(wrench)
        states = self._advance(times, tau, wr)
        self._t = float(times[-1])
        return states

    def advance_winches(
        self,
        t_out: Array,
        lengths_start: Array,
        lengths_rate: Array,
        wrench: Array | None = None,
    ) -> Array:
        """Integrate to each output time with the winches paying out ``l(t) = lengths_start +
        lengths_rate (t - time)`` [m] and the tensions following the cable law.

        Args:
            t_out: (k,) strictly increasing absolute times [s], all after :attr:`time`.
            lengths_start: (n,) unstretched lengths l_i at :attr:`time` [m], each > 0.
            lengths_rate: (n,) dl_i/dt [m/s], constant over the call.
            wrench: (6,) disturbance at G in A [N; N m]; zero if None.

        Returns:
            (k, 13) reference states at ``t_out``.

        Raises:
            CdrpmError: the engine has no elastic cables, or bad inputs.
        """
        if self.cables is None:
            raise CdrpmError(f"{self.name}: winch lengths need elastic cables (cable_stiffness)")
        times = self._check_times(t_out)
        n = self.robot.n_cables
        l0 = np.asarray(lengths_start, dtype=float)
        rate = np.asarray(lengths_rate, dtype=float)
        if l0.shape != (n,) or rate.shape != (n,) or not np.all(np.isfinite(l0 + rate)):
            raise CdrpmError(f"unstretched_lengths: expected {n} finite lengths and rates")
        if np.any(l0 <= 0) or np.any(l0 + rate * (times[-1] - self._t) <= 0):
            raise CdrpmError("unstretched_lengths: every length must stay > 0 m")
        wr = self._check_wrench(wrench)
        if not self.law_counts.started:
            now = self._winch_law(l0, rate)
            self.law_counts.start(now.slack, now.clipped)
        states = self._advance_winches(times, l0, rate, wr)
        self._t = float(times[-1])
        return states

    def winch_tensions(self, lengths: Array, rates: Array) -> Array:
        """(n,) tensions [N] of the cable law at the current state with the winches at
        ``lengths`` (n,) [m] moving at ``rates`` (n,) [m/s]: what a force sensor at each winch
        reads, from this engine's own state and kinematics.

        Raises:
            CdrpmError: the engine has no elastic cables, or bad inputs.
        """
        if self.cables is None:
            raise CdrpmError(f"{self.name}: winch tensions need elastic cables (cable_stiffness)")
        n = self.robot.n_cables
        l0 = np.asarray(lengths, dtype=float)
        rate = np.asarray(rates, dtype=float)
        if l0.shape != (n,) or rate.shape != (n,) or not np.all(np.isfinite(l0 + rate)):
            raise CdrpmError(f"unstretched_lengths: expected {n} finite lengths and rates")
        if np.any(l0 <= 0):
            raise CdrpmError("unstretched_lengths: every length must be > 0 m")
        return self._winch_law(l0, rate).tensions

    def _winch_law(self, lengths: Array, rates: Array) -> LawResult:
        """The law at the current state for winch lengths (n,) [m] and rates (n,) [m/s]; inputs
        already checked."""
        raise CdrpmError(f"{self.name}: this engine cannot be driven by winch lengths")

    def _check_times(self, t_out: Array) -> Array:
        """``t_out`` as a 1-D float array, checked: finite, increasing strictly from after
        :attr:`time` (no diff for one output time, the closed loops' case)."""
        times = np.atleast_1d(np.asarray(t_out, dtype=float))
        if times.ndim != 1 or times.size == 0 or not np.isfinite(times).all():
            raise CdrpmError("t_out: expected a non-empty 1-D array of finite times [s]")
        if times[0] <= self._t or (times.size > 1 and (np.diff(times) <= 0).any()):
            raise CdrpmError(
                f"t_out: must increase strictly from after the current time {self._t} s"
            )
        return times

    @staticmethod
    def _check_wrench(wrench: Array | None) -> Array:
        wr = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
        if wr.shape != (6,) or not np.isfinite(wr).all():
            raise CdrpmError(f"wrench: expected 6 finite numbers, got shape {wr.shape}")
        return wr

    def _advance_winches(
        self, t_out: Array, lengths_start: Array, lengths_rate: Array, wrench: Array
    ) -> Array:
        """Integrate through ``t_out`` under the elastic law; inputs already checked."""
        raise CdrpmError(f"{self.name}: this engine cannot be driven by winch lengths")

    # ------------------------------------------------------------- abstract
    @abstractmethod
    def _reset(self, state: Array) -> None:
        """Load a checked, normalised reference state; :attr:`time` is already set."""

    @abstractmethod
    def _advance(self, t_out: Array, tensions: Array, wrench: Array) -> Array:
        """Integrate from :attr:`time` through ``t_out``; inputs already checked."""

    @abstractmethod
    def state(self) -> Array:
        """(13,) current reference state."""

    @abstractmethod
    def cable_lengths(self) -> Array:
        """(n,) cable lengths [m] at the current state, as the engine computes them."""

    @abstractmethod
    def jacobian(self) -> Array:
        """(n, 6) Jacobian at the current state: ``dL/dt = J @ [v; omega]``, both in A."""

    def measure(self) -> tuple[Array, Array]:
        """(n,) cable lengths [m] and (n,) their rates [m/s] at the current state, as the
        engine computes them: what a controller's encoders read. By default
        :meth:`cable_lengths` and ``jacobian() @ [v; omega]``."""
        return self.cable_lengths(), self.jacobian() @ self.state()[7:13]

    @abstractmethod
    def mass_matrix(self) -> Array:
        """(6, 6) mass matrix of ``[a_G; alpha]`` in A at the current state [kg, kg m^2]."""

    @abstractmethod
    def accelerations(self, tensions: Array, wrench: Array | None = None) -> Array:
        """``[a_G [m/s^2]; alpha [rad/s^2]]`` in A at the current state under tensions [N]
        and a disturbance wrench ``[F; torque]`` at G in A [N; N m]."""


def count_grid(t0: float, t_end: float, step: float) -> Array:
    """The counting instants ``t0 + k step`` (k = 1, 2, ...) up to ``t_end`` [s] (to 1e-9 of a
    step): the fixed grid on which an adaptive method counts the cable law."""
    count = int(np.floor((t_end - t0) / step + 1e-9))
    return np.asarray(t0 + step * np.arange(1, count + 1))


def dop853_counted(
    fun: Callable[[float, Array], Array],
    t0: float,
    y0: Array,
    t_out: Array,
    rtol: float,
    atol: float,
    count_step: float,
    count: Callable[[float, Array, float], None],
) -> tuple[Array, int]:
    """DOP853 (scipy) from ``(t0 [s], y0)`` through the output times ``t_out`` [s], calling
    ``count(t, y, count_step)`` at every instant ``t0 + k count_step`` [s] of the counting
    grid (:func:`count_grid`).

    The steps and outputs are those of ``solve_ivp(fun, (t0, t_out[-1]), y0, "DOP853",
    t_eval=t_out, rtol=rtol, atol=atol)``, to the bit: the same solver, the outputs from each
    step's dense output. The states at the counting instants are the cubic Hermite
    interpolant of the step holding them (its two ends and their derivatives, fourth order,
    at no further evaluation of ``fun``).

    Returns:
        The states (k, len(y0)) at ``t_out`` and the number of right-hand-side evaluations.

    Raises:
        IntegrationError: the solver failed.
    """
    from scipy.integrate import DOP853

    from cdrpm_ref import IntegrationError

    solver = DOP853(fun, float(t0), np.asarray(y0, dtype=float), float(t_out[-1]), rtol=rtol,
                    atol=atol)  # fmt: skip
    grid = count_grid(float(t0), float(t_out[-1]), count_step)
    out = np.empty((t_out.size, np.size(y0)))
    done = counted = 0
    y_old, f_old = solver.y.copy(), solver.f.copy()
    while solver.status == "running":
        message = solver.step()
        if solver.status == "failed":
            raise IntegrationError(f"DOP853: {message}")
        t, t_old = float(solver.t), float(solver.t_old)
        upto = int(np.searchsorted(t_out, t, side="right"))
        if upto > done:
            out[done:upto] = solver.dense_output()(t_out[done:upto]).T
            done = upto
        last = solver.status == "finished"
        reach = grid.size if last else int(np.searchsorted(grid, t, side="right"))
        if reach > counted:
            h = t - t_old
            x = ((grid[counted:reach] - t_old) / h)[:, None]
            states = (
                (1 + 2 * x) * (1 - x) ** 2 * y_old
                + x * (1 - x) ** 2 * h * f_old
                + x**2 * (3 - 2 * x) * solver.y
                - x**2 * (1 - x) * h * solver.f
            )
            for t_k, y_k in zip(grid[counted:reach], states, strict=True):
                count(float(t_k), y_k, count_step)
            counted = reach
        y_old, f_old = solver.y.copy(), solver.f.copy()
    return out, int(solver.nfev)
