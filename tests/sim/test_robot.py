import logging
import math

import numpy as np
import pymunk
import pytest

from processing.types import Pose2D
from sim.errors import ScenarioError
from sim.robot import PHYSICS_DT, Robot, RobotSpec

DT = PHYSICS_DT


def make_space(slop=1e-3):
    space = pymunk.Space()
    space.collision_slop = slop
    return space


def step(robot, space, n=1, dt=DT):
    for _ in range(n):
        robot.pre_step(dt)
        space.step(dt)
        robot.post_step(dt)


def add_wall(space, a, b, **kw):
    wall = pymunk.Segment(space.static_body, a, b, 0.0)
    for k, v in kw.items():
        setattr(wall, k, v)
    space.add(wall)
    return wall


# ---------------------------------------------------------------- RobotSpec


def test_spec_defaults_and_helpers():
    spec = RobotSpec()
    assert spec.moment == pytest.approx(0.5 * spec.mass * spec.radius**2)
    assert spec.saturate(5.0, -5.0) == (spec.max_linear_speed, -spec.max_angular_speed)
    assert spec.saturate(0.3, 0.4) == (0.3, 0.4)
    vl, vr = spec.wheel_speeds(0.4, -1.2)
    assert spec.body_velocity(vl, vr) == pytest.approx((0.4, -1.2))
    assert vr - vl == pytest.approx(-1.2 * spec.wheel_base)


@pytest.mark.parametrize(
    "field",
    [
        "radius",
        "wheel_base",
        "max_linear_speed",
        "max_angular_speed",
        "max_linear_accel",
        "max_angular_accel",
        "mass",
    ],
)
@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_spec_rejects_non_positive(field, bad):
    with pytest.raises(ScenarioError, match=f"RobotSpec.{field} must be finite and > 0"):
        RobotSpec(**{field: bad})


def test_spec_rejects_wrong_types_and_wide_wheel_base():
    with pytest.raises(TypeError, match="RobotSpec.mass must be a real number"):
        RobotSpec(mass="heavy")
    with pytest.raises(ScenarioError, match="wheel_base must be <= 2 \\* radius"):
        RobotSpec(radius=0.1, wheel_base=0.25)
    with pytest.raises(AttributeError):
        RobotSpec().mass = 3.0  # frozen


# ---------------------------------------------------------------- construction


def test_constructor_builds_a_dynamic_circle_with_the_given_filter():
    space = make_space()
    flt = pymunk.ShapeFilter(categories=0b10, mask=0b01)
    spec = RobotSpec(radius=0.25, mass=7.0)
    start = Pose2D(1.0, -2.0, 0.7)
    robot = Robot(space, start, flt, spec, ident=3, reflectivity=0.8)
    assert robot.shape.filter == flt
    assert isinstance(robot.shape, pymunk.Circle)
    assert robot.shape.radius == 0.25
    assert robot.body.body_type == pymunk.Body.DYNAMIC
    assert robot.body.mass == 7.0
    assert robot.shape in space.shapes and robot.body in space.bodies
    assert robot.pose.is_close(start, 1e-12)
    assert robot.velocity == (0.0, 0.0)
    assert robot.commanded == (0.0, 0.0)
    assert (robot.ident, robot.reflectivity) == (3, 0.8)
    assert start == Pose2D(1.0, -2.0, 0.7)  # input untouched


