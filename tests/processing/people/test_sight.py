"""Line of sight to tracks (`processing.people.sight`) and the tracker's use of it."""

import math

import numpy as np
import pytest

from processing.people import (
    OCCLUDED,
    SEEN_THROUGH,
    UNKNOWN,
    PeopleTracker,
    PipelineParams,
    StationaryPipeline,
    TrackerParams,
    line_of_sight,
)
from processing.types import Pose2D, Scan

INC = math.radians(0.5)


def wall_scan(r=8.0, n=361, stamp=0.0, person=None):
    """A scan of a wall ``r`` away over 180 degrees, with a 'person' (bearing, range) in it."""
    ranges = np.full(n, r)
    if person is not None:
        b, d = person
        k = round((b + math.pi / 2) / INC)
        ranges[k - 3:k + 4] = d
    return Scan.uniform(-math.pi / 2, INC, ranges, stamp=stamp)


def test_seen_through_occluded_and_unknown():
    scan = wall_scan(person=(0.0, 3.0))  # something 3 m straight ahead, the wall at 8 m
    pts = [[5.0, 0.0],  # behind the thing: occluded
           [3.0, 0.0],  # on it: unknown
           [0.0, 5.0],  # in free space to the left: seen through
           [0.0, 8.0],  # on the wall: unknown
           [-2.0, 0.0],  # behind the sensor: out of the field of view
           [0.0, 9.0]]  # behind the wall, out of range? no: occluded by the wall
    assert line_of_sight(scan, pts).tolist() == [OCCLUDED, UNKNOWN, SEEN_THROUGH, UNKNOWN,
                                                 UNKNOWN, OCCLUDED]
    # The same points seen from a pose: move the points with the sensor.
    pose = Pose2D(1.0, 2.0, 0.5)
    assert line_of_sight(scan, pose.transform(np.array(pts)), pose=pose).tolist() == \
        line_of_sight(scan, pts).tolist()
    assert line_of_sight(scan, np.empty((0, 2))).shape == (0,)


def test_no_return_is_seen_through_and_bad_readings_are_unknown():
    ranges = np.full(361, np.inf)
    ranges[170:191] = np.nan  # erroneous readings straight ahead
    ranges[0:20] = -np.inf  # too close to measure, to the right
    scan = Scan.uniform(-math.pi / 2, INC, ranges)
    assert line_of_sight(scan, [[0.0, 4.0], [4.0, 0.0], [0.0, -4.0]]).tolist() == [
        SEEN_THROUGH, UNKNOWN, OCCLUDED]
    # Beyond the sensor's range nothing can be seen through.
    short = Scan.uniform(-math.pi / 2, INC, np.full(361, np.inf), range_max=5.0)
    assert line_of_sight(short, [[0.0, 4.0], [0.0, 6.0]]).tolist() == [SEEN_THROUGH, UNKNOWN]


def test_bad_arguments():
    scan = wall_scan()
    with pytest.raises(ValueError, match="points must have shape"):
        line_of_sight(scan, [1.0, 2.0])
    with pytest.raises(ValueError, match="half_width"):
        line_of_sight(scan, [[1.0, 2.0]], half_width=0.0)
    with pytest.raises(ValueError, match="margin"):
        line_of_sight(scan, [[1.0, 2.0]], margin=-1.0)
    with pytest.raises(TypeError, match="scan"):
        line_of_sight("scan", [[1.0, 2.0]])
    with pytest.raises(ValueError, match="max_seen_through"):
        TrackerParams(max_seen_through=-1)
    tr = PeopleTracker(TrackerParams(max_seen_through=1))
    tr.update([[1.0, 1.0]], 0.0)
    with pytest.raises(ValueError, match=r"sight must return an array of shape \(1,\)"):
        tr.update([], 0.1, sight=lambda p: np.zeros(3))


def test_a_track_seen_through_dies_and_an_occluded_one_coasts():
    params = TrackerParams(confirm_hits=2, confirm_window=3, max_misses=8, max_seen_through=1)
    for code, alive in ((SEEN_THROUGH, 1), (OCCLUDED, 8), (UNKNOWN, 8)):
        tr = PeopleTracker(params)
        for k in range(4):
            tracks = tr.update([[2.0, 1.0]], 0.1 * k)
        assert [t.confirmed for t in tracks] == [True]
        lived = 0
        for k in range(4, 40):
            if not tr.update([], 0.1 * k, sight=lambda p, c=code: np.full(len(p), c)):
                break
            lived += 1
        assert lived == alive, code
    # A hit resets the count: seen through every other scan, it lives on.
    tr = PeopleTracker(params)
    for k in range(30):
        det = [[2.0, 1.0]] if k % 2 == 0 else []
        tracks = tr.update(det, 0.1 * k, sight=lambda p: np.full(len(p), SEEN_THROUGH))
    assert [t.id for t in tracks] == [1]


def test_the_pipeline_gives_the_tracker_its_line_of_sight():
    params = PipelineParams(tracker=TrackerParams(max_seen_through=0))
    pipe = StationaryPipeline(params)
    assert pipe.params.sight_half_width == 0.3 and pipe.params.sight_margin == 0.5
    for k in range(params.background.train_scans):
        pipe.update(wall_scan(stamp=0.1 * k))
    t0 = 0.1 * params.background.train_scans
    # Two legs 2 m ahead make a track...
    for k in range(6):
        out = pipe.update(wall_scan(stamp=t0 + 0.1 * k, person=(0.05, 2.0)))
    assert len(out.tracks) == 1
    # ...which dies in the first scan that sees through where it stood.
    out = pipe.update(wall_scan(stamp=t0 + 0.6))
    assert out.tracks == ()
    with pytest.raises(ValueError, match="sight_margin"):
        PipelineParams(sight_margin=0.0)
