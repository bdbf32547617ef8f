"""The report: ``index.html`` and ``report.pdf`` built from stored results alone.

``build.py`` assembles the page, ``load.py`` reads results, ``figures.py`` draws the plots,
``render.py`` draws the robot with MuJoCo offscreen, ``chromium.py`` prints the PDF.
"""

from __future__ import annotations

__all__ = ["build_report"]


def __getattr__(name: str) -> object:
    if name == "build_report":
        from bench.report.build import build_report

        return build_report
    raise AttributeError(name)
