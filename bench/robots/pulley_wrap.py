"""An independent check of the swivelling pulley: MuJoCo's wrap of a spatial tendon.

One cable over one pulley (``cdrpm_ref.rigid.pulley``) as MuJoCo sees it: a site at ``F - a v`` so
that the tendon arrives at F along v, a swivel body at F hinged about v carrying a cylinder of
radius R centred at ``F + R w0`` with its axis along ``v x w0`` (the pulley plane's normal at
swivel angle 0) and a side site (:func:`bench.robots.mjcf.add_pulley`, the pulleys of a robot's
MJCF), a free platform body carrying the anchor site,
and the spatial tendon entry site -> cylinder -> anchor site. MuJoCo finds the tangent points,
the arc and the length itself; its ``ten_length`` minus a is the length counted from F.

All positions are in the fixed frame A [m], angles in radians. The side site is placed at
``2 R`` from the centre at angle ``side`` from F around it, in the direction of travel.

Run ``python -m bench.robots.pulley_wrap`` for the tables of ``docs/pulleys.md``: which wraps MuJoCo
holds, by the entry segment's length and by the side site's place (a few seconds).
"""

from __future__ import annotations

import argparse
import math
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np

from bench.robots.mjcf import add_pulley
from cdrpm_ref.rigid.pulley import Pulleys, Wrap, singularity_distances, wrap
from cdrpm_ref.rotation import Array, matrix_to_quat

#: Seed, pulleys and anchors per pulley of the tables.
SEED = 7
PULLEYS = 20
ANCHORS = 100
#: Entry segments of the first table, in pulley radii.
ENTRIES = (0.01, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0)
#: Fixed side sites of the second table, angles from F [rad]; None follows the arc.
SIDES: tuple[float | None, ...] = (None, math.pi / 4, math.pi / 2, 3 * math.pi / 4, math.pi)
#: Agreement with the model's length counted from F [m].
TOLERANCE = 1e-9


def _vec(x: Array) -> str:
    return " ".join(repr(float(c)) for c in np.asarray(x, dtype=float))


def pulley_xml(pulley: Pulleys, entry: float, anchor: Array) -> str:
    """The MJCF of one cable over the first pulley of ``pulley``.

    Args:
        pulley: the pulley (its first row is used).
        entry: a, the length of the straight segment into F [m].
        anchor: e, the anchor site in the platform's frame [m].

    Returns:
        The model's XML. The side site starts off its body's frame and inertial frame, as
        MuJoCo reads a site compiled at one of those from the frame itself and would ignore a
        later ``site_pos``.
    """
    f, v = pulley.fixed_location[0], pulley.cable_entry_vector[0]
    w0, r = pulley.reference[0], float(pulley.pulley_radius[0])
    root = ET.Element("mujoco", {"model": "pulley"})
    ET.SubElement(root, "option", {"gravity": "0 0 0"})
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "site", {"name": "entry", "pos": _vec(f - entry * v)})
    add_pulley(world, "pulley", f, v, w0, r)
    platform = ET.SubElement(world, "body", {"name": "platform"})
    ET.SubElement(platform, "freejoint")
    ET.SubElement(
        platform, "geom", {"type": "sphere", "size": "0.01", "contype": "0", "conaffinity": "0"}
    )
    ET.SubElement(platform, "site", {"name": "anchor", "pos": _vec(anchor)})
    spatial = ET.SubElement(ET.SubElement(root, "tendon"), "spatial", {"name": "cable"})
    ET.SubElement(spatial, "site", {"site": "entry"})
    ET.SubElement(spatial, "geom", {"geom": "pulley", "sidesite": "pulley_side"})
    ET.SubElement(spatial, "site", {"site": "anchor"})
    return ET.tostring(root, encoding="unicode")


