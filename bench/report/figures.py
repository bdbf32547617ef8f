"""The report's plots, drawn with matplotlib and returned as SVG data URIs.

Every function takes plain arrays (no file reading) and returns a ``data:image/svg+xml``
URI (:data:`Uri`: the future of it while a worker saves the figure, :func:`deferred`), so
the page embeds each figure and needs no other file. Axes carry their quantity and
unit; times are in s, positions in m, angles in rad, forces in N.
"""

from __future__ import annotations

import base64
import contextlib
import io
import math
import multiprocessing
import pickle
import re
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any
from urllib.parse import quote

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from markupsafe import Markup  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import FuncFormatter, NullFormatter  # noqa: E402
from PIL import Image  # noqa: E402  (matplotlib's own image library)

from cdrpm_ref.rotation import Array  # noqa: E402

#: Points per plotted line; longer series are decimated (max envelope for errors).
MAX_POINTS = 200

#: A dashed or dotted line that turns up and down more often than every
#: :data:`MIN_TURN_SPACING_PT` along the page (about one period of the dash patterns below, so
#: a dash spans a rise and a fall and the pattern cannot be followed) and whose drawn path is
#: more than :data:`MAX_WIGGLE` times as long as it is wide is drawn solid: Chromium's PDF
#: writes each dash as a path of its own (one oscillation's figure cost 2.0 MB of PDF, 65 kB
#: with solid lines; ``docs/report.md``).
MAX_WIGGLE = 3.0
MIN_TURN_SPACING_PT = 20.0

#: Dash patterns [in line widths], three times matplotlib's: every dash costs a path in
#: Chromium's PDF, and a smooth line keeps as clear a pattern with a third of the dashes. A
#: legend's line is twice matplotlib's length, to show a whole dash-dot period.
plt.rcParams.update(
    {
        "lines.dashed_pattern": [11.1, 4.8],
        "lines.dashdot_pattern": [19.2, 4.8, 3.0, 4.8],
        "lines.dotted_pattern": [3.0, 4.95],
        "legend.handlelength": 4.0,
    }
)

#: Floor of the log-scale error plots [m or rad]: exact agreement (0) is drawn here.
LOG_FLOOR = 1e-17

ENGINE_STYLE: dict[str, tuple[str, str]] = {
    "reference": ("#1f4e9c", "-"),
    "reference_massless": ("#7f7f7f", ":"),
    "mujoco": ("#d4640f", "--"),
    "pinocchio": ("#2a9d3f", "-."),
}
_EXTRA_COLOURS = ("#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")
COMPONENT_COLOURS = ("#1f77b4", "#d62728", "#2ca02c")

plt.rcParams.update(
    {
        "font.size": 9,
        "axes.titlesize": 9.5,
        "axes.labelsize": 9,
        "legend.fontsize": 8,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "axes.spines.top": False,
        "axes.spines.right": False,
        "svg.fonttype": "none",
        # the one font the page and the PDF have (fonts-dejavu-core): a short font-family in
        # each of the SVG's text elements
        "font.sans-serif": ["DejaVu Sans"],
        "svg.hashsalt": "cdrpm-bench",
        "lines.linewidth": 1.2,
    }
)


def engine_style(name: str) -> tuple[str, str]:
    """(colour, line style) of an engine's lines, the same in every figure."""
    if name in ENGINE_STYLE:
        return ENGINE_STYLE[name]
    return _EXTRA_COLOURS[sum(map(ord, name)) % len(_EXTRA_COLOURS)], "-"


def engine_label(name: str) -> str:
    """Legend label of an engine run."""
    return "reference, ρ = 0" if name == "reference_massless" else name


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _power_of_ten(value: float, _pos: int | None = None) -> str:
    """Log-axis tick label ``10⁻⁸`` in plain text (mathtext is slow to lay out in SVG)."""
    if value <= 0:
        return ""
    exp = math.log10(value)
    if abs(exp - round(exp)) > 1e-6:
        return ""
    return "10" + str(round(exp)).translate(_SUPERSCRIPT)


_POWER_OF_TEN = FuncFormatter(_power_of_ten)


def _drawn(line: Line2D) -> Array:
    """A line's points as drawn (display units), at the figure's current layout."""
    ax = line.axes
    if ax is not None:
        ax.viewLim  # noqa: B018  (brings the limits up to date for the transform)
    xy = line.get_transform().transform(line.get_xydata())
    return xy[np.all(np.isfinite(xy), axis=1)]


def wiggle(line: Line2D) -> float:
    """How many times longer a line's drawn path is than its horizontal extent (1 for a
    horizontal line, about 1 to 2 for a smooth curve; 0 for a line with no extent)."""
    xy = _drawn(line)
    if len(xy) < 2:
        return 0.0
    width = float(np.ptp(xy[:, 0]))
    length = float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
    return length / width if width > 0 else 0.0


