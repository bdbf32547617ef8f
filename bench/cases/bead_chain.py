"""An independent check of the elastic catenary: one heavy cable as a MuJoCo bead chain.

The cable of unstretched length l [m], axial stiffness EA [N] and weight w per unit unstretched
length [N/m] between a fixed end A and a fixed end B (frame A, gravity along -z) becomes N
segments: N - 1 free beads of mass ``w l / (N g)`` each (three slide joints, so only their
mass matters), linked by N spatial tendons of stiffness ``EA N / l`` whose spring has the dead
band ``springlength = "0 l/N"``: it pulls when a segment is longer than l / N and is free when
shorter, like a cable that cannot push. Half a bead's weight hangs at each end; being at a fixed
point it is added when the force at B is read.

Settling: MuJoCo's own inverse dynamics at rest (``mj_inverse`` with zero velocity and
acceleration) gives the static residual, the generalised force the beads lack to be in
equilibrium, and the gradient of the chain's potential energy. Newton's method on it, with
MuJoCo's finite-difference Jacobian (``mjd_inverseFD``), banded Cholesky and an Armijo line
search on the energy, drives it to round-off in 3 to 25 iterations. This is exact (no damping
left to bias it) and takes 3 to 600 ms per chain, where settling by damped time stepping would
need thousands of steps to reach the same digits. The starting shape is a circular arc through
A and B, independent of the catenary code it checks.

The force of the cable on B is the last segment's spring force (read from MuJoCo's tendon
length) plus half a bead's weight. The lumped chain is a symmetric, second-order
discretisation of the catenary (``docs/catenary.md``), so its error at B falls as 1 / N^2 and
Richardson extrapolation ``(4 F(2N) - F(N)) / 3`` removes that term.

Run ``python -m bench.cases.bead_chain`` for the convergence table.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.linalg import solveh_banded
from scipy.optimize import brentq
from tabulate import tabulate

import cdrpm_ref.sag.catenary as catenary
from cdrpm_ref import CdrpmError
from cdrpm_ref.rotation import Array

#: Chains the convergence study uses (each twice the last, for Richardson extrapolation).
SEGMENTS = (10, 20, 40, 80)

#: Cases from taut to heavy sag: (name, b - a [m], l / chord, EA [N], w [N/m]).
CASES: tuple[tuple[str, tuple[float, float, float], float, float, float], ...] = (
    ("taut, light (KNTU cable)", (2.0, 0.5, 1.0), 1.0 / (1.0 + 1e-3), 1e5, 0.0687),
    ("taut, heavy", (2.0, 0.5, 1.0), 1.0 / (1.0 + 1e-3), 1e5, 20.0),
    ("slack 1 %", (2.0, 0.5, 1.0), 1.01, 1e5, 5.0),
    ("slack 10 %, B below A", (2.0, -0.5, -1.0), 1.1, 1e5, 5.0),
    ("heavy sag 50 %", (2.0, 0.5, 1.0), 1.5, 1e5, 5.0),
    ("taut, near vertical", (0.2, 0.0, 2.0), 1.0 / (1.0 + 1e-3), 1e5, 5.0),
)

_BAND = 5  # bandwidth of the chain's Hessian: bead i's 3 coordinates meet bead i + 1's

_G = 9.81  # [m/s^2] gravity used to turn the weight into bead masses; cancels in the forces


def _num(x: float) -> str:
    """Shortest decimal that parses back to the same double."""
    return repr(float(x))


def _vec(v: Array) -> str:
    return " ".join(_num(x) for x in np.asarray(v, dtype=float))


def initial_shape(a: Array, b: Array, unstretched_length: float, segments: int) -> Array:
    """(segments + 1, 3) bead positions [m], frame A: a circular arc from A to B.

    The arc lies in the vertical plane of the chord (bulging down, or sideways for a vertical
    chord), with the beads at equal angles, so that every chord is the same; its angle makes
    that chord slightly longer than a segment's rest length, so every spring starts stretched.
    A cable shorter than its chord starts straight.
    """
    a = np.asarray(a, dtype=float)
    d = np.asarray(b, dtype=float) - a
    chord = float(np.linalg.norm(d))
    target = unstretched_length * (1.0 + 1e-4)
    t = np.linspace(0.0, 1.0, segments + 1)
    if chord >= target:
        return a + np.outer(t, d)
    u = d / chord
    down = np.array([0.0, 0.0, -1.0]) + u[2] * u
    if np.linalg.norm(down) < 1e-12:
        down = np.array([1.0, 0.0, 0.0]) - u[0] * u
    down /= np.linalg.norm(down)

    def excess(angle: float) -> float:
        radius = chord / (2.0 * math.sin(0.5 * angle))
        return segments * 2.0 * radius * math.sin(0.5 * angle / segments) - target

    hi = math.pi
    while excess(hi) < 0.0:
        hi = 0.5 * (hi + 2.0 * math.pi)
    angle = brentq(excess, 1e-9, hi, xtol=1e-15)
    radius = chord / (2.0 * math.sin(0.5 * angle))
    centre = a + 0.5 * d - radius * math.cos(0.5 * angle) * down
    phi = (t - 0.5) * angle  # from the arc's lowest point
    return centre + radius * np.outer(np.sin(phi), u) + radius * np.outer(np.cos(phi), down)


def chain_xml(
    a: Array,
    b: Array,
    unstretched_length: float,
    ea: float,
    weight_per_length: float,
    segments: int,
) -> str:
    """MJCF of the bead chain; the beads' bodies sit at :func:`initial_shape` (qpos = 0).

    Args:
        a: (3,) end A in frame A [m].
        b: (3,) end B in frame A [m].
        unstretched_length: l [m], > 0.
        ea: EA [N], > 0.
        weight_per_length: w [N/m], > 0.
        segments: N >= 2.
    """
    if segments < 2:
        raise CdrpmError(f"segments: {segments}, a chain needs at least 2")
    for name, value, unit in (
        ("unstretched_length", unstretched_length, "m"),
        ("ea", ea, "N"),
        ("weight_per_length", weight_per_length, "N/m"),
    ):
        if not (math.isfinite(value) and value > 0):
            raise CdrpmError(f"{name}: {value} {unit}, the chain needs a finite value > 0")
    l0, n = float(unstretched_length), int(segments)
    mass = weight_per_length * l0 / (n * _G)
    pts = initial_shape(a, b, l0, n)
    bodies = []
    for i in range(1, n):
        bodies.append(
            f'    <body name="bead{i}" pos="{_vec(pts[i])}">\n'
            f'      <joint name="bead{i}_x" type="slide" axis="1 0 0"/>\n'
            f'      <joint name="bead{i}_y" type="slide" axis="0 1 0"/>\n'
            f'      <joint name="bead{i}_z" type="slide" axis="0 0 1"/>\n'
            f'      <geom type="sphere" size="0.002" mass="{_num(mass)}"/>\n'
            f'      <site name="s{i}"/>\n'
            f"    </body>"
        )
    sites = ["s_a"] + [f"s{i}" for i in range(1, n)] + ["s_b"]
    tendons = [
        f'    <spatial name="segment{i}" stiffness="{_num(ea * n / l0)}" '
        f'springlength="0 {_num(l0 / n)}">'
        f'<site site="{sites[i]}"/><site site="{sites[i + 1]}"/></spatial>'
        for i in range(n)
    ]
    return "\n".join(
        [
            '<mujoco model="bead_chain">',
            f'  <option gravity="0 0 {_num(-_G)}">',
            '    <flag contact="disable"/>',
            "  </option>",
            "  <worldbody>",
            f'    <site name="s_a" pos="{_vec(np.asarray(a, float))}"/>',
            f'    <site name="s_b" pos="{_vec(np.asarray(b, float))}"/>',
            *bodies,
            "  </worldbody>",
            "  <tendon>",
            *tendons,
            "  </tendon>",
            "</mujoco>",
        ]
    )


@dataclass(frozen=True, eq=False)
class ChainResult:
    """A settled bead chain.

    Attributes:
        segments: N.
        force_b: (3,) force of the chain on B, in frame A [N].
        force_a: (3,) force of the chain on A, in frame A [N].
        residual: largest static residual left on a bead [N].
        iterations: Newton iterations.
        seconds: wall time of build and settle [s].
    """

    segments: int
    force_b: Array
    force_a: Array
    residual: float
    iterations: int
    seconds: float


def settle(
    a: Array,
    b: Array,
    unstretched_length: float,
    ea: float,
    weight_per_length: float,
    segments: int,
    max_iterations: int = 100,
) -> ChainResult:
    """Static equilibrium of the bead chain by Newton's method on MuJoCo's residual.

    Args: as :func:`chain_xml`; ``max_iterations`` bounds the Newton iterations.

    The residual is the gradient of the chain's potential energy, so Newton's step is taken
    on that energy (shifted towards steepest descent where the Hessian is not positive
    definite, as when a segment is slack) with an Armijo line search.

    Returns:
        A :class:`ChainResult`.

    Raises:
        CdrpmError: the chain did not settle (residual above round-off).
    """
    start = time.perf_counter()
    model = mujoco.MjModel.from_xml_string(
        chain_xml(a, b, unstretched_length, ea, weight_per_length, segments)
    )
    data = mujoco.MjData(model)
    nv = model.nv
    bead_weight = weight_per_length * unstretched_length / segments
    mass = model.body_mass[1:]
    stiffness = model.tendon_stiffness
    rest = model.tendon_lengthspring[:, 1]
    # round-off of the residual: a spring force k * stretch carries about k * eps * length
    eps = float(np.finfo(float).eps)
    floor = 16.0 * eps * (ea * segments + weight_per_length * unstretched_length)

    def residual(qpos: Array) -> Array:
        data.qpos[:] = qpos
        data.qvel[:] = 0.0
        data.qacc[:] = 0.0
        mujoco.mj_inverse(model, data)
        return data.qfrc_inverse.copy()

    def energy() -> float:
        """Potential energy [J] of the state MuJoCo last evaluated: the beads' weight and
        the springs' dead-band energy; its gradient is the residual."""
        stretch = np.maximum(data.ten_length - rest, 0.0)
        return float(_G * mass @ data.xpos[1:, 2] + 0.5 * stiffness @ stretch**2)

    qpos = np.zeros(model.nq)
    r = residual(qpos)
    e = energy()
    hessian_t = np.zeros((nv, nv))
    it = 0
    while it < max_iterations and np.max(np.abs(r)) > floor:
        it += 1
        data.qpos[:] = qpos
        mujoco.mjd_inverseFD(
            model,
            data,
            1e-9 * unstretched_length,
            False,
            hessian_t,
            None,
            None,
            None,
            None,
            None,
            None,
        )
        hessian = 0.5 * (hessian_t + hessian_t.T)  # the potential energy's Hessian
        # the Hessian couples neighbouring beads only: a band of 5 above the diagonal,
        # solved by banded Cholesky (LAPACK pbsv: O(N), and no threaded BLAS to contend for)
        band = np.zeros((_BAND + 1, nv))
        for k in range(_BAND + 1):
            band[_BAND - k, k:] = np.diagonal(hessian, k)
        shift = 0.0
        while True:  # Newton's step, shifted towards gradient descent where not convex
            shifted = band.copy()
            shifted[_BAND] += shift
            try:
                step = -solveh_banded(shifted, r)
                break
            except np.linalg.LinAlgError:
                shift = max(2.0 * shift, 1e-8 * float(np.max(np.abs(band[_BAND]))))
        slope = float(r @ step)
        t = 1.0
        for _ in range(60):
            trial = qpos + t * step
            r_trial = residual(trial)
            e_trial = energy()
            if e_trial <= e + 1e-4 * t * slope or (
                e_trial <= e + 1e-12 * abs(e) and np.linalg.norm(r_trial) < np.linalg.norm(r)
            ):
                break
            t *= 0.5
        else:
            break  # no descent left: round-off
        qpos, r, e = trial, r_trial, e_trial
    r = residual(qpos)
    worst = float(np.max(np.abs(r)))
    warnings = [int(data.warning[i].number) for i in range(len(data.warning))]
    if any(warnings):
        raise CdrpmError(f"segments: MuJoCo warned while settling the chain ({warnings})")
    if worst > 100.0 * floor:
        raise CdrpmError(
            f"segments: the {segments}-segment chain did not settle (residual {worst:.3g} N)"
        )
    return ChainResult(
        segments=segments,
        force_b=_end_force(model, data, -1, np.asarray(b, float), bead_weight),
        force_a=_end_force(model, data, 0, np.asarray(a, float), bead_weight),
        residual=worst,
        iterations=it,
        seconds=time.perf_counter() - start,
    )