@dataclass
class PulleyTendon:
    """MuJoCo's model of one cable over one pulley (:func:`pulley_xml`).

    Attributes:
        pulley: the pulley (one row).
        entry: the straight segment into F [m].
        anchor: the anchor site in the platform's frame [m].
    """

    pulley: Pulleys
    entry: float
    anchor: Array

    def __post_init__(self) -> None:
        self.anchor = np.asarray(self.anchor, dtype=float)
        self.model = mujoco.MjModel.from_xml_string(
            pulley_xml(self.pulley, self.entry, self.anchor)
        )
        self.data = mujoco.MjData(self.model)
        self._side = self.model.site("pulley_side").id

    def length(self, got: Wrap, rotation: Array, side: float) -> tuple[float, int]:
        """MuJoCo's tendon at the model's swivel angle, the platform turned by ``rotation``
        (B -> A) and placed so that its anchor is at the wrap's anchor B.

        Args:
            got: the model's wrap of this cable (one anchor).
            rotation: the platform's rotation matrix B -> A.
            side: the side site's angle from F around the centre [rad].

        Returns:
            ``(ten_length [m], ten_wrapnum)``: 4 path points when the tendon wraps the
            cylinder, 2 when MuJoCo leaves it straight.
        """
        v, w0 = self.pulley.cable_entry_vector[0], self.pulley.reference[0]
        r = float(self.pulley.pulley_radius[0])
        radial = math.sin(side) * v - math.cos(side) * w0  # in the swivel body's frame
        self.model.site_pos[self._side] = r * w0 + 2.0 * r * radial
        rot = np.asarray(rotation, dtype=float)
        b = got.anchor[0]
        self.data.qpos[:] = [got.swivel_angle[0], *(b - rot @ self.anchor), *matrix_to_quat(rot)]
        mujoco.mj_forward(self.model, self.data)
        return float(self.data.ten_length[0]), int(self.data.ten_wrapnum[0])

    def error(self, got: Wrap, rotation: Array, side: float) -> float:
        """|MuJoCo's length minus the entry segment, minus the model's length from F| [m]."""
        length, _ = self.length(got, rotation, side)
        return abs(length - self.entry - float(got.length[0]))


def random_pulley(rng: np.random.Generator) -> Pulleys:
    """F within 2 m of the origin, v of any direction and length 0.1-10, R in 1 cm - 0.3 m."""
    v = rng.normal(size=3)
    v *= rng.uniform(0.1, 10.0) / np.linalg.norm(v)
    return Pulleys(rng.uniform(-2.0, 2.0, 3), v, rng.uniform(0.01, 0.3, 1))


def point_on_circle(f: Array, v: Array, w: Array, radius: float, phi: float) -> Array:
    """The point [m] at angle phi from F around C = F + R w, in the direction of travel."""
    return np.asarray(f + radius * w + radius * (math.sin(phi) * v - math.cos(phi) * w))


def anchor_after_wrap(rng: np.random.Generator, pulley: Pulleys) -> Array:
    """A point B [m] reached after a wrap drawn uniformly in (0, 2 pi): on the tangent at the
    point at that angle, 0.01 R to 3 R beyond it, in a random plane through the swivel axis;
    drawn again until B is on the side of the axis its plane says and clear of the singular
    configurations by 1e-3 R."""
    f, v = pulley.fixed_location[0], pulley.cable_entry_vector[0]
    radius = float(pulley.pulley_radius[0])
    while True:
        w = np.cross(v, rng.normal(size=3))
        w /= np.linalg.norm(w)
        phi = float(rng.uniform(0.0, 2 * math.pi))
        reach = radius * float(rng.uniform(0.01, 3.0))
        b = point_on_circle(f, v, w, radius, phi) + reach * (math.cos(phi) * v + math.sin(phi) * w)
        _, clearance = singularity_distances(pulley, b[None])
        if (b - f) @ w > 1e-3 * radius and clearance[0] > 1e-3 * radius:
            return b


