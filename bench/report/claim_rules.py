"""The status rules of the paper's claims (:mod:`bench.report.claims_table`): each reads the
stored results and returns a :class:`Verdict`, the status and the figures it rests on.

Nothing here simulates: the rules read ``summary.json`` files, ``reference_demo.json`` and the
KNTU CDRPM preset's geometry (``cdrpm_ref.rigid.robot``). A claim whose numbers are absent from the
results is ``not testable`` here, and says which entry it lacks. Units: SI, angles in rad
(degrees where the paper gives degrees).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from bench.report.cells import fmt
from bench.report.load import Inputs, ScenarioResults
from bench.report.paper import (
    PAPER_ATS,
    PAPER_ORIENTATION_BOUND,
    PAPER_POSITION_BOUND,
    PAPER_SENSITIVITY,
)
from bench.scenario.readings import READING_FIELDS
from cdrpm_ref.rigid.robot import Robot

REPRODUCED = "reproduced"
REFUTED = "refuted"
PARTLY = "partly"
NOT_REPRODUCED = "not reproduced"  # the bench's readings miss the paper's figure, yet the
# paper's unknowns (gains, pretension) scale it, so the figure is not shown wrong
NOT_TESTABLE = "not testable"
NOT_TESTED = "not tested"  # checkable, but no stored run measures it (the reason is given)
STATUSES = (REPRODUCED, REFUTED, PARTLY, NOT_REPRODUCED, NOT_TESTABLE, NOT_TESTED)

#: Table I of the paper: frame half sizes (x, y, z) [m], platform half size [m], mass [kg],
#: moment of inertia [kg m^2], cable density [kg/m].
TABLE_I: dict[str, Any] = {
    "frame": (1.0, 2.0, 1.0),
    "platform": 0.1,
    "mass": 5.0,
    "inertia": 0.033,
    "rho": 0.007,
}
PAPER_TENSION = 340.0  # [N] "about 340N along each cable"
PAPER_RADIAL_RATIO = 1e-3  # "less than %0.1 of the tension forces"
PAPER_ACCELERATION = 0.5  # [m/s^2] "about 0.5 m/s^2 acceleration ... in all 3 axes"
ATS_FACTOR = 1.5  # a radius within this factor of the paper's counts as reproduced
RATIO_BAND = (3.0, 5.0)  # "four times more sensitive", +-25 %


@dataclass(frozen=True)
class Verdict:
    """A claim's status and the figures it rests on (text a reader of the PDF can check)."""

    status: str
    evidence: str


# ------------------------------------------------------------------ reading stored results
def _prefixed(inputs: Inputs, prefix: str) -> list[ScenarioResults]:
    return [s for s in inputs.scenarios + inputs.tolerance if s.id.startswith(prefix)]


def _demo(inputs: Inputs, *keys: str) -> Any:
    node: Any = inputs.demo
    for k in keys:
        node = node.get(k) if isinstance(node, dict) else None
    return node


def _absent(what: str) -> Verdict:
    return Verdict(NOT_TESTABLE, f"not in these results: {what}.")


def _open_loop_comparisons(inputs: Inputs) -> Iterator[tuple[str, str, dict[str, Any]]]:
    for s in _prefixed(inputs, "open_loop."):
        for name, c in s.summary.get("comparisons", {}).items():
            if isinstance(c, dict) and "max_position_error_m" in c:
                yield s.id, name, c


def _pd_entries(inputs: Inputs, key: str) -> list[tuple[str, dict[str, Any]]]:
    """``(id, summary[key])`` of the PD runs of the paper's model: rigid cables only (a run
    with elastic cables, whose summary holds ``cables``, is another model)."""
    out = []
    for s in _prefixed(inputs, "pd."):
        if "cables" in s.summary:
            continue
        entry = s.summary.get(key)
        if isinstance(entry, dict):
            out.append((s.id, entry))
    return out


def _deg(rad: float) -> str:
    return fmt(math.degrees(rad), "degree", 2)


def _readings(inputs: Inputs) -> list[dict[str, Any]]:
    """The rows of the readings study (kind ``tolerance_readings``), or none."""
    for s in inputs.scenarios:
        if s.kind == "tolerance_readings":
            rows = s.summary.get("readings")
            return [r for r in rows if isinstance(r, dict)] if isinstance(rows, list) else []
    return []


def _base(rows: list[dict[str, Any]], mode: str) -> dict[str, Any] | None:
    """A mode's first reading: the file's settings in that mode (the readings' reference)."""
    return next((r for r in rows if r.get("mode") == mode), None)


def _varies_only(row: dict[str, Any], base: dict[str, Any], *keys: str) -> bool:
    """Whether ``row`` differs from ``base`` in no field but ``keys``."""
    return all(row.get(k) == base.get(k) for k in READING_FIELDS if k not in keys)


def _found(row: dict[str, Any]) -> bool:
    """Both radii of a reading inside the searched bracket (its ratio is defined)."""
    return row.get("ratio") is not None and row.get("r_status") == row.get("s_status") == "found"


def _span(values: list[float], unit: str = "", sig: int = 2) -> str:
    """``lo to hi unit`` (one value when they agree), exponents without a plus sign."""
    lo, hi = min(values), max(values)
    text = fmt(lo, unit, sig) if lo == hi else f"{fmt(lo, '', sig)} to {fmt(hi, unit, sig)}"
    return text.replace("e+0", "e").replace("e+", "e")


def _band(row: dict[str, Any]) -> str:
    lo, hi = row.get("ratio_band_low"), row.get("ratio_band_high")
    if lo is None or hi is None:
        return fmt(row.get("ratio"), "", 3)
    return f"{fmt(row['ratio'], '', 3)} (band {fmt(lo, '', 3)}–{fmt(hi, '', 3)})"


