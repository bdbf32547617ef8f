"""Provenance: a work tree is "modified" when tracked code changed, not when the main job
rewrote its own output under ``reports/``."""

from __future__ import annotations

import subprocess
from pathlib import Path

from bench.store.provenance import git_state, provenance


def _git(root: Path, *args: str) -> None:
    subprocess.run(["git", *args], cwd=root, check=True, capture_output=True)


def test_generated_reports_do_not_make_the_tree_modified(tmp_path: Path) -> None:
    """Editing a tracked file under reports/ keeps the tree clean; editing code does not."""
    _git(tmp_path, "init", "-q")
    (tmp_path / "reports").mkdir()
    (tmp_path / "reports" / "summary.json").write_text("{}\n")
    (tmp_path / "code.py").write_text("x = 1\n")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "first")
    commit, modified = git_state(tmp_path)
    assert len(commit) >= 7
    assert modified is False
    (tmp_path / "reports" / "summary.json").write_text('{"rerun": true}\n')
    assert git_state(tmp_path)[1] is False
    (tmp_path / "code.py").write_text("x = 2\n")
    assert git_state(tmp_path)[1] is True


def test_outside_a_checkout_there_is_no_commit(tmp_path: Path) -> None:
    """No git repository: no commit and the state None, never "clean"."""
    assert git_state(tmp_path) == (None, None)


def test_a_folder_inside_another_checkout_is_not_its_code(tmp_path: Path) -> None:
    """A package installed in a folder of some other checkout (a virtual environment inside
    it) does not take that checkout's commit: only the top of a work tree has one."""
    _git(tmp_path, "init", "-q")
    (tmp_path / "code.py").write_text("x = 1\n")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "first")
    inner = tmp_path / "venv" / "site-packages"
    inner.mkdir(parents=True)
    assert git_state(tmp_path)[0] is not None
    assert git_state(inner) == (None, None)


def test_provenance_names_the_libraries_and_the_cpu() -> None:
    """Every summary's provenance holds the simulation libraries' versions and the CPU."""
    doc = provenance(("numba",))
    assert {"numpy", "mujoco", "pin", "scikit-sundae", "numba"} <= set(doc["versions"])
    assert doc["cpu"]
    assert doc["date"]
    assert "package_version" in doc
