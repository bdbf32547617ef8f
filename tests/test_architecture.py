"""The import direction between the layers (ARCHITECTURE.md), read from the source.

Every module of ``cdrpm_ref`` and ``bench`` is parsed (``ast``) and each of its imports is
resolved to a dotted module name: module-level, inside functions, under ``TYPE_CHECKING``
alike, relative imports included; ``from X import a`` counts as importing ``X`` and ``X.a``.
A rule forbids a layer some modules; a name matches a forbidden module when it is that
module or inside it.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("cdrpm_ref", "bench")

RUNNERS = ("bench.runner", "bench.cases", "bench.perf", "bench.cli")
ENGINES = ("bench.engines", "mujoco", "pinocchio")
#: The integrators: the reference model's, the compiled kernels, SUNDIALS and scipy's.
INTEGRATORS = ("cdrpm_ref.rigid.integrate", "cdrpm_ref.kernels", "sksundae", "scipy.integrate")

#: The workspace methods (the report shows their stored answers, it computes none).
WORKSPACE_METHODS = (
    "cdrpm_ref.workspaces.geometric",
    "cdrpm_ref.workspaces.kernel",
    "cdrpm_ref.workspaces.lp",
)
#: What writes files of robots, for data layers beside it (the MJCF sits below the engines).
FILE_WRITERS_MUST_NOT = (*RUNNERS, *ENGINES, "bench.report")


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
    Rule("bench.store", FILE_WRITERS_MUST_NOT, "stored results are plain files"),
    Rule("bench.scenario.desired", FILE_WRITERS_MUST_NOT, "trajectories are maths"),
    Rule(
        "bench.robots.mjcf",
        (*RUNNERS, "bench.engines", "pinocchio", "bench.report", "bench.scenario"),
        "the engines build their models from it (MuJoCo loads it)",
    ),
    Rule("bench.robots.caspr", FILE_WRITERS_MUST_NOT, "the importer writes files only"),
    Rule("bench.robots.library", FILE_WRITERS_MUST_NOT, "templates write files only"),
    Rule("bench.robots.preset", FILE_WRITERS_MUST_NOT, "the preset's folder is files only"),
    *(
        Rule(runner, ("bench.report", "bench.cli"), "runners store results, the report reads them")
        for runner in ("bench.runner", "bench.cases", "bench.perf")
    ),
    Rule("bench.cli", ("mujoco", "pinocchio"), "the command reaches engines by their registry"),
    Rule("bench.robots.draw", ("bench", "cdrpm_ref"), "the drawing child process stands alone"),
    Rule(
        "bench.robots",
        ("bench.runner", "bench.cases", "bench.perf", "bench.cli", "bench.report"),
        "robots are files, written below the runners",
    ),
)

#: Modules under no layer: the bench's root package, a docstring that imports nothing.
UNLAYERED = ("bench",)


def _inside(name: str, prefix: str) -> bool:
    """``name`` is ``prefix`` or a module inside it."""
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
    assert "bench.cases" in {t for t, _ in imports(ROOT / "bench" / "runner" / "run.py")}
    found = {t for t, _ in imports(ROOT / "bench" / "engines" / "mujoco.py")}
    assert {"mujoco", "bench.robots.mjcf", "bench.engines.conventions"} <= found
    # function-level import (the command imports the benchmark in its body)
    assert "bench.perf" in {t for t, _ in imports(ROOT / "bench" / "cli.py")}
    # a package's own relative import resolves against the package itself
    found = {t for t, _ in imports(ROOT / "bench" / "engines" / "__init__.py")}
    assert "bench.engines.base" in found
    # a sub-module's relative import resolves against its package
    found = {t for t, _ in imports(ROOT / "bench" / "scenario" / "sections.py")}
    assert "bench.scenario.schema" in found


# ------------------------------------------------------------------------- no import cycle
MODULES = {module_name(p): p for p in SOURCES}


def _packages_loaded(importer: str, target: str, modules: dict[str, Path]) -> list[str]:
    """The project packages Python loads to import ``target`` from ``importer``: ``target``'s
    parent packages that do not hold ``importer`` (those are loaded already)."""
    parts = target.split(".")
    parents = (".".join(parts[:k]) for k in range(1, len(parts)))
    return [p for p in parents if p in modules and not _inside(importer, p)]


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the project modules it imports (every form, function level included), and the
    packages those imports load (importing ``a.b.c`` from outside ``a.b`` runs
    ``a/b/__init__.py``)."""
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        targets = {t for t, _ in imports(path) if t in modules and t != name}
        graph[name] = targets | {
            p for t in targets for p in _packages_loaded(name, t, modules) if p != name
        }
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative), each
    sorted, in sorted order: every import cycle lies inside one."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    top = stack.pop()
                    on_stack.discard(top)
                    component.append(top)
                    if top == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return sorted(found)


