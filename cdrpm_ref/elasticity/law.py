"""Elastic cables: the unilateral spring-damper law, winch lengths, and what a winch measures.

Cable i has axial stiffness EA_i [N], axial damping c_i [N s/m] and unstretched length l_i [m]
between its frame anchor A_i and platform anchor B_i: l_i is what its winch has paid out. Its
tension [N] is

    tau_i = 0                                                        if L_i <= l_i (slack)
    tau_i = clip(EA_i / l_i (L_i - l_i) + c_i (dL_i/dt - dl_i/dt), 0, tension_max)  otherwise,

with L_i the distance A_i B_i [m] and dL_i/dt its rate [m/s] (:mod:`cdrpm_ref.rigid.kinematics`).
The tension replaces the drive's tension tau_i in :class:`cdrpm_ref.Model`: with cable mass
(rho > 0) it is the tension at A_i, and the straight-bar inertia of the model is unchanged.
Derivation, the two winches and the limits of the law: ``docs/elastic_cables.md``.

:class:`ElasticTensions` is a ``tensions`` callable ``f(t, y)`` for
:func:`cdrpm_ref.rigid.integrate.simulate`; it counts every evaluation at which a cable is slack or
its tension is clipped. :class:`LawCounts` holds what the bench's engines count instead, the
same on every engine: the law at the end of each step, slack and clip events and times per
cable.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array, cross, quat_to_matrix, quat_to_matrix_many


def _per_cable(name: str, value: object, n: int) -> Array:
    """One number or n numbers as an (n,) float array; CdrpmError naming ``name`` otherwise."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise CdrpmError(f"{name}: not a number or a list of numbers") from None
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise CdrpmError(f"{name}: {arr.size} values, expected 1 or {n} (one per cable)")
    if not np.all(np.isfinite(arr)):
        raise CdrpmError(f"{name}: contains a non-finite number")
    return arr


@dataclass(frozen=True)
class ElasticCables:
    """Axial stiffness and damping of the cables.

    Args:
        stiffness: EA [N], one number for every cable or one per cable, each > 0.
        damping: c [N s/m], one number or one per cable, each >= 0 (0 by default).
    """

    stiffness: float | Array
    damping: float | Array = 0.0

    def __post_init__(self) -> None:
        ea = _per_cable("cable_stiffness", self.stiffness, int(np.size(self.stiffness)))
        c = _per_cable("cable_damping", self.damping, int(np.size(self.damping)))
        if np.any(ea <= 0):
            raise CdrpmError(f"cable_stiffness: {ea.min()} N, EA must be > 0")
        if np.any(c < 0):
            raise CdrpmError(f"cable_damping: {c.min()} N s/m, must be >= 0")

    def per_cable(self, n: int) -> tuple[Array, Array]:
        """``(EA (n,) [N], c (n,) [N s/m])`` for a robot of n cables.

        Raises:
            CdrpmError: a list whose length is not n, naming the field.
        """
        return (
            _per_cable("cable_stiffness", self.stiffness, n),
            _per_cable("cable_damping", self.damping, n),
        )

    @property
    def undamped(self) -> bool:
        """True when every c_i is 0."""
        return bool(np.all(np.asarray(self.damping, dtype=float) == 0.0))


