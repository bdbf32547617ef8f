"""The report's section per library robot (``bench/report/sections/robots.py``) and the
open loop's ``statics`` entry it reads (``bench/cases/open_loop.py``).

The page test builds the HTML (no PDF) from the committed summaries of every robot's scenarios,
each figure the section prints overwritten with a value of its own (so that a section reading
the wrong field prints a number the test does not find), one robot's PD run removed and one
summary without the ``statics`` entry; MuJoCo is replaced by a one-pixel PNG there. The
drawing test draws one robot with MuJoCo for real from a run of its static balance (two child
processes: the header's picture and the robot's, about 6 s).
"""

from __future__ import annotations

import base64
import io
import json
import re
import shutil
from html import unescape
from pathlib import Path
from typing import Any

import matplotlib.image
import numpy as np
import pytest

from bench.report import page
from bench.report.build import build_context, render_html
from bench.report.cells import fmt
from bench.report.load import collect
from bench.report.sections.robots import robot_folders, scenario_ids

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "reports" / "results"
#: A one-pixel PNG, standing in for MuJoCo's pictures.
PIXEL = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk+M9QDwADhgGAWjR9awAAAABJRU5ErkJggg=="
)


def _page(results: Path) -> str:
    """The report page of the results, MuJoCo's pictures replaced by one pixel."""
    patch = pytest.MonkeyPatch()
    patch.setattr(page, "render", lambda name, robot, scene, views: [PIXEL] * len(views))
    try:
        return render_html(build_context(collect([results])))
    finally:
        patch.undo()


def _section(html: str, name: str) -> str:
    start = html.index(f'id="robot-{name}"')
    return unescape(html[start : html.index("</section>", start)])


def _row(section: str, what: str) -> str:
    start = section.index(f'<td data-label="what">{what}')
    return section[start : section.index("</tr>", start)]


def _statics(k: int, held: bool = True) -> dict[str, Any]:
    """A ``statics`` entry in the runner's layout, every number its own (k: the robot)."""
    return {
        "tensions_N": [11.0 + k, 12.5 + k, 13.0 + k, 14.0 + k, 15.0 + k, 16.0 + k],
        "tension_min_N": [0.25] * 6,
        "tension_max_N": [777.0 + k] * 6,
        "limit_margin_N": 10.75 + k,
        "within_limits": True,
        "start_force_N": 3.21e-13 * (k + 1),
        "start_moment_N_m": 6.54e-14 * (k + 1),
        "held_at_start": held,
        "equilibrium": {
            "found": True,
            "iterations": 2,
            "position_m": [0.125, -0.375, 1.0625 + k],
            "rotation_vector_rad": [0.0, 0.0, 0.0],
            "distance_from_start_m": 0.00421 * (k + 1),
            "rotation_from_start_rad": 0.0,
            "eigenvalues_per_s2": [-1.5 - k, 2.25, 3.75, 4.125, 5.875, 6.0625 + k],
            "eigenvalues_imag_max_per_s2": 0.0,
            "frequencies_hz": [None, 0.2387, 0.3082, 0.3232, 0.3858, 0.3919],
            "stable": False,
        },
    }


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict[str, dict[str, Any]]]:
    """The HTML of the robots' summaries (see the module docstring) and those summaries."""
    results = tmp_path_factory.mktemp("robots") / "results"
    folders = robot_folders()
    written: dict[str, dict[str, Any]] = {}
    for k, folder in enumerate(folders):
        for part, sid in scenario_ids(folder.name).items():
            if folder.name == "segesta" and part == "pd_circle":
                continue  # not run
            summary = json.loads((COMMITTED / sid / "summary.json").read_text())
            summary["path"] = "moved"  # the report loads no scenario file
            if part == "static_balance":  # cogiro's as written before the entry existed
                summary["statics"] = _statics(k)
                if folder.name == "cogiro":
                    del summary["statics"]
            if part == "free_vibration":
                summary["statics"] = _statics(k + 20, held=False)
            if part == "pd_circle":
                for e, t in enumerate(summary["tracking"].values()):
                    t["max_tracking_position_error_m"] = 1.11e-6 * (k + 1) + 1e-8 * e
                    t["max_tracking_orientation_error_rad"] = 2.22e-7 * (k + 1) + 1e-9 * e
            if part.startswith("workspace"):
                box = part == "workspace_box"
                summary["volume_fraction"] = {
                    "wrench_feasible": [0.0123 * (k + 1) + 0.5 * box],
                    "wrench_closure": [0.0456],
                    "static": [0.0789 + 0.01 * k],
                }
            if part == "cable_effects":
                summary["effects"]["sag"]["dynamic_position_m"] = 7.77e-6 * (k + 1)
            (results / sid).mkdir(parents=True)
            (results / sid / "summary.json").write_text(json.dumps(summary))
            written[sid] = summary
    html = _page(results)
    return html, written