def test_the_cycle_finder_finds_loops_and_only_loops() -> None:
    """Three cycles of the kinds the bench once had: a constant read back up a chain, two
    modules reading each other in function bodies, a package and a sub-module importing its
    ``__init__``; and a diamond, which is no cycle."""
    graph = {
        "scenario": {"limits"},
        "limits": {"tolerance"},
        "tolerance": {"scenario"},
        "results": {"storage"},
        "storage": {"results"},
        "report": {"report.build"},
        "report.build": {"report", "figures"},
        "figures": set(),
        "top": {"left", "right"},
        "left": {"bottom"},
        "right": {"bottom"},
        "bottom": set(),
    }
    assert cycles(graph) == [
        ["limits", "scenario", "tolerance"],
        ["report", "report.build"],
        ["results", "storage"],
    ]
    assert cycles({k: v for k, v in graph.items() if k in ("top", "left", "right", "bottom")}) == []


def test_an_import_of_a_sub_module_loads_its_package() -> None:
    """Importing ``bench.scenario.table`` from outside ``bench.scenario`` runs the package's
    ``__init__``, which imports the scenario's readers: a module those readers import may not
    import the table from outside the package (the loop the input reader once closed)."""
    assert _packages_loaded("bench.cli", "bench.scenario.table", MODULES) == ["bench.scenario"]
    assert _packages_loaded("bench.scenario.inputs", "bench.scenario.table", MODULES) == []
    assert _packages_loaded("bench.cli", "bench", MODULES) == []


def test_no_import_cycle() -> None:
    """No two modules of the project import each other, directly or through others, counting
    imports in function bodies and under ``TYPE_CHECKING``, and the packages an import loads."""
    graph = import_graph(MODULES)
    found = cycles(graph)
    lines = []
    for component in found:
        inside = set(component)
        edges = [
            f"{MODULES[a].relative_to(ROOT)}:{line} imports {t}"
            for a in component
            for t, line in imports(MODULES[a])
            if t != a and ({t} | set(_packages_loaded(a, t, MODULES))) & inside
        ]
        lines.append(" <-> ".join(component) + "\n    " + "\n    ".join(edges))
    assert not found, "import cycles:\n" + "\n".join(lines)


# ---------------------------------------------------------------- every module in a layer
def test_every_module_is_in_a_layer_under_a_rule() -> None:
    """Each module lies inside some rule's layer (the root package's docstring aside)."""
    loose = [
        name
        for name in MODULES
        if name not in UNLAYERED and not any(_inside(name, r.layer) for r in RULES)
    ]
    assert not loose, f"modules under no layer rule: {loose}"
    for name in UNLAYERED:
        assert not imports(MODULES[name]), f"{name} imports something: give it a layer"


def _concept_table() -> list[str]:
    """The ``module`` cells of ARCHITECTURE.md's "Where each concept lives" table."""
    text = (ROOT / "ARCHITECTURE.md").read_text()
    section = text.split("## Where each concept lives", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")]
    assert rows[0].split("|")[2].strip() == "module", rows[0]
    return [row.rsplit("|", 2)[1] for row in rows[2:]]


def test_the_concept_table_names_every_module() -> None:
    """Every source file is named in ARCHITECTURE.md's concept table, by its path, and every
    path the table names exists."""
    cells = _concept_table()
    named = {m for cell in cells for m in re.findall(r"`([^`]+)`", cell)}
    files = {n for n in named if n.endswith(".py")}
    folders = {n.rstrip("/") for n in named if n.endswith("/")}
    missing = []
    for path in SOURCES:
        rel = path.relative_to(ROOT).as_posix()
        if module_name(path) in UNLAYERED:
            continue
        if rel in files or (path.name == "__init__.py" and str(Path(rel).parent) in folders):
            continue
        missing.append(rel)
    assert not missing, f"modules the concept table leaves out: {missing}"
    absent = [n for n in files | folders if not (ROOT / n).exists()]
    assert not absent, f"the concept table names paths that do not exist: {absent}"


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
    from bench.cases.registry import CASES
    from bench.scenario import KINDS

    assert set(CASES) == set(KINDS)
    runners = [
        ROOT / "bench" / "runner" / "run.py",
        *sorted((ROOT / "bench" / "cases").glob("*.py")),
    ]
    found = {str(p.relative_to(ROOT)): _kind_comparisons(p) for p in runners}
    assert not any(found.values()), found


def test_the_scenario_schema_names_no_simulator() -> None:
    """Engine settings come from the engines: the schema spells no engine's name but the
    reference's (whose ``cable_model`` the controller's model takes)."""
    for path in sorted((ROOT / "bench" / "scenario").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                assert node.value not in ("mujoco", "pinocchio"), f"{path}:{node.lineno}"
