"""Localisation scored against the simulator's ground truth.

`evaluate_localizers` replays a `sim.recording.Recording` through localisers -- the built-in
ones of `LOCALIZERS` by name, or any object that follows `processing.localization.Localizer`
-- and scores each estimate against the recorded truth. The map comes from the world
(`map_from_world`: walls, obstacle edges and circles as polygons, seeded with the robot's
start and route so that a uniform prior covers the space the robot drives in); nothing of the
truth reaches a localiser except, with ``initial="truth"``, its starting pose.

Example (what ``scanbench run --localizer NAME`` does)::

    recording = sim.scenario.run(Scenario(world="office", duration=60.0))
    report = evaluate_localizers(recording, None, ["ekf_cox", "mcl"])
    table = report.format_table()         # the side-by-side table the CLI prints
    report.write_tum("out/")                  # truth.txt, ekf_cox.txt, mcl.txt
    with sim.viz.rrd_stream("loc.rrd") as s:  # estimates, covariances, particles
        sim.viz.log_localization(s, report)

Replay
------
For scan ``i`` (every ``scan_step``-th scan of the recording) at reference time ``t_i`` (the
scan's stamp, the time of its first beam, as ROS pairs a scan with a pose; or the time of its
middle beam with ``scan_time="middle"``):

* the odometry pose at ``t_i`` is interpolated between odometry *updates*, as ``tf`` does
  between odometry messages: the recorded odometry holds between updates (the scenario's
  ``odometry_rate``, read from the recording's metadata), so the knots are the records at
  which it was updated, and ``Pose2D.interpolate`` is applied between the two around ``t_i``;
* the localiser gets ``update(scan_i, odom_{i-1}.inverse() @ odom_i)`` (the identity for the
  first scan), after ``reset(map, initial, None)`` with ``initial`` the true pose at ``t_0``
  (``initial="truth"``) or None (``"none"``: global localisation for Monte Carlo
  localisation; the odometry-only localisers then start at the map origin and their absolute
  errors mean nothing, their RPE still does; the EKF refuses and is reported as failed);
* the estimate is scored against the true pose at ``t_i`` (`Recording.pose_at`).

Base and sensor poses: the recording's truth is the robot's *base* pose, and every localiser's
`Estimate.pose` is read as the base pose too (the protocol's convention). The built-in
localisers are built with the world's ``sensor_mount`` as their ``sensor_offset``, so they
place each scan at ``pose @ mount``; a user localiser must do the same (its factory gets the
mount in `LocalizerContext.sensor_offset`). A localiser that estimates the sensor pose instead
shows a constant offset of the mount in its ATE.

Scores per localiser (`LocalizerScore`)
---------------------------------------
ATE (position and heading RMSE, mean and max; no alignment), RPE over 1 m travelled and over
1 s (the drift per metre and per second), the time to converge (`time_to_converge` with
``converge_position`` / ``converge_heading``; success when within ``converge_within``
seconds), after a kidnapping the time to recover (the same measured from the kidnapping), the
failure rate (fraction of updates with a position error above ``failure_position`` or a
heading error above ``failure_heading``), and the CPU time of each ``update`` call
(``time.process_time``, `processing.metrics.trajectory.UpdateTimer`; the median is robust to
the first call's numba compilation).

A localiser that raises, or returns anything but an `Estimate`, is reported by name with the
error (and where it happened); the other localisers' results are kept.

Kidnapping
----------
A recording is fixed, so a kidnapped robot is simulated: `kidnapped_scenario_recording` steps a
`sim.scenario.Simulation` and at a given time teleports the robot (``robot.reset``) while the
odometry carries on unaware: its reference pose is moved by the same rigid jump
(``odometry.reset(jump @ odometry.true_pose, start=odometry.pose)``), so no increment sees the
jump. The time of the kidnapping is stored in the recording's metadata (``"kidnap"``), where
`evaluate_localizers` finds it.
"""

from __future__ import annotations

import logging
import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

import worlds
from processing.io.tum import write_tum
from processing.localization import (
    DEFAULT_MOTION,
    BeamModelParams,
    DeadReckoning,
    EKFLocalizer,
    Estimate,
    LikelihoodFieldParams,
    Localizer,
    MapSpec,
    MCLParams,
    MonteCarloLocalizer,
    OdometryModel,
    ScanOdometry,
)
from processing.matching import PLICPParams
from processing.metrics.trajectory import (
    ATEResult,
    RPEResult,
    Trajectory,
    UpdateTimer,
    absolute_trajectory_error,
    failure_rate,
    relative_pose_error,
    time_to_converge,
)
from processing.types import Pose2D
from sim.errors import ScenarioError
from sim.recording import Recording
from sim.scenario import Scenario, Simulation, SweepResult, assemble_recording

__all__ = [
    "LOCALIZERS",
    "LocalizationReport",
    "LocalizerContext",
    "LocalizerScore",
    "evaluate_localizers",
    "kidnapped_scenario_recording",
    "localizer_context",
    "map_from_world",
    "odometry_at",
]

logger = logging.getLogger(__name__)


# -- the map ----------------------------------------------------------------------------------


def _circle_polygon(x: float, y: float, r: float, tolerance: float) -> np.ndarray:
    """Edges ``(n, 4)`` of a regular n-gon standing in for a circle within ``tolerance``.

    The vertices lie at ``R = 2 r / (1 + c)``, ``c = cos(pi / n)``, so the polygon crosses the
    circle: its vertices are ``R - r`` outside it and its edge middles ``r - R c`` inside, both
    ``r (1 - c) / (1 + c)``; ``n`` is the smallest count (>= 8) that keeps that within
    ``tolerance``, ``c >= (r - tolerance) / (r + tolerance)``.
    """
    c_min = (r - tolerance) / (r + tolerance)
    n = max(8, math.ceil(math.pi / math.acos(c_min))) if c_min > -1.0 else 8
    big = 2.0 * r / (1.0 + math.cos(math.pi / n))
    t = 2.0 * math.pi * np.arange(n) / n
    v = np.column_stack([x + big * np.cos(t), y + big * np.sin(t)])
    return np.hstack([v, np.roll(v, -1, axis=0)])