def test_constructor_validation():
    space, flt, p = make_space(), pymunk.ShapeFilter(), Pose2D()
    with pytest.raises(TypeError, match="space must be a pymunk.Space"):
        Robot("space", p, flt)
    with pytest.raises(TypeError, match="start must be a Pose2D"):
        Robot(space, (0.0, 0.0, 0.0), flt)
    with pytest.raises(TypeError, match="shape_filter must be a pymunk.ShapeFilter"):
        Robot(space, p, 3)
    with pytest.raises(TypeError, match="spec must be a RobotSpec"):
        Robot(space, p, flt, spec={"radius": 0.2})
    with pytest.raises(ScenarioError, match="ident must be an int >= 0"):
        Robot(space, p, flt, ident=-1)
    with pytest.raises(ScenarioError, match="ident must be an int >= 0"):
        Robot(space, p, flt, ident=True)
    with pytest.raises(ScenarioError, match="reflectivity must be in \\[0, 1\\]"):
        Robot(space, p, flt, reflectivity=1.5)
    with pytest.raises(TypeError, match="reflectivity must be a real number"):
        Robot(space, p, flt, reflectivity="shiny")
    assert len(space.shapes) == 0  # nothing added by failed constructions


def test_large_collision_slop_is_warned_about(caplog):
    with caplog.at_level(logging.WARNING, logger="sim.robot"):
        Robot(pymunk.Space(), Pose2D(), pymunk.ShapeFilter())
    assert "collision_slop" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="sim.robot"):
        Robot(make_space(), Pose2D(), pymunk.ShapeFilter())
    assert caplog.text == ""


def test_lidar_filter_can_exclude_the_robot():
    space = make_space()
    add_wall(space, (3.0, -1.0), (3.0, 1.0)).filter = pymunk.ShapeFilter(categories=0b01)
    Robot(space, Pose2D(1.0, 0.0, 0.0), pymunk.ShapeFilter(categories=0b10))
    everything = space.segment_query_first((0.0, 0.0), (5.0, 0.0), 0.0, pymunk.ShapeFilter())
    assert everything.point.x == pytest.approx(0.8)
    walls_only = space.segment_query_first(
        (0.0, 0.0), (5.0, 0.0), 0.0, pymunk.ShapeFilter(mask=0b01)
    )
    assert walls_only.point.x == pytest.approx(3.0)


# ---------------------------------------------------------------- motion


def test_ramps_at_the_acceleration_limit_then_holds_the_command():
    spec = RobotSpec(max_linear_accel=0.5, max_angular_accel=1.0)
    space = make_space()
    robot = Robot(space, Pose2D(), pymunk.ShapeFilter(), spec)
    robot.command(0.4, 0.3)
    vs, ws = [], []
    for _ in range(100):
        step(robot, space)
        vs.append(robot.velocity[0])
        ws.append(robot.velocity[1])
    # 0.4 m/s at 0.005 m/s per step takes 80 steps, 0.3 rad/s at 0.01 rad/s per step 30.
    np.testing.assert_allclose(vs[:79], 0.005 * np.arange(1, 80), rtol=0, atol=1e-12)
    np.testing.assert_allclose(ws[:29], 0.01 * np.arange(1, 30), rtol=0, atol=1e-12)
    assert vs[79:] == [0.4] * 21
    assert ws[29:] == [0.3] * 71


def test_acceleration_and_speed_limits_hold_for_random_commands():
    spec = RobotSpec()
    space = make_space()
    robot = Robot(space, Pose2D(), pymunk.ShapeFilter(), spec)
    rng = np.random.default_rng(7)
    prev = robot.velocity
    for i in range(2000):
        if i % 37 == 0:
            robot.command(*rng.uniform(-3.0, 3.0, size=2))
        step(robot, space)
        v, w = robot.velocity
        assert abs(v - prev[0]) <= spec.max_linear_accel * DT + 1e-12
        assert abs(w - prev[1]) <= spec.max_angular_accel * DT + 1e-12
        assert abs(v) <= spec.max_linear_speed and abs(w) <= spec.max_angular_speed
        prev = (v, w)
    assert robot.contact_steps == 0


def test_commands_are_saturated():
    robot = Robot(make_space(), Pose2D(), pymunk.ShapeFilter(), RobotSpec())
    robot.command(10.0, -10.0)
    assert robot.commanded == (1.0, -2.0)
    robot.command(-10.0, 0.5)
    assert robot.commanded == (-1.0, 0.5)


