"""The import direction between the layers (ARCHITECTURE.md), read from the source.

Every module of ``cdrpm_ref`` and ``bench`` is parsed (``ast``) and each of its imports is
resolved to a dotted module name: module-level, inside functions, under ``TYPE_CHECKING``
alike, relative imports included; ``from X import a`` counts as importing ``X`` and ``X.a``.
A rule forbids a layer some modules; a name matches a forbidden module when it is that
module or inside it.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("cdrpm_ref", "bench")

RUNNERS = ("bench.run", "bench.cases", "bench.sweep", "bench.perf", "bench.progress", "bench.cli")
ENGINES = ("bench.engines", "mujoco", "pinocchio")
INTEGRATORS = (
    "cdrpm_ref.integrate",
    "cdrpm_ref.batch",  # also cdrpm_ref.batch_numba: prefix of the name, see _inside
    "sksundae",
    "scipy.integrate",
)

#: The workspace methods (the report shows their stored answers, it computes none).
WORKSPACE_METHODS = ("cdrpm_ref.workspace", "cdrpm_ref.workspace_kernel", "cdrpm_ref.workspace_lp")


@dataclass(frozen=True)
class Rule:
    """Modules named ``layer`` (or inside it) import none of ``forbidden``."""

    layer: str
    forbidden: tuple[str, ...]
    why: str


RULES = (
    Rule("cdrpm_ref", ("bench",), "the reference model stands alone"),
    Rule("bench.engines", (*RUNNERS, "bench.report"), "engines are driven, they drive nothing"),
    Rule(
        "bench.report",
        (*ENGINES, *RUNNERS, *INTEGRATORS, *WORKSPACE_METHODS),
        "the report reads stored results only",
    ),
    Rule(
        "bench.scenario",
        (*RUNNERS, "bench.report", "mujoco", "pinocchio"),
        "the schema is read by runners and the report alike",
    ),
    Rule("bench.results", (*RUNNERS, *ENGINES, "bench.report"), "results are plain files"),
    Rule("bench.desired", (*RUNNERS, *ENGINES, "bench.report"), "trajectories are maths"),
    Rule("bench.caspr", (*RUNNERS, *ENGINES, "bench.report"), "the importer writes files only"),
    Rule("bench.library", (*RUNNERS, *ENGINES, "bench.report"), "templates write files only"),
    *(
        Rule(runner, ("bench.report", "bench.cli"), "runners store results, the report reads them")
        for runner in ("bench.run", "bench.cases", "bench.sweep", "bench.perf", "bench.progress")
    ),
    Rule("bench.draw", ("bench", "cdrpm_ref"), "the drawing child process stands alone"),
)


def _inside(name: str, prefix: str) -> bool:
    """``name`` is ``prefix`` or a module inside it; ``cdrpm_ref.batch`` also covers
    ``cdrpm_ref.batch_numba`` (the batch kernels)."""
    if prefix == "cdrpm_ref.batch":
        return name.startswith(prefix)
    return name == prefix or name.startswith(prefix + ".")


def module_name(path: Path) -> str:
    """Dotted name of a source file under the repository root."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path) -> list[tuple[str, int]]:
    """Every module a file imports, with the line, resolved to absolute dotted names."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: list[tuple[str, int]] = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            found.append((target, node.lineno))
            found += [(f"{target}.{alias.name}", node.lineno) for alias in node.names]
    return found


SOURCES = sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def violations(rule: Rule, sources: list[Path]) -> list[str]:
    """One line per forbidden import of a rule's layer."""
    out = []
    for path in sources:
        if not _inside(module_name(path), rule.layer):
            continue
        for target, line in imports(path):
            bad = [f for f in rule.forbidden if _inside(target, f)]
            if bad:
                out.append(f"{path.relative_to(ROOT)}:{line} imports {target} ({rule.why})")
    return out


@pytest.mark.parametrize("rule", RULES, ids=[r.layer for r in RULES])
def test_import_direction(rule: Rule) -> None:
    layer = [p for p in SOURCES if _inside(module_name(p), rule.layer)]
    assert layer, f"no module in {rule.layer}: the rule would hold vacuously"
    found = violations(rule, SOURCES)
    assert not found, "\n".join(found)


def test_the_import_reader_sees_every_form() -> None:
    """The reader resolves plain, from, relative and function-level imports (so that the
    rules above cannot pass because an import went unseen)."""
    assert "bench.cases" in {t for t, _ in imports(ROOT / "bench" / "run.py")}
    found = {t for t, _ in imports(ROOT / "bench" / "engines" / "mujoco.py")}
    assert {"mujoco", "bench.mjcf", "bench.engines.conventions", "bench.engines.base"} <= found
    # function-level import (the tolerance entry imports the sweep in its body)
    assert "bench.sweep" in {t for t, _ in imports(ROOT / "bench" / "cases" / "tolerance.py")}
    # a package's own relative import resolves against the package itself
    found = {t for t, _ in imports(ROOT / "bench" / "engines" / "__init__.py")}
    assert "bench.engines.base" in found


# ---------------------------------------------------------------- registries, not branches
def _kind_comparisons(path: Path) -> list[int]:
    """Lines comparing something's ``.kind`` (``scenario.kind == "pd"``, ``kind in (...)``)."""
    lines = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            if any(isinstance(s, ast.Attribute) and s.attr == "kind" for s in sides):
                lines.append(node.lineno)
    return lines


def test_every_scenario_kind_has_a_case_and_runners_do_not_branch_on_it() -> None:
    from bench.cases import CASES
    from bench.scenario import KINDS

    assert set(CASES) == set(KINDS)
    runners = [ROOT / "bench" / "run.py", *sorted((ROOT / "bench" / "cases").glob("*.py"))]
    found = {str(p.relative_to(ROOT)): _kind_comparisons(p) for p in runners}
    assert not any(found.values()), found


def test_the_scenario_schema_names_no_simulator() -> None:
    """Engine settings come from the engines: the schema spells no engine's name but the
    reference's (whose ``cable_model`` the controller's model takes)."""
    for path in sorted((ROOT / "bench" / "scenario").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                assert node.value not in ("mujoco", "pinocchio"), f"{path}:{node.lineno}"
