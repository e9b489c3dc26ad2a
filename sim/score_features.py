"""Line and corner features and scan filters of a recording, scored against the ground truth.

`score_features` replays the scans of a `sim.recording.Recording`: for every scan (every
``every``-th) it computes what of the world was really visible, runs the line extractors,
the corner extractor and the filters, and scores them. `features_of_scans` runs the same
extractors on scans without truth, for viewing; `carmen_features` and
`write_carmen_features_rrd` do so for the laser scans of a real CARMEN log
(`processing.io.carmen`). `sim.viz.log_features` draws either report into a rerun file.

Truth of one scan
-----------------
* **Reference pose.** The sensor moves during a sweep; the scan is processed as one rigid
  set of points (as a user of the scan would), so its truth is taken at one pose: the
  per-beam sensor pose (`sim.lidar.BeamTruth.sensor_pose`) of the middle beam. The motion
  during the sweep is then part of the extraction error.
* **Visible walls and corners** come from `processing.geometry.visibility.visible_segments`
  at that pose, within the sensor's range and field of view, with the world's round
  obstacles and the people's legs (at the record nearest to the middle beam) as occluders.
* **Counted walls.** A visible wall counts when at least ``min_beams`` consecutive beams of
  the scan really hit it (their true hit points, from the true range and angle of each beam
  and its own sensor pose, lie on it) with neighbouring hit points at most ``max_gap``
  apart: the walls an extractor with those thresholds can find at all. The others are
  *ignored*: a detection matched to one is neither a true nor a false positive
  (`processing.metrics.features`). ``well_seen_beams`` beams make a wall *well seen*; the
  precision of the well-seen walls is reported besides that of all counted walls. A corner
  counts when both its walls count.

Scores
------
Lines as Nguyen et al. (2005) scored line extractors (`processing.metrics.features.score_lines`:
one-to-one matches within 10 cm and 5 degrees; true positive rate = matches / true walls,
false positive rate = unmatched detections / detections, so a second fragment of one wall is
a false positive; precision = standard deviation of the rho and alpha errors of the matches),
plus the recall of wall length. All scans are pooled, as Nguyen et al. pooled their data set.
Corners: recall, false positive rate and position error of one-to-one matches within
``corner_distance``. Filters against the per-beam corruption truth
(`processing.metrics.filters`): per corruption kind the share of its valid beams removed,
the precision over all outliers, the share of good beams removed, and the RMS range error
of the valid beams before and after (median over scans).

References
----------
V. Nguyen, A. Martinelli, N. Tomatis and R. Siegwart, "A comparison of line extraction
algorithms using 2D laser rangefinder for indoor mobile robotics", IROS 2005.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from processing import filters as F
from processing.features import (
    CornerParams,
    HoughParams,
    LineParams,
    RansacParams,
    extract_corners,
    extract_lines,
    extract_lines_hough,
    extract_lines_ransac,
)
from processing.geometry.grid import build_segment_index
from processing.geometry.visibility import Visibility, visible_segments
from processing.metrics.features import CornerScore, LineScore, score_corners, score_lines
from processing.metrics.filters import OutlierScore, range_rms, score_outlier_removal
from processing.types import Pose2D, Scan
from sim.lidar import HitKind
from sim.recording import Recording

__all__ = [
    "DEFAULT_PARAMS",
    "EXTRACTORS",
    "FILTERS",
    "FeatureReport",
    "FilterReport",
    "ScanFeatures",
    "carmen_features",
    "features_of_scans",
    "score_features",
    "write_carmen_features_rrd",
]

#: Line extractors by name.
EXTRACTORS = ("split_and_merge", "hough", "ransac")

#: Filters by name: ``median`` (`median_filter`, window 5), ``shadow``, ``speckle`` (range
#: differences), ``speckle_radius`` (radius outlier removal), ``line`` (`line_filter` with the
#: split-and-merge parameters).
FILTERS = ("median", "shadow", "speckle", "speckle_radius", "line")

_LINES = LineParams(min_points=9, min_length=0.25)

#: Parameters used when ``params`` does not say: split-and-merge with at least 9 points (one
#: fewer than the default ``min_beams`` a wall needs to count: that count is of noiseless
#: beams, and a mixed pixel at a surface's edge takes one) and 25 cm per line (shorter
#: chords are the round sides of chairs and bins), Hough and RANSAC with at least 10 points,
#: corners on those split-and-merge lines.
DEFAULT_PARAMS: Mapping[str, object] = MappingProxyType({
    "split_and_merge": _LINES,
    "hough": HoughParams(min_points=10, min_votes=10),
    "ransac": RansacParams(min_points=10),
    "corners": CornerParams(line=_LINES),
})  # fmt: skip

_PARAM_TYPES = {
    "split_and_merge": LineParams,
    "hough": HoughParams,
    "ransac": RansacParams,
    "corners": CornerParams,
}

#: Codes of `ScanFeatures.line_match` and `ScanFeatures.corner_match`.
FALSE_POSITIVE, TRUE_POSITIVE, NOT_COUNTED = 0, 1, -1


def _ro(a) -> np.ndarray:
    a = np.array(a, copy=True)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, slots=True, eq=False)
class ScanFeatures:
    """What was found in one scan, in the world frame, and (with truth) how it scored.

    Parameters
    ----------
    time : float
        Time on the ``sim_time`` timeline, seconds: the scan's stamp (for real logs, since
        the first scan).
    pose : Pose2D
        The sensor pose the scan's points are placed at (the reference pose; the log's pose
        for real scans).
    lines : Mapping[str, numpy.ndarray]
        Per extractor, the detected segments ``[x1, y1, x2, y2]`` in the world, shape (L, 4).
    corners : numpy.ndarray, shape (D, 2)
        Detected corners in the world, metres.
    line_match : Mapping[str, numpy.ndarray] or None
        Per extractor, per detection: `TRUE_POSITIVE`, `FALSE_POSITIVE`, or `NOT_COUNTED`
        (matched to an ignored wall); None without truth.
    corner_match : numpy.ndarray of shape (D,) or None
        The same for the corners.
    truth_walls : numpy.ndarray of shape (K, 4) or None
        The visible walls in the world.
    truth_counted : numpy.ndarray of shape (K,) bool, or None
        Which of them count (enough beams).
    truth_corners : numpy.ndarray of shape (C, 2) or None
        The visible corners in the world.
    line_scores : Mapping[str, LineScore] or None
        This scan's line scores per extractor.
    corner_score : CornerScore or None
        This scan's corner score.
    points : numpy.ndarray of shape (P, 2) or None
        The scan's valid points in the world (filled by `features_of_scans` only).
    """

    time: float
    pose: Pose2D
    lines: Mapping[str, np.ndarray]
    corners: np.ndarray
    line_match: Mapping[str, np.ndarray] | None = None
    corner_match: np.ndarray | None = None
    truth_walls: np.ndarray | None = None
    truth_counted: np.ndarray | None = None
    truth_corners: np.ndarray | None = None
    line_scores: Mapping[str, LineScore] | None = None
    corner_score: CornerScore | None = None
    points: np.ndarray | None = None


@dataclass(frozen=True, slots=True, eq=False)
class FilterReport:
    """One filter scored against the per-beam truth of all scored scans.

    Parameters
    ----------
    name : str
        The filter's name (`FILTERS`).
    outliers : OutlierScore
        Removal per corruption kind, pooled over the scans.
    rms_before, rms_after : float
        Median over the scans of the RMS range error of the valid beams before and after,
        metres.
    points_before, points_after : int
        Valid beams before and after, summed over the scans.
    """

    name: str
    outliers: OutlierScore
    rms_before: float
    rms_after: float
    points_before: int
    points_after: int


@dataclass(frozen=True, slots=True, eq=False)
class FeatureReport:
    """Features of many scans and their pooled scores (see the module docstring).

    Parameters
    ----------
    source : str
        What was scored (world and sensor, or the log file).
    scans : tuple of ScanFeatures
        One entry per scored scan, in time order.
    lines : Mapping[str, LineScore]
        Per extractor, the pooled score against the counted walls (empty without truth).
    well_seen : Mapping[str, LineScore]
        The same against the well-seen walls only.
    corners : CornerScore or None
        Pooled corner score (None without truth).
    filters : Mapping[str, FilterReport]
        Per filter (empty without truth).
    min_beams, well_seen_beams : int
        Beams a wall needs to count and to be well seen.
    total_scans : int
        Scans in the source (every ``every``-th was scored).
    """

    source: str
    scans: tuple[ScanFeatures, ...]
    lines: Mapping[str, LineScore]
    well_seen: Mapping[str, LineScore]
    corners: CornerScore | None
    filters: Mapping[str, FilterReport]
    min_beams: int
    well_seen_beams: int
    total_scans: int

    @property
    def extractors(self) -> tuple[str, ...]:
        """Names of the line extractors that ran."""
        return tuple(self.scans[0].lines) if self.scans else ()

    def format_table(self) -> str:
        """The scores as aligned text tables: lines, corners and filters.

        Lines: true (counted) walls, detections, TP and FP rates (%), sigma of the rho
        (mm) and alpha (deg) errors, recall of wall length (%), then the same TP rate and
        precision for the well-seen walls. Corners: true, found, recall (%), FP (%), mean and
        RMS position error (mm). Filters: per outlier kind present, the share of its valid
        beams removed (% and count), precision (%), good beams removed (%), RMS range error
        before and after (mm).
        """
        out = [f"features: {self.source}; {len(self.scans)} of {self.total_scans} scans"]
        if not self.lines:
            out.append("  (no ground truth: nothing scored)")
            return "\n".join(out)
        rows = []
        for name, s in self.lines.items():
            w = self.well_seen[name]
            rows.append([name, str(s.n_true), str(s.n_detected), _pct(s.true_positive_rate),
                         _pct(s.false_positive_rate), _mm(s.sigma_rho), _deg(s.sigma_alpha),
                         _pct(s.length_recall), str(w.n_true), _pct(w.true_positive_rate),
                         _mm(w.sigma_rho), _deg(w.sigma_alpha)])  # fmt: skip
        out += ["", f"lines (Nguyen et al. 2005; true walls: >= {self.min_beams} beams, "
                    f"well seen: >= {self.well_seen_beams})"]  # fmt: skip
        out += _table(["extractor", "true", "found", "TP %", "FP %", "s_rho mm", "s_alpha deg",
                       "len rec %", "| well seen", "TP %", "s_rho mm", "s_alpha deg"], rows)
        c = self.corners
        out += ["", "corners (match within 10 cm)"]
        out += _table(["corners", "true", "found", "recall %", "FP %", "mean err mm",
                       "rms err mm"],
                      [["extract_corners", str(c.n_true), str(c.n_detected), _pct(c.recall),
                        _pct(c.false_positive_rate), _mm(c.mean_error), _mm(c.rms_error)]])
        if self.filters:
            kinds = [k for k in next(iter(self.filters.values())).outliers.kinds
                     if any(f.outliers.kinds[k].count for f in self.filters.values())
                     and k not in ("clean", "noise")]  # fmt: skip
            rows = []
            for f in self.filters.values():
                o = f.outliers
                rec = [f"{_pct(o.kinds[k].recall)} ({o.kinds[k].count})" for k in kinds]
                rows.append([f.name, *rec, _pct(o.precision), _pct(o.false_removal_rate),
                             _mm(f.rms_before), _mm(f.rms_after)])  # fmt: skip
            out += ["", "filters against the per-beam truth (removed % of valid beams)"]
            out += _table(["filter", *[f"{k} % (n)" for k in kinds], "precision %",
                           "good removed %", "rms before mm", "rms after mm"], rows)
        return "\n".join(out)


def _pct(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{100 * v:.1f}"


def _mm(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{1000 * v:.1f}"


def _deg(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{math.degrees(v):.3f}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]

    def fmt(cells):
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths, strict=True)))  # fmt: skip

    return [fmt(header)] + [fmt(r) for r in rows]


# --------------------------------------------------------------------------- arguments


def _check_names(names, allowed: tuple[str, ...], what: str) -> tuple[str, ...]:
    if isinstance(names, str) or not isinstance(names, Sequence):
        raise TypeError(f"{what} must be a sequence of names, got {names!r}")
    out = tuple(names)
    for n in out:
        if n not in allowed:
            raise ValueError(f"{what} must be among {', '.join(allowed)}; got {n!r}")
    if len(set(out)) != len(out):
        raise ValueError(f"{what} must not repeat a name, got {list(out)}")
    return out


def _params(params) -> dict[str, object]:
    out = dict(DEFAULT_PARAMS)
    if params is None:
        return out
    if not isinstance(params, Mapping):
        raise TypeError(f"params must be a mapping of name -> parameters, got {params!r}")
    for k, v in params.items():
        if k not in _PARAM_TYPES:
            raise ValueError(f"params keys must be among {', '.join(_PARAM_TYPES)}; got {k!r}")
        if not isinstance(v, _PARAM_TYPES[k]):
            raise TypeError(
                f"params[{k!r}] must be a {_PARAM_TYPES[k].__name__}, got {type(v).__name__}"
            )
        out[k] = v
    return out


def _int(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an int, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def _extractor_fns(names, p, seed) -> dict[str, Callable[[Scan], object]]:
    rng = np.random.default_rng(seed)
    table = {
        "split_and_merge": lambda s: extract_lines(s, p["split_and_merge"]),
        "hough": lambda s: extract_lines_hough(s, p["hough"]),
        "ransac": lambda s: extract_lines_ransac(s, p["ransac"], rng=rng),
    }
    return {n: table[n] for n in names}


def _filter_fns(names, p) -> dict[str, Callable[[Scan], Scan]]:
    table = {
        "median": lambda s: F.median_filter(s, 5),
        "shadow": F.shadow_filter,
        "speckle": F.speckle_filter,
        "speckle_radius": lambda s: F.speckle_filter(s, F.SpeckleParams(method="radius")),
        "line": lambda s: F.line_filter(s, p["split_and_merge"]),
    }
    return {n: table[n] for n in names}


# --------------------------------------------------------------------------- truth


def beams_on(visible: Visibility, hits: np.ndarray, max_gap: float) -> np.ndarray:
    """Beams that really hit each visible sub-segment: the longest run of consecutive beams.

    Parameters
    ----------
    visible : Visibility
        The visible sub-segments (world frame).
    hits : numpy.ndarray, shape (N, 2)
        True hit point of each beam in the world, metres (``nan`` rows: no hit, or a hit
        on something that is no wall or obstacle edge).
    max_gap : float
        Largest distance between the hit points of neighbouring beams of one run, metres.

    Returns
    -------
    numpy.ndarray, shape (K,) int64
        Per sub-segment, the number of beams of its longest run (hit points within 1e-6 m of
        it, consecutive beams, neighbours at most ``max_gap`` apart).
    """
    seg = visible.segments
    best = np.zeros(seg.shape[0], dtype=np.int64)
    ok = np.flatnonzero(np.all(np.isfinite(hits), axis=1))
    if not (ok.size and seg.shape[0]):
        return best
    h = hits[ok]
    a, ab = seg[:, None, :2], seg[:, None, 2:] - seg[:, None, :2]  # (K, 1, 2)
    den = np.maximum(np.einsum("kij,kij->ki", ab, ab), 1e-300)  # (K, 1)
    rel = h[None, :, :] - a  # (K, P, 2)
    t = np.clip(np.einsum("kpj,kij->kp", rel, ab) / den, 0.0, 1.0)
    off = rel - t[..., None] * ab
    on = np.einsum("kpj,kpj->kp", off, off) < 1e-12  # within 1e-6 m
    for i in np.flatnonzero(on.any(axis=1)):
        idx = ok[on[i]]
        cut = (np.diff(idx) > 1) | (np.hypot(*np.diff(hits[idx], axis=0).T) > max_gap)
        best[i] = np.diff(np.flatnonzero(np.concatenate(([True], cut, [True])))).max()
    return best


def _true_hits(truth, angles) -> np.ndarray:
    pose = truth.sensor_pose
    phi = pose[:, 2] + angles + truth.angle_error
    r = truth.true_range
    surface = (truth.hit_kind == int(HitKind.WALL)) | (truth.hit_kind == int(HitKind.OBSTACLE))
    use = surface & np.isfinite(r)
    with np.errstate(invalid="ignore"):
        x = np.where(use, pose[:, 0] + r * np.cos(phi), np.nan)
        y = np.where(use, pose[:, 1] + r * np.sin(phi), np.nan)
    return np.column_stack((x, y))


def _world(pose: Pose2D, seg: np.ndarray) -> np.ndarray:
    if seg.size == 0:
        return _ro(np.empty((0, 4)))
    return _ro(np.hstack((pose.transform(seg[:, :2]), pose.transform(seg[:, 2:]))))


def _match_codes(detected_match: np.ndarray, ignore: np.ndarray) -> np.ndarray:
    codes = np.full(detected_match.size, FALSE_POSITIVE, dtype=np.int8)
    hit = detected_match >= 0
    codes[hit] = np.where(ignore[detected_match[hit]], NOT_COUNTED, TRUE_POSITIVE)
    return _ro(codes)


# --------------------------------------------------------------------------- scoring


def score_features(
    recording: Recording,
    spec,
    *,
    extractors: Sequence[str] = EXTRACTORS,
    filters: Sequence[str] = FILTERS,
    every: int = 1,
    params: Mapping[str, object] | None = None,
    min_beams: int = 10,
    well_seen_beams: int = 40,
    max_gap: float = 0.25,
    corner_distance: float = 0.1,
    seed: int = 0,
) -> FeatureReport:
    """Run line extractors, corners and filters on a recording's scans and score them.

    Parameters
    ----------
    recording : sim.recording.Recording
        The episode (scans, per-beam truth, people).
    spec : worlds.WorldSpec
        The world it ran in (its ``geometry()``).
    extractors : sequence of str
        Line extractors to run, among `EXTRACTORS`.
    filters : sequence of str
        Filters to score, among `FILTERS` (may be empty).
    every : int
        Score every ``every``-th scan (>= 1).
    params : Mapping[str, parameters], optional
        Parameters per name (``"split_and_merge"``: `LineParams`, ``"hough"``:
        `HoughParams`, ``"ransac"``: `RansacParams`, ``"corners"``: `CornerParams`);
        `DEFAULT_PARAMS` for the others.
    min_beams, well_seen_beams : int
        Beams a wall needs to count and to be well seen (>= 1).
    max_gap : float
        Largest distance between neighbouring hit points of one wall's run, metres (> 0).
    corner_distance : float
        Largest distance of a corner match, metres (> 0).
    seed : int
        Seed of RANSAC's random draws (one generator for the whole recording).

    Returns
    -------
    FeatureReport
        Per scan the detections (world frame) and scores, and the pooled scores.

    Examples
    --------
    ``print(score_features(run(Scenario(duration=2.0)), worlds.load("office")).format_table())``
    """
    if not isinstance(recording, Recording):
        raise TypeError(
            f"recording must be a sim.recording.Recording, got {type(recording).__name__}"
        )
    if not callable(getattr(spec, "geometry", None)):
        raise TypeError(f"spec must be a worlds.WorldSpec, got {type(spec).__name__}")
    names = _check_names(extractors, EXTRACTORS, "extractors")
    if not names:
        raise ValueError("extractors must name at least one line extractor")
    fnames = _check_names(filters, FILTERS, "filters")
    every = _int(every, "every", 1)
    min_beams = _int(min_beams, "min_beams", 1)
    well_seen_beams = _int(well_seen_beams, "well_seen_beams", 1)
    for name, v in (("max_gap", max_gap), ("corner_distance", corner_distance)):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (
            math.isfinite(v) and v > 0
        ):
            raise ValueError(f"{name} must be a finite number > 0 metres, got {v!r}")
    p = _params(params)
    fns = _extractor_fns(names, p, seed)
    ffns = _filter_fns(fnames, p)

    geo = spec.geometry()
    segments = np.asarray(geo.segments, dtype=np.float64)
    index = build_segment_index(segments) if segments.shape[0] else None
    static_circles = np.asarray(geo.circles, dtype=np.float64).reshape(-1, 3)
    angles = recording.beam_angles
    meta = recording.metadata.get("scan", {})
    range_max = float(meta.get("range_max", math.inf))
    n = angles.size
    a0 = float(angles[0]) if n else -math.pi
    probe = Scan(ranges=np.ones(n), angles=angles) if n else None
    full = bool(probe is not None and probe.is_full_circle)
    a1 = a0 + 2 * math.pi if full or n < 2 else float(angles[-1])
    if not math.isfinite(range_max):
        range_max = 1e3

    scans: list[ScanFeatures] = []
    pooled = {k: [] for k in names}
    pooled_well = {k: [] for k in names}
    corner_scores = []
    fdata = {k: {"corr": [], "removed": [], "valid": [], "rms_b": [], "rms_a": [],
                 "pb": 0, "pa": 0} for k in fnames}  # fmt: skip
    for i in range(0, recording.num_scans, every):
        scan = recording.scan(i)
        truth = recording.beam_truth(i)
        mid = n // 2
        pose = Pose2D.from_array(truth.sensor_pose[mid])
        circles = _occluders(recording, static_circles, float(truth.beam_time[mid]))
        vis = visible_segments(segments, pose, range_max=range_max, angle_min=a0,
                               angle_max=a1, circles=circles, index=index)  # fmt: skip
        on = beams_on(vis, _true_hits(truth, angles), max_gap)
        ignore = on < min_beams
        ignore_well = on < well_seen_beams
        lines, matches, scores = {}, {}, {}
        for name, fn in fns.items():
            res = fn(scan)
            s = score_lines(res, vis, ignore=ignore)
            pooled[name].append(s)
            pooled_well[name].append(score_lines(res, vis, ignore=ignore_well))
            lines[name] = _world(pose, res.segments())
            matches[name] = _match_codes(s.detected_match, ignore)
            scores[name] = s
        found = extract_corners(scan, p["corners"])
        c_ignore = (np.any(ignore[vis.corner_segments], axis=1) if vis.corner_segments.size
                    else np.zeros(0, dtype=bool))  # fmt: skip
        cs = score_corners(found, vis, max_distance=corner_distance, ignore=c_ignore)
        corner_scores.append(cs)
        pos = found.positions()
        scans.append(ScanFeatures(
            time=float(scan.stamp),
            pose=pose,
            lines=MappingProxyType(lines),
            corners=_ro(pose.transform(pos) if pos.size else np.empty((0, 2))),
            line_match=MappingProxyType(matches),
            corner_match=_match_codes(cs.detected_match, c_ignore),
            truth_walls=vis.segments,
            truth_counted=_ro(~ignore),
            truth_corners=vis.corners,
            line_scores=MappingProxyType(scores),
            corner_score=cs,
        ))  # fmt: skip
        for name, fn in ffns.items():
            after = fn(scan)
            d = fdata[name]
            d["corr"].append(truth.corruption)
            d["removed"].append(scan.valid & ~after.valid)
            d["valid"].append(np.array(scan.valid))
            d["rms_b"].append(range_rms(scan.ranges, truth.true_range, np.array(scan.valid)))
            d["rms_a"].append(range_rms(after.ranges, truth.true_range, np.array(after.valid)))
            d["pb"] += int(np.count_nonzero(scan.valid))
            d["pa"] += int(np.count_nonzero(after.valid))
    freports = {}
    for name, d in fdata.items():
        if not d["corr"]:
            continue
        out = score_outlier_removal(np.concatenate(d["corr"]), np.concatenate(d["removed"]),
                                    valid=np.concatenate(d["valid"]))  # fmt: skip
        freports[name] = FilterReport(
            name=name, outliers=out, rms_before=_nanmedian(d["rms_b"]),
            rms_after=_nanmedian(d["rms_a"]), points_before=d["pb"], points_after=d["pa"],
        )  # fmt: skip
    sensor = recording.metadata.get("scenario", {}).get("sensor", {})
    sensor_name = sensor.get("name", "?") if isinstance(sensor, Mapping) else "?"
    return FeatureReport(
        source=f"{getattr(spec, 'name', '?')} world, sensor {sensor_name}",
        scans=tuple(scans),
        lines=MappingProxyType({k: LineScore.combine(v) for k, v in pooled.items()}),
        well_seen=MappingProxyType({k: LineScore.combine(v) for k, v in pooled_well.items()}),
        corners=CornerScore.combine(corner_scores),
        filters=MappingProxyType(freports),
        min_beams=min_beams,
        well_seen_beams=well_seen_beams,
        total_scans=recording.num_scans,
    )


def _nanmedian(values) -> float:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else math.nan


def _occluders(recording: Recording, static: np.ndarray, t: float) -> np.ndarray | None:
    """Round obstacles and the legs of the people at the record nearest to ``t``."""
    out = static
    if recording.people["index"].size and recording.times.size:
        k = int(np.clip(np.searchsorted(recording.times, t), 0, recording.times.size - 1))
        if k > 0 and abs(recording.times[k - 1] - t) < abs(recording.times[k] - t):
            k -= 1
        legs = recording.people_state(k).legs.reshape(-1, 3)
        if legs.size:
            out = np.vstack((static, legs))
    return out if out.size else None


def features_of_scans(
    scans: Sequence[Scan],
    poses: Sequence[Pose2D] | None = None,
    *,
    extractors: Sequence[str] = ("split_and_merge",),
    params: Mapping[str, object] | None = None,
    seed: int = 0,
    source: str = "scans",
) -> FeatureReport:
    """Run the line and corner extractors on scans without ground truth (e.g. real logs).

    Parameters
    ----------
    scans : sequence of Scan
        The scans, in time order.
    poses : sequence of Pose2D, optional
        Sensor pose of each scan in a common frame (e.g. a CARMEN log's corrected pose);
        the identity for all when omitted.
    extractors : sequence of str
        Line extractors, among `EXTRACTORS`.
    params : Mapping[str, parameters], optional
        As in `score_features`.
    seed : int
        Seed of RANSAC's draws.
    source : str
        Name of the data, for `FeatureReport.source`.

    Returns
    -------
    FeatureReport
        Per scan the lines, corners and valid points in the common frame; times since the
        first scan's stamp. No scores.
    """
    scans = list(scans)
    for i, s in enumerate(scans):
        if not isinstance(s, Scan):
            raise TypeError(f"scans[{i}] must be a processing.types.Scan, got {type(s).__name__}")
    if poses is None:
        poses = [Pose2D()] * len(scans)
    poses = list(poses)
    if len(poses) != len(scans):
        raise ValueError(f"poses must have one pose per scan ({len(scans)}), got {len(poses)}")
    for i, q in enumerate(poses):
        if not isinstance(q, Pose2D):
            raise TypeError(f"poses[{i}] must be a Pose2D, got {type(q).__name__}")
    names = _check_names(extractors, EXTRACTORS, "extractors")
    p = _params(params)
    fns = _extractor_fns(names, p, seed)
    t0 = scans[0].stamp if scans else 0.0
    out = []
    for scan, pose in zip(scans, poses, strict=True):
        lines = {name: _world(pose, fn(scan).segments()) for name, fn in fns.items()}
        pos = extract_corners(scan, p["corners"]).positions()
        out.append(ScanFeatures(
            time=float(scan.stamp - t0),
            pose=pose,
            lines=MappingProxyType(lines),
            corners=_ro(pose.transform(pos) if pos.size else np.empty((0, 2))),
            points=_ro(scan.points(pose)),
        ))  # fmt: skip
    return FeatureReport(
        source=source, scans=tuple(out), lines=MappingProxyType({}),
        well_seen=MappingProxyType({}), corners=None, filters=MappingProxyType({}),
        min_beams=0, well_seen_beams=0, total_scans=len(scans),
    )  # fmt: skip


def carmen_features(
    log: str | os.PathLike,
    *,
    every: int = 10,
    kinds: str | Sequence[str] = "FLASER",
    extractors: Sequence[str] = ("split_and_merge",),
    params: Mapping[str, object] | None = None,
) -> FeatureReport:
    """Lines and corners of the laser scans of a CARMEN log (`features_of_scans`).

    Parameters
    ----------
    log : str or os.PathLike
        The log file (`processing.io.carmen.read_carmen`).
    every : int
        Use every ``every``-th laser record (>= 1).
    kinds : str or sequence of str
        Laser message types read (default the front laser, ``FLASER``).
    extractors : sequence of str
        Line extractors, among `EXTRACTORS`.
    params : Mapping[str, parameters], optional
        As in `score_features`.

    Returns
    -------
    FeatureReport
        Each scan placed at the log's pose of the record (the corrected pose where the log
        has one, else the odometry, else the identity).
    """
    from processing.io.carmen import read_carmen

    every = _int(every, "every", 1)
    scans, poses = [], []
    count = 0
    for rec in read_carmen(log, kinds=kinds):
        if not hasattr(rec, "scan"):
            continue
        if count % every == 0:
            scans.append(rec.scan)
            poses.append(rec.pose or rec.odometry or Pose2D())
        count += 1
    rep = features_of_scans(scans, poses, extractors=extractors, params=params,
                            source=str(Path(log).name))  # fmt: skip
    return FeatureReport(
        source=rep.source, scans=rep.scans, lines=rep.lines, well_seen=rep.well_seen,
        corners=None, filters=rep.filters, min_beams=0, well_seen_beams=0, total_scans=count,
    )  # fmt: skip


def write_carmen_features_rrd(log: str | os.PathLike, path: str | os.PathLike,
                              **kwargs) -> Path:
    """Write the lines and corners of a CARMEN log's scans to one rerun ``.rrd`` file.

    Parameters
    ----------
    log : str or os.PathLike
        The CARMEN log.
    path : str or os.PathLike
        The ``.rrd`` file to write (its directory must exist).
    **kwargs
        Passed to `carmen_features` (``every``, ``kinds``, ``extractors``, ``params``).

    Returns
    -------
    pathlib.Path
        ``path``; the file holds the entities of `sim.viz.log_features` (scan points, lines,
        corners and sensor poses, in the log's frame).
    """
    from sim.viz import write_features_rrd

    return write_features_rrd(carmen_features(log, **kwargs), path)