def turn_spacing(line: Line2D, dpi: float) -> float:
    """The mean horizontal distance [pt] between the points where a line turns from rising
    to falling or back, at the figure's resolution ``dpi`` [dots per inch] (inf if it never
    turns)."""
    xy = _drawn(line)
    rise = np.sign(np.diff(xy[:, 1]))
    rise = rise[rise != 0]
    turns = int(np.count_nonzero(rise[1:] != rise[:-1]))
    return float(np.ptp(xy[:, 0])) * 72.0 / dpi / turns if turns else math.inf


def _prepared(fig: Figure) -> Figure:
    """The figure as it is saved: log axes labelled ``10⁻⁸`` (no minor labels); a dashed line
    packed into a band (:data:`MAX_WIGGLE`) drawn solid."""
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log":
                axis.set_major_formatter(_POWER_OF_TEN)
                axis.set_minor_formatter(NullFormatter())
        for line in ax.get_lines():
            dashed = line.get_linestyle() not in ("-", "None", "")
            if (
                dashed
                and wiggle(line) > MAX_WIGGLE
                and turn_spacing(line, fig.dpi) < MIN_TURN_SPACING_PT
            ):
                line.set_linestyle("-")
    return fig


#: Resolution of the coordinates an SVG keeps [pt]: a tenth of a point (35 µm on paper, below
#: the dot of a 600 dpi printer; a sixth of a CSS pixel on the page).
RESOLUTION_PT = 0.1

_TAG = re.compile(r"<(/?)(\w+)([^>]*)>")
_BARE_GROUP = re.compile(r'\s*(id="[^"]*")?\s*')
_PATH = re.compile(r'\bd="([^"]*)"')
_PLACE = re.compile(r'\b(x|y|width|height|transform)="([^"]*)"')
_STYLE_QUOTED = re.compile(r'\bstyle="[^"]*"')
_QUOTED = re.compile(r'\b([\w:-]+)="([^"\']*)"')
_NUMBER = re.compile(r"-?\d+\.\d+")
_STEP = re.compile(r"([MLQCz])([^MLQCz]*)")

#: Characters percent-encoded in an SVG data URI: those of URL syntax, the page's attribute
#: quote, the start of an HTML entity, tags, and any outside printable ASCII (UTF-8 bytes).
#: The SVG quotes its own attributes with ``'``, which needs no escape in the page.
_UNSAFE = re.compile(r"""[%#"&<>]|[^\x20-\x7e]""")


def _text(units: int) -> str:
    """A coordinate in :data:`RESOLUTION_PT` units, written short (``-.5``, ``12``)."""
    text = f"{units * RESOLUTION_PT:.1f}".removesuffix(".0")
    return text.replace("0.", ".", 1) if text.startswith(("0.", "-0.")) else text


def _relative(d: str) -> str:
    """SVG path data (matplotlib's absolute M, L, Q, C and z) written relative, at
    :data:`RESOLUTION_PT`: each point is rounded where it is, so no error accumulates."""
    out: list[str] = []
    x = y = start_x = start_y = 0
    for command, args in _STEP.findall(d):
        if command == "z":
            out.append("z")
            x, y = start_x, start_y
            continue
        units = [round(float(v) / RESOLUTION_PT) for v in args.split()]
        pairs = zip(units[0::2], units[1::2], strict=True)  # c and q: from the segment's start
        out.append(
            command.lower()
            + " ".join(f"{_text(a - x)} {_text(b - y)}" for a, b in pairs).replace(" -", "-")
        )
        x, y = units[-2], units[-1]
        if command == "M":
            start_x, start_y = x, y
    return "".join(out)