def _side(row: dict[str, Any]) -> str | None:
    """Where a reading's ratio band lies against 1: ``"above"`` (the platform anchors are the
    more sensitive beyond sampling noise), ``"below"``, ``"within"``, or None (no band)."""
    lo, hi = row.get("ratio_band_low"), row.get("ratio_band_high")
    if lo is None or hi is None or not _found(row):
        return None
    return "above" if lo > 1.0 else "below" if hi < 1.0 else "within"


def startup_transient(inputs: Inputs) -> str | None:
    """What starting each robot at its own equilibrium changes, per mode: r_ATS and s_ATS [m]
    of the readings that differ from their mode's first only by ``start``; None without
    them."""
    rows = _readings(inputs)
    parts = []
    for mode in ("assembly", "model", "directions"):
        base = _base(rows, mode)
        if base is None or not _found(base):
            continue
        for r in rows:
            if r.get("start") == "equilibrium" and _found(r) and _varies_only(r, base, "start"):
                parts.append(
                    f"{mode}: r {fmt(base['r_ats_m'], 'm', 3)} → {fmt(r['r_ats_m'], 'm', 3)} "
                    f"({fmt(100 * (r['r_ats_m'] / base['r_ats_m'] - 1), '%', 2)}), s "
                    f"{fmt(base['s_ats_m'], 'm', 3)} → {fmt(r['s_ats_m'], 'm', 3)} "
                    f"({fmt(100 * (r['s_ats_m'] / base['s_ats_m'] - 1), '%', 2)})"
                )
    if not parts:
        return None
    return (
        "The error is the maximum over the run, and every closed loop starts at the nominal "
        "robot's rest. With displaced anchors (in the robot or in the controller's model) "
        "that is not the loop's own equilibrium: it first settles there, and that start-up "
        "transient is part of the maximum. Started at its own equilibrium (the closed loop "
        'held at the first desired pose until it rests, tolerance.start = "equilibrium"), '
        "the radii become: " + "; ".join(parts) + "."
    )


# ------------------------------------------------------------------------------- rules
def table_i(_: Inputs) -> Verdict:
    """Table I against the KNTU CDRPM preset: frame and platform half sizes [m], mass [kg],
    inertia [kg m^2], cable density [kg/m]; reads no results."""
    robot = Robot.kntu_cdrpm()
    frame = tuple(float(v) for v in np.abs(robot.frame_anchors).max(axis=0))
    half = float(np.abs(robot.platform_anchors).max())
    inertia = float(np.diag(robot.inertia).max())
    isotropic = bool(np.allclose(robot.inertia, inertia * np.eye(3)))
    same = (
        np.allclose(frame, TABLE_I["frame"])
        and math.isclose(half, TABLE_I["platform"])
        and math.isclose(robot.mass, TABLE_I["mass"])
        and math.isclose(inertia, TABLE_I["inertia"])
        and math.isclose(robot.cable_density, TABLE_I["rho"])
        and isotropic
    )
    cube = robot.mass * (2 * half) ** 2 / 6.0
    return Verdict(
        REPRODUCED if same else REFUTED,
        f"the preset: frame half sizes {', '.join(fmt(v, '', 3) for v in frame)} m, platform "
        f"half size {fmt(half, 'm')}, M = {fmt(robot.mass, 'kg')}, I = {fmt(inertia, 'kg m²')} "
        f"about each axis, ρ = {fmt(robot.cable_density, 'kg/m')}. I is that of a solid "
        f"cube: M (2C)²/6 = {fmt(cube, 'kg m²', 3)}.",
    )


def rank(inputs: Inputs) -> Verdict:
    """Rank of the Jacobian at the centre of the preset (crossed) pairing
    (``reference_demo.json``) and its redundancy, cables minus six."""
    ranks = {p: _demo(inputs, p, "jacobian_rank_at_centre") for p in ("crossed", "plain")}
    if ranks["crossed"] is None:
        return _absent("reference_demo.json: crossed.jacobian_rank_at_centre")
    cables = Robot.kntu_cdrpm().n_cables
    ok = ranks["crossed"] == 6 and cables - 6 == 2
    plain = (
        f" The plain pairing (rank {ranks['plain']}) is the bench's own construct, drawn "
        "below for comparison; the paper names no pairing."
        if ranks["plain"] is not None
        else ""
    )
    return Verdict(
        REPRODUCED if ok else REFUTED,
        f"the preset (crossed pairing): rank of J at the centre {ranks['crossed']} with "
        f"{cables} cables, so six degrees of freedom and {cables - 6} degrees of redundancy."
        + plain,
    )


def pairing(inputs: Inputs) -> Verdict:
    """The paper names no pairing: reports each pairing's rank and smallest eigenvalue of
    M⁻¹K [1/s²] from ``reference_demo.json``; always not testable."""
    parts = []
    for p in ("crossed", "plain"):
        lam = _demo(inputs, p, "smallest_eigenvalue_per_s2")
        rank = _demo(inputs, p, "jacobian_rank_at_centre")
        if lam is None or rank is None:
            return _absent(f"reference_demo.json: {p}")
        state = "stable" if lam > 0 else "unstable"
        parts.append(
            f"{p}: rank {rank}, smallest eigenvalue of M⁻¹K {fmt(lam, 's⁻²', 4)} ({state})"
        )
    return Verdict(
        NOT_TESTABLE,
        "the paper names no pairing of frame and platform vertices; the bench's two "
        "(figure below): " + "; ".join(parts) + ". No sign pairing is both full rank and stable.",
    )


