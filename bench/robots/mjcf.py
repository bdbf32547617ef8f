"""MJCF generator: one MuJoCo model (and a scene around it) for any :class:`cdrpm_ref.Robot`.

The robot file holds the robot only, in the style of mujoco_menagerie:

* sites ``frame_anchor_<i>`` in the world at the frame anchors a_i [m], frame A;
* a body ``platform`` with a free joint ``platform``, its origin at the centre of mass G
  (``<inertial pos="0 0 0">``, mass and full inertia exactly the robot's), a box geom for
  display and sites ``platform_anchor_<i>`` at the platform anchors e_i [m], frame B;
* one spatial tendon ``cable_<i>`` per cable, from ``frame_anchor_<i>`` to
  ``platform_anchor_<i>``, with no stiffness, damping, friction loss or limit;
* one actuator ``cable_<i>`` per cable whose ``ctrl`` is the cable tension [N], clamped by
  ``ctrlrange`` to ``[tension_min, tension_max]`` (in ``<default>`` when every cable has the
  same limits, else on each actuator). MuJoCo counts a tendon force as positive when
  it lengthens the tendon, so the actuator has gain -1: its ``actuator_force`` is ``-ctrl``
  and a positive ctrl pulls the platform toward the frame anchor;
* sensors ``cable_<i>_length`` (tendon length [m]) and ``cable_<i>_force`` (the actuator
  force [N] in MuJoCo's sign, i.e. minus the tension).

Elastic cables (:class:`cdrpm_ref.elasticity.law.ElasticCables`, with the winch lengths l_i held)
are optional; without them the output is the rigid model above, byte for byte. With them:

* no damping: each tendon gets a spring with a dead band, ``stiffness = EA_i / l_i`` and
  ``springlength = "0 l_i"``. MuJoCo's spring pulls by ``EA_i / l_i (L_i - l_i)`` above the
  band and is zero inside it (``0 <= L_i <= l_i``): the law exactly, the tension_max clip
  excepted (a passive spring has no force range);
* with damping: an actuator ``cable_<i>_elastic`` per cable with no control input and an
  affine bias ``EA_i + c_i dl_i/dt - (EA_i / l_i) L_i - c_i dL_i/dt`` (minus the tension, in
  MuJoCo's sign), and a one-sided ``forcerange = [-tension_max, 0]``: a cable neither pushes
  nor exceeds tension_max. This is the law exactly while the cable is taut. While it is slack
  (L_i < l_i) the bias still acts, so MuJoCo pulls whenever the cable shortens its slack fast
  enough, ``c_i (dL_i/dt - dl_i/dt) > EA_i (l_i - L_i) / l_i``, where the law gives zero;
  a sensor ``cable_<i>_elastic_force`` reads the actuator force.

The force actuators ``cable_<i>`` stay (their ctrl adds a drive tension; zero for winches
held). Winches that move change ``tendon_lengthspring``, ``tendon_stiffness`` or
``actuator_biasprm`` of the compiled model: :func:`set_unstretched_lengths`.

Swivelling pulleys (``Robot.pulleys``, :mod:`cdrpm_ref.rigid.pulley`) are optional; without
them the output is the model above, byte for byte. With them, each cable i has

* its site ``frame_anchor_<i>`` at ``F_i - a_i v_i``, a short entry segment
  ``a_i = PULLEY_ENTRY R_i`` behind the pulley's fixed location F_i along the entry vector v_i
  (MuJoCo holds every wrap in [0, 2 pi) from so short an entry: ``docs/pulleys.md``);
* a body ``pulley_<i>`` at F_i with a hinge ``pulley_<i>`` about v_i (the swivel), a massless
  cylinder geom ``pulley_<i>`` of radius R_i centred at ``F_i + R_i w0_i`` with its axis along
  ``v_i x w0_i``, and a side site ``pulley_<i>_side`` (:func:`add_pulley`); the swivel's
  hinge has :data:`SWIVEL_ARMATURE` and the body a tiny mass on the axis, so that the swivel
  is a separate degree of freedom that never couples into the platform's;
* the tendon ``cable_<i>``: ``frame_anchor_<i>``, the cylinder with its side site,
  ``platform_anchor_<i>``. Its ``ten_length`` is ``a_i`` plus the length counted from F_i.

MuJoCo wraps but does not swivel: the MuJoCo engine sets each hinge from the model's swivel
angle (and its rate) and each side site at the arc's midpoint before every step
(:func:`swivel_state`).

Cables are numbered from 0 in the robot's order. Contacts are disabled; MuJoCo's own joint
damping, armature and friction loss are left at zero. Cable mass (``Robot.cable_density``)
cannot be expressed in MJCF: the tendons are massless.

The XML is built with the standard library's :mod:`xml.etree.ElementTree`, which escapes
every attribute value; the header comments are made safe by :func:`xml_comment` (no ``--``,
no control character), so every file written is well-formed XML whatever the robot's name.

Regenerate the shipped preset (its MJCF, scene and ``robot.toml``) with
``python -m bench.robots.preset bench/models/kntu_cdrpm``.
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bench.robots.names import name_problem
from bench.store.outputs import check_out_folder, one_line
from bench.store.storage import write_text_atomic
from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.elasticity.law import ElasticCables
from cdrpm_ref.rigid.pulley import Pulleys, Wrap, pulley_cables
from cdrpm_ref.rotation import Array, matrix_to_quat

if TYPE_CHECKING:
    import mujoco

#: Integrator names accepted in ``<option integrator=...>``.
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")

#: Uniform tension of the ``home`` keyframe [N]: the paper's release scenario (100 N each).
HOME_TENSION = 100.0

_SMALLEST_BOX = 0.01  # [m] half size of the display box along an axis with no anchor offset

#: The entry segment into a pulley, in pulley radii (a <= 0.1 R holds every wrap).
PULLEY_ENTRY = 0.01
#: Rotor inertia of each swivel's hinge [kg m^2]: the tendon's torque about the swivel axis
#: vanishes when the pulley's plane holds the anchor, and this keeps the hinge's own motion
#: within a step at the rate it was set to.
SWIVEL_ARMATURE = 1.0


def _num(x: float) -> str:
    """Shortest decimal that parses back to the same double (so MuJoCo reads it exactly)."""
    value = float(x)
    if value == 0.0:
        return "0"
    text = repr(value)
    return text[:-2] if text.endswith(".0") else text


def _vec(values: Array | tuple[float, ...] | list[float]) -> str:
    return " ".join(_num(v) for v in np.asarray(values, dtype=float).ravel())


def site_names(robot: Robot) -> tuple[list[str], list[str]]:
    """Names of the frame-anchor and platform-anchor sites, in cable order."""
    n = robot.n_cables
    return [f"frame_anchor_{i}" for i in range(n)], [f"platform_anchor_{i}" for i in range(n)]


def cable_names(robot: Robot) -> list[str]:
    """Names of the tendons and of their actuators (the same), in cable order."""
    return [f"cable_{i}" for i in range(robot.n_cables)]


def pulley_names(robot: Robot) -> list[str]:
    """Names of the pulleys' bodies, hinges and cylinder geoms (the same), in cable order;
    the side sites are ``<name>_side``."""
    return [f"pulley_{i}" for i in range(robot.n_cables)]


def add_pulley(
    world: ET.Element, name: str, fixed: Array, entry_vector: Array, reference: Array,
    radius: float,
) -> ET.Element:  # fmt: skip
    """One swivelling pulley as MuJoCo holds it, in ``world``: a body ``name`` at F, hinged
    about v (joint ``name``), carrying the cylinder geom ``name`` of radius R centred at
    ``F + R w0`` with its axis along ``v x w0`` (the pulley's plane at swivel angle 0) and the
    side site ``<name>_side``, at ``2 R`` from the centre ahead of F; all in A [m].

    The body's inertial is a tiny mass on the swivel axis and the hinge has
    :data:`SWIVEL_ARMATURE`. The side site starts off its body's frame and inertial frame: a
    site compiled at one of those is read from the frame itself, and a later ``site_pos``
    would be ignored.

    Args:
        world: the parent element (``worldbody``).
        name: the body's, hinge's and geom's name.
        fixed: F [m].
        entry_vector: v, unit.
        reference: w0, the unit vector perpendicular to v the swivel angle counts from.
        radius: R [m].

    Returns:
        The body element.
    """
    v, w0, r = np.asarray(entry_vector), np.asarray(reference), float(radius)
    swivel = _sub(world, "body", {"name": name, "pos": _vec(fixed)})
    _sub(swivel, "inertial", {"pos": "0 0 0", "mass": "1e-06", "diaginertia": "1e-09 1e-09 1e-09"})
    _sub(
        swivel,
        "joint",
        {"name": name, "type": "hinge", "axis": _vec(v), "armature": _num(SWIVEL_ARMATURE)},
    )
    _sub(
        swivel,
        "geom",
        {
            "name": name,
            "type": "cylinder",
            "size": f"{_num(r)} {_num(r / 4)}",
            "pos": _vec(r * w0),
            "zaxis": _vec(np.cross(v, w0)),
            "mass": "0",
            "contype": "0",
            "conaffinity": "0",
            "rgba": "0.55 0.55 0.6 1",
        },
    )
    _sub(swivel, "site", {"name": f"{name}_side", "pos": _vec(r * w0 + 2.0 * r * v)})
    return swivel


def side_site_position(pulleys: Pulleys, got: Wrap) -> Array:
    """(..., n, 3) each side site in its swivel body's frame [m]: ``2 R`` from the centre at
    the arc's midpoint (angle theta / 2 from F), where MuJoCo wraps the cylinder the way the
    cable runs over the whole range [0, 2 pi) (``docs/pulleys.md``)."""
    v, w0 = pulleys.cable_entry_vector, pulleys.reference
    r = pulleys.pulley_radius[..., None]
    half = 0.5 * got.wrap_angle[..., None]
    return np.asarray(r * w0 + 2.0 * r * (np.sin(half) * v - np.cos(half) * w0))


def swivel_state(
    robot: Robot, position: Array, rotation: Array, twist: Array
) -> tuple[Array, Array, Array]:
    """What MuJoCo's pulleys are set to at a platform state: the hinge angles [rad] (the
    model's swivel angles), their rates [rad/s] and the side sites (n, 3) in the swivel
    bodies' frames [m].

    The rate is ``(v_B . (v x w)) / p``: the anchor's velocity across the pulley's plane over
    its distance p from the swivel axis.

    Args:
        robot: a robot with pulleys.
        position: (3,) G in A [m].
        rotation: (3, 3) B -> A.
        twist: (6,) ``[v_G [m/s]; omega [rad/s]]`` in A.
    """
    pulleys = robot.pulleys
    if pulleys is None:
        raise CdrpmError("pulleys: the robot has none")
    cables = pulley_cables(pulleys, robot.platform_anchors, position, rotation)
    got = cables.wrap
    velocity = twist[:3] + np.cross(twist[3:], cables.E)
    across = np.cross(pulleys.cable_entry_vector, got.swivel)
    perp = np.einsum("ij,ij->i", got.anchor - pulleys.fixed_location, got.swivel)
    rate = np.einsum("ij,ij->i", velocity, across) / perp
    return got.swivel_angle, rate, side_site_position(pulleys, got)


def entry_lengths(robot: Robot) -> Array:
    """(n,) the entry segments a_i [m] before each pulley (zeros without pulleys): MuJoCo's
    ``ten_length`` minus these is the length counted from F."""
    if robot.pulleys is None:
        return np.zeros(robot.n_cables)
    return np.asarray(PULLEY_ENTRY * robot.pulleys.pulley_radius)


def model_name(label: str) -> str:
    """A file-safe model name (ASCII letters, digits, ``_``) from a robot's label."""
    name = "".join(c if (c.isascii() and c.isalnum()) or c == "_" else "_" for c in label)
    return name.strip("_") or "robot"


def xml_comment(lines: list[str]) -> str:
    r"""An XML comment holding ``lines``, one per line, that is well-formed whatever they hold.

    XML forbids ``--`` inside a comment and a ``-`` just before its end: every ``--`` becomes
    ``- -`` and the text ends with a space. Control characters (line breaks inside a line
    among them) are written as ``\uXXXX`` so that each line stays one line.
    """

    def safe(text: str) -> str:
        text = one_line(text)
        while "--" in text:
            text = text.replace("--", "- -")
        return text

    return "<!-- " + "\n     ".join(safe(line) for line in lines) + " -->"


def _document(comments: list[list[str]], root: ET.Element) -> str:
    """The text of an XML document: its header comments, then ``root`` indented by two
    spaces (attribute values escaped by ElementTree)."""
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    return "\n".join([*(xml_comment(c) for c in comments), body, ""])


def _sub(parent: ET.Element, tag: str, attrs: dict[str, str]) -> ET.Element:
    """A child element of ``parent`` with ``attrs`` in their given order."""
    return ET.SubElement(parent, tag, attrs)


def _check_name(name: str) -> None:
    # the name becomes a file name and the included file's name: a robot name
    # (bench.scenario.inputs)
    problem = name_problem(name)
    if problem is not None:
        raise CdrpmError(f"name: {problem}")


def _check_inertia(robot: Robot) -> None:
    # MuJoCo rejects an inertia whose principal moments break the triangle inequality
    # (no physical body has one); say so in the project's terms rather than MuJoCo's.
    moments = np.linalg.eigvalsh(robot.inertia)
    a, b, c = moments
    if a + b < c * (1.0 - 1e-12):
        raise CdrpmError(
            f"inertia: principal moments {moments} kg m^2 break the triangle inequality "
            "(A + B >= C); MuJoCo cannot represent such a body"
        )


@dataclass(frozen=True)
class _Elements:
    """MJCF pieces that carry the elastic law (all empty or rigid for rigid cables)."""

    header: list[list[str]]
    tendon: dict[str, dict[str, str]]
    actuators: list[dict[str, str]]
    sensors: list[dict[str, str]]


def _winch_lengths(robot: Robot, lengths: Array | None) -> Array:
    if lengths is None:
        raise CdrpmError("unstretched_lengths: required with elastic cables")
    l0 = np.asarray(lengths, dtype=float)
    if l0.shape != (robot.n_cables,):
        raise CdrpmError(
            f"unstretched_lengths: {l0.size} values, expected {robot.n_cables} (one per cable)"
        )
    if not np.all(np.isfinite(l0)) or np.any(l0 <= 0):
        raise CdrpmError("unstretched_lengths: every length must be finite and > 0 m")
    return l0


def elastic_bias(stiffness: Array, damping: Array, lengths: Array, rates: Array) -> Array:
    """(n, 3) affine bias ``[b0, b1, b2]`` of the elastic actuators, MuJoCo's force being
    ``b0 + b1 L + b2 dL/dt`` [N] = minus the taut cable's tension.

    Args:
        stiffness: (n,) EA_i [N].
        damping: (n,) c_i [N s/m].
        lengths: (n,) winch lengths l_i [m].
        rates: (n,) dl_i/dt [m/s].
    """
    return np.stack([stiffness + damping * rates, -stiffness / lengths, -damping], axis=1)


def _elastic_elements(
    robot: Robot, elastic: ElasticCables | None, lengths: Array | None
) -> _Elements:
    cables = cable_names(robot)
    if elastic is None:
        if lengths is not None:
            raise CdrpmError("unstretched_lengths: given without elastic cables")
        return _Elements([], {c: {"stiffness": "0"} for c in cables}, [], [])
    l0 = _winch_lengths(robot, lengths)
    ea, damping = elastic.per_cable(robot.n_cables)
    if elastic.undamped:
        header = [
            "Elastic cables: tendon springs with a dead band, stiffness EA/l and",
            "springlength [0, l] (l the winch length): exact while tension < tension_max.",
        ]
        tendon = {
            c: {"stiffness": _num(e / w), "springlength": f"0 {_num(w)}"}
            for c, e, w in zip(cables, ea, l0, strict=True)
        }
        return _Elements([header], tendon, [], [])
    header = [
        "Elastic cables: actuators cable_<i>_elastic with an affine bias (the tension law",
        "with damping) and forcerange [-tension_max, 0]; exact while taut, not while slack",
        "and shortening fast (the bias keeps its damping part).",
    ]
    bias = elastic_bias(ea, damping, l0, np.zeros(robot.n_cables))
    actuators = [
        {
            "name": f"{c}_elastic",
            "tendon": c,
            "gainprm": "0",
            "biastype": "affine",
            "biasprm": _vec(b),
            "ctrllimited": "false",
            "forcelimited": "true",
            "forcerange": f"{_num(-tmax)} 0",
        }
        for c, b, tmax in zip(cables, bias, robot.tension_max, strict=True)
    ]
    sensors = [{"name": f"{c}_elastic_force", "actuator": f"{c}_elastic"} for c in cables]
    return _Elements([header], {c: {"stiffness": "0"} for c in cables}, actuators, sensors)


def set_unstretched_lengths(
    model: mujoco.MjModel,
    robot: Robot,
    elastic: ElasticCables,
    lengths: Array,
    rates: Array | None = None,
) -> None:
    """Move the winches of a compiled elastic model: new l_i [m] and dl_i/dt [m/s].

    Writes ``tendon_lengthspring`` and ``tendon_stiffness`` (no damping; the rates play no
    part) or the elastic actuators' ``actuator_biasprm`` (with damping), in place. MuJoCo holds
    them over a step: for lengths that move within a control period, call it before every
    step with the lengths at the step's middle (second order in the step; the step's start
    lags by half a step, an error of first order).

    Args:
        model: compiled from :func:`robot_mjcf` with ``elastic``.
        robot: the robot the model was written for.
        elastic: the same EA [N] and c [N s/m].
        lengths: (n,) winch lengths l_i [m].
        rates: (n,) dl_i/dt [m/s]; zero if None.
    """
    import mujoco

    l0 = _winch_lengths(robot, lengths)
    ea, damping = elastic.per_cable(robot.n_cables)
    rate = np.zeros(robot.n_cables) if rates is None else np.asarray(rates, dtype=float)
    obj = mujoco.mjtObj
    for i, cable in enumerate(cable_names(robot)):
        if elastic.undamped:
            k = mujoco.mj_name2id(model, obj.mjOBJ_TENDON, cable)
            model.tendon_lengthspring[k] = (0.0, l0[i])
            model.tendon_stiffness[k] = ea[i] / l0[i]
        else:
            a = mujoco.mj_name2id(model, obj.mjOBJ_ACTUATOR, f"{cable}_elastic")
            if a < 0:
                raise CdrpmError(f"mujoco: the model has no actuator {cable}_elastic")
            model.actuator_biasprm[a, :3] = elastic_bias(
                ea[i : i + 1], damping[i : i + 1], l0[i : i + 1], rate[i : i + 1]
            )[0]


def robot_mjcf(
    robot: Robot,
    name: str = "kntu_cdrpm",
    *,
    gravity: Array | tuple[float, float, float] = (0.0, 0.0, -9.81),
    timestep: float = 1e-4,
    integrator: str = "RK4",
    elastic: ElasticCables | None = None,
    unstretched_lengths: Array | None = None,
    pulleys: bool = True,
) -> str:
    """MJCF text of the robot alone (no world, light or keyframe).

    Args:
        robot: geometry [m], mass [kg], inertia about G in B [kg m^2] and tension limits [N].
        name: model name, also the file stem the scene includes.
        gravity: (3,) gravitational acceleration in the world frame A [m/s^2].
        timestep: default simulation step [s] (validation grade by default).
        integrator: one of :data:`INTEGRATORS`.
        elastic: EA [N] and c [N s/m] of the cables; None for rigid cables (ctrl = tension).
        unstretched_lengths: (n,) winch lengths l_i [m], required with ``elastic``.
        pulleys: the robot's pulleys as swivel bodies (module docstring); False gives the
            platform and the straight anchors alone (Pinocchio's model, which takes the exit
            points from the reference's wrap).

    Returns:
        The XML text, deterministic for a given robot (so a test can detect drift).

    Raises:
        CdrpmError: a name outside :data:`bench.robots.names.NAME_RULE`, an integrator
            MuJoCo does not know, a non-positive time step, an inertia MuJoCo cannot
            represent, or elastic cables without valid winch lengths.
    """
    _check_name(name)
    if integrator not in INTEGRATORS:
        raise CdrpmError(f"integrator: {integrator!r}, expected one of {list(INTEGRATORS)}")
    if not timestep > 0:
        raise CdrpmError(f"timestep: {timestep} s, must be > 0")
    _check_inertia(robot)
    inertia = robot.inertia
    # MJCF fullinertia order: Ixx Iyy Izz Ixy Ixz Iyz
    full = [inertia[i, j] for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))]
    frame_sites, platform_sites = site_names(robot)
    cables = cable_names(robot)
    half = np.maximum(np.abs(robot.platform_anchors).max(axis=0), _SMALLEST_BOX)
    uniform = robot.uniform_limits
    tmin, tmax = robot.tension_min[0], robot.tension_max[0]
    springs = _elastic_elements(robot, elastic, unstretched_lengths)
    header = [
        f"{name}: generated by bench.robots.mjcf from cdrpm_ref.Robot {robot.name!r}; do not edit.",
        "Regenerate with: python -m bench.robots.preset <folder>. SI units, radians.",
        f"Cable density {_num(robot.cable_density)} kg/m is not representable in MJCF: the",
        "tendons are massless. ctrl = cable tension [N]; see README.md.",
    ]
    root = ET.Element("mujoco", {"model": name})
    _sub(
        root,
        "compiler",
        {
            "angle": "radian",
            "autolimits": "true",
            "inertiafromgeom": "false",
            "boundmass": "0",
            "boundinertia": "0",
            "balanceinertia": "false",
        },
    )
    option = _sub(
        root,
        "option",
        {
            "timestep": _num(timestep),
            "integrator": integrator,
            "gravity": _vec(np.asarray(gravity, dtype=float)),
        },
    )
    _sub(option, "flag", {"contact": "disable"})
    default = _sub(root, "default", {})
    _sub(default, "site", {"size": "0.015", "rgba": "0.9 0.5 0.1 1"})
    _sub(default, "tendon", {"width": "0.004", "rgba": "0.15 0.15 0.15 1"})
    general = {"dyntype": "none", "gaintype": "fixed", "biastype": "none", "gainprm": "-1"}
    if uniform:
        general |= {"ctrllimited": "true", "ctrlrange": f"{_num(tmin)} {_num(tmax)}"}
    _sub(default, "general", general)
    world = _sub(root, "worldbody", {})
    over = robot.pulleys if pulleys else None
    entry = (
        robot.frame_anchors
        if over is None
        else over.fixed_location - entry_lengths(robot)[:, None] * over.cable_entry_vector
    )
    for site, a in zip(frame_sites, entry, strict=True):
        _sub(world, "site", {"name": site, "pos": _vec(a)})
    body = _sub(world, "body", {"name": "platform", "pos": "0 0 0"})
    _sub(body, "freejoint", {"name": "platform"})
    _sub(body, "inertial", {"pos": "0 0 0", "mass": _num(robot.mass), "fullinertia": _vec(full)})
    _sub(
        body,
        "geom",
        {
            "name": "platform",
            "type": "box",
            "size": _vec(half),
            "contype": "0",
            "conaffinity": "0",
            "rgba": "0.3 0.5 0.8 0.6",
        },
    )
    for site, e in zip(platform_sites, robot.platform_anchors, strict=True):
        _sub(body, "site", {"name": site, "pos": _vec(e)})
    # after the platform: its free joint stays first in qpos and qvel
    if over is not None:
        header.append(
            f"Swivelling pulleys: bodies and hinges pulley_<i>, entry segments {PULLEY_ENTRY:g} R."
        )
        for i, name in enumerate(pulley_names(robot)):
            add_pulley(
                world,
                name,
                over.fixed_location[i],
                over.cable_entry_vector[i],
                over.reference[i],
                float(over.pulley_radius[i]),
            )
    tendons = _sub(root, "tendon", {})
    for cable, fs, ps in zip(cables, frame_sites, platform_sites, strict=True):
        spatial = _sub(
            tendons,
            "spatial",
            {
                "name": cable,
                "limited": "false",
                **springs.tendon[cable],
                "damping": "0",
                "frictionloss": "0",
            },
        )
        _sub(spatial, "site", {"site": fs})
        if over is not None:
            pulley = f"pulley_{cable.removeprefix('cable_')}"
            _sub(spatial, "geom", {"geom": pulley, "sidesite": f"{pulley}_side"})
        _sub(spatial, "site", {"site": ps})
    actuator = _sub(root, "actuator", {})
    for i, cable in enumerate(cables):
        limits = (
            {}
            if uniform
            else {
                "ctrllimited": "true",
                "ctrlrange": f"{_num(robot.tension_min[i])} {_num(robot.tension_max[i])}",
            }
        )
        _sub(actuator, "general", {"name": cable, "tendon": cable, **limits})
    for attrs in springs.actuators:
        _sub(actuator, "general", attrs)
    sensor = _sub(root, "sensor", {})
    for cable in cables:
        _sub(sensor, "tendonpos", {"name": f"{cable}_length", "tendon": cable})
        _sub(sensor, "actuatorfrc", {"name": f"{cable}_force", "actuator": cable})
    for attrs in springs.sensors:
        _sub(sensor, "actuatorfrc", attrs)
    return _document([header, *springs.header], root)


