"""Scenarios and the engine that runs them into recordings.

A `Scenario` says what to simulate (world, sensor preset and noise, robot, duration, rates,
seed, people). `Simulation` is the engine: one physics step at a time it drives the robot
(the autopilot follows the world's route unless a command is given), walks the people
(`sim.people.Crowd`, when the scenario has a crowd), integrates noisy odometry, and emits
each lidar sweep when its last beam has been taken, with the sensor and every moving
body interpolated along the sweep. `run` turns a scenario into a `sim.recording.Recording`.
The gymnasium environments use the same engine.

Randomness: one `numpy.random.SeedSequence(seed)` is split into independent streams (odometry,
sensor, and spares for later parts such as people), so adding a part never changes the draws
of another, and one seed gives a bit-identical episode in any process.
"""

from __future__ import annotations

import dataclasses
import enum
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import worlds
from processing.types import Pose2D, Scan
from sim.autopilot import Autopilot
from sim.errors import ScenarioError
from sim.lidar import BeamTruth, simulate_scan
from sim.lidar_presets import lidar_preset
from sim.lidar_scene import StaticScene, SweepScene
from sim.lidar_spec import LidarSpec
from sim.noise import NoiseSpec
from sim.odometry import Odometry, OdometryNoise
from sim.people import Crowd, CrowdSpec
from sim.people_truth import people_table
from sim.recording import Recording, versions
from sim.robot import Robot, RobotSpec
from sim.world import DEFAULT_DT, MovingCircles, World

__all__ = ["DEFAULT_SCENARIO", "Scenario", "Simulation", "SweepResult", "assemble_recording",
           "run"]

#: Odometry noise of a typical indoor differential-drive base at 20 Hz: about 1.6 % of
#: distance travelled (one sigma) in translation and 0.3 deg per metre in heading.
DEFAULT_ODOMETRY_NOISE = OdometryNoise(alpha1=0.01, alpha2=0.001, alpha3=0.01, alpha4=0.001)

#: Streams split off the scenario seed, in this order (new ones go at the end).
_STREAMS = ("odometry", "sensor", "people", "extra")


