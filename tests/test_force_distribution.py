"""Force distribution: the QP, Pott's closed form and improved closed form, and the LP check.

The methods are compared with each other and with an independent LP (HiGHS) on seeded random
poses of the KNTU CDRPM preset: positions within +-0.3 m of the centre, rotations within +-5 deg
about each axis (well inside the workspace: the preset's feasibility margin there is above
1000 N), and wrenches of the 5 kg platform's weight plus +-50 N, +-5 N m.
"""

from __future__ import annotations

import numpy as np
import pytest

from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.rigid.force_distribution import (
    METHODS,
    Distribution,
    InfeasibleWrench,
    Method,
    distribute,
    distribute_at_pose,
    feasibility_margin,
    wrench_feasible,
)
from cdrpm_ref.rotation import Array, quat_to_matrix, rotvec_to_quat

ROBOT = Robot.kntu_cdrpm()
TMIN, TMAX = ROBOT.scalar_limits()  # 0 N, 5000 N, the same for every cable
WEIGHT = np.array([0.0, 0.0, ROBOT.mass * 9.81, 0.0, 0.0, 0.0])  # cables hold the platform [N]
#: Tight limits [N] (a light controller range) where the closed form often leaves the box.
TIGHT = (5.0, 60.0)

#: |W tau - w| accepted for a feasible answer [N or N m]: tensions are ~2500 N and W has
#: singular values in [0.1, 2.3], so double round-off is ~1e-12; 1e-9 leaves a wide margin.
RESIDUAL_TOL = 1e-9
#: Two methods solving the same linear problem agree to this [N]: same round-off argument,
#: amplified by 1 / sigma_min(W) ~ 10.
AGREE_TOL = 1e-8


