"""Kinematic calibration: reading = geometric length + offset; external calibration from
measured poses, self-calibration from the readings alone, identifiability of a design, and
simulated studies.

Units SI (lengths [m], angles [rad]); frame anchors in the fixed frame A, platform anchors in
the platform frame B, poses of B in A. See ``docs/calibration.md``.
"""

from cdrpm_ref.calibration.identify import (
    Calibration,
    Identifiability,
    calibrate_external,
    calibrate_self,
    gauge_coordinates,
    identifiability,
)
from cdrpm_ref.calibration.model import GROUPS, KinematicParameters, predicted_readings
from cdrpm_ref.calibration.study import (
    Measurements,
    box_poses,
    built_parameters,
    greedy_poses,
    in_datum,
    measure,
)

__all__ = [
    "GROUPS",
    "Calibration",
    "Identifiability",
    "KinematicParameters",
    "Measurements",
    "box_poses",
    "built_parameters",
    "calibrate_external",
    "calibrate_self",
    "gauge_coordinates",
    "greedy_poses",
    "identifiability",
    "in_datum",
    "measure",
    "predicted_readings",
]
