"""Rerun recordings (``.rrd``) of scanbench episodes, and the viewer that opens them.

`write_rrd` turns a `sim.recording.Recording` and its `worlds.WorldSpec` into one ``.rrd``
file with a default layout (`blueprint`): the map with the robot, its odometry and every scan
in the world frame, and time series of what happened. It is built from small functions that
take an open `rerun.RecordingStream`, so other parts of scanbench (people, tracks, lines,
particles, metrics) add their entities to the same file::

    with rrd_stream(path, blueprint=blueprint(spec)) as stream:
        log_world(stream, spec)
        log_episode(stream, recording, robot_radius=spec.robot.footprint_radius)
        ...  # stream.log(...) / stream.send_columns(...) of your own

`open_viewer` starts the Rerun viewer on a file (``scanbench view FILE.rrd``). Nothing here
runs a viewer unless asked: writing is headless.

Conventions for everything logged
---------------------------------
- One timeline, `TIMELINE` (``"sim_time"``): simulated time as a *duration* in seconds, sent
  with ``rr.TimeColumn(TIMELINE, duration=seconds)`` (columnar) or
  ``stream.set_time(TIMELINE, duration=seconds)``.
- Everything drawn on the map goes under ``map/``, in world coordinates (metres, x right,
  y up, as in the world file). Rerun 0.41's 2D view draws +y downwards and ignores
  ``ViewCoordinates``, so the ``map`` entity carries a static mirror transform
  (`MAP_FLIP`, y -> -y); do not log another transform at ``map``. The data keep their
  true coordinates and appear upright in the map view. `rrd_stream` logs the flip (and the
  class tables) when it opens a file; on a stream of your own call `log_context` first.
- Time series go under ``metrics/``; the default layout shows ``metrics/**``.

Entity paths
------------
Written by this module (``static``: once; ``record``: one row per physics record of the
recording, at ``times``; ``scan``: one row per scan, at ``scan_stamps``):

================================  ==================  ======  ======================================
path                              archetype           rows    content
================================  ==================  ======  ======================================
``map``                           Transform3D         static  `MAP_FLIP`: shows the map y up
``map/world/walls``               LineStrips2D        static  wall segments (``segment_kind`` 0)
``map/world/obstacles``           LineStrips2D        static  edges of box and polygon obstacles
``map/world/circles``             Ellipses2D          static  circular obstacles
``map/world/regions``             LineStrips2D        static  region outlines, labelled name (kind)
``map/world/route``               LineStrips2D        static  robot route: start, waypoints (loop)
``map/world/route_graph``         LineStrips2D        static  people route graph edges
``map/world/route_graph/nodes``   Points2D            static  its nodes, labelled name (kind)
``map/robot``                     Transform3D         record  true base pose
``map/robot/footprint``           Ellipses2D          static  footprint circle, robot frame
``map/robot/heading``             LineStrips2D        static  heading line, robot frame
``map/robot/sensor``              Transform3D,        static  sensor mount and a marker
                                  Points2D
``map/truth/trail``               Points2D            record  true positions, shown up to the cursor
``map/odometry/pose``             Arrows2D            record  odometry pose (`odometry_in_world`)
``map/odometry/trail``            Points2D            record  its positions, shown up to the cursor
``map/scan``                      AnnotationContext   static  `CORRUPTION_CLASSES`
``map/scan/points``               Points2D            scan    readings in the world frame, each beam
                                                              from its own sensor pose (sweep
                                                              distortion shows); class = corruption
``map/scan/truth_hits``           Points2D,           scan    true hit points; class = hit kind
                                  AnnotationContext           (`HIT_KIND_CLASSES`, static)
``map/scan/legend``               Points2D            static  a labelled point per corruption class
``metrics/collisions``            Scalars             record  cumulative wall contacts
``metrics/valid_beam_fraction``   Scalars             scan    finite readings in [range_min,
                                                              range_max), fraction of beams
``metrics/beam_kinds``            Scalars (8)         scan    fraction of beams per corruption code
``metrics/odometry_error``        Scalars             record  odometry position error, m
``metrics/command/linear``        Scalars             record  commanded v, m/s
``metrics/command/angular``       Scalars             record  commanded w, rad/s
``episode``                       TextDocument        static  markdown summary of the episode
================================  ==================  ======  ======================================

Written by `log_localization` from a `sim.score_localization.LocalizationReport` (``update``:
one row per localiser update, at the time of its scan; ``<name>`` is the localiser's name as
`localization_entity` makes it a path):

==============================================  ============  ======  ========================
path                                            archetype     rows    content
==============================================  ============  ======  ========================
``map/localization/truth/pose``                 Arrows2D      update  true base pose
``map/localization/<name>/pose``                Arrows2D      update  estimated base pose
``map/localization/<name>/covariance``          LineStrips2D  update  95 % position ellipse
                                                                      and heading wedge
                                                                      (`covariance_outline`)
``map/localization/<name>/particles``           Points2D      update  a subsample of the
                                                                      particles (when the
                                                                      localiser has them)
``metrics/localization/<name>/position_error``  Scalars       update  position error, m
``metrics/localization/<name>/heading_error``   Scalars       update  heading error, rad
==============================================  ============  ======  ========================

Written by `log_features` from a `sim.score_features.FeatureReport` (``scan``: one row per
scored scan, at its time; ``<name>`` is the line extractor, e.g. ``split_and_merge``; the
truth and the scores only when the report has them, the points only for real logs):

========================================  ============  ======  ==============================
path                                      archetype     rows    content
========================================  ============  ======  ==============================
``map/features/truth/walls``              LineStrips2D  scan    visible walls; bright: counted
                                                                (enough beams), dim: ignored
``map/features/truth/corners``            Points2D      scan    visible corners
``map/features/lines/<name>``             LineStrips2D  scan    extracted lines; green: true
                                                                positive, red: false positive,
                                                                grey: on an ignored wall
                                                                (one colour without truth)
``map/features/corners``                  Points2D      scan    extracted corners, same colours
``map/features/pose``                     Arrows2D      scan    sensor pose the scan is placed at
``map/features/points``                   Points2D      scan    the scan's points (real logs)
``metrics/features/<name>/tp_rate``       Scalars       scan    true positive rate of the scan
``metrics/features/<name>/fp_rate``       Scalars       scan    false positive rate of the scan
``metrics/features/corners/recall``       Scalars       scan    corner recall of the scan
========================================  ============  ======  ==============================
Written by `log_people` from a `sim.recording.Recording` with people (``record``: one row per
physics record) and by `log_tracking` from a `sim.score_tracking.TrackingReport` (``frame``:
one row per scored scan, at its stamp); colours are stable per person id and per track id
(`id_colors`):

================================  ============  ======  ==========================================
path                              archetype     rows    content
================================  ============  ======  ==========================================
``map/people/centres``            Points2D      record  true body centres, labelled with the id
                                                        (labels hidden by default)
``map/people/legs``               Points2D      record  true legs as circles of their radius
``map/tracking/truth``            Points2D      frame   ground truth of the scan; class = status
                                                        (`TRACKING_STATUS_CLASSES`)
``map/tracking/legs``             Points2D      frame   leg detections (world frame)
``map/tracking/people``           Points2D      frame   person detections; class = legs seen
                                                        (`DETECTION_CLASSES`)
``map/tracking/tracks``           Points2D      frame   confirmed tracks, labelled with the id
``map/tracking/tracks/velocity``  Arrows2D      frame   their velocity over one second
================================  ============  ======  ==========================================

`log_tracking_metrics` adds the time series ``metrics/tracking/tracks`` (confirmed tracks),
``metrics/tracking/visible_people`` and ``metrics/tracking/people_in_view`` (Scalars, one row
per frame).

`write_run_rrd` writes a whole ``scanbench run`` into one file: the world and the episode as
`write_rrd` does, the people, and the localisation, feature and tracking reports given, plus
the score table as a text document at ``scores``; its layout (`run_blueprint`) adds a
time-series view per report present.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import re
import shutil
import subprocess
import sys
import uuid
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun.error_utils import catch_and_log_exceptions

from sim.errors import RecordingError
from sim.lidar import Corruption, HitKind
from sim.recording import Recording

__all__ = [
    "CORRUPTION_CLASSES",
    "ELLIPSE_SCALE_95",
    "HIT_KIND_CLASSES",
    "MAP_FLIP",
    "TIMELINE",
    "blueprint",
    "covariance_outline",
    "create_stream",
    "localization_entity",
    "log_context",
    "log_episode",
    "log_localization",
    "log_metrics",
    "log_odometry",
    "log_robot",
    "log_scans",
    "log_summary",
    "log_world",
    "odometry_in_world",
    "open_viewer",
    "rrd_stream",
    "viewer_command",
    "world_points",
    "write_rrd",
]

logger = logging.getLogger(__name__)

#: The timeline every scanbench entity is logged on: simulated time, a duration in seconds.
TIMELINE = "sim_time"

#: Mirror applied at the ``map`` entity so that rerun's y-down 2D view shows the map y up.
MAP_FLIP = ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0))

_GREY = (128, 128, 128)
_CORRUPTION_STYLE = {
    Corruption.CLEAN: ("clean", (90, 200, 120)),
    Corruption.NOISE: ("noise", (110, 160, 255)),
    Corruption.SHORT: ("short", (255, 140, 0)),
    Corruption.MAX: ("max", (190, 70, 230)),
    Corruption.RANDOM: ("random", (255, 220, 0)),
    Corruption.DROPOUT: ("dropout", (150, 150, 150)),
    Corruption.MIXED: ("mixed pixel", (0, 215, 215)),
    Corruption.BLIND: ("blind zone", (235, 45, 45)),
}
_HIT_KIND_STYLE = {
    HitKind.NOTHING: ("nothing", (90, 90, 90)),
    HitKind.WALL: ("wall", (225, 225, 225)),
    HitKind.OBSTACLE: ("obstacle", (200, 150, 95)),
    HitKind.LEG: ("leg", (255, 90, 170)),
    HitKind.ROBOT: ("robot", (90, 170, 255)),
}

#: ``(code, label, rgb)`` per `sim.lidar.Corruption`: the class ids of ``map/scan/points``.
CORRUPTION_CLASSES: tuple[tuple[int, str, tuple[int, int, int]], ...] = tuple(
    (int(c), *_CORRUPTION_STYLE.get(c, (c.name.lower(), _GREY))) for c in Corruption
)

#: ``(code, label, rgb)`` per `sim.lidar.HitKind`: the class ids of ``map/scan/truth_hits``.
HIT_KIND_CLASSES: tuple[tuple[int, str, tuple[int, int, int]], ...] = tuple(
    (int(k), *_HIT_KIND_STYLE.get(k, (k.name.lower(), _GREY))) for k in HitKind
)

_REGION_COLORS = {
    "spawn": (110, 200, 110, 150),
    "goal": (255, 200, 0, 150),
    "entrance": (110, 150, 255, 150),
    "exit": (255, 110, 110, 150),
}
_WALL_COLOR = (230, 230, 230)
_OBSTACLE_COLOR = (200, 150, 95)
_ROUTE_COLOR = (255, 255, 255, 70)
_GRAPH_COLOR = (255, 120, 200, 60)
_ROBOT_COLOR = (80, 200, 255)
_TRUTH_TRAIL_COLOR = (80, 200, 255, 140)
_ODOM_COLOR = (255, 170, 60)


# -- pure helpers --------------------------------------------------------------------------


def world_points(sensor_pose, angles, ranges) -> np.ndarray:
    """World-frame end points of beams, each cast from its own sensor pose.

    ``x = x_s + r cos(theta_s + alpha)``, ``y = y_s + r sin(theta_s + alpha)``: the lecture's
    ``scan.points(pose)`` formula with the pose of the sensor at the time of each beam, so
    the distortion of a moving sweep is kept.

    Parameters
    ----------
    sensor_pose : array_like, shape (..., N, 3)
        Sensor pose ``(x, y, theta)`` per beam, metres and radians.
    angles : array_like, shape (N,) or (..., N)
        Beam angles in the sensor frame, radians (one set for all scans, or one per scan).
    ranges : array_like, shape (..., N)
        Ranges, metres; non-finite ranges give non-finite points.

    Returns
    -------
    numpy.ndarray, shape (..., N, 2)
        End points, metres.

    Examples
    --------
    >>> world_points([[1.0, 0.0, np.pi / 2]], [0.0], [2.0]).round(12).tolist()
    [[1.0, 2.0]]
    """
    pose = np.asarray(sensor_pose, dtype=np.float64)
    r = np.asarray(ranges, dtype=np.float64)
    alpha = np.asarray(angles, dtype=np.float64)
    if pose.ndim < 2 or pose.shape[-1] != 3:
        raise ValueError(f"sensor_pose must have shape (..., N, 3), got {pose.shape}")
    if r.shape != pose.shape[:-1]:
        raise ValueError(f"ranges must have shape {pose.shape[:-1]}, got {r.shape}")
    if alpha.shape not in ((r.shape[-1],), r.shape):
        raise ValueError(
            f"angles must have shape ({r.shape[-1]},) or {r.shape}, got {alpha.shape}"
        )
    phi = pose[..., 2] + alpha
    with np.errstate(invalid="ignore"):
        return np.stack((pose[..., 0] + r * np.cos(phi), pose[..., 1] + r * np.sin(phi)), -1)


def odometry_in_world(true_poses, odometry) -> np.ndarray:
    """Odometry poses expressed in the world frame, aligned with the truth at the first record.

    The odometry frame is placed so that the first odometry pose coincides with the first
    true pose: ``world_from_odom = true[0] @ odom[0].inverse()``, and each returned pose is
    ``world_from_odom @ odom[t]``. Drift then shows as the gap between the two trails.

    Parameters
    ----------
    true_poses : array_like, shape (T, 3)
        True poses ``(x, y, theta)`` in the world frame.
    odometry : array_like, shape (T, 3)
        Odometry poses in the odometry frame.

    Returns
    -------
    numpy.ndarray, shape (T, 3)
        Odometry poses in the world frame, headings wrapped to (-pi, pi].

    Examples
    --------
    >>> odometry_in_world([[1, 1, np.pi / 2], [1, 2, np.pi / 2]],
    ...                   [[0, 0, 0], [1.0, 0, 0]]).round(12).tolist()
    [[1.0, 1.0, 1.570796326795], [1.0, 2.0, 1.570796326795]]
    """
    truth = np.asarray(true_poses, dtype=np.float64)
    odom = np.asarray(odometry, dtype=np.float64)
    if truth.ndim != 2 or truth.shape[1] != 3:
        raise ValueError(f"true_poses must have shape (T, 3), got {truth.shape}")
    if odom.shape != truth.shape:
        raise ValueError(f"odometry must have shape {truth.shape}, got {odom.shape}")
    if truth.shape[0] == 0:
        return np.zeros((0, 3))
    # world_from_odom = true[0] @ odom[0]^-1, then applied to every odometry pose.
    dtheta = truth[0, 2] - odom[0, 2]
    c, s = math.cos(dtheta), math.sin(dtheta)
    rel = odom[:, :2] - odom[0, :2]
    out = np.empty_like(odom)
    out[:, 0] = truth[0, 0] + c * rel[:, 0] - s * rel[:, 1]
    out[:, 1] = truth[0, 1] + s * rel[:, 0] + c * rel[:, 1]
    out[:, 2] = np.mod(odom[:, 2] + dtheta + np.pi, 2 * np.pi) - np.pi
    out[:, 2] = np.where(out[:, 2] <= -np.pi, out[:, 2] + 2 * np.pi, out[:, 2])
    return out


def _annotation_context(classes) -> rr.AnnotationContext:
    return rr.AnnotationContext(
        [rr.AnnotationInfo(id=code, label=label, color=rgb) for code, label, rgb in classes]
    )


def _times(seconds) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(TIMELINE, duration=np.asarray(seconds, dtype=np.float64))]


def _send(stream, path: str, archetype, seconds, style: dict, counts=None, **columns) -> None:
    """Log ``archetype``'s ``style`` once (static) at ``path``, then ``columns`` over time.

    ``columns`` are the archetype's per-row fields, one row per time in ``seconds`` or,
    with ``counts``, ``counts[k]`` rows at time ``k``.
    """
    stream.log(path, archetype.from_fields(**style), static=True)
    cols = archetype.columns(**columns)
    stream.send_columns(path, indexes=_times(seconds),
                        columns=cols if counts is None else cols.partition(counts))  # fmt: skip


def _headings(poses: np.ndarray, length: float) -> np.ndarray:
    """Arrows of ``length`` metres along the headings of ``(T, 3)`` poses, shape (T, 2)."""
    return length * np.column_stack((np.cos(poses[:, 2]), np.sin(poses[:, 2])))


def _z_quaternions(theta: np.ndarray) -> np.ndarray:
    """``(x, y, z, w)`` quaternions of rotations by ``theta`` about +z, shape (T, 4)."""
    half = 0.5 * np.asarray(theta, dtype=np.float64)
    zeros = np.zeros_like(half)
    return np.column_stack((zeros, zeros, np.sin(half), np.cos(half)))


def _check_stream(stream) -> None:
    if not isinstance(stream, rr.RecordingStream):
        raise TypeError(f"stream must be a rerun.RecordingStream, got {type(stream).__name__}")


def _check_recording(recording) -> None:
    if not isinstance(recording, Recording):
        raise TypeError(
            f"recording must be a sim.recording.Recording, got {type(recording).__name__}"
        )


def _check_spec(spec) -> None:
    missing = [a for a in ("geometry", "regions", "robot", "route_graph") if not hasattr(spec, a)]
    if missing:
        raise TypeError(
            f"spec must be a worlds.WorldSpec, got {type(spec).__name__} "
            f"(lacks {', '.join(missing)})"
        )


def _positive(value, name: str) -> float:
    if isinstance(value, bool):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a finite number > 0 metres, got {v}")
    return v


def _map_bounds(spec) -> tuple[float, float, float, float]:
    """``spec.bounds`` (everything in the world), else the bounds of its geometry."""
    bounds = getattr(spec, "bounds", None)
    if bounds is None:
        bounds = spec.geometry().bounds
    xmin, ymin, xmax, ymax = (float(v) for v in bounds)
    return xmin, ymin, xmax, ymax


def _legend_layout(bounds) -> tuple[np.ndarray, float]:
    """Positions of the legend points (one per corruption class) right of the map."""
    xmin, ymin, xmax, ymax = bounds
    extent = max(xmax - xmin, ymax - ymin, 1.0)
    step = extent / 20.0
    n = len(CORRUPTION_CLASSES)
    x = np.full(n, xmax + 0.06 * extent)
    y = ymax - step * np.arange(n)
    return np.column_stack((x, y)), extent


# -- streams and layout --------------------------------------------------------------------


def create_stream(
    application_id: str = "scanbench", *, recording_id: str | None = None
) -> rr.RecordingStream:
    """A new rerun recording stream, not the global one and with no sink yet.

    Parameters
    ----------
    application_id : str
        Rerun application id; the viewer groups recordings and remembers layouts by it.
    recording_id : str or None
        Recording id; a fresh random one when None.

    Returns
    -------
    rerun.RecordingStream
        Attach a sink (``stream.save(path)``) before logging, or use `rrd_stream`.
    """
    if not isinstance(application_id, str) or not application_id:
        raise ValueError(f"application_id must be a non-empty string, got {application_id!r}")
    rid = uuid.uuid4().hex if recording_id is None else str(recording_id)
    return rr.RecordingStream(application_id, recording_id=rid)


@contextlib.contextmanager
def rrd_stream(
    path: str | Path,
    *,
    blueprint: rrb.Blueprint | None = None,
    application_id: str = "scanbench",
    recording_id: str | None = None,
) -> Iterator[rr.RecordingStream]:
    """Open a stream that writes to one ``.rrd`` file; the file is complete on exit.

    The stream starts with `log_context` (the map flip and the class tables).

    Data go to ``path`` plus ``.part`` while the block runs; on a normal exit the stream is
    flushed, closed and renamed to ``path``, so a crash never leaves a half-written file
    under ``path``. Rerun usage errors inside the block raise instead of only warning.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.rrd`` file to write; its directory must exist.
    blueprint : rerun.blueprint.Blueprint or None
        Default layout stored in the file (see `blueprint`).
    application_id, recording_id : str
        See `create_stream`.

    Yields
    ------
    rerun.RecordingStream
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise ValueError(f"path {path}: directory {path.parent} does not exist")
    stream = create_stream(application_id, recording_id=recording_id)
    tmp = path.with_name(path.name + ".part")
    stream.save(tmp, default_blueprint=blueprint)
    try:
        with catch_and_log_exceptions(context="sim.viz", strict=True):
            log_context(stream)
            yield stream
        stream.flush()
    except BaseException:
        stream.disconnect()
        tmp.unlink(missing_ok=True)
        raise
    stream.disconnect()
    tmp.replace(path)
    logger.info("wrote %s", path)


