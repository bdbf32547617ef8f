"""Swivelling pulleys (cdrpm_ref/rigid/pulley.py): the closed form against a numerical root of the
tangency, hand-built wraps, where an acos of the wrap fails, the Jacobian against central
differences, MuJoCo's own wrap of a spatial tendon, singular configurations and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from bench.robots.pulley_wrap import PulleyTendon, anchor_after_wrap, entry_table, point_on_circle
from cdrpm_ref import CdrpmError
from cdrpm_ref.rigid.pulley import (
    Pulleys,
    pulley_cables,
    pulley_jacobian,
    pulley_length_rates,
    singularity_distances,
    wrap,
)
from cdrpm_ref.rotation import quat_to_matrix, rotvec_to_quat

X, Y, Z = np.eye(3)


def random_pulley(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
    """F within 2 m of the origin, v of any direction and length 0.1-10, R in 1 cm - 0.3 m."""
    v = rng.normal(size=3)
    v *= rng.uniform(0.1, 10.0) / np.linalg.norm(v)
    return rng.uniform(-2.0, 2.0, 3), v, float(rng.uniform(0.01, 0.3))


def random_anchor(rng: np.random.Generator, pulley: Pulleys, margin: float = 1e-3) -> np.ndarray:
    """A point B around a single pulley's F, at 1.2 R to 30 R of it in scale (many wraps
    beyond pi near the pulley), at least ``margin`` R from the swivel axis and outside the
    circle by at least ``margin`` R."""
    f, radius = pulley.fixed_location[0], float(pulley.pulley_radius[0])
    while True:
        scale = radius * float(rng.choice([1.2, 2.0, 4.0, 30.0]))
        b = f + rng.normal(size=3) * scale
        axis, clearance = singularity_distances(pulley, b[None])
        if axis[0] > margin * radius and clearance[0] > margin * radius:
            return b


def tangent_root(
    f: np.ndarray, v: np.ndarray, radius: float, b: np.ndarray
) -> tuple[float, np.ndarray]:
    """Angle phi of the exit point from F around the centre, and the unit vector w from F
    towards the centre (the plane's second axis), by Brent's method on the
    tangency condition h(phi) = (B - C) . n(phi) - R = 0 (n(phi) the unit radius to the point
    at phi), taking the root where h rises: the segment to B leaves along the direction of
    travel. h(0) = -(distance of B from the axis) < 0 and h peaks at phi_m, the angle of
    B - C, with h(phi_m) = |B - C| - R > 0; h rises on [phi_m - pi, phi_m]."""
    v = v / np.linalg.norm(v)
    rel = b - f
    along = float(rel @ v)
    perp_vector = rel - along * v
    perp = float(np.linalg.norm(perp_vector))
    qv, qw = along, perp - radius  # B - C in the (v, w) axes of the pulley plane

    def h(phi: float) -> float:
        return qv * math.sin(phi) - qw * math.cos(phi) - radius

    peak = math.atan2(qw, qv) + math.pi / 2  # n(phi) = (sin phi, -cos phi) is along B - C
    peak %= 2 * math.pi
    phi = float(brentq(h, max(0.0, peak - math.pi), peak, xtol=1e-16, rtol=8.9e-16))
    return phi, perp_vector / perp


def test_closed_form_matches_the_numerical_root(rng: np.random.Generator) -> None:
    # 1200 random pulleys and anchors, half of them points around the pulley and half
    # reached after a wrap drawn in (0, 2 pi) (the root finder is not told it). The length
    # is stationary in the exit angle, so the root's error (~1e-16 |B - C| / |B - P| rad)
    # enters it at second order: both agree to roundoff of the largest lengths here
    # (~10 m; measured 4e-15 m), far below 1e-12 m. The exit point moves by R times the
    # angle's error (measured 1e-15 m).
    worst_length = worst_exit = 0.0
    wraps = []
    for k in range(1200):
        f, v, radius = random_pulley(rng)
        pulley = Pulleys(f, v, radius)
        b = random_anchor(rng, pulley) if k % 2 else anchor_after_wrap(rng, pulley)
        got = wrap(pulley, b[None])
        phi, w = tangent_root(f, v, radius, b)
        p = point_on_circle(f, v / np.linalg.norm(v), w, radius, phi)
        length = radius * phi + float(np.linalg.norm(b - p))
        worst_length = max(worst_length, abs(length - float(got.length[0])))
        worst_exit = max(worst_exit, float(np.max(np.abs(p - got.exit[0]))))
        wraps.append(float(got.wrap_angle[0]))
        # the exit point is on the circle and the free segment is tangent to it there
        assert abs(np.linalg.norm(got.exit[0] - got.centre[0]) - radius) < 1e-14
        assert abs(float((got.exit[0] - got.centre[0]) @ got.u[0])) < 1e-14
        np.testing.assert_allclose(got.free_length[0] * got.u[0], b - got.exit[0], atol=1e-13)
    wraps_arr = np.array(wraps)
    assert worst_length < 1e-12, f"length differs from the root's by {worst_length:.2e} m"
    assert worst_exit < 1e-12, f"exit point differs from the root's by {worst_exit:.2e} m"
    assert np.all((wraps_arr >= 0.0) & (wraps_arr < 2 * math.pi))
    assert np.sum(wraps_arr > math.pi) > 200, "the sample holds many wraps beyond pi (236)"
    assert np.sum(wraps_arr > 1.75 * math.pi) > 5, "and some beyond 7 pi / 4 (9)"


def test_vectorised_over_poses_and_cables(rng: np.random.Generator) -> None:
    # a stack (poses, cables) gives, entry by entry, what each cable alone gives
    pulleys = [random_pulley(rng) for _ in range(5)]
    many = Pulleys(*(np.array(x) for x in zip(*pulleys, strict=True)))
    anchors = np.array(
        [[random_anchor(rng, Pulleys(*p)) for p in pulleys] for _ in range(7)]
    )  # (7, 5, 3)
    stacked = wrap(many, anchors)
    assert stacked.length.shape == (7, 5)
    for k in range(7):
        for i, (f, v, r) in enumerate(pulleys):
            one = wrap(Pulleys(f, v, r), anchors[k, i][None])
            assert one.length[0] == stacked.length[k, i]
            assert np.array_equal(one.exit[0], stacked.exit[k, i])


@pytest.mark.parametrize(
    ("theta", "anchor"),
    [
        # R = 0.5, F at the origin, v = x, the pulley plane z = 0 with w = y, d = |B - P|
        (math.pi / 2, (0.5, 0.5 + 2.0, 0.0)),  # P = (R, R): leaves along +y, d = 2
        (math.pi, (-2.0, 1.0, 0.0)),  # P = (0, 2R): leaves along -x, d = 2
        (1.5 * math.pi, (-0.5, 0.5 - 0.25, 0.0)),  # P = (-R, R): leaves along -y, d = 0.25
    ],
)
def test_hand_built_wraps(theta: float, anchor: tuple[float, float, float]) -> None:
    radius = 0.5
    d = {math.pi / 2: 2.0, math.pi: 2.0, 1.5 * math.pi: 0.25}[theta]
    got = wrap(Pulleys(np.zeros(3), X, radius), np.array([anchor]))
    assert got.wrap_angle[0] == pytest.approx(theta, abs=1e-15)
    assert got.length[0] == pytest.approx(radius * theta + d, abs=1e-15)
    np.testing.assert_allclose(got.swivel[0], Y, atol=1e-15)
    np.testing.assert_allclose(got.centre[0], [0.0, radius, 0.0], atol=1e-15)


def test_wrap_vanishes_ahead_of_the_pulley_on_its_axis() -> None:
    # B 3 m ahead of F and 1e-9 m off the axis: the cable barely touches the pulley, the wrap
    # is ~1e-10 rad (never folded to ~2 pi) and the length is |B - F| to first order
    radius = 0.1
    got = wrap(Pulleys(np.zeros(3), X, radius), np.array([[3.0, 1e-9, 0.0]]))
    assert 0.0 < got.wrap_angle[0] < 1e-9
    assert got.length[0] == pytest.approx(3.0, abs=1e-15)


def test_wraps_beyond_pi_exactly_behind_f_within_the_diameter(rng: np.random.Generator) -> None:
    # theta > pi if and only if B is behind F (a < 0) and within 2 R of the swivel axis
    radius = 0.1
    pulley = Pulleys(np.zeros(3), X, radius)
    anchors = rng.normal(0.0, 0.3, (200_000, 1, 3))
    axis, clearance = singularity_distances(pulley, anchors)
    keep = (axis[:, 0] > 1e-9) & (clearance[:, 0] > 0.0)
    anchors = anchors[keep]
    beyond = wrap(pulley, anchors).wrap_angle[:, 0] > math.pi
    rule = (anchors[:, 0, 0] < 0.0) & (axis[keep, 0] < 2 * radius)
    assert np.array_equal(beyond, rule)
    assert 10_000 < np.sum(beyond) < np.sum(~beyond)


@pytest.mark.parametrize("theta", [1e-9, 1e-6, 1e-3])
def test_small_wraps_keep_their_relative_precision(theta: float) -> None:
    # B 1 cm past the exit point of a small wrap on a 1 m pulley (F at the origin, v = x,
    # w = y; 1 - cos written 2 sin^2 so that B's coordinates are exact to roundoff). The
    # wrap is R (a - d) + d p over |B - C|^2, and a - d is a difference of nearly equal
    # numbers here (a = 1e-2 + 1e-9 m, d = 1e-2 m at theta = 1e-9): taken as a subtraction
    # it costs the wrap a relative ~eps a / (R theta) (measured 5e-10 at theta = 1e-9 and
    # 4e-14 at 1e-6); written p (2R - p) / (a + d) it keeps the wrap to roundoff
    radius, d = 1.0, 0.01
    b = np.array(
        [
            radius * math.sin(theta) + d * math.cos(theta),
            2.0 * radius * math.sin(theta / 2) ** 2 + d * math.sin(theta),
            0.0,
        ]
    )
    got = wrap(Pulleys(np.zeros(3), X, radius), b[None])
    assert got.wrap_angle[0] == pytest.approx(theta, rel=1e-14, abs=0.0)


def test_swivel_angle_turns_the_reference_onto_the_plane(rng: np.random.Generator) -> None:
    # w = cos(gamma) w0 + sin(gamma) v x w0: the hinge angle that turns the pulley plane
    for _ in range(50):
        f, v, radius = random_pulley(rng)
        pulley = Pulleys(f, v, radius)
        got = wrap(pulley, random_anchor(rng, pulley)[None])
        gamma = got.swivel_angle[0]
        w0, vn = pulley.reference[0], pulley.cable_entry_vector[0]
        turned = math.cos(gamma) * w0 + math.sin(gamma) * np.cross(vn, w0)
        np.testing.assert_allclose(turned, got.swivel[0], atol=1e-15)
        assert abs(w0 @ vn) < 1e-15


# ---------------------------------------------------------------------- the acos form


def acos_wrap(got_centre: np.ndarray, f: np.ndarray, exit_point: np.ndarray, r: float) -> float:
    """The wrap as ``acos(n1 . n2)`` of the unit radii to F and to P: the form this module
    does not use."""
    n1 = (f - got_centre) / r
    n2 = (exit_point - got_centre) / r
    return math.acos(max(-1.0, min(1.0, float(n1 @ n2))))


def test_acos_form_folds_wraps_beyond_pi() -> None:
    # at theta = 3 pi / 2 the acos of the radii gives pi / 2: the length is short by pi R
    radius = 0.5
    f = np.zeros(3)
    got = wrap(Pulleys(f, X, radius), np.array([[-0.5, 0.25, 0.0]]))
    folded = acos_wrap(got.centre[0], f, got.exit[0], radius)
    assert got.wrap_angle[0] == pytest.approx(1.5 * math.pi, abs=1e-15)
    assert folded == pytest.approx(0.5 * math.pi, abs=1e-15)
    assert radius * (got.wrap_angle[0] - folded) == pytest.approx(math.pi * radius, abs=1e-14)


@pytest.mark.parametrize(("gap", "lost"), [(1e-6, 1e-5), (1e-7, 1e-3), (1e-8, 0.5)])
def test_acos_form_loses_digits_near_pi(gap: float, lost: float) -> None:
    # B built so that the wrap is pi - gap: P at that angle, B 2 m along the tangent. The dot
    # product of the radii, -cos(gap) = -1 + gap^2 / 2, is rounded to ~1e-16, which moves
    # acos by up to ~1e-16 / gap rad: more than ``lost`` times the gap itself (measured:
    # 4e-5, 1e-2 and all of it, where the length's error R times that reaches 5e-9 m). The
    # atan2 form returns the angle to the last bit.
    radius = 0.5
    f = np.zeros(3)
    theta = math.pi - gap
    p = point_on_circle(f, X, Y, radius, theta)
    b = p + 2.0 * (math.cos(theta) * X + math.sin(theta) * Y)
    got = wrap(Pulleys(f, X, radius), b[None])
    assert abs(float(got.wrap_angle[0]) - theta) <= 4.5e-16
    acos_error = abs(acos_wrap(got.centre[0], f, got.exit[0], radius) - theta)
    assert acos_error > lost * gap, f"acos error {acos_error:.1e} rad"


# ---------------------------------------------------------------------- the Jacobian


def random_rig(
    rng: np.random.Generator, n: int = 8
) -> tuple[Pulleys, np.ndarray, np.ndarray, np.ndarray]:
    """The n pulleys on the faces of a 2 m box pointing inwards, platform anchors within 0.2 m
    of G, a random pose near the centre: ``(pulleys, platform anchors, position, rotation)``."""
    f = rng.uniform(-1.0, 1.0, (n, 3))
    f /= np.max(np.abs(f), axis=1, keepdims=True)
    v = -f + rng.normal(0.0, 0.5, (n, 3))  # the cables arrive heading roughly inwards
    pulleys = Pulleys(f, v, rng.uniform(0.02, 0.2, n))
    e = rng.uniform(-0.2, 0.2, (n, 3))
    rv = rng.normal(size=3)
    rv *= rng.uniform(0.0, 0.5) / np.linalg.norm(rv)
    return pulleys, e, rng.uniform(-0.3, 0.3, 3), quat_to_matrix(rotvec_to_quat(rv))


def test_jacobian_matches_central_differences(rng: np.random.Generator) -> None:
    # 30 rigs x 8 cables; h = 1e-6 m / rad: truncation ~h^2 |l'''| ~ 1e-12 m, roundoff
    # ~1e-16 l / h ~ 1e-10 m, as in the point model's check; a missing or wrong term (the
    # arc's share, the swivel's, a sign) is O(1) relative
    h = 1e-6
    worst = 0.0
    for _ in range(30):
        pulleys, e, p, rot = random_rig(rng)
        jac = pulley_jacobian(pulley_cables(pulleys, e, p, rot))
        fd = np.empty_like(jac)
        for k in range(6):
            d = np.zeros(6)
            d[k] = h
            plus, minus = (
                pulley_cables(
                    pulleys, e, p + s * d[:3], quat_to_matrix(rotvec_to_quat(s * d[3:])) @ rot
                ).length
                for s in (1.0, -1.0)
            )
            fd[:, k] = (plus - minus) / (2 * h)
        worst = max(worst, float(np.max(np.abs(fd - jac)) / np.max(np.abs(jac))))
    assert worst < 1e-7, f"max relative Jacobian error {worst:.2e}"


def test_jacobian_matches_central_differences_over_the_whole_wrap(
    rng: np.random.Generator,
) -> None:
    # one cable per pulley, its anchor reached after a wrap drawn in (0, 2 pi) and kept
    # 0.05 R from the singular configurations (the derivatives of the length grow as the
    # clearance shrinks), the platform turned at random around it; the same step and bound
    # as above
    h = 1e-6
    worst = 0.0
    wraps = []
    for _ in range(200):
        f, v, radius = random_pulley(rng)
        pulley = Pulleys(f, v, radius)
        while True:
            b = anchor_after_wrap(rng, pulley)
            axis, clearance = singularity_distances(pulley, b[None])
            if min(axis[0], clearance[0]) > 0.05 * radius:
                break
        e = rng.uniform(-0.2, 0.2, (1, 3))
        rot = quat_to_matrix(rotvec_to_quat(rng.normal(size=3)))
        p = b - rot @ e[0]
        cables = pulley_cables(pulley, e, p, rot)
        wraps.append(float(cables.wrap.wrap_angle[0]))
        jac = pulley_jacobian(cables)
        fd = np.empty_like(jac)
        for k in range(6):
            d = np.zeros(6)
            d[k] = h
            plus, minus = (
                pulley_cables(
                    pulley, e, p + s * d[:3], quat_to_matrix(rotvec_to_quat(s * d[3:])) @ rot
                ).length
                for s in (1.0, -1.0)
            )
            fd[:, k] = (plus - minus) / (2 * h)
        worst = max(worst, float(np.max(np.abs(fd - jac)) / np.max(np.abs(jac))))
    assert worst < 1e-7, f"max relative Jacobian error {worst:.2e}"
    assert sum(theta > math.pi for theta in wraps) > 40  # 52 of the 200


def test_jacobian_stacked_over_poses(rng: np.random.Generator) -> None:
    pulleys, e, p, rot = random_rig(rng)
    positions = p + rng.uniform(-0.05, 0.05, (4, 3))
    rotations = np.array([quat_to_matrix(rotvec_to_quat(rng.normal(0, 0.1, 3))) @ rot] * 4)
    stacked = pulley_jacobian(pulley_cables(pulleys, e, positions, rotations))
    assert stacked.shape == (4, 8, 6)
    for k in range(4):
        one = pulley_jacobian(pulley_cables(pulleys, e, positions[k], rotations[k]))
        np.testing.assert_array_equal(one, stacked[k])


def test_length_rates_match_time_differences_and_the_jacobian(rng: np.random.Generator) -> None:
    # the pose moves at a constant twist, p(t) = p + t v_G, R(t) = exp(t [omega]x) R; central
    # differences in t with h = 1e-6 s: the same error budget as the Jacobian check
    h = 1e-6
    for _ in range(20):
        pulleys, e, p, rot = random_rig(rng)
        twist = np.concatenate([rng.normal(0, 0.5, 3), rng.normal(0, 1.0, 3)])
        cables = pulley_cables(pulleys, e, p, rot)
        rates = pulley_length_rates(cables, twist)
        plus, minus = (
            pulley_cables(
                pulleys, e, p + s * twist[:3], quat_to_matrix(rotvec_to_quat(s * twist[3:])) @ rot
            ).length
            for s in (h, -h)
        )
        fd = (plus - minus) / (2 * h)
        assert np.max(np.abs(fd - rates)) < 1e-7 * np.max(np.abs(rates))
        np.testing.assert_allclose(pulley_jacobian(cables) @ twist, rates, rtol=0, atol=1e-14)


# ---------------------------------------------------------------------- MuJoCo's own wrap

#: The straight segment into F, in pulley radii: short, so that the segment from the entry
#: site to the anchor crosses the pulley's circle and MuJoCo keeps the wrap (see
#: test_mujoco_straightens_a_wrap_beyond_pi_from_a_far_entry); the model is
#: bench.robots.pulley_wrap's.
ENTRY = 0.01


def test_mujoco_wraps_the_same_length(rng: np.random.Generator) -> None:
    # 20 pulleys x 50 platform poses, half the anchors around the pulley and half reached
    # after a wrap drawn in (0, 2 pi); the side site at the arc's midpoint picks MuJoCo's
    # wrap side. MuJoCo finds the tangents and the arc itself (its arc angle is an acos,
    # ~eps / sin(theta) rad off: under 1e-12 m here; measured 7e-15 m)
    worst = 0.0
    thetas = []
    for _ in range(20):
        f, v, radius = random_pulley(rng)
        pulley = Pulleys(f, v, radius)
        e = rng.uniform(-0.2, 0.2, 3)
        tendon = PulleyTendon(pulley, ENTRY * radius, e)
        for k in range(50):
            b = random_anchor(rng, pulley, margin=1e-2) if k % 2 else anchor_after_wrap(rng, pulley)
            got = wrap(pulley, b[None])
            theta = float(got.wrap_angle[0])
            rot = quat_to_matrix(rotvec_to_quat(rng.normal(size=3)))
            worst = max(worst, tendon.error(got, rot, theta / 2))
            thetas.append(theta)
    assert sum(theta > math.pi for theta in thetas) > 150  # 177 of the 1000
    assert max(thetas) > 1.75 * math.pi  # 1.87 pi
    assert min(thetas) < 0.05 * math.pi
    assert worst < 1e-9, f"MuJoCo's length differs by {worst:.2e} m"


def test_mujoco_straightens_a_wrap_beyond_pi_from_a_far_entry() -> None:
    # theta = 1.4 pi (R = 0.1 m, F at the origin, v = x, B in the plane z = 0, 3 cm past
    # the exit point). From an entry site 0.5 m behind F the straight segment to B passes
    # outside the pulley and MuJoCo drops the wrap: the tendon is that straight segment (two
    # path points, no wrap). From 1 mm behind F the segment to B crosses the pulley's circle
    # and MuJoCo wraps as the pulley does.
    radius = 0.1
    theta = 1.4 * math.pi
    p = point_on_circle(np.zeros(3), X, Y, radius, theta)
    b = p + 0.03 * (math.cos(theta) * X + math.sin(theta) * Y)
    pulley = Pulleys(np.zeros(3), X, radius)
    got = wrap(pulley, b[None])
    assert got.wrap_angle[0] == pytest.approx(theta, abs=1e-14)
    far = PulleyTendon(pulley, 0.5, np.zeros(3))
    length, points = far.length(got, np.eye(3), theta / 2)
    assert points == 2
    assert length == pytest.approx(float(np.linalg.norm(b + 0.5 * X)), abs=1e-15)
    near = PulleyTendon(pulley, ENTRY * radius, np.zeros(3))
    assert near.length(got, np.eye(3), theta / 2)[1] == 4
    assert near.error(got, np.eye(3), theta / 2) < 1e-9


@pytest.mark.slow
def test_mujoco_holds_every_wrap_from_a_short_entry() -> None:
    # the first table of docs/pulleys.md (python -m bench.robots.pulley_wrap): 2000 anchors after
    # wraps drawn in (0, 2 pi) on 20 pulleys, the side site at the arc's midpoint. Up to pi
    # every entry length holds every wrap; beyond pi an entry of 0.1 R or less holds every
    # one, longer entries lose more, and every wrap lost is a tendon MuJoCo left straight
    rows = entry_table()
    for row in rows:
        assert row.below[0] == row.below[1]
        assert row.beyond[0] + row.straight == row.beyond[1]
    assert [row.beyond[0] for row in rows if row.entry <= 0.1] == [589, 589]
    lost = [row.straight for row in rows]
    assert lost == sorted(lost)
    assert lost[-1] > 0.5 * rows[-1].beyond[1]  # 450 of 589 at a = 5 R


# ---------------------------------------------------------------------- refused input


def test_singular_configurations_refused_with_the_distance() -> None:
    radius = 0.1
    pulleys = Pulleys(np.zeros((3, 3)), np.tile(X, (3, 1)), radius)
    fine = np.array([[1.0, 1.0, 0.0], [0.5, 0.5, 0.5], [-1.0, 0.3, 0.0]])
    on_axis = fine.copy()
    on_axis[1] = [-2.0, 0.0, 0.0]  # behind F, on the swivel axis
    poses = np.stack([fine, on_axis])  # (2 poses, 3 cables, 3)
    axis, clearance = singularity_distances(pulleys, poses)
    assert axis[1, 1] == 0.0
    assert axis[0, 1] == pytest.approx(math.hypot(0.5, 0.5), abs=1e-15)
    with pytest.raises(CdrpmError, match=r"cable 1 at pose 1 .*swivel axis"):
        wrap(pulleys, poses)
    # on the circle (C = (0, R, 0)): clearance 0; inside it: clearance = |B - C| - R
    on_circle = fine.copy()
    on_circle[2] = [radius, radius, 0.0]
    inside = fine.copy()
    inside[2] = [0.0, 1.5 * radius, 0.0]
    _, clear = singularity_distances(pulleys, np.stack([on_circle, inside]))
    assert clear[0, 2] == pytest.approx(0.0, abs=1e-17)
    assert clear[1, 2] == pytest.approx(-0.5 * radius, abs=1e-16)
    for anchors in (on_circle, inside):
        with pytest.raises(CdrpmError, match=r"^cable 2 \(anchor B = .*inside its pulley's circle"):
            wrap(pulleys, anchors)
    assert clearance[0, 0] == pytest.approx(math.hypot(1.0, 1.0 - radius) - radius, abs=1e-15)


def test_pose_named_by_the_platform_cables(rng: np.random.Generator) -> None:
    pulleys, e, p, rot = random_rig(rng)
    positions = np.stack([p, pulleys.fixed_location[3] + 0.5 * pulleys.cable_entry_vector[3]])
    rotations = np.stack([rot, np.eye(3)])
    e = e.copy()
    e[3] = 0.0  # at the second pose, anchor 3 sits on its pulley's axis
    with pytest.raises(CdrpmError, match=r"^cable 3 at pose 1 .*swivel axis"):
        pulley_cables(pulleys, e, positions, rotations)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"pulley_radius": 0.0}, r"^pulley_radius of cable 0: must be a finite length > 0"),
        ({"pulley_radius": -0.1}, r"^pulley_radius of cable 0: must be"),
        ({"pulley_radius": [0.1, math.nan]}, r"^pulley_radius of cable 1: must be .*\(got nan\)$"),
        ({"pulley_radius": [0.1, 0.1, 0.1]}, r"^pulley_radius: expected shape \(2,\)"),
        ({"pulley_radius": "big"}, r"^pulley_radius: expected numbers"),
        ({"cable_entry_vector": [[1, 0, 0], [0, 0, 0]]}, r"^cable_entry_vector of cable 1: zero"),
        ({"cable_entry_vector": [[1, 0, 0], [math.inf, 0, 0]]}, r"^cable_entry_vector of cable 1"),
        ({"cable_entry_vector": [[1, 0, 0]]}, r"^cable_entry_vector: expected shape \(2, 3\)"),
        ({"fixed_location": [[0, 0, 0], [0, math.nan, 0]]}, r"^fixed_location of cable 1: not"),
        ({"fixed_location": [[0, 0], [0, 0]]}, r"^fixed_location: expected shape"),
    ],
)
def test_bad_pulleys_refused_naming_the_field(kwargs: dict[str, object], message: str) -> None:
    args: dict[str, object] = {
        "fixed_location": [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
        "cable_entry_vector": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        "pulley_radius": [0.1, 0.2],
    }
    args.update(kwargs)
    with pytest.raises(CdrpmError, match=message):
        Pulleys(**args)  # type: ignore[arg-type]


def test_platform_shapes_checked(rng: np.random.Generator) -> None:
    pulleys, e, p, rot = random_rig(rng)
    with pytest.raises(CdrpmError, match=r"^platform_anchors: expected shape \(8, 3\)"):
        pulley_cables(pulleys, e[:7], p, rot)
    with pytest.raises(CdrpmError, match=r"^position and rotation: expected shapes"):
        pulley_cables(pulleys, e, np.stack([p, p]), rot)


def test_entry_vectors_of_any_finite_size_are_normalised() -> None:
    # 1e300 squared overflows: the norm is taken after dividing by the largest component
    pulleys = Pulleys(np.zeros((2, 3)), [[1e300, 1e300, 0.0], [0.0, 1e-300, 0.0]], 0.1)
    np.testing.assert_allclose(
        pulleys.cable_entry_vector, [[2**-0.5, 2**-0.5, 0.0], [0.0, 1.0, 0.0]], atol=1e-16
    )


def test_non_finite_anchor_refused() -> None:
    pulleys = Pulleys(np.zeros(3), X, 0.1)
    with pytest.raises(CdrpmError, match=r"^cable 0 \(anchor B = \(nan.*not finite"):
        wrap(pulleys, np.array([[math.nan, 1.0, 0.0]]))
