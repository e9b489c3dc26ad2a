import math

import numpy as np
import pytest
from scipy.stats import chi2

from processing.matching import (
    ICPParams,
    PLICPParams,
    censi_point_to_line,
    censi_point_to_point,
    geometric_information,
    icp,
    plicp,
    prepare_scan,
    unobservable_directions,
)
from processing.matching.search import nearest_by_bearing
from processing.matching.steps import line_pairs, line_step, transform
from processing.types import Pose2D
from tests.processing.matching.rooms import (
    _polygon,
    corridor_segments,
    make_scan,
    rigid_motion,
    room_segments,
)

_SEG = room_segments()


def _pl_setup(seed=3):
    rng = np.random.default_rng(seed)
    truth = Pose2D(0.2, -0.1, 0.15)
    ref = prepare_scan(make_scan(_SEG, Pose2D(), rng, sigma=0.01))
    cur = make_scan(_SEG, truth, rng, sigma=0.01)
    # Censi's cost: the segment through j1 and j2 (not the fitted lines of `line_fit`).
    res = plicp(ref, cur, truth, PLICPParams(line_fit=False))
    x = res.pose.as_array()
    cr, ca = cur.ranges[cur.valid], cur.angles[cur.valid]
    q = transform(cur.points(), *x)
    _, j1 = nearest_by_bearing(q, ref.points, ref.angles, 0.1)
    j2, _, _ = line_pairs(q, ref.points, ref.joined, ref.corner, ref.wrap, j1)
    idx = np.flatnonzero(j2 >= 0)
    return x, cr, ca, ref, idx, j1[idx], j2[idx]


def _numeric_jacobian(solve, cr, rr, eps=1e-6):
    cols = []
    for k in range(cr.size + rr.size):
        a, b = cr.copy(), rr.copy()
        (a if k < cr.size else b)[k % cr.size if k < cr.size else k - cr.size] += eps
        plus = solve(a, b)
        a, b = cr.copy(), rr.copy()
        (a if k < cr.size else b)[k % cr.size if k < cr.size else k - cr.size] -= eps
        cols.append((plus - solve(a, b)) / (2 * eps))
    return np.array(cols).T


def test_point_to_line_covariance_matches_the_exact_sensitivity():
    # With correspondences held fixed, cov = J J^T sigma^2 with J = dx/dz: check Censi's
    # analytic second derivatives against finite differences of the closed-form solve.
    x, cr, ca, ref, idx, ja, jb = _pl_setup()
    rr, ar = np.array(ref.ranges), ref.angles

    def solve(rc, rref):
        p = np.column_stack([rc * np.cos(ca), rc * np.sin(ca)])
        m = np.column_stack([rref * np.cos(ar), rref * np.sin(ar)])
        d = m[jb] - m[ja]
        n = np.column_stack([-d[:, 1], d[:, 0]]) / np.hypot(d[:, 0], d[:, 1])[:, None]
        nn = np.zeros_like(p)
        nn[idx] = n
        tx, ty, th, _ = line_step(p, m, nn, idx, ja)
        return np.array([tx, ty, th])

    np.testing.assert_allclose(solve(cr, rr), x, atol=1e-12)
    jac = _numeric_jacobian(solve, cr, rr)
    cov = censi_point_to_line(x, cr, ca, rr, ar, idx, ja, jb, sigma_cur=0.01, sigma_ref=0.01,
                              scale=ref.rms_range)
    np.testing.assert_allclose(cov, 1e-4 * jac @ jac.T, rtol=1e-5, atol=1e-14)


