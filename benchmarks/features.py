"""Line and corner features, segment merging and scan filters: quality and speed in one run.

Scans: the ``office`` world (``worlds.load("office")``) scanned through ``sim`` from sensor
poses along the robot's route (a 60 s run of the default scenario, one pose every 0.5 s);
every scan is cast with ``sim.lidar.simulate_scan`` from a still sensor, so the truth pose is
exact. Three sensors (360 beams over 360 deg, 720 over 360 deg, 1081 over 270 deg = a
Hokuyo UTM-30LX) and two noise models: ``gauss``, 1 cm Gaussian range noise only, and
``real``, the UTM-30LX's own outliers (beam mixture, dropout, mixed pixels) with 1 cm
Gaussian noise.

Truth: `processing.geometry.visibility.visible_segments` from the scan's pose and field of
view. A visible wall counts when a noiseless scan puts at least ``MIN_BEAMS`` consecutive
beams on it with neighbours at most ``MAX_GAP`` apart (what an extractor with these
grouping thresholds can find at all); the shorter, grazing or sparsely hit ones are
"ignored" (a detection matched to one is neither a true nor a false positive). Scores are
Nguyen et al.'s (2005), pooled over all scans (`processing.metrics.features`).

Split-and-merge runs with the bridges over dropouts and isolated readings, the breakpoint
re-assignment, the end-point test and a 25 cm shortest line (`processing.features.lines`),
with one point fewer than a wall needs to count (the count is of noiseless beams; a mixed
pixel at a surface's edge takes one). Comparison rows: ``min_points`` equal to the count;
without the breakpoint re-assignment and the end-point test; and "lecture", also without
the bridges and the length (``max_skip=0``, ``min_length=0``), the plain algorithm of the
lecture.

Precision: the standard deviations of the rho and alpha errors at 1 cm range noise pooled
over all true walls, and per line quality (points on the line), each beside the "limit":
the RMS of the lines' own predicted standard deviations, which a consistent estimator
reaches; z is the spread of error over predicted standard deviation. The last table lists
the issue's goals per beam count (360/720/1081) with the measured figures.

Speed: the median over repeats of extracting every scan, as scans per second of wall-clock
and of process CPU time; the machine's load average is printed beside the timings.
scikit-image (a peer with a probabilistic Hough) is not installed in the environment, so
Hough, RANSAC and split-and-merge are timed against straightforward numpy implementations of
the same algorithms, written here (and said so in the table); clustering is timed against
``scipy.cluster.hierarchy.linkage`` (a real peer in the same run). Every filter of
`processing.filters` is timed at 1081 beams (goal <= 100 us) and scored against the
per-beam corruption truth (`processing.metrics.filters`).

Run: ``.venv/bin/python benchmarks/features.py`` (``--quick`` for fewer scans and repeats).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import worlds
from processing import filters as F
from processing.clustering import agglomerate, pairwise_distances
from processing.features import (
    CornerParams,
    HoughParams,
    LineParams,
    MergeParams,
    RansacParams,
    extract_corners,
    extract_lines,
    extract_lines_hough,
    extract_lines_ransac,
    merge_segments,
    segment_lines,
)
from processing.geometry import cast_scan
from processing.geometry.visibility import visible_segments
from processing.metrics.features import CornerScore, LineScore, score_corners, score_lines
from processing.metrics.filters import score_filter
from processing.types import Pose2D, Scan
from sim.lidar import GaussianRange, LidarSpec, NoiseSpec, SweepScene, simulate_scan
from sim.lidar_presets import lidar_preset
from sim.lidar_scene import StaticScene
from sim.scenario import Scenario, run

RANGE_MAX = 30.0
MAX_GAP = 0.25  # grouping distance of all three extractors, metres
MIN_BEAMS = 10  # beams a wall needs to count as detectable
INNER = 20  # calls per timing sample of the filters
WELL_SEEN = 40  # beams of a well-seen wall (the precision of these is shown too)
SIGMA = 0.01  # range noise, metres

MIN_LENGTH = 0.25  # shortest split-and-merge line, metres (chords of chairs are shorter)
# One point fewer than a wall needs to count: the count is of noiseless beams, and the
# UTM-30LX's mixed pixel at a surface's edge takes one of them (at 1081 beams a third of the
# walls missed with min_points = MIN_BEAMS had just one beam too few; the row "min_points 10"
# shows that setting).
SPLIT_MERGE = LineParams(max_dist=MAX_GAP, max_sigma=0.015, min_points=MIN_BEAMS - 1,
                         range_sigma=SIGMA, min_length=MIN_LENGTH)  # fmt: skip
AT_COUNT = replace(SPLIT_MERGE, min_points=MIN_BEAMS)
NO_REFINE = replace(SPLIT_MERGE, reassign=False, end_sigmas=0.0)
LECTURE = replace(SPLIT_MERGE, max_skip=0, min_length=0.0, reassign=False, end_sigmas=0.0)
HOUGH = HoughParams(max_gap=MAX_GAP, min_points=MIN_BEAMS, min_votes=MIN_BEAMS, range_sigma=SIGMA)
RANSAC = RansacParams(max_gap=MAX_GAP, min_points=MIN_BEAMS, min_inliers=6, max_failures=5,
                      range_sigma=SIGMA)  # fmt: skip


# --------------------------------------------------------------------------- scans


@dataclass(frozen=True)
class Case:
    """One benchmark scan with its truth."""

    scan: Scan
    pose: Pose2D
    truth: object  # sim.lidar.BeamTruth
    visible: object  # Visibility
    beams_on: np.ndarray  # per visible sub-segment (see beams_on)

    @property
    def ignore(self) -> np.ndarray:
        """Visible walls an extractor cannot find (fewer than MIN_BEAMS beams)."""
        return self.beams_on < MIN_BEAMS

    @property
    def ignore_short(self) -> np.ndarray:
        """Visible walls that are not well seen (fewer than WELL_SEEN beams)."""
        return self.beams_on < WELL_SEEN


def sensors() -> dict[int, LidarSpec]:
    utm = lidar_preset("hokuyo_utm_30lx")
    full = {
        n: LidarSpec.from_fov(f"bench-{n}", 2 * math.pi, beams=n, range_max=RANGE_MAX,
                              beam_divergence=utm.beam_divergence,
                              range_resolution=utm.range_resolution, noise=utm.noise)
        for n in (360, 720)
    }  # fmt: skip
    return {**full, 1081: replace(utm, range_max=RANGE_MAX)}


def noises(spec: LidarSpec) -> dict[str, NoiseSpec]:
    return {
        "gauss": NoiseSpec((GaussianRange(SIGMA),)),
        "real": spec.noise.with_stages(GaussianRange(SIGMA)),
    }


def office_poses(count: int) -> list[Pose2D]:
    spec = worlds.load("office")
    rec = run(Scenario(world="office", sensor="rplidar_a1", noise="none", duration=60.0, seed=0))
    mount = Pose2D(*spec.sensor_mount)
    idx = np.linspace(0, rec.true_poses.shape[0] - 1, count).round().astype(int)
    return [Pose2D(*rec.true_poses[i]) @ mount for i in idx]


def beams_on(visible, scan: Scan, pose: Pose2D, index, circles) -> np.ndarray:
    """Beams on each visible sub-segment.

    The longest run of consecutive beams of a noiseless scan on it whose neighbouring points
    are at most ``MAX_GAP`` apart.
    """
    hits = cast_scan(pose, scan.angles, RANGE_MAX, index=index, circles=circles)
    ok = np.isfinite(hits.ranges)
    r = np.where(ok, hits.ranges, 0.0)
    p = np.stack((r * np.cos(scan.angles), r * np.sin(scan.angles)), axis=1)
    seg = visible.local_segments
    best = np.zeros(seg.shape[0], dtype=np.int64)
    for i, s in enumerate(seg):
        a, b = s[:2], s[2:]
        ab = b - a
        t = np.clip(((p - a) @ ab) / max(ab @ ab, 1e-300), 0.0, 1.0)
        on = ok & (np.hypot(*(p - a - t[:, None] * ab).T) < 1e-6)
        beams = np.flatnonzero(on)
        if beams.size == 0:
            continue
        gaps = np.hypot(*np.diff(p[beams], axis=0).T) > MAX_GAP
        gaps |= np.diff(beams) > 1
        best[i] = np.diff(np.flatnonzero(np.concatenate(([True], gaps, [True])))).max()
    return best


def make_cases(spec: LidarSpec, noise: NoiseSpec, poses, seed: int) -> list[Case]:
    geo = worlds.load("office").geometry()
    static = StaticScene.from_geometry(geo)
    rng = np.random.default_rng(seed)
    full = spec.beams * spec.angle_increment >= 2 * math.pi - 1e-9
    a0 = spec.angle_min
    a1 = a0 + 2 * math.pi if full else spec.angles[-1]
    cases = []
    for pose in poses:
        scan, truth = simulate_scan(spec, noise, SweepScene(static, pose), rng)
        vis = visible_segments(geo.segments, pose, range_max=RANGE_MAX, angle_min=a0,
                               angle_max=a1, circles=geo.circles, index=static.index)  # fmt: skip
        cases.append(Case(scan, pose, truth, vis, beams_on(vis, scan, pose, static.index,
                                                          geo.circles)))  # fmt: skip
    return cases


# --------------------------------------------------------------------------- numpy baselines


def _tls(p):
    c = p.mean(axis=0)
    w, v = np.linalg.eigh(np.cov((p - c).T, bias=True))
    n = v[:, 0]
    return n, float(c @ n), math.sqrt(max(w[0], 0.0))


def _runs(idx, pts, gap):
    cut = np.flatnonzero(np.hypot(*np.diff(pts[idx], axis=0).T) > gap) + 1
    return np.split(idx, cut)


def numpy_split_merge(scan: Scan, p: LineParams):
    """Recursive split-and-merge with numpy (no merge step), the textbook way."""
    pts = scan.points()
    out = []

    def split(idx):
        if idx.size < p.min_points:
            return
        _n, _r, s = _tls(pts[idx])
        if s < p.max_sigma:
            out.append(idx)
            return
        a, b = pts[idx[0]], pts[idx[-1]]
        e, q = b - a, pts[idx] - a
        d = np.abs(e[0] * q[:, 1] - e[1] * q[:, 0]) / max(math.hypot(*e), 1e-12)
        k = int(np.argmax(d[1:-1])) + 1 if idx.size > 2 else 1
        split(idx[: k + 1])
        split(idx[k + 1 :])

    for g in _runs(np.arange(pts.shape[0]), pts, p.max_dist):
        split(g)
    return out


def numpy_hough(scan: Scan, p: HoughParams):
    """Hough with np.add.at voting, scipy maximum_filter peaks and per-peak numpy support."""
    from scipy.ndimage import maximum_filter

    pts = scan.points()
    t = math.ceil(math.pi / p.theta_resolution)
    th = np.arange(t) * math.pi / t
    rmax = np.hypot(*pts.T).max()
    nr = 2 * math.ceil(rmax / p.rho_resolution)
    rho = pts @ np.stack((np.cos(th), np.sin(th)))
    j = np.clip(np.floor(rho / p.rho_resolution).astype(int) + nr // 2, 0, nr - 1)
    acc = np.zeros((t, nr), dtype=np.int64)
    np.add.at(acc, (np.broadcast_to(np.arange(t), j.shape), j), 1)
    peak = (acc == maximum_filter(acc, size=(7, 11), mode="nearest")) & (acc >= p.min_votes)
    kk, jj = np.nonzero(peak)
    order = np.argsort(-acc[kk, jj], kind="stable")
    free = np.ones(pts.shape[0], dtype=bool)
    out = []
    for k, jc in zip(kk[order], jj[order], strict=True):
        n = np.array([math.cos(th[k]), math.sin(th[k])])
        r = (jc - nr // 2 + 0.5) * p.rho_resolution
        sel = np.flatnonzero(free & (np.abs(pts @ n - r) <= p.distance))
        if sel.size < p.min_points:
            continue
        n, r, _ = _tls(pts[sel])
        sel = np.flatnonzero(free & (np.abs(pts @ n - r) <= p.distance))
        for run_ in _runs(sel, pts, p.max_gap):
            if run_.size >= p.min_points and _tls(pts[run_])[2] < p.max_sigma:
                free[run_] = False
                out.append(run_)
    return out


def numpy_ransac(scan: Scan, p: RansacParams, rng):
    """RANSAC with all hypotheses of a round scored at once as a (iterations, M) matrix."""
    pts = scan.points()
    pool = np.arange(pts.shape[0])
    out = []
    for _ in range(p.max_lines):
        if pool.size < p.min_inliers:
            break
        ij = rng.integers(0, pool.size, (p.iterations, 2))
        a, b = pts[pool[ij[:, 0]]], pts[pool[ij[:, 1]]]
        d = b - a
        nrm = np.hypot(*d.T)
        good = nrm > 0
        n = np.stack((-d[:, 1], d[:, 0]), axis=1)[good] / nrm[good, None]
        r = np.einsum("ij,ij->i", n, a[good])
        cnt = (np.abs(pts[pool] @ n.T - r) <= p.threshold).sum(axis=0)
        best = int(np.argmax(cnt))
        inl = pool[np.abs(pts[pool] @ n[best] - r[best]) <= p.threshold]
        if inl.size < p.min_inliers:
            break
        n2, r2, _ = _tls(pts[inl])
        inl = pool[np.abs(pts[pool] @ n2 - r2) <= p.threshold]
        out.extend(rr for rr in _runs(inl, pts, p.max_gap) if rr.size >= p.min_points)
        pool = np.setdiff1d(pool, inl)
    return out


# --------------------------------------------------------------------------- timing


def median_time(fn: Callable[[], object], repeats: int, clock=time.perf_counter) -> float:
    fn()
    samples = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        samples.append(clock() - t0)
    return statistics.median(samples)


def table(title: str, header: list[str], rows: list[list[str]], note: str = "") -> None:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    print(f"\n{title}")
    print("  ".join(h.rjust(w) if i else h.ljust(w) for i, (h, w) in
                    enumerate(zip(header, widths, strict=True))))  # fmt: skip
    for r in rows:
        print("  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in
                        enumerate(zip(r, widths, strict=True))))  # fmt: skip
    if note:
        print(note)


# --------------------------------------------------------------------------- sections


def extractors():
    return {
        "split-and-merge": lambda s: extract_lines(s, SPLIT_MERGE),
        "hough": lambda s: extract_lines_hough(s, HOUGH),
        "ransac": lambda s: extract_lines_ransac(s, RANSAC, rng=0),
    }


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@dataclass
class Matches:
    """Per-match errors of an extractor over many scans (pooled)."""

    score: LineScore
    frags: int
    drho: np.ndarray  # metres
    dalpha: np.ndarray  # radians
    sd_rho: np.ndarray  # the line's own predicted standard deviations
    sd_alpha: np.ndarray
    points: np.ndarray  # points on the matched line

    def z(self) -> tuple[float, float]:
        """Standard deviation of error / predicted standard deviation (1 = noise limit)."""
        if not self.drho.size:
            return math.nan, math.nan
        return float(np.std(self.drho / self.sd_rho)), float(np.std(self.dalpha / self.sd_alpha))


def _breakdown(found, cases, ignore: str) -> Matches:
    """Pooled score, fragments among the false positives, and every match's errors.

    A fragment is an unmatched detection within the match thresholds of a counted wall.
    """
    scores, frags = [], 0
    cols = {k: [] for k in ("dr", "da", "sr", "sa", "n")}
    for f, c in zip(found, cases, strict=True):
        ign = getattr(c, ignore)
        s = score_lines(f, c.visible, ignore=ign)
        scores.append(s)
        tru = np.array(c.visible.local_segments)
        if not len(f.lines) or not len(tru):
            continue
        ht = segment_lines(tru)
        hd = np.array([[ln.rho, ln.alpha] for ln in f.lines])
        da = _wrap(hd[None, :, 1] - ht[:, None, 1])
        da2 = _wrap(hd[None, :, 1] + np.pi - ht[:, None, 1])
        flip = np.abs(da2) < np.abs(da)
        dalpha = np.where(flip, da2, da)
        drho = np.where(flip, -hd[None, :, 0], hd[None, :, 0]) - ht[:, None, 0]
        near = (np.abs(drho) <= 0.1) & (np.abs(dalpha) <= math.radians(5.0))
        for j in np.flatnonzero(s.detected_match < 0):
            frags += bool(np.any(near[~ign, j]))
        for i in np.flatnonzero((s.match >= 0) & ~ign):
            j = s.match[i]
            ln = f.lines[j]
            cols["dr"].append(drho[i, j])
            cols["da"].append(dalpha[i, j])
            cols["sr"].append(math.sqrt(ln.covariance[0, 0]))
            cols["sa"].append(math.sqrt(ln.covariance[1, 1]))
            cols["n"].append(getattr(ln, "n_points", 0))
    a = {k: np.asarray(v, dtype=np.float64) for k, v in cols.items()}
    return Matches(LineScore.combine(scores), frags, a["dr"], a["da"], a["sr"], a["sa"], a["n"])


def _std(x: np.ndarray) -> float:
    return float(np.std(x, ddof=1)) if x.size >= 2 else math.nan


def _mark(ok: bool) -> str:
    return "yes" if ok else "NO"


def quality(all_cases, goals: dict) -> None:
    rows = []
    for (beams, noise), cases in all_cases.items():
        fns = {"split-and-merge": extractors()["split-and-merge"],
               f"  min_points {MIN_BEAMS} (= count)": lambda s: extract_lines(s, AT_COUNT),
               "  no breakpoints, no end test": lambda s: extract_lines(s, NO_REFINE),
               "  lecture (plain grouping, merge)": lambda s: extract_lines(s, LECTURE)}
        fns.update({k: v for k, v in extractors().items() if k != "split-and-merge"})
        if noise == "real":
            fns["speckle + split-and-merge"] = lambda s: extract_lines(F.speckle_filter(s),
                                                                       SPLIT_MERGE)  # fmt: skip
        for name, fn in fns.items():
            found = [fn(c.scan) for c in cases]
            m = _breakdown(found, cases, "ignore")
            s = m.score
            w = _breakdown(found, cases, "ignore_short").score
            zr, za = m.z()
            goals[(beams, noise, name.strip())] = s
            tp, fp = s.true_positive_rate, s.false_positive_rate
            if name == "split-and-merge":
                goal = f"TP {_mark(tp >= 0.95)} FP {_mark(fp <= 0.06)}"
            elif name in ("hough", "ransac"):
                goal = f"FP {_mark(fp <= 0.10)}"
            else:
                goal = ""
            rows.append([f"{beams} {noise}", name, f"{s.n_true}", f"{s.n_detected}",
                         f"{100 * tp:.1f}", f"{100 * fp:.1f}", f"{m.frags}",
                         f"{1000 * s.sigma_rho:.1f}", f"{math.degrees(s.sigma_alpha):.3f}",
                         f"{zr:.2f}", f"{za:.2f}", f"{100 * s.length_recall:.1f}",
                         f"{w.n_true}", f"{100 * w.true_positive_rate:.1f}",
                         f"{1000 * w.sigma_rho:.1f}", f"{math.degrees(w.sigma_alpha):.3f}",
                         goal])  # fmt: skip
    table(
        "Line extraction quality (Nguyen et al. 2005 scores, pooled over all scans), per beam "
        "count",
        ["scans", "extractor", "true", "found", "TP %", "FP %", "frag", "s_rho mm",
         "s_alpha deg", "z_rho", "z_alpha", "len rec %", "| well-seen", "TP %", "s_rho mm",
         "s_alpha deg", "goal met"], rows,
        f"  true: visible walls with >= {MIN_BEAMS} beams (gaps <= {MAX_GAP} m); well-seen: "
        f">= {WELL_SEEN} beams. TP = matches / true walls, FP = unmatched\n"
        "  detections / detections (one-to-one matches: a second fragment of a wall is a false "
        "positive; 'frag' counts those among the FP).\n"
        "  s_rho, s_alpha: standard deviation of the errors over the matches (Nguyen's "
        "precision), by line quality in the next table.\n"
        "  z: standard deviation of error / the line's predicted standard deviation (1 = a "
        "consistent estimate at the noise limit).\n"
        f"  split-and-merge: {SPLIT_MERGE};\n"
        f"  'min_points {MIN_BEAMS}': as many points as a wall needs to count; 'no breakpoints,"
        " no end test': reassign=False, end_sigmas=0;\n"
        "  'lecture': also max_skip=0, min_length=0 (the grouping and merge of the lecture "
        "without bridges).\n"
        "  goals: split-and-merge TP >= 95 %, FP <= 6 % (default noise = 'real'); Hough and "
        "RANSAC FP <= 10 % (Nguyen: 30 %).",
    )  # fmt: skip


#: Bins of points on a line for the precision table: [lo, hi).
POINT_BINS = ((MIN_BEAMS - 1, 20), (20, 40), (40, 80), (80, 10**9))


def precision(all_cases, goals: dict) -> None:
    """Sigma of the errors per line quality at 1 cm range noise, against the noise limit."""
    rows = []
    for (beams, noise), cases in all_cases.items():
        if noise != "gauss":
            continue
        found = [extract_lines(c.scan, SPLIT_MERGE) for c in cases]
        m = _breakdown(found, cases, "ignore")
        well = _breakdown(found, cases, "ignore_short")
        sel = [("all true walls", m, np.ones(m.drho.size, dtype=bool))]
        for lo, hi in POINT_BINS:
            label = f"{lo}-{hi - 1} points" if hi < 10**9 else f">= {lo} points"
            sel.append((f"  {label}", m, (m.points >= lo) & (m.points < hi)))
        sel.append((f"well-seen walls (>= {WELL_SEEN} beams)", well,
                    np.ones(well.drho.size, dtype=bool)))  # fmt: skip
        for label, mm, k in sel:
            dr, da = mm.drho[k], mm.dalpha[k]
            lim_r = float(np.sqrt(np.mean(mm.sd_rho[k] ** 2))) if k.any() else math.nan
            lim_a = float(np.sqrt(np.mean(mm.sd_alpha[k] ** 2))) if k.any() else math.nan
            zr = float(np.std(dr / mm.sd_rho[k])) if k.any() else math.nan
            za = float(np.std(da / mm.sd_alpha[k])) if k.any() else math.nan
            sr, sa = _std(dr), _std(da)
            goals[(beams, "precision", label.strip())] = (sr, sa, lim_r, lim_a)
            ok = sr <= 0.008 and sa <= math.radians(0.2)
            rows.append([f"{beams}", label, f"{int(k.sum())}", f"{1000 * sr:.1f}",
                         f"{math.degrees(sa):.3f}", f"{1000 * lim_r:.1f}",
                         f"{math.degrees(lim_a):.3f}", f"{zr:.2f}", f"{za:.2f}",
                         f"{1000 * float(np.mean(dr)) if dr.size else math.nan:.2f}",
                         _mark(ok)])  # fmt: skip
    table(
        "Split-and-merge precision per line quality, 1 cm Gaussian range noise ('gauss'), "
        "per beam count",
        ["beams", "matched lines", "n", "s_rho mm", "s_alpha deg", "limit s_rho mm",
         "limit s_alpha deg", "z_rho", "z_alpha", "mean drho mm", "<= 8 mm, 0.2 deg"], rows,
        "  limit: RMS over the lines of each line's own predicted standard deviation (first-"
        "order propagation of the 1 cm range noise,\n"
        "  Arras & Siegwart 1997), the sigma a consistent estimator reaches on these lines; "
        "z = 1 means the errors are at that limit.\n"
        "  The pooled sigma is the spread of a mixture: short, far lines with 9-20 points "
        "have a limit of centimetres, and the more beams\n"
        "  a sensor has, the more of them reach the count of true walls. The last column says "
        "where the goal holds.",
    )  # fmt: skip


def _load() -> str:
    try:
        one, five, _ = os.getloadavg()
    except OSError:
        return "load unknown"
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min) on {os.cpu_count()} cores"


def speed(all_cases, repeats: int, goals: dict) -> None:
    rows = []
    baselines = {
        "split-and-merge": lambda s: numpy_split_merge(s, SPLIT_MERGE),
        "hough": lambda s: numpy_hough(s, HOUGH),
        "ransac": lambda s: numpy_ransac(s, RANSAC, np.random.default_rng(0)),
    }
    before = _load()
    for (beams, noise), cases in all_cases.items():
        if noise != "real":
            continue
        scans = [c.scan for c in cases]
        for name, fn in extractors().items():
            ours = median_time(lambda fn=fn, ss=scans: [fn(s) for s in ss], repeats)
            cpu = median_time(lambda fn=fn, ss=scans: [fn(s) for s in ss], repeats,
                              time.process_time)  # fmt: skip
            base_fn = baselines[name]
            base = median_time(lambda f=base_fn, ss=scans: [f(s) for s in ss],
                               max(1, repeats // 3))  # fmt: skip
            rate, cpu_rate = len(scans) / ours, len(scans) / max(cpu, 1e-12)
            goals[(beams, "speed", name)] = (rate, cpu_rate)
            need = 2000 if name == "split-and-merge" else 100
            goal = (f">= {need:,}: cpu {_mark(cpu_rate >= need)}, wall {_mark(rate >= need)}"
                    if name != "split-and-merge" or beams == 720 else "")  # fmt: skip
            rows.append([f"{beams}", name, f"{len(scans) / base:,.0f}", f"{rate:,.0f}",
                         f"{cpu_rate:,.0f}", f"{base / ours:.1f}x",
                         f"{1e3 * ours / len(scans):.3f}", goal])  # fmt: skip
    table(
        "Line extraction speed, office scans with realistic noise (scans/s, median of "
        f"{repeats} repeats)",
        ["beams", "extractor", "numpy baseline", "scanbench", "cpu-time rate", "ratio",
         "ms/scan", "goal"], rows,
        "  peer: scikit-image is not installed, so each row times a straightforward numpy\n"
        "  implementation of the same algorithm written in this script (numpy_*). cpu-time "
        "rate: scans per second of process CPU time\n"
        "  (less sensitive to other load). goals: split-and-merge >= 2,000 scans/s at 720; "
        "Hough and RANSAC >= 100 scans/s.\n"
        f"  {before} before, {_load()} after this table.",
    )  # fmt: skip


def corners(all_cases) -> None:
    rows = []
    params = CornerParams(line=SPLIT_MERGE)
    for (beams, noise), cases in all_cases.items():
        found = [extract_corners(c.scan, params) for c in cases]
        both = [
            np.any(c.ignore[c.visible.corner_segments], axis=1)
            if c.visible.corner_segments.size
            else np.zeros(0, dtype=bool)
            for c in cases
        ]
        s = CornerScore.combine(
            [score_corners(f, c.visible, max_distance=0.1, ignore=ign)
             for f, c, ign in zip(found, cases, both, strict=True)]
        )  # fmt: skip
        a = CornerScore.combine(
            [score_corners(f, c.visible, max_distance=0.1)
             for f, c in zip(found, cases, strict=True)]
        )  # fmt: skip
        rows.append([f"{beams} {noise}", f"{s.n_true}", f"{s.n_detected}",
                     f"{100 * s.recall:.1f}", f"{100 * s.false_positive_rate:.1f}",
                     f"{1000 * s.mean_error:.1f}", f"{1000 * s.rms_error:.1f}",
                     f"{a.n_true}", f"{100 * a.recall:.1f}"])  # fmt: skip
    table(
        f"Corners (extract_corners, {params}) against the visible map corners, match within "
        "10 cm",
        ["scans", "true", "found", "recall %", "FP %", "mean err mm", "rms err mm",
         "| all visible", "recall %"], rows,
        f"  true: visible corners whose two walls both count (>= {MIN_BEAMS} beams); a "
        "detection matched to another visible corner is not counted.",
    )  # fmt: skip


def merging(all_cases, repeats: int) -> None:
    rows = []
    for beams in (720, 1081):
        cases = all_cases[(beams, "real")]
        found = [extract_lines(c.scan, SPLIT_MERGE) for c in cases]
        base = LineScore.combine([score_lines(f, c.visible, ignore=c.ignore)
                                  for f, c in zip(found, cases, strict=True)])  # fmt: skip
        rows.append([f"{beams}", "(none)", f"{base.n_detected}",
                     f"{100 * base.true_positive_rate:.1f}",
                     f"{100 * base.false_positive_rate:.1f}", f"{1000 * base.sigma_rho:.1f}",
                     f"{100 * base.length_recall:.1f}", "-"])  # fmt: skip
        for linkage in ("single", "complete", "average", "average_group", "centroid", "ward"):
            params = MergeParams(linkage=linkage, threshold=0.05)
            merged = [merge_segments(f, params) for f in found]
            s = LineScore.combine([score_lines(m.segments(), c.visible, ignore=c.ignore)
                                   for m, c in zip(merged, cases, strict=True)])  # fmt: skip
            t = median_time(lambda p=params, ff=found: [merge_segments(f, p) for f in ff], repeats)
            rows.append([f"{beams}", linkage, f"{s.n_detected}",
                         f"{100 * s.true_positive_rate:.1f}",
                         f"{100 * s.false_positive_rate:.1f}", f"{1000 * s.sigma_rho:.1f}",
                         f"{100 * s.length_recall:.1f}",
                         f"{1e6 * t / len(found):.0f}"])  # fmt: skip
    table(
        "Merging each scan's split-and-merge segments (realistic noise), threshold 0.05 m "
        "with 1 m/rad",
        ["beams", "linkage", "lines", "TP %", "FP %", "s_rho mm", "len rec %", "us/scan"], rows,
        "  fragments of one wall merge back into one line; collinear walls across a door "
        "merge too (one of them is then missed).",
    )  # fmt: skip
    from scipy.cluster.hierarchy import linkage as scipy_linkage

    rng = np.random.default_rng(1)
    rows = []
    for n in (100, 400, 1000):
        x = rng.normal(size=(n, 2))
        d = pairwise_distances(x)
        for method in ("single", "average", "centroid", "ward"):
            data = x if method in ("centroid", "ward") else d
            peer = median_time(lambda m=method, dd=data: scipy_linkage(dd, m), repeats)
            ours = median_time(lambda m=method, dd=d: agglomerate(dd, m), repeats)
            rows.append([f"{n}", method, f"{1e3 * peer:.2f}", f"{1e3 * ours:.2f}",
                         f"{peer / ours:.2f}x"])  # fmt: skip
    table(
        "Agglomerative clustering against scipy.cluster.hierarchy.linkage (same input, ms)",
        ["n", "linkage", "scipy", "scanbench", "ratio"], rows,
        "  ratio > 1: scanbench faster. SciPy uses MST / NN-chain algorithms; scanbench the "
        "generic algorithm with a nearest-neighbour cache.",
    )  # fmt: skip


def filter_timing(case: Case, repeats: int, goals: dict) -> None:
    scan = case.scan
    scans5 = [scan] * 5
    tm = F.TemporalMedian(5)
    for s in scans5:
        tm.update(s)
    foot = [[-0.3, -0.2], [0.3, -0.2], [0.35, 0.0], [0.3, 0.2], [-0.3, 0.2]]
    fns = {
        "median_filter(wsize=5)": lambda: F.median_filter(scan, 5),
        "temporal_median(5 scans)": lambda: F.temporal_median(scans5),
        "TemporalMedian(5).update": lambda: tm.update(scan),
        "reduction_filter(r=0.05)": lambda: F.reduction_filter(scan, 0.05),
        "angle_reduction_filter(1 deg)": lambda: F.angle_reduction_filter(scan, math.radians(1)),
        "line_filter()": lambda: F.line_filter(scan),
        "range_filter(0.1, 20)": lambda: F.range_filter(scan, 0.1, 20.0),
        "sector_filter(-1, 1)": lambda: F.sector_filter(scan, -1.0, 1.0),
        "box_filter": lambda: F.box_filter(scan, [-0.3, -0.2, 0.3, 0.2]),
        "footprint_filter(5 vertices)": lambda: F.footprint_filter(scan, foot),
        "shadow_filter()": lambda: F.shadow_filter(scan),
        "speckle_filter(distance)": lambda: F.speckle_filter(scan),
        "speckle_filter(radius)": lambda: F.speckle_filter(scan, F.SpeckleParams(method="radius")),
        "removed_beams": lambda: F.removed_beams(scan, scan),
    }
    rows = []
    for name, fn in fns.items():
        t = median_time(lambda fn=fn: [fn() for _ in range(INNER)], repeats) / INNER
        cpu = median_time(lambda fn=fn: [fn() for _ in range(INNER)], repeats,
                          time.process_time) / INNER  # fmt: skip
        goals[(len(scan), "filter", name)] = (t, cpu)
        rows.append([name, f"{1e6 * t:.0f}", f"{1e6 * cpu:.0f}", "yes" if t <= 100e-6 else "NO"])
    table(
        f"Filters at {len(scan)} beams (us per call, median of {repeats} repeats of {INNER} "
        "calls, public API)",
        ["filter", "us", "cpu us", "<= 100 us"],
        rows,
        "  us: wall clock; cpu us: process CPU time (less sensitive to other load on the "
        f"machine). {_load()}.",
    )


def filter_scores(cases) -> None:
    kinds = ("short", "random", "mixed")
    fns = {
        "median_filter(5)": lambda s: F.median_filter(s, 5),
        "shadow_filter()": lambda s: F.shadow_filter(s),
        "speckle_filter(distance)": lambda s: F.speckle_filter(s),
        "speckle_filter(radius)": lambda s: F.speckle_filter(s, F.SpeckleParams(method="radius")),
        "line_filter()": lambda s: F.line_filter(s, SPLIT_MERGE),
    }
    rows = []
    for name, fn in fns.items():
        tot = {k: [0, 0] for k in kinds}
        inl = [0, 0]
        rb, ra = [], []
        for c in cases:
            sc = score_filter(c.scan, fn(c.scan), c.truth.corruption, c.truth.true_range)
            for k in kinds:
                tot[k][0] += sc.outliers.kinds[k].count
                tot[k][1] += sc.outliers.kinds[k].removed
            inl[0] += sc.outliers.inliers
            inl[1] += sc.outliers.removed_inliers
            rb.append(sc.rms_before)
            ra.append(sc.rms_after)
        rec = [f"{100 * r / n:.0f} ({n})" if n else "-" for n, r in tot.values()]
        removed_out = sum(r for _, r in tot.values())
        prec = removed_out / (removed_out + inl[1]) if removed_out + inl[1] else math.nan
        rows.append([name, *rec, f"{100 * prec:.0f}", f"{100 * inl[1] / inl[0]:.1f}",
                     f"{1000 * np.nanmedian(rb):.1f}",
                     f"{1000 * np.nanmedian(ra):.1f}"])  # fmt: skip
    table(
        "Filters scored against the per-beam truth, 1081-beam office scans, realistic noise",
        ["filter", "recall short % (n)", "random", "mixed", "precision %", "inliers removed %",
         "rms before mm", "rms after mm"], rows,
        "  recall per corruption kind; precision over all outliers; rms: median over scans of "
        "the RMS range error of the valid beams.",
    )  # fmt: skip


def summary(goals: dict) -> None:
    """The issue's goals per beam count, with the figures measured above."""
    beams = (360, 720, 1081)

    def line(b, noise, name="split-and-merge"):
        return goals.get((b, noise, name))

    def cell(fn, b):
        try:
            return fn(b)
        except (KeyError, TypeError):
            return "-"

    rows = []

    def add(goal, fn, met):
        cells = [cell(fn, b) for b in beams]
        rows.append([goal, *cells, met])

    def pct(v):
        return f"{100 * v:.1f}"

    tp = {b: line(b, "real").true_positive_rate for b in beams}
    fp = {b: line(b, "real").false_positive_rate for b in beams}
    add("split-and-merge TP >= 95 % (default noise)", lambda b: pct(tp[b]),
        ", ".join(f"{b} {_mark(tp[b] >= 0.95)}" for b in beams))
    add("split-and-merge FP <= 6 % (default noise)", lambda b: pct(fp[b]),
        ", ".join(f"{b} {_mark(fp[b] <= 0.06)}" for b in beams))
    pr = {b: goals[(b, "precision", "all true walls")] for b in beams}
    add("s_rho <= 8 mm, all true walls (1 cm noise)",
        lambda b: f"{1000 * pr[b][0]:.1f} (limit {1000 * pr[b][2]:.1f})",
        ", ".join(f"{b} {_mark(pr[b][0] <= 0.008)}" for b in beams))
    add("s_alpha <= 0.2 deg, all true walls (1 cm noise)",
        lambda b: f"{math.degrees(pr[b][1]):.3f} (limit {math.degrees(pr[b][3]):.3f})",
        ", ".join(f"{b} {_mark(pr[b][1] <= math.radians(0.2))}" for b in beams))
    key = f"{POINT_BINS[2][0]}-{POINT_BINS[2][1] - 1} points"
    for label in (key, f">= {POINT_BINS[3][0]} points", f"well-seen walls (>= {WELL_SEEN} beams)"):
        q = {b: goals[(b, "precision", label)] for b in beams}
        add(f"  s_rho / s_alpha, {label}",
            lambda b, q=q: f"{1000 * q[b][0]:.1f} / {math.degrees(q[b][1]):.3f}",
            ", ".join(f"{b} {_mark(q[b][0] <= 0.008 and q[b][1] <= math.radians(0.2))}"
                      for b in beams))  # fmt: skip
    sm = {b: goals[(b, "speed", "split-and-merge")] for b in beams}
    add("split-and-merge >= 2,000 scans/s at 720 (wall / cpu)",
        lambda b: f"{sm[b][0]:,.0f} / {sm[b][1]:,.0f}",
        f"720 cpu {_mark(sm[720][1] >= 2000)}, wall {_mark(sm[720][0] >= 2000)}")
    for name in ("hough", "ransac"):
        sp = {b: goals[(b, "speed", name)] for b in beams}
        f_ = {b: line(b, "real", name).false_positive_rate for b in beams}
        add(f"{name} >= 100 scans/s (wall / cpu)", lambda b, sp=sp: f"{sp[b][0]:,.0f} / "
            f"{sp[b][1]:,.0f}", ", ".join(f"{b} {_mark(sp[b][1] >= 100)}" for b in beams)
            + " (cpu)")  # fmt: skip
        add(f"{name} FP <= 10 % (default noise)", lambda b, f_=f_: pct(f_[b]),
            ", ".join(f"{b} {_mark(f_[b] <= 0.10)}" for b in beams))
    ft = [v for k, v in goals.items() if k[1] == "filter"]
    if ft:
        worst, worst_cpu = max(t for t, _ in ft), max(c for _, c in ft)
        rows.append(["every filter <= 100 us at 1081 (slowest, wall / cpu)", "-", "-",
                     f"{1e6 * worst:.0f} / {1e6 * worst_cpu:.0f} us",
                     f"1081 cpu {_mark(worst_cpu <= 100e-6)}, "
                     f"wall {_mark(worst <= 100e-6)}"])  # fmt: skip
    table(
        "Goals of the issue per beam count (figures from the tables above)",
        ["goal", "360", "720", "1081", "met"], rows,
        "  limit: the sigma a consistent estimator reaches on the same lines (see the precision "
        "table). Speed goals are judged by CPU time\n"
        "  (the machine is shared; wall clock beside it). "
        f"{_load()}.",
    )  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer scans and repeats")
    args = ap.parse_args(argv)
    n_poses, repeats = (24, 3) if args.quick else (120, 7)
    t0 = time.perf_counter()
    poses = office_poses(n_poses)
    all_cases = {}
    for beams, spec in sensors().items():
        for k, (noise_name, noise) in enumerate(noises(spec).items()):
            all_cases[(beams, noise_name)] = make_cases(spec, noise, poses, seed=beams + k)
    print(f"features benchmark: office world, {n_poses} sensor poses per configuration, "
          f"scans made in {time.perf_counter() - t0:.1f} s; {_load()}")  # fmt: skip
    print(f"  split-and-merge {SPLIT_MERGE}\n  hough {HOUGH}\n  ransac {RANSAC}")
    goals: dict = {}
    quality(all_cases, goals)
    precision(all_cases, goals)
    speed(all_cases, repeats, goals)
    corners(all_cases)
    merging(all_cases, repeats)
    filter_timing(all_cases[(1081, "real")][0], repeats, goals)
    filter_scores(all_cases[(1081, "real")])
    summary(goals)
    return 0


if __name__ == "__main__":
    sys.exit(main())