def random_cases(seed: int, count: int) -> list[tuple[Array, Array]]:
    """Seeded (W, wrench) pairs at random poses of the preset."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(count):
        position = rng.uniform(-0.3, 0.3, 3)
        rotation = quat_to_matrix(rotvec_to_quat(np.deg2rad(rng.uniform(-5.0, 5.0, 3))))
        wrench = WEIGHT + np.r_[rng.uniform(-50.0, 50.0, 3), rng.uniform(-5.0, 5.0, 3)]
        cases.append((ROBOT.structure_matrix(position, rotation), wrench))
    return cases


CASES = random_cases(seed=20240611, count=60)
TIGHT_CASES = random_cases(seed=7, count=200)


def assert_in_limits(d: Distribution, lo: float, hi: float) -> None:
    assert d.tensions.shape == (ROBOT.n_cables,)
    assert np.all(d.tensions >= lo), f"{d.method}: lowest tension {d.tensions.min()} N < {lo} N"
    assert np.all(d.tensions <= hi), f"{d.method}: highest tension {d.tensions.max()} N > {hi} N"


def kkt_violation(W: Array, w: Array, d: Distribution, lo: float, hi: float, ref: Array) -> float:
    """Largest violation of the QP's KKT conditions [N]: stationarity on the free cables and
    the sign of the bound multipliers on the cables at a limit."""
    tau = d.tensions
    at_lo = tau <= lo + 1e-9
    at_hi = tau >= hi - 1e-9
    free = ~(at_lo | at_hi)
    g = tau - ref  # gradient of 0.5 ||tau - ref||^2 [N]
    lam = np.linalg.lstsq(W[:, free].T, g[free], rcond=None)[0]
    mu = g - W.T @ lam  # = mu_lo - mu_hi
    stationarity = np.abs(mu[free]).max(initial=0.0)
    sign_lo = np.maximum(-mu[at_lo], 0.0).max(initial=0.0)  # mu_lo >= 0
    sign_hi = np.maximum(mu[at_hi], 0.0).max(initial=0.0)  # mu_hi >= 0
    return float(max(stationarity, sign_lo, sign_hi, np.abs(W @ tau - w).max()))


# ------------------------------------------------------------------------- feasible wrenches
@pytest.mark.parametrize("method", METHODS)
def test_exact_wrench_within_limits(method: Method) -> None:
    worst = 0.0
    for W, w in CASES:
        d = distribute(W, w, TMIN, TMAX, method=method)
        assert d.feasible, f"{method}: {d.message}"
        assert d.method == method
        assert_in_limits(d, TMIN, TMAX)
        np.testing.assert_allclose(d.residual, W @ d.tensions - w, rtol=0, atol=1e-12)
        worst = max(worst, d.residual_norm)
    assert worst <= RESIDUAL_TOL, f"{method}: max |W tau - w| {worst:.3g} over {len(CASES)} poses"


def test_methods_agree_when_closed_form_in_limits() -> None:
    # With the mean as pretension and no limit active, all three solve
    # min ||tau - tau_m|| s.t. W tau = w, whose solution is the closed form.
    diffs = []
    for W, w in CASES:
        cf, icf, qp = (distribute(W, w, TMIN, TMAX, method=m) for m in METHODS[::-1])
        assert cf.feasible
        assert icf.iterations == 1, "no cable should be fixed when the closed form is in limits"
        diffs += [np.abs(qp.tensions - cf.tensions).max(), np.abs(icf.tensions - cf.tensions).max()]
    assert max(diffs) <= AGREE_TOL, f"max {max(diffs):.3g} N, mean {np.mean(diffs):.3g} N"


def test_closed_form_is_the_minimum_norm_deviation() -> None:
    # Independent check of the closed form: tau - tau_m lies in the row space of W (so it is
    # the minimum-norm deviation), and W tau = w.
    W, w = CASES[0]
    tau_m = np.full(ROBOT.n_cables, 0.5 * (TMIN + TMAX))
    d = distribute(W, w, TMIN, TMAX, method="closed_form")
    dev = d.tensions - tau_m
    coeff = np.linalg.lstsq(W.T, dev, rcond=None)[0]
    assert np.abs(W.T @ coeff - dev).max() <= AGREE_TOL  # [N], round-off of 2500 N tensions
    assert d.residual_norm <= RESIDUAL_TOL


def test_improved_closed_form_succeeds_where_closed_form_violates_limits() -> None:
    rescued = 0
    for W, w in TIGHT_CASES:
        cf = distribute(W, w, *TIGHT, method="closed_form")
        icf = distribute(W, w, *TIGHT, method="improved_closed_form")
        assert_in_limits(cf, *TIGHT)
        assert_in_limits(icf, *TIGHT)
        if cf.feasible:
            assert icf.feasible
            assert icf.iterations == 1
            assert np.abs(icf.tensions - cf.tensions).max() <= AGREE_TOL
        elif icf.feasible:
            rescued += 1
            assert icf.iterations >= 2
            assert icf.residual_norm <= RESIDUAL_TOL
            # the fixed cables sit exactly at a limit
            assert np.any(np.isin(icf.tensions, TIGHT))
    # 37 of these 200 seeded cases need the improvement; insist that the test exercises it
    assert rescued >= 10, f"only {rescued} cases rescued by the improved closed form"


@pytest.mark.parametrize("pretension", [None, TIGHT[0], 20.0])
def test_qp_is_optimal(pretension: float | None) -> None:
    # KKT conditions checked independently of the solver, on cases with active limits; and
    # the QP is never further from the pretension than the (feasible) improved closed form.
    ref = np.full(ROBOT.n_cables, 0.5 * sum(TIGHT) if pretension is None else pretension)
    active = 0
    for W, w in TIGHT_CASES:
        qp = distribute(W, w, *TIGHT, method="qp", pretension=pretension)
        if not qp.feasible:
            continue
        assert_in_limits(qp, *TIGHT)
        # [N]: DAQP's stationarity holds to round-off (~1e-12 of 60 N tensions)
        assert kkt_violation(W, w, qp, *TIGHT, ref) <= 1e-8
        active += int(np.any(np.isin(qp.tensions, TIGHT)))
        icf = distribute(W, w, *TIGHT, method="improved_closed_form", pretension=pretension)
        if icf.feasible:
            gap = np.linalg.norm(qp.tensions - ref) - np.linalg.norm(icf.tensions - ref)
            assert gap <= 1e-9, f"QP {gap:.3g} N further from the pretension than the ICF"
    assert active >= 10, f"only {active} cases with an active limit"


def test_square_structure_matrix_has_the_unique_solution() -> None:
    # n = m = 6 (no redundancy): every method must return the one solution.
    W = CASES[1][0][:, :6]
    tau = np.array([1200.0, 800.0, 2500.0, 3100.0, 400.0, 1900.0])
    for method in METHODS:
        d = distribute(W, W @ tau, TMIN, TMAX, method=method)
        assert d.feasible, f"{method}: {d.message}"
        assert np.abs(d.tensions - tau).max() <= AGREE_TOL, method


def test_per_cable_limits_and_at_pose() -> None:
    W, w = CASES[2]
    lo = np.linspace(0.0, 70.0, ROBOT.n_cables)
    hi = lo + 2000.0
    for method in METHODS:
        d = distribute(W, w, lo, hi, method=method)
        assert d.feasible
        assert np.all(d.tensions >= lo)
        assert np.all(d.tensions <= hi)
    position, rotation = np.array([0.1, -0.2, 0.05]), np.eye(3)
    a = distribute_at_pose(ROBOT, position, rotation, WEIGHT, method="qp")
    b = distribute(ROBOT.structure_matrix(position, rotation), WEIGHT, TMIN, TMAX, method="qp")
    np.testing.assert_array_equal(a.tensions, b.tensions)


# ----------------------------------------------------------------------- infeasible wrenches
def _infeasible_checks(W: Array, w: Array) -> list[Distribution]:
    results = [distribute(W, w, TMIN, TMAX, method=m) for m in METHODS]
    for d in results:
        assert not d.feasible, f"{d.method} answered an infeasible wrench"
        assert_in_limits(d, TMIN, TMAX)  # in particular never negative
        assert d.residual_norm > 1e-3  # [N or N m]: truly not the wanted wrench
        with pytest.raises(InfeasibleWrench, match=d.method):
            d.raise_if_infeasible()
    assert not wrench_feasible(W, w, TMIN, TMAX)
    assert feasibility_margin(W, w, TMIN, TMAX) < 0
    return results


def test_huge_wrench_is_infeasible() -> None:
    # 50 kN up, far beyond what eight 5 kN cables can give in that direction at this pose
    W, _ = CASES[3]
    _infeasible_checks(W, np.array([0.0, 0.0, 5e4, 0.0, 0.0, 0.0]))
    assert issubclass(InfeasibleWrench, CdrpmError)


def test_wrench_outside_the_range_of_w_is_infeasible() -> None:
    # The "plain" pairing at the centre has rank 5: no cable gives a moment about y.
    W = Robot.kntu_cdrpm("plain").structure_matrix(np.zeros(3), np.eye(3))
    assert np.linalg.matrix_rank(W) == 5
    _infeasible_checks(W, WEIGHT + np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0]))
    assert feasibility_margin(W, WEIGHT + np.array([0, 0, 0, 0, 1.0, 0]), TMIN, TMAX) == -np.inf
    # ...while the weight alone is in the range and every method handles the rank deficiency
    for method in METHODS:
        d = distribute(W, WEIGHT, TMIN, TMAX, method=method)
        assert d.feasible, f"{method}: {d.message}"
        assert d.residual_norm <= RESIDUAL_TOL, f"{method}: {d.message}"


# ------------------------------------------------------------------ the LP check and margin
def test_lp_check_agrees_with_the_qp() -> None:
    borderline = 0
    for W, w in TIGHT_CASES:
        margin = feasibility_margin(W, w, *TIGHT)
        lp = wrench_feasible(W, w, *TIGHT)
        qp = distribute(W, w, *TIGHT, method="qp")
        icf = distribute(W, w, *TIGHT, method="improved_closed_form")
        if abs(margin) < 1e-6:  # [N]: within HiGHS / DAQP tolerances of the boundary
            borderline += 1
            continue
        assert lp == qp.feasible == (margin > 0), f"LP {lp}, QP {qp.feasible}, margin {margin}"
        assert qp.feasible or not icf.feasible, "the ICF can't succeed where the QP fails"
    assert borderline == 0  # the smallest |margin| in this seeded set is 0.048 N


def test_margin_is_the_distance_to_the_limits() -> None:
    # Shrinking the limits by just under the margin keeps the wrench feasible; by just over,
    # not. 1 % either side of margins >= 0.05 N is far outside the LP tolerance (1e-7).
    count = 0
    for W, w in TIGHT_CASES[:40]:
        s = feasibility_margin(W, w, *TIGHT)
        if s <= 0.05:
            continue
        count += 1
        assert s <= 0.5 * (TIGHT[1] - TIGHT[0])
        inner = distribute(W, w, TIGHT[0] + 0.99 * s, TIGHT[1] - 0.99 * s, method="qp")
        outer = distribute(W, w, TIGHT[0] + 1.01 * s, TIGHT[1] - 1.01 * s, method="qp")
        assert inner.feasible
        assert not outer.feasible
    assert count >= 10


# ----------------------------------------------------------------------------- bad input
W0, w0 = CASES[0]

BAD_CALLS = {
    "W 1-D": (dict(W=W0[0]), "W"),
    "W more rows than cables": (dict(W=W0[:, :5]), "W"),
    "W nan": (dict(W=np.where(np.eye(6, 8) > 0, np.nan, W0)), "W"),
    "W text": (dict(W="abc"), "W"),
    "wrench shape": (dict(wrench=w0[:3]), "wrench"),
    "wrench inf": (dict(wrench=np.r_[w0[:5], np.inf]), "wrench"),
    "tension_min negative": (dict(tension_min=-1.0), "tension_min"),
    "tension_min shape": (dict(tension_min=np.zeros(7)), "tension_min"),
    "tension_min > tension_max": (dict(tension_min=100.0, tension_max=50.0), "tension_max"),
    "tension_max equal": (dict(tension_min=50.0, tension_max=50.0), "tension_max"),
    "tension_max nan": (dict(tension_max=np.nan), "tension_max"),
}


@pytest.mark.parametrize("case", sorted(BAD_CALLS))
@pytest.mark.parametrize("func", [distribute, wrench_feasible, feasibility_margin])
def test_bad_input_names_the_argument(case: str, func: object) -> None:
    changes, name = BAD_CALLS[case]
    args = dict(W=W0, wrench=w0, tension_min=TMIN, tension_max=TMAX) | changes
    with pytest.raises(CdrpmError, match=rf"^{name}:"):
        func(**args)  # type: ignore[operator]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(method="simplex"), "method"),
        (dict(pretension=np.ones(3)), "pretension"),
        (dict(pretension=np.nan), "pretension"),
        (dict(tol=0.0), "tol"),
        (dict(tol="small"), "tol"),
    ],
)
def test_bad_options_name_the_argument(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(CdrpmError, match=rf"^{name}:"):
        distribute(W0, w0, TMIN, TMAX, **kwargs)  # type: ignore[arg-type]
