"""Results: one engine run as a table (CSV), comparisons between runs, and the scenario summary.

CSV columns (one row per output sample; SI units, frame A): ``t`` [s]; ``x, y, z`` position of
G [m]; ``qw, qx, qy, qz`` orientation of B in A; ``vx, vy, vz`` [m/s]; ``wx, wy, wz`` angular
velocity [rad/s]; ``L1..Ln`` cable lengths [m]; ``Ldot1..Ldotn`` cable rates [m/s];
``tau1..taun`` applied tensions [N].

With cable mass, ``cable_inertia.csv`` holds the reference run's cable forces per sample (see
:class:`CableInertia`): ``t`` [s]; ``tau1..taun`` tensions [N]; ``radial1..radialn`` radial
inertial forces (normal to the cable) [N]; ``axial1..axialn`` axial inertial forces [N].

Stored engine runs are read back checked (:func:`load_run_verified` for a resumed run,
:func:`read_run_for_report` for the report) on the storage of :mod:`bench.store.storage`; the
main job records its phases in :data:`MAIN_JOB_FILE`.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.store.storage import damaged, sha256, write_bytes_atomic, write_text_atomic
from cdrpm_ref import Robot
from cdrpm_ref.rigid.kinematics import jacobian_from_geometry
from cdrpm_ref.rotation import Array, orientation_error_many, quat_to_matrix_many

STATE_COLUMNS = ["t", "x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz"]


@dataclass
class EngineRun:
    """One engine's run of one scenario.

    Attributes:
        engine: engine name (``reference_massless`` for the rho = 0 reference run).
        t: (N,) sample times [s].
        states: (N, 13) states in the reference layout.
        tensions: (N, n) applied tensions [N].
        clips: tension clips counted.
        wall_time_s: wall-clock time of the simulation [s].
        settings: the engine's effective settings.
        extra: further figures (e.g. infeasible feedforwards).
        error: the failure message when the run failed, else None.
    """

    engine: str
    t: Array
    states: Array
    tensions: Array
    clips: int
    wall_time_s: float
    settings: dict[str, Any]
    extra: dict[str, Any] = field(default_factory=dict)
    error: str | None = None


def columns(n: int) -> list[str]:
    """CSV header for n cables."""
    return (
        STATE_COLUMNS
        + [f"L{i + 1}" for i in range(n)]
        + [f"Ldot{i + 1}" for i in range(n)]
        + [f"tau{i + 1}" for i in range(n)]
    )


def cable_table(robot: Robot, states: Array) -> tuple[Array, Array]:
    """Cable lengths [m] and rates [m/s], (N, n) each, along (N, 13) states in frame A: the
    robot's geometry (:meth:`cdrpm_ref.rigid.robot.Robot.geometry`: eq. (2), or over pulleys the
    length counted from F, wrap included) and ``dL/dt = J [v_G; omega]`` (eq. 6,
    :func:`cdrpm_ref.rigid.kinematics.jacobian_from_geometry`) at every sample at once."""
    geo = robot.geometry(states[:, :3], quat_to_matrix_many(states[:, 3:7]))
    rates = np.einsum("nij,nj->ni", jacobian_from_geometry(geo), states[:, 7:13])
    return geo.length, rates


def csv_bytes(header: list[str], table: Array) -> bytes:
    """A CSV of a header and a 2-D table of numbers, each written as the shortest text that
    reads back to the same double (``repr``), rows ended by CRLF as :mod:`csv` writes them."""
    lines = [",".join(header)]
    lines += [",".join(map(repr, row)) for row in np.asarray(table, dtype=float).tolist()]
    return ("\r\n".join(lines) + "\r\n").encode()


def write_atomic(path: Path, text: str) -> None:
    """Write a file so that a reader never sees it half written (a unique temporary name)."""
    write_text_atomic(path, text)


def write_run(
    folder: Path, robot: Robot, run: EngineRun, scenario_sha256: str = "", inputs_sha256: str = ""
) -> None:
    """``<engine>.csv`` (the samples) and ``<engine>.json`` (the run's metadata, with the
    SHA-256 of the CSV, of the scenario file it was run from, and the key of every input that
    shaped it, :func:`bench.store.provenance.results_key`; checked when read back)."""
    lengths, rates = cable_table(robot, run.states)
    table = np.column_stack([run.t, run.states, lengths, rates, run.tensions])
    data = csv_bytes(columns(robot.n_cables), table)
    write_bytes_atomic(folder / f"{run.engine}.csv", data)
    meta = {
        "engine": run.engine,
        "clips": run.clips,
        "wall_time_s": run.wall_time_s,
        "settings": run.settings,
        "extra": run.extra,
        "error": run.error,
        "csv_sha256": sha256(data),
        "scenario_sha256": scenario_sha256,
        "inputs_sha256": inputs_sha256,
    }
    write_atomic(folder / f"{run.engine}.json", json.dumps(meta, indent=2) + "\n")


def read_run(folder: Path, engine: str) -> EngineRun:
    """Load a run written by :func:`write_run`."""
    meta = json.loads((folder / f"{engine}.json").read_text())
    data = np.loadtxt(folder / f"{engine}.csv", delimiter=",", skiprows=1, ndmin=2)
    n = (data.shape[1] - len(STATE_COLUMNS)) // 3
    return EngineRun(
        engine=engine,
        t=data[:, 0],
        states=data[:, 1:14],
        tensions=data[:, 14 + 2 * n :],
        clips=int(meta["clips"]),
        wall_time_s=float(meta["wall_time_s"]),
        settings=meta["settings"],
        extra=meta.get("extra", {}),
        error=meta.get("error"),
    )


CABLE_INERTIA_FILE = "cable_inertia.csv"


@dataclass
class CableInertia:
    """The cables' inertial forces along a run, per sample and cable (the data of Fig. 6).

    Attributes:
        t: (N,) sample times [s].
        tension: (N, n) tension of each cable at its platform anchor [N].
        radial: (N, n) magnitude of the part of each cable's inertial force normal to it [N].
        axial: (N, n) signed part of each cable's inertial force along it [N].
    """

    t: Array
    tension: Array
    radial: Array
    axial: Array


def write_cable_inertia(folder: Path, series: CableInertia) -> None:
    """``cable_inertia.csv`` in a scenario's results folder."""
    n = series.tension.shape[1]
    header = (
        ["t"]
        + [f"tau{i + 1}" for i in range(n)]
        + [f"radial{i + 1}" for i in range(n)]
        + [f"axial{i + 1}" for i in range(n)]
    )
    table = np.column_stack([series.t, series.tension, series.radial, series.axial])
    write_bytes_atomic(folder / CABLE_INERTIA_FILE, csv_bytes(header, table))


