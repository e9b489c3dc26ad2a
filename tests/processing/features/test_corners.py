import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from processing.features import Corner, CornerParams, LineParams, extract_corners
from processing.types import Pose2D, Scan
from tests.processing.features._scenes import (
    angle_diff,
    full_circle,
    polygon,
    rectangle,
    scan_of,
)


@pytest.fixture(scope="module", autouse=True)
def _warm():
    extract_corners(scan_of(rectangle(-2, -2, 2, 2), Pose2D(), full_circle(90)))
    extract_corners(scan_of(rectangle(-2, -2, 2, 2), Pose2D(), np.linspace(-1, 1, 50)))


def _local(points, pose: Pose2D) -> np.ndarray:
    return pose.inverse().transform(np.asarray(points, dtype=np.float64))


def _nearest(corners, p):
    return min(corners, key=lambda c: np.linalg.norm(c.position - p))


@pytest.mark.parametrize(("n", "seed"), [(360, 0), (720, 1), (1081, 2)])
def test_room_corners_are_concave_right_angles(n, seed):
    walls = rectangle(-3.0, -2.0, 4.0, 2.5)
    pose = Pose2D(0.5, -0.4, 0.3)
    scan = scan_of(walls, pose, full_circle(n), noise=0.002, rng=seed)
    res = extract_corners(scan, CornerParams(line=LineParams(max_sigma=0.01), arm_points=10))
    truth = _local(walls[:, :2], pose)
    assert len(res) == 4
    for p in truth:
        c = _nearest(res.corners, p)
        # Arms of 10 points 1-3 cm apart with 2 mm noise: direction std <= 1 degree per arm.
        assert np.linalg.norm(c.position - p) < 0.03
        assert c.angle == pytest.approx(math.pi / 2, abs=math.radians(5))
        assert c.convex is False
        assert isinstance(c, Corner) and not c.position.flags.writeable
    np.testing.assert_array_equal(res.positions(), [c.position for c in res.corners])


def test_box_corner_seen_from_outside_is_convex():
    room = rectangle(-5.0, -5.0, 5.0, 5.0)
    box = rectangle(2.0, 0.5, 3.0, 1.5)  # its corner (2, 0.5) faces the sensor
    scan = scan_of(np.vstack([room, box]), Pose2D(), full_circle(1440), noise=0.002, rng=3)
    res = extract_corners(scan, CornerParams(line=LineParams(max_sigma=0.01), arm_points=10))
    c = _nearest(res.corners, np.array([2.0, 0.5]))
    assert np.linalg.norm(c.position - [2.0, 0.5]) < 0.02
    assert c.convex is True
    assert c.angle == pytest.approx(math.pi / 2, abs=math.radians(5))
    # The room's corners are concave; the box's silhouette edges are occlusions, no corners.
    for p in room[:, :2]:
        rc = _nearest(res.corners, p)
        assert np.linalg.norm(rc.position - p) < 0.05 and rc.convex is False
    assert len(res) == 5


@pytest.mark.parametrize("opening_deg", [60.0, 120.0, 150.0])
def test_corner_angle_is_the_angle_between_the_walls(opening_deg):
    # Two walls meeting at (3, 0), symmetric about the x axis, opening towards the sensor.
    h = math.radians(opening_deg) / 2
    a = np.array([3.0 - 3 * math.cos(h), 3 * math.sin(h)])
    b = np.array([3.0 - 3 * math.cos(h), -3 * math.sin(h)])
    walls = np.array([[*b, 3.0, 0.0], [3.0, 0.0, *a]])
    scan = scan_of(walls, Pose2D(), np.linspace(-1.2, 1.2, 600))
    (c,) = extract_corners(scan, CornerParams(min_turn=math.radians(15))).corners
    np.testing.assert_allclose(c.position, [3.0, 0.0], atol=1e-9)
    assert c.angle == pytest.approx(math.radians(opening_deg), abs=1e-9)
    assert c.convex is False
    assert (
        angle_diff(c.arms[0].alpha, -math.pi / 2 + h) < 1e-9
        or angle_diff(c.arms[0].alpha, math.pi / 2 + h) < 1e-9
    )


