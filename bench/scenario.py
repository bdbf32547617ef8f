"""Scenario schema: one TOML file under ``bench/scenarios/`` drives every engine.

:func:`load_scenario` reads a file, checks every key (unknown keys are errors, at any level),
applies the defaults and returns a frozen :class:`Scenario` with the robot already built. The
keys, their units and their defaults are documented once, in ``docs/scenarios.md``; the field
docstrings below repeat the units.

Frames and units follow :mod:`cdrpm_ref`: A is the fixed frame, B the platform frame at the
centre of mass G; SI units and radians throughout. A scenario's id comes from its path relative
to :data:`SCENARIO_ROOT`: ``pd/figure8.toml`` -> ``pd.figure8``.

Every problem is raised as a :class:`ScenarioError` whose one-line message names the file and
the dotted key, e.g. ``bench/scenarios/pd/x.toml: open_loop.tensions: 7 values, expected 8``.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cdrpm_ref.dynamics import make_state
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.robot import PAIRINGS, Robot
from cdrpm_ref.rotation import Array, rotvec_to_quat

#: The folder of the shipped scenarios; ids are paths relative to it.
SCENARIO_ROOT: Path = Path(__file__).resolve().parent / "scenarios"

#: Scenario kinds.
KINDS: tuple[str, ...] = ("open_loop", "pd", "tolerance")

#: Engines a scenario may name, in the default order.
ENGINES: tuple[str, ...] = ("reference", "mujoco", "pinocchio")

#: Validation-grade defaults of every engine's settings table ``[engines.<name>]``.
ENGINE_DEFAULTS: dict[str, dict[str, Any]] = {
    "reference": {
        "method": "DOP853",
        "rtol": 1e-10,
        "atol": 1e-12,
        "timestep": 1e-4,
        "cable_model": "stretching",
    },
    "mujoco": {"integrator": "RK4", "timestep": 1e-4},
    "pinocchio": {
        "method": "DOP853",
        "rtol": 1e-10,
        "atol": 1e-12,
        "timestep": 1e-4,
    },
}

#: Allowed values of the engines' string settings.
_ENGINE_CHOICES: dict[str, dict[str, tuple[str, ...]]] = {
    "reference": {
        "method": ("DOP853", "RK4", "IDA"),
        "cable_model": ("stretching", "inextensible"),
    },
    "mujoco": {"integrator": ("RK4", "Euler", "implicit", "implicitfast")},
    "pinocchio": {"method": ("DOP853", "RK4")},
}

#: The 1-2-5 series from 1e-6 m to 5e-2 m: the default tolerance-sphere radii [m].
DEFAULT_RADII: tuple[float, ...] = tuple(
    m * 10.0**e for e in range(-6, -1) for m in (1.0, 2.0, 5.0)
)

#: 0.005 degree [rad], the paper's orientation precision target.
PAPER_ORIENTATION_TARGET = math.radians(0.005)

_TRAJECTORY_TYPES = ("sinusoid",)
_RAMPS = ("septic", "quintic")
#: Smoothstep polynomials on u in [0, 1], coefficients lowest power first.
_RAMP_POLYNOMIALS: dict[str, np.polynomial.Polynomial] = {
    # 35u^4 - 84u^5 + 70u^6 - 20u^7: first three derivatives vanish at both ends (C3)
    "septic": np.polynomial.Polynomial([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0]),
    # 10u^3 - 15u^4 + 6u^5: first two derivatives vanish at both ends (C2)
    "quintic": np.polynomial.Polynomial([0.0, 0.0, 0.0, 10.0, -15.0, 6.0]),
}
_REQUIRED: Any = object()
_TOP_KEYS = (
    "kind",
    "description",
    "engines",
    "gravity",
    "robot",
    "initial",
    "disturbance",
    "open_loop",
    "time",
    "comparison",
    "pd",
    "trajectory",
    "tolerance",
    "allow_large",
)
_ROBOT_KEYS = (
    "preset",
    "pairing",
    "frame_anchors",
    "platform_anchors",
    "mass",
    "inertia",
    "cable_density",
    "tension_min",
    "tension_max",
    "name",
)


class ScenarioError(CdrpmError):
    """A scenario file is missing, is not TOML, or breaks the schema.

    Attributes:
        file: the file as shown in the message.
        key: the dotted key at fault (``"open_loop.tensions"``), or None for the whole file.
        problem: what is wrong with it.
    """

    def __init__(self, file: str | Path, key: str | None, problem: str) -> None:
        self.file = str(file)
        self.key = key
        self.problem = problem
        where = f"{self.file}: {key}: " if key else f"{self.file}: "
        super().__init__(where + problem)

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.file, self.key, self.problem))


# ============================================================================ dataclasses
@dataclass(frozen=True)
class TimeGrid:
    """The output grid ``t = 0, sample_dt, ..., duration`` (inclusive).

    Attributes:
        duration: length of the run [s], a whole number of ``sample_dt``.
        sample_dt: spacing of the output samples [s].
    """

    duration: float
    sample_dt: float

    @property
    def n_samples(self) -> int:
        """Number of output samples, both ends included."""
        return int(round(self.duration / self.sample_dt)) + 1

    def times(self) -> Array:
        """(n_samples,) sample times [s], exactly ``k * sample_dt``, the last one ``duration``."""
        t = np.arange(self.n_samples, dtype=float) * self.sample_dt
        t[-1] = self.duration
        return t


@dataclass(frozen=True)
class Comparison:
    """How an engine's trajectory is compared with the reference's.

    Attributes:
        position_tolerance: largest allowed ``|g_engine - g_reference|`` [m] over the compared
            samples.
        orientation_tolerance: largest allowed rotation angle between the two orientations
            [rad] over the compared samples.
        compare_until: only samples with ``t <= compare_until`` [s] are compared (for unstable
            equilibria, where roundoff grows exponentially); the run itself lasts ``duration``.
        massless_reference: when the robot's cable density is > 0, engines that carry no cable
            mass are compared with a reference run of the same scenario with
            ``robot.cable_density = 0`` for the plant (the controller keeps its model).
    """

    position_tolerance: float
    orientation_tolerance: float
    compare_until: float
    massless_reference: bool


@dataclass(frozen=True)
class PdController:
    """The paper's joint-space decentralized PD, one loop per cable, zero-order hold.

    ``tau = clip(tau_ff + kp (L - L_d) + kd (dL/dt - dL_d/dt), tension_min, tension_max)``,
    with ``L, dL/dt`` the plant's cable lengths [m] and rates [m/s] at the control instant and
    ``L_d, dL_d/dt`` those of the desired pose from the controller's robot model.

    Attributes:
        kp: proportional gain [N/m], the same for every cable.
        kd: derivative gain [N s/m].
        control_rate: rate of the zero-order hold [Hz]; tensions are constant in between.
        feedforward: ``"inverse_dynamics"`` (tau_ff distributes, at the desired pose, the
            wrench the cables must give for the desired motion: inertia and gravity, not the
            disturbance) or ``"none"`` (tau_ff = ``pretension`` in every cable).
        force_distribution: ``"qp"``, ``"closed_form"`` or ``"improved_closed_form"``.
        pretension: tension the distribution stays nearest to [N] (tau_m of the closed form).
        position_error_bound: largest allowed tracking error ``|g - g_d|`` [m], or None.
        orientation_error_bound: largest allowed orientation tracking error [rad], or None.
    """

    kp: float
    kd: float
    control_rate: float
    feedforward: str
    force_distribution: str
    pretension: float
    position_error_bound: float | None
    orientation_error_bound: float | None

    @property
    def control_period(self) -> float:
        """Zero-order-hold period ``1 / control_rate`` [s]."""
        return 1.0 / self.control_rate


@functools.lru_cache(maxsize=16)
def _ramp_derivative(ramp: str, order: int) -> np.polynomial.Polynomial:
    """The ``order``-th derivative of a ramp polynomial in u = t / ramp_time (cached: the
    controller asks for it at every control instant)."""
    return _RAMP_POLYNOMIALS[ramp].deriv(order) if order else _RAMP_POLYNOMIALS[ramp]


@dataclass(frozen=True)
class SinusoidTrajectory:
    """Desired pose, per component ``k`` of ``x = [x, y, z, rx, ry, rz]``:

    ``x_k(t) = centre_k + r(t) * amplitude_k * sin(2 pi frequency_k t + phase_k)``,

    with ``r(t) = S(t / ramp_time)`` for ``t < ramp_time`` and 1 after, ``S`` the septic
    (C3) or quintic (C2) smoothstep. Position components are of G in A [m]; rotation components
    form the rotation vector [rad] of B relative to A (``R_d = exp(skew(x[3:6]))``).

    Attributes:
        type: ``"sinusoid"``.
        centre: (6,) ``[m, m, m, rad, rad, rad]``, the pose at ``t = 0``.
        amplitude: (6,) ``[m, m, m, rad, rad, rad]``.
        frequency: (6,) [Hz], >= 0.
        phase: (6,) [rad].
        ramp: ``"septic"`` or ``"quintic"``.
        ramp_time: length of the blend [s], > 0.
    """

    type: str
    centre: Array
    amplitude: Array
    frequency: Array
    phase: Array
    ramp: str
    ramp_time: float

    def _ramp(self, t: Array, order: int) -> Array:
        poly = _ramp_derivative(self.ramp, order)
        u = np.clip(t / self.ramp_time, 0.0, 1.0)
        inside = poly(u) / self.ramp_time**order
        after = 1.0 if order == 0 else 0.0
        return np.where(t < self.ramp_time, inside, after)

    def components(self, t: float | Array, order: int = 0) -> Array:
        """The ``order``-th time derivative (0 to 3) of ``x(t)``.

        Args:
            t: time [s], a scalar or an (N,) array.
            order: 0 pose, 1 velocity, 2 acceleration, 3 jerk.

        Returns:
            (6,) or (N, 6) array, ``[m, m, m, rad, rad, rad] / s^order``. The rotation part is
            the derivative of the rotation vector, not the angular velocity.
        """
        if order not in (0, 1, 2, 3):
            raise CdrpmError(f"order: {order}, expected 0, 1, 2 or 3")
        tt = np.asarray(t, dtype=float)[..., None]
        w = 2.0 * np.pi * self.frequency
        out = np.zeros(np.broadcast_shapes(tt.shape, (6,)))
        for j in range(order + 1):
            m = order - j
            wave = self.amplitude * w**m * np.sin(w * tt + self.phase + m * np.pi / 2.0)
            out += math.comb(order, j) * self._ramp(tt, j) * wave
        if order == 0:
            out += self.centre
        return out


@dataclass(frozen=True)
class ToleranceStudy:
    """The assembly-tolerance study of the paper's section IV (allowed tolerance sphere).

    Attributes:
        mode: ``"assembly"`` (plant anchors displaced, controller nominal), ``"model"``
            (plant nominal, controller's model displaced) or ``"directions"`` (the plant's
            tensions act along the displaced cable directions while its lengths, measured
            by the controller, stay the nominal geometry's; controller nominal).
        samples: random draws per radius.
        seed: seed of ``np.random.default_rng``.
        radii_fixed: (k,) increasing radii r_ATS of the frame anchors' ball [m].
        radii_moving: (m,) increasing radii s_ATS of the platform anchors' ball [m].
        which: anchor sets studied, from ``"fixed"``, ``"moving"``, ``"both"``.
        target_position_error: precision to retain [m] (paper: 0.015 mm).
        target_orientation_error: precision to retain [rad] (paper: 0.005 degree).
        percentile: statistic over the samples, a percentile in (0, 100].
        error_reference: which error the ATS search bounds: ``"nominal"`` (the induced
            error, against the closed loop with unperturbed anchors; the default) or
            ``"desired"`` (the tracking error, against the desired pose). Both are reported.
        error_window_start: the error is the max over ``t >= error_window_start`` [s].
        paper_ats_fixed: the paper's r_ATS [m] for the report to compare with, or None.
        paper_ats_moving: the paper's s_ATS [m], or None.
    """

    mode: str
    samples: int
    seed: int
    radii_fixed: Array
    radii_moving: Array
    which: tuple[str, ...]
    target_position_error: float
    target_orientation_error: float
    percentile: float
    error_reference: str
    error_window_start: float
    paper_ats_fixed: float | None
    paper_ats_moving: float | None


@dataclass(frozen=True)
class Scenario:
    """One validated scenario file.

    Attributes:
        id: dotted id from the path (``pd/circle_xy.toml`` -> ``"pd.circle_xy"``).
        path: the file.
        kind: ``"open_loop"``, ``"pd"`` or ``"tolerance"``.
        description: one or two sentences for the report.
        engines: engines that run it, in order.
        gravity: (3,) gravitational acceleration in A [m/s^2].
        robot: the robot, built and validated (nominal geometry for tolerance studies).
        position: (3,) initial position of G in A [m].
        rotation_vector: (3,) initial orientation, axis times angle [rad], B relative to A.
        velocity: (3,) initial velocity of G in A [m/s].
        angular_velocity: (3,) initial angular velocity in A [rad/s].
        disturbance: (6,) constant disturbance wrench ``[F_D; tau_D]`` at G in A [N; N m].
        tensions: (n,) constant open-loop tensions [N], or None unless kind is open_loop.
        time: the output grid.
        engine_settings: settings of every known engine (defaults filled in), by name.
        comparison: tolerances of the engine-versus-reference comparison.
        pd: the controller (pd and tolerance kinds), else None.
        trajectory: the desired trajectory (pd and tolerance kinds), else None.
        tolerance: the tolerance study (tolerance kind), else None.
        allow_large: raise the size limits of :mod:`bench.limits` to their large values.
    """

    id: str
    path: Path
    kind: str
    description: str
    engines: tuple[str, ...]
    gravity: Array
    robot: Robot
    position: Array
    rotation_vector: Array
    velocity: Array
    angular_velocity: Array
    disturbance: Array
    tensions: Array | None
    time: TimeGrid
    engine_settings: dict[str, dict[str, Any]]
    comparison: Comparison
    pd: PdController | None = None
    trajectory: SinusoidTrajectory | None = None
    tolerance: ToleranceStudy | None = None
    allow_large: bool = False

    def initial_state(self) -> Array:
        """(13,) state ``[g [m], q wxyz (B -> A), v [m/s], omega [rad/s]]``, all in A."""
        return make_state(
            self.position,
            rotvec_to_quat(self.rotation_vector),
            self.velocity,
            self.angular_velocity,
        )

    @property
    def cable_model(self) -> str:
        """The reference engine's cable model, ``"stretching"`` or ``"inextensible"``."""
        return str(self.engine_settings["reference"]["cable_model"])


# ================================================================================ reading
def _kind_of(value: object) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "a list"
    return f"{value!r}"


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


class _Table:
    """A TOML table being read: knows its file and dotted name, rejects leftover keys."""

    def __init__(self, file: str, name: str, data: dict[str, Any]) -> None:
        self.file = file
        self.name = name
        self.data = data
        self.used: set[str] = set()

    def key(self, k: str) -> str:
        return f"{self.name}.{k}" if self.name else k

    def error(self, k: str | None, problem: str) -> ScenarioError:
        return ScenarioError(self.file, self.key(k) if k is not None else self.name, problem)

    def has(self, k: str) -> bool:
        return k in self.data

    def _get(self, k: str, default: Any) -> Any:
        self.used.add(k)
        if k in self.data:
            return self.data[k]
        if default is _REQUIRED:
            raise self.error(k, "missing")
        return default

    def expect(self, *known: str) -> None:
        """Reject any key not in ``known`` now, before reading (so that a misspelt key is
        reported as such, not as the correct key missing)."""
        for k in self.data:
            if k not in known:
                close = difflib.get_close_matches(k, known, n=1)
                hint = (
                    f"did you mean {close[0]!r}?"
                    if close
                    else "expected " + (", ".join(sorted(known)) or "no keys")
                )
                raise self.error(k, f"unknown key ({hint})")

    def finish(self) -> None:
        """Reject keys that were not read (a safety net behind :meth:`expect`)."""
        self.expect(*self.used)

    def forbid(self, k: str, why: str) -> None:
        """Reject key ``k`` if present (a table or key that does not apply)."""
        self.used.add(k)
        if k in self.data:
            raise self.error(k, why)

    # ------------------------------------------------------------------ typed getters
    def table(self, k: str, required: bool = False) -> _Table:
        value = self._get(k, _REQUIRED if required else {})
        if not isinstance(value, dict):
            raise self.error(k, f"{_kind_of(value)}, expected a table")
        return _Table(self.file, self.key(k), value)

    def number(
        self,
        k: str,
        default: Any = _REQUIRED,
        *,
        minimum: float | None = None,
        positive: bool = False,
        unit: str = "",
    ) -> Any:
        value = self._get(k, default)
        if value is None and default is None:
            return None
        return self._check_number(k, value, minimum, positive, unit)

    def _check_number(
        self,
        k: str,
        value: object,
        minimum: float | None = None,
        positive: bool = False,
        unit: str = "",
    ) -> float:
        if not _is_number(value):
            raise self.error(k, f"{_kind_of(value)}, expected a number")
        x = float(value)  # type: ignore[arg-type]
        if not math.isfinite(x):
            raise self.error(k, f"{x}, expected a finite number")
        u = f" {unit}" if unit else ""
        if positive and not x > 0:
            raise self.error(k, f"{x:g}{u}, must be > 0")
        if minimum is not None and x < minimum:
            raise self.error(k, f"{x:g}{u}, must be >= {minimum:g}")
        return x

    def integer(self, k: str, default: Any = _REQUIRED, *, minimum: int | None = None) -> int:
        value = self._get(k, default)
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.error(k, f"{_kind_of(value)}, expected an integer")
        if minimum is not None and value < minimum:
            raise self.error(k, f"{value}, must be >= {minimum}")
        return int(value)

    def string(self, k: str, default: Any = _REQUIRED, choices: Iterable[str] = ()) -> str:
        value = self._get(k, default)
        if not isinstance(value, str):
            raise self.error(k, f"{_kind_of(value)}, expected a string")
        options = tuple(choices)
        if options and value not in options:
            raise self.error(k, f"{value!r}, expected one of {', '.join(options)}")
        return value

    def boolean(self, k: str, default: Any = _REQUIRED) -> bool:
        value = self._get(k, default)
        if not isinstance(value, bool):
            raise self.error(k, f"{_kind_of(value)}, expected true or false")
        return value

    def numbers(self, k: str, value: object, length: int | None = None) -> Array:
        """A list of numbers (already fetched) as a float array, checking its length."""
        if not isinstance(value, list):
            raise self.error(k, f"{_kind_of(value)}, expected a list of numbers")
        if length is not None and len(value) != length:
            raise self.error(k, f"{len(value)} values, expected {length}")
        for i, item in enumerate(value):
            self._check_number(f"{k}[{i}]", item)
        return np.array(value, dtype=float)

    def vector(self, k: str, length: int | None = None, default: Any = _REQUIRED) -> Array:
        value = self._get(k, default)
        if isinstance(value, np.ndarray):
            return value.astype(float)
        return self.numbers(k, value, length)

    def rows(self, k: str, width: int) -> Array:
        """A list of rows of ``width`` numbers as an (n, width) array."""
        value = self._get(k, _REQUIRED)
        if not isinstance(value, list) or not value:
            raise self.error(k, f"{_kind_of(value)}, expected a list of {width}-vectors")
        return np.array(
            [self.numbers(f"{k}[{i}]", row, width) for i, row in enumerate(value)], dtype=float
        )

    def choices(
        self, k: str, options: tuple[str, ...], default: tuple[str, ...]
    ) -> tuple[str, ...]:
        """A non-empty list of distinct strings, each one of ``options``."""
        value = self._get(k, list(default))
        if not isinstance(value, list) or not value:
            raise self.error(k, f"{_kind_of(value)}, expected a non-empty list of strings")
        for i, item in enumerate(value):
            if not isinstance(item, str) or item not in options:
                raise self.error(
                    f"{k}[{i}]", f"{_kind_of(item)}, expected one of {', '.join(options)}"
                )
        if len(set(value)) != len(value):
            raise self.error(k, "repeats a value")
        return tuple(value)


def _whole_multiple(big: float, small: float) -> bool:
    """True when ``big / small`` is a whole number (to 1e-9 relative)."""
    ratio = big / small
    return ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) <= 1e-9 * max(1.0, ratio)


