"""A differential-drive robot whose circular footprint is a dynamic pymunk body.

The robot is commanded with a body velocity ``(v, w)`` (metres per second forward, radians per
second counter-clockwise). Every physics step the command is saturated at the robot's maximum
speeds and approached at its maximum accelerations, and the body is driven *non-holonomically*:
its linear velocity is set along its heading (no lateral slip) and its angular velocity is set
directly. Walls stop it through pymunk's contact solver.

Stepping
--------
The world calls, for every fixed physics step of ``dt`` seconds (`PHYSICS_DT` = 0.01 s is the
intended rate)::

    robot.pre_step(dt)     # acceleration-limited velocity for this step
    space.step(dt)         # pymunk integrates, collides and solves
    robot.post_step(dt)    # read back velocity and contacts

which is `sim.world.World.step` for every registered mover.

Why the velocity is written inside ``space.step``: pymunk (Chipmunk) integrates positions at the
*start* of a step with the velocities the bodies already have, then finds contacts, integrates
velocities and solves. A velocity written before ``space.step`` therefore moves the body into a
wall before any contact can stop it, and a robot pushing at a wall would sink in until the
position bias pushed it back as fast (centimetres at 1 m/s). The robot instead installs a
``Body.velocity_func``: it writes the acceleration-limited velocity after contacts are found
and before they are solved, so the solver removes the into-wall part and the velocity that
moves the body in the next step is the solved one. The price is one step of actuation delay.

The velocity the robot accelerates *from* is what it really has: after a step with contacts it
is the solved body velocity (projected on the heading), so a robot pushed against a wall has
``v ~ 0`` and starts again from standstill when it turns away; without contacts it is exactly
the velocity written, so free motion has no round-off drift.

Contacts: a robot driving into a wall travels at most one step (``v * dt``) into it on impact,
is pushed back to within ``space.collision_slop`` and stays there, stalled, while the command
pushes on. Pressing at a wall obliquely it creeps slowly along it (the part of the written
velocity tangent to the wall survives the frictionless contact). Sensor shapes are not
contacts. `collision_count` counts contacts that began; `contact_steps` the steps in contact.

Set ``space.collision_slop`` to about a millimetre: pymunk's default of 0.1 (meant for pixels)
lets shapes overlap by 10 cm before it separates them. The robot logs a warning otherwise.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pymunk

from processing.types import Pose2D, wrap_angle
from sim.errors import ScenarioError

if TYPE_CHECKING:  # pragma: no cover - typing only
    from sim.world import MovingCircles

__all__ = ["PHYSICS_DT", "Robot", "RobotSpec"]

_log = logging.getLogger(__name__)

#: Physics step the robot is designed and tested for, seconds (100 Hz).
PHYSICS_DT = 0.01

#: Largest ``space.collision_slop`` (as a fraction of the footprint radius) before a warning.
_MAX_SLOP_FRACTION = 0.02


def _positive(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ScenarioError(f"{name} must be finite and > 0, got {v}")
    return v


def _finite(value, name: str) -> float:
    if type(value) is float and math.isfinite(value):
        return value
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ScenarioError(f"{name} must be finite, got {v}")
    return v


@dataclass(frozen=True, slots=True)
class RobotSpec:
    """Physical limits of a differential-drive robot with a circular footprint.

    The defaults describe a generic indoor research robot, not a particular model.

    Parameters
    ----------
    radius : float
        Footprint radius, metres (> 0).
    wheel_base : float
        Distance between the two drive wheels, metres (> 0, at most ``2 * radius``).
    max_linear_speed : float
        Largest forward or backward speed ``|v|``, m/s (> 0).
    max_angular_speed : float
        Largest turn rate ``|w|``, rad/s (> 0).
    max_linear_accel : float
        Largest ``|dv/dt|``, m/s^2 (> 0).
    max_angular_accel : float
        Largest ``|dw/dt|``, rad/s^2 (> 0).
    mass : float
        Mass, kg (> 0); the moment of inertia is that of a uniform disc.

    Examples
    --------
    >>> spec = RobotSpec(radius=0.2, wheel_base=0.3)
    >>> spec.wheel_speeds(0.5, 1.0)
    (0.35, 0.65)
    >>> spec.saturate(2.0, -9.0)
    (1.0, -2.0)
    """

    radius: float = 0.2
    wheel_base: float = 0.3
    max_linear_speed: float = 1.0
    max_angular_speed: float = 2.0
    max_linear_accel: float = 1.0
    max_angular_accel: float = 3.0
    mass: float = 10.0

    def __post_init__(self) -> None:
        for name in (
            "radius",
            "wheel_base",
            "max_linear_speed",
            "max_angular_speed",
            "max_linear_accel",
            "max_angular_accel",
            "mass",
        ):
            object.__setattr__(self, name, _positive(getattr(self, name), f"RobotSpec.{name}"))
        if self.wheel_base > 2.0 * self.radius:
            raise ScenarioError(
                f"RobotSpec.wheel_base must be <= 2 * radius = {2.0 * self.radius} m "
                f"(the wheels sit inside the footprint), got {self.wheel_base}"
            )

    @property
    def moment(self) -> float:
        """Moment of inertia of a uniform disc of this mass and radius, kg m^2."""
        return 0.5 * self.mass * self.radius * self.radius

    def saturate(self, v: float, w: float) -> tuple[float, float]:
        """Clip a velocity command to the maximum speeds.

        Parameters
        ----------
        v : float
            Forward speed, m/s.
        w : float
            Turn rate, rad/s.

        Returns
        -------
        tuple of float
            ``(v, w)`` with ``|v| <= max_linear_speed`` and ``|w| <= max_angular_speed``.
        """
        vm, wm = self.max_linear_speed, self.max_angular_speed
        return min(max(v, -vm), vm), min(max(w, -wm), wm)

    def wheel_speeds(self, v: float, w: float) -> tuple[float, float]:
        """Rim speeds of the left and right wheel for a body velocity, m/s.

        ``v_left = v - w * wheel_base / 2`` and ``v_right = v + w * wheel_base / 2``.
        """
        h = 0.5 * self.wheel_base * w
        return v - h, v + h

    def body_velocity(self, v_left: float, v_right: float) -> tuple[float, float]:
        """Body velocity ``(v, w)`` (m/s, rad/s) from the wheels' rim speeds (m/s)."""
        return 0.5 * (v_left + v_right), (v_right - v_left) / self.wheel_base


