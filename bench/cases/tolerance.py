"""Assembly-tolerance sensitivity: the allowed tolerance sphere (ATS) of the paper's Section IV.

A study draws displacements of the frame anchors (r_i, for ``"fixed"``) and of the platform
anchors (s_i, for ``"moving"``; both for ``"both"``), uniformly in volume inside balls of a
radius (eq. 19), runs the PD closed loop for every draw as one batch, and measures per draw

* the tracking error: the motion against the desired trajectory;
* the induced error: the motion against the nominal closed loop (unperturbed anchors), the
  error the tolerances add;

each as a metric over ``t >= error_window_start`` (``error_metric``: the maximum, the
default; the RMS over the window's samples; or the last sample's value) of the position error
norm [m], the orientation error angle [rad], and per component: x, y, z [m] and the rotation
about x, y, z of A [rad] (the rotation vector of ``q q_ref^-1``).

Displacement models (``displacement``): ``"independent"`` (the default) draws one vector per
anchor; ``"common"`` draws one vector r for all frame anchors and one s for all platform
anchors, as eq. (19) is printed (no index i).

Modes (the three readings of the paper's "all the induced errors are caused because of
calculation errors"):

* ``assembly``: the built robot has the displaced anchors; the controller keeps the nominal
  geometry (its lengths, Jacobian and feedforward).
* ``model``: the robot is nominal; the controller's inverse kinematics, Jacobian and
  feedforward use the displaced anchors.
* ``directions``: the built robot's tensions act along the displaced cable directions, while
  the lengths it measures stay the nominal geometry's; the controller is nominal.

Draws use common random numbers: one set of unit-ball draws per anchor set (seeded from the
study's seed and the set), scaled by each radius, so that the statistics are smooth in the
radius and the bisection of the ATS search is well posed.

A unit of work is one (anchor set, radius) batch: a pure function of its spec, so that it
gives the same numbers wherever it runs (in this process, a local process, a Dask worker).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from bench.scenario import Scenario
from bench.scenario.desired import desired_many
from bench.store.provenance import results_key
from cdrpm_ref.kernels.batch import BatchClosedLoop, BatchGeometry, run_batch
from cdrpm_ref.rotation import Array, quat_multiply_many, quat_to_rotvec_many

SETS = ("fixed", "moving", "both")
COMPONENTS = ("x", "y", "z", "rx", "ry", "rz")


def unit_ball(rng: np.random.Generator, shape: tuple[int, ...]) -> Array:
    """Points uniform in volume inside the unit ball, ``shape + (3,)``: a direction uniform on
    the sphere times a radius distributed as ``U^(1/3)``."""
    d = rng.normal(size=(*shape, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return d * rng.uniform(size=(*shape, 1)) ** (1.0 / 3.0)


def draws(scenario: Scenario, samples: int) -> tuple[Array, Array]:
    """Unit-ball draws (samples, n, 3) for the frame and for the platform anchors, from the
    study's seed: the same for every radius and every anchor set. With ``displacement =
    "common"`` every anchor of a set gets its sample's one vector (eq. (19) as printed)."""
    assert scenario.tolerance is not None
    n = scenario.robot.n_cables
    seq = np.random.SeedSequence(scenario.tolerance.seed)
    fixed_seq, moving_seq = seq.spawn(2)
    per = n if scenario.tolerance.displacement == "independent" else 1
    fixed = unit_ball(np.random.default_rng(fixed_seq), (samples, per))
    moving = unit_ball(np.random.default_rng(moving_seq), (samples, per))
    shape = (samples, n, 3)
    return np.broadcast_to(fixed, shape).copy(), np.broadcast_to(moving, shape).copy()


