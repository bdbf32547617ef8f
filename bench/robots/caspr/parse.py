"""Reading CASPR's model files (``<prefix>_bodies.xml``, ``<prefix>_cables.xml``) as they are.

CASPR (the MATLAB platform for cable-driven parallel robots) describes a robot in two XML files
in one folder, whatever their common prefix. This module reads them into plain dataclasses, in
CASPR's own frames and conventions, and checks them strictly: the bench supports one moving
rigid link (``link_rigid num="1"``, parent link 0) on a ``SPATIAL_EULER_XYZ`` joint, and ideal
cables (``cable_ideal``) with one point attachment on the platform (link 1) and, on the base,
either a point attachment (link 0) or a swivelling pulley (``base_rotating_pulley``: its
``fixed_location``, ``pulley_radius`` and ``cable_entry_vector``, the direction the cable
travels as it arrives at the fixed location), every cable of a set alike. Anything else (more
links, another joint type, another pulley kind, another cable type,
a missing or non-numeric value) is a :class:`CasprError` naming the file and the element or
attribute: never a silent approximation. The conversion to the bench's robot is
:mod:`bench.robots.caspr.convert`.

The files are read as input files are (:func:`bench.scenario.inputs.read_bytes`: regular
files only, so a FIFO named ``*_bodies.xml`` is refused at once, and at most 1 MiB). CASPR's
files name an external DTD, which is not loaded; a file that declares an entity
(``<!ENTITY``, the means of the "billion laughs" and of external-entity reads) is refused
before it is parsed.

Units are CASPR's: SI (m, kg, kg m^2, N), angles in radians.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from xml.parsers import expat

import numpy as np

from bench.scenario.inputs import read_bytes
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rotation import Array

#: The only joint type the bench represents: translation x y z, then XYZ Euler angles.
JOINT_TYPE = "SPATIAL_EULER_XYZ"
#: Reference points of platform attachments CASPR knows.
REFERENCES = ("joint", "com")
#: Elements read but not converted, and why (said in the generated README).
IGNORED = {
    "operational_spaces": "CASPR's operational-space definitions (control targets, no physics)",
    "end_location": "the link's end-effector point (not part of the dynamics)",
}


class CasprError(CdrpmError):
    """A CASPR file is missing, malformed, or holds what the bench cannot represent."""

    def __init__(self, file: str | Path, where: str, problem: str) -> None:
        self.file = str(file)
        super().__init__(f"{self.file}: {where}: {problem}")


@dataclass(frozen=True)
class CasprLink:
    """The moving link (the platform) of a bodies file, in CASPR's link frame.

    Attributes:
        name: the link's ``name`` attribute.
        q_initial: (6,) joint coordinates at the start: x y z [m] of the joint frame's origin
            relative to the parent location, in the base frame, then the XYZ Euler angles
            alpha, beta, gamma [rad].
        q_min: (6,) lower joint bounds (same layout), or None when the file gives none.
        q_max: (6,) upper joint bounds, or None.
        mass: link mass [kg].
        com: (3,) ``com_location``: the centre of mass in the link (joint) frame [m].
        inertia: (3, 3) inertia tensor about the centre of mass in the link frame [kg m^2]
            (from ``ref="joint"`` files moved to the COM by the parallel-axis theorem).
        inertia_reference: ``"com"`` or ``"joint"``, as the file gives it.
        parent_location: (3,) ``<parent><location>``: where the joint sits on the base, in the
            base frame [m].
    """

    name: str
    q_initial: Array
    q_min: Array | None
    q_max: Array | None
    mass: float
    com: Array
    inertia: Array
    inertia_reference: str
    parent_location: Array


@dataclass(frozen=True)
class CasprCable:
    """One ideal cable of the chosen cable set.

    Attributes:
        name: the cable's ``name`` attribute.
        reference: ``attachment_reference``: ``"joint"`` (platform attachment in the link
            frame, relative to the joint origin) or ``"com"`` (relative to the COM).
        force_min: lowest tension [N].
        force_max: highest tension [N].
        base: (3,) attachment on link 0, in the base frame [m]; over a pulley its
            ``fixed_location`` F.
        platform: (3,) attachment on link 1, in the link frame relative to ``reference`` [m].
        pulley: the ``base_rotating_pulley`` the cable runs over, or None.
    """

    name: str
    reference: str
    force_min: float
    force_max: float
    base: Array
    platform: Array
    pulley: CasprPulley | None = None


@dataclass(frozen=True)
class CasprPulley:
    """A ``base_rotating_pulley``, in the base frame.

    Attributes:
        fixed_location: (3,) F, where the cable arrives on the pulley [m].
        radius: ``pulley_radius`` [m].
        entry_vector: (3,) ``cable_entry_vector``, the direction the cable travels as it
            arrives at F (as written, not normalised).
    """

    fixed_location: Array
    radius: float
    entry_vector: Array


@dataclass(frozen=True)
class CasprModel:
    """A CASPR model: its files, its link and the cables of one cable set.

    Attributes:
        prefix: the files' common prefix (``IPAnema_1`` for ``IPAnema_1_bodies.xml``).
        bodies_file: the bodies file.
        cables_file: the cables file.
        link: the moving link.
        cable_set: the id of the cable set read.
        default_cable_set: the file's ``default_cable_set``.
        cable_sets: ids of every cable set in the file, in file order.
        cables: the cables of ``cable_set``, in file order.
        ignored: names of the elements present but not converted (see :data:`IGNORED`).
    """

    prefix: str
    bodies_file: Path
    cables_file: Path
    link: CasprLink
    cable_set: str
    default_cable_set: str
    cable_sets: tuple[str, ...]
    cables: tuple[CasprCable, ...]
    ignored: tuple[str, ...]


# ------------------------------------------------------------------------------ helpers
def _one(folder: Path, suffix: str) -> Path:
    found = sorted(folder.glob(f"*{suffix}"))
    if not found:
        raise CasprError(folder, f"*{suffix}", "no such file in the model folder")
    if len(found) > 1:
        names = ", ".join(p.name for p in found)
        raise CasprError(folder, f"*{suffix}", f"{len(found)} files ({names}), expected one")
    return found[0]


#: What a CASPR file is called in messages about its type.
XML_FILE = "a regular XML file"


def _refuse_entities(path: Path, data: bytes) -> None:
    """Refuse a document that declares an entity (internal or external), before ElementTree
    sees it; a document that is not well-formed is left to ElementTree's message."""
    scan = expat.ParserCreate()

    def declared(name: str, *_: object) -> None:
        raise CasprError(
            path, f"<!ENTITY {name}>", "entity declarations are not supported in CASPR files"
        )

    scan.EntityDeclHandler = declared
    try:
        scan.Parse(data, True)
    except expat.ExpatError:
        pass