def test_corner_at_the_seam_of_a_closed_room():
    # A square rotated by 45 degrees: corners straight ahead (angle 0, where the scan starts),
    # left, behind and right.
    sq = polygon([[2.0, 0.0], [0.0, 2.0], [-2.0, 0.0], [0.0, -2.0]])
    scan = scan_of(sq, Pose2D(), full_circle(720, start=0.0), noise=0.003, rng=4)
    res = extract_corners(scan)
    assert len(res) == 4
    for p in ([2.0, 0.0], [0.0, 2.0], [-2.0, 0.0], [0.0, -2.0]):
        c = _nearest(res.corners, np.array(p))
        assert np.linalg.norm(c.position - p) < 0.03 and not c.convex


def test_straight_wall_and_curved_wall_have_no_corner():
    a = np.linspace(-1.0, 1.0, 300)
    assert len(extract_corners(Scan(ranges=2.0 / np.cos(a), angles=a))) == 0
    circle = Scan(ranges=np.full(720, 3.0), angles=full_circle(720))
    assert len(extract_corners(circle)) == 0


def test_refine_moves_the_split_point_to_the_exact_corner():
    pose = Pose2D(0.2, 0.1, 0.0)
    walls = rectangle(-3.0, -2.0, 4.0, 2.5)
    truth = _local(walls[:, :2], pose)
    scan = scan_of(walls, pose, full_circle(720))
    refined = extract_corners(scan)
    # refine=0 takes a corner only where two lines touch: the end-point test, which may leave
    # a point between them, is off for it.
    plain = extract_corners(scan, CornerParams(refine=0, line=LineParams(end_sigmas=0.0)))
    assert len(refined) == len(plain) == 4
    for c in refined.corners:  # noiseless: the arms hold no point of the other wall
        assert np.min(np.linalg.norm(truth - c.position, axis=1)) < 1e-6
    for c in plain.corners:  # at the bare split point an arm may hold one foreign point
        assert np.min(np.linalg.norm(truth - c.position, axis=1)) < 0.05


@pytest.mark.parametrize(("gap", "turn"), [(0.15, 0.3), (0.1, 0.6), (0.15, 0.6)])
def test_no_corner_where_a_near_surface_ends_in_front_of_a_far_one(gap, turn):
    # A board ending `gap` in front of the wall x = 4: its line and the wall's meet behind the
    # board's end, but the wall seen after the jump starts well away from that point.
    end = np.array([4.0 - gap, 0.1])
    walls = np.array([[4.0, -3.0, 4.0, 3.0],
                      [*(end + 1.5 * np.array([-math.cos(turn), math.sin(turn)])), *end]])
    scan = scan_of(walls, Pose2D(), np.linspace(-0.6, 0.6, 700), noise=0.002, rng=1)
    assert len(extract_corners(scan)) == 0
    # The same board touching the wall makes a real corner, which is found.
    end = np.array([4.0, 0.1])
    touching = np.array([[4.0, -3.0, 4.0, 3.0],
                         [*(end + 1.5 * np.array([-math.cos(turn), math.sin(turn)])), *end]])
    scan = scan_of(touching, Pose2D(), np.linspace(-0.6, 0.6, 700), noise=0.002, rng=1)
    (c,) = extract_corners(scan).corners
    assert np.linalg.norm(c.position - end) < 0.02 and not c.convex


def test_no_corner_on_a_straight_wall_with_specks_and_dropouts():
    rng = np.random.default_rng(3)
    a = np.linspace(-0.7, 0.7, 400)
    for _ in range(20):
        r = 3.0 / np.cos(a) + rng.normal(0, 0.005, a.size)
        r[rng.choice(np.arange(20, 380), 3, replace=False)] *= rng.uniform(0.3, 0.9, 3)
        r[rng.choice(np.arange(20, 380), 2, replace=False)] = math.inf
        assert len(extract_corners(Scan(ranges=r, angles=a))) == 0


