"""Importing CASPR's robot models: read (:mod:`~bench.robots.caspr.parse`), convert to a
:class:`cdrpm_ref.Robot` (:mod:`~bench.robots.caspr.convert`) and write a library model folder
(:mod:`~bench.robots.caspr.write`). The command is
``cdrpm-bench import-caspr MODEL_DIR --out DIR [--force]``.
"""

from __future__ import annotations

from bench.robots.caspr.convert import Converted, convert, euler_xyz_matrix, home_balance
from bench.robots.caspr.parse import CasprError, CasprModel, read_model
from bench.robots.caspr.write import build, import_caspr, write

__all__ = [
    "CasprError",
    "CasprModel",
    "Converted",
    "build",
    "convert",
    "euler_xyz_matrix",
    "home_balance",
    "import_caspr",
    "read_model",
    "write",
]
