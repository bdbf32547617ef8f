"""The package works outside its folder: a wheel built from the sources, installed (not
editable), runs ``cdrpm-bench list``, ``run`` of a shipped scenario by its id and ``report``
from an empty working folder, reading its scenarios, robots and templates as package data.

How it is installed, and why: the wheel goes into a folder of its own with ``uv pip install
--no-deps --target``, and its own console script ``<folder>/bin/cdrpm-bench`` runs with
``PYTHONPATH=<folder>`` alone. The dependencies are the test's own interpreter's (that
interpreter runs the script), so nothing is downloaded; a fresh ``python -m venv`` would not
see them (``--system-site-packages`` exposes the base interpreter's packages, not this
environment's). The editable install of the checkout stays on that interpreter's path, but
its finder comes after the path entries, so the installed copy is imported first; each test
checks that the code and the data it used come from the installed folder, and the working
folder is an empty temporary one, so neither the checkout nor the working folder can supply a
file.

The shipped-id lookup of ``run`` (``bench.scenario.shipped_path``) and the example of
``docs/python_api.md`` are checked here too.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest
from console import in_process

from bench.scenario import SCENARIO_ROOT, STUDIES_ROOT, find_scenarios, shipped_path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
VERSION = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
#: The package data the wheel must hold: every file of these folders.
DATA = ("bench/models", "bench/scenarios", "bench/studies", "bench/report/templates")
#: The shipped scenario run from the installed package: fast, and it reads a library robot's
#: robot.toml (package data) through its ``[robot] file``.
SCENARIO_ID = "library.acrobot.static_balance"


def _data_files() -> set[str]:
    """The package-data files of the checkout, as paths relative to its root."""
    return {
        p.relative_to(ROOT).as_posix()
        for folder in DATA
        for p in (ROOT / folder).rglob("*")
        if p.is_file() and "__pycache__" not in p.parts
    }


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A wheel built from a copy of the sources (so the build writes nothing into the
    checkout)."""
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, src / name)
    skip = shutil.ignore_patterns("__pycache__", "*.pyc", ".lock")
    for package in ("bench", "cdrpm_ref"):
        shutil.copytree(ROOT / package, src / package, ignore=skip)
    dist = tmp_path_factory.mktemp("dist")
    # the build backend is the lock's setuptools, installed in this venv (no download)
    command = [str(BIN / "uv"), "build", "--quiet", "--wheel", "--no-build-isolation"]
    subprocess.run(
        [*command, "--python", sys.executable, "--out-dir", str(dist), str(src)],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    (found,) = dist.glob("*.whl")
    return found


@pytest.fixture(scope="module")
def site(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel installed, without its dependencies, into a folder of its own."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run(
        [str(BIN / "uv"), "pip", "install", "--quiet", "--no-deps"]
        + ["--python", sys.executable, "--target", str(target), str(wheel)],
        check=True,
        capture_output=True,
        text=True,
        timeout=120,
    )
    return target


def _installed(
    site: Path, cwd: Path, *args: str, timeout: float = 300
) -> subprocess.CompletedProcess[str]:
    """The installed console script, run in ``cwd`` with only the installed folder on
    ``PYTHONPATH``."""
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run(
        [str(site / "bin" / "cdrpm-bench"), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.slow
def test_the_wheel_holds_every_model_scenario_study_and_template(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    data = _data_files()
    assert any(n.startswith("bench/models/acrobot/caspr/") for n in data)
    assert data - names == set(), "package data left out of the wheel"
    assert {n for n in names if n.startswith(DATA)} == data
    assert "bench/cli.py" in names
    assert "cdrpm_ref/__init__.py" in names


@pytest.mark.slow
def test_the_installed_script_imports_the_installed_package(site: Path, tmp_path: Path) -> None:
    """The script's shebang is this interpreter; the code, the scenarios, the robots and the
    templates it finds are the installed folder's, not the checkout's."""
    script = (site / "bin" / "cdrpm-bench").read_text()
    assert script.startswith(f"#!{sys.executable}")
    probe = (
        "import json, bench, cdrpm_ref\n"
        "from bench.scenario import SCENARIO_ROOT, STUDIES_ROOT\n"
        "from bench.robots.folders import MODELS_ROOT\n"
        "from bench.report.build import TEMPLATES\n"
        "print(json.dumps([bench.__file__, cdrpm_ref.__file__, str(SCENARIO_ROOT),\n"
        "    str(STUDIES_ROOT), str(MODELS_ROOT), str(TEMPLATES)]))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    proc = subprocess.run(
        [sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    for path in json.loads(proc.stdout):
        assert Path(path).is_relative_to(site), path
        assert Path(path).exists(), path


@pytest.mark.slow
def test_list_from_another_folder(site: Path, tmp_path: Path) -> None:
    proc = _installed(site, tmp_path, "list")
    assert proc.returncode == 0, proc.stderr
    listed = [line.split()[0] for line in proc.stdout.splitlines()]
    shipped = [
        ".".join(p.relative_to(SCENARIO_ROOT).with_suffix("").parts)
        for p in sorted(SCENARIO_ROOT.rglob("*.toml"))
    ]
    assert sorted(listed) == sorted(shipped)
    assert SCENARIO_ID in listed
    assert list(tmp_path.iterdir()) == [], "list wrote into the working folder"


@pytest.mark.slow
def test_run_by_id_and_report_from_another_folder(site: Path, tmp_path: Path) -> None:
    """A shipped scenario run by its id, then the report of its results, in an empty working
    folder: the summary names the installed scenario file and, outside any checkout, no commit
    and the package's version; the report says so too."""
    proc = _installed(site, tmp_path, "run", SCENARIO_ID, "--out", "out")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"PASS {SCENARIO_ID} "), proc.stdout
    folder = tmp_path / "out" / "results" / SCENARIO_ID
    summary = json.loads((folder / "summary.json").read_text())
    assert Path(summary["path"]) == site / "bench" / "scenarios" / "library" / "acrobot" / (
        "static_balance.toml"
    )
    assert summary["robot"]["name"] == "acrobot"
    assert summary["provenance"]["commit"] is None
    assert summary["provenance"]["worktree_modified"] is None
    assert summary["provenance"]["package_version"] == VERSION
    assert {p.name for p in tmp_path.iterdir()} == {"out"}

    proc = _installed(site, tmp_path, "report", "out/results", "--out", "rep", "--jobs", "1")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["written", "rep/index.html", "written", "rep/report.pdf"]
    html = (tmp_path / "rep" / "index.html").read_text()
    assert (tmp_path / "rep" / "report.pdf").read_bytes().startswith(b"%PDF")
    assert f"no git commit (installed cdrpm-bench {VERSION})" in html
    assert SCENARIO_ID in html
    assert {p.name for p in tmp_path.iterdir()} == {"out", "rep"}


# ------------------------------------------------------------------ shipped scenarios by id
def test_an_id_names_a_shipped_file_a_folder_or_a_study() -> None:
    assert shipped_path("open_loop.six_dof") == SCENARIO_ROOT / "open_loop" / "six_dof.toml"
    assert shipped_path("open_loop") == SCENARIO_ROOT / "open_loop"
    assert shipped_path("tolerance_readings") == STUDIES_ROOT / "tolerance_readings.toml"
    folder = find_scenarios(["pd"])
    assert folder == sorted((SCENARIO_ROOT / "pd").rglob("*.toml"))
    for name in ("open_loop.nope", "open_loop/six_dof", "six_dof.toml", "open_loop..six_dof", ""):
        assert shipped_path(name) is None, name


def test_a_path_in_the_working_folder_comes_before_an_id(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A file or folder of the working folder that happens to be spelt like an id is the one
    taken."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "open_loop").mkdir()
    mine = tmp_path / "open_loop" / "mine.toml"
    mine.write_text("")
    assert [p.resolve() for p in find_scenarios(["open_loop"])] == [mine]
    assert find_scenarios(["open_loop.six_dof"]) == [SCENARIO_ROOT / "open_loop" / "six_dof.toml"]


def test_run_of_an_unknown_id_is_refused(tmp_path: Path) -> None:
    """Neither a path nor a shipped id: exit status 2, one line naming it, nothing written
    (``main`` in this process, in the empty folder: the console script's ``run`` from another
    folder is checked above)."""
    proc = in_process("run", "open_loop.no_such_scenario", "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "open_loop.no_such_scenario" in lines[0]
    assert "no such file or folder, nor a shipped scenario's id" in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_run_by_id_runs_the_shipped_file(tmp_path: Path) -> None:
    """``run ID`` from an empty folder runs the shipped scenario: its summary names the
    shipped file (``main`` in this process, in that folder)."""
    proc = in_process(
        "run", "open_loop.static_balance", "--engine", "reference", "--out", "out", cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    summary_file = tmp_path / "out" / "results" / "open_loop.static_balance" / "summary.json"
    summary = json.loads(summary_file.read_text())
    assert Path(summary["path"]) == SCENARIO_ROOT / "open_loop" / "static_balance.toml"
    assert list(summary["engines"]) == ["reference"]


# ---------------------------------------------------------------- the Python API's example
def test_the_python_api_example_runs(tmp_path: Path) -> None:
    """The code block of ``docs/python_api.md``, run in an empty working folder, prints what
    it says and stores the run it reads back."""
    text = (ROOT / "docs" / "python_api.md").read_text()
    (block,) = re.findall(r"```python\n(.*?)```", text, re.S)
    script = tmp_path / "example.py"
    script.write_text(block)
    work = tmp_path / "work"
    work.mkdir()
    proc = subprocess.run(
        [sys.executable, str(script)], cwd=work, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("8 cables, G moved ")
    assert lines[1].startswith("library.acrobot.static_balance open_loop acrobot ")
    assert re.fullmatch(r"1001 samples; G moved at most \S+ m; passed: True", lines[2]), lines[2]
    assert (work / "out" / "library.acrobot.static_balance" / "reference.csv").is_file()


@pytest.mark.slow
def test_validate_a_library_robot_by_name_from_another_folder(site: Path, tmp_path: Path) -> None:
    """``validate`` of a library robot by its name from the installed package, in an empty
    working folder, one quick check on the reference engine: the robot is the installed
    model, its verdict passes, and nothing is written beside the output folder."""
    proc = _installed(site, tmp_path, "validate", "acrobot", "--quick", "--check",
                      "static_balance", "--engine", "reference", "--out", "v")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    record = json.loads((tmp_path / "v" / "validation.json").read_text())
    assert Path(record["robot"]["folder"]) == site / "bench" / "models" / "acrobot"
    verdicts = {v["check"]: v["status"] for v in record["verdicts"]}
    assert verdicts["static_balance"] == "pass"
    assert {p.name for p in tmp_path.iterdir()} == {"v"}
    assert (tmp_path / "v" / "report.pdf").read_bytes().startswith(b"%PDF")
