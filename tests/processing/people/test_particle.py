"""The particle-filter tracker: against the Kalman tracker (the optimum of its linear model),
on crossing targets, reproducible, and in the pipeline."""

import numpy as np
import pytest

from processing.people import (
    BackgroundParams,
    ParticleTracker,
    PeopleTracker,
    PersonDetections,
    PipelineParams,
    StationaryPipeline,
    TrackerParams,
)
from tests.processing.people._scenes import Walker, make_scan
from tests.processing.people.test_tracker import DT, line, run


def test_many_particles_agree_with_the_kalman_filter():
    # Linear motion, Gaussian noise: the Kalman filter is the exact posterior, so the
    # particles' mean and covariance must come close to it.
    rng = np.random.default_rng(3)
    truth = line([0.0, 0.0], [1.0, 0.5], 40)
    z = truth + 0.05 * rng.standard_normal(truth.shape)
    for seed in range(3):
        kf, pf = PeopleTracker(), ParticleTracker(n_particles=4000, rng=seed)
        gaps = []
        for k in range(40):
            (a,) = kf.update(PersonDetections.from_positions(z[k : k + 1]), DT * k)
            (b,) = pf.update(PersonDetections.from_positions(z[k : k + 1]), DT * k)
            gaps.append(np.hypot(*(a.position - b.position)))
        assert max(gaps) < 0.03 and np.median(gaps) < 0.01, seed
        np.testing.assert_allclose(b.velocity, a.velocity, atol=0.1)
        sa, sb = np.sqrt(np.diag(a.covariance)), np.sqrt(np.diag(b.covariance))
        np.testing.assert_allclose(sb, sa, rtol=0.15)
    assert pf.particles().shape == (1, 4000, 4) and not pf.particles().flags.writeable


def test_crossing_targets_keep_their_identities():
    n = 80
    truth = np.stack((line([0.0, -4.0], [0.0, 1.0], n), line([-4.0, 0.0], [1.0, 0.0], n),
                      line([4.0, 4.0], [-0.7, -0.7], n)), axis=1)  # fmt: skip
    for seed in range(3):
        m, tracks = run(truth, seed=seed, tracker=ParticleTracker(rng=seed))
        assert m.num_switches == 0, seed
        assert m.mota > 0.95 and m.idf1 > 0.95 and m.motp < 0.06
        assert len(tracks) == 3


def test_deleted_tracks_take_their_particles_with_them():
    truth = line([0.0, 0.0], [1.0, 0.0], 60)[:, None, :]
    gap = set(range(20, 40))
    tr = ParticleTracker(TrackerParams(max_misses=5), n_particles=50)
    m, tracks = run(truth, drop=lambda f, i: f in gap, tracker=tr)
    assert [t.id for t in tracks] == [2] and m.num_switches == 1
    assert tr.particles().shape == (1, 50, 4)
    tr.reset()
    assert tr.tracks() == [] and tr.particles().shape == (0, 50, 4)


def test_the_same_seed_gives_the_same_tracks():
    truth = line([0.0, 0.0], [0.8, 0.3], 30)[:, None, :]
    runs = [run(truth, tracker=ParticleTracker(rng=seed))[1] for seed in (5, 5, 6)]
    a, b, c = (r[0].position for r in runs)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_in_the_pipeline():
    w = Walker((6.0, 1.0), (0.0, -0.8))
    pf = ParticleTracker(rng=1)
    pipe = StationaryPipeline(PipelineParams(background=BackgroundParams(train_scans=5)),
                              tracker=pf)  # fmt: skip
    assert pipe.tracker is pf
    for k in range(40):
        out = pipe.update(make_scan(DT * k, w.legs(DT * k) if k >= 5 else np.empty((0, 2))))
    (t,) = out.confirmed
    assert np.hypot(*(t.position - w.centre(DT * 39))) < 0.15
    assert np.all(np.isfinite(t.legs))  # the leg sub-states come with it
    with pytest.raises(TypeError, match="tracker must be a PeopleTracker"):
        StationaryPipeline(tracker=object())


def test_validation():
    with pytest.raises(ValueError, match="n_particles must be >= 2"):
        ParticleTracker(n_particles=1)
    with pytest.raises(TypeError, match="rng must be a numpy.random.Generator, an int or None"):
        ParticleTracker(rng=0.5)
    with pytest.raises(TypeError, match="params must be a TrackerParams"):
        ParticleTracker(PipelineParams())
    assert ParticleTracker(rng=np.random.default_rng(2)).n_particles == 300
