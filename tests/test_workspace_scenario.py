"""The workspace scenario kind end to end: the [workspace] table, bad input through the
console script, workspace.csv and summary.json, resuming an interrupted run, and a Dask
cluster giving the local run's bytes."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from console import in_process

from bench.cases import workspace as case
from bench.cases.options import RunOptions
from bench.scenario import SCENARIO_ROOT, ScenarioError, find_scenarios, load_scenario
from cdrpm_ref.workspaces.geometric import CRITERIA

CLI = Path(sys.executable).parent / "cdrpm-bench"

#: A small workspace file: crossed preset, the +-10 N / +-1 N m box, two orientations,
#: 3 x 5 x 3 positions (90 poses).
SMALL = """
kind = "workspace"
description = "test"
[robot]
preset = "kntu_cdrpm"
[workspace]
wrench_min = [-10.0, -10.0, -10.0, -1.0, -1.0, -1.0]
wrench_max = [10.0, 10.0, 10.0, 1.0, 1.0, 1.0]
orientations = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.2]]
x = [-0.9, 0.9, 3]
y = [-1.9, 1.9, 5]
z = [-0.9, 0.9, 3]
"""


def write(tmp_path: Path, text: str, name: str = "ws.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(CLI), *args], capture_output=True, text=True, cwd=cwd, timeout=300, check=False
    )


# ------------------------------------------------------------------------------ schema
def test_the_workspace_table_is_read(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, SMALL + "moment_length = 0.25\n"))
    assert s.kind == "workspace"
    assert s.engines == ()
    assert s.workspace is not None
    study = s.workspace
    assert study.criteria == CRITERIA  # the default: every criterion
    assert study.x == (-0.9, 0.9, 3)
    assert study.y == (-1.9, 1.9, 5)
    np.testing.assert_array_equal(study.orientations, [[0, 0, 0], [0, 0, 0.2]])
    assert len(study.grid()) == 2 * 3 * 5 * 3
    problem = study.problem(s.robot, s.gravity)
    assert problem.length == 0.25
    assert study.wrench_min is not None
    assert not study.wrench_min.flags.writeable


def test_defaults_gravity_alone_and_the_robots_moment_length(tmp_path: Path) -> None:
    text = SMALL.replace("wrench_min = [-10.0, -10.0, -10.0, -1.0, -1.0, -1.0]\n", "")
    text = text.replace("wrench_max = [10.0, 10.0, 10.0, 1.0, 1.0, 1.0]\n", "")
    text = text.replace("orientations = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.2]]\n", "")
    s = load_scenario(write(tmp_path, text))
    assert s.workspace is not None
    assert s.workspace.wrench_min is None
    assert s.workspace.wrench_max is None
    np.testing.assert_array_equal(s.workspace.orientations, [[0.0, 0.0, 0.0]])
    # the largest platform anchor distance from G: the KNTU platform's half diagonal [m]
    assert s.workspace.problem(s.robot, s.gravity).length == pytest.approx(0.1 * np.sqrt(3))


def test_a_large_grid_needs_allow_large(tmp_path: Path) -> None:
    """3e6 poses: over the limit of 1e6, within the large one of 1e8 (bench/scenario/limits.py)."""
    text = SMALL.replace("x = [-0.9, 0.9, 3]", "x = [-0.9, 0.9, 1000]")
    text = text.replace("y = [-1.9, 1.9, 5]", "y = [-1.9, 1.9, 500]")
    with pytest.raises(ScenarioError, match=r"3e\+06 poses of the workspace grid") as info:
        load_scenario(write(tmp_path, text))
    assert info.value.key == "workspace"
    s = load_scenario(write(tmp_path, text + "allow_large = true\n"))
    assert s.workspace is not None
    assert len(s.workspace.grid()) == 2 * 1000 * 500 * 3


def test_a_grid_over_the_large_limit_is_refused_even_with_allow_large(tmp_path: Path) -> None:
    """1.5e8 poses, over 1e8: refused with allow_large too, before any pose is made."""
    text = SMALL.replace("x = [-0.9, 0.9, 3]", "x = [-0.9, 0.9, 5000]")
    text = text.replace("y = [-1.9, 1.9, 5]", "y = [-1.9, 1.9, 5000]")
    with pytest.raises(ScenarioError, match=r"1.5e\+08 poses .*\(even with allow_large"):
        load_scenario(write(tmp_path, text + "allow_large = true\n"))


BAD = [
    (SMALL.replace("x = [-0.9, 0.9, 3]", "x = [-0.9, 0.9, 0]"), "workspace.x", "must be >= 1"),
    (SMALL.replace("y = [-1.9, 1.9, 5]", "y = [1.9, -1.9, 5]"), "workspace.y", "below start"),
    (SMALL.replace("z = [-0.9, 0.9, 3]", "z = [-0.9, 0.9, 2.5]"), "workspace.z", "integer"),
    (SMALL.replace("z = [-0.9, 0.9, 3]", "z = [-0.9, 0.9]"), "workspace.z", "[start, stop"),
    (
        SMALL.replace("wrench_min = [-10.0,", "wrench_min = [11.0,"),
        "workspace.wrench_min[0]",
        "exceeds wrench_max[0]",
    ),
    (
        SMALL.replace("wrench_max = [10.0, 10.0, 10.0, 1.0, 1.0, 1.0]\n", ""),
        "workspace.wrench_max",
        "missing",
    ),
    (SMALL + 'criteria = ["static", "stiff"]\n', "workspace.criteria[1]", "expected one of"),
    (
        SMALL.replace("x = [-0.9, 0.9, 3]", "x = [-0.9, 0.9, 5000]").replace(
            "y = [-1.9, 1.9, 5]", "y = [-1.9, 1.9, 5000]"
        ),
        "workspace",
        "1.5e+08 poses of the workspace grid",
    ),
    (SMALL + "orientations_deg = 1\n", "workspace.orientations_deg", "unknown key"),
    (SMALL + "moment_length = -1.0\n", "workspace.moment_length", "must be > 0"),
    (SMALL + "[time]\nduration = 1.0\n", "time", 'not part of a kind = "workspace"'),
    (SMALL.replace("[workspace]", "[open_loop]\n[workspace]"), "open_loop", "not part of"),
    (SMALL.split("[workspace]")[0], "workspace", "missing"),
    (
        SMALL.replace('kind = "workspace"', 'kind = "open_loop"'),
        "workspace",
        'only for kind = "workspace"',
    ),
]


@pytest.mark.parametrize(("text", "key", "problem"), BAD, ids=[b[1] for b in BAD])
def test_bad_input_names_file_and_key(tmp_path: Path, text: str, key: str, problem: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert info.value.key == key, message
    assert message.startswith(f"{path}: {key}: "), message
    assert problem in message, message


@pytest.mark.parametrize(
    ("text", "key"),
    [(BAD[i][0], BAD[i][1]) for i in (0, 1, 4, 6, 7)],
    ids=["count", "stop", "wrench", "criterion", "large"],
)
def test_bad_input_through_the_console_script(tmp_path: Path, text: str, key: str) -> None:
    """Exit status 2, one line naming the file and the key, nothing written."""
    path = write(tmp_path, text)
    out = tmp_path / "out"
    done = in_process("run", str(path), "--out", str(out), cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    # the file as given, relative to the working folder
    assert lines == [lines[0]], lines
    assert lines[0].startswith(f"cdrpm-bench: ws.toml: {key}: "), lines
    assert not out.exists()


# -------------------------------------------------------------------------------- runs
def _rows(path: Path) -> tuple[list[str], list[list[str]]]:
    with path.open() as fh:
        reader = csv.reader(fh)
        header = next(reader)
        return header, list(reader)


def test_a_run_writes_the_table_and_the_summary(tmp_path: Path) -> None:
    path = write(tmp_path, SMALL)
    done = in_process("run", str(path), "--out", str(tmp_path), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("PASS ws  90 poses")
    folder = tmp_path / "results" / "ws"
    header, rows = _rows(folder / case.CSV_FILE)
    expected = ["x", "y", "z", "rx", "ry", "rz"]
    for c in CRITERIA:
        expected += [c, f"{c}_margin", f"{c}_lp"]
    assert header == expected
    assert len(rows) == 90
    table = np.array(rows, dtype=float)
    # grid order: orientation slowest, z fastest
    np.testing.assert_array_equal(table[:3, 2], [-0.9, 0.0, 0.9])
    np.testing.assert_array_equal(table[45:, 5], 0.2)
    for i in range(len(CRITERIA)):
        flag, margin, lp = table[:, 6 + 3 * i], table[:, 7 + 3 * i], table[:, 8 + 3 * i]
        np.testing.assert_array_equal(flag, margin > 0)
        np.testing.assert_array_equal(flag, lp)  # no pose of this grid lies in the band
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["kind"] == "workspace"
    assert summary["passed"] is True
    assert summary["disagreements"] == 0
    assert summary["rank_deficient"] == 0
    for i, c in enumerate(CRITERIA):
        fractions = summary["volume_fraction"][c]
        flag = table[:, 6 + 3 * i].reshape(2, 45)
        assert fractions == pytest.approx(flag.mean(axis=1).tolist(), abs=0)
    assert summary["agreement"]["static"]["poses"] == 90


def test_rank_deficient_poses_are_counted(tmp_path: Path) -> None:
    """The plain pairing at identity orientation has rank 5 at every position: every pose is
    outside every workspace, by both methods, and counted."""
    text = SMALL.replace('preset = "kntu_cdrpm"', 'preset = "kntu_cdrpm"\npairing = "plain"')
    text = text.replace("[[0.0, 0.0, 0.0], [0.0, 0.0, 0.2]]", "[[0.0, 0.0, 0.0]]")
    s = load_scenario(write(tmp_path, text))
    folder = tmp_path / "out"
    folder.mkdir()
    summary = case.run(s, RunOptions(folder=folder))
    assert summary["rank_deficient"] == 45
    assert summary["passed"]
    assert summary["rank_deficient_by_orientation"] == [45]
    for c in CRITERIA:
        assert summary["volume_fraction"][c] == [0.0]
        assert summary["volume_fraction_lp"][c] == [0.0]


def _interrupt_after(monkeypatch: pytest.MonkeyPatch, target: Any, name: str, calls: int) -> None:
    """Make ``target.name`` (a save) raise KeyboardInterrupt after ``calls`` calls."""
    original = getattr(target, name)
    count = {"n": 0}

    def save(*args: Any) -> None:
        original(*args)
        count["n"] += 1
        if count["n"] >= calls:
            raise KeyboardInterrupt

    monkeypatch.setattr(target, name, save)


def test_an_interrupted_run_resumes_to_the_same_table(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write(tmp_path, SMALL)
    s = load_scenario(path)
    folder = tmp_path / "results" / "ws"
    folder.mkdir(parents=True)
    options = RunOptions(folder=folder)
    with monkeypatch.context() as m:  # stopped in the geometric method
        _interrupt_after(m, case, "save_margins", 2)
        with pytest.raises(KeyboardInterrupt):
            case.run(s, options, chunk_size=16, lp_chunk_size=16)
    with np.load(folder / case.MARGIN_STORE) as data:
        assert int(data["done"]) == 32
    with monkeypatch.context() as m:  # then in the LP method
        _interrupt_after(m, case.LpStore, "save", 3)
        with pytest.raises(KeyboardInterrupt):
            case.run(s, options, chunk_size=16, lp_chunk_size=16)
    assert not (folder / case.CSV_FILE).exists()
    with np.load(folder / case.LP_STORE) as data:
        assert int(data["done"]) == 48
    # the resumed and the undisturbed run by the command's main in this process (what the
    # stores hold is under test, not a process boundary); --fresh through the console script
    resumed = in_process("run", str(path), "--out", str(tmp_path), cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    fresh = in_process("run", str(path), "--out", str(tmp_path / "fresh"), cwd=tmp_path)
    assert fresh.returncode == 0, fresh.stderr
    a = (folder / case.CSV_FILE).read_bytes()
    assert a == (tmp_path / "fresh" / "results" / "ws" / case.CSV_FILE).read_bytes()
    # --fresh drops the stores and computes again, to the same bytes
    again = cli("run", str(path), "--out", str(tmp_path), "--fresh", cwd=tmp_path)
    assert again.returncode == 0
    assert (folder / case.CSV_FILE).read_bytes() == a


@pytest.fixture(scope="module")
def clean_workspace(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The small workspace file and the results folder of an undisturbed run of it."""
    root = tmp_path_factory.mktemp("clean_workspace")
    path = write(root, SMALL)
    proc = in_process("run", str(path), "--out", str(root / "out"), cwd=root)
    assert proc.returncode == 0, proc.stderr
    return path, root / "out"


