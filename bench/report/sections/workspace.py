"""One section per workspace analysis: the two methods' agreement, the volume of each
workspace per orientation, slices of each margin with the boundary drawn, the paper's
desired paths against them (KNTU preset), and a MuJoCo view of the boundary points.

Everything comes from the stored ``workspace.csv`` and ``summary.json`` of the run, and
from the PD scenarios' stored reference runs (``reference.csv``) for the paths; nothing is
computed but slices, interpolation and neighbours of the stored grid.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.interpolate import RegularGridInterpolator

import bench.report.workspace_figures as wf
from bench.report.cells import anchor, cell, fmt, num, table, verdict
from bench.report.load import ScenarioResults
from bench.report.page import Report, Section
from bench.report.render import View, shipped_model
from cdrpm_ref.rotation import Array

#: The stored table of every pose (written by the workspace case).
CSV_FILE = "workspace.csv"
#: Most boundary points drawn in the 3-D view (each is one sphere of MuJoCo's scene).
MAX_POINTS = 2500
#: Radius of a drawn boundary point [m].
POINT_RADIUS = 0.022


def _read(s: ScenarioResults) -> tuple[list[str], Array] | None:
    """The header and the (N, columns) values of ``workspace.csv``, or None."""
    path = s.folder / CSV_FILE
    try:
        with path.open() as fh:
            header = fh.readline().strip().split(",")
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError):
        return None
    if data.shape[1] != len(header):
        return None
    return header, data


def _orientation_text(rv: list[float]) -> str:
    """A rotation vector [rad] in words: ``identity``, ``0.2 rad about x``, or its parts."""
    v = np.asarray(rv, dtype=float)
    if not np.any(v):
        return "identity"
    nonzero = np.flatnonzero(v)
    if nonzero.size == 1:
        i = int(nonzero[0])
        return f"{fmt(v[i], 'rad', 3)} about {'xyz'[i]}"
    return "rotation vector " + ", ".join(f"r{'xyz'[i]} {fmt(v[i], '', 3)}" for i in range(3))


def _robot_name(s: ScenarioResults) -> str:
    return str(s.summary.get("robot", {}).get("name", ""))


def _paths(report: Report, robot: str) -> dict[str, Array]:
    """The reference runs of the PD scenarios of this robot (by name): positions of G in A
    [m], by scenario id."""
    out = {}
    for s in report.inputs.scenarios:
        if s.kind != "pd" or _robot_name(s) != robot:
            continue
        run = s.run("reference")
        if run is not None:
            stride = max(1, run.t.size // 2000)
            out[s.id] = run.states[::stride, :3]
    return out


def _model_for(s: ScenarioResults) -> tuple[str, str, str]:
    """The MJCF of the workspace's robot (generated as the engines do), else the shipped one."""
    scenario = s.scenario
    if scenario is None:
        return shipped_model()
    import bench.robots.mjcf as mjcf

    name = "robot"
    return name, mjcf.robot_mjcf(scenario.robot, name), mjcf.scene_mjcf(scenario.robot, name)


def _agreement(sec: Section, summary: dict[str, Any]) -> None:
    rows = []
    for c, a in summary.get("agreement", {}).items():
        rows.append(
            [
                cell(c),
                num(a.get("poses")),
                num(a.get("inside")),
                num(a.get("inside_lp")),
                num(a.get("in_band")),
                num(a.get("disagree_in_band")),
                num(a.get("disagree")),
                num(a.get("band"), "N", 2),
                num(summary.get("solver_trouble_by_criterion", {}).get(c)),
            ]
        )
    sec.table(
        table(
            [
                "criterion",
                "poses",
                "inside (margin > 0)",
                "inside (LP)",
                "in the band",
                "differ in the band",
                "differ outside the band",
                "band",
                "solver trouble",
            ],
            rows,
            "The two methods pose by pose: a difference outside the tolerance band is a "
            "disagreement and fails the scenario; rank-deficient poses (margin 0) fall in the "
            f"band. Rank-deficient poses: {summary.get('rank_deficient', '—')}, decided "
            f"differently by the two rank tests: {summary.get('rank_mismatch', '—')}",
        )
    )


