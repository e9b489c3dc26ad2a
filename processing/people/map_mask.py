"""Foreground from a map for a moving sensor: readings explained by the map are static.

For a moving laser the per-beam background model does not apply; instead each reading is
compared with the range the map predicts for its beam from the sensor pose (ray casting
against the map's segments with `processing.geometry.cast_scan`). A reading is *static* when
it is within ``k * sigma`` of the expected range, or farther (a reading beyond the map means
the map is wrong there, e.g. an open door, not that a person stands there: people only
shorten readings); it is foreground when it is valid and shorter than
``expected - k * sigma``. A beam with no map surface within ``range_max`` expects ``+inf``,
so any valid reading on it is foreground.

`MapStaticMask` is the callable ``static_mask(scan, pose) -> bool mask`` that
`processing.people.pipeline.StationaryPipeline` takes in place of its background model.
``pose`` is the sensor pose of the whole scan, or the pose of each beam (``(N, 3)``, e.g.
`processing.types.sweep_poses`): the sensor of a scan taken while turning points elsewhere
at each beam (at 0.5 rad/s over a 50 ms sweep the first and the last beam are 1.4 degrees
apart, 2.5 cm per metre of range), and a wall cast from a single pose is off by that much,
its readings foreground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from processing.geometry import SegmentIndex, build_segment_index, cast_rays, cast_scan
from processing.people._checks import check_positive, check_scan, check_sweep_pose
from processing.types import Pose2D, Scan

__all__ = ["MapStaticMask"]


@dataclass(frozen=True, slots=True, eq=False)
class MapStaticMask:
    """Static-reading mask of a scan against a map of segments.

    Parameters
    ----------
    segments : array_like, shape (M, 4)
        Map segments ``[x1, y1, x2, y2]``, metres, in the frame of the poses.
    sigma : float
        Range standard deviation, metres, > 0.
    k : float
        Width of the static band in standard deviations, > 0.
    range_max : float
        Length of the cast rays, metres, used when the scan's ``range_max`` is not finite.

    Examples
    --------
    >>> import numpy as np
    >>> from processing.types import Pose2D, Scan
    >>> mask = MapStaticMask([[3.0, -5.0, 3.0, 5.0]], sigma=0.02)
    >>> scan = Scan.uniform(-0.1, 0.1, [3.0, 2.0, 3.01], range_max=10.0)
    >>> mask(scan, Pose2D()).tolist()
    [True, False, True]
    """

    segments: np.ndarray
    sigma: float = 0.03
    k: float = 3.0
    range_max: float = 30.0
    index: SegmentIndex = field(init=False, repr=False)

    def __post_init__(self) -> None:
        index = build_segment_index(self.segments)
        object.__setattr__(self, "index", index)
        object.__setattr__(self, "segments", index.segments)
        for name in ("sigma", "k", "range_max"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))

    def expected(self, scan: Scan, pose=None) -> np.ndarray:
        """Ranges the map predicts for the scan's beams from ``pose``, metres, shape (N,).

        ``pose``: a `Pose2D` for the whole scan, or the ``(N, 3)`` poses of its beams.
        """
        check_scan(scan)
        pose = check_sweep_pose(pose, len(scan))
        if len(scan) == 0:
            return np.empty(0)
        rmax = scan.range_max if math.isfinite(scan.range_max) else self.range_max
        if isinstance(pose, Pose2D):
            return cast_scan(pose, scan.angles, rmax, index=self.index).ranges
        return cast_rays(pose[:, :2], pose[:, 2] + scan.angles, rmax, index=self.index).ranges

    def __call__(self, scan: Scan, pose: Pose2D | None = None) -> np.ndarray:
        """Static mask, shape (N,) bool: True unless the reading is valid and in front of the map.

        Parameters
        ----------
        scan : Scan
            The scan.
        pose : Pose2D or array_like of shape (N, 3), optional
            Sensor pose in the map frame (identity when omitted), or the pose ``[x, y,
            theta]`` of each beam.
        """
        e = self.expected(scan, pose)
        with np.errstate(invalid="ignore"):
            front = scan.valid & (scan.ranges < e - self.k * self.sigma)
        return ~front
