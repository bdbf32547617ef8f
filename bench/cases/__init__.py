"""Runners: they own the time loop, the controller and the seeds, and drive any engine.

Every scenario kind has one case module here with one entry point (:data:`CaseEntry`), and
:data:`bench.cases.registry.CASES` maps each kind to it; :mod:`bench.runner.run` dispatches
through it and never on the kind's name. A new kind adds a module and a line in the registry
(and its sections to the schema, :mod:`bench.scenario`). This package's own import stays light
(the options and the progress bar), so that a command which only reads scenarios does not load
the simulators.
"""

from __future__ import annotations

from bench.cases.options import CaseEntry, RunOptions

__all__ = ["CaseEntry", "RunOptions"]
