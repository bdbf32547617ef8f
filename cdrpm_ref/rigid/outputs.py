"""Per-sample outputs of a reference simulation: pose, twist, cable lengths and rates, tensions,
and each cable's axial and radial inertial force (the paper's Fig. 6).

All vectors are in the fixed frame A; SI units.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cdrpm_ref.kernels.compiled_model import CompiledModel
from cdrpm_ref.rigid.dynamics import Model
from cdrpm_ref.rigid.integrate import Trajectory
from cdrpm_ref.rotation import Array


def sample_outputs(
    model: Model,
    traj: Trajectory,
    tensions: Array | Callable[[float, Array], Array],
    wrench: Array | Callable[[float, Array], Array] | None = None,
) -> dict[str, Array]:
    """Outputs at every sample of a trajectory.

    Args:
        model: the model that made the trajectory.
        traj: its samples.
        tensions: (n,) constant tensions [N], ``f(t, y)``, or an (N, n) array, one row a
            sample.
        wrench: disturbance wrench [N; N m] at G in A, as for :func:`cdrpm_ref.simulate`.

    Returns:
        ``t`` (N,) [s]; ``position`` (N, 3) [m]; ``quaternion`` (N, 4) wxyz; ``velocity``
        (N, 3) [m/s]; ``angular_velocity`` (N, 3) [rad/s]; ``acceleration`` (N, 6) [m/s^2;
        rad/s^2]; ``length``, ``rate`` (N, n) [m, m/s]; ``tension`` (N, n) [N];
        ``axial_inertial`` and ``radial_inertial`` (N, n) [N].
    """
    n = model.robot.n_cables
    count = traj.t.size
    out: dict[str, Array] = {
        "t": traj.t,
        "position": traj.y[:, 0:3],
        "quaternion": traj.y[:, 3:7],
        "velocity": traj.y[:, 7:10],
        "angular_velocity": traj.y[:, 10:13],
        "acceleration": np.empty((count, 6)),
        "length": np.empty((count, n)),
        "rate": np.empty((count, n)),
        "tension": np.empty((count, n)),
        "axial_inertial": np.empty((count, n)),
        "radial_inertial": np.empty((count, n)),
    }
    tau_rows = np.asarray(tensions) if not callable(tensions) else None
    # the accelerations by the compiled explicit form where the model is the plain Model
    # (equal to round-off); the cable forces by the model's own equations
    explicit = (
        CompiledModel(model.robot, model.gravity, model.cable_model)
        if type(model) is Model
        else model
    )
    for k, (t, y) in enumerate(zip(traj.t, traj.y, strict=True)):
        if callable(tensions):
            tau = tensions(t, y)
        elif tau_rows is not None and tau_rows.ndim == 2:
            tau = tau_rows[k]
        else:
            tau = np.asarray(tau_rows)
        wr = wrench(t, y) if callable(wrench) else wrench
        acc = explicit.derivative(y, tau, wr)[7:13]
        cs = model.cable_state(y)
        forces = model.cable_forces(y, acc, tau, cs)
        out["acceleration"][k] = acc
        out["length"][k] = cs.length
        out["rate"][k] = cs.rate
        out["tension"][k] = tau
        out["axial_inertial"][k] = forces.axial_inertial
        out["radial_inertial"][k] = forces.radial_inertial
    return out
