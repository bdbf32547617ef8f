"""The report as a person sees it: built from small stored results, opened in headless
Chromium (no console error, no request but its own file, every figure loaded, nothing wider
than a phone's screen), and its PDF read back as text (every scenario's name and verdict).
The repository's committed results (``reports/results``, ``reports/perf``) are also built into
a report in a temporary folder, whose PDF text must hold no printed container and must show
every performance ratio, target and median of ``perf.json``.

The results are made here by the runner on shortened copies of shipped scenarios (0.3 s open
loop, 0.2 s closed loop), plus small synthetic side files (the demo's figures, a tolerance
study's curves) in the layouts the report reads and the committed ``perf.json``; one scenario
is copied with a failing comparison so that a FAIL must show. Chromium, pdftotext and the websocket
client come from ``make test`` (its ``system-deps`` target and the ``test`` extra); without
them the browser tests skip locally and fail in CI.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from console import in_process

from bench.cli import main, write_main_job
from bench.report.build import build_report
from bench.report.cells import cell, check_text, commit_text, seconds, table, value_text
from bench.report.chromium import command, find_chromium
from bench.report.load import Inputs, ReportError, collect
from bench.report.page import Report
from bench.report.sections.fig6 import fig6
from bench.report.sections.header import main_job_text, result_commits
from bench.report.sections.perf import parse_target, perf
from bench.report.tolerance import normalise_curves
from bench.scenario import SCENARIO_ROOT
from bench.store.results import MAIN_JOB_FILE, read_cable_inertia, read_run

#: The repository's committed results (``make report``), read by the report tests only.
COMMITTED = Path(__file__).resolve().parents[1] / "reports"

#: The installed console script.
CONSOLE = Path(sys.executable).parent / "cdrpm-bench"

#: Printed containers in PDF text: a brace or bracket opening a quoted key or a nested
#: container, or a quoted key and its colon (``'median_s': ``) where a line broke the brace
#: off. (A vector in prose, ``force [3, -4, 2] N`` in a scenario's description, is not one.)
SERIALISED = re.compile(r"[\[{(]\s*['\"\[{]|['\"]\w+['\"]:\s")

#: Time units of the report's durations, in s.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "µs": 1e-6, "ns": 1e-9}

#: A phone's CSS width [px]: the page must not scroll sideways at it.
NARROW = 390


def _need(ok: bool, what: str) -> None:
    """Skip locally, fail in CI, when a system tool the test needs is missing."""
    if ok:
        return
    message = f"{what} missing: run `make system-deps` (or `make test`)"
    if os.environ.get("CI"):
        pytest.fail(message)
    pytest.skip(message)


def _shortened(src: Path, dest: Path, duration: float) -> Path:
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text(re.sub(r"(?m)^duration = .*$", f"duration = {duration}", src.read_text()))
    return dest


def _demo() -> dict[str, Any]:
    """reference_demo.json's layout (bench.runner.demo), with the figures it printed."""
    pairing = {
        "jacobian_rank_at_centre": 6,
        "z0_m": -0.18526648,
        "kzz_N_per_m": 264.86,
        "period_exact_s": 0.86326761,
        "period_linear_s": 0.86329166,
        "period_measured_s": 0.86326761,
        "period_rho_0.007_s": 0.86751253,
        "turning_point_m": -0.37047159,
        "smallest_eigenvalue_per_s2": -65.05,
        "stable_under_constant_tensions": False,
    }
    plain = dict(pairing, jacobian_rank_at_centre=5, smallest_eigenvalue_per_s2=21.65)
    plain.update(stable_under_constant_tensions=True, period_exact_s=0.81806849, z0_m=-0.166)
    return {
        "crossed": pairing,
        "plain": plain,
        "integrators": {
            "DOP853_wall_time_s": 4.6,
            "IDA_wall_time_s": 5.3,
            "IDA_position_error_m": 8.2e-12,
            "IDA_orientation_error_rad": 8.0e-9,
            "RK4_wall_time_s": 6.6,
            "RK4_position_error_m": 2.3e-10,
            "RK4_orientation_error_rad": 2.7e-7,
        },
        "wall_time_s": 17.5,
    }


