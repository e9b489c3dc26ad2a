"""Leg detection: which clusters are legs, and where the leg's centre is.

A cluster is a leg candidate when

* its diameter (largest distance between two of its points) is at most ``max_diameter``
  (about 0.2 to 0.3 m: a leg, or two legs side by side; larger clusters are ignored for
  person detection), and
* its number of points fits its range: a leg of diameter ``d`` at range ``r`` spans about
  ``d / (r * angle_increment)`` beams; the count must lie within a factor ``count_factor``
  of that (and be at least ``min_points``).

The leg's centre comes from its arc: the points are pushed back along their beams by the leg
radius ``R = leg_diameter / 2`` (the centre of a circle is ``R`` behind each point seen
head-on), their mean starts a Gauss-Newton fit of a circle of fixed radius ``R`` to the
points (minimising ``sum (|p_i - c| - R)^2``). The fit is kept when it converges within
``R`` of the start and behind the points; else the push-back mean is the centre.

Each leg has a confidence score in (0, 1]: the agreement of its point count with the
expected one, ``min(n, n_exp) / max(n, n_exp)``, times ``exp(-rms^2 / (2 fit_sigma^2))`` of
the RMS residual of the circle fit. It ranks detections for average precision.

References
----------
K. O. Arras, O. Martinez Mozos and W. Burgard, "Using boosted features for the detection of
people in 2D range data", ICRA 2007 (width, point count, circle fit of leg segments).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from processing.people._checks import (
    check_int,
    check_nonnegative,
    check_points,
    check_positive,
    readonly,
)
from processing.people.segmentation import Clusters

__all__ = ["LegDetections", "LegParams", "detect_legs"]


@dataclass(frozen=True, slots=True)
class LegParams:
    """Parameters of leg detection.

    Parameters
    ----------
    max_diameter : float
        Largest cluster diameter taken for a leg, metres, > 0.
    min_diameter : float
        Smallest cluster diameter taken for a leg, metres, >= 0.
    leg_diameter : float
        Expected diameter of a leg, metres, > 0: sets the expected point count and the radius
        of the circle fit.
    count_factor : float
        Accepted factor between a cluster's point count and the expected one, >= 1.
    min_points : int
        Fewest points of a leg, >= 1.
    fit_sigma : float
        Scale of the circle-fit residual in the confidence score, metres, > 0.

    Examples
    --------
    >>> LegParams().max_diameter
    0.3
    >>> LegParams(count_factor=0.5)
    Traceback (most recent call last):
    ...
    ValueError: count_factor must be >= 1, got 0.5
    """

    max_diameter: float = 0.3
    min_diameter: float = 0.0
    leg_diameter: float = 0.12
    count_factor: float = 2.5
    min_points: int = 2
    fit_sigma: float = 0.03

    def __post_init__(self) -> None:
        for name in ("max_diameter", "leg_diameter", "count_factor", "fit_sigma"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
        object.__setattr__(self, "min_diameter",
                           check_nonnegative(self.min_diameter, "min_diameter"))  # fmt: skip
        if self.count_factor < 1:
            raise ValueError(f"count_factor must be >= 1, got {self.count_factor}")
        if self.min_diameter > self.max_diameter:
            raise ValueError(
                f"min_diameter must be <= max_diameter={self.max_diameter}, "
                f"got {self.min_diameter}"
            )
        object.__setattr__(self, "min_points", check_int(self.min_points, "min_points", 1))


@dataclass(frozen=True, slots=True, eq=False)
class LegDetections:
    """Legs found in one scan.

    Parameters
    ----------
    positions : numpy.ndarray, shape (L, 2)
        Leg centres, metres, in the frame of the clusters.
    cluster : numpy.ndarray, shape (L,) int64
        Index of each leg's cluster in the `Clusters` it came from.
    n_points : numpy.ndarray, shape (L,) int64
        Points of each leg's cluster.
    diameter : numpy.ndarray, shape (L,)
        Diameter of each leg's cluster, metres.
    residual : numpy.ndarray, shape (L,)
        RMS residual of the circle fit, metres.
    scores : numpy.ndarray, shape (L,)
        Confidence in (0, 1].
    """

    positions: np.ndarray
    cluster: np.ndarray
    n_points: np.ndarray
    diameter: np.ndarray
    residual: np.ndarray
    scores: np.ndarray

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    @classmethod
    def empty(cls) -> LegDetections:
        """No legs."""
        e = readonly(np.empty(0))
        ei = readonly(np.empty(0, dtype=np.int64))
        return cls(readonly(np.empty((0, 2))), ei, ei, e, e, e)

    @classmethod
    def from_positions(cls, positions, n_points=None, scores=None) -> LegDetections:
        """Legs at given centres, e.g. from a detector of your own (cluster -1, no fit: 0).

        Parameters
        ----------
        positions : array_like, shape (L, 2)
            Leg centres, metres, finite.
        n_points : array_like of int, shape (L,), optional
            Points (beams) of each leg, >= 1 (2 when omitted); `PeopleTracker.update_legs`
            starts tracks only from legs of at least ``spawn_min_points``.
        scores : array_like, shape (L,), optional
            Confidences in (0, 1] (1 when omitted).

        Examples
        --------
        >>> legs = LegDetections.from_positions([[1.0, 2.0], [1.2, 2.1]], n_points=[3, 1])
        >>> len(legs), legs.n_points.tolist(), legs.scores.tolist()
        (2, [3, 1], [1.0, 1.0])
        """
        p = check_points(positions, "positions").copy()
        n = p.shape[0]
        k = np.full(n, 2, dtype=np.int64) if n_points is None else np.asarray(n_points)
        if k.shape != (n,) or k.dtype.kind not in "iu" or (k < 1).any():
            raise ValueError(f"n_points must be {n} integers >= 1, got {k.dtype} {k.shape}")
        s = np.ones(n) if scores is None else np.array(scores, dtype=np.float64)
        if s.shape != (n,) or not np.all((s > 0) & (s <= 1)):
            raise ValueError(f"scores must be {n} numbers in (0, 1], got {s.shape}")
        z = readonly(np.zeros(n))
        return cls(readonly(p), readonly(np.full(n, -1, dtype=np.int64)),
                   readonly(k.astype(np.int64)), z, z, readonly(s))  # fmt: skip


@njit(cache=True)
def _fit_legs(x, y, ox, oy, offsets, chosen, radius):
    k_n = chosen.size
    cx = np.empty(k_n)
    cy = np.empty(k_n)
    rms = np.empty(k_n)
    for q in range(k_n):
        k = chosen[q]
        s, e = offsets[k], offsets[k + 1]
        n = e - s
        # Push every point back along its beam by the radius.
        px = 0.0
        py = 0.0
        rmin = np.inf
        for i in range(s, e):
            dx, dy = x[i] - ox, y[i] - oy
            d = math.sqrt(dx * dx + dy * dy)
            rmin = min(rmin, d)
            if d > 0.0:
                px += x[i] + radius * dx / d
                py += y[i] + radius * dy / d
            else:
                px += x[i]
                py += y[i]
        x0, y0 = px / n, py / n
        bx, by = x0, y0
        if n >= 2:
            ok = True
            for _ in range(20):
                a11 = 0.0
                a12 = 0.0
                a22 = 0.0
                g1 = 0.0
                g2 = 0.0
                for i in range(s, e):
                    dx, dy = x[i] - bx, y[i] - by
                    d = math.sqrt(dx * dx + dy * dy)
                    if d == 0.0:
                        ok = False
                        break
                    jx, jy = -dx / d, -dy / d
                    res = d - radius
                    a11 += jx * jx
                    a12 += jx * jy
                    a22 += jy * jy
                    g1 += jx * res
                    g2 += jy * res
                det = a11 * a22 - a12 * a12
                if not ok or det <= 1e-9 * (a11 + a22) ** 2:
                    ok = False
                    break
                sx = -(a22 * g1 - a12 * g2) / det
                sy = -(a11 * g2 - a12 * g1) / det
                bx += sx
                by += sy
                if sx * sx + sy * sy < 1e-14:
                    break
            if ok:
                far = math.hypot(bx - ox, by - oy) > rmin
                near = math.hypot(bx - x0, by - y0) <= radius
                ok = far and near
            if not ok:
                bx, by = x0, y0
        acc = 0.0
        for i in range(s, e):
            res = math.hypot(x[i] - bx, y[i] - by) - radius
            acc += res * res
        cx[q] = bx
        cy[q] = by
        rms[q] = math.sqrt(acc / n)
    return cx, cy, rms


def detect_legs(clusters: Clusters, params: LegParams | None = None) -> LegDetections:
    """Pick the leg-like clusters and estimate each leg's centre.

    Parameters
    ----------
    clusters : Clusters
        Clusters of one scan (`processing.people.segmentation.cluster_scan`).
    params : LegParams, optional
        Thresholds (defaults: ``LegParams()``).

    Returns
    -------
    LegDetections
        The legs, in cluster order. A scan of fewer than two beams has no legs.

    Examples
    --------
    A leg of radius 6 cm, 2 m in front of the sensor, seen by beams 0.5 degrees apart:

    >>> import numpy as np
    >>> from processing.types import Scan
    >>> from processing.geometry import cast_scan
    >>> from processing.types import Pose2D
    >>> a = np.radians(np.arange(-20, 20, 0.5))
    >>> r = cast_scan(Pose2D(), a, 10.0, circles=[[2.0, 0.1, 0.06]]).ranges
    >>> from processing.people.segmentation import cluster_scan
    >>> legs = detect_legs(cluster_scan(Scan(r, a), max_dist=0.1))
    >>> legs.positions.round(3).tolist()
    [[2.0, 0.1]]
    """
    if not isinstance(clusters, Clusters):
        raise TypeError(f"clusters must be a Clusters, got {type(clusters).__name__}")
    params = LegParams() if params is None else params
    if not isinstance(params, LegParams):
        raise TypeError(f"params must be a LegParams, got {type(params).__name__}")
    if len(clusters) == 0 or clusters.angle_increment <= 0:
        return LegDetections.empty()
    n = clusters.n_points
    with np.errstate(divide="ignore"):
        expected = params.leg_diameter / (clusters.mean_range * clusters.angle_increment)
    f = params.count_factor
    ok = (
        (n >= params.min_points)
        & (clusters.diameter <= params.max_diameter)
        & (clusters.diameter >= params.min_diameter)
        & (n <= expected * f)
        & (n * f >= expected)
    )
    chosen = np.flatnonzero(ok)
    if chosen.size == 0:
        return LegDetections.empty()
    pts = clusters.points
    x = np.ascontiguousarray(pts[:, 0])
    y = np.ascontiguousarray(pts[:, 1])
    o = clusters.origin
    cx, cy, rms = _fit_legs(x, y, float(o[0]), float(o[1]), clusters.offsets, chosen,
                            0.5 * params.leg_diameter)  # fmt: skip
    ne = np.maximum(expected[chosen], 1.0)
    nc = n[chosen]
    agreement = np.minimum(nc, ne) / np.maximum(nc, ne)
    scores = agreement * np.exp(-0.5 * (rms / params.fit_sigma) ** 2)
    return LegDetections(
        positions=readonly(np.column_stack((cx, cy))),
        cluster=readonly(chosen.astype(np.int64)),
        n_points=readonly(nc.astype(np.int64)),
        diameter=readonly(clusters.diameter[chosen].copy()),
        residual=readonly(rms),
        scores=readonly(scores),
    )
