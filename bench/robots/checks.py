"""The checks of a robot's generated suite (:func:`bench.robots.library.suite`), as data: their
names and what each checks, which of them the library's own scenarios hold, which run no engine
of the registry and which start from the home balance. Light to import (the command line reads
the names for ``validate --check``)."""

from __future__ import annotations

#: The checks of a robot's suite, in order: file stem -> what it checks.
CHECKS = {
    "static_balance": "the platform held at home by the QP tensions stays put, every engine",
    "free_vibration": "released below home under those tensions, every engine agrees",
    "pd_circle": "the joint-space PD tracks a circle about home, every engine agrees",
    "pd_six_dof": "the joint-space PD tracks a six-DOF sinusoid about home, every engine agrees",
    "workspace_gravity": "capacity margin and LP agree pose by pose, under gravity",
    "workspace_box": "capacity margin and LP agree pose by pose, under a wrench box",
    "cable_effects": "each cable effect against rigid massless cables, within its bounds",
    "elastic_free_vibration": "on the robot's elastic cables, released below home, every "
    "engine agrees and the measured frequencies are the modal ones",
    "pulleys": "the pulleys' wrap and exit point, every engine agrees",
    "tolerance": "a short assembly-tolerance study: the compiled sweep against MuJoCo",
}
#: The checks of the library's own scenarios under :data:`LIBRARY_ROOT`, which the main job
#: runs and the report shows (the others are the suite's alone).
LIBRARY_CHECKS = (
    "static_balance", "free_vibration", "pd_circle", "workspace_gravity", "workspace_box",
)  # fmt: skip
#: Checks that run no engine of the registry (the workspaces' two methods; the cable-effects
#: study's own reference runs; the tolerance sweep's compiled batch and its MuJoCo subset).
ENGINE_FREE = ("workspace_gravity", "workspace_box", "cable_effects", "tolerance")
#: Checks that need the home balance: the generator computes the QP tensions at home before
#: it writes any of them (the open loops run on them, the closed loops start from home).
NEEDS_BALANCE = (
    "static_balance", "free_vibration", "pd_circle", "pd_six_dof", "cable_effects",
    "elastic_free_vibration", "tolerance",
)  # fmt: skip
