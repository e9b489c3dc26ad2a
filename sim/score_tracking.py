"""People tracking scored against the simulator's ground truth.

`score_tracking` replays a `sim.recording.Recording` through the people pipeline
(`processing.people.StationaryPipeline`: background model, clusters, legs, pairing, Kalman
tracker) and scores what it finds against the recorded people; `score_scenario` does the same
while it simulates, without keeping the scans (for long runs). Both return a `TrackingReport`
with CLEAR MOT (MOTA, MOTP, IDF1, switches, fragmentations, MT/PT/ML) and the average
precision of leg and person detections, which `TrackingReport.format_table` prints.

The scenario (`TRACKING_SCENARIO`)
----------------------------------
A stationary SICK TiM571 (811 beams over 270 degrees, 15 Hz, 0.05-25 m, its datasheet
noise: 2 cm range sigma plus outliers) stands at the robot start of ``hall`` (at shin height on
the north-east face of the south-west pillar, looking north-east over the lobby), and about 10
people are in the hall on average: 10 at the start and arrivals at `hall_crowd` rates
(Little's law with the measured mean stay `HALL_STAY`). The TiM571 is the preset closest to
720 beams that covers the 20 m x 15 m hall; the Hokuyo URG-04LX (682 beams) reaches only
5.6 m. Its 0.33 degree steps put two beams on a 13 cm leg out to about 11 m, and its 0.5
degree footprint (an assumption of the preset) makes the beams on a leg's edges mixed pixels.
From the pillar only the empty south-west corner lies behind the sensor: about 97 % of the
people in the hall are in its field of view, half of them within 5.5 m and 88 % close
enough for two beams per leg. (The first mount, in the hall's north-west corner, had most
people 9-17 m away with a single measured beam per leg, which no leg detector can tell from
clutter, and 41 % of the person-scans fully occluded by people nearer the corner: MOTA 0.39
there against 0.75 from the pillar, medians of 5 seeds. `TrackingReport.evaluate` scores
stricter ground truths that show such limits.) People enter and leave the world 5-8 m
outside the doors, where the walls hide them from the sensor: they walk into its view
through a door and out of it, as people do, instead of appearing (standing, in a column)
and vanishing in plain view 1.2 m outside a door, as they first did: within 2.5 m of an
entrance or exit were then 43-62 % of the misses and 26-47 % of the false positives.

The scored area is the hall's floor (``area="walls"``: the bounding box of the world's
walls): people outside it, walking to or from a door and seen through it, are don't care,
as the ignore regions of MOTChallenge are; ``area=None`` scores everybody in view.

The pipeline's parameters are `TRACKING_PARAMS` (tuned on simulated hall runs; the reasons
are given there). With ``oracle_legs`` the pipeline's leg detector is replaced by the truth
(every leg with a measured beam, at its centre plus the given noise): that scores the pairing
and the tracker alone, and the difference to the detector's figures is what detection costs.

The pipeline and its frames
---------------------------
The pipeline sees only the scans. Stationary sensor: it works in the sensor frame (no pose);
its legs, person detections and tracks are mapped to the world with the sensor pose of the
scan's middle beam (the per-beam truth; constant for a sensor that stands still). Moving
sensor (``moving=True``): the background model is replaced by a
`processing.people.MapStaticMask` of the world's map (walls, obstacle edges, circular
obstacles as polygons: `sim.score_localization.map_from_world`); tracking runs in the
**odometry frame**: the pipeline gets the sensor's odometry poses (``odometry @
sensor_mount``, interpolated between odometry updates) at the first and the last beam and
deskews the sweep with them (`processing.people.StationaryPipeline.update` with
``end_pose``: with a single pose for the whole sweep the walls are off by the rotation over
the sweep, 2.5 cm per metre of range at 0.5 rad/s, and their readings became false legs:
MOTA 0.41 and 0.45 against 0.70 and 0.73, seeds 0-1, 90 s); the map mask gets those poses
carried into the map frame by the scan's true ``world_from_odometry`` correction, as a
localiser would provide it (perfect localisation is assumed: this scores the people
pipeline, not localisation). The outputs are mapped to the world with the same correction.
A tracker of your own gets the odometry pose of the middle beam, or, when its ``update``
takes an ``end_pose`` keyword, the poses of the first and the last beam as the pipeline does.

Scans of the background's training span give no output and are not scored. `score_scenario`
runs the same while simulating; as ``tf`` would, a scan of a moving sensor waits for the
odometry update after its last beam, so both give the same report.

Ground truth per scan
---------------------
The truth of a scan is taken at the time of its **middle beam** (``beam_time[(N - 1) // 2]``):
the people state is interpolated linearly between the two physics records around that time
(`interpolate_people`; 10 ms apart at 100 Hz). The pipeline's detections come from beams
spread over the sweep (50 ms for the TiM571); in ``hall`` the people are within about 45
degrees of the middle beam, 8 ms of it, about 1 cm of walking.

Each person present at that time gets a status:

``VISIBLE`` (0)
    At least one beam of the scan returned from one of the person's legs
    (`sim.people_truth.leg_visibility` with ``measured=True``: clean or noisy readings only,
    not dropouts or outliers).
``OCCLUDED`` (1)
    Not visible, in a *short occlusion*: the person was visible in an earlier scan and is
    again in a later one, and the time from the last visible scan before to the first visible
    scan after is at most ``max_occlusion`` seconds (default 1 s). A tracker should coast
    through it.
``HIDDEN`` (2)
    Not visible and not in a short occlusion, but within the sensor's field of view and range
    (centre bearing within ``[angle_min, angle_max]``, distance within
    ``[range_min, range_max]``): hidden for long (behind a pillar, the desk, a group) or
    never seen yet.
``OUT_OF_VIEW`` (3)
    Anybody else (outside the field of view or range, e.g. walking up to a door outside).

Two ground-truth variants are scored (`GROUND_TRUTHS`), following how a benchmark should treat
people it cannot see:

``"coast"`` (the headline figures)
    Objects are the ``VISIBLE`` and ``OCCLUDED`` people: a person hidden for a few frames stays
    in the ground truth and a tracker must coast through the gap; ``HIDDEN`` people are
    *don't care*.
``"visible"``
    Objects are the ``VISIBLE`` people only; ``OCCLUDED`` and ``HIDDEN`` people are don't
    care.

*Don't care* (as the ignored regions of MOTChallenge): the confirmed tracks are first matched
to all objects and don't-care people of the frame together (Hungarian, within ``threshold``);
tracks matched to a don't-care person are dropped from the frame, neither false positives nor
matches. Everything else is CLEAR MOT (`processing.metrics.MotAccumulator`, ``max_distance
= threshold``) on body centres; hypotheses are the **confirmed** tracks. Identity switches
are counted as py-motmetrics does (a person matched to another track than before, however
long ago); `TrackingReport.short_switches` counts only those of people who were in the ground
truth within ``max_occlusion`` before.

Detections: the leg detections against the ``VISIBLE`` legs (legs with at least one measured
beam) at their centres, and the person detections against the ``VISIBLE`` people at their body
centres, each as average precision at 0.3 m and 0.5 m (`processing.metrics.detection_report`,
ranked by the detectors' scores).

Occlusion (`TrackingReport.occlusion`): within each person's span from their first to their
last visible scan, the fraction of person-scans fully occluded (no leg visible) and with
exactly one leg visible.
"""

from __future__ import annotations

import inspect
import math
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

import worlds
from processing.metrics import (
    DetectionMetrics,
    MotAccumulator,
    MotMetrics,
    assign_min_cost,
    detection_report,
)
from processing.people import (
    BackgroundParams,
    LegDetections,
    LegParams,
    MapStaticMask,
    PairingParams,
    PipelineOutput,
    PipelineParams,
    StationaryPipeline,
    TrackerParams,
)
from processing.types import Pose2D, Scan, wrap_angle
from sim.lidar import BeamTruth
from sim.lidar_spec import LidarSpec
from sim.noise import BeamMixture, GaussianRange, NoiseSpec
from sim.people_spec import CrowdSpec
from sim.people_truth import PeopleState, leg_visibility
from sim.recording import Recording
from sim.scenario import Scenario, Simulation
from sim.score_localization import map_from_world, odometry_at