@dataclass(frozen=True)
class UnitSpec:
    """One batch of a sweep.

    Attributes:
        scenario: the tolerance scenario (pickled to workers whole).
        samples: draws in the batch.
        anchor_set: ``"fixed"``, ``"moving"`` or ``"both"``.
        radius_fixed: radius of the frame anchors' ball [m] (0 when they stay).
        radius_moving: radius of the platform anchors' ball [m] (0 when they stay).
        backend: ``"numba"`` (the only backend) for :func:`cdrpm_ref.kernels.batch.run_batch`.
        cable_density: the plant's rho [kg/m] (the scenario's, or 0 for massless checks).
    """

    scenario: Scenario
    samples: int
    anchor_set: str
    radius_fixed: float
    radius_moving: float
    backend: str = "numba"
    cable_density: float | None = None

    @property
    def key(self) -> str:
        """File-name key of the unit: set and radii."""
        return f"{self.anchor_set}_{self.radius_fixed:.6e}_{self.radius_moving:.6e}"

    def digest(self) -> str:
        """Hash of everything the unit's numbers depend on: the scenario's inputs, the code
        and the libraries (:func:`bench.store.provenance.results_key`) and the unit's spec."""
        h = hashlib.sha256(results_key(self.scenario.inputs).encode())
        h.update(repr((self.samples, self.key, self.backend, self.cable_density)).encode())
        return h.hexdigest()[:16]


@dataclass
class UnitResult:
    """Per-draw metrics of one unit, each (samples,) or (samples, 6) [m or rad].

    Attributes:
        key: the unit's key.
        digest: the unit's spec digest.
        tracking_position, tracking_orientation: (S,) max tracking errors [m], [rad].
        induced_position, induced_orientation: (S,) max induced errors [m], [rad].
        tracking_components, induced_components: (S, 6) max |x|, |y|, |z| [m] and rotation
            about x, y, z [rad].
        clips: (S,) tension clips; infeasible: (S,) infeasible feedforwards.
        failures: index -> reason for draws whose simulation failed (their errors are inf).
        wall_time_s: time of the unit [s].
    """

    key: str
    digest: str
    tracking_position: Array
    tracking_orientation: Array
    induced_position: Array
    induced_orientation: Array
    tracking_components: Array
    induced_components: Array
    clips: Array
    infeasible: Array
    failures: dict[int, str] = field(default_factory=dict)
    wall_time_s: float = 0.0


# ------------------------------------------------------------------------------ the loop
_DESIRED: dict[tuple[str, float, float], tuple[Array, Array]] = {}


def _trajectory_key(scenario: Scenario) -> bytes:
    """Bytes that change with the desired trajectory (a study may replace the file's)."""
    traj = scenario.trajectory
    assert traj is not None
    arrays = (traj.centre, traj.amplitude, traj.frequency, traj.phase)
    head = repr((traj.type, traj.ramp, traj.ramp_time)).encode()
    return head + b"".join(np.asarray(a, float).tobytes() for a in arrays)


def _desired_table(scenario: Scenario) -> tuple[Array, Array]:
    """Desired states (K+1, 13) and accelerations (K+1, 6) at the control instants, cached per
    scenario file content and time grid (a worker computes them once per study)."""
    assert scenario.pd is not None
    assert scenario.trajectory is not None
    key = (
        hashlib.sha256(scenario.path.read_bytes() + _trajectory_key(scenario)).hexdigest(),
        scenario.time.duration,
        scenario.pd.control_period,
    )
    if key not in _DESIRED:
        steps = int(round(scenario.time.duration / scenario.pd.control_period))
        t = scenario.pd.control_period * np.arange(steps + 1)
        _DESIRED.clear()
        _DESIRED[key] = desired_many(scenario.trajectory, t)
    return _DESIRED[key]


def _substeps(scenario: Scenario) -> int:
    """RK4 steps per control period: the reference engine's time step divides it."""
    assert scenario.pd is not None
    settings = scenario.engine_settings["reference"]
    step = float(settings.get("timestep", scenario.pd.control_period))
    return max(1, int(round(scenario.pd.control_period / step)))