def _volumes(sec: Section, summary: dict[str, Any], orientations: list[list[float]]) -> None:
    rows = []
    lp = summary.get("volume_fraction_lp", {})
    for c, fractions in summary.get("volume_fraction", {}).items():
        for k, f in enumerate(fractions):
            by_lp = lp.get(c, [None] * len(fractions))[k]
            rows.append(
                [
                    cell(c),
                    cell(_orientation_text(orientations[k])),
                    num(f, "", 4),
                    num(by_lp, "", 4),
                ]
            )
    sec.table(
        table(
            ["criterion", "orientation", "volume fraction (margin)", "volume fraction (LP)"],
            rows,
            "Fraction of the grid box in each workspace, per orientation (grid poses inside "
            "over grid poses)",
        )
    )


def _path_table(
    sec: Section,
    axes: tuple[Array, Array, Array],
    margins: dict[str, Array],
    k: int,
    label: str,
    paths: dict[str, Array],
) -> None:
    """The smallest margin along each path, interpolated (trilinear) from the stored grid."""
    rows = []
    for name, pts in paths.items():
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        inside = all(a[0] <= pl and ph <= a[-1] for a, pl, ph in zip(axes, lo, hi, strict=True))
        row = [
            cell(name),
            cell(
                ", ".join(
                    f"{'xyz'[i]} {fmt(lo[i], '', 3)} to {fmt(hi[i], '', 3)}" for i in range(3)
                )
            ),
        ]
        for block in margins.values():
            if not inside or min(len(a) for a in axes) < 2:
                row.append(cell("outside the grid"))
                continue
            interp = RegularGridInterpolator(axes, block[k])
            row.append(num(float(np.min(interp(pts))), "N", 3))
        rows.append(row)
    sec.table(
        table(
            ["desired path", "extent [m]", *(f"least {c} margin" for c in margins)],
            rows,
            "The PD scenarios' stored reference runs (positions of G) against the workspace at "
            f"{label}: the least margin along each path, interpolated from the grid. The paths "
            "also turn the platform (pd.six_dof by a few degrees), which the grid at one "
            "orientation does not",
        )
    )


def _limit(value: Any, pick: Any) -> str:
    """A tension limit [N] stored as one number or one per cable: the number, or the
    least (``min``) or greatest (``max``) of the cables' and a note that they differ."""
    values = value if isinstance(value, list) else [value]
    shown = fmt(float(pick(values)), "N")
    return shown if len(set(values)) == 1 else f"{shown} (per cable, {pick.__name__})"


