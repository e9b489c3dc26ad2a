import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from processing.types import (
    Line,
    Pose2D,
    Scan,
    Segment,
    cartesian_to_polar,
    polar_to_cartesian,
    sweep_poses,
    wrap_angle,
)

coord = st.floats(-100, 100, allow_nan=False)
heading = st.floats(-20, 20, allow_nan=False)
poses = st.builds(Pose2D, coord, coord, heading)


def close(a: Pose2D, b: Pose2D, tol: float = 1e-9) -> bool:
    return a.is_close(b, atol=tol)


@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_wrap_angle_range_and_equivalence(a):
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-9)
    assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-9)


def test_wrap_angle_edges_and_arrays():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    np.testing.assert_allclose(wrap_angle(np.array([0.0, 2 * math.pi, -3 * math.pi])),
                               [0.0, 0.0, math.pi], atol=1e-12)


@given(poses)
def test_pose_inverse_is_two_sided(p):
    assert close(p @ p.inverse(), Pose2D(), 1e-7)
    assert close(p.inverse() @ p, Pose2D(), 1e-7)


@given(poses, poses, poses)
def test_pose_composition_is_associative(a, b, c):
    assert close((a @ b) @ c, a @ (b @ c), 1e-6)


@given(poses, poses)
def test_relative_motion_recovers_second_pose(a, b):
    assert close(a @ (a.inverse() @ b), b, 1e-6)
    assert close((a @ b).inverse(), b.inverse() @ a.inverse(), 1e-6)


@given(poses, poses, st.lists(st.tuples(coord, coord), min_size=1, max_size=5))
def test_transform_agrees_with_composition(a, b, pts):
    p = np.array(pts)
    np.testing.assert_allclose(a.transform(b.transform(p)), (a @ b).transform(p), atol=1e-6)


def test_pose_validation_and_wrap():
    assert Pose2D(0, 0, 3 * math.pi).theta == pytest.approx(math.pi)
    with pytest.raises(ValueError, match="Pose2D.x must be finite"):
        Pose2D(math.nan, 0, 0)
    with pytest.raises(TypeError, match="Pose2D.theta must be a real number"):
        Pose2D(0, 0, "north")
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        Pose2D.from_array([1, 2])
    with pytest.raises(ValueError, match=r"points must have shape \(N, 2\), got \(3,\)"):
        Pose2D().transform([1, 2, 3])


@given(coord, coord, st.floats(-1e4, 1e4, allow_nan=False))
def test_trusted_pose_equals_the_checked_one(x, y, t):
    p, q = Pose2D(x, y, t), Pose2D._trusted(x, y, wrap_angle(t))
    assert q == p and (q.x, q.y, q.theta) == (p.x, p.y, p.theta)
    assert type(q.theta) is float and (q @ p) == (p @ p)


def test_pose_interpolate_takes_short_way_round():
    a, b = Pose2D(0, 0, math.pi - 0.1), Pose2D(2, 0, -math.pi + 0.1)
    m = a.interpolate(b, 0.5)
    assert m.x == 1 and abs(abs(m.theta) - math.pi) < 1e-12


def test_points_is_the_lecture_formula():
    x, y, th = 1.0, 2.0, 0.3
    r, a = np.array([1.5, 2.5]), np.array([-0.2, 0.4])
    got = polar_to_cartesian(r, a, Pose2D(x, y, th))
    want = np.c_[
        x + np.cos(th) * r * np.cos(a) - np.sin(th) * r * np.sin(a),
        y + np.sin(th) * r * np.cos(a) + np.cos(th) * r * np.sin(a),
    ]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