def _compact(svg: str) -> str:
    """Matplotlib's SVG with the same drawing in fewer bytes: line breaks and indentation
    dropped, the metadata too, groups that carry nothing but an id unwrapped, the no-op
    ``rotate(-0 ...)`` of horizontal text dropped, path data relative and positions at
    :data:`RESOLUTION_PT`; styles and the text between tags (tick labels) are kept as they
    are."""
    svg = re.sub(r"\s*\n\s*", " ", svg)
    svg = re.sub(r"<metadata>.*?</metadata>", "", svg, flags=re.S)
    svg = re.sub(r"^<\?xml[^>]*\?>\s*(<!DOCTYPE[^>]*>)?\s*", "", svg)  # UTF-8 is the default
    svg = re.sub(r' transform="rotate\(-0 [^")]*\)"', "", svg)
    kept: list[bool] = []

    def tag(m: re.Match[str]) -> str:
        closing, name, attrs = m.groups()
        if name == "g":
            if closing:
                return m.group() if kept.pop() else ""
            if attrs.endswith("/"):  # an empty group: drawn as nothing
                return ""
            kept.append(_BARE_GROUP.fullmatch(attrs) is None)
            if not kept[-1]:
                return ""
        if name == "svg":
            return m.group()
        attrs = _PATH.sub(lambda p: f'd="{_relative(p.group(1))}"', attrs)
        attrs = _PLACE.sub(
            lambda p: (
                f'{p.group(1)}="'
                + _NUMBER.sub(lambda n: _text(round(float(n.group()) / RESOLUTION_PT)), p.group(2))
                + '"'
            ),
            attrs,
        )
        # font names made of words need no quotes in CSS: the style can take ' quotes
        attrs = _STYLE_QUOTED.sub(lambda p: re.sub(r"'([A-Za-z ]+)'", r"\1", p.group()), attrs)
        attrs = _QUOTED.sub(r"\1='\2'", attrs)
        return f"<{closing}{name}{attrs}>"

    svg = _TAG.sub(tag, svg)
    svg = _classes(svg)
    # blanks between tags go, but inside a text element, where they may be a space shown
    pieces = re.split(r"(<text\b.*?</text>)", svg, flags=re.S)
    return "".join(
        p if p.startswith("<text") else re.sub(r">\s+<", "><", p.strip()) for p in pieces
    )


_STYLE = re.compile(r"""\bstyle='([^']*)'""")


def _classes(svg: str) -> str:
    """Every style that two elements or more share given once, as a class in the SVG's own
    style sheet (a class outranks the sheet's ``*`` rule as the inline style did), and each
    style's blanks after ``:``, ``;`` and ``,`` dropped."""
    styles = [re.sub(r"([:;,]) ", r"\1", m) for m in _STYLE.findall(svg)]
    counts: dict[str, int] = {}
    for style in styles:
        counts[style] = counts.get(style, 0) + 1
    if "</style>" not in svg:  # no sheet to hold the classes
        return svg
    shared = sorted((st for st, n in counts.items() if n > 1), key=lambda st: -counts[st])
    names = {st: _class_name(k) for k, st in enumerate(shared)}

    def attribute(m: re.Match[str]) -> str:
        style = re.sub(r"([:;,]) ", r"\1", m.group(1))
        return f"class='{names[style]}'" if style in names else f"style='{style}'"

    svg = _STYLE.sub(attribute, svg)
    sheet = "".join(f".{name}{{{style}}}" for style, name in names.items())
    return svg.replace("</style>", sheet + "</style>", 1) if sheet else svg


def _class_name(k: int) -> str:
    """``a``, ``b``, ..., ``z``, ``ba``, ...: a short class name for the k-th style."""
    name = ""
    while True:
        name = "abcdefghijklmnopqrstuvwxyz"[k % 26] + name
        k //= 26
        if k == 0:
            return name


def svg_uri(fig: Figure) -> str:
    """A figure saved as an SVG data URI (the figure is left open): the SVG text itself
    (:func:`_compact`), percent-encoded where it must be (a third smaller than base64)."""
    buf = io.BytesIO()
    _prepared(fig).savefig(buf, format="svg", metadata={"Date": None})
    text = _compact(buf.getvalue().decode("utf-8"))
    # nothing in it that HTML escapes but ', which needs none in a "-quoted attribute
    return Markup("data:image/svg+xml," + _UNSAFE.sub(lambda m: quote(m.group(), safe=""), text))


#: A figure's data URI, or the future of it while a worker saves it (:func:`deferred`).
Uri = str | Future[str]


def _save_pickled(blob: bytes) -> str:
    """A pickled figure saved as a data URI (in a worker process)."""
    fig = pickle.loads(blob)
    try:
        return svg_uri(fig)
    finally:
        plt.close(fig)


_POOLS: list[ProcessPoolExecutor] = []


@contextlib.contextmanager
def deferred(jobs: int) -> Iterator[ProcessPoolExecutor | None]:
    """Save the figures made inside the block on ``jobs`` worker processes: :func:`saved`
    returns a future there. Yields the pool (None with one job: figures are saved at once).
    The block ends when every figure is saved; on an error, figures not yet saved are
    dropped."""
    if jobs <= 1:
        yield None
        return
    # spawned, not forked: the parent runs threads (the pictures' children are waited on)
    pool = ProcessPoolExecutor(jobs, multiprocessing.get_context("spawn"))
    _POOLS.append(pool)
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        _POOLS.remove(pool)
        pool.shutdown(wait=True)


def current_pool() -> ProcessPoolExecutor | None:
    """The worker pool of the innermost open :func:`deferred` block, if any."""
    return _POOLS[-1] if _POOLS else None