@dataclass(frozen=True)
class WinchLengths:
    """Unstretched lengths paid out by the winches, linear in time between commands.

    Args:
        times: (m,) strictly increasing command times [s].
        lengths: (m, n) unstretched lengths l_i commanded at those times [m], each > 0.

    Between two command times each l_i moves linearly, so dl_i/dt is constant over each
    period; before the first and after the last command the lengths are held (dl/dt = 0).
    At a command time the rate is that of the period that starts there.
    """

    times: Array
    lengths: Array

    def __post_init__(self) -> None:
        times = np.atleast_1d(np.asarray(self.times, dtype=float))
        lengths = np.asarray(self.lengths, dtype=float)
        if lengths.ndim == 1:
            lengths = lengths[None, :]
        if times.ndim != 1 or lengths.ndim != 2 or lengths.shape[0] != times.size:
            raise CdrpmError(
                f"unstretched_lengths: shape {lengths.shape}, expected ({times.size}, n)"
            )
        if np.any(np.diff(times) <= 0) or not np.all(np.isfinite(times)):
            raise CdrpmError("unstretched_lengths: command times must increase strictly")
        if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
            raise CdrpmError("unstretched_lengths: every length must be finite and > 0 m")
        times.setflags(write=False)
        lengths.setflags(write=False)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "lengths", lengths)

    @classmethod
    def held(cls, lengths: Array) -> WinchLengths:
        """Winches held still at ``lengths`` (n,) [m] for all time."""
        return cls(np.zeros(1), np.asarray(lengths, dtype=float)[None, :])

    @property
    def n_cables(self) -> int:
        """Number of cables n."""
        return int(self.lengths.shape[1])

    def __call__(self, t: float) -> tuple[Array, Array]:
        """``(l (n,) [m], dl/dt (n,) [m/s])`` at time t [s]."""
        times, lengths = self.times, self.lengths
        if times.size == 1 or t <= times[0]:
            return lengths[0].copy(), np.zeros(self.n_cables)
        if t >= times[-1]:
            return lengths[-1].copy(), np.zeros(self.n_cables)
        k = int(np.searchsorted(times, t, side="right")) - 1
        rate = (lengths[k + 1] - lengths[k]) / (times[k + 1] - times[k])
        return lengths[k] + rate * (t - times[k]), rate


@dataclass(frozen=True)
class LawResult:
    """Tensions from the law at one instant, and which cables it left slack or clipped.

    Attributes:
        tensions: (n,) tau_i [N], in [0, tension_max].
        slack: (n,) True where L_i <= l_i (tension 0, not counted as a clip).
        clipped: (n,) True where a taut cable's spring-damper force left [0, tension_max].
    """

    tensions: Array
    slack: Array
    clipped: Array


def cable_law(
    lengths: Array,
    rates: Array,
    unstretched: Array,
    unstretched_rates: Array,
    stiffness: Array,
    damping: Array,
    tension_max: float | Array,
) -> LawResult:
    """The unilateral law of the module docstring, for every cable at once.

    Args:
        lengths: (n,) L_i, distances A_i B_i [m].
        rates: (n,) dL_i/dt [m/s].
        unstretched: (n,) l_i [m].
        unstretched_rates: (n,) dl_i/dt [m/s].
        stiffness: (n,) EA_i [N].
        damping: (n,) c_i [N s/m].
        tension_max: highest tension [N], one for every cable or (n,).

    Returns:
        The tensions and the slack and clip masks.
    """
    L = np.asarray(lengths, dtype=float)
    l0 = np.asarray(unstretched, dtype=float)
    raw = stiffness / l0 * (L - l0) + damping * (np.asarray(rates) - np.asarray(unstretched_rates))
    slack = L <= l0
    tau = np.where(slack, 0.0, np.clip(raw, 0.0, tension_max))
    clipped = ~slack & ((raw < 0.0) | (raw > tension_max))
    return LawResult(tau, slack, clipped)


def cable_lengths_and_rates(robot: Robot, y: Array) -> tuple[Array, Array]:
    """``(L (n,) [m], dL/dt (n,) [m/s])`` at a state ``y`` (13,) (layout in
    :mod:`cdrpm_ref.rigid.dynamics`); ``(N, n)`` each for N states ``y`` (N, 13)."""
    y = np.asarray(y, dtype=float)
    rotation = quat_to_matrix(y[3:7]) if y.ndim == 1 else quat_to_matrix_many(y[:, 3:7])
    geo = robot.geometry(y[..., 0:3], rotation)
    sdot = y[..., None, 7:10] + cross(y[..., None, 10:13], geo.E)
    return geo.length, np.einsum("...ij,...ij->...i", sdot, geo.u)


