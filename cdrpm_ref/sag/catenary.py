"""One heavy elastic cable at rest: Irvine's elastic catenary, its inverse, its string mode.

A cable of unstretched length ``l`` [m], axial stiffness ``EA`` [N] and weight ``w`` per unit
*unstretched* length [N/m] hangs between a point A and a point B, both given in the fixed frame
A of the robot, with gravity along -z of that frame. The cable is linearly elastic (strain
``T / EA``), perfectly flexible and cannot push; it is at rest.

Let ``s`` in ``[0, l]`` be the unstretched arc coordinate from A. In the vertical plane of the
chord, with ``H`` [N] the (constant) horizontal tension and ``V(s) = V_A + w s`` the vertical
one, the tension vector pointing towards B is ``T(s) = (H, V(s))`` and its magnitude
``|T(s)| = sqrt(H^2 + V^2)``. The end B is at ``b - a = integral of grad g(T(s)) ds`` with
``g(T) = |T| + |T|^2 / (2 EA)``: the end displacement is the gradient of the cable's
complementary energy with respect to the tension at B, which is strictly convex. The solver
minimises that energy less ``F . (b - a)`` by Newton's method with a line search: globally
convergent, affine invariant (so insensitive to the size of EA), and well posed whether the
cable is taut, slack, horizontal or vertical. The formulas are written so that no digit is lost
as ``w -> 0`` or for a vertical cable; the derivation and the stable forms are in
``docs/catenary.md``.

Returned forces: the force of the cable on B is ``-T(l)``, on A it is ``+T(0)``; they differ by
the cable's weight ``w l`` along -z. Every function raises :class:`~cdrpm_ref.errors.CdrpmError`
naming the argument on input it cannot handle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rotation import Array

#: Newton iterations before the solver gives up (it needs 3-15 on the cases tested).
MAX_ITERATIONS = 200

_EPS = float(np.finfo(float).eps)

#: Below this ratio of the weight w l to EA the cable is solved as weightless: the weight's
#: effect on the forces is then below 1e-250 of EA, far under round-off of any tension.
_NEGLIGIBLE_WEIGHT = 1e-250

#: Tension (H, V_B) at B [N] of a nearby solution, where a solve may start.
Start = tuple[float, float]


@dataclass(frozen=True, eq=False)  # arrays: compare fields explicitly
class CableEnds:
    """The static solution of one cable: end forces and their derivatives, all in frame A.

    Attributes:
        force_b: (3,) force of the cable on B [N].
        force_a: (3,) force of the cable on A [N].
        stiffness_b: (3, 3) ``d force_b / d b`` with A and the unstretched length held [N/m]
            (negative semi-definite: moving B away from the cable pulls harder on it).
        force_b_per_length: (3,) ``d force_b / d l`` with both ends held [N/m].
        force_a_per_length: (3,) ``d force_a / d l`` with both ends held [N/m].
        horizontal_tension: H, the tension's horizontal component, constant along the cable [N].
        iterations: Newton iterations used (0 for a weightless cable, solved in closed form).
    """

    force_b: Array
    force_a: Array
    stiffness_b: Array
    force_b_per_length: Array
    force_a_per_length: Array
    horizontal_tension: float
    iterations: int

    @property
    def tension_a(self) -> float:
        """Tension magnitude at A [N]."""
        return float(np.linalg.norm(self.force_a))

    @property
    def tension_b(self) -> float:
        """Tension magnitude at B [N]."""
        return float(np.linalg.norm(self.force_b))


# ----------------------------------------------------------------------------- input checks
def _point(name: str, value: object) -> Array:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise CdrpmError(f"{name}: not a point (3 numbers) [m]") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise CdrpmError(f"{name}: expected 3 finite numbers [m], got {value!r}")
    return arr


def _number(name: str, value: object, unit: str, positive: bool) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise CdrpmError(f"{name}: not a number [{unit}], got {value!r}") from None
    if not math.isfinite(x):
        raise CdrpmError(f"{name}: {x} {unit}, must be finite")
    if positive and x <= 0:
        raise CdrpmError(f"{name}: {x} {unit}, must be > 0")
    if not positive and x < 0:
        raise CdrpmError(f"{name}: {x} {unit}, must be >= 0")
    return x


# --------------------------------------------------------------------------- stable pieces
def _ratio_log1p(y: float) -> float:
    """log1p(y) / y, 1 at y = 0."""
    return math.log1p(y) / y if y != 0.0 else 1.0


def _ratio_atan(y: float) -> float:
    """atan(y) / y, 1 at y = 0."""
    return math.atan(y) / y if y != 0.0 else 1.0


def _sinc(x: float) -> float:
    """sin(x) / x, 1 at x = 0."""
    return math.sin(x) / x if x != 0.0 else 1.0


def _psi_rate(h_t: float, va: float, vb: float, ta: float, tb: float, l0: float, w: float) -> float:
    """``(asinh(V_B / H) - asinh(V_A / H)) / w`` = integral of ds / |T| [m/N], stably.

    Same signs at both ends (no low point inside the span): the difference of the two asinh is
    ``log1p(w l c / (V_A + T_A))`` with ``c = 1 + (V_A + V_B) / (T_A + T_B)``, divided by w in
    the form ``l c / (V_A + T_A) * log1p(y) / y``: exact for every w >= 0. Opposite signs:
    the two asinh add, nothing cancels, and ``w l = V_B - V_A`` is not small against the
    tensions.
    """
    if va >= 0.0:
        den = va + ta
        c = 1.0 + (va + vb) / (ta + tb)
    elif vb <= 0.0:
        den = tb - vb
        c = 1.0 - (va + vb) / (ta + tb)
    else:
        if h_t == 0.0:
            return math.inf  # a vertical cable folded through zero tension
        return (math.asinh(vb / h_t) + math.asinh(-va / h_t)) / w
    if den == 0.0:
        return math.inf  # an end at zero tension: integral of ds / |T| diverges
    return l0 * c / den * _ratio_log1p(w * l0 * c / den)


def _angle_rates(h_t: float, va: float, vb: float, l0: float, w: float) -> tuple[float, float]:
    """``([V/T]_A^B / w, [H/T]_A^B / w)`` [m/N], stably, through the tension's angle.

    With ``theta = atan2(V, H)``: ``[sin theta] = 2 cos(mean) sin(delta / 2)`` and
    ``[cos theta] = -2 sin(mean) sin(delta / 2)``, where the angle swept,
    ``delta = atan2(w l H, H^2 + V_A V_B)``, is computed without any difference.
    """
    d = h_t * h_t + va * vb
    if d > 0.0:
        delta_rate = l0 * h_t / d * _ratio_atan(w * l0 * h_t / d)  # delta / w
        delta = w * delta_rate
    else:
        delta = math.atan2(w * l0 * h_t, d)
        delta_rate = delta / w if w > 0.0 else 0.0
    mean = 0.5 * (math.atan2(va, h_t) + math.atan2(vb, h_t))
    half = delta_rate * _sinc(0.5 * delta)  # 2 sin(delta / 2) / w
    return math.cos(mean) * half, -math.sin(mean) * half


@dataclass
class _Plane:
    """Evaluation of one cable in its vertical plane at a trial tension (H, V_B) at B."""

    x: float  # horizontal reach [m]
    z: float  # vertical reach [m]
    merit: float  # complementary energy less F . (h, v) [J]
    f_hh: float  # flexibility d x / d H [m/N]
    f_hv: float  # d x / d V_B = d z / d H [m/N]
    f_vv: float  # d z / d V_B [m/N]
    f_pp: float  # out-of-plane flexibility x / H [m/N]
    va: float  # vertical tension at A [N]
    ta: float  # tension magnitude at A [N]


def _plane(h_t: float, vb: float, l0: float, ea: float, w: float, h: float, v: float) -> _Plane:
    va = vb - w * l0
    ta = math.hypot(h_t, va)
    tb = math.hypot(h_t, vb)
    tsum = ta + tb
    psi = _psi_rate(h_t, va, vb, ta, tb, l0, w)
    sin_rate, cos_rate = _angle_rates(h_t, va, vb, l0, w)
    compliance = l0 / ea
    x_geo = h_t * psi if h_t != 0.0 else 0.0
    z_geo = (va + vb) * l0 / tsum if tsum > 0.0 else 0.0
    x = h_t * compliance + x_geo
    z = 0.5 * (va + vb) * compliance + z_geo
    # complementary energy: integral of |T| + |T|^2 / (2 EA) over the unstretched length
    integral_t = 0.5 * l0 * (0.5 * tsum + (va + vb) ** 2 / (2.0 * tsum)) if tsum > 0.0 else 0.0
    integral_t += 0.5 * h_t * x_geo
    energy = integral_t + 0.5 * compliance * (h_t * h_t + (va * va + va * vb + vb * vb) / 3.0)
    return _Plane(
        x=x,
        z=z,
        merit=energy - h_t * h - vb * v,
        f_hh=compliance + psi - sin_rate,
        f_hv=cos_rate,
        f_vv=compliance + sin_rate,
        f_pp=compliance + psi,
        va=va,
        ta=ta,
    )


def _guess(h: float, v: float, l0: float, ea: float, w: float) -> list[tuple[float, float]]:
    """Starting tensions (H, V_B) at B: the straight elastic cable, and Peyrot and Goulois'
    estimate for an inextensible catenary (Journal of the Structural Division, 1979)."""
    chord = math.hypot(h, v)
    guesses = []
    if chord > l0:
        tension = ea * (chord - l0) / l0
        guesses.append((tension * h / chord, tension * v / chord + 0.5 * w * l0))
    if h > 0.0:
        if l0 > chord:
            lam = math.sqrt(3.0 * ((l0 * l0 - v * v) / (h * h) - 1.0))
            lam = max(lam, 0.2)
        else:
            lam = 0.2
        guesses.append((w * h / (2.0 * lam), 0.5 * w * (v / math.tanh(lam) + l0)))
    else:
        guesses.append((0.0, 0.5 * w * (v + l0)))
    return guesses


def _solve_plane(
    h: float, v: float, l0: float, ea: float, w: float, start: Start | None = None
) -> tuple[float, float, _Plane, int]:
    """Tension (H, V_B) at B for a horizontal reach h >= 0 and vertical reach v [m]; ``start``
    (H, V_B) from a nearby solution joins the starting guesses (the one of least merit is
    taken)."""
    vertical = h == 0.0
    guesses = _guess(h, v, l0, ea, w)
    accepted = (
        start is not None and math.isfinite(start[0] + start[1]) and (vertical or start[0] > 0)
    )
    if accepted:
        assert start is not None
        guesses.append((0.0, start[1]) if vertical else start)
    cands = [(g, _plane(g[0], g[1], l0, ea, w, h, v)) for g in guesses]
    (h_t, vb), ev = min(cands, key=lambda c: c[1].merit)
    # a start already within the tolerance still takes one Newton step: an outer Newton on
    # the length would otherwise read back the same tension after a round-off change of l
    warm = accepted and (h_t, vb) == guesses[-1]
    scale = l0 + math.hypot(h, v)
    tol = 64.0 * _EPS * scale
    for it in range(MAX_ITERATIONS):
        rx, rz = ev.x - h, ev.z - v
        if vertical:
            rx = 0.0
        if math.hypot(rx, rz) <= tol and (it > 0 or not warm):
            return h_t, vb, ev, it
        if vertical:
            ph, pv = 0.0, -rz / ev.f_vv
        else:
            det = ev.f_hh * ev.f_vv - ev.f_hv * ev.f_hv
            ph = -(ev.f_vv * rx - ev.f_hv * rz) / det
            pv = -(ev.f_hh * rz - ev.f_hv * rx) / det
        if not (math.isfinite(ph) and math.isfinite(pv)):
            break
        slope = rx * ph + rz * pv  # directional derivative of the merit, < 0
        t = 1.0
        if ph < 0.0 and not vertical:
            t = min(1.0, 0.5 * h_t / -ph)  # keep H > 0: the cable spans a horizontal distance
        slack = 16.0 * _EPS * (abs(ev.merit) + abs(h_t * h) + abs(vb * v))
        for _ in range(60):
            trial = _plane(h_t + t * ph, vb + t * pv, l0, ea, w, h, v)
            if trial.merit <= ev.merit + 1e-4 * t * slope + slack:
                break
            t *= 0.5
        else:
            break
        step = math.hypot(t * ph, t * pv)
        h_t, vb, ev = h_t + t * ph, vb + t * pv, trial
        if step <= 4.0 * _EPS * math.hypot(h_t, vb) and t == 1.0:
            # Newton's step is at round-off: the residual is as small as the formulas allow
            if math.hypot(ev.x - h, ev.z - v) <= 1e-10 * scale:
                return h_t, vb, ev, it + 1
    raise _NoConvergence


class _NoConvergence(Exception):
    """Newton's method on the catenary stalled."""