def _tolerance_summary() -> dict[str, Any]:
    """A tolerance study's summary in the sweep's layout (``bench.cases.sweep.run_study``): curves
    per anchor set with ``tracking`` and ``induced`` blocks, the ``ats`` entries."""
    radii = [1e-6, 1e-5, 3e-5, 1e-4, 1e-3, 1e-2]  # [m], 3e-5 as a bisection point would add

    def block(gain: float, base: float) -> dict[str, Any]:
        pos = [base + 0.8 * gain * r for r in radii]  # [m]
        ang = [10 * base + 8.0 * gain * r for r in radii]  # [rad]
        parts = {"x": pos, "y": [0.5 * p for p in pos], "z": [0.2 * p for p in pos]}
        parts |= {"rx": ang, "ry": [0.5 * a for a in ang], "rz": ang}
        return {
            "position_m": {"mean": pos, "p": pos, "max": pos},
            "orientation_rad": {"mean": ang, "p": ang, "max": ang},
            "components_p": parts,
        }

    def curve(gain: float) -> dict[str, Any]:
        return {
            "radius_m": radii,
            "failed": [0] * len(radii),
            "tracking": block(gain, 5e-7),
            "induced": block(gain, 0.0),
        }

    return {
        "id": "tolerance.synthetic",
        "kind": "tolerance",
        "description": "Synthetic ATS study for the report test.",
        "percentile": 95.0,
        "target_position_error_m": 1.5e-5,
        "target_orientation_error_rad": 8.7266e-5,
        "ats": {
            "fixed": {"status": "found", "radius_m": 1.2e-5, "first_failing_radius_m": 1.3e-5},
            "moving": {"status": "above_bracket", "bound_m": 1e-2},
        },
        "ats_radius_fixed_m": 1.2e-5,
        "ats_radius_moving_m": None,
        "sensitivity_ratio": None,
        "paper_ats_fixed_m": 0.012,
        "paper_ats_moving_m": 0.003,
        "curves": {"fixed": curve(1.0), "moving": curve(1.2)},
        "most_sensitive": {
            "fixed": {
                "at_radius_m": 1e-5,
                "position_component": "x",
                "rotation_component": "rz",
                "binding": "orientation",
                "position_over_target": 0.6,
                "orientation_over_target": 0.9,
            },
        },
        "comparisons": {},
        "passed": True,
    }


