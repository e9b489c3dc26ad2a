import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from processing.features import extract_lines
from processing.matching.cox import (
    CoxParams,
    ICLParams,
    cox_match,
    icl_match,
    prepare_line_map,
)
from processing.types import Pose2D, Scan
from tests.processing.localization._scenes import corridor, room, scan_at

ROOM = room()
LINES = prepare_line_map(ROOM)
TRUTH = Pose2D(3.0, 2.0, 0.4)


def _err(pose: Pose2D, truth: Pose2D) -> np.ndarray:
    return np.array([pose.x - truth.x, pose.y - truth.y,
                     math.remainder(pose.theta - truth.theta, 2 * math.pi)])


def test_line_map_from_segments():
    lm = prepare_line_map([[2.0, -1.0, 2.0, 1.0], [0.0, 3.0, 1.0, 3.0], [5.0, 5.0, 5.0, 5.0]])
    assert len(lm) == 2  # the zero-length segment is dropped
    assert lm.rho.tolist() == pytest.approx([2.0, 3.0])
    assert lm.alpha.tolist() == pytest.approx([0.0, math.pi / 2])
    assert np.allclose(np.einsum("ij,ij->i", lm.normals, lm.segments[:, :2]), lm.rho)
    assert prepare_line_map(lm) is lm


@pytest.mark.parametrize(("segments", "error", "match"), [
    (np.zeros((2, 3)), ValueError, r"segments must have shape \(M, 4\)"),
    ([[0.0, 0.0, math.nan, 1.0]], ValueError, "segments must be finite"),
    ([[1.0, 1.0, 1.0, 1.0]], ValueError, "non-zero length"),
    (np.empty((0, 4)), ValueError, "non-zero length"),
    ([["a", "b", "c", "d"]], TypeError, "segments must be numeric"),
])
def test_line_map_validation(segments, error, match):
    with pytest.raises(error, match=match):
        prepare_line_map(segments)


def test_cox_is_exact_on_a_noiseless_scan():
    scan = scan_at(ROOM, TRUTH)
    res = cox_match(scan, ROOM, Pose2D(3.2, 1.85, 0.5))
    assert res.status == "converged" and res.converged
    assert res.pose.is_close(TRUTH, atol=1e-7)
    assert res.residual < 1e-7 and res.n_correspondences == 360


@settings(max_examples=25, deadline=None)
@given(st.floats(-0.25, 0.25), st.floats(-0.25, 0.25), st.floats(-0.12, 0.12),
       st.integers(0, 2**31))
def test_cox_converges_to_the_true_pose_from_a_perturbed_guess(dx, dy, dth, seed):
    scan = scan_at(ROOM, TRUTH, np.random.default_rng(seed), sigma=0.01)
    res = cox_match(scan, LINES, Pose2D(TRUTH.x + dx, TRUTH.y + dy, TRUTH.theta + dth))
    assert res.status == "converged"
    e = _err(res.pose, TRUTH)
    assert np.all(np.abs(e[:2]) < 0.01) and abs(e[2]) < 0.005


def test_cox_stops_when_its_correspondences_cycle():
    # Found by hypothesis: from this guess two points toggle between two lines for ever, at
    # the precision of the data; the loop is detected instead of running to max_iterations.
    scan = scan_at(ROOM, TRUTH, np.random.default_rng(141), sigma=0.01)
    res = cox_match(scan, LINES, Pose2D(TRUTH.x, TRUTH.y + 0.125, TRUTH.theta + 0.0625))
    assert res.status == "converged" and res.iterations < 10
    e = _err(res.pose, TRUTH)
    assert np.all(np.abs(e[:2]) < 0.01) and abs(e[2]) < 0.005


