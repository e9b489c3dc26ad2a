"""Statistical tests of the noise stages: each produces the distribution its parameters say.

Fixed seeds make every test deterministic; bounds are 99.9 % binomial intervals or KS tests
at a 1e-3 level, so a correct model fails them with probability of order 1e-3 for a seed
chosen blindly (and never for the fixed seeds used here).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from sim.errors import ScenarioError
from sim.noise import (
    STAGE_TYPES,
    AngularJitter,
    BeamMixture,
    BlindZone,
    Corruption,
    Dropout,
    GaussianRange,
    MixedPixels,
    NoiseSpec,
    Quantization,
    corrupt_ranges,
    detection_probability,
    received_power,
)

RMAX = 30.0
ALPHA = 1e-3


@pytest.fixture(scope="module", autouse=True)
def _warm_kernels():
    spec = NoiseSpec((BeamMixture(0.9, 0.05, 0.03, 0.02), Dropout(), GaussianRange(),
                      Quantization(0.01), BlindZone()), legacy=True)
    corrupt_ranges([1.0, np.inf], spec, np.random.default_rng(0), range_max=RMAX,
                   range_min=0.1)


def _binom_ok(count: int, n: int, p: float, conf: float = 0.999) -> bool:
    lo, hi = stats.binom.interval(conf, n, p)
    return lo <= count <= hi


def _run(truth, stages, seed=1, legacy=False, **kw):
    noise = NoiseSpec(tuple(stages), legacy=legacy)
    return corrupt_ranges(truth, noise, np.random.default_rng(seed), range_max=RMAX, **kw)


# ------------------------------------------------------------------ Gaussian range noise


def test_gaussian_residuals_are_normal_with_sigma_a_plus_b_r():
    rng = np.random.default_rng(11)
    truth = rng.uniform(0.5, 25.0, 40_000)
    stage = GaussianRange(a=0.01, b=0.002)
    out = _run(truth, [stage], seed=5)
    z = (out.ranges - truth) / stage.sigma(truth)
    assert stats.kstest(z, "norm").pvalue > ALPHA
    # A standard deviation, not a variance: unit spread after dividing by a + b r.
    assert abs(np.std(z) - 1.0) < 0.02
    assert np.all(out.corruption == Corruption.NOISE)


def test_gaussian_with_b_only_scales_with_range():
    truth = np.repeat([1.0, 10.0], 20_000)
    out = _run(truth, [GaussianRange(a=0.0, b=0.01)], seed=3)
    s_near = np.std(out.ranges[:20_000] - 1.0)
    s_far = np.std(out.ranges[20_000:] - 10.0)
    assert s_near == pytest.approx(0.01, rel=0.03)
    assert s_far == pytest.approx(0.1, rel=0.03)


def test_gaussian_sigma_method():
    g = GaussianRange(0.01, 0.001)
    assert g.sigma(10.0) == pytest.approx(0.02)
    assert g.sigma(np.array([0.0, 20.0])).tolist() == pytest.approx([0.01, 0.03])


def test_no_return_stays_no_return_under_gaussian_noise():
    out = _run(np.full(100, np.inf), [GaussianRange(0.05)])
    assert np.all(np.isposinf(out.ranges))
    assert np.all(out.corruption == Corruption.CLEAN)


def test_noise_beyond_range_max_reads_as_no_return():
    out = _run(np.full(2000, RMAX - 1e-3), [GaussianRange(0.05)], seed=2)
    over = np.isposinf(out.ranges)
    assert 0.3 < over.mean() < 0.7
    assert np.all(out.ranges[~over] <= RMAX)


# ------------------------------------------------------------------ quantisation


def test_quantization_rounds_to_multiples_of_the_step_uniformly():
    rng = np.random.default_rng(4)
    truth = rng.uniform(0.5, 20.0, 20_000)
    step = 0.01
    out = _run(truth, [Quantization(step)])
    q = out.ranges / step
    assert np.allclose(q, np.round(q), atol=1e-6, rtol=0)
    err = out.ranges - truth
    assert np.all(np.abs(err) <= step / 2 + 1e-12)
    assert stats.kstest(err, "uniform", args=(-step / 2, step)).pvalue > ALPHA
    assert np.all(out.corruption[err != 0] == Corruption.NOISE)


def test_quantization_defaults_to_the_sensor_resolution():
    out = _run([1.2344, 2.0], [Quantization()], range_resolution=0.001)
    assert out.ranges.tolist() == pytest.approx([1.234, 2.0], abs=1e-12)
    assert out.corruption.tolist() == [Corruption.NOISE, Corruption.CLEAN]


def test_quantization_without_any_step_is_an_error():
    with pytest.raises(ValueError, match="Quantization.step is None"):
        _run([1.0], [Quantization()])


def test_quantization_after_gaussian_noise():
    truth = np.full(5000, 3.0)
    out = _run(truth, [GaussianRange(0.02), Quantization(0.01)])
    q = out.ranges / 0.01
    assert np.allclose(q, np.round(q), atol=1e-6, rtol=0)
    assert np.std(out.ranges) == pytest.approx(math.sqrt(0.02**2 + 0.01**2 / 12), rel=0.05)


# ------------------------------------------------------------------ beam mixture


MIX = BeamMixture(z_hit=0.7, z_short=0.1, z_max=0.12, z_rand=0.08, lambda_short=0.8)


def test_mixture_fractions_within_binomial_bounds():
    n = 50_000
    out = _run(np.full(n, 10.0), [MIX], seed=21)
    counts = np.bincount(out.corruption, minlength=8)
    assert counts[Corruption.CLEAN] + counts[Corruption.NOISE] == counts[Corruption.CLEAN]
    for code, p in ((Corruption.CLEAN, MIX.z_hit), (Corruption.SHORT, MIX.z_short),
                    (Corruption.MAX, MIX.z_max), (Corruption.RANDOM, MIX.z_rand)):
        assert _binom_ok(int(counts[code]), n, p), (code, counts[code])


def test_short_readings_follow_the_truncated_exponential():
    n, z_star, lam = 60_000, 5.0, 0.8
    out = _run(np.full(n, z_star), [MIX], seed=8)
    short = out.ranges[out.corruption == Corruption.SHORT]
    assert short.size > 4000
    assert np.all((short >= 0) & (short < z_star))

    def cdf(z):
        return (1.0 - np.exp(-lam * z)) / (1.0 - np.exp(-lam * z_star))

    assert stats.kstest(short, cdf).pvalue > ALPHA


def test_short_readings_without_a_true_return_are_truncated_at_range_max():
    out = _run(np.full(40_000, np.inf), [BeamMixture(0.0, 1.0, 0.0, 0.0, lambda_short=0.1)],
               seed=9)
    assert np.all(out.corruption == Corruption.SHORT)
    assert np.all(out.ranges < RMAX)

    def cdf(z):
        return (1.0 - np.exp(-0.1 * z)) / (1.0 - np.exp(-0.1 * RMAX))

    assert stats.kstest(out.ranges, cdf).pvalue > ALPHA


def test_random_readings_are_uniform_on_zero_to_range_max():
    out = _run(np.full(40_000, 7.0), [MIX], seed=12)
    rand = out.ranges[out.corruption == Corruption.RANDOM]
    assert rand.size > 2500
    assert np.all((rand >= 0) & (rand < RMAX))
    assert stats.kstest(rand, "uniform", args=(0.0, RMAX)).pvalue > ALPHA


def test_max_readings_are_no_return():
    out = _run(np.full(5000, 7.0), [MIX], seed=13)
    assert np.all(np.isposinf(out.ranges[out.corruption == Corruption.MAX]))
    legacy = _run(np.full(5000, 7.0), [MIX], seed=13, legacy=True)
    assert np.all(legacy.ranges[legacy.corruption == Corruption.MAX] == RMAX)


def test_hit_component_gets_the_range_noise_only():
    out = _run(np.full(20_000, 4.0), [MIX, GaussianRange(0.01)], seed=14)
    hit = out.corruption == Corruption.NOISE
    assert _binom_ok(int(hit.sum()), 20_000, MIX.z_hit)
    assert stats.kstest((out.ranges[hit] - 4.0) / 0.01, "norm").pvalue > ALPHA


# ------------------------------------------------------------------ dropout


DROP = Dropout(reference_reflectivity=0.1, reference_range=10.0, reference_probability=0.9,
               softness=0.3, incidence_exponent=1.0)


def test_dropout_reference_point_and_monotonicity():
    assert detection_probability([10.0], [0.0], [0.1], DROP)[0] == pytest.approx(0.9)
    r = np.linspace(1.0, 40.0, 50)
    p = detection_probability(r, np.zeros(50), np.full(50, 0.1), DROP)
    assert np.all(np.diff(p) < 0)  # farther: weaker echo
    inc = np.linspace(0.0, 1.5, 50)
    p = detection_probability(np.full(50, 10.0), inc, np.full(50, 0.3), DROP)
    assert np.all(np.diff(p) < 0)  # more grazing: weaker echo
    rho = np.linspace(0.02, 1.0, 50)
    p = detection_probability(np.full(50, 10.0), np.zeros(50), rho, DROP)
    assert np.all(np.diff(p) > 0)  # brighter: stronger echo
    edge = detection_probability([10.0, 10.0, np.inf, 0.0], [np.pi / 2, 0.0, 0.0, 0.0],
                                 [0.5, 0.0, 0.5, 0.5], DROP)
    assert edge.tolist() == pytest.approx([0.0, 0.0, 0.0, 1.0], abs=1e-30)


def test_dropout_rate_matches_the_model_probability():
    groups = [(5.0, 0.0, 0.05), (12.0, 0.0, 0.1), (15.0, 0.5, 0.3), (20.0, 1.2, 0.6),
              (8.0, 1.45, 0.2), (25.0, 0.0, 0.2)]
    m = 8000
    r = np.repeat([g[0] for g in groups], m)
    inc = np.repeat([g[1] for g in groups], m)
    rho = np.repeat([g[2] for g in groups], m)
    out = _run(r, [DROP], seed=31, incidence=inc, reflectivity=rho)
    p = detection_probability([g[0] for g in groups], [g[1] for g in groups],
                              [g[2] for g in groups], DROP)
    assert 0.05 < p.min() and p.max() < 0.99  # the groups span the transition
    for k in range(len(groups)):
        dropped = int(np.sum(out.corruption[k * m:(k + 1) * m] == Corruption.DROPOUT))
        assert _binom_ok(dropped, m, 1.0 - p[k]), (groups[k], dropped / m, 1 - p[k])
    assert np.all(np.isposinf(out.ranges[out.corruption == Corruption.DROPOUT]))


def test_dropout_as_nan_and_in_legacy_form():
    stage = Dropout(reference_reflectivity=0.1, reference_range=1.0, reading="nan")
    out = _run(np.full(200, 20.0), [stage], reflectivity=np.full(200, 0.1))
    assert np.all(out.corruption == Corruption.DROPOUT)
    assert np.all(np.isnan(out.ranges))
    legacy = _run(np.full(200, 20.0), [DROP], legacy=True, reflectivity=np.full(200, 0.001))
    assert np.all(legacy.ranges[legacy.corruption == Corruption.DROPOUT] == RMAX)


def test_dropout_uses_the_power_override():
    out = _run(np.full(1000, 5.0), [DROP], reflectivity=np.ones(1000),
               power=np.full(1000, 1e-12))
    assert np.all(out.corruption == Corruption.DROPOUT)
    out = _run(np.full(1000, 5.0), [DROP], reflectivity=np.ones(1000),
               power=np.full(1000, np.nan))
    assert np.all(out.corruption == Corruption.CLEAN)


def test_received_power_formula():
    p = received_power([2.0, 2.0, np.inf, 0.0], [0.0, np.pi / 3, 0.0, 0.0], [0.8, 0.8, 1, 1],
                       incidence_exponent=1.0)
    assert p.tolist() == pytest.approx([0.2, 0.1, 0.0, np.inf])
    p2 = received_power([2.0], [np.pi / 3], [0.8], incidence_exponent=2.0)
    assert p2[0] == pytest.approx(0.05)
    with pytest.raises(ValueError, match="incidence_exponent must be >= 0"):
        received_power([1.0], [0.0], [1.0], -1.0)


# ------------------------------------------------------------------ blind zone and forms


def test_blind_zone_reads_minus_inf():
    out = _run([0.05, 0.1, 0.5, np.inf], [BlindZone()], range_min=0.1)
    assert out.ranges.tolist() == [-np.inf, 0.1, 0.5, np.inf]
    assert out.corruption.tolist() == [7, 0, 0, 0]
    out = _run([0.05, 0.3], [BlindZone(range_min=0.5)], range_min=0.1)
    assert out.ranges.tolist() == [-np.inf, -np.inf]
    legacy = _run([0.05, 0.5, np.inf], [BlindZone()], range_min=0.1, legacy=True)
    assert legacy.ranges.tolist() == [RMAX, 0.5, RMAX]


def test_blind_zone_catches_readings_pushed_below_range_min():
    out = _run(np.full(4000, 0.2), [GaussianRange(0.05), BlindZone()], range_min=0.2, seed=4)
    low = out.ranges == -np.inf
    assert 0.4 < low.mean() < 0.6
    assert np.all(out.corruption[low] == Corruption.NOISE)
    assert np.all(out.ranges[~low] >= 0.2)


def test_without_blind_zone_readings_stay_non_negative():
    out = _run(np.full(4000, 0.01), [GaussianRange(0.05)], seed=4)
    assert np.all(out.ranges >= 0.0)


def test_rep117_and_legacy_forms():
    truth = [0.01, 1.0, np.inf]
    rep = _run(truth, [BlindZone()], range_min=0.1)
    assert rep.ranges.tolist() == [-np.inf, 1.0, np.inf]
    leg = _run(truth, [BlindZone()], range_min=0.1, legacy=True)
    assert leg.ranges.tolist() == [RMAX, 1.0, RMAX]
    assert not rep.ranges.flags.writeable and not rep.corruption.flags.writeable


def test_empty_noise_spec_is_exact():
    truth = np.array([0.5, 2.0, np.inf])
    out = corrupt_ranges(truth, NoiseSpec(), None, range_max=RMAX)
    assert out.ranges.tolist() == truth.tolist()
    assert out.corruption.tolist() == [0, 0, 0]


def test_mixed_flag_is_reported_and_noised():
    out = _run([2.0, 2.0], [GaussianRange(0.01)], ideal=[2.5, 2.0], mixed=[True, False])
    assert out.corruption.tolist() == [Corruption.MIXED, Corruption.NOISE]
    assert abs(out.ranges[0] - 2.5) < 0.1


# ------------------------------------------------------------------ reproducibility


FULL = NoiseSpec((MIX, DROP, GaussianRange(0.01, 0.001), Quantization(0.001), BlindZone()))


def test_same_seed_same_readings_different_seed_different():
    rng = np.random.default_rng(0)
    truth = rng.uniform(0.05, 35.0, 3000)
    truth[::10] = np.inf
    truth = np.where(truth > RMAX, np.inf, truth)
    kw = dict(range_max=RMAX, range_min=0.1, incidence=rng.uniform(0, 1.5, 3000),
              reflectivity=rng.uniform(0, 1, 3000))
    a = corrupt_ranges(truth, FULL, np.random.default_rng(42), **kw)
    b = corrupt_ranges(truth, FULL, np.random.default_rng(42), **kw)
    c = corrupt_ranges(truth, FULL, np.random.default_rng(43), **kw)
    assert np.array_equal(a.ranges, b.ranges, equal_nan=True)
    assert np.array_equal(a.corruption, b.corruption)
    assert not np.array_equal(a.ranges, c.ranges, equal_nan=True)


def test_switching_a_stage_keeps_the_other_stages_random_numbers():
    truth = np.full(2000, 8.0)
    base = NoiseSpec((GaussianRange(0.02),))
    with_drop = base.with_stages(DROP)
    a = corrupt_ranges(truth, base, np.random.default_rng(5), range_max=RMAX,
                       reflectivity=np.full(2000, 0.05))
    b = corrupt_ranges(truth, with_drop, np.random.default_rng(5), range_max=RMAX,
                       reflectivity=np.full(2000, 0.05))
    kept = b.corruption != Corruption.DROPOUT
    assert 0.1 < kept.mean() < 0.9
    assert np.array_equal(a.ranges[kept], b.ranges[kept])


@settings(deadline=None, max_examples=40)
@given(
    seed=st.integers(0, 2**32 - 1),
    z=st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4).filter(lambda v: sum(v) > 0.01),
    lam=st.floats(0.01, 10.0),
    legacy=st.booleans(),
)
def test_readings_are_always_well_formed(seed, z, lam, legacy):
    w = np.array(z) / sum(z)
    w[0] = max(1.0 - w[1:].sum(), 0.0)  # (1 - sum can round to -2e-16 when z[0] is 0)
    mix = BeamMixture(*[float(v) for v in w], lambda_short=lam)
    noise = NoiseSpec((mix, DROP, GaussianRange(0.01, 0.01), Quantization(0.01), BlindZone()),
                      legacy=legacy)
    rng = np.random.default_rng(seed)
    truth = np.where(rng.random(500) < 0.2, np.inf, rng.uniform(0.0, RMAX, 500))
    out = corrupt_ranges(truth, noise, rng, range_max=RMAX, range_min=0.2,
                         incidence=rng.uniform(0, np.pi / 2, 500),
                         reflectivity=rng.uniform(0, 1, 500))
    r = out.ranges
    assert set(np.unique(out.corruption)) <= set(range(8))
    finite = np.isfinite(r)
    assert np.all((r[finite] >= 0.2) & (r[finite] <= RMAX))
    if legacy:
        assert not np.any(np.isinf(r))
    assert np.all(out.corruption[truth < 0.2] == Corruption.BLIND)


# ------------------------------------------------------------------ validation


@pytest.mark.parametrize(
    ("factory", "match", "exc"),
    [
        (lambda: GaussianRange(a=-0.1), "GaussianRange.a must be >= 0", ScenarioError),
        (lambda: GaussianRange(b=math.inf), "GaussianRange.b must be finite", ScenarioError),
        (lambda: GaussianRange(a="x"), "GaussianRange.a must be a real number", TypeError),
        (lambda: Quantization(0.0), "Quantization.step must be > 0", ScenarioError),
        (lambda: AngularJitter(-1.0), "AngularJitter.sigma must be >= 0", ScenarioError),
        (lambda: BeamMixture(0.5, 0.1, 0.1, 0.1), "must sum to 1", ScenarioError),
        (lambda: BeamMixture(1.1, -0.1), "BeamMixture.z_short must be >= 0", ScenarioError),
        (lambda: BeamMixture(lambda_short=0.0), "lambda_short must be > 0", ScenarioError),
        (lambda: Dropout(reference_reflectivity=1.5), "in \\(0, 1\\]", ScenarioError),
        (lambda: Dropout(reference_range=0.0), "reference_range must be > 0", ScenarioError),
        (lambda: Dropout(reference_probability=1.0), "in \\(0, 1\\)", ScenarioError),
        (lambda: Dropout(softness=0.0), "softness must be > 0", ScenarioError),
        (lambda: Dropout(incidence_exponent=-1), "incidence_exponent must be >= 0",
         ScenarioError),
        (lambda: Dropout(reading="zero"), "reading must be 'inf' or 'nan'", ScenarioError),
        (lambda: MixedPixels(threshold=0.0), "threshold must be > 0", ScenarioError),
        (lambda: MixedPixels(sub_rays=1), "sub_rays must be in \\[2, 64\\]", ScenarioError),
        (lambda: MixedPixels(sub_rays=2.5), "sub_rays must be an int", TypeError),
        (lambda: BlindZone(range_min=-1.0), "BlindZone.range_min must be >= 0",
         ScenarioError),
        (lambda: NoiseSpec((GaussianRange(), GaussianRange())), "two GaussianRange",
         ScenarioError),
        (lambda: NoiseSpec(("gauss",)), "stages must hold only", TypeError),
        (lambda: NoiseSpec(GaussianRange()), "stages must be a tuple", TypeError),
        (lambda: NoiseSpec(legacy="yes"), "legacy must be a bool", TypeError),
    ],
)
def test_stage_validation(factory, match, exc):
    with pytest.raises(exc, match=match):
        factory()


def test_scenario_error_is_a_value_error():
    with pytest.raises(ValueError):
        GaussianRange(a=-1.0)


@pytest.mark.parametrize(
    ("kwargs", "match", "exc"),
    [
        (dict(true_ranges=[[1.0]]), "true_ranges must have shape", ValueError),
        (dict(true_ranges=[-1.0]), "true_ranges must be >= 0", ValueError),
        (dict(true_ranges=[np.nan]), "true_ranges must be >= 0", ValueError),
        (dict(true_ranges=["a"]), "true_ranges must be numeric", TypeError),
        (dict(range_max=0.0), "range_max must be > 0", ValueError),
        (dict(range_min=-1.0), "range_min and range_resolution must be >= 0", ValueError),
        (dict(incidence=[0.0, 0.0]), "incidence must have shape \\(1,\\)", ValueError),
        (dict(mixed=[True, False]), "mixed must have shape \\(1,\\)", ValueError),
        (dict(noise="none"), "noise must be a NoiseSpec", TypeError),
        (dict(rng=1), "rng must be a numpy.random.Generator", TypeError),
    ],
)
def test_corrupt_ranges_validation(kwargs, match, exc):
    args = dict(true_ranges=[1.0], noise=NoiseSpec((GaussianRange(),)),
                rng=np.random.default_rng(0), range_max=RMAX)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        corrupt_ranges(args.pop("true_ranges"), args.pop("noise"), args.pop("rng"), **args)


def test_noise_spec_accessors():
    spec = NoiseSpec((BlindZone(), GaussianRange(0.02)))
    assert spec.get(GaussianRange) == GaussianRange(0.02)
    assert spec.get(Dropout) is None
    assert spec.with_stages(GaussianRange(0.05)).get(GaussianRange) == GaussianRange(0.05)
    assert spec.without(GaussianRange, BlindZone).stages == ()
    assert spec.is_random and not NoiseSpec((BlindZone(), Quantization(0.1))).is_random
    assert NoiseSpec([BlindZone()]).stages == (BlindZone(),)
    assert len(STAGE_TYPES) == 7


def test_mixed_pixel_offsets_span_the_footprint():
    off = MixedPixels(sub_rays=4).offsets(0.04)
    assert off.tolist() == pytest.approx([-0.015, -0.005, 0.005, 0.015])
    assert MixedPixels(sub_rays=3).offsets(0.03)[1] == 0.0