#: A small workspace analysis: the crossed preset with the +-10 N / +-1 N m box, two
#: orientations, 5 x 9 x 5 positions over the frame.
WORKSPACE = """
kind = "workspace"
description = "Small workspace analysis for the report test."
[robot]
preset = "kntu_cdrpm"
[workspace]
wrench_min = [-10.0, -10.0, -10.0, -1.0, -1.0, -1.0]
wrench_max = [10.0, 10.0, 10.0, 1.0, 1.0, 1.0]
orientations = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.3]]
x = [-1.0, 1.0, 5]
y = [-2.0, 2.0, 9]
z = [-1.0, 1.0, 5]
"""


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``<tmp>/reports/`` as ``cdrpm-bench all`` lays it out: results/, the demo, perf/."""
    root = tmp_path_factory.mktemp("report")
    scenarios = root / "scenarios"  # ids come from the path under a folder named scenarios
    files = [
        _shortened(
            SCENARIO_ROOT / "open_loop" / "free_vibration_plain.toml",
            scenarios / "open_loop" / "free_vibration_plain.toml",
            0.3,
        ),
        _shortened(
            SCENARIO_ROOT / "pd" / "circle_xy.toml", scenarios / "pd" / "circle_xy.toml", 0.2
        ),
    ]
    files.append(scenarios / "workspace" / "small.toml")
    files[-1].parent.mkdir(parents=True)
    files[-1].write_text(WORKSPACE)
    reports = root / "reports"
    assert main(["run", *map(str, files), "--out", str(reports)]) == 0
    out = reports / "results"
    # the same open-loop run, stored as a scenario whose comparison failed
    failing = out / "open_loop.failing"
    shutil.copytree(out / "open_loop.free_vibration_plain", failing)
    summary = json.loads((failing / "summary.json").read_text())
    summary["id"] = "open_loop.failing"
    for comparison in summary["comparisons"].values():
        comparison.update(position_tolerance_m=1e-30, passed=False)
    summary["passed"] = False
    (failing / "summary.json").write_text(json.dumps(summary))
    # a scenario folder holding its summary alone (engine tables lost): the summary is shown
    alone = out / "pd.summary_only"
    alone.mkdir()
    summary = json.loads((out / "pd.circle_xy" / "summary.json").read_text())
    summary["id"] = "pd.summary_only"
    (alone / "summary.json").write_text(json.dumps(summary))
    (out / "tolerance.synthetic").mkdir()
    (out / "tolerance.synthetic" / "summary.json").write_text(json.dumps(_tolerance_summary()))
    (reports / "reference_demo.json").write_text(json.dumps(_demo()))
    # the committed benchmark document, so that the page checks cover its tables and figure
    (reports / "perf").mkdir()
    shutil.copy(COMMITTED / "perf" / "perf.json", reports / "perf" / "perf.json")
    return reports


@pytest.fixture(scope="module")
def report(results: Path) -> tuple[Path, Path]:
    """The report built from those results, as ``cdrpm-bench all`` would (index, pdf), its
    figures saved in this process (the worker pool's figures are the same:
    ``test_scenario_sections_built_on_workers_equal_those_built_here``)."""
    _need(find_chromium() is not None, "chromium")
    index, pdf = build_report([results / "results"], results, jobs=1)
    return index, pdf


def _summaries(results: Path) -> list[dict[str, Any]]:
    return [json.loads(p.read_text()) for p in sorted(results.rglob("summary.json"))]


# ------------------------------------------------------------------------ the files
def test_html_is_self_contained(report: tuple[Path, Path]) -> None:
    index, pdf = report
    html = index.read_text()
    assert pdf.stat().st_size > 0
    # no external resource of any kind: every src is a data URI, no link/script/import
    assert re.findall(r'\bsrc="(?!data:image/(?:svg\+xml,|png;base64,))', html) == []
    # (an SVG's url(#id), %23 in its data URI, names one of its own elements)
    assert re.search(r"<link\b|<script\b|@import|url\(\s*['\"]?(?!data:|%23)", html) is None
    assert re.search(r'href="(?!#)', html) is None, "links go to anchors on the page only"
    figures = re.findall(r'<img src="data:image/svg\+xml', html)
    assert len(figures) >= 10, f"{len(figures)} SVG figures"
    # the robot, rendered by MuJoCo, is in the header; the PD run has snapshots
    assert re.search(r'<figure class="robot">\s*<img src="data:image/png;base64,', html)
    assert len(re.findall(r'<figure class="snap">\s*<img src="data:image/png', html)) >= 2
    for title in (
        "Fig. 4: free vibration",
        "Fig. 6: cable inertia against tension",
        "Closed-loop tracking errors",
        "Fig. 9: error against the ATS radius",
        "ATS radii found",
        "Implicit (IDA) against explicit integration",
        "Cable-mass effect",
        "Performance",
    ):
        assert title in html, title
    assert "1.2e−5 m" in html, "ATS radii, found and beyond the radii"
    assert "&gt; 0.01 m" in html, "ATS radii, found and beyond the radii"
    assert "Tension and radial inertial force of each cable against time" in html, (
        "Fig. 6 draws the stored cable forces"
    )
    assert sorted(p.name for p in index.parent.iterdir() if p.is_file()) == [
        "index.html",
        "reference_demo.json",
        "report.pdf",
    ]


def test_the_workspace_section(report: tuple[Path, Path]) -> None:
    """Slices of every criterion's margin, the volume and agreement tables, the PD run's path
    against the workspace, and the boundary drawn by MuJoCo."""
    html = report[0].read_text()
    start = html.index('id="w-workspace-small"')
    section = html[start : html.index("</section>", start)]
    for criterion in ("wrench_feasible", "wrench_closure", "static"):
        assert f"{criterion}: margin [N] over x–y slices" in section, criterion
    assert section.count('<img src="data:image/svg+xml') == 3
    assert "volume fraction (margin)" in section
    assert "differ outside the band" in section
    assert "pd.circle_xy" in section, "the PD run's path is shown against the workspace"
    assert re.search(r'<figure class="snap">\s*<img src="data:image/png;base64,', section)
    assert "capacity margin vs LP, static" in html, "the verdict table has the comparison"


def test_pdf_names_every_scenario_and_its_verdict(results: Path, report: tuple[Path, Path]) -> None:
    _need(shutil.which("pdftotext") is not None, "pdftotext (poppler-utils)")
    text = subprocess.run(
        ["pdftotext", "-layout", str(report[1]), "-"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    summaries = _summaries(results)
    assert {s["id"] for s in summaries} >= {"open_loop.failing", "pd.summary_only"}
    for s in summaries:
        want = "PASS" if s["passed"] else "FAIL"
        # the scenario table: "<id>   <kind>   <verdict>" on one line
        line = re.search(rf"^\s*{re.escape(s['id'])}\s+{s['kind']}\s+(PASS|FAIL)\b", text, re.M)
        assert line is not None, f"{s['id']}: no verdict line in the PDF"
        assert line.group(1) == want, s["id"]
    assert "Fig. 9" in text
    assert "Fig. 4" in text


def test_fig6_reads_the_cable_forces_the_run_stored(results: Path) -> None:
    """The run stores the reference run's cable forces per sample; Fig. 6 draws them as
    stored, with no scenario file to evaluate them from."""
    folder = results / "results" / "pd.circle_xy"
    series = read_cable_inertia(folder)
    reference = read_run(folder, "reference")
    summary = json.loads((folder / "summary.json").read_text())["cable_inertia"]
    np.testing.assert_array_equal(series.t, reference.t)  # every sample
    np.testing.assert_array_equal(series.tension, reference.tensions)  # the applied tensions
    assert series.radial.shape == series.axial.shape == reference.tensions.shape
    # the summary's maxima are over the same numbers (both written by the run, bit for bit)
    assert float(series.radial.max()) == summary["max_radial_inertial_N"]
    assert float(np.abs(series.axial).max()) == summary["max_axial_inertial_N"]
    # the figure comes from the stored file alone: no scenario file is needed
    alone = results.parent / "fig6_only" / "pd.circle_xy"
    alone.mkdir(parents=True)
    for name in ("summary.json", "cable_inertia.csv"):
        shutil.copy(folder / name, alone / name)
    data = json.loads((alone / "summary.json").read_text())
    data["path"] = str(results.parent / "no_such_scenario.toml")
    (alone / "summary.json").write_text(json.dumps(data))
    section = fig6(Report(collect([alone.parent])))
    assert section is not None
    kinds = [block["kind"] for block in section.blocks]
    assert "figure" in kinds, kinds
    assert "missing" not in kinds, kinds


# ------------------------------------------------------------------------ the browser
class _Page:
    """A Chrome DevTools Protocol session on one page (websocket-client)."""

    def __init__(self, url: str) -> None:
        try:
            import websocket
        except ImportError:
            _need(False, "websocket-client (the test extra)")
        self.ws = websocket.create_connection(url, timeout=60, suppress_origin=True)
        self.events: list[dict[str, Any]] = []
        self._id = 0

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == self._id:
                assert "error" not in msg, f"{method}: {msg['error']}"
                return dict(msg.get("result", {}))
            self.events.append(msg)

    def wait(self, event: str, timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while not any(e.get("method") == event for e in self.events):
            assert time.monotonic() < end, f"no {event} within {timeout} s"
            self.events.append(json.loads(self.ws.recv()))

    def evaluate(self, js: str) -> Any:
        out = self.call("Runtime.evaluate", expression=js, returnByValue=True, awaitPromise=True)
        assert "exceptionDetails" not in out, out
        return out["result"].get("value")


@pytest.fixture
def browser(report: tuple[Path, Path]) -> Iterator[_Page]:
    """Headless Chromium with DevTools on a free loopback port, on about:blank."""
    # chromium's helper processes may still be writing the profile as it is removed
    with tempfile.TemporaryDirectory(prefix="cdrpm-cdp-", ignore_cleanup_errors=True) as profile:
        proc = subprocess.Popen(
            command(Path(profile), "--remote-debugging-port=0", "--window-size=1280,900")
            + ["about:blank"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            port_file = Path(profile) / "DevToolsActivePort"
            end = time.monotonic() + 60
            while not (port_file.exists() and port_file.read_text().strip()):
                assert proc.poll() is None, "chromium exited"
                assert time.monotonic() < end, "chromium opened no DevTools port"
                time.sleep(0.1)
            port = int(port_file.read_text().split()[0])
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=30) as r:
                targets = json.loads(r.read())
            url = next(t["webSocketDebuggerUrl"] for t in targets if t["type"] == "page")
            page = _Page(url)
            yield page
            page.ws.close()
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()


_IMAGES = """(async () => {
  const imgs = [...document.images];
  const failed = await Promise.all(imgs.map(i => i.decode().then(() => null, () => i.alt)));
  return {
    count: imgs.length,
    failed: failed.filter(x => x !== null),
    empty: imgs.filter(i => !(i.complete && i.naturalWidth > 0 && i.naturalHeight > 0)
                             || i.getBoundingClientRect().width < 50).map(i => i.alt),
  };
})()"""

_OVERFLOW = """(() => {
  const width = document.documentElement.clientWidth;
  const wide = [...document.querySelectorAll('table, figure, img, p, h1, h2, h3')]
    .filter(e => e.getBoundingClientRect().right > width + 1)
    .map(e => e.tagName + ': ' + (e.textContent || e.alt || '').slice(0, 60));
  return {width: width, scroll: document.documentElement.scrollWidth, wide: wide};
})()"""


def test_page_renders_without_error_and_every_figure_loads(
    report: tuple[Path, Path], browser: _Page, tmp_path: Path
) -> None:
    index = report[0]
    for domain in ("Runtime", "Log", "Network", "Page"):
        browser.call(f"{domain}.enable")
    browser.call("Page.navigate", url=index.resolve().as_uri())
    browser.wait("Page.loadEventFired")
    images = browser.evaluate(_IMAGES)
    html_images = index.read_text().count("<img ")
    assert images["count"] == html_images >= 12
    assert images["failed"] == [], images
    assert images["empty"] == [], images
    # a person reading on a phone: nothing wider than the screen, tables as cards
    browser.call(
        "Emulation.setDeviceMetricsOverride",
        width=NARROW,
        height=844,
        deviceScaleFactor=1,
        mobile=True,
    )
    layout = browser.evaluate(_OVERFLOW)
    assert layout["scroll"] <= layout["width"] + 1, layout
    assert layout["wide"] == [], layout
    shot = browser.call("Page.captureScreenshot", format="png")
    (tmp_path / "narrow.png").write_bytes(__import__("base64").b64decode(shot["data"]))
    errors = [
        e
        for e in browser.events
        if (
            e["method"] == "Runtime.consoleAPICalled" and e["params"]["type"] in ("error", "assert")
        )
        or e["method"] == "Runtime.exceptionThrown"
        or (e["method"] == "Log.entryAdded" and e["params"]["entry"]["level"] == "error")
    ]
    assert errors == [], errors
    requests = [
        e["params"]["request"]["url"][:80]
        for e in browser.events
        if e["method"] == "Network.requestWillBeSent"
    ]
    outside = [u for u in requests if not u.startswith(("file:", "data:"))]
    assert requests, outside
    assert outside == [], outside


# ------------------------------------------------------------------------ partial input
def test_single_open_loop_run_makes_a_shorter_report(results: Path, tmp_path: Path) -> None:
    """One open-loop scenario folder alone: no PD, no tolerance, no demo, no perf."""
    _need(find_chromium() is not None, "chromium")
    alone = tmp_path / "alone" / "open_loop.free_vibration_plain"
    shutil.copytree(results / "results" / "open_loop.free_vibration_plain", alone)
    index, pdf = build_report([alone], tmp_path / "out", jobs=1)  # figures saved in process
    html = index.read_text()
    assert pdf.stat().st_size > 0
    assert "open_loop.free_vibration_plain" in html
    assert "Not in these results" in html
    for absent in ("Closed-loop tracking errors", "Fig. 9: error", "ATS radii found"):
        assert absent not in html
    assert "Not measured yet" in html  # the performance table's place


def test_collect_reads_folders_at_any_level(results: Path) -> None:
    out = results / "results"
    whole = collect([out])
    assert [s.id for s in whole.scenarios] == [
        "open_loop.failing",
        "open_loop.free_vibration_plain",
        "pd.circle_xy",
        "pd.summary_only",
    ]
    assert [s.id for s in whole.tolerance] == ["tolerance.synthetic"]
    # the side files are found beside and above the results folder
    assert whole.demo is not None
    assert whole.perf is not None
    one = collect([out / "pd.circle_xy"])
    assert [s.id for s in one.scenarios] == ["pd.circle_xy"]
    assert one.demo is not None
    assert one.scenarios[0].scenario is not None, "unchanged scenario file is loaded"


def test_bad_input_is_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ReportError, match="no such file"):
        collect([tmp_path / "nope"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(ReportError, match="no results"):
        collect([tmp_path / "empty"])
    assert main(["report", str(tmp_path / "empty"), "--out", str(tmp_path / "o")]) == 2


def test_fig9_curves_accept_any_percentile_and_drop_bad_sets() -> None:
    curves = normalise_curves(
        {
            "fixed": {
                "radius_m": [1e-3, 1e-2],
                "position_p90_m": [1, 2],
                "orientation_p90_rad": [3, 4],
            },
            "moving": {"radius_m": [1e-3], "position_p95_m": [1, 2]},  # wrong length: dropped key
            "bad": {"position_p95_m": [1]},  # no radii: dropped set
        }
    )
    assert curves["fixed"]["position"] == [1, 2]
    assert curves["fixed"]["orientation"] == [3, 4]
    assert "position" not in curves["moving"]
    assert "bad" not in curves


# ------------------------------------------------------------------------ cells and perf
def _pdf_text(pdf: Path) -> str:
    _need(shutil.which("pdftotext") is not None, "pdftotext (poppler-utils)")
    return subprocess.run(
        ["pdftotext", "-layout", str(pdf), "-"], capture_output=True, text=True, check=True
    ).stdout


def _measurements(node: dict[str, Any], path: str = "") -> Iterator[tuple[str, float]]:
    """(path, median [s]) of every measurement under perf.json's ``timings``."""
    for key, value in node.items():
        where = f"{path}.{key}" if path else key
        if isinstance(value, dict):
            if "median_s" in value:
                yield where, float(value["median_s"])
            yield from _measurements(value, where)