def map_from_world(spec: worlds.WorldSpec, *, circle_tolerance: float = 0.005) -> MapSpec:
    """The localisation map of a world: its walls, obstacle edges and circles as polygons.

    Parameters
    ----------
    spec : worlds.WorldSpec
        The world (``spec.geometry()`` gives the segments and circles).
    circle_tolerance : float
        Largest distance between a circular obstacle and the polygon that replaces it,
        metres (> 0).

    Returns
    -------
    processing.localization.MapSpec
        Segments ``(M, 4)`` in metres: the geometry's segments (walls and box/polygon edges)
        followed by the circles' polygons; seeds: the robot's start and route waypoints, so
        that global localisation draws its uniform prior from the space the robot drives in
        (`MapSpec.free_space`).

    Examples
    --------
    The office has 76 wall and box edges and 11 round obstacles (chairs, tables, a plant),
    each replaced by an 11- to 18-gon:

    >>> spec = worlds.load("office")
    >>> m = map_from_world(spec)
    >>> len(spec.geometry().segments), m.n_segments, m.bounds
    (76, 217, (0.0, 0.0, 20.0, 15.0))
    """
    if not isinstance(spec, worlds.WorldSpec):
        raise TypeError(f"spec must be a worlds.WorldSpec, got {type(spec).__name__}")
    tol = float(circle_tolerance)
    if not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"circle_tolerance must be finite and > 0 metres, got "
                         f"{circle_tolerance!r}")
    g = spec.geometry()
    parts = [np.asarray(g.segments, dtype=np.float64).reshape(-1, 4)]
    parts += [_circle_polygon(float(x), float(y), float(r), tol)
              for x, y, r in np.asarray(g.circles, dtype=np.float64).reshape(-1, 3)]
    robot = spec.robot
    seeds = np.array([(robot.start.x, robot.start.y), *robot.route], dtype=np.float64)
    return MapSpec(np.vstack(parts), seeds=seeds)


# -- the built-in localisers ------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class LocalizerContext:
    """What a localiser factory of `LOCALIZERS` gets to build a localiser for a recording.

    Parameters
    ----------
    sensor_offset : Pose2D
        The laser's pose in the robot base frame (the world's ``sensor_mount``).
    motion : OdometryModel
        Odometry noise per localiser update: the recorded scenario's alphas, rescaled from
        the odometry rate to the update interval and inflated (see `localizer_context`).
    range_max : float
        The scans' ``range_max``, metres.
    range_sigma : float
        Standard deviation of a range reading, metres, for the matchers' covariance.
    seed : int
        Seed for a localiser that draws random numbers.
    """

    sensor_offset: Pose2D
    motion: OdometryModel
    range_max: float
    range_sigma: float
    seed: int = 0


def _scenario_meta(recording: Recording) -> Mapping:
    meta = recording.metadata.get("scenario", {})
    return meta if isinstance(meta, Mapping) else {}


def localizer_context(recording: Recording, spec: worlds.WorldSpec, *, update_interval=None,
                      motion_inflation: float = 4.0, seed: int = 0) -> LocalizerContext:
    """The `LocalizerContext` for replaying ``recording`` in ``spec``.

    The motion model: the scenario's odometry alphas are variances per odometry update
    (`sim.odometry`), and the variance of a composed increment is about ``1 / m`` of one
    update's when an interval holds ``m`` updates of a smooth motion; so per localiser update
    the alphas are ``alpha / max(1, m)`` with ``m = odometry_rate * update_interval``, times
    ``motion_inflation`` (a filter needs some margin: the increments are interpolated and the
    robot accelerates). Without odometry noise in the metadata, `DEFAULT_MOTION`'s alphas are
    used.

    Parameters
    ----------
    recording : Recording
    spec : worlds.WorldSpec
    update_interval : float, optional
        Seconds between two localiser updates (default: the median interval of the scans).
    motion_inflation : float
        Factor on the rescaled alphas (> 0).
    seed : int
        `LocalizerContext.seed`.
    """
    if not isinstance(recording, Recording):
        raise TypeError(f"recording must be a sim.recording.Recording, got "
                        f"{type(recording).__name__}")
    if not isinstance(spec, worlds.WorldSpec):
        raise TypeError(f"spec must be a worlds.WorldSpec, got {type(spec).__name__}")
    infl = float(motion_inflation)
    if not (math.isfinite(infl) and infl > 0):
        raise ValueError(f"motion_inflation must be finite and > 0, got {motion_inflation!r}")
    meta = _scenario_meta(recording)
    if update_interval is None:
        stamps = recording.scan_stamps
        update_interval = float(np.median(np.diff(stamps))) if stamps.size > 1 else 0.0
    rate = float(meta.get("odometry_rate", 0.0) or 0.0)
    m = max(1.0, rate * float(update_interval))
    noise = meta.get("odometry_noise")
    if isinstance(noise, Mapping) and all(f"alpha{k}" in noise for k in range(1, 5)):
        alphas = [float(noise[f"alpha{k}"]) for k in range(1, 5)]
    else:
        alphas = list(DEFAULT_MOTION.alphas)
        m = 1.0
    motion = OdometryModel(*(infl * a / m for a in alphas))
    scan_meta = recording.metadata.get("scan", {})
    range_max = float(scan_meta.get("range_max", math.inf))
    return LocalizerContext(
        sensor_offset=Pose2D(*spec.sensor_mount), motion=motion, range_max=range_max,
        range_sigma=_range_sigma(meta), seed=int(seed),
    )


