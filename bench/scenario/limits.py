"""Size limits checked when a scenario is loaded, before anything is simulated or written.

A scenario whose run would store an absurd number of samples, need an absurd amount of memory,
or take an absurd number of integration steps is refused as bad input (exit status 2) with one
line naming the file and the key. The top-level key ``allow_large = true`` raises every limit
from its default to its large value (:data:`LIMITS`); beyond the large value a scenario is
always refused. The limits are documented in ``docs/failures.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from bench.scenario.schema import BISECTIONS
from bench.scenario.table import ScenarioError

if TYPE_CHECKING:
    from bench.scenario.schema import Scenario

#: Bytes per stored number in memory (float64).
_FLOAT = 8


@dataclass(frozen=True)
class Limit:
    """One limit: its default and the value ``allow_large = true`` raises it to.

    Attributes:
        what: what is counted, with its unit, for messages.
        default: the limit without ``allow_large``.
        large: the limit with ``allow_large = true``.
    """

    what: str
    default: float
    large: float

    def of(self, allow_large: bool) -> float:
        """The limit in force."""
        return self.large if allow_large else self.default


#: The limits, by name. ``samples``: output samples one engine run stores (time.duration /
#: time.sample_dt + 1). ``memory``: bytes of the arrays a run holds (every engine run's
#: samples, or a tolerance batch's draws x samples x 13 states). ``steps``: integration steps
#: of one engine run. ``sweep_work``: draws x units x steps of a tolerance sweep.
#: ``grid_points``: poses of a workspace grid.
LIMITS: dict[str, Limit] = {
    "samples": Limit("output samples per engine run", 1e6, 1e8),
    "memory": Limit("bytes of stored arrays", 2 * 2.0**30, 64 * 2.0**30),
    "steps": Limit("integration steps per engine run", 1e7, 1e10),
    "sweep_work": Limit("draw-steps of the tolerance sweep", 1e10, 1e13),
    "grid_points": Limit("poses of the workspace grid", 1e6, 1e8),
}


def _check(file: str, key: str, name: str, value: float, allow_large: bool, detail: str) -> None:
    limit = LIMITS[name]
    bound = limit.of(allow_large)
    if value <= bound:
        return
    amount = f"{value:.3g}" if math.isfinite(value) else "more than 1e+300"
    if allow_large:
        hint = "even with allow_large = true"
    else:
        hint = f"allow_large = true raises it to {limit.large:.3g}"
    raise ScenarioError(
        file,
        key,
        f"{detail} gives {amount} {limit.what}, above the limit of {bound:.3g} ({hint})",
    )


def check_grid_points(file: str, key: str, points: float, allow_large: bool) -> None:
    """Refuse a workspace grid of more than the ``grid_points`` limit.

    Args:
        file: the file as shown in messages.
        key: the dotted key that sets the grid's size.
        points: number of poses in the grid.
        allow_large: the scenario's ``allow_large``.

    Raises:
        ScenarioError: above the limit.
    """
    _check(file, key, "grid_points", points, allow_large, "the grid")


def check_scenario(scenario: Scenario, file: str) -> None:
    """Refuse a scenario whose run is beyond the limits in force.

    Args:
        scenario: the loaded scenario (``--samples`` applied, for tolerance studies).
        file: the file as shown in messages.

    Raises:
        ScenarioError: one line naming the file, the key and the limit exceeded.
    """
    big = scenario.allow_large
    grid = scenario.time
    samples = grid.duration / grid.sample_dt + 1
    columns = 1 + 13 + 3 * scenario.robot.n_cables
    if scenario.tolerance is not None:  # a tolerance study, or one per reading
        tol, pd = scenario.tolerance, scenario.pd
        assert tol is not None
        assert pd is not None
        step = float(scenario.engine_settings["reference"].get("timestep", pd.control_period))
        steps = grid.duration / min(step, pd.control_period)
        units = sum(len(tol.radii_fixed if s != "moving" else tol.radii_moving) for s in tol.which)
        units += BISECTIONS * len(tol.which)
        if scenario.readings is not None:  # the table's, the sign flips' and the screened
            table = scenario.readings
            units *= len(table.readings) + 7 + 2 * table.screened_pairings
        draws = float(tol.samples) if tol.samples < 10**300 else math.inf  # beyond any float
        shown = f"{tol.samples}" if tol.samples < 10**12 else f"~1e{len(str(tol.samples)) - 1}"
        detail = f"{shown} draws of {grid.duration:g} s, {units} units"
        span = f"{grid.duration:g} s at time.sample_dt = {grid.sample_dt:g} s"
        _check(file, "time.duration", "samples", samples, big, span)
        _check(file, "tolerance.samples", "memory", draws * samples * 13 * _FLOAT, big, detail)
        _check(file, "tolerance.samples", "sweep_work", draws * units * steps, big, detail)
        return
    detail = f"{grid.duration:g} s at time.sample_dt = {grid.sample_dt:g} s"
    _check(file, "time.duration", "samples", samples, big, detail)
    runs = len(scenario.engines) + 1  # the massless reference run at most
    _check(file, "time.duration", "memory", runs * samples * columns * _FLOAT, big, detail)
    for name in scenario.engines:
        step = float(scenario.engine_settings[name].get("timestep", grid.sample_dt))
        if scenario.pd is not None:
            step = min(step, scenario.pd.control_period)
        steps = grid.duration / step
        if not math.isfinite(steps):
            steps = math.inf
        _check(
            file,
            "time.duration",
            "steps",
            steps,
            big,
            f"{grid.duration:g} s at a step of {step:g} s (engines.{name})",
        )