@dataclass
class ElasticTensions:
    """The elastic law as a ``tensions`` callable ``f(t, y) -> (n,)`` [N] for
    :func:`cdrpm_ref.rigid.integrate.simulate`.

    Args:
        robot: geometry and ``tension_max`` [N].
        cables: EA and c.
        winch: the unstretched lengths l_i(t) [m]; a (n,) array means winches held still.

    Attributes:
        evaluations: number of calls.
        slack: (n,) per cable, calls at which it was slack.
        clipped: (n,) per cable, calls at which its tension was clipped to 0 or tension_max.

    The counters include every evaluation the integrator makes (a rejected trial step of an
    adaptive method too): they say whether, and how often, the law left its linear range.
    :func:`tension_history` gives the same masks at the samples of a trajectory.
    """

    robot: Robot
    cables: ElasticCables
    winch: WinchLengths | Array
    evaluations: int = field(default=0, init=False)
    slack: Array = field(init=False)
    clipped: Array = field(init=False)

    def __post_init__(self) -> None:
        n = self.robot.n_cables
        self._ea, self._c = self.cables.per_cable(n)
        if not isinstance(self.winch, WinchLengths):
            self.winch = WinchLengths.held(np.asarray(self.winch, dtype=float))
        if self.winch.n_cables != n:
            raise CdrpmError(
                f"unstretched_lengths: {self.winch.n_cables} values, expected {n} (one per cable)"
            )
        self.slack = np.zeros(n, dtype=int)
        self.clipped = np.zeros(n, dtype=int)

    def law(self, t: float, y: Array) -> LawResult:
        """The law at time t [s] and state y, without counting."""
        assert isinstance(self.winch, WinchLengths)
        lengths, rates = cable_lengths_and_rates(self.robot, y)
        l0, l0_rate = self.winch(t)
        return cable_law(lengths, rates, l0, l0_rate, self._ea, self._c, self.robot.tension_max)

    def __call__(self, t: float, y: Array) -> Array:
        """The tensions (n,) [N] at time t [s] and state y (13,); the call adds to
        ``evaluations``, ``slack`` and ``clipped``."""
        result = self.law(t, y)
        self.evaluations += 1
        self.slack += result.slack
        self.clipped += result.clipped
        return result.tensions

    def reset_counts(self) -> None:
        """Set every counter back to zero."""
        self.evaluations = 0
        self.slack[:] = 0
        self.clipped[:] = 0


def tension_history(law: ElasticTensions, t: Array, y: Array) -> LawResult:
    """The law at the samples of a trajectory: tensions (N, n) [N], slack and clip masks
    (N, n), from times t (N,) [s] and states y (N, 13)."""
    lengths, rates = cable_lengths_and_rates(law.robot, np.asarray(y, dtype=float))
    assert isinstance(law.winch, WinchLengths)
    winch = [law.winch(float(tk)) for tk in np.asarray(t, dtype=float)]
    l0 = np.array([w[0] for w in winch]).reshape(lengths.shape)
    l0_rate = np.array([w[1] for w in winch]).reshape(lengths.shape)
    return cable_law(lengths, rates, l0, l0_rate, law._ea, law._c, law.robot.tension_max)


#: Rows of :attr:`LawCounts.counts`.
SLACK_INSTANTS, SLACK_EVENTS, CLIP_INSTANTS, CLIP_EVENTS = 0, 1, 2, 3
#: Rows of :attr:`LawCounts.times` and :attr:`LawCounts.last`.
SLACK, CLIPPED = 0, 1


