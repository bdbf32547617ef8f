"""The PD kind's two winches on elastic cables (``[pd] winch``, ``docs/elastic_cables.md``).

* ``"force"``: the drive imposes the PD's tensions, so the plant moves as on rigid cables; the
  length sensor is the winch encoder, which reads the unstretched length
  ``l_i = L_i / (1 + tau_i / EA_i)`` (and its rate ``dL_i/dt / (1 + tau_i / EA_i)``, the
  tension held over the period), with ``tau_i`` the tension the drive holds at that instant.
  The PD then servoes the wrong length, short by the stretch: :func:`encoder`.
* ``"position"``: an ideal servo pays out ``l_cmd,i = L_d,i / (1 + tau_ff,i / EA_i)`` at every
  control instant, moving linearly to the next command over the period, and the tensions
  follow the cable law inside the engine (:meth:`bench.engines.base.Engine.advance_winches`):
  :func:`run_position_winches`. The PD gains play no part. An optional outer correction on
  the tensions a force sensor at each winch measures (``[pd] tension_gain``) trims the
  commands so that the measured tensions follow ``tau_ff``; the controller may believe an EA
  other than the plant's (``[pd] controller_cable_stiffness``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from bench.engines.base import Engine
from cdrpm_ref.elasticity.law import ElasticCables, WinchLengths, unstretched_lengths
from cdrpm_ref.rotation import Array

#: What the controller measures: ``(L [m], dL/dt [m/s], tau held [N]) -> (l, dl/dt)``.
Measure = Callable[[Array, Array, Array], tuple[Array, Array]]


def encoder(cables: ElasticCables, n: int) -> Measure:
    """The encoder of a force-controlled winch on elastic cables: ``l = L / (1 + tau / EA)``
    [m] and its rate at constant tension [m/s], from the true length L [m], rate [m/s] and
    the tension the drive holds [N]."""
    ea, _ = cables.per_cable(n)

    def measure(lengths: Array, rates: Array, tau: Array) -> tuple[Array, Array]:
        scale = 1.0 / (1.0 + tau / ea)
        return lengths * scale, rates * scale

    return measure


def commanded_lengths(cables: ElasticCables, lengths_d: Array, feedforward: Array) -> Array:
    """(K + 1, n) winch commands ``l_cmd = L_d / (1 + tau_ff / EA)`` [m] from the desired
    lengths (K + 1, n) [m] and feedforward tensions (K + 1, n) [N]."""
    ea, _ = cables.per_cable(lengths_d.shape[1])
    return unstretched_lengths(lengths_d, feedforward, ea)


@dataclass(frozen=True)
class WinchRun:
    """A run on position-controlled winches.

    Attributes:
        states: (N, 13) states at the samples.
        winch: the unstretched lengths paid out [m], linear between control instants.
        tension_errors: (K + 1, n) ``tau_meas - tau_ff`` [N] at every control instant, the
            tension the engine's force sensor read (:meth:`Engine.winch_tensions`).
        infeasible_feedforward: control instants whose feedforward wrench was infeasible.
        wall_s: wall time [s].
    """

    states: Array
    winch: WinchLengths
    tension_errors: Array
    infeasible_feedforward: int
    wall_s: float


def run_position_winches(
    engine: Engine,
    table: Any,
    cables: ElasticCables,
    t_samples: Array,
    control_period: float,
    wrench: Array,
    progress: object | None = None,
    tension_gain: float = 0.0,
) -> WinchRun:
    """Position-controlled winches following the desired lengths, from the engine's state.

    At control instant k the controller reads the tensions ``tau_meas,k`` of a force sensor at
    each winch (the engine's own, :meth:`Engine.winch_tensions`), updates the correction
    ``e_{k+1} = e_k + g (tau_meas,k - tau_ff,k) l_k / EA_c`` [m] (too much tension: pay out
    more), and the servo moves linearly over the period from ``l_k`` to
    ``l_{k+1} = L_d,k+1 / (1 + tau_ff,k+1 / EA_c) + e_{k+1}``; ``e_0 = 0``. With g = 0 the
    commands are ``l_cmd`` alone, to the bit.

    Args:
        engine: the plant, elastic, already reset at ``t_samples[0]``.
        table: the PD law's time-only table on the control grid (:class:`bench.cases.pd.
            LawTable`: ``t``, ``lengths``, ``feedforward``, ``feasible``).
        cables: the controller's cables: EA_c [N] (the plant's, or what the controller
            believes).
        t_samples: (N,) output times [s], on control instants.
        control_period: the command period [s].
        wrench: (6,) disturbance at G in A [N; N m].
        progress: an object with ``update(seconds)``, or None.
        tension_gain: g [-] per control period, in [0, 1]; 0 turns the correction off.
    """
    start = time.perf_counter()
    grid = np.asarray(table.t)
    feedforward = np.asarray(table.feedforward)
    commands = commanded_lengths(cables, np.asarray(table.lengths), feedforward)
    ea, _ = cables.per_cable(commands.shape[1])
    on_grid = np.rint((t_samples - grid[0]) / control_period).astype(int)
    sample_at = dict(zip(on_grid.tolist(), range(t_samples.size), strict=True))
    states = np.empty((t_samples.size, 13))
    errors = np.empty_like(commands)
    paid = np.empty_like(commands)
    y = engine.state()
    steps = grid.size - 1
    correction = np.zeros(commands.shape[1])
    length = commands[0].copy()
    rate = np.zeros(commands.shape[1])
    paid[0] = length
    for k in range(steps + 1):
        errors[k] = engine.winch_tensions(length, rate) - feedforward[k]
        if k in sample_at:
            states[sample_at[k]] = y
        if k == steps:
            break
        correction = correction + tension_gain * errors[k] * length / ea
        following = commands[k + 1] + correction
        rate = (following - length) / (grid[k + 1] - grid[k])
        y = engine.advance_winches(grid[k + 1 : k + 2], length, rate, wrench)[0]
        paid[k + 1] = following
        length = following
        if progress is not None:
            progress.update(control_period)  # type: ignore[attr-defined]
    return WinchRun(
        states, WinchLengths(grid, paid), errors,
        int(np.count_nonzero(~np.asarray(table.feasible))), time.perf_counter() - start,
    )  # fmt: skip


def winch_figures(
    t_control: Array, errors: Array, t: Array, states: Array, desired_states: Array
) -> dict[str, Any]:
    """Tension and pose errors of a run on position winches, over the whole run and over its
    second half (after the start's transient; from ``t[-1] / 2`` [s] on).

    Args:
        t_control: (K + 1,) control instants [s].
        errors: (K + 1, n) ``tau_meas - tau_ff`` there [N].
        t: (N,) sample times [s].
        states: (N, 13) states there.
        desired_states: (N, 13) the desired states there.
    """
    from cdrpm_ref.rotation import orientation_error

    half = 0.5 * float(t[-1])
    late_k = t_control >= half - 1e-12
    late = t >= half - 1e-12
    tension = np.abs(errors).max(axis=1)
    pos = np.linalg.norm(states[:, :3] - desired_states[:, :3], axis=1)
    ang = np.array(
        [
            orientation_error(a, b)
            for a, b in zip(states[:, 3:7], desired_states[:, 3:7], strict=True)
        ]
    )
    return {
        "tension_error_N": float(tension.max()),
        "tension_error_second_half_N": float(tension[late_k].max()),
        "position_error_m": float(pos.max()),
        "position_error_second_half_m": float(pos[late].max()),
        "orientation_error_rad": float(ang.max()),
        "orientation_error_second_half_rad": float(ang[late].max()),
        "second_half_from_s": half,
    }


def stretch(scenario: Any, run: Any) -> dict[str, Any]:
    """The cables' stretch over a stored PD run on elastic cables: ``L - l`` with
    ``l = L / (1 + tau / EA)`` at every sample [m] (the encoder's length bias under force
    control; the stretch the commands make up for under position control), and the winch."""
    assert scenario.cables is not None
    assert scenario.pd is not None
    from cdrpm_ref.rotation import quat_to_matrix

    robot = scenario.robot
    ea, _ = scenario.cables.per_cable(robot.n_cables)
    lengths = np.array([robot.cable_lengths(y[0:3], quat_to_matrix(y[3:7])) for y in run.states])
    bias = lengths - unstretched_lengths(lengths, run.tensions, ea)
    return {
        "winch": scenario.pd.winch,
        "max_stretch_m": float(np.max(np.abs(bias))),
        "mean_stretch_m": float(np.mean(bias)),
    }