__all__ = [
    "GROUND_TRUTHS",
    "HALL_STAY",
    "HIDDEN",
    "OCCLUDED",
    "OUT_OF_VIEW",
    "TRACKING_PARAMS",
    "TRACKING_PARAMS_PAIRED",
    "TRACKING_SCENARIO",
    "TRACKING_SENSOR",
    "VISIBLE",
    "FrameTable",
    "TrackingReport",
    "hall_crowd",
    "interpolate_people",
    "scaled_noise",
    "score_scenario",
    "score_tracking",
]

#: Status codes of a person in a scan (see the module docstring).
VISIBLE, OCCLUDED, HIDDEN, OUT_OF_VIEW = 0, 1, 2, 3

#: The ground-truth variants scored, headline first.
GROUND_TRUTHS = ("coast", "visible")

#: The sensor of the tracking scenario.
TRACKING_SENSOR = "sick_tim571"

#: Mean time a person spends inside ``hall``'s walls with the default behaviour mix,
#: ``a + b * people`` seconds for ``people`` present there on average (Little's law, people
#: inside over arrival rate, measured over 300 s runs, the first 60 s left out, of seeds 0-7
#: at 0.15-0.9 arrivals per second, 3 to 29 people inside: stands of 20-90 s are in it, and
#: crowds walk slower; the walks outside, from the entrances to the doors and from the doors
#: to the exits, are not). ``arrival_rate = people / stay`` keeps about ``people`` in the
#: hall; single 5-minute runs vary by about +-30 %.
HALL_STAY = (20.9, 0.38)


def hall_crowd(people: float = 10.0, **changes) -> CrowdSpec:
    """A crowd that keeps about ``people`` people in ``hall`` (with the default behaviours).

    ``people`` are placed at the start and arrive at ``people / stay(people)`` per second
    (`HALL_STAY`; the steady state of Little's law), with room for four times as many at
    once in the world (about as many again walk outside, to and from the doors).

    Parameters
    ----------
    people : float
        Mean number of people in the hall, > 0.
    **changes
        Other `sim.people_spec.CrowdSpec` fields.

    Examples
    --------
    >>> c = hall_crowd(10)
    >>> c.initial, round(c.arrival_rate, 3), c.max_people
    (10, 0.405, 40)
    """
    if isinstance(people, bool) or not isinstance(people, int | float) or not people > 0:
        raise ValueError(f"people must be a number > 0, got {people!r}")
    a, b = HALL_STAY
    fields = {"initial": round(people), "arrival_rate": people / (a + b * people),
              "max_people": max(4 * round(people), 1)} | changes  # fmt: skip
    return CrowdSpec(**fields)


#: The scenario people tracking is scored on: a stationary TiM571 in ``hall`` with about 10
#: people, default sensor noise, 5 simulated minutes.
TRACKING_SCENARIO = Scenario(
    world="hall", sensor=TRACKING_SENSOR, noise="default", duration=300.0, seed=0,
    crowd=hall_crowd(10), stationary=True,
)  # fmt: skip


#: The pipeline's parameters for `TRACKING_SCENARIO` (tuned on simulated hall runs, seeds 1-3,
#: with the sensor in the north-west corner; re-checked from the pillar, seeds 0-1, 90 s, with
#: ``benchmarks/tracking_errors.py`` classifying every identity switch, false positive and
#: miss; the rest are the library defaults):
#:
#: * background: 150 training scans (10 s at 15 Hz, so that people walking through at the
#:   start do not enter the robust histogram's mode); a candidate is adopted when seen in
#:   at least 10 % of the scans of its 10 s; a beam whose training returns hold 3 % of its
#:   readings in one mode keeps that surface as background even when "no return" is more
#:   frequent (the glass facade returns in only 3-10 % of the scans from the pillar: as
#:   "no return" background each of its returns was a foreground point, a one-beam "leg"
#:   10-11 m away, and the largest source of false tracks), provided those returns are
#:   spread over half the training span or more (``min_return_span``: else a passer-by on a
#:   beam that sees nothing beyond, through a door or the glass, became a "ghost" background
#:   for 56-100 of the 172 such beams, hiding the people there until the gliding background
#:   removed it a minute or two later; MOTA 0.886 against 0.875 with 640 fewer misses, hall,
#:   seeds 0-3, 90 s); each beam is judged on its own
#:   (``edge_beams=0``: requiring a reading to be in front of its neighbours' background
#:   too, against the mixed pixels at the depth edges of pillars and the desk, lost 3-4 %
#:   of the visible legs, most of them farther than 6 m: MOTA 0.853 against 0.875, hall,
#:   seeds 0-3, 90 s, the other settings as here);
#: * foreground: lone mixed pixels behind a nearer neighbouring reading are dropped
#:   (``drop_shadows``: the edge beams of a leg return ranges between the leg and the wall
#:   behind it, which made one-point "legs" trailing people);
#: * legs: one point is enough, and the point count may be a factor 4 off the expected one
#:   (the mixed pixels take a leg's edge beams: from 6 to 11 m most legs have a single clean
#:   beam, and people there were missed and their tracks died); only legs of at least two
#:   points may start tracks (``spawn_min_points``), one-point legs only feed tracks;
#: * pairing: legs up to 0.9 m apart form one person (the simulated gait puts the feet up to
#:   a step length apart, 0.5-1.0 m; 95 % of leg separations are under 0.84 m);
#: * tracker: legs are associated to the tracks leg by leg (``leg_association``, joint
#:   assignment with two leg slots per track; leftover legs are paired into new tracks), so
#:   two people walking close together keep their own legs; a leg's spread about its
#:   person's centre 0.3 m along the walking direction and 0.22 m across (half a step; the
#:   hip spacing plus the turning and side-stepping of a crowd: 0.12 m across made more
#:   switches, 0.3 m more false positives); no new track within 0.7 m of a
#:   track (a single leg is up to half a step from its person), position noise 0.12 m for
#:   two legs (their midpoint swings about 0.1 m about the body centre over a step) and
#:   0.3 m for one, acceleration noise 0.3 m^2/s^3 (smooths over the step cycle), 3 of 4
#:   scans to confirm (4 of 6, chosen before the line of sight removed most false tracks,
#:   left more people unconfirmed: MOTA 0.874, IDF1 0.684 and 988 switches against 0.877,
#:   0.690 and 979, hall, seeds 0-4, 300 s), deleted beyond 0.6 m position sigma. Coasting
#:   longer (1.3-2 s, or 1.0 m position sigma) removed a few deaths but added more false
#:   positives than it saved;
#:   instead a track confirmed within the gate of a track deleted up to 3 s before takes its
#:   id (``relink_time``: a track that died during an occlusion and was born again was the
#:   largest class of identity switches), when it lies within 3 m of the old track's
#:   constant-velocity prediction (``relink_max_jump``: the gate alone, widened by seconds
#:   of velocity uncertainty, relinked tracks up to 6-8 m away, and those links cost
#:   identity: IDF1 0.684 against 0.662 with 988 switches against 985, hall, seeds 0-4,
#:   300 s; 2 m gave IDF1 0.693 but 1,000 switches);
#: * line of sight: a track the scan sees through (every beam within 0.2 m of its bearing
#:   returns from 0.5 m or more beyond it) for more than one scan since its last detection
#:   is deleted (``max_seen_through``): most false positives were tracks left behind by
#:   their person, coasting in plain view; with that, a track may coast 15 scans (1 s,
#:   ``max_misses``) through an occlusion instead of 10 (MOTA 0.875 against 0.826, false
#:   positives 1,408 against 3,311, hall, seeds 0-3, 90 s);
#: * the legs go to the confirmed tracks first, the tentative ones get what is left
#:   (``confirmed_first``: a track being born beside a person took legs from that person's
#:   track; 166 switches against 187, 1,408 false positives against 1,906, MOTA 0.875
#:   against 0.866, IDF1 0.721 against 0.732).
TRACKING_PARAMS = PipelineParams(
    background=BackgroundParams(train_scans=150, adopt_fraction=0.1, min_return_fraction=0.03,
                                min_return_span=0.5),
    legs=LegParams(min_points=1, count_factor=4.0),
    pairing=PairingParams(max_pair_distance=0.9),
    tracker=TrackerParams(accel_noise=0.3, measurement_sigma=0.12, single_leg_sigma=0.3,
                          spawn_min_distance=0.7, confirm_hits=3, confirm_window=4,
                          max_misses=15, max_position_sigma=0.6, spawn_min_points=2,
                          relink_time=3.0, relink_max_jump=3.0, leg_offset_along=0.3,
                          leg_offset_across=0.22, max_seen_through=1, confirmed_first=True),
    leg_association=True,
    drop_shadows=True,
    sight_half_width=0.2,
)  # fmt: skip