def test_every_robot_has_its_section_with_its_picture(
    built: tuple[str, dict[str, dict[str, Any]]],
) -> None:
    html, _ = built
    folders = robot_folders()
    assert {f.name for f in folders} >= {
        "kntu_cdrpm", "acrobot", "caroca", "cogiro", "ipanema_1", "ipanema_2", "segesta",
    }  # fmt: skip
    for folder in folders:
        section = _section(html, folder.name)
        assert re.search(r'<figure>\s*<img src="data:image/png;base64,', section), folder.name
        assert f'href="#robot-{folder.name}"' in html, "listed in the contents"
    assert "CASPR" in _section(html, "caroca")
    assert "Table I" in _section(html, "kntu_cdrpm")


def test_each_figure_is_the_summarys_own(built: tuple[str, dict[str, dict[str, Any]]]) -> None:
    """Every printed figure equals the field it stands for, robot by robot."""
    html, summaries = built
    for folder in robot_folders():
        name = folder.name
        ids = scenario_ids(name)
        section = _section(html, name)
        st = summaries[ids["static_balance"]].get("statics")
        row = _row(section, "tensions at home")
        if st is None:
            assert "not stored in this summary" in row
        else:
            tau = st["tensions_N"]
            assert f"{fmt(min(tau), '', 3)} to {fmt(max(tau), 'N', 3)}" in row, name
            assert f"margin {fmt(st['limit_margin_N'], 'N', 3)}" in row
            assert fmt(st["start_force_N"], "N", 3) in row
            assert ">PASS<" in row
        eq = summaries[ids["free_vibration"]]["statics"]["equilibrium"]
        row = _row(section, "equilibrium under constant tensions")
        shown = ", ".join(fmt(v, "", 3) for v in eq["eigenvalues_per_s2"])
        assert f"eigenvalues of M⁻¹K {shown} s⁻²" in row, name
        assert fmt(eq["distance_from_start_m"], "m", 3) in row
        assert "unstable" in row
        assert "0.2387" in row, "the frequencies"
        if name == "segesta":
            assert "not run" in _row(section, "PD circle: tracking error")
        else:
            track = summaries[ids["pd_circle"]]["tracking"]
            row = _row(section, "PD circle: tracking error")
            for engine, t in track.items():
                want = f"{engine} {fmt(t['max_tracking_position_error_m'], 'm', 3)}, "
                assert want + fmt(t["max_tracking_orientation_error_rad"], "rad", 3) in row
        for part, what in (("workspace_gravity", "gravity alone"), ("workspace_box", "wrench")):
            fractions = summaries[ids[part]]["volume_fraction"]
            row = _row(section, f"workspace, {what}")
            for criterion, values in fractions.items():
                assert f"{criterion} {fmt(100 * values[0], '', 3)}%" in row, (name, part)
        sag = summaries[ids["cable_effects"]]["effects"]["sag"]["dynamic_position_m"]
        assert f"sag {fmt(sag, 'm', 3)}" in _row(section, "cable effects")