def _number(text: str) -> float:
    """A number as the report prints it (U+2212 minus, ``1.5e−9``)."""
    return float(text.replace("−", "-"))


def test_cells_refuse_containers_and_their_printed_text() -> None:
    for bad in ({"median_s": 1.0}, [1.0, 2.0], ("a", 1)):
        with pytest.raises(ReportError, match="not text"):
            cell(bad)  # type: ignore[arg-type]
    for printed in ("{'median_s': 0.1, 'repeats_s': [0.1]}", "[0.1, 0.2]", '["x"]', "{}"):
        with pytest.raises(ReportError, match="serialised container"):
            cell(printed)
    with pytest.raises(ReportError, match="timings: median: not a cell"):
        table(["path", "median"], [[cell("a"), {"median_s": 1.0}]], "timings")
    with pytest.raises(ReportError, match="given as a scalar"):
        value_text({"median_s": 1.0}, "dop853")
    # what a cell may hold: units in brackets, words in parentheses, lists joined
    for text in ("error [m]", "nominal (shared feedforward)", "1e−4, 3e−5"):
        assert check_text(text) == text
    assert value_text([0.001, 0.002], "radii_m") == "0.001 m, 0.002 m"
    assert value_text([[1000, 10.0], [500, 10.0]], "memory_points") == "1000, 10; 500, 10"
    assert value_text(2**31, "limit_bytes") == "2048 MiB"