def _readonly(*arrays: Array) -> None:
    for a in arrays:
        a.setflags(write=False)


# ============================================================================== sections
def _read_engines(top: _Table) -> tuple[tuple[str, ...], dict[str, dict[str, Any]]]:
    """``engines``: a list of names, or a table of ``name -> settings table``."""
    value = top._get("engines", list(ENGINES))
    given: dict[str, dict[str, Any]] = {}
    if isinstance(value, list):
        names = top.choices("engines", ENGINES, ENGINES)
        given = {name: {} for name in names}
    elif isinstance(value, dict):
        if not value:
            raise top.error("engines", "an empty table, expected at least one engine")
        for name, settings in value.items():
            if name not in ENGINES:
                raise top.error(f"engines.{name}", f"unknown engine, expected one of {ENGINES}")
            if not isinstance(settings, dict):
                raise top.error(f"engines.{name}", f"{_kind_of(settings)}, expected a table")
            given[name] = settings
        names = tuple(value)
    else:
        raise top.error("engines", f"{_kind_of(value)}, expected a list of engine names")
    settings_out: dict[str, dict[str, Any]] = {}
    for name in ENGINES:
        table = _Table(top.file, f"engines.{name}", given.get(name, {}))
        table.expect(*ENGINE_DEFAULTS[name])
        out: dict[str, Any] = {}
        for k, default in ENGINE_DEFAULTS[name].items():
            options = _ENGINE_CHOICES[name].get(k)
            if options is not None:
                out[k] = table.string(k, default, options)
            else:
                unit = "s" if k == "timestep" else ""
                out[k] = table.number(k, default, positive=True, unit=unit)
        table.finish()
        settings_out[name] = out
    return names, settings_out