def _engines_agree(inputs: Inputs, what: str) -> Verdict:
    rows = list(_open_loop_comparisons(inputs))
    if not rows:
        return _absent("open_loop.*/summary.json comparisons")
    worst_p = max(c["max_position_error_m"] for _, _, c in rows)
    worst_a = max(c.get("max_orientation_error_rad", 0.0) for _, _, c in rows)
    passed = all(c.get("passed") for _, _, c in rows)
    return Verdict(
        REPRODUCED if passed else REFUTED,
        f"{what} MuJoCo and Pinocchio, with their own cable geometry and rigid-body dynamics, "
        f"agree with the reference (ρ = 0) on {len(rows)} open-loop comparisons to "
        f"{fmt(worst_p, 'm')} and {fmt(worst_a, 'rad')}"
        + ("" if passed else ", but a comparison fails")
        + ".",
    )


def eq2(inputs: Inputs) -> Verdict:
    """Eq. (2), cable lengths [m]: the open-loop engine comparisons' worst position [m] and
    orientation [rad] errors."""
    return _engines_agree(inputs, "L_i = |g + E_i − a_i|.")


def eq6(inputs: Inputs) -> Verdict:
    """Eq. (6), the Jacobian and wrench: the open-loop engine comparisons' worst errors
    [m, rad]."""
    return _engines_agree(inputs, "rows of J = (Ŝ_iᵀ, (E_i × Ŝ_i)ᵀ), the wrench −Jᵀτ.")


def eq11(inputs: Inputs) -> Verdict:
    """Eq. (11), the translational balance: the open-loop engine comparisons' worst errors
    [m, rad]."""
    return _engines_agree(inputs, "M a_G = F_D + M g + Σ F_Bi, as printed.")


def eq7(_: Inputs) -> Verdict:
    """Eq. (7)'s cable inertia ρL/3 has the units of a mass; refuted by dimensional analysis."""
    return Verdict(
        REFUTED,
        "printed I = ρL/3 is a mass, not a mass times a length squared. Corrected: I = ρL³/3 "
        "about A_i, the cable's effective mass across itself at B_i ρL/3. With the printed "
        "value the cable's angular-momentum balance fails.",
    )


def eq10(_: Inputs) -> Verdict:
    """Eq. (10)'s cable force mixes a scalar with vectors and N m with N; refuted by
    dimensional analysis."""
    return Verdict(
        REFUTED,
        "printed: a scalar ρ/2 (L̇² + L̈L) subtracted from a vector; ω × (ω × Ŝ) [1/s²] added to "
        "L̇ ω × Ŝ and ω̇ × S [m/s²]; ρL²/2 times an acceleration is N m, not N. Corrected: "
        "F_Bi = −τ_i u_i − ρL_i P_i s̈_i − h_i, P_i = κ uuᵀ + (I − uuᵀ)/3, every term a force, "
        "checked against finite differences of the cable's momenta.",
    )


def eq12(inputs: Inputs) -> Verdict:
    """Eq. (12)'s moment sign: the six-DOF open-loop comparisons' worst orientation error [rad]
    with the corrected sign."""
    rows = [r for r in _open_loop_comparisons(inputs) if r[0] == "open_loop.six_dof"]
    if not rows:
        return _absent("open_loop.six_dof/summary.json comparisons")
    worst = max(c.get("max_orientation_error_rad", 0.0) for _, _, c in rows)
    passed = all(c.get("passed") for _, _, c in rows)
    return Verdict(
        REFUTED if passed else PARTLY,
        "printed −Σ E_i × F_Bi has the opposite sign to eq. (11)'s +Σ F_Bi. Corrected: I α + "
        f"ω × Iω = τ_D + Σ E_i × F_Bi. With it MuJoCo and Pinocchio agree with the reference on "
        f"the six-DOF open loop to {fmt(worst, 'rad')}; with the printed sign the energy under "
        "constant tensions is not conserved.",
    )


def gyroscopic(_: Inputs) -> Verdict:
    """Eq. (12) lacks ω × Iω: partly if the preset's inertia is isotropic (the term then
    vanishes), refuted otherwise."""
    robot = Robot.kntu_cdrpm()
    isotropic = bool(np.allclose(robot.inertia, robot.inertia[0, 0] * np.eye(3)))
    return Verdict(
        PARTLY if isotropic else REFUTED,
        "eq. (12) has no ω × I ω. It vanishes for Table I's isotropic inertia "
        f"({'isotropic' if isotropic else 'not isotropic'} in the preset), so the paper's "
        "results are unaffected; for a general platform the angular momentum of a free spin "
        "is not conserved without it.",
    )


def runge_kutta(inputs: Inputs) -> Verdict:
    """RK4 at 1 kHz against DOP853 over 5 s: position [m] and orientation [rad] errors from
    ``reference_demo.json``."""
    p = _demo(inputs, "integrators", "RK4_position_error_m")
    a = _demo(inputs, "integrators", "RK4_orientation_error_rad")
    if p is None or a is None:
        return _absent("reference_demo.json: integrators.RK4_*")
    ok = p < 1e-6 and a < 1e-5
    return Verdict(
        REFUTED if ok else PARTLY,
        f"the implicit dependence on the accelerations is linear, so a 6×6 solve makes the "
        f"equations explicit: RK4 at 1 kHz agrees with DOP853 to {fmt(p, 'm')} and "
        f"{fmt(a, 'rad')} over 5 s. It does hold for a fixed step beyond dt √λ_max = 2√2 "
        "(RK4's imaginary-axis limit), e.g. with stiff cables.",
    )