def test_straight_line_distance_matches_the_ramp():
    space = make_space()
    robot = Robot(space, Pose2D(0.0, 0.0, math.pi / 4), pymunk.ShapeFilter(), RobotSpec())
    robot.command(0.5, 0.0)
    step(robot, space, 200)
    # One step of actuation delay: the velocity set in step k moves the body in step k + 1.
    speeds = np.minimum(0.01 * np.arange(200), 0.5)
    dist = float(np.sum(speeds * DT))
    assert robot.pose.is_close(Pose2D(dist / math.sqrt(2), dist / math.sqrt(2), math.pi / 4), 1e-9)


def test_constant_command_drives_a_circle_of_radius_v_over_w():
    space = make_space()
    robot = Robot(space, Pose2D(), pymunk.ShapeFilter(), RobotSpec())
    v, w = 0.5, 1.0
    robot.command(v, w)
    step(robot, space, 100)  # past the ramps
    pts = []
    for _ in range(700):
        step(robot, space)
        pts.append((robot.pose.x, robot.pose.y))
    pts = np.array(pts)
    # Fit a circle (algebraic least squares): x^2 + y^2 = 2 a x + 2 b y + c.
    a_mat = np.column_stack([2 * pts[:, 0], 2 * pts[:, 1], np.ones(len(pts))])
    (cx, cy, c), *_ = np.linalg.lstsq(a_mat, (pts**2).sum(axis=1), rcond=None)
    radius = math.sqrt(c + cx * cx + cy * cy)
    # Euler steps of length v*dt turning by w*dt lie on a circle of this radius.
    expected = v * DT / (2.0 * math.sin(w * DT / 2.0))
    assert radius == pytest.approx(expected, rel=1e-9)
    assert expected == pytest.approx(v / w, rel=1e-4)
    np.testing.assert_allclose(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy), radius, atol=1e-9)


def test_no_lateral_slip_in_free_motion():
    space = make_space()
    robot = Robot(space, Pose2D(0.3, -0.2, 2.0), pymunk.ShapeFilter(), RobotSpec())
    rng = np.random.default_rng(1)
    for i in range(600):
        if i % 50 == 0:
            robot.command(rng.uniform(-1, 1), rng.uniform(-2, 2))
        before = robot.pose
        step(robot, space)
        after = robot.pose
        dx, dy = after.x - before.x, after.y - before.y
        # The displacement of a step is along the heading the robot had at its start.
        lateral = -math.sin(before.theta) * dx + math.cos(before.theta) * dy
        assert abs(lateral) < 1e-15
        vel = robot.body.velocity
        assert abs(-math.sin(after.theta) * vel.x + math.cos(after.theta) * vel.y) < 1e-15


def test_heading_is_wrapped():
    space = make_space()
    robot = Robot(space, Pose2D(), pymunk.ShapeFilter(), RobotSpec())
    robot.command(0.0, 2.0)
    step(robot, space, 1000)
    assert robot.body.angle > 10.0
    assert -math.pi < robot.pose.theta <= math.pi
    assert robot.pose.theta == pytest.approx(
        math.remainder(robot.body.angle, 2 * math.pi), abs=1e-12
    )


def test_pre_step_and_command_validation():
    robot = Robot(make_space(), Pose2D(), pymunk.ShapeFilter())
    for bad in (0.0, -0.01, math.inf, math.nan):
        with pytest.raises(ScenarioError, match="dt must be finite and > 0"):
            robot.pre_step(bad)
    with pytest.raises(ScenarioError, match="v must be finite"):
        robot.command(math.nan, 0.0)
    with pytest.raises(TypeError, match="w must be a real number"):
        robot.command(0.0, "left")


# ---------------------------------------------------------------- contacts


