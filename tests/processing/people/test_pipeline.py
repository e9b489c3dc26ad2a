"""The whole pipeline on synthetic scans with planted walkers; a moving sensor; bad input."""

import math

import numpy as np
import pytest

from processing.geometry import cast_rays
from processing.metrics import detection_report, evaluate_mot
from processing.people import (
    BackgroundParams,
    LegDetections,
    MapStaticMask,
    PipelineParams,
    StationaryPipeline,
)
from processing.types import Pose2D, Scan, sweep_poses
from tests.processing.people._scenes import (
    INDEX,
    LEG_RADIUS,
    ROOM,
    Walker,
    beam_angles,
    make_scan,
)

DT = 0.1
WALKERS = [
    Walker((2.0, -4.0), (0.2, 1.0), phase=0.0),
    Walker((8.0, 3.0), (-1.0, -0.3), phase=1.0),
    Walker((5.0, -3.0), (0.0, 0.9), phase=2.0),
]


def run_pipeline(n_train=20, n_run=60, noise=0.01, seed=0):
    rng = np.random.default_rng(seed)
    pipe = StationaryPipeline(PipelineParams(background=BackgroundParams(train_scans=n_train)))
    for k in range(n_train):
        out = pipe.update(make_scan(DT * k, np.empty((0, 2)), noise=noise, rng=rng))
        assert not out.trained and len(out.tracks) == 0 and not out.foreground.any()
    frames, legs_gt, legs_det, legs_sc, people_gt, people_det, people_sc = ([] for _ in range(7))
    for k in range(n_run):
        t = DT * (n_train + k)
        legs = np.vstack([w.legs(t - DT * n_train) for w in WALKERS])
        centres = np.array([w.centre(t - DT * n_train) for w in WALKERS])
        out = pipe.update(make_scan(t, legs, noise=noise, rng=rng))
        assert out.trained
        conf = out.confirmed
        frames.append(([0, 1, 2], centres, [c.id for c in conf],
                       np.array([c.position for c in conf]).reshape(-1, 2)))  # fmt: skip
        legs_gt.append(legs)
        legs_det.append(out.legs.positions)
        legs_sc.append(out.legs.scores)
        people_gt.append(centres)
        people_det.append(out.people.positions)
        people_sc.append(out.people.scores)
    return (pipe, evaluate_mot(frames), detection_report(legs_gt, legs_det, legs_sc),
            detection_report(people_gt, people_det, people_sc))  # fmt: skip


def test_pipeline_tracks_planted_walkers():
    pipe, mot, legs, people = run_pipeline()
    assert mot.num_switches == 0
    assert mot.mota > 0.85 and mot.motp < 0.15 and mot.idf1 > 0.85
    assert mot.mostly_tracked == 3
    # legs hide each other or merge into one cluster now and then: recall is below 1
    assert legs[0.3].recall > 0.8 and legs[0.3].precision > 0.9
    assert legs[0.3].average_precision > 0.85 and legs[0.3].mean_error < 0.03
    assert people[0.5].average_precision > 0.8 and people[0.5].recall > 0.9
    tracks = [t for t in pipe.tracker.tracks() if t.confirmed]
    assert len(tracks) == 3
    for t in tracks:  # both leg sub-states are known
        assert np.all(np.isfinite(t.legs))


def test_moving_sensor_with_a_map_mask_gives_detections_in_the_map_frame():
    mask = MapStaticMask(ROOM, sigma=0.02)
    pipe = StationaryPipeline(static_mask=mask)
    w = Walker((6.0, 1.0), (0.0, -0.8))
    errs = []
    for k in range(30):
        t = DT * k
        pose = Pose2D(0.5 + 0.1 * k, -0.5, 0.02 * k)
        s = make_scan(t, w.legs(t), pose=pose)
        # the scan is in the sensor frame: cast_scan took the world pose
        out = pipe.update(s, pose)
        assert len(out.legs) >= 1
        d = np.hypot(*(out.people.positions - w.centre(t)).T)
        errs.append(d.min())
    assert max(errs) < 0.2
    conf = [t for t in pipe.tracker.tracks() if t.confirmed]
    assert len(conf) == 1 and np.hypot(*(conf[0].position - w.centre(DT * 29))) < 0.2


