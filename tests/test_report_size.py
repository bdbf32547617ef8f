"""The committed report (``reports/index.html``, ``reports/report.pdf``, made by
``cdrpm-bench all`` from the committed code on a clean tree) stays under its size limits:
6 MB of HTML and 10 MB of PDF (``docs/report.md``). Building the report of a full run takes
minutes and the per-sample tables it draws are not committed, so the committed files
themselves are measured; the encoding rules that keep them small are checked figure by
figure in ``tests/test_report_figures.py``."""

from __future__ import annotations

from pathlib import Path

import pytest

#: The repository's committed report.
COMMITTED = Path(__file__).resolve().parents[1] / "reports"

#: Size limits [bytes].
LIMITS = {"index.html": 6_000_000, "report.pdf": 10_000_000}


@pytest.mark.parametrize("name", sorted(LIMITS))
def test_the_committed_report_is_under_its_size_limit(name: str) -> None:
    path = COMMITTED / name
    assert path.is_file(), f"{path}: the committed report is missing"
    size = path.stat().st_size
    assert size < LIMITS[name], (
        f"reports/{name}: {size / 1e6:.1f} MB, limit {LIMITS[name] / 1e6:g} MB"
    )