def closed_loop(
    scenario: Scenario,
    frame: Array,
    platform: Array,
    mode: str,
    backend: str,
    cable_density: float | None = None,
) -> tuple[Array, Array, Array, Array]:
    """Run the batch closed loop for displaced anchor sets (S, n, 3).

    Returns:
        ``(t (N,) [s], states (S, N, 13), clips (S,), infeasible (S,))``.
    """
    assert scenario.pd is not None
    robot, pd = scenario.robot, scenario.pd
    nominal = BatchGeometry(
        np.broadcast_to(robot.frame_anchors, frame.shape).copy(),
        np.broadcast_to(robot.platform_anchors, platform.shape).copy(),
    )
    # Implements eq. (20): the lengths of the displaced anchors, eq. (2) on `displaced`.
    # Implements eq. (21): their Jacobian, eq. (6) on `displaced`. The mode says which of the
    # plant's force directions, its measured lengths and the controller's model see them.
    displaced = BatchGeometry(frame, platform)
    force, measure, control = {
        "assembly": (displaced, displaced, nominal),
        "model": (nominal, nominal, displaced),
        "directions": (displaced, nominal, nominal),
    }[mode]
    loop = BatchClosedLoop.for_robot(
        robot,
        scenario.gravity,
        pd,
        force,
        measure,
        control,
        substeps=_substeps(scenario),
        cable_model=scenario.cable_model,
        cable_density=cable_density,
    )
    states_d, accels_d = _desired_table(scenario)
    every = int(round(scenario.time.sample_dt / pd.control_period))
    start = scenario.initial_state()
    if scenario.tolerance is not None and scenario.tolerance.start == "equilibrium":
        start = equilibrium_states(loop, scenario, states_d[0], accels_d[0], backend)
    result = run_batch(loop, states_d, accels_d, start, scenario.disturbance, every, backend)
    t = scenario.time.times()
    _TENSIONS[0] = result.tensions
    return t, result.states, result.clips, result.infeasible


_TENSIONS: list[Array] = [np.zeros((0, 0, 0))]

#: How long [s] a closed loop is held at the desired state of t = 0 to reach its equilibrium
#: (``tolerance.start = "equilibrium"``). On the preset with 1 mm balls the states held for
#: 2 s and for 8 s differ by at most 2e-13 in any state component (roundoff; assembly, 4 draws).
SETTLE_TIME = 2.0


def equilibrium_states(
    loop: BatchClosedLoop,
    scenario: Scenario,
    desired_state: Array,
    desired_accel: Array,
    backend: str,
) -> Array:
    """(S, 13) states at which each loop of the batch rests while commanded to hold
    ``desired_state`` (13,) with ``desired_accel`` (6,) [m/s^2, rad/s^2] in A: the loops run
    from the scenario's initial state for :data:`SETTLE_TIME` on that constant command, and
    their last states are returned."""
    assert scenario.pd is not None
    steps = int(round(SETTLE_TIME / scenario.pd.control_period))
    held = np.broadcast_to(desired_state, (steps + 1, desired_state.size))
    accel = np.broadcast_to(desired_accel, (steps + 1, desired_accel.size))
    result = run_batch(
        loop, held, accel, scenario.initial_state(), scenario.disturbance, steps, backend
    )
    return np.asarray(result.states[:, -1])


def errors(
    t: Array, states: Array, reference: Array, start: float, metric: str = "max"
) -> tuple[Array, Array, Array]:
    """Errors over ``t >= start`` of states (S, N, 13) against reference (N, 13) or
    (S, N, 13): position norm [m], orientation angle [rad], and the six components, each
    reduced over time by ``metric``: ``"max"``, ``"rms"`` (root mean square over the window's
    samples) or ``"final"`` (the last sample)."""
    keep = t >= start - 1e-12
    s, ref = states[:, keep], np.broadcast_to(reference, states.shape)[:, keep]
    dp = s[..., :3] - ref[..., :3]
    # rotation q q_ref^-1, in A: its rotation vector's components are rotations about x, y, z
    rotvec = quat_to_rotvec_many(
        quat_multiply_many(s[..., 3:7], ref[..., 3:7] * [1.0, -1.0, -1.0, -1.0])
    )
    angle = np.linalg.norm(rotvec, axis=-1)
    comps = np.concatenate([np.abs(dp), np.abs(rotvec)], axis=-1)
    pos = np.linalg.norm(dp, axis=-1)
    if metric == "rms":
        rms = lambda a: np.sqrt(np.mean(a**2, axis=1))  # noqa: E731
        return rms(pos), rms(angle), rms(comps)
    if metric == "final":
        return pos[:, -1], angle[:, -1], comps[:, -1]
    return pos.max(axis=1), angle.max(axis=1), comps.max(axis=1)


_NOMINAL: dict[tuple[Any, ...], tuple[Array, Array]] = {}


def nominal_states(scenario: Scenario, backend: str, cable_density: float | None) -> Array:
    """(1, N, 13) states of the nominal closed loop (no anchor displaced; the same in every
    mode), kept for the last scenario asked (the units of one study share it)."""
    return _nominal(scenario, backend, cable_density)[0]