# ---------------------------------------------------------------------------------- public
def solve(
    a: Array, b: Array, unstretched_length: float, ea: float, weight_per_length: float
) -> CableEnds:
    """The static elastic catenary between A and B, with its derivatives.

    Args:
        a: (3,) end A in frame A [m] (the frame exit of the cable).
        b: (3,) end B in frame A [m] (the platform anchor).
        unstretched_length: l, the cable's length at zero tension between A and B [m], > 0.
        ea: EA, axial stiffness [N], > 0 and finite.
        weight_per_length: w = rho g, weight per unit unstretched length [N/m], >= 0; gravity
            acts along -z of frame A.

    Returns:
        A :class:`CableEnds`.

    Raises:
        CdrpmError: bad input, naming the argument, or no convergence.
    """
    pa, pb = _point("a", a), _point("b", b)
    l0 = _number("unstretched_length", unstretched_length, "m", positive=True)
    ea_ = _number("ea", ea, "N", positive=True)
    w = _number("weight_per_length", weight_per_length, "N/m", positive=False)
    return solve_near(pa, pb, l0, ea_, w)


def _in_plane(
    d: Array, l0: float, ea_: float, w: float, start: Start | None
) -> tuple[float, float, float, _Plane, int]:
    """The solution in the chord's vertical plane for ``d = b - a`` [m]: the horizontal reach
    h [m], the tension (H, V_B) at B [N] and its evaluation (flexibilities in m/N, forces in
    N), and the iterations. The weight must not be negligible (:func:`_straight` then)."""
    h = math.hypot(d[0], d[1])
    v = float(d[2])
    # forces in units of S, the larger of the weight and the straight cable's tension, so
    # that no square of a force under- or overflows however small w is
    scale = max(w * l0, ea_ * max(math.hypot(h, v) - l0, 0.0) / l0)
    guess = None if start is None else (start[0] / scale, start[1] / scale)
    try:
        h_t, vb, ev, iterations = _solve_plane(h, v, l0, ea_ / scale, w / scale, guess)
    except _NoConvergence:
        raise CdrpmError(
            f"unstretched_length: the elastic catenary did not converge for l = {l0} m, "
            f"EA = {ea_} N, w = {w} N/m, b - a = {d.tolist()} m"
        ) from None
    ev.va, ev.ta = ev.va * scale, ev.ta * scale
    ev.f_hh, ev.f_hv, ev.f_vv, ev.f_pp = (f / scale for f in (ev.f_hh, ev.f_hv, ev.f_vv, ev.f_pp))
    return h, h_t * scale, vb * scale, ev, iterations


