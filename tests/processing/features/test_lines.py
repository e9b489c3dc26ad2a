import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from processing.features import ExtractedLine, LineExtraction, LineParams, extract_lines
from processing.types import Pose2D, Scan
from tests.processing.features._scenes import (
    angle_diff,
    cast,
    full_circle,
    rectangle,
    scan_of,
    wall_lines,
)


@pytest.fixture(scope="module", autouse=True)
def _warm():
    a = np.linspace(-1.0, 1.0, 50)
    extract_lines(Scan(ranges=2.0 / np.cos(a), angles=a))
    extract_lines(scan_of(rectangle(-2, -2, 2, 2), Pose2D(), full_circle(90)))


def _tls(points):
    """Reference orthogonal regression with numpy: (rho, alpha, sigma)."""
    p = np.asarray(points)
    c = p.mean(axis=0)
    w, v = np.linalg.eigh(np.cov((p - c).T, bias=True))
    n = v[:, 0]
    rho = float(c @ n)
    if rho < 0:
        rho, n = -rho, -n
    return rho, math.atan2(n[1], n[0]), math.sqrt(max(w[0], 0.0))


def _match(lines, truth):
    """For each true line the extracted line with the closest (rho, alpha)."""
    out = []
    for t in truth:
        best = min(lines, key=lambda ln: abs(ln.rho - t.rho) + angle_diff(ln.alpha, t.alpha))
        out.append(best)
    return out


# --------------------------------------------------------------------------- planted walls


@pytest.mark.parametrize("n", [360, 720])
def test_square_room_full_circle_recovers_the_four_walls(n):
    walls = rectangle(-3.0, -2.0, 4.0, 2.5)
    pose = Pose2D(0.6, -0.3, 0.4)
    noise = 0.005
    scan = scan_of(walls, pose, full_circle(n), noise=noise, rng=7)
    res = extract_lines(scan, LineParams(max_sigma=0.02, range_sigma=noise))
    assert len(res.lines) == 4
    truth = wall_lines(walls, pose)
    for t, ln in zip(truth, _match(res.lines, truth), strict=True):
        s_rho = math.sqrt(ln.covariance[0, 0])
        s_alpha = math.sqrt(ln.covariance[1, 1])
        assert abs(ln.rho - t.rho) < 5 * s_rho + 1e-3
        assert angle_diff(ln.alpha, t.alpha) < 5 * s_alpha + 1e-3
        assert ln.sigma < 0.02
    # Each wall comes out once, and nearly every point is on a line.
    assert len({id(x) for x in _match(res.lines, truth)}) == 4
    assert res.unassigned.size <= 4


def test_noiseless_walls_without_shared_corners_are_exact():
    # Three separate walls (gaps between them): every point is on its own wall.
    walls = np.array([[3.0, -2.0, 3.0, 0.5], [2.5, 1.5, -1.0, 1.5], [-1.5, -1.0, 1.0, -2.5]])
    scan = scan_of(walls, Pose2D(), np.linspace(-2.8, 2.8, 400))
    res = extract_lines(scan)
    got = sorted((round(ln.rho, 9), round(ln.alpha, 9)) for ln in res.lines)
    want = sorted((round(t.rho, 9), round(t.alpha, 9)) for t in wall_lines(walls, Pose2D()))
    assert got == want
    assert res.unassigned.size == 0


def test_noiseless_room_corner_points_cost_at_most_millimetres():
    # Without the breakpoint re-assignment the split point goes to the earlier line even when
    # it lies on the later wall, so a line may hold one point of its neighbour: a bias of a
    # few millimetres. With it (the default) every point ends on its own wall: exact lines.
    walls = rectangle(-1.0, -1.5, 3.0, 2.0)
    scan = scan_of(walls, Pose2D(), np.linspace(-1.2, 1.4, 200))
    truth = [t for t in wall_lines(walls, Pose2D()) if t.rho in (3.0, 2.0, 1.5)]
    worst = {}
    default = extract_lines(scan)
    assert len(default.lines) == 3
    for t, ln in zip(truth, _match(default.lines, truth), strict=True):
        assert abs(ln.rho - t.rho) < 1e-9 and angle_diff(ln.alpha, t.alpha) < 1e-9
    for reassign in (False, True):
        res = extract_lines(scan, LineParams(reassign=reassign, end_sigmas=0.0))
        assert len(res.lines) == 3
        worst[reassign] = 0.0
        for t, ln in zip(truth, _match(res.lines, truth), strict=True):
            assert abs(ln.rho - t.rho) < 5e-3
            assert angle_diff(ln.alpha, t.alpha) < 5e-3
            worst[reassign] = max(worst[reassign], abs(ln.rho - t.rho))
    assert worst[False] > 1e-4
    assert worst[True] < 1e-9


