"""The report: ``index.html`` and ``report.pdf`` built from stored results alone.

``build.py`` assembles the page from ``sections/`` (one module per section), ``load.py`` reads
results, ``tolerance.py`` reads tolerance summaries, ``figures.py`` draws the plots, ``cells.py``
formats table cells, ``page.py`` holds the page's pieces, ``paper.py`` the paper's claims and
numbers, ``claims_table.py`` every checkable claim (the "Paper claims" section) and
``claim_rules.py`` the rules giving their status, ``provenance.py`` the report's own commit
and tools, ``render.py`` draws the robot with MuJoCo offscreen, ``chromium.py`` prints the
PDF.
"""

from __future__ import annotations

__all__ = ["build_report"]


def __getattr__(name: str) -> object:
    if name == "build_report":
        from bench.report.build import build_report

        return build_report
    raise AttributeError(name)
