"""Figures saved later on worker processes (:func:`bench.report.figures.deferred`) are the
figures saved at once, byte for byte, and every placeholder in a page's context is replaced."""

from __future__ import annotations

import numpy as np

from bench.report import figures as fg
from bench.report.page import Section


def _figure(k: int) -> fg.Figure:
    fig, ax = fg.plt.subplots(figsize=(4, 3), constrained_layout=True)
    t = np.linspace(0.0, 1.0, 200)
    ax.semilogy(t, 1e-12 + np.abs(np.sin((k + 1) * 7.0 * t)) * 1e-6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|Δx| [m]")
    return fig


def test_deferred_figures_are_the_figures_saved_at_once() -> None:
    direct = [fg.to_uri(_figure(k)) for k in range(3)]
    assert all(u.startswith("data:image/svg+xml;base64,") for u in direct)
    with fg.deferred(2) as batch:
        tokens = [fg.to_uri(_figure(k)) for k in range(3)]
        assert not any(t.startswith("data:") for t in tokens)
        uris = batch.resolve()
    assert [uris[t] for t in tokens] == direct
    assert fg.to_uri(_figure(0)) == direct[0]  # outside the block: saved at once again


def test_placeholders_are_replaced_everywhere_in_a_context() -> None:
    sec = Section("s", "s")
    sec.figure("cdrpm-figure:0", "alt", "caption")
    context = {"a": ["cdrpm-figure:1", {"b": "cdrpm-figure:0"}], "sections": [sec], "n": 3}
    fg.substitute(context, {"cdrpm-figure:0": "data:zero", "cdrpm-figure:1": "data:one"})
    assert context["a"] == ["data:one", {"b": "data:zero"}]
    assert sec.blocks[0]["uri"] == "data:zero"
    assert context["n"] == 3
