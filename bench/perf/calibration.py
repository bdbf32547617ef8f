"""Speed of kinematic calibration: the KNTU preset, 8 cables x 200 poses, all 56 parameters
(:func:`cdrpm_ref.calibration.study.timed_runs`), external and self-calibration.

Measured in a child process with one BLAS thread (``OPENBLAS_NUM_THREADS=1``, as the test
suite runs): OpenBLAS's threads compete for the cores on the many small matrix products of
the whitening and the Jacobian, which on a loaded machine costs a calibration tens of times
its one-thread time (``docs/calibration.md``). The 2 s target of each is recorded with the
figures (:data:`bench.perf.results.TARGETS`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .timing import entry

#: Poses of the timed calibrations (8 cables each: 1600 readings).
POSES = 200
#: The environment of one BLAS thread.
ONE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _child(runs: int) -> dict[str, list[float]]:
    """:func:`timed_runs` in a fresh process with one BLAS thread."""
    code = (
        "import json; from cdrpm_ref.calibration.study import timed_runs; "
        f"print(json.dumps(timed_runs({runs}, {POSES})))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        env=dict(os.environ, **ONE_THREAD),
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parents[2],
    )
    out: dict[str, list[float]] = json.loads(proc.stdout.strip().splitlines()[-1])
    return out


def measure_calibration(repeats: int) -> dict[str, Any]:
    """Median wall times [s] of both calibrations with one BLAS thread, ``repeats`` timed
    runs each after a warm-up, as ``external_one_blas_thread`` and ``self_one_blas_thread``."""
    detail = {"cables": 8, "poses": POSES, "parameters": 56}
    return {
        f"{method}_one_blas_thread": entry(float(np.median(ts)), ts, **detail)
        for method, ts in _child(repeats).items()
    }
