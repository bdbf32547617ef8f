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

Through slack events the accuracy step is not enough: the law's kink costs RK4 its fourth
order, and the error grows with the number of events. :func:`slack_step` chooses the step of
a run on held winches from an error estimate instead: step doubling over the compared run.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy  # its submodules load on first use: scipy.optimize takes about 1 s

from cdrpm_ref.elasticity.law import CLIP_INSTANTS, SLACK_INSTANTS, ElasticCables
from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.kernels.data import kernel_array
from cdrpm_ref.rigid.dynamics import Model
from cdrpm_ref.rotation import Array, orientation_error_many

#: omega_max dt of the default fixed step (accuracy, not stability).
ACCURACY = 0.05

#: RK4's stability limit on the imaginary axis, ``dt omega`` (exactly 2 sqrt 2).
RK4_IMAGINARY_LIMIT = 2.0 * np.sqrt(2.0)

#: Part of the comparison's tolerances that the estimated error of a step through slack
#: events may take (:func:`slack_step`).
SLACK_FRACTION = 0.5

#: Halvings of the accuracy step :func:`slack_step` tries before it gives up.
MAX_HALVINGS = 6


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
    return float(scipy.optimize.brentq(gap, grid[k - 1], grid[k], xtol=1e-15, rtol=1e-15)) / size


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


@dataclass(frozen=True)
class SlackStep:
    """The fixed step :func:`slack_step` chose, and the estimates it chose it from.

    Attributes:
        step: the chosen step [s].
        accuracy_step: the accuracy step it started from [s] (:func:`default_step`).
        smooth: True when the run at the accuracy step never counted a slack or clipped
            cable: the law stays smooth and the accuracy step is kept unestimated.
        order: the order of convergence the estimates assume (2 without damping, 1 with).
        steps: the steps estimated [s], coarsest first.
        position_errors: the estimated largest position error [m] of the run at each step.
        orientation_errors: the same in orientation [rad].
        met: whether the chosen step's estimates are within the fraction of the tolerances
            (False only when :data:`MAX_HALVINGS` halvings did not get there).
    """

    step: float
    accuracy_step: float
    smooth: bool
    order: int
    steps: tuple[float, ...] = ()
    position_errors: tuple[float, ...] = ()
    orientation_errors: tuple[float, ...] = ()
    met: bool = True

    def summary(self) -> dict[str, object]:
        """The entries of a run's summary (SI units, the keys naming them)."""
        return {
            "step_s": self.step,
            "accuracy_step_s": self.accuracy_step,
            "smooth": self.smooth,
            "order": self.order,
            "estimated_steps_s": list(self.steps),
            "estimated_position_errors_m": list(self.position_errors),
            "estimated_orientation_errors_rad": list(self.orientation_errors),
            "met": self.met,
        }


#: How many runs of :func:`held_rk4` are kept for a repeated call (each (m, 13) states).
HELD_RUNS_KEPT = 16

#: The kept runs of :func:`held_rk4`: the SHA-256 of their inputs to (states, kinked).
_HELD_RUNS: dict[bytes, tuple[Array, bool]] = {}


