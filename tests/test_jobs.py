"""``cdrpm-bench run --jobs N`` through the installed console script: the scenarios of a folder
on worker processes give the results one process gives, every scenario's line is printed with
its wall time, a failure in one worker fails the run without losing the others, and a bad
``--jobs`` is refused on one line with nothing written. The run in one process and the
refusal, which start no worker, call the command's ``main`` in this process
(tests/console.py)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

from console import in_process

from bench.scenario import SCENARIO_ROOT

CLI = Path(sys.executable).parent / "cdrpm-bench"
SOURCES = {
    "balance": SCENARIO_ROOT / "open_loop" / "static_balance.toml",
    "vibration": SCENARIO_ROOT / "open_loop" / "free_vibration_plain.toml",
    "six": SCENARIO_ROOT / "open_loop" / "six_dof.toml",
}


def _folder(root: Path, tight: str = "") -> Path:
    """Three shipped open-loop scenarios cut to 0.05 s; ``tight`` gets an unmeetable bound."""
    root.mkdir()
    for name, src in SOURCES.items():
        text = re.sub(r"(?m)^duration = .*$", "duration = 0.05", src.read_text())
        text = re.sub(r"(?m)^compare_until = .*$", "", text)
        if name == tight:
            text = re.sub(r"(?m)^position_tolerance = .*$", "position_tolerance = 1e-30", text)
            if "position_tolerance = 1e-30" not in text:
                text += "\n[comparison]\nposition_tolerance = 1e-30\n"
        (root / f"{name}.toml").write_text(text)
    return root


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(CLI), "run", *args], capture_output=True, text=True, timeout=600)


def _comparisons(out: Path) -> dict[str, object]:
    return {
        sid: json.loads((out / "results" / sid / "summary.json").read_text())["comparisons"]
        for sid in SOURCES
    }


def test_workers_give_the_results_of_one_process(tmp_path: Path) -> None:
    folder = _folder(tmp_path / "scenarios")
    one, two = tmp_path / "one", tmp_path / "two"
    first = in_process(
        "run", str(folder), "--out", str(one), "--engine", "reference", "--engine", "mujoco"
    )
    second = _run(
        str(folder), "--out", str(two), "--engine", "reference", "--engine", "mujoco",
        "--jobs", "2",
    )  # fmt: skip
    assert first.returncode == 0, first.stderr
    assert second.returncode == 0, second.stderr
    for done in (first, second):
        lines = done.stdout.strip().splitlines()
        assert sorted(line.split()[1] for line in lines) == sorted(SOURCES), lines
        assert all(re.search(r"  \[\d+\.\d s\]$", line) for line in lines), lines
        assert all(line.startswith("PASS ") for line in lines), lines
    assert _comparisons(one) == _comparisons(two)


def test_a_failing_scenario_fails_the_pool_and_the_others_finish(tmp_path: Path) -> None:
    folder = _folder(tmp_path / "scenarios", tight="vibration")
    out = tmp_path / "out"
    done = _run(str(folder), "--out", str(out), "--engine", "reference", "--engine", "mujoco",
                "--jobs", "2")  # fmt: skip
    assert done.returncode == 1, done.stderr
    verdicts = {line.split()[1]: line.split()[0] for line in done.stdout.strip().splitlines()}
    assert verdicts == {"balance": "PASS", "vibration": "FAIL", "six": "PASS"}
    for sid in SOURCES:
        assert (out / "results" / sid / "summary.json").is_file()


def test_a_bad_jobs_count_is_refused_on_one_line(tmp_path: Path) -> None:
    folder = _folder(tmp_path / "scenarios")
    out = tmp_path / "out"
    done = in_process("run", str(folder), "--out", str(out), "--jobs", "0")
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == ["cdrpm-bench: --jobs: 0, expected at least 1"]
    assert not out.exists()


def test_the_last_main_job_orders_the_pool_longest_first(tmp_path: Path) -> None:
    from bench.runner.jobs import _expected_costs
    from bench.scenario import load_scenario

    folder = _folder(tmp_path / "scenarios")
    scenarios = [load_scenario(folder / f"{name}.toml") for name in SOURCES]
    by_kind = _expected_costs(tmp_path, scenarios)  # no record: an estimate by kind
    assert set(by_kind.values()) == {5.0}  # all open loops
    (tmp_path / "main_job.json").write_text(
        json.dumps({"scenarios_s": {"six": 9.0, "balance": 1.0}})
    )
    recorded = _expected_costs(tmp_path, scenarios)
    assert recorded == {"balance": 1.0, "vibration": 5.0, "six": 9.0}
