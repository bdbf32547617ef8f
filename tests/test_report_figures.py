"""Figures saved on worker processes (:func:`bench.report.figures.deferred`) are the figures
saved at once, byte for byte, and a page holding their futures prints their data URIs."""

from __future__ import annotations

from concurrent.futures import Future

import numpy as np

from bench.report import figures as fg
from bench.report.build import render_html
from bench.report.page import Section


def _figure(k: int) -> fg.Figure:
    fig, ax = fg.plt.subplots(figsize=(4, 3), constrained_layout=True)
    t = np.linspace(0.0, 1.0, 200)
    ax.semilogy(t, 1e-12 + np.abs(np.sin((k + 1) * 7.0 * t)) * 1e-6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|Δx| [m]")
    return fig


def test_deferred_figures_are_the_figures_saved_at_once() -> None:
    direct = [fg.saved(_figure(k)) for k in range(3)]
    assert all(isinstance(u, str) and u.startswith("data:image/svg+xml") for u in direct)
    assert fg.to_uri(_figure(1)) == direct[1]
    with fg.deferred(2) as pool:
        assert pool is not None
        later = [fg.saved(_figure(k)) for k in range(3)]
        assert all(isinstance(f, Future) for f in later)
        assert fg.to_uri(_figure(2)) == direct[2]  # saved at once inside the block too
    assert all(isinstance(f, Future) and f.done() for f in later), "the block waits for all"
    assert [fg.resolved(f) for f in later] == direct
    assert fg.saved(_figure(0)) == direct[0]  # outside the block: saved at once again
    with fg.deferred(1) as pool:  # one job: no worker, saved at once
        assert pool is None
        assert fg.saved(_figure(0)) == direct[0]


def test_a_page_prints_the_uri_of_a_figure_a_worker_saved() -> None:
    done: Future[str] = Future()
    done.set_result("data:image/svg+xml,a-figure")
    sec = Section("s", "s")
    sec.figure(done, "alt", "caption")
    sec.figure("data:image/png;base64,AAAA", "alt", "caption")
    context = {
        "title": "t", "lede": "l", "front": [], "robot": {"uri": "", "reason": ""},
        "provenance": {}, "wall_times": {}, "verdict_line": "", "verdicts_overall": {},
        "verdicts": {}, "absent": [], "scenarios": [sec], "paper": [], "extras": [],
        "footer": "",
    }  # fmt: skip
    html = render_html(context)
    assert '<img src="data:image/svg+xml,a-figure" alt="alt">' in html
    assert '<img src="data:image/png;base64,AAAA" alt="alt">' in html
    assert "Future" not in html