#: `TRACKING_PARAMS` before the error analysis of ``benchmarks/tracking_errors.py`` (person
#: detections tracked as paired, every beam on its own, two points per leg): kept to compare.
TRACKING_PARAMS_PAIRED = PipelineParams(
    background=BackgroundParams(train_scans=150, adopt_fraction=0.1),
    pairing=PairingParams(max_pair_distance=0.9),
    tracker=TrackerParams(accel_noise=0.3, measurement_sigma=0.12, single_leg_sigma=0.3,
                          spawn_min_distance=0.7, confirm_hits=4, confirm_window=6,
                          max_position_sigma=0.6),
)  # fmt: skip


def scaled_noise(lidar: LidarSpec, factor: float) -> NoiseSpec:
    """The sensor's default noise with its Gaussian range noise and outliers scaled.

    ``GaussianRange(a, b)`` becomes ``GaussianRange(factor a, factor b)`` and the
    `BeamMixture` outlier weights (short, max-range, random) are multiplied by ``factor``
    (``z_hit`` takes the rest); the other stages (mixed pixels, dropout, quantisation, blind
    zone) are kept. ``factor = 0`` gives no noise at all (``NoiseSpec()``).

    Parameters
    ----------
    lidar : LidarSpec
        The sensor.
    factor : float
        Scale, >= 0.

    Examples
    --------
    >>> from sim.lidar_presets import lidar_preset
    >>> n = scaled_noise(lidar_preset("sick_tim571"), 2.0)
    >>> [s.a for s in n.stages if isinstance(s, GaussianRange)]
    [0.04]
    """
    if not isinstance(lidar, LidarSpec):
        raise TypeError(f"lidar must be a LidarSpec, got {type(lidar).__name__}")
    if isinstance(factor, bool) or not isinstance(factor, int | float) or not (
        math.isfinite(factor) and factor >= 0
    ):
        raise ValueError(f"factor must be a finite number >= 0, got {factor!r}")
    if factor == 0:
        return NoiseSpec()
    stages = []
    for s in lidar.noise.stages:
        if isinstance(s, GaussianRange):
            s = GaussianRange(factor * s.a, factor * s.b)
        elif isinstance(s, BeamMixture):
            out = factor * (s.z_short + s.z_max + s.z_rand)
            if out >= 1:
                raise ValueError(f"factor {factor} leaves no beam unhurt (outliers {out:.3f})")
            s = BeamMixture(1.0 - out, factor * s.z_short, factor * s.z_max,
                            factor * s.z_rand, lambda_short=s.lambda_short)  # fmt: skip
        stages.append(s)
    return NoiseSpec(tuple(stages), legacy=lidar.noise.legacy)


# -- ground truth at a time ---------------------------------------------------------------------


def interpolate_people(a: PeopleState, b: PeopleState, t: float) -> PeopleState:
    """The people at time ``t`` between two states (linear between ``a.time`` and ``b.time``).

    People in both states get linearly interpolated centres, velocities, legs and (wrapped)
    headings; the rest (behaviour, group, standing) and the people in only one state come from
    the state nearer in time.

    Parameters
    ----------
    a, b : PeopleState
        The states before and after ``t`` (``a.time <= b.time``).
    t : float
        Seconds; clipped to ``[a.time, b.time]``.

    Examples
    --------
    >>> one = lambda t, x: PeopleState(t, [4], [[x, 0.0]], [[1.0, 0.0]], [0.0],
    ...                                [[[x, 0.1, 0.05], [x, -0.1, 0.05]]], [0], [4], [False])
    >>> interpolate_people(one(0.0, 1.0), one(0.01, 1.01), 0.0025).centre.round(6).tolist()
    [[1.0025, 0.0]]
    """
    span = b.time - a.time
    s = 0.0 if span <= 0 else min(max((float(t) - a.time) / span, 0.0), 1.0)
    near, other = (a, b) if s < 0.5 else (b, a)
    common, ia, ib = np.intersect1d(a.ids, b.ids, assume_unique=True, return_indices=True)
    alone = np.flatnonzero(~np.isin(near.ids, other.ids))
    jn = ia if near is a else ib

    def lerp(name: str) -> np.ndarray:
        x, y = getattr(a, name)[ia], getattr(b, name)[ib]
        return np.concatenate((x + s * (y - x), getattr(near, name)[alone]))

    heading = a.heading[ia] + s * wrap_angle(b.heading[ib] - a.heading[ia])
    rows = np.concatenate((jn, alone))
    ids = np.concatenate((common, near.ids[alone]))
    order = np.argsort(ids, kind="stable")
    return PeopleState(
        float(t) if span > 0 else a.time,
        ids[order],
        lerp("centre")[order],
        lerp("velocity")[order],
        wrap_angle(np.concatenate((heading, near.heading[alone])))[order],
        lerp("legs")[order],
        near.behaviour[rows][order],
        near.group[rows][order],
        near.standing[rows][order],
    )


def _state_at(states, t: float) -> PeopleState:
    """People at ``t`` from a time-ordered sequence of states (clamped at its ends)."""
    times = [s.time for s in states]
    j = int(np.searchsorted(times, t, side="right"))
    if j <= 0:
        return states[0]
    if j >= len(states):
        return states[-1]
    return interpolate_people(states[j - 1], states[j], t)


# -- frames -------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class FrameTable:
    """Rows of several columns grouped by frame (ragged). Arrays are read-only.

    Frame ``f`` is rows ``offsets[f]:offsets[f + 1]`` of every column.

    Parameters
    ----------
    offsets : numpy.ndarray, shape (F + 1,) int64
        Row offsets of the frames (``offsets[0] == 0``).
    columns : Mapping[str, numpy.ndarray]
        Each column has one row per table row: shape ``(offsets[-1], ...)``.

    Examples
    --------
    >>> t = FrameTable.build([{"id": [1, 2]}, {"id": [3]}], {"id": ((), np.int64)})
    >>> len(t), t.counts.tolist(), t.frame(1)["id"].tolist()
    (2, [2, 1], [3])
    """

    offsets: np.ndarray
    columns: Mapping[str, np.ndarray]

    def __post_init__(self) -> None:
        off = np.array(self.offsets, dtype=np.int64)
        if off.ndim != 1 or off.size < 1 or off[0] != 0 or np.any(np.diff(off) < 0):
            raise ValueError("offsets must be a non-decreasing (F + 1,) array starting at 0")
        off.flags.writeable = False
        cols = {}
        for k, v in self.columns.items():
            a = np.array(v)
            if a.shape[:1] != (off[-1],):
                raise ValueError(f"column {k!r} must have {off[-1]} rows, got {a.shape}")
            a.flags.writeable = False
            cols[k] = a
        object.__setattr__(self, "offsets", off)
        object.__setattr__(self, "columns", MappingProxyType(cols))

    @classmethod
    def build(cls, frames, layout: Mapping[str, tuple[tuple, type]]) -> FrameTable:
        """Stack per-frame dicts of arrays; ``layout[name] = (row shape, dtype)``."""
        frames = list(frames)
        counts = [len(np.asarray(f[next(iter(layout))])) if layout else 0 for f in frames]
        off = np.concatenate(([0], np.cumsum(counts, dtype=np.int64)))
        cols = {}
        for name, (tail, dtype) in layout.items():
            parts = [np.asarray(f[name], dtype=dtype).reshape(-1, *tail) for f in frames]
            cols[name] = np.concatenate(parts) if parts else np.zeros((0, *tail), dtype)
        return cls(off, cols)

    def __len__(self) -> int:
        return int(self.offsets.size - 1)

    @property
    def counts(self) -> np.ndarray:
        """Rows per frame, shape (F,)."""
        return np.diff(self.offsets)

    @property
    def frame_index(self) -> np.ndarray:
        """Frame of each row, shape (R,)."""
        return np.repeat(np.arange(len(self)), self.counts)

    def frame(self, f: int) -> dict[str, np.ndarray]:
        """The rows of frame ``f``, by column."""
        n = len(self)
        if not -n <= int(f) < n:
            raise IndexError(f"frame {f} out of range for {n} frames")
        f = int(f) % n
        lo, hi = self.offsets[f], self.offsets[f + 1]
        return {k: v[lo:hi] for k, v in self.columns.items()}

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


