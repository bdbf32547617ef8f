"""The workspace section's plots: slices of a stored margin as heat maps, with the boundary.

Plain arrays in, an SVG data URI out (as :mod:`bench.report.figures`). Positions are of G in
the fixed frame A [m]; margins in N (the metric of ``docs/workspace.md``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.colors import TwoSlopeNorm

import bench.report.figures as fg
from cdrpm_ref.rotation import Array

#: Colours of the desired paths drawn over the slices.
PATH_COLOURS = ("#111111", "#7a1fa2", "#0b7a75", "#a0522d")


def slice_indices(count: int, picks: int = 3) -> list[int]:
    """``picks`` distinct indices spread over ``range(count)``: the quarter points and the
    middle for 3 (the middle alone when ``count`` is small)."""
    if count <= 2:
        return [count // 2]
    fractions = np.linspace(0.0, 1.0, picks + 2)[1:-1]
    return sorted({int(round(f * (count - 1))) for f in fractions})


def margin_slices(
    axes: tuple[Array, Array, Array],
    margins: Array,
    rows: Sequence[tuple[str, int]],
    title: str,
    paths: Mapping[str, Array] | None = None,
) -> fg.Uri:
    """Heat maps of a margin [N] on x–y slices at several z and on the x–z slice at the
    middle y, one row per orientation; the boundary (margin = 0) is drawn in black.

    Args:
        axes: the grid's x, y, z coordinates [m].
        margins: (K, nx, ny, nz) margins [N], one block per orientation.
        rows: (label, orientation index) of each row of panels.
        title: the figure's title.
        paths: name -> (N, 3) positions of G in A [m] drawn over every panel (projected).
    """
    ax_x, ax_y, ax_z = axes
    z_picks = slice_indices(len(ax_z))
    y_mid = len(ax_y) // 2
    chosen = np.stack([margins[k] for _, k in rows])
    low, high = float(np.min(chosen)), float(np.max(chosen))
    span = max(abs(low), abs(high), 1e-12)
    norm = TwoSlopeNorm(vcenter=0.0, vmin=min(low, -1e-3 * span), vmax=max(high, 1e-3 * span))
    ncols = len(z_picks) + 1
    width, height = 2.1 * ncols + 0.9, 2.9 * len(rows) + 0.5
    fig, grid = fg.plt.subplots(len(rows), ncols, figsize=(width, height), squeeze=False)
    # margins in inches (the constrained layout's search is most of this figure's cost):
    # the title above, two-line panel titles, tick labels, the colour bar on the right
    top, bottom, left, right = 0.95, 0.45, 0.55, 1.05
    fig.subplots_adjust(
        left=left / width, right=1.0 - right / width, top=1.0 - top / height,
        bottom=bottom / height, wspace=0.42, hspace=0.62 * 2.9 / (2.9 - 0.62),
    )  # fmt: skip
    mesh = None
    for r, (label, k) in enumerate(rows):
        block = margins[k]
        panels: list[tuple[str, Array, Array, Array, str, tuple[int, int]]] = [
            (f"z = {ax_z[iz]:.3g} m", ax_x, ax_y, block[:, :, iz], "y [m]", (0, 1))
            for iz in z_picks
        ]
        panels.append((f"y = {ax_y[y_mid]:.3g} m", ax_x, ax_z, block[:, y_mid, :], "z [m]", (0, 2)))
        for c, (name, h, v, values, vlabel, dims) in enumerate(panels):
            ax = grid[r][c]
            mesh = ax.pcolormesh(
                h, v, values.T, shading="nearest", cmap="RdBu", norm=norm, rasterized=True
            )
            if np.min(values) < 0.0 < np.max(values) and min(values.shape) > 1:
                ax.contour(h, v, values.T, levels=[0.0], colors="k", linewidths=1.0)
            for i, (path_name, pts) in enumerate((paths or {}).items()):
                colour = PATH_COLOURS[i % len(PATH_COLOURS)]
                ax.plot(pts[:, dims[0]], pts[:, dims[1]], color=colour, lw=0.9, label=path_name)
            ax.set_title(f"{label}\n{name}" if c == 0 else name)
            ax.set_xlabel("x [m]")
            ax.set_ylabel(vlabel)
            ax.set_aspect("equal")
            ax.grid(False)
    if paths and rows:
        grid[0][0].legend(loc="lower left", fontsize=6.5, framealpha=0.8)
    if mesh is not None:
        span_y = (height - top - bottom) / height
        bar = fig.add_axes((1.0 - 0.8 / width, bottom / height + 0.1 * span_y, 0.14 / width,
                            0.8 * span_y))  # fmt: skip
        fig.colorbar(mesh, cax=bar, label="margin [N]")
    fig.suptitle(title)
    return fg.saved(fig)


def boundary_points(flags: Array) -> Array:
    """(nx, ny, nz) bool: poses inside the workspace with a neighbour (along x, y or z)
    outside it, or on the grid's edge."""
    inside = np.asarray(flags, dtype=bool)
    padded = np.pad(inside, 1, constant_values=False)
    edge = np.zeros_like(inside)
    for axis in range(3):
        for step in (-1, 1):
            shifted = np.roll(padded, step, axis=axis)[1:-1, 1:-1, 1:-1]
            edge |= ~shifted
    return inside & edge