def test_endpoints_are_projections_of_first_and_last_point():
    scan = scan_of(rectangle(-2, -2, 3, 2), Pose2D(), full_circle(360), noise=0.01, rng=1)
    res = extract_lines(scan, LineParams(max_sigma=0.04))
    pts = np.stack([scan.ranges * np.cos(scan.angles), scan.ranges * np.sin(scan.angles)], 1)
    for ln in res.lines:
        proj = ln.line.project(pts[ln.indices[[0, -1]]])
        np.testing.assert_allclose(ln.start, proj[0], atol=1e-12)
        np.testing.assert_allclose(ln.end, proj[1], atol=1e-12)
        rho, alpha, sigma = _tls(pts[ln.indices])
        assert ln.rho == pytest.approx(rho, abs=1e-9)
        assert angle_diff(ln.alpha, alpha) < 1e-9
        assert ln.sigma == pytest.approx(sigma, abs=1e-9)
        assert ln.length == pytest.approx(np.linalg.norm(ln.end - ln.start))
        assert ln.segment.length == pytest.approx(ln.length)


def test_split_point_goes_to_the_earlier_line():
    # Wall x = 2 for y in [-1, 1] (beams 0..10, beam 10 exactly at the corner (2, 1)),
    # then wall y = 1 from x = 2 to x = 0.5 (beams 11..20).
    y = np.linspace(-1.0, 1.0, 11)
    x = np.linspace(2.0, 0.5, 11)[1:]
    pts = np.vstack([np.stack([np.full(11, 2.0), y], 1), np.stack([x, np.ones(10)], 1)])
    scan = Scan(ranges=np.hypot(*pts.T), angles=np.arctan2(pts[:, 1], pts[:, 0]))
    res = extract_lines(scan, LineParams(max_sigma=0.01, min_points=3))
    assert len(res.lines) == 2
    assert res.lines[0].indices.tolist() == list(range(11))
    assert res.lines[1].indices.tolist() == list(range(11, 21))


def test_reassign_moves_a_split_point_of_the_later_wall_to_it():
    # Wall x = 2 (beams 0..10), then wall y = 1 (beams 11..21), corner (2, 1) between beams:
    # the split point (beam 11) lies on the later wall. The lecture's split leaves it on the
    # earlier line; the re-assignment gives it to the line it fits.
    y = np.linspace(-1.0, 0.95, 11)
    x = np.linspace(1.97, 0.5, 11)
    pts = np.vstack([np.stack([np.full(11, 2.0), y], 1), np.stack([x, np.ones(11)], 1)])
    scan = Scan(ranges=np.hypot(*pts.T), angles=np.arctan2(pts[:, 1], pts[:, 0]))
    plain = extract_lines(
        scan, LineParams(max_sigma=0.01, min_points=3, reassign=False, end_sigmas=0.0)
    )
    assert plain.lines[0].indices.tolist() == list(range(12))
    assert plain.lines[0].rho != pytest.approx(2.0, abs=1e-3)
    res = extract_lines(scan, LineParams(max_sigma=0.01, min_points=3))
    assert [ln.indices.tolist() for ln in res.lines] == [list(range(11)), list(range(11, 22))]
    assert res.lines[0].rho == pytest.approx(2.0, abs=1e-12)
    assert abs(res.lines[0].alpha) < 1e-12
    assert res.lines[1].rho == pytest.approx(1.0, abs=1e-12)