def _range_sigma(meta: Mapping) -> float:
    """The Gaussian range noise at 5 m of the recorded sensor (1 cm when unknown)."""
    noise = meta.get("sensor", {}).get("noise", {}) if isinstance(meta.get("sensor"), Mapping) \
        else {}
    for stage in noise.get("stages", []) if isinstance(noise, Mapping) else []:
        if isinstance(stage, Mapping) and stage.get("type") == "GaussianRange":
            sigma = float(stage.get("a", 0.0)) + 5.0 * float(stage.get("b", 0.0))
            if sigma > 0:
                return sigma
    return 0.01


class _UniformPrior:
    """A localiser that always starts from the uniform prior, whatever ``reset`` is told.

    Wraps a `MonteCarloLocalizer` for global localisation: ``reset(map, initial, cov)``
    becomes ``reset(map, None)``. Its ``particles`` are the wrapped filter's.
    """

    def __init__(self, inner: MonteCarloLocalizer) -> None:
        self.inner = inner

    @property
    def estimate(self) -> Estimate:
        return self.inner.estimate

    @property
    def particles(self) -> np.ndarray:
        return self.inner.particles

    def reset(self, map: MapSpec, initial: Pose2D | None = None, initial_cov=None) -> None:
        self.inner.reset(map, None)

    def update(self, scan, odometry_delta: Pose2D) -> Estimate:
        return self.inner.update(scan, odometry_delta)


def _field(ctx: LocalizerContext) -> LikelihoodFieldParams:
    return LikelihoodFieldParams(sigma_hit=0.1, range_max=_finite_or_none(ctx.range_max))


def _finite_or_none(v: float) -> float | None:
    return v if math.isfinite(v) else None


def _mcl(ctx: LocalizerContext) -> MonteCarloLocalizer:
    return MonteCarloLocalizer(_field(ctx), ctx.motion, MCLParams(n_particles=2000,
                                                                   max_beams=60),
                               rng=ctx.seed, sensor_offset=ctx.sensor_offset)


def _mcl_beam(ctx: LocalizerContext) -> MonteCarloLocalizer:
    beam = BeamModelParams(sigma_hit=0.1, range_max=_finite_or_none(ctx.range_max))
    return MonteCarloLocalizer(beam, ctx.motion, MCLParams(n_particles=2000, max_beams=60),
                               rng=ctx.seed, sensor_offset=ctx.sensor_offset)


def _mcl_global(ctx: LocalizerContext) -> _UniformPrior:
    # A wider likelihood than tracking's, fewer beams and many particles: from a uniform
    # prior the first updates must find the true pose's basin, and with a peaked likelihood
    # a particle has to land within centimetres and a fraction of a degree of it. In `loop`
    # (starting in view of its cabinet, 10 Hz) 20,000 particles with sigma 0.1 m and 60
    # beams found it in 1 of 5 runs, 50,000 with sigma 0.2 m in 16 of 20 with 60 beams and
    # in 11 of 12 with 30 (benchmarks/localization_worlds.py measures it). alpha_slow = 0.01
    # (a 10 s memory at 10 Hz): with 0.001 the long-term average needs minutes to build up,
    # and a filter that first settled on loop's look-alike twin never took the cabinet's
    # evidence to start over.
    sensor = LikelihoodFieldParams(sigma_hit=0.2, range_max=_finite_or_none(ctx.range_max))
    params = MCLParams(n_particles=50000, kld=True, min_particles=500, alpha_slow=0.01,
                       alpha_fast=0.1, max_beams=30)
    return _UniformPrior(MonteCarloLocalizer(sensor, ctx.motion, params, rng=ctx.seed,
                                             sensor_offset=ctx.sensor_offset))


def _scan_odometry(ctx: LocalizerContext) -> ScanOdometry:
    return ScanOdometry("plicp", PLICPParams(range_sigma=ctx.range_sigma), motion=ctx.motion,
                        sensor_offset=ctx.sensor_offset)


def _ekf(matcher: str) -> Callable[[LocalizerContext], EKFLocalizer]:
    def make(ctx: LocalizerContext) -> EKFLocalizer:
        return EKFLocalizer(matcher, motion=ctx.motion, sensor_offset=ctx.sensor_offset)

    make.__doc__ = f"EKF with {matcher} map matching."
    return make


#: Built-in localisers: name -> factory ``(LocalizerContext) -> Localizer``.
LOCALIZERS: Mapping[str, Callable[[LocalizerContext], object]] = MappingProxyType({
    "dead_reckoning": lambda ctx: DeadReckoning(ctx.motion),
    "scan_odometry": _scan_odometry,
    "ekf_cox": _ekf("cox"),
    "ekf_icl": _ekf("icl"),
    "mcl": _mcl,
    "mcl_beam": _mcl_beam,
    "mcl_global": _mcl_global,
})
"""Built-in localisers by name (the factories get a `LocalizerContext`):

* ``dead_reckoning``: `DeadReckoning`, the odometry alone;
* ``scan_odometry``: `ScanOdometry` with PL-ICP, scan to scan;
* ``ekf_cox`` / ``ekf_icl``: `EKFLocalizer` with Cox's point-to-line or ICL's line matching;
* ``mcl``: `MonteCarloLocalizer`, likelihood field (sigma 0.1 m), 2,000 particles, 60 beams;
* ``mcl_beam``: the same with the beam model;
* ``mcl_global``: global localisation, whatever the initial pose: uniform prior over free
  space, likelihood field with sigma 0.2 m on 30 beams, KLD-sampling (500 to 50,000
  particles) and augmented-MCL recovery (``alpha_slow`` 0.01, ``alpha_fast`` 0.1).
"""