_TRUTH_LAYOUT = {"id": ((), np.int64), "centre": ((2,), np.float64),
                 "legs": ((2, 2), np.float64), "leg_beams": ((2,), np.int64),
                 "status": ((), np.int8), "in_view": ((), np.bool_)}  # fmt: skip
_LEG_LAYOUT = {"position": ((2,), np.float64), "score": ((), np.float64)}
_PEOPLE_LAYOUT = {"position": ((2,), np.float64), "score": ((), np.float64),
                  "n_legs": ((), np.int64)}  # fmt: skip
_TRACK_LAYOUT = {"id": ((), np.int64), "position": ((2,), np.float64),
                 "velocity": ((2,), np.float64)}  # fmt: skip


# -- the report ---------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class TrackingReport:
    """People tracking scored against the truth (see the module docstring).

    Parameters
    ----------
    world, sensor : str
        World and sensor names.
    moving : bool
        Whether the sensor moved (map mask and odometry frame) or stood still.
    threshold : float
        Match distance of CLEAR MOT, metres.
    max_occlusion : float
        Longest short occlusion kept in the ``"coast"`` ground truth, seconds.
    n_scans : int
        Scans in the run; the first ``n_scans - len(stamps)`` trained the background.
    scan_time : float
        Time between scans, seconds.
    stamps : numpy.ndarray, shape (F,)
        Stamps of the scored scans, seconds.
    truth_times : numpy.ndarray, shape (F,)
        Times their truth was taken at (the middle beams), seconds.
    sensor_poses : numpy.ndarray, shape (F, 3)
        Sensor pose in the world at the middle beam.
    truth : FrameTable
        Everybody present: ``id``, ``centre`` (2,), ``legs`` (2, 2) centres, ``leg_beams``
        (2,) measured beams per leg, ``status`` (`VISIBLE`, `OCCLUDED`, `HIDDEN`,
        `OUT_OF_VIEW`), ``in_view`` (within the field of view and range, or seen). World
        frame, metres.
    legs : FrameTable
        Leg detections: ``position`` (2,) (world), ``score``.
    people : FrameTable
        Person detections: ``position`` (2,) (world), ``score``, ``n_legs``.
    tracks : FrameTable
        Confirmed tracks: ``id``, ``position`` (2,) (world), ``velocity`` (2,) (world, m/s).
    mot : Mapping[str, MotMetrics]
        CLEAR MOT per ground-truth variant (`GROUND_TRUTHS`).
    short_switches : Mapping[str, int]
        Per variant, the identity switches of people who were in that ground truth within
        ``max_occlusion`` seconds before: identity lost while the person was seen or briefly
        occluded, not a new track after a long occlusion (py-motmetrics' ``max_switch_time``
        of ``max_occlusion / scan_time`` scans).
    leg_detection, person_detection : Mapping[float, DetectionMetrics]
        Detection figures at 0.3 m and 0.5 m.
    occlusion : Mapping[str, float]
        ``fully_occluded`` and ``one_leg`` (fractions of person-scans within each person's
        first-to-last visible span), ``visible_people`` and ``people_in_view`` (means per
        scored scan; in view: any status but `OUT_OF_VIEW`).
    pipeline_seconds : float
        Wall-clock time spent in ``StationaryPipeline.update`` over all scans, seconds.
    area : tuple of float or None
        The scored area ``(x0, y0, x1, y1)``, world frame, metres (``None``: everywhere);
        see `score_tracking`.
    oracle_legs : float or None
        The noise of the true legs that replaced the leg detector, metres (``None``: the
        pipeline's own detector); see `score_tracking`.
    """

    world: str
    sensor: str
    moving: bool
    threshold: float
    max_occlusion: float
    n_scans: int
    scan_time: float
    stamps: np.ndarray
    truth_times: np.ndarray
    sensor_poses: np.ndarray
    truth: FrameTable
    legs: FrameTable
    people: FrameTable
    tracks: FrameTable
    mot: Mapping[str, MotMetrics]
    short_switches: Mapping[str, int]
    leg_detection: Mapping[float, DetectionMetrics]
    person_detection: Mapping[float, DetectionMetrics]
    occlusion: Mapping[str, float]
    pipeline_seconds: float
    area: tuple[float, float, float, float] | None = None
    oracle_legs: float | None = None

    @property
    def n_frames(self) -> int:
        """Scored scans F."""
        return int(self.stamps.size)

    @property
    def duration(self) -> float:
        """Simulated time scored, seconds (F scan periods)."""
        return self.n_frames * self.scan_time

    @property
    def pipeline_rate(self) -> float:
        """Scans per second of ``StationaryPipeline.update`` (all scans, training included)."""
        return self.n_scans / self.pipeline_seconds if self.pipeline_seconds > 0 else math.nan

    def switches_per_5min(self, variant: str = "coast", *, short: bool = False) -> float:
        """Identity switches per 5 simulated minutes scored (``short``: `short_switches`)."""
        m = self._metrics(variant)
        n = self.short_switches[variant] if short else m.num_switches
        return n * 300.0 / self.duration if self.duration > 0 else math.nan

    def _metrics(self, variant: str) -> MotMetrics:
        if variant not in self.mot:
            raise ValueError(f"variant must be one of {tuple(self.mot)}, got {variant!r}")
        return self.mot[variant]

    def evaluate(self, variant: str = "coast", *, max_range: float = math.inf,
                 min_beams: int = 1) -> MotMetrics:
        """CLEAR MOT of the stored frames for a stricter ground truth.

        Parameters
        ----------
        variant : str
            A ground-truth variant (`GROUND_TRUTHS`).
        max_range : float
            Radius of a region of interest round the sensor, metres, > 0: people farther
            away are don't care and tracks farther than ``max_range + threshold`` are left
            out (``inf``: everything).
        min_beams : int
            A person is `VISIBLE` in a scan when their legs returned at least this many
            measured beams together (>= 1; 1 is the ground truth of `mot`); the short
            occlusions are then found again.

        Examples
        --------
        ``report.evaluate(max_range=8.0)``, ``report.evaluate("visible", min_beams=3)``.
        """
        if variant not in GROUND_TRUTHS:
            raise ValueError(f"variant must be one of {GROUND_TRUTHS}, got {variant!r}")
        if isinstance(max_range, bool) or not isinstance(max_range, int | float) or not (
                max_range > 0):
            raise ValueError(f"max_range must be a number > 0 metres, got {max_range!r}")
        if isinstance(min_beams, bool) or not isinstance(min_beams, int | np.integer) or (
                min_beams < 1):
            raise ValueError(f"min_beams must be an int >= 1, got {min_beams!r}")
        truth, tracks = self.truth, self.tracks
        if math.isinf(max_range) and min_beams == 1:
            return _mot(truth, tracks, variant, self.threshold)
        in_view = truth["in_view"]
        status = truth["status"]
        if min_beams != 1:
            seen = truth["leg_beams"].sum(axis=1) >= min_beams
            status = np.where(seen, VISIBLE, np.where(in_view, HIDDEN, OUT_OF_VIEW))
            status = _coast(FrameTable(truth.offsets, {"id": truth["id"],
                                                       "status": status.astype(np.int8)}),
                            self.truth_times, self.max_occlusion)  # fmt: skip
            if self.area is not None:
                status = _outside_hidden(truth["centre"], status, self.area)
        if math.isfinite(max_range):
            fi = truth.frame_index
            far = _distance(truth["centre"], self.sensor_poses[fi]) > max_range
            status = np.where(far & (status != OUT_OF_VIEW), HIDDEN, status)
            ti = tracks.frame_index
            near = _distance(tracks["position"], self.sensor_poses[ti]) <= (
                max_range + self.threshold)
            tracks = _keep_rows(tracks, near)
        truth = FrameTable(truth.offsets, dict(truth.columns) | {"status": status.astype(np.int8)})
        return _mot(truth, tracks, variant, self.threshold)

    def track_histories(self, min_points: int = 2) -> dict[int, np.ndarray]:
        """Each confirmed track's world positions in time order, ``{id: (T, 2)}``."""
        return _histories(self.tracks["id"], self.tracks["position"], min_points)

    def truth_histories(self, statuses=(VISIBLE, OCCLUDED), min_points: int = 2
                        ) -> dict[int, np.ndarray]:
        """Each person's true centres in the scored scans with one of ``statuses``."""
        keep = np.isin(self.truth["status"], np.asarray(statuses))
        return _histories(self.truth["id"][keep], self.truth["centre"][keep], min_points)

    def format_table(self) -> str:
        """The figures as aligned text: MOT per ground truth, detection AP, occlusion, speed."""
        occ = self.occlusion
        head = (
            f"people tracking in {self.world!r} ({self.sensor}, "
            f"{'moving sensor, map mask, odometry frame' if self.moving else 'stationary sensor'}"
            f"): {self.n_frames} of {self.n_scans} scans scored over {self.duration:.1f} s; "
            f"{occ['people_in_view']:.1f} people in view, {occ['visible_people']:.1f} visible "
            f"per scan; match within {self.threshold:g} m"
            + ("" if self.oracle_legs is None else
               f"; true legs (noise {self.oracle_legs:g} m) instead of the leg detector")
        )  # fmt: skip
        gap = f"IDsw gap<={self.max_occlusion:g}s"
        cols = [("truth", "<"), ("MOTA", ">"), ("MOTP m", ">"), ("IDF1", ">"), ("IDsw", ">"),
                ("/5min", ">"), (gap, ">"), ("/5min", ">"), ("frag", ">"), ("MT/PT/ML", ">"),
                ("prec", ">"), ("recall", ">"), ("FP", ">"), ("miss", ">"), ("objects", ">")]
        rows = []
        for name, m in self.mot.items():
            rows.append([name, _f(m.mota), _f(m.motp), _f(m.idf1), str(m.num_switches),
                         _f(self.switches_per_5min(name), 1), str(self.short_switches[name]),
                         _f(self.switches_per_5min(name, short=True), 1),
                         str(m.num_fragmentations),
                         f"{m.mostly_tracked}/{m.partially_tracked}/{m.mostly_lost}",
                         _f(m.precision), _f(m.recall), str(m.num_false_positives),
                         str(m.num_misses), str(m.num_objects)])  # fmt: skip
        out = [head, *_table(cols, rows), ""]
        dcols = [("detection", "<")]
        for t in self.leg_detection:
            dcols += [(f"AP@{t:g}", ">"), (f"prec@{t:g}", ">"), (f"rec@{t:g}", ">")]
        dcols += [("err m", ">"), ("truth", ">"), ("found", ">")]
        drows = []
        for name, d in (("legs", self.leg_detection), ("people", self.person_detection)):
            row = [name]
            for m in d.values():
                row += [_f(m.average_precision), _f(m.precision), _f(m.recall)]
            first = next(iter(d.values()))
            row += [_f(first.mean_error), str(first.n_ground_truth), str(first.n_detections)]
            drows.append(row)
        out += _table(dcols, drows)
        out.append(
            f"occlusion: {100 * occ['fully_occluded']:.1f}% of person-scans fully occluded, "
            f"{100 * occ['one_leg']:.1f}% with one leg hidden (within each person's first to "
            f"last visible scan)"
        )
        out.append(f"pipeline: {self.pipeline_rate:.0f} scans/s "
                   f"({1e3 / self.pipeline_rate:.2f} ms/scan)" if self.pipeline_seconds > 0
                   else "pipeline: not timed")  # fmt: skip
        out.append(
            f"(coast: visible people and occlusions of at most {self.max_occlusion:g} s between "
            "two visible scans; visible: people with a measured leg beam; others in view are "
            f"don't care; {gap}: switches of people in the ground truth within "
            f"{self.max_occlusion:g} s before)"
        )
        return "\n".join(out)