def test_point_to_point_formula_matches_the_exact_sensitivity():
    _, cr, ca, ref, idx, ja, _ = _pl_setup(4)
    rr, ar = np.array(ref.ranges), ref.angles

    def solve(rc, rref):
        p = np.column_stack([rc * np.cos(ca), rc * np.sin(ca)])[idx]
        m = np.column_stack([rref * np.cos(ar), rref * np.sin(ar)])[ja]
        pc, mc = p - p.mean(0), m - m.mean(0)
        th = math.atan2(np.sum(pc[:, 0] * mc[:, 1] - pc[:, 1] * mc[:, 0]), np.sum(pc * mc))
        c, s = math.cos(th), math.sin(th)
        t = m.mean(0) - np.array([[c, -s], [s, c]]) @ p.mean(0)
        return np.array([t[0], t[1], th])

    x0 = solve(cr, rr)
    jac = _numeric_jacobian(solve, cr, rr)
    cov = censi_point_to_point(x0, cr, ca, rr, ar, idx, ja, scale=ref.rms_range)
    np.testing.assert_allclose(cov, 1e-4 * jac @ jac.T, rtol=1e-5, atol=1e-16)


def test_covariance_scales_with_the_range_variance():
    x, cr, ca, ref, idx, ja, jb = _pl_setup()
    args = (x, cr, ca, ref.ranges, ref.angles, idx, ja, jb)
    c1 = censi_point_to_line(*args, sigma_cur=0.01, sigma_ref=0.01)
    c2 = censi_point_to_line(*args, sigma_cur=np.full(cr.size, 0.02),
                             sigma_ref=np.full(len(ref), 0.02))
    np.testing.assert_allclose(c2, 4.0 * c1, rtol=1e-9)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"pose": [0.0, np.nan, 0.0]}, "pose must be a finite"),
        ({"cur_index": np.array([10_000])}, "cur_index must index readings"),
        ({"ref_index2": None}, "ref_index1 and ref_index2 must differ"),
        ({"sigma_cur": np.ones(3)}, r"sigma_cur must be a scalar or have shape"),
        ({"sigma_ref": -1.0}, "sigma_ref must be finite and >= 0"),
        ({"cur_ranges": np.ones((2, 2))}, r"cur_ranges must have shape \(N,\)"),
    ],
)
def test_formula_validation(kw, match):
    x, cr, ca, ref, idx, ja, jb = _pl_setup()
    args = dict(pose=x, cur_ranges=cr, cur_angles=ca, ref_ranges=ref.ranges,
                ref_angles=ref.angles, cur_index=idx, ref_index1=ja, ref_index2=jb)
    if kw.get("ref_index2", 0) is None:
        kw = {"ref_index2": ja}
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        censi_point_to_line(**args)