def _fixed_step(name: str, settings: dict[str, Any]) -> bool:
    """True when the engine advances with a fixed ``timestep``."""
    if name == "mujoco":
        return True
    return bool(settings.get("method") == "RK4")


def _read_robot(top: _Table) -> Robot:
    table = top.table("robot", required=True)
    table.expect(*_ROBOT_KEYS)
    preset = table.string("preset", choices=("kntu_cdrpm",)) if table.has("preset") else None
    args: dict[str, Any] = {}
    pairing: str | tuple[float, float, float] = "crossed"
    if preset is None:
        table.forbid("pairing", 'only with preset = "kntu_cdrpm"')
    elif table.has("pairing"):
        raw = table.data["pairing"]
        if isinstance(raw, list):
            signs = table.vector("pairing", 3)
            pairing = (float(signs[0]), float(signs[1]), float(signs[2]))
        else:
            pairing = table.string("pairing", choices=tuple(PAIRINGS))
    required = preset is None
    for k in ("frame_anchors", "platform_anchors"):
        if required or table.has(k):
            args[k] = table.rows(k, 3)
    if required or table.has("mass"):
        args["mass"] = table.number("mass", unit="kg")
    if required or table.has("inertia"):
        raw = table.data.get("inertia")
        if isinstance(raw, list) and raw and isinstance(raw[0], list):
            args["inertia"] = table.rows("inertia", 3)
        else:
            args["inertia"] = table.vector("inertia", 3)
    for k, unit in (("cable_density", "kg/m"), ("tension_min", "N"), ("tension_max", "N")):
        if table.has(k):
            args[k] = table.number(k, unit=unit)
    table.used.update({"cable_density", "tension_min", "tension_max"})
    if table.has("name"):
        args["name"] = table.string("name")
    table.used.add("name")
    table.finish()
    try:
        if preset == "kntu_cdrpm":
            return Robot.kntu_cdrpm(pairing, **args)
        return Robot(**args)
    except CdrpmError as exc:
        field, _, problem = str(exc).partition(": ")
        raise ScenarioError(top.file, f"robot.{field}", problem or str(exc)) from None


