"""The cdrpm-bench command: results layout, exit statuses, bad input, resuming, and the PD
case on every engine (shortened to keep the suite fast)."""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from console import assert_run_refused

from bench.cli import main
from bench.scenario import SCENARIO_ROOT

SIX_DOF = SCENARIO_ROOT / "open_loop" / "six_dof.toml"


def _shortened(src: Path, dest: Path, duration: float, extra: str = "") -> Path:
    """A copy of a shipped scenario with a shorter duration (and extra TOML appended)."""
    text = re.sub(r"(?m)^duration = .*$", f"duration = {duration}", src.read_text())
    dest.write_text(text + extra)
    return dest


def test_list_names_every_shipped_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for path in SCENARIO_ROOT.rglob("*.toml"):
        sid = ".".join(path.relative_to(SCENARIO_ROOT).with_suffix("").parts)
        assert sid in out


def test_list_into_a_reader_that_stops_ends_quietly() -> None:
    # `cdrpm-bench list | head`: the reader closes the pipe before the list is written
    cli = Path(sys.executable).parent / "cdrpm-bench"
    proc = subprocess.Popen([str(cli), "list"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None
    assert proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 0
    assert err == "", err


def test_run_into_a_reader_that_stops_fails_on_one_line(tmp_path: Path) -> None:
    # a run whose verdict lines cannot be written is cut short: not a pass
    scenario = _shortened(SIX_DOF, tmp_path / "six.toml", 0.05)
    cli = Path(sys.executable).parent / "cdrpm-bench"
    command = [str(cli), "run", str(scenario), "--out", str(tmp_path / "out"), "--engine", "mujoco"]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None
    assert proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode().strip().splitlines()
    assert proc.wait(timeout=300) == 1
    assert err[-1] == "cdrpm-bench run: standard output closed; stopped before the end", err


def test_run_writes_results_and_resumes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = _shortened(SIX_DOF, tmp_path / "six.toml", 0.2)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out)]) == 0
    folder = out / "results" / "six"
    summary = json.loads((folder / "summary.json").read_text())
    for engine in ("reference", "mujoco", "pinocchio"):
        with (folder / f"{engine}.csv").open() as fh:
            header = next(csv.reader(fh))
        assert header[:8] == ["t", "x", "y", "z", "qw", "qx", "qy", "qz"]
        assert "wall_time_s" in summary["engines"][engine]
    for engine in ("mujoco", "pinocchio"):
        cmp = summary["comparisons"][f"{engine}_vs_reference"]
        # massless engines against the rho = 0 reference, 0.2 s at validation-grade settings
        assert cmp["against"] == "reference_massless"
        assert cmp["passed"]
        assert cmp["max_position_error_m"] < cmp["position_tolerance_m"]
    # the cable-mass effect is reported apart from the verdict, and is not zero
    assert summary["cable_mass_effect"]["max_position_error_m"] > 1e-7
    # a second run reuses the stored engine runs: same numbers, no simulation
    stamp = (folder / "reference.csv").stat().st_mtime_ns
    assert main(["run", str(scenario), "--out", str(out)]) == 0
    assert (folder / "reference.csv").stat().st_mtime_ns == stamp
    assert (
        json.loads((folder / "summary.json").read_text())["comparisons"] == summary["comparisons"]
    )


def test_failed_comparison_exits_1(tmp_path: Path) -> None:
    # a tolerance of 1e-30 m cannot be met (the engines differ at roundoff, ~1e-16 m)
    scenario = _shortened(
        SIX_DOF,
        tmp_path / "tight.toml",
        0.1,
    )
    text = scenario.read_text()
    text = re.sub(r"(?m)^position_tolerance = .*$", "position_tolerance = 1e-30", text)
    if "position_tolerance" not in text:
        text += "\n[comparison]\nposition_tolerance = 1e-30\n"
    scenario.write_text(text)
    assert (
        main(
            [
                "run",
                str(scenario),
                "--engine",
                "reference",
                "--engine",
                "mujoco",
                "--out",
                str(tmp_path / "out"),
            ]
        )
        == 1
    )


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        ("\nbogus = 1\n", "bogus"),
        ("\n[time]\nduration = -1.0\n", "time"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path: Path, edit: str, key: str) -> None:
    scenario = tmp_path / "bad.toml"
    text = SIX_DOF.read_text()
    if "[time]" in edit:
        text = re.sub(r"(?m)^duration = .*$", "duration = -1.0", text)
    else:
        text = edit + text
    scenario.write_text(text)
    assert_run_refused(scenario, tmp_path / "out", key)


def test_missing_file_and_unknown_engine_exit_2(tmp_path: Path) -> None:
    assert main(["run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    with pytest.raises(SystemExit) as exc:
        main(["run", str(SIX_DOF), "--engine", "bullet"])
    assert exc.value.code == 2
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_pd_tracks_and_engines_agree(tmp_path: Path) -> None:
    """The six-DOF PD scenario over its first 2.5 s (the 2 s ramp and beyond): tracking
    within the paper's 0.1 mm and 0.05 degree on every engine, MuJoCo and Pinocchio
    agreeing with the massless reference to 1e-8 m / rad, clips counted (none expected:
    tensions stay near the 100 N pretension)."""
    scenario = _shortened(SCENARIO_ROOT / "pd" / "six_dof.toml", tmp_path / "pd.toml", 2.5)
    assert main(["run", str(scenario), "--out", str(tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "results" / "pd" / "summary.json").read_text())
    for engine, metrics in summary["tracking"].items():
        assert metrics["max_tracking_position_error_m"] < 1e-4, engine
        assert metrics["max_tracking_orientation_error_rad"] < 8.73e-4, engine
        assert summary["engines"][engine]["clips"] == 0
    for cmp in summary["comparisons"].values():
        assert cmp["passed"]
    # Fig. 6: radial inertial force well under 0.1 % of the tension at this acceleration
    assert summary["cable_inertia"]["max_radial_to_tension_ratio"] < 1e-3


def test_engine_failure_is_recorded_and_others_kept(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A solver error part-way through one engine's run is recorded in summary.json with its
    reason; the other engines' results are kept, and the exit status is 1."""
    from bench.engines import ENGINES

    def broken(self: object, t_out: object, tensions: object, wrench: object) -> None:
        raise RuntimeError("step size underflow (injected)")

    monkeypatch.setattr(ENGINES["pinocchio"], "_advance", broken)
    scenario = _shortened(SIX_DOF, tmp_path / "six.toml", 0.1)
    assert main(["run", str(scenario), "--out", str(tmp_path / "out")]) == 1
    summary = json.loads((tmp_path / "out" / "results" / "six" / "summary.json").read_text())
    assert "injected" in summary["engines"]["pinocchio"]["error"]
    assert summary["comparisons"]["pinocchio_vs_reference"]["passed"] is False
    assert summary["comparisons"]["mujoco_vs_reference"]["passed"] is True
    assert (tmp_path / "out" / "results" / "six" / "mujoco.csv").exists()