def _edited(path: Path) -> None:
    """One margin or LP flag changed, the file still a valid ``.npz`` with its meta."""
    with np.load(path) as data:
        arrays = {name: np.array(data[name]) for name in data.files}
    name = next(n for n in arrays if n.startswith(("margin_", "flag_")))
    arrays[name] = arrays[name].copy()
    arrays[name][0] = 1 - arrays[name][0] if arrays[name].dtype == bool else arrays[name][0] + 1
    np.savez(path, **arrays)  # type: ignore[arg-type]


_DAMAGES = {
    "truncated": lambda p: p.write_bytes(p.read_bytes()[: p.stat().st_size // 2]),
    "empty": lambda p: p.write_bytes(b""),
    "byte flipped": lambda p: p.write_bytes(
        (lambda b: b[: len(b) // 2] + bytes([b[len(b) // 2] ^ 0x01]) + b[len(b) // 2 + 1 :])(
            p.read_bytes()
        )
    ),
    "edited": _edited,
}


@pytest.mark.parametrize("store", [case.MARGIN_STORE, case.LP_STORE])
@pytest.mark.parametrize("damage", list(_DAMAGES))
def test_a_damaged_workspace_store_is_reported_and_recomputed(
    store: str, damage: str, clean_workspace: tuple[Path, Path], tmp_path: Path
) -> None:
    """A truncated, empty, byte-flipped or edited store: one line, computed again, the clean
    run's table; the rerun after that reuses the stores silently."""
    path, clean = clean_workspace
    out = tmp_path / "out"
    shutil.copytree(clean, out)
    table = (clean / "results" / "ws" / case.CSV_FILE).read_bytes()
    target = out / "results" / "ws" / store
    _DAMAGES[damage](target)
    proc = in_process("run", str(path), "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert f"damaged, recomputing: {target}" in proc.stderr
    assert (out / "results" / "ws" / case.CSV_FILE).read_bytes() == table
    if damage == "truncated":
        again = in_process("run", str(path), "--out", str(out), cwd=tmp_path)
        assert again.returncode == 0, again.stderr
        assert "damaged" not in again.stderr


@pytest.mark.slow
def test_a_dask_cluster_gives_the_local_table(tmp_path: Path) -> None:
    """Chunks on a distributed.LocalCluster (threads in this process, reached over TCP by the
    console script) give the local run's CSV byte for byte: each chunk is a pure function."""
    from distributed import LocalCluster

    text = SMALL.replace("wrench_min = [-10.0, -10.0, -10.0, -1.0, -1.0, -1.0]\n", "")
    text = text.replace("wrench_max = [10.0, 10.0, 10.0, 1.0, 1.0, 1.0]\n", "")
    text = text.replace("x = [-0.9, 0.9, 3]", "x = [-0.9, 0.9, 10]")
    text = text.replace("y = [-1.9, 1.9, 5]", "y = [-1.9, 1.9, 21]")
    text = text.replace("z = [-0.9, 0.9, 3]", "z = [-0.9, 0.9, 5]")
    path = write(tmp_path, text)  # 2100 poses: three LP chunks of 1024
    # the local run by the command's main in this process; the Dask run through the script
    local = in_process("run", str(path), "--out", str(tmp_path / "local"), cwd=tmp_path)
    assert local.returncode == 0, local.stderr
    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address=None,
        processes=False,
        protocol="tcp",  # threads in this process, reached by the script over TCP
    ) as cluster:
        remote = cli(
            "run",
            str(path),
            "--out",
            str(tmp_path / "dask"),
            "--scheduler",
            cluster.scheduler_address,
            cwd=tmp_path,
        )
    assert remote.returncode == 0, remote.stderr
    name = Path("results") / "ws" / case.CSV_FILE
    assert (tmp_path / "dask" / name).read_bytes() == (tmp_path / "local" / name).read_bytes()


def test_the_shipped_workspace_scenarios() -> None:
    """Both pairings of the KNTU preset, under gravity alone and with the +-10 N / +-1 N m
    box; the plain pairing also turned 0.2 rad about x and z (rank 5 at identity)."""
    files = find_scenarios(SCENARIO_ROOT / "workspace")
    found = {load_scenario(p).id: load_scenario(p) for p in files}
    assert set(found) >= {
        "workspace.crossed_gravity",
        "workspace.crossed_box",
        "workspace.plain_gravity",
        "workspace.plain_box",
    }
    box = np.r_[np.full(3, 10.0), np.full(3, 1.0)]
    for sid, s in found.items():
        study = s.workspace
        assert study is not None
        pairing = "plain" if "plain" in sid else "crossed"
        assert s.robot.name == f"kntu_cdrpm_{pairing}"
        if sid.endswith("_box"):
            assert study.wrench_min is not None
            assert study.wrench_max is not None
            np.testing.assert_array_equal(study.wrench_max, box)
            np.testing.assert_array_equal(study.wrench_min, -box)
        else:
            assert study.wrench_min is None
        if pairing == "plain":
            turned = {tuple(v) for v in study.orientations.tolist()}
            assert {(0.2, 0.0, 0.0), (0.0, 0.0, 0.2)} <= turned
    # the LP runs at ~400 poses/s with the box, ~4000 without: the shipped grids stay small
    assert sum(len(s.workspace.grid()) for s in found.values() if s.workspace) <= 30_000


def test_boundary_points_and_slices_of_the_report() -> None:
    """The report's boundary: inside poses with a neighbour outside or on the grid's edge;
    its slices: distinct heights spread over the grid."""
    from bench.report.workspace_figures import boundary_points, slice_indices

    inside = np.zeros((7, 7, 7), dtype=bool)
    inside[1:6, 1:6, 1:6] = True  # a 5^3 cube inside the grid: its 3^3 core is interior
    edge = boundary_points(inside)
    assert edge.sum() == 5**3 - 3**3
    assert not edge[3, 3, 3]
    assert edge[1, 3, 3]
    full = np.ones((3, 3, 3), dtype=bool)
    assert boundary_points(full).sum() == 26  # every pose but the centre is on the edge
    assert slice_indices(11) == [2, 5, 8]
    assert slice_indices(1) == [0]
    assert slice_indices(2) == [1]