def _read_time(top: _Table) -> TimeGrid:
    table = top.table("time", required=True)
    table.expect("duration", "sample_dt")
    duration = table.number("duration", positive=True, unit="s")
    sample_dt = table.number("sample_dt", 1e-3, positive=True, unit="s")
    table.finish()
    if not _whole_multiple(duration, sample_dt):
        raise table.error(
            "duration", f"{duration:g} s is not a whole number of sample_dt = {sample_dt:g} s"
        )
    return TimeGrid(duration, sample_dt)


def _read_comparison(top: _Table, grid: TimeGrid) -> Comparison:
    table = top.table("comparison")
    table.expect(*(f.name for f in dataclasses.fields(Comparison)))
    comparison = Comparison(
        position_tolerance=table.number("position_tolerance", 1e-8, positive=True, unit="m"),
        orientation_tolerance=table.number(
            "orientation_tolerance", 1e-8, positive=True, unit="rad"
        ),
        compare_until=table.number("compare_until", grid.duration, positive=True, unit="s"),
        massless_reference=table.boolean("massless_reference", True),
    )
    table.finish()
    if comparison.compare_until > grid.duration * (1 + 1e-12):
        raise table.error(
            "compare_until",
            f"{comparison.compare_until:g} s, beyond time.duration = {grid.duration:g} s",
        )
    return comparison