def _stiffness_2(ev: _Plane) -> tuple[float, float, float]:
    """In-plane stiffness ``(k_hh, k_hv, k_vv)`` [N/m], the inverse of the flexibility
    d(h, v)/d(H, V_B)."""
    if math.isfinite(ev.f_hh):
        det = ev.f_hh * ev.f_vv - ev.f_hv * ev.f_hv
        return ev.f_vv / det, -ev.f_hv / det, ev.f_hh / det
    return 0.0, 0.0, 1.0 / ev.f_vv  # a vertical cable folded through zero tension


def _tension_rate_b(ev: _Plane, h_t: float, ea_: float) -> tuple[float, float]:
    """``d(H, V_B)/dl`` [N/m] = ``-K grad g(T_A)``, ``grad g(T) = (T / |T|)(1 + |T| / EA)``."""
    k_hh, k_hv, k_vv = _stiffness_2(ev)
    grad = (1.0 + ev.ta / ea_) / ev.ta if ev.ta > 0.0 else 0.0
    g_h, g_v = h_t * grad, ev.va * grad
    return -(k_hh * g_h + k_hv * g_v), -(k_hv * g_h + k_vv * g_v)


def _end_tension(
    d: Array, l0: float, ea_: float, w: float, end: str, start: Start | None
) -> tuple[float, float, Start]:
    """The tension magnitude at an end [N], its derivative in the length [N/m] and the
    tension (H, V_B) at B [N]: :func:`solve_near`'s answer for the Newton on the length, in
    floats."""
    if w * l0 <= _NEGLIGIBLE_WEIGHT * ea_:
        sol = _straight(d, l0, ea_)
        force, per_length = (
            (sol.force_a, sol.force_a_per_length)
            if end == "A"
            else (sol.force_b, sol.force_b_per_length)
        )
        tension = float(np.linalg.norm(force))
        rate = float(force @ per_length) / tension if tension > 0.0 else 0.0
        return tension, rate, (sol.horizontal_tension, -float(sol.force_b[2]))
    _, h_t, vb, ev, _ = _in_plane(d, l0, ea_, w, start)
    dh, dv = _tension_rate_b(ev, h_t, ea_)
    if end == "A":  # force on A: (H, V_A); its rate (dH/dl, dV_B/dl - w)
        tension = ev.ta
        rate = (h_t * dh + ev.va * (dv - w)) / tension if tension > 0.0 else 0.0
    else:  # force on B: -(H, V_B); its rate -(dH/dl, dV_B/dl)
        tension = math.hypot(h_t, vb)
        rate = (h_t * dh + vb * dv) / tension if tension > 0.0 else 0.0
    return tension, rate, (h_t, vb)