def test_reassign_keeps_the_points_of_a_normal_wall_off_a_grazing_line():
    # A grazing wall y = -0.5 (incidence up to 80 degrees, points 7 cm apart at the corner)
    # meets a wall x = 3 seen head on (points 1.3 cm apart) at (3, -0.5). Under 1 cm range
    # noise the first points of the head-on wall lie within the noise of the grazing line's
    # extension: by distances alone they are ambiguous, but along the beam (the direction
    # of the noise) they are not. The re-assignment weighs each distance by the noise a
    # range error gives across the line, so they go back to their wall.
    walls = np.array([[0.2, -0.5, 3.0, -0.5], [3.0, -0.5, 3.0, 1.1]])
    angles = np.radians(np.arange(-60.0, 20.0, 0.25))
    corner = math.atan2(-0.5, 3.0)
    foreign = {}
    for reassign in (False, True):
        params = LineParams(
            max_sigma=0.015, min_points=10, range_sigma=0.01, reassign=reassign, end_sigmas=0.0
        )
        foreign[reassign] = 0
        for seed in range(60):
            scan = scan_of(walls, Pose2D(), angles, noise=0.01, rng=seed)
            (grazing,) = [ln for ln in extract_lines(scan, params).lines
                          if angle_diff(ln.alpha, -math.pi / 2) < 0.05]  # fmt: skip
            foreign[reassign] += int(np.sum(scan.angles[grazing.indices] > corner))
    assert foreign[False] >= 15
    assert foreign[True] == 0


def test_end_point_test_drops_a_mixed_pixel_and_keeps_a_noiseless_wall():
    # A wall x = 2 seen by 31 beams, 2 mm noise; the last reading is a mixed pixel 4 cm
    # behind the wall (between the wall and a surface farther away).
    a = np.linspace(-0.3, 0.3, 31)
    clean = 2.0 / np.cos(a)
    noisy = clean + np.random.default_rng(3).normal(0.0, 0.002, a.size)
    noisy[-1] += 0.04
    params = LineParams(range_sigma=0.002)
    (ln,) = extract_lines(Scan(ranges=noisy, angles=a), params).lines
    assert ln.indices.tolist() == list(range(30))
    (kept,) = extract_lines(Scan(ranges=noisy, angles=a), LineParams(end_sigmas=0.0)).lines
    assert kept.n_points == 31 and abs(kept.rho - 2.0) > abs(ln.rho - 2.0)
    # Noiseless: the residuals are rounding, the floor (range_sigma) keeps every end.
    (exact,) = extract_lines(Scan(ranges=clean, angles=a), params).lines
    assert exact.n_points == 31


def test_end_point_test_drops_the_first_point_behind_a_jump_edge():
    # A board y = -0.5 seen at grazing incidence ends at x = 3; 20 cm behind its end (less
    # than max_dist) the grouping goes on to a wall x = 3.2 seen head on, whose first point
    # lies near the board's extension. Few wall points: they make no line of their own.
    board = np.array([[0.8, -0.5, 3.0, -0.5]])
    wall = np.array([[3.2, -0.5, 3.2, -0.44]])
    a = np.radians(np.arange(-32.0, -8.0, 0.25))
    r = np.minimum(cast(board, Pose2D(), a), cast(wall, Pose2D(), a))
    scan = Scan(ranges=r + np.random.default_rng(0).normal(0.0, 0.005, a.size), angles=a)
    on_wall = np.isclose(r * np.cos(a), 3.2)
    params = LineParams(max_sigma=0.03, min_points=10, range_sigma=0.005)
    (board_line,) = [ln for ln in extract_lines(scan, params).lines if ln.rho < 0.6]
    assert not np.any(on_wall[board_line.indices])
    off = extract_lines(scan, LineParams(max_sigma=0.03, min_points=10, end_sigmas=0.0))
    (plain,) = [ln for ln in off.lines if ln.rho < 0.6]
    assert np.any(on_wall[plain.indices])


# --------------------------------------------------------------------------- the seam