def _read_pd(top: _Table, robot: Robot, grid: TimeGrid) -> PdController:
    table = top.table("pd", required=True)
    table.expect(*(f.name for f in dataclasses.fields(PdController)))
    pd = PdController(
        kp=table.number("kp", 3.5e4, positive=True, unit="N/m"),
        kd=table.number("kd", 300.0, minimum=0.0, unit="N s/m"),
        control_rate=table.number("control_rate", 1000.0, positive=True, unit="Hz"),
        feedforward=table.string("feedforward", "inverse_dynamics", ("inverse_dynamics", "none")),
        force_distribution=table.string(
            "force_distribution", "closed_form", ("qp", "closed_form", "improved_closed_form")
        ),
        pretension=table.number("pretension", 100.0, positive=True, unit="N"),
        position_error_bound=table.number("position_error_bound", None, positive=True, unit="m"),
        orientation_error_bound=table.number(
            "orientation_error_bound", None, positive=True, unit="rad"
        ),
    )
    table.finish()
    if not robot.tension_min < pd.pretension < robot.tension_max:
        raise table.error(
            "pretension",
            f"{pd.pretension:g} N, must lie strictly between robot.tension_min "
            f"{robot.tension_min:g} N and robot.tension_max {robot.tension_max:g} N",
        )
    if not _whole_multiple(grid.sample_dt, pd.control_period):
        raise table.error(
            "control_rate",
            f"{pd.control_rate:g} Hz: time.sample_dt = {grid.sample_dt:g} s is not a whole "
            f"number of control periods ({pd.control_period:g} s)",
        )
    return pd