def nominal_tensions(scenario: Scenario, backend: str = "numba") -> Array:
    """(N, n) tensions [N] of the nominal closed loop at the output samples."""
    return _nominal(scenario, backend, None)[1][0]


def _nominal(scenario: Scenario, backend: str, cable_density: float | None) -> tuple[Array, Array]:
    robot = scenario.robot
    key = (
        scenario.path.read_bytes(),
        robot.frame_anchors.tobytes(),
        robot.platform_anchors.tobytes(),
        _trajectory_key(scenario),
        (scenario.pd, scenario.time),
        (backend, cable_density),
        scenario.tolerance.start if scenario.tolerance is not None else None,
    )
    if key not in _NOMINAL:
        fa, pa = robot.frame_anchors[None], robot.platform_anchors[None]
        _, states, _, _ = closed_loop(scenario, fa, pa, "assembly", backend, cable_density)
        _NOMINAL.clear()
        _NOMINAL[key] = (states, _TENSIONS[0])
    return _NOMINAL[key]


def run_unit(spec: UnitSpec) -> UnitResult:
    """Run one batch: the draws scaled by the unit's radii, the closed loop, the metrics."""
    import time

    start = time.perf_counter()
    sc = spec.scenario
    assert sc.tolerance is not None
    robot = sc.robot
    unit_fixed, unit_moving = draws(sc, spec.samples)
    # Implements eq. (19): a'_i = a_i + r_i, e'_i = e_i + s_i, each draw in the ball. With
    # displacement = "independent" each anchor has its own draw; with "common" every anchor of
    # a set shares its sample's one vector, r and s as printed (no index i)
    frame = robot.frame_anchors + spec.radius_fixed * unit_fixed
    platform = robot.platform_anchors + spec.radius_moving * unit_moving
    mode = sc.tolerance.mode
    t, states, clips, infeasible = closed_loop(
        sc, frame, platform, mode, spec.backend, spec.cable_density
    )
    nominal = nominal_states(sc, spec.backend, spec.cable_density)
    want, _ = _desired_table(sc)
    every = int(round(sc.time.sample_dt / sc.pd.control_period))  # type: ignore[union-attr]
    want = want[::every]
    window, metric = sc.tolerance.error_window_start, sc.tolerance.error_metric
    failures: dict[int, str] = {}
    bad = ~np.all(np.isfinite(states.reshape(states.shape[0], -1)), axis=1)
    for i in np.flatnonzero(bad):
        first = int(np.argmax(~np.all(np.isfinite(states[i]), axis=1)))
        failures[int(i)] = f"non-finite state at t = {t[first]:.4f} s"
    safe = np.where(bad[:, None, None], nominal, states)
    tp, to, tc = errors(t, safe, want, window, metric)
    ip, io, ic = errors(t, safe, nominal[0], window, metric)
    for arr in (tp, to, ip, io):
        arr[bad] = np.inf
    tc[bad], ic[bad] = np.inf, np.inf
    return UnitResult(
        key=spec.key,
        digest=spec.digest(),
        tracking_position=tp,
        tracking_orientation=to,
        induced_position=ip,
        induced_orientation=io,
        tracking_components=tc,
        induced_components=ic,
        clips=np.asarray(clips),
        infeasible=np.asarray(infeasible),
        failures=failures,
        wall_time_s=time.perf_counter() - start,
    )


# ---------------------------------------------------------------------- statistics, ATS
#: The summary's key of each statistic over draws (``tolerance.statistic``).
STAT_KEYS = {"percentile": "p", "mean": "mean", "max": "max"}


def _over_draws(name: str, values: Array, percentile: float) -> Array:
    """One statistic (a key of :data:`STAT_KEYS`' values) of per-draw errors along the last
    axis: ``values`` (..., draws) gives (...)."""
    if name == "mean":
        return np.asarray(np.mean(values, axis=-1))
    if name == "p":
        return np.asarray(np.percentile(values, percentile, axis=-1))
    return np.asarray(np.max(values, axis=-1))


def statistic_over_draws(values: Array, scenario: Scenario) -> Array:
    """The study's statistic over draws (``tolerance.statistic``) of per-draw errors along
    the last axis: ``values`` (..., draws) [m or rad] gives (...), e.g. one per resample."""
    tol = scenario.tolerance
    assert tol is not None
    return _over_draws(STAT_KEYS[tol.statistic], np.asarray(values), tol.percentile)