def _root(path: Path, tag: str) -> ET.Element:
    data = read_bytes(path, str(path), XML_FILE)
    _refuse_entities(path, data)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise CasprError(path, "xml", f"not well-formed XML ({exc})") from None
    if root.tag != tag:
        raise CasprError(path, f"<{root.tag}>", f"root element, expected <{tag}>")
    return root


class _Reader:
    """Strict access to the elements of one file, with messages naming file and element."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def error(self, where: str, problem: str) -> CasprError:
        return CasprError(self.path, where, problem)

    def children(self, el: ET.Element, where: str, allowed: tuple[str, ...]) -> None:
        """Refuse any child element of ``el`` not in ``allowed``."""
        for child in el:
            if child.tag not in allowed:
                raise self.error(
                    f"{where}/<{child.tag}>",
                    "element not supported (expected " + ", ".join(f"<{a}>" for a in allowed) + ")",
                )

    def child(self, el: ET.Element, tag: str, where: str) -> ET.Element:
        found = el.findall(tag)
        if not found:
            raise self.error(f"{where}/<{tag}>", "missing")
        if len(found) > 1:
            raise self.error(f"{where}/<{tag}>", f"{len(found)} elements, expected one")
        return found[0]

    def attribute(self, el: ET.Element, name: str, where: str) -> str:
        value = el.get(name)
        if value is None:
            raise self.error(f"{where} {name}", "attribute missing")
        return value

    def numbers(self, text: str | None, where: str, count: int | None) -> Array:
        words = (text or "").split()
        try:
            values = np.array([float(w) for w in words], dtype=float)
        except ValueError:
            raise self.error(where, f"{(text or '').strip()!r} is not a list of numbers") from None
        if count is not None and values.size != count:
            raise self.error(where, f"{values.size} numbers, expected {count}")
        if not np.all(np.isfinite(values)):
            raise self.error(where, "contains a non-finite number")
        return values

    def number(self, el: ET.Element, tag: str, where: str) -> float:
        child = self.child(el, tag, where)
        return float(self.numbers(child.text, f"{where}/<{tag}>", 1)[0])

    def vector(self, el: ET.Element, tag: str, where: str) -> Array:
        child = self.child(el, tag, where)
        return self.numbers(child.text, f"{where}/<{tag}>", 3)


# ------------------------------------------------------------------------------- bodies
_INERTIA = ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")


def read_bodies(path: Path) -> tuple[CasprLink, tuple[str, ...]]:
    """The one moving link of a bodies file, and the ignored elements present.

    CASPR's inertia entries are the tensor's: ``I_G = [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz],
    [Ixz, Iyz, Izz]]`` (so ``Ixy`` is the tensor entry, minus the product of inertia
    ``integral of x y dm``). A ``ref="joint"`` inertia is about the joint origin and is moved to
    the COM: ``I_G = I_O - m (|c|^2 1 - c c^T)`` with ``c = com_location``.
    """
    r = _Reader(path)
    root = _root(path, "bodies_system")
    r.children(root, "<bodies_system>", ("links", "operational_spaces"))
    ignored = tuple(t for t in ("operational_spaces",) if root.find(t) is not None)
    links = r.child(root, "links", "<bodies_system>")
    r.children(links, "<links>", ("link_rigid",))
    rigid = links.findall("link_rigid")
    if not rigid:
        raise r.error("<links>/<link_rigid>", "missing: the model has no moving link")
    if len(rigid) > 1:
        raise r.error(
            "<links>/<link_rigid>",
            f"{len(rigid)} moving links, the bench represents one rigid platform",
        )
    link = rigid[0]
    where = "<link_rigid>"
    num = r.attribute(link, "num", where)
    if num.strip() != "1":
        raise r.error(f"{where} num", f"{num!r}, the moving link must be link 1")
    name = link.get("name", "")
    r.children(link, where, ("joint", "physical", "parent"))

    joint = r.child(link, "joint", where)
    jw = f"{where}/<joint>"
    jtype = r.attribute(joint, "type", jw)
    if jtype != JOINT_TYPE:
        raise r.error(f"{jw} type", f"{jtype!r} not supported, expected {JOINT_TYPE!r}")
    q_initial = r.numbers(r.attribute(joint, "q_initial", jw), f"{jw} q_initial", 6)
    bounds: list[Array | None] = []
    for key in ("q_min", "q_max"):
        text = joint.get(key)
        bounds.append(None if text is None else r.numbers(text, f"{jw} {key}", 6))
    q_min, q_max = bounds
    if (q_min is None) != (q_max is None):
        missing = "q_max" if q_max is None else "q_min"
        raise r.error(f"{jw} {missing}", "attribute missing (q_min and q_max go together)")
    if q_min is not None and q_max is not None and np.any(q_min > q_max):
        i = int(np.argmax(q_min > q_max))
        raise r.error(f"{jw} q_min", f"entry {i} ({q_min[i]:g}) above q_max ({q_max[i]:g})")

    phys = r.child(link, "physical", where)
    pw = f"{where}/<physical>"
    r.children(phys, pw, ("mass", "com_location", "end_location", "inertia"))
    if phys.find("end_location") is not None:
        ignored += ("end_location",)
    mass = r.number(phys, "mass", pw)
    com = r.vector(phys, "com_location", pw)
    inertia_el = r.child(phys, "inertia", pw)
    iw = f"{pw}/<inertia>"
    ref = r.attribute(inertia_el, "ref", iw)
    if ref not in REFERENCES:
        raise r.error(f"{iw} ref", f"{ref!r}, expected one of {', '.join(REFERENCES)}")
    r.children(inertia_el, iw, _INERTIA)
    ixx, iyy, izz, ixy, ixz, iyz = (r.number(inertia_el, k, iw) for k in _INERTIA)
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if ref == "joint":
        tensor = tensor - mass * (float(com @ com) * np.eye(3) - np.outer(com, com))

    parent = r.child(link, "parent", where)
    aw = f"{where}/<parent>"
    r.children(parent, aw, ("num", "location"))
    parent_num = r.child(parent, "num", aw)
    if (parent_num.text or "").strip() != "0":
        raise r.error(
            f"{aw}/<num>", f"{(parent_num.text or '').strip()!r}, the platform's parent must be 0"
        )
    location = r.vector(parent, "location", aw)
    return (
        CasprLink(
            name=name,
            q_initial=q_initial,
            q_min=q_min,
            q_max=q_max,
            mass=mass,
            com=com,
            inertia=tensor,
            inertia_reference=ref,
            parent_location=location,
        ),
        ignored,
    )


# ------------------------------------------------------------------------------- cables
def read_cables(
    path: Path, cable_set: str | None = None
) -> tuple[str, str, tuple[str, ...], tuple[CasprCable, ...]]:
    """The cables of one cable set (the file's default unless named).

    Returns:
        ``(set id read, default id, every set id, cables)``.
    """
    r = _Reader(path)
    root = _root(path, "cables")
    default = r.attribute(root, "default_cable_set", "<cables>")
    r.children(root, "<cables>", ("cable_set",))
    sets = root.findall("cable_set")
    ids = tuple(r.attribute(s, "id", "<cable_set>") for s in sets)
    wanted = default if cable_set is None else cable_set
    if wanted not in ids:
        what = "default_cable_set" if cable_set is None else "cable set"
        raise r.error(
            f'<cable_set id="{wanted}">',
            f"no such {what} (the file has {', '.join(ids) or 'none'})",
        )
    chosen = sets[ids.index(wanted)]
    sw = f'<cable_set id="{wanted}">'
    r.children(chosen, sw, ("cable_ideal",))
    cables = []
    for k, cable in enumerate(chosen.findall("cable_ideal")):
        name = cable.get("name", str(k + 1))
        cw = f'{sw}/<cable_ideal name="{name}">'
        ref = r.attribute(cable, "attachment_reference", cw)
        if ref not in REFERENCES:
            raise r.error(
                f"{cw} attachment_reference", f"{ref!r}, expected one of {', '.join(REFERENCES)}"
            )
        r.children(cable, cw, ("properties", "attachments"))
        props = r.child(cable, "properties", cw)
        r.children(props, f"{cw}/<properties>", ("force_min", "force_max"))
        fmin = r.number(props, "force_min", f"{cw}/<properties>")
        fmax = r.number(props, "force_max", f"{cw}/<properties>")
        atts = r.child(cable, "attachments", cw)
        aw = f"{cw}/<attachments>"
        r.children(atts, aw, ("attachment", "base_rotating_pulley"))
        points: dict[int, Array] = {}
        pulleys = atts.findall("base_rotating_pulley")
        pulley: CasprPulley | None = None
        if len(pulleys) > 1:
            raise r.error(f"{aw}/<base_rotating_pulley>", "more than one on a cable")
        if pulleys:
            pw = f"{aw}/<base_rotating_pulley>"
            r.children(pulleys[0], pw, ("fixed_location", "pulley_radius", "cable_entry_vector"))
            pulley = CasprPulley(
                r.vector(pulleys[0], "fixed_location", pw),
                r.number(pulleys[0], "pulley_radius", pw),
                r.vector(pulleys[0], "cable_entry_vector", pw),
            )
            points[0] = pulley.fixed_location
        for att in atts.findall("attachment"):
            link_el = r.child(att, "link", f"{aw}/<attachment>")
            text = (link_el.text or "").strip()
            if text not in ("0", "1"):
                raise r.error(
                    f"{aw}/<attachment>/<link>",
                    f"{text!r}, expected 0 (the base) or 1 (the platform)",
                )
            r.children(att, f"{aw}/<attachment>", ("link", "location"))
            if int(text) in points:
                twice = "attached twice" if pulley is None or text == "1" else "with a pulley"
                raise r.error(f"{aw}/<attachment>/<link>", f"link {text} {twice}")
            points[int(text)] = r.vector(att, "location", f"{aw}/<attachment>")
        for link_num in (0, 1):
            if link_num not in points:
                raise r.error(f"{aw}/<attachment>", f"no attachment on link {link_num}")
        cables.append(CasprCable(name, ref, fmin, fmax, points[0], points[1], pulley))
    if not cables:
        raise r.error(sw, "no cables")
    over = [c.pulley is not None for c in cables]
    if any(over) and not all(over):
        k = over.index(not over[0])
        raise r.error(
            f'{sw}/<cable_ideal name="{cables[k].name}">',
            "pulleys on some cables only: every cable of a set runs over a "
            "base_rotating_pulley, or none",
        )
    return wanted, default, ids, tuple(cables)


def read_model(folder: str | Path, cable_set: str | None = None) -> CasprModel:
    """Read the one ``*_bodies.xml`` and the one ``*_cables.xml`` of a CASPR model folder.

    Args:
        folder: the model folder.
        cable_set: the id of the cable set to read; the file's ``default_cable_set`` if None.

    Raises:
        CasprError: a missing file, malformed XML, a missing element or attribute, a
            non-number, an unsupported element; the message names the file and the element.
    """
    path = Path(folder)
    if not path.is_dir():
        raise CasprError(path, "model folder", "no such folder")
    bodies = _one(path, "_bodies.xml")
    cables_path = _one(path, "_cables.xml")
    link, ignored = read_bodies(bodies)
    chosen, default, ids, cables = read_cables(cables_path, cable_set)
    prefix = bodies.name[: -len("_bodies.xml")]
    return CasprModel(
        prefix=prefix,
        bodies_file=bodies,
        cables_file=cables_path,
        link=link,
        cable_set=chosen,
        default_cable_set=default,
        cable_sets=ids,
        cables=cables,
        ignored=ignored,
    )