def saved(fig: Figure) -> Uri:
    """Close a figure and return its data URI, or, inside :func:`deferred`, the future of it
    (a figure that cannot be pickled is saved at once)."""
    try:
        _prepared(fig)
        if _POOLS:
            try:
                blob = pickle.dumps(fig, protocol=pickle.HIGHEST_PROTOCOL)
            except (pickle.PicklingError, TypeError, AttributeError):
                return svg_uri(fig)
            return _POOLS[-1].submit(_save_pickled, blob)
        return svg_uri(fig)
    finally:
        plt.close(fig)


def to_uri(fig: Figure) -> str:
    """Close a figure and return its data URI, saved at once (also inside :func:`deferred`)."""
    try:
        return svg_uri(fig)
    finally:
        plt.close(fig)


def resolved(value: Any) -> Any:
    """``value``, or its result if it is a future (a figure saved by a worker)."""
    return value.result() if isinstance(value, Future) else value


def small_png(png: bytes) -> bytes:
    """A PNG with its colours reduced to a palette of 256 (a picture's shading and edges
    show no difference; a third of the bytes), or the PNG itself when that is no smaller."""
    with Image.open(io.BytesIO(png)) as image:
        buf = io.BytesIO()
        image.convert("RGB").quantize(256).save(buf, format="PNG", optimize=True)
    return buf.getvalue() if buf.tell() < len(png) else png


