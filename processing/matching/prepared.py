"""A scan made ready for matching: valid readings in beam order, surfaces, normals, k-d tree.

`prepare_scan` turns a `Scan` (or an ``(N, 2)`` array of points in the sensor frame, in beam
order) into a `PreparedScan`. Prepare a reference once and match many scans against it: the
k-d tree (scipy's ``cKDTree``) is built here, never per iteration or per match.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.spatial import cKDTree

from processing.types import Pose2D, Scan

__all__ = ["PreparedScan", "as_guess", "prepare_scan", "readings"]


@numba.njit(cache=True)
def _joined_kernel(ranges, angles, wrap, breakpoint_angle, sigma):  # pragma: no cover - numba
    n = ranges.size
    joined = np.zeros(n, dtype=np.bool_)
    if n < 2:
        return joined
    last = n if wrap and n > 2 else n - 1
    for j in range(last):
        k = j + 1 if j + 1 < n else 0
        dphi = abs(angles[k] - angles[j])
        if dphi > math.pi:
            dphi = 2.0 * math.pi - dphi
        if dphi >= breakpoint_angle:
            joined[j] = True
            continue
        dmax = ranges[j] * math.sin(dphi) / math.sin(breakpoint_angle - dphi) + 3.0 * sigma
        dx = ranges[k] * math.cos(angles[k]) - ranges[j] * math.cos(angles[j])
        dy = ranges[k] * math.sin(angles[k]) - ranges[j] * math.sin(angles[j])
        joined[j] = dx * dx + dy * dy <= dmax * dmax
    return joined


@numba.njit(cache=True)
def _direction(points, joined, j, step, count):  # pragma: no cover - numba
    """Principal direction (mod pi) of up to `count` joined points from j going by `step`."""
    n = points.shape[0]
    idx = np.empty(count, dtype=np.int64)
    idx[0] = j
    m = 1
    cur = j
    while m < count:
        if step > 0:
            if not joined[cur]:
                break
            cur = cur + 1 if cur + 1 < n else 0
        else:
            prev = cur - 1 if cur > 0 else n - 1
            if not joined[prev]:
                break
            cur = prev
        if cur == j:
            break
        idx[m] = cur
        m += 1
    if m < 2:
        return np.nan, 0.0
    mx = 0.0
    my = 0.0
    for t in range(m):
        mx += points[idx[t], 0]
        my += points[idx[t], 1]
    mx /= m
    my /= m
    cxx = 0.0
    cxy = 0.0
    cyy = 0.0
    for t in range(m):
        dx = points[idx[t], 0] - mx
        dy = points[idx[t], 1] - my
        cxx += dx * dx
        cxy += dx * dy
        cyy += dy * dy
    phi = 0.5 * math.atan2(2.0 * cxy, cxx - cyy)
    # Standard deviation of the fitted direction for unit range noise: 1 / sqrt(Σ u²), u the
    # positions along the line (least-squares slope).
    c = math.cos(phi)
    s = math.sin(phi)
    suu = c * c * cxx + 2.0 * c * s * cxy + s * s * cyy
    return phi, 1.0 / math.sqrt(suu) if suu > 0.0 else np.inf


@numba.njit(cache=True)
def _split_corners(points, joined, window, corner_angle, sigma):  # pragma: no cover - numba
    """Unjoin the segments (j, j+1) that span a corner.

    The turn at a segment is the angle between the line fitted to the points up to j and the
    one fitted from j+1 on (``window + 1`` points each, within the joined run). A segment spans
    a corner when its turn exceeds corner_angle and three standard deviations of the turn that
    range noise sigma would cause, and is the largest among its joined neighbours (windows
    next to a corner straddle it and turn less).
    """
    n = points.shape[0]
    count = window + 1
    turn = np.zeros(n)
    for j in range(n):
        if not joined[j]:
            continue
        k = j + 1 if j + 1 < n else 0
        a, sa = _direction(points, joined, j, -1, count)
        b, sb = _direction(points, joined, k, 1, count)
        if math.isnan(a) or math.isnan(b):
            continue
        d = abs(a - b)
        if d > 0.5 * math.pi:
            d = math.pi - d
        if d > corner_angle and d > 3.0 * sigma * math.sqrt(sa * sa + sb * sb):
            turn[j] = d
    out = joined.copy()
    for j in range(n):
        if turn[j] == 0.0:
            continue
        prev = j - 1 if j > 0 else n - 1
        nxt = j + 1 if j + 1 < n else 0
        if (joined[prev] and turn[prev] > turn[j]) or (joined[nxt] and turn[nxt] >= turn[j]):
            continue
        out[j] = False
    return out


@numba.njit(cache=True)
def _normals_kernel(points, joined, window):  # pragma: no cover - numba
    n = points.shape[0]
    out = np.full((n, 2), np.nan)
    for j in range(n):
        # Walk along joined neighbours on both sides, at most `window` steps each.
        lo = j
        for _ in range(window):
            prev = lo - 1 if lo > 0 else n - 1
            if prev == j or not joined[prev]:
                break
            lo = prev
        hi = j
        for _ in range(window):
            if not joined[hi]:
                break
            nxt = hi + 1 if hi + 1 < n else 0
            if nxt == j or nxt == lo:
                break
            hi = nxt
        cnt = 0
        sx = 0.0
        sy = 0.0
        i = lo
        while True:
            sx += points[i, 0]
            sy += points[i, 1]
            cnt += 1
            if i == hi:
                break
            i = i + 1 if i + 1 < n else 0
        if cnt < 2:
            continue
        mx = sx / cnt
        my = sy / cnt
        cxx = 0.0
        cxy = 0.0
        cyy = 0.0
        i = lo
        while True:
            dx = points[i, 0] - mx
            dy = points[i, 1] - my
            cxx += dx * dx
            cxy += dx * dy
            cyy += dy * dy
            if i == hi:
                break
            i = i + 1 if i + 1 < n else 0
        # Direction of the largest spread; the normal is perpendicular to it.
        phi = 0.5 * math.atan2(2.0 * cxy, cxx - cyy)
        out[j, 0] = -math.sin(phi)
        out[j, 1] = math.cos(phi)
    return out


@numba.njit(cache=True)
def _surface_normals(points, surface, local, tol):  # pragma: no cover - numba
    """Replace local normals by the normal of a line fitted to the whole straight surface.

    A surface (run of joined points) of >= 3 points whose points lie within ``tol`` (RMS) of
    their fitted line takes that line's normal; others keep the local normals.
    """
    n = points.shape[0]
    out = local.copy()
    ns = surface.max() + 1 if n else 0
    cnt = np.zeros(ns)
    sx = np.zeros(ns)
    sy = np.zeros(ns)
    for i in range(n):
        g = surface[i]
        cnt[g] += 1.0
        sx[g] += points[i, 0]
        sy[g] += points[i, 1]
    cxx = np.zeros(ns)
    cxy = np.zeros(ns)
    cyy = np.zeros(ns)
    for i in range(n):
        g = surface[i]
        dx = points[i, 0] - sx[g] / cnt[g]
        dy = points[i, 1] - sy[g] / cnt[g]
        cxx[g] += dx * dx
        cxy[g] += dx * dy
        cyy[g] += dy * dy
    nx = np.full(ns, np.nan)
    ny = np.full(ns, np.nan)
    for g in range(ns):
        if cnt[g] < 3:
            continue
        phi = 0.5 * math.atan2(2.0 * cxy[g], cxx[g] - cyy[g])
        c = math.cos(phi)
        s = math.sin(phi)
        # Spread across the line: variance along the normal (-s, c).
        across = (s * s * cxx[g] - 2.0 * s * c * cxy[g] + c * c * cyy[g]) / cnt[g]
        if across <= tol * tol:
            nx[g] = -s
            ny[g] = c
    for i in range(n):
        g = surface[i]
        if not math.isnan(nx[g]):
            out[i, 0] = nx[g]
            out[i, 1] = ny[g]
    return out


@numba.njit(cache=True)
def _fitted_lines(points, joined, wrap, max_side, min_span):  # pragma: no cover - numba
    """A least-squares line through each point's neighbourhood on its straight surface.

    Around point ``j`` the window grows one joined neighbour at a time on each side (never
    across a breakpoint or corner) until its ends are ``min_span`` metres apart or it holds
    ``max_side`` neighbours on each side. Returns ``(normals, feet)``: the unit normal of the
    principal-axis line of the window and the foot of ``j`` on that line (``nan`` for points
    without a joined neighbour).
    """
    n = points.shape[0]
    normals = np.full((n, 2), np.nan)
    feet = np.full((n, 2), np.nan)
    for j in range(n):
        lo = j
        hi = j
        cnt = 1
        for _ in range(max_side):
            grew = False
            prev = lo - 1 if lo > 0 else (n - 1 if wrap else -1)
            if prev >= 0 and prev != hi and joined[prev]:
                lo = prev
                cnt += 1
                grew = True
            nxt = hi + 1 if hi + 1 < n else (0 if wrap else -1)
            if nxt >= 0 and nxt != lo and joined[hi]:
                hi = nxt
                cnt += 1
                grew = True
            dx = points[hi, 0] - points[lo, 0]
            dy = points[hi, 1] - points[lo, 1]
            if not grew or dx * dx + dy * dy >= min_span * min_span:
                break
        if cnt < 2:
            continue
        mx = 0.0
        my = 0.0
        i = lo
        for _ in range(cnt):
            mx += points[i, 0]
            my += points[i, 1]
            i = i + 1 if i + 1 < n else 0
        mx /= cnt
        my /= cnt
        cxx = 0.0
        cxy = 0.0
        cyy = 0.0
        i = lo
        for _ in range(cnt):
            dx = points[i, 0] - mx
            dy = points[i, 1] - my
            cxx += dx * dx
            cxy += dx * dy
            cyy += dy * dy
            i = i + 1 if i + 1 < n else 0
        phi = 0.5 * math.atan2(2.0 * cxy, cxx - cyy)
        nx = -math.sin(phi)
        ny = math.cos(phi)
        off = nx * (points[j, 0] - mx) + ny * (points[j, 1] - my)
        normals[j, 0] = nx
        normals[j, 1] = ny
        feet[j, 0] = points[j, 0] - off * nx
        feet[j, 1] = points[j, 1] - off * ny
    return normals, feet


@dataclass(frozen=True, slots=True, eq=False)
class PreparedScan:
    """Valid readings of one scan with what the matchers need, all arrays read-only.

    Build it with `prepare_scan`.

    Attributes
    ----------
    points : numpy.ndarray, shape (N, 2)
        Valid points in the sensor frame, metres, in beam order.
    ranges : numpy.ndarray, shape (N,)
        Their ranges, metres.
    angles : numpy.ndarray, shape (N,)
        Their bearings in the sensor frame, radians.
    joined : numpy.ndarray, shape (N,) bool
        ``joined[j]``: points ``j`` and ``j + 1`` lie on one straight stretch of surface (no
        breakpoint and no corner between them); ``joined[N - 1]`` joins the last point to
        the first in a full-circle scan.
    normals : numpy.ndarray, shape (N, 2)
        Unit surface normals: of the line fitted to the point's whole straight surface when
        that surface has >= 3 points within ``3 range_sigma`` (RMS) of its line, else from a
        principal-axis fit over up to ``normal_window`` joined neighbours on each side
        (``nan`` for isolated points).
    tree : scipy.spatial.cKDTree
        Nearest-neighbour index over ``points``.
    rms_range : float
        Root mean square of ``ranges``, metres (the lever arm that scales heading errors).
    wrap : bool
        Whether the scan is a full circle (its last beam neighbours its first).
    ordered : bool
        Whether the bearings increase strictly over less than a full turn (always so for a
        `Scan`), which lets PL-ICP search correspondences in beam order.
    corner : numpy.ndarray, shape (N,) bool
        ``corner[j]``: points ``j`` and ``j + 1`` are on one surface that turns a corner
        between them (so ``joined[j]`` is False).
    surface : numpy.ndarray, shape (N,) int64
        Id of the straight surface (maximal run of joined points) each point belongs to.
    line_normals : numpy.ndarray, shape (N, 2)
        Unit normal of the least-squares line through each point's neighbourhood on its
        surface (``line_span``, ``line_window`` of `prepare_scan`); ``nan`` for isolated points.
    line_feet : numpy.ndarray, shape (N, 2)
        The foot of each point on that line, metres (``nan`` for isolated points).
    """

    points: np.ndarray
    ranges: np.ndarray
    angles: np.ndarray
    joined: np.ndarray
    normals: np.ndarray
    tree: cKDTree
    rms_range: float
    wrap: bool
    ordered: bool
    corner: np.ndarray
    surface: np.ndarray
    line_normals: np.ndarray
    line_feet: np.ndarray

    def __len__(self) -> int:
        return int(self.ranges.size)


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


def readings(scan, name: str = "scan") -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """Valid points, ranges and bearings of a `Scan` or an ``(N, 2)`` point array.

    Parameters
    ----------
    scan : Scan or array_like, shape (N, 2)
        A scan (its `Scan.valid` readings are used) or points in the sensor frame (metres,
        sensor at the origin, rows in beam order; rows that are not finite or sit at the origin
        are dropped).
    name : str
        Argument name for error messages.

    Returns
    -------
    points : numpy.ndarray, shape (M, 2)
    ranges : numpy.ndarray, shape (M,)
    angles : numpy.ndarray, shape (M,)
    wrap : bool
        Whether the readings go full circle.
    """
    if isinstance(scan, PreparedScan):
        return scan.points, scan.ranges, scan.angles, scan.wrap
    if isinstance(scan, Scan):
        v = scan.valid
        ranges = np.array(scan.ranges[v], dtype=np.float64)
        angles = np.array(scan.angles[v], dtype=np.float64)
        points = scan.points()
        return points, ranges, angles, scan.is_full_circle
    if isinstance(scan, str | bytes) or (
        not hasattr(scan, "__len__") and not hasattr(scan, "__array__")
    ):
        raise TypeError(
            f"{name} must be a Scan or an (N, 2) array of points, got {type(scan).__name__}"
        )
    try:
        p = np.asarray(scan, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a Scan or an (N, 2) array of points, got {type(scan).__name__}"
        ) from None
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {p.shape}")
    r = np.hypot(p[:, 0], p[:, 1])
    keep = np.isfinite(r) & (r > 0.0)
    p = np.ascontiguousarray(p[keep])
    r = r[keep]
    a = np.arctan2(p[:, 1], p[:, 0])
    return p, r, a, False


def _missed_between(scan: Scan) -> np.ndarray:
    """``out[j]``: a beam without an echo lies between valid readings ``j`` and ``j + 1``.

    Aligned with the valid readings (`readings`); the last entry looks across the wrap of a
    full-circle scan (False otherwise). A beam without an echo is one whose reading is not
    valid and not ``nan``: no return within range (``+inf``, or beyond ``range_max``) or too
    close (``-inf``, or below ``range_min``). Such a beam passed between the two points without
    meeting a surface, so no surface joins them; ``nan`` (an erroneous reading) says nothing.
    """
    v = scan.valid
    idx = np.flatnonzero(v)
    out = np.zeros(idx.size, dtype=np.bool_)
    if idx.size == 0:
        return out
    miss = ~v & ~np.isnan(scan.ranges)
    c = np.concatenate([[0], np.cumsum(miss)])  # c[k] = misses among beams [0, k)
    out[:-1] = c[idx[1:]] - c[idx[:-1] + 1] > 0
    if scan.is_full_circle:
        out[-1] = (c[-1] - c[idx[-1] + 1]) + c[idx[0]] > 0
    return out


def prepare_scan(
    scan,
    *,
    breakpoint_angle: float = math.radians(10.0),
    range_sigma: float = 0.01,
    normal_window: int = 4,
    corner_angle: float = math.radians(30.0),
    line_window: int = 8,
    line_span: float = 0.3,
) -> PreparedScan:
    """Prepare a scan for matching (valid points, surface breakpoints, normals, k-d tree).

    Parameters
    ----------
    scan : Scan or array_like, shape (N, 2)
        A scan, or points in the sensor frame (metres, sensor at the origin, rows in beam
        order; non-finite rows dropped).
    breakpoint_angle : float
        Grazing angle of the adaptive breakpoint detector (Borges & Aldon 2004, "Line
        extraction in 2D range images for mobile robotics", J. Intell. Robot. Syst. 40):
        consecutive points ``j, j+1`` with bearing gap ``dphi`` are on one surface when their
        distance is at most ``r_j sin(dphi) / sin(breakpoint_angle - dphi) + 3 range_sigma``.
        Radians in (0, pi/2). For a `Scan`, points with a beam between them that got no echo
        (no return or too close, not ``nan``) are never on one surface.
    range_sigma : float
        Range noise standard deviation, metres, >= 0.
    normal_window : int
        Joined neighbours on each side used for the normals and for corner detection, >= 1.
    corner_angle : float
        Consecutive points are also split where the surface turns: when the line fitted to
        ``normal_window + 1`` points ending at ``j`` and the one starting at ``j + 1`` differ
        in direction by more than this, radians in (0, pi/2), and by more than three standard
        deviations of the difference expected from ``range_sigma``. A segment across a corner would
        cut it, which biases point-to-line matching.
    line_window : int
        At most this many joined neighbours on each side of a point go into its fitted line
        (`PreparedScan.line_normals`), >= 1.
    line_span : float
        ... and the window stops growing once its ends are this far apart, metres, > 0.

    Returns
    -------
    PreparedScan

    Examples
    --------
    >>> import numpy as np
    >>> pts = np.column_stack([np.full(5, 2.0), np.linspace(-1.0, 1.0, 5)])
    >>> ref = prepare_scan(pts)
    >>> len(ref), ref.joined.tolist()
    (5, [True, True, True, True, False])
    >>> np.abs(ref.normals).round(6).tolist()[2]
    [1.0, 0.0]
    """
    if isinstance(scan, PreparedScan):
        return scan
    for nm, v in (("breakpoint_angle", breakpoint_angle), ("range_sigma", range_sigma),
                  ("corner_angle", corner_angle)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ValueError(f"{nm} must be a finite real number, got {v!r}")
    if not 0.0 < breakpoint_angle < math.pi / 2:
        raise ValueError(f"breakpoint_angle must be in (0, pi/2), got {breakpoint_angle}")
    if not 0.0 < corner_angle < math.pi / 2:
        raise ValueError(f"corner_angle must be in (0, pi/2), got {corner_angle}")
    if range_sigma < 0.0:
        raise ValueError(f"range_sigma must be >= 0, got {range_sigma}")
    if isinstance(normal_window, bool) or not isinstance(normal_window, int) or normal_window < 1:
        raise ValueError(f"normal_window must be an int >= 1, got {normal_window!r}")
    if isinstance(line_window, bool) or not isinstance(line_window, int) or line_window < 1:
        raise ValueError(f"line_window must be an int >= 1, got {line_window!r}")
    if (isinstance(line_span, bool) or not isinstance(line_span, int | float)
            or not math.isfinite(line_span) or line_span <= 0.0):
        raise ValueError(f"line_span must be a finite real number > 0, got {line_span!r}")
    points, ranges, angles, wrap = readings(scan)
    n = ranges.size
    if n:
        unbroken = _joined_kernel(ranges, angles, bool(wrap), float(breakpoint_angle),
                                  float(range_sigma))
        if isinstance(scan, Scan):
            # The breakpoint test bounds the gap between neighbours only when their bearings
            # are close; across beams that went through without an echo (the far ends of a
            # corridor beyond range, a doorway) it would join the last points on either side
            # into a surface that is not there.
            unbroken &= ~_missed_between(scan)
        joined = _split_corners(points, unbroken, int(normal_window), float(corner_angle),
                                float(range_sigma))
        corner = unbroken & ~joined
        normals = _normals_kernel(points, joined, int(normal_window))
        rms = float(np.sqrt(np.mean(ranges * ranges)))
    else:
        joined = np.zeros(0, dtype=np.bool_)
        corner = np.zeros(0, dtype=np.bool_)
        normals = np.zeros((0, 2))
        rms = 0.0
    tree = cKDTree(points if n else np.zeros((0, 2)))
    ordered = bool(n > 0 and np.all(np.diff(angles) > 0) and angles[-1] - angles[0] < 2 * np.pi)
    surface = np.zeros(n, dtype=np.int64)
    if n > 1:
        surface[1:] = np.cumsum(~joined[:-1])
        if wrap and joined[-1]:
            surface[surface == surface[-1]] = 0
    if n:
        normals = _surface_normals(points, surface, normals, 3.0 * float(range_sigma) + 1e-9)
        line_normals, line_feet = _fitted_lines(points, joined, bool(wrap), int(line_window),
                                                float(line_span))
    else:
        line_normals, line_feet = np.zeros((0, 2)), np.zeros((0, 2))
    return PreparedScan(
        points=_ro(points),
        ranges=_ro(ranges),
        angles=_ro(angles),
        joined=_ro(joined),
        normals=_ro(normals),
        tree=tree,
        rms_range=rms,
        wrap=bool(wrap),
        ordered=ordered,
        corner=_ro(corner),
        surface=_ro(surface),
        line_normals=_ro(line_normals),
        line_feet=_ro(line_feet),
    )


def as_guess(guess, name: str = "guess") -> Pose2D:
    """Coerce an initial guess (``Pose2D``, ``[x, y, theta]`` or ``None``) to a `Pose2D`.

    Raises
    ------
    ValueError
        When the guess has the wrong shape or is not finite (``nan`` or ``inf``).
    TypeError
        When it is neither a pose nor a sequence of three numbers.
    """
    if guess is None:
        return Pose2D()
    if isinstance(guess, Pose2D):
        return guess
    try:
        g = np.asarray(guess, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a Pose2D or [x, y, theta], got {type(guess).__name__}"
        ) from None
    if g.shape != (3,):
        raise ValueError(f"{name} must have shape (3,) as [x, y, theta], got {g.shape}")
    if not np.all(np.isfinite(g)):
        raise ValueError(f"{name} must be finite, got {g.tolist()}")
    return Pose2D(float(g[0]), float(g[1]), float(g[2]))
