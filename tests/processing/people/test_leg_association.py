"""Leg-level association (`PeopleTracker.update_legs`) and the foreground/legs options it
was introduced with: mixed pixels at depth edges, rarely returning surfaces, shadow points."""

import numpy as np
import pytest

from processing.metrics import evaluate_mot
from processing.people import (
    BackgroundModel,
    BackgroundParams,
    LegDetections,
    PairingParams,
    PeopleTracker,
    PipelineParams,
    StationaryPipeline,
    TrackerParams,
    pair_legs,
)
from processing.types import Scan

DT = 1.0 / 15.0


def side_by_side(n=90, gap=0.5, speed=1.2, step=0.9):
    """Two people walking along +x, ``gap`` apart in y, in step: (F, 2, 2) centres and
    (F, 4, 2) legs. Each foot stands while the other swings, so the feet are up to ``step``
    apart along x and 0.1 m either side of the walking line."""
    t = DT * np.arange(n)
    x = speed * t
    phase = (x / step) % 1.0  # 0..1 over one step
    s = step * (np.abs(phase - 0.5) - 0.25)  # front-back offset of leg 0, +-step/4
    centres = np.stack([np.stack([x, np.zeros(n)], 1), np.stack([x, np.full(n, gap)], 1)], 1)
    legs = np.empty((n, 4, 2))
    for p in range(2):
        y = centres[:, p, 1]
        legs[:, 2 * p] = np.stack([x + 2 * s, y + 0.1], 1)
        legs[:, 2 * p + 1] = np.stack([x - 2 * s, y - 0.1], 1)
    return centres, legs


def mot(centres, track_frames):
    frames = []
    for f, tracks in enumerate(track_frames):
        conf = [t for t in tracks if t.confirmed]
        ids = [0] if f < 10 else [0, 1]
        frames.append((ids, centres[f, : len(ids)], [t.id for t in conf],
                       np.array([t.position for t in conf]).reshape(-1, 2)))  # fmt: skip
    return evaluate_mot(frames)


def test_two_people_side_by_side_keep_their_own_legs():
    centres, legs = side_by_side()
    pairing = PairingParams(max_pair_distance=0.9)
    paired = pair_legs(legs[0], pairing)
    # Greedy pairing takes the two front feet (0.6 m) before a person's own feet (0.8 m).
    assert sorted(map(sorted, paired.leg_index.tolist())) == [[0, 2], [1, 3]]
    rng = np.random.default_rng(0)
    hall = TrackerParams(accel_noise=0.3, measurement_sigma=0.12, single_leg_sigma=0.3,
                         spawn_min_distance=0.7, confirm_hits=4, confirm_window=6)
    by_legs, by_people = PeopleTracker(hall), PeopleTracker(hall)
    out_legs, out_people = [], []
    for f in range(legs.shape[0]):
        # The second person is seen from the tenth scan on (else both tracks would start
        # from the greedy pairing of the first scan).
        z = legs[f, : 2 if f < 10 else 4] + 0.01 * rng.standard_normal((2 if f < 10 else 4, 2))
        out_legs.append(by_legs.update_legs(z, f * DT, pairing))
        out_people.append(by_people.update(pair_legs(z, pairing), f * DT))
    m_legs, m_people = mot(centres, out_legs), mot(centres, out_people)
    assert m_legs.num_switches == 0 and m_legs.num_false_positives == 0
    assert m_legs.motp < 0.03  # the paired detections put the tracks between the people
    assert m_people.motp > 0.2
    final = [t for t in out_legs[-1] if t.confirmed]
    assert sorted(round(float(t.position[1]), 1) for t in final) == [0.0, 0.5]


def test_one_point_legs_feed_tracks_but_do_not_start_them():
    params = TrackerParams(spawn_min_points=2)

    def legs(xy, points):
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        n = xy.shape[0]
        e = np.zeros(n)
        return LegDetections(xy, np.arange(n), np.asarray(points), e + 0.1, e, e + 1.0)

    tr = PeopleTracker(params)
    assert tr.update_legs(legs([[5.0, 5.0]], [1]), 0.0) == []
    for k in range(6):
        x = 0.1 * k
        tracks = tr.update_legs(legs([[x + 0.2, 0.0], [x - 0.2, 0.0]], [3, 3]), 0.1 + 0.1 * k)
    (t,) = tracks
    assert t.confirmed
    # Now only one-point legs: they update the track, and a far one starts nothing.
    tracks = tr.update_legs(legs([[0.75, 0.05], [9.0, 9.0]], [1, 1]), 0.8)
    assert [u.id for u in tracks] == [t.id] and tracks[0].misses == 0


