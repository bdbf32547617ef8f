"""Every checkable claim of the paper, as data: its words, where it stands, the rule that gives
its status and the stored numbers that rule reads.

A :class:`Claim` is a row of :data:`CLAIMS`: the paper's words and section, the status rule in
words, the evidence key (the stored file and entry it reads, or the test that decides it, by
its pytest id) and ``decide``, the rule itself, a function of the stored results in
:mod:`bench.report.claim_rules` returning the status and the figures that justify it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import bench.report.claim_rules as rules
from bench.report.claim_rules import (
    NOT_REPRODUCED,
    NOT_TESTABLE,
    NOT_TESTED,
    PARTLY,
    REFUTED,
    REPRODUCED,
    STATUSES,
    Verdict,
)
from bench.report.load import Inputs

__all__ = [
    "CLAIMS",
    "NOT_REPRODUCED",
    "NOT_TESTABLE",
    "NOT_TESTED",
    "PARTLY",
    "REFUTED",
    "REPRODUCED",
    "STATUSES",
    "Claim",
    "Verdict",
]


@dataclass(frozen=True)
class Claim:
    """One claim of the paper.

    Attributes:
        key: short name.
        where: the paper's section, equation or figure.
        paper: the paper's words (quoted where in quotation marks).
        rule: the status rule, in words.
        evidence: where the rule reads its numbers (file and entry), or the deciding test.
        decide: the rule: stored results -> :class:`Verdict`.
    """

    key: str
    where: str
    paper: str
    rule: str
    evidence: str
    decide: Callable[[Inputs], Verdict]


T = "tests/"
R = "tolerance_readings/summary.json readings"
CLAIMS: tuple[Claim, ...] = (
    Claim(
        "table_i",
        "Table I",
        "Frame half sizes 1, 2, 1 m; platform half dimension 0.1 m; M = 5 kg; "
        "I = 0.033 kg m²; ρ = 0.007 kg/m.",
        "reproduced when the preset holds every value (I about each axis)",
        "cdrpm_ref.rigid.robot preset; " + T + "test_kinematics.py::test_preset_pairings_as_stated",
        rules.table_i,
    ),
    Claim(
        "dof",
        "II.A",
        "'a spatial six degrees of freedom manipulator with two degrees of redundancy', "
        "eight cables to the cube's vertices.",
        "reproduced when the preset's pairing has rank 6 at the centre with 8 cables (two "
        "redundant)",
        "reference_demo.json: crossed.jacobian_rank_at_centre; cdrpm_ref.rigid.robot preset",
        rules.rank,
    ),
    Claim(
        "pairing",
        "II.A, Fig. 1",
        "'the B_i points lie at the vertexes of the cube', A_i on the frame's; which B_i meets "
        "which A_i is not said.",
        "not testable: the paper defines no pairing; the bench's two are compared",
        "reference_demo.json: <pairing>.smallest_eigenvalue_per_s2; "
        + T
        + "test_kinematics.py::test_all_eight_sign_pairings",
        rules.pairing,
    ),
    Claim(
        "eq2",
        "eq. (2)",
        "L_i = √((g + E_i − a_i)ᵀ (g + E_i − a_i)).",
        "reproduced when every open-loop engine comparison passes",
        "open_loop.*/summary.json comparisons; "
        + T
        + "test_cross_engine.py::test_open_loop_engines_agree",
        rules.eq2,
    ),
    Claim(
        "eq6",
        "eq. (6)",
        "J = [Ŝ_iᵀ (E_i × Ŝ_i)ᵀ], L̇ = J ẋ.",
        "reproduced when every open-loop engine comparison passes",
        "open_loop.*/summary.json comparisons; "
        + T
        + "test_kinematics.py::test_jacobian_matches_central_differences",
        rules.eq6,
    ),
    Claim(
        "eq7",
        "eq. (7)",
        "I_yy = I_zz = ρ L_i / 3 about A_i.",
        "refuted by units and by the test, which fails with the printed value",
        T + "test_dynamics.py::test_cable_balances_against_finite_differences",
        rules.eq7,
    ),
    Claim(
        "eq10",
        "eq. (10)",
        "F_Bi = F_Ai − ρ/2 (L̇² + L̈L) − ρ/2 L² [L̇ ω × Ŝ + ω̇ × S + ω × (ω × Ŝ)].",
        "refuted by units; the corrected form is decided by the test",
        T + "test_dynamics.py::test_cable_balances_against_finite_differences",
        rules.eq10,
    ),
    Claim(
        "eq12",
        "eq. (12)",
        "I_G θ̈ = τ_D − Σ E_i × F_Bi.",
        "refuted when the engines agree with the corrected sign; the test fails with the "
        "printed one",
        "open_loop.six_dof/summary.json comparisons; "
        + T
        + "test_reference_open_loop.py::test_energy_is_conserved_without_cable_mass",
        rules.eq12,
    ),
    Claim(
        "eq11",
        "eq. (11)",
        "M ẍ = F_D + G + Σ F_Bi.",
        "reproduced when every open-loop engine comparison passes",
        "open_loop.*/summary.json comparisons; "
        + T
        + "test_cross_engine.py::test_open_loop_engines_agree",
        rules.eq11,
    ),
    Claim(
        "gyroscopic",
        "eq. (12)",
        "no gyroscopic term ω × I ω in the platform's rotation.",
        "partly when Table I's inertia is isotropic (the term is then zero), refuted otherwise",
        T + "test_dynamics.py::test_gyroscopic_term_conserves_angular_momentum",
        rules.gyroscopic,
    ),
    Claim(
        "runge_kutta",
        "III.B",
        "'usual numerical integration routines such as Runge–Kutta methods cannot be used'.",
        "refuted when RK4 at 1 kHz matches DOP853 within 1e-6 m and 1e-5 rad",
        "reference_demo.json: integrators.RK4_*; "
        + T
        + "test_reference_open_loop.py::test_rk4_stability_limit_is_where_runge_kutta_fails",
        rules.runge_kutta,
    ),
    Claim(
        "implicit",
        "III.A, eq. (13)",
        "the implicit equations f(x, ẋ, ẍ, 𝔉_D, τ) = 0 can be simulated by an implicit integrator.",
        "reproduced when IDA matches DOP853 within 1e-8 m",
        "reference_demo.json: integrators.IDA_*; "
        + T
        + "test_reference_open_loop.py::test_ida_agrees_with_explicit",
        rules.implicit,
    ),
    Claim(
        "static",
        "III.B",
        "all tensions 100 N, symmetric pose: 'the forces and torques are balanced statically' "
        "and the simulation confirms it.",
        "reproduced when the stored run's peak acceleration is below 1e-9 m/s²",
        "open_loop.static_balance/summary.json cable_inertia.peak_acceleration_m_s2",
        rules.static,
    ),
    Claim(
        "fig4",
        "III.B, Fig. 4",
        "under gravity 'the system behaves similar to a free vibrating system in z direction "
        "without damping'.",
        "reproduced when the period matches and the pairing is stable; partly when unstable",
        "reference_demo.json: <pairing>.period_*; open_loop.free_vibration_*/summary.json",
        rules.fig4,
    ),
    Claim(
        "eq18",
        "eqs. (17)–(18)",
        "M z̈ = k0 − k1 z: a linear spring in z.",
        "reproduced when the linear period is within 1e-3 of the exact one",
        "reference_demo.json: <pairing>.period_linear_s, period_exact_s",
        rules.eq18,
    ),
    Claim(
        "radial",
        "III.C, Fig. 6",
        "'the radial forces on the cables are less than %0.1 of the tension forces' at about "
        "0.5 m/s².",
        "reproduced when the largest ratio is below 1e-3 with at least 0.45 m/s² per axis",
        "pd.*/summary.json cable_inertia",
        rules.radial,
    ),
    Claim(
        "tension",
        "III.C",
        "'each attachment point has to carry about 340N along each cable' for that acceleration.",
        "reproduced when a PD run's peak tension is within 20 % of 340 N, else not testable",
        "pd.*/summary.json cable_inertia.peak_tension_N",
        rules.tension,
    ),
    Claim(
        "tracking",
        "V",
        "'the obtainable tracking performance is less than 0.1 mm in position and less than "
        "0.05° in orientation'.",
        "reproduced when every engine of every PD run of rigid cables stays under both (with "
        "this bench's gains and feedforward: the bound is reachable, not the paper's run "
        "repeated)",
        "pd.*/summary.json tracking",
        rules.tracking,
    ),
    Claim(
        "ats",
        "IV, V",
        "for 0.015 mm and 0.005°, r_ATS = 12 mm at the frame anchors and s_ATS = 3 mm at the "
        "platform's.",
        "reproduced when one study has both radii within a factor 1.5, partly when one, "
        "not reproduced otherwise (the readings show which radii the paper's unknowns scale)",
        "tolerance.*/summary.json ats; tolerance_readings/summary.json readings.*.r_ats_m, s_ats_m",
        rules.ats,
    ),
    Claim(
        "ratio",
        "V",
        "'four times more sensitive to the accuracy of the B_i points than that of the fixed A_i'.",
        "reproduced when a study's or a reading's r_ATS / s_ATS lies within 3 to 5",
        "tolerance.*/summary.json sensitivity_ratio; " + R + ".*.ratio",
        rules.ratio,
    ),
    Claim(
        "platform_points",
        "IV, Fig. 9",
        "the tracking error 'is more sensitive to the tolerances ... in the moving attachment "
        "point'.",
        "reproduced when the ratio's 5–95 % bootstrap band lies above 1 in every reading, "
        "partly when in some",
        R + ".*.ratio_band_low, ratio_band_high; tolerance.*/summary.json sensitivity_ratio",
        rules.platform_more,
    ),
    Claim(
        "z_orientation",
        "IV, V",
        "more sensitive to orientation than position errors; 'the most significance factor "
        "... is the z axis orientation'.",
        "reproduced when orientation binds and rz leads in every anchor set of every study "
        "and reading, partly when orientation binds in some",
        "tolerance.*/summary.json most_sensitive; " + R + ".*.binding_*, direction_*",
        rules.component,
    ),
    Claim(
        "fig9",
        "IV, Fig. 9",
        "'by increasing r or s the norm of the error will be increasing'.",
        "reproduced when every induced-error curve rises with the radius",
        "tolerance.*/summary.json curves.<set>.induced.position_m.p; "
        + T
        + "test_tolerance.py::test_induced_error_grows_linearly_with_radius",
        rules.grows,
    ),
    Claim(
        "cable_weight",
        "III.A",
        "'the gravity force effects on the cables can be ignored compared to the dynamic "
        "induced forces'.",
        "reproduced when the weight's load per cable is below both the cables' largest "
        "inertial force and 0.1 % of the tension, partly when below one (the paper's "
        "'dynamic induced forces' read either way)",
        "reference_demo.json: cable_weight; pd.*/summary.json cable_inertia; "
        + T
        + "test_catenary_statics.py::test_the_cables_weight_load_on_the_preset",
        rules.cable_weight,
    ),
    Claim(
        "factor_rationale",
        "V",
        "'a change in the size or direction of E_i has direct effect on the direction of Ŝ_i "
        "and on the Jacobian's elements E_i × Ŝ_i size and direction. While a change in the "
        "a_i will only influence the direction of Ŝ_i.'",
        "reproduced when every mode's first reading has its ratio band above 1, partly when some",
        R + ".*.ratio, ratio_band_*",
        rules.factor_rationale,
    ),
    Claim(
        "eq19",
        "IV, eq. (19)",
        "a'_i = a_i + r, E'_i = E_i + s: one r and one s, with no index i.",
        "reproduced when a reading with one common vector per set has r_ATS / s_ATS within 3 "
        "to 5, not reproduced otherwise",
        R
        + " (displacement = common); "
        + T
        + "test_readings.py::test_common_frame_displacement_translates_the_closed_loop",
        rules.eq19,
    ),
    Claim(
        "pd_vibration",
        "V",
        "'a decentralized PD controllers are able to reduce the induced vibration caused by "
        "the cable structures'.",
        "not tested: needs the same cable excitation with and without the PD",
        "none stored",
        rules.vibration,
    ),
    Claim(
        "tool_offset",
        "IV",
        "'if there exists any offset of end of arm tooling from the moving platform, "
        "precision of positioning will be affected specially in z direction'.",
        "not tested: no run carries a tool offset; the stored rotation components say which "
        "axes one would move",
        "tolerance.*/summary.json curves.<set>.induced.components_p",
        rules.tool_offset,
    ),
    Claim(
        "overconstraint",
        "III.C",
        "'The over-constrained design of the manipulator, and using two degrees of "
        "redundancy in actuation, makes the overall stiffness of the system higher than "
        "fully-constrained mechanism.'",
        "not tested: needs the stiffness of a fully constrained counterpart",
        "reference_demo.json: crossed.smallest_eigenvalue_per_s2",
        rules.overconstraint,
    ),
    Claim(
        "target_vs_tracking",
        "IV, V",
        "the ATS keeps '0.015 mm error norm for position and 0.005° error norm for "
        "orientation', the error being 'the difference of the closed–loop simulation output "
        "and the corresponding desired position'; the tracking is 'less than 0.1 mm'.",
        "partly when this bench's tracking is below the target (the target is reachable only "
        "by a loop tracking better than the paper's bound), refuted otherwise",
        "tolerance.*/summary.json target_*; pd.*/summary.json tracking",
        rules.target_below_tracking,
    ),
)