@settings(max_examples=200)
@given(
    poses,
    st.lists(st.floats(0.05, 50), min_size=1, max_size=50),
    st.floats(-math.pi + 1e-3, 0.0),
)
def test_points_to_ranges_round_trip(pose, ranges, amin):
    n = len(ranges)
    inc = (math.pi - 1e-3 - amin) / max(n, 1)
    scan = Scan.uniform(amin, inc, ranges, range_max=60.0)
    r, a = cartesian_to_polar(scan.points(pose), pose)
    np.testing.assert_allclose(r, scan.ranges, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(wrap_angle(a - scan.angles), 0, atol=1e-7)


def test_scan_rep117_semantics_and_derived_fields():
    s = Scan.uniform(-1.0, 0.5, [1.0, np.inf, np.nan, -np.inf, 0.01], range_min=0.05,
                     range_max=10.0, stamp=5.0, time_increment=0.001)
    assert s.valid.tolist() == [True, False, False, False, False]
    assert s.angle_min == -1.0 and s.angle_max == 1.0 and s.angle_increment == 0.5
    np.testing.assert_allclose(s.beam_times, 5.0 + 0.001 * np.arange(5))
    assert s.points().shape == (1, 2)
    assert s.to_legacy()[1] == 10.0 and np.isnan(s.to_legacy()[2])


def test_scan_arrays_are_read_only_copies():
    r = np.array([1.0, 2.0])
    s = Scan.uniform(0.0, 0.1, r)
    r[0] = 99.0
    assert s.ranges[0] == 1.0
    with pytest.raises(ValueError, match="read-only"):
        s.ranges[0] = 3.0
    with pytest.raises(ValueError, match="read-only"):
        s.angles[0] = 3.0


def test_scan_legacy_round_trip():
    s = Scan.from_legacy([1.0, 8.0, 0.01], [0.0, 0.1, 0.2], range_max=8.0, range_min=0.02)
    assert s.ranges.tolist() == [1.0, math.inf, -math.inf]
    np.testing.assert_array_equal(s.to_legacy(), [1.0, 8.0, 8.0])


def test_full_circle_detection():
    n = 360
    full = Scan.uniform(-math.pi, 2 * math.pi / n, np.ones(n))
    part = Scan.uniform(-math.pi / 2, math.pi / 180, np.ones(181))
    assert full.is_full_circle and not part.is_full_circle


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"ranges": [[1.0]], "angles": [[0.0]]}, r"ranges must have shape \(N,\), got \(1, 1\)"),
        ({"ranges": [1.0, 2.0], "angles": [0.0]}, r"angles must have shape \(2,\)"),
        ({"ranges": [1.0, 2.0], "angles": [0.1, 0.0]}, "strictly increasing"),
        ({"ranges": [1.0], "angles": [np.nan]}, "angles must be finite"),
        ({"ranges": [1.0], "angles": [0.0], "range_max": -1.0}, "range_max must be >"),
        ({"ranges": [1.0], "angles": [0.0], "range_min": -1.0}, "range_min must be"),
        ({"ranges": [1.0], "angles": [0.0], "time_increment": -1.0}, "time_increment"),
        ({"ranges": [1.0, 1.0], "angles": [0.0, 7.0]}, "span less than 2"),
        ({"ranges": ["a"], "angles": [0.0]}, "must be numeric"),
    ],
)
def test_scan_validation(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        Scan(**kwargs)


def test_scan_uniform_rejects_bad_increment():
    with pytest.raises(ValueError, match="angle_increment must be > 0"):
        Scan.uniform(0.0, 0.0, [1.0, 2.0])


def test_scan_equality_treats_nan_as_equal():
    a = Scan.uniform(0.0, 0.1, [1.0, np.nan])
    assert a == a.with_ranges([1.0, np.nan])
    assert a != a.with_ranges([1.0, 2.0])


def test_segment_and_line():
    seg = Segment(1.0, -1.0, 1.0, 1.0)
    line = seg.line()
    assert line.rho == pytest.approx(1.0) and line.alpha == pytest.approx(0.0)
    assert Segment(1.0, 1.0, 1.0, -1.0).line().alpha == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(line.distance([[3.0, 0.0], [0.0, 0.0]]), [2.0, -1.0])
    np.testing.assert_allclose(line.project([[3.0, 5.0]]), [[1.0, 5.0]])
    with pytest.raises(ValueError, match="zero-length"):
        Segment(0, 0, 0, 0).line()
    with pytest.raises(ValueError, match=r"Line.rho must be >= 0"):
        Line(-1.0, 0.0)


@given(poses, st.floats(0, 20), st.floats(-4, 4))
def test_line_transform_matches_point_transform(pose, rho, alpha):
    line = Line.from_normal(alpha, rho)
    pts = line.project(np.array([[0.0, 0.0], [5.0, -3.0]])) + 0.0
    moved = line.transformed(pose)
    np.testing.assert_allclose(moved.distance(pose.transform(pts)), 0.0, atol=1e-7)


@settings(deadline=None, max_examples=50)
@given(poses, poses, st.integers(1, 40))
def test_sweep_poses_run_from_the_first_beam_to_the_last(start, end, n):
    p = sweep_poses(start, end, n)
    assert p.shape == (n, 3)
    assert Pose2D.from_array(p[0]).is_close(start, atol=1e-9)
    if n > 1:
        assert Pose2D.from_array(p[-1]).is_close(end, atol=1e-6)
    for i in (0, n // 2, n - 1):  # each beam on the way, as Pose2D.interpolate has it
        ref = start.interpolate(end, i / max(n - 1, 1))
        assert Pose2D.from_array(p[i]).is_close(ref, atol=1e-6)
    assert np.all((p[:, 2] > -math.pi) & (p[:, 2] <= math.pi))


def test_sweep_poses_refuse_bad_arguments():
    with pytest.raises(TypeError, match="start must be a Pose2D"):
        sweep_poses((0, 0, 0), Pose2D(), 3)
    with pytest.raises(TypeError, match="end must be a Pose2D"):
        sweep_poses(Pose2D(), None, 3)
    with pytest.raises(ValueError, match="n must be an int >= 1"):
        sweep_poses(Pose2D(), Pose2D(), 0)