def _box_edges(lo: Array, hi: Array) -> list[tuple[Array, Array]]:
    corners = [np.array(c) for c in itertools.product(*zip(lo, hi, strict=True))]
    edges = []
    for p, q in itertools.combinations(corners, 2):
        if int(np.sum(p != q)) == 1:
            edges.append((p, q))
    return edges


def scene_mjcf(
    robot: Robot,
    name: str = "kntu_cdrpm",
    home_tension: float | Array = HOME_TENSION,
    elastic: ElasticCables | None = None,
) -> str:
    """MJCF text of a scene that includes ``<name>.xml`` and adds the world around it.

    Adds the frame drawn as visual geometry (the edges of the box that bounds the frame
    anchors; no collision), a light, a camera framing and a ``home`` keyframe: the platform at
    rest at the robot's home pose (for the preset the centre pose: G at the origin of A, B
    aligned with A) with the ctrl at ``home_tension`` clipped to the tension limits (for the
    preset the paper's release, Fig. 4).

    Args:
        robot: the robot the included file was generated from.
        name: stem of the included robot file.
        home_tension: tension in the ``home`` keyframe [N], one for every cable or (n,).
        elastic: the elastic cables the included file was written with, or None. With them
            the ``home`` ctrl is zero for every actuator (the winches hold the platform, and
            the elastic actuators of damped cables, if any, have a ctrl slot of their own).

    Returns:
        The XML text.

    Raises:
        CdrpmError: a name outside :data:`bench.robots.names.NAME_RULE`.
    """
    _check_name(name)
    lo = robot.frame_anchors.min(axis=0)
    hi = robot.frame_anchors.max(axis=0)
    centre = 0.5 * (lo + hi)
    extent = float(np.linalg.norm(hi - lo))
    light = centre + np.array([0.0, 0.0, hi[2] - centre[2] + 2.0])
    home_ctrl = np.clip(
        np.broadcast_to(np.asarray(home_tension, dtype=float), (robot.n_cables,)),
        robot.tension_min,
        robot.tension_max,
    )
    if elastic is not None:
        home_ctrl = np.zeros(robot.n_cables * (1 if elastic.undamped else 2))
    home_qpos = np.concatenate([robot.home_position, matrix_to_quat(robot.home_rotation)])
    home_qvel = np.zeros(6)
    if robot.pulleys is not None:  # the swivels at their angles of the home pose
        angles, _, _ = swivel_state(robot, robot.home_position, robot.home_rotation, np.zeros(6))
        home_qpos = np.concatenate([home_qpos, angles])
        home_qvel = np.zeros(6 + robot.n_cables)
    header = [
        f"{name} scene: generated by bench.robots.mjcf; do not edit. Open it in MuJoCo's viewer",
        "(python -m mujoco.viewer; README.md gives the command).",
    ]
    root = ET.Element("mujoco", {"model": f"{name} scene"})
    _sub(root, "include", {"file": f"{name}.xml"})
    _sub(root, "statistic", {"center": _vec(centre), "extent": _num(extent)})
    visual = _sub(root, "visual", {})
    _sub(
        visual,
        "headlight",
        {"diffuse": "0.6 0.6 0.6", "ambient": "0.3 0.3 0.3", "specular": "0 0 0"},
    )
    _sub(visual, "global", {"azimuth": "135", "elevation": "-20"})
    world = _sub(root, "worldbody", {})
    _sub(
        world, "light", {"name": "top", "pos": _vec(light), "dir": "0 0 -1", "directional": "true"}
    )
    for k, (p, q) in enumerate(_box_edges(lo, hi)):
        _sub(
            world,
            "geom",
            {
                "name": f"frame_edge_{k}",
                "type": "capsule",
                "size": "0.02",
                "fromto": _vec(np.concatenate([p, q])),
                "contype": "0",
                "conaffinity": "0",
                "group": "1",
                "rgba": "0.6 0.6 0.6 1",
            },
        )
    keyframe = _sub(root, "keyframe", {})
    _sub(
        keyframe,
        "key",
        {"name": "home", "qpos": _vec(home_qpos), "qvel": _vec(home_qvel), "ctrl": _vec(home_ctrl)},
    )
    return _document([header], root)