def turning_sweep(start: Pose2D, end: Pose2D, legs, n=720):
    """A scan taken while the sensor moved from ``start`` to ``end`` over the sweep: each beam
    cast from its own pose (as the simulator's lidar does)."""
    poses = sweep_poses(start, end, n)
    a = beam_angles(n)
    circles = np.column_stack((legs, np.full(len(legs), LEG_RADIUS)))
    r = cast_rays(poses[:, :2], poses[:, 2] + a, 30.0, index=INDEX, circles=circles).ranges
    return Scan(r, a, range_max=30.0), poses


def test_the_map_mask_of_a_turning_sensor_needs_the_pose_of_every_beam():
    mask = MapStaticMask(ROOM, sigma=0.02)
    start, end = Pose2D(1.0, 0.0, 0.0), Pose2D(1.05, 0.0, 0.1)  # 0.1 rad over the sweep
    scan, poses = turning_sweep(start, end, np.empty((0, 2)))
    single = ~mask(scan, Pose2D.from_array(poses[(len(scan) - 1) // 2]))
    assert single.sum() > 20  # walls cast from one pose: in front of the map, foreground
    assert not (~mask(scan, poses)).any()  # each beam from its own pose: all static
    np.testing.assert_allclose(mask.expected(scan, poses), scan.ranges, atol=1e-9)
    with pytest.raises(ValueError, match=r"finite \(720, 3\) array of beam poses"):
        mask(scan, poses[:10])


def test_the_pipeline_deskews_a_sweep_with_its_end_pose():
    legs = np.array([[6.0, 0.7], [6.0, 1.3]])
    start, end = Pose2D(1.0, 0.0, 0.0), Pose2D(1.05, 0.0, 0.1)
    scan, _ = turning_sweep(start, end, legs)
    mid = Pose2D.from_array(sweep_poses(start, end, len(scan))[(len(scan) - 1) // 2])
    skewed = StationaryPipeline(static_mask=MapStaticMask(ROOM, sigma=0.02)).update(scan, mid)
    out = StationaryPipeline(static_mask=MapStaticMask(ROOM, sigma=0.02)).update(
        scan, start, end_pose=end)
    # Walls cast from one pose are foreground, and the legs seen from it are off.
    assert skewed.foreground.sum() > out.foreground.sum() + 100

    def leg_error(o):
        return np.hypot(*(np.sort(o.legs.positions, axis=0) - legs).T).max()

    assert len(out.legs) == 2 and np.allclose(out.clusters.origin, mid.position)
    assert leg_error(out) < 0.005 < 0.02 < leg_error(skewed)
    # Without motion, the end pose changes nothing.
    still = make_scan(0.0, legs, pose=start)
    a = StationaryPipeline(static_mask=MapStaticMask(ROOM)).update(still, start)
    b = StationaryPipeline(static_mask=MapStaticMask(ROOM)).update(still, start, end_pose=start)
    np.testing.assert_array_equal(a.legs.positions, b.legs.positions)
    with pytest.raises(ValueError, match="end_pose needs pose"):
        StationaryPipeline().update(still, end_pose=start)
    with pytest.raises(TypeError, match="end_pose must be a processing.types.Pose2D"):
        StationaryPipeline().update(still, start, end_pose=(1.0, 0.0, 0.0))


def test_map_mask_marks_readings_in_front_of_the_map():
    mask = MapStaticMask(ROOM, sigma=0.02, k=3.0)
    a = beam_angles(9)
    pose = Pose2D(1.0, 0.0, 0.0)
    exp = mask.expected(Scan(np.ones(9), a), pose)
    r = exp.copy()
    r[4] -= 1.0  # in front of the wall
    r[5] += 0.5  # beyond the map: static (people only shorten)
    r[6] = np.nan
    static = mask(Scan(r, a, range_max=30.0), pose)
    assert static.tolist() == [True] * 4 + [False] + [True] * 4
    with pytest.raises(ValueError, match="sigma must be finite and > 0"):
        MapStaticMask(ROOM, sigma=0.0)


def test_a_leg_detector_of_your_own_replaces_detect_legs():
    calls = []
    w = Walker((6.0, 1.0), (0.0, -0.8))

    def mine(clusters, scan, pose):
        calls.append((len(clusters.n_points), len(scan), pose))
        return LegDetections.from_positions(w.legs(scan.stamp), n_points=[3, 3])

    pipe = StationaryPipeline(PipelineParams(background=BackgroundParams(train_scans=2)),
                              leg_detector=mine)  # fmt: skip
    for k in range(12):
        out = pipe.update(make_scan(DT * k, w.legs(DT * k) if k >= 2 else np.empty((0, 2))))
    assert len(calls) == 10 and calls[0][1] == len(out.foreground) and calls[0][2] == Pose2D()
    np.testing.assert_allclose(out.legs.positions, w.legs(DT * 11))
    conf = out.confirmed
    assert len(conf) == 1 and np.hypot(*(conf[0].position - w.centre(DT * 11))) < 0.1
    with pytest.raises(TypeError, match="leg_detector must be callable"):
        StationaryPipeline(leg_detector="legs")
    bad = StationaryPipeline(PipelineParams(background=BackgroundParams(train_scans=1)),
                             leg_detector=lambda c, s, p: [[1.0, 2.0]])  # fmt: skip
    bad.update(make_scan(0.0, np.empty((0, 2))))
    with pytest.raises(TypeError, match="leg_detector must return LegDetections, got list"):
        bad.update(make_scan(0.1, np.empty((0, 2))))


def test_bad_input_to_the_pipeline():
    pipe = StationaryPipeline(PipelineParams(background=BackgroundParams(train_scans=2)))
    with pytest.raises(ValueError, match="scan has no beams"):
        pipe.update(Scan(np.empty(0), np.empty(0)))
    a = beam_angles(90)
    for k in range(2):
        pipe.update(Scan(np.full(90, 5.0), a, stamp=0.1 * k))
    # all-inf and all-nan scans are fine: nothing is foreground
    for r in (np.full(90, np.inf), np.full(90, np.nan)):
        out = pipe.update(Scan(r, a, stamp=1.0))
        assert not out.foreground.any() and len(out.legs) == 0
    with pytest.raises(ValueError, match="scan has 80 beams, but the background model"):
        pipe.update(Scan(np.full(80, 5.0), beam_angles(80), stamp=2.0))
    with pytest.raises(ValueError, match="must not go back in time"):
        pipe.update(Scan(np.full(90, 5.0), a, stamp=0.5))
    pipe.reset()
    assert not pipe.background.is_trained and pipe.tracker.tracks() == []
    bad = StationaryPipeline(static_mask=lambda scan, pose: np.ones(3, dtype=bool))
    with pytest.raises(ValueError, match=r"static_mask must return a bool array of shape \(90,\)"):
        bad.update(Scan(np.full(90, 5.0), a))
    with pytest.raises(TypeError, match="static_mask must be callable"):
        StationaryPipeline(static_mask=5)
    with pytest.raises(TypeError, match="params must be a PipelineParams"):
        StationaryPipeline(BackgroundParams())
    with pytest.raises(TypeError, match="legs must be a LegParams"):
        PipelineParams(legs=BackgroundParams())
    with pytest.raises(TypeError, match="pose must be a processing.types.Pose2D"):
        pipe.update(Scan(np.full(90, 5.0), a), pose=(0, 0, 0))
    assert math.isclose(PipelineParams().cluster_max_dist, 0.13)
