"""Pose sequences of :mod:`cdrpm_ref.workspaces.geometric`: explicit arrays or a regular grid at
a list of orientations, handed out chunk by chunk.

Frames and units: positions of G in the fixed frame A [m]; rotations from the platform frame
B to A, given as matrices or rotation vectors [rad].
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rotation import Array, quat_to_matrix, rotvec_to_quat

#: Largest grid computed without an explicit ``allow_large`` (about an hour at 3e4 poses/s,
#: and 0.8 GB per margin column).
MAX_POSES = 10**8


class Poses(Protocol):
    """A sequence of poses that yields them chunk by chunk."""

    def __len__(self) -> int: ...

    def chunk(self, start: int, stop: int) -> tuple[Array, Array, Array]:
        """Poses ``start:stop``: positions (m, 3) [m], rotations (K, 3, 3) B -> A and
        (m,) int64 indices into them."""
        ...

    def digest(self) -> str:
        """A hash of the poses."""
        ...


@dataclass(frozen=True, eq=False)
class PoseArrays:
    """Explicit poses.

    Args:
        positions: (N, 3) positions of G in A [m].
        rotations: (N, 3, 3) rotations B -> A, or one (3, 3) for every pose.
    """

    positions: Array
    rotations: Array

    def __post_init__(self) -> None:
        p = np.ascontiguousarray(self.positions, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise CdrpmError(f"positions: shape {p.shape}, expected (N, 3)")
        r = np.ascontiguousarray(self.rotations, dtype=float)
        if r.shape == (3, 3):
            r = r[None]
        if r.ndim != 3 or r.shape[1:] != (3, 3) or len(r) not in (1, len(p)):
            raise CdrpmError(f"rotations: shape {r.shape}, expected (3, 3) or ({len(p)}, 3, 3)")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(r))):
            raise CdrpmError("positions/rotations: contain a non-finite number")
        object.__setattr__(self, "positions", p)
        object.__setattr__(self, "rotations", r)

    def __len__(self) -> int:
        return int(len(self.positions))

    def chunk(self, start: int, stop: int) -> tuple[Array, Array, Array]:
        """See :class:`Poses`."""
        if len(self.rotations) == 1:
            return (
                self.positions[start:stop],
                self.rotations,
                np.zeros(stop - start, dtype=np.int64),
            )
        return (
            self.positions[start:stop],
            self.rotations[start:stop],
            np.arange(stop - start, dtype=np.int64),
        )

    def digest(self) -> str:
        """See :class:`Poses`."""
        h = hashlib.sha256(self.positions.tobytes())
        h.update(self.rotations.tobytes())
        return h.hexdigest()[:16]


def _grid_axis(name: str, spec: object) -> tuple[float, float, int]:
    try:
        items = list(spec)  # type: ignore[call-overload]
        if len(items) != 3:
            raise ValueError
        start, stop = float(items[0]), float(items[1])
        count: object = items[2]
    except (TypeError, ValueError):
        raise CdrpmError(f"{name}: {spec!r}, expected [start, stop, count]") from None
    if isinstance(count, bool) or not isinstance(count, int | np.integer):
        raise CdrpmError(f"{name}: count {count!r}, expected an integer")
    count = int(count)
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise CdrpmError(f"{name}: start and stop must be finite numbers [m]")
    if count < 1:
        raise CdrpmError(f"{name}: count {count}, must be >= 1")
    if stop < start:
        raise CdrpmError(f"{name}: stop {stop} m is below start {start} m")
    if count == 1 and stop != start:
        raise CdrpmError(f"{name}: count 1 needs stop == start (got {start}, {stop})")
    return start, stop, int(count)


@dataclass(frozen=True, eq=False)
class PoseGrid:
    """A regular grid of positions at each of a list of orientations.

    Order: orientation slowest, then x, y, z (z fastest); pose ``k`` has indices
    ``np.unravel_index(k, (K, nx, ny, nz))``.

    Args:
        x: [start, stop, count] of the x positions of G in A [m] (``np.linspace``).
        y: the same for y [m].
        z: the same for z [m].
        orientations: (K, 3) rotation vectors [rad] (axis times angle, B -> A).
        allow_large: allow more than :data:`MAX_POSES` poses.
    """

    x: tuple[float, float, int]
    y: tuple[float, float, int]
    z: tuple[float, float, int]
    orientations: Array = field(default_factory=lambda: np.zeros((1, 3)))
    allow_large: bool = False

    def __post_init__(self) -> None:
        for name in ("x", "y", "z"):
            object.__setattr__(self, name, _grid_axis(name, getattr(self, name)))
        try:
            rv = np.array(self.orientations, dtype=float)
        except (TypeError, ValueError) as exc:
            raise CdrpmError(f"orientations: not an array of numbers ({exc})") from None
        if rv.ndim != 2 or rv.shape[1] != 3 or len(rv) < 1 or not np.all(np.isfinite(rv)):
            raise CdrpmError(
                f"orientations: shape {rv.shape}, expected a non-empty list of rotation vectors"
            )
        object.__setattr__(self, "orientations", rv)
        total = len(rv) * self.x[2] * self.y[2] * self.z[2]
        if total > MAX_POSES and not self.allow_large:
            raise CdrpmError(
                f"allow_large: the grid has {total:.3g} poses, more than {MAX_POSES:.0e}; "
                "set allow_large = true to compute it"
            )
        object.__setattr__(
            self,
            "_rotations",
            np.array([quat_to_matrix(rotvec_to_quat(v)) for v in rv]),
        )

    @property
    def shape(self) -> tuple[int, int, int, int]:
        """(orientations, nx, ny, nz)."""
        return (len(self.orientations), self.x[2], self.y[2], self.z[2])

    def axes(self) -> tuple[Array, Array, Array]:
        """The x, y, z grid coordinates [m]."""
        return tuple(np.linspace(*a) for a in (self.x, self.y, self.z))  # type: ignore[return-value]

    def __len__(self) -> int:
        return int(np.prod(self.shape))

    def rotation_vectors(self, start: int, stop: int) -> Array:
        """(m, 3) rotation vectors [rad] of poses ``start:stop``."""
        per = self.x[2] * self.y[2] * self.z[2]
        return self.orientations[np.arange(start, stop) // per]

    def chunk(self, start: int, stop: int) -> tuple[Array, Array, Array]:
        """See :class:`Poses`."""
        k, ix, iy, iz = np.unravel_index(np.arange(start, stop), self.shape)
        ax, ay, az = self.axes()
        positions = np.ascontiguousarray(np.stack([ax[ix], ay[iy], az[iz]], axis=1))
        return positions, self._rotations, k.astype(np.int64)  # type: ignore[attr-defined]

    def digest(self) -> str:
        """See :class:`Poses`."""
        payload = [list(self.x), list(self.y), list(self.z), self.orientations.tolist()]
        return hashlib.sha256(json.dumps(payload).encode()).hexdigest()[:16]
