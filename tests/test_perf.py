"""The performance benchmark's plumbing (:mod:`bench.perf`), on its quick workloads.

Timing targets are benchmarks recorded in ``reports/perf/``, never timed tests: this checks
that the console script runs the benchmark with its documented flags and writes a well-formed
result (every ratio a positive finite number with its target), and the flop model's
arithmetic.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from console import in_process
from markdown_tables import blocks

from bench.perf import flops, results
from bench.perf.markdown import markdown

CLI = Path(sys.executable).parent / "cdrpm-bench"


def test_flop_estimate_counts() -> None:
    f = flops.flop_estimate(8)
    assert f["rhs_flops"] == 202 * 8 + 397
    assert f["rk4_step_flops"] == 4 * f["rhs_flops"] + 132
    bound = flops.flop_bound_s(f["rk4_step_flops"], f["rk4_step_sqrt_div"], 2000.0)
    assert bound is not None
    assert bound["avx512_8_lanes_s"] < bound["scalar_fma_4_per_cycle_s"]
    assert bound["scalar_fma_4_per_cycle_s"] < bound["scalar_2_per_cycle_s"]
    assert flops.flop_bound_s(1, 1, None) is None


@pytest.mark.parametrize(
    ("flags", "per_cycle"),
    [
        ({"sse2", "avx", "avx2", "fma", "avx512f"}, 32),  # 8 doubles x FMA x 2 units
        ({"sse2", "avx", "avx2", "fma"}, 16),  # 4 doubles x FMA x 2 units
        ({"sse2", "avx"}, 8),  # 4 doubles x (add + multiply)
        ({"sse2"}, 4),
        ({"asimd"}, 8),
        (set(), 2),
    ],
)
def test_vector_peak_from_the_flags(flags: set[str], per_cycle: int) -> None:
    peak = flops.vector_peak(flags)
    assert peak["flops_per_cycle"] == per_cycle
    assert "assumed" in peak["basis"]


def test_achieved_flops_per_cycle() -> None:
    peak = flops.vector_peak({"avx512f"})
    # 1e9 items of 8 flops in 2 s on 2 cores at 1000 MHz: 2 flops per cycle per core
    got = flops.achieved(8, 1e9, 2.0, 2, 1000.0, peak)
    assert got is not None
    assert math.isclose(got["flops_per_cycle_per_core"], 2.0)
    assert math.isclose(got["fraction_of_peak"], 2.0 / 32)
    assert flops.achieved(8, 1e9, 2.0, 2, None, peak) is None


def test_every_target_is_a_ratio_with_a_verdict() -> None:
    assert results.verdict("reference_pd_time_vs_mujoco_pd", 1.0)["met"] is True
    assert results.verdict("reference_pd_time_vs_mujoco_pd", 1.3)["met"] is False
    assert results.verdict("sweep_speedup_vs_mujoco_rollout", 25.0)["met"] is True
    assert results.verdict("rk4_numpy_run_vs_mujoco_run", 60.0) == {
        "value": 60.0,
        "target": None,
        "met": None,
    }
    for name in (
        "reference_pd_time_vs_mujoco_pd",
        "rk4_engine_pinocchio_vs_mujoco",
        "sweep_speedup_vs_mujoco_rollout",
        "sweep_own_controller_speedup_vs_mujoco_rollout",
    ):
        assert name in results.TARGETS


def test_perf_help_lists_the_documented_flags() -> None:
    # ``main`` in this process: the flags themselves run through the console script below
    proc = in_process("perf", "--help")
    assert proc.returncode == 0, proc.stderr
    for flag in ("--quick", "--json", "--out"):
        assert flag in proc.stdout


@pytest.mark.slow
def test_quick_run_from_the_console_script(tmp_path: Path) -> None:
    out = tmp_path / "perf"
    proc = subprocess.run(
        [CLI, "perf", "--quick", "--json", "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    printed = json.loads(proc.stdout)  # stdout holds the document alone
    assert "perf:" in proc.stderr  # progress went to stderr
    doc = json.loads((out / "perf.json").read_text())
    assert printed == doc
    assert doc["mode"] == "quick"
    for key in ("provenance", "ratios", "targets", "timings", "compile", "memory", "flops"):
        assert key in doc, key
    prov = doc["provenance"]
    assert prov["commit"]
    assert prov["cpu"]
    assert "mujoco" in prov["versions"]
    assert "numba" in prov["versions"]
    ratios = doc["ratios"]
    assert set(results.TARGETS) <= set(ratios)
    for name, entry in ratios.items():
        value = entry["value"]
        assert isinstance(value, float), (name, value)
        assert math.isfinite(value), (name, value)
        assert value > 0, (name, value)
        if name in results.TARGETS:
            op, bound = results.TARGETS[name]
            assert entry["target"] == f"{op} {bound:g}"
            assert isinstance(entry["met"], bool)
        else:
            assert entry["target"] is None
            assert entry["met"] is None
    for point in doc["memory"]["points"]:
        assert point["peak_rss_bytes"] >= point["baseline_peak_rss_bytes"] > 0
    sweep = doc["timings"]["sweep"]
    assert sweep["batch_numba"]["finite"]
    assert sweep["mujoco_rollout"]["finite"]
    closed = doc["timings"]["closed_loop"]
    for name in ("reference", "mujoco", "pinocchio"):
        assert 0.0 < closed[name]["law_share"] < 1.0
    limits = doc["limits"]
    assert limits["vector_peak"]["flops_per_cycle"] > 0
    if limits["clock_mhz"]:
        assert 0.0 < limits["sweep_achieved"]["fraction_of_peak"] < 1.0
    table = (out / "perf.md").read_text()
    assert table == markdown(doc)
    assert table.startswith("# Performance")
    assert "reference_pd_time_vs_mujoco_pd" in table
    assert "vector peak" in table


def test_stored_page_reads_back_as_the_same_cells_from_its_document() -> None:
    """The committed ``reports/perf/perf.md`` and the page this code makes of the committed
    ``perf.json`` beside it have the same lines and the same table cells."""
    folder = Path(__file__).resolve().parents[1] / "reports" / "perf"
    made = blocks(markdown(json.loads((folder / "perf.json").read_text())))
    stored = blocks((folder / "perf.md").read_text())
    assert [b for b in made if isinstance(b, list)], "no table read"
    assert made == stored