def implicit(inputs: Inputs) -> Verdict:
    """The implicit form under IDA against the explicit form under DOP853 over 5 s: position
    [m] and orientation [rad] errors from ``reference_demo.json``."""
    p = _demo(inputs, "integrators", "IDA_position_error_m")
    a = _demo(inputs, "integrators", "IDA_orientation_error_rad")
    if p is None or a is None:
        return _absent("reference_demo.json: integrators.IDA_*")
    return Verdict(
        REPRODUCED if p < 1e-8 else PARTLY,
        f"the implicit form (13) integrated by SUNDIALS IDA, an integrator for implicit "
        f"equations, agrees with the explicit form under DOP853 to {fmt(p, 'm')} and "
        f"{fmt(a, 'rad')} over 5 s.",
    )


def static(inputs: Inputs) -> Verdict:
    """Static balance, 100 N per cable without gravity: the platform's peak acceleration
    [m/s²] in ``open_loop.static_balance``."""
    found = _prefixed(inputs, "open_loop.static_balance")
    if not found:
        return _absent("open_loop.static_balance/summary.json")
    s = found[0].summary
    acc = s.get("cable_inertia", {}).get("peak_acceleration_m_s2")
    lam = _demo(inputs, "crossed", "smallest_eigenvalue_per_s2")
    if not isinstance(acc, list):
        return _absent("open_loop.static_balance cable_inertia.peak_acceleration_m_s2")
    peak = max(abs(float(v)) for v in acc)
    still = peak < 1e-9 and bool(s.get("passed"))
    extra = (
        "; but the crossed equilibrium is unstable (smallest eigenvalue of M⁻¹K "
        f"{fmt(lam, 's⁻²', 3)} at z0 under gravity: roundoff grows e-fold every "
        f"{fmt(1 / math.sqrt(-lam), 's', 2)}), so the engines are compared over its first second"
        if lam is not None and lam < 0
        else ""
    )
    return Verdict(
        REPRODUCED if still else REFUTED,
        f"100 N per cable, no gravity, the crossed preset at the centre: the platform's peak "
        f"acceleration over the run is {fmt(peak, 'm/s²')}{extra}.",
    )


def fig4(inputs: Inputs) -> Verdict:
    """Fig. 4's vertical oscillation: measured and predicted periods [s] of each pairing from
    ``reference_demo.json``, and the crossed run's peak x acceleration [m/s²]."""
    rows = []
    stable = []
    for p in ("crossed", "plain"):
        exact = _demo(inputs, p, "period_exact_s")
        measured = _demo(inputs, p, "period_measured_s")
        if exact is None or measured is None:
            return _absent(f"reference_demo.json: {p}.period_*")
        stable.append(bool(_demo(inputs, p, "stable_under_constant_tensions")))
        rows.append(
            f"{p}: period {fmt(measured, 's', 6)} measured, {fmt(exact, 's', 6)} predicted "
            f"({'stable' if stable[-1] else 'unstable'})"
        )
    crossed = _prefixed(inputs, "open_loop.free_vibration_crossed")
    sway = ""
    if crossed:
        acc = crossed[0].summary.get("cable_inertia", {}).get("peak_acceleration_m_s2")
        if isinstance(acc, list) and len(acc) == 3:
            sway = f"; the crossed run's peak x acceleration reaches {fmt(acc[0], 'm/s²')}"
    status = REPRODUCED if all(stable) else PARTLY
    return Verdict(
        status,
        "undamped vertical oscillation with 100 N per cable under gravity: "
        + "; ".join(rows)
        + sway
        + ". The full-rank (crossed) pairing tips over once roundoff has grown; the stable "
        "(plain) one is singular at the centre.",
    )


def eq18(inputs: Inputs) -> Verdict:
    """Eq. (18)'s linear spring: its period [s] against the exact nonlinear one for each
    pairing; reproduced within 1e-3 relative."""
    parts = []
    worst = 0.0
    for p in ("crossed", "plain"):
        exact = _demo(inputs, p, "period_exact_s")
        linear = _demo(inputs, p, "period_linear_s")
        if exact is None or linear is None:
            return _absent(f"reference_demo.json: {p}.period_linear_s")
        rel = abs(linear / exact - 1.0)
        worst = max(worst, rel)
        parts.append(f"{p} {fmt(linear, 's', 6)} against {fmt(exact, 's', 6)}")
    return Verdict(
        REPRODUCED if worst < 1e-3 else PARTLY,
        "period of the linear spring M z̈ = k0 − k1 z (k1 the vertical stiffness at z0) "
        f"against the exact nonlinear oscillation: {'; '.join(parts)}, within "
        f"{fmt(worst, '', 2)} relative.",
    )


def radial(inputs: Inputs) -> Verdict:
    """Radial inertial force over tension in the PD runs, against the paper's 0.1 %, and the
    largest over the runs of a run's smallest per-axis peak acceleration [m/s²]."""
    rows = _pd_entries(inputs, "cable_inertia")
    if not rows:
        return _absent("pd.*/summary.json cable_inertia")
    ratio = max(float(e.get("max_radial_to_tension_ratio", 0.0)) for _, e in rows)
    accel = [
        min(abs(float(v)) for v in e["peak_acceleration_m_s2"])
        for _, e in rows
        if isinstance(e.get("peak_acceleration_m_s2"), list)
    ]
    moved = max(accel, default=0.0)
    status = REPRODUCED if ratio < PAPER_RADIAL_RATIO else REFUTED
    if moved < 0.9 * PAPER_ACCELERATION and status == REPRODUCED:
        status = PARTLY
    return Verdict(
        status,
        f"largest radial inertial force over tension over the PD runs {fmt(ratio * 100, '%', 2)} "
        f"(bound 0.1 %), with a peak acceleration of at least {fmt(moved, 'm/s²', 2)} on every "
        "axis in the six-DOF run.",
    )