def _read_trajectory(top: _Table) -> SinusoidTrajectory:
    table = top.table("trajectory", required=True)
    table.expect(*(f.name for f in dataclasses.fields(SinusoidTrajectory)))
    traj = SinusoidTrajectory(
        type=table.string("type", "sinusoid", _TRAJECTORY_TYPES),
        centre=table.vector("centre", 6, np.zeros(6)),
        amplitude=table.vector("amplitude", 6, np.zeros(6)),
        frequency=table.vector("frequency", 6, np.zeros(6)),
        phase=table.vector("phase", 6, np.zeros(6)),
        ramp=table.string("ramp", "septic", _RAMPS),
        ramp_time=table.number("ramp_time", 2.0, positive=True, unit="s"),
    )
    table.finish()
    negative = np.flatnonzero(traj.frequency < 0)
    if negative.size:
        i = int(negative[0])
        raise table.error(f"frequency[{i}]", f"{traj.frequency[i]:g} Hz, must be >= 0")
    _readonly(traj.centre, traj.amplitude, traj.frequency, traj.phase)
    return traj


def _radii(table: _Table, k: str) -> Array:
    radii = table.vector(k, None, np.array(DEFAULT_RADII))
    if radii.size == 0:
        raise table.error(k, "empty, expected at least one radius")
    if np.any(radii <= 0):
        raise table.error(k, "radii must be > 0 m")
    if np.any(np.diff(radii) <= 0):
        raise table.error(k, "radii must be strictly increasing")
    return radii