# -- the replay -------------------------------------------------------------------------------


def _odometry_knots(recording: Recording) -> np.ndarray:
    """Indices of the records at which the odometry was updated (and record 0)."""
    n = recording.times.shape[0]
    meta = _scenario_meta(recording)
    try:
        every = max(1, round(float(meta["physics_rate"]) / float(meta["odometry_rate"])))
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        every = 1
    # Record k follows physics step k; the odometry is updated after every `every`-th step
    # (`sim.scenario.Simulation.step`), and the records after the last update hold it.
    return np.arange(0, n, every)


def odometry_at(recording: Recording, times) -> np.ndarray:
    """Odometry poses at ``times``, interpolated between odometry updates (as ``tf`` does).

    The recorded odometry holds between its updates (every ``physics_rate / odometry_rate``
    records, from the recording's scenario metadata; every record when unknown); between two
    updates the pose is interpolated with `Pose2D.interpolate`, and after the last one it is
    held.

    Parameters
    ----------
    recording : Recording
    times : array_like, shape (K,)
        Seconds, within the recording.

    Returns
    -------
    numpy.ndarray, shape (K, 3)
        Odometry-frame poses ``[x, y, theta]``.
    """
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    knots = _odometry_knots(recording)
    kt = recording.times[knots]
    kp = recording.odometry[knots]
    out = np.empty((t.size, 3))
    for i, ti in enumerate(t.tolist()):
        j = int(np.searchsorted(kt, ti, side="right"))
        if j >= kt.size:
            out[i] = kp[-1]
            continue
        a = max(j - 1, 0)
        span = kt[j] - kt[a]
        s = 0.0 if span <= 0 else min(max((ti - kt[a]) / span, 0.0), 1.0)
        out[i] = Pose2D.from_array(kp[a]).interpolate(Pose2D.from_array(kp[j]), s).as_array()
    return out


class _LocalizerFailure(Exception):
    """A localiser misbehaved; the message says how and where."""


def _coerce_localizers(localizers) -> list[tuple[str, object]]:
    """``[(name, localiser-or-factory-or-builtin-name)]`` from what `evaluate_localizers` takes."""
    if localizers is None:
        return [(n, n) for n in LOCALIZERS]
    if isinstance(localizers, str):
        localizers = [localizers]
    if isinstance(localizers, Mapping):
        items = list(localizers.items())
    elif isinstance(localizers, Sequence):
        items = []
        for item in localizers:
            if isinstance(item, str):
                items.append((item, item))
            elif isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str):
                items.append(item)
            else:
                raise TypeError("localizers must hold built-in names or (name, localiser) "
                                f"pairs, got {item!r}")
    else:
        raise TypeError("localizers must be a name, a sequence of names or (name, localiser) "
                        "pairs, or a mapping name -> localiser, got "
                        f"{type(localizers).__name__}")
    names = [n for n, _ in items]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"localizers must have distinct names, got {dup} twice")
    for n, v in items:
        if not isinstance(n, str) or not n:
            raise TypeError(f"localiser names must be non-empty strings, got {n!r}")
        if isinstance(v, str) and v not in LOCALIZERS:
            raise ValueError(f"unknown localiser {v!r}; built-in ones are "
                             f"{', '.join(LOCALIZERS)}")
    return items


def _build(value, ctx: LocalizerContext):
    """A localiser from a built-in name, a factory or a localiser."""
    if isinstance(value, str):
        return LOCALIZERS[value](ctx)
    if isinstance(value, Localizer):
        return value
    if callable(value):
        return value(ctx)
    return value


@dataclass(frozen=True, slots=True, eq=False)
class _Run:
    estimates: list
    covariances: list
    particles: list
    timer: UpdateTimer
    error: str | None


def _replay(loc, map_spec: MapSpec, scans, deltas, initial: Pose2D | None,
            keep_particles: int, stamps: np.ndarray, timed: bool) -> _Run:
    estimates, covs, particles = [], [], []
    timer = UpdateTimer()
    where = "reset"
    try:
        if not isinstance(loc, Localizer):
            raise _LocalizerFailure(f"{type(loc).__name__} does not follow the Localizer "
                                    "protocol (reset, update, estimate)")
        loc.reset(map_spec, initial, None)
        has_particles = hasattr(loc, "particles")
        for i, (scan, delta) in enumerate(zip(scans, deltas, strict=True)):
            where = f"update {i} (t = {stamps[i]:.3f} s)"
            if timed:
                est = timer(loc.update, scan, delta)
            else:
                est = loc.update(scan, delta)
            if not isinstance(est, Estimate):
                raise _LocalizerFailure(f"returned {type(est).__name__} {_short(est)}, "
                                        "expected an Estimate")
            estimates.append(est.pose.as_array())
            covs.append(np.array(est.covariance))
            if has_particles and keep_particles > 0:
                particles.append(_subsample(loc.particles, keep_particles))
    except Exception as exc:  # a user's localiser may raise anything
        msg = str(exc) if isinstance(exc, _LocalizerFailure) else f"{type(exc).__name__}: {exc}"
        return _Run(estimates, covs, particles, timer, f"{where}: {msg}")
    return _Run(estimates, covs, particles, timer, None)


def _short(obj) -> str:
    text = repr(obj)
    return text if len(text) <= 60 else text[:57] + "..."