def _f(v: float, digits: int = 3) -> str:
    return "nan" if not math.isfinite(v) else f"{v:.{digits}f}"


def _table(cols, rows) -> list[str]:
    widths = [max([len(h)] + [len(r[k]) for r in rows]) for k, (h, _) in enumerate(cols)]

    def fmt(cells):
        return "  ".join(f"{c:{a}{w}}" for c, (_, a), w in zip(cells, cols, widths,
                                                                 strict=True)).rstrip()

    return [fmt([h for h, _ in cols]), "  ".join("-" * w for w in widths),
            *(fmt(r) for r in rows)]


def _distance(points: np.ndarray, poses: np.ndarray) -> np.ndarray:
    return np.hypot(points[:, 0] - poses[:, 0], points[:, 1] - poses[:, 1])


def _histories(ids: np.ndarray, positions: np.ndarray, min_points: int) -> dict[int, np.ndarray]:
    order = np.argsort(ids, kind="stable")
    ids, positions = ids[order], positions[order]
    cuts = np.flatnonzero(np.diff(ids)) + 1
    out = {}
    for grp_ids, grp in zip(np.split(ids, cuts), np.split(positions, cuts), strict=True):
        if grp_ids.size >= min_points:
            out[int(grp_ids[0])] = grp
    return out


# -- the scorer ---------------------------------------------------------------------------------


def _takes_end_pose(tracker) -> bool:
    """Whether ``tracker.update`` takes a sweep's ``end_pose`` (and deskews with it)."""
    try:
        return "end_pose" in inspect.signature(tracker.update).parameters
    except (TypeError, ValueError):  # no signature to read (e.g. a builtin)
        return False


class _LocalisedMask:
    """A `MapStaticMask` given odometry-frame poses, carried into the map by a correction."""

    def __init__(self, mask: MapStaticMask) -> None:
        self.mask = mask
        self.world_from_odom = Pose2D()

    def __call__(self, scan: Scan, pose) -> np.ndarray:
        """``pose``: the sensor's odometry pose, or the (N, 3) odometry poses of the beams."""
        c = self.world_from_odom
        if isinstance(pose, Pose2D):
            return self.mask(scan, c @ pose)
        beams = np.column_stack((c.transform(pose[:, :2]), pose[:, 2] + c.theta))
        return self.mask(scan, beams)


class _OracleLegs:
    """A leg detector that knows the truth: every leg with a measured beam, at its centre.

    ``sigma``: standard deviation of the Gaussian noise added to each coordinate, metres
    (drawn from a generator seeded with 0, so that a run is reproducible). The scorer sets
    ``truth`` (the scan's beam truth, the people at its middle beam and the transform from
    the world into the pipeline's frame) before each scan.
    """

    def __init__(self, sigma: float) -> None:
        self.sigma = sigma
        self.rng = np.random.default_rng(0)
        self.truth = None

    def __call__(self, clusters, scan: Scan, pose: Pose2D) -> LegDetections:
        truth, people, from_world = self.truth
        beams = leg_visibility(truth, people.ids, measured=True)
        seen = beams > 0
        centres = people.legs[:, :, :2][seen]
        if centres.shape[0] == 0:
            return LegDetections.empty()
        z = from_world.transform(centres)
        if self.sigma > 0:
            z = z + self.rng.normal(0.0, self.sigma, z.shape)
        return LegDetections.from_positions(z, n_points=beams[seen].astype(np.int64))