@dataclass(frozen=True, slots=True)
class Scenario:
    """What to simulate.

    Parameters
    ----------
    world : str or worlds.WorldSpec
        A built-in world name (`worlds.available`), a world file path, or a spec.
    sensor : str or LidarSpec
        A preset name (`sim.lidar_presets.PRESETS`) or a spec.
    noise : NoiseSpec, "default" or "none"
        The sensor's own default noise, no noise, or a given noise model.
    duration : float
        Simulated time, seconds (> 0).
    seed : int
        Seed of every random draw (>= 0).
    physics_rate : float
        Physics steps per second, Hz (>= the sensor's scan rate).
    robot : RobotSpec
        The robot's footprint, speed and acceleration limits.
    odometry_noise : OdometryNoise
        The alpha1..alpha4 odometry noise (Probabilistic Robotics, table 5.6), as variances
        per update: the noise of a path depends on how often odometry is updated.
    odometry_rate : float
        Odometry updates per second, Hz (<= physics_rate); between updates it holds.
    cruise_speed : float
        The autopilot's cruise speed, m/s (> 0).
    crowd : CrowdSpec or None
        The people walking the world's route graph (None: nobody). Their draws come from
        the seed's own ``people`` stream.
    stationary : bool
        A stationary sensor: the robot stays at the world's start pose (the autopilot is
        off and the robot is ``fixed``: people bumping into it cannot push it away).
    """

    world: Any = "office"
    sensor: Any = "hokuyo_utm_30lx"
    noise: Any = "default"
    duration: float = 30.0
    seed: int = 0
    physics_rate: float = 1.0 / DEFAULT_DT
    robot: RobotSpec = field(default_factory=RobotSpec)
    odometry_noise: OdometryNoise = DEFAULT_ODOMETRY_NOISE
    odometry_rate: float = 20.0
    cruise_speed: float = 0.5
    crowd: CrowdSpec | None = None
    stationary: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.world, str | Path | worlds.WorldSpec):
            raise TypeError(
                f"world must be a name, a path or a WorldSpec, got {type(self.world).__name__}"
            )
        if not isinstance(self.sensor, str | LidarSpec):
            raise TypeError(
                f"sensor must be a preset name or a LidarSpec, got {type(self.sensor).__name__}"
            )
        if not (isinstance(self.noise, NoiseSpec) or self.noise in ("default", "none")):
            raise ScenarioError(
                f"noise must be a NoiseSpec, 'default' or 'none', got {self.noise!r}"
            )
        for name in ("duration", "physics_rate", "odometry_rate", "cruise_speed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise TypeError(f"{name} must be a finite number, got {v!r}")
            if v <= 0:
                raise ScenarioError(f"{name} must be > 0, got {v}")
            object.__setattr__(self, name, float(v))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer):
            raise TypeError(f"seed must be an int, got {self.seed!r}")
        if self.seed < 0:
            raise ScenarioError(f"seed must be >= 0, got {self.seed}")
        object.__setattr__(self, "seed", int(self.seed))
        if self.odometry_rate > self.physics_rate:
            raise ScenarioError(
                f"odometry_rate ({self.odometry_rate} Hz) must be <= physics_rate "
                f"({self.physics_rate} Hz)"
            )
        if not isinstance(self.robot, RobotSpec):
            raise TypeError(f"robot must be a RobotSpec, got {type(self.robot).__name__}")
        if not isinstance(self.odometry_noise, OdometryNoise):
            raise TypeError(
                "odometry_noise must be an OdometryNoise, got "
                f"{type(self.odometry_noise).__name__}"
            )
        if self.crowd is not None and not isinstance(self.crowd, CrowdSpec):
            raise TypeError(f"crowd must be a CrowdSpec or None, got {type(self.crowd).__name__}")
        if not isinstance(self.stationary, bool | np.bool_):
            raise TypeError(f"stationary must be a bool, got {self.stationary!r}")
        object.__setattr__(self, "stationary", bool(self.stationary))

    def world_spec(self) -> worlds.WorldSpec:
        """The world, loaded."""
        w = self.world
        return w if isinstance(w, worlds.WorldSpec) else worlds.load(w)

    def lidar_spec(self) -> LidarSpec:
        """The sensor, with the scenario's noise as its noise."""
        spec = self.sensor if isinstance(self.sensor, LidarSpec) else lidar_preset(self.sensor)
        if self.noise == "none":
            return spec.with_noise(NoiseSpec())
        if isinstance(self.noise, NoiseSpec):
            return spec.with_noise(self.noise)
        return spec

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def describe(self) -> dict[str, Any]:
        """A JSON-serialisable description (world by name or source, sensor in full)."""
        w = self.world
        if isinstance(w, worlds.WorldSpec):
            w = w.name
        return {
            "world": str(w),
            "sensor": _jsonable(self.lidar_spec()),
            "duration": self.duration,
            "seed": self.seed,
            "physics_rate": self.physics_rate,
            "robot": _jsonable(self.robot),
            "odometry_noise": _jsonable(self.odometry_noise),
            "odometry_rate": self.odometry_rate,
            "cruise_speed": self.cruise_speed,
            "crowd": _jsonable(self.crowd),
            "stationary": self.stationary,
        }


#: The scenario `scanbench run` runs when nothing is said: the office tour among a few people.
DEFAULT_SCENARIO = Scenario(crowd=CrowdSpec(initial=4, arrival_rate=0.05))


