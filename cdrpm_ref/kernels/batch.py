"""Batched closed loops: S independent PD loops on the compiled kernel, vectorised across samples.

Every sample is one closed loop of :mod:`bench.cases.pd`: the paper's joint-space PD with a
zero-order hold and a Pott closed-form feedforward, around the reference plant of
:mod:`cdrpm_ref.rigid.dynamics` (cable inertia included) integrated by classical RK4. The samples
share the platform (mass, inertia), the gains, the trajectory and the tension limits; each has
its own three geometries:

* ``force_geometry``: the plant's anchors, where the tensions act and the cables' inertia
  lives;
* ``measure_geometry``: the anchors the plant's cable lengths and rates are measured with
  (usually the force geometry);
* ``control_geometry``: the controller's model of the anchors, giving the desired lengths and
  rates and the inverse-dynamics feedforward.

The readable model is :class:`cdrpm_ref.rigid.dynamics.Model` and the readable law is
``bench.cases.pd.PdLaw`` with ``force_distribution = "closed_form"``; the loops run on one
compiled kernel, :mod:`cdrpm_ref.kernels.closed_loop`, vectorised across samples and parallel over
blocks of them, which ``tests/test_batch.py`` checks against them. The loops' data
(:class:`BatchGeometry`, :class:`BatchClosedLoop`, :class:`BatchResult`) live in
:mod:`cdrpm_ref.kernels.data` and are re-exported here.

Control update at ``t_k = k * control_period``, for each sample (as ``PdLaw`` with
``force_distribution = "closed_form"``):

1. ``L, dL/dt`` of the plant state with the measure geometry (``dL/dt = J [v; omega]``);
2. ``L_d, dL_d/dt`` of ``desired_states[k]`` with the control geometry;
3. feedforward ``"inverse_dynamics"``: ``w`` = the controller model's inverse dynamics (cable
   density ``controller_cable_density``, control geometry, no disturbance) at
   ``desired_states[k], desired_accels[k]``; Pott's closed form ``tau_ff = tau_m + W^+ (w -
   W tau_m)`` with ``W = -J_d^T`` and ``tau_m = pretension``, then clipped into the limits (as
   :func:`cdrpm_ref.rigid.force_distribution.distribute` returns it); the update counts as
   infeasible when the clipped tensions miss ``w`` by more than
   :data:`cdrpm_ref.rigid.force_distribution.DEFAULT_TOL` in some component, i.e. when the closed
   form left the limits. Feedforward ``"none"``: ``tau_ff = pretension``;
4. ``tau = clip(tau_ff + kp (L - L_d) + kd (dL/dt - dL_d/dt))``, every clipped cable counted;
5. ``tau`` held for ``substeps`` RK4 steps of ``control_period / substeps``, the quaternion
   renormalised after each step.
"""

from __future__ import annotations

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.kernels.closed_loop import run_batch_numba
from cdrpm_ref.kernels.data import (
    FEEDFORWARDS,
    BatchClosedLoop,
    BatchGeometry,
    BatchResult,
    PdGains,
    kernel_array,
)
from cdrpm_ref.rigid.dynamics import STATE_SIZE
from cdrpm_ref.rotation import Array

__all__ = [
    "BACKENDS",
    "FEEDFORWARDS",
    "BatchClosedLoop",
    "BatchGeometry",
    "BatchResult",
    "PdGains",
    "run_batch",
]

#: Backends of :func:`run_batch`.
BACKENDS = ("numba",)


# ================================================================================ loop
def _check_inputs(
    loop: BatchClosedLoop,
    desired_states: Array,
    desired_accels: Array,
    y0: Array,
    wrench: Array,
    sample_every: int,
) -> tuple[Array, Array, Array, Array]:
    S = loop.n_samples
    ys = kernel_array(desired_states)
    ad = kernel_array(desired_accels)
    if ys.ndim != 2 or ys.shape[1] != STATE_SIZE or ys.shape[0] < 1:
        raise CdrpmError(f"desired_states: shape {ys.shape}, expected (K + 1, {STATE_SIZE})")
    if ad.shape != (ys.shape[0], 6):
        raise CdrpmError(f"desired_accels: shape {ad.shape}, expected ({ys.shape[0]}, 6)")
    y = np.array(np.broadcast_to(np.asarray(y0, dtype=float), (S, STATE_SIZE)))
    norm = np.linalg.norm(y[:, 3:7], axis=1, keepdims=True)
    if np.any(norm < 1e-12):
        raise CdrpmError("y0: a quaternion is zero")
    y[:, 3:7] /= norm
    wr = np.asarray(wrench, dtype=float)
    if wr.shape != (6,):
        raise CdrpmError(f"wrench: shape {wr.shape}, expected (6,)")
    if int(sample_every) != sample_every or sample_every < 1:
        raise CdrpmError(f"sample_every: {sample_every}, expected an integer >= 1")
    for name, arr in (("desired_states", ys), ("desired_accels", ad), ("y0", y), ("wrench", wr)):
        if not np.all(np.isfinite(arr)):
            raise CdrpmError(f"{name}: contains a non-finite number")
    return ys, ad, y, wr


def run_batch(
    loop: BatchClosedLoop,
    desired_states: Array,
    desired_accels: Array,
    y0: Array,
    wrench: Array,
    sample_every: int,
    backend: str = "numba",
) -> BatchResult:
    """Run S closed loops over the control instants ``t_k = k * control_period``, k = 0..K.

    Args:
        loop: the loops (plant, controller and gains).
        desired_states: (K + 1, 13) desired state at each control instant, frame A.
        desired_accels: (K + 1, 6) desired ``[a_G; alpha]`` in A [m/s^2; rad/s^2].
        y0: (13,) or (S, 13) initial plant states at t = 0; quaternions normalised here.
        wrench: (6,) constant disturbance ``[F [N]; torque [N m]]`` at G in A on the plant.
        sample_every: keep the instants with ``k % sample_every == 0``.
        backend: ``"numba"``, the only one (:mod:`cdrpm_ref.kernels.closed_loop`).

    Returns:
        The samples, ``N = K // sample_every + 1`` per loop, and the counters.

    Raises:
        CdrpmError: bad shapes, a non-finite input, or an unknown backend.
    """
    if backend not in BACKENDS:
        raise CdrpmError(f"backend: {backend!r}, expected one of {BACKENDS}")
    ys, ad, y, wr = _check_inputs(loop, desired_states, desired_accels, y0, wrench, sample_every)
    return run_batch_numba(loop, ys, ad, y, wr, int(sample_every))