def solve_near(
    pa: Array, pb: Array, l0: float, ea_: float, w: float, start: Start | None = None
) -> CableEnds:
    """:func:`solve` on checked inputs (ends (3,) [m], l [m], EA [N], w [N/m]); ``start``:
    the tension (H, V_B) at B [N] of a nearby solution, which joins the starting guesses (the
    same answer to round-off, in fewer iterations)."""
    d = pb - pa
    if w * l0 <= _NEGLIGIBLE_WEIGHT * ea_:
        return _straight(d, l0, ea_)
    h, h_t, vb, ev, iterations = _in_plane(d, l0, ea_, w, start)
    e_h = np.array([d[0] / h, d[1] / h, 0.0]) if h > 0.0 else np.array([1.0, 0.0, 0.0])
    e_p = np.array([-e_h[1], e_h[0], 0.0])
    e_z = np.array([0.0, 0.0, 1.0])
    tension_b = h_t * e_h + vb * e_z
    tension_a = h_t * e_h + ev.va * e_z
    # stiffness: the inverse of the flexibility d(b - a)/d(tension at B), block by block
    k_hh, k_hv, k_vv = _stiffness_2(ev)
    k_pp = 1.0 / ev.f_pp if math.isfinite(ev.f_pp) else 0.0
    stiffness = (
        k_hh * np.outer(e_h, e_h)
        + k_hv * (np.outer(e_h, e_z) + np.outer(e_z, e_h))
        + k_vv * np.outer(e_z, e_z)
        + k_pp * np.outer(e_p, e_p)
    )
    dh, dv = _tension_rate_b(ev, h_t, ea_)
    dtb_dl = dh * e_h + dv * e_z  # d(tension at B)/dl
    return CableEnds(
        force_b=-tension_b,
        force_a=tension_a,
        stiffness_b=-stiffness,
        force_b_per_length=-dtb_dl,
        force_a_per_length=dtb_dl - w * e_z,
        horizontal_tension=h_t,
        iterations=iterations,
    )


