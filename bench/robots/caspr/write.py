"""Writing an imported CASPR model as a model folder of the library.

``DIR/robot.toml`` (a ``[robot]`` table in the scenario schema, with the home pose, and a
``[workspace]`` table), ``DIR/<name>.xml`` and ``DIR/scene.xml`` (by :mod:`bench.robots.mjcf`),
``DIR/README.md`` (source, licence, citation, what was converted and how) and ``DIR/LICENSE``
(the licence found beside the CASPR files). Every text is built, and the output folder
checked (:func:`bench.store.outputs.check_out_folder`), before anything is written, so a model that
fails to read or convert, or a folder that cannot take the files, leaves nothing behind. Files
already in the folder are replaced only when asked (``--force``).

Every string is escaped for its format: TOML strings by ``tomli_w``, and the names and labels
taken from CASPR's files are kept on their line (:func:`bench.store.outputs.one_line`) in TOML
comments and in the README.

:func:`robot_file` is the one writer of a ``robot.toml``: the importer's
(:func:`robot_toml`) and the KNTU preset's (:func:`preset_robot_toml`, written into
``bench/models/kntu_cdrpm`` by ``python -m bench.robots.preset bench/models/kntu_cdrpm``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomli_w

import bench.robots.mjcf as mjcf
from bench.robots.caspr.convert import GRAVITY, Converted, Workspace, convert, robot_name
from bench.robots.caspr.parse import IGNORED, JOINT_TYPE, CasprModel, read_model
from bench.scenario.inputs import decode_text, read_bytes
from bench.store.outputs import check_out_folder, one_line
from cdrpm_ref.rigid.robot import Robot
from cdrpm_ref.rotation import Array

#: Folders searched for a LICENSE file: the model folder, then up to this many parents.
LICENSE_DEPTH = 2
#: CASPR's own lead-in to a citation in its per-model README.txt.
_CITE_LEAD = "Please cite the following paper when using this model for your studies:"


@dataclass(frozen=True)
class Imported:
    """The files of one imported model.

    Attributes:
        name: the model's name (the robot MJCF's stem).
        files: file name -> text, in writing order.
        warnings: one-line warnings (e.g. a home pose the limits cannot hold).
    """

    name: str
    files: dict[str, str]
    warnings: tuple[str, ...]


def _num(x: float) -> str:
    """A TOML float that parses back to the same double."""
    value = float(x)
    text = repr(value)
    return text if ("." in text or "e" in text or "inf" in text or "nan" in text) else text + ".0"


def _list(values: Array) -> str:
    return "[" + ", ".join(_num(v) for v in np.asarray(values, dtype=float).ravel()) + "]"


def _shown(values: Array) -> str:
    """A vector for a reader: 6 significant digits (the exact values are in robot.toml)."""
    return "(" + ", ".join(f"{float(v):.6g}" for v in np.asarray(values).ravel()) + ")"


def _string(key: str, value: str) -> str:
    """A TOML line ``key = "value"``, the string escaped by ``tomli_w``."""
    return tomli_w.dumps({key: value}).rstrip("\n")


def _comment(line: str) -> str:
    """A TOML comment line (``line`` starts with ``#``) kept on its line."""
    return one_line(line)


def _rows(values: Array) -> str:
    inner = ",\n".join(f"    {_list(row)}" for row in np.asarray(values, dtype=float))
    return "[\n" + inner + ",\n]"


def robot_file(robot: Robot, workspace: Workspace, header: list[str]) -> str:
    """The text of a model folder's ``robot.toml``: the header's comment lines, the
    ``[robot]`` table (every field, each float as the double it parses back to) and the
    ``[workspace]`` box. The one writer of the file, for imported models and the preset.

    Args:
        robot: the robot; its anchors [m], mass [kg], inertia about G in B [kg m^2], cable
            density [kg/m], limits [N], home pose (position of G in A [m], rotation
            vector B -> A [rad]) and pulleys, if any, are written.
        workspace: the box of G's positions in A [m] and of XYZ Euler angles [rad].
        header: comment lines (each starting with ``#``) put first: what made the file, its
            units and frames.
    """
    r, ws = robot, workspace
    lines = [
        *(_comment(line) for line in header),
        "[robot]",
        _string("name", r.name),
        f"frame_anchors = {_rows(r.frame_anchors)}",
        f"platform_anchors = {_rows(r.platform_anchors)}",
        f"mass = {_num(r.mass)}",
        f"inertia = {_rows(r.inertia)}",
        f"cable_density = {_num(r.cable_density)}",
        f"tension_min = {_list(r.tension_min)}",
        f"tension_max = {_list(r.tension_max)}",
        f"home_position = {_list(r.home_position)}",
        f"home_rotation_vector = {_list(r.home_rotation_vector)}",
        *(
            []
            if r.pulleys is None
            else [
                "# swivelling pulleys: F [m], the cable's direction of travel into F, R [m]",
                f"pulley_fixed_locations = {_rows(r.pulleys.fixed_location)}",
                f"pulley_entry_vectors = {_rows(r.pulleys.cable_entry_vector)}",
                f"pulley_radii = {_list(r.pulleys.pulley_radius)}",
            ]
        ),
        "",
        "# The box the robot works in (scenarios do not read it): G's positions in A [m] and",
        "# CASPR's XYZ Euler angles [rad] (R = Rx(alpha) Ry(beta) Rz(gamma), B -> A).",
        "[workspace]",
        f"position_min = {_list(ws.position_min)}",
        f"position_max = {_list(ws.position_max)}",
        f"euler_min = {_list(ws.euler_min)}",
        f"euler_max = {_list(ws.euler_max)}",
        "",
    ]
    return "\n".join(lines)


def robot_toml(conv: Converted, model: CasprModel) -> str:
    """The text of an imported model's ``robot.toml``."""
    name = conv.robot.name
    header = [
        f"# {name}: generated by `cdrpm-bench import-caspr` from {model.bodies_file.name} and",
        f"# {model.cables_file.name} (cable set {model.cable_set!r}); do not edit, re-import.",
        "# SI units, radians. Frame A is CASPR's base frame; B is at the centre of mass G.",
    ]
    return robot_file(conv.robot, conv.workspace, header)


def preset_robot_toml(pairing: str = "crossed") -> str:
    """The text of ``bench/models/kntu_cdrpm/robot.toml``: the preset
    ``Robot.kntu_cdrpm(pairing)`` (Table I of the paper) written by :func:`robot_file`, its
    workspace box the frame anchors' box with any orientation (as for a CASPR model without
    joint bounds)."""
    robot = Robot.kntu_cdrpm(pairing)
    frame = robot.frame_anchors
    box = Workspace(frame.min(axis=0), frame.max(axis=0), np.full(3, -np.pi), np.full(3, np.pi))
    header = [
        f"# {robot.name}: the preset Robot.kntu_cdrpm({pairing!r}) (Table I of the paper),",
        "# written by `python -m bench.robots.preset bench/models/kntu_cdrpm`; do not edit,",
        "# regenerate.",
        "# SI units, radians. Frame A is the paper's fixed frame at the frame's centroid, z up;",
        "# B is at the centre of mass G.",
    ]
    return robot_file(robot, box, header)


def _citation(folder: Path) -> str | None:
    readme = folder / "README.txt"
    if not readme.is_file():
        return None
    data = read_bytes(readme, str(readme), "a regular text file")
    text = data.decode("utf-8", errors="replace").replace(_CITE_LEAD, "").strip()
    return one_line(" ".join(text.split())) or None


def _label(text: str) -> str:
    """A name or label from a CASPR file, for the README: on one line, no backquote (which
    would end a code span)."""
    return one_line(" ".join(text.split())).replace("`", "'")


def find_license(folder: Path) -> Path | None:
    """The LICENSE file beside the model, or in one of its :data:`LICENSE_DEPTH` parents."""
    for candidate in [folder, *list(folder.resolve().parents)[:LICENSE_DEPTH]]:
        path = candidate / "LICENSE"
        if path.is_file():
            return path
    return None


def readme(conv: Converted, model: CasprModel, has_license: bool) -> str:
    """The text of ``README.md``."""
    r, link, bal = conv.robot, model.link, conv.balance
    n = r.n_cables
    cite = _citation(model.bodies_file.parent)
    uniform = r.uniform_limits
    limits = (
        f"{r.tension_min[0]:g} to {r.tension_max[0]:g} N for every cable"
        if uniform
        else "per cable, see `robot.toml`"
    )
    com_note = (
        "Every platform attachment was given relative to the joint origin "
        '(`attachment_reference="joint"`) and is moved to the centre of mass: '
        "`e_i = r_PA - com_location`."
        if all(c.reference == "joint" for c in model.cables)
        else "Platform attachments given relative to the joint origin "
        '(`attachment_reference="joint"`) are moved to the centre of mass '
        '(`e_i = r_PA - com_location`); those given relative to it (`"com"`) are kept.'
    )
    held = (
        f"Held: tensions within the limits hold the platform at rest at home under gravity "
        f"({GRAVITY} m/s^2 along -z), every tension at least {bal.margin:.4g} N inside its limits."
        if bal.held
        else f"**Warning: not held.** No tensions within the limits hold the platform at rest at "
        f"home under gravity ({GRAVITY} m/s^2 along -z): the limits would have to widen by "
        f"{-bal.margin:.4g} N. The `home` keyframe uses the nearest tensions within the limits."
    )
    ignored = [f"`<{t}>`: {IGNORED[t]}" for t in model.ignored]
    lines = [
        f"# {_label(model.prefix)} (MJCF, from CASPR)",
        "",
        f"{_label(link.name or model.prefix)}: a 6-DOF platform held by {n} cables, converted "
        "from the CASPR model files "
        f"`{_label(model.bodies_file.name)}` and `{_label(model.cables_file.name)}` by "
        f"`cdrpm-bench import-caspr` (cable set `{_label(model.cable_set)}`; the file's sets: "
        f"{', '.join(f'`{_label(s)}`' for s in model.cable_sets)}; "
        f"default `{_label(model.default_cable_set)}`).",
        "",
        "## Source and licence",
        "",
        "CASPR (https://github.com/darwinlau/CASPR), its model library. "
        + (
            "BSD 3-Clause licence: see `LICENSE`, which travels with any copy of these files."
            if has_license
            else "No LICENSE file was found beside the CASPR files: check the model's licence "
            "before sharing these files."
        ),
        "",
        "Citation: " + (cite if cite else "none given with the model."),
        "",
        "## Files",
        "",
        "| file | holds |",
        "|---|---|",
        "| `robot.toml` | the `[robot]` table of the scenario schema (with the home pose) and "
        "the `[workspace]` box; a scenario uses it with `[robot] file = ...` |",
        f"| `{r.name}.xml` | the robot only: platform, anchors, tendons, actuators, sensors |",
        f"| `scene.xml` | includes `{r.name}.xml`; adds the frame drawn as visual geometry, "
        "a light and the `home` keyframe |",
        "",
        "All are generated: re-import rather than edit.",
        "",
        "## What was converted, and how",
        "",
        "- Frames: the world frame A is CASPR's base frame, unchanged (the frame anchors keep "
        "their coordinates). The body `platform` has its origin at the centre of mass G and "
        "its axes along CASPR's link frame.",
        f"- Joint `{JOINT_TYPE}`: `q_initial` is x y z of the joint origin [m], then XYZ Euler "
        "angles [rad] with `R = Rx(alpha) Ry(beta) Rz(gamma)` (intrinsic x, then the new y, "
        "then the new z; B -> A). The home pose is G at "
        f"`parent_location + q[0:3] + R com_location` = {_shown(r.home_position)} m, "
        f"orientation (rotation vector) {_shown(r.home_rotation_vector)} rad.",
        f"- {com_note} `com_location` = {_shown(link.com)} m.",
        "- Inertia: CASPR's `Ixx ... Iyz` are the entries of the inertia tensor about the "
        "centre of mass (`Ixy` is the tensor entry, minus the product of inertia), kept as "
        "they are"
        + (
            '; this file gives it about the joint (`ref="joint"`) and it was moved to the '
            "centre of mass by the parallel-axis theorem."
            if link.inertia_reference == "joint"
            else "."
        )
        + f" Mass {r.mass:g} kg.",
        f"- Tension limits: each cable's `force_min` and `force_max`: {limits}.",
        "- Cables: CASPR's `cable_ideal` is massless and inextensible; cable density 0.",
        *(
            []
            if r.pulleys is None
            else [
                "- Pulleys: each cable's `base_rotating_pulley` is a swivelling pulley "
                "(`pulley_fixed_locations` F = `fixed_location`, `pulley_entry_vectors` = "
                "`cable_entry_vector`, `pulley_radii` = `pulley_radius`; F is also the frame "
                "anchor). In the MJCF each is a body `pulley_<i>` hinged about the entry vector "
                "at F, carrying a cylinder the tendon wraps (docs/pulleys.md of the bench)."
            ]
        ),
        "- Workspace box: CASPR's joint bounds `q_min`, `q_max` (translation moved to G at the "
        "home orientation; Euler angles as given)."
        if link.q_min is not None
        else "- Workspace box: the file gives no joint bounds; the box of the frame anchors "
        "and any orientation.",
        *([f"- Not converted: {'; '.join(ignored)}."] if ignored else []),
        "",
        "## Static balance at home",
        "",
        held,
        "",
        "## Units, `ctrl`, and what the model leaves out",
        "",
        "SI units and radians. Actuator `cable_<i>` has `ctrl` = the tension of cable i [N] "
        "(gain -1: `actuator_force` reads minus the tension), clamped to its limits by "
        "`ctrlrange`. Cables are numbered from 0 in the file's order. Contacts are disabled; "
        "no damping, armature, friction or tendon springs.",
        "",
        "```",
        "python -m mujoco.viewer --mjcf=scene.xml",
        "```",
        "",
    ]
    return "\n".join(lines)


def build(model_dir: str | Path, cable_set: str | None = None) -> Imported:
    """Read, convert and render a CASPR model folder: every file's text, nothing written.

    Raises:
        CasprError: the model cannot be read or represented (see :mod:`bench.robots.caspr.parse`).
    """
    folder = Path(model_dir)
    model = read_model(folder, cable_set)
    conv = convert(model)
    name = robot_name(model.prefix)
    license_path = find_license(folder)
    files = {
        "robot.toml": robot_toml(conv, model),
        f"{name}.xml": mjcf.robot_mjcf(conv.robot, name),
        "scene.xml": mjcf.scene_mjcf(conv.robot, name, conv.balance.tensions),
        "README.md": readme(conv, model, license_path is not None),
    }
    if license_path is not None:
        data = read_bytes(license_path, str(license_path), "a regular text file")
        files["LICENSE"] = decode_text(data, str(license_path), "licence")
    warnings = []
    if not conv.balance.held:
        warnings.append(
            f"{name}: tensions within the limits cannot hold the platform at the home pose "
            f"(the limits would have to widen by {-conv.balance.margin:.4g} N)"
        )
    if license_path is None:
        warnings.append(f"{name}: no LICENSE file beside {one_line(str(folder))}; none copied")
    return Imported(name=name, files=files, warnings=tuple(warnings))


def write(imported: Imported, out: str | Path, force: bool = False) -> list[Path]:
    """Write the files into ``out`` (created if needed); returns the paths written.

    Args:
        imported: the files' texts (:func:`build`).
        out: the model folder.
        force: replace files of the same names already in ``out`` (refused otherwise).

    Raises:
        OutputError: ``out`` cannot take the files (it or a parent is a file, one of the
            files is a folder, it cannot be written into) or, without ``force``, one of them
            exists (see :func:`bench.store.outputs.check_out_folder`); nothing is written then.
    """
    folder = Path(out)
    check_out_folder(folder, imported.files, replace=force)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in imported.files.items():
        path = folder / name
        path.write_text(text)
        paths.append(path)
    return paths


def import_caspr(
    model_dir: str | Path, out: str | Path, cable_set: str | None = None, force: bool = False
) -> tuple[list[Path], tuple[str, ...]]:
    """Import a CASPR model folder into a library model folder.

    Args:
        model_dir: the folder with one ``*_bodies.xml`` and one ``*_cables.xml``.
        out: the model folder to write.
        cable_set: a cable set id; the file's default if None.
        force: replace the files of an earlier import in ``out``.

    Returns:
        The paths written and the warnings.

    Raises:
        CdrpmError: the model cannot be read or represented, or ``out`` cannot take it (see
            :func:`write`); nothing is written then.
    """
    imported = build(model_dir, cable_set)
    return write(imported, out, force), imported.warnings