def _subsample(particles, k: int) -> np.ndarray:
    p = np.asarray(particles, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] < 2:
        raise _LocalizerFailure(f"particles must have shape (P, 3), got {p.shape}")
    if p.shape[0] > k:
        p = p[np.linspace(0, p.shape[0] - 1, k).round().astype(np.int64)]
    out = np.array(p[:, :3], dtype=np.float64)
    out.flags.writeable = False
    return out


# -- the report -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class LocalizerScore:
    """One localiser's scores against the truth (see the module docstring).

    Attributes
    ----------
    name : str
    error : str or None
        Why the localiser failed (what it raised or returned, and at which update); None
        when it ran to the end. A failed localiser has no scores (``nan``, None).
    updates : int
        Updates done.
    ate : ATEResult or None
        Absolute trajectory error (metres, radians), not aligned.
    rpe_per_metre, rpe_per_second : RPEResult or None
        Relative pose error over 1 m travelled and over 1 s; their ``trans_drift`` and
        ``rot_drift`` are the drift per metre (m/m, rad/m) and per second (m/s, rad/s).
    time_to_converge : float
        Seconds from the first scan until the error stays within the convergence thresholds
        to the end (``inf``: never; 0: from the start).
    converged : bool
        ``time_to_converge <= converge_within``.
    recovery_time : float
        After a kidnapping, seconds from the kidnapping until the error stays within the
        thresholds (``inf``: never); ``nan`` without a kidnapping.
    recovered : bool
        ``recovery_time <= converge_within`` (False without a kidnapping).
    failure_rate : float
        Fraction of updates with the error above the failure thresholds.
    cpu_median, cpu_mean, cpu_max : float
        CPU seconds per update (``nan`` when not timed).
    """

    name: str
    error: str | None
    updates: int
    ate: ATEResult | None = None
    rpe_per_metre: RPEResult | None = None
    rpe_per_second: RPEResult | None = None
    time_to_converge: float = math.nan
    converged: bool = False
    recovery_time: float = math.nan
    recovered: bool = False
    failure_rate: float = math.nan
    cpu_median: float = math.nan
    cpu_mean: float = math.nan
    cpu_max: float = math.nan

    @property
    def ok(self) -> bool:
        """Whether the localiser ran to the end."""
        return self.error is None

    @property
    def updates_per_second(self) -> float:
        """``1 / cpu_median``: updates per CPU second."""
        return 1.0 / self.cpu_median if self.cpu_median > 0 else math.nan


@dataclass(frozen=True, slots=True, eq=False)
class LocalizationReport:
    """The result of `evaluate_localizers`: scores, estimates and the truth they are scored on.

    Attributes
    ----------
    world : str
        Name of the world.
    initial : str
        ``"truth"`` or ``"none"``.
    truth : Trajectory
        True base poses at the reference time of every update.
    rows : tuple of LocalizerScore
        One per localiser, in the order given.
    estimates : Mapping[str, Trajectory]
        Each localiser's estimated base poses (up to its failure, if it failed).
    covariances : Mapping[str, numpy.ndarray]
        Their covariances, shape (K, 3, 3) (m^2, m rad, rad^2).
    particles : Mapping[str, tuple of numpy.ndarray]
        For localisers with a ``particles`` attribute: a subsample ``(P, 3)`` per update.
    kidnap_at : float or None
        Time of the kidnapping, seconds.
    thresholds : Mapping[str, float]
        ``converge_position`` (m), ``converge_heading`` (rad), ``converge_within`` (s),
        ``failure_position`` (m), ``failure_heading`` (rad).
    sensor_offset : Pose2D
        The sensor mount the localisers were given.
    """

    world: str
    initial: str
    truth: Trajectory
    rows: tuple[LocalizerScore, ...]
    estimates: Mapping[str, Trajectory]
    covariances: Mapping[str, np.ndarray]
    particles: Mapping[str, tuple[np.ndarray, ...]]
    kidnap_at: float | None
    thresholds: Mapping[str, float]
    sensor_offset: Pose2D = field(default_factory=Pose2D)

    @property
    def names(self) -> tuple[str, ...]:
        """Localiser names, in order."""
        return tuple(r.name for r in self.rows)

    def row(self, name: str) -> LocalizerScore:
        """The score of localiser ``name``."""
        for r in self.rows:
            if r.name == name:
                return r
        raise KeyError(f"no localiser {name!r} in the report; it has {', '.join(self.names)}")

    def write_tum(self, directory: str | os.PathLike) -> dict[str, Path]:
        """Write the truth and every estimate as TUM files (`processing.io.tum.write_tum`).

        Files are ``truth.txt`` and ``<name>.txt`` (the name with characters other than
        letters, digits, ``-`` and ``_`` replaced by ``_``) in ``directory``, which is created.

        Returns
        -------
        dict
            ``"truth"`` and each localiser name -> the path written.
        """
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        out = {"truth": d / "truth.txt"}
        write_tum(out["truth"], self.truth, header=f"scanbench truth, world {self.world}")
        for name, traj in self.estimates.items():
            out[name] = d / f"{_slug(name)}.txt"
            write_tum(out[name], traj, header=f"scanbench localiser {name}, world {self.world}")
        return out

    def format_table(self) -> str:
        """The scores side by side, one localiser per line, in aligned columns.

        Columns: ATE position RMSE / mean / max (m), heading RMSE / mean / max (deg), RPE drift
        per metre (m/m and deg/m) and per second (m/s and deg/s), time to converge (s), time
        to recover after a kidnapping (s, when there was one), failure rate and the median
        CPU time per update (ms). A failed localiser gets its error instead.
        """
        kid = self.kidnap_at is not None
        cols = [("localiser", "<"), ("ATE m rmse", ">"), ("mean", ">"), ("max", ">"),
                ("head° rmse", ">"), ("mean", ">"), ("max", ">"), ("RPE m/m", ">"),
                ("°/m", ">"), ("m/s", ">"), ("°/s", ">"), ("conv s", ">")]
        if kid:
            cols.append(("recov s", ">"))
        cols += [("fail", ">"), ("CPU ms", ">")]
        lines = []
        for r in self.rows:
            if not r.ok:
                lines.append([r.name, f"FAILED after {r.updates} updates: {r.error}"])
                continue
            a, pm, ps = r.ate, r.rpe_per_metre, r.rpe_per_second
            cells = [r.name, _m(a.position_rmse), _m(a.position_mean), _m(a.position_max),
                     _deg(a.heading_rmse), _deg(a.heading_mean), _deg(a.heading_max),
                     _m(pm.trans_drift), _deg(pm.rot_drift), _m(ps.trans_drift),
                     _deg(ps.rot_drift), _time(r.time_to_converge)]
            if kid:
                cells.append(_time(r.recovery_time))
            cells += [f"{100 * r.failure_rate:.1f}%", _ms(r.cpu_median)]
            lines.append(cells)
        full = [c for c in lines if len(c) == len(cols)]
        widths = [max([len(h)] + [len(c[k]) for c in full]) for k, (h, _) in enumerate(cols)]
        widths[0] = max([widths[0]] + [len(c[0]) for c in lines])

        def fmt(cells):
            return "  ".join(f"{c:{a}{w}}" for c, (_, a), w in zip(cells, cols, widths,
                                                                     strict=True)).rstrip()

        th = self.thresholds
        title = (f"localisation in {self.world!r}: {len(self.truth)} updates over "
                 f"{_span(self.truth)} s, {self.truth.length:.1f} m, initial pose "
                 f"{'given' if self.initial == 'truth' else 'unknown'}"
                 + (f", kidnapped at {self.kidnap_at:.2f} s" if kid else ""))
        out = [title, fmt([h for h, _ in cols]), "  ".join("-" * w for w in widths)]
        for cells in lines:
            out.append(fmt(cells) if len(cells) == len(cols)
                       else f"{cells[0]:<{widths[0]}}  {cells[1]}")
        out.append(f"(converged: within {th['converge_position']:g} m and "
                   f"{math.degrees(th['converge_heading']):.3g}° to the end; fail: error above "
                   f"{th['failure_position']:g} m or {math.degrees(th['failure_heading']):.3g}°;"
                   " CPU: median per update)")
        return "\n".join(out)


