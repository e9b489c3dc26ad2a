"""Line extraction by split-and-merge with orthogonal-regression lines.

The algorithm is the lecture's split-and-merge (Pavlidis & Horowitz's split-and-merge as used
for laser scans by Arras & Siegwart 1997 and compared by Nguyen et al. 2005):

1. **Grouping.** The valid points, in beam order, are cut into groups wherever two
   consecutive points are more than ``max_dist`` apart. Invalid beams (``nan``, ``+-inf``,
   outside the scan's range limits) are skipped, they do not cut a group by themselves.
   Two additions keep a wall in one group where single beams failed, both bounded by
   ``max_skip`` (``max_skip=0`` switches them off):

   * *dropouts*: when at most ``max_skip`` invalid beams lie between two consecutive valid
     points, the points are neighbours also if they are farther than ``max_dist`` apart but
     at most ``s * min(max_dist, 1.5 * spacing)``, ``s`` the beam steps between them and
     ``spacing`` the distance between the neighbouring points next to the gap: the surface
     goes on at about its spacing behind the missing beams.
   * *isolated readings*: where a point and the next one are not neighbours, but the point
     and a later one within ``max_skip`` beams are (same distance rules), and the points
     between them are isolated (farther than ``max_dist`` from both), those points are left
     out of the group (unassigned: a short or random reading in front of or behind a wall,
     a speck of dust). The nearest such later point in beam order is taken.

   A real opening in a wall no wider than ``max_skip`` beams (into nothing, or onto
   something behind) is bridged by these rules as well; that is why ``max_skip`` is small.

   In a 360-degree scan (`Scan.is_full_circle`) the last point neighbours the first, and the
   grouping starts after a cut, so that a wall seen across the 0/2pi seam comes out as one
   line. A full circle with no cut at all (a closed room) is one closed contour: it starts at
   the point ``k2`` farthest from the point ``k1`` farthest from the first point, and is first
   cut after ``k1``; for a polygonal room both are corners (a farthest point of a polygon is
   a vertex). The pieces on both sides of the start may merge in step 3.
2. **Split.** A group (or piece) with at least ``min_points`` points is fitted by orthogonal
   regression; it is accepted as a line when the RMS orthogonal residual ``sigma`` is below
   ``max_sigma``. Otherwise it is split at the point farthest from the chord between its first
   and last point, and both parts are processed recursively. **The split point goes to the
   first (left, earlier-in-the-sweep) part**: splitting ``s..e`` at ``k`` gives ``s..k`` and
   ``k+1..e``, so no point is lost or duplicated. When the split point at a corner lies on
   the later wall, the earlier line holds a point of its neighbour; step 4 moves it back.
   Pieces with fewer than ``min_points`` points are unassigned.
3. **Merge.** Neighbouring accepted pieces are merged, in left-to-right passes repeated until
   nothing changes, while the regression line of their union still has ``sigma <
   max_sigma``. Neighbours are consecutive pieces of one group, and also pieces with a small
   gap between them: at most ``max_skip`` beams (unassigned points, left-out readings or
   invalid beams) between the last point of one and the first point of the other, which obey
   the distance rules of step 1 (the spacing taken from the pieces' own points). So a wall
   cut by a reading that the grouping could not bridge (an outlier that split off a few of
   the wall's points with it) is joined again; the points in the gap stay unassigned, and
   the line's beam indices then have a hole. In a full circle the last piece and the first
   one are neighbours across the seam.
4. **Breakpoints.** With ``reassign`` (the default), where two lines touch (the first point
   of one follows the last point of the other in the same group) the junction moves to
   where the points fit best: the ``h`` points on each side of it (``h = min_points``, at
   most half of either line) form a window, both lines are fitted without the window, and
   the window is cut where the sum of the squared distances of its points to the line each
   is given to is least, each distance divided by ``|cos|`` of the angle between the point's
   beam and that line's normal (the noise a range error gives across the line: the
   likelihood of the window under independent range errors). The current junction wins
   ties; a move is kept only when both stay lines (``min_points``, ``sigma < max_sigma``).
   A split point is only *near* the corner; which wall it lies on is decided by the two
   fits, not by the side the recursion put it on. The weighting matters where a grazing
   line meets a wall seen head on: the head-on wall's first points lie within the noise of
   the grazing line's extension by plain distance, but not along their beams. Without this
   step about one matched line in ten of a noisy office holds points of the neighbouring
   wall, which biases short lines by centimetres (benchmarks/features.py). The junction of
   a closed contour's last and first line is left as it is.
5. **End points.** With ``end_sigmas > 0`` (default 3), the last and then the first point of
   every line is tested against the regression line of its other points, the three-sigma
   rule in the noise of a range error: each distance is divided by ``|cos|`` of the angle
   between the point's beam and the line's normal (a range error moves a point along its
   beam, so across a grazing line it moves it little), and the end point is unassigned
   when its scaled distance exceeds ``end_sigmas`` times the RMS scaled distance of the
   others, or times ``range_sigma`` if that is larger. A point is dropped only while the
   line keeps ``min_points`` points, and each end is tested again after a drop. This
   removes what the grouping attaches to the end of a surface that is no part of it: a
   mixed pixel between a near and a far surface, or the first point of the surface behind
   a jump edge closer than ``max_dist``, the points that bias a short line most. Lines
   left touching by a drop are not merged again (the chords of a round object, cut at
   their ends, would merge into longer ones).
6. **Length.** Optionally (``min_length > 0``), lines shorter than ``min_length`` are
   dropped and their points unassigned: short chords of round objects (chair legs, bins,
   pillars) pass the ``max_sigma`` test as well as a short wall does, and only their length
   tells them apart.

Each line's covariance of ``(rho, alpha)`` is the first-order propagation of independent
range errors (standard deviation ``range_sigma`` per beam; beam angles exact) through the
closed-form regression, as in Arras & Siegwart 1997.

Every valid beam ends in exactly one line or in `LineExtraction.unassigned`.

References
----------
K. O. Arras and R. Y. Siegwart, "Feature extraction and scene interpretation for map-based
navigation and map building", Proc. SPIE 3210, Mobile Robots XII, 1997.
V. Nguyen, A. Martinelli, N. Tomatis and R. Siegwart, "A comparison of line extraction
algorithms using 2D laser rangefinder for indoor mobile robotics", IROS 2005.
T. Pavlidis and S. L. Horowitz, "Segmentation of plane curves", IEEE Trans. Computers, 1974.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from processing.features._fit import fit_line_sets, split_and_merge, valid_points
from processing.features._params import (
    check_int,
    check_positive,
    check_range,
    check_scan,
    check_sigma_per_beam,
)
from processing.types import Line, Scan, Segment

__all__ = ["ExtractedLine", "LineExtraction", "LineParams", "extract_lines"]


@dataclass(frozen=True, slots=True)
class LineParams:
    """Parameters of split-and-merge line extraction (the lecture's names in brackets).

    Parameters
    ----------
    max_dist : float
        Largest distance between consecutive points of one group (``maxdist``), metres, > 0.
    max_sigma : float
        A piece is a line when the RMS orthogonal distance of its points to their regression
        line is below this (``maxsigma``), metres, > 0.
    min_points : int
        Fewest points on a line (``minpointsonline``), >= 2.
    range_sigma : float
        Standard deviation of one range reading, metres, > 0: for the covariance of the line
        parameters (`extract_lines` also takes per-beam values), and the smallest noise scale
        of the end-point test (``end_sigmas``), so that a noiseless scan keeps its ends.
    merge : bool
        Whether adjacent collinear pieces are merged after the split.
    max_skip : int
        Most beams a group or a merge bridges (dropouts, isolated readings; see the module
        docstring), >= 0; 0 gives the plain grouping and merging of the lecture.
    min_length : float
        Shortest line kept, metres, >= 0: after the merge, lines whose endpoints are closer
        than this are dropped and their points unassigned (0 keeps every line).
    reassign : bool
        Whether the points where two lines touch go to the line they fit best after the
        merge (step 4 of the module docstring); False gives the lecture's split, where a
        split point always stays with the earlier line.
    end_sigmas : float
        End-point test (step 5 of the module docstring), >= 0: an end point of a line
        farther from the line of the other points than this many times their RMS distance
        (distances over the noise of a range error across the line) is unassigned; 0 keeps
        every end point.

    Examples
    --------
    >>> LineParams(max_sigma=0.01).min_points
    5
    >>> LineParams(min_points=1)
    Traceback (most recent call last):
    ...
    ValueError: min_points must be >= 2, got 1
    """

    max_dist: float = 0.25
    max_sigma: float = 0.02
    min_points: int = 5
    range_sigma: float = 0.01
    merge: bool = True
    max_skip: int = 2
    min_length: float = 0.0
    reassign: bool = True
    end_sigmas: float = 3.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "max_dist", check_positive(self.max_dist, "max_dist"))
        object.__setattr__(self, "max_sigma", check_positive(self.max_sigma, "max_sigma"))
        object.__setattr__(self, "min_points", check_int(self.min_points, "min_points", 2))
        object.__setattr__(self, "range_sigma", check_positive(self.range_sigma, "range_sigma"))
        if not isinstance(self.merge, bool | np.bool_):
            raise TypeError(f"merge must be a bool, got {self.merge!r}")
        object.__setattr__(self, "merge", bool(self.merge))
        if not isinstance(self.reassign, bool | np.bool_):
            raise TypeError(f"reassign must be a bool, got {self.reassign!r}")
        object.__setattr__(self, "reassign", bool(self.reassign))
        es = check_range(self.end_sigmas, "end_sigmas", -math.inf, math.inf, closed_high=False)
        if es < 0:
            raise ValueError(f"end_sigmas must be >= 0, got {es}")
        object.__setattr__(self, "end_sigmas", es)
        object.__setattr__(self, "max_skip", check_int(self.max_skip, "max_skip", 0))
        ml = check_range(self.min_length, "min_length", -math.inf, math.inf, closed_high=False)
        if ml < 0:
            raise ValueError(f"min_length must be >= 0, got {ml}")
        object.__setattr__(self, "min_length", ml)


@dataclass(frozen=True, slots=True)
class ExtractedLine:
    """One line found in a scan.

    Parameters
    ----------
    rho : float
        Distance of the regression line from the sensor, metres, >= 0.
    alpha : float
        Direction of the line's normal, radians in (-pi, pi] (sensor frame); `line` gives the
        pair as a `processing.types.Line` (Hessian normal form).
    start, end : numpy.ndarray, shape (2,)
        Projections of the first and the last point (in sweep order) onto the line, metres.
    indices : numpy.ndarray, shape (K,) int64
        Beam indices into the scan of the points on the line, in sweep order (a line across
        the seam of a full circle runs e.g. ``718, 719, 0, 1, ...``). Valid beams between
        them that are not on the line (a bridged gap, see the module docstring) are
        unassigned.
    covariance : numpy.ndarray, shape (2, 2)
        Covariance of ``(rho, alpha)`` (m^2, m rad; m rad, rad^2): first-order propagation of
        independent range errors of standard deviation ``range_sigma`` through the regression
        (Arras & Siegwart 1997); beam angles are taken as exact.
    sigma : float
        RMS orthogonal distance of the points to the line, metres.
    """

    rho: float
    alpha: float
    start: np.ndarray
    end: np.ndarray
    indices: np.ndarray
    covariance: np.ndarray
    sigma: float

    @property
    def line(self) -> Line:
        """The line in Hessian normal form."""
        return Line(self.rho, self.alpha)

    @property
    def n_points(self) -> int:
        """Number of points on the line."""
        return int(self.indices.size)

    @property
    def length(self) -> float:
        """Distance between the endpoints, metres."""
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])

    @property
    def segment(self) -> Segment:
        """The segment between the endpoints."""
        return Segment(self.start[0], self.start[1], self.end[0], self.end[1])


@dataclass(frozen=True, slots=True)
class LineExtraction:
    """The result of `extract_lines`.

    Parameters
    ----------
    lines : tuple of ExtractedLine
        Lines in processing order (sweep order, rotated to start after a gap in a full circle).
    unassigned : numpy.ndarray, shape (U,) int64
        Sorted beam indices of valid beams that are on no line.
    labels : numpy.ndarray, shape (N,) int64
        For each beam of the scan, the index of its line in `lines`, or -1 (unassigned or an
        invalid beam).
    """

    lines: tuple[ExtractedLine, ...]
    unassigned: np.ndarray
    labels: np.ndarray

    def __len__(self) -> int:
        return len(self.lines)

    def segments(self) -> np.ndarray:
        """Endpoints of all lines as ``[x1, y1, x2, y2]`` rows, shape (L, 4), metres."""
        if not self.lines:
            return np.empty((0, 4))
        return np.array([np.concatenate((ln.start, ln.end)) for ln in self.lines])

    def hessian(self) -> np.ndarray:
        """``[rho, alpha]`` of all lines, shape (L, 2) (metres, radians)."""
        if not self.lines:
            return np.empty((0, 2))
        return np.array([[ln.rho, ln.alpha] for ln in self.lines])


def _ro(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _run(scan: Scan, params: LineParams):
    """Shared front end of lines and corners: valid points and the split-and-merge lines."""
    check_scan(scan)
    if not isinstance(params, LineParams):
        raise TypeError(f"params must be a LineParams, got {type(params).__name__}")
    beams, x, y, t = valid_points(scan.ranges, scan.angles, scan.valid)
    parts = split_and_merge(
        x,
        y,
        beams,
        len(scan),
        bool(scan.is_full_circle),
        params.max_dist,
        params.max_sigma,
        params.min_points,
        params.merge,
        params.max_skip,
        params.min_length,
        params.reassign,
        params.end_sigmas,
        params.range_sigma,
    )
    return beams, x, y, t, parts


def extract_lines(
    scan: Scan, params: LineParams | None = None, *, range_sigma=None
) -> LineExtraction:
    """Extract lines from a scan by split-and-merge (see the module docstring for the steps).

    Parameters
    ----------
    scan : Scan
        The scan; only its valid beams (`Scan.valid`) are points.
    params : LineParams, optional
        Thresholds (defaults: ``LineParams()``).
    range_sigma : float or array_like of shape (N,), optional
        Range standard deviation per beam of the scan, metres, > 0, for the line covariances;
        ``params.range_sigma`` when omitted.

    Returns
    -------
    LineExtraction
        Lines with their beam indices, endpoints and covariances, and the unassigned beams.
        An empty or single-point scan gives no lines.

    Examples
    --------
    A wall at x = 2 m seen by 11 beams:

    >>> import numpy as np
    >>> a = np.linspace(-0.5, 0.5, 11)
    >>> res = extract_lines(Scan(ranges=2.0 / np.cos(a), angles=a))
    >>> ln = res.lines[0]
    >>> round(ln.rho, 9), abs(round(ln.alpha, 9)), ln.n_points, res.unassigned.size
    (2.0, 0.0, 11, 0)
    """
    params = LineParams() if params is None else params
    beams, x, y, t, parts = _run(scan, params)
    n_beams = len(scan)
    sig_all = check_sigma_per_beam(
        params.range_sigma if range_sigma is None else range_sigma, n_beams
    )
    order, _ring, _gs, _ge, line_pos, off_arr = parts
    xs, ys, ts = x[order], y[order], t[order]
    sig = sig_all[beams][order]
    rho, alpha, sigma, ends, cov = fit_line_sets(xs, ys, ts, sig, line_pos, off_arr)
    # Beam indices of all lines, concatenated line after line.
    flat = _ro(beams[order][line_pos])
    counts = np.diff(off_arr)
    labels = np.full(n_beams, -1, dtype=np.int64)
    labels[flat] = np.repeat(np.arange(counts.size), counts)
    ends = _ro(ends)
    cov22 = _ro(cov[:, [0, 1, 1, 2]].reshape(-1, 2, 2))
    off = off_arr.tolist()
    lines = tuple(
        ExtractedLine(
            rho=r,
            alpha=a,
            start=ends[i, :2],
            end=ends[i, 2:],
            indices=flat[off[i] : off[i + 1]],
            covariance=cov22[i],
            sigma=sg,
        )
        for i, (r, a, sg) in enumerate(
            zip(rho.tolist(), alpha.tolist(), sigma.tolist(), strict=True)
        )
    )
    valid_unassigned = scan.valid & (labels < 0)
    return LineExtraction(
        lines=lines,
        unassigned=_ro(np.flatnonzero(valid_unassigned).astype(np.int64)),
        labels=_ro(labels),
    )