class _Scorer:
    """Runs the pipeline scan by scan and keeps what scoring needs."""

    def __init__(self, *, world: str, sensor: str, params: PipelineParams | None,
                 threshold: float, max_occlusion: float, mask: MapStaticMask | None,
                 tracker=None, area: tuple[float, float, float, float] | None = None,
                 oracle_legs: float | None = None) -> None:
        self.world, self.sensor = world, sensor
        self.area = area
        self.threshold, self.max_occlusion = threshold, max_occlusion
        self.mask = None if mask is None else _LocalisedMask(mask)
        self.oracle = None if oracle_legs is None else _OracleLegs(oracle_legs)
        # A user's tracker replaces the pipeline; it gets no map mask (see score_tracking).
        self.pipe = tracker if tracker is not None else StationaryPipeline(
            TRACKING_PARAMS if params is None else params, static_mask=self.mask,
            leg_detector=self.oracle)  # fmt: skip
        self.deskews = _takes_end_pose(self.pipe)  # read the signature once, not per scan
        self.n_scans = 0
        self.scan_time = math.nan
        self.seconds = 0.0
        self.stamps: list[float] = []
        self.times: list[float] = []
        self.poses: list[np.ndarray] = []
        self.frames: dict[str, list[dict]] = {"truth": [], "legs": [], "people": [], "tracks": []}

    def add(self, scan: Scan, truth: BeamTruth, people: PeopleState,
            odometry: Pose2D | None = None, sweep: tuple[Pose2D, Pose2D] | None = None
            ) -> PipelineOutput:
        """Process one scan; ``people`` at the middle beam.

        ``odometry``: the sensor's odometry pose at the middle beam; ``sweep``: at the first
        and the last beam (the pipeline deskews the scan with them).
        """
        mid = (len(scan) - 1) // 2
        sensor = Pose2D.from_array(truth.sensor_pose[mid])
        if self.mask is not None:
            if odometry is None:
                raise ValueError("a moving sensor needs the odometry pose of every scan")
            to_world = sensor @ odometry.inverse()
            self.mask.world_from_odom = to_world
        else:
            to_world = sensor
        if self.oracle is not None:
            self.oracle.truth = (truth, people, to_world.inverse())
        t0 = time.perf_counter()
        if self.mask is None:
            out = self.pipe.update(scan)
        elif sweep is not None and self.deskews:
            out = self.pipe.update(scan, sweep[0], end_pose=sweep[1])
        else:
            out = self.pipe.update(scan, odometry)
        self.seconds += time.perf_counter() - t0
        if not isinstance(out, PipelineOutput):
            out = _tracker_output(out, scan, self.n_scans)
        self.n_scans += 1
        self.scan_time = scan.scan_time if scan.scan_time > 0 else self.scan_time
        if not out.trained:
            return out
        self.stamps.append(scan.stamp)
        self.times.append(float(truth.beam_time[mid]))
        self.poses.append(sensor.as_array())
        self.frames["truth"].append(self._truth(scan, truth, people, sensor))
        self.frames["legs"].append({"position": to_world.transform(out.legs.positions)
                                    if len(out.legs) else np.zeros((0, 2)),
                                    "score": out.legs.scores})  # fmt: skip
        self.frames["people"].append({"position": to_world.transform(out.people.positions)
                                      if len(out.people) else np.zeros((0, 2)),
                                      "score": out.people.scores,
                                      "n_legs": out.people.n_legs})  # fmt: skip
        conf = out.confirmed
        pos = np.array([t.position for t in conf]).reshape(-1, 2)
        vel = np.array([t.velocity for t in conf]).reshape(-1, 2)
        self.frames["tracks"].append({
            "id": [t.id for t in conf],
            "position": to_world.transform(pos) if len(conf) else pos,
            "velocity": vel @ to_world.rotation().T,
        })
        return out

    @staticmethod
    def _truth(scan: Scan, truth: BeamTruth, people: PeopleState, sensor: Pose2D) -> dict:
        beams = leg_visibility(truth, people.ids, measured=True)
        rel = sensor.inverse().transform(people.centre) if len(people) else np.zeros((0, 2))
        r = np.hypot(rel[:, 0], rel[:, 1])
        bearing = np.arctan2(rel[:, 1], rel[:, 0])
        in_view = ((r >= scan.range_min) & (r <= scan.range_max)
                   & (bearing >= scan.angle_min) & (bearing <= scan.angle_max))  # fmt: skip
        seen = beams.sum(axis=1) > 0
        status = np.where(seen, VISIBLE, np.where(in_view, HIDDEN, OUT_OF_VIEW))
        return {"id": people.ids, "centre": people.centre, "legs": people.legs[:, :, :2],
                "leg_beams": beams, "status": status, "in_view": in_view | seen}

    def report(self) -> TrackingReport:
        truth = FrameTable.build(self.frames["truth"], _TRUTH_LAYOUT)
        stamps = np.array(self.stamps)
        status = _coast(truth, np.array(self.times), self.max_occlusion)
        legs = FrameTable.build(self.frames["legs"], _LEG_LAYOUT)
        people = FrameTable.build(self.frames["people"], _PEOPLE_LAYOUT)
        tracks = FrameTable.build(self.frames["tracks"], _TRACK_LAYOUT)
        if self.area is not None:
            # Outside the scored area: people are don't care, far tracks and detections out.
            status = _outside_hidden(truth["centre"], status, self.area)
            tracks = _keep_rows(tracks, _within(tracks["position"], self.area, self.threshold))
            legs = _keep_rows(legs, _within(legs["position"], self.area, 0.5))
            people = _keep_rows(people, _within(people["position"], self.area, 0.5))
        truth = FrameTable(truth.offsets, dict(truth.columns) | {"status": status})
        mot = {name: _mot(truth, tracks, name, self.threshold) for name in GROUND_TRUTHS}
        gap = round(self.max_occlusion / self.scan_time) if self.scan_time > 0 else 0
        short = {name: _mot(truth, tracks, name, self.threshold, gap).num_switches
                 for name in GROUND_TRUTHS}  # fmt: skip
        leg_gt, person_gt = [], []
        for f in range(len(truth)):
            fr = truth.frame(f)
            # (people outside the area are HIDDEN: none of their legs is scored; nor, like
            # the detections, legs farther than 0.5 m outside it)
            gt = fr["legs"][(fr["leg_beams"] > 0) & (fr["status"] != HIDDEN)[:, None]]
            leg_gt.append(gt if self.area is None else gt[_within(gt, self.area, 0.5)])
            person_gt.append(fr["centre"][fr["status"] == VISIBLE])
        legs_d = detection_report(leg_gt, [legs.frame(f)["position"] for f in range(len(legs))],
                                  [legs.frame(f)["score"] for f in range(len(legs))])
        people_d = detection_report(
            person_gt, [people.frame(f)["position"] for f in range(len(people))],
            [people.frame(f)["score"] for f in range(len(people))])
        return TrackingReport(
            world=self.world, sensor=self.sensor, moving=self.mask is not None,
            threshold=self.threshold, max_occlusion=self.max_occlusion, n_scans=self.n_scans,
            scan_time=self.scan_time, stamps=_ro(stamps), truth_times=_ro(np.array(self.times)),
            sensor_poses=_ro(np.array(self.poses).reshape(-1, 3)), truth=truth, legs=legs,
            people=people, tracks=tracks, mot=MappingProxyType(mot),
            short_switches=MappingProxyType(short),
            leg_detection=MappingProxyType(legs_d), person_detection=MappingProxyType(people_d),
            occlusion=MappingProxyType(_occlusion(truth)), pipeline_seconds=self.seconds,
            area=self.area, oracle_legs=None if self.oracle is None else self.oracle.sigma,
        )  # fmt: skip


@dataclass(frozen=True, slots=True, eq=False)
class _Detections:
    """No detections: what a user's tracker reports besides its tracks."""

    positions: np.ndarray
    scores: np.ndarray
    n_legs: np.ndarray

    def __len__(self) -> int:
        return int(self.positions.shape[0])


@dataclass(frozen=True, slots=True, eq=False)
class _Track:
    id: int
    position: np.ndarray
    velocity: np.ndarray


@dataclass(frozen=True, slots=True, eq=False)
class _TrackerOutput:
    """A user tracker's result for one scan, in the shape `_Scorer.add` reads."""

    trained: bool
    legs: _Detections
    people: _Detections
    confirmed: tuple[_Track, ...]


def _tracker_output(result, scan: Scan, index: int) -> _TrackerOutput:
    """Check and normalise what a user's ``tracker.update`` returned for scan ``index``.

    Accepted: a sequence of tracks or an object with ``.tracks`` (and optionally
    ``.trained``, False while the tracker is still learning: the scan is then not scored).
    A track has an int ``id`` and a finite ``position`` (2,) in metres, optionally a finite
    ``velocity`` (2,) in m/s (zero when absent) and ``confirmed`` (only confirmed tracks are
    scored; True when absent). Ids must be distinct within a scan.
    """
    where = f"scan {index} (t = {scan.stamp:.3f} s)"
    trained = getattr(result, "trained", True)
    tracks = getattr(result, "tracks", result)
    if isinstance(tracks, str | bytes) or not hasattr(tracks, "__iter__"):
        raise TypeError(f"{where}: tracker.update must return a sequence of tracks (objects "
                        "with id and position) or an object with .tracks, got "
                        f"{type(result).__name__}")
    out = []
    for k, t in enumerate(tracks):
        if not getattr(t, "confirmed", True):
            continue
        tid = getattr(t, "id", None)
        if isinstance(tid, bool) or not isinstance(tid, int | np.integer):
            raise TypeError(f"{where}: track {k} must have an int id, got {tid!r} "
                            f"({type(t).__name__})")
        vectors = []
        for name in ("position", "velocity"):
            value = getattr(t, name, None)
            if value is None and name == "velocity":
                value = (0.0, 0.0)
            try:
                v = np.array(value, dtype=np.float64)
            except (TypeError, ValueError):
                v = None
            if v is None or v.shape != (2,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{where}: track {tid} {name} must be 2 finite numbers, got "
                                 f"{value!r}")
            vectors.append(v)
        out.append(_Track(int(tid), *vectors))
    ids = [t.id for t in out]
    if len(set(ids)) != len(ids):
        raise ValueError(f"{where}: track ids must be distinct within a scan, got {ids}")
    none = _Detections(np.zeros((0, 2)), np.zeros(0), np.zeros(0, dtype=np.int64))
    return _TrackerOutput(bool(trained), none, none, tuple(out))