def start_of(force_b: Array) -> Start:
    """The tension (H, V_B) at B [N] of a solution, from its force on B (3,) [N] in A."""
    f = np.asarray(force_b, dtype=float)
    return math.hypot(f[0], f[1]), -float(f[2])


def _straight(d: Array, l0: float, ea: float) -> CableEnds:
    """The weightless elastic cable: ``EA / l (L - l)`` along the chord, zero when slack."""
    chord = float(np.linalg.norm(d))
    zero = np.zeros(3)
    if chord <= l0:
        return CableEnds(zero, zero, np.zeros((3, 3)), zero, zero, 0.0, 0)
    u = d / chord
    tension = ea * (chord - l0) / l0
    stiffness = ea / l0 * np.outer(u, u) + tension / chord * (np.eye(3) - np.outer(u, u))
    per_length = ea * chord / (l0 * l0) * u
    return CableEnds(
        force_b=-tension * u,
        force_a=tension * u,
        stiffness_b=-stiffness,
        force_b_per_length=per_length,
        force_a_per_length=-per_length,
        horizontal_tension=tension * math.hypot(u[0], u[1]),
        iterations=0,
    )


def end_forces(
    a: Array, b: Array, unstretched_length: float, ea: float, weight_per_length: float
) -> tuple[Array, Array]:
    """Forces of a heavy elastic cable on its ends (Irvine's elastic catenary).

    Args:
        a: (3,) end A in frame A [m].
        b: (3,) end B in frame A [m].
        unstretched_length: l, length at zero tension [m], > 0.
        ea: EA, axial stiffness [N], > 0 and finite.
        weight_per_length: w, weight per unit unstretched length [N/m], >= 0, along -z of A.

    Returns:
        ``(force of the cable on B, force of the cable on A)``, each (3,) [N] in frame A. They
        sum to ``(0, 0, -w l)``. With ``w = 0`` they are ``EA / l (L - l)`` along the chord
        (zero when the chord L <= l).

    Raises:
        CdrpmError: bad input, naming the argument, or no convergence.
    """
    sol = solve(a, b, unstretched_length, ea, weight_per_length)
    return sol.force_b, sol.force_a


