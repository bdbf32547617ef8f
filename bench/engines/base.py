"""The one engine interface: load a robot, reset to a state, advance under given tensions and
a disturbance wrench, read the state back.

Everything crosses this interface in the reference layout (:mod:`cdrpm_ref.dynamics`): states
``y = [g [m], q wxyz B->A, v [m/s], omega [rad/s]]`` (13,), all in the fixed frame A; tensions
[N] in cable order; wrenches ``[F [N]; torque [N m]]`` at G in A; Jacobians acting on
``[v; omega]`` in A. Each engine converts to its own conventions once, at this boundary
(:mod:`bench.engines.conventions`).

Tensions reach :meth:`Engine.advance` already inside ``[tension_min, tension_max]``: the
runner clips them and counts the clips, in one place. An engine holds tensions and wrench
constant over one call (zero-order hold) and integrates continuously through all the output
times of that call.

An engine given elastic cables (:class:`cdrpm_ref.elastic.ElasticCables`) at construction can
instead be driven by its winches: :meth:`Engine.advance_winches` moves the unstretched lengths
l_i [m] linearly over the call, and the tensions follow the cable law of
:mod:`cdrpm_ref.elastic` inside the engine, from its own kinematics. Every evaluation of the law
at which a cable is slack or its tension clipped is counted (:attr:`Engine.slack_counts`,
:attr:`Engine.clip_counts`, out of :attr:`Engine.law_evaluations`).
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.dynamics import STATE_SIZE
from cdrpm_ref.elastic import ElasticCables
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
        #: (n,) law evaluations at which each cable was slack (``L_i <= l_i``).
        self.slack_counts = np.zeros(n, dtype=np.int64)
        #: (n,) law evaluations at which each cable's tension was clipped.
        self.clip_counts = np.zeros(n, dtype=np.int64)
        #: evaluations of the cable law (every stage or step at which the engine applies it).
        self.law_evaluations = 0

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
        times = np.atleast_1d(np.asarray(t_out, dtype=float))
        if times.ndim != 1 or times.size == 0 or not np.all(np.isfinite(times)):
            raise CdrpmError("t_out: expected a non-empty 1-D array of finite times [s]")
        if np.any(np.diff(times) <= 0) or times[0] <= self._t:
            raise CdrpmError(
                f"t_out: must increase strictly from after the current time {self._t} s"
            )
        tau = np.asarray(tensions, dtype=float)
        if tau.shape != (self.robot.n_cables,) or not np.all(np.isfinite(tau)):
            raise CdrpmError(
                f"tensions: expected {self.robot.n_cables} finite numbers, got shape {tau.shape}"
            )
        wr = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
        if wr.shape != (6,) or not np.all(np.isfinite(wr)):
            raise CdrpmError(f"wrench: expected 6 finite numbers, got shape {wr.shape}")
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
        states = self._advance_winches(times, l0, rate, wr)
        self._t = float(times[-1])
        return states

    def _count_law(self, slack: Array, clipped: Array, evaluations: int = 1) -> None:
        """Add a law evaluation's slack and clip masks (or counts) to the counters."""
        self.slack_counts += np.asarray(slack, dtype=np.int64)
        self.clip_counts += np.asarray(clipped, dtype=np.int64)
        self.law_evaluations += evaluations

    def _check_times(self, t_out: Array) -> Array:
        times = np.atleast_1d(np.asarray(t_out, dtype=float))
        if times.ndim != 1 or times.size == 0 or not np.all(np.isfinite(times)):
            raise CdrpmError("t_out: expected a non-empty 1-D array of finite times [s]")
        if np.any(np.diff(times) <= 0) or times[0] <= self._t:
            raise CdrpmError(
                f"t_out: must increase strictly from after the current time {self._t} s"
            )
        return times

    @staticmethod
    def _check_wrench(wrench: Array | None) -> Array:
        wr = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
        if wr.shape != (6,) or not np.all(np.isfinite(wr)):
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

    @abstractmethod
    def mass_matrix(self) -> Array:
        """(6, 6) mass matrix of ``[a_G; alpha]`` in A at the current state [kg, kg m^2]."""

    @abstractmethod
    def accelerations(self, tensions: Array, wrench: Array | None = None) -> Array:
        """``[a_G [m/s^2]; alpha [rad/s^2]]`` in A at the current state under tensions [N]
        and a disturbance wrench ``[F; torque]`` at G in A [N; N m]."""