def _jsonable(value):
    """Turn dataclasses, enums and arrays into JSON values (dataclasses tagged by type)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {"type": type(value).__name__}
        for f in dataclasses.fields(value):
            if f.init and not f.name.startswith("_"):
                out[f.name] = _jsonable(getattr(value, f.name))
        return out
    if isinstance(value, enum.Enum):
        return value.name
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple | list):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, np.generic):
        return value.item()
    return value


@dataclass(frozen=True, slots=True)
class SweepResult:
    """One finished lidar sweep: the scan and its per-beam truth."""

    scan: Scan
    truth: BeamTruth


@dataclass(frozen=True, slots=True)
class _State:
    """The world at the end of a physics step, as the sensor needs it."""

    time: float
    sensor: Pose2D
    circles: MovingCircles


class Simulation:
    """The engine: a world, a robot with odometry and a lidar, stepped one physics step at a time.

    Parameters
    ----------
    scenario : Scenario
        What to simulate.

    Attributes
    ----------
    scenario : Scenario
    spec : worlds.WorldSpec
    lidar : LidarSpec
    world : sim.world.World
    robot : sim.robot.Robot
    odometry : sim.odometry.Odometry
    autopilot : sim.autopilot.Autopilot or None
        Follows the world's robot route; ``None`` when the world has no route or the
        scenario is ``stationary``.
    crowd : sim.people.Crowd or None
        The people (``None`` when the scenario has no crowd).
    """

    def __init__(self, scenario: Scenario) -> None:
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
        self.scenario = scenario
        self.spec = scenario.world_spec()
        self.lidar = scenario.lidar_spec()
        if scenario.physics_rate < self.lidar.scan_rate:
            raise ScenarioError(
                f"physics_rate ({scenario.physics_rate} Hz) must be >= the sensor's scan rate "
                f"({self.lidar.scan_rate} Hz)"
            )
        seeds = np.random.SeedSequence(scenario.seed).spawn(len(_STREAMS))
        self.rngs = {
            name: np.random.default_rng(s) for name, s in zip(_STREAMS, seeds, strict=True)
        }
        self.world = World(self.spec, dt=1.0 / scenario.physics_rate)
        self.static_scene = StaticScene.from_geometry(self.world.geometry, self.world.index)
        start = Pose2D(*self.spec.robot.start)
        self.robot = Robot(
            self.world.space, start,
            self.world.robot_filter(0), scenario.robot, ident=0, fixed=scenario.stationary,
        )  # fmt: skip
        self.world.add(self.robot)
        self.crowd = (
            Crowd(self.world, scenario.crowd, self.rngs["people"])
            if scenario.crowd is not None else None
        )  # fmt: skip
        if self.crowd is not None:
            self.world.add(self.crowd)
        self.mount = Pose2D(*self.spec.sensor_mount)
        self.odometry = Odometry(scenario.odometry_noise, self.rngs["odometry"])
        self.odometry.reset(start)
        route = self.spec.robot.route
        self.autopilot = (
            Autopilot.for_robot(
                [start.position.tolist(), *route] if not self.spec.robot.loop else route,
                scenario.robot, loop=self.spec.robot.loop, cruise_speed=scenario.cruise_speed,
            )
            if len(route) >= 1 and not scenario.stationary
            else None
        )
        self._next_scan = 0.0
        self._sweep_duration = self.lidar.sweep_duration
        self._scan_time = self.lidar.scan_time
        # A state brackets an instant when it lies within a physics step of it (and a hair).
        self._reach = self.world.dt * (1.0 + 1e-6)
        self._odometry_every = max(1, round(scenario.physics_rate / scenario.odometry_rate))
        self._steps = 0
        # States at the ends of physics steps near the first and last beams of the sweeps to
        # come (`_brackets_beam_edge`): all that `_interpolate` needs.
        self._history: list[_State] = [self._state()]

    # -- state -----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time, seconds."""
        return self.world.time

    def sensor_pose(self) -> Pose2D:
        """The sensor's pose in the world now."""
        return self.robot.pose @ self.mount

    def _state(self) -> _State:
        return _State(self.world.time, self.sensor_pose(),
                      self.world.moving_circles(exclude=self.robot))

    def _brackets_beam_edge(self, t: float) -> bool:
        """Whether the state at time ``t`` (s) may be needed to interpolate a sweep to come.

        A sweep needs the states of the physics steps around its first and last beam; those
        lie within a physics step of the beam. Sweeps from the next unfinished one on are
        checked (the one finishing in this step has not been emitted yet).
        """
        reach, start = self._reach, self._next_scan
        while start - reach < t:
            if abs(start - t) < reach or abs(start + self._sweep_duration - t) < reach:
                return True
            start += self._scan_time
        return False

    # -- stepping --------------------------------------------------------------------------
    def step(self, command: tuple[float, float] | None = None) -> list[SweepResult]:
        """Advance one physics step and return the sweeps that finished during it.

        Parameters
        ----------
        command : (float, float), optional
            Velocity command (v m/s, w rad/s); the autopilot's when omitted (standstill when
            there is no route or the route is done).
        """
        robot = self.robot
        if command is None:
            command = (
                self.autopilot.command(robot.pose) if self.autopilot is not None
                else (0.0, 0.0)
            )
        robot.command(*command)
        world = self.world
        world.step()
        self._steps += 1
        if self._steps % self._odometry_every == 0:
            self.odometry.update(robot.pose)
        if self._brackets_beam_edge(world.time):
            self._history.append(self._state())
        if self._next_scan + self._sweep_duration > world.time + 1e-12:
            return []
        return self._finished_sweeps()

    def _finished_sweeps(self) -> list[SweepResult]:
        out = []
        dur = self._sweep_duration
        self._prune_history()
        while self._next_scan + dur <= self.world.time + 1e-12:
            t0 = self._next_scan
            start, end = self._interpolate(t0), self._interpolate(t0 + dur)
            circles, motion = _match_circles(start.circles, end.circles)
            scene = SweepScene.with_bodies(
                self.static_scene, start.sensor, end.sensor, bodies=circles, motion=motion,
                stamp=t0,
            )
            scan, truth = simulate_scan(self.lidar, self.lidar.noise, scene, self.rngs["sensor"])
            out.append(SweepResult(scan, truth))
            self._next_scan = t0 + self._scan_time
        self._prune_history()
        return out

    def _prune_history(self) -> None:
        """Keep only the states the next sweep can need (from the last one before it)."""
        history = self._history
        while len(history) > 2 and history[1].time <= self._next_scan:
            history.pop(0)

    def _interpolate(self, t: float) -> _State:
        """The state at time ``t`` (linear between the physics steps around it)."""
        for a, b in itertools.pairwise(self._history):
            if a.time <= t <= b.time + 1e-12:
                span = b.time - a.time
                s = 0.0 if span <= 0 else min(max((t - a.time) / span, 0.0), 1.0)
                if s <= 1e-12 or s >= 1.0 - 1e-12:
                    return a if s <= 1e-12 else b
                circles, motion = _match_circles(a.circles, b.circles)
                moved = circles.circles.copy()
                moved[:, :2] += s * motion
                return _State(t, a.sensor.interpolate(b.sensor, s), MovingCircles(
                    moved, circles.kind, circles.ident, circles.part, circles.reflectivity))
        return self._history[-1]