def write_model(
    robot: Robot,
    folder: str | Path,
    name: str | None = None,
    elastic: ElasticCables | None = None,
    unstretched_lengths: Array | None = None,
    home_tension: float | Array = HOME_TENSION,
) -> list[Path]:
    """Write ``<name>.xml`` (robot only) and ``scene.xml`` into ``folder``.

    Args:
        robot: the robot to describe.
        folder: output folder, created if needed.
        name: model name and file stem; the folder's name by default.
        elastic: EA [N] and c [N s/m] of elastic cables, or None for rigid ones.
        unstretched_lengths: (n,) winch lengths l_i [m], with ``elastic``.
        home_tension: tension of the scene's ``home`` keyframe [N], a number or (n,).

    Returns:
        The paths written.

    Raises:
        CdrpmError: a name outside :data:`bench.robots.names.NAME_RULE`, or a robot MuJoCo cannot
            hold (see :func:`robot_mjcf`); an :class:`bench.store.outputs.OutputError` when the
            folder cannot take the two files (see :func:`bench.store.outputs.check_out_folder`).
            Nothing is written then. Each file is written whole or not at all (a temporary
            file beside it replaces it), so a write that fails part way (a full disk) leaves no
            half-written model.
    """
    folder = Path(folder)
    stem = folder.name if name is None else name
    texts = {
        f"{stem}.xml": robot_mjcf(
            robot, stem, elastic=elastic, unstretched_lengths=unstretched_lengths
        ),
        "scene.xml": scene_mjcf(robot, stem, home_tension, elastic=elastic),
    }
    check_out_folder(folder, texts)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for file, text in texts.items():
        write_text_atomic(folder / file, text)
        paths.append(folder / file)
    return paths
