"""The schema's defaults relative to the robot (``bench/scenario/defaults.py``,
``docs/scenarios.md``): the KNTU preset's numbers exactly on the preset, the documented powers
of the scale factor on a scaled robot, and default gains that hold a library robot's PD loop.

Tolerances: on the preset the defaults are compared exactly (the ratios are 1.0 by
construction). On the scaled robot the eigenvalues come from a 6 x 6 symmetric-definite
eigenproblem whose inputs scale exactly (powers of 2), so the gains match s^3 times the
preset's to roundoff, 1e-12 relative; lengths are a norm of exactly scaled coordinates, 1e-15.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from bench.scenario import DEFAULT_RADII, ScenarioError, load_scenario
from bench.scenario.defaults import pd_gains, position_tolerance, radii
from cdrpm_ref import Robot

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ROOT / "bench" / "scenarios" / "library"

#: A PD scenario that sets no gain and no tolerance, on a robot given in full.
PD = """
kind = "pd"
description = "defaults"
engines = ["reference"]
[robot]
{robot}
[pd]
pretension = 100.0
[trajectory]
centre = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[time]
duration = 0.01
"""


def _robot_table(robot: Robot) -> str:
    def rows(a: np.ndarray) -> str:
        return "[" + ", ".join("[" + ", ".join(repr(float(x)) for x in r) + "]" for r in a) + "]"

    return "\n".join(
        [
            f"frame_anchors = {rows(robot.frame_anchors)}",
            f"platform_anchors = {rows(robot.platform_anchors)}",
            f"mass = {robot.mass!r}",
            f"inertia = {rows(robot.inertia)}",
            f"tension_max = {float(robot.tension_max[0])!r}",
        ]
    )


def _scaled(s: float) -> Robot:
    """The preset scaled by s in length at the same density: anchors x s, mass x s^3,
    inertia x s^5 (cable density left out: it plays no part in the defaults)."""
    k = Robot.kntu_cdrpm(cable_density=0.0)
    return k.replace(
        frame_anchors=k.frame_anchors * s,
        platform_anchors=k.platform_anchors * s,
        mass=k.mass * s**3,
        inertia=k.inertia * s**5,
        tension_max=5000.0 * s**3,
    )


def test_the_presets_defaults_are_the_numbers_it_always_had(tmp_path: Path) -> None:
    """3.5e4 N/m, 300 N s/m, 1e-8 m and 1e-8 rad, the 1-2-5 radii: exactly, with or without
    cable density, from the preset or from its robot file, directly and through a file."""
    loaded = load_scenario(ROOT / "bench" / "scenarios" / "pd" / "circle_xy.toml").robot
    for robot in (Robot.kntu_cdrpm(), Robot.kntu_cdrpm(cable_density=0.0), loaded):
        assert pd_gains(robot) == (3.5e4, 300.0)
        assert position_tolerance(robot) == 1e-8
        assert radii(robot, "fixed").tolist() == list(DEFAULT_RADII)
        assert radii(robot, "moving").tolist() == list(DEFAULT_RADII)
    file = tmp_path / "robot.toml"
    file.write_text((ROOT / "bench" / "models" / "kntu_cdrpm" / "robot.toml").read_text())
    text = PD.format(robot='file = "robot.toml"') + "[tolerance]\n"
    s = load_scenario(_write(tmp_path, text.replace('kind = "pd"', 'kind = "tolerance"')))
    assert s.pd is not None
    assert s.tolerance is not None
    assert (s.pd.kp, s.pd.kd) == (3.5e4, 300.0)
    assert (s.comparison.position_tolerance, s.comparison.orientation_tolerance) == (1e-8, 1e-8)
    assert s.tolerance.radii_fixed.tolist() == list(DEFAULT_RADII)
    assert s.tolerance.radii_moving.tolist() == list(DEFAULT_RADII)


@pytest.mark.parametrize("s", [2.0, 0.25])
def test_a_scaled_robot_gets_the_documented_scaled_defaults(s: float, tmp_path: Path) -> None:
    """Length x s at the same density: kp and kd x s^3, position tolerance and radii x s,
    orientation tolerance unchanged; read through a scenario file."""
    robot = _scaled(s)
    text = PD.format(robot=_robot_table(robot)).replace("pretension = 100.0", "")
    text = text.replace('kind = "pd"', 'kind = "tolerance"') + "[tolerance]\n"
    text = text.replace("[pd]\n", f"[pd]\npretension = {100.0 * s**3!r}\n")
    scenario = load_scenario(_write(tmp_path, text))
    assert scenario.pd is not None
    assert scenario.tolerance is not None
    assert scenario.pd.kp == pytest.approx(3.5e4 * s**3, rel=1e-12)
    assert scenario.pd.kd == pytest.approx(300.0 * s**3, rel=1e-12)
    assert scenario.comparison.position_tolerance == pytest.approx(1e-8 * s, rel=1e-15)
    assert scenario.comparison.orientation_tolerance == 1e-8
    want = np.array(DEFAULT_RADII) * s
    np.testing.assert_allclose(scenario.tolerance.radii_fixed, want, rtol=1e-15, atol=0)
    np.testing.assert_allclose(scenario.tolerance.radii_moving, want, rtol=1e-15, atol=0)


def test_frame_and_platform_scale_their_own_radii() -> None:
    """radii_fixed follow the frame alone, radii_moving the platform alone."""
    k = Robot.kntu_cdrpm()
    wide = k.replace(frame_anchors=k.frame_anchors * 3.0)
    np.testing.assert_allclose(radii(wide, "fixed"), np.array(DEFAULT_RADII) * 3.0, rtol=1e-15)
    assert radii(wide, "moving").tolist() == list(DEFAULT_RADII)
    assert position_tolerance(wide) == pytest.approx(3e-8, rel=1e-15)


def test_no_default_kp_where_the_jacobian_is_rank_deficient(tmp_path: Path) -> None:
    """The plain pairing has rank 5 at the centre: lambda_min = 0, no default kp."""
    text = PD.format(robot='preset = "kntu_cdrpm"\npairing = "plain"')
    with pytest.raises(ScenarioError, match=r"case.toml: pd.kp: missing, and no default"):
        load_scenario(_write(tmp_path, text))


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "case.toml"
    path.write_text(text)
    return path


def test_a_library_pd_scenario_without_gains_runs_stably_on_the_defaults(
    tmp_path: Path,
) -> None:
    """The shipped ``library.ipanema_1.pd_circle`` gives no gain: on the defaults, its first
    0.2 s on Pinocchio track the circle to within the paper's 0.1 mm and 0.05 degree with no
    tension clipped (an unstable default would grow e-fold in milliseconds at 1 kHz)."""
    from bench.runner.run import run_scenario

    shipped = LIBRARY / "ipanema_1" / "pd_circle.toml"
    text = shipped.read_text()
    pd_table = text[text.index("[pd]") : text.index("[time]")]
    assert re.search(r"(?m)^k[pd] *=", pd_table) is None, "the file sets a gain"
    short = tmp_path / "scenarios" / "library" / "ipanema_1" / "pd_circle.toml"
    short.parent.mkdir(parents=True)
    models = ROOT / "bench" / "models"
    text = text.replace('file = "../../../models/', f'file = "{models}/')
    short.write_text(re.sub(r"(?m)^duration = .*$", "duration = 0.2", text))
    scenario = load_scenario(short)
    assert scenario.pd is not None
    assert (scenario.pd.kp, scenario.pd.kd) == pd_gains(scenario.robot)
    summary = run_scenario(scenario, tmp_path / "results", engines=["pinocchio"])
    track = summary["tracking"]["pinocchio"]
    assert summary["engines"]["pinocchio"]["clips"] == 0
    assert track["max_tracking_position_error_m"] < 1e-4
    assert track["max_tracking_orientation_error_rad"] < np.radians(0.05)
