"""Tracker on synthetic trajectories: constant velocity, crossing targets, occlusion gaps."""

import math

import numpy as np
import pytest

from processing.metrics import evaluate_mot
from processing.people import (
    PairingParams,
    PeopleTracker,
    PersonDetections,
    TrackerParams,
    pair_legs,
)
from processing.people.tracker import Track

DT = 0.1


def run(truth, *, noise=0.03, seed=0, drop=None, clutter=0, params=None, tracker=None):
    """truth: (F, P, 2) positions (nan = absent). Returns MOT metrics and the last tracks."""
    rng = np.random.default_rng(seed)
    tr = PeopleTracker(params) if tracker is None else tracker
    frames = []
    tracks = []
    for f in range(truth.shape[0]):
        present = ~np.isnan(truth[f, :, 0])
        ids = np.flatnonzero(present)
        seen = [i for i in ids if drop is None or not drop(f, i)]
        z = truth[f, seen] + noise * rng.standard_normal((len(seen), 2))
        if clutter:
            z = np.vstack((z, rng.uniform(-10, 10, (clutter, 2))))
        tracks = tr.update(PersonDetections.from_positions(z), f * DT)
        conf = [t for t in tracks if t.confirmed]
        frames.append((ids.tolist(), truth[f, ids], [t.id for t in conf],
                       np.array([t.position for t in conf]).reshape(-1, 2)))  # fmt: skip
    return evaluate_mot(frames), tracks


def line(start, velocity, n):
    return np.asarray(start) + DT * np.arange(n)[:, None] * np.asarray(velocity)


def test_constant_velocity_target_is_tracked_with_its_velocity():
    truth = line([0.0, 0.0], [1.2, -0.4], 60)[:, None, :]
    m, tracks = run(truth)
    assert m.num_switches == 0 and m.num_false_positives == 0
    assert m.num_misses == 2  # the two frames before confirmation (3 of 5)
    assert m.mota > 0.95 and m.motp < 0.05
    (t,) = tracks
    assert isinstance(t, Track) and t.confirmed and t.id == 1 and t.age == 60
    np.testing.assert_allclose(t.velocity, [1.2, -0.4], atol=0.15)
    assert t.covariance.shape == (4, 4) and np.allclose(t.covariance, t.covariance.T)
    with pytest.raises(ValueError):
        t.position[0] = 1.0


def test_crossing_targets_keep_their_identities():
    n = 80
    a = line([0.0, -4.0], [0.0, 1.0], n)  # walks north
    b = line([-4.0, 0.0], [1.0, 0.0], n)  # walks east: they cross at t = 4 s
    c = line([4.0, 4.0], [-0.7, -0.7], n)  # crosses both diagonally
    truth = np.stack((a, b, c), axis=1)
    for seed in range(3):
        m, _ = run(truth, seed=seed)
        assert m.num_switches == 0, seed
        assert m.mota > 0.95 and m.idf1 > 0.95


def test_occlusion_gap_keeps_the_track_and_its_id():
    truth = line([0.0, 0.0], [1.0, 0.5], 60)[:, None, :]
    gap = set(range(25, 33))  # 8 frames occluded (0.8 s)
    m, tracks = run(truth, drop=lambda f, i: f in gap)
    assert m.num_switches == 0 and m.num_fragmentations == 0
    assert [t.id for t in tracks] == [1]
    assert m.idf1 > 0.95


def test_a_gap_longer_than_max_misses_ends_the_track():
    truth = line([0.0, 0.0], [1.0, 0.0], 60)[:, None, :]
    gap = set(range(20, 40))
    m, tracks = run(truth, drop=lambda f, i: f in gap, params=TrackerParams(max_misses=5))
    assert [t.id for t in tracks] == [2]
    assert m.num_switches == 1  # the new track is a new identity


def test_a_track_found_again_within_relink_time_keeps_its_id():
    truth = line([0.0, 0.0], [1.0, 0.0], 60)[:, None, :]
    gap = set(range(20, 35))  # 1.5 s without a detection: the track is deleted
    params = TrackerParams(max_misses=5, relink_time=3.0)
    m, tracks = run(truth, drop=lambda f, i: f in gap, params=params)
    assert [t.id for t in tracks] == [1]
    assert m.num_switches == 0 and m.num_fragmentations == 1
    # Somebody appearing elsewhere is no continuation: a new id.
    away = np.full((10, 2), np.nan)  # gone long enough for the first track to be deleted
    truth2 = np.concatenate((truth[:20, 0], away, line([5.0, 6.0], [1.0, 0.0], 30)))[:, None]
    _, tracks = run(truth2, params=params)
    assert [t.id for t in tracks] == [2]
    with pytest.raises(ValueError, match="relink_time"):
        TrackerParams(relink_time=-1.0)


def test_a_relink_must_lie_within_relink_max_jump_of_the_prediction():
    """After 2 s of coasting the gate of a loose track spans metres; somebody appearing 2 m
    beside the prediction is another person when ``relink_max_jump`` says so."""
    before = line([0.0, 0.0], [1.0, 0.0], 20)
    after = line([4.0, 2.0], [1.0, 0.0], 30)  # the prediction is at (4, 0) at frame 40
    truth = np.concatenate((before, np.full((20, 2), np.nan), after))[:, None]
    ids = {}
    for jump in (None, 1.0):
        params = TrackerParams(max_misses=5, relink_time=3.0, accel_noise=3.0,
                               relink_max_jump=jump)  # fmt: skip
        _, tracks = run(truth, params=params)
        ids[jump] = [t.id for t in tracks]
    assert ids == {None: [1], 1.0: [2]}
    with pytest.raises(ValueError, match="relink_max_jump"):
        TrackerParams(relink_max_jump=0.0)