def _end_force(
    model: mujoco.MjModel, data: mujoco.MjData, tendon: int, end: Array, bead_weight: float
) -> Array:
    """Force of the chain on a fixed end: the end segment's spring pull toward its bead,
    plus half a bead's weight [N], frame A."""
    index = tendon % model.ntendon
    length = float(data.ten_length[index])
    rest = float(model.tendon_lengthspring[index, 1])
    pull = model.tendon_stiffness[index] * max(length - rest, 0.0)
    bead = 1 if index == 0 else model.nbody - 1
    direction = (data.xpos[bead] - end) / length
    return pull * direction - 0.5 * bead_weight * np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class ConvergenceRow:
    """One chain of the convergence study against the elastic catenary.

    Attributes:
        case: the case's name.
        segments: N.
        error: largest component of ``force_b(N) - end_forces`` [N].
        richardson_error: the same for ``(4 F(N) - F(N/2)) / 3`` [N], NaN for the first N.
        relative_richardson: ``|richardson - exact| / |exact|``, NaN for the first N.
        order: ``log2(error(N/2) / error(N))``, NaN for the first N.
        seconds: wall time of the chain [s].
    """

    case: str
    segments: int
    error: float
    richardson_error: float
    relative_richardson: float
    order: float
    seconds: float


def convergence_table(
    cases: tuple[tuple[str, tuple[float, float, float], float, float, float], ...] = CASES,
    segments: tuple[int, ...] = SEGMENTS,
) -> list[ConvergenceRow]:
    """The bead chain's force at B against :func:`cdrpm_ref.sag.catenary.end_forces`, per case
    and chain size; A at the origin, B at the case's point, l = factor x chord."""
    rows = []
    for name, point, factor, ea, w in cases:
        a, b = np.zeros(3), np.array(point, dtype=float)
        l0 = factor * float(np.linalg.norm(b))
        exact, _ = catenary.end_forces(a, b, l0, ea, w)
        prev: ChainResult | None = None
        prev_err = math.nan
        for n in segments:
            res = settle(a, b, l0, ea, w, n)
            err = float(np.max(np.abs(res.force_b - exact)))
            if prev is None:
                rich_err = rel = order = math.nan
            else:
                rich = (4.0 * res.force_b - prev.force_b) / 3.0
                rich_err = float(np.max(np.abs(rich - exact)))
                rel = float(np.linalg.norm(rich - exact) / np.linalg.norm(exact))
                order = math.log2(prev_err / err)
            rows.append(ConvergenceRow(name, n, err, rich_err, rel, order, res.seconds))
            prev, prev_err = res, err
    return rows


#: The convergence table's columns: header and the format of its cells.
COLUMNS = (
    ("case", "s"),
    ("N", "d"),
    ("max error at B [N]", ".3g"),
    ("order", ".3f"),
    ("Richardson max error [N]", ".3g"),
    ("Richardson relative", ".2e"),
    ("time [s]", ".3f"),
)


def format_table(rows: list[ConvergenceRow]) -> str:
    """The convergence table as Markdown (GitHub, pipe), written by ``tabulate``."""
    cells = [
        [r.case, r.segments, r.error, r.order, r.richardson_error, r.relative_richardson, r.seconds]
        for r in rows
    ]
    header = [name for name, _ in COLUMNS]
    return tabulate(cells, header, tablefmt="github", floatfmt=[f for _, f in COLUMNS])


def main(argv: list[str] | None = None) -> int:
    """Print the convergence table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args(argv)
    print(format_table(convergence_table()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