def _span(t: Trajectory) -> str:
    return f"{t.stamps[-1] - t.stamps[0]:.1f}" if len(t) else "0"


def _m(v: float) -> str:
    return "nan" if not math.isfinite(v) else f"{v:.4f}"


def _deg(v: float) -> str:
    return "nan" if not math.isfinite(v) else f"{math.degrees(v):.3f}"


def _time(v: float) -> str:
    if math.isnan(v):
        return "-"
    return "never" if math.isinf(v) else f"{v:.2f}"


def _ms(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{1e3 * v:.2f}"


def _slug(name: str) -> str:
    """``name`` with every run of characters other than letters, digits, ``-``, ``_`` as ``_``.

    Examples
    --------
    >>> _slug("MCL (beam model)")
    'MCL_beam_model_'
    """
    return re.sub(r"[^A-Za-z0-9_-]+", "_", str(name)) or "_"


# -- evaluate ---------------------------------------------------------------------------------


def _check_threshold(value, name: str, *, allow_inf: bool = False) -> float:
    if isinstance(value, bool):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    if math.isnan(v) or v < 0 or (math.isinf(v) and not allow_inf):
        raise ValueError(f"{name} must be >= 0{' (inf allowed)' if allow_inf else ''}, got {v}")
    return v


def _world_of(recording: Recording, spec) -> worlds.WorldSpec:
    if spec is not None:
        if not isinstance(spec, worlds.WorldSpec):
            raise TypeError(f"spec must be a worlds.WorldSpec or None, got "
                            f"{type(spec).__name__}")
        return spec
    text = recording.metadata.get("world_yaml")
    if not isinstance(text, str):
        raise ValueError("spec is None and the recording's metadata has no world_yaml")
    return worlds.loads(text, source="<recording world_yaml>",
                        name=recording.metadata.get("world_name"))


def evaluate_localizers(recording: Recording, spec: worlds.WorldSpec | None = None,
                        localizers=None, *, initial: str = "truth",
                        kidnap_at: float | None = None, timer: bool = True,
                        scan_step: int = 1, scan_time: str = "stamp", seed: int = 0,
                        converge_position: float = 0.25, converge_heading: float = 0.25,
                        converge_within: float = 10.0, failure_position: float = 0.5,
                        failure_heading: float = 0.5, keep_particles: int = 200,
                        motion_inflation: float = 4.0) -> LocalizationReport:
    """Replay a recording through localisers and score them against its truth.

    Parameters
    ----------
    recording : Recording
        The episode (`sim.scenario.run`, `kidnapped_scenario_recording`, `Recording.load`).
    spec : worlds.WorldSpec, optional
        Its world; read from the recording's ``world_yaml`` when None.
    localizers : str, sequence or mapping, optional
        Built-in names (`LOCALIZERS`), ``(name, localiser)`` pairs, or a mapping name ->
        localiser; a localiser is an object following `processing.localization.Localizer`,
        a factory ``(LocalizerContext) -> Localizer`` or a built-in name. Default: every
        built-in one. A localiser object is reset and used as it is (and left in its final
        state).
    initial : {"truth", "none"}
        Start each localiser at the true pose of the first update, or give it no pose.
    kidnap_at : float, optional
        Time of a kidnapping in the recording, seconds (default: the recording's
        ``metadata["kidnap"]["time"]`` when there is one). Recovery is scored from it.
    timer : bool
        Measure the CPU time of each update.
    scan_step : int
        Use every ``scan_step``-th scan (>= 1).
    scan_time : {"stamp", "middle"}
        Reference time of a scan for its odometry and truth: its stamp (first beam) or its
        middle beam.
    seed : int
        Seed of the built-in Monte Carlo localisers (`LocalizerContext.seed`).
    converge_position, converge_heading : float
        Convergence thresholds, metres and radians (>= 0).
    converge_within : float
        Convergence (and recovery) counts as a success within this many seconds (>= 0, inf
        allowed).
    failure_position, failure_heading : float
        An update fails with an error above either, metres and radians (>= 0, inf allowed).
    keep_particles : int
        Particles kept per update for `sim.viz.log_localization` (>= 0; 0 keeps none).
    motion_inflation : float
        See `localizer_context`.

    Returns
    -------
    LocalizationReport

    Raises
    ------
    ValueError
        For a recording without scans, an unknown built-in name, or bad options.
    """
    if not isinstance(recording, Recording):
        raise TypeError(f"recording must be a sim.recording.Recording, got "
                        f"{type(recording).__name__}")
    spec = _world_of(recording, spec)
    if initial not in ("truth", "none"):
        raise ValueError(f"initial must be 'truth' or 'none', got {initial!r}")
    if scan_time not in ("stamp", "middle"):
        raise ValueError(f"scan_time must be 'stamp' or 'middle', got {scan_time!r}")
    if isinstance(scan_step, bool) or not isinstance(scan_step, int | np.integer) \
            or scan_step < 1:
        raise ValueError(f"scan_step must be an int >= 1, got {scan_step!r}")
    if isinstance(keep_particles, bool) or not isinstance(keep_particles, int | np.integer) \
            or keep_particles < 0:
        raise ValueError(f"keep_particles must be an int >= 0, got {keep_particles!r}")
    if not isinstance(timer, bool):
        raise TypeError(f"timer must be a bool, got {timer!r}")
    th = {
        "converge_position": _check_threshold(converge_position, "converge_position"),
        "converge_heading": _check_threshold(converge_heading, "converge_heading"),
        "converge_within": _check_threshold(converge_within, "converge_within",
                                            allow_inf=True),
        "failure_position": _check_threshold(failure_position, "failure_position",
                                             allow_inf=True),
        "failure_heading": _check_threshold(failure_heading, "failure_heading",
                                            allow_inf=True),
    }
    if kidnap_at is None:
        kid = recording.metadata.get("kidnap")
        kidnap_at = float(kid["time"]) if isinstance(kid, Mapping) and "time" in kid else None
    else:
        kidnap_at = _check_threshold(kidnap_at, "kidnap_at")
    items = _coerce_localizers(localizers)
    idx = np.arange(0, recording.num_scans, int(scan_step))
    if idx.size == 0:
        raise ValueError("the recording holds no scans")
    scans = [recording.scan(int(i)) for i in idx]
    stamps = recording.scan_stamps[idx].astype(np.float64)
    if scan_time == "middle":
        stamps = stamps + 0.5 * (len(scans[0]) - 1) * scans[0].time_increment
    t_end = float(recording.times[-1])
    stamps = np.minimum(stamps, t_end)
    truth = Trajectory(stamps, np.array([recording.pose_at(t).as_array() for t in stamps]))
    odo = odometry_at(recording, stamps)
    deltas = [Pose2D()] + [Pose2D.from_array(odo[k - 1]).inverse() @ Pose2D.from_array(odo[k])
                           for k in range(1, len(odo))]
    interval = float(np.median(np.diff(stamps))) if stamps.size > 1 else 0.0
    ctx = localizer_context(recording, spec, update_interval=interval,
                            motion_inflation=motion_inflation, seed=seed)
    map_spec = map_from_world(spec)
    start = truth.pose(0) if initial == "truth" else None
    rows, estimates, covariances, particles = [], {}, {}, {}
    for name, value in items:
        try:
            loc = _build(value, ctx)
        except Exception as exc:  # a user's factory may raise anything
            rows.append(LocalizerScore(name, f"construction: {type(exc).__name__}: {exc}", 0))
            logger.warning("localiser %s failed to build: %s", name, exc)
            continue
        run = _replay(loc, map_spec, scans, deltas, start, int(keep_particles), stamps, timer)
        k = len(run.estimates)
        est = Trajectory(stamps[:k], np.array(run.estimates).reshape(-1, 3))
        estimates[name] = est
        covariances[name] = _readonly(np.array(run.covariances).reshape(-1, 3, 3))
        if run.particles:
            particles[name] = tuple(run.particles)
        if run.error is not None:
            logger.warning("localiser %s failed: %s", name, run.error)
            rows.append(LocalizerScore(name, run.error, k))
            continue
        rows.append(_score(name, est, truth, run.timer, kidnap_at, th, timer))
    return LocalizationReport(
        world=spec.name, initial=initial, truth=truth, rows=tuple(rows),
        estimates=MappingProxyType(estimates), covariances=MappingProxyType(covariances),
        particles=MappingProxyType(particles), kidnap_at=kidnap_at,
        thresholds=MappingProxyType(th), sensor_offset=ctx.sensor_offset,
    )


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _score(name: str, est: Trajectory, truth: Trajectory, timer: UpdateTimer,
           kidnap_at: float | None, th: Mapping[str, float], timed: bool) -> LocalizerScore:
    conv = {"position_threshold": th["converge_position"],
            "heading_threshold": th["converge_heading"]}
    ttc = time_to_converge(est, truth, **conv)
    recovery, recovered = math.nan, False
    if kidnap_at is not None:
        after = truth.stamps >= kidnap_at
        if np.any(after):
            t = truth.stamps[after]
            recovery = time_to_converge(est.poses[after], truth.poses[after], t, **conv)
            recovery += float(t[0] - kidnap_at)
        else:
            recovery = math.inf
        recovered = recovery <= th["converge_within"]
    samples = timer.samples if timed else np.zeros(0)
    return LocalizerScore(
        name=name, error=None, updates=len(est),
        ate=absolute_trajectory_error(est, truth),
        rpe_per_metre=relative_pose_error(est, truth, delta=1.0, unit="m"),
        rpe_per_second=relative_pose_error(est, truth, delta=1.0, unit="s"),
        time_to_converge=ttc, converged=ttc <= th["converge_within"],
        recovery_time=recovery, recovered=recovered,
        failure_rate=failure_rate(est, truth, position_threshold=th["failure_position"],
                                  heading_threshold=th["failure_heading"]),
        cpu_median=float(np.median(samples)) if samples.size else math.nan,
        cpu_mean=float(np.mean(samples)) if samples.size else math.nan,
        cpu_max=float(np.max(samples)) if samples.size else math.nan,
    )


# -- kidnapping -------------------------------------------------------------------------------


def kidnapped_scenario_recording(scenario: Scenario, at: float, pose: Pose2D, *,
                                 progress: Callable[[float], None] | None = None) -> Recording:
    """Run ``scenario`` and teleport the robot to ``pose`` at time ``at``, odometry unaware.

    The engine is stepped as `sim.scenario.run` does. After the first physics step that ends
    at or after ``at`` (the kidnapping's time, stored), the robot is put at ``pose`` at
    standstill (`sim.robot.Robot.reset`), the autopilot forgets its progress along the route
    (`sim.autopilot.Autopilot.reset`, so it heads for the route point nearest the new pose),
    and the odometry's reference true pose is moved by the same rigid jump
    ``J = pose @ old_pose.inverse()``: ``odometry.reset(J @ odometry.true_pose,
    start=odometry.pose)``. The odometry increments are rigid-motion invariant, so the next
    update integrates only the motion since the last one, as if there had been no jump (the
    odometer's ``distance`` and ``updates`` counters restart).

    The record of the kidnapping's step keeps the pose before the jump; the next record is
    the first after it. Sweeps whose beams span the jump (their sensor poses would be
    interpolated across it) are left out of the recording.

    Parameters
    ----------
    scenario : Scenario
    at : float
        Time of the kidnapping, seconds, in (0, scenario.duration).
    pose : Pose2D
        Where the robot is put (base pose in the world frame).
    progress : callable, optional
        Called after every physics step with the fraction done.

    Returns
    -------
    Recording
        With ``metadata["kidnap"] = {"time", "from", "to", "dropped_scans"}``: the time of
        the jump (the end of the step after which it happened), the base poses before and
        after it ``[x, y, theta]``, and the number of sweeps left out.
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    if not isinstance(pose, Pose2D):
        raise TypeError(f"pose must be a Pose2D, got {type(pose).__name__}")
    if isinstance(at, bool) or not isinstance(at, int | float) or not math.isfinite(at):
        raise TypeError(f"at must be a finite number of seconds, got {at!r}")
    if not 0 < at < scenario.duration:
        raise ScenarioError(f"at must be in (0, {scenario.duration}) s, got {at}")
    sim = Simulation(scenario)
    steps = round(scenario.duration * scenario.physics_rate)
    dt = 1.0 / scenario.physics_rate
    times = np.empty(steps + 1)
    poses = np.empty((steps + 1, 3))
    odo = np.empty((steps + 1, 3))
    cmds = np.zeros((steps + 1, 2))
    coll = np.zeros(steps + 1, dtype=np.int64)
    times[0], poses[0], odo[0] = sim.time, sim.robot.pose.as_array(), sim.odometry.pose.as_array()
    people = [sim.crowd.truth()] if sim.crowd is not None else []
    sweeps: list[SweepResult] = []
    kidnap: dict | None = None
    dropped = 0
    for k in range(1, steps + 1):
        for sweep in sim.step():
            # A sweep that began before the first step after the jump mixes both places.
            if kidnap is not None and sweep.scan.stamp < kidnap["time"] + dt - 1e-9:
                dropped += 1
                continue
            sweeps.append(sweep)
        times[k] = sim.time
        poses[k] = sim.robot.pose.as_array()
        odo[k] = sim.odometry.pose.as_array()
        cmds[k] = sim.robot.commanded
        coll[k] = sim.robot.collision_count
        if sim.crowd is not None:
            people.append(sim.crowd.truth())
        if kidnap is None and sim.time >= at - 1e-9:
            old = sim.robot.pose
            jump = pose @ old.inverse()
            sim.robot.reset(pose)
            sim.odometry.reset(jump @ sim.odometry.true_pose, start=sim.odometry.pose)
            if sim.autopilot is not None:
                sim.autopilot.reset()
            kidnap = {"time": float(sim.time), "from": old.as_array().tolist(),
                      "to": pose.as_array().tolist()}
        if progress is not None:
            progress(k / steps)
    kidnap["dropped_scans"] = dropped
    return assemble_recording(sim, times, poses, odo, cmds, coll, sweeps, people,
                              metadata={"kidnap": kidnap})