def tension(inputs: Inputs) -> Verdict:
    """Peak cable tension [N] over the PD runs against the paper's 340 N."""
    rows = _pd_entries(inputs, "cable_inertia")
    if not rows:
        return _absent("pd.*/summary.json cable_inertia.peak_tension_N")
    peak = max(float(e.get("peak_tension_N", 0.0)) for _, e in rows)
    near = abs(peak / PAPER_TENSION - 1.0) <= 0.2
    return Verdict(
        REPRODUCED if near else NOT_TESTABLE,
        f"peak tension over the PD runs {fmt(peak, 'N', 3)} with this bench's 100 N "
        "pretension; the paper gives neither its pretension nor its trajectory, which set "
        "the level, so 340 N cannot be checked.",
    )


def tracking(inputs: Inputs) -> Verdict:
    """Worst PD tracking errors over every run and engine, position [m] and orientation [rad],
    against the paper's 1e-4 m and 0.05 degree."""
    rows = _pd_entries(inputs, "tracking")
    values = [m for _, e in rows for m in e.values() if isinstance(m, dict)]
    if not values:
        return _absent("pd.*/summary.json tracking")
    p = max(float(m.get("max_tracking_position_error_m", 0.0)) for m in values)
    a = max(float(m.get("max_tracking_orientation_error_rad", 0.0)) for m in values)
    inside = p < PAPER_POSITION_BOUND and a < PAPER_ORIENTATION_BOUND
    elastic = []
    for s in _prefixed(inputs, "pd."):
        if "cables" not in s.summary:
            continue
        worst = max(
            (
                float(m.get("max_tracking_position_error_m", 0.0))
                for m in s.summary.get("tracking", {}).values()
                if isinstance(m, dict)
            ),
            default=0.0,
        )
        if worst > PAPER_POSITION_BOUND:
            elastic.append(f"{s.id} {fmt(worst, 'm')}")
    margin = min(PAPER_POSITION_BOUND / p, PAPER_ORIENTATION_BOUND / a) if p and a else None
    return Verdict(
        REPRODUCED if inside else REFUTED,
        f"worst over {len(rows)} PD runs of rigid cables and every engine: {fmt(p, 'm')} and "
        f"{fmt(a, 'rad')} ({_deg(a)}), against 1e-4 m and 0.05 degree: "
        + (f"about {margin:.0f} times inside the tighter bound. " if margin else "")
        + "The paper gives neither gains nor feedforward; this shows only that the bound is "
        "reachable with this bench's gains and inverse-dynamics "
        "feedforward, not what the paper's controller did."
        + (
            " With elastic cables the same law exceeds 0.1 mm: " + "; ".join(elastic) + "."
            if elastic
            else ""
        ),
    )


def _studies(inputs: Inputs) -> list[ScenarioResults]:
    return [s for s in inputs.tolerance if isinstance(s.summary.get("ats"), dict)]


def _radius(s: ScenarioResults, which: str) -> float | None:
    entry = s.summary["ats"].get(which)
    if not isinstance(entry, dict) or entry.get("status", "found") != "found":
        return None
    r = entry.get("radius_m")
    return float(r) if r is not None else None


_ORDER = (REPRODUCED, PARTLY, REFUTED, NOT_REPRODUCED, NOT_TESTABLE)


def ats(inputs: Inputs) -> Verdict:
    """The ATS radii [m] of the fixed (r) and moving (s) anchors against the paper's, each
    within a factor :data:`ATS_FACTOR`; the readings show which radii the unknowns scale."""
    studies = _studies(inputs)
    if not studies:
        return _absent("tolerance.*/summary.json ats")
    best = NOT_TESTABLE
    parts = []
    for s in studies:
        r, q = _radius(s, "fixed"), _radius(s, "moving")
        near = [
            x is not None and 1 / ATS_FACTOR <= x / PAPER_ATS[k] <= ATS_FACTOR
            for x, k in ((r, "fixed"), (q, "moving"))
        ]
        parts.append(f"{s.id}: r {fmt(r, 'm', 3)}, s {fmt(q, 'm', 3)}")
        here = REPRODUCED if all(near) else PARTLY if any(near) else NOT_REPRODUCED
        best = min((best, here), key=_ORDER.index)
    text = "; ".join(parts) + ", against r_ATS = 0.012 m and s_ATS = 0.003 m."
    rows = [r for r in _readings(inputs) if _found(r)]
    robust = [r for r in rows if r["mode"] in ("assembly", "model") and r["pairing"] == "file"]
    base = _base(rows, "directions")
    if robust:
        text += (
            f" Across the {len(robust)} assembly and model readings of the preset pairing, r "
            f"is {_span([r['r_ats_m'] for r in robust], 'm')} and s "
            f"{_span([r['s_ats_m'] for r in robust], 'm')}: those radii stand whatever the "
            "unknowns."
        )
    if base is not None:
        scaled = [r for r in rows if _varies_only(r, base, "kp_n_m", "pretension_n")]
        if len(scaled) > 1:
            text += (
                " In the directions reading they scale with the paper's unknown gain and "
                f"pretension (kp {_span([r['kp_n_m'] for r in scaled], 'N/m')}, pretension "
                f"{_span([r['pretension_n'] for r in scaled], 'N')}): r "
                f"{_span([r['r_ats_m'] for r in scaled], 'm')}, s "
                f"{_span([r['s_ats_m'] for r in scaled], 'm')}, so the paper's radii are not "
                "reproduced rather than refuted."
            )
    return Verdict(best, text)