def test_durations_take_the_unit_that_suits_them() -> None:
    # 3 significant digits in s, ms, µs or ns: the unit is the largest below the value
    assert seconds(1.9041) == "1.9 s"
    assert seconds(120.67) == "121 s"
    assert seconds(1440.85) == "1441 s"
    assert seconds(0.0218458) == "21.8 ms"
    assert seconds(3.387649e-4) == "339 µs"
    assert seconds(2.775e-7) == "278 ns"
    assert seconds(None) == "—"


def test_work_tree_is_clean_only_when_recorded_clean() -> None:
    assert commit_text("abc1234", False) == "abc1234 (clean work tree)"
    for modified in (True, None, "yes"):
        assert "clean" not in commit_text("abc1234", modified)
    assert "modified" in commit_text("abc1234", True)
    assert "not recorded" in commit_text("abc1234", None)
    prov = [{"commit": "abc1234", "worktree_modified": False}] * 2
    assert result_commits(prov) == "abc1234 (clean work tree)"
    mixed = result_commits([*prov, {"commit": "def5678", "worktree_modified": True}])
    assert mixed.startswith("abc1234 (clean work tree): 2 summaries; def5678 (modified")
    assert mixed.endswith("tracked files): 1 summary")


def _section_cells(doc: Any) -> tuple[list[dict[str, Any]], list[str]]:
    """The performance section of a perf document: its blocks and every cell's text."""
    inputs = Inputs([], [], None, doc, [], perf_path=Path("perf.json"))
    blocks = perf(Report(inputs)).blocks
    texts = [
        c["text"]
        for b in blocks
        if b["kind"] == "table"
        for row in b["table"]["rows"]
        if not isinstance(row, dict)
        for c in row
    ]
    return blocks, texts