def read_cable_inertia(folder: Path) -> CableInertia:
    """Load the series written by :func:`write_cable_inertia`.

    Raises:
        OSError: the file is missing or unreadable.
        ValueError: it is not a table of 1 + 3n numbers per row.
    """
    data = np.loadtxt(folder / CABLE_INERTIA_FILE, delimiter=",", skiprows=1, ndmin=2)
    n, rest = divmod(data.shape[1] - 1, 3)
    if rest or n < 1:
        raise ValueError(f"{folder / CABLE_INERTIA_FILE}: {data.shape[1]} columns, expected 1 + 3n")
    return CableInertia(
        t=data[:, 0],
        tension=data[:, 1 : 1 + n],
        radial=data[:, 1 + n : 1 + 2 * n],
        axial=data[:, 1 + 2 * n :],
    )


def compare(
    run: EngineRun,
    reference: EngineRun,
    position_tolerance: float,
    orientation_tolerance: float,
    until: float,
) -> dict[str, Any]:
    """Largest position [m] and orientation [rad] differences over samples t <= until [s]."""
    if run.error or reference.error:
        return {"passed": False, "error": run.error or reference.error}
    keep = reference.t <= until + 1e-12
    pos = float(np.max(np.linalg.norm(run.states[keep, :3] - reference.states[keep, :3], axis=1)))
    ang = float(np.max(orientation_error_many(run.states[keep, 3:7], reference.states[keep, 3:7])))
    return {
        "against": reference.engine,
        "max_position_error_m": pos,
        "max_orientation_error_rad": ang,
        "position_tolerance_m": position_tolerance,
        "orientation_tolerance_rad": orientation_tolerance,
        "compared_until_s": float(min(until, reference.t[-1])),
        "passed": bool(pos <= position_tolerance and ang <= orientation_tolerance),
    }


# -------------------------------------------------------------------------- engine runs
def load_run_verified(
    folder: Path, engine: str, key: str, n_samples: int, n_cables: int
) -> Any | None:
    """A stored engine run (``<engine>.csv`` and ``.json``, see :mod:`bench.store.results`)
    made from these very inputs, verified, or None.

    Args:
        folder: the scenario's results folder.
        engine: the engine run's name.
        key: the key of the inputs the run must come from (``inputs_sha256``,
            :func:`bench.store.provenance.results_key`).
        n_samples: output samples the run must hold.
        n_cables: cables of the robot (the CSV has 14 + 3 n columns).

    Returns:
        The :class:`bench.store.results.EngineRun`, or None when absent, stale (other inputs,
        or a failed run) or damaged (reported on one line).
    """
    meta_path, csv_path = folder / f"{engine}.json", folder / f"{engine}.csv"
    if not (meta_path.exists() and csv_path.exists()):
        return None
    try:
        meta = json.loads(meta_path.read_bytes().decode())
        ok = isinstance(meta, dict) and isinstance(meta.get("csv_sha256", ""), str)
    except Exception:
        ok = False
    if not ok:
        damaged(meta_path)
        return None
    # a run stored before its inputs' key was recorded cannot tell its inputs: run it again
    legacy = "csv_sha256" not in meta
    if legacy or meta.get("inputs_sha256") != key or meta.get("error") is not None:
        return None
    try:
        data = csv_path.read_bytes()
        ok = sha256(data) == meta["csv_sha256"]
        if ok:
            header = data.split(b"\n", 1)[0].decode().strip().split(",")
            run = read_run(folder, engine)
            ok = (
                header == columns(n_cables)
                and run.t.shape == (n_samples,)
                and run.states.shape == (n_samples, len(STATE_COLUMNS) - 1)
                and run.tensions.shape == (n_samples, n_cables)
            )
    except Exception:
        ok = False
    if not ok:
        damaged(csv_path)
        return None
    return run


def read_run_for_report(folder: Path, engine: str) -> Any | None:
    """A stored engine run for the report, checked against the CSV digest in its JSON when
    there is one; None when it cannot be used (a damaged one is reported on one line)."""
    try:
        meta = json.loads((folder / f"{engine}.json").read_bytes().decode())
        want = meta.get("csv_sha256")
        ok = want is None or sha256((folder / f"{engine}.csv").read_bytes()) == want
        run = read_run(folder, engine) if ok else None
    except Exception:
        run = None
    if run is None:
        print(
            f"damaged, skipped: {folder / engine}.csv (run its scenario again to recompute it)",
            file=sys.stderr,
            flush=True,
        )
    return run


#: The main job's record, written by ``cdrpm-bench all`` into its output folder.
MAIN_JOB_FILE = "main_job.json"
