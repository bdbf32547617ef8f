"""Importing CASPR's robot models: read (:mod:`~bench.caspr.parse`), convert to a
:class:`cdrpm_ref.Robot` (:mod:`~bench.caspr.convert`) and write a library model folder
(:mod:`~bench.caspr.write`). The command is
``cdrpm-bench import-caspr MODEL_DIR --out DIR [--force]``.
"""

from __future__ import annotations

from .convert import Converted, convert, euler_xyz_matrix, home_balance
from .parse import CasprError, CasprModel, read_model
from .write import build, import_caspr, write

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