def blueprint(spec=None) -> rrb.Blueprint:
    """The default layout: the map beside the time series and the episode summary.

    Parameters
    ----------
    spec : worlds.WorldSpec or None
        When given, the map view opens framed on the world (and its legend).

    Returns
    -------
    rerun.blueprint.Blueprint
        The map view shows ``map/**`` (upright through `MAP_FLIP`), with the ``trail``
        entities accumulated from the start up to the time cursor; time series views show
        ``metrics/**``; the time panel shows `TIMELINE`.
    """
    trail = rrb.VisibleTimeRanges(
        timeline=TIMELINE,
        start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    bounds = None
    if spec is not None:
        _check_spec(spec)
        xmin, ymin, xmax, ymax = _map_bounds(spec)
        legend, extent = _legend_layout((xmin, ymin, xmax, ymax))
        margin = 0.05 * extent
        # View coordinates are the flipped ones: y_view = -y_world.
        bounds = rrb.VisualBounds2D(
            x_range=[xmin - margin, float(legend[0, 0]) + 0.25 * extent],
            y_range=[-ymax - margin, -ymin + margin],
        )
    map_view = rrb.Spatial2DView(
        origin="/",
        contents="/map/**",
        name="map (y up)",
        visual_bounds=bounds,
        overrides={"/map/truth/trail": trail, "/map/odometry/trail": trail},
    )
    beams = rrb.TimeSeriesView(
        origin="/metrics",
        contents=["/metrics/beam_kinds", "/metrics/valid_beam_fraction"],
        name="beams",
    )
    motion = rrb.TimeSeriesView(
        origin="/metrics",
        contents=["/metrics/**", "- /metrics/beam_kinds", "- /metrics/valid_beam_fraction"],
        name="metrics",
    )
    summary = rrb.TextDocumentView(origin="/episode", name="episode")
    return rrb.Blueprint(
        rrb.Horizontal(
            map_view,
            rrb.Vertical(beams, motion, summary, row_shares=[2, 2, 1]),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE),
        collapse_panels=False,
    )


# -- the world ---------------------------------------------------------------------------------


def log_context(stream: rr.RecordingStream) -> None:
    """Log what every scanbench file shares: `MAP_FLIP` at ``map`` and the class tables.

    `rrd_stream` does this when it opens a file; call it yourself on a stream of your own.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    """
    _check_stream(stream)
    stream.log("map", rr.Transform3D(mat3x3=np.array(MAP_FLIP)), static=True)
    stream.log("map/scan", _annotation_context(CORRUPTION_CLASSES), static=True)
    stream.log("map/scan/truth_hits", _annotation_context(HIT_KIND_CLASSES), static=True)


def log_world(stream: rr.RecordingStream, spec) -> None:
    """Log a world's static content: walls, obstacles, regions, routes and the scan legend.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    spec : worlds.WorldSpec
        The world (``geometry()``, ``regions``, ``robot.route``, ``route_graph``).
    """
    _check_stream(stream)
    _check_spec(spec)
    g = spec.geometry()
    segments = np.asarray(g.segments, dtype=np.float64).reshape(-1, 2, 2)
    kind = np.asarray(g.segment_kind)
    walls, edges = segments[kind == 0], segments[kind != 0]
    stream.log(
        "map/world/walls",
        rr.LineStrips2D(walls, colors=_WALL_COLOR, radii=rr.Radius.ui_points(1.5), draw_order=10),
        static=True,
    )
    stream.log(
        "map/world/obstacles",
        rr.LineStrips2D(edges, colors=_OBSTACLE_COLOR, radii=rr.Radius.ui_points(1.5),
                        draw_order=11),
        static=True,
    )
    circles = np.asarray(g.circles, dtype=np.float64).reshape(-1, 3)
    stream.log(
        "map/world/circles",
        rr.Ellipses2D(centers=circles[:, :2], half_sizes=np.repeat(circles[:, 2:], 2, axis=1),
                      colors=_OBSTACLE_COLOR, line_radii=rr.Radius.ui_points(1.5),
                      draw_order=11),
        static=True,
    )
    names = list(spec.regions)
    outlines = []
    for name in names:
        pts = np.asarray(spec.regions[name].points, dtype=np.float64).reshape(-1, 2)
        outlines.append(np.vstack((pts, pts[:1])) if len(pts) else pts)
    stream.log(
        "map/world/regions",
        rr.LineStrips2D(
            outlines,
            colors=[_REGION_COLORS.get(spec.regions[n].kind, (200, 200, 200, 150))
                    for n in names],
            labels=[f"{n} ({spec.regions[n].kind})" for n in names],
            radii=rr.Radius.ui_points(1.0),
            draw_order=1,
        ),
        static=True,
    )
    robot = spec.robot
    route = [(robot.start.x, robot.start.y), *robot.route]
    if robot.loop and len(robot.route) > 0:
        route.append(tuple(robot.route[0]))
    stream.log(
        "map/world/route",
        rr.LineStrips2D([np.asarray(route, dtype=np.float64)], colors=_ROUTE_COLOR,
                        radii=rr.Radius.ui_points(1.0), draw_order=2),
        static=True,
    )
    graph = spec.route_graph
    nodes = {n: np.asarray(node.position, dtype=np.float64) for n, node in graph.nodes.items()}
    graph_edges = [np.stack((nodes[a], nodes[b])) for a, b in graph.edges
                   if a in nodes and b in nodes]
    stream.log(
        "map/world/route_graph",
        rr.LineStrips2D(graph_edges, colors=_GRAPH_COLOR, radii=rr.Radius.ui_points(1.0),
                        draw_order=2),
        static=True,
    )
    stream.log(
        "map/world/route_graph/nodes",
        rr.Points2D(
            np.array(list(nodes.values()), dtype=np.float64).reshape(-1, 2),
            labels=[f"{n} ({graph.nodes[n].kind})" for n in nodes],
            show_labels=False,
            colors=_GRAPH_COLOR,
            radii=rr.Radius.ui_points(3.0),
            draw_order=3,
        ),
        static=True,
    )
    legend, _ = _legend_layout(_map_bounds(spec))
    _log_legend(stream, legend)


def _log_legend(stream: rr.RecordingStream, positions: np.ndarray) -> None:
    stream.log(
        "map/scan/legend",
        rr.Points2D(
            positions,
            class_ids=[c for c, _, _ in CORRUPTION_CLASSES],
            labels=[label for _, label, _ in CORRUPTION_CLASSES],
            show_labels=True,
            radii=rr.Radius.ui_points(5.0),
            draw_order=50,
        ),
        static=True,
    )


# -- the episode -------------------------------------------------------------------------------


def log_robot(
    stream: rr.RecordingStream, recording: Recording, *, robot_radius: float,
    sensor_mount=None,
) -> None:
    """Log the true robot pose per record (with a static footprint) and its trail.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    recording : sim.recording.Recording
        The episode.
    robot_radius : float
        Footprint radius, metres (> 0).
    sensor_mount : (x, y, theta) or None
        Sensor pose in the robot base frame (metres, radians), drawn as a marker.
    """
    _check_stream(stream)
    _check_recording(recording)
    radius = _positive(robot_radius, "robot_radius")
    stream.log(
        "map/robot/footprint",
        rr.Ellipses2D(centers=[[0.0, 0.0]], half_sizes=[[radius, radius]], colors=_ROBOT_COLOR,
                      line_radii=rr.Radius.ui_points(2.0), draw_order=40),
        static=True,
    )
    stream.log(
        "map/robot/heading",
        rr.LineStrips2D([[[0.0, 0.0], [radius, 0.0]]], colors=_ROBOT_COLOR,
                        radii=rr.Radius.ui_points(2.0), draw_order=40),
        static=True,
    )
    if sensor_mount is not None:
        mx, my, mt = (float(v) for v in sensor_mount)
        stream.log(
            "map/robot/sensor",
            rr.Transform3D(translation=[mx, my, 0.0], quaternion=_z_quaternions([mt])[0]),
            rr.Points2D([[0.0, 0.0]], colors=_ROBOT_COLOR, radii=rr.Radius.ui_points(3.0),
                        draw_order=41),
            static=True,
        )
    poses = recording.true_poses
    if poses.shape[0] == 0:
        return
    stream.send_columns(
        "map/robot",
        indexes=_times(recording.times),
        columns=rr.Transform3D.columns(
            translation=np.column_stack((poses[:, :2], np.zeros(len(poses)))),
            quaternion=_z_quaternions(poses[:, 2]),
        ),
    )
    _send(stream, "map/truth/trail", rr.Points2D, recording.times,
          {"colors": _TRUTH_TRAIL_COLOR, "radii": rr.Radius.ui_points(1.0), "draw_order": 20},
          positions=poses[:, :2])  # fmt: skip


def log_odometry(stream: rr.RecordingStream, recording: Recording, *, length: float) -> None:
    """Log the odometry pose (in the world frame, see `odometry_in_world`) and its trail.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    recording : sim.recording.Recording
        The episode.
    length : float
        Length of the heading arrow, metres (> 0).
    """
    _check_stream(stream)
    _check_recording(recording)
    length = _positive(length, "length")
    if recording.times.shape[0] == 0:
        return
    odom = odometry_in_world(recording.true_poses, recording.odometry)
    _send(stream, "map/odometry/pose", rr.Arrows2D, recording.times,
          {"colors": _ODOM_COLOR, "radii": rr.Radius.ui_points(1.5), "draw_order": 39},
          origins=odom[:, :2], vectors=_headings(odom, length))  # fmt: skip
    _send(stream, "map/odometry/trail", rr.Points2D, recording.times,
          {"colors": _ODOM_COLOR, "radii": rr.Radius.ui_points(1.0), "draw_order": 21},
          positions=odom[:, :2])  # fmt: skip


def _ragged_points(points: np.ndarray, keep: np.ndarray, classes: np.ndarray):
    """Flatten the kept (S, N) points to (P, 2) with their classes and per-scan counts."""
    return points[keep], classes[keep].astype(np.uint16), keep.sum(axis=1)


def log_scans(stream: rr.RecordingStream, recording: Recording) -> None:
    """Log every scan's readings and true hits as world-frame points, one row per scan.

    Readings with a finite positive range are drawn where they land from the sensor pose of
    their own beam along its nominal angle (`world_points` with ``truth["sensor_pose"]``),
    classed by corruption code -- what a user of the scan would compute. True hits (finite
    ``true_range``) are drawn along the angle the beam was really cast at (nominal plus
    ``truth["angle_error"]``), classed by hit kind.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    recording : sim.recording.Recording
        The episode.
    """
    _check_stream(stream)
    _check_recording(recording)
    if recording.num_scans == 0:
        return
    truth = recording.truth
    sensor_pose = truth["sensor_pose"]
    ranges = recording.scan_ranges
    with np.errstate(invalid="ignore"):
        keep = np.isfinite(ranges) & (ranges > 0)
    pts, ids, counts = _ragged_points(
        world_points(sensor_pose, recording.beam_angles, np.where(keep, ranges, 0.0)),
        keep, truth["corruption"],
    )
    _send(stream, "map/scan/points", rr.Points2D, recording.scan_stamps,
          {"radii": rr.Radius.ui_points(2.0), "draw_order": 30}, counts,
          positions=pts, class_ids=ids)  # fmt: skip
    # The truth is where the beam really went: its nominal angle plus any angular jitter.
    true_range = truth["true_range"]
    hit = np.isfinite(true_range)
    cast_angles = recording.beam_angles + truth["angle_error"]
    pts, ids, counts = _ragged_points(
        world_points(sensor_pose, cast_angles, np.where(hit, true_range, 0.0)),
        hit, truth["hit_kind"],
    )
    _send(stream, "map/scan/truth_hits", rr.Points2D, recording.scan_stamps,
          {"radii": rr.Radius.ui_points(1.2), "draw_order": 25}, counts,
          positions=pts, class_ids=ids)  # fmt: skip


def _scalar_series(stream, path: str, seconds, values, *, name, color, width=1.5) -> None:
    values = np.asarray(values, dtype=np.float64)
    stream.log(path, rr.SeriesLines(names=name, colors=color, widths=width), static=True)
    stream.send_columns(path, indexes=_times(seconds), columns=rr.Scalars.columns(scalars=values))


def log_metrics(stream: rr.RecordingStream, recording: Recording) -> None:
    """Log the episode's time series under ``metrics/`` (see the module docstring).

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    recording : sim.recording.Recording
        The episode.
    """
    _check_stream(stream)
    _check_recording(recording)
    t = recording.times
    if t.shape[0] > 0:
        _scalar_series(stream, "metrics/collisions", t, recording.collisions,
                       name="collisions", color=(235, 60, 60))
        odom = odometry_in_world(recording.true_poses, recording.odometry)
        error = np.hypot(*(odom[:, :2] - recording.true_poses[:, :2]).T)
        _scalar_series(stream, "metrics/odometry_error", t, error,
                       name="odometry error (m)", color=_ODOM_COLOR)
        _scalar_series(stream, "metrics/command/linear", t, recording.commands[:, 0],
                       name="v (m/s)", color=(120, 200, 255))
        _scalar_series(stream, "metrics/command/angular", t, recording.commands[:, 1],
                       name="w (rad/s)", color=(200, 140, 255))
    if recording.num_scans == 0:
        return
    scan_meta = recording.metadata.get("scan", {})
    r = recording.scan_ranges
    lo = float(scan_meta.get("range_min", 0.0))
    hi = float(scan_meta.get("range_max", np.inf))
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(r) & (r >= lo) & (r < hi)
    n = max(r.shape[1], 1)
    _scalar_series(stream, "metrics/valid_beam_fraction", recording.scan_stamps,
                   valid.sum(axis=1) / n, name="valid beams", color=(255, 255, 255), width=2.0)
    codes = np.asarray(recording.truth["corruption"])
    fractions = np.stack([(codes == c).sum(axis=1) / n for c, _, _ in CORRUPTION_CLASSES], 1)
    stream.log(
        "metrics/beam_kinds",
        rr.SeriesLines(names=[label for _, label, _ in CORRUPTION_CLASSES],
                       colors=[rgb for _, _, rgb in CORRUPTION_CLASSES]),
        static=True,
    )
    stream.send_columns(
        "metrics/beam_kinds",
        indexes=_times(recording.scan_stamps),
        columns=rr.Scalars.columns(scalars=fractions),
    )


def log_summary(stream: rr.RecordingStream, recording: Recording, spec=None) -> None:
    """Log a markdown summary of the episode at ``episode``.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    recording : sim.recording.Recording
        The episode.
    spec : worlds.WorldSpec or None
        Its world, for the name and purpose.
    """
    _check_stream(stream)
    _check_recording(recording)
    meta = recording.metadata
    world = getattr(spec, "name", None) or meta.get("world_name", "?")
    lines = [f"# scanbench episode: {world}"]
    if spec is not None and getattr(spec, "purpose", ""):
        lines += ["", str(spec.purpose)]
    n_beams = recording.beam_angles.shape[0]
    lines += [
        "",
        f"- duration: {recording.duration:.3f} s, {recording.times.shape[0]} records",
        f"- scans: {recording.num_scans} of {n_beams} beams",
    ]
    if recording.collisions.size:
        lines.append(f"- collisions: {int(recording.collisions[-1])}")
    if recording.num_scans and n_beams:
        codes = np.asarray(recording.truth["corruption"])
        shares = ", ".join(f"{label} {np.mean(codes == c):.1%}"
                           for c, label, _ in CORRUPTION_CLASSES if np.any(codes == c))
        lines.append(f"- beams: {shares}")
    for key in ("scenario", "sensor", "noise", "scan", "versions"):
        if key in meta:
            lines += ["", f"## {key}", "", "```json", json.dumps(meta[key], indent=1), "```"]
    stream.log("episode", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN),
               static=True)