def test_wall_across_the_seam_comes_out_whole_with_a_gap_elsewhere():
    # Angles start at 0, so the seam looks straight at the wall x = 3; a doorway (open side)
    # on the left gives the grouping a gap.
    walls = np.array([[3.0, -2.0, 3.0, 2.0], [3.0, 2.0, -2.0, 2.0], [-2.0, -2.0, 3.0, -2.0]])
    scan = scan_of(walls, Pose2D(), full_circle(720, start=0.0))
    assert scan.is_full_circle and not np.all(scan.valid)
    res = extract_lines(scan)
    front = [ln for ln in res.lines if abs(ln.rho - 3.0) < 1e-9 and abs(ln.alpha) < 1e-9]
    assert len(front) == 1
    idx = front[0].indices
    assert 0 in idx and 719 in idx
    on_wall = int(np.count_nonzero(np.abs(scan.points()[:, 0] - 3) < 1e-9))
    assert on_wall - 2 <= front[0].n_points <= on_wall + 2  # corner points may go either way
    # In sweep order across the seam: ..., 718, 719, 0, 1, ...
    k = int(np.flatnonzero(idx == 719)[0])
    assert idx[k + 1] == 0


@pytest.mark.parametrize("start", [0.0, -math.pi, 1.0])
def test_closed_room_without_gap_merges_the_wall_cut_by_the_ring(start):
    walls = rectangle(-2.0, -1.5, 3.0, 2.5)
    scan = scan_of(walls, Pose2D(), full_circle(720, start=start))
    merged = extract_lines(scan)
    assert len(merged.lines) == 4
    assert merged.unassigned.size == 0
    unmerged = extract_lines(scan, LineParams(merge=False))
    assert len(unmerged.lines) >= 4


def test_partial_scan_never_wraps():
    walls = rectangle(-2.0, -2.0, 2.0, 2.0)
    angles = np.linspace(-math.pi + 0.05, math.pi - 0.05, 500)
    scan = scan_of(walls, Pose2D(), angles)
    assert not scan.is_full_circle
    res = extract_lines(scan)
    back = [
        ln for ln in res.lines if abs(ln.rho - 2.0) < 1e-2 and angle_diff(ln.alpha, math.pi) < 1e-2
    ]
    # The wall behind the sensor is cut by the gap of the field of view: two lines.
    assert len(back) == 2
    for ln in res.lines:
        assert np.all(np.diff(ln.indices) == 1)


# --------------------------------------------------------------------------- bridges


def _wall(ranges_fn=None, n=200):
    """A wall at x = 3 seen by n beams over +-0.8 rad (points 1.5-2.4 cm apart)."""
    a = np.linspace(-0.8, 0.8, n)
    return a, 3.0 / np.cos(a)


@pytest.mark.parametrize("value", [math.inf, math.nan])
def test_a_dropout_wider_than_max_dist_does_not_cut_the_wall(value):
    a, r = _wall()
    r[100:103] = value  # three beams dropped out: the points around them 8 cm apart
    scan = Scan(ranges=r, angles=a)
    params = LineParams(max_dist=0.05, max_skip=3)
    res = extract_lines(scan, params)
    assert len(res.lines) == 1 and res.lines[0].n_points == 197
    assert res.lines[0].rho == pytest.approx(3.0, abs=1e-9)
    # The lecture's grouping (no bridges) cuts the wall at the gap.
    assert len(extract_lines(scan, LineParams(max_dist=0.05, max_skip=0)).lines) == 2
    # A gap of more beams than max_skip is a cut.
    assert len(extract_lines(scan, LineParams(max_dist=0.05, max_skip=2)).lines) == 2


@pytest.mark.parametrize("factor", [0.4, 0.9, 1.2, 3.0])
def test_an_isolated_reading_in_front_or_behind_is_left_out(factor):
    a, r = _wall()
    r[77] *= factor  # a short (or random) reading in the middle of the wall
    scan = Scan(ranges=r, angles=a)
    res = extract_lines(scan)
    (ln,) = res.lines
    assert res.unassigned.tolist() == [77]
    assert 77 not in ln.indices and ln.n_points == 199
    assert ln.rho == pytest.approx(3.0, abs=1e-9) and abs(ln.alpha) < 1e-9
    cut = extract_lines(scan, LineParams(max_skip=0))
    assert len(cut.lines) == 2 and cut.unassigned.tolist() == [77]