def workspace_section(report: Report, s: ScenarioResults) -> Section:
    """The workspace analysis of one scenario, from its stored results."""
    sec = Section(s.id, "w-" + anchor(s.id), id=s.id)
    sec.description = str(s.summary.get("description", ""))
    v = verdict(s.passed)
    sec.verdict, sec.verdict_class = v["text"], v["cls"] or ""
    summary = s.summary
    info = summary.get("workspace")
    stored = _read(s)
    if not isinstance(info, dict) or stored is None:
        sec.missing(f"No readable {CSV_FILE} or workspace summary in {s.folder}.")
        return sec
    header, data = stored
    shape = tuple(int(n) for n in info["shape"])
    x_axis, y_axis, z_axis = (np.linspace(*info[f"{a}_m"]) for a in "xyz")
    axes = (x_axis, y_axis, z_axis)
    orientations = info["orientations_rad"]
    box = info.get("wrench_min")
    sec.text(
        f"{info['poses']} poses: {shape[1]} × {shape[2]} × {shape[3]} positions of G at "
        f"{shape[0]} orientation{'s' * (shape[0] != 1)}; "
        + (
            "gravity alone"
            if box is None
            else "an external wrench box from "
            + fmt(min(box[:3]), "N")
            + " to "
            + fmt(max(info["wrench_max"][:3]), "N")
            + " and "
            + fmt(min(box[3:]), "N m")
            + " to "
            + fmt(max(info["wrench_max"][3:]), "N m")
            + " on top of gravity"
        )
        + f"; tensions in [{_limit(info['tension_min_N'], min)}, "
        f"{_limit(info['tension_max_N'], max)}]"
        + f"; moment length {fmt(info['moment_length_m'], 'm', 3)}. "
        + f"{summary.get('disagreements', '—')} disagreements between the methods outside the "
        "tolerance band. Cable interference is not checked."
    )
    _agreement(sec, summary)
    _volumes(sec, summary, orientations)

    criteria = info["criteria"]
    margins = {
        c: data[:, header.index(f"{c}_margin")].reshape(shape)
        for c in criteria
        if f"{c}_margin" in header
    }
    flags = {c: data[:, header.index(c)].reshape(shape) > 0 for c in criteria if c in header}
    per_pose = shape[1] * shape[2] * shape[3]
    deficient = summary.get("rank_deficient_by_orientation", [0] * shape[0])
    full_rank = [k for k in range(shape[0]) if deficient[k] < per_pose]
    for k in range(shape[0]):
        if k not in full_rank:
            sec.text(
                f"Orientation {_orientation_text(orientations[k])}: the structure matrix has "
                "rank < 6 at every position, so this grid is empty by the rank convention "
                "and not drawn."
            )
    robot = _robot_name(s)
    paths = _paths(report, robot) if robot.startswith("kntu_cdrpm") else {}
    if robot.startswith("kntu_cdrpm") and not paths:
        sec.text(
            f"No PD scenario of this robot ({robot}) in these results: the paper's paths are "
            "not drawn here."
        )
    rows = [(_orientation_text(orientations[k]), k) for k in full_rank]
    drawn = margins if robot.startswith("kntu_cdrpm") else dict(list(margins.items())[:1])
    if len(drawn) < len(margins) and rows:
        sec.text(
            f"Slices are drawn for the {next(iter(drawn))} margin; the other criteria's "
            "workspaces are in the volume table above."
        )
    for c, block in drawn.items():
        if not rows:
            break
        sec.figure(
            wf.margin_slices(axes, block, rows, f"{s.id}: {c} margin", paths),
            f"{c} margin slices",
            f"{c}: margin [N] over x–y slices at three heights and the x–z slice at the "
            "middle y, one row per orientation; blue inside, red outside, the black line is "
            "the boundary (margin 0)"
            + ("; the lines are the PD scenarios' reference runs, projected" if paths else ""),
        )
    if paths and full_rank:
        k = full_rank[0]
        _path_table(sec, axes, margins, k, _orientation_text(orientations[k]), paths)
    _boundary_view(report, sec, s, axes, flags, orientations, full_rank)
    return sec


def _boundary_view(
    report: Report,
    sec: Section,
    s: ScenarioResults,
    axes: tuple[Array, Array, Array],
    flags: dict[str, Array],
    orientations: list[list[float]],
    full_rank: list[int],
) -> None:
    """A MuJoCo picture of the boundary points of the first criterion's workspace at the
    first full-rank orientation, around the robot."""
    if not full_rank or not flags:
        return
    criterion = next(iter(flags))
    k = full_rank[0]
    edge = wf.boundary_points(flags[criterion][k])
    ix, iy, iz = np.nonzero(edge)
    points = np.column_stack([axes[0][ix], axes[1][iy], axes[2][iz]])
    if len(points) == 0:
        return
    stride = int(np.ceil(len(points) / MAX_POINTS))
    points = points[::stride]
    rv = np.asarray(orientations[k], dtype=float)
    angle = float(np.linalg.norm(rv))
    axis = rv / angle if angle > 0 else np.zeros(3)
    quat = [float(np.cos(angle / 2)), *(float(a) for a in np.sin(angle / 2) * axis)]
    label = f"{criterion}, {_orientation_text(orientations[k])}"
    item: dict[str, Any] = {"alt": f"{s.id}: boundary points, {label}", "caption": label}
    view = View([0.0, 0.0, 0.0, *quat], 720, 520, points=points.tolist(), point_radius=POINT_RADIUS)
    report.pictures.add(_model_for(s), view, item)
    sec.heading("Boundary of the workspace, around the robot")
    sec.gallery(
        [item],
        f"Grid poses of the {criterion} workspace with a neighbour outside it or on the "
        "grid's edge "
        f"({len(points)} points{'' if stride == 1 else f', one in {stride}'}), drawn by MuJoCo "
        f"with the platform at the centre, {_orientation_text(orientations[k])}",
    )