def _sample(seed: int) -> list[tuple[Pulleys, list[Wrap]]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(PULLEYS):
        pulley = random_pulley(rng)
        out.append(
            (pulley, [wrap(pulley, anchor_after_wrap(rng, pulley)[None]) for _ in range(ANCHORS)])
        )
    return out


#: The wrap ranges of the side-site table: (label, low, high) [rad].
RANGES = (
    ("θ < π", 0.0, math.pi),
    ("π ≤ θ < 5π/4", math.pi, 1.25 * math.pi),
    ("5π/4 ≤ θ < 3π/2", 1.25 * math.pi, 1.5 * math.pi),
    ("3π/2 ≤ θ < 7π/4", 1.5 * math.pi, 1.75 * math.pi),
    ("7π/4 ≤ θ < 2π", 1.75 * math.pi, 2 * math.pi),
)


@dataclass(frozen=True)
class EntryRow:
    """Counts at one entry length, the side site at the arc's midpoint."""

    entry: float  # a / R
    below: tuple[int, int]  # wraps up to pi: (agreeing, drawn)
    beyond: tuple[int, int]  # wraps beyond pi: (agreeing, drawn)
    straight: int  # wraps beyond pi MuJoCo left straight


def entry_table(seed: int = SEED) -> list[EntryRow]:
    """Which wraps MuJoCo holds, by the entry segment's length (in pulley radii)."""
    sample = _sample(seed)
    rows = []
    for entry in ENTRIES:
        below = [0, 0]
        beyond = [0, 0]
        straight = 0
        for pulley, wraps in sample:
            tendon = PulleyTendon(pulley, entry * float(pulley.pulley_radius[0]), np.zeros(3))
            for got in wraps:
                theta = float(got.wrap_angle[0])
                length, points = tendon.length(got, np.eye(3), theta / 2)
                ok = abs(length - tendon.entry - float(got.length[0])) < TOLERANCE
                counts = below if theta <= math.pi else beyond
                counts[0] += ok
                counts[1] += 1
                straight += theta > math.pi and not ok and points == 2
        rows.append(EntryRow(entry, (below[0], below[1]), (beyond[0], beyond[1]), straight))
    return rows


def side_table(seed: int = SEED, entry: float = 0.01) -> list[tuple[str, list[tuple[int, int]]]]:
    """Which wraps MuJoCo holds, by the side site's place: per side, (agreeing, drawn) for
    each range of :data:`RANGES`; the entry segment ``entry`` pulley radii long."""
    sample = _sample(seed)
    rows = []
    for side in SIDES:
        counts = [[0, 0] for _ in RANGES]
        for pulley, wraps in sample:
            tendon = PulleyTendon(pulley, entry * float(pulley.pulley_radius[0]), np.zeros(3))
            for got in wraps:
                theta = float(got.wrap_angle[0])
                k = next(i for i, (_, lo, hi) in enumerate(RANGES) if lo <= theta < hi)
                err = tendon.error(got, np.eye(3), theta / 2 if side is None else side)
                counts[k][0] += err < TOLERANCE
                counts[k][1] += 1
        label = "θ/2 (follows the arc)" if side is None else f"{side / math.pi:.2f} π"
        rows.append((label, [(c[0], c[1]) for c in counts]))
    return rows


def main(argv: list[str] | None = None) -> int:
    """Print both tables (Markdown)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args(argv)
    print("| a / R | up to π agreeing | beyond π agreeing | beyond π, left straight |")
    print("|---|---|---|---|")
    for row in entry_table():
        print(
            f"| {row.entry:g} | {row.below[0]}/{row.below[1]} | {row.beyond[0]}/{row.beyond[1]}"
            f" | {row.straight} |"
        )
    print()
    print("| side σ | " + " | ".join(label for label, _, _ in RANGES) + " |")
    print("|---|" + "---|" * len(RANGES))
    for label, counts in side_table():
        print(f"| {label} | " + " | ".join(f"{a}/{n}" for a, n in counts) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