def test_both_lines_must_be_long_enough():
    # A 0.2 m stub (seen from below) meeting a long wall at a right angle.
    walls = np.array([[3.0, -2.0, 3.0, 0.5], [3.0, 0.5, 2.8, 0.5]])
    scan = scan_of(walls, Pose2D(), np.linspace(-0.6, 0.19, 2000))
    line = LineParams(min_points=5, max_sigma=0.005)
    (c,) = extract_corners(scan, CornerParams(line=line, min_line_length=0.1)).corners
    np.testing.assert_allclose(c.position, [3.0, 0.5], atol=1e-6)
    assert len(extract_corners(scan, CornerParams(line=line, min_line_length=0.3))) == 0


def test_corner_needs_a_line_on_both_sides():
    # The wall x = 3 ends at y = 0; after it only a few scattered points (no line).
    a = np.linspace(-0.6, 0.3, 300)
    r = 3.0 / np.cos(a)
    after = np.tan(a) * 3.0 > 0.0
    rng = np.random.default_rng(1)
    r[after] = rng.uniform(1.0, 6.0, after.sum())
    assert len(extract_corners(Scan(ranges=r, angles=a))) == 0


def test_edge_cases_give_no_corners():
    assert len(extract_corners(Scan(ranges=np.empty(0), angles=np.empty(0)))) == 0
    assert len(extract_corners(Scan(ranges=[1.0], angles=[0.0]))) == 0
    assert extract_corners(Scan(ranges=[1.0], angles=[0.0])).positions().shape == (0, 2)
    nan = Scan.uniform(0.0, 0.01, np.full(50, math.nan))
    assert len(extract_corners(nan)) == 0


@settings(deadline=None, max_examples=100)
@given(
    ranges=st.lists(
        st.one_of(st.floats(0.0, 8.0), st.sampled_from([math.nan, math.inf, -math.inf])),
        max_size=150,
    ),
    full=st.booleans(),
    arm=st.integers(2, 6),
    refine=st.integers(0, 3),
)
def test_corners_never_crash_and_stay_near_the_points(ranges, full, arm, refine):
    r = np.array(ranges, dtype=np.float64)
    n = r.size
    inc = 2 * math.pi / n if (full and n > 1) else 0.02
    scan = Scan.uniform(-math.pi, inc, r)
    params = CornerParams(arm_points=arm, refine=refine)
    res = extract_corners(scan, params)
    pts = scan.points()
    for c in res.corners:
        assert scan.valid[c.index]
        assert np.linalg.norm(c.position - pts[np.flatnonzero(scan.valid) == c.index][0]) <= (
            params.max_offset + 1e-9
        )
        assert 0 < c.angle < math.pi


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"arm_points": 1}, ValueError, "arm_points must be >= 2, got 1"),
        ({"arm_points": 0}, ValueError, "arm_points must be >= 2"),
        ({"arm_points": 3.0}, TypeError, "arm_points must be an int"),
        ({"min_turn": 0.0}, ValueError, r"min_turn must be in \(0.0, 1.57"),
        ({"min_turn": -0.1}, ValueError, "min_turn must be in"),
        ({"min_turn": 2.0}, ValueError, "min_turn must be in"),
        ({"max_offset": 0.0}, ValueError, "max_offset must be finite and > 0"),
        ({"max_offset": -1.0}, ValueError, "max_offset must be finite and > 0"),
        ({"refine": -1}, ValueError, "refine must be >= 0, got -1"),
        ({"line": {"max_dist": 1.0}}, TypeError, "line must be a LineParams, got dict"),
        ({"min_line_length": -0.1}, ValueError, "min_line_length must be >= 0, got -0.1"),
        ({"min_line_length": "1"}, TypeError, "min_line_length must be a real number"),
        ({"max_line_offset": 0.0}, ValueError, "max_line_offset must be finite and > 0"),
        ({"max_reach": -1.0}, ValueError, "max_reach must be finite and > 0"),
        ({"max_reach": math.nan}, ValueError, "max_reach must be finite and > 0"),
    ],
)
def test_corner_params_validation(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        CornerParams(**kwargs)


def test_extract_corners_argument_types():
    with pytest.raises(TypeError, match="scan must be a processing.types.Scan"):
        extract_corners([1.0, 2.0])
    with pytest.raises(TypeError, match="params must be a CornerParams, got LineParams"):
        extract_corners(Scan.uniform(0.0, 0.1, [1.0]), LineParams())