def test_merge_bridges_an_outlier_that_split_off_a_wall_point():
    # The outlier is 20 cm in front of the wall, close enough (max_dist 0.25) to group with
    # its neighbour; the split cuts it off with a few wall points, the merge joins the wall.
    a, r = _wall()
    r[120] -= 0.2
    scan = Scan(ranges=r, angles=a)
    res = extract_lines(scan, LineParams(max_sigma=0.01))
    (ln,) = res.lines
    assert 120 in res.unassigned and res.unassigned.size <= 3
    assert ln.rho == pytest.approx(3.0, abs=1e-9)
    assert np.all(np.diff(ln.indices) <= 3)
    assert len(extract_lines(scan, LineParams(max_sigma=0.01, max_skip=0)).lines) == 2
    assert len(extract_lines(scan, LineParams(max_sigma=0.01, merge=False)).lines) == 2


def test_points_that_begin_the_next_surface_are_not_left_out():
    # Wall x = 3 up to y = 0, then a wall x = 3.5 from y = 0.02: the cut is real; a bridge
    # would have to leave out points that lie on the second wall.
    a = np.linspace(-0.6, 0.6, 240)
    r = np.where(np.tan(a) * 3.0 < 0.0, 3.0 / np.cos(a), 3.5 / np.cos(a))
    res = extract_lines(Scan(ranges=r, angles=a), LineParams(max_skip=4))
    assert sorted(round(ln.rho, 9) for ln in res.lines) == [3.0, 3.5]
    assert res.unassigned.size == 0


def test_collinear_walls_across_a_doorway_stay_two_lines():
    # Wall y = 2 with a 0.9 m doorway; through it the beams see a wall 3 m further back.
    walls = np.array([[-3.0, 2.0, -0.45, 2.0], [0.45, 2.0, 3.0, 2.0], [-3.0, 5.0, 3.0, 5.0]])
    for n in (90, 360, 1440):
        scan = scan_of(walls, Pose2D(), np.linspace(0.7, math.pi - 0.7, n))
        res = extract_lines(scan, LineParams(max_skip=3, min_points=3))
        near = [ln for ln in res.lines if abs(ln.rho - 2.0) < 1e-6]
        assert len(near) == 2, n
    # An opening into nothing (no return) looks like a dropout of that many beams: only
    # max_skip tells them apart (the documented limit of the dropout bridge).
    a = np.linspace(0.7, math.pi - 0.7, 360)
    r = 2.0 / np.sin(a)
    gap = np.abs(r * np.cos(a)) < 0.45
    r[gap] = math.inf
    scan = Scan(ranges=r, angles=a)
    assert len(extract_lines(scan, LineParams(max_skip=3)).lines) == 2
    assert len(extract_lines(scan, LineParams(max_skip=int(gap.sum()))).lines) == 1


def test_wall_across_the_seam_with_an_outlier_at_the_seam():
    walls = np.array([[3.0, -2.0, 3.0, 2.0], [3.0, 2.0, -2.0, 2.0], [-2.0, -2.0, 3.0, -2.0]])
    scan = scan_of(walls, Pose2D(), full_circle(720, start=0.0))
    r = np.array(scan.ranges)
    for k in (0, 719):
        rk = r.copy()
        rk[k] *= 0.5
        res = extract_lines(scan.with_ranges(rk))
        # A corner point of a neighbour may join the line (see the split rule): 1 mm.
        front = [ln for ln in res.lines if abs(ln.rho - 3.0) < 1e-3 and abs(ln.alpha) < 1e-3]
        assert len(front) == 1 and k in res.unassigned.tolist()
        assert 1 in front[0].indices and 718 in front[0].indices


def test_fragments_of_noisy_walls_with_outliers_are_rejoined():
    rng = np.random.default_rng(3)
    a = np.linspace(-0.7, 0.7, 400)
    counts = {0: 0, 2: 0}
    for _ in range(20):
        r = 3.0 / np.cos(a) + rng.normal(0, 0.005, a.size)
        spikes = rng.choice(np.arange(20, 380), 3, replace=False)
        r[spikes] *= rng.uniform(0.3, 0.9, 3)
        r[rng.choice(np.arange(20, 380), 2, replace=False)] = math.inf
        for skip in counts:
            counts[skip] += len(extract_lines(Scan(ranges=r, angles=a),
                                              LineParams(max_skip=skip)).lines)  # fmt: skip
    assert counts[2] == 20  # one wall, one line
    assert counts[0] > 60  # the lecture's grouping: the spikes cut it into pieces