def log_episode(stream: rr.RecordingStream, recording: Recording, *, robot_radius: float,
                sensor_mount=None) -> None:
    """Log a whole episode: robot, odometry, scans and metrics (not the world, not the summary).

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    recording : sim.recording.Recording
        The episode.
    robot_radius : float
        Footprint radius, metres (> 0).
    sensor_mount : (x, y, theta) or None
        Sensor pose in the robot base frame, metres and radians.
    """
    log_robot(stream, recording, robot_radius=robot_radius, sensor_mount=sensor_mount)
    log_odometry(stream, recording, length=robot_radius)
    log_scans(stream, recording)
    log_metrics(stream, recording)


def write_rrd(
    recording: Recording,
    spec,
    path: str | Path,
    *,
    application_id: str = "scanbench",
    robot_radius: float | None = None,
    recording_id: str | None = None,
) -> Path:
    """Write an episode and its world to one rerun ``.rrd`` file with the default layout.

    Parameters
    ----------
    recording : sim.recording.Recording
        The episode.
    spec : worlds.WorldSpec
        The world it ran in.
    path : str or pathlib.Path
        Output file (conventionally ``.rrd``); its directory must exist. Replaced if present.
    application_id : str
        Rerun application id.
    robot_radius : float or None
        Footprint radius drawn, metres; ``spec.robot.footprint_radius`` when None.
    recording_id : str or None
        Rerun recording id; random when None.

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    ``write_rrd(recording, worlds.load(recording.metadata["world_name"]), "episode.rrd")``,
    then ``scanbench view episode.rrd``.
    """
    _check_recording(recording)
    _check_spec(spec)
    radius = _positive(
        spec.robot.footprint_radius if robot_radius is None else robot_radius, "robot_radius"
    )
    mount = getattr(spec, "sensor_mount", None)
    path = Path(path)
    with rrd_stream(path, blueprint=blueprint(spec), application_id=application_id,
                    recording_id=recording_id) as stream:
        log_world(stream, spec)
        log_episode(stream, recording, robot_radius=radius,
                    sensor_mount=None if mount is None else tuple(mount))
        log_summary(stream, recording, spec)
    return path