def _ro(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _coast(truth: FrameTable, times: np.ndarray, max_occlusion: float) -> np.ndarray:
    """Statuses with the short occlusions (between two visible scans) marked `OCCLUDED`."""
    status = truth["status"].copy()
    frame = truth.frame_index
    order = np.lexsort((frame, truth["id"]))
    ids = truth["id"][order]
    cuts = np.flatnonzero(np.diff(ids)) + 1
    for rows in np.split(order, cuts):
        vis = np.flatnonzero(status[rows] == VISIBLE)
        if vis.size < 2:
            continue
        for a, b in zip(vis[:-1].tolist(), vis[1:].tolist(), strict=True):
            if b - a > 1 and times[frame[rows[b]]] - times[frame[rows[a]]] <= max_occlusion:
                status[rows[a + 1 : b]] = OCCLUDED
    return status


def _mot(truth: FrameTable, tracks: FrameTable, variant: str, threshold: float,
         max_switch_time: float = math.inf) -> MotMetrics:
    objects = (VISIBLE, OCCLUDED) if variant == "coast" else (VISIBLE,)
    acc = MotAccumulator(threshold, max_switch_time)
    for f in range(len(truth)):
        g, h = truth.frame(f), tracks.frame(f)
        st = g["status"]
        obj = np.isin(st, objects)
        care = obj | (st == OUT_OF_VIEW)
        hyp_keep = np.ones(h["id"].size, dtype=bool)
        if h["id"].size and (~care).any():
            cand = ~(st == OUT_OF_VIEW)
            pos = g["centre"][cand]
            d = np.hypot(pos[:, None, 0] - h["position"][None, :, 0],
                         pos[:, None, 1] - h["position"][None, :, 1])
            d[d > threshold] = np.nan
            rows, cols = assign_min_cost(d)
            ignored = ~obj[cand][rows]
            hyp_keep[cols[ignored]] = False
        acc.update(g["id"][obj], g["centre"][obj], h["id"][hyp_keep], h["position"][hyp_keep])
    return acc.metrics()


def _occlusion(truth: FrameTable) -> dict[str, float]:
    st = truth["status"]
    n_frames = max(len(truth), 1)
    out = {"visible_people": float(np.sum(st == VISIBLE)) / n_frames,
           "people_in_view": float(np.sum(st != OUT_OF_VIEW)) / n_frames}  # fmt: skip
    if st.size == 0:
        return out | {"fully_occluded": math.nan, "one_leg": math.nan}
    frame = truth.frame_index
    ids = truth["id"]
    vis = st == VISIBLE
    first = {}
    last = {}
    for i, f in zip(ids[vis].tolist(), frame[vis].tolist(), strict=True):
        first.setdefault(i, f)
        last[i] = f
    lo = np.array([first.get(i, -1) for i in ids.tolist()])
    hi = np.array([last.get(i, -2) for i in ids.tolist()])
    life = (frame >= lo) & (frame <= hi)
    n = max(int(life.sum()), 1)
    legs_seen = (truth["leg_beams"] > 0).sum(axis=1)
    return out | {"fully_occluded": float(np.sum(life & (legs_seen == 0))) / n,
                  "one_leg": float(np.sum(life & (legs_seen == 1))) / n}  # fmt: skip


# -- entry points -------------------------------------------------------------------------------


def _check(threshold, max_occlusion) -> tuple[float, float]:
    for name, v in (("threshold", threshold), ("max_occlusion", max_occlusion)):
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise TypeError(f"{name} must be a real number, got {v!r}")
    if not (math.isfinite(threshold) and threshold > 0):
        raise ValueError(f"threshold must be finite and > 0 metres, got {threshold}")
    if not max_occlusion >= 0:
        raise ValueError(f"max_occlusion must be >= 0 seconds, got {max_occlusion}")
    return float(threshold), float(max_occlusion)


def _check_tracker(tracker, params, oracle_legs) -> float | None:
    """Check a user's tracker against the other arguments; return ``oracle_legs`` checked."""
    oracle_legs = _check_oracle(oracle_legs)
    if tracker is not None:
        if params is not None:
            raise ValueError("give params (for the pipeline) or tracker, not both")
        if oracle_legs is not None:
            raise ValueError("oracle_legs replaces the pipeline's leg detector; a tracker "
                             "of your own has none")  # fmt: skip
        if not callable(getattr(tracker, "update", None)):
            raise TypeError(f"tracker must have an update(scan) method, got "
                            f"{type(tracker).__name__}")
    return oracle_legs


def _check_oracle(sigma) -> float | None:
    if sigma is None:
        return None
    if isinstance(sigma, bool) or not isinstance(sigma, int | float):
        raise TypeError(f"oracle_legs must be a real number or None, got {sigma!r}")
    if not (math.isfinite(sigma) and sigma >= 0):
        raise ValueError(f"oracle_legs must be a noise sigma >= 0 metres, got {sigma}")
    return float(sigma)


def _within(points: np.ndarray, area, grow: float) -> np.ndarray:
    """Rows of ``points`` (K, 2) within ``area`` (x0, y0, x1, y1) grown by ``grow`` metres."""
    x0, y0, x1, y1 = area
    return ((points[:, 0] >= x0 - grow) & (points[:, 0] <= x1 + grow)
            & (points[:, 1] >= y0 - grow) & (points[:, 1] <= y1 + grow))  # fmt: skip


def _outside_hidden(centre: np.ndarray, status: np.ndarray, area) -> np.ndarray:
    """``status`` with the people outside ``area`` (and not `OUT_OF_VIEW`) `HIDDEN`."""
    out = ~_within(centre, area, 0.0) & (status != OUT_OF_VIEW)
    return np.where(out, HIDDEN, status).astype(np.int8)


def _keep_rows(table: FrameTable, keep: np.ndarray) -> FrameTable:
    """The rows of ``table`` where ``keep``, frame by frame."""
    counts = np.bincount(table.frame_index[keep], minlength=len(table))
    return FrameTable(np.concatenate(([0], np.cumsum(counts))),
                      {k: v[keep] for k, v in table.columns.items()})


def _scored_area(area, world: Callable[[], worlds.WorldSpec]):
    """``area`` checked: ``None``, ``"walls"`` (the bounds of ``world()``'s walls) or a box."""
    if area is None:
        return None
    if isinstance(area, str):
        if area != "walls":
            raise ValueError(f"area must be None, 'walls' or (x0, y0, x1, y1), got {area!r}")
        return tuple(float(v) for v in world().geometry().bounds)
    try:
        box = tuple(float(v) for v in area)
    except (TypeError, ValueError):
        raise ValueError(f"area must be None, 'walls' or (x0, y0, x1, y1), got {area!r}") from None
    if len(box) != 4 or not all(map(math.isfinite, box)) or not (
            box[0] < box[2] and box[1] < box[3]):
        raise ValueError(f"area must be (x0, y0, x1, y1) with x0 < x1 and y0 < y1 metres, "
                         f"got {area!r}")  # fmt: skip
    return box


def _map_mask(spec: worlds.WorldSpec) -> MapStaticMask:
    return MapStaticMask(map_from_world(spec).segments)


def _world_of(recording: Recording, spec) -> worlds.WorldSpec:
    if spec is not None:
        if not isinstance(spec, worlds.WorldSpec):
            raise TypeError(f"spec must be a worlds.WorldSpec or None, got {type(spec).__name__}")
        return spec
    text = recording.metadata.get("world_yaml")
    if not isinstance(text, str):
        raise ValueError("spec is None and the recording's metadata has no world_yaml")
    return worlds.loads(text, source="<recording world_yaml>",
                        name=recording.metadata.get("world_name"))  # fmt: skip


def score_tracking(recording: Recording, *, params: PipelineParams | None = None,
                   threshold: float = 0.75, moving: bool | None = None,
                   max_occlusion: float = 1.0,
                   spec: worlds.WorldSpec | None = None, tracker=None,
                   area="walls", oracle_legs: float | None = None) -> TrackingReport:
    """Run the people pipeline over a recording's scans and score it against its people.

    Parameters
    ----------
    recording : Recording
        An episode with people (`sim.scenario.run` of a scenario with a ``crowd``).
    params : PipelineParams, optional
        The pipeline's parameters (`TRACKING_PARAMS` when omitted).
    threshold : float
        Largest distance of a matched track and person, metres (CLEAR MOT), > 0.
    moving : bool, optional
        Moving sensor: the world's map mask replaces the background model and tracking runs in
        the odometry frame (see the module docstring). False: a stationary sensor. By default,
        whether the sensor moved during the recording (by more than 1 mm or 1 mrad).
    max_occlusion : float
        Longest occlusion kept in the ``"coast"`` ground truth, seconds, >= 0.
    spec : worlds.WorldSpec, optional
        The world (for ``moving`` and ``area="walls"``); read from the recording's metadata
        when omitted.
    area : "walls", tuple of 4 float or None
        The scored area, ``(x0, y0, x1, y1)`` in the world frame, metres; ``"walls"``: the
        bounding box of the world's walls (the hall's floor); ``None``: everywhere. People
        outside it are don't care (as `HIDDEN`: a person walking outside, seen through an
        open door, is not in the hall), confirmed tracks farther than ``threshold`` outside it
        and leg and person detections farther than 0.5 m outside it are left out.
    tracker : object, optional
        A tracker to score instead of the pipeline (then ``params`` must be None), used
        as the pipeline is: ``tracker.update(scan)`` for a stationary sensor (tracks in the
        sensor frame), ``tracker.update(scan, pose)`` for a moving one (``pose``: the
        sensor's odometry pose at the middle beam; tracks in the odometry frame; no map
        mask is given), or ``tracker.update(scan, first, end_pose=last)`` when its
        ``update`` takes ``end_pose`` (the poses of the first and the last beam). It
        returns a `PipelineOutput`, a sequence of tracks or an object with ``.tracks``: a
        track has an int ``id``, a finite ``position`` (2,) in metres and optionally
        ``velocity`` (2,) in m/s and ``confirmed`` (only confirmed tracks are scored); an
        object with ``trained == False`` marks a scan it is still learning on (not
        scored). Trackers that return no `PipelineOutput` have no leg and person
        detections to score. The tracker is used in the state it is in.
    oracle_legs : float, optional
        Replace the pipeline's leg detector by the truth: every leg with a measured beam,
        at its true centre plus Gaussian noise of this standard deviation per coordinate
        (metres, >= 0; seeded, reproducible), with its measured beams as its point count.
        This scores the pairing and tracking alone: the gap to the figures with the
        detector is what detection costs. ``None``: the pipeline's detector.

    Returns
    -------
    TrackingReport

    Raises
    ------
    ValueError
        If the recording has no scans or no people (its scenario had no crowd), or
        ``threshold`` / ``max_occlusion`` are out of range.
    TypeError, ValueError
        When ``tracker.update`` returns anything else (the message names the scan); what
        the tracker raises is passed on.

    Examples
    --------
    ``print(score_tracking(run(TRACKING_SCENARIO)).format_table())``
    """
    if not isinstance(recording, Recording):
        raise TypeError(f"recording must be a sim.recording.Recording, got "
                        f"{type(recording).__name__}")  # fmt: skip
    threshold, max_occlusion = _check(threshold, max_occlusion)
    oracle_legs = _check_tracker(tracker, params, oracle_legs)
    if recording.num_scans == 0:
        raise ValueError("recording has no scans to score")
    meta = recording.metadata
    if recording.people["index"].size == 0 and meta.get("scenario", {}).get("crowd") is None:
        raise ValueError("recording has no people to track (its scenario has no crowd)")
    if moving is None:
        pose = recording.truth["sensor_pose"]
        moving = bool(np.ptp(pose[..., :2].reshape(-1, 2), axis=0).max() > 1e-3
                      or np.ptp(np.unwrap(pose[..., 2].reshape(-1))) > 1e-3)  # fmt: skip
    moving = bool(moving)
    sensor = meta.get("scenario", {}).get("sensor", {}).get("name", "?")
    mount, mask = Pose2D(), None
    if moving:
        world = _world_of(recording, spec)
        mount = Pose2D(*world.sensor_mount)
        mask = _map_mask(world)
    box = _scored_area(area, lambda: _world_of(recording, spec))
    scorer = _Scorer(world=str(meta.get("world_name", "?")), sensor=str(sensor), params=params,
                     threshold=threshold, max_occlusion=max_occlusion, mask=mask,
                     tracker=tracker, area=box, oracle_legs=oracle_legs)
    times = recording.times
    mid = (recording.beam_angles.size - 1) // 2
    for i in range(recording.num_scans):
        truth = recording.beam_truth(i)
        t = float(truth.beam_time[mid])
        j = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 1))
        a = recording.people_state(j)
        people = a if j + 1 >= times.size else interpolate_people(
            a, recording.people_state(j + 1), t)
        odom = sweep = None
        if moving:
            at = odometry_at(recording, [t, truth.beam_time[0], truth.beam_time[-1]])
            odom, first, last = (Pose2D.from_array(a) @ mount for a in at)
            sweep = (first, last)
        scorer.add(recording.scan(i), truth, people, odom, sweep)
    return scorer.report()


