"""Stored results are reused only under the key of their resolved inputs (docs/failures.md,
"Resuming"): the scenario file, every file it names, the code and the library versions.

Each case runs ``cdrpm-bench run`` on a reference-only open loop of 0.05 s whose robot comes
from a robot file beside it, changes one input, and checks that the stored run is simulated
again (and equals a fresh run of the changed inputs), while a rerun of unchanged inputs
reuses it. The first run of a case goes through the installed console script; the reruns of
the robot file's case call the command's ``main`` in this process (tests/console.py), since
what they check is on disk; those under another library version need a process of their own.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from bad_inputs import changed
from console import in_process

from bench.scenario import SCENARIO_ROOT, load_scenario
from bench.store.provenance import results_key

CLI = Path(sys.executable).parent / "cdrpm-bench"
ROOT = Path(__file__).resolve().parents[1]
ROBOT = ROOT / "bench" / "models" / "kntu_cdrpm" / "robot.toml"


def cdrpm(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """``cdrpm-bench run ARGS`` through the console script."""
    return subprocess.run(
        [str(CLI), "run", *args], capture_output=True, text=True, timeout=300, env=env
    )


def _robot_file(folder: Path, mass: float) -> Path:
    """The preset's robot file with another mass [kg]."""
    text = ROBOT.read_text()
    assert "\nmass = 5.0\n" in text
    path = folder / "robot.toml"
    path.write_text(text.replace("\nmass = 5.0\n", f"\nmass = {mass!r}\n"))
    return path


def _scenario(folder: Path, mass: float = 25.0) -> Path:
    """A 0.05 s open loop on the reference alone, its robot from ``robot.toml`` beside it."""
    folder.mkdir(parents=True, exist_ok=True)
    _robot_file(folder, mass)
    text = changed(
        "open_loop",
        {
            "engines": ["reference"],
            "time.duration": 0.05,
            "robot": {"file": "robot.toml"},
            "open_loop.tensions": [100.0] * 8,
        },
    )
    (folder / "six.toml").write_text(text)
    return folder / "six.toml"


def _stamp(folder: Path) -> tuple[int, bytes]:
    """When the stored reference run was written, and its samples."""
    csv = folder / "reference.csv"
    return csv.stat().st_mtime_ns, csv.read_bytes()


def test_a_robot_file_edit_recomputes_the_stored_run(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path / "s")
    out = tmp_path / "out"
    folder = out / "results" / "six"
    assert cdrpm(str(scenario), "--out", str(out)).returncode == 0
    first = _stamp(folder)
    proc = in_process("run", str(scenario), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert _stamp(folder) == first, "unchanged inputs reuse the stored run"
    _robot_file(scenario.parent, 40.0)  # the scenario file itself is unchanged
    proc = in_process("run", str(scenario), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    second = _stamp(folder)
    assert second[0] != first[0], "the 40 kg robot is simulated again"
    assert second[1] != first[1]
    fresh = tmp_path / "fresh"
    assert in_process("run", str(scenario), "--out", str(fresh)).returncode == 0
    assert (fresh / "results" / "six" / "reference.csv").read_bytes() == second[1]
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["inputs_sha256"] == results_key(load_scenario(scenario).inputs)


def _fake_numpy(site: Path, version: str) -> None:
    """A distribution record claiming numpy ``version`` (no package: numpy itself is the
    installed one); first on the path, it is what the installed metadata reports."""
    info = site / f"numpy-{version}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: numpy\nVersion: {version}\n")


def test_a_library_version_change_recomputes_the_stored_run(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path / "s")
    out = tmp_path / "out"
    folder = out / "results" / "six"
    assert cdrpm(str(scenario), "--out", str(out)).returncode == 0
    first = _stamp(folder)
    site = tmp_path / "site"
    _fake_numpy(site, "99.0.0")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(site), env.get("PYTHONPATH")]))
    proc = cdrpm(str(scenario), "--out", str(out), env=env)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["provenance"]["versions"]["numpy"] == "99.0.0"
    assert _stamp(folder)[0] != first[0], "another numpy: simulated again"
    again = _stamp(folder)
    assert cdrpm(str(scenario), "--out", str(out), env=env).returncode == 0
    assert _stamp(folder) == again, "the same numpy again: reused"


def test_the_key_covers_a_pd_scenario_and_the_robot_file_it_names(tmp_path: Path) -> None:
    """A cable_effects study's key changes with its PD scenario and that one's robot file,
    and not when nothing changed."""
    pd_text = changed("pd", {"robot": {"file": "robot.toml"}})
    _robot_file(tmp_path, 5.0)
    (tmp_path / "pd.toml").write_text(pd_text)
    study = (SCENARIO_ROOT / "cable_effects" / "kntu_cdrpm.toml").read_text()
    first_line = next(ln for ln in study.splitlines() if ln.startswith("pd_scenario"))
    (tmp_path / "effects.toml").write_text(study.replace(first_line, 'pd_scenario = "pd.toml"'))

    def key() -> str:
        return results_key(load_scenario(tmp_path / "effects.toml").inputs)

    start = key()
    assert key() == start
    names = [p.name for p, _ in load_scenario(tmp_path / "effects.toml").inputs]
    assert names == ["effects.toml", "pd.toml", "robot.toml"]
    _robot_file(tmp_path, 6.0)
    robot_edit = key()
    assert robot_edit != start
    (tmp_path / "pd.toml").write_text(pd_text + "# an edit of the PD scenario file\n")
    assert key() != robot_edit