def test_update_legs_bad_input():
    tr = PeopleTracker()
    with pytest.raises(TypeError, match="pairing must be a PairingParams"):
        tr.update_legs([[0.0, 0.0]], 0.0, pairing=0.9)
    with pytest.raises(ValueError, match=r"scores must have shape \(2,\)"):
        tr.update_legs([[0.0, 0.0], [1.0, 0.0]], 0.0, scores=[1.0])
    tr.update_legs([[0.0, 0.0]], 1.0)
    with pytest.raises(ValueError, match="stamp must not go back"):
        tr.update_legs([[0.0, 0.0]], 0.5)
    assert tr.update_legs(np.empty((0, 2)), 1.1)[0].misses == 1
    for name in ("leg_offset_along", "leg_offset_across", "walking_speed"):
        with pytest.raises(ValueError, match=name):
            TrackerParams(**{name: 0.0})
    with pytest.raises(ValueError, match="spawn_min_points"):
        TrackerParams(spawn_min_points=0)


# -- background: depth edges and rarely returning surfaces ----------------------------------

N = 60
ANGLES = np.linspace(-0.6, 0.6, N)


def scan(r, t=0.0):
    return Scan(np.asarray(r, dtype=float), ANGLES, stamp=t, range_max=20.0)


def test_edge_beams_keep_mixed_pixels_at_a_depth_edge_out_of_the_foreground():
    base = np.where(np.arange(N) < 30, 3.0, 8.0)  # a pillar edge between beams 29 and 30
    rng = np.random.default_rng(2)
    models = {}
    for k in (0, 1):
        bg = BackgroundModel(BackgroundParams(train_scans=20, edge_beams=k))
        for i in range(20):
            bg.train(scan(base + 0.01 * rng.standard_normal(N), 0.1 * i))
        models[k] = bg
    r = base.copy()
    r[30] = 5.5  # the edge beam's footprint straddles both surfaces
    r[45] = 5.0  # a leg in front of the far wall
    assert np.flatnonzero(models[0].foreground(scan(r, 3.0))).tolist() == [30, 45]
    assert np.flatnonzero(models[1].foreground(scan(r, 3.0))).tolist() == [45]


def test_a_surface_returning_in_a_few_scans_can_be_background():
    rng = np.random.default_rng(3)
    frames = []
    for _ in range(100):
        r = np.full(N, 4.0)
        r[40:50] = np.where(rng.random(10) < 0.08, 12.0 + 0.01 * rng.standard_normal(10),
                            np.inf)  # glass at 12 m, returning in 8 % of the scans
        frames.append(r)
    fg = {}
    for frac in (1.0, 0.03):
        bg = BackgroundModel(BackgroundParams(train_scans=100, min_return_fraction=frac))
        for i, r in enumerate(frames):
            bg.train(scan(r, 0.1 * i))
        probe = np.full(N, 4.0)
        probe[40:50] = 12.0
        probe[45] = 6.0  # somebody in front of the glass
        fg[frac] = np.flatnonzero(bg.foreground(scan(probe, 20.0))).tolist()
    assert fg[1.0] == list(range(40, 50))
    assert fg[0.03] == [45]
    with pytest.raises(ValueError, match="min_return_fraction"):
        BackgroundParams(min_return_fraction=0.0)
    # The glass returns all through the training span: still background with a span rule.
    bg = BackgroundModel(BackgroundParams(train_scans=100, min_return_fraction=0.03,
                                          min_return_span=0.5))  # fmt: skip
    for i, r in enumerate(frames):
        bg.train(scan(r, 0.1 * i))
    assert np.isfinite(bg.mu[40:50]).all()