def test_cox_covariance_matches_the_spread_of_the_estimates():
    rng = np.random.default_rng(11)
    errs, covs = [], []
    for _ in range(150):
        scan = scan_at(ROOM, TRUTH, rng, sigma=0.02)
        guess = Pose2D(TRUTH.x + rng.normal(0, 0.05), TRUTH.y + rng.normal(0, 0.05),
                       TRUTH.theta + rng.normal(0, 0.02))
        res = cox_match(scan, LINES, guess)
        errs.append(_err(res.pose, TRUTH))
        covs.append(res.covariance)
    errs = np.array(errs)
    nees = np.array([e @ np.linalg.solve(c, e) for e, c in zip(errs, covs, strict=True)])
    # Consistent: the mean NEES of 150 draws of a chi-square(3) lies in about [2.5, 3.5].
    assert 2.3 < nees.mean() < 3.7
    assert np.allclose(np.sqrt(np.diag(np.cov(errs.T))), np.sqrt(np.diag(np.mean(covs, 0))),
                       rtol=0.35)


def test_cox_information_inverts_the_covariance():
    res = cox_match(scan_at(ROOM, TRUTH, np.random.default_rng(1), sigma=0.01), LINES, TRUTH)
    assert np.allclose(res.information @ res.covariance, np.eye(3), atol=1e-6)


def test_cox_in_a_corridor_is_degenerate_along_it():
    segs = corridor()
    truth = Pose2D(0.0, 0.2, 0.1)
    scan = scan_at(segs, truth, np.random.default_rng(2), sigma=0.01)
    guess = Pose2D(0.4, 0.1, 0.13)
    res = cox_match(scan, segs, guess, CoxParams(unobservable_variance=1e4))
    assert res.status == "degenerate" and res.converged
    assert res.degenerate_directions.shape == (1, 3)
    assert abs(abs(res.degenerate_directions[0, 0]) - 1.0) < 1e-6
    # No translation along the corridor; only the rotation about the points' centroid moves x.
    assert res.pose.x == pytest.approx(guess.x, abs=0.02)
    assert res.pose.y == pytest.approx(truth.y, abs=0.005)
    assert res.pose.theta == pytest.approx(truth.theta, abs=0.002)
    assert res.covariance[0, 0] >= 1e4 and res.covariance[1, 1] < 1e-3
    assert abs(res.information[0, 0]) < 1e-6 * res.information[1, 1]


def test_cox_reports_max_iterations():
    scan = scan_at(ROOM, TRUTH, np.random.default_rng(3), sigma=0.01)
    res = cox_match(scan, LINES, Pose2D(3.2, 1.8, 0.5), CoxParams(max_iterations=1))
    assert res.status == "max_iterations" and not res.converged and res.iterations == 1


def test_cox_too_few_points_returns_the_guess():
    a = np.array([-0.1, 0.0, 0.1])
    scan = Scan(ranges=[2.0, 2.0, 2.0], angles=a, range_max=10.0)
    guess = Pose2D(1.0, 1.0, 0.0)
    res = cox_match(scan, LINES, guess)
    assert res.status == "too_few_points" and res.pose == guess and res.iterations == 0
    assert np.all(res.information == 0)
    assert res.covariance[0, 0] == CoxParams().unobservable_variance
    # Points far from every segment: no correspondence.
    far = cox_match(scan_at(ROOM, TRUTH), LINES, Pose2D(40.0, 40.0, 0.0))
    assert far.status == "too_few_points" and far.n_correspondences == 0
    empty = cox_match(Scan(ranges=np.full(10, np.inf), angles=np.arange(10.0) * 0.1), LINES,
                      guess)
    assert empty.status == "too_few_points"


def test_cox_accepts_points_and_array_guesses():
    scan = scan_at(ROOM, TRUTH)
    res = cox_match(scan.points(), ROOM, TRUTH.as_array() + np.array([0.05, 0.0, 0.0]))
    assert res.pose.is_close(TRUTH, atol=1e-7)


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"guess": [0.0, math.nan, 0.0]}, ValueError, "guess must be finite"),
    ({"guess": [0.0, 0.0]}, ValueError, r"guess must have shape \(3,\)"),
    ({"guess": "pose"}, TypeError, "guess must be a Pose2D"),
    ({"params": {"max_distance": 1.0}}, TypeError, "params must be a CoxParams"),
    ({"scan": np.zeros((4, 3))}, ValueError, r"scan points must have shape \(N, 2\)"),
])
def test_cox_validation(kwargs, error, match):
    args = {"scan": scan_at(ROOM, TRUTH), "line_map": LINES, "guess": TRUTH, "params": None}
    args.update(kwargs)
    with pytest.raises(error, match=match):
        cox_match(**args)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"max_distance": 0.0}, "max_distance must be finite and in"),
    ({"min_points": 4}, "min_points must be >= 5"),
    ({"degeneracy_threshold": 1.0}, "degeneracy_threshold"),
    ({"epsilon_xy": -1.0}, "epsilon_xy"),
])
def test_cox_params_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CoxParams(**kwargs)


