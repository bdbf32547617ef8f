"""Reading a ``kind = "cable_effects"`` scenario file: a PD scenario and the cables' data.

The file holds ``kind``, ``description``, ``pd_scenario`` (a ``kind = "pd"`` file, relative to
this one, giving the robot, the gains, the trajectory and the pretension), ``bead_chain``
(store the MuJoCo bead chain's convergence table, false by default), ``[cables]`` with the
cables' ``density`` [kg/m] and ``stiffness`` EA [N] (the sources or assumptions written beside
them), and ``[window]`` with the ``start`` and ``duration`` [s] of the PD trajectory that is
simulated. The study's cable density replaces the robot's.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from pathlib import Path

from bench.scenario.inputs import file_sha256

from .schema import CableEffectsStudy, Scenario
from .table import ScenarioError, Table, read_description

#: The top-level keys of a cable_effects scenario.
KEYS = ("kind", "description", "pd_scenario", "bead_chain", "cables", "window")


def load_cable_effects(
    path: Path,
    top: Table,
    scenario_id: str,
    load: Callable[[Path, tuple[Path, ...]], Scenario],
    within: tuple[Path, ...] = (),
) -> Scenario:
    """The scenario: the PD scenario's, with this file's id, kind, description and study.

    Args:
        path: this file.
        top: its top-level table.
        scenario_id: its id.
        load: the scenario loader, for the PD scenario (given the chain of files that led to
            it).
        within: the cable_effects files whose ``pd_scenario`` led to this one, outermost
            first.

    Raises:
        ScenarioError: a key outside :data:`KEYS`, a bad value, a PD scenario that is
            missing or of another kind, or one that leads back to this file (a cycle);
            naming the file and the key.
    """
    for k in top.data:
        if k not in KEYS:
            raise top.error(
                k, 'not part of a kind = "cable_effects" scenario (it holds only '
                + ", ".join(KEYS) + ")",
            )  # fmt: skip
    top.expect(*KEYS)
    top.string("kind", choices=("cable_effects",))
    description = read_description(top)
    name = top.string("pd_scenario")
    pd_path = Path(os.path.normpath(path.parent / name))
    if not pd_path.is_file():
        raise top.error("pd_scenario", f"{name!r}: no such scenario file ({pd_path})")
    chain = (*within, path)
    seen = [os.path.realpath(p) for p in chain]
    if os.path.realpath(pd_path) in seen:
        start = seen.index(os.path.realpath(pd_path))
        cycle = " -> ".join(str(p) for p in (*chain[start:], pd_path))
        raise top.error(
            "pd_scenario",
            f'{name!r} closes a cycle of pd_scenario files ({cycle}); name a kind = "pd" file',
        )
    cables = top.table("cables", required=True)
    cables.expect("density", "stiffness")
    density = cables.number("density", positive=True, unit="kg/m")
    stiffness = cables.number("stiffness", positive=True, unit="N")
    cables.finish()
    window = top.table("window", required=True)
    window.expect("start", "duration")
    start = window.number("start", minimum=0.0, unit="s")
    duration = window.number("duration", positive=True, unit="s")
    window.finish()
    bead_chain = top.boolean("bead_chain", False)
    top.finish()
    try:
        base = load(pd_path, chain)
    except ScenarioError as exc:
        raise top.error("pd_scenario", f"{name!r}: {exc}") from None
    if base.kind != "pd":
        raise top.error("pd_scenario", f"{name!r} is a {base.kind!r} scenario, expected 'pd'")
    assert base.pd is not None
    steps = duration / base.pd.control_period
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise window.error("duration", f"{duration:g} s is not a whole number of control periods")
    study = CableEffectsStudy(pd_path, density, stiffness, start, duration, bead_chain)
    return dataclasses.replace(
        base,
        id=scenario_id,
        path=path,
        kind="cable_effects",
        description=description,
        engines=(),
        cable_effects=study,
        inputs=((path, file_sha256(path)), *base.inputs),
    )
