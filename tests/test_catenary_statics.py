"""Static poses with catenary cables: the weightless limit, round trips, figures, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import root

from cdrpm_ref import CdrpmError, Robot
from cdrpm_ref.rigid.force_distribution import distribute_at_pose
from cdrpm_ref.rotation import quat_to_matrix, rotvec_to_quat
from cdrpm_ref.sag.statics import (
    distribute_with_sag,
    forces_at_tensions,
    forward_statics,
    platform_frequencies,
    string_mode_frequencies,
)

G = 9.81  # [m/s^2]
EA = 1e5  # [N]


def straight_elastic_statics(robot: Robot, lengths: np.ndarray) -> np.ndarray:
    """(6,) pose [position m; rotation vector rad] of the platform on weightless elastic
    cables, each pulling EA / l (L - l) along its chord (zero when slack): written here from
    the definition, with SciPy's root finder and finite-difference Jacobian, independently of
    the catenary code."""

    def balance(x: np.ndarray) -> np.ndarray:
        rot = quat_to_matrix(rotvec_to_quat(x[3:]))
        arms = robot.platform_anchors @ rot.T
        s = x[:3] + arms - robot.frame_anchors
        length = np.linalg.norm(s, axis=1)
        tension = EA / lengths * np.maximum(length - lengths, 0.0)
        f = -tension[:, None] * s / length[:, None]
        force = f.sum(axis=0) + [0.0, 0.0, -robot.mass * G]
        return np.concatenate([force, np.cross(arms, f).sum(axis=0)])

    sol = root(balance, np.zeros(6), method="hybr", options={"xtol": 1e-13})
    # forces of ~100 N balanced to round-off of the sums (1e-12 N) with margin
    assert np.max(np.abs(balance(sol.x))) < 1e-9, sol.message
    return sol.x


def pose_vector(statics) -> np.ndarray:  # type: ignore[no-untyped-def]
    from scipy.spatial.transform import Rotation

    return np.concatenate([statics.position, Rotation.from_matrix(statics.rotation).as_rotvec()])


@pytest.mark.parametrize(
    ("pairing", "z_expected"),
    # equilibrium heights from a separate implementation (winches at L / (1 + 100 / EA),
    # rho = 0), printed to 6 significant digits
    [("crossed", -6.73768e-4), ("plain", -8.99542e-4)],
)
def test_weightless_preset_matches_separate_implementation(pairing: str, z_expected: float) -> None:
    robot = Robot.kntu_cdrpm(pairing, cable_density=0.0)
    lengths = robot.cable_lengths(np.zeros(3), np.eye(3)) / (1.0 + 100.0 / EA)
    s = forward_statics(robot, lengths, EA)
    # 6 digits printed: half a unit of the last, 5e-10 m
    assert s.position[2] == pytest.approx(z_expected, abs=6e-10)
    np.testing.assert_allclose(s.position[:2], 0.0, atol=1e-15)
    if pairing == "crossed":
        # 113.1805 and 86.8258 N alternating, 7 digits printed
        np.testing.assert_allclose(s.tensions_a[::2], 113.1805, atol=6e-5)
        np.testing.assert_allclose(s.tensions_a[1::2], 86.8258, atol=6e-5)


def test_forward_statics_tends_to_straight_elastic_statics(rng: np.random.Generator) -> None:
    robot = Robot.kntu_cdrpm()
    # lengths for a tilted, shifted pose, about 100 N of stretch in each cable
    rot = quat_to_matrix(rotvec_to_quat([0.05, -0.03, 0.02]))
    lengths = robot.cable_lengths(np.array([0.1, -0.2, 0.05]), rot) / (1.0 + 100.0 / EA)
    lengths *= 1.0 + rng.uniform(-2e-4, 2e-4, size=lengths.size)
    straight = straight_elastic_statics(robot, lengths)
    gaps = []
    for rho in (1e-3, 1e-5, 1e-7):
        s = forward_statics(robot.replace(cable_density=rho), lengths, EA)
        gaps.append(float(np.max(np.abs(pose_vector(s) - straight))))
    # the sag's effect on the pose is linear in the weight for small rho: each factor of 100
    # in rho divides the gap by 100 (to 1 %), down to ~1e-10 at rho = 1e-7 [m or rad]
    assert gaps[0] / gaps[1] == pytest.approx(100.0, rel=0.01), gaps
    assert gaps[1] / gaps[2] == pytest.approx(100.0, rel=0.01), gaps
    assert gaps[2] < 1e-9, gaps
    exact = forward_statics(robot.replace(cable_density=0.0), lengths, EA)
    # rho = 0 exactly: the same equilibrium to the root finders' tolerances (1e-13 m)
    np.testing.assert_allclose(pose_vector(exact), straight, rtol=0, atol=1e-12)


def test_distribution_with_sag_holds_the_pose() -> None:
    robot = Robot.kntu_cdrpm(cable_density=0.05)  # a heavy cable, 0.49 N/m
    position = np.array([0.1, -0.2, 0.05])
    rot = quat_to_matrix(rotvec_to_quat([0.05, -0.03, 0.02]))
    d = distribute_with_sag(robot, position, rot, EA, pretension=100.0)
    assert np.all(d.tensions_a >= robot.tension_min)
    assert np.all(d.tensions_a <= robot.tension_max)
    # the winches holding those lengths keep the platform there (round trip through the
    # forward statics): to the distribution's 1e-6 N wrench tolerance over a stiffness of
    # about 1e5 N/m, 1e-10 m, with margin
    back = forward_statics(
        robot, d.unstretched_lengths, EA, guess_position=position, guess_rotation=rot
    )
    np.testing.assert_allclose(back.position, position, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.rotation, rot, rtol=0, atol=1e-9)
    # the platform's weight held: the cables' forces at B sum to (0, 0, M g)
    np.testing.assert_allclose(d.force_b.sum(axis=0), [0.0, 0.0, robot.mass * G], atol=1e-6)


def test_forces_at_tensions_tend_to_the_straight_wrench() -> None:
    robot = Robot.kntu_cdrpm()
    position, rot = np.array([0.1, 0.1, -0.1]), quat_to_matrix(rotvec_to_quat([0.1, 0, 0]))
    tensions = np.linspace(50.0, 120.0, robot.n_cables)
    straight = robot.structure_matrix(position, rot) @ tensions
    gaps = []
    for rho in (1e-4, 1e-6):
        wrench, s = forces_at_tensions(
            robot.replace(cable_density=rho), position, rot, tensions, EA
        )
        # the drives' tensions are met at A, to the inverse's round-off (1e-9 N)
        np.testing.assert_allclose(s.tensions_a, tensions, rtol=0, atol=1e-9)
        gaps.append(float(np.max(np.abs(wrench - straight))))
    # the weight's effect on the wrench is linear in rho: 100 times smaller, to 1 %
    assert gaps[0] / gaps[1] == pytest.approx(100.0, rel=0.01), gaps


def test_forces_at_tensions_started_from_a_nearby_pose_are_the_same() -> None:
    # what a closed loop passes each period: the last period's statics as the start
    robot = Robot.kntu_cdrpm().replace(cable_density=0.05)
    position, rot = np.array([0.1, 0.1, -0.1]), quat_to_matrix(rotvec_to_quat([0.1, 0, 0]))
    tensions = np.linspace(50.0, 120.0, robot.n_cables)
    _, before = forces_at_tensions(robot, position, rot, tensions, EA)
    moved, more = position + [2e-4, -1e-4, 3e-4], tensions * 1.002
    cold_wrench, cold = forces_at_tensions(robot, moved, rot, more, EA)
    warm_wrench, warm = forces_at_tensions(robot, moved, rot, more, EA, near=before)
    np.testing.assert_allclose(warm_wrench, cold_wrench, rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(warm.unstretched_lengths, cold.unstretched_lengths, rtol=1e-14)
    np.testing.assert_allclose(warm.force_a, cold.force_a, rtol=1e-11, atol=1e-9)


def test_distribution_with_sag_tends_to_straight_distribution() -> None:
    robot = Robot.kntu_cdrpm(cable_density=1e-9)
    position, rot = np.array([0.1, 0.1, -0.1]), np.eye(3)
    d = distribute_with_sag(robot, position, rot, EA, pretension=100.0)
    straight = distribute_at_pose(
        robot, position, rot, [0, 0, robot.mass * G, 0, 0, 0], pretension=100.0
    )
    # the weight 1e-8 N/m of a 2.4 m cable shifts the tensions by ~1e-8 N
    np.testing.assert_allclose(d.tensions_a, straight.tensions, rtol=0, atol=1e-6)


def test_platform_frequencies_match_separate_implementation() -> None:
    robot = Robot.kntu_cdrpm(cable_density=0.0)
    lengths = robot.cable_lengths(np.zeros(3), np.eye(3)) / (1.0 + 100.0 / EA)
    s = forward_statics(robot, lengths, EA)
    # a separate implementation linearised the equations of motion by finite differences
    # about the same equilibrium; 6 significant digits printed, so 1e-4 Hz
    expected = [15.7306, 19.2043, 23.1801, 33.1200, 42.8802, 64.5212]
    np.testing.assert_allclose(platform_frequencies(robot, s, EA), expected, rtol=0, atol=1e-4)


def test_string_modes_of_the_preset() -> None:
    robot = Robot.kntu_cdrpm()
    lengths = robot.cable_lengths(np.zeros(3), np.eye(3)) / (1.0 + 100.0 / EA)
    s = forward_statics(robot, lengths, EA)
    f = string_mode_frequencies(robot, s)
    chord = robot.cable_lengths(s.position, s.rotation)
    mean = 0.5 * (s.tensions_a + s.tensions_b)
    np.testing.assert_allclose(f, np.sqrt(mean / 0.007) / (2 * chord), rtol=1e-15)
    # about 100 N on 7 g/m over 2.37 m: near 25 Hz, inside the platform's 15-65 Hz modes
    assert np.all((f > 20.0) & (f < 35.0))
    assert np.all(np.isinf(string_mode_frequencies(robot.replace(cable_density=0.0), s)))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"ea": -1.0}, "ea"),
        ({"ea": [1e5] * 3}, "ea"),
        ({"gravity": [0.0, 1.0, -9.81]}, "gravity"),
        ({"gravity": -9.81}, "gravity"),
        ({"unstretched_lengths": np.zeros(8)}, "unstretched_lengths"),
        ({"wrench": [0.0] * 5}, "wrench"),
    ],
)
def test_bad_input_names_the_argument(kwargs: dict[str, object], field: str) -> None:
    robot = Robot.kntu_cdrpm()
    args: dict[str, object] = dict(
        unstretched_lengths=robot.cable_lengths(np.zeros(3), np.eye(3)) * 0.999, ea=EA
    )
    args.update(kwargs)
    with pytest.raises(CdrpmError, match=f"^{field}: "):
        forward_statics(robot, **args)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("position", "rotation", "field"),
    [([np.inf, 0.0, 0.0], np.eye(3), "position"), ([0.0, 0.0], np.eye(3), "position"),
     ([0.0, 0.0, 0.0], np.full((3, 3), np.nan), "rotation")],
)  # fmt: skip
def test_forces_at_tensions_name_a_bad_pose(
    position: list[float], rotation: np.ndarray, field: str
) -> None:
    robot = Robot.kntu_cdrpm()
    with pytest.raises(CdrpmError, match=f"^{field}: "):
        forces_at_tensions(robot, np.array(position), rotation, np.full(8, 100.0), EA)


def test_the_cables_weight_load_on_the_preset() -> None:
    """The load the paper neglects: at the centre with 100 N at every drive, each catenary
    pulls the platform by the taut-cable prediction ``-(W/2) (e_z + t_z t)`` beyond its chord
    force (W = rho g L the cable's weight, t the chord's unit vector A -> B: half the weight
    across the chord, and the tension's drop w L t_z along it), about 0.099 N down each and
    0.79 N for the eight. Tolerance 3e-4 N: the prediction is first order in the sag ratio
    w L / T = 1.6e-3, so its error is ~W/2 x 2e-3 ~ 2e-4 N (a missing t_z^2 term would be off
    by 0.018 N)."""
    robot = Robot.kntu_cdrpm()
    tau = np.full(robot.n_cables, 100.0)
    wrench, s = forces_at_tensions(robot, np.zeros(3), np.eye(3), tau, EA)
    geo = robot.geometry(np.zeros(3), np.eye(3))
    weight = robot.cable_density * G * s.unstretched_lengths
    want = -(weight / 2)[:, None] * (np.array([0.0, 0.0, 1.0]) + geo.u[:, 2:3] * geo.u)
    np.testing.assert_allclose(s.force_b + tau[:, None] * geo.u, want, rtol=0, atol=3e-4)
    assert -wrench[2] == pytest.approx(-want[:, 2].sum(), abs=8 * 3e-4)
    # no net moment by symmetry, to the catenary solver's round-off (1e-9 N m)
    np.testing.assert_allclose(wrench[3:], 0.0, atol=1e-9)