# --------------------------------------------------------------------------- length


def test_min_length_drops_the_chords_of_a_round_object():
    # A pillar of radius 0.25 m at 2 m in front of a wall at 4 m.
    walls = np.array([[4.0, -4.0, 4.0, 4.0]])
    a = np.linspace(-0.7, 0.7, 700)
    r = cast(walls, Pose2D(), a)
    d = 2.0 * np.cos(a)
    disc = d * d - (4.0 - 0.0625)
    hit = disc >= 0
    r = np.where(hit, np.minimum(r, d - np.sqrt(np.where(hit, disc, 0.0))), r)
    rng = np.random.default_rng(0)
    scan = Scan(ranges=r + rng.normal(0, 0.005, a.size), angles=a)
    params = LineParams(max_sigma=0.015, min_points=10)
    arcs = [ln for ln in extract_lines(scan, params).lines if ln.rho < 3.0]
    assert arcs and max(ln.length for ln in arcs) < 0.25  # chords pass the sigma test
    kept = extract_lines(scan, LineParams(max_sigma=0.015, min_points=10, min_length=0.25))
    assert all(ln.rho > 3.0 for ln in kept.lines) and len(kept.lines) == 2
    assert kept.unassigned.size > sum(ln.n_points for ln in arcs) - 1


# --------------------------------------------------------------------------- covariance


def test_covariance_matches_monte_carlo():
    walls = np.array([[2.0, -1.5, 2.5, 2.0]])
    angles = np.linspace(-0.6, 0.7, 60)
    rng = np.random.default_rng(3)
    noise = 0.01
    params = LineParams(max_sigma=0.05, range_sigma=noise, max_dist=1.0)
    est, covs = [], []
    for _ in range(1000):
        res = extract_lines(scan_of(walls, Pose2D(), angles, noise=noise, rng=rng), params)
        (ln,) = res.lines
        est.append((ln.rho, ln.alpha))
        covs.append(ln.covariance)
    emp = np.cov(np.array(est).T)
    pred = np.mean(covs, axis=0)
    assert emp[0, 0] / pred[0, 0] == pytest.approx(1.0, abs=0.15)
    assert emp[1, 1] / pred[1, 1] == pytest.approx(1.0, abs=0.15)
    corr_e = emp[0, 1] / math.sqrt(emp[0, 0] * emp[1, 1])
    corr_p = pred[0, 1] / math.sqrt(pred[0, 0] * pred[1, 1])
    assert corr_e == pytest.approx(corr_p, abs=0.1)
    (truth,) = wall_lines(walls, Pose2D())
    mean = np.mean(est, axis=0)
    assert mean[0] == pytest.approx(truth.rho, abs=3 * math.sqrt(pred[0, 0] / 1000) + 1e-5)


def test_per_beam_range_sigma_scales_the_covariance():
    a = np.linspace(-0.5, 0.5, 41)
    scan = Scan(ranges=2.0 / np.cos(a), angles=a)
    one = extract_lines(scan, LineParams(range_sigma=0.01)).lines[0].covariance
    two = extract_lines(scan, range_sigma=np.full(41, 0.02)).lines[0].covariance
    np.testing.assert_allclose(two, 4 * one, rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(one) > 0)
    with pytest.raises(ValueError, match=r"range_sigma must be a scalar or have shape \(41,\)"):
        extract_lines(scan, range_sigma=np.ones(3))
    with pytest.raises(ValueError, match="range_sigma must be finite and > 0"):
        extract_lines(scan, range_sigma=0.0)


# --------------------------------------------------------------------------- partition


