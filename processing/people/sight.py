"""Line of sight to tracked people: does the scan see through a track, or is it occluded.

A track that gets no detection in a scan is either **occluded** (something nearer to the
sensor stands in the line of sight) or in plain view of the laser, which then **sees
through** the place where the person should be (every beam towards it returns from farther
away, or not at all): negative evidence that the person is not there. `PeopleTracker`
deletes a track the scan keeps seeing through (``TrackerParams.max_seen_through``), the
occlusion reasoning of K. O. Arras, S. Grzonka, M. Luber and W. Burgard, "Efficient people
tracking in laser range data using a multi-hypothesis leg-tracker with adaptive occlusion
probabilities", ICRA 2008 (a track's detection probability is lowered when the scan shows
it occluded, so that only a track in plain view is penalised for a missed detection).

`line_of_sight` classifies points (track positions) against one scan. The beams looked at
are those whose bearing lies within ``half_width`` metres (sideways, at the point's range)
of the point's bearing:

``SEEN_THROUGH`` (1)
    every such beam returned from farther than the point's range plus ``margin``, or had no
    return within the sensor's range (``+inf``); none was erroneous (``nan``);
``OCCLUDED`` (2)
    at least one such beam returned from nearer than the point's range minus ``margin``
    (``-inf``, too close to measure, counts as near), and none from around the point;
``UNKNOWN`` (0)
    anything else: a return near the point (something is there, detected or not), an
    erroneous reading, a point outside the field of view or beyond ``range_max``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from processing.people._checks import check_points, check_pose, check_positive, check_scan
from processing.types import Pose2D, Scan

__all__ = ["OCCLUDED", "SEEN_THROUGH", "UNKNOWN", "line_of_sight"]

UNKNOWN, SEEN_THROUGH, OCCLUDED = 0, 1, 2


def line_of_sight(scan: Scan, points, *, pose: Pose2D | None = None, half_width: float = 0.3,
                  margin: float = 0.5) -> np.ndarray:
    """Classify points as seen through, occluded or unknown in one scan (module docstring).

    Parameters
    ----------
    scan : Scan
        The scan.
    points : array_like, shape (T, 2)
        Points (track positions) in the frame of ``pose``, metres.
    pose : Pose2D, optional
        Sensor pose in that frame (identity: the points are in the sensor frame).
    half_width : float
        Half the width of the window of beams looked at, across the line of sight at the
        point's range, metres, > 0 (about a person's half width plus the track's error).
    margin : float
        How much farther (nearer) than the point a return must be to see through it (to
        occlude it), metres, > 0 (about a person's depth: legs up to half a step behind
        or before the centre).

    Returns
    -------
    numpy.ndarray, shape (T,) int8
        `SEEN_THROUGH`, `OCCLUDED` or `UNKNOWN` per point.

    Examples
    --------
    A wall 5 m away to the right, something 1 m away to the left; points 3 m to the right
    (seen through), 3 m to the left (occluded), on the wall and behind the sensor (unknown):

    >>> import numpy as np
    >>> from processing.types import Scan
    >>> scan = Scan.uniform(-np.pi / 2, np.pi / 180, np.r_[np.full(90, 5.0), np.full(91, 1.0)])
    >>> line_of_sight(scan, [[0.0, -3.0], [0.0, 3.0], [0.0, -5.0], [-1.0, 0.0]]).tolist()
    [1, 2, 0, 0]
    """
    check_scan(scan)
    pose = check_pose(pose)
    pts = check_points(points, "points")
    half_width = check_positive(half_width, "half_width")
    margin = check_positive(margin, "margin")
    out = np.zeros(pts.shape[0], dtype=np.int8)
    if pts.shape[0] == 0 or len(scan) == 0:
        return out
    rel = pose.inverse().transform(pts)
    r = np.hypot(rel[:, 0], rel[:, 1])
    b = np.arctan2(rel[:, 1], rel[:, 0])
    w = np.arctan2(half_width, np.maximum(r, 1e-9))
    angles = scan.angles
    lo = np.searchsorted(angles, b - w, side="left")
    hi = np.searchsorted(angles, b + w, side="right")
    ok = (hi > lo) & (r <= scan.range_max) & (b >= angles[0]) & (b <= angles[-1])
    _sight_kernel(np.asarray(scan.ranges), r, lo, hi, ok, margin, out)
    return out


@njit(cache=True)
def _sight_kernel(ranges, r, lo, hi, ok, margin, out):  # pragma: no cover - numba
    for i in range(r.size):
        if not ok[i]:
            continue
        beyond = True
        front = False
        around = False
        for j in range(lo[i], hi[i]):
            z = ranges[j]
            if np.isnan(z):
                beyond = False
            elif z < r[i] - margin:  # -inf too
                front = True
                beyond = False
            elif z <= r[i] + margin:
                around = True
                beyond = False
        if beyond:
            out[i] = SEEN_THROUGH
        elif front and not around:
            out[i] = OCCLUDED
