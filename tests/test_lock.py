"""The environment is the lock's: ``requirements.lock`` pins every package with its hashes,
``make setup`` installs exactly it, and the committed report ran on its versions.

``pyproject.toml`` keeps version ranges for users of the package as a library; the lock is one
resolution of those ranges (``make lock``), and these tests tie the three together.
"""

from __future__ import annotations

import json
import re
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "requirements.lock"
#: A pinned line of the lock: ``name==version`` at the start of a line, hashes follow.
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)", re.MULTILINE)


def locked() -> dict[str, str]:
    """Every package of the lock, by canonical name, with its exact version."""
    text = LOCK.read_text(encoding="utf-8")
    return {canonicalize_name(name): version for name, version in PIN.findall(text)}


def declared() -> list[Requirement]:
    """The runtime and test requirements of ``pyproject.toml``."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    lines = [*project["dependencies"], *project["optional-dependencies"]["test"]]
    return [Requirement(line) for line in lines]


def test_every_locked_line_is_pinned_and_hashed() -> None:
    text = LOCK.read_text(encoding="utf-8")
    entries = [line for line in text.splitlines() if line and not line[0].isspace()]
    entries = [line for line in entries if not line.startswith("#")]
    assert len(entries) == len(locked()) > 20, entries[:5]
    # each entry is followed by at least one sha256 hash (pip and uv refuse unhashed lines
    # under --require-hashes)
    blocks = re.split(r"\n(?=[A-Za-z0-9])", text.split("\n", 1)[1])
    for block in blocks:
        if PIN.match(block):
            assert "--hash=sha256:" in block, block.splitlines()[0]


def test_the_lock_satisfies_every_declared_range() -> None:
    pins = locked()
    for requirement in declared():
        name = canonicalize_name(requirement.name)
        assert name in pins, f"{requirement.name} is declared but not locked"
        assert requirement.specifier.contains(pins[name], prereleases=True), (
            f"locked {name}=={pins[name]} is outside the declared {requirement}"
        )


def test_the_installed_versions_are_the_locks() -> None:
    wrong = []
    for name, version in locked().items():
        try:
            installed = metadata.version(name)
        except metadata.PackageNotFoundError:
            wrong.append(f"{name}: locked {version}, not installed")
            continue
        if installed != version:
            wrong.append(f"{name}: locked {version}, installed {installed}")
    assert not wrong, "run `make setup`:\n" + "\n".join(wrong)


def _report_versions() -> dict[str, str]:
    """The library versions every committed summary records, which must be one set."""
    seen: dict[str, set[str]] = {}
    for path in sorted((ROOT / "reports" / "results").glob("*/summary.json")):
        versions = json.loads(path.read_text(encoding="utf-8"))["provenance"]["versions"]
        for name, version in versions.items():
            seen.setdefault(canonicalize_name(name), set()).add(version)
    mixed = {name: sorted(v) for name, v in seen.items() if len(v) > 1}
    assert not mixed, f"the committed results ran on several versions: {mixed}"
    return {name: next(iter(v)) for name, v in seen.items()}


def test_the_committed_report_ran_on_the_locked_versions() -> None:
    report = _report_versions()
    assert {"numpy", "mujoco", "pin"} <= set(report), report
    pins = locked()
    differ = {n: (v, pins.get(n)) for n, v in report.items() if pins.get(n) != v}
    assert not differ, f"report ran on {differ} (report, lock): regenerate the report"


@pytest.mark.parametrize("name", ["numpy", "scipy", "mujoco", "pin", "scikit-sundae", "daqp"])
def test_the_readme_names_the_reports_versions(name: str) -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    version = _report_versions()[canonicalize_name(name)]
    assert f"{name} {version}" in readme, f"README does not say {name} {version}"