def _nees(matcher, params, runs, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(runs):
        truth = rigid_motion(rng, 0.3, 0.2)
        ref = make_scan(_SEG, Pose2D(), rng, sigma=0.01)
        cur = make_scan(_SEG, truth, rng, sigma=0.01)
        res = matcher(ref, cur, Pose2D(), params)
        assert res.status == "converged"
        d = res.pose.as_array() - truth.as_array()
        d[2] = math.remainder(d[2], 2 * math.pi)
        out.append(d @ np.linalg.solve(res.covariance, d))
    return np.array(out)


@pytest.mark.parametrize(("matcher", "params"), [(plicp, PLICPParams()), (icp, ICPParams())])
def test_nees_inside_chi_square_bounds(matcher, params):
    # Monte Carlo over 100 random motions (fixed seed) with 1 cm range noise on both scans
    # and the matcher's own covariance: the average NEES must lie in the two-sided 95 %
    # interval of chi2(3 M) / M.
    runs = 100
    nees = _nees(matcher, params, runs, seed=2024)
    lo, hi = chi2.ppf([0.025, 0.975], 3 * runs) / runs
    assert lo < nees.mean() < hi, (nees.mean(), lo, hi)


def test_literal_point_to_point_formula_would_be_overconfident():
    # Why ICP does not report Censi's formula for its own cost: under re-matching it is far too
    # small (Bonnabel et al. 2016).
    rng = np.random.default_rng(1)
    truth = Pose2D(0.25, 0.1, 0.1)
    ref = prepare_scan(make_scan(_SEG, Pose2D(), rng, sigma=0.01))
    cur = make_scan(_SEG, truth, rng, sigma=0.01)
    res = icp(ref, cur)
    cr, ca = cur.ranges[cur.valid], cur.angles[cur.valid]
    q = transform(cur.points(), *res.pose.as_array())
    d, j = ref.tree.query(q, distance_upper_bound=0.2)
    idx = np.flatnonzero(np.isfinite(d))
    lit = censi_point_to_point(res.pose, cr, ca, ref.ranges, ref.angles, idx, j[idx],
                               scale=ref.rms_range)
    assert lit[2, 2] < 0.05 * res.covariance[2, 2]


@pytest.mark.parametrize("matcher", [plicp, icp])
def test_corridor_axis_is_unobservable(matcher):
    seg = corridor_segments(length=200.0, width=2.0)
    rng = np.random.default_rng(7)
    truth = Pose2D(0.3, 0.05, 0.03)
    ref = make_scan(seg, Pose2D(), rng, sigma=0.01)
    cur = make_scan(seg, truth, rng, sigma=0.01)
    guess = Pose2D(truth.x + 0.2, truth.y, truth.theta)  # odometry 20 cm off along the axis
    res = matcher(ref, cur, guess)
    assert res.status == "degenerate" and res.degenerate and not res.ok
    assert res.inverse_condition < 1e-2
    assert res.degenerate_directions.shape == (1, 3)
    assert abs(res.degenerate_directions[0, 0]) > 0.999  # along the corridor (x)
    assert res.covariance[0, 0] > 1e3  # huge variance along the axis ...
    assert res.information[0, 0] < 1e-4 * res.information[1, 1]  # ... next to no information
    lever = prepare_scan(ref).rms_range
    u = res.degenerate_directions[0] / np.array([1.0, 1.0, lever])
    assert abs(u @ res.information @ u) < 1e-9 * np.trace(res.information)  # none along it
    # Across the corridor and in heading the match is still good and says so.
    assert abs(res.pose.y - truth.y) < 0.01 and abs(res.pose.theta - truth.theta) < 0.005
    assert res.information[1, 1] > 1e4 and res.information[2, 2] > 1e4


def test_round_room_heading_is_unobservable():
    k = np.arange(360) * 2 * math.pi / 360
    seg = _polygon(np.column_stack([4 * np.cos(k), 4 * np.sin(k)]))
    rng = np.random.default_rng(3)
    ref = make_scan(seg, Pose2D(), rng, sigma=0.005)
    cur = make_scan(seg, Pose2D(0.2, 0.1, 0.3), rng, sigma=0.005)
    res = plicp(ref, cur, Pose2D(0.2, 0.1, 0.0))
    assert res.status == "degenerate"
    assert abs(res.degenerate_directions[0, 2]) > 0.99


def test_room_is_well_conditioned():
    rng = np.random.default_rng(3)
    ref = make_scan(_SEG, Pose2D(), rng, sigma=0.01)
    cur = make_scan(_SEG, Pose2D(0.3, 0.2, 0.1), rng, sigma=0.01)
    res = plicp(ref, cur)
    assert res.status == "converged" and res.inverse_condition > 0.1
    np.testing.assert_allclose(res.information @ res.covariance, np.eye(3), atol=1e-8)


def test_unobservable_directions_and_information_helpers():
    ic, dirs = unobservable_directions(np.zeros((3, 3)), 0.01)
    assert ic == 0.0 and dirs.shape == (3, 3)
    ic, dirs = unobservable_directions(np.diag([1.0, 2.0, 3.0]), 0.01)
    assert ic == pytest.approx(1 / 3) and dirs.shape == (0, 3)
    with pytest.raises(ValueError, match=r"info must have shape \(3, 3\)"):
        unobservable_directions(np.eye(2), 0.1)
    # Two perpendicular walls: translation fully constrained.
    q = np.array([[2.0, -1.0], [2.0, 1.0], [-1.0, 3.0], [1.0, 3.0]])
    n = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    info = geometric_information(q, n, Pose2D(), scale=2.0)
    np.testing.assert_allclose(info[:2, :2], [[2.0, 0.0], [0.0, 2.0]])
    with pytest.raises(ValueError, match="scale must be > 0"):
        geometric_information(q, n, Pose2D(), scale=0.0)
    with pytest.raises(ValueError, match="must have one shape"):
        geometric_information(q, n[:2], Pose2D(), scale=1.0)