def unstretched_length(
    a: Array,
    b: Array,
    tension: float,
    ea: float,
    weight_per_length: float,
    end: Literal["A", "B"] = "A",
    guess: float | None = None,
) -> float:
    """The unstretched length that gives a wanted tension magnitude at one end.

    The tension at an end falls from infinity as the cable lengthens from zero, reaches a
    least value, then grows again as the cable hangs deeper under its own weight. This returns
    the shorter (taut-side) of the two lengths, the one a winch holding a cable reaches first.

    Args:
        a: (3,) end A in frame A [m].
        b: (3,) end B in frame A [m], distinct from A.
        tension: wanted tension magnitude at the chosen end [N], > 0.
        ea: EA, axial stiffness [N], > 0 and finite.
        weight_per_length: w, weight per unit unstretched length [N/m], >= 0, along -z of A.
        end: ``"A"`` or ``"B"``, where the tension is wanted.
        guess: a length [m] near the answer (a nearby pose's or tension's) for Newton's
            method to start from; None starts from the straight elastic cable's. The answer is
            the same to round-off.

    Returns:
        The unstretched length l [m].

    Raises:
        CdrpmError: bad input naming the argument, or a tension below the least one this
            cable can have between these ends (naming ``tension``).
    """
    pa, pb = _point("a", a), _point("b", b)
    tau = _number("tension", tension, "N", positive=True)
    ea_ = _number("ea", ea, "N", positive=True)
    w = _number("weight_per_length", weight_per_length, "N/m", positive=False)
    if end not in ("A", "B"):
        raise CdrpmError(f"end: {end!r}, expected 'A' or 'B'")
    start = None if guess is None else _number("guess", guess, "m", positive=True)
    return length_at_tension(pa, pb, tau, ea_, w, end, start)[0]


def length_at_tension(
    pa: Array,
    pb: Array,
    tau: float,
    ea: float,
    w: float,
    end: str = "A",
    guess: float | None = None,
    near: Start | None = None,
) -> tuple[float, Start | None]:
    """:func:`unstretched_length` on checked inputs (``pa``, ``pb`` (3,) [m]; ``tau``, ``ea``
    [N]; ``w`` [N/m]), with the tension (H, V_B) at B [N] of the last Newton iterate (None
    when the length came from the closed form or the bracket). ``guess`` [m] and ``near``
    (a nearby solution's tension at B) start Newton's method and its catenary solves; the
    answer is the same to round-off."""
    chord = float(np.linalg.norm(pb - pa))
    if chord == 0.0:
        raise CdrpmError("b: coincides with a; the tension does not fix a length")
    straight = chord / (1.0 + tau / ea)
    if w == 0.0:
        return straight, None
    if guess is not None:
        warm = _newton_length(pa, pb, tau, ea, w, end, guess, near)
        if warm is not None:
            return warm
    newton = _newton_length(pa, pb, tau, ea, w, end, straight, near)
    if newton is not None:
        return newton
    return _bracketed_length(pa, pb, tau, ea, w, end, straight), None


