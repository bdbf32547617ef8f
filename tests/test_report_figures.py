"""Figures saved on worker processes (:func:`bench.report.figures.deferred`) are the figures
saved at once, byte for byte, and a page holding their futures prints their data URIs; how a
figure and a picture are encoded (``docs/report.md``)."""

from __future__ import annotations

import io
import math
import re
import urllib.parse
import xml.etree.ElementTree as ET
from concurrent.futures import Future

import matplotlib.image
import numpy as np
import pytest
from matplotlib.collections import LineCollection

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


def _svg(uri: str) -> str:
    """The SVG text of a data URI of :func:`fg.svg_uri`."""
    head, _, body = uri.partition(",")
    assert head == "data:image/svg+xml"
    return urllib.parse.unquote(body)


def _elements(svg: str) -> list[tuple[str, str, list[float]]]:
    """Every drawn element but groups, in order: (tag, its style, its points [pt])."""
    root = ET.fromstring(svg)
    sheet = "".join(e.text or "" for e in root.iter() if e.tag.endswith("style"))
    classes = dict(re.findall(r"\.(\w+)\{([^}]*)\}", sheet))
    out = []
    for e in root.iter():
        namespace, _, tag = e.tag[1:].partition("}")
        if namespace != "http://www.w3.org/2000/svg" or tag in (
            "g",
            "svg",
            "style",
            "defs",
            "metadata",
        ):
            continue  # the metadata's elements are not the SVG's
        style = e.get("style") or classes.get(e.get("class", ""), "")
        style = re.sub(r"'([A-Za-z ]+)'", r"\1", re.sub(r"([:;,]) ", r"\1", style))
        out.append((tag, style, _absolute(e.get("d", ""))))
    return out


def _absolute(d: str) -> list[float]:
    """The points of SVG path data [pt], absolute (M, L, Q, C and z; or their relatives)."""
    points: list[float] = []
    x = y = 0.0
    for command, args in re.findall(r"([MLQCZmlqcz])([^MLQCZmlqcz]*)", d):
        values = [float(v) for v in re.findall(r"-?(?:\d+\.?\d*|\.\d+)", args)]
        start = (x, y)
        for k in range(0, len(values), 2):
            px, py = values[k], values[k + 1]
            if command.islower():
                px, py = px + start[0], py + start[1]
            points += [px, py]
        if values:
            x, y = points[-2], points[-1]
    return points


def test_an_svg_uri_is_the_svg_text_percent_encoded() -> None:
    fig, ax = fg.plt.subplots(figsize=(4, 3))
    ax.plot([0.0, 1.0 / 3.0, 0.5], [0.0, 2.0 / 3.0, -0.25])
    ax.axhline(0.1, color="red", alpha=0.15)
    ax.add_collection(LineCollection([]))  # an empty group, <g id="..."/>
    ax.set_xlabel("ρ = 0.123456 kg/m & 'quoted' <here>")
    fg._prepared(fig)
    plain = io.StringIO()
    fig.savefig(plain, format="svg", metadata={"Date": None})
    uri = fg.to_uri(fig)
    body = uri.partition(",")[2]
    assert not set(body) & set('"&<>#\n'), "nothing HTML would read or a URL would cut"
    assert body.isascii()
    svg = _svg(uri)
    assert "ρ = 0.123456 kg/m &amp; 'quoted' &lt;here&gt;" in svg, "text keeps every digit"
    assert "Bitstream" not in svg, "one font family"
    # the same elements drawn with the same styles at the same points, to 0.05 pt
    mine, theirs = _elements(svg), _elements(plain.getvalue())
    assert [(t, st) for t, st, _ in mine] == [(t, st) for t, st, _ in theirs]
    assert "opacity:0.15" in "".join(st for _, st, _ in mine), "styles keep their digits"
    for (_, _, a), (_, _, b) in zip(mine, theirs, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=0.05 + 1e-9)
    assert len(body) < 0.5 * len(plain.getvalue()), "in half the bytes or fewer"


def test_wiggle_is_the_drawn_length_over_the_width() -> None:
    fig = fg.plt.figure(figsize=(4, 4))
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_xlim(0.0, 1.0)
    ax.set_ylim(0.0, 1.0)
    flat, diagonal, vertical = ax.plot([0, 1], [0.5, 0.5], [0, 1], [0, 1], [0.5, 0.5], [0, 1])
    assert fg.wiggle(flat) == pytest.approx(1.0)
    assert fg.wiggle(diagonal) == pytest.approx(2.0**0.5)
    assert fg.wiggle(vertical) == 0.0
    zigzag = ax.plot(np.linspace(0, 1, 11), [0, 1] * 5 + [0])[0]  # ten rises of 4 in, 0.4 in apart
    assert fg.wiggle(zigzag) == pytest.approx(10 * (0.4**2 + 4.0**2) ** 0.5 / 4.0)
    fig.set_dpi(100.0)
    assert fg.turn_spacing(zigzag, fig.dpi) == pytest.approx(4.0 * 72.0 / 9)  # nine turns
    assert fg.turn_spacing(flat, fig.dpi) == math.inf
    fg.plt.close(fig)


def test_a_line_dashed_beyond_sight_is_drawn_solid() -> None:
    """An engine's dashed line over a fast oscillation (each dash within a wiggle, none
    visible) is drawn solid; a dashed line over a smooth curve in the same figure keeps its
    dashes."""
    t = np.linspace(0.0, 5.0, 5001)
    fig, (fast, slow) = fg.plt.subplots(1, 2, figsize=(7.6, 3.0))
    fast.plot(t, np.sin(2 * np.pi * 60.0 * t), "--")
    slow.plot(t, np.sin(2 * np.pi * 0.5 * t), "--")
    assert fg.wiggle(fast.lines[0]) > fg.MAX_WIGGLE
    assert fg.turn_spacing(fast.lines[0], fig.dpi) < fg.MIN_TURN_SPACING_PT
    assert fg.turn_spacing(slow.lines[0], fig.dpi) > fg.MIN_TURN_SPACING_PT
    svg = _svg(fg.to_uri(fig))
    assert svg.count("stroke-dasharray") == 1, "the smooth curve alone is dashed"


def _png(pixels: np.ndarray) -> bytes:
    buf = io.BytesIO()
    fg.plt.imsave(buf, pixels, format="png")
    return buf.getvalue()


def test_a_picture_keeps_its_size_and_look_in_fewer_bytes() -> None:
    # a shaded scene: a smooth gradient behind a darker box, as MuJoCo draws
    y, x = np.mgrid[0:240, 0:320] / 320.0
    pixels = np.stack([0.8 + 0.1 * x, 0.85 + 0.1 * y, 0.9 + 0.05 * x * y], axis=-1)
    pixels[80:160, 120:200] = [0.2, 0.4, 0.8]
    png = _png(pixels)
    small = fg.small_png(png)
    assert len(small) < len(png)
    read = matplotlib.image.imread(io.BytesIO(small), format="png")
    assert read.shape[:2] == (240, 320)
    assert float(np.abs(read[..., :3] - pixels).max()) < 2.5 / 255
    assert fg.small_png(small) == small, "nothing more to gain: the PNG is kept as it is"