# -- the viewer -------------------------------------------------------------------------------


def viewer_command(path: str | Path) -> list[str]:
    """The command that opens ``path`` in the Rerun viewer of this Python environment.

    The ``rerun`` executable next to the running interpreter is preferred (it matches the
    installed rerun-sdk), then one on ``PATH``, then ``python -m rerun_cli``.

    Parameters
    ----------
    path : str or pathlib.Path
        An existing ``.rrd`` file.

    Returns
    -------
    list of str

    Raises
    ------
    sim.errors.RecordingError
        When ``path`` is not an existing file.
    """
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path}: no such rerun recording file")
    exe = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    cmd = [exe] if exe else [sys.executable, "-m", "rerun_cli"]
    return [*cmd, str(path)]


def open_viewer(path: str | Path, *, wait: bool = True) -> subprocess.Popen:
    """Open ``path`` in the Rerun viewer (see `viewer_command`).

    Parameters
    ----------
    path : str or pathlib.Path
        An existing ``.rrd`` file.
    wait : bool
        Wait until the viewer exits (its ``returncode`` is then set).

    Returns
    -------
    subprocess.Popen
        The viewer process.
    """
    cmd = viewer_command(path)
    logger.info("starting the viewer: %s", " ".join(cmd))
    proc = subprocess.Popen(cmd)
    if wait:
        proc.wait()
    return proc


