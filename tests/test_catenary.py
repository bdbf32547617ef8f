"""The elastic catenary of one cable: reference values, limits, edge cases, derivatives."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from cdrpm_ref import CdrpmError
from cdrpm_ref.sag.catenary import (
    _bracketed_length,
    end_forces,
    length_at_tension,
    solve,
    solve_near,
    start_of,
    string_mode_frequency,
    unstretched_length,
)

A = np.zeros(3)
B = np.array([2.0, 0.5, 1.0])
CHORD = float(np.linalg.norm(B))
E_Z = np.array([0.0, 0.0, 1.0])


def reach(b: np.ndarray, length: float, ea: float, w: float) -> np.ndarray:
    """Where the end B lands [m] when the tension at B is the solver's: the shape integrated
    by adaptive quadrature from dx/ds = t (1 + |T| / EA), independently of the closed forms
    (split where the vertical tension changes sign, where the integrand has a kink)."""
    tension_b = -solve(A, b, length, ea, w).force_b
    turn = tension_b[2] / w if w > 0 else -1.0
    edges = [0.0, *([turn] if 0.0 < turn < length else []), length]

    def component(k: int) -> float:
        def f(sigma: float) -> float:
            t = tension_b - w * sigma * E_Z
            n = float(np.linalg.norm(t))
            return float(t[k] / n * (1.0 + n / ea)) if n > 0 else 0.0

        return sum(
            quad(f, lo, hi, epsabs=1e-15, epsrel=1e-13, limit=400)[0]
            for lo, hi in zip(edges[:-1], edges[1:], strict=True)
        )

    return np.array([component(k) for k in range(3)])


# Values from a separate implementation of Irvine's elastic catenary (A at the origin,
# B = (2, 0.5, 1) m, z up), printed to 8 significant digits.
REFERENCE = [
    (
        1.01 * CHORD,
        1e5,
        5.0,
        [-18.213675, -4.553419, -15.119819],
        [18.213675, 4.553419, 3.548816],
    ),
    (
        CHORD / (1.0 + 1e-3),
        1e5,
        0.0687,
        [-87.294432, -21.823608, -43.725852],
        [87.294432, 21.823608, 43.568598],
    ),
]


@pytest.mark.parametrize(("length", "ea", "w", "on_b", "on_a"), REFERENCE)
def test_matches_separate_implementation(
    length: float, ea: float, w: float, on_b: list[float], on_a: list[float]
) -> None:
    fb, fa = end_forces(A, B, length, ea, w)
    # the reference values are rounded to 1e-6 N (up to 5e-7 N off) on forces of 19-98 N,
    # so up to 2.6e-8 relative: 1e-7 relative, inside the 1e-6 agreement asked of the model
    for got, want in ((fb, on_b), (fa, on_a)):
        err = np.max(np.abs(got - want)) / np.linalg.norm(want)
        assert err < 1e-7, f"got {got}, want {want}: relative {err:.2e}"


def test_ends_balance_the_weight() -> None:
    fb, fa = end_forces(A, B, 1.2 * CHORD, 1e4, 3.0)
    # the cable's weight w l, to round-off of the tensions (about 10 N here): 1e-12 N
    np.testing.assert_allclose(fb + fa, [0.0, 0.0, -3.0 * 1.2 * CHORD], rtol=0, atol=1e-12)


CASES = [
    # (b, length / chord, EA [N], w [N/m]): taut, slack, heavy sag, beyond reason, soft,
    # stiff, below A, horizontal, nearly vertical (taut, slack, folded)
    (B, 1.0 / (1.0 + 1e-3), 1e5, 5.0),
    (B, 1.0, 1e5, 5.0),
    (B, 1.5, 1e5, 5.0),
    (B, 1e3, 1e5, 5.0),
    (B, 1.0, 1.0, 5.0),
    (B, 1.0 - 1e-6, 1e14, 5.0),
    (np.array([2.0, -0.5, -1.0]), 1.1, 1e5, 5.0),
    (np.array([2.0, 0.0, 0.0]), 1.0, 1e5, 1e-12),
    (np.array([1e-3, 0.0, 2.0]), 0.999, 1e5, 5.0),
    (np.array([1e-8, 0.0, 2.0]), 1.001, 1e5, 5.0),
    (np.array([1e-8, 0.0, -2.0]), 2.0, 1e5, 5.0),
    (np.array([0.0, 0.0, 2.0]), 0.999, 1e5, 5.0),
    (np.array([0.0, 0.0, 2.0]), 1.001, 1e5, 5.0),
    (np.array([0.0, 0.0, -2.0]), 2.0, 1e5, 5.0),
]


@pytest.mark.parametrize(("b", "factor", "ea", "w"), CASES)
def test_shape_reaches_b(b: np.ndarray, factor: float, ea: float, w: float) -> None:
    length = factor * float(np.linalg.norm(b))
    landed = reach(b, length, ea, w)
    # the solver stops at 64 eps (l + chord) of geometric residual; quadrature adds 1e-13
    # relative of the integral (about l): 1e-12 (l + chord) covers both with room
    tol = 1e-12 * (length + float(np.linalg.norm(b)))
    assert np.max(np.abs(landed - b)) < tol, f"landed at {landed}, wanted {b}"


def test_weightless_limit_is_the_straight_elastic_cable() -> None:
    for factor in (1.0 / (1.0 + 1e-3), 1.0 / (1.0 + 1e-5), 0.5):
        length = factor * CHORD
        straight = 1e5 / length * (CHORD - length) * B / CHORD  # tension, along the chord
        for w in (1e-12, 1e-15, 1e-300, 0.0):
            fb, fa = end_forces(A, B, length, 1e5, w)
            # 1e-9 relative; the weight itself moves the forces by about w l / 2 (< 2e-12 N
            # against tensions of 1-1e5 N)
            err = max(np.max(np.abs(fb + straight)), np.max(np.abs(fa - straight)))
            assert err < 1e-9 * np.linalg.norm(straight), (factor, w, err)


def test_weightless_limit_of_a_slack_cable_scales_with_weight() -> None:
    # a slack cable keeps its inextensible catenary's shape as w -> 0 and its forces fall in
    # proportion to w; with w = 0 it carries nothing
    shape = end_forces(A, B, 1.01 * CHORD, 1e5, 1e-9)[0] / 1e-9
    for w in (1e-12, 1e-15, 1e-200):
        # 1e-9 relative: the stretch, tension / EA < 1e-13, moves these forces (by about
        # 1e-9 for w = 1e-6, so in proportion to w) by < 1e-11 relative
        np.testing.assert_allclose(end_forces(A, B, 1.01 * CHORD, 1e5, w)[0] / w, shape, 1e-9)
    assert np.all(end_forces(A, B, 1.01 * CHORD, 1e5, 0.0)[0] == 0.0)


@pytest.mark.parametrize(
    ("b", "factor", "w"),
    [
        (B, 1.01, 5.0),
        (B, 1.0 / (1.0 + 1e-3), 0.0687),
        (B, 1.5, 5.0),
        (np.array([1e-3, 0, -2]), 0.999, 5.0),
    ],
)
def test_derivatives_match_finite_differences(b: np.ndarray, factor: float, w: float) -> None:
    length = factor * float(np.linalg.norm(b))
    sol = solve(A, b, length, 1e5, w)
    step = 1e-6 * float(np.linalg.norm(b))
    stiffness = np.zeros((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = step
        stiffness[:, j] = (
            solve(A, b + e, length, 1e5, w).force_b - solve(A, b - e, length, 1e5, w).force_b
        ) / (2 * step)
    dl = 1e-7 * length
    longer, shorter = solve(A, b, length + dl, 1e5, w), solve(A, b, length - dl, 1e5, w)
    # central differences: truncation (step^2 times the third derivative) and round-off
    # (eps |F| / step) both below 1e-7 relative here
    np.testing.assert_allclose(
        sol.stiffness_b, stiffness, rtol=0, atol=1e-7 * np.abs(stiffness).max()
    )
    for got, fd in [
        (sol.force_b_per_length, (longer.force_b - shorter.force_b) / (2 * dl)),
        (sol.force_a_per_length, (longer.force_a - shorter.force_a) / (2 * dl)),
    ]:
        np.testing.assert_allclose(got, fd, rtol=0, atol=1e-7 * np.abs(fd).max())


def test_stiffness_is_symmetric_negative_definite() -> None:
    # a conservative cable: K is the Hessian of its energy in B
    k = solve(A, B, 1.05 * CHORD, 1e5, 5.0).stiffness_b
    np.testing.assert_allclose(k, k.T, rtol=0, atol=1e-10 * np.abs(k).max())
    assert np.all(np.linalg.eigvalsh(k) < 0)


@pytest.mark.parametrize("end", ["A", "B"])
@pytest.mark.parametrize(
    ("tension", "w"), [(1.0, 0.0687), (100.0, 5.0), (1000.0, 5.0), (50.0, 0.0)]
)
def test_unstretched_length_inverts_end_forces(end: str, tension: float, w: float) -> None:
    length = unstretched_length(A, B, tension, 1e5, w, end=end)  # type: ignore[arg-type]
    sol = solve(A, B, length, 1e5, w)
    got = sol.tension_a if end == "A" else sol.tension_b
    # brentq stops at 4 eps relative in l; |dT/dl| ~ EA / l turns that into ~1e-10 N
    assert abs(got - tension) < 1e-9 * max(tension, 1e5 * 1e-6)
    # the taut-side root: the tension falls as the cable lengthens there
    assert solve(A, B, length * (1 + 1e-6), 1e5, w).tension_a < sol.tension_a


@pytest.mark.parametrize(
    ("tension", "w", "end"), [(100.0, 5.0, "A"), (30.0, 5.0, "B"), (3000.0, 1e3, "A")]
)
def test_newton_and_bracketing_find_the_same_length(tension: float, w: float, end: str) -> None:
    # the inverse's two paths: Newton from the straight length (the usual one) and the
    # bracketing fallback; both stop at a few eps of the length
    newton = unstretched_length(A, B, tension, 1e5, w, end=end)  # type: ignore[arg-type]
    straight = CHORD / (1.0 + tension / 1e5)
    bracketed = _bracketed_length(A, B, tension, 1e5, w, end, straight)
    assert bracketed == pytest.approx(newton, rel=1e-13)


@pytest.mark.parametrize(("factor", "w"), [(1.01, 5.0), (0.999, 0.0687), (1.2, 50.0)])
def test_a_solve_started_near_its_answer_gives_it_in_one_step(factor: float, w: float) -> None:
    # the tension at B read back from a solution starts the same solve at its answer: one
    # Newton step (the one taken from a start within the tolerance), the same forces
    length = factor * CHORD
    cold = solve(A, B, length, 1e5, w)
    assert start_of(cold.force_b) == pytest.approx((cold.horizontal_tension, -cold.force_b[2]))
    warm = solve_near(A, B, length, 1e5, w, start_of(cold.force_b))
    assert warm.iterations == 1 < cold.iterations
    np.testing.assert_allclose(warm.force_b, cold.force_b, rtol=1e-12, atol=0)
    np.testing.assert_allclose(warm.stiffness_b, cold.stiffness_b, rtol=1e-10, atol=1e-6)
    # a start far off (the tension of another cable) still ends at the same answer
    other = solve(A, B, 1.3 * CHORD, 1e5, w)
    far = solve_near(A, B, length, 1e5, w, start_of(other.force_b))
    np.testing.assert_allclose(far.force_b, cold.force_b, rtol=1e-12, atol=0)


@pytest.mark.parametrize("end", ["A", "B"])
@pytest.mark.parametrize(("tension", "w"), [(100.0, 5.0), (1000.0, 5.0), (3000.0, 1e3)])
def test_a_length_started_nearby_is_the_same(end: str, tension: float, w: float) -> None:
    # the warm start a closed loop uses: the last period's length and tension at B, for a
    # slightly moved end and tension; the answer is the cold one to round-off of the length
    cold = unstretched_length(A, B, tension, 1e5, w, end=end)  # type: ignore[arg-type]
    moved = B + [1e-4, -2e-4, 1e-4]
    near = start_of(solve(A, moved, cold, 1e5, w).force_b)
    want = unstretched_length(A, moved, 1.001 * tension, 1e5, w, end=end)  # type: ignore[arg-type]
    got, at_b = length_at_tension(A, moved, 1.001 * tension, 1e5, w, end, cold, near)
    assert got == pytest.approx(want, rel=1e-14)
    assert at_b is not None
    sol = solve(A, moved, got, 1e5, w)
    np.testing.assert_allclose(at_b, start_of(sol.force_b), rtol=1e-12)
    # a guess beyond the least tension (far on the slack side) falls back to the cold start
    slack, _ = length_at_tension(A, moved, 1.001 * tension, 1e5, w, end, 3.0 * CHORD, near)
    assert slack == pytest.approx(want, rel=1e-14)


def test_unstretched_length_rejects_a_tension_below_the_least() -> None:
    # a 5 N/m cable over 2.3 m cannot hang with 1 N at its upper end
    with pytest.raises(CdrpmError, match="^tension: .*least tension"):
        unstretched_length(A, B, 1.0, 1e5, 5.0, end="B")


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"unstretched_length": 0.0}, "unstretched_length"),
        ({"unstretched_length": -1.0}, "unstretched_length"),
        ({"unstretched_length": np.nan}, "unstretched_length"),
        ({"ea": 0.0}, "ea"),
        ({"ea": np.inf}, "ea"),
        ({"weight_per_length": -1.0}, "weight_per_length"),
        ({"a": [0.0, 0.0]}, "a"),
        ({"b": [0.0, np.inf, 0.0]}, "b"),
        ({"b": "here"}, "b"),
    ],
)
def test_bad_input_names_the_argument(kwargs: dict[str, object], field: str) -> None:
    args: dict[str, object] = dict(
        a=A, b=B, unstretched_length=CHORD, ea=1e5, weight_per_length=1.0
    )
    args.update(kwargs)
    with pytest.raises(CdrpmError, match=f"^{field}: "):
        end_forces(**args)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"tension": 0.0}, "tension"), ({"end": "C"}, "end"), ({"b": A}, "b")],
)
def test_inverse_bad_input_names_the_argument(kwargs: dict[str, object], field: str) -> None:
    args: dict[str, object] = dict(a=A, b=B, tension=10.0, ea=1e5, weight_per_length=1.0)
    args.update(kwargs)
    with pytest.raises(CdrpmError, match=f"^{field}: "):
        unstretched_length(**args)  # type: ignore[arg-type]


def test_string_mode_frequency() -> None:
    # 100 N on the KNTU cable (7 g/m) over 2.37 m: sqrt(100 / 0.007) / (2 * 2.37) = 25.2 Hz
    f = string_mode_frequency(100.0, 0.007, 2.37)
    assert f == pytest.approx(np.sqrt(100.0 / 0.007) / 4.74, rel=1e-15)
    assert np.all(np.isinf(string_mode_frequency([1.0, 2.0], 0.0, 1.0)))
    with pytest.raises(CdrpmError, match="^length: "):
        string_mode_frequency(1.0, 0.007, 0.0)
    with pytest.raises(CdrpmError, match="^tension: "):
        string_mode_frequency(-1.0, 0.007, 1.0)


def test_random_cables_converge(rng: np.random.Generator) -> None:
    # 200 seeded cables over the whole range: reach 1 cm to 100 m in any direction (a tenth
    # of them within 1e-16 to 1e-3 of vertical), l from 1e-4 to 10 chords or within 1e-10 to
    # 0.1 of the chord, EA from 0.1 N to 1e12 N, w from 1e-12 to 1e3 N/m
    for k in range(200):
        b = rng.normal(size=3) * 10 ** rng.uniform(-2, 2)
        if rng.uniform() < 0.1:
            b[:2] *= 10 ** rng.uniform(-16, -3)
        chord = float(np.linalg.norm(b))
        factor = 10 ** rng.uniform(-4, 1) if rng.uniform() < 0.5 else 1 - 10 ** rng.uniform(-10, -1)
        length, ea, w = factor * chord, 10 ** rng.uniform(-1, 12), 10 ** rng.uniform(-12, 3)
        sol = solve(A, b, length, ea, w)
        # the ends carry the weight, to round-off of the larger force
        scale = max(sol.tension_a, sol.tension_b)
        np.testing.assert_allclose(
            sol.force_a + sol.force_b, [0, 0, -w * length], rtol=0, atol=1e-13 * scale
        )
        if k % 10 == 0:  # the shape lands on B, as in test_shape_reaches_b
            assert np.max(np.abs(reach(b, length, ea, w) - b)) < 1e-12 * (length + chord), k
