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

from bench.engines import ENGINES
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


def _shown(value: float) -> str:
    """A count for messages, 3 significant digits; an integer beyond any float by its power
    of ten."""
    if isinstance(value, int) and value >= 10**300:
        return f"~1e+{len(str(value)) - 1}"
    return f"{value:.3g}" if math.isfinite(value) else "more than 1e+300"


def _check(file: str, key: str, name: str, value: float, allow_large: bool, detail: str) -> None:
    limit = LIMITS[name]
    bound = limit.of(allow_large)
    if value <= bound:
        return
    amount = _shown(value)
    if allow_large:
        hint = "even with allow_large = true"
    elif value > limit.large:
        hint = f"and above {limit.large:.3g}, the limit even with allow_large = true"
    else:
        hint = f"allow_large = true raises it to {limit.large:.3g}"
    raise ScenarioError(
        file,
        key,
        f"{detail} gives {amount} {limit.what}, above the limit of {bound:.3g} ({hint})",
    )


def check_grid_points(
    file: str, key: str, points: float, allow_large: bool, shape: str = ""
) -> None:
    """Refuse a workspace grid of more than the ``grid_points`` limit, before anything is
    allocated.

    Args:
        file: the file as shown in messages.
        key: the dotted key that sets the grid's size.
        points: number of poses in the grid (a Python int: exact at any size).
        allow_large: the workspace's ``allow_large``.
        shape: how the count is made, for the message.

    Raises:
        ScenarioError: above the limit.
    """
    detail = f"the grid of {shape}" if shape else "the grid"
    _check(file, key, "grid_points", points, allow_large, detail)


def check_stiff_steps(file: str, key: str, steps: float, allow_large: bool, detail: str) -> None:
    """Refuse elastic cables so stiff that a stable fixed-step run would take more than the
    ``steps`` limit: ``steps`` is the run's duration over the largest stable RK4 step of the
    stiffest axial mode (:func:`bench.scenario.elastic.axial_omega_max`).

    Raises:
        ScenarioError: above the limit, naming ``key``.
    """
    _check(file, key, "steps", steps, allow_large, detail)


def _study_runs(scenario: Scenario, name: str) -> int:
    """Runs of an engine's step counted in a scenario: 1, or for an engine the step study
    runs again at ``timestep / d`` (the reference, a fixed-step engine), the sum of the
    divisions d (d = 1 is its own run)."""
    divisions = scenario.comparison.step_divisions
    if not divisions:
        return 1
    settings = scenario.engine_settings[name]
    studied = name == "reference" or ENGINES[name].fixed_step(settings) is not None
    return sum(divisions) if studied else 1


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
        detail = f"{grid.duration:g} s at a step of {step:g} s (engines.{name})"
        _check(file, "time.duration", "steps", steps, big, detail)
        runs = _study_runs(scenario, name)
        if runs > 1:  # the step study runs the engine again at timestep / d, for every d
            detail += f", run at timestep / d for d in {list(scenario.comparison.step_divisions)}"
            _check(file, "comparison.step_divisions", "steps", steps * runs, big, detail)