def score_scenario(scenario: Scenario, *, params: PipelineParams | None = None,
                   threshold: float = 0.75, moving: bool | None = None,
                   max_occlusion: float = 1.0, area="walls", oracle_legs: float | None = None,
                   tracker=None,
                   progress: Callable[[float], None] | None = None) -> TrackingReport:
    """Simulate a scenario and score the people pipeline on it as the scans come.

    The same as ``score_tracking(run(scenario), ...)`` without keeping the scans and their
    per-beam truth (a 30-minute run of 811-beam scans would hold more than a gigabyte).

    Parameters
    ----------
    scenario : Scenario
        What to simulate (with a ``crowd``).
    params, threshold, max_occlusion, area, oracle_legs, tracker
        As in `score_tracking`.
    moving : bool, optional
        As in `score_tracking`; by default ``not scenario.stationary``.
    progress : callable, optional
        Called after every physics step with the fraction done, in [0, 1].

    Returns
    -------
    TrackingReport
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    threshold, max_occlusion = _check(threshold, max_occlusion)
    oracle_legs = _check_tracker(tracker, params, oracle_legs)
    moving = (not scenario.stationary) if moving is None else bool(moving)
    sim = Simulation(scenario)
    if sim.crowd is None:
        raise ValueError("scenario has no crowd: there is nobody to track")
    scorer = _Scorer(world=sim.spec.name, sensor=sim.lidar.name, params=params,
                     threshold=threshold, max_occlusion=max_occlusion,
                     mask=_map_mask(sim.spec) if moving else None, oracle_legs=oracle_legs,
                     tracker=tracker, area=_scored_area(area, lambda: sim.spec))  # fmt: skip
    states: deque[PeopleState] = deque([sim.crowd.truth()], maxlen=64)
    every = max(1, round(scenario.physics_rate / scenario.odometry_rate))
    knots: deque[tuple[float, Pose2D]] = deque([(sim.time, sim.odometry.pose)], maxlen=16)
    steps = round(scenario.duration * scenario.physics_rate)
    mid = (sim.lidar.beams - 1) // 2
    pending: deque = deque()
    for k in range(1, steps + 1):
        pending.extend(sim.step())
        states.append(sim.crowd.truth())
        if k % every == 0:
            knots.append((sim.time, sim.odometry.pose))
        # As tf does, a scan waits for the odometry update after its last beam.
        while pending and (not moving or pending[0].truth.beam_time[-1] <= knots[-1][0]
                           or k == steps):
            scan, truth = pending[0].scan, pending[0].truth
            pending.popleft()
            t = float(truth.beam_time[mid])
            odom = sweep = None
            if moving:
                odom, first, last = (_odometry(knots, float(b)) @ sim.mount
                                     for b in (t, truth.beam_time[0], truth.beam_time[-1]))
                sweep = (first, last)
            scorer.add(scan, truth, _state_at(states, t), odom, sweep)
        if progress is not None:
            progress(k / steps)
    return scorer.report()


def _odometry(knots, t: float) -> Pose2D:
    """Odometry pose at ``t``, interpolated between updates (held after the last)."""
    times = [k[0] for k in knots]
    j = int(np.searchsorted(times, t, side="right"))
    if j <= 0:
        return knots[0][1]
    if j >= len(knots):
        return knots[-1][1]
    (ta, a), (tb, b) = knots[j - 1], knots[j]
    return a.interpolate(b, (t - ta) / (tb - ta) if tb > ta else 0.0)
