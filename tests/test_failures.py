"""Failure behaviour of the installed ``cdrpm-bench`` command (docs/failures.md): bad input,
damaged stored results, concurrent runs, run conflicts, Ctrl-C, degenerate robots.

Every case runs on scenarios shortened to a fraction of a second; what the process itself does
(exit statuses, signals, locks held by other processes, tracebacks) through the console script,
the recovery of damaged stored results, the clean-up of temporary files, the warnings on odd
robots and a single run to compare against through ``main`` in this process
(tests/console.py)."""

from __future__ import annotations

import fcntl
import json
import os
import resource
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from bad_inputs import CASES, Case, build, changed
from console import CLI, in_process, script

from bench.cli import main
from bench.store.storage import scenario_lock

DAMAGED = "damaged, recomputing: "


def cdrpm(*args: str, prefix: tuple[str, ...] = ()) -> subprocess.CompletedProcess[str]:
    """``cdrpm-bench run ARGS`` through the console script (a hang fails after 300 s)."""
    return script("run", *args, prefix=prefix)


def tree(root: Path) -> dict[str, tuple[int, int]]:
    """Every path under root with its size and modification time (files are not opened)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            st = os.lstat(Path(dirpath) / name)
            out[str(Path(dirpath, name).relative_to(root))] = (st.st_size, st.st_mtime_ns)
    return out


# ------------------------------------------------------------------------- bad input
def test_the_catalogue_covers_sixty_cases() -> None:
    assert len(CASES) >= 60
    assert len({c[0] for c in CASES}) == len(CASES), "case ids are unique"


def _refused(case: Case, tmp_path: Path, through_script: bool) -> None:
    """A case gives exit 2, one stderr line holding its expected text, and writes nothing."""
    args, _ = build(case, tmp_path)
    prefix: tuple[str, ...] = ()
    if case[1] == "unreadable" and os.geteuid() == 0:
        # root reads any file: drop the capabilities that let it (CAP_DAC_*), which takes a
        # process of its own
        if shutil.which("setpriv") is None:
            pytest.skip("setpriv is needed to drop root's file-access capabilities")
        caps = "-dac_override,-dac_read_search"
        prefix = ("setpriv", f"--inh-caps={caps}", f"--bounding-set={caps}")
    before = tree(tmp_path)
    if through_script or prefix:
        proc = script("run", *args, prefix=prefix)
    else:
        proc = in_process("run", *args)
    lines = proc.stderr.splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("cdrpm-bench: "), lines[0]
    assert case[4] in lines[0], lines[0]
    assert tree(tmp_path) == before, "nothing is written for bad input"


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(case: Case, tmp_path: Path) -> None:
    _refused(case, tmp_path, through_script=False)


#: One case of each way a catalogue case is made (each maker of a file, and each shipped base
#: with a changed key), run again through the installed console script: the in-process calls
#: above see what ``main`` prints and returns, these see what a shell sees. The cases named by
#: a label (a value the schema's limits refuse: a grid too large, a step too stiff, a cycle of
#: files) are one way among them: the first stands for the others.
_WAYS = {case[1]: case for case in reversed(CASES)}
_LABELLED = [way for way in _WAYS if isinstance(way, str) and " " in way]
BY_SCRIPT = [case for way, case in _WAYS.items() if way not in _LABELLED[1:]]


@pytest.mark.parametrize("case", BY_SCRIPT, ids=[c[0] for c in BY_SCRIPT])
def test_bad_input_through_the_console_script(case: Case, tmp_path: Path) -> None:
    _refused(case, tmp_path, through_script=True)


def test_a_runtime_error_is_not_bad_input(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A FileNotFoundError raised while running is exit 1, not 2."""
    import bench.runner.run

    def gone(*args: object, **kwargs: object) -> None:
        raise FileNotFoundError("a file vanished while running (injected)")

    monkeypatch.setattr(bench.runner.run, "run_scenario", gone)
    (tmp_path / "six.toml").write_text(changed("open_loop", {}))
    assert main(["run", str(tmp_path / "six.toml"), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert "error while running" in err[0]
    assert "injected" in err[0]


# ------------------------------------------------------------------ damaged results
def _open_loop_file(folder: Path, duration: float = 0.2, **change: object) -> Path:
    """The six-DOF open loop on the reference and MuJoCo (with the massless reference run)."""
    folder.mkdir(parents=True, exist_ok=True)
    text = changed(
        "open_loop",
        {"engines": ["reference", "mujoco"], "time.duration": duration, **change},
    )
    (folder / "six.toml").write_text(text)
    return folder / "six.toml"


@pytest.fixture(scope="module")
def clean_open_loop(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An undamaged run's results folder, ``<root>/out/results/six``."""
    root = tmp_path_factory.mktemp("clean_open_loop")
    proc = in_process("run", str(_open_loop_file(root)), "--out", str(root / "out"))
    assert proc.returncode == 0, proc.stderr
    return root / "out" / "results" / "six"


def _cut_mid_line(data: bytes) -> bytes:
    return data[: len(data) // 2]


def _cut_at_line(data: bytes) -> bytes:
    return b"".join(data.splitlines(keepends=True)[:10])


def _flip(data: bytes) -> bytes:
    b = bytearray(data)
    b[len(b) // 2] ^= 0x01
    return bytes(b)


DAMAGES = {
    "csv cut mid-line": ("reference.csv", _cut_mid_line),
    "csv cut at a line": ("mujoco.csv", _cut_at_line),
    "csv flipped bit": ("reference_massless.csv", _flip),
    "csv empty": ("mujoco.csv", lambda d: b""),
    "json garbage": ("reference.json", lambda d: b"\x00garbage{"),
    "json cut": ("mujoco.json", _cut_mid_line),
}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_a_damaged_engine_run_is_recomputed(
    damage: str, clean_open_loop: Path, tmp_path: Path
) -> None:
    name, spoil = DAMAGES[damage]
    scenario = _open_loop_file(tmp_path)
    folder = tmp_path / "out" / "results" / "six"
    shutil.copytree(clean_open_loop, folder)
    (folder / name).write_bytes(spoil((folder / name).read_bytes()))
    proc = in_process("run", str(scenario), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines() == [DAMAGED + str(folder / name)]
    for csv in clean_open_loop.glob("*.csv"):  # deterministic engines: the same bytes
        assert (folder / csv.name).read_bytes() == csv.read_bytes(), csv.name
    clean = json.loads((clean_open_loop / "summary.json").read_text())
    again = json.loads((folder / "summary.json").read_text())
    assert again["comparisons"] == clean["comparisons"]


def _tolerance_file(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "ats.toml").write_text(changed("tolerance", {}))
    return folder / "ats.toml"


@pytest.fixture(scope="module")
def clean_tolerance(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An undamaged tolerance study's results folder, ``<root>/out/results/ats``."""
    root = tmp_path_factory.mktemp("clean_tolerance")
    proc = in_process("run", str(_tolerance_file(root)), "--out", str(root / "out"))
    assert proc.returncode == 0, proc.stderr
    return root / "out" / "results" / "ats"


SWEEP_DAMAGES = {
    "npz truncated": ("sweep/fixed_1.000000e-04_0.000000e+00.npz", lambda d: d[:1000]),
    "npz empty": ("sweep/moving_0.000000e+00_1.000000e-02.npz", lambda d: b""),
    "npz flipped bit": ("sweep/fixed_1.000000e-06_0.000000e+00.npz", _flip),
    "cross-check garbage": ("mujoco_check.json", lambda d: b"not json"),
    "cross-check edited": ("mujoco_check.json", lambda d: d.replace(b"true", b"false", 1)),
}


@pytest.mark.parametrize(
    "damage",
    [
        # the cross-check reruns 10 draws on MuJoCo, one closed loop each: ~15 s
        pytest.param(d, marks=pytest.mark.slow) if "cross-check" in d else d
        for d in sorted(SWEEP_DAMAGES)
    ],
)
def test_a_damaged_sweep_artefact_is_recomputed(
    damage: str, clean_tolerance: Path, tmp_path: Path
) -> None:
    name, spoil = SWEEP_DAMAGES[damage]
    scenario = _tolerance_file(tmp_path)
    folder = tmp_path / "out" / "results" / "ats"
    shutil.copytree(clean_tolerance, folder)
    (folder / name).write_bytes(spoil((folder / name).read_bytes()))
    proc = in_process("run", str(scenario), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines() == [DAMAGED + str(folder / name)]
    clean = json.loads((clean_tolerance / "summary.json").read_text())
    again = json.loads((folder / "summary.json").read_text())
    for key in ("ats", "curves", "mujoco_check", "failed_units", "failed_draws"):
        assert again[key] == clean[key], key
    for npz in (clean_tolerance / "sweep").glob("*.npz"):
        with np.load(npz) as a, np.load(folder / "sweep" / npz.name) as b:
            for k in a.files:
                if k != "meta":  # meta holds the unit's wall time
                    assert np.array_equal(a[k], b[k]), (npz.name, k)


def test_a_rerun_reuses_the_cross_check(clean_tolerance: Path, tmp_path: Path) -> None:
    """A finished study's rerun simulates nothing: its sweep and cross-check are stored."""
    scenario = _tolerance_file(tmp_path)
    folder = tmp_path / "out" / "results" / "ats"
    shutil.copytree(clean_tolerance, folder)
    stamp = (folder / "mujoco_check.json").stat().st_mtime_ns
    proc = in_process("run", str(scenario), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == "", proc.stderr
    assert (folder / "mujoco_check.json").stat().st_mtime_ns == stamp


def test_the_report_skips_a_damaged_summary_with_one_line(
    clean_open_loop: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A summary cut short (not JSON any more) is never shown."""
    from bench.report.load import ReportError, collect

    folder = tmp_path / "results" / "six"
    shutil.copytree(clean_open_loop, folder)
    path = folder / "summary.json"
    path.write_bytes(_cut_mid_line(path.read_bytes()))
    with pytest.raises(ReportError):  # nothing else to show
        collect([tmp_path / "results"])
    assert capsys.readouterr().err.splitlines() == [
        f"damaged, skipped: {path} (run its scenario again to recompute it)"
    ]


# ------------------------------------------------------------------ concurrent runs
def _finish_order(procs: dict[str, subprocess.Popen[str]]) -> list[str]:
    """Names of the processes in the order they exit (polled every 20 ms)."""
    order: list[str] = []
    deadline = time.monotonic() + 300
    while len(order) < len(procs) and time.monotonic() < deadline:
        for name, p in procs.items():
            if name not in order and p.poll() is not None:
                order.append(name)
        time.sleep(0.02)
    return order


def _interruptible() -> None:
    """In the child before it starts: Ctrl-C's default action, as in a terminal. A shell
    starts a background job with SIGINT ignored, and an ignored signal stays ignored across
    exec (Python then installs no KeyboardInterrupt handler), so a suite started in the
    background would pass its ignoring on to the command under test."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _popen(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [str(CLI), "run", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_interruptible,
    )


def test_two_runs_into_one_folder_give_a_single_runs_results(
    clean_open_loop: Path, tmp_path: Path
) -> None:
    scenario = _open_loop_file(tmp_path)
    out = str(tmp_path / "out")
    procs = {"a": _popen(str(scenario), "--out", out), "b": _popen(str(scenario), "--out", out)}
    assert len(_finish_order(procs)) == 2
    for p in procs.values():
        _, err = p.communicate()
        assert p.returncode == 0, err
        assert "Traceback" not in err, err
        assert "cdrpm-bench:" not in err, err
    folder = tmp_path / "out" / "results" / "six"
    for csv in clean_open_loop.glob("*.csv"):
        assert (folder / csv.name).read_bytes() == csv.read_bytes(), csv.name
    assert not [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.slow  # three runs, two of them serialised by the lock: ~11 s
def test_two_files_with_one_id_leave_the_last_finished_runs_results(tmp_path: Path) -> None:
    """Two different files named six.toml write one results folder: the last run to finish
    owns it, and its summary names its file and digest; no engine run of the other is left."""
    first = _open_loop_file(tmp_path / "a")
    second = _open_loop_file(
        tmp_path / "b", **{"open_loop.tensions": [110.0, 100, 90, 100, 100, 90, 100, 110]}
    )
    out = str(tmp_path / "out")
    procs = {"a": _popen(str(first), "--out", out), "b": _popen(str(second), "--out", out)}
    order = _finish_order(procs)
    errs = {}
    for name, p in procs.items():
        _, errs[name] = p.communicate()
        assert p.returncode == 0, errs[name]
    last = {"a": first, "b": second}[order[-1]]
    earlier = {"a": first, "b": second}[order[0]]
    assert f"replacing the results of {earlier}" in errs[order[-1]]
    import hashlib

    digest = hashlib.sha256(last.read_bytes()).hexdigest()
    folder = tmp_path / "out" / "results" / "six"
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["path"] == str(last)
    assert summary["scenario_sha256"] == digest
    for meta in folder.glob("*.json"):
        if meta.name != "summary.json":
            assert json.loads(meta.read_text())["scenario_sha256"] == digest, meta.name
    # and the stored runs are that file's: a single run of it gives the same tables
    proc = in_process("run", str(last), "--out", str(tmp_path / "single"))
    assert proc.returncode == 0, proc.stderr
    for csv in (tmp_path / "single" / "results" / "six").glob("*.csv"):
        assert (folder / csv.name).read_bytes() == csv.read_bytes(), csv.name


def test_a_held_lock_is_a_run_conflict_exit_3(tmp_path: Path) -> None:
    scenario = _open_loop_file(tmp_path)
    folder = tmp_path / "out" / "results" / "six"
    folder.mkdir(parents=True)
    with (folder / ".lock").open("w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        proc = cdrpm(str(scenario), "--out", str(tmp_path / "out"), "--wait", "0")
    lines = proc.stderr.splitlines()
    assert proc.returncode == 3, proc.stderr
    assert len(lines) == 1
    assert "run conflict" in lines[0]
    assert str(folder) in lines[0]
    assert sorted(p.name for p in folder.iterdir()) == [".lock"]


def test_a_run_conflict_names_the_lock_holder_after_waiting(tmp_path: Path) -> None:
    """A run holding the lock writes its pid into it; a second run says once that it waits for
    that pid, and after ``--wait`` seconds exits 3 naming it, with nothing written."""
    scenario = _open_loop_file(tmp_path)
    folder = tmp_path / "out" / "results" / "six"
    with scenario_lock(folder):
        assert (folder / ".lock").read_text() == f"{os.getpid()}\n"
        start = time.monotonic()
        proc = cdrpm(str(scenario), "--out", str(tmp_path / "out"), "--wait", "1.5")
        waited = time.monotonic() - start
    lines = proc.stderr.splitlines()
    assert proc.returncode == 3, proc.stderr
    assert lines[0] == f"waiting for another run writing {folder} by pid {os.getpid()}"
    assert len(lines) == 2
    assert "run conflict" in lines[1]
    assert f"lock {folder / '.lock'} held by pid {os.getpid()}); waited 1.5 s" in lines[1]
    assert waited > 1.5
    assert sorted(p.name for p in folder.iterdir()) == [".lock"]
    with scenario_lock(folder, wait=0):  # released: the next run takes it at once
        pass


def test_temporary_files_left_by_a_killed_writer_are_removed(tmp_path: Path) -> None:
    scenario = _open_loop_file(tmp_path, duration=0.05, engines=["reference"])
    folder = tmp_path / "out" / "results" / "six"
    folder.mkdir(parents=True)
    (folder / ".reference.csv.k1l2ed.tmp").write_text("t,x\n0.0,")  # a write cut by SIGKILL
    proc = in_process("run", str(scenario), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert not list(folder.glob(".*.tmp"))


# --------------------------------------------------------------------------- Ctrl-C
@pytest.mark.slow  # interrupted after its first engine, then resumed: ~6 s
def test_ctrl_c_exits_130_says_what_is_stored_and_resumes(tmp_path: Path) -> None:
    # MuJoCo at a 2 us step runs 0.5 s in about 3 s, fifteen times the reference's run: the
    # interrupt falls in MuJoCo's run however slowly the machine runs the test's polling
    scenario = _open_loop_file(
        tmp_path, duration=0.5, engines={"reference": {}, "mujoco": {"timestep": 2e-6}}
    )
    folder = tmp_path / "out" / "results" / "six"
    proc = _popen(str(scenario), "--out", str(tmp_path / "out"))
    deadline = time.monotonic() + 120
    while not (folder / "reference.json").exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert (folder / "reference.json").exists(), "the reference run finished"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    lines = err.splitlines()
    assert proc.returncode == 130, err
    assert len(lines) == 1, err
    assert "interrupted" in lines[0], err
    assert "resume" in lines[0], err
    assert str(tmp_path / "out" / "results") in lines[0]
    stamp = (folder / "reference.csv").stat().st_mtime_ns
    again = cdrpm(str(scenario), "--out", str(tmp_path / "out"))
    assert again.returncode == 0, again.stderr
    assert (folder / "reference.csv").stat().st_mtime_ns == stamp, "the stored run is reused"


# ------------------------------------------------------------------- no traceback
def _runaway(folder: Path) -> Path:
    """A real input on which the reference engine raises: released at 1e300 m/s, its RK4
    state overflows in the first step (massless cables: no second reference run)."""
    return _open_loop_file(
        folder,
        duration=0.01,
        engines={"reference": {"method": "RK4", "timestep": 0.001}},
        **{"robot.cable_density": 0.0, "initial.velocity": [1e300, 0.0, 0.0]},
    )


def test_an_engine_failure_is_one_line_naming_its_traceback_file(tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = cdrpm(str(_runaway(tmp_path)), "--out", str(out))
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    details = out / "results" / "six" / "reference.traceback.txt"
    assert lines[0] == (
        "cdrpm-bench: six: engine reference failed: IntegrationError: reference RK4: "
        f"non-finite state (in summary.json; traceback in {details})"
    )
    assert details.read_text().startswith("Traceback (most recent call last):")
    assert "IntegrationError: reference RK4: non-finite state" in details.read_text()
    summary = json.loads((out / "results" / "six" / "summary.json").read_text())
    assert summary["engines"]["reference"]["error"].startswith("IntegrationError")
    assert summary["passed"] is False
    # CDRPM_TRACEBACK=1 shows it on stderr as well
    shown = subprocess.run(
        [str(CLI), "run", str(_runaway(tmp_path)), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "CDRPM_TRACEBACK": "1"},
    )
    assert shown.returncode == 1
    assert "Traceback (most recent call last):" in shown.stderr


def test_an_unexpected_error_of_another_command_is_one_line_naming_its_file(
    tmp_path: Path,
) -> None:
    """``mjcf`` under a file-size limit of 4 KiB (a full disk, as the process sees it): the
    OSError is no bad input the command checks, so it is an unexpected error: one line, exit 1,
    the traceback in a temporary file, and no half-written model in the output folder."""
    scenario = _open_loop_file(tmp_path / "s")
    out = tmp_path / "model"

    def limit_file_size() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    proc = subprocess.run(
        [str(CLI), "mjcf", str(scenario), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "TMPDIR": str(tmp_path)},
        preexec_fn=limit_file_size,
    )
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("cdrpm-bench: unexpected error: OSError: [Errno 27] File too large")
    written = sorted(tmp_path.glob("cdrpm-bench-*.traceback.txt"))
    assert len(written) == 1
    assert lines[0].endswith(f"(traceback in {written[0]})")
    assert "File too large" in written[0].read_text()
    assert sorted(p.name for p in out.iterdir()) == []


# ---------------------------------------------------------------- degenerate robots
def test_open_loop_runs_a_degenerate_robot_with_a_warning(tmp_path: Path) -> None:
    scenario = _open_loop_file(
        tmp_path,
        duration=0.05,
        engines=["reference"],
        **{"robot.platform_anchors": [[0.0] * 3] * 8},
    )
    proc = in_process("run", str(scenario), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "out" / "results" / "six" / "summary.json").read_text())
    assert len(summary["warnings"]) == 1
    assert "rank 3" in summary["warnings"][0]


def test_open_loop_on_a_sound_robot_has_no_warning(tmp_path: Path) -> None:
    scenario = _open_loop_file(
        tmp_path, duration=0.05, engines=["reference"], **{"robot.pairing": "crossed"}
    )
    proc = in_process("run", str(scenario), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "out" / "results" / "six" / "summary.json").read_text())
    assert summary["warnings"] == []


_PRESET_FRAME = [[sx, sy, sz] for sx in (1.0, -1.0) for sy in (2.0, -2.0) for sz in (1.0, -1.0)]


@pytest.mark.parametrize(
    ("change", "warning"),
    [
        (
            {"robot.frame_anchors": [_PRESET_FRAME[0], *_PRESET_FRAME[:7]]},
            "robot.frame_anchors: cables 1 and 2: their frame anchors coincide",
        ),
        (
            {"initial.position": [1.5, 0.0, 0.0]},
            "initial.position: at the initial pose 8 platform anchor(s) lie outside the box of "
            "the frame anchors ([-1, -2, -1] to [1, 2, 1] m, extended along gravity)",
        ),
        (
            {"robot.frame_anchors": [[0.0, 0.0, 0.5 * k - 2.0] for k in range(8)]},
            "robot.frame_anchors: every anchor lies on one line",
        ),
    ],
    ids=["coincident frame anchors", "platform outside the frame", "frame anchors on a line"],
)
def test_an_odd_robot_runs_with_a_warning_in_the_summary_and_on_stderr(
    change: dict[str, object], warning: str, tmp_path: Path
) -> None:
    scenario = _open_loop_file(tmp_path, duration=0.02, engines=["reference"], **change)
    proc = in_process("run", str(scenario), "--out", str(tmp_path / "out"))
    assert proc.returncode in (0, 1), proc.stderr  # it runs; its comparisons are its own
    summary = json.loads((tmp_path / "out" / "results" / "six" / "summary.json").read_text())
    found = [w for w in summary["warnings"] if w.startswith(warning)]
    assert len(found) == 1, summary["warnings"]
    assert f"cdrpm-bench: warning: six: {found[0]}" in proc.stderr.splitlines()
    assert "Traceback" not in proc.stderr


# ------------------------------------------------------------------- a faulty cluster
@pytest.mark.slow  # a two-worker LocalCluster and two short sweeps: ~40 s
def test_a_killed_dask_worker_loses_and_duplicates_no_sample(tmp_path: Path) -> None:
    """A Dask worker killed (SIGKILL) while it holds units: the sweep finishes on the
    remaining workers, every unit is stored once, and the results are bit-identical to an
    undisturbed run in this process (both on the compiled kernel: the undisturbed run fills
    numba's on-disk cache first, so the workers load it rather than compile)."""
    from distributed import LocalCluster

    from bench.cases.progress import cluster_client
    from bench.cases.sweep import DaskExecutor, Sweep, local_executor
    from bench.scenario import load_scenario

    path = tmp_path / "ats.toml"
    path.write_text(
        changed(
            "tolerance",
            {"tolerance.which": ["fixed"], "time.duration": 0.2, "trajectory.ramp_time": 0.1},
        )
    )
    scenario = load_scenario(path)

    class Bar:
        def update(self, n: int) -> None:
            pass

    calm = Sweep(scenario, tmp_path / "calm", local_executor, backend="numba")
    calm_found = calm.search(Bar())

    killed: list[int] = []
    yielded: list[str] = []
    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        cluster_client(cluster.scheduler_address) as client,
    ):
        dask = DaskExecutor(client)

        def faulty(specs: list) -> object:  # type: ignore[type-arg]
            for spec, outcome in dask(specs):
                if not killed:  # after the first unit, kill a worker that holds others
                    holding = {w: k for w, k in client.processing().items() if k}
                    if holding:
                        worker = next(iter(holding))
                        pid = client.run(os.getpid, workers=[worker])[worker]
                        os.kill(pid, signal.SIGKILL)
                        killed.append(pid)
                yielded.append(spec.key)
                yield spec, outcome

        hit = Sweep(scenario, tmp_path / "hit", faulty, backend="numba")  # type: ignore[arg-type]
        hit_found = hit.search(Bar())
    assert killed, "a worker was killed while it held units"
    assert not hit.failed_units, hit.failed_units
    assert len(yielded) == len(set(yielded)), "no unit came back twice"
    assert sorted(yielded) == sorted(calm.results), "no unit was lost"
    assert hit_found == calm_found
    stored = sorted(p.name for p in (tmp_path / "hit" / "sweep").iterdir())
    assert stored == sorted(f"{k}.npz" for k in calm.results)
    for key, a in calm.results.items():
        b = hit.results[key]
        for name in ("tracking_position", "induced_position", "induced_components", "clips"):
            got, want = getattr(b, name), getattr(a, name)
            assert got.shape[0] == scenario.tolerance.samples  # type: ignore[union-attr]
            assert np.array_equal(got, want), (key, name)


# -------------------------------------------------------------------------- limits
def test_the_grid_limit_is_raised_by_allow_large_and_bounded() -> None:
    """Workspace grids: refused over 1e6 poses, over 1e8 with allow_large, never silently."""
    from bench.scenario import ScenarioError
    from bench.scenario.limits import LIMITS, check_grid_points

    check_grid_points("w.toml", "workspace.grid", 1e6, allow_large=False)
    with pytest.raises(ScenarioError, match=r"w\.toml: workspace\.grid: .*allow_large = true"):
        check_grid_points("w.toml", "workspace.grid", 1e6 + 1, allow_large=False)
    check_grid_points("w.toml", "workspace.grid", 1e8, allow_large=True)
    with pytest.raises(ScenarioError, match="even with allow_large"):
        check_grid_points("w.toml", "workspace.grid", 1e8 + 1, allow_large=True)
    assert all(lim.large > lim.default for lim in LIMITS.values())


def test_allow_large_admits_a_run_over_the_default_limit(tmp_path: Path) -> None:
    """3e6 output samples are over the default limit (1e6) and within the large one (1e8):
    refused without the key, loaded with it (nothing is run)."""
    from bench.scenario import ScenarioError, load_scenario

    big = {"time.duration": 3000.0, "time.sample_dt": 0.001}
    (tmp_path / "a.toml").write_text(changed("open_loop", big))
    with pytest.raises(ScenarioError, match="time.duration"):
        load_scenario(tmp_path / "a.toml")
    (tmp_path / "b.toml").write_text(changed("open_loop", {**big, "allow_large": True}))
    assert load_scenario(tmp_path / "b.toml").time.n_samples == 3_000_001