class Robot:
    """A differential-drive robot in a pymunk space (a `sim.world.Mover`).

    Construction adds a dynamic body with one circle shape (friction 0, elasticity 0) to
    ``space``. The velocity command set with `command` is saturated at the spec's maximum
    speeds and reached at its maximum accelerations; see the module docstring for how it is
    applied within ``space.step``.

    Parameters
    ----------
    space : pymunk.Space
        The space to drive in. It should have no gravity (the robot ignores gravity and
        damping) and a small ``collision_slop`` (about 1e-3 m).
    start : Pose2D
        Initial pose of the footprint centre, metres and radians.
    shape_filter : pymunk.ShapeFilter
        Collision filter of the robot's shape (the world gives robots their own category so
        the lidar can ignore them).
    spec : RobotSpec, optional
        Physical limits (the default `RobotSpec` when omitted).
    ident : int
        Robot id reported to the sensor (`moving_circles`), >= 0.
    reflectivity : float
        Surface reflectivity of the footprint in [0, 1].
    fixed : bool
        A fixed robot (a stationary sensor on its stand): a kinematic body that nothing can
        push (people bumping into it are stopped instead, as by a wall) and that cannot be
        commanded to move. A driven robot is a dynamic body, which contacts can push.

    Attributes
    ----------
    spec : RobotSpec
    fixed : bool
    body : pymunk.Body
    shape : pymunk.Circle
    ident : int
    reflectivity : float

    Examples
    --------
    >>> space = pymunk.Space()
    >>> space.collision_slop = 1e-3
    >>> robot = Robot(space, Pose2D(0.0, 0.0, 0.0), pymunk.ShapeFilter())
    >>> robot.command(0.5, 0.0)
    >>> for _ in range(100):
    ...     robot.pre_step(PHYSICS_DT)
    ...     space.step(PHYSICS_DT)
    ...     robot.post_step(PHYSICS_DT)
    >>> robot.velocity
    (0.5, 0.0)
    >>> round(robot.pose.x, 4)
    0.3725
    """

    def __init__(
        self,
        space: pymunk.Space,
        start: Pose2D,
        shape_filter: pymunk.ShapeFilter,
        spec: RobotSpec | None = None,
        *,
        ident: int = 0,
        reflectivity: float = 0.5,
        fixed: bool = False,
    ) -> None:
        if not isinstance(space, pymunk.Space):
            raise TypeError(f"space must be a pymunk.Space, got {type(space).__name__}")
        if not isinstance(start, Pose2D):
            raise TypeError(f"start must be a Pose2D, got {type(start).__name__}")
        if not isinstance(shape_filter, pymunk.ShapeFilter):
            raise TypeError(
                f"shape_filter must be a pymunk.ShapeFilter, got {type(shape_filter).__name__}"
            )
        spec = RobotSpec() if spec is None else spec
        if not isinstance(spec, RobotSpec):
            raise TypeError(f"spec must be a RobotSpec, got {type(spec).__name__}")
        if isinstance(ident, bool) or not isinstance(ident, int) or ident < 0:
            raise ScenarioError(f"ident must be an int >= 0, got {ident!r}")
        refl = _finite(reflectivity, "reflectivity")
        if not 0.0 <= refl <= 1.0:
            raise ScenarioError(f"reflectivity must be in [0, 1], got {refl}")
        if space.collision_slop > _MAX_SLOP_FRACTION * spec.radius:
            _log.warning(
                "space.collision_slop=%g m lets the robot overlap walls by that much; "
                "set it to about 1e-3 m",
                space.collision_slop,
            )

        self.spec = spec
        self.ident = ident
        self.reflectivity = refl
        if not isinstance(fixed, bool | np.bool_):
            raise TypeError(f"fixed must be a bool, got {fixed!r}")
        self.fixed = bool(fixed)
        if self.fixed:
            self.body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        else:
            self.body = pymunk.Body(spec.mass, spec.moment)
            self.body.velocity_func = self._drive
        self.shape = pymunk.Circle(self.body, spec.radius)
        self.shape.filter = shape_filter
        self.shape.friction = 0.0
        self.shape.elasticity = 0.0
        self._space = space
        self._place(start)
        space.add(self.body, self.shape)

    # ------------------------------------------------------------------ state
    def _place(self, pose: Pose2D) -> None:
        self.body.position = (pose.x, pose.y)
        self.body.angle = pose.theta
        self.body.velocity = (0.0, 0.0)
        self.body.angular_velocity = 0.0
        self._cmd_v = 0.0  # saturated target, m/s and rad/s
        self._cmd_w = 0.0
        self._v = 0.0  # velocity the robot has after the last step
        self._w = 0.0
        self._set_v = 0.0  # velocity written during the next space.step
        self._set_w = 0.0
        self._in_contact = False
        self._touching: tuple[pymunk.Shape, ...] = ()
        self._collisions = 0
        self._contact_steps = 0
        self._steps = 0
        self._pose: Pose2D | None = None  # read from the body on first use after a step

    def reset(self, pose: Pose2D) -> None:
        """Teleport to ``pose`` at standstill with a zero command and zeroed contact counters."""
        if not isinstance(pose, Pose2D):
            raise TypeError(f"pose must be a Pose2D, got {type(pose).__name__}")
        self._place(pose)
        if self.body.space is not None:
            self.body.space.reindex_shapes_for_body(self.body)

    def remove(self) -> None:
        """Take the robot's body and shape out of its space (no-op when already removed)."""
        if self.body.space is not None:
            self.body.space.remove(self.body, self.shape)

    @property
    def pose(self) -> Pose2D:
        """Pose of the footprint centre now (heading wrapped to (-pi, pi]).

        Read from the body once per physics step: the first call after `post_step`, `reset`
        or construction reads it, later calls return the same pose.
        """
        pose = self._pose
        if pose is None:
            p = self.body.position
            x, y, angle = p.x, p.y, self.body.angle
            if math.isfinite(x) and math.isfinite(y) and math.isfinite(angle):
                pose = Pose2D._trusted(x, y, wrap_angle(angle))
            else:
                pose = Pose2D(x, y, angle)  # raises, naming the coordinate
            self._pose = pose
        return pose

    @property
    def velocity(self) -> tuple[float, float]:
        """Velocity ``(v, w)`` the robot has now: forward m/s and turn rate rad/s.

        This is the velocity that moves the body during the next physics step.
        """
        return self._v, self._w

    @property
    def commanded(self) -> tuple[float, float]:
        """The saturated velocity command ``(v, w)`` the robot accelerates towards."""
        return self._cmd_v, self._cmd_w

    @property
    def in_contact(self) -> bool:
        """Whether the footprint touched another shape in the last physics step."""
        return self._in_contact

    @property
    def touching(self) -> tuple[pymunk.Shape, ...]:
        """The shapes the footprint touched in the last physics step."""
        return self._touching

    @property
    def collision_count(self) -> int:
        """Number of contacts that began since construction or `reset` (one per shape touched)."""
        return self._collisions

    @property
    def contact_steps(self) -> int:
        """Number of physics steps in which the footprint touched something."""
        return self._contact_steps

    @property
    def steps(self) -> int:
        """Number of physics steps completed (`post_step` calls) since construction or `reset`."""
        return self._steps

    # ------------------------------------------------------------------ control
    def command(self, v: float, w: float) -> None:
        """Set the velocity command; it is saturated at the spec's maximum speeds.

        Parameters
        ----------
        v : float
            Forward speed, m/s (negative drives backwards).
        w : float
            Turn rate, rad/s (positive is counter-clockwise).

        Raises
        ------
        ScenarioError
            If the robot is ``fixed`` and the command is not to stand still.
        """
        v, w = _finite(v, "v"), _finite(w, "w")
        if self.fixed and (v != 0.0 or w != 0.0):
            raise ScenarioError(f"a fixed robot (a stationary sensor) cannot move: got v={v}, "
                                f"w={w}")  # fmt: skip
        self._cmd_v, self._cmd_w = self.spec.saturate(v, w)

    def pre_step(self, dt: float) -> None:
        """Choose this step's velocity: the command approached at the acceleration limits.

        Parameters
        ----------
        dt : float
            The coming physics step, seconds (> 0); `PHYSICS_DT` is the intended value.
        """
        if not (dt > 0 and math.isfinite(dt)):
            raise ScenarioError(f"dt must be finite and > 0 seconds, got {dt!r}")
        spec = self.spec
        dv_max = spec.max_linear_accel * dt
        dw_max = spec.max_angular_accel * dt
        v, w = self._v, self._w
        self._set_v = v + min(max(self._cmd_v - v, -dv_max), dv_max)
        self._set_w = w + min(max(self._cmd_w - w, -dw_max), dw_max)

    def _drive(self, body: pymunk.Body, gravity, damping, dt: float) -> None:
        # pymunk velocity_func: runs inside space.step after collision detection, before the
        # contact solver. Velocity along the heading only (no lateral slip); gravity and
        # damping are ignored.
        rot = body.rotation_vector
        v = self._set_v
        body.velocity = (v * rot.x, v * rot.y)
        body.angular_velocity = self._set_w

    def _on_arbiter(self, arbiter: pymunk.Arbiter, touching: list) -> None:
        a, b = arbiter.shapes
        other = b if a is self.shape else a
        if other.sensor:
            return
        touching.append(other)
        if arbiter.is_first_contact:
            self._collisions += 1

    def post_step(self, dt: float | None = None) -> None:
        """Read back the state after ``space.step``: contacts and the velocity now.

        Parameters
        ----------
        dt : float, optional
            The step just taken, seconds (unused; accepted for the `sim.world.Mover` protocol).
        """
        touching: list[pymunk.Shape] = []
        self.body.each_arbiter(self._on_arbiter, touching)
        self._steps += 1
        self._pose = None
        if touching:
            self._in_contact = True
            self._touching = tuple(touching)
            self._contact_steps += 1
            vel = self.body.velocity
            rot = self.body.rotation_vector
            self._v = vel.x * rot.x + vel.y * rot.y
            self._w = self.body.angular_velocity
        else:
            self._in_contact = False
            self._touching = ()
            self._v = self._set_v
            self._w = self._set_w

    # ------------------------------------------------------------------ sensor
    def moving_circles(self) -> MovingCircles:
        """The footprint as the sensor sees it: one circle of kind ``ROBOT`` and id `ident`."""
        # Imported here so that the robot does not need the world (and its ray-casting
        # dependencies) to drive.
        from sim.world import HitKind, MovingCircles

        p = self.body.position
        return MovingCircles(
            circles=np.array([[p.x, p.y, self.spec.radius]]),
            kind=np.array([HitKind.ROBOT], dtype=np.int8),
            ident=np.array([self.ident], dtype=np.int32),
            part=np.array([-1], dtype=np.int8),
            reflectivity=np.array([self.reflectivity]),
        )
