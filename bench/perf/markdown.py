"""The benchmark's result document as a markdown page (``perf.md``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from tabulate import tabulate

from .workload import OPEN_LOOP_DT, THREADS


def _fmt_s(x: float) -> str:
    """A duration [s] with a unit that keeps three or four digits."""
    if x >= 1.0:
        return f"{x:.2f} s"
    if x >= 1e-3:
        return f"{x * 1e3:.2f} ms"
    return f"{x * 1e6:.2f} us"


def _settings_text(settings: dict[str, Any]) -> str:
    """An engine's integrator settings, without those its method does not use."""
    fixed = settings.get("method", "RK4") == "RK4"
    unused = {"cable_model"} | ({"rtol", "atol"} if fixed else {"timestep"})
    return ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}"
                     for k, v in settings.items() if k not in unused)  # fmt: skip


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown (GitHub, pipe) table of text cells, written by ``tabulate``; the cells are
    kept as given (no number parsing), one line per row, no trailing newline."""
    return tabulate(rows, header, tablefmt="github", disable_numparse=True)


def markdown(doc: dict[str, Any]) -> str:
    """The report table of a result document."""
    p, t, r = doc["provenance"], doc["timings"], doc["ratios"]
    ol, sw, mi, cl = t["open_loop"], t["sweep"], t["micro"], t["closed_loop"]
    dirty = " (modified work tree)" if p.get("worktree_modified") else ""
    versions = ", ".join(f"{k} {v}" for k, v in sorted(p["versions"].items()))
    lines = [
        f"# Performance benchmark ({doc['mode']})",
        "",
        f"Commit {p['commit']}{dirty}, {p['date']}; {p['cpu']} at {p.get('cpu_mhz')} MHz, "
        f"{p['cpus']} CPUs, {THREADS} threads; Python {p['python']}; {versions}.",
        "",
        "Medians over repeats; every figure is a ratio to a baseline measured in the same run.",
        "",
        "## Targets",
        "",
    ]
    targets = [
        [f"`{name}`", v["target"], f"{v['value']:.3g}", "yes" if v["met"] else "no"]
        for name, v in r.items()
        if v["target"] is not None
    ]
    lines.append(table(["figure", "target", "measured", "met"], targets))
    others = [[f"`{k}`", f"{v['value']:.3g}"] for k, v in r.items() if v["target"] is None]
    lines += ["", "## Other ratios", "", table(["ratio", "value"], others)]
    medians = [
        ("reference residual (numpy)", _fmt_s(mi["reference_residual"]["median_s"]), "a call"),
        ("reference right-hand side (numpy)", _fmt_s(mi["reference_rhs"]["median_s"]), "a call"),
    ]
    span = f"{ol['duration_s']:g} s open loop"
    for key, label in (("ida", "IDA"), ("dop853", "DOP853")):
        e = ol[key]
        detail = (
            f"rtol {e['rtol']:.0e}, atol {e['atol']:.0e}: error {e['error_m']:.2e} m, "
            f"{e['nfev']:.0f} evaluations"
        )
        medians.append((f"{span}, {label}", _fmt_s(e["median_s"]), detail))
    rk, nb, mj = ol["rk4_reference_numpy"], ol["rk4_numba"], ol["rk4_mujoco"]
    medians += [
        (f"{span}, RK4 1 kHz, numpy", _fmt_s(rk["median_s"]), f"error {rk['error_m']:.2e} m"),
        (
            "same, numba kernel (cable inertia)",
            _fmt_s(nb["median_s"]),
            f"{_fmt_s(nb['step_s'])} a step",
        ),
        (
            "same, MuJoCo `mj_step` (massless)",
            _fmt_s(mj["median_s"]),
            f"{_fmt_s(mj['step_s'])} a step",
        ),
    ]
    for name in ("reference", "mujoco", "pinocchio"):
        e = ol[f"rk4_engine_{name}"]
        detail = f"samples every {OPEN_LOOP_DT} s"
        medians.append((f"same, engine interface, {name}", _fmt_s(e["median_s"]), detail))
    span_cl = f"{cl['duration_s']:g} s closed loop `{cl['scenario']}`"
    for name in ("reference", "mujoco", "pinocchio"):
        e = cl[name]
        detail = _settings_text(e["settings"])
        medians.append((f"{span_cl}, engine interface, {name}", _fmt_s(e["median_s"]), detail))
    medians.append(
        (
            "its law's time-only table (once per scenario, shared by the engines)",
            _fmt_s(cl["law_table_s"]),
            f"{cl['control_instants']} control instants",
        )
    )
    b, bo, ro = sw["batch_numba"], sw["batch_numba_own_controller"], sw["mujoco_rollout"]
    size = f"{sw['samples']} x {sw['duration_s']:g} s"
    medians += [
        (
            f"sweep, {size} closed loop, batch numba",
            _fmt_s(b["median_s"]),
            f"{_fmt_s(b['sample_step_s'])} a sample-step, {THREADS} threads",
        ),
        (
            "same, each sample its own controller model",
            _fmt_s(bo["median_s"]),
            f"{_fmt_s(bo['sample_step_s'])} a sample-step",
        ),
        (
            "`mujoco.rollout`, same samples and steps, open loop",
            _fmt_s(ro["median_s"]),
            f"{_fmt_s(ro['sample_step_s'])} a sample-step, nthread {ro['nthread']}",
        ),
        (
            "desired trajectory of the sweep (once; not in its time)",
            _fmt_s(sw["desired_trajectory_s"]),
            "`bench.scenario.desired.desired` per instant",
        ),
    ]
    lines += ["", "## Absolute medians", "", table(["what", "median", "detail"], medians)]
    lines += [
        "",
        "## The control law's share of a closed-loop run",
        "",
        table(
            ["engine", "run", "law feedback", "share", "share with the table build"],
            [
                [
                    name,
                    _fmt_s(cl[name]["median_s"]),
                    _fmt_s(cl[name]["law_feedback_s"]),
                    f"{100 * cl[name]['law_share']:.1f} %",
                    f"{100 * cl[name]['law_share_with_table']:.1f} %",
                ]
                for name in ("reference", "mujoco", "pinocchio")
            ],
        ),
    ]
    lines += [
        "",
        "The table (desired lengths and rates, feedforward) is computed once per scenario and "
        "control grid and shared by the engines; the share with the table build counts it "
        "whole in one engine's run.",
    ]
    c = doc["compile"]
    lines += ["", "## Compile, memory, accuracy", ""]
    if "fresh_compile_s" in c:
        lines.append(
            f"- numba compile in a fresh cache (new process): {c['fresh_compile_s']:.1f} s; "
            f"loading that cache (new process): {c['cache_load_s']:.2f} s; excluded from the "
            "timings."
        )
    lines.append(
        f"- numba warm-up of this process (cache load, or compile if its cache is stale): "
        f"{c['this_process_warm_up_s']:.2f} s (excluded from the timings)."
    )
    mib = 2.0**20
    for pt in doc["memory"]["points"]:
        lines.append(
            f"- sweep of {pt['samples']} samples x {pt['duration_s']:g} s in a fresh process: "
            f"peak RSS {pt['peak_rss_bytes'] / mib:.0f} MiB (before the sweep "
            f"{pt['baseline_peak_rss_bytes'] / mib:.0f} MiB; results "
            f"{pt['result_bytes'] / mib:.0f} MiB); limit 2048 MiB."
        )
    lines.append(f"- growth: {doc['memory']['growth']}.")
    lines.append(
        f"- this benchmark process: peak RSS {doc['peak_rss_bytes'] / mib:.0f} MiB (with "
        f"MuJoCo's rollout outputs, {ro['output_bytes'] / mib:.0f} MiB)."
    )
    sc = sw["step_check"]
    lines.append(
        f"- RK4 at 1 ms against 0.5 ms ({sc['samples']} samples): positions differ by at most "
        f"{sc['max_position_difference_m']:.2e} m, orientations by "
        f"{sc['max_orientation_difference_rad']:.2e} rad; tracking errors "
        f"{sc['max_tracking_error_1ms_m']:.2e} m (1 ms) and {sc['max_tracking_error_0p5ms_m']:.2e}"
        f" m (0.5 ms); finite: {sc['finite']}."
    )
    lines.append(
        f"- numba RK4 final-state error against the tight solution: {nb['final_error_m']:.2e} m."
    )
    f = doc["flops"]
    lines += [
        "",
        "## Floating-point work and the limit",
        "",
        f"- per right-hand side {f['rhs_flops']} flops + {f['rhs_sqrt_div']} sqrt/div "
        f"({f['n_cables']} cables); per RK4 step {f['rk4_step_flops']} + "
        f"{f['rk4_step_sqrt_div']}; per sweep sample-step (with the control update) "
        f"{f['sweep_sample_step_flops']}.",
    ]
    lim = doc.get("limits") or {}
    peak = lim.get("vector_peak")
    if peak:
        lines.append(
            f"- this CPU's vector peak: {peak['flops_per_cycle']} double flops per cycle per core "
            f"({peak['basis']})."
        )
    for key, label in (
        ("sweep_achieved", f"sweep (nominal controller, {THREADS} threads)"),
        ("rk4_numba_achieved", "numba single-sample RK4 (one core)"),
    ):
        a = lim.get(key)
        if a:
            lines.append(
                f"- {label}: {a['flops_per_cycle_per_core']:.2f} flops per cycle per core at "
                f"{a['clock_mhz']:.0f} MHz ({a['gflops']:.2f} Gflop/s), "
                f"{100 * a['fraction_of_peak']:.1f} % of the vector peak."
            )
    if "rk4_step_bound_s" in lim:
        sb = lim["rk4_step_bound_s"]
        lines += [
            f"- one core at {p.get('cpu_mhz')} MHz: an RK4 step takes at least "
            f"{_fmt_s(sb['scalar_2_per_cycle_s'])} at 2 scalar flops a cycle "
            f"({_fmt_s(sb['scalar_fma_4_per_cycle_s'])} if every op were an FMA).",
            f"- numba RK4 step: {lim['rk4_numba_step_over_scalar_bound']:.2f} x the scalar "
            "bound; sweep sample-step per core: "
            f"{lim['sweep_sample_step_per_core_over_scalar_bound']:.2f} x the scalar bound; "
            f"numpy right-hand side: {lim['numpy_rhs_over_scalar_bound']:.0f} x its bound "
            "(interpreter and small-array overhead).",
        ]
    lines += ["", "## Notes", ""] + [f"- {note}" for note in doc.get("notes", [])]
    return "\n".join(lines) + "\n"


#: Notes printed under the tables.
NOTES = [
    "The flops per cycle are the modelled work (counted from the kernel's source) over the "
    "measured wall time, the cores used and the clock that /proc/cpuinfo reports at the "
    "start (turbo may run faster); the vector peak is read from the CPU's flags.",
    "The closed loop runs each engine with the PD scenario's settings (the reference: "
    "compiled RK4 across the zero-order-hold periods, cable inertia included).",
    "MuJoCo is massless (tendons carry no mass), the reference kernel includes the cables' "
    "inertia; MuJoCo's rollout is open loop (what rollout runs), the sweep closed loop.",
    "The sweep's controller is nominal (the assembly study): its desired lengths, rates and "
    "feedforward are shared by every sample and computed once per instant in parallel; the "
    "per-sample-controller line is the model-error study, which recomputes them per sample.",
    "IDA uses SUNDIALS' difference-quotient Jacobian (13 residuals per Jacobian); both "
    "adaptive methods call the same numpy model, so their ratio is the ratio of their "
    "evaluation counts and per-step overheads.",
]