def ratio(inputs: Inputs) -> Verdict:
    """The sensitivity ratio r_ATS / s_ATS of each study and each reading against the
    paper's, reproduced within :data:`RATIO_BAND`."""
    studies = [s for s in _studies(inputs) if s.summary.get("sensitivity_ratio") is not None]
    if not studies:
        return _absent("tolerance.*/summary.json sensitivity_ratio")
    ratios = {s.id: float(s.summary["sensitivity_ratio"]) for s in studies}
    rows = [r for r in _readings(inputs) if _found(r)]
    every = list(ratios.values()) + [float(r["ratio"]) for r in rows]
    inside = [v for v in every if RATIO_BAND[0] <= v <= RATIO_BAND[1]]
    text = (
        "r_ATS / s_ATS: "
        + "; ".join(f"{k} {fmt(v, '', 3)}" for k, v in ratios.items())
        + f", against {fmt(PAPER_SENSITIVITY, '', 2)} (reproduced within 3 to 5)."
    )
    if rows:
        below = [v for v in every if v < PAPER_SENSITIVITY]
        above = [v for v in every if v > PAPER_SENSITIVITY]
        text += (
            f" Of the {len(rows)} readings with both radii found (the readings study), none "
            f"has a ratio between {fmt(max(below, default=None), '', 3)} and "
            f"{fmt(min(above, default=None), '', 3)}."
            if not inside
            else f" {len(inside)} readings or studies lie within 3 to 5."
        )
        kept = []
        for mode in ("assembly", "directions"):
            base = _base(rows, mode)
            if base is None:
                continue
            same = [r for r in rows if _varies_only(r, base, "kp_n_m", "pretension_n")]
            if len(same) > 1:
                kept.append(
                    f"{mode} {_span([r['ratio'] for r in same], '', 3)} over kp "
                    f"{_span([r['kp_n_m'] for r in same], 'N/m')} and pretension "
                    f"{_span([r['pretension_n'] for r in same], 'N')}"
                )
        if kept:
            text += (
                " The gain and the pretension, which the paper does not give, keep the ratio: "
                + "; ".join(kept)
                + "."
            )
    return Verdict(REPRODUCED if inside else REFUTED, text)


def _groups(rows: list[dict[str, Any]]) -> str:
    """Per mode and displacement model, how many readings' ratio bands lie above, around and
    below 1."""
    out = []
    keys = sorted({(r["mode"], r["displacement"]) for r in rows if _side(r)})
    for mode, disp in keys:
        sides = [_side(r) for r in rows if (r["mode"], r["displacement"]) == (mode, disp)]
        counts = ", ".join(f"{sides.count(k)} {k}" for k in ("above", "within", "below"))
        out.append(f"{mode} with {disp} draws: {counts}")
    return "; ".join(out)


def platform_more(inputs: Inputs) -> Verdict:
    """The platform anchors are the more sensitive: s_ATS < r_ATS beyond sampling noise, the
    ratio's 5-95 % bootstrap band above 1, in every reading of the readings study."""
    studies = [s for s in _studies(inputs) if s.summary.get("sensitivity_ratio") is not None]
    rows = [r for r in _readings(inputs) if _side(r)]
    if not rows:
        return _absent("tolerance_readings/summary.json readings.*.ratio_band_*")
    sides = [_side(r) for r in rows]
    above = sides.count("above")
    status = REPRODUCED if above == len(rows) else PARTLY if above else REFUTED
    text = (
        f"the ratio r_ATS / s_ATS above 1 beyond its 5–95 % bootstrap band (readings study) "
        f"in {above} of {len(rows)} readings with both radii found: {_groups(rows)}."
    )
    if studies:
        text += " The tolerance studies: " + "; ".join(
            f"{s.id} {fmt(s.summary['sensitivity_ratio'], '', 3)} "
            f"({s.summary.get('samples')} draws)"
            for s in studies
        )
        many = [
            r
            for r in rows
            if r["mode"] == "assembly"
            and r["samples"] == max(int(s.summary.get("samples") or 0) for s in studies)
        ]
        if many:
            lo, hi = many[0]["ratio_band_low"], many[0]["ratio_band_high"]
            inside = [
                s.id
                for s in studies
                if s.summary.get("mode") in ("assembly", "model")
                and lo <= float(s.summary["sensitivity_ratio"]) <= hi
            ]
            text += (
                f"; the assembly reading with as many draws has {_band(many[0])}"
                + (", which holds 1" if lo <= 1.0 <= hi else "")
                + (f" and the ratios of {', '.join(inside)}" if inside else "")
                + "."
            )
        else:
            text += "."
    text += (
        " In assembly and model the PD servoes the cable lengths and L_i = |g + E_i − a_i| "
        "weighs both anchors alike, so to first order r = s."
    )
    common = [r for r in rows if r["displacement"] == "common"]
    if common and all(r["ratio"] < 1.0 for r in common):
        text += (
            f" Under one common displacement per set the ratio is below 1 in all "
            f"{len(common)} readings ({_span([r['ratio'] for r in common], '', 3)}): there the "
            "platform is, if anything, the less sensitive."
        )
    groups = sorted({(r["mode"], r["displacement"]) for r in rows})
    holding = [
        g
        for g in groups
        if all(_side(r) == "above" for r in rows if (r["mode"], r["displacement"]) == g)
    ]
    if holding:
        rest = [r for r in rows if (r["mode"], r["displacement"]) not in holding]
        text += (
            " The claim holds in every reading of: "
            + ", ".join(f"{m} with {d} draws" for m, d in holding)
            + (
                f"; in the others the band holds 1 in {sum(_side(r) == 'within' for r in rest)} "
                f"of {len(rest)} (all readings share one seed's draws, so they are not "
                "independent trials)"
                if rest
                else ""
            )
            + "."
        )
    return Verdict(status, text)


