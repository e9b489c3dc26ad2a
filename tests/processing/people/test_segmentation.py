"""Grouping of readings into clusters by the maxdist rule."""

import math

import numpy as np
import pytest

from processing.people import cluster_scan, group_consecutive
from processing.types import Pose2D, Scan


def test_gap_larger_than_max_dist_starts_a_new_cluster_and_invalid_beams_do_not():
    r = np.array([2.0, 2.0, np.nan, 2.0, 4.0, 4.0, np.inf, 4.0, -np.inf, 1.0])
    s = Scan.uniform(-0.05, 0.01, r)
    c = cluster_scan(s, max_dist=0.1)
    assert [c.members(k).tolist() for k in range(len(c))] == [[0, 1, 3], [4, 5, 7], [9]]
    assert c.n_points.tolist() == [3, 3, 1]
    assert c.labels(10).tolist() == [0, 0, -1, 0, 1, 1, -1, 1, -1, 2]


def test_mask_selects_beams_and_stats_are_exact():
    a = np.linspace(-0.2, 0.2, 41)
    r = np.full(41, 3.0)
    mask = np.zeros(41, dtype=bool)
    mask[10:15] = True
    c = cluster_scan(Scan(r, a), mask, max_dist=0.1)
    assert len(c) == 1 and c.members(0).tolist() == [10, 11, 12, 13, 14]
    pts = c.cluster_points(0)
    chord = float(np.hypot(*(pts[-1] - pts[0])))
    assert math.isclose(c.width[0], chord) and math.isclose(c.diameter[0], chord)
    assert math.isclose(c.mean_range[0], 3.0)
    np.testing.assert_allclose(c.centroid[0], pts.mean(axis=0))


def test_full_circle_merges_the_cluster_across_the_seam():
    n = 360
    a = -math.pi + 2 * math.pi / n * np.arange(n)
    r = np.full(n, np.inf)
    r[:3] = 2.0
    r[-3:] = 2.0
    r[100:104] = 2.0
    s = Scan(r, a)
    assert s.is_full_circle
    c = cluster_scan(s, max_dist=0.1)
    assert len(c) == 2
    members = sorted(c.members(k).tolist() for k in range(len(c)))
    assert members == [[100, 101, 102, 103], [357, 358, 359, 0, 1, 2]]


def test_group_consecutive_closed_ring_without_gap_is_one_group():
    t = np.linspace(0, 2 * math.pi, 50, endpoint=False)
    ring = np.column_stack((np.cos(t), np.sin(t)))
    assert group_consecutive(ring, 0.2, closed=True).tolist() == [0, 50]
    assert group_consecutive(np.empty((0, 2)), 0.2).tolist() == [0]


def test_pose_puts_points_in_the_parent_frame():
    s = Scan.uniform(0.0, 0.01, [1.0, 1.0])
    pose = Pose2D(2.0, 1.0, math.pi / 2)
    c = cluster_scan(s, max_dist=0.1, pose=pose)
    np.testing.assert_allclose(c.points, pose.transform(s.points()), atol=1e-12)
    np.testing.assert_allclose(c.origin, [2.0, 1.0])
    assert math.isclose(c.mean_range[0], 1.0)


def test_empty_and_all_invalid_scans_give_no_clusters():
    for s in (Scan(np.empty(0), np.empty(0)), Scan.uniform(0, 0.1, [np.inf, np.nan, np.inf])):
        c = cluster_scan(s)
        assert len(c) == 0 and c.indices.size == 0 and c.centroid.shape == (0, 2)


def test_validation():
    s = Scan.uniform(0.0, 0.01, [1.0, 1.0])
    with pytest.raises(ValueError, match=r"mask must have shape \(2,\) like the scan, got \(3,\)"):
        cluster_scan(s, np.ones(3, dtype=bool))
    with pytest.raises(TypeError, match="mask must be a bool array"):
        cluster_scan(s, np.ones(2))
    with pytest.raises(ValueError, match="max_dist must be finite and > 0"):
        cluster_scan(s, max_dist=0.0)
    with pytest.raises(TypeError, match="pose must be a processing.types.Pose2D"):
        cluster_scan(s, pose=(0, 0, 0))
    with pytest.raises(ValueError, match=r"finite \(2, 3\) array of beam poses"):
        cluster_scan(s, pose=np.zeros((3, 3)))


def test_each_beam_may_have_its_own_pose():
    """A sweep taken while moving: points from each beam's pose; the same poses everywhere
    give what one pose gives."""
    s = Scan.uniform(-0.1, 0.01, [2.0, 2.0, 2.0, 5.0, 5.0])
    pose = Pose2D(1.0, 2.0, 0.5)
    same = cluster_scan(s, max_dist=0.1, pose=np.tile(pose.as_array(), (5, 1)))
    one = cluster_scan(s, max_dist=0.1, pose=pose)
    np.testing.assert_array_equal(same.points, one.points)
    np.testing.assert_array_equal(same.origin, one.origin)
    beams = np.column_stack((np.arange(5.0), np.zeros(5), np.zeros(5)))  # 1 m further per beam
    moved = cluster_scan(s, max_dist=0.1, pose=beams)
    expected = s.points() + beams[:, :2]
    np.testing.assert_allclose(moved.points, expected[moved.indices])
    assert moved.origin.tolist() == [2.0, 0.0]  # the middle beam's
    assert len(moved) == 5  # the beams' points are now a metre apart