def test_stops_at_a_wall_instead_of_passing_through():
    space = make_space(slop=1e-3)
    wall = add_wall(space, (2.0, -1.0), (2.0, 1.0), friction=0.5)
    spec = RobotSpec(radius=0.2)
    robot = Robot(space, Pose2D(0.0, 0.0, 0.0), pymunk.ShapeFilter(), spec)
    robot.command(1.0, 0.0)
    front = []
    for _ in range(500):
        step(robot, space)
        front.append(robot.pose.x + spec.radius)
    assert robot.collision_count == 1
    assert robot.in_contact and robot.touching == (wall,)
    assert robot.contact_steps > 200
    # At most one step of travel (1 cm at 1 m/s) into the wall on impact, then pushed back to
    # within the collision slop.
    assert max(front) <= 2.0 + 1.0 * DT + 1e-3 + 1e-9
    assert front[-1] <= 2.0 + 1e-3 + 1e-6
    assert front[-1] > 1.99
    assert abs(robot.velocity[0]) < 1e-6
    assert abs(robot.pose.y) < 1e-12 and robot.pose.theta == 0.0
    assert robot.commanded == (1.0, 0.0)

    # Backing off starts from standstill, at the acceleration limit.
    robot.command(-0.5, 0.0)
    step(robot, space)
    assert -spec.max_linear_accel * DT - 1e-6 <= robot.velocity[0] < 0.0
    step(robot, space, 100)
    assert not robot.in_contact and robot.touching == ()
    assert robot.pose.x < 1.6
    assert robot.collision_count == 1


def test_oblique_push_against_a_wall_does_not_pass_it():
    space = make_space()
    add_wall(space, (2.0, -5.0), (2.0, 5.0))
    spec = RobotSpec()
    robot = Robot(space, Pose2D(0.0, 0.0, 0.6), pymunk.ShapeFilter(), spec)
    robot.command(1.0, 0.0)
    for _ in range(800):
        step(robot, space)
        assert robot.pose.x + spec.radius <= 2.0 + DT + 1e-3 + 1e-9
    assert robot.in_contact and robot.collision_count == 1
    assert robot.velocity[0] < 0.05  # pressing, nearly stalled
    assert robot.pose.theta == pytest.approx(0.6, abs=1e-12)


def test_sensor_shapes_are_not_contacts():
    space = make_space()
    zone = pymunk.Circle(space.static_body, 0.5, (1.0, 0.0))
    zone.sensor = True
    space.add(zone)
    robot = Robot(space, Pose2D(), pymunk.ShapeFilter(), RobotSpec())
    robot.command(1.0, 0.0)
    step(robot, space, 300)
    assert robot.pose.x > 2.0
    assert robot.collision_count == 0 and robot.contact_steps == 0


def test_filtered_out_walls_are_not_hit():
    space = make_space()
    wall = add_wall(space, (1.0, -1.0), (1.0, 1.0))
    wall.filter = pymunk.ShapeFilter(categories=0b01, mask=0b01)
    robot = Robot(space, Pose2D(), pymunk.ShapeFilter(categories=0b10, mask=0b10))
    robot.command(1.0, 0.0)
    step(robot, space, 300)
    assert robot.pose.x > 2.0 and robot.collision_count == 0


def test_each_new_contact_is_counted_once():
    space = make_space()
    add_wall(space, (1.0, -1.0), (1.0, 1.0))
    robot = Robot(space, Pose2D(), pymunk.ShapeFilter(), RobotSpec())
    for _ in range(3):
        robot.command(1.0, 0.0)
        step(robot, space, 300)
        assert robot.in_contact
        robot.command(-1.0, 0.0)
        step(robot, space, 100)
        assert not robot.in_contact
    assert robot.collision_count == 3


# ---------------------------------------------------------------- lifecycle