def held_rk4(
    model: Model,
    cables: ElasticCables,
    lengths: Array,
    y0: Array,
    times: Array,
    wrench: Array,
    dt: float,
) -> tuple[Array, bool]:
    """The compiled RK4 of :mod:`cdrpm_ref.elasticity.compiled` on winches held at ``lengths``.

    Args:
        model: the plant (its cable density and cable model).
        cables: EA [N] and c [N s/m].
        lengths: (n,) unstretched lengths [m], held.
        y0: (13,) start state at ``times[0]``.
        times: (m,) output times [s], ``times[0]`` the start; every interval a whole number
            of steps.
        wrench: (6,) constant disturbance at G in A [N; N m].
        dt: the step [s].

    Returns:
        The states (m, 13) at ``times``, and whether a cable was slack or clipped at the end
        of any step. The run is pure: the last :data:`HELD_RUNS_KEPT` runs are kept, keyed by
        every number that shapes them, and a repeated call returns a copy of the kept states
        (the estimate of :func:`slack_step` is asked again when the same scenario is loaded
        twice in one process).
    """
    # numba loads on the first run, not when the scenario loader imports this module
    from cdrpm_ref.elasticity.compiled import rk4_elastic_run
    from cdrpm_ref.kernels.compiled_model import kernel_inputs

    n = model.robot.n_cables
    fa, pa, mass, inertia, rho, kappa, gravity = kernel_inputs(model)
    ea, c = cables.per_cable(n)
    held = kernel_array(lengths)
    still = np.zeros(n)
    tmax = kernel_array(model.robot.tension_max)
    wr = kernel_array(wrench)
    times = np.asarray(times, dtype=float)
    key = hashlib.sha256()
    for part in (fa, pa, mass, inertia, rho, kappa, gravity, ea, c, held, tmax, wr, y0, times,
                 dt):  # fmt: skip
        key.update(np.ascontiguousarray(part, dtype=float).tobytes())
        key.update(repr(np.shape(part)).encode())
    digest = key.digest()
    kept = _HELD_RUNS.get(digest)
    if kept is not None:
        return kept[0].copy(), kept[1]
    last = np.zeros((2, n), dtype=np.int64)
    counts = np.zeros((4, n), dtype=np.int64)
    spent = np.zeros((2, n))
    out = np.empty((times.size, 13))
    out[0] = y = kernel_array(y0)
    for k in range(1, times.size):
        steps = max(1, int(round((times[k] - times[k - 1]) / dt)))
        y = rk4_elastic_run(
            fa, pa, mass, inertia, rho, kappa, gravity, y, (times[k] - times[k - 1]) / steps,
            steps, held, still, ea, c, tmax, wr, last, counts, spent,
        )  # fmt: skip
        out[k] = y
    kinked = bool(counts[SLACK_INSTANTS].any() or counts[CLIP_INSTANTS].any())
    while len(_HELD_RUNS) >= HELD_RUNS_KEPT:
        del _HELD_RUNS[next(iter(_HELD_RUNS))]  # the oldest run first
    _HELD_RUNS[digest] = (out.copy(), kinked)
    return out, kinked


def slack_step(
    model: Model,
    cables: ElasticCables,
    lengths: Array,
    y0: Array,
    times: Array,
    wrench: Array,
    accuracy_step: float,
    position_tolerance: float,
    orientation_tolerance: float,
    fraction: float = SLACK_FRACTION,
) -> SlackStep:
    """The fixed RK4 step [s] of a run on held winches, from an error estimate through slack.

    The rule: run the plant by RK4 at the accuracy step ``h`` (:func:`default_step`) over
    ``times``; if no cable is slack or clipped at the end of any step, keep ``h``. Otherwise
    the law's kinks make RK4 converge at order ``p = 2`` (``p = 1`` with damping, whose
    tension jumps at re-tension), and step doubling estimates the error of the run at ``h``
    from the run at ``h / 2``: ``e(h) = max |y_h - y_{h/2}| / (1 - 2^-p)`` over the samples,
    in position and in orientation. Halve until both estimates are within ``fraction`` of the
    tolerances; the step kept is the coarser of the last pair, whose error was estimated.

    Args:
        model: the plant the fixed-step engines integrate (without cable mass for those
            that carry none).
        cables: EA [N] and c [N s/m].
        lengths: (n,) unstretched lengths [m], held.
        y0: (13,) start state at ``times[0]``.
        times: (m,) output times [s] of the compared run.
        wrench: (6,) constant disturbance at G in A [N; N m].
        accuracy_step: ``h`` [s]; it divides every output interval, and so does each half.
        position_tolerance: the comparison's bound on the position [m].
        orientation_tolerance: the comparison's bound on the orientation [rad].
        fraction: the part of the tolerances the estimate may take (:data:`SLACK_FRACTION`).

    Returns:
        The chosen step and the estimates.
    """
    h = float(accuracy_step)
    order = 2 if cables.undamped else 1
    coarse, kinked = held_rk4(model, cables, lengths, y0, times, wrench, h)
    if not kinked:
        return SlackStep(h, h, True, order)
    gain = 1.0 / (1.0 - 2.0**-order)
    steps: list[float] = []
    pos: list[float] = []
    rot: list[float] = []
    for _ in range(MAX_HALVINGS):
        fine, _ = held_rk4(model, cables, lengths, y0, times, wrench, 0.5 * h)
        steps.append(h)
        pos.append(gain * float(np.linalg.norm(coarse[:, :3] - fine[:, :3], axis=1).max()))
        rot.append(gain * float(orientation_error_many(coarse[:, 3:7], fine[:, 3:7]).max()))
        if pos[-1] <= fraction * position_tolerance and rot[-1] <= fraction * orientation_tolerance:
            return SlackStep(h, accuracy_step, False, order, tuple(steps), tuple(pos), tuple(rot))
        h, coarse = 0.5 * h, fine
    return SlackStep(h, accuracy_step, False, order, tuple(steps), tuple(pos), tuple(rot), False)