def plot_trajectories(summary, path: str | Path) -> Path:
    """Draw the scan-odometry and reference trajectories into a PNG (needs matplotlib).

    Parameters
    ----------
    summary : sim.replay.ReplaySummary
        With at least one trajectory.
    path : str or pathlib.Path
        The PNG to write (under a temporary name, renamed when complete).

    Raises
    ------
    RuntimeError
        When matplotlib is not installed.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise RuntimeError("drawing the trajectories needs matplotlib, which is not installed; "
                           "the rerun recording (--rrd) shows them too") from None
    if summary.estimate is None and summary.reference is None:
        raise ValueError("the summary holds no trajectory to draw")
    p = Path(path)
    fig, ax = plt.subplots(figsize=(8, 8), dpi=120)
    try:
        if summary.reference is not None:
            r = summary.reference.poses
            ax.plot(r[:, 0], r[:, 1], color="tab:blue", lw=1.2,
                    label=f"reference ({summary.reference_kind})")
        if summary.estimate is not None:
            e = summary.estimate.poses
            ax.plot(e[:, 0], e[:, 1], color="tab:orange", lw=1.2, label="scan odometry (PL-ICP)")
            ax.plot(e[:1, 0], e[:1, 1], "ko", ms=4, label="start")
        title = Path(summary.source).name
        if summary.final_drift is not None:
            title += f": final drift {summary.final_drift:.2f} m"
        ax.set_title(title)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, lw=0.3)
        ax.legend(loc="best")
        tmp = p.with_name(p.name + ".part.png")
        fig.savefig(tmp, format="png")
        tmp.replace(p)
    finally:
        plt.close(fig)
    return p


# -- exporting simulated recordings ------------------------------------------------------------


# -- localisation -----------------------------------------------------------------------------

#: ``sqrt`` of the 95 % quantile of chi-square with 2 degrees of freedom: a covariance ellipse
#: scaled by it holds 95 % of a Gaussian position estimate.
ELLIPSE_SCALE_95 = math.sqrt(5.991464547107979)

#: Largest half-axis drawn for a covariance ellipse, metres (an unknown pose has variances of
#: ``1e12`` m^2; its ellipse is drawn at this size).
_MAX_HALF_AXIS = 100.0

_TRUTH_POSE_COLOR = (255, 255, 255)
_ESTIMATE_COLORS = (
    (255, 99, 71), (50, 205, 50), (255, 215, 0), (186, 85, 211), (0, 191, 255),
    (255, 140, 0), (255, 105, 180), (127, 255, 212), (210, 180, 140), (173, 255, 47),
)


def localization_entity(name: str) -> str:
    """The entity path under which localiser ``name`` is logged: ``map/localization/<slug>``.

    The slug keeps letters, digits, ``-`` and ``_`` and turns every other run of characters
    into ``_``, so any name gives a valid path.

    Examples
    --------
    >>> localization_entity("mcl (beam)")
    'map/localization/mcl_beam_'
    """
    return "map/localization/" + (re.sub(r"[^A-Za-z0-9_-]+", "_", str(name)) or "_")


def covariance_outline(pose, covariance, *, scale: float = ELLIPSE_SCALE_95,
                       points: int = 33, wedge: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """The position ellipse and the heading wedge of a pose estimate, as polylines.

    Parameters
    ----------
    pose : array_like, shape (3,)
        ``(x, y, theta)``, metres and radians.
    covariance : array_like, shape (3, 3)
        Its covariance (m^2, m rad, rad^2).
    scale : float
        The ellipse is ``{p : (p - mu)^T P^-1 (p - mu) = scale^2}`` of the position block
        ``P`` (default: the 95 % ellipse). Half-axes are capped at 100 m.
    points : int
        Vertices of the closed ellipse (the first is repeated at the end), >= 4.
    wedge : float
        Length of the two heading lines at ``theta -+ scale * sigma_theta``, metres (> 0).

    Returns
    -------
    ellipse : numpy.ndarray, shape (points, 2)
    heading : numpy.ndarray, shape (3, 2)
        ``[tip at theta - k sigma, position, tip at theta + k sigma]`` (``k = scale``,
        ``k sigma`` capped at pi).

    Examples
    --------
    >>> e, h = covariance_outline([1.0, 2.0, 0.0], np.diag([0.04, 0.01, 0.0]), scale=1.0,
    ...                           points=5)
    >>> e.round(6).tolist()
    [[1.2, 2.0], [1.0, 2.1], [0.8, 2.0], [1.0, 1.9], [1.2, 2.0]]
    >>> h.round(6).tolist()
    [[1.5, 2.0], [1.0, 2.0], [1.5, 2.0]]
    """
    p = np.asarray(pose, dtype=np.float64).reshape(-1)
    c = np.asarray(covariance, dtype=np.float64)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"pose must be 3 finite values (x, y, theta), got {p.tolist()}")
    if c.shape != (3, 3) or not np.all(np.isfinite(c)):
        raise ValueError(f"covariance must be a finite (3, 3) array, got shape {c.shape}")
    k = _positive(scale, "scale")
    length = _positive(wedge, "wedge")
    if isinstance(points, bool) or not isinstance(points, int) or points < 4:
        raise ValueError(f"points must be an int >= 4, got {points!r}")
    w, v = np.linalg.eigh(0.5 * (c[:2, :2] + c[:2, :2].T))
    half = np.minimum(k * np.sqrt(np.clip(w, 0.0, None)), _MAX_HALF_AXIS)
    t = np.linspace(0.0, 2.0 * math.pi, points)
    t[-1] = 0.0  # close exactly
    local = np.column_stack((half[0] * np.cos(t), half[1] * np.sin(t)))
    # Order the axes so that the ellipse starts on the larger one.
    if half[1] > half[0]:
        local = np.column_stack((half[1] * np.cos(t), half[0] * np.sin(t)))
        v = v[:, ::-1]
    ellipse = p[:2] + local @ v.T
    spread = min(k * math.sqrt(max(float(c[2, 2]), 0.0)), math.pi)
    tips = [p[:2] + length * np.array([math.cos(p[2] + s), math.sin(p[2] + s)])
            for s in (-spread, spread)]
    heading = np.vstack((tips[0], p[:2], tips[1]))
    return ellipse, heading


def _check_report(report) -> None:
    missing = [a for a in ("truth", "rows", "estimates", "covariances", "particles")
               if not hasattr(report, a)]
    if missing:
        raise TypeError(
            "report must be a sim.score_localization.LocalizationReport, got "
            f"{type(report).__name__} (lacks {', '.join(missing)})"
        )


def log_localization(stream: rr.RecordingStream, report, *, arrow_length: float = 0.4,
                     particles: bool = True) -> None:
    """Log a localisation report: truth, every estimate with its covariance, particles, errors.

    One row per update, at the update's time on `TIMELINE` (entity paths: the module
    docstring; ``<name>`` is `localization_entity`'s slug of the localiser's name). Each
    localiser has its own colour; a failed localiser is logged up to its failure.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    report : sim.score_localization.LocalizationReport
        What `sim.score_localization.evaluate_localizers` returned.
    arrow_length : float
        Length of the pose arrows and heading wedges, metres (> 0).
    particles : bool
        Log the particle subsamples of the localisers that have them.
    """
    _check_stream(stream)
    _check_report(report)
    length = _positive(arrow_length, "arrow_length")
    truth = report.truth
    if len(truth):
        t = np.asarray(truth.stamps, dtype=np.float64)
        poses = np.asarray(truth.poses, dtype=np.float64)
        _send(stream, "map/localization/truth/pose", rr.Arrows2D, t,
              {"colors": _TRUTH_POSE_COLOR, "radii": rr.Radius.ui_points(1.5), "draw_order": 45},
              origins=poses[:, :2], vectors=_headings(poses, length))  # fmt: skip
    for k, row in enumerate(report.rows):
        est = report.estimates.get(row.name)
        if est is None or len(est) == 0:
            continue
        color = _ESTIMATE_COLORS[k % len(_ESTIMATE_COLORS)]
        base = localization_entity(row.name)
        slug = base.rsplit("/", 1)[-1]
        t = np.asarray(est.stamps, dtype=np.float64)
        poses = np.asarray(est.poses, dtype=np.float64)
        _send(stream, f"{base}/pose", rr.Arrows2D, t,
              {"colors": color, "radii": rr.Radius.ui_points(1.5), "labels": row.name,
               "show_labels": False, "draw_order": 44},
              origins=poses[:, :2], vectors=_headings(poses, length))  # fmt: skip
        covs = np.asarray(report.covariances[row.name], dtype=np.float64)
        strips = []
        for pose, cov in zip(poses, covs, strict=True):
            strips.extend(covariance_outline(pose, cov, wedge=length))
        _send(stream, f"{base}/covariance", rr.LineStrips2D, t,
              {"colors": color, "radii": rr.Radius.ui_points(1.0), "draw_order": 43},
              np.full(len(poses), 2), strips=strips)  # fmt: skip
        cloud = report.particles.get(row.name) if particles else None
        if cloud:
            n = len(cloud)
            counts = np.array([len(c) for c in cloud])
            pts = np.vstack([np.asarray(c, dtype=np.float64)[:, :2] for c in cloud])
            _send(stream, f"{base}/particles", rr.Points2D, t[:n],
                  {"colors": (*color, 110), "radii": rr.Radius.ui_points(1.5), "draw_order": 35},
                  counts, positions=pts)  # fmt: skip
        m = min(len(est), len(truth))
        if m:
            ref = np.asarray(truth.poses, dtype=np.float64)[:m]
            pos_err = np.hypot(*(poses[:m, :2] - ref[:, :2]).T)
            th_err = np.abs(np.remainder(poses[:m, 2] - ref[:, 2] + np.pi, 2 * np.pi) - np.pi)
            _scalar_series(stream, f"metrics/localization/{slug}/position_error", t[:m],
                           pos_err, name=f"{row.name} position error (m)", color=color)
            _scalar_series(stream, f"metrics/localization/{slug}/heading_error", t[:m],
                           th_err, name=f"{row.name} heading error (rad)", color=color)


# -- line and corner features ----------------------------------------------------------------

_FEATURE_MATCH_COLORS = {1: (60, 220, 90), 0: (255, 60, 60), -1: (150, 150, 150)}
_FEATURE_LINE_COLORS = ((255, 200, 40), (80, 200, 255), (230, 120, 255))
_TRUTH_WALL_COLORS = {True: (240, 240, 240, 160), False: (240, 240, 240, 45)}


def _match_colors(codes, default) -> np.ndarray:
    codes = np.asarray(codes)
    out = np.empty((codes.size, 4), dtype=np.uint8)
    out[:] = (*default, 255)
    for code, rgb in _FEATURE_MATCH_COLORS.items():
        out[codes == code] = (*rgb, 255)
    return out


def _send_strips(stream, path, times, segments, colors, radius, order) -> None:
    counts = [s.shape[0] for s in segments]
    strips = np.concatenate(segments).reshape(-1, 2, 2) if sum(counts) else np.empty((0, 2, 2))
    rgba = np.concatenate(colors) if sum(counts) else np.empty((0, 4), dtype=np.uint8)
    _send(stream, path, rr.LineStrips2D, times,
          {"radii": rr.Radius.ui_points(radius), "draw_order": order}, counts,
          strips=strips, colors=rgba)  # fmt: skip


def _send_points(stream, path, times, points, colors, radius, order) -> None:
    counts = [p.shape[0] for p in points]
    pts = np.concatenate(points) if sum(counts) else np.empty((0, 2))
    fields = {"positions": pts}
    if colors is not None:
        fields["colors"] = np.concatenate(colors) if sum(counts) else np.empty((0, 4), np.uint8)
    _send(stream, path, rr.Points2D, times,
          {"radii": rr.Radius.ui_points(radius), "draw_order": order}, counts, **fields)


def log_features(stream: rr.RecordingStream, report, *, arrow_length: float = 0.3) -> None:
    """Log the lines and corners of a `sim.score_features.FeatureReport` (see the table above).

    Extracted lines and corners are drawn over the visible walls and corners of each scan
    (world frame, ``sim_time`` timeline), coloured by how they scored; a report without truth
    (real scans) draws the detections in one colour per extractor, with the scan's points.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    report : sim.score_features.FeatureReport
        Detections (and scores) per scan.
    arrow_length : float
        Length of the sensor pose arrows, metres (> 0).
    """
    _check_stream(stream)
    if not (hasattr(report, "scans") and hasattr(report, "format_table")):
        raise TypeError(
            f"report must be a sim.score_features.FeatureReport, got {type(report).__name__}"
        )
    length = _positive(arrow_length, "arrow_length")
    scans = report.scans
    if not scans:
        return
    t = np.array([s.time for s in scans], dtype=np.float64)
    scored = scans[0].line_match is not None
    if scored:
        _send_strips(stream, "map/features/truth/walls", t, [s.truth_walls for s in scans],
                     [np.array([_TRUTH_WALL_COLORS[bool(c)] for c in s.truth_counted],
                               dtype=np.uint8).reshape(-1, 4) for s in scans], 3.0, 12)
        _send_points(stream, "map/features/truth/corners", t, [s.truth_corners for s in scans],
                     None, 5.0, 13)
    for k, name in enumerate(scans[0].lines):
        default = _FEATURE_LINE_COLORS[k % len(_FEATURE_LINE_COLORS)]
        colors = [_match_colors(s.line_match[name] if scored else
                                np.full(s.lines[name].shape[0], 2), default)
                  for s in scans]  # fmt: skip
        _send_strips(stream, f"map/features/lines/{name}", t, [s.lines[name] for s in scans],
                     colors, 1.5, 46 + k)
        if scored:
            tp = [s.line_scores[name].true_positive_rate for s in scans]
            fp = [s.line_scores[name].false_positive_rate for s in scans]
            _scalar_series(stream, f"metrics/features/{name}/tp_rate", t, tp,
                           name=f"{name} true positive rate", color=default)
            _scalar_series(stream, f"metrics/features/{name}/fp_rate", t, fp,
                           name=f"{name} false positive rate", color=(255, 60, 60))
    colors = [_match_colors(s.corner_match if scored else np.full(s.corners.shape[0], 2),
                            (255, 200, 40)) for s in scans]  # fmt: skip
    _send_points(stream, "map/features/corners", t, [s.corners for s in scans], colors, 4.0, 50)
    if scored:
        _scalar_series(stream, "metrics/features/corners/recall", t,
                       [s.corner_score.recall for s in scans], name="corner recall",
                       color=(255, 200, 40))
    poses = np.array([[s.pose.x, s.pose.y, s.pose.theta] for s in scans])
    _send(stream, "map/features/pose", rr.Arrows2D, t,
          {"colors": _ROBOT_COLOR, "radii": rr.Radius.ui_points(1.5), "draw_order": 44},
          origins=poses[:, :2], vectors=_headings(poses, length))  # fmt: skip
    if scans[0].points is not None:
        _send_points(stream, "map/features/points", t, [s.points for s in scans], None, 1.5, 30)


def write_features_rrd(report, path: str | Path, *, spec=None,
                       application_id: str = "scanbench") -> Path:
    """Write a `sim.score_features.FeatureReport` (e.g. of real scans) to one ``.rrd`` file.

    Parameters
    ----------
    report : sim.score_features.FeatureReport
        Detections per scan (`sim.score_features.features_of_scans` for real logs).
    path : str or pathlib.Path
        Output file; its directory must exist. Replaced if present.
    spec : worlds.WorldSpec or None
        The world, drawn below the features when given.
    application_id : str
        Rerun application id.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    with rrd_stream(path, blueprint=blueprint(spec), application_id=application_id) as stream:
        if spec is not None:
            log_world(stream, spec)
        log_features(stream, report)
    return path


