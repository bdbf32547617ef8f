"""Measurements on sampled trajectories: oscillation periods and drifts."""

from __future__ import annotations

import numpy as np

from cdrpm_ref.rotation import Array


def crossing_times(t: Array, signal: Array, rising: bool = True) -> Array:
    """Times [s] where ``signal`` crosses zero (upward if ``rising``), linearly interpolated."""
    s = np.asarray(signal, dtype=float)
    if rising:
        idx = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    else:
        idx = np.nonzero((s[:-1] > 0) & (s[1:] <= 0))[0]
    frac = s[idx] / (s[idx] - s[idx + 1])
    return np.asarray(t[idx] + frac * (t[idx + 1] - t[idx]))


def measured_period(t: Array, velocity: Array) -> float:
    """Mean period [s] of an oscillation from the upward zero crossings of its velocity
    (the minima of the position); needs at least two crossings.

    Linear interpolation is second-order accurate, and at a velocity zero of a near-harmonic
    motion the curvature of the velocity vanishes, so samples at 1e-4 s give ~1e-8 s.
    """
    times = crossing_times(t, velocity, rising=True)
    if times.size < 2:
        raise ValueError("measured_period: fewer than two oscillations in the samples")
    return float((times[-1] - times[0]) / (times.size - 1))