def test_perf_section_lays_out_keys_it_has_never_seen() -> None:
    """A perf document with a ratio, a target, a measurement and a section this module does
    not name: each shows, as tables, with no container printed."""
    doc = {
        "mode": "quick",
        "provenance": {"commit": "abc1234", "worktree_modified": False, "versions": {"x": "1"}},
        "ratios": {"a_vs_b": 0.5, "new_ratio_vs_old": 4.0},
        "targets": {
            "new_ratio_vs_old": {"target": "<= 1.2", "value": 4.0, "met": False},
            "a_vs_b": {"target": ">= 0.1", "value": 0.5, "met": True, "basis": "8 lanes"},
        },
        "timings": {
            "group": {
                "new_case": {"median_s": 2.5e-5, "repeats_s": [2.4e-5, 2.5e-5, 3e-5], "n": 3},
                "calibration": [{"rtol": 1e-6, "wall_s": 0.5}, {"rtol": 1e-7, "wall_s": 0.9}],
                "samples": 10,
            }
        },
        "law_share": {"pd.six_dof": {"law_s": 1.6e-3, "share": 0.97}},
        "vector_peak": {"flops_per_cycle": 2.7, "fraction_of_peak": 0.084, "notes": ["x y"]},
        "notes": ["A note long enough to be a paragraph of its own rather than a cell text."],
    }
    blocks, texts = _section_cells(doc)
    for text in texts:
        assert SERIALISED.search(text) is None, text
    # the ratios: targeted first, in the target's order, each with its verdict
    tables = [b["table"] for b in blocks if b["kind"] == "table"]
    ratio_table = next(t for t in tables if "ratio" in t["headers"])
    rows = [[c["text"] for c in r] for r in ratio_table["rows"]]
    assert ratio_table["headers"] == ["ratio", "value", "target", "met", "basis"]
    assert rows[0][:4] == ["new_ratio_vs_old", "4", "≤ 1.2", "FAIL"]
    assert rows[1] == ["a_vs_b", "0.5", "≥ 0.1", "PASS", "8 lanes"]
    assert any(b["kind"] == "figure" and b["uri"].startswith("data:image/svg+xml") for b in blocks)
    # the new measurement, its calibration records and the unnamed sections
    assert ["group.new_case", "25 µs", "3: 24 µs to 30 µs", "n 3"] in [
        [c["text"] for c in r] for t in tables for r in t["rows"] if not isinstance(r, dict)
    ]
    assert {"500 ms", "900 ms", "group.samples", "pd.six_dof", "1.6 ms", "2.7", "0.084"} <= set(
        texts
    )
    assert "abc1234 (clean work tree)" in texts
    assert "x 1" in texts
    headings = [b["text"] for b in blocks if b["kind"] == "heading"]
    assert {"Law share", "Vector peak", "Notes"} <= set(headings)
    assert any(b["kind"] == "list" for b in blocks)
    assert parse_target(">= 20") == (">=", 20.0)
    assert parse_target("fast") is None