def test_reset_and_remove():
    space = make_space()
    add_wall(space, (1.0, -1.0), (1.0, 1.0))
    robot = Robot(space, Pose2D(), pymunk.ShapeFilter(), RobotSpec())
    robot.command(1.0, 0.5)
    step(robot, space, 300)
    assert robot.collision_count == 1
    robot.reset(Pose2D(-3.0, 0.5, -1.0))
    assert robot.pose.is_close(Pose2D(-3.0, 0.5, -1.0), 1e-12)
    assert robot.velocity == (0.0, 0.0) and robot.commanded == (0.0, 0.0)
    assert (robot.collision_count, robot.contact_steps, robot.steps) == (0, 0, 0)
    step(robot, space, 10)
    # pymunk keeps the last contact's position-correction velocity for one step (nanometres).
    assert robot.pose.is_close(Pose2D(-3.0, 0.5, -1.0), 1e-6)
    assert robot.steps == 10
    with pytest.raises(TypeError, match="pose must be a Pose2D"):
        robot.reset((0, 0, 0))
    robot.remove()
    assert robot.body not in space.bodies and robot.shape not in space.shapes
    robot.remove()  # idempotent


def test_same_calls_give_bit_identical_trajectories():
    def run():
        space = make_space()
        add_wall(space, (3.0, -4.0), (3.0, 4.0))
        add_wall(space, (-4.0, 2.0), (4.0, 2.5))
        robot = Robot(space, Pose2D(0.0, 0.0, 0.3), pymunk.ShapeFilter(), RobotSpec())
        rng = np.random.default_rng(11)
        out = []
        for i in range(1500):
            if i % 40 == 0:
                robot.command(rng.uniform(-1, 1), rng.uniform(-2, 2))
            step(robot, space)
            out.append((*robot.pose.as_array(), *robot.velocity))
        return np.array(out), robot.collision_count

    a, na = run()
    b, nb = run()
    assert np.array_equal(a, b) and na == nb


def test_moving_circles_describe_the_footprint():
    world = pytest.importorskip(
        "sim.world", reason="sim.world (and its dependencies) not ready", exc_type=ImportError
    )
    space = make_space()
    robot = Robot(
        space,
        Pose2D(1.5, 2.5, 0.0),
        pymunk.ShapeFilter(),
        RobotSpec(radius=0.3),
        ident=2,
        reflectivity=0.9,
    )
    mc = robot.moving_circles()
    assert isinstance(mc, world.MovingCircles)
    np.testing.assert_array_equal(mc.circles, [[1.5, 2.5, 0.3]])
    assert mc.kind.tolist() == [world.HitKind.ROBOT]
    assert mc.ident.tolist() == [2] and mc.part.tolist() == [-1]
    assert mc.reflectivity.tolist() == [0.9]


def test_a_fixed_robot_stands_where_it_was_put():
    space = pymunk.Space()
    space.collision_slop = 1e-3
    robot = Robot(space, Pose2D(0.0, 0.0, 0.5), pymunk.ShapeFilter(), fixed=True)
    # A heavy body thrown at it is stopped (elasticity 0); the robot does not move.
    ball = pymunk.Body(80.0, math.inf)
    ball.position = (-1.0, 0.0)
    ball.velocity = (3.0, 0.0)
    space.add(ball, pymunk.Circle(ball, 0.25))
    for _ in range(200):
        robot.command(0.0, 0.0)
        robot.pre_step(PHYSICS_DT)
        space.step(PHYSICS_DT)
        robot.post_step(PHYSICS_DT)
    assert robot.pose == Pose2D(0.0, 0.0, 0.5) and robot.collision_count == 1
    assert abs(ball.velocity.x) < 1e-9  # stopped, as by a wall
    assert ball.position.x < -(0.25 + robot.spec.radius) + 2e-3
    with pytest.raises(ScenarioError, match="a fixed robot .* cannot move"):
        robot.command(0.1, 0.0)
    with pytest.raises(TypeError, match="fixed must be a bool"):
        Robot(space, Pose2D(0.0, 0.0, 0.0), pymunk.ShapeFilter(), fixed="yes")