def test_a_passer_by_on_a_beam_that_sees_nothing_is_no_background():
    """Returns a few scans in a row, where the beam otherwise sees nothing, are a passer-by:
    with ``min_return_span`` they do not become a "ghost" background hiding people there,
    and a glass pane behind them that returns now and then all through the span is the
    background even when the passer-by returned more often."""
    frames = []
    for i in range(100):
        r = np.full(N, 4.0)
        r[40:50] = np.inf  # a door: nothing within range beyond it
        r[50:60] = 12.0 if i % 12 == 5 else np.inf  # a glass pane at 12 m, in 8 of the scans
        if 30 <= i < 40:  # somebody walks through the door and past the glass for 10 scans
            r[44:47] = r[54:57] = 8.0 + 0.005 * i
        frames.append(r)
    mu = {}
    for span in (0.0, 0.5):
        bg = BackgroundModel(BackgroundParams(train_scans=100, min_return_fraction=0.03,
                                              min_return_span=span))  # fmt: skip
        for i, r in enumerate(frames):
            bg.train(scan(r, 0.1 * i))
        mu[span] = bg.mu
        probe = np.full(N, 4.0)
        probe[40:50] = np.inf
        probe[50:60] = 12.0
        probe[45] = probe[55] = 10.0  # the next person, in the door and before the glass
        fg = np.flatnonzero(bg.foreground(scan(probe, 20.0))).tolist()
        assert fg == ([] if span == 0.0 else [45, 55])
    assert np.allclose(mu[0.0][[44, 45, 46, 54, 55, 56]], 8.17, atol=0.03)  # the ghosts
    assert np.isinf(mu[0.5][40:50]).all()
    assert np.allclose(mu[0.5][50:60], 12.0, atol=0.05)
    for bad in (-0.1, 1.5):
        with pytest.raises(ValueError, match="min_return_span"):
            BackgroundParams(min_return_span=bad)
    with pytest.raises(ValueError, match="edge_beams"):
        BackgroundParams(edge_beams=-1)


# -- pipeline: shadow points and leg association --------------------------------------------


def test_shadow_points_behind_a_leg_are_dropped():
    wall = np.full(N, 6.0)
    params = {k: PipelineParams(background=BackgroundParams(train_scans=3), drop_shadows=k)
              for k in (False, True)}  # fmt: skip
    fg = {}
    for k, p in params.items():
        pipe = StationaryPipeline(p)
        for i in range(3):
            pipe.update(scan(wall, 0.1 * i))
        r = wall.copy()
        r[20:24] = 2.0  # a leg
        r[24] = 4.0  # the mixed pixel at its edge, between the leg and the wall
        r[40] = 3.0  # a lone reading with no nearer neighbour: kept
        fg[k] = np.flatnonzero(pipe.update(scan(r, 0.5)).foreground).tolist()
    assert fg[False] == [20, 21, 22, 23, 24, 40]
    assert fg[True] == [20, 21, 22, 23, 40]
    for name in ("leg_association", "drop_shadows"):
        with pytest.raises(TypeError, match=name):
            PipelineParams(**{name: 1})


def test_pipeline_with_leg_association_tracks_a_walker():
    wall = np.full(N, 6.0)
    pipe = StationaryPipeline(PipelineParams(background=BackgroundParams(train_scans=3),
                                             leg_association=True))  # fmt: skip
    for i in range(3):
        pipe.update(scan(wall, 0.1 * i))
    for k in range(12):
        r = wall.copy()
        lo = 10 + k
        r[lo:lo + 3] = 2.0
        r[lo + 6:lo + 9] = 2.05
        out = pipe.update(scan(r, 0.3 + 0.1 * k))
    assert len(out.people) == 1 and out.people.n_legs.tolist() == [2]
    assert len(out.confirmed) == 1


@pytest.mark.parametrize("first", [False, True])
def test_confirmed_tracks_take_their_legs_first(first):
    params = TrackerParams(confirm_hits=3, confirm_window=4, spawn_min_distance=0.3,
                           confirmed_first=first)
    tr = PeopleTracker(params)
    for k in range(4):  # a person standing at the origin: a confirmed track
        tracks = tr.update_legs([[0.0, 0.1], [0.0, -0.1]], 0.1 * k)
    # Someone arrives 0.6 m away and is seen with both legs once: a tentative track.
    tracks = tr.update_legs([[0.0, 0.1], [0.0, -0.1], [0.6, 0.1], [0.6, -0.1]], 0.4)
    assert [t.confirmed for t in tracks] == [True, False]
    # Next scan: the person's left leg is hidden, a leg between them is nearer the newcomer.
    tracks = tr.update_legs([[0.0, -0.1], [0.4, 0.1], [0.6, -0.1]], 0.5)
    old, new = tracks
    assert old.misses == new.misses == 0
    # The leg at x = 0.4 pulled the tracks; by default it goes to the newcomer (cheaper),
    # with confirmed_first to the confirmed track, which can take two legs.
    if first:
        assert old.position[0] > 0.1 and new.position[0] > 0.55
    else:
        assert old.position[0] < 0.05 and new.position[0] < 0.6
