"""Grouping of (foreground) readings into clusters, the way line extraction groups points.

The selected valid points, in beam order, are cut wherever two consecutive points are more
than ``max_dist`` apart (the lecture's ``maxdist`` rule, as in
`processing.features.lines`): beams that are not selected (background, invalid) do not cut a
cluster by themselves. In a 360-degree scan (`Scan.is_full_circle`) the last point neighbours
the first, so a cluster seen across the seam comes out whole.

Each cluster carries what leg detection needs: its points, its number of points, its
*width* (distance between its first and its last point), its *diameter* (largest distance
between two of its points) and its mean range from the sensor.

Points are given in the frame of an optional sensor pose (an odometry frame for a moving
sensor); without one they are in the sensor frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from processing.people._checks import check_positive, check_scan, check_sweep_pose, readonly
from processing.types import Pose2D, Scan

__all__ = ["Clusters", "cluster_scan", "group_consecutive"]


@dataclass(frozen=True, slots=True, eq=False)
class Clusters:
    """Clusters of a scan's readings, in sweep order.

    Parameters
    ----------
    indices : numpy.ndarray, shape (M,) int64
        Beam indices of the clustered readings, cluster after cluster, each in sweep order.
    offsets : numpy.ndarray, shape (C + 1,) int64
        Cluster ``k`` holds ``indices[offsets[k]:offsets[k + 1]]``.
    points : numpy.ndarray, shape (M, 2)
        The readings as points (rows match `indices`), metres, in the frame of `origin`.
    origin : numpy.ndarray, shape (2,)
        Sensor position in that frame, metres.
    angle_increment : float
        Angle between beams of the scan, radians (0 for a scan of fewer than two beams).
    n_points : numpy.ndarray, shape (C,) int64
        Points per cluster.
    width : numpy.ndarray, shape (C,)
        Distance between the first and the last point of each cluster, metres.
    diameter : numpy.ndarray, shape (C,)
        Largest distance between two points of each cluster, metres.
    mean_range : numpy.ndarray, shape (C,)
        Mean distance of the points from the sensor, metres.
    centroid : numpy.ndarray, shape (C, 2)
        Mean of the points, metres.
    """

    indices: np.ndarray
    offsets: np.ndarray
    points: np.ndarray
    origin: np.ndarray
    angle_increment: float
    n_points: np.ndarray
    width: np.ndarray
    diameter: np.ndarray
    mean_range: np.ndarray
    centroid: np.ndarray

    def __len__(self) -> int:
        return int(self.offsets.size - 1)

    def members(self, k: int) -> np.ndarray:
        """Beam indices of cluster ``k``, shape (n_k,)."""
        return self.indices[self.offsets[k] : self.offsets[k + 1]]

    def cluster_points(self, k: int) -> np.ndarray:
        """Points of cluster ``k``, shape (n_k, 2), metres."""
        return self.points[self.offsets[k] : self.offsets[k + 1]]

    def labels(self, n_beams: int) -> np.ndarray:
        """Cluster label of every beam of the scan (-1 for beams in no cluster), shape (N,)."""
        out = np.full(n_beams, -1, dtype=np.int64)
        out[self.indices] = np.repeat(np.arange(len(self)), np.diff(self.offsets))
        return out


def group_consecutive(points, max_dist: float, *, closed: bool = False) -> np.ndarray:
    """Cut a sequence of points wherever consecutive points are more than ``max_dist`` apart.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        Points in sequence order, metres.
    max_dist : float
        Largest distance between consecutive points of one group, metres, > 0.
    closed : bool
        Whether the last point neighbours the first (a full circle); then a group that runs
        over the end continues at the start.

    Returns
    -------
    numpy.ndarray, shape (G + 1,) int64
        Group boundaries ``b``: group ``g`` is the positions ``b[g]`` to ``b[g + 1] - 1``,
        taken modulo M. ``b[0]`` is 0, except in a closed sequence whose first and last
        points are neighbours, where the group over the seam starts at ``b[0] > 0``.

    Examples
    --------
    >>> group_consecutive([[0, 0], [0.1, 0], [1, 0], [1.1, 0]], 0.2).tolist()
    [0, 2, 4]
    >>> group_consecutive([[0, 0], [1, 0], [1.1, 0], [0.1, 0]], 0.2, closed=True).tolist()
    [3, 5, 7]
    """
    p = np.asarray(points, dtype=np.float64)
    m = p.shape[0] if p.ndim == 2 else 0
    if m == 0:
        return np.zeros(1, dtype=np.int64)
    d = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1]))
    cuts = np.flatnonzero(d > max_dist) + 1  # position where a new group starts
    if closed and m >= 2 and cuts.size:
        seam = np.hypot(p[0, 0] - p[-1, 0], p[0, 1] - p[-1, 1])
        if seam <= max_dist:
            # The group over the seam starts at the last cut.
            return np.concatenate((cuts[-1:], cuts[:-1] + m, [cuts[-1] + m])).astype(np.int64)
    return np.concatenate(([0], cuts, [m])).astype(np.int64)


@njit(cache=True)
def _cluster_stats(x, y, ox, oy, offsets):
    c = offsets.size - 1
    width = np.empty(c)
    diameter = np.empty(c)
    mean_range = np.empty(c)
    cx = np.empty(c)
    cy = np.empty(c)
    for k in range(c):
        s, e = offsets[k], offsets[k + 1]
        width[k] = np.hypot(x[e - 1] - x[s], y[e - 1] - y[s])
        best = 0.0
        sx = 0.0
        sy = 0.0
        sr = 0.0
        for i in range(s, e):
            sx += x[i]
            sy += y[i]
            sr += np.hypot(x[i] - ox, y[i] - oy)
            for j in range(i + 1, e):
                d = (x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2
                if d > best:
                    best = d
        n = e - s
        diameter[k] = np.sqrt(best)
        mean_range[k] = sr / n
        cx[k] = sx / n
        cy[k] = sy / n
    return width, diameter, mean_range, cx, cy


def cluster_scan(
    scan: Scan, mask=None, max_dist: float = 0.13, *, pose: Pose2D | None = None
) -> Clusters:
    """Group a scan's selected valid readings into clusters (``maxdist`` rule).

    Parameters
    ----------
    scan : Scan
        The scan.
    mask : array_like of bool, shape (N,), optional
        Beams to cluster (e.g. the foreground); all beams when omitted. Invalid beams
        (`Scan.valid` false) are never clustered.
    max_dist : float
        Largest distance between consecutive points of one cluster, metres, > 0.
    pose : Pose2D or array_like of shape (N, 3), optional
        Sensor pose; points are given in its parent frame (sensor frame when omitted). An
        array gives each beam its own pose ``[x, y, theta]`` (a sweep taken while moving,
        `processing.types.sweep_poses`); the clusters' ``origin`` is then the middle beam's.

    Returns
    -------
    Clusters
        The clusters, in sweep order (rotated to start after a gap in a full circle).

    Raises
    ------
    ValueError
        If ``mask`` does not have shape (N,) or ``max_dist`` is not positive.

    Examples
    --------
    >>> import numpy as np
    >>> s = Scan.uniform(-0.1, 0.01, [2.0, 2.0, 2.0, np.inf, 5.0, 5.0, 2.0])
    >>> c = cluster_scan(s, max_dist=0.1)
    >>> [c.members(k).tolist() for k in range(len(c))]
    [[0, 1, 2], [4, 5], [6]]
    """
    check_scan(scan)
    max_dist = check_positive(max_dist, "max_dist")
    n = len(scan)
    pose = check_sweep_pose(pose, n)
    sel = scan.valid
    if mask is not None:
        m = np.asarray(mask)
        if m.dtype != np.bool_:
            raise TypeError(f"mask must be a bool array, got dtype {m.dtype}")
        if m.shape != (n,):
            raise ValueError(f"mask must have shape ({n},) like the scan, got {m.shape}")
        sel = sel & m
    beams = np.flatnonzero(sel)
    pts = _points(scan, beams, pose)
    bounds = group_consecutive(pts, max_dist, closed=bool(scan.is_full_circle))
    start = int(bounds[0])
    if start:
        beams = np.roll(beams, -start)
        pts = np.roll(pts, -start, axis=0)
    offsets = (bounds - start).astype(np.int64)
    origin = np.array([pose.x, pose.y]) if isinstance(pose, Pose2D) else pose[(n - 1) // 2, :2]
    x = np.ascontiguousarray(pts[:, 0])
    y = np.ascontiguousarray(pts[:, 1])
    width, diameter, mean_range, cx, cy = _cluster_stats(x, y, origin[0], origin[1], offsets)
    return Clusters(
        indices=readonly(beams.astype(np.int64)),
        offsets=readonly(offsets),
        points=readonly(pts),
        origin=readonly(origin),
        angle_increment=scan.angle_increment,
        n_points=readonly(np.diff(offsets)),
        width=readonly(width),
        diameter=readonly(diameter),
        mean_range=readonly(mean_range),
        centroid=readonly(np.column_stack((cx, cy)) if cx.size else np.empty((0, 2))),
    )


def _points(scan: Scan, beams: np.ndarray, pose) -> np.ndarray:
    """Points of ``beams`` seen from ``pose`` (a `Pose2D`, or (N, 3) poses of the beams)."""
    r = scan.ranges[beams]
    x, y, th = (pose.x, pose.y, pose.theta) if isinstance(pose, Pose2D) else pose[beams].T
    a = scan.angles[beams] + th
    out = np.empty((beams.size, 2))
    out[:, 0] = x + r * np.cos(a)
    out[:, 1] = y + r * np.sin(a)
    return out