def test_all_takes_its_flags_and_records_the_main_job(tmp_path: Path) -> None:
    """``cdrpm-bench all`` (minutes long): its flags are documented by the console script's
    help, an unknown one is refused; the record it writes at the end is written and read back
    by the header."""
    shown = subprocess.run([CONSOLE, "all", "--help"], capture_output=True, text=True)
    assert shown.returncode == 0, shown.stderr
    assert "--out" in shown.stdout
    assert "--fresh" in shown.stdout
    assert "--jobs" in shown.stdout
    assert MAIN_JOB_FILE in shown.stdout
    bad = in_process("all", "--samples", "3")  # refused by the parser, before anything runs
    assert bad.returncode == 2
    assert "unrecognized arguments" in bad.stderr
    phases = {"scenarios": 100.0, "demo": 17.5, "report": 6.0}  # [s]
    each = {"pd.six_dof": 20.0, "tolerance.ats_model": 40.0}  # [s]
    path = write_main_job(tmp_path / "reports", 123.5, phases, 1, True, each, 2)
    assert path == tmp_path / "reports" / MAIN_JOB_FILE
    record = json.loads(path.read_text())
    assert record["wall_time_s"] == 123.5
    assert record["phases_s"] == phases
    assert record["exit_status"] == 1
    assert record["command"] == "cdrpm-bench all --fresh --jobs 2"
    assert record["jobs"] == 2
    assert list(record["scenarios_s"]) == ["tolerance.ats_model", "pd.six_dof"]  # longest first
    for key in ("commit", "worktree_modified", "versions", "cpu", "date"):
        assert key in record["provenance"], key
    text = main_job_text([tmp_path / "reports" / "results"])
    assert text.startswith("124 s (2.1 min) wall (scenarios 100 s, demo 17.5 s, report 6 s)")
    assert record["provenance"]["commit"] in text
    assert "not recorded" in main_job_text([tmp_path / "elsewhere"])


def _git_clean() -> bool | None:
    """Whether the checkout's tracked files are unchanged (None: git cannot tell)."""
    try:
        out = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
            cwd=COMMITTED.parent,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    return not out.strip()


@pytest.fixture(scope="module")
def committed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """The committed results copied to a temporary ``reports/`` (with a main job recorded
    there) and the PDF text of the report built from them: ``(reports folder, text)``."""
    _need(find_chromium() is not None, "chromium")
    root = tmp_path_factory.mktemp("committed")
    reports = root / "reports"
    for part in ("results", "perf"):
        if not (COMMITTED / part).is_dir():
            pytest.fail(f"{COMMITTED / part}: committed results missing")
        shutil.copytree(COMMITTED / part, reports / part)
    if (COMMITTED / "reference_demo.json").is_file():
        shutil.copy(COMMITTED / "reference_demo.json", reports)
    phases = {"scenarios": 300.0, "demo": 17.5, "report": 60.0}  # [s]
    write_main_job(reports, 377.5, phases, 0, False, {"pd.six_dof": 20.0}, 2)
    # figures saved in this process, as in the fixture ``report``
    _, pdf = build_report([reports / "results"], root / "out", jobs=1)
    return reports, _pdf_text(pdf)


@pytest.mark.slow
def test_committed_results_make_a_report_with_no_printed_container(
    committed: tuple[Path, str],
) -> None:
    """The report of the committed results, built in a temporary folder: its PDF text holds
    no printed dict or list, shows every ratio with its target and verdict, every median in
    its unit, the commits with their work-tree states and the recorded main job."""
    reports, text = committed
    found = SERIALISED.findall(text)
    assert found == [], f"printed containers in the PDF: {found[:5]}"
    assert "median_s" not in text
    assert "repeats_s" not in text
    doc = json.loads((reports / "perf" / "perf.json").read_text())
    # every ratio on one line with its value (4 significant digits: relative 5e-4)
    for name, entry in doc["ratios"].items():
        value = entry["value"] if isinstance(entry, dict) else entry
        line = re.search(rf"^\s*{re.escape(name)}\s+([−\d.e]+)\s+(.*)$", text, re.M)
        assert line is not None, f"{name}: no line in the PDF"
        assert _number(line.group(1)) == pytest.approx(value, rel=5e-4), name
        target = doc.get("targets", {}).get(name)
        if target is not None:
            op, bound = parse_target(target["target"]) or ("", 0.0)
            sign = "≤" if op == "<=" else "≥"
            want = "PASS" if target["met"] else "FAIL"
            assert re.match(rf"{sign}\s*{bound:g}\s+{want}\b", line.group(2)), line.group(0)
    # every median in a time unit (3 significant digits: relative 5e-3)
    for path, median in _measurements(doc["timings"]):
        # pdftotext -layout may close the space of a short cell ("6 s" read as "6s")
        line = re.search(rf"^\s*{re.escape(path)}\s+([\d.]+) ?(s|ms|µs|ns)\b", text, re.M)
        assert line is not None, f"{path}: no median in the PDF"
        shown = float(line.group(1)) * TIME_UNITS[line.group(2)]
        assert shown == pytest.approx(median, rel=5e-3), path
    # the commits and their states: clean only when recorded so
    flat = re.sub(r"\s+", " ", text)
    prov = [json.loads(p.read_text()).get("provenance", {}) for p in reports.rglob("summary.json")]
    row = re.search(r"results: git commit (.*?) results: date", flat)
    assert row is not None
    assert row.group(1) == result_commits([p for p in prov if p])
    if not any(p.get("worktree_modified") is False for p in prov):
        assert "clean" not in row.group(1)
    made = doc["provenance"]
    assert commit_text(made["commit"], made.get("worktree_modified")) in flat
    own = re.search(r"report: git commit\s+(\S+) \((\w+)", text)
    assert own is not None
    assert (own.group(2) == "clean") == (_git_clean() is True), own.group(0)
    assert re.search(r"main job: last recorded\s+378 s \(6\.3 min\) wall \(scenarios 300 s", text)