def _match_circles(a: MovingCircles, b: MovingCircles) -> tuple[MovingCircles, np.ndarray]:
    """The circles of ``a`` that ``b`` still has (same kind, id and part), and their motion.

    Returns the kept circles of ``a`` and their displacement to ``b``, shape (J, 2), metres.
    Bodies that appear or vanish between the two instants are left out.
    """
    if len(a) == 0 or len(b) == 0:
        return a.select(np.zeros(len(a), dtype=bool)), np.zeros((0, 2))
    same = (a.kind is b.kind and a.ident is b.ident and a.part is b.part) or (
        len(a) == len(b)
        and np.array_equal(a.kind, b.kind)
        and np.array_equal(a.ident, b.ident)
        and np.array_equal(a.part, b.part)
    )
    if same:
        return a, b.circles[:, :2] - a.circles[:, :2]
    keys_b = {key: j for j, key in enumerate(_keys(b))}
    pairs = [(i, keys_b[key]) for i, key in enumerate(_keys(a)) if key in keys_b]
    ia = np.array([i for i, _ in pairs], dtype=np.intp)
    ib = np.array([j for _, j in pairs], dtype=np.intp)
    keep = np.zeros(len(a), dtype=bool)
    keep[ia] = True
    return a.select(keep), b.circles[ib, :2] - a.circles[ia, :2]