def _check_partition(scan: Scan, res: LineExtraction, params: LineParams) -> None:
    valid_beams = np.flatnonzero(scan.valid)
    on_lines = np.concatenate([ln.indices for ln in res.lines] + [np.empty(0, np.int64)])
    everything = np.concatenate([on_lines, res.unassigned])
    assert everything.size == valid_beams.size  # nothing duplicated
    assert np.array_equal(np.sort(everything), valid_beams)  # nothing dropped
    assert np.array_equal(res.unassigned, np.sort(res.unassigned))
    rank = np.full(len(scan), -1)
    rank[valid_beams] = np.arange(valid_beams.size)
    m = valid_beams.size
    for i, ln in enumerate(res.lines):
        assert isinstance(ln, ExtractedLine)
        assert ln.n_points >= params.min_points
        assert ln.sigma < params.max_sigma
        assert ln.length >= params.min_length * (1 - 1e-9)
        assert np.all(res.labels[ln.indices] == i)
        # Consecutive valid points (cyclically), but for holes of at most max_skip points
        # that a bridge left out or a merge stepped over.
        steps = np.diff(rank[ln.indices]) % m
        assert np.all((steps >= 1) & (steps <= params.max_skip + 1))
        assert not ln.indices.flags.writeable
    assert np.all(res.labels[res.unassigned] == -1)
    assert np.count_nonzero(res.labels >= 0) == on_lines.size


ranges_st = st.lists(
    st.one_of(
        st.floats(0.0, 8.0),
        st.sampled_from([math.nan, math.inf, -math.inf]),
    ),
    min_size=0,
    max_size=120,
)


@settings(deadline=None, max_examples=150)
@given(
    ranges=ranges_st,
    full=st.booleans(),
    smooth=st.booleans(),
    params=st.builds(
        LineParams,
        max_dist=st.floats(0.05, 2.0),
        max_sigma=st.floats(0.001, 0.3),
        min_points=st.integers(2, 8),
        merge=st.booleans(),
        max_skip=st.integers(0, 4),
        min_length=st.sampled_from([0.0, 0.0, 0.05, 0.5]),
    ),
)
def test_every_valid_point_is_on_exactly_one_line_or_unassigned(ranges, full, smooth, params):
    r = np.array(ranges, dtype=np.float64)
    if smooth and r.size:
        # Piecewise-smooth ranges so that lines actually occur.
        r = np.where(np.isfinite(r), 2.0 + 0.1 * np.cumsum(np.nan_to_num(r, posinf=0) > 4), r)
    n = r.size
    inc = 2 * math.pi / n if (full and n > 1) else 0.01
    scan = Scan.uniform(-math.pi, inc, r, range_max=7.5)
    res = extract_lines(scan, params)
    _check_partition(scan, res, params)


@settings(deadline=None, max_examples=60)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(20, 400), skip=st.integers(0, 3))
def test_partition_and_merge_on_random_rooms(seed, n, skip):
    rng = np.random.default_rng(seed)
    verts = rng.uniform(-5, 5, (6, 2))
    walls = np.hstack([verts, np.roll(verts, -1, 0)])
    scan = scan_of(walls, Pose2D(*rng.uniform(-0.5, 0.5, 2)), full_circle(n), noise=0.01, rng=rng)
    params = LineParams(max_sigma=0.03, min_points=3, max_skip=skip)
    res = extract_lines(scan, params)
    _check_partition(scan, res, params)
    # After merging, no two lines that touch in sweep order still fit one line (the end-point
    # test after the merge may leave such a pair, so it is off here).
    params = LineParams(max_sigma=0.03, min_points=3, max_skip=skip, end_sigmas=0.0)
    res = extract_lines(scan, params)
    _check_partition(scan, res, params)
    r = np.where(scan.valid, scan.ranges, 0.0)
    pts = np.stack([r * np.cos(scan.angles), r * np.sin(scan.angles)], 1)
    rank = np.full(len(scan), -1)
    rank[np.flatnonzero(scan.valid)] = np.arange(scan.valid.sum())
    m = int(scan.valid.sum())
    k = len(res.lines)
    for i in range(k):
        a, b = res.lines[i], res.lines[(i + 1) % k]
        if a is b or (rank[b.indices[0]] - rank[a.indices[-1]]) % m != 1:
            continue
        near = np.linalg.norm(pts[b.indices[0]] - pts[a.indices[-1]]) <= params.max_dist
        if near:
            _, _, sigma = _tls(pts[np.concatenate([a.indices, b.indices])])
            assert sigma >= params.max_sigma * (1 - 1e-9)