def test_a_robot_without_results_reads_not_run(tmp_path: Path) -> None:
    """Only the preset's PD run: the other robots' sections say so, with no picture."""
    results = tmp_path / "results"
    shutil.copytree(COMMITTED / "pd.circle_xy", results / "pd.circle_xy")
    html = _page(results)
    caroca = _section(html, "caroca")
    assert "Not run: none of caroca's scenarios" in caroca
    assert "<img" not in caroca
    kntu = _section(html, "kntu_cdrpm")
    assert "<img" in kntu
    assert "not run" in _row(kntu, "tensions at home")


@pytest.mark.slow
def test_the_open_loop_stores_its_statics_and_the_section_draws_the_robot(
    tmp_path: Path,
) -> None:
    """A run of acrobot's static balance (shortened) stores its tensions within the limits,
    held at home, and the equilibrium there; built with MuJoCo drawing for real, its section
    shows a picture with something in it and the run's own tension range."""
    from bench.runner.run import run_scenario
    from bench.scenario import load_scenario

    src = ROOT / "bench" / "scenarios" / "library" / "acrobot" / "static_balance.toml"
    text = src.read_text().replace('file = "../../../models/', f'file = "{ROOT}/bench/models/')
    text = re.sub(r"(?m)^duration = .*$", "duration = 0.02", text)
    text = re.sub(r"(?m)^compare_until = .*$", "compare_until = 0.02", text)
    path = tmp_path / "scenarios" / "library" / "acrobot" / "static_balance.toml"
    path.parent.mkdir(parents=True)
    path.write_text(text)
    scenario = load_scenario(path)
    summary = run_scenario(scenario, tmp_path / "results", engines=["reference"])
    st = summary["statics"]
    assert scenario.tensions is not None
    assert st["tensions_N"] == scenario.tensions.tolist()
    assert st["within_limits"]
    assert st["held_at_start"]
    eq = st["equilibrium"]
    assert eq["found"]
    assert eq["distance_from_start_m"] < 1e-12
    assert len(eq["eigenvalues_per_s2"]) == 6
    html = render_html(build_context(collect([tmp_path / "results"])))
    section = _section(html, "acrobot")
    match = re.search(r'<figure>\s*<img src="data:image/png;base64,([^"]+)"', section)
    assert match is not None, "no picture drawn"
    pixels = matplotlib.image.imread(io.BytesIO(base64.b64decode(match.group(1))), format="png")
    assert pixels.shape[:2] == (360, 640)
    assert float(np.ptp(pixels[..., :3])) > 0.3, "a blank picture"
    tau = st["tensions_N"]
    assert f"{fmt(min(tau), '', 3)} to {fmt(max(tau), 'N', 3)}" in _row(section, "tensions")


def test_the_equilibrium_is_the_papers_z0_on_the_crossed_preset() -> None:
    """Fig. 4's 100 N on the crossed preset under gravity: the statics find the equilibrium
    z0 = -0.18526648 m that the reference demo gives (to 1e-8 m, its printed digits) and its
    unstable rotation, eigenvalue -65.05 s^-2 (the scenario's description)."""
    from bench.cases.open_loop import statics
    from bench.scenario import load_scenario

    scenario = load_scenario(
        ROOT / "bench" / "scenarios" / "open_loop" / "free_vibration_crossed.toml"
    )
    st = statics(scenario)
    assert not st["held_at_start"]
    assert st["start_force_N"] == pytest.approx(5.0 * 9.81, rel=1e-12)
    eq = st["equilibrium"]
    assert eq["position_m"][2] == pytest.approx(-0.18526648, abs=1e-8)
    assert eq["eigenvalues_per_s2"][0] == pytest.approx(-65.05, abs=0.005)
    assert not eq["stable"]
    assert eq["frequencies_hz"][0] is None
    assert eq["frequencies_hz"][1] == pytest.approx(
        np.sqrt(eq["eigenvalues_per_s2"][1]) / (2 * np.pi), rel=1e-15
    )
