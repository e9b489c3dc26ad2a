"""Fitted reference lines (PL-ICP), closest points on the polyline (ICP) and CSM's restarts.

The three changes that made the matchers meet their goals on simulated scans of the office
(``benchmarks/plicp_worlds.py``); here on the synthetic rooms, with fixed seeds.
"""

import dataclasses
import math

import numpy as np
import pytest

from processing.matching import ICPParams, PLICPParams, icp, plicp, prepare_scan
from processing.matching.prepared import readings
from processing.matching.restart import (
    best_restart,
    needs_restart,
    restart_starts,
    truncated_cost,
)
from processing.matching.steps import closest_on_polyline
from processing.types import Pose2D
from tests.processing.matching.conftest import pose_error
from tests.processing.matching.rooms import (
    corridor_segments,
    make_scan,
    rigid_motion,
    room_segments,
)

_SEG = room_segments()


def _rms_errors(configs, runs=20, seed=11):
    rng = np.random.default_rng(seed)
    errs = {name: [] for name in configs}
    for _ in range(runs):
        truth = rigid_motion(rng, 0.3, 0.2)
        ref = make_scan(_SEG, Pose2D(), rng, sigma=0.01)
        cur = make_scan(_SEG, truth, rng, sigma=0.01)
        for name, (fn, params) in configs.items():
            errs[name].append(pose_error(fn(ref, cur, None, params).pose, truth)[0])
    return {name: math.sqrt(np.mean(np.square(v))) for name, v in errs.items()}


# -- closest point on the polyline (ICP) ----------------------------------------------------


