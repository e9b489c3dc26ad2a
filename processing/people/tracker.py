"""Multi-person tracker: constant-velocity Kalman filters, gating, Hungarian assignment.

Each person track is a Kalman filter on ``[x, y, vx, vy]`` with the constant-velocity model
and continuous white-noise acceleration of spectral density ``accel_noise`` (Bar-Shalom,
Li and Kirubarajan 2001, sec. 6.2.2): ``F = [[I, dt I], [0, I]]`` and
``Q = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]]``. A detection measures the position with
standard deviation ``measurement_sigma`` (two legs) or ``single_leg_sigma`` (one leg: the
person's centre is up to half a step away from the leg).

Per frame (`PeopleTracker.update`):

1. every track is predicted to the frame's stamp;
2. **gating**: a detection can go to a track when the squared Mahalanobis distance of its
   innovation, ``y^T S^-1 y`` with ``S = H P H^T + R``, is within the chi-square quantile of
   2 degrees of freedom at ``gate_probability``;
3. **assignment**: the Hungarian method (``scipy.optimize.linear_sum_assignment``) on the
   negative log-likelihood ``y^T S^-1 y + ln det S`` of the gated pairs, pairs outside the
   gate being forbidden;
4. assigned tracks are updated (Joseph form), and their two **leg sub-states** too: each
   leg is a position filter that moves with the person's velocity and a random walk of
   ``leg_speed_sigma``; the detection's legs go to the track's legs by the cheaper of the two
   ways to pair them (a 2x2 assignment), a single leg to the nearer one;
5. **confirmation** (M of N): a new track is confirmed when it has ``confirm_hits``
   detections within its first ``confirm_window`` frames, else it is deleted;
6. **deletion**: a confirmed track is deleted after more than ``max_misses`` frames in a row
   without a detection, or when the standard deviation of its position along its worst axis
   exceeds ``max_position_sigma``; with a line of sight (``sight``, `processing.people.sight`),
   any track is deleted once the scan has seen through its predicted position in more than
   ``max_seen_through`` frames since its last detection;
7. detections left over start new (tentative) tracks, unless they lie within
   ``spawn_min_distance`` of an existing track;
8. **relinking** (with ``relink_time > 0``): a track confirmed in this frame that lies
   within the gate of a recently deleted confirmed track's prediction takes that track's id
   (the person was lost for a moment, not replaced).

Tracks and detections are in one frame: the sensor frame for a stationary laser, an
odometry frame for a moving one (detections made with the sensor pose).

References
----------
Y. Bar-Shalom, X. R. Li and T. Kirubarajan, "Estimation with Applications to Tracking and
Navigation", Wiley, 2001. S. Blackman and R. Popoli, "Design and Analysis of Modern Tracking
Systems", Artech House, 1999 (gating, M-of-N confirmation). H. W. Kuhn, "The Hungarian
method for the assignment problem", Naval Research Logistics Quarterly 2, 1955.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from processing.people._checks import (
    check_bool,
    check_int,
    check_nonnegative,
    check_points,
    check_positive,
    check_range,
    check_stamp,
    readonly,
)
from processing.people.legs import LegDetections
from processing.people.pairing import PairingParams, PersonDetections, pair_legs
from processing.people.sight import SEEN_THROUGH

__all__ = ["PeopleTracker", "Track", "TrackerParams"]


@dataclass(frozen=True, slots=True)
class TrackerParams:
    """Parameters of the people tracker.

    Parameters
    ----------
    accel_noise : float
        Spectral density of the white-noise acceleration, m^2/s^3, > 0.
    measurement_sigma : float
        Position noise of a two-leg detection, metres, > 0.
    single_leg_sigma : float
        Position noise of a single-leg detection, metres, > 0.
    init_speed_sigma : float
        Standard deviation of a new track's speed per axis, m/s, > 0.
    gate_probability : float
        Probability mass of the chi-square (2 dof) gate, in (0, 1).
    confirm_hits, confirm_window : int
        M and N of the M-of-N confirmation (1 <= M <= N).
    max_misses : int
        A confirmed track is deleted after more than this many frames in a row without a
        detection, >= 0.
    max_position_sigma : float
        A track is deleted when its position standard deviation exceeds this, metres.
    spawn_min_distance : float
        No new track from a detection this close to an existing track, metres, >= 0.
    leg_sigma : float
        Position noise of one detected leg, metres, > 0.
    leg_speed_sigma : float
        Random-walk speed of a leg relative to its person, m/s, > 0.
    max_leg_sigma : float
        A leg sub-state whose standard deviation exceeds this is forgotten, metres.
    leg_offset_along : float
        Standard deviation of a leg's offset from its person's centre along the walking
        direction (half a step), metres, > 0; used by `PeopleTracker.update_legs`.
    leg_offset_across : float
        The same across the walking direction (half the hip spacing), metres, > 0.
    walking_speed : float
        Speed above which the offset is oriented by the track's velocity, m/s, > 0 (slower
        tracks use ``leg_offset_along`` in every direction).
    relink_time : float
        A newly confirmed track that continues a confirmed track deleted at most this long
        ago (within the gate of its prediction) takes the deleted track's id, seconds, >= 0
        (0: never; see `PeopleTracker` step 8).
    relink_max_jump : float or None
        A relinked track must also lie within this distance of the deleted track's
        constant-velocity prediction, metres, > 0 (``None``: the gate alone). After seconds
        of coasting the gate grows with the velocity's uncertainty to metres, wider than a
        person walks off a straight line in that time.
    max_seen_through : int or None
        With a line of sight (the ``sight`` argument of the updates), a track is deleted
        when, since its last detection, more than this many scans saw through its predicted
        position (`processing.people.sight.SEEN_THROUGH`: the person is not there; the
        negative evidence of Arras et al., ICRA 2008), >= 0; ``None``: not looked at.
    confirmed_first : bool
        In `PeopleTracker.update_legs`, assign the legs to the confirmed tracks first and
        only the legs left over to the tentative ones (a track being born beside a person
        cannot take that person's leg from its track).
    spawn_min_points : int
        In `PeopleTracker.update_legs`, only legs of at least this many points may start
        new tracks (>= 1); legs of fewer points only update tracks (a leg seen by a single
        beam is weak evidence: clutter, flicker and outliers look the same).

    Examples
    --------
    >>> TrackerParams().gate
    9.21034037197618
    >>> TrackerParams(confirm_hits=4, confirm_window=3)
    Traceback (most recent call last):
    ...
    ValueError: confirm_hits must be <= confirm_window=3, got 4
    """

    accel_noise: float = 1.0
    measurement_sigma: float = 0.08
    single_leg_sigma: float = 0.2
    init_speed_sigma: float = 1.0
    gate_probability: float = 0.99
    confirm_hits: int = 3
    confirm_window: int = 5
    max_misses: int = 10
    max_position_sigma: float = 1.0
    spawn_min_distance: float = 0.4
    leg_sigma: float = 0.03
    leg_speed_sigma: float = 1.0
    max_leg_sigma: float = 0.5
    leg_offset_along: float = 0.25
    leg_offset_across: float = 0.12
    walking_speed: float = 0.3
    spawn_min_points: int = 1
    relink_time: float = 0.0
    max_seen_through: int | None = None
    confirmed_first: bool = False
    relink_max_jump: float | None = None

    def __post_init__(self) -> None:
        for name in ("accel_noise", "measurement_sigma", "single_leg_sigma", "init_speed_sigma",
                     "max_position_sigma", "leg_sigma", "leg_speed_sigma", "max_leg_sigma",
                     "leg_offset_along", "leg_offset_across", "walking_speed"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))  # fmt: skip
        object.__setattr__(self, "gate_probability", check_range(
            self.gate_probability, "gate_probability", 0.0, 1.0, closed_high=False))  # fmt: skip
        m = check_int(self.confirm_hits, "confirm_hits", 1)
        n = check_int(self.confirm_window, "confirm_window", 1)
        if m > n:
            raise ValueError(f"confirm_hits must be <= confirm_window={n}, got {m}")
        object.__setattr__(self, "confirm_hits", m)
        object.__setattr__(self, "confirm_window", n)
        object.__setattr__(self, "relink_time",
                           check_nonnegative(self.relink_time, "relink_time"))  # fmt: skip
        object.__setattr__(self, "spawn_min_points",
                           check_int(self.spawn_min_points, "spawn_min_points", 1))  # fmt: skip
        object.__setattr__(self, "max_misses", check_int(self.max_misses, "max_misses", 0))
        object.__setattr__(self, "confirmed_first",
                           check_bool(self.confirmed_first, "confirmed_first"))  # fmt: skip
        if self.relink_max_jump is not None:
            object.__setattr__(self, "relink_max_jump",
                               check_positive(self.relink_max_jump, "relink_max_jump"))  # fmt: skip
        if self.max_seen_through is not None:
            object.__setattr__(self, "max_seen_through",
                               check_int(self.max_seen_through, "max_seen_through", 0))  # fmt: skip
        d = check_nonnegative(self.spawn_min_distance, "spawn_min_distance")
        object.__setattr__(self, "spawn_min_distance", d)

    @property
    def gate(self) -> float:
        """The gate on the squared Mahalanobis distance: the chi-square (2 dof) quantile."""
        # For 2 degrees of freedom the chi-square CDF is 1 - exp(-x/2).
        return -2.0 * math.log1p(-self.gate_probability)


@dataclass(frozen=True, slots=True, eq=False)
class Track:
    """One person track after an update.

    Parameters
    ----------
    id : int
        Track number, unique over the tracker's life (from 1).
    position : numpy.ndarray, shape (2,)
        Position, metres.
    velocity : numpy.ndarray, shape (2,)
        Velocity, m/s.
    covariance : numpy.ndarray, shape (4, 4)
        Covariance of ``[x, y, vx, vy]`` (m^2, m^2/s, m^2/s^2).
    legs : numpy.ndarray, shape (2, 2)
        Positions of the two leg sub-states, metres (a row of ``nan`` for a leg not seen yet).
    leg_sigma : numpy.ndarray, shape (2,)
        Standard deviation of each leg's position, metres (``inf`` for a leg not seen yet).
    confirmed : bool
        Whether the track passed the M-of-N confirmation.
    age : int
        Frames since the track was started (1 in its first frame).
    hits : int
        Frames with a detection.
    misses : int
        Frames in a row without a detection, up to this one.
    """

    id: int
    position: np.ndarray
    velocity: np.ndarray
    covariance: np.ndarray
    legs: np.ndarray
    leg_sigma: np.ndarray
    confirmed: bool
    age: int
    hits: int
    misses: int


def _gated_assignment(cost: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the cheapest assignment using only the allowed (``ok``) pairs."""
    empty = np.empty(0, dtype=np.int64)
    if not ok.any():
        return empty, empty
    # Forbidden pairs cost more than any assignment of allowed ones (cf. a big-M method).
    big = 2.0 * min(ok.shape) * (np.abs(cost[ok]).max() + 1.0) + 1.0
    rows, cols = linear_sum_assignment(np.where(ok, cost, big))
    good = ok[rows, cols]
    return rows[good].astype(np.int64), cols[good].astype(np.int64)


class PeopleTracker:
    """Multi-target tracker of people from per-frame person detections.

    Parameters
    ----------
    params : TrackerParams, optional
        Parameters (defaults: ``TrackerParams()``).

    Examples
    --------
    One person walking along x at 1 m/s, seen at 10 Hz:

    >>> tr = PeopleTracker()
    >>> for k in range(10):
    ...     tracks = tr.update(PersonDetections.from_positions([[0.1 * k, 2.0]]), 0.1 * k)
    >>> [(t.id, t.confirmed, t.age) for t in tracks]
    [(1, True, 10)]
    >>> tracks[0].velocity.round(1).tolist()
    [1.0, 0.0]
    """

    def __init__(self, params: TrackerParams | None = None) -> None:
        params = TrackerParams() if params is None else params
        if not isinstance(params, TrackerParams):
            raise TypeError(f"params must be a TrackerParams, got {type(params).__name__}")
        self._p = params
        self.reset()

    @property
    def params(self) -> TrackerParams:
        """The parameters."""
        return self._p

    @property
    def stamp(self) -> float | None:
        """Stamp of the last update, seconds (``None`` before the first)."""
        return None if math.isinf(self._stamp) else self._stamp

    def reset(self) -> None:
        """Drop all tracks and restart the track numbers at 1."""
        self._x = np.empty((0, 4))
        self._P = np.empty((0, 4, 4))
        self._legs = np.empty((0, 2, 2))
        self._lvar = np.empty((0, 2))
        self._id = np.empty(0, dtype=np.int64)
        self._confirmed = np.empty(0, dtype=bool)
        self._age = np.empty(0, dtype=np.int64)
        self._hits = np.empty(0, dtype=np.int64)
        self._misses = np.empty(0, dtype=np.int64)
        self._free = np.empty(0, dtype=np.int64)
        self._last_x = np.empty((0, 4))
        self._last_P = np.empty((0, 4, 4))
        self._last_t = np.empty(0)
        self._dead: list = []  # (id, deleted at, last x, last P, last update stamp)
        self._next_id = 1
        self._stamp = -math.inf

    # ------------------------------------------------------------------------- the step
    def update(self, detections, stamp: float, *, sight=None) -> list[Track]:
        """Run one tracking step.

        Parameters
        ----------
        detections : PersonDetections or array_like of shape (D, 2)
            This frame's person detections (positions in metres).
        stamp : float
            Time of the frame, seconds, not earlier than the previous one.
        sight : callable, optional
            ``sight(points) -> codes``: the line of sight of this frame's scan to the
            predicted track positions ((T, 2) metres, the tracking frame) as
            `processing.people.sight` codes (T,) (e.g. ``functools.partial(line_of_sight,
            scan, pose=pose)``); used by ``max_seen_through``.

        Returns
        -------
        list of Track
            All live tracks (tentative and confirmed), ordered by id.

        Raises
        ------
        ValueError
            If ``stamp`` goes back in time or is not finite, the detections are malformed,
            or ``sight`` returns codes of the wrong shape.
        """
        det = detections
        if not isinstance(det, PersonDetections):
            det = PersonDetections.from_positions(det)
        self._advance(stamp)
        view = self._view(sight)
        p = self._p
        z = det.positions
        rvar = np.where(det.n_legs >= 2, p.measurement_sigma**2, p.single_leg_sigma**2)
        rows, cols = self._associate(z, rvar)
        n_t = self._x.shape[0]
        hit = np.zeros(n_t, dtype=bool)
        hit[rows] = True
        if rows.size:
            self._measure(rows, z[cols], rvar[cols])
            for t, d in zip(rows.tolist(), cols.tolist(), strict=True):
                self._update_legs(t, det.legs[d])
        free = np.ones(z.shape[0], dtype=bool)
        free[cols] = False
        self._finish(hit, det, np.flatnonzero(free), view)
        return self.tracks()

    def update_legs(self, legs, stamp: float, pairing: PairingParams | None = None,
                    *, scores=None, sight=None) -> list[Track]:
        """Run one tracking step on leg detections, associated to the tracks leg by leg.

        Each track can take up to two legs. The legs are assigned to the tracks jointly (the
        Hungarian method over two slots per track), with the cost of leg ``l`` for track ``t``
        the negative log-likelihood of the leg about the track's predicted centre,
        ``y^T S^-1 y + ln det S`` with ``S = P_pos + C_leg`` and ``C_leg`` the spread of a
        leg about its person's centre (``leg_offset_along`` along the track's velocity,
        ``leg_offset_across`` across it), gated by the chi-square quantile. Two legs
        assigned to one track farther apart than ``pairing.max_pair_distance`` keep only the
        likelier one. A track with two legs is updated with their midpoint
        (``measurement_sigma``), with one leg with that leg (``single_leg_sigma``). The legs
        left over (of at least ``spawn_min_points`` points) are paired (`pair_legs`) and
        start new tracks as in `update`. Two people
        walking close together thus keep their own legs: a leg between them goes where the
        joint assignment is likeliest instead of being paired with the other person's leg
        before tracking (legs associated to person tracks as in K. O. Arras et al., ICRA
        2008, and A. Leigh et al., "Person tracking and following with 2D laser scanners",
        ICRA 2015).

        Parameters
        ----------
        legs : LegDetections or array_like of shape (L, 2)
            This frame's leg detections (centres in metres).
        stamp : float
            Time of the frame, seconds, not earlier than the previous one.
        pairing : PairingParams, optional
            Pairing of the legs left over (defaults: ``PairingParams()``).
        scores : array_like, shape (L,), optional
            Leg scores for an array input (1 when omitted).
        sight : callable, optional
            The line of sight of this frame's scan, as in `update`.

        Returns
        -------
        list of Track
            All live tracks (tentative and confirmed), ordered by id.

        Raises
        ------
        ValueError
            If ``stamp`` goes back in time or is not finite, the legs are malformed, or
            ``sight`` returns codes of the wrong shape.

        Examples
        --------
        Two people 0.6 m apart walking side by side along x at 1 m/s, their legs a step
        apart along x:

        >>> tr = PeopleTracker()
        >>> for k in range(10):
        ...     x = 0.1 * k
        ...     s = 0.2 if k % 2 else -0.2
        ...     legs = [[x + s, 0.1], [x - s, -0.1], [x + s, 0.7], [x - s, 0.5]]
        ...     tracks = tr.update_legs(legs, 0.1 * k)
        >>> sorted(t.position.round(1).tolist() for t in tracks), len({t.id for t in tracks})
        ([[0.9, 0.0], [0.9, 0.6]], 2)
        """
        pairing = PairingParams() if pairing is None else pairing
        if not isinstance(pairing, PairingParams):
            raise TypeError(f"pairing must be a PairingParams, got {type(pairing).__name__}")
        if isinstance(legs, LegDetections):
            pos, s = legs.positions, legs.scores
            starts = legs.n_points >= self._p.spawn_min_points
        else:
            pos = check_points(legs, "legs")
            s = np.ones(pos.shape[0]) if scores is None else np.asarray(scores, dtype=np.float64)
            if s.shape != (pos.shape[0],):
                raise ValueError(f"scores must have shape ({pos.shape[0]},), got {s.shape}")
            starts = np.ones(pos.shape[0], dtype=bool)
        self._advance(stamp)
        view = self._view(sight)
        p = self._p
        n_t = self._x.shape[0]
        owner = self._associate_legs(pos, pairing.max_pair_distance)
        hit = np.zeros(n_t, dtype=bool)
        rows, zs, rv, leg_z = [], [], [], []
        for t in range(n_t):
            mine = np.flatnonzero(owner == t)
            if mine.size == 0:
                continue
            hit[t] = True
            rows.append(t)
            lz = np.full((2, 2), np.nan)
            lz[: mine.size] = pos[mine]
            leg_z.append(lz)
            zs.append(pos[mine].mean(axis=0))
            rv.append(p.measurement_sigma**2 if mine.size == 2 else p.single_leg_sigma**2)
        if rows:
            r = np.array(rows, dtype=np.int64)
            self._measure(r, np.array(zs), np.array(rv))
            for t, lz in zip(rows, leg_z, strict=True):
                self._update_legs(t, lz)
        rest = np.flatnonzero((owner < 0) & starts)
        det = pair_legs(pos[rest], pairing, scores=s[rest])
        self._finish(hit, det, np.arange(len(det)), view)
        return self.tracks()

    def _advance(self, stamp) -> None:
        """Check ``stamp`` (finite, not before the previous one) and predict the tracks to it."""
        stamp = check_stamp(stamp)
        if stamp < self._stamp:
            raise ValueError(f"stamp must not go back in time: got {stamp} after {self._stamp}")
        dt = 0.0 if math.isinf(self._stamp) else stamp - self._stamp
        self._stamp = stamp
        self._predict(dt)

    def _view(self, sight) -> np.ndarray | None:
        """Line-of-sight codes of the predicted tracks (``None`` without ``sight``)."""
        if sight is None:
            return None
        n = self._x.shape[0]
        view = np.asarray(sight(self._x[:, :2].copy()))
        if view.shape != (n,):
            raise ValueError(f"sight must return an array of shape ({n},), got {view.shape}")
        return view

    def _associate_legs(self, pos: np.ndarray, max_pair: float) -> np.ndarray:
        """Track of each leg (-1: none) by the joint assignment of `update_legs`."""
        n_t, n_l = self._x.shape[0], pos.shape[0]
        owner = np.full(n_l, -1, dtype=np.int64)
        if n_t == 0 or n_l == 0:
            return owner
        p = self._p
        v = self._x[:, 2:]
        speed = np.hypot(v[:, 0], v[:, 1])
        walking = speed > p.walking_speed
        u = np.where(walking[:, None], v / np.where(walking, speed, 1.0)[:, None], [1.0, 0.0])
        a2 = p.leg_offset_along**2
        c2 = np.where(walking, p.leg_offset_across**2, a2)
        # C_leg = a2 u u^T + c2 (I - u u^T)
        s00 = self._P[:, 0, 0] + c2 + (a2 - c2) * u[:, 0] ** 2
        s11 = self._P[:, 1, 1] + c2 + (a2 - c2) * u[:, 1] ** 2
        s01 = self._P[:, 0, 1] + (a2 - c2) * u[:, 0] * u[:, 1]
        y0 = pos[None, :, 0] - self._x[:, 0][:, None]
        y1 = pos[None, :, 1] - self._x[:, 1][:, None]
        det = (s00 * s11 - s01 * s01)[:, None]
        d2 = (s11[:, None] * y0 * y0 - 2.0 * s01[:, None] * y0 * y1
              + s00[:, None] * y1 * y1) / det  # fmt: skip
        ok = np.repeat(d2 <= p.gate, 2, axis=0)  # (2 n_t, n_l): slot 2t + k is leg k of t
        cost = np.repeat(d2 + np.log(det), 2, axis=0)
        rows_all = np.repeat(np.arange(n_t), 2)
        stages = [np.ones(2 * n_t, dtype=bool)]
        if p.confirmed_first:
            conf = self._confirmed[rows_all]
            stages = [conf, ~conf]
        for stage in stages:
            r, c = _gated_assignment(cost, ok & stage[:, None] & (owner < 0)[None, :])
            owner[c] = rows_all[r]
        rows = owner[owner >= 0]
        # Two legs of one track too far apart: keep the likelier.
        for t in np.unique(rows).tolist():
            mine = np.flatnonzero(owner == t)
            if mine.size == 2 and math.hypot(*(pos[mine[0]] - pos[mine[1]])) > max_pair:
                drop = mine[0] if d2[t, mine[0]] > d2[t, mine[1]] else mine[1]
                owner[drop] = -1
        return owner

    def _finish(self, hit: np.ndarray, det: PersonDetections, free: np.ndarray,
                view: np.ndarray | None) -> None:
        """Counters, confirmation, deletion, and new tracks from the ``free`` detections.

        ``view``: the line-of-sight codes of the predicted tracks (or ``None``).
        """
        p = self._p
        self._age += 1
        self._hits += hit
        self._misses = np.where(hit, 0, self._misses + 1)
        if view is not None:
            self._free = np.where(hit, 0, self._free + (view == SEEN_THROUGH))
        was = self._confirmed.copy()
        self._confirmed |= (self._hits >= p.confirm_hits) & (self._age <= p.confirm_window)
        if p.relink_time > 0:
            self._relink(np.flatnonzero(self._confirmed & ~was))
        pos_var = self._max_position_variance()
        keep = np.where(self._confirmed, self._misses <= p.max_misses,
                        self._age < p.confirm_window) & (pos_var <= p.max_position_sigma**2)
        if view is not None and p.max_seen_through is not None:
            keep &= self._free <= p.max_seen_through
        if p.relink_time > 0:
            gone = np.flatnonzero(~keep & self._confirmed)
            self._dead.extend((int(self._id[t]), self._stamp, self._last_x[t].copy(),
                               self._last_P[t].copy(), self._last_t[t]) for t in gone.tolist())
        self._select(keep)
        self._spawn(det, free)

    def _relink(self, new: np.ndarray) -> None:
        """Give newly confirmed tracks the id of a recently deleted track they continue.

        A confirmed track deleted at most ``relink_time`` seconds ago is predicted (constant
        velocity, from its last update) to the newly confirmed track's stamp; when the new
        track's position lies within the gate of the difference (covariance: the sum of the
        two position covariances), and within ``relink_max_jump`` of it when that is set,
        the new track takes the old id (nearest first). The
        person was lost and found again: a fragmentation, not a new identity (the linking
        of track fragments, cf. C. Huang, B. Wu and R. Nevatia, "Robust object tracking by
        hierarchical association of detection responses", ECCV 2008).
        """
        p = self._p
        self._dead = [d for d in self._dead if self._stamp - d[1] <= p.relink_time]
        if new.size == 0 or not self._dead:
            return
        q = p.accel_noise
        pairs = []
        for t in new.tolist():
            for k, (_, _, x, P, t0) in enumerate(self._dead):
                dt = self._stamp - t0
                xp = x[:2] + dt * x[2:]
                S = (P[:2, :2] + dt * (P[:2, 2:] + P[2:, :2]) + dt * dt * P[2:, 2:]
                     + q * dt**3 / 3.0 * np.eye(2) + self._P[t, :2, :2])  # fmt: skip
                y = self._x[t, :2] - xp
                d2 = float(y @ np.linalg.solve(S, y))
                near = p.relink_max_jump is None or math.hypot(*y) <= p.relink_max_jump
                if d2 <= p.gate and near:
                    pairs.append((d2, t, k))
        used_t, used_k = set(), set()
        for _, t, k in sorted(pairs):
            if t in used_t or k in used_k:
                continue
            used_t.add(t)
            used_k.add(k)
            self._id[t] = self._dead[k][0]
        self._dead = [d for k, d in enumerate(self._dead) if k not in used_k]

    def tracks(self) -> list[Track]:
        """All live tracks after the last update, ordered by id."""
        out = []
        # (a relinked track takes an older id than the tracks started before it)
        for t in np.argsort(self._id, kind="stable").tolist():
            lv = self._lvar[t]
            out.append(
                Track(
                    id=int(self._id[t]),
                    position=readonly(self._x[t, :2].copy()),
                    velocity=readonly(self._x[t, 2:].copy()),
                    covariance=readonly(self._P[t].copy()),
                    legs=readonly(self._legs[t].copy()),
                    leg_sigma=readonly(np.sqrt(lv)),
                    confirmed=bool(self._confirmed[t]),
                    age=int(self._age[t]),
                    hits=int(self._hits[t]),
                    misses=int(self._misses[t]),
                )
            )
        return out

    # ---------------------------------------------------------------------- the pieces
    def _predict(self, dt: float) -> None:
        if dt <= 0.0 or self._x.shape[0] == 0:
            return
        self._predict_state(dt)
        p = self._p
        self._legs += dt * self._x[:, None, 2:]
        self._lvar += (p.leg_speed_sigma * dt) ** 2
        lost = self._lvar > p.max_leg_sigma**2
        self._lvar[lost] = np.inf
        self._legs[lost] = np.nan

    def _predict_state(self, dt: float) -> None:
        """The constant-velocity prediction of ``[x, y, vx, vy]`` and its covariance."""
        p = self._p
        x = self._x
        x[:, :2] += dt * x[:, 2:]
        # F P F^T for F = [[I, dt I], [0, I]], in blocks.
        P = self._P
        a = P[:, :2, :2]
        b = P[:, :2, 2:]
        c = P[:, 2:, 2:]
        bt = np.swapaxes(b, 1, 2)
        na = a + dt * (b + bt) + dt * dt * c
        nb = b + dt * c
        q = p.accel_noise
        eye = np.eye(2)
        P[:, :2, :2] = na + q * dt**3 / 3.0 * eye
        P[:, :2, 2:] = nb + q * dt**2 / 2.0 * eye
        P[:, 2:, :2] = np.swapaxes(P[:, :2, 2:], 1, 2)
        P[:, 2:, 2:] = c + q * dt * eye

    def _associate(self, z: np.ndarray, rvar: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n_t, n_d = self._x.shape[0], z.shape[0]
        empty = np.empty(0, dtype=np.int64)
        if n_t == 0 or n_d == 0:
            return empty, empty
        P = self._P
        s00 = P[:, 0, 0][:, None] + rvar[None, :]
        s11 = P[:, 1, 1][:, None] + rvar[None, :]
        s01 = P[:, 0, 1][:, None]
        y0 = z[None, :, 0] - self._x[:, 0][:, None]
        y1 = z[None, :, 1] - self._x[:, 1][:, None]
        det = s00 * s11 - s01 * s01
        d2 = (s11 * y0 * y0 - 2.0 * s01 * y0 * y1 + s00 * y1 * y1) / det
        cost = d2 + np.log(det)
        return _gated_assignment(cost, d2 <= self._p.gate)

    def _measure(self, rows: np.ndarray, z: np.ndarray, rvar: np.ndarray) -> None:
        """Kalman update of the tracks ``rows`` with positions ``z`` of variance ``rvar``."""
        x = self._x[rows]
        P = self._P[rows]
        R = rvar[:, None, None] * np.eye(2)
        S = P[:, :2, :2] + R
        K = P[:, :, :2] @ np.linalg.inv(S)  # (k, 4, 2)
        y = z - x[:, :2]
        x = x + np.einsum("kij,kj->ki", K, y)
        ikh = np.broadcast_to(np.eye(4), P.shape).copy()
        ikh[:, :, :2] -= K
        P = ikh @ P @ np.swapaxes(ikh, 1, 2) + K @ R @ np.swapaxes(K, 1, 2)
        self._x[rows] = x
        self._P[rows] = 0.5 * (P + np.swapaxes(P, 1, 2))
        self._last_x[rows] = self._x[rows]
        self._last_P[rows] = self._P[rows]
        self._last_t[rows] = self._stamp

    def _update_legs(self, t: int, legs_z: np.ndarray) -> None:
        p = self._p
        r2 = p.leg_sigma**2
        seen = ~np.isnan(legs_z[:, 0])
        zs = legs_z[seen]
        if zs.shape[0] == 0:
            return
        lpos = self._legs[t]
        lvar = self._lvar[t]
        known = np.isfinite(lvar)

        def nll(z, k):
            v = lvar[k] + r2
            d = z - lpos[k]
            return float(d @ d) / v + 2.0 * math.log(v)

        def put(z, k):
            if known[k]:
                g = lvar[k] / (lvar[k] + r2)
                lpos[k] = lpos[k] + g * (z - lpos[k])
                lvar[k] = lvar[k] * r2 / (lvar[k] + r2)
            else:
                lpos[k] = z
                lvar[k] = r2

        if zs.shape[0] == 2:
            if known.all():
                straight = nll(zs[0], 0) + nll(zs[1], 1)
                swapped = nll(zs[0], 1) + nll(zs[1], 0)
                order = (0, 1) if straight <= swapped else (1, 0)
            elif known.any():
                k = int(np.flatnonzero(known)[0])
                first = 0 if nll(zs[0], k) <= nll(zs[1], k) else 1
                order = (k, 1 - k) if first == 0 else (1 - k, k)
            else:
                order = (0, 1)
            put(zs[0], order[0])
            put(zs[1], order[1])
            return
        z = zs[0]
        if known.all():
            put(z, 0 if nll(z, 0) <= nll(z, 1) else 1)
        elif known.any():
            k = int(np.flatnonzero(known)[0])
            d = z - lpos[k]
            if float(d @ d) / (lvar[k] + r2) <= p.gate:
                put(z, k)
            else:
                put(z, 1 - k)
        else:
            put(z, 0)

    def _max_position_variance(self) -> np.ndarray:
        a = self._P[:, 0, 0]
        c = self._P[:, 1, 1]
        b = self._P[:, 0, 1]
        return 0.5 * (a + c) + np.sqrt(0.25 * (a - c) ** 2 + b * b)

    def _select(self, keep: np.ndarray) -> None:
        if keep.all():
            return
        for name in ("_x", "_P", "_legs", "_lvar", "_id", "_confirmed", "_age", "_hits",
                     "_misses", "_free", "_last_x", "_last_P", "_last_t"):  # fmt: skip
            setattr(self, name, getattr(self, name)[keep])

    def _spawn(self, det: PersonDetections, free: np.ndarray) -> None:
        if free.size == 0:
            return
        p = self._p
        free = free[np.argsort(-det.scores[free], kind="stable")]
        z = det.positions[free]
        if self._x.shape[0] and p.spawn_min_distance > 0:
            d = np.hypot(z[:, None, 0] - self._x[None, :, 0], z[:, None, 1] - self._x[None, :, 1])
            far = d.min(axis=1) > p.spawn_min_distance
            free, z = free[far], z[far]
        # Detections closer to each other than spawn_min_distance start one track.
        chosen: list[int] = []
        for k in range(z.shape[0]):
            if all(math.hypot(*(z[k] - z[j])) > p.spawn_min_distance for j in chosen):
                chosen.append(k)
        if not chosen:
            return
        sel = np.array(chosen, dtype=np.int64)
        free, z = free[sel], z[sel]
        n = z.shape[0]
        rvar = np.where(det.n_legs[free] >= 2, p.measurement_sigma**2, p.single_leg_sigma**2)
        x = np.zeros((n, 4))
        x[:, :2] = z
        P = np.zeros((n, 4, 4))
        P[:, 0, 0] = P[:, 1, 1] = rvar
        P[:, 2, 2] = P[:, 3, 3] = p.init_speed_sigma**2
        legs = np.array(det.legs[free], dtype=np.float64)
        lvar = np.where(np.isnan(legs[:, :, 0]), np.inf, p.leg_sigma**2)
        self._x = np.concatenate((self._x, x))
        self._P = np.concatenate((self._P, P))
        self._last_x = np.concatenate((self._last_x, x))
        self._last_P = np.concatenate((self._last_P, P))
        self._last_t = np.concatenate((self._last_t, np.full(n, self._stamp)))
        self._legs = np.concatenate((self._legs, legs))
        self._lvar = np.concatenate((self._lvar, lvar))
        ids = np.arange(self._next_id, self._next_id + n, dtype=np.int64)
        self._next_id += n
        self._id = np.concatenate((self._id, ids))
        one = np.ones(n, dtype=np.int64)
        self._confirmed = np.concatenate((self._confirmed, one >= p.confirm_hits))
        self._age = np.concatenate((self._age, one))
        self._hits = np.concatenate((self._hits, one))
        self._misses = np.concatenate((self._misses, 0 * one))
        self._free = np.concatenate((self._free, 0 * one))