def test_same_input_same_output():
    scan = scan_of(rectangle(-2, -2, 3, 2), Pose2D(), full_circle(360), noise=0.01, rng=5)
    a, b = extract_lines(scan), extract_lines(scan)
    assert np.array_equal(a.hessian(), b.hessian())
    assert np.array_equal(a.segments(), b.segments())


# --------------------------------------------------------------------------- edge cases


def test_empty_single_and_invalid_scans_give_no_lines():
    empty = extract_lines(Scan(ranges=np.empty(0), angles=np.empty(0)))
    assert empty.lines == () and empty.unassigned.size == 0 and empty.labels.size == 0
    assert empty.segments().shape == (0, 4) and empty.hessian().shape == (0, 2)
    one = extract_lines(Scan(ranges=[1.0], angles=[0.0]))
    assert one.lines == () and one.unassigned.tolist() == [0]
    bad = extract_lines(Scan.uniform(0.0, 0.01, [math.nan, math.inf, -math.inf, 5.0]))
    assert bad.lines == () and bad.unassigned.tolist() == [3]
    assert bad.labels.tolist() == [-1, -1, -1, -1]


def test_coincident_points_are_no_line():
    scan = Scan.uniform(0.0, 0.01, np.zeros(10))  # range 0: every point at the sensor
    res = extract_lines(scan)
    assert res.lines == () and res.unassigned.size == 10


def test_readings_outside_the_range_limits_are_not_points():
    a = np.linspace(-0.5, 0.5, 21)
    r = 2.0 / np.cos(a)
    r[10] = 50.0
    res = extract_lines(Scan(ranges=r, angles=a, range_max=10.0))
    assert len(res.lines) == 1 and 10 not in res.lines[0].indices
    assert res.lines[0].n_points == 20


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"max_dist": 0.0}, ValueError, "max_dist must be finite and > 0, got 0.0"),
        ({"max_dist": -1.0}, ValueError, "max_dist must be finite and > 0"),
        ({"max_dist": math.nan}, ValueError, "max_dist must be finite"),
        ({"max_dist": "1"}, TypeError, "max_dist must be a real number"),
        ({"max_sigma": 0}, ValueError, "max_sigma must be finite and > 0"),
        ({"max_sigma": -0.1}, ValueError, "max_sigma must be finite and > 0"),
        ({"min_points": 0}, ValueError, "min_points must be >= 2, got 0"),
        ({"min_points": -3}, ValueError, "min_points must be >= 2"),
        ({"min_points": 2.5}, TypeError, "min_points must be an int"),
        ({"min_points": True}, TypeError, "min_points must be an int"),
        ({"range_sigma": 0.0}, ValueError, "range_sigma must be finite and > 0"),
        ({"range_sigma": -0.01}, ValueError, "range_sigma must be finite and > 0"),
        ({"merge": 1}, TypeError, "merge must be a bool"),
        ({"reassign": 1}, TypeError, "reassign must be a bool"),
        ({"end_sigmas": -1.0}, ValueError, "end_sigmas must be >= 0, got -1.0"),
        ({"end_sigmas": math.inf}, ValueError, "end_sigmas must be in"),
        ({"end_sigmas": None}, TypeError, "end_sigmas must be a real number"),
        ({"max_skip": -1}, ValueError, "max_skip must be >= 0, got -1"),
        ({"max_skip": 1.0}, TypeError, "max_skip must be an int"),
        ({"min_length": -0.1}, ValueError, "min_length must be >= 0, got -0.1"),
        ({"min_length": math.inf}, ValueError, "min_length must be in"),
        ({"min_length": "0"}, TypeError, "min_length must be a real number"),
    ],
)
def test_line_params_validation(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        LineParams(**kwargs)


def test_extract_lines_argument_types():
    with pytest.raises(TypeError, match="scan must be a processing.types.Scan, got ndarray"):
        extract_lines(np.ones(5))
    scan = Scan.uniform(0.0, 0.1, [1.0, 1.0])
    with pytest.raises(TypeError, match="params must be a LineParams, got dict"):
        extract_lines(scan, {"max_dist": 1.0})
