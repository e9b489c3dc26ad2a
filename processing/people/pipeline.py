"""The people-tracking pipeline in one call: foreground, clusters, legs, people, tracks.

`StationaryPipeline.update` takes one scan and runs, in order:

1. **foreground**: the per-beam `BackgroundModel` (the first ``background.train_scans``
   scans train it and give no detections; later scans go through its gliding `update`), or,
   for a moving sensor, a ``static_mask(scan, pose) -> bool mask`` callable such as
   `processing.people.map_mask.MapStaticMask` (foreground = valid and not static);
2. **clusters** of the foreground readings (`cluster_scan`, the ``maxdist`` rule);
3. **legs** among the clusters (`detect_legs`, or a ``leg_detector`` of your own);
4. **people**: legs paired into person detections (`pair_legs`);
5. **tracks**: one `PeopleTracker` step at the scan's stamp: on the person detections
   (`PeopleTracker.update`), or with ``leg_association`` on the legs, each assigned to a
   track jointly before the leftovers are paired (`PeopleTracker.update_legs`).

Every stage takes the optional sensor pose, so clusters, legs, people and tracks are in the
pose's parent frame (odometry frame) when one is given, in the sensor frame otherwise. A scan
taken while moving is deskewed when the pose of its last beam is given too (``end_pose``):
each beam then gets its own pose (`processing.types.sweep_poses`), for the static mask and
for the points of the clusters.

Bad input: an empty scan, a scan whose beam count changes after training, or a stamp that
goes back raise `ValueError` with a message saying which; an all-``inf`` or all-``nan``
scan gives an empty foreground.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from processing.people._checks import (
    check_bool,
    check_pose,
    check_positive,
    check_scan,
    readonly,
)
from processing.people.background import BackgroundModel, BackgroundParams
from processing.people.legs import LegDetections, LegParams, detect_legs
from processing.people.pairing import PairingParams, PersonDetections, pair_legs
from processing.people.segmentation import Clusters, cluster_scan
from processing.people.sight import line_of_sight
from processing.people.tracker import PeopleTracker, Track, TrackerParams
from processing.types import Pose2D, Scan, sweep_poses

__all__ = ["PipelineOutput", "PipelineParams", "StationaryPipeline"]


@dataclass(frozen=True, slots=True)
class PipelineParams:
    """Parameters of every stage of the people pipeline.

    Parameters
    ----------
    background : BackgroundParams
        Background model (unused with a ``static_mask``).
    cluster_max_dist : float
        Largest distance between consecutive points of one cluster, metres, > 0.
    legs : LegParams
        Leg detection.
    pairing : PairingParams
        Leg pairing.
    tracker : TrackerParams
        Tracking.
    leg_association : bool
        Associate the legs to the tracks leg by leg (`PeopleTracker.update_legs`; the legs
        left over are paired into new tracks) instead of tracking the paired person
        detections (`PeopleTracker.update`). The person detections of the output are the
        pairing of all legs either way.
    drop_shadows : bool
        Drop *shadow points* from the foreground: a reading farther than
        ``cluster_max_dist`` from both neighbouring readings and behind at least one of
        them (a neighbour nearer by more than ``cluster_max_dist``). It is the mixed pixel
        at the edge of something in front, a lone point somewhere between that and what is
        behind it, which would make a one-point "leg" trailing a person (the veiling effect;
        cf. the shadow filter of ROS ``laser_filters``).
    sight_half_width, sight_margin : float
        ``half_width`` and ``margin`` of the line of sight to the tracks
        (`processing.people.sight.line_of_sight`), given to the tracker when its
        ``max_seen_through`` is set, metres, > 0.

    Examples
    --------
    >>> PipelineParams().cluster_max_dist
    0.13
    """

    background: BackgroundParams = field(default_factory=BackgroundParams)
    cluster_max_dist: float = 0.13
    legs: LegParams = field(default_factory=LegParams)
    pairing: PairingParams = field(default_factory=PairingParams)
    tracker: TrackerParams = field(default_factory=TrackerParams)
    leg_association: bool = False
    drop_shadows: bool = False
    sight_half_width: float = 0.3
    sight_margin: float = 0.5

    def __post_init__(self) -> None:
        for name, cls in (("background", BackgroundParams), ("legs", LegParams),
                          ("pairing", PairingParams), ("tracker", TrackerParams)):  # fmt: skip
            v = getattr(self, name)
            if not isinstance(v, cls):
                raise TypeError(f"{name} must be a {cls.__name__}, got {type(v).__name__}")
        for name in ("cluster_max_dist", "sight_half_width", "sight_margin"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
        object.__setattr__(self, "leg_association",
                           check_bool(self.leg_association, "leg_association"))  # fmt: skip
        object.__setattr__(self, "drop_shadows",
                           check_bool(self.drop_shadows, "drop_shadows"))  # fmt: skip


@dataclass(frozen=True, slots=True, eq=False)
class PipelineOutput:
    """What one scan gave.

    Parameters
    ----------
    stamp : float
        The scan's stamp, seconds.
    trained : bool
        False while the background model is still training (then everything is empty).
    foreground : numpy.ndarray, shape (N,) bool
        Foreground beams.
    clusters : Clusters
        Clusters of the foreground readings.
    legs : LegDetections
        Legs among the clusters.
    people : PersonDetections
        Person detections.
    tracks : tuple of Track
        All live tracks after this scan (filter on ``Track.confirmed``).
    """

    stamp: float
    trained: bool
    foreground: np.ndarray
    clusters: Clusters
    legs: LegDetections
    people: PersonDetections
    tracks: tuple[Track, ...]

    @property
    def confirmed(self) -> tuple[Track, ...]:
        """The confirmed tracks."""
        return tuple(t for t in self.tracks if t.confirmed)


class StationaryPipeline:
    """Background subtraction, clustering, legs, pairing and tracking, scan by scan.

    Parameters
    ----------
    params : PipelineParams, optional
        Parameters of all stages (defaults: ``PipelineParams()``).
    static_mask : callable, optional
        ``static_mask(scan, pose) -> bool array of shape (N,)``, True for readings explained
        by the static scene; replaces the background model (for a moving sensor). ``pose``
        is the `Pose2D` given to `update`, or with its ``end_pose`` the ``(N, 3)`` poses of
        the beams (as `processing.people.MapStaticMask` takes them).
    leg_detector : callable, optional
        ``leg_detector(clusters, scan, pose) -> LegDetections``: replaces `detect_legs`
        (e.g. a learned classifier of the clusters; `sim.score_tracking` plugs in the
        simulator's true legs to score the tracker alone). Positions in the clusters' frame.
    tracker : PeopleTracker, optional
        The tracker (default: ``PeopleTracker(params.tracker)``), e.g. a
        `processing.people.particle.ParticleTracker`; it is reset with the pipeline.

    Examples
    --------
    >>> import numpy as np
    >>> from processing.types import Scan
    >>> pipe = StationaryPipeline(PipelineParams(background=BackgroundParams(train_scans=2)))
    >>> wall = np.full(90, 5.0)
    >>> for k in range(2):
    ...     out = pipe.update(Scan.uniform(-0.8, 0.02, wall, stamp=0.1 * k))
    >>> out.trained
    False
    >>> r = wall.copy()
    >>> r[40:43] = 2.0
    >>> out = pipe.update(Scan.uniform(-0.8, 0.02, r, stamp=0.2))
    >>> out.trained, np.flatnonzero(out.foreground).tolist(), len(out.legs), len(out.tracks)
    (True, [40, 41, 42], 1, 1)
    """

    def __init__(
        self,
        params: PipelineParams | None = None,
        *,
        static_mask: Callable[[Scan, Pose2D], np.ndarray] | None = None,
        leg_detector: Callable[[Clusters, Scan, Pose2D], LegDetections] | None = None,
        tracker: PeopleTracker | None = None,
    ) -> None:
        params = PipelineParams() if params is None else params
        if not isinstance(params, PipelineParams):
            raise TypeError(f"params must be a PipelineParams, got {type(params).__name__}")
        if static_mask is not None and not callable(static_mask):
            raise TypeError(f"static_mask must be callable, got {type(static_mask).__name__}")
        if leg_detector is not None and not callable(leg_detector):
            raise TypeError(f"leg_detector must be callable, got {type(leg_detector).__name__}")
        self._params = params
        self._static_mask = static_mask
        self._leg_detector = leg_detector
        if tracker is not None and not isinstance(tracker, PeopleTracker):
            raise TypeError(f"tracker must be a PeopleTracker, got {type(tracker).__name__}")
        self._background = BackgroundModel(params.background)
        self._tracker = PeopleTracker(params.tracker) if tracker is None else tracker

    @property
    def params(self) -> PipelineParams:
        """The parameters."""
        return self._params

    @property
    def background(self) -> BackgroundModel:
        """The background model (untouched when a ``static_mask`` is used)."""
        return self._background

    @property
    def tracker(self) -> PeopleTracker:
        """The tracker."""
        return self._tracker

    def reset(self) -> None:
        """Forget the background and all tracks."""
        self._background.reset()
        self._tracker.reset()

    def update(self, scan: Scan, pose: Pose2D | None = None, *,
               end_pose: Pose2D | None = None) -> PipelineOutput:
        """Process one scan.

        Parameters
        ----------
        scan : Scan
            The next scan (stamps must not go back).
        pose : Pose2D, optional
            Sensor pose in the tracking frame (identity when omitted); with ``end_pose``, the
            pose at the scan's first beam.
        end_pose : Pose2D, optional
            Sensor pose at the scan's last beam, in the tracking frame: the sweep is deskewed
            (each beam gets its pose from `processing.types.sweep_poses`; the static mask
            gets those ``(N, 3)`` poses, the leg detector and the line of sight the middle
            beam's).

        Returns
        -------
        PipelineOutput
            Foreground, clusters, legs, people and tracks of this scan.

        Raises
        ------
        ValueError
            For an empty scan, a change of the beam layout after training, a stamp going
            back, or a ``static_mask`` result of the wrong shape.
        TypeError
            When the ``leg_detector`` returns anything but `LegDetections`.
        """
        check_scan(scan)
        if end_pose is not None and pose is None:
            raise ValueError("end_pose needs pose, the sensor pose at the scan's first beam")
        pose = check_pose(pose)
        if len(scan) == 0:
            raise ValueError("scan has no beams; the people pipeline needs at least one beam")
        sweep = pose
        if end_pose is not None:
            sweep = sweep_poses(pose, check_pose(end_pose, "end_pose"), len(scan))
            pose = Pose2D.from_array(sweep[(len(scan) - 1) // 2])
        p = self._params
        if self._static_mask is None:
            if not self._background.is_trained:
                self._background.train(scan)
                return self._empty(scan, pose)
            fg = self._background.update(scan)
        else:
            static = np.asarray(self._static_mask(scan, sweep))
            if static.shape != (len(scan),) or static.dtype != np.bool_:
                raise ValueError(
                    f"static_mask must return a bool array of shape ({len(scan)},), got "
                    f"{static.dtype} {static.shape}"
                )
            fg = scan.valid & ~static
        fg = np.asarray(fg, dtype=bool)
        if p.drop_shadows:
            fg = fg & ~_shadow_points(scan, p.cluster_max_dist)
        fg = readonly(fg)
        clusters = cluster_scan(scan, fg, p.cluster_max_dist, pose=sweep)
        if self._leg_detector is None:
            legs = detect_legs(clusters, p.legs)
        else:
            legs = self._leg_detector(clusters, scan, pose)
            if not isinstance(legs, LegDetections):
                raise TypeError(f"leg_detector must return LegDetections, got "
                                f"{type(legs).__name__}")  # fmt: skip
        people = pair_legs(legs, p.pairing)
        sight = None
        if p.tracker.max_seen_through is not None:
            sight = partial(line_of_sight, scan, pose=pose, half_width=p.sight_half_width,
                            margin=p.sight_margin)  # fmt: skip
        if p.leg_association:
            tracks = tuple(self._tracker.update_legs(legs, scan.stamp, p.pairing, sight=sight))
        else:
            tracks = tuple(self._tracker.update(people, scan.stamp, sight=sight))
        return PipelineOutput(scan.stamp, True, fg, clusters, legs, people, tracks)

    def _empty(self, scan: Scan, pose: Pose2D) -> PipelineOutput:
        fg = readonly(np.zeros(len(scan), dtype=bool))
        clusters = cluster_scan(scan, fg, self._params.cluster_max_dist, pose=pose)
        return PipelineOutput(
            scan.stamp, False, fg, clusters, LegDetections.empty(),
            PersonDetections.from_positions(np.empty((0, 2))), (),
        )  # fmt: skip


def _shadow_points(scan: Scan, gap: float) -> np.ndarray:
    """Lone readings behind a neighbouring reading (see ``PipelineParams.drop_shadows``)."""
    r = np.where(scan.valid, scan.ranges, np.inf)
    n = r.size
    out = np.zeros(n, dtype=bool)
    if n < 2:
        return out
    left = np.concatenate(([np.inf], r[:-1]))
    right = np.concatenate((r[1:], [np.inf]))
    with np.errstate(invalid="ignore"):
        lone = (np.abs(left - r) > gap) & (np.abs(right - r) > gap)
        behind = (left < r - gap) | (right < r - gap)
    return lone & behind & np.isfinite(r)