def png_uri(png: bytes) -> str:
    """A PNG as a data URI."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def decimate(t: Array, y: Array, n: int = MAX_POINTS) -> tuple[Array, Array]:
    """At most about ``n`` evenly strided samples of a smooth series (first and last kept)."""
    if t.size <= n:
        return t, y
    idx = np.unique(np.r_[np.arange(0, t.size, math.ceil(t.size / n)), t.size - 1])
    return t[idx], y[idx]


def envelope(t: Array, y: Array, n: int = MAX_POINTS) -> tuple[Array, Array]:
    """The running maximum of ``y`` over about ``n`` bins: an error curve that hides no peak."""
    if t.size <= n:
        return t, y
    step = math.ceil(t.size / n)
    cut = (t.size // step) * step
    tt = t[:cut].reshape(-1, step)[:, -1]
    yy = np.max(y[:cut].reshape(-1, step), axis=1)
    if cut < t.size:
        tt, yy = np.r_[tt, t[-1]], np.r_[yy, np.max(y[cut:])]
    return tt, yy


def _fixed_layout(fig: Figure, legend_rows: int, wspace: float) -> None:
    """Margins set in inches, for a grid of axes with a title above and a legend of
    ``legend_rows`` rows below: the figures drawn most often skip the constrained layout's
    search, which doubles their drawing time."""
    width, height = fig.get_size_inches()
    bottom = 0.45 + 0.2 * legend_rows  # x label and tick labels, then the legend [in]
    fig.subplots_adjust(
        left=0.75 / width, right=1.0 - 0.15 / width, top=1.0 - 0.4 / height,
        bottom=bottom / height, wspace=wspace, hspace=0.12,
    )  # fmt: skip


def _floor(y: Array) -> Array:
    return np.maximum(np.asarray(y, dtype=float), LOG_FLOOR)


def trajectories(runs: Mapping[str, tuple[Array, Array]], title: str) -> Uri:
    """Every engine's pose against time, overlaid: x, y, z [m] and the rotation vector [rad].

    Args:
        runs: engine name -> (t (N,) [s], pose (N, 6): G in A [m], rotation vector [rad]).
        title: the figure's title.
    """
    fig, axes = plt.subplots(3, 2, figsize=(7.6, 5.6), sharex=True)
    labels = ("x [m]", "y [m]", "z [m]", "rx [rad]", "ry [rad]", "rz [rad]")
    for k in range(6):
        ax = axes[k % 3, k // 3]
        for name, (t, pose) in runs.items():
            colour, style = engine_style(name)
            tt, yy = decimate(t, pose[:, k])
            ax.plot(tt, yy, style, color=colour, label=engine_label(name))
        ax.set_ylabel(labels[k])
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3), useOffset=False)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    handles, names = axes[0, 0].get_legend_handles_labels()
    ncol = max(len(names), 1)
    fig.legend(handles, names, loc="lower center", ncol=ncol, frameon=False)
    fig.suptitle(title)
    _fixed_layout(fig, -(-len(names) // ncol), wspace=0.3)
    return saved(fig)


def differences(
    curves: Sequence[tuple[str, str, Array, Array, Array]],
    tolerances: tuple[float | None, float | None],
    compare_until: float | None,
    title: str,
) -> Uri:
    """Differences between runs on a log scale, against time.

    Args:
        curves: (label, engine for the style, t [s], |Δg| [m], orientation angle [rad]).
        tolerances: the comparison's position [m] and orientation [rad] tolerances.
        compare_until: end of the compared window [s], shaded after; None for all of it.
        title: the figure's title.
    """
    fig, axes = plt.subplots(1, 2, figsize=(7.6, 3.0))
    for label, engine, t, pos, ang in curves:
        colour, style = engine_style(engine)
        for ax, y in zip(axes, (pos, ang), strict=True):
            tt, yy = envelope(t, _floor(y))
            ax.semilogy(tt, yy, style, color=colour, label=label)
    units = ("position difference |Δg| [m]", "orientation difference [rad]")
    for ax, unit, tol in zip(axes, units, tolerances, strict=True):
        ax.set_ylabel(unit)
        ax.set_xlabel("time t [s]")
        if tol is not None and math.isfinite(tol):
            ax.axhline(tol, color="#b22222", lw=1.0, ls=(0, (6, 3)), label="tolerance")
        if compare_until is not None and curves:
            end = max(float(c[2][-1]) for c in curves)
            if compare_until < end:
                ax.axvspan(compare_until, end, color="#999999", alpha=0.15, lw=0)
    handles, names = axes[0].get_legend_handles_labels()
    if (
        compare_until is not None
        and curves
        and compare_until < max(float(c[2][-1]) for c in curves)
    ):
        handles.append(plt.Rectangle((0, 0), 1, 1, color="#999999", alpha=0.3))
        names.append("not compared (unstable, see text)")
    ncol = max(min(len(names), 3), 1)
    fig.legend(handles, names, loc="lower center", ncol=ncol, frameon=False)
    fig.suptitle(title)
    _fixed_layout(fig, -(-len(names) // ncol), wspace=0.32)
    return saved(fig)


def tensions(runs: Mapping[str, tuple[Array, Array]], title: str) -> Uri:
    """Cable tensions against time: one colour per cable, one line style per engine.

    Args:
        runs: engine name -> (t (N,) [s], tensions (N, n) [N]).
        title: the figure's title.
    """
    width, height = 7.6, 3.0
    fig, ax = plt.subplots(figsize=(width, height))
    cmap = plt.get_cmap("tab10")
    n = 0
    for name, (t, tau) in runs.items():
        _, style = engine_style(name)
        n = max(n, tau.shape[1])
        for i in range(tau.shape[1]):
            tt, yy = decimate(t, tau[:, i])
            ax.plot(tt, yy, style, color=cmap(i % 10), lw=1.0)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("cable tension τ$_i$ [N]")
    ax.ticklabel_format(axis="y", useOffset=False)
    cables = [Line2D([], [], color=cmap(i % 10), label=f"cable {i + 1}") for i in range(n)]
    styles = [
        Line2D([], [], color="black", ls=engine_style(e)[1], label=engine_label(e)) for e in runs
    ]
    # margins in inches, the legend in the right one (no constrained layout: see
    # _fixed_layout)
    legend = 1.75
    fig.subplots_adjust(
        left=0.75 / width, right=1.0 - legend / width, top=1.0 - 0.4 / height, bottom=0.5 / height
    )
    fig.legend(
        handles=cables + styles, loc="upper left", bbox_to_anchor=(1.0 - (legend - 0.1) / width,
        1.0 - 0.35 / height), fontsize=7.5, frameon=False, ncol=1,
    )  # fmt: skip
    fig.suptitle(title)
    return saved(fig)


def free_vibration(panels: Sequence[dict[str, Any]]) -> Uri:
    """Fig. 4: the vertical position of G after release, with the predicted period.

    Args:
        panels: one per pairing, with ``title``; ``runs``: engine -> (t [s], z [m]);
            optionally ``period_s`` (the predicted period), ``z0_m`` (equilibrium),
            ``turning_m`` (lower turning point) and ``compare_until_s``.
    """
    fig, axes = plt.subplots(
        len(panels), 1, figsize=(7.6, 2.5 * len(panels)), squeeze=False, layout="constrained"
    )
    for ax, panel in zip(axes[:, 0], panels, strict=True):
        end = 0.0
        for name, (t, z) in panel["runs"].items():
            colour, style = engine_style(name)
            tt, zz = decimate(t, z)
            ax.plot(tt, zz, style, color=colour, label=engine_label(name))
            end = max(end, float(t[-1]))
        if panel.get("z0_m") is not None:
            ax.axhline(panel["z0_m"], color="#555555", lw=0.8, ls=":", label="equilibrium z$_0$")
        if panel.get("turning_m") is not None:
            ax.axhline(panel["turning_m"], color="#555555", lw=0.8, ls="--", label="turning point")
        period = panel.get("period_s")
        if period:
            for k in range(1, int(end / period) + 1):
                ax.axvline(k * period, color="#b22222", lw=0.7, alpha=0.6)
            ax.plot([], [], color="#b22222", lw=0.7, label="multiples of the predicted period")
        until = panel.get("compare_until_s")
        if until is not None and until < end:
            ax.axvspan(until, end, color="#999999", alpha=0.12, lw=0)
        ax.set_title(panel["title"] + (f"; predicted period {period:.5f} s" if period else ""))
        ax.set_ylabel("z of G [m]")
    axes[-1, 0].set_xlabel("time t [s]")
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncol=4)
    return saved(fig)


def cable_inertia(t: Array, tension: Array, radial: Array, title: str) -> Uri:
    """Fig. 6: each cable's tension and radial inertial force, and their ratio.

    Args:
        t: (N,) times [s].
        tension: (N, n) tensions [N].
        radial: (N, n) magnitudes of the radial (normal to the cable) inertial force [N].
        title: the figure's title.
    """
    fig, axes = plt.subplots(1, 2, figsize=(7.6, 3.2), layout="constrained")
    cmap = plt.get_cmap("tab10")
    for i in range(tension.shape[1]):
        tt, yy = decimate(t, tension[:, i])
        axes[0].semilogy(tt, yy, "-", color=cmap(i % 10), lw=1.0)
        tt, yy = decimate(t, _floor(radial[:, i]))
        axes[0].semilogy(tt, yy, "--", color=cmap(i % 10), lw=0.9)
        ratio = 100.0 * radial[:, i] / np.maximum(tension[:, i], 1e-9)
        tt, yy = decimate(t, _floor(ratio))
        axes[1].semilogy(tt, yy, color=cmap(i % 10), lw=0.9, label=f"cable {i + 1}")
    top = float(np.nanmax(radial)) if radial.size else 0.0
    if top > 0:
        axes[0].set_ylim(bottom=top * 1e-3)
        ratio = 100.0 * radial / np.maximum(tension, 1e-9)
        axes[1].set_ylim(
            100.0 * top * 1e-3 / max(float(np.nanmax(tension)), 1e-9),
            max(0.3, 3.0 * float(np.nanmax(ratio))),
        )
    axes[0].set_ylabel("force [N]")
    axes[0].legend(
        handles=[
            Line2D([], [], color="black", ls="-", label="tension τ$_i$"),
            Line2D([], [], color="black", ls="--", label="radial inertial force"),
        ],
        loc="center right",
    )
    axes[1].axhline(0.1, color="#b22222", ls=(0, (6, 3)), lw=1.0, label="paper: 0.1 %")
    axes[1].set_ylabel("radial inertial force / tension [%]")
    axes[1].legend(loc="lower right", ncol=3, fontsize=6.5)
    for ax in axes:
        ax.set_xlabel("time t [s]")
    fig.suptitle(title)
    return saved(fig)


def tracking(
    errors: Mapping[str, tuple[Array, Array, Array]],
    bounds: tuple[float | None, float | None],
    title: str,
) -> Uri:
    """Closed-loop tracking errors against time, log scale, with the paper's bounds.

    Args:
        errors: engine -> (t [s], |g - g_d| [m], orientation error angle [rad]).
        bounds: position [m] and orientation [rad] bounds (the paper: 1e-4 m, 0.05 degree).
        title: the figure's title.
    """
    fig, axes = plt.subplots(1, 2, figsize=(7.6, 3.0))
    for name, (t, pos, ang) in errors.items():
        colour, style = engine_style(name)
        for ax, y in zip(axes, (pos, ang), strict=True):
            tt, yy = envelope(t, _floor(y))
            ax.semilogy(tt, yy, style, color=colour, label=engine_label(name))
    units = ("position error |g − g$_d$| [m]", "orientation error [rad]")
    for ax, unit, bound in zip(axes, units, bounds, strict=True):
        if bound is not None:
            ax.axhline(bound, color="#b22222", ls=(0, (6, 3)), lw=1.0, label="bound")
        ax.set_ylabel(unit)
        ax.set_xlabel("time t [s]")
    handles, names = axes[0].get_legend_handles_labels()
    ncol = max(min(len(names), 5), 1)
    fig.legend(handles, names, loc="lower center", ncol=ncol, frameon=False)
    fig.suptitle(title)
    _fixed_layout(fig, -(-len(names) // ncol), wspace=0.32)
    return saved(fig)


def _set_colour(name: str) -> str:
    if name.startswith("fixed"):
        return "#1f4e9c"
    if name.startswith("moving"):
        return "#d4640f"
    return "#2a9d3f"


def ats(
    curves: Mapping[str, Mapping[str, Sequence[float]]],
    targets: tuple[float | None, float | None],
    radii: Mapping[str, float | None],
    paper: Mapping[str, float | None],
    title: str,
) -> Uri:
    """Fig. 9: tracking error against the ATS radius, frame against platform anchors.

    Args:
        curves: anchor set -> ``radius_m`` [m], ``position`` [m], ``orientation`` [rad].
        targets: precision to retain: position [m], orientation [rad].
        radii: anchor set -> the allowed radius found [m] (or None).
        paper: anchor set -> the paper's radius [m] (or None).
        title: the figure's title.
    """
    fig, axes = plt.subplots(1, 2, figsize=(7.6, 3.3), layout="constrained")
    keys = ("position", "orientation")
    units = ("position error (percentile) [m]", "orientation error (percentile) [rad]")
    induced = False
    for name, curve in curves.items():
        colour = _set_colour(name)
        r = np.asarray(curve["radius_m"], dtype=float)
        keep = r > 0
        for ax, key in zip(axes, keys, strict=True):
            if key in curve:
                y = _floor(np.asarray(curve[key], dtype=float))
                ax.loglog(r[keep], y[keep], "o-", ms=3, color=colour, label=name)
            if f"{key}_induced" in curve:
                y = _floor(np.asarray(curve[f"{key}_induced"], dtype=float))
                ax.loglog(r[keep], y[keep], "x--", ms=3, lw=0.9, color=colour, alpha=0.7)
                induced = True
        found = radii.get(name)
        for ax in axes:
            if found:
                ax.axvline(found, color=colour, lw=1.0, ls="--")
            if paper.get(name):
                ax.axvline(paper[name], color=colour, lw=1.0, ls=":")
    for ax, unit, target in zip(axes, units, targets, strict=True):
        if target is not None:
            ax.axhline(target, color="#b22222", lw=1.0, ls=(0, (6, 3)))
        ax.set_xlabel("ATS radius [m]")
        ax.set_ylabel(unit)
    handles, names = axes[0].get_legend_handles_labels()
    if induced:
        handles.append(
            Line2D([], [], color="black", ls="--", marker="x", ms=3, label="added by tolerances")
        )
    handles += [
        Line2D([], [], color="#b22222", ls=(0, (6, 3)), label="target"),
        Line2D([], [], color="black", ls="--", label="allowed radius (ours)"),
        Line2D([], [], color="black", ls=":", label="paper's radius"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 5))
    fig.suptitle(title)
    return saved(fig)


def ats_components(curves: Mapping[str, Mapping[str, Any]], title: str) -> Uri:
    """Fig. 9 by component: each anchor set's error split into x, y, z [m] and r_x, r_y, r_z
    [rad], against the ATS radius.

    Args:
        curves: anchor set -> ``radius_m`` [m] and ``components``: ``{"x_m": [...], ...,
            "rz_rad": [...]}`` (any names ending in ``_m`` or ``_rad``).
        title: the figure's title.
    """
    names = [n for n, c in curves.items() if c.get("components")]
    fig, axes = plt.subplots(
        len(names), 2, figsize=(7.6, 2.6 * len(names)), squeeze=False, layout="constrained"
    )
    for row, name in zip(axes, names, strict=True):
        curve = curves[name]
        r = np.asarray(curve["radius_m"], dtype=float)
        keep = r > 0
        counts = [0, 0]
        for key, values in curve["components"].items():
            col = 1 if key.endswith("_rad") else 0
            label = key.rsplit("_", 1)[0]
            colour = COMPONENT_COLOURS[counts[col] % 3]
            counts[col] += 1
            y = _floor(np.asarray(values, dtype=float))
            row[col].loglog(r[keep], y[keep], "o-", ms=2.5, color=colour, label=label)
        row[0].set_ylabel(f"{name}: position [m]")
        row[1].set_ylabel(f"{name}: orientation [rad]")
        for ax in row:
            ax.set_xlabel("ATS radius [m]")
            if ax.lines:
                ax.legend(loc="upper left", ncol=3)
    fig.suptitle(title)
    return saved(fig)


def integrators(
    methods: Sequence[str],
    wall: Sequence[float | None],
    position: Sequence[float | None],
    orientation: Sequence[float | None],
) -> Uri:
    """IDA against the explicit integrators: difference from the baseline and wall time.

    Args:
        methods: integrator names.
        wall: wall time of each [s].
        position: largest position difference from the baseline [m] (None: the baseline).
        orientation: largest orientation difference from the baseline [rad].
    """
    fig, axes = plt.subplots(1, 2, figsize=(7.6, 2.4), layout="constrained")
    y = np.arange(len(methods))
    pos = np.array([np.nan if v is None else v for v in position], dtype=float)
    ang = np.array([np.nan if v is None else v for v in orientation], dtype=float)
    axes[0].barh(y - 0.2, np.nan_to_num(pos), 0.4, color=COMPONENT_COLOURS[0], label="position [m]")
    axes[0].barh(
        y + 0.2, np.nan_to_num(ang), 0.4, color=COMPONENT_COLOURS[1], label="orientation [rad]"
    )
    finite = np.r_[pos, ang][np.isfinite(np.r_[pos, ang]) & (np.r_[pos, ang] > 0)]
    lo, hi = (finite.min() / 10, finite.max() * 10) if finite.size else (1e-12, 1e-5)
    for k, v in enumerate(pos):
        if np.isnan(v):
            axes[0].text(lo, k, " baseline", va="center", fontsize=8)
    axes[0].set_xscale("log")
    axes[0].set_xlim(lo, hi)
    axes[0].set_xlabel("difference from the baseline [m or rad]")
    walls = np.array([np.nan if v is None else v for v in wall], dtype=float)
    axes[1].barh(y, np.nan_to_num(walls), 0.6, color="#555555")
    axes[1].set_xlabel("wall time [s]")
    for ax in axes:
        ax.set_yticks(y, methods)
        ax.invert_yaxis()
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncol=2)
    return saved(fig)


def bars(
    labels: Sequence[str],
    series: Mapping[str, Sequence[float]],
    xlabel: str,
    title: str,
    log: bool = True,
) -> Uri:
    """Horizontal bars, one group per label and one bar per series.

    Args:
        labels: the groups (scenarios, methods).
        series: series name -> one value per label (NaN: no bar).
        xlabel: quantity and unit of the values.
        title: the figure's title.
        log: a logarithmic value axis.
    """
    height = 0.8 / max(len(series), 1)
    fig, ax = plt.subplots(
        figsize=(7.6, 0.5 + 0.42 * len(labels) * max(len(series), 1) ** 0.5), layout="constrained"
    )
    y = np.arange(len(labels))
    for k, (name, values) in enumerate(series.items()):
        vals = np.asarray(values, dtype=float)
        ax.barh(
            y + (k - (len(series) - 1) / 2) * height,
            np.where(np.isnan(vals), 0, vals),
            height,
            label=name,
            color=COMPONENT_COLOURS[k % 3] if k < 3 else None,
        )
    ax.set_yticks(y, labels)
    ax.invert_yaxis()
    if log:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    if len(series) > 1:
        ax.legend(loc="lower right")
    ax.set_title(title)
    return saved(fig)


def ratios(
    names: Sequence[str],
    values: Sequence[float | None],
    targets: Sequence[tuple[str, float] | None],
    title: str,
) -> Uri:
    """Performance ratios against their targets: one bar per ratio on a log axis, the target
    as a black mark, the bar green where the target is met, red where it is not, grey where
    the ratio has no target.

    Args:
        names: the ratios' names.
        values: each ratio (dimensionless; None or NaN: not measured, no bar).
        targets: each ratio's target as (comparison, bound), e.g. ``("<=", 0.5)``, or None.
        title: the figure's title.
    """
    vals = np.array([np.nan if v is None else float(v) for v in values], dtype=float)
    fig, ax = plt.subplots(figsize=(7.6, 0.9 + 0.3 * len(names)), layout="constrained")
    y = np.arange(len(names))
    colours = []
    for v, target in zip(vals, targets, strict=True):
        if target is None or not np.isfinite(v):
            colours.append("#9aa3ad")
        else:
            op, bound = target
            met = v <= bound if op.startswith("<") else v >= bound
            colours.append("#2a9d3f" if met else "#c0392b")
    shown = np.where(np.isfinite(vals) & (vals > 0), vals, np.nan)
    ax.barh(y, np.nan_to_num(shown, nan=0.0), 0.6, color=colours, left=0)
    bounds = [t[1] for t in targets if t is not None and t[1] > 0]
    finite = np.r_[shown[np.isfinite(shown)], bounds, 1.0]
    lo, hi = finite.min() / 3, finite.max() * 3
    for k, target in enumerate(targets):
        if target is not None and target[1] > 0:
            op, bound = target
            ax.plot([bound, bound], [k - 0.42, k + 0.42], color="black", lw=2.2)
            ax.annotate(
                f"{'≤' if op.startswith('<') else '≥'} {bound:g}",
                (bound, k - 0.42),
                xytext=(3, 0),
                textcoords="offset points",
                fontsize=7,
                va="bottom",
            )
        if not np.isfinite(shown[k]):
            ax.text(lo * 1.1, k, " not measured", va="center", fontsize=7)
    ax.axvline(1.0, color="#555555", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_xlim(lo, hi)
    ax.set_yticks(y, names, fontsize=7.5, family="monospace")
    ax.invert_yaxis()
    ax.set_xlabel("ratio (dimensionless; dotted: 1)")
    handles = [
        Line2D([], [], color="#2a9d3f", lw=6, label="target met"),
        Line2D([], [], color="#c0392b", lw=6, label="target not met"),
        Line2D([], [], color="#9aa3ad", lw=6, label="no target"),
        Line2D([], [], color="black", lw=2.2, label="target"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=4)
    ax.set_title(title)
    return saved(fig)
