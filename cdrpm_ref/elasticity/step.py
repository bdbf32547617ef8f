"""Fixed steps for stiff elastic cables: accuracy, RK4's stability limit and sampling.

Elastic cables bring modes of tens to hundreds of Hz (``cdrpm_ref.elasticity.modal``). A fixed
step ``dt`` [s] for them follows two bounds on the linearised system's eigenvalues lambda
(``[s^-1]``, ``+- i omega`` for an undamped mode of angular frequency omega [rad/s]):

* accuracy: ``omega_max dt <= 0.05`` (:data:`ACCURACY`), which keeps RK4's phase error per
  period ``2 pi (omega dt)^4 / 120`` below 4e-7; :func:`default_step` gives that step;
* stability: RK4 is stable where ``|R(dt lambda)| <= 1``, ``R(z) = 1 + z + z^2/2 + z^3/6 +
  z^4/24``; on the imaginary axis that is ``dt omega <= 2 sqrt(2)``
  (:data:`RK4_IMAGINARY_LIMIT`), on the negative real axis ``dt |lambda| <= 2.785``.
  :func:`rk4_stability_limit` gives the largest stable step for any set of eigenvalues, and
  :func:`check_step` refuses a larger one with a message stating the bound.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import brentq

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.dynamics import Model
from cdrpm_ref.rotation import Array

#: omega_max dt of the default fixed step (accuracy, not stability).
ACCURACY = 0.05

#: RK4's stability limit on the imaginary axis, ``dt omega`` (exactly 2 sqrt 2).
RK4_IMAGINARY_LIMIT = 2.0 * np.sqrt(2.0)


def rk4_amplification(z: Array) -> Array:
    """RK4's amplification factor ``R(z)`` for ``z = dt lambda`` (complex)."""
    z = np.asarray(z, dtype=complex)
    return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))


def _ray_limit(lam: complex) -> float:
    """Largest ``s > 0`` with ``|R(s lam)| <= 1`` on (0, s], for Re(lam) <= 0 [s]."""
    size = abs(lam)
    if lam.real == 0.0:
        return float(RK4_IMAGINARY_LIMIT / size)
    unit = lam / size

    def gap(s: float) -> float:
        return float(np.abs(rk4_amplification(np.array(s * unit)))) - 1.0

    # |R| < 1 just right of 0 for Re(lam) < 0, and |R(z)| > 1 for |z| >= 3 (RK4's stability
    # region lies inside the disc of radius 2.9); the first crossing on a fine grid is bracketed
    grid = np.linspace(1e-6, 3.0, 3001)
    values = np.abs(rk4_amplification(grid * unit)) - 1.0
    k = int(np.argmax(values > 0.0))
    return float(brentq(gap, grid[k - 1], grid[k], xtol=1e-15, rtol=1e-15)) / size


def rk4_stability_limit(eigenvalues: Array) -> float:
    """Largest fixed step [s] at which RK4 is stable for every eigenvalue [s^-1] with
    ``Re <= 0`` (growing modes are the system's own, not the integrator's, and are skipped).

    Args:
        eigenvalues: eigenvalues of the linearised first-order system, e.g.
            ``np.linalg.eigvals(ElasticModes.state_matrix())``, or ``1j * omega`` for
            undamped modes of angular frequencies omega [rad/s].

    Returns:
        The bound [s]; ``inf`` when no eigenvalue limits the step.
    """
    lam = np.atleast_1d(np.asarray(eigenvalues, dtype=complex))
    scale = max(1.0, float(np.abs(lam).max(initial=0.0)))
    # eigenvalues of a real system come as roundoff-perturbed pairs; a real part below
    # 1e-12 of the largest modulus is taken as zero (an undamped mode)
    lam = np.where(np.abs(lam.real) <= 1e-12 * scale, 1j * lam.imag, lam)
    usable = lam[(lam.real <= 0.0) & (np.abs(lam) > 1e-12 * scale)]
    if usable.size == 0:
        return float("inf")
    return min(_ray_limit(complex(v)) for v in usable)


def default_step(omega_max: float, sample_dt: float | None = None) -> float:
    """The default fixed step [s]: ``ACCURACY / omega_max``, shortened so that a whole number
    of steps fills ``sample_dt`` [s] when it is given.

    Args:
        omega_max: angular frequency of the stiffest mode [rad/s], > 0.
        sample_dt: output interval [s].
    """
    if not omega_max > 0:
        raise CdrpmError(f"omega_max: {omega_max} rad/s, must be > 0")
    dt = ACCURACY / omega_max
    if sample_dt is None:
        return dt
    return sample_dt / int(np.ceil(sample_dt / dt * (1.0 - 1e-12)))


def check_step(dt: float, eigenvalues: Array, field: str = "dt") -> None:
    """Refuse a fixed RK4 step above the stability limit of :func:`rk4_stability_limit`.

    Args:
        dt: the step [s].
        eigenvalues: as in :func:`rk4_stability_limit` [s^-1].
        field: name of the setting, for the message (``"<file>: <key>"``).

    Raises:
        CdrpmError: ``dt`` exceeds the limit; the message gives the bound in s.
    """
    limit = rk4_stability_limit(eigenvalues)
    if dt > limit:
        omega = float(np.abs(np.asarray(eigenvalues)).max())
        raise CdrpmError(
            f"{field}: {dt:.6g} s exceeds RK4's stability limit {limit:.6g} s for the stiffest "
            f"mode ({omega / (2 * np.pi):.6g} Hz); use at most {limit:.6g} s "
            f"(accuracy suggests {ACCURACY / omega:.3g} s)"
        )


def sampling_warning(sample_dt: float, f_max: float) -> str | None:
    """A warning when the output interval [s] is too coarse for the fastest mode f_max [Hz]
    (more than ``1 / (4 f_max)``: under four samples a period), else None."""
    bound = 1.0 / (4.0 * f_max)
    if sample_dt > bound:
        return (
            f"sample_dt {sample_dt:.6g} s is coarser than 1/(4 f_max) = {bound:.6g} s for the "
            f"fastest mode ({f_max:.6g} Hz): the trajectory under-samples it"
        )
    return None


def rk4_staged(
    model: Model,
    tensions: Callable[[float, Array], Array],
    y0: Array,
    t0: float,
    dt: float,
    steps: int,
) -> Array:
    """Classical RK4 with the tensions evaluated at every stage, ``f(t, y)`` [N].

    A state-dependent law (elastic cables) must be evaluated at each stage for RK4 to keep its
    order and its stability region; holding it over a step, as for a drive's command, makes
    the method first order in the cables' stiffness.

    Args:
        model: the reference model.
        tensions: ``f(t [s], y) -> (n,)`` [N], e.g.
            :class:`cdrpm_ref.elasticity.law.ElasticTensions`.
        y0: (13,) initial state.
        t0: initial time [s].
        dt: step [s].
        steps: number of steps.

    Returns:
        (steps + 1, 13) states at ``t0 + k dt``, quaternions normalised.
    """
    out = np.empty((steps + 1, y0.size))
    out[0] = y = np.asarray(y0, dtype=float)
    t = t0

    def f(tk: float, yk: Array) -> Array:
        return model.derivative(yk, tensions(tk, yk))

    for k in range(steps):
        k1 = f(t, y)
        k2 = f(t + 0.5 * dt, y + 0.5 * dt * k1)
        k3 = f(t + 0.5 * dt, y + 0.5 * dt * k2)
        k4 = f(t + dt, y + dt * k3)
        y = y + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        y[3:7] /= np.linalg.norm(y[3:7])
        t = t0 + (k + 1) * dt
        out[k + 1] = y
    return out