def _read_tolerance(top: _Table, grid: TimeGrid) -> ToleranceStudy:
    table = top.table("tolerance", required=True)
    table.expect(*(f.name for f in dataclasses.fields(ToleranceStudy)))
    mode = table.string("mode", "assembly", ("assembly", "model", "directions"))
    study = ToleranceStudy(
        mode=mode,
        samples=table.integer("samples", 200, minimum=1),
        seed=table.integer("seed", 0, minimum=0),
        radii_fixed=_radii(table, "radii_fixed"),
        radii_moving=_radii(table, "radii_moving"),
        which=table.choices("which", ("fixed", "moving", "both"), ("fixed", "moving")),
        target_position_error=table.number("target_position_error", 1.5e-5, positive=True),
        target_orientation_error=table.number(
            "target_orientation_error", PAPER_ORIENTATION_TARGET, positive=True
        ),
        percentile=table.number("percentile", 95.0, positive=True),
        error_reference=table.string("error_reference", "nominal", ("desired", "nominal")),
        error_window_start=table.number("error_window_start", 0.0, minimum=0.0, unit="s"),
        paper_ats_fixed=table.number("paper_ats_fixed", None, positive=True, unit="m"),
        paper_ats_moving=table.number("paper_ats_moving", None, positive=True, unit="m"),
    )
    table.finish()
    if study.percentile > 100:
        raise table.error("percentile", f"{study.percentile:g}, must be <= 100")
    if study.error_window_start >= grid.duration:
        raise table.error(
            "error_window_start",
            f"{study.error_window_start:g} s, must be < time.duration = {grid.duration:g} s",
        )
    if "both" in study.which and study.radii_fixed.size != study.radii_moving.size:
        raise table.error(
            "radii_moving",
            f"{study.radii_moving.size} values, expected {study.radii_fixed.size} like "
            'tolerance.radii_fixed (which includes "both": the radii go in pairs)',
        )
    _readonly(study.radii_fixed, study.radii_moving)
    return study


# ================================================================================ public
def scenario_id(path: str | Path) -> str:
    """Dotted id of a scenario file: its path relative to :data:`SCENARIO_ROOT` (or to the
    nearest folder named ``scenarios``) without the suffix, ``/`` replaced by ``.``; the bare
    file stem for a file elsewhere."""
    p = Path(path).resolve()
    try:
        rel = p.relative_to(SCENARIO_ROOT)
    except ValueError:
        parents = [q for q in p.parents if q.name == "scenarios"]
        rel = p.relative_to(parents[0]) if parents else Path(p.name)
    return ".".join(rel.with_suffix("").parts)


def _display(path: Path) -> str:
    """The path as shown in messages: relative to the working folder when inside it."""
    if path.is_absolute():
        try:
            return str(path.relative_to(Path.cwd()))
        except ValueError:
            return str(path)
    return str(path)


