"""The floating-point work of the compiled kernel, and this CPU's peak rate to hold it to.

The peak is read from the CPU's own flags (``/proc/cpuinfo``): the widest double-precision
vector unit it reports and the fused multiply-add, with the number of FMA (or add and
multiply) pipes a core of that class has. That pipe count is an assumption, stated with the
figure: two 512-bit FMA units (Intel Xeon Sapphire Rapids and later, Skylake-SP Gold and
Platinum) give 8 doubles x 2 flops x 2 units = 32 flops per cycle per core; a Xeon with one
AVX-512 FMA unit peaks at half of that.
"""

from __future__ import annotations

from typing import Any


def flop_estimate(n_cables: int) -> dict[str, Any]:
    """Floating-point work of the numba kernel, counted from its source.

    Per cable and right-hand side: anchor rotation 15, cable vector 6, length 5 + sqrt, unit
    vector 3 + div, velocities and rates 23, centripetal 9, cable-inertia coefficients and
    bias 21, force b_i 15 and its sums 15, Jacobian row 9, mass-matrix accumulation 81: 202.
    Per right-hand side besides: rotation 40, ``R I R^T`` 75, assembly 30, gyroscopic 24,
    right-hand side 18, 6x6 Cholesky and solves 190 + 6 sqrt + 6 div, quaternion rate 20: 397.
    An RK4 step is four of them plus 132 for the combination and renormalisation; a control
    update (measured lengths and rates, PD, clip) about 55 per cable.

    Args:
        n_cables: number of cables.

    Returns:
        Counts (flops, and square roots plus divisions) per right-hand side, per RK4 step and
        per control update.
    """
    rhs = 202 * n_cables + 397
    sqrt_div = 2 * n_cables + 12
    step = 4 * rhs + 132
    control = 55 * n_cables
    return {
        "n_cables": n_cables,
        "rhs_flops": rhs,
        "rhs_sqrt_div": sqrt_div,
        "rk4_step_flops": step,
        "rk4_step_sqrt_div": 4 * sqrt_div + 2,
        "control_update_flops": control,
        "sweep_sample_step_flops": step + control,
    }


def vector_peak(flags: set[str]) -> dict[str, Any]:
    """Peak double-precision flops per cycle per core of a CPU with these flags.

    Args:
        flags: the CPU's feature flags (``/proc/cpuinfo`` ``flags`` or ``Features``).

    Returns:
        ``doubles_per_vector``, ``fma`` (bool), ``units`` (vector pipes assumed),
        ``flops_per_cycle`` and ``basis`` (one sentence saying what was read and assumed).
    """
    if "avx512f" in flags:
        lanes, fma, units, isa = 8, True, 2, "AVX-512 (avx512f)"
        note = "2 FMA units assumed (Xeon Sapphire Rapids class; 1-unit parts peak at half)"
    elif "avx2" in flags and "fma" in flags:
        lanes, fma, units, isa = 4, True, 2, "AVX2 with FMA (avx2, fma)"
        note = "2 FMA units assumed (Haswell and later)"
    elif "avx" in flags:
        lanes, fma, units, isa = 4, False, 2, "AVX (avx), no FMA"
        note = "one add and one multiply pipe assumed"
    elif "asimd" in flags:
        lanes, fma, units, isa = 2, True, 2, "Arm NEON (asimd)"
        note = "2 FMA pipes assumed"
    elif "sse2" in flags:
        lanes, fma, units, isa = 2, False, 2, "SSE2 (sse2), no FMA"
        note = "one add and one multiply pipe assumed"
    else:
        lanes, fma, units, isa = 1, False, 2, "no vector flags read"
        note = "scalar, one add and one multiply per cycle assumed"
    per_unit = lanes * (2 if fma else 1)
    return {
        "doubles_per_vector": lanes,
        "fma": fma,
        "units": units,
        "flops_per_cycle": per_unit * units,
        "basis": f"{isa}: {lanes} doubles per vector x {2 if fma else 1} flops per lane "
        f"x {units} units; {note}",
    }


def flop_bound_s(flops: int, sqrt_div: int, mhz: float | None) -> dict[str, float] | None:
    """Times [s] the work would take on one core of this CPU at scalar rates: 2 flops a cycle
    (two FP ports, no FMA pairing), or 4 (every op fused into an FMA), plus 5 cycles per sqrt
    or division (their throughput); and with 8-wide AVX-512 vectors across samples.

    Args:
        flops: floating-point operations (adds, multiplies).
        sqrt_div: square roots and divisions.
        mhz: the core clock [MHz], or None.

    Returns:
        The three bounds [s], or None without a clock.
    """
    if not mhz:
        return None
    hz = mhz * 1e6
    slow = sqrt_div * 5.0
    return {
        "scalar_2_per_cycle_s": (flops / 2.0 + slow) / hz,
        "scalar_fma_4_per_cycle_s": (flops / 4.0 + slow) / hz,
        "avx512_8_lanes_s": (flops / 2.0 + slow) / hz / 8.0,
    }


def achieved(
    flops_per_item: int, items: float, wall_s: float, cores: int, mhz: float | None,
    peak: dict[str, Any],
) -> dict[str, Any] | None:  # fmt: skip
    """Flops per cycle per core a run achieved, and their fraction of the vector peak.

    Args:
        flops_per_item: modelled flops of one item (a sample-step).
        items: items done in the run.
        wall_s: the run's wall time [s].
        cores: cores the run used.
        mhz: the core clock [MHz], or None.
        peak: :func:`vector_peak` of this CPU.

    Returns:
        ``flops_per_cycle``, ``fraction_of_peak``, ``gflops`` and the clock, or None without
        a clock.
    """
    if not mhz or wall_s <= 0:
        return None
    total = flops_per_item * items
    per_cycle = total / (wall_s * cores * mhz * 1e6)
    return {
        "flops_per_cycle_per_core": per_cycle,
        "fraction_of_peak": per_cycle / peak["flops_per_cycle"],
        "gflops": total / wall_s / 1e9,
        "clock_mhz": mhz,
        "cores": cores,
    }
