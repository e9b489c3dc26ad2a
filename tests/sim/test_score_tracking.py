"""Tests of sim.score_tracking: the people pipeline scored against the simulator's truth."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import worlds
from sim.lidar_presets import lidar_preset
from sim.noise import BeamMixture, GaussianRange, NoiseSpec
from sim.people_truth import PeopleState
from sim.recording import Recording
from sim.scenario import Scenario, Simulation, run
from sim.score_tracking import (
    GROUND_TRUTHS,
    HIDDEN,
    OCCLUDED,
    OUT_OF_VIEW,
    TRACKING_PARAMS,
    TRACKING_SCENARIO,
    TRACKING_SENSOR,
    VISIBLE,
    FrameTable,
    TrackingReport,
    _coast,
    _mot,
    hall_crowd,
    interpolate_people,
    scaled_noise,
    score_scenario,
    score_tracking,
)

#: Short runs: the background trains on 2 s instead of 10 s.
SHORT = dataclasses.replace(TRACKING_PARAMS, background=dataclasses.replace(
    TRACKING_PARAMS.background, train_scans=30))
HALL = TRACKING_SCENARIO.replace(duration=20.0, seed=3)


@pytest.fixture(scope="module")
def recording() -> Recording:
    return run(HALL)


@pytest.fixture(scope="module")
def report(recording) -> TrackingReport:
    return score_tracking(recording, params=SHORT)


# -- the scenario ---------------------------------------------------------------------------------


def test_tracking_scenario_is_a_stationary_tim571_in_the_hall():
    s = TRACKING_SCENARIO
    assert s.world == "hall" and s.sensor == TRACKING_SENSOR == "sick_tim571"
    assert s.stationary and s.noise == "default" and s.duration >= 300.0
    assert s.crowd.initial == 10
    assert s.describe()["stationary"] is True


def test_a_stationary_robot_stays_at_the_start_pose():
    sim = Simulation(HALL.replace(duration=1.0))
    assert sim.autopilot is None
    start = sim.robot.pose
    for _ in range(50):
        sim.step()
    assert sim.robot.pose.is_close(start, atol=1e-9)
    assert Simulation(HALL.replace(stationary=False)).autopilot is not None


def test_stationary_must_be_a_bool():
    with pytest.raises(TypeError, match="stationary must be a bool"):
        Scenario(stationary="yes")


def test_hall_crowd_follows_littles_law():
    c = hall_crowd(20)
    assert c.initial == 20 and c.max_people == 80
    assert hall_crowd(5).arrival_rate < hall_crowd(10).arrival_rate < c.arrival_rate
    assert hall_crowd(10, arrival_rate=0.0).arrival_rate == 0.0
    with pytest.raises(ValueError, match="people must be a number > 0"):
        hall_crowd(0)


def test_scaled_noise_scales_the_gaussian_and_the_outliers():
    lidar = lidar_preset(TRACKING_SENSOR)
    base = {type(s): s for s in lidar.noise.stages}
    twice = {type(s): s for s in scaled_noise(lidar, 2.0).stages}
    assert twice[GaussianRange].a == pytest.approx(2 * base[GaussianRange].a)
    m0, m2 = base[BeamMixture], twice[BeamMixture]
    assert m2.z_short == pytest.approx(2 * m0.z_short)
    assert m2.z_rand == pytest.approx(2 * m0.z_rand)
    assert m2.z_hit + m2.z_short + m2.z_max + m2.z_rand == pytest.approx(1.0)
    assert set(twice) == set(base)
    assert scaled_noise(lidar, 0) == NoiseSpec()
    with pytest.raises(ValueError, match="factor must be a finite number >= 0"):
        scaled_noise(lidar, -1.0)
    with pytest.raises(ValueError, match="leaves no beam"):
        scaled_noise(lidar, 1000.0)
    with pytest.raises(TypeError, match="lidar must be a LidarSpec"):
        scaled_noise("sick_tim571", 1.0)


# -- ground truth ---------------------------------------------------------------------------------


def _state(t, ids, xs):
    n = len(ids)
    c = np.column_stack((xs, np.zeros(n)))
    legs = np.stack([np.column_stack((c[:, 0], c[:, 1] + 0.1, np.full(n, 0.05))),
                     np.column_stack((c[:, 0], c[:, 1] - 0.1, np.full(n, 0.05)))], axis=1)
    return PeopleState(t, ids, c, np.ones((n, 2)), np.full(n, 3.0), legs, np.zeros(n),
                       np.arange(n), np.zeros(n, bool))


def test_interpolate_people_is_linear_for_people_in_both_states():
    a = _state(1.0, [1, 2, 5], [0.0, 1.0, 2.0])
    b = _state(1.01, [2, 5, 7], [1.5, 3.0, 9.0])
    b = PeopleState(b.time, b.ids, b.centre, b.velocity, -np.full(3, 3.0), b.legs,
                    b.behaviour, b.group, b.standing)
    s = interpolate_people(a, b, 1.0025)
    assert s.time == 1.0025
    assert s.ids.tolist() == [1, 2, 5]  # nearer to a: 1 kept, 7 not yet
    np.testing.assert_allclose(s.centre[:, 0], [0.0, 1.125, 2.25])
    np.testing.assert_allclose(s.legs[1, :, 0], [1.125, 1.125])
    # Headings are interpolated the short way round (3 rad to -3 rad across pi).
    assert abs(abs(s.heading[1]) - (3.0 + 0.25 * (2 * math.pi - 6.0))) < 1e-12
    late = interpolate_people(a, b, 1.009)
    assert late.ids.tolist() == [2, 5, 7]
    np.testing.assert_allclose(interpolate_people(a, b, 5.0).centre[:, 0], [1.5, 3.0, 9.0])


def test_frame_table_groups_rows_by_frame():
    t = FrameTable.build([{"x": [[0, 1], [2, 3]]}, {"x": np.zeros((0, 2))}, {"x": [[4, 5]]}],
                         {"x": ((2,), np.float64)})
    assert len(t) == 3 and t.counts.tolist() == [2, 0, 1]
    assert t.frame_index.tolist() == [0, 0, 2]
    assert t.frame(-1)["x"].tolist() == [[4.0, 5.0]]
    assert not t["x"].flags.writeable
    with pytest.raises(IndexError, match="frame 3 out of range"):
        t.frame(3)
    with pytest.raises(ValueError, match="must have 3 rows"):
        FrameTable(t.offsets, {"x": np.zeros((2, 2))})


def _truth(statuses, ids=None, centres=None):
    """One person per frame (or given ids/centres per frame) with the given statuses."""
    frames = []
    for k, st in enumerate(statuses):
        st = np.atleast_1d(st)
        n = st.size
        frames.append({
            "id": np.arange(n) if ids is None else ids[k],
            "centre": np.zeros((n, 2)) if centres is None else centres[k],
            "legs": np.zeros((n, 2, 2)),
            "leg_beams": np.repeat(np.where(st[:, None] == VISIBLE, 2, 0), 2, axis=1),
            "status": st,
        })
    return FrameTable.build(frames, {"id": ((), np.int64), "centre": ((2,), np.float64),
                                     "legs": ((2, 2), np.float64),
                                     "leg_beams": ((2,), np.int64), "status": ((), np.int8)})


def test_short_occlusions_between_visible_scans_are_coasted():
    v, h, o = VISIBLE, HIDDEN, OUT_OF_VIEW
    truth = _truth([v, v, h, o, h, v, h, h, h, h, h, h, v, h])
    times = 0.1 * np.arange(14)
    got = _coast(truth, times, 0.5)
    # 2..4 lie between visible scans 0.4 s apart; 6..11 span 0.7 s; 13 has no visible end.
    assert got.tolist() == [v, v, OCCLUDED, OCCLUDED, OCCLUDED, v, h, h, h, h, h, h, v, h]
    assert _coast(truth, times, 0.0).tolist() == truth["status"].tolist()


def test_dont_care_people_hide_their_tracks_and_objects_count():
    v, h, o = VISIBLE, HIDDEN, OUT_OF_VIEW
    truth = _truth([np.array([v, OCCLUDED, h, o])], ids=[np.array([1, 2, 3, 4])],
                   centres=[np.array([[0.0, 0.0], [3.0, 0.0], [6.0, 0.0], [9.0, 0.0]])])
    tracks = FrameTable.build(
        [{"id": [10, 11, 12, 13, 14],
          "position": [[0.1, 0.0], [3.1, 0.0], [6.1, 0.0], [9.1, 0.0], [20.0, 0.0]],
          "velocity": np.zeros((5, 2))}],
        {"id": ((), np.int64), "position": ((2,), np.float64), "velocity": ((2,), np.float64)})
    coast = _mot(truth, tracks, "coast", 0.75)
    # Objects 1 and 2 matched; the track on the hidden person 3 is ignored; the track on
    # the out-of-view person 4 and the one on nobody are false positives.
    assert (coast.num_objects, coast.num_matches, coast.num_false_positives) == (2, 2, 2)
    visible = _mot(truth, tracks, "visible", 0.75)
    assert (visible.num_objects, visible.num_matches, visible.num_false_positives) == (1, 1, 2)


# -- scoring a run ----------------------------------------------------------------------------


def test_a_short_hall_run_scores_finite_clear_mot(report, recording):
    assert report.world == "hall" and report.sensor == "sick_tim571" and not report.moving
    assert report.n_scans == recording.num_scans
    assert report.n_frames == recording.num_scans - SHORT.background.train_scans
    assert tuple(report.mot) == GROUND_TRUTHS
    for m in report.mot.values():
        assert math.isfinite(m.mota) and m.mota <= 1.0
        assert m.motp >= 0.0 and math.isfinite(m.motp)
        assert 0.0 <= m.idf1 <= 1.0
        assert m.num_objects > 0
        assert m.mostly_tracked + m.partially_tracked + m.mostly_lost == m.num_unique_objects
    coast, visible = report.mot["coast"], report.mot["visible"]
    assert coast.num_objects >= visible.num_objects
    for d in (report.leg_detection, report.person_detection):
        assert sorted(d) == [0.3, 0.5]
        assert all(0.0 <= m.average_precision <= 1.0 for m in d.values())
        assert d[0.3].true_positives <= d[0.5].true_positives
    assert 0.0 <= report.occlusion["fully_occluded"] <= 1.0
    assert report.occlusion["people_in_view"] >= report.occlusion["visible_people"] > 0
    assert report.pipeline_rate > 0


def test_the_truth_is_taken_at_the_middle_beam_in_the_world_frame(report, recording):
    k = recording.num_scans - report.n_frames
    mid = (recording.beam_angles.size - 1) // 2
    np.testing.assert_array_equal(report.stamps, recording.scan_stamps[k:])
    np.testing.assert_array_equal(report.truth_times, recording.truth["beam_time"][k:, mid])
    start = worlds.load("hall").robot.start  # the stationary sensor stands at the robot start
    np.testing.assert_allclose(report.sensor_poses[:, :2],
                               [[start.x, start.y]] * report.n_frames)
    status = report.truth["status"]
    assert set(np.unique(status).tolist()) <= {VISIBLE, OCCLUDED, HIDDEN, OUT_OF_VIEW}
    seen = report.truth["leg_beams"].sum(axis=1) > 0
    c = report.truth["centre"]
    x0, y0, x1, y1 = report.area
    inside = (c[:, 0] >= x0) & (c[:, 0] <= x1) & (c[:, 1] >= y0) & (c[:, 1] <= y1)
    # The scored area is the hall's floor: people outside (seen through a door) are HIDDEN.
    assert report.area == worlds.load("hall").geometry().bounds == (0.0, 0.0, 20.0, 15.0)
    np.testing.assert_array_equal(seen & inside, status == VISIBLE)
    assert np.all(status[seen & ~inside] == HIDDEN) and (seen & ~inside).any()
    # Tracks are in the world frame; those farther than the match distance outside are out.
    pos = report.tracks["position"]
    assert pos.size and np.all((pos >= -0.75) & (pos <= [20.75, 15.75]))


def test_tracks_and_truth_histories(report):
    hist = report.track_histories()
    assert hist and all(h.shape[1] == 2 and h.shape[0] >= 2 for h in hist.values())
    truth = report.truth_histories()
    assert set(truth) <= set(report.truth["id"].tolist())


def test_evaluate_in_a_region_of_interest(report):
    full = report.evaluate("coast")
    assert full == report.mot["coast"]
    near = report.evaluate("coast", max_range=6.0)
    assert near.num_objects <= full.num_objects
    assert report.evaluate("visible", max_range=1e6) == report.mot["visible"]
    strict = report.evaluate("visible", min_beams=4)
    assert strict.num_objects < report.mot["visible"].num_objects
    inside = report.truth["status"] != HIDDEN  # people outside the hall are HIDDEN
    assert strict.num_objects == int(np.sum(inside & (report.truth["leg_beams"].sum(axis=1) >= 4)))
    assert report.evaluate("coast", min_beams=4).num_objects >= strict.num_objects
    with pytest.raises(ValueError, match="min_beams must be an int >= 1"):
        report.evaluate(min_beams=0)
    with pytest.raises(ValueError, match="variant must be one of"):
        report.evaluate("all")
    with pytest.raises(ValueError, match="max_range must be a number > 0"):
        report.evaluate(max_range=0.0)


def test_format_table_lists_both_truths_and_the_detections(report):
    text = report.format_table()
    for word in ("MOTA", "MOTP", "IDF1", "IDsw", "MT/PT/ML", "coast", "visible", "AP@0.3",
                 "AP@0.5", "legs", "people", "occlusion", "scans/s"):
        assert word in text
    assert report.switches_per_5min("coast") >= report.switches_per_5min("coast", short=True)
    with pytest.raises(ValueError, match="variant must be one of"):
        report.switches_per_5min("nope")


def test_streaming_scores_the_same_as_the_recording(report):
    streamed = score_scenario(HALL, params=SHORT)
    for name in GROUND_TRUTHS:
        assert streamed.mot[name] == report.mot[name]
    np.testing.assert_array_equal(streamed.tracks["position"], report.tracks["position"])
    np.testing.assert_array_equal(streamed.truth["centre"], report.truth["centre"])


def test_no_noise_scores_better_than_heavy_noise():
    base = TRACKING_SCENARIO.replace(duration=25.0, seed=5)
    heavy = scaled_noise(lidar_preset(TRACKING_SENSOR), 4.0)
    clean = score_scenario(base.replace(noise="none"), params=SHORT)
    noisy = score_scenario(base.replace(noise=heavy), params=SHORT)
    assert clean.mot["coast"].mota > noisy.mot["coast"].mota
    assert clean.leg_detection[0.3].average_precision > noisy.leg_detection[0.3].average_precision


def test_the_moving_sensor_variant_runs_in_the_odometry_frame():
    scenario = Scenario(world="hall", sensor=TRACKING_SENSOR, duration=8.0, seed=2,
                        crowd=hall_crowd(6))
    rec = run(scenario)
    rep = score_tracking(rec, params=SHORT)  # the sensor moved: moving by default
    assert rep.moving and rep.n_frames == rep.n_scans == rec.num_scans  # no training span
    assert np.ptp(rep.sensor_poses[:, 0]) > 1.0  # it drove
    for m in rep.mot.values():
        assert m.mota <= 1.0 and m.num_objects > 0
    assert "moving sensor" in rep.format_table()
    assert score_scenario(scenario, params=SHORT).mot == rep.mot


def test_a_moving_trackers_update_gets_the_sweep_poses_when_it_takes_end_pose():
    from processing.types import Pose2D
    from sim.evaluate import _GuardedTracker

    class Middle:
        def __init__(self):
            self.calls = []

        def update(self, scan, pose):
            self.calls.append(pose)
            return []

    class Sweep(Middle):
        def update(self, scan, pose, *, end_pose=None):
            self.calls.append((pose, end_pose))
            return []

    scenario = Scenario(world="hall", sensor=TRACKING_SENSOR, duration=2.0, seed=2,
                        crowd=hall_crowd(3))
    rec = run(scenario)
    middle, sweep = Middle(), Sweep()
    score_tracking(rec, tracker=middle)
    score_tracking(rec, tracker=_GuardedTracker(sweep))  # the CLI's guard keeps the signature
    assert len(middle.calls) == len(sweep.calls) == rec.num_scans
    assert all(isinstance(p, Pose2D) for p in middle.calls)
    first, last = zip(*sweep.calls, strict=True)
    assert all(isinstance(p, Pose2D) for p in first + last)
    # the robot drove: the first and last beams' poses differ, the middle one lies between
    gap = [a.distance(b) for a, b in zip(first, last, strict=True)]
    assert max(gap) > 0.01
    k = int(np.argmax(gap))
    mid = middle.calls[k]
    assert mid.distance(first[k]) < gap[k] and mid.distance(last[k]) < gap[k]


def test_bad_arguments_are_refused(recording):
    with pytest.raises(TypeError, match="recording must be a sim.recording.Recording"):
        score_tracking("run.npz")
    with pytest.raises(ValueError, match="threshold must be finite and > 0"):
        score_tracking(recording, threshold=0.0)
    with pytest.raises(TypeError, match="threshold must be a real number"):
        score_tracking(recording, threshold="1")
    with pytest.raises(ValueError, match="max_occlusion must be >= 0"):
        score_tracking(recording, max_occlusion=-1.0)
    with pytest.raises(ValueError, match="no people to track"):
        score_tracking(run(HALL.replace(crowd=None, duration=1.0)))
    with pytest.raises(TypeError, match="scenario must be a Scenario"):
        score_scenario(recording)
    with pytest.raises(ValueError, match="no crowd"):
        score_scenario(HALL.replace(crowd=None))


def test_the_scored_area(recording, report):
    # Everywhere: every person with a measured beam is VISIBLE, wherever they are.
    every = score_tracking(recording, params=SHORT, area=None)
    assert every.area is None
    seen = every.truth["leg_beams"].sum(axis=1) > 0
    np.testing.assert_array_equal(seen, every.truth["status"] == VISIBLE)
    assert every.mot["coast"].num_objects > report.mot["coast"].num_objects
    # A box round the sensor's half of the hall scores fewer people still.
    box = score_tracking(recording, params=SHORT, area=(0.0, 0.0, 10.0, 15.0))
    assert box.area == (0.0, 0.0, 10.0, 15.0)
    assert box.mot["coast"].num_objects < report.mot["coast"].num_objects
    assert np.all(box.truth["centre"][box.truth["status"] == VISIBLE][:, 0] <= 10.0)
    for bad in ("floor", (0.0, 0.0, 10.0), (5.0, 0.0, 1.0, 1.0), (0, 0, math.inf, 1), 3.0):
        with pytest.raises(ValueError, match="area must be"):
            score_tracking(recording, params=SHORT, area=bad)


def test_oracle_legs_score_the_tracker_alone(recording, report):
    exact = score_tracking(recording, params=SHORT, oracle_legs=0.0)
    assert exact.oracle_legs == 0.0 and report.oracle_legs is None
    assert "true legs (noise 0 m) instead of the leg detector" in exact.format_table()
    # The detections are the visible legs themselves: all found, where they are (but for
    # the odd detection that the ranking gives to a neighbouring leg first).
    for d in exact.leg_detection.values():
        assert d.recall == 1.0
        assert d.mean_error < 1e-3
    assert exact.leg_detection[0.3].n_ground_truth == report.leg_detection[0.3].n_ground_truth
    # Seeded noise: the same figures while simulating as from the recording.
    noisy = score_tracking(recording, params=SHORT, oracle_legs=0.04)
    assert 0.0 < noisy.leg_detection[0.3].mean_error < 0.1
    assert score_scenario(HALL, params=SHORT, oracle_legs=0.04).mot == noisy.mot
    with pytest.raises(ValueError, match="oracle_legs must be a noise sigma >= 0"):
        score_tracking(recording, oracle_legs=-0.1)
    with pytest.raises(TypeError, match="oracle_legs must be a real number or None"):
        score_scenario(HALL, oracle_legs="0.1")

    class Mine:
        def update(self, scan):
            return []

    with pytest.raises(ValueError, match="a tracker of your own has none"):
        score_tracking(recording, tracker=Mine(), oracle_legs=0.0)