def test_a_bad_jobs_count_is_refused_by_report_and_all(tmp_path: Path) -> None:
    """``report --jobs 0`` and ``all --jobs 0``: one line, exit 2, nothing written (``all``
    refuses before any scenario or the demo runs). ``all --jobs`` runs through the console
    script; ``report`` runs as ``main`` in this process (its ``--jobs`` goes through the
    installed console script in ``test_package.py``)."""
    out = tmp_path / "out"
    calls = (
        lambda: in_process("report", str(COMMITTED), "--out", str(out), "--jobs", "0"),
        lambda: subprocess.run(
            [CONSOLE, "all", "--out", str(out), "--jobs", "0"],
            capture_output=True,
            text=True,
            timeout=120,
        ),
    )
    for call in calls:
        done = call()
        assert done.returncode == 2, done.stderr
        assert done.stderr.strip().splitlines() == ["cdrpm-bench: --jobs: 0, expected at least 1"]
        assert not out.exists()


def test_scenario_sections_built_on_workers_equal_those_built_here(results: Path) -> None:
    # each scenario's section is built on a figure worker (tables read, figures drawn and
    # saved there) and comes back with the pictures it queued; it must equal the section
    # built in this process, and its gallery items must be the ones queued for drawing
    from bench.report import figures as fg
    from bench.report.sections.scenario import scenario_sections

    inputs = collect([results / "results"])
    assert any(s.kind == "pd" for s in inputs.scenarios)  # a PD run queues snapshots
    built = {}
    for jobs in (1, 2):
        report = Report(inputs)
        with fg.deferred(jobs):
            sections = scenario_sections(report, inputs.scenarios)()
        built[jobs] = (sections, report.pictures.queued())
    here, apart = built[1], built[2]
    assert [s.id for s in apart[0]] == [s.id for s in here[0]]
    assert [vars(s) for s in apart[0]] == [vars(s) for s in here[0]]
    assert [(m, v) for m, v, _ in apart[1]] == [(m, v) for m, v, _ in here[1]]
    assert here[1]
    shown = {
        id(item)
        for sec in apart[0]
        for block in sec.blocks
        if block["kind"] == "gallery"
        for item in block["pictures"]
    }
    assert shown == {id(item) for _, _, item in apart[1]}


@pytest.mark.slow
def test_pdf_of_the_committed_results_holds_the_paper_claims(committed: tuple[Path, str]) -> None:
    """The PDF built from the committed results has a "Paper claims" section before the
    verdicts with one row per claim, at least 15, each opened by its number and a status."""
    from bench.report.claims_table import CLAIMS, STATUSES
    from bench.report.sections.claims import verdicts

    reports, text = committed
    status = "|".join(STATUSES)
    start = text.find("Paper claims\n")
    # the section's heading (not the contents' entry) is followed by its count of claims
    heading = re.search(r"^\s*Paper claims\s*$\s*^\s*(\d+) claims of the paper", text, re.M)
    assert start >= 0, "no Paper claims section in the PDF"
    assert heading is not None, "no Paper claims section in the PDF"
    end = text.find("Verdicts", heading.end())
    assert end > heading.end(), "the claims section does not come before the verdicts"
    body = text[heading.start() : end]
    rows = re.findall(rf"^\s*C(\d+)\s+({status})\b", body, re.M)
    numbers = [int(n) for n, _ in rows]
    assert numbers == list(range(1, len(CLAIMS) + 1)), numbers
    assert len(rows) >= 15
    assert int(heading.group(1)) == len(CLAIMS)
    # the statuses printed are the rules' verdicts on the same results
    want = [v.status for _, v in verdicts(Report(collect([reports / "results"])))]
    assert [s for _, s in rows] == want
    demo = json.loads((reports / "reference_demo.json").read_text())
    assert f"{demo['cable_weight']['total_downward_load_N']:.3g} N" in re.sub(r"\s+", " ", body)
