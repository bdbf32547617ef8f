"""Measurements on sampled trajectories: oscillation periods and frequencies."""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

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


def measured_frequency(t: Array, signal: Array) -> float:
    """Frequency [Hz] of a near-sinusoidal signal sampled at evenly spaced times t [s]: the
    peak of a Hann-windowed, 16x zero-padded FFT, refined by a least-squares fit of
    ``a cos + b sin + c`` (the signal in any unit)."""
    x = signal - signal.mean()
    n = 16 * x.size
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size), n))
    k = int(np.argmax(spec[1:])) + 1
    dt = float(t[1] - t[0])
    f0 = k / (n * dt)

    def residual(p: Array) -> Array:
        w = 2.0 * np.pi * p[3]
        return np.asarray(p[0] * np.cos(w * t) + p[1] * np.sin(w * t) + p[2] - signal)

    def jacobian(p: Array) -> Array:
        """(N, 4) derivatives of the residual by a, b, c and the frequency [Hz]."""
        phase = 2.0 * np.pi * p[3] * t
        cos, sin = np.cos(phase), np.sin(phase)
        rate = 2.0 * np.pi * t * (p[1] * cos - p[0] * sin)
        return np.column_stack([cos, sin, np.ones_like(t), rate])

    scale = max(float(np.abs(x).max()), 1e-300)
    fit = least_squares(
        residual, [scale, scale, 0.0, f0], jac=jacobian, x_scale=[scale, scale, scale, 1.0]
    )
    return float(fit.x[3])