@dataclass
class LawCounts:
    """What the cable law did at the instants an engine counts it: the ends of its steps.

    Every engine counts the same thing whatever its integrator: at the end of each step it
    takes (a fixed step of RK4, an accepted step of DOP853; the output samples under IDA,
    which shows no steps), the law at its own state says which cables are slack and which
    tensions are clipped. Each such instant stands for the step that ends there: a cable
    slack at it adds the step's length to its slack time. A transition from taut to slack
    between two counted instants is a slack event, one from unclipped to clipped a clip
    event; the first instant compared is the state the engine started from
    (:meth:`start`).

    Args:
        n: number of cables.

    Attributes:
        counts: (4, n) per cable: the instants at which it was slack, its slack events, the
            instants at which its tension was clipped (to 0 or ``tension_max``) and its clip
            events (rows :data:`SLACK_INSTANTS`, :data:`SLACK_EVENTS`, :data:`CLIP_INSTANTS`,
            :data:`CLIP_EVENTS`).
        times: (2, n) per cable, the time it spent slack and clipped [s] (rows :data:`SLACK`,
            :data:`CLIPPED`).
        last: (2, n) the slack and clip masks (0 or 1) at the last instant counted.
        instants: instants counted.
        time_s: the time they stand for [s].
        started: whether :attr:`last` holds a state (set by :meth:`start`).
    """

    n: int
    counts: Array = field(init=False)
    times: Array = field(init=False)
    last: Array = field(init=False)
    instants: int = field(default=0, init=False)
    time_s: float = field(default=0.0, init=False)
    started: bool = field(default=False, init=False)

    def __post_init__(self) -> None:
        self.counts = np.zeros((4, self.n), dtype=np.int64)
        self.times = np.zeros((2, self.n))
        self.last = np.zeros((2, self.n), dtype=np.int64)

    def start(self, slack: Array, clipped: Array) -> None:
        """The masks (n,) at the state the counted steps start from."""
        self.last[SLACK] = np.asarray(slack, dtype=bool)
        self.last[CLIPPED] = np.asarray(clipped, dtype=bool)
        self.started = True

    def restart(self) -> None:
        """Forget the last state (the engine was put in a new one); the totals stay."""
        self.started = False

    def add(self, steps: Array, slack: Array, clipped: Array) -> None:
        """Count instants: the steps (m,) [s] that end at them and the masks (m, n) there."""
        if not self.started:
            raise CdrpmError("LawCounts: start() first, at the state the steps start from")
        h = np.atleast_1d(np.asarray(steps, dtype=float))
        rows = ((SLACK, slack, SLACK_INSTANTS, SLACK_EVENTS), (CLIPPED, clipped, CLIP_INSTANTS,
                                                               CLIP_EVENTS))  # fmt: skip
        for row, given, instants_row, events_row in rows:
            mask = np.atleast_2d(np.asarray(given, dtype=bool))
            before = np.vstack([self.last[row].astype(bool), mask[:-1]])
            self.counts[instants_row] += mask.sum(axis=0)
            self.counts[events_row] += (mask & ~before).sum(axis=0)
            self.times[row] += h @ mask
            self.last[row] = mask[-1]
        self.instants += h.size
        self.time_s += float(h.sum())

    def summary(self) -> dict[str, Any]:
        """The counts as the summary stores them (per cable lists, SI units)."""
        return {
            "law_instants": int(self.instants),
            "law_time_s": float(self.time_s),
            "slack_events": self.counts[SLACK_EVENTS].tolist(),
            "slack_instants": self.counts[SLACK_INSTANTS].tolist(),
            "slack_time_s": self.times[SLACK].tolist(),
            "clip_events": self.counts[CLIP_EVENTS].tolist(),
            "clipped_instants": self.counts[CLIP_INSTANTS].tolist(),
            "clipped_time_s": self.times[CLIPPED].tolist(),
        }


def slack_events(slack: Array) -> Array:
    """(n,) number of times each cable went from taut to slack in a (N, n) sample mask."""
    mask = np.asarray(slack, dtype=bool)
    return np.asarray(np.count_nonzero(~mask[:-1] & mask[1:], axis=0))


def unstretched_lengths(lengths: Array, tensions: Array, stiffness: Array) -> Array:
    """The unstretched length l = L / (1 + tau / EA) [m] that carries tension tau [N] over
    the distance L [m] (the law without damping, inverted).

    Two uses: what the encoder of a force-controlled winch reads, from the true length L and
    the tension the drive imposes; and the length a position-controlled winch is commanded to,
    ``l_cmd = L_d / (1 + tau_ff / EA)``, from the desired length L_d and the feedforward
    tension tau_ff.
    """
    stretch = 1.0 + np.asarray(tensions) / np.asarray(stiffness)
    return np.asarray(np.asarray(lengths, dtype=float) / stretch)