def test_closest_on_polyline_projects_onto_the_joined_segments_only():
    m = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 1.0]])
    joined = np.array([True, True, False, False])  # no surface from (2, 0) to (3, 1)
    q = np.array([[0.4, 0.3], [1.6, -0.2], [2.6, 0.4], [-0.5, 0.0]])
    j1 = np.array([0, 2, 2, 4])  # the last one has no sample within the gate
    foot, dist = closest_on_polyline(q, m, joined, False, j1)
    np.testing.assert_allclose(foot[:3], [[0.4, 0.0], [1.6, 0.0], [2.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(dist[:3], [0.3, 0.2, math.hypot(0.6, 0.4)], atol=1e-12)
    assert math.isinf(dist[3])


def test_icp_on_the_polyline_does_not_lock_onto_the_samples():
    rms = _rms_errors({"polyline": (icp, ICPParams()),
                       "samples": (icp, ICPParams(segments=False))})
    # Measured 1.4 mm against 5.5 mm: pairing with samples costs up to half their spacing.
    assert rms["polyline"] < 0.5 * rms["samples"], rms
    assert rms["polyline"] < 0.003, rms


# -- fitted lines (PL-ICP) ------------------------------------------------------------------


def test_fitted_lines_are_the_walls_where_two_point_segments_are_noise():
    rng = np.random.default_rng(5)
    scan = make_scan(corridor_segments(length=40.0, width=2.0), Pose2D(), rng, sigma=0.01)
    ref = prepare_scan(scan)
    ok = np.isfinite(ref.line_normals).all(axis=1)
    assert ok.mean() > 0.9
    # Walls y = +-1: the fitted normals point across the corridor ...
    assert np.percentile(np.abs(ref.line_normals[ok, 0]), 95) < 0.05
    np.testing.assert_allclose(np.abs(ref.line_feet[ok, 1]), 1.0, atol=0.02)
    # ... while a segment through two neighbours 1.7 cm apart (1 degree at 1 m) with 1 cm of
    # range noise points anywhere near the sensor.
    near = np.flatnonzero(ok[:-1] & ref.joined[:-1] & (ref.ranges[:-1] < 1.5))
    d = ref.points[near + 1] - ref.points[near]
    seg_nx = np.abs(d[:, 1]) / np.hypot(d[:, 0], d[:, 1])
    assert np.median(seg_nx) > 0.2


def test_plicp_on_fitted_lines_is_more_accurate_than_on_two_point_segments():
    rms = _rms_errors({"fitted": (plicp, PLICPParams()),
                       "segments": (plicp, PLICPParams(line_fit=False))})
    assert rms["fitted"] < rms["segments"], rms  # measured 1.32 mm against 1.46 mm
    assert rms["fitted"] < 0.002, rms


def test_line_fit_params_reach_the_prepared_scan():
    ref = make_scan(_SEG, Pose2D(), np.random.default_rng(0), sigma=0.01)
    a = prepare_scan(ref, line_window=2, line_span=0.05)
    b = prepare_scan(ref)
    assert not np.allclose(a.line_normals, b.line_normals, equal_nan=True)
    with pytest.raises(ValueError, match="line_window must be an int >= 1"):
        prepare_scan(ref, line_window=0)
    with pytest.raises(ValueError, match="line_span must be a finite real number > 0"):
        prepare_scan(ref, line_span=-1.0)


# -- restarts (CSM) ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pair():
    rng = np.random.default_rng(21)
    truth = Pose2D(0.25, -0.1, 0.1)
    ref = prepare_scan(make_scan(_SEG, Pose2D(), rng, sigma=0.01))
    cur = make_scan(_SEG, truth, rng, sigma=0.01)
    return ref, cur, truth


def test_truncated_cost_is_lowest_at_the_truth_and_bounded(pair):
    ref, cur, truth = pair
    pts = readings(cur)[0]
    at_truth = truncated_cost(ref, pts, truth, 0.1)
    off = truncated_cost(ref, pts, truth @ Pose2D(0.3, 0.0, 0.0), 0.1)
    assert at_truth < 0.5 * off <= 0.5 * 0.1**2
    # The noise of the two scans, plus tau^2 for the few points the reference did not see.
    assert 0.01**2 < at_truth < 0.001


def test_a_wrong_minimum_far_from_the_guess_is_restarted_and_replaced(pair):
    ref, cur, truth = pair
    params = PLICPParams(restart=False)
    good = plicp(ref, cur, None, params)
    assert pose_error(good.pose, truth)[0] < 0.005
    # A converged result 1.5 m from the guess (the identity): as if the iteration had slid
    # into another minimum.
    wrong = dataclasses.replace(good, pose=truth @ Pose2D(1.5, 0.0, 0.0))
    assert needs_restart(wrong, Pose2D(), PLICPParams())
    assert not needs_restart(good, Pose2D(), PLICPParams())
    assert not needs_restart(wrong, Pose2D(), params)  # restart=False
    runs = []

    def run(start):
        runs.append(start)
        return plicp(ref, cur, start, params)

    best = best_restart(wrong, Pose2D(), run, ref, readings(cur)[0], PLICPParams(), 0.1)
    assert len(runs) == 12  # CSM's six perturbations, of the solution and of the guess
    assert pose_error(best.pose, truth)[0] < 0.005
    assert best.iterations == wrong.iterations + sum(run(s).iterations for s in runs[:12])
    assert "12 restarts (CSM rule), a restart kept" in best.message


def test_unfinished_runs_do_not_restart(pair):
    ref, cur, _ = pair
    res = plicp(ref, cur, Pose2D(2.0, 0.0, 0.0), PLICPParams(max_iterations=2))
    assert res.status == "max_iterations" and res.iterations == 2
    assert not needs_restart(res, Pose2D(), PLICPParams())


def test_residual_rule_is_csm_and_off_by_default(pair):
    ref, cur, _ = pair
    res = plicp(ref, cur, None, PLICPParams(restart=False))
    assert res.residual > 0.005
    assert not needs_restart(res, Pose2D(), PLICPParams())
    assert needs_restart(res, Pose2D(), PLICPParams(restart_sigmas=0.5))


def test_degenerate_icp_restarts_along_the_axis_and_keeps_the_first_in_a_bare_corridor():
    seg = corridor_segments(length=200.0, width=2.0)
    rng = np.random.default_rng(7)
    truth = Pose2D(0.3, 0.05, 0.03)
    ref = make_scan(seg, Pose2D(), rng, sigma=0.01)
    cur = make_scan(seg, truth, rng, sigma=0.01)
    guess = Pose2D(truth.x + 0.2, truth.y, truth.theta)
    res = icp(ref, cur, guess)
    assert res.status == "degenerate"
    # Two starts along the axis from the solution and two from the guess; all score alike,
    # so the first solution stays (no jump of a metre along an unobservable axis).
    assert "4 restarts (CSM rule), the first solution kept" in res.message
    assert abs(res.pose.x - guess.x) < 0.05
    starts = restart_starts(res, guess, ICPParams(), prepare_scan(ref).rms_range)
    along = np.array([[s.x - res.pose.x, s.y - res.pose.y] for s in starts[:2]])
    np.testing.assert_allclose(np.abs(along), [[1.0, 0.0], [1.0, 0.0]], atol=0.01)
    # PL-ICP does not restart a degenerate result by default.
    assert "restarts" not in plicp(ref, cur, guess).message