__all__ += ["log_features", "write_features_rrd"]


# -- people and tracking -------------------------------------------------------------------------

#: ``(code, label, rgb)`` per ground-truth status of `sim.score_tracking`: the class ids of
#: ``map/tracking/truth``.
TRACKING_STATUS_CLASSES: tuple[tuple[int, str, tuple[int, int, int]], ...] = (
    (0, "visible", (90, 200, 120)),
    (1, "occluded (short)", (255, 200, 0)),
    (2, "hidden", (235, 45, 45)),
    (3, "out of view", (128, 128, 128)),
)

#: ``(code, label, rgb)`` of the person detections of ``map/tracking/people``: legs seen.
DETECTION_CLASSES: tuple[tuple[int, str, tuple[int, int, int]], ...] = (
    (1, "one leg", (0, 215, 215)),
    (2, "two legs", (110, 160, 255)),
)


def id_colors(ids) -> np.ndarray:
    """A stable, well-spread colour per integer id (golden-ratio hues), shape (N, 3) uint8.

    The same id always gets the same colour, in any file and any run.

    Examples
    --------
    >>> id_colors([0, 1, 1]).tolist()
    [[242, 85, 85], [85, 131, 242], [85, 131, 242]]
    """
    i = np.asarray(ids, dtype=np.int64).reshape(-1)
    h = np.mod(i * 0.6180339887498949, 1.0) * 6.0
    s, v = 0.65, 0.95
    k = np.floor(h).astype(np.int64) % 6
    f = h - np.floor(h)
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    vv = np.full_like(f, v)
    pp = np.full_like(f, p)
    r = np.choose(k, [vv, q, pp, pp, t, vv])
    g = np.choose(k, [t, vv, vv, q, pp, pp])
    b = np.choose(k, [pp, pp, t, vv, vv, q])
    return np.round(255 * np.column_stack((r, g, b))).astype(np.uint8)


