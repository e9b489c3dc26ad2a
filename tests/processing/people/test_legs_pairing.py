"""Leg detection on planted legs, and leg pairing."""

import math

import numpy as np
import pytest

from processing.people import LegParams, PairingParams, cluster_scan, detect_legs, pair_legs
from processing.people.legs import LegDetections
from processing.types import Scan
from tests.processing.people._scenes import beam_angles, make_scan


def legs_of(scan, mask=None, params=None):
    return detect_legs(cluster_scan(scan, mask, 0.13), params)


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_planted_legs_are_found_at_their_centres(noise):
    legs = np.array([[1.5, 0.5], [3.0, -1.0], [4.5, 2.0], [6.0, 0.0], [2.5, 2.6]])
    rng = np.random.default_rng(4)
    errors = []
    for trial in range(5):
        s = make_scan(0.0, legs + 0.01 * trial, noise=noise, rng=rng)
        fg = s.ranges < 10.0  # the room's walls are farther than 10 m
        found = legs_of(s, fg)
        assert len(found) == len(legs)
        d = np.hypot(found.positions[:, None, 0] - (legs + 0.01 * trial)[None, :, 0],
                     found.positions[:, None, 1] - (legs + 0.01 * trial)[None, :, 1])  # fmt: skip
        errors.append(d.min(axis=1))
        assert np.all((found.scores > 0) & (found.scores <= 1))
    err = np.concatenate(errors)
    assert err.max() < (0.002 if noise == 0 else 0.03), err.max()


def test_large_clusters_and_wrong_point_counts_are_not_legs():
    a = beam_angles(720)
    # a 1 m wide box face at 3 m, and a leg-sized object at 3 m
    r = np.full(720, np.inf)
    box = (np.abs(3.0 * np.tan(a)) < 0.5) & (np.abs(a) < 1)
    r[box] = 3.0 / np.cos(a[box])
    s = Scan(r, a)
    assert len(legs_of(s)) == 0
    # two points 0.1 m apart at 3 m where a leg would give ~9 beams: too few for the count
    r2 = np.full(720, np.inf)
    r2[[360, 369]] = 3.0
    s2 = Scan(r2, a)
    c = cluster_scan(s2, max_dist=0.2)
    assert len(c) == 1 and len(detect_legs(c)) == 0
    assert len(detect_legs(c, LegParams(count_factor=5.0))) == 1


def test_scans_with_fewer_than_two_beams_have_no_legs():
    s = Scan(np.array([2.0]), np.array([0.0]))
    assert len(legs_of(s)) == 0


def test_leg_params_validation():
    with pytest.raises(ValueError, match="count_factor must be >= 1"):
        LegParams(count_factor=0.5)
    with pytest.raises(ValueError, match="min_diameter must be <= max_diameter"):
        LegParams(min_diameter=0.5)
    with pytest.raises(ValueError, match="min_points must be >= 1"):
        LegParams(min_points=0)
    with pytest.raises(TypeError, match="clusters must be a Clusters"):
        detect_legs(np.zeros((2, 2)))
    with pytest.raises(TypeError, match="params must be a LegParams"):
        detect_legs(cluster_scan(Scan.uniform(0, 0.1, [1.0, 1.0])), PairingParams())


def test_leg_detections_from_positions():
    legs = LegDetections.from_positions([[1.0, 2.0], [1.3, 2.0]], scores=[0.5, 1.0])
    assert legs.n_points.tolist() == [2, 2] and legs.cluster.tolist() == [-1, -1]
    assert not legs.positions.flags.writeable
    assert len(LegDetections.from_positions(np.empty((0, 2)))) == 0
    people = pair_legs(legs)
    assert len(people) == 1 and people.n_legs.tolist() == [2]
    with pytest.raises(ValueError, match="positions must have shape"):
        LegDetections.from_positions([1.0, 2.0])
    with pytest.raises(ValueError, match="n_points must be 1 integers >= 1"):
        LegDetections.from_positions([[1.0, 2.0]], n_points=[0])
    with pytest.raises(ValueError, match="n_points must be 1 integers >= 1"):
        LegDetections.from_positions([[1.0, 2.0]], n_points=[1.5])
    with pytest.raises(ValueError, match=r"scores must be 1 numbers in \(0, 1\]"):
        LegDetections.from_positions([[1.0, 2.0]], scores=[0.0])


def test_pairing_nearest_pairs_first_and_single_legs():
    legs = np.array([[0.0, 0.0], [0.5, 0.0], [0.9, 0.0], [5.0, 0.0], [5.2, 0.1], [9.0, 9.0]])
    d = pair_legs(legs, scores=np.array([1, 1, 1, 0.8, 0.6, 1.0]))
    # (0.5, 0.9) at 0.4 is nearer than (0, 0.5) at 0.5; (5, 5.2) pair; 0 and 9,9 single
    assert d.leg_index.tolist() == [[3, 4], [1, 2], [0, -1], [5, -1]]
    assert d.n_legs.tolist() == [2, 2, 1, 1]
    np.testing.assert_allclose(d.positions, [[5.1, 0.05], [0.7, 0.0], [0.0, 0.0], [9.0, 9.0]])
    np.testing.assert_allclose(d.scores, [0.7, 1.0, 0.5, 0.5])
    assert np.isnan(d.legs[2, 1]).all()
    without = pair_legs(legs, PairingParams(single_leg=False))
    assert len(without) == 2 and (without.n_legs == 2).all()


def test_pairing_takes_leg_detections_and_empty_input():
    ld = LegDetections.empty()
    assert len(pair_legs(ld)) == 0
    assert len(pair_legs(np.empty((0, 2)))) == 0
    one = pair_legs([[1.0, 2.0]])
    assert one.n_legs.tolist() == [1] and one.positions.tolist() == [[1.0, 2.0]]


def test_pairing_validation():
    with pytest.raises(ValueError, match=r"legs must have shape \(N, 2\)"):
        pair_legs(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="legs must be finite"):
        pair_legs([[np.nan, 0.0]])
    with pytest.raises(ValueError, match=r"scores must have shape \(1,\)"):
        pair_legs([[0.0, 0.0]], scores=[1.0, 2.0])
    with pytest.raises(ValueError, match=r"single_score must be in \(0.0, 1.0\]"):
        PairingParams(single_score=0.0)
    with pytest.raises(TypeError, match="single_leg must be a bool"):
        PairingParams(single_leg=1)
    with pytest.raises(ValueError, match="max_pair_distance must be finite and > 0"):
        PairingParams(max_pair_distance=-1)
    assert math.isclose(PairingParams().max_pair_distance, 0.6)