def component(inputs: Inputs) -> Verdict:
    """At the found radii, the orientation error binds first and the rotation about z is the
    largest rotation component, in the tolerance studies and across the readings."""
    found = []
    for s in _studies(inputs):
        for which, m in (s.summary.get("most_sensitive") or {}).items():
            if isinstance(m, dict):
                found.append((s.id, which, m.get("binding"), m.get("rotation_component")))
    if not found:
        return _absent("tolerance.*/summary.json most_sensitive")
    orient = [b == "orientation" for _, _, b, _ in found]
    about_z = [c == "rz" for _, _, _, c in found]
    text = (
        f"in the tolerance studies the orientation error binds first in {sum(orient)} of "
        f"{len(found)} anchor sets, and the rotation about z is the largest rotation component "
        f"in {sum(about_z)} of {len(found)}."
    )
    rows = [r for r in _readings(inputs) if r.get("binding_fixed") and r.get("binding_moving")]
    everywhere = all(orient) and all(about_z)
    if rows:
        pos = {k: sum(r[f"binding_{k}"] == "position" for r in rows) for k in ("fixed", "moving")}
        turned = [
            r[f"direction_{k}"] == "rz"
            for r in rows
            for k in ("fixed", "moving")
            if r[f"binding_{k}"] == "orientation"
        ]
        text += (
            f" Across the {len(rows)} readings position binds first for the frame anchors in "
            f"{pos['fixed']} and for the platform anchors in {pos['moving']}; where orientation "
            f"binds, the rotation about z leads in {sum(turned)} of {len(turned)} anchor sets."
        )
        everywhere = everywhere and not pos["fixed"] and not pos["moving"] and all(turned)
        orient.append(len(turned) > 0)
    status = REPRODUCED if everywhere else PARTLY if any(orient) else REFUTED
    return Verdict(status, text)


def grows(inputs: Inputs) -> Verdict:
    """The induced position error's percentile [m] rises with the anchor error radius [m] in
    every stored curve."""
    checked = 0
    falling = []
    for s in _studies(inputs):
        for which, curve in (s.summary.get("curves") or {}).items():
            induced = (curve or {}).get("induced", {}).get("position_m", {}).get("p")
            radii = (curve or {}).get("radius_m")
            if not isinstance(induced, list) or not isinstance(radii, list):
                continue
            order = np.argsort(radii)
            values = np.asarray(induced, dtype=float)[order]
            checked += 1
            if np.any(np.diff(values) < -1e-9 * np.abs(values[1:])):
                falling.append(f"{s.id} {which}")
    if not checked:
        return _absent("tolerance.*/summary.json curves")
    return Verdict(
        REPRODUCED if not falling else PARTLY,
        f"the induced error's percentile rises with the radius in {checked - len(falling)} of "
        f"{checked} curves" + (f" (not in {', '.join(falling)})" if falling else "") + ".",
    )


def cable_weight(inputs: Inputs) -> Verdict:
    """Each cable's weight [N] at its platform anchor (catenary model, at the centre) against
    the two readings of the paper's "dynamic induced forces": the cables' largest inertial
    force [N] in the PD runs, and the cable tension [N]."""
    cw = _demo(inputs, "cable_weight")
    if not isinstance(cw, dict) or "downward_load_per_cable_N" not in cw:
        return _absent("reference_demo.json: cable_weight")
    per = max(float(v) for v in cw["downward_load_per_cable_N"])
    rows = _pd_entries(inputs, "cable_inertia")
    inertial = max(
        (
            max(float(e.get("max_radial_inertial_N", 0.0)), float(e.get("max_axial_inertial_N", 0)))
            for _, e in rows
        ),
        default=None,
    )
    total = float(cw.get("total_downward_load_N", math.nan))
    platform = float(cw.get("platform_weight_N", math.nan))
    tension = float(cw.get("tension_N", math.nan))
    text = (
        f"measured by the catenary model (cdrpm_ref.sag.statics) at the centre, "
        f"{fmt(tension, 'N', 3)} per drive: each cable's weight adds {fmt(per, 'N', 2)} "
        f"downward at its platform anchor, {fmt(total, 'N', 3)} for the eight, "
        f"{fmt(100 * total / platform, '%', 2)} of the platform's weight "
        f"{fmt(platform, 'N', 3)}"
    )
    against_tension = per < PAPER_RADIAL_RATIO * tension
    text += (
        f". Read as the forces the cables carry, the weight is "
        f"{fmt(100 * per / tension, '%', 2)} of the tension: "
        + ("negligible, as the paper says" if against_tension else "not negligible")
    )
    if inertial is None:
        return Verdict(
            REPRODUCED if against_tension else REFUTED,
            text + "; no PD run to compare the cables' inertial forces with.",
        )
    against_inertia = per < inertial
    text += (
        f". Read as the cables' own inertial forces, the largest in the PD runs is "
        f"{fmt(inertial, 'N', 2)}, {fmt(per / inertial, '', 2)} times "
        + (
            "smaller than the weight: the weight is not negligible beside them"
            if not against_inertia
            else "larger than the weight, as the paper says"
        )  # fmt: skip
        + "."
    )
    both = (against_tension, against_inertia)
    return Verdict(REPRODUCED if all(both) else PARTLY if any(both) else REFUTED, text)


# ----------------------------------------------------------------- claims on the readings
def factor_rationale(inputs: Inputs) -> Verdict:
    """The paper's reason for the factor 4 (E_i enters J through E_i x S_i, a_i only through
    S_i): per mode, whether the first reading's ratio band lies above 1."""
    rows = _readings(inputs)
    bases = [(m, _base(rows, m)) for m in ("assembly", "model", "directions")]
    seen = [(m, b) for m, b in bases if b is not None and _side(b)]
    if not seen:
        return _absent("tolerance_readings/summary.json readings.*.ratio_band_*")
    holds = [m for m, b in seen if _side(b) == "above"]
    status = REPRODUCED if len(holds) == len(seen) else PARTLY if holds else REFUTED
    return Verdict(
        status,
        "r_ATS / s_ATS with a draw per anchor: "
        + "; ".join(f"{m} {_band(b)}" for m, b in seen)
        + ". The moment arm E_i × Ŝ_i makes the platform anchors weigh more only where the "
        "error acts through the force directions alone"
        + (f" ({', '.join(holds)})" if holds else "")
        + ". Where the PD servoes the displaced lengths (assembly, model), the error of the "
        "length L_i = |g + E_i − a_i| dominates, and there a_i and E_i enter alike.",
    )