def _check_tracking_report(report) -> None:
    missing = [a for a in ("stamps", "truth", "legs", "people", "tracks") if not hasattr(report, a)]
    if missing:
        raise TypeError(
            f"report must be a sim.score_tracking.TrackingReport, got {type(report).__name__} "
            f"(lacks {', '.join(missing)})"
        )


def _tracking_stamps(stream, report) -> np.ndarray:
    """Check the arguments of a tracking logger; the report's scan stamps, seconds, shape (F,)."""
    _check_stream(stream)
    _check_tracking_report(report)
    return np.asarray(report.stamps, dtype=np.float64)


def log_people(stream: rr.RecordingStream, recording: Recording) -> None:
    """Log the true people of a recording: body centres and legs, one row per record.

    Centres are small points labelled with the person id; legs are circles of their true
    radius (world units). Both use the id's colour (`id_colors`), so a person keeps its colour
    from entering to leaving. Records with nobody give empty rows.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    recording : sim.recording.Recording
        The episode (without people nothing is logged).
    """
    _check_stream(stream)
    _check_recording(recording)
    people = recording.people
    n_rec = recording.times.shape[0]
    if n_rec == 0 or people["index"].size == 0:
        return
    counts = np.bincount(people["index"], minlength=n_rec)
    ids = people["id"]
    colors = id_colors(ids)
    _send(stream, "map/people/centres", rr.Points2D, recording.times,
          {"radii": rr.Radius.ui_points(3.0), "draw_order": 45, "show_labels": False}, counts,
          positions=people["centre"], colors=colors, labels=[str(i) for i in ids.tolist()])
    legs = people["legs"]
    _send(stream, "map/people/legs", rr.Points2D, recording.times, {"draw_order": 44},
          2 * counts, positions=legs[:, :, :2].reshape(-1, 2), radii=legs[:, :, 2].reshape(-1),
          colors=np.repeat(colors, 2, axis=0))  # fmt: skip