def load_scenario(path: str | Path) -> Scenario:
    """Read, validate and build one scenario file.

    Args:
        path: a ``.toml`` file following ``docs/scenarios.md``.

    Returns:
        The frozen scenario, with the robot built and every default applied.

    Raises:
        ScenarioError: the file is missing, is not TOML, or breaks the schema; the message
            names the file and the dotted key.
    """
    p = Path(path)
    file = _display(p)
    from bench.inputs import read_toml

    data = read_toml(p, file)  # UTF-8 TOML from a regular file, refused on one line otherwise
    top = _Table(file, "", data)
    top.expect(*_TOP_KEYS)

    kind = top.string("kind", choices=KINDS)
    allow_large = top.boolean("allow_large", False)
    description = top.string("description")
    if not description.strip():
        raise top.error("description", "empty")
    engines, engine_settings = _read_engines(top)
    gravity = top.vector("gravity", 3, np.array([0.0, 0.0, -9.81]))
    robot = _read_robot(top)
    grid = _read_time(top)

    for name in engines:
        settings = engine_settings[name]
        if _fixed_step(name, settings) and not _whole_multiple(
            grid.sample_dt, settings["timestep"]
        ):
            raise top.error(
                f"engines.{name}.timestep",
                f"{settings['timestep']:g} s: time.sample_dt = {grid.sample_dt:g} s is not a "
                "whole number of steps",
            )

    closed_loop = kind in ("pd", "tolerance")
    pd: PdController | None = None
    trajectory: SinusoidTrajectory | None = None
    tolerance: ToleranceStudy | None = None
    tensions: Array | None = None
    if closed_loop:
        top.forbid("open_loop", f'only for kind = "open_loop", not "{kind}"')
        trajectory = _read_trajectory(top)
        pd = _read_pd(top, robot, grid)
        for name in engines:
            settings = engine_settings[name]
            if _fixed_step(name, settings) and not _whole_multiple(
                pd.control_period, settings["timestep"]
            ):
                raise top.error(
                    f"engines.{name}.timestep",
                    f"{settings['timestep']:g} s: the control period {pd.control_period:g} s "
                    "(pd.control_rate) is not a whole number of steps",
                )
    else:
        for k in ("pd", "trajectory"):
            top.forbid(k, 'only for kind = "pd" or "tolerance"')
        table = top.table("open_loop", required=True)
        table.expect("tensions")
        tensions = table.vector("tensions", robot.n_cables)
        table.finish()
        for i, tau in enumerate(tensions):
            if not robot.tension_min <= tau <= robot.tension_max:
                raise table.error(
                    f"tensions[{i}]",
                    f"{tau:g} N, outside [robot.tension_min, robot.tension_max] = "
                    f"[{robot.tension_min:g}, {robot.tension_max:g}] N",
                )
        _readonly(tensions)
    if kind == "tolerance":
        tolerance = _read_tolerance(top, grid)
    else:
        top.forbid("tolerance", 'only for kind = "tolerance"')

    start = np.zeros(6) if trajectory is None else trajectory.components(0.0)
    initial = top.table("initial")
    initial.expect("position", "rotation_vector", "velocity", "angular_velocity")
    position = initial.vector("position", 3, start[:3])
    rotation_vector = initial.vector("rotation_vector", 3, start[3:])
    velocity = initial.vector("velocity", 3, np.zeros(3))
    angular_velocity = initial.vector("angular_velocity", 3, np.zeros(3))
    initial.finish()

    dist = top.table("disturbance")
    dist.expect("force", "torque")
    disturbance = np.concatenate(
        [dist.vector("force", 3, np.zeros(3)), dist.vector("torque", 3, np.zeros(3))]
    )
    dist.finish()

    comparison = _read_comparison(top, grid)
    top.finish()

    _readonly(gravity, position, rotation_vector, velocity, angular_velocity, disturbance)
    scenario = Scenario(
        id=scenario_id(p),
        path=p,
        kind=kind,
        description=" ".join(description.split()),
        engines=engines,
        gravity=gravity,
        robot=robot,
        position=position,
        rotation_vector=rotation_vector,
        velocity=velocity,
        angular_velocity=angular_velocity,
        disturbance=disturbance,
        tensions=tensions,
        time=grid,
        engine_settings=engine_settings,
        comparison=comparison,
        pd=pd,
        trajectory=trajectory,
        tolerance=tolerance,
        allow_large=allow_large,
    )
    from bench.degenerate import refuse_degenerate
    from bench.limits import check_scenario

    check_scenario(scenario, file)  # sizes, before anything runs (bench/limits.py)
    refuse_degenerate(scenario, file)  # rank-deficient closed loops (bench/degenerate.py)
    return scenario


def find_scenarios(paths: str | Path | Iterable[str | Path] = (SCENARIO_ROOT,)) -> list[Path]:
    """Scenario files named by ``paths``: a file is taken as is, a folder gives its ``*.toml``
    files at any depth, sorted. Duplicates are dropped, first occurrence kept.

    Raises:
        ScenarioError: a path does not exist.
    """
    items = [paths] if isinstance(paths, str | Path) else list(paths)
    found: list[Path] = []
    seen: set[Path] = set()
    for item in items:
        p = Path(item)
        if p.is_dir():
            files = sorted(p.rglob("*.toml"))
        elif p.exists():  # a FIFO or a device is refused by load_scenario, never opened here
            files = [p]
        else:
            raise ScenarioError(_display(p), None, "no such file or folder")
        for f in files:
            key = f.resolve()
            if key not in seen:
                seen.add(key)
                found.append(f)
    return found


def load_scenarios(paths: str | Path | Iterable[str | Path] = (SCENARIO_ROOT,)) -> list[Scenario]:
    """:func:`load_scenario` on every file of :func:`find_scenarios`."""
    return [load_scenario(p) for p in find_scenarios(paths)]