def _keys(c: MovingCircles) -> list[tuple[int, int, int]]:
    return list(zip(c.kind.tolist(), c.ident.tolist(), c.part.tolist(), strict=True))


def run(scenario: Scenario = DEFAULT_SCENARIO, *,
        progress: Callable[[float], None] | None = None) -> Recording:
    """Run a scenario from start to end and return its recording.

    Parameters
    ----------
    scenario : Scenario
        What to simulate.
    progress : callable, optional
        Called after every physics step with the fraction done, in [0, 1].
    """
    sim = Simulation(scenario)
    steps = round(scenario.duration * scenario.physics_rate)
    times = np.empty(steps + 1)
    poses = np.empty((steps + 1, 3))
    odo = np.empty((steps + 1, 3))
    cmds = np.zeros((steps + 1, 2))
    coll = np.zeros(steps + 1, dtype=np.int64)
    times[0], poses[0], odo[0] = sim.time, sim.robot.pose.as_array(), sim.odometry.pose.as_array()
    people = [sim.crowd.truth()] if sim.crowd is not None else []
    sweeps: list[SweepResult] = []
    for k in range(1, steps + 1):
        sweeps.extend(sim.step())
        times[k] = sim.time
        poses[k] = sim.robot.pose.as_array()
        odo[k] = sim.odometry.pose.as_array()
        cmds[k] = sim.robot.commanded
        coll[k] = sim.robot.collision_count
        if sim.crowd is not None:
            people.append(sim.crowd.truth())
        if progress is not None:
            progress(k / steps)
    return assemble_recording(sim, times, poses, odo, cmds, coll, sweeps, people)


def assemble_recording(sim: Simulation, times, poses, odo, cmds, coll, sweeps, people, *,
                       metadata: dict | None = None) -> Recording:
    """The `Recording` of a finished run of ``sim``, laid out as `run` lays it out.

    Parameters
    ----------
    sim : Simulation
        The simulation that ran.
    times, poses, odo, cmds, coll : numpy.ndarray
        Per physics record: time (s), true pose and odometry pose ``(x, y, theta)``, commanded
        ``(v, omega)`` and the collision count.
    sweeps : list of SweepResult
        The completed sweeps, in order.
    people : list of PeopleState
        The people at every physics record (empty without a crowd).
    metadata : dict, optional
        Extra metadata entries (e.g. ``{"kidnap": ...}``) added to the recording's own.
    """
    lidar = sim.lidar
    n = lidar.beams
    truth_fields = [f.name for f in dataclasses.fields(BeamTruth)]
    if sweeps:
        truth = {k: np.stack([getattr(s.truth, k) for s in sweeps]) for k in truth_fields}
        ranges = np.stack([s.scan.ranges for s in sweeps])
        stamps = np.array([s.scan.stamp for s in sweeps])
        first = sweeps[0].scan
    else:
        zeros = BeamTruth(**{k: np.zeros((n, 3) if k == "sensor_pose" else n)
                             for k in truth_fields})
        truth = {k: getattr(zeros, k)[None][:0] for k in truth_fields}
        ranges, stamps, first = np.zeros((0, n)), np.zeros(0), None
    scan_meta = {
        "time_increment": lidar.time_increment if first is None else first.time_increment,
        "scan_time": lidar.scan_time if first is None else first.scan_time,
        "range_min": lidar.range_min if first is None else first.range_min,
        "range_max": lidar.range_max if first is None else first.range_max,
        "frame_id": lidar.frame_id,
    }
    meta = {
        "scenario": sim.scenario.describe(),
        "world_name": sim.spec.name,
        "world_yaml": sim.spec.to_yaml(),
        "scan": scan_meta,
        "versions": versions(),
    } | (metadata or {})
    return Recording(
        metadata=meta, times=times, true_poses=poses, odometry=odo, commands=cmds,
        collisions=coll, beam_angles=lidar.angles, scan_stamps=stamps, scan_ranges=ranges,
        truth=truth, people=people_table(people, range(len(people))),
    )  # fmt: skip