def log_tracking(stream: rr.RecordingStream, report) -> None:
    """Log what the people pipeline found in every scored scan, with the scan's ground truth.

    Leg detections, person detections (classed by the number of legs) and confirmed tracks
    (each in its track id's colour, labelled with the id, with a velocity arrow), all in the
    world frame, one row per scored scan at its stamp; and the ground truth the scan was
    scored against, classed by status. See the module docstring for the entity paths.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    report : sim.score_tracking.TrackingReport
        A scored run.
    """
    stamps = _tracking_stamps(stream, report)
    if stamps.size == 0:
        return
    stream.log("map/tracking/truth", _annotation_context(TRACKING_STATUS_CLASSES), static=True)
    stream.log("map/tracking/people", _annotation_context(DETECTION_CLASSES), static=True)
    truth = report.truth
    _send(stream, "map/tracking/truth", rr.Points2D, stamps,
          {"radii": rr.Radius.ui_points(5.0), "draw_order": 46}, truth.counts,
          positions=truth["centre"], class_ids=truth["status"].astype(np.uint16))  # fmt: skip
    legs = report.legs
    _send(stream, "map/tracking/legs", rr.Points2D, stamps,
          {"radii": rr.Radius.ui_points(2.5), "colors": (255, 90, 170), "draw_order": 47},
          legs.counts, positions=legs["position"])  # fmt: skip
    people = report.people
    _send(stream, "map/tracking/people", rr.Points2D, stamps,
          {"radii": rr.Radius.ui_points(4.0), "draw_order": 48}, people.counts,
          positions=people["position"], class_ids=people["n_legs"].astype(np.uint16))  # fmt: skip
    tracks = report.tracks
    ids = tracks["id"]
    colors = id_colors(ids)
    _send(stream, "map/tracking/tracks", rr.Points2D, stamps,
          {"radii": rr.Radius.ui_points(6.0), "draw_order": 49}, tracks.counts,
          positions=tracks["position"], colors=colors, labels=[str(i) for i in ids.tolist()])
    _send(stream, "map/tracking/tracks/velocity", rr.Arrows2D, stamps,
          {"radii": rr.Radius.ui_points(1.5), "draw_order": 49}, tracks.counts,
          origins=tracks["position"], vectors=tracks["velocity"], colors=colors)  # fmt: skip


__all__ += ["DETECTION_CLASSES", "TRACKING_STATUS_CLASSES", "id_colors", "log_people",
            "log_tracking"]  # fmt: skip


# -- a whole run: episode, people and every scorer's report on one timeline --------------------


def log_tracking_metrics(stream: rr.RecordingStream, report) -> None:
    """Time series of a tracking report, one row per scored scan at its stamp.

    ``metrics/tracking/tracks`` (confirmed tracks), ``metrics/tracking/visible_people``
    (people with a measured leg beam) and ``metrics/tracking/people_in_view`` (people in
    the sensor's field of view and range, or seen).

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log.
    report : sim.score_tracking.TrackingReport
        A scored run.
    """
    stamps = _tracking_stamps(stream, report)
    if stamps.size == 0:
        return
    truth = report.truth
    frame = truth.frame_index
    n = stamps.size
    visible = np.bincount(frame[truth["status"] == 0], minlength=n)
    in_view = np.bincount(frame[truth["status"] != 3], minlength=n)
    _scalar_series(stream, "metrics/tracking/tracks", stamps, report.tracks.counts,
                   name="confirmed tracks", color=(255, 200, 40))
    _scalar_series(stream, "metrics/tracking/visible_people", stamps, visible,
                   name="visible people", color=(90, 200, 120))
    _scalar_series(stream, "metrics/tracking/people_in_view", stamps, in_view,
                   name="people in view", color=(128, 128, 128))


def run_blueprint(spec=None, *, localization: bool = False, features: bool = False,
                  tracking: bool = False, scores: bool = False) -> rrb.Blueprint:
    """The layout of a run's recording: `blueprint`'s views plus one per scorer present.

    Parameters
    ----------
    spec : worlds.WorldSpec or None
        Frames the map view on the world when given.
    localization, features, tracking : bool
        Add a time-series view of ``metrics/localization/**`` (position and heading
        errors), ``metrics/features/**`` (line and corner rates) or ``metrics/tracking/**``
        (tracks and people per scan); the episode's ``metrics`` view leaves them out.
    scores : bool
        Add a text view of the score table (``scores``).

    Returns
    -------
    rerun.blueprint.Blueprint
    """
    base = blueprint(spec)
    map_view = base.root_container.contents[0]
    extra = [(localization, "localization", "localisation errors"),
             (features, "features", "features"), (tracking, "tracking", "tracking")]
    skip = ["- /metrics/beam_kinds", "- /metrics/valid_beam_fraction"]
    views = []
    for present, key, title in extra:
        if present:
            views.append(rrb.TimeSeriesView(origin="/metrics", contents=[f"/metrics/{key}/**"],
                                            name=title))
            skip.append(f"- /metrics/{key}/**")
    beams = rrb.TimeSeriesView(
        origin="/metrics",
        contents=["/metrics/beam_kinds", "/metrics/valid_beam_fraction"],
        name="beams",
    )
    motion = rrb.TimeSeriesView(origin="/metrics", contents=["/metrics/**", *skip],
                                name="metrics")
    docs = [rrb.TextDocumentView(origin="/episode", name="episode")]
    if scores:
        docs.append(rrb.TextDocumentView(origin="/scores", name="scores"))
    series = [beams, motion, *views]
    return rrb.Blueprint(
        rrb.Horizontal(
            map_view,
            rrb.Vertical(*series, rrb.Tabs(*docs), row_shares=[2] * len(series) + [1]),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE),
        collapse_panels=False,
    )


def write_run_rrd(recording: Recording, spec, path: str | Path, *, localization=None,
                  features=None, tracking=None, scores: str | None = None,
                  application_id: str = "scanbench", recording_id: str | None = None) -> Path:
    """Write a whole run to one ``.rrd`` file: the episode and every report, one timeline.

    The world and the episode as `write_rrd` writes them (walls, true robot pose, odometry,
    scans coloured by corruption, metrics, summary), the true people (`log_people`, when
    the recording has people), and, where given, the localisation report
    (`log_localization`: truth, estimates with covariance ellipses, particles, errors), the
    feature report (`log_features`: extracted lines and corners over the visible walls) and
    the tracking report (`log_tracking` and `log_tracking_metrics`: detections, tracks in
    stable per-id colours, counts per scan); ``scores`` is stored as a text document
    (``scores``). The layout is `run_blueprint` with the views of what is present.

    Parameters
    ----------
    recording : sim.recording.Recording
        The episode.
    spec : worlds.WorldSpec
        Its world.
    path : str or pathlib.Path
        Output file; its directory must exist. Replaced if present.
    localization : sim.score_localization.LocalizationReport, optional
    features : sim.score_features.FeatureReport, optional
    tracking : sim.score_tracking.TrackingReport, optional
        Reports of the same recording (their times are the recording's).
    scores : str, optional
        The score table as text (`sim.evaluate.Evaluation.format_table`).
    application_id, recording_id : str
        See `create_stream`.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    _check_recording(recording)
    _check_spec(spec)
    if localization is not None:
        _check_report(localization)
    if tracking is not None:
        _check_tracking_report(tracking)
    if features is not None and not hasattr(features, "scans"):
        raise TypeError(
            f"features must be a sim.score_features.FeatureReport, got {type(features).__name__}"
        )
    if scores is not None and not isinstance(scores, str):
        raise TypeError(f"scores must be a str or None, got {type(scores).__name__}")
    radius = _positive(spec.robot.footprint_radius, "spec.robot.footprint_radius")
    mount = getattr(spec, "sensor_mount", None)
    bp = run_blueprint(spec, localization=localization is not None,
                       features=features is not None, tracking=tracking is not None,
                       scores=scores is not None)
    path = Path(path)
    with rrd_stream(path, blueprint=bp, application_id=application_id,
                    recording_id=recording_id) as stream:
        log_world(stream, spec)
        log_episode(stream, recording, robot_radius=radius,
                    sensor_mount=None if mount is None else tuple(mount))
        log_people(stream, recording)
        if localization is not None:
            log_localization(stream, localization)
        if features is not None:
            log_features(stream, features)
        if tracking is not None:
            log_tracking(stream, tracking)
            log_tracking_metrics(stream, tracking)
        log_summary(stream, recording, spec)
        if scores is not None:
            stream.log("scores", rr.TextDocument(f"```\n{scores}\n```",
                                                 media_type=rr.MediaType.MARKDOWN),
                       static=True)
    return path


__all__ += ["log_tracking_metrics", "run_blueprint", "write_run_rrd"]