def test_clutter_does_not_confirm_tracks():
    truth = line([0.0, 0.0], [0.8, 0.0], 50)[:, None, :]
    m, _ = run(truth, clutter=3, seed=1)
    assert m.num_false_positives < 10 and m.num_switches == 0


def test_m_of_n_confirmation_and_tentative_deletion():
    tr = PeopleTracker(TrackerParams(confirm_hits=3, confirm_window=5))
    one = PersonDetections.from_positions([[1.0, 1.0]])
    none = PersonDetections.from_positions(np.empty((0, 2)))
    assert [t.confirmed for t in tr.update(one, 0.0)] == [False]
    assert [t.confirmed for t in tr.update(none, 0.1)] == [False]
    assert [t.confirmed for t in tr.update(one, 0.2)] == [False]
    tracks = tr.update(one, 0.3)
    assert [(t.confirmed, t.hits, t.age) for t in tracks] == [(True, 3, 4)]
    tr.reset()
    tr.update(one, 0.0)
    for k in range(1, 5):
        tracks = tr.update(none, 0.1 * k)
    assert tracks == []  # failed to confirm within the window
    assert tr.stamp == pytest.approx(0.4)


def test_a_track_is_deleted_when_its_covariance_grows_too_large():
    tr = PeopleTracker(TrackerParams(max_misses=1000, max_position_sigma=0.5, confirm_hits=1))
    tr.update([[0.0, 0.0]], 0.0)
    none = np.empty((0, 2))
    alive = 0
    for k in range(1, 100):
        if not tr.update(none, 0.1 * k):
            break
        alive = k
    assert 3 < alive < 99


def test_leg_sub_states_follow_each_leg():
    # a person walking along x; legs alternate ahead and behind, 0.2 m apart sideways
    tr = PeopleTracker()
    truth = []
    for k in range(40):
        t = DT * k
        c = np.array([1.0 * t, 2.0])
        s = 0.2 * math.sin(2 * math.pi * t)
        legs = np.array([c + np.array([s, 0.1]), c - np.array([s, 0.1])])
        order = legs if k % 2 else legs[::-1]  # detections come in either order
        if k % 7 == 3:
            order = order[:1]  # sometimes one leg is occluded
        det = pair_legs(order, PairingParams())
        tracks = tr.update(det, t)
        truth.append(legs)
    (track,) = tracks
    legs = truth[-1]
    d_straight = np.hypot(*(track.legs - legs).T).max()
    d_swapped = np.hypot(*(track.legs - legs[::-1]).T).max()
    assert min(d_straight, d_swapped) < 0.1
    assert np.all(np.isfinite(track.leg_sigma)) and np.all(track.leg_sigma < 0.1)


def test_same_input_gives_identical_tracks():
    truth = np.stack((line([0, 0], [1, 0], 30), line([0, 3], [1, -0.2], 30)), axis=1)
    _, a = run(truth, seed=7)
    _, b = run(truth, seed=7)
    assert [t.id for t in a] == [t.id for t in b]
    for ta, tb in zip(a, b, strict=True):
        assert np.array_equal(ta.position, tb.position)
        assert np.array_equal(ta.covariance, tb.covariance)


def test_validation():
    tr = PeopleTracker()
    tr.update([[0.0, 0.0]], 1.0)
    with pytest.raises(ValueError, match="stamp must not go back in time"):
        tr.update([[0.0, 0.0]], 0.5)
    with pytest.raises(ValueError, match="stamp must be finite"):
        tr.update([[0.0, 0.0]], math.nan)
    with pytest.raises(ValueError, match=r"positions must have shape \(N, 2\)"):
        tr.update([[0.0, 0.0, 0.0]], 2.0)
    with pytest.raises(ValueError, match="confirm_hits must be <= confirm_window"):
        TrackerParams(confirm_hits=6)
    with pytest.raises(ValueError, match=r"gate_probability must be in \(0.0, 1.0\)"):
        TrackerParams(gate_probability=1.0)
    with pytest.raises(TypeError, match="params must be a TrackerParams"):
        PeopleTracker(PairingParams())
    assert math.isclose(TrackerParams(gate_probability=0.95).gate, 5.991464547107979)


def test_tracks_are_ordered_by_id_after_a_relink():
    params = TrackerParams(max_misses=5, relink_time=3.0)
    tr = PeopleTracker(params)
    a = line([0.0, 0.0], [1.0, 0.0], 60)
    b = line([0.0, 5.0], [1.0, 0.0], 60)
    for f in range(60):
        # a is lost from frame 20 to 34 and found again (relinked, id 1) after b (id 2) started
        z = [b[f]] if f >= 10 else []
        if not 20 <= f < 35:
            z.append(a[f])
        tracks = tr.update(PersonDetections.from_positions(np.array(z).reshape(-1, 2)), f * DT)
    assert [t.id for t in tracks] == [1, 2]
    assert tracks[0].position[1] < 1.0  # id 1 is a's track again