def test_icl_converges_from_a_perturbed_guess():
    rng = np.random.default_rng(5)
    for _ in range(10):
        scan = scan_at(ROOM, TRUTH, rng, sigma=0.01)
        guess = Pose2D(TRUTH.x + rng.uniform(-0.2, 0.2), TRUTH.y + rng.uniform(-0.2, 0.2),
                       TRUTH.theta + rng.uniform(-0.08, 0.08))
        res = icl_match(scan, LINES, guess)
        assert res.status == "converged"
        e = _err(res.pose, TRUTH)
        assert np.all(np.abs(e[:2]) < 0.02) and abs(e[2]) < 0.01
        assert res.n_correspondences >= 6


def test_icl_takes_extracted_lines_and_gives_a_consistent_covariance():
    rng = np.random.default_rng(6)
    errs, covs = [], []
    for _ in range(40):
        lines = extract_lines(scan_at(ROOM, TRUTH, rng, sigma=0.01))
        res = icl_match(lines, LINES, TRUTH)
        errs.append(_err(res.pose, TRUTH))
        covs.append(res.covariance)
    nees = [e @ np.linalg.solve(c, e) for e, c in zip(errs, covs, strict=True)]
    # With the default model error the covariance is conservative, never overconfident.
    assert np.mean(nees) < 3.0
    assert np.all(np.abs(np.array(errs)[:, :2]) < 0.02)


def test_icl_in_a_corridor_is_degenerate():
    segs = corridor()
    truth = Pose2D(0.0, -0.3, -0.05)
    res = icl_match(scan_at(segs, truth, np.random.default_rng(7), sigma=0.01), segs,
                    Pose2D(0.5, -0.2, 0.0))
    assert res.status == "degenerate"
    assert res.pose.x == pytest.approx(0.5, abs=1e-9)
    assert res.pose.y == pytest.approx(truth.y, abs=0.01)


def test_icl_too_few_lines():
    a = np.linspace(-0.3, 0.3, 20)
    wall = Scan(ranges=2.0 / np.cos(a), angles=a, range_max=10.0)
    res = icl_match(wall, [[2.0, -5.0, 2.0, 5.0], [0.0, 4.0, 5.0, 4.0]], Pose2D())
    assert res.status == "too_few_points" and res.n_correspondences == 0
    with pytest.raises(TypeError, match="lines must be a Scan"):
        icl_match(np.zeros((3, 2)), LINES, TRUTH)
    with pytest.raises(ValueError, match="gate_alpha"):
        ICLParams(gate_alpha=4.0)


def test_icl_gates_associations_with_the_guess_covariance():
    scan = scan_at(ROOM, TRUTH, np.random.default_rng(8), sigma=0.01)
    tight = np.diag([0.01, 0.01, 0.005]) ** 2
    res = icl_match(scan, LINES, Pose2D(3.01, 1.99, 0.403), guess_covariance=tight)
    assert res.status == "converged" and res.pose.distance(TRUTH) < 0.01
    # A guess 0.4 m off that claims 1 cm accuracy: no line passes the Mahalanobis gate.
    off = icl_match(scan, LINES, Pose2D(3.3, 2.3, 0.45), guess_covariance=tight)
    assert off.status == "too_few_points"
    # Without the covariance the same guess converges (Euclidean gates only).
    assert icl_match(scan, LINES, Pose2D(3.3, 2.3, 0.45)).pose.distance(TRUTH) < 0.02
    with pytest.raises(ValueError, match=r"guess_covariance must be a finite \(3, 3\)"):
        icl_match(scan, LINES, TRUTH, guess_covariance=np.eye(2))