def eq19(inputs: Inputs) -> Verdict:
    """Eq. (19) as printed, one r for every frame anchor and one s for every platform anchor:
    the common-displacement readings' ratios against the paper's, within :data:`RATIO_BAND`."""
    rows = [r for r in _readings(inputs) if _found(r)]
    common = [r for r in rows if r.get("displacement") == "common"]
    if not common:
        return _absent("tolerance_readings/summary.json readings with displacement = common")
    inside = [r for r in common if RATIO_BAND[0] <= r["ratio"] <= RATIO_BAND[1]]
    pairs = []
    for r in common:
        twin = next((x for x in rows if x is not r and _varies_only(x, r, "displacement")), None)
        pairs.append(
            f"{r['reading']} {_band(r)}"
            + (f" against {_band(twin)} with a draw per anchor" if twin else "")
        )
    return Verdict(
        REPRODUCED if inside else NOT_REPRODUCED,
        "printed a'_i = a_i + r, E'_i = E_i + s with no index i on r and s. With one common "
        "vector per set: "
        + "; ".join(pairs)
        + ". A common r translates the whole frame, and the length-servoing loop follows it "
        "(assembly: the induced error is |r| itself); only a draw per anchor (r_i, s_i) lets "
        "the ratio exceed 1.",
    )


def tool_offset(inputs: Inputs) -> Verdict:
    """A tool offset degrades positioning, most in z: not simulated; the stored rotation
    components [rad] at the ATS say which axes an offset would move."""
    parts = []
    for s in _studies(inputs):
        for which, curve in (s.summary.get("curves") or {}).items():
            comps = (curve or {}).get("induced", {}).get("components_p")
            radii = (curve or {}).get("radius_m")
            aim = _radius(s, which)
            if not isinstance(comps, dict) or not radii or aim is None:
                continue
            k = int(np.argmin([abs(math.log(r / aim)) if r > 0 else math.inf for r in radii]))
            parts.append(
                f"{s.id} {which}: "
                + ", ".join(f"{c} {fmt(comps[c][k], 'rad')}" for c in ("rx", "ry", "rz"))
            )
    reason = (
        "no stored run carries a tool offset. A tool at offset d from G moves by δθ × d more, "
        "and the z component of δθ × d is δθ_x d_y − δθ_y d_x: a rotation about z moves a tool "
        "in x and y only, so the z-axis orientation the paper names most critical does not "
        "by itself degrade z"
    )
    if parts:
        reason += "; the rotation components at the ATS (95th percentile): " + "; ".join(parts)
    return Verdict(NOT_TESTED, reason + ".")


def vibration(_: Inputs) -> Verdict:
    """The PD reduces the vibration the cables induce: no stored pair of runs measures it."""
    return Verdict(
        NOT_TESTED,
        "no stored run excites the same cables with and without the PD, so no reduction is "
        "measured.",
    )


def overconstraint(inputs: Inputs) -> Verdict:
    """Over-constraint raises the stiffness: no stored fully constrained counterpart."""
    lam = _demo(inputs, "crossed", "smallest_eigenvalue_per_s2")
    stored = (
        f"; the demo stores the eight-cable preset's smallest eigenvalue of M⁻¹K only "
        f"({fmt(lam, 's⁻²', 3)})"
        if lam is not None
        else ""
    )
    return Verdict(
        NOT_TESTED,
        "no stored stiffness of a fully constrained (six-cable) version of the robot to "
        "compare with" + stored + ".",
    )


def target_below_tracking(inputs: Inputs) -> Verdict:
    """The ATS targets [m, rad] against the paper's own tracking bounds and the bench's
    worst tracking errors [m, rad] of the PD runs of rigid cables."""
    studies = _studies(inputs)
    if not studies:
        return _absent("tolerance.*/summary.json target_*")
    target_p = float(studies[0].summary.get("target_position_error_m", math.nan))
    target_a = float(studies[0].summary.get("target_orientation_error_rad", math.nan))
    values = [m for _, e in _pd_entries(inputs, "tracking") for m in e.values()]
    values = [m for m in values if isinstance(m, dict)]
    p = max((float(m.get("max_tracking_position_error_m", 0.0)) for m in values), default=None)
    text = (
        f"targets {fmt(target_p, 'm')} and {fmt(target_a, 'rad')} against the paper's "
        f"tracking bounds 1e-4 m and {fmt(PAPER_ORIENTATION_BOUND, 'rad')}: "
        f"{fmt(PAPER_POSITION_BOUND / target_p, '', 2)} and "
        f"{fmt(PAPER_ORIENTATION_BOUND / target_a, '', 2)} times tighter. The paper measures "
        "'the difference of the closed–loop simulation output and the corresponding desired "
        "position', a tracking error, so with tracking only as good as its own bound the "
        "target fails before any tolerance. The bench bounds the induced error (against the "
        "nominal closed loop) by default"
    )
    if p is None:
        return Verdict(NOT_TESTABLE, text + "; no PD run gives this bench's tracking.")
    met = p < target_p
    return Verdict(
        PARTLY if met else REFUTED,
        text
        + f"; its own tracking, {fmt(p, 'm')}, is "
        + ("below the target, so the target is reachable here" if met else "above the target")
        + ".",
    )