def _bracketed_length(
    pa: Array, pb: Array, tau: float, ea: float, w: float, end: str, straight: float
) -> float:
    """The taut-side length by bracketing from the straight cable's length and Brent's
    method, locating the least tension first when the bracket passes it."""

    def excess(length: float) -> float:
        sol = solve(pa, pb, length, ea, w)
        return (sol.tension_a if end == "A" else sol.tension_b) - tau

    def root(lo: float, hi: float) -> float:
        return float(brentq(excess, lo, hi, xtol=1e-15 * hi, rtol=4.0 * _EPS, maxiter=200))

    f1 = excess(straight)
    if f1 == 0.0:
        return straight
    step = max(abs(f1) / ea, 1e-12)
    if f1 < 0.0:  # too slack already: shorten until the tension exceeds the wanted one
        hi = straight
        for _ in range(200):
            lo = straight / (1.0 + step)
            if excess(lo) > 0.0:
                return root(lo, hi)
            hi, step = lo, 2.0 * step
        raise CdrpmError(f"tension: {tau} N, no unstretched length found")
    # too taut: lengthen until the tension drops below the wanted one, or passes its least
    lengths, values = [straight], [f1]
    for _ in range(200):
        length = straight * (1.0 + step)
        f = excess(length)
        if f < 0.0:
            return root(lengths[-1], length)
        if f >= values[-1]:
            lo = lengths[-2] if len(lengths) > 1 else straight / (1.0 + step)
            best = minimize_scalar(
                excess, bounds=(lo, length), method="bounded", options={"xatol": 1e-12 * lo}
            )
            if best.fun < 0.0:
                return root(lo, float(best.x))
            least = float(best.fun) + tau
            raise CdrpmError(
                f"tension: {tau} N at end {end} is below the least tension this cable can have "
                f"between these anchors (about {least:.6g} N)"
            )
        lengths.append(length)
        values.append(f)
        step *= 2.0
    raise CdrpmError(f"tension: {tau} N, no unstretched length found")


def _newton_length(
    pa: Array,
    pb: Array,
    tau: float,
    ea: float,
    w: float,
    end: str,
    start: float,
    near: Start | None = None,
) -> tuple[float, Start] | None:
    """Newton's method on the tension at an end as a function of the length, from ``start``
    (the straight cable's length, or a nearby answer) [m], with the exact derivative; each
    catenary solve starts from the last one's tension at B (the first from ``near``). On the
    taut side the tension falls and is convex in the length, so the iterates approach the
    root from the short side without overshoot after at most one step; ``None`` (the caller
    brackets instead) if an iterate reaches the side where the tension grows with the
    length, or does not settle. Returns the length and the last iterate's tension at B."""
    d = pb - pa
    length = start
    at_b = near
    for _ in range(40):
        tension, rate, at_b = _end_tension(d, length, ea, w, end, at_b)
        if tension == 0.0:
            return None
        if not rate < 0.0:
            return None
        step = -(tension - tau) / rate
        if length + step <= 0.0:
            return None
        length += step
        if abs(step) <= 4.0 * _EPS * length:
            return length, at_b
    return None


def string_mode_frequency(tension: Array | float, density: float, length: Array | float) -> Array:
    """First transverse mode of a taut string, ``f_1 = sqrt(tension / density) / (2 length)``.

    Valid for a cable whose sag is small (Irvine's parameter lambda^2 well below 4 pi^2, see
    ``docs/catenary.md``); the weight's sag then shifts the symmetric in-plane mode only.

    Args:
        tension: tension [N], a number or an array, >= 0.
        density: mass per unit length rho [kg/m], >= 0.
        length: cable length between its ends [m], a number or an array, > 0.

    Returns:
        f_1 [Hz], broadcast over ``tension`` and ``length``; ``inf`` for a massless cable.

    Raises:
        CdrpmError: a negative tension or density, or a non-positive length.
    """
    tau = np.asarray(tension, dtype=float)
    ell = np.asarray(length, dtype=float)
    rho = _number("density", density, "kg/m", positive=False)
    if not np.all(np.isfinite(tau)) or np.any(tau < 0):
        raise CdrpmError("tension: must be finite and >= 0 [N]")
    if not np.all(np.isfinite(ell)) or np.any(ell <= 0):
        raise CdrpmError("length: must be finite and > 0 [m]")
    if rho == 0.0:
        return np.full(np.broadcast(tau, ell).shape, np.inf)
    frequency: Array = np.sqrt(tau / rho) / (2.0 * ell)
    return frequency