def statistic(values: Array, scenario: Scenario) -> float:
    """The study's statistic over draws (``tolerance.statistic``) of per-draw errors."""
    return float(statistic_over_draws(values, scenario))


def statistics(values: Array, percentile: float) -> dict[str, float]:
    """Mean, percentile and max of per-draw errors (inf for failed draws propagates)."""
    return {k: float(_over_draws(k, np.asarray(values), percentile)) for k in ("mean", "p", "max")}


def passes(result: UnitResult, scenario: Scenario) -> bool:
    """Whether the unit's statistic over draws (the percentile by default) of the error stays
    under both targets."""
    tol = scenario.tolerance
    assert tol is not None
    prefix = "induced" if tol.error_reference == "nominal" else "tracking"
    pos = statistic(getattr(result, f"{prefix}_position"), scenario)
    ang = statistic(getattr(result, f"{prefix}_orientation"), scenario)
    return bool(pos <= tol.target_position_error and ang <= tol.target_orientation_error)


def radii_of(scenario: Scenario, anchor_set: str) -> list[tuple[float, float]]:
    """The grid of (radius_fixed, radius_moving) pairs [m] of an anchor set."""
    tol = scenario.tolerance
    assert tol is not None
    if anchor_set == "fixed":
        return [(float(r), 0.0) for r in tol.radii_fixed]
    if anchor_set == "moving":
        return [(0.0, float(r)) for r in tol.radii_moving]
    return [(float(a), float(b)) for a, b in zip(tol.radii_fixed, tol.radii_moving, strict=True)]


def spec_for(
    scenario: Scenario, samples: int, anchor_set: str, scale: tuple[float, float], backend: str
) -> UnitSpec:
    """The unit of an anchor set at a pair of radii [m]."""
    return UnitSpec(scenario, samples, anchor_set, scale[0], scale[1], backend)


def bisect_pair(lo: tuple[float, float], hi: tuple[float, float]) -> tuple[float, float]:
    """The geometric midpoint of two radius pairs [m] (a zero radius stays zero)."""
    return (
        math.sqrt(lo[0] * hi[0]) if lo[0] > 0 else 0.0,
        math.sqrt(lo[1] * hi[1]) if lo[1] > 0 else 0.0,
    )


def with_samples(scenario: Scenario, samples: int | None) -> Scenario:
    """The scenario with its sample count overridden (``--samples``)."""
    if samples is None:
        return scenario
    assert scenario.tolerance is not None
    return replace(scenario, tolerance=replace(scenario.tolerance, samples=samples))


def summarise(scenario: Scenario, results: dict[str, UnitResult]) -> dict[str, Any]:
    """Curves per anchor set (statistics against radius) from unit results by key."""
    tol = scenario.tolerance
    assert tol is not None
    curves: dict[str, Any] = {}
    for anchor_set in tol.which:
        rows = sorted(
            (r for r in results.values() if r.key.startswith(anchor_set + "_")),
            key=lambda r: tuple(float(v) for v in r.key.split("_")[1:]),
        )
        pairs = [tuple(float(v) for v in r.key.split("_")[1:]) for r in rows]
        entry: dict[str, Any] = {
            "radius_fixed_m": [p[0] for p in pairs],
            "radius_moving_m": [p[1] for p in pairs],
            "radius_m": [max(p) for p in pairs],
            "failed": [len(r.failures) for r in rows],
            "clips": [int(np.sum(r.clips)) for r in rows],
        }
        for kind in ("induced", "tracking"):
            block: dict[str, Any] = {}
            for metric, unit in (("position", "m"), ("orientation", "rad")):
                stats = [statistics(getattr(r, f"{kind}_{metric}"), tol.percentile) for r in rows]
                block[f"{metric}_{unit}"] = {k: [s[k] for s in stats] for k in ("mean", "p", "max")}
            comps = np.array(
                [
                    np.percentile(getattr(r, f"{kind}_components"), tol.percentile, axis=0)
                    for r in rows
                ]
            ).reshape(len(rows), 6)
            block["components_p"] = {c: comps[:, i].tolist() for i, c in enumerate(COMPONENTS)}
            entry[kind] = block
        curves[anchor_set] = entry
    return curves
