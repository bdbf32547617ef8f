"""The paper's equations in the code: the index ``docs/equations.md`` against the anchors.

An anchor is the phrase ``Implements eq. (N)`` in a comment or docstring. Every source file of
``cdrpm_ref`` and ``bench`` is read as text; each row of the index names a file and a function
(``name`` or ``Class.method``), found with ``ast``, whose lines must hold that equation's
anchor. Each equation is anchored exactly once, and the index lists the paper's equations the
bench implements: (2), (6), (7)-(13), (19)-(21).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
INDEX = ROOT / "docs" / "equations.md"
ANCHOR = re.compile(r"Implements eq\. \((\d+)\)(, corrected)?")
ROW = re.compile(
    r"^\|\s*\((\d+)\)\s*\|.*\|\s*(printed|corrected)\s*\|\s*`([^`]+)`\s*\|\s*`([^`]+)`\s*\|\s*$"
)
#: The equations the index must cover: the paper's (2), (6), (7)-(13) and (19)-(21).
REQUIRED = {2, 6, *range(7, 14), 19, 20, 21}
SOURCES = sorted(p for pkg in ("cdrpm_ref", "bench") for p in (ROOT / pkg).rglob("*.py"))


def index_rows() -> list[tuple[int, str, str, str]]:
    """(equation, printed or corrected, file, function) per row of the index."""
    rows = []
    for line in INDEX.read_text().splitlines():
        m = ROW.match(line)
        if m:
            rows.append((int(m.group(1)), m.group(2), m.group(3), m.group(4)))
    return rows


def anchors() -> dict[int, list[tuple[Path, int, bool]]]:
    """Every anchor in the sources: equation -> (file, line, says corrected)."""
    found: dict[int, list[tuple[Path, int, bool]]] = {}
    for path in SOURCES:
        for k, line in enumerate(path.read_text().splitlines(), start=1):
            for m in ANCHOR.finditer(line):
                found.setdefault(int(m.group(1)), []).append((path, k, bool(m.group(2))))
    return found


def function_lines(path: Path, qualname: str) -> tuple[int, int]:
    """First and last line of a function (``name`` or ``Class.method``) in a file."""
    tree = ast.parse(path.read_text(), str(path))
    parts = qualname.split(".")
    body: list[ast.stmt] = tree.body
    node: ast.AST | None = None
    for part in parts:
        node = next(
            (
                n
                for n in body
                if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef)
                and n.name == part
            ),
            None,
        )
        if node is None:
            raise LookupError(f"{path}: no {qualname}")
        body = node.body  # type: ignore[attr-defined]
    assert isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef), qualname
    return node.lineno, int(node.end_lineno or node.lineno)


def test_the_index_lists_every_equation_the_bench_implements() -> None:
    rows = index_rows()
    numbers = [r[0] for r in rows]
    assert len(numbers) == len(set(numbers)), f"an equation listed twice: {numbers}"
    assert set(numbers) == REQUIRED, sorted(set(numbers) ^ REQUIRED)


def test_each_equation_is_anchored_exactly_once() -> None:
    found = anchors()
    assert set(found) == REQUIRED, f"anchored but not required, or missing: {sorted(found)}"
    twice = {n: [f"{p.relative_to(ROOT)}:{k}" for p, k, _ in v] for n, v in found.items()}
    assert all(len(v) == 1 for v in twice.values()), {n: v for n, v in twice.items() if len(v) > 1}


@pytest.mark.parametrize("row", index_rows(), ids=lambda r: f"eq{r[0]}")
def test_the_index_names_the_function_holding_the_anchor(row: tuple[int, str, str, str]) -> None:
    number, status, file, function = row
    path = ROOT / file
    assert path.is_file(), f"eq. ({number}): {file} does not exist"
    first, last = function_lines(path, function)
    here = [(k, c) for p, k, c in anchors().get(number, []) if p == path and first <= k <= last]
    assert here, f"eq. ({number}): no anchor in {file}:{function} (lines {first}-{last})"
    assert here[0][1] == (status == "corrected"), f"eq. ({number}): the index says {status}"


def test_the_checks_can_fail(tmp_path: Path) -> None:
    """The function finder refuses a missing name and spans only its own function."""
    source = tmp_path / "m.py"
    lines = ["class A:", "    def f(self):", '        """Implements eq. (2)."""', "", ""]
    source.write_text("\n".join([*lines, "def g():", "    pass", ""]))
    assert function_lines(source, "A.f") == (2, 3)
    assert function_lines(source, "g") == (6, 7)
    with pytest.raises(LookupError):
        function_lines(source, "A.g")
    assert ANCHOR.search("eq. (2)") is None
    assert ANCHOR.search("Implements eq. (12), corrected")
