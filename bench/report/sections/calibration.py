"""Kinematic calibration: the stored calibration studies, identified against true.

Reads each ``kind = "calibration"`` run's ``summary.json`` (the identified parameters, their
standard deviations, the singular values, the truth and the closed-loop validation of a
simulated study) and its ``residuals.csv``; computes nothing but the figures' histograms.
"""

from __future__ import annotations

import csv
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

import bench.report.figures as fg
from bench.report.cells import cell, fmt, num, table
from bench.report.load import ScenarioResults
from bench.report.page import Report, Section

#: The closed-loop controllers of a validation, in the order of the table.
CONTROLLERS = ("nominal", "identified", "ideal")


def _residuals(s: ScenarioResults) -> list[float]:
    """Every stored residual [m] (readings minus the identified robot's predicted readings)."""
    try:
        with (s.folder / "residuals.csv").open() as fh:
            rows = list(csv.DictReader(fh))
    except OSError:
        return []
    return [float(v) for r in rows for k, v in r.items() if k != "pose"]


def _figure(s: ScenarioResults) -> fg.Uri:
    """Three panels: the residuals' histogram, the singular values, and per coordinate the
    error against the truth over the reported standard deviation (simulated studies)."""
    cal = s.summary["calibration"]
    truth = cal.get("truth")
    fig, axes = plt.subplots(1, 3 if truth else 2, figsize=(9.0, 2.6), layout="constrained")
    res = np.array(_residuals(s))
    if res.size:
        axes[0].hist(res * 1e6, bins=30, color="#1f77b4")
    axes[0].set_xlabel("residual [µm]")
    axes[0].set_ylabel("readings")
    sv = np.array(cal["singular_values"], dtype=float)
    axes[1].semilogy(np.arange(1, sv.size + 1), sv, ".", color="#d62728")
    axes[1].set_xlabel("index")
    axes[1].set_ylabel("singular value (scaled)")
    if truth:
        z = np.array(truth["error_m"], dtype=float) / np.array(cal["std_m"], dtype=float)
        axes[2].plot(np.arange(z.size), z, ".", color="#2ca02c")
        for bound in (-truth["z_bound"], truth["z_bound"]):
            axes[2].axhline(bound, color="k", ls="--", lw=1)
        axes[2].set_xlabel("estimated coordinate")
        axes[2].set_ylabel("error / reported std")
    fig.suptitle(f"{s.id}: residuals, singular values, errors")
    return fg.saved(fig)


def _validation_rows(s: ScenarioResults) -> list[Any]:
    rows: list[Any] = []
    engines = s.summary.get("validation", {}).get("engines", {})
    for engine, runs in engines.items():
        for name in CONTROLLERS:
            e = runs.get(name, {})
            rows.append(
                [
                    cell(engine),
                    cell(name),
                    num(e.get("induced_position_m"), "m"),
                    num(e.get("induced_orientation_rad"), "rad"),
                    num(e.get("tracking_position_m"), "m"),
                    num(e.get("tracking_orientation_rad"), "rad"),
                    cell(fmt(e.get("meets_targets"))),
                ]
            )
    return rows


def calibration(report: Report) -> Section | None:
    """The calibration studies: per study a summary, the validation table, the noise sweep
    and one figure."""
    items = [s for s in report.inputs.calibration if isinstance(s.summary.get("calibration"), dict)]
    if not items:
        report.absent.append("calibration (no calibration run)")
        return None
    sec = Section("Kinematic calibration", "calibration")
    sec.text(
        "Anchors and encoder offsets identified from readings (reading = geometric length + "
        "offset): external calibration from measured poses, the pose noise propagated into "
        "the weights; self-calibration from the readings alone under a 3-2-1 datum. "
        "Simulated studies draw a built robot, take its readings from MuJoCo's tendon "
        "lengths, and run the six-DOF PD trajectory on it with the controller given the "
        "drawing's anchors (nominal), the identified ones and the built ones (ideal); the "
        "induced error is the motion against the ideal controller's, held against the "
        "paper's targets 0.015 mm and 0.005°."
    )
    for s in items:
        cal = s.summary["calibration"]
        sec.heading(f"{s.id} ({s.summary.get('method', '?')})")
        truth = cal.get("truth")
        words = (
            f"{cal['poses']} poses, {cal['readings']} readings, {cal['parameters']} parameters "
            f"of rank {cal['rank']}, condition {fmt(cal['condition'], '', 3)}; residual RMS "
            f"{fmt(cal['residual_rms_m'], 'm')}, variance factor "
            f"{fmt(cal['variance_factor'], '', 3)}; weakest combination: {cal['weak'][0]}."
        )
        if truth:
            words += (
                f" Against the truth (frame {truth['frame']}): largest error "
                f"{fmt(truth['max_abs_error_m'], 'm')}, "
                f"{fmt(truth['max_error_in_std'], '', 2)} reported standard deviations "
                f"(bound {fmt(truth['z_bound'], '', 2)})."
            )
        sec.text(words)
        if truth:
            std = np.array(cal["std_m"], dtype=float)
            err = np.abs(np.array(truth["error_m"], dtype=float))
            groups: dict[str, list[int]] = {"frame anchor": [], "platform anchor": [], "offset": []}
            for k, name in enumerate(cal["names"]):
                groups[
                    "offset" if name.startswith("offset") else " ".join(name.split()[:2])
                ].append(k)
            sec.table(
                table(
                    ["group", "coordinates", "largest |error|", "largest std", "median std"],
                    [
                        [
                            cell(g),
                            cell(str(len(ks))),
                            num(float(err[ks].max()), "m"),
                            num(float(std[ks].max()), "m"),
                            num(float(np.median(std[ks])), "m"),
                        ]
                        for g, ks in groups.items()
                        if ks
                    ],
                    "Identified against true, per parameter group [m].",
                )
            )
        sec.table(
            table(
                [
                    "engine",
                    "controller",
                    "induced position",
                    "induced orientation",
                    "tracking position",
                    "tracking orientation",
                    "meets targets",
                ],
                _validation_rows(s),
                "Largest errors over the PD run on the built robot, by the controller's "
                "anchors: induced = against the ideal controller's run, tracking = against "
                "the desired poses.",
            )
        )
        sweep = s.summary.get("validation", {}).get("sweep", {})
        if sweep:
            sec.table(
                table(
                    ["reading noise", "induced position p95", "induced orientation p95", "meets"],
                    [
                        [
                            num(lv["reading_noise_m"], "m"),
                            num(lv["induced_position_m"]["p"], "m"),
                            num(lv["induced_orientation_rad"]["p"], "rad"),
                            cell(fmt(lv["meets_targets"])),
                        ]
                        for lv in sweep.get("levels", [])
                    ],
                    f"Predicted induced error at each reading noise ({sweep.get('draws')} "
                    "parameter errors drawn from the design's covariance per level, pose and "
                    "angle noise scaled alike); largest level meeting the targets: "
                    f"{fmt(sweep.get('largest_meeting_targets_m'), 'm')}.",
                )
            )
        sec.figure(
            _figure(s),
            f"Calibration {s.id}: residuals, singular values and errors",
            "Left: the residuals (readings minus the identified robot's predicted readings) "
            "[µm]; middle: the singular values of the column-scaled weighted Jacobian; right "
            "(simulated studies): each coordinate's error over its reported standard "
            "deviation, dashed at the bound.",
        )
    return sec
