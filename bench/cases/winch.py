"""The PD kind's two winches on elastic cables (``[pd] winch``, ``docs/elastic_cables.md``).

* ``"force"``: the drive imposes the PD's tensions, so the plant moves as on rigid cables; the
  length sensor is the winch encoder, which reads the unstretched length
  ``l_i = L_i / (1 + tau_i / EA_i)`` (and its rate ``dL_i/dt / (1 + tau_i / EA_i)``, the
  tension held over the period), with ``tau_i`` the tension the drive holds at that instant.
  The PD then servoes the wrong length, short by the stretch: :func:`encoder`.
* ``"position"``: an ideal servo pays out ``l_cmd,i = L_d,i / (1 + tau_ff,i / EA_i)`` at every
  control instant, moving linearly to the next command over the period, and the tensions
  follow the cable law inside the engine (:meth:`bench.engines.base.Engine.advance_winches`):
  :func:`run_position_winches`. The PD gains play no part.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from bench.engines.base import Engine
from cdrpm_ref.elastic import ElasticCables, WinchLengths, unstretched_lengths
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


def run_position_winches(
    engine: Engine,
    table: Any,
    cables: ElasticCables,
    t_samples: Array,
    control_period: float,
    wrench: Array,
    progress: object | None = None,
) -> tuple[Array, WinchLengths, dict[str, Any]]:
    """Position-controlled winches following the desired lengths, from the engine's state.

    Args:
        engine: the plant, elastic, already reset at ``t_samples[0]``.
        table: the PD law's time-only table on the control grid (:class:`bench.cases.pd.
            LawTable`: ``t``, ``lengths``, ``feedforward``, ``feasible``).
        cables: EA [N] and c [N s/m].
        t_samples: (N,) output times [s], on control instants.
        control_period: the command period [s].
        wrench: (6,) disturbance at G in A [N; N m].
        progress: an object with ``update(seconds)``, or None.

    Returns:
        The states (N, 13) at the samples, the winch lengths commanded (linear between
        commands), and figures of the run (infeasible feedforwards, wall time).
    """
    start = time.perf_counter()
    grid = np.asarray(table.t)
    commands = commanded_lengths(cables, np.asarray(table.lengths), np.asarray(table.feedforward))
    on_grid = np.rint((t_samples - grid[0]) / control_period).astype(int)
    sample_at = dict(zip(on_grid.tolist(), range(t_samples.size), strict=True))
    states = np.empty((t_samples.size, 13))
    y = engine.state()
    steps = grid.size - 1
    for k in range(steps + 1):
        if k in sample_at:
            states[sample_at[k]] = y
        if k == steps:
            break
        rate = (commands[k + 1] - commands[k]) / (grid[k + 1] - grid[k])
        y = engine.advance_winches(grid[k + 1 : k + 2], commands[k], rate, wrench)[0]
        if progress is not None:
            progress.update(control_period)  # type: ignore[attr-defined]
    figures = {
        "infeasible_feedforward": int(np.count_nonzero(~np.asarray(table.feasible))),
        "wall_s": time.perf_counter() - start,
    }
    return states, WinchLengths(grid, commands), figures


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
