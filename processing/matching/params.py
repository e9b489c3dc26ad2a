"""Validated, frozen parameter sets of the scan matchers."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["ICPParams", "PLICPParams"]


def _check_int(obj, name: str, minimum: int) -> None:
    v = getattr(obj, name)
    if isinstance(v, bool) or not isinstance(v, int):
        raise TypeError(f"{name} must be an int, got {type(v).__name__}")
    if v < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {v}")


def _check_float(obj, name: str, lo: float, hi: float, *, lo_open: bool, hi_open: bool,
                 allow_inf: bool = False) -> None:
    v = getattr(obj, name)
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise TypeError(f"{name} must be a real number, got {type(v).__name__}")
    v = float(v)
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise ValueError(f"{name} must be finite, got {v}")
    below = v <= lo if lo_open else v < lo
    above = v >= hi if hi_open else v > hi
    if below or above:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ValueError(f"{name} must be in {lb}{lo}, {hi}{rb}, got {v}")
    object.__setattr__(obj, name, v)


def _validate(p) -> None:
    _check_int(p, "max_iterations", 1)
    _check_int(p, "min_correspondences", 3)
    _check_int(p, "normal_window", 1)
    _check_float(p, "epsilon_xy", 0.0, math.inf, lo_open=False, hi_open=True)
    _check_float(p, "epsilon_theta", 0.0, math.inf, lo_open=False, hi_open=True)
    _check_float(p, "max_correspondence_distance", 0.0, math.inf, lo_open=True,
                 hi_open=False, allow_inf=True)
    _check_float(p, "min_correspondence_distance", 0.0, math.inf, lo_open=True,
                 hi_open=True)
    if p.min_correspondence_distance > p.max_correspondence_distance:
        raise ValueError(
            "min_correspondence_distance must be <= max_correspondence_distance="
            f"{p.max_correspondence_distance}, got {p.min_correspondence_distance}"
        )
    _check_float(p, "gate_factor", 0.0, math.inf, lo_open=True, hi_open=False, allow_inf=True)
    _check_float(p, "trim_fraction", 0.0, 1.0, lo_open=True, hi_open=False)
    _check_float(p, "range_sigma", 0.0, math.inf, lo_open=True, hi_open=True)
    _check_float(p, "degeneracy_threshold", 0.0, 1.0, lo_open=False, hi_open=True)
    _check_float(p, "unobservable_variance", 0.0, math.inf, lo_open=True, hi_open=True)
    _check_float(p, "breakpoint_angle", 0.0, math.pi / 2, lo_open=True, hi_open=True)
    _check_float(p, "corner_angle", 0.0, math.pi / 2, lo_open=True, hi_open=True)
    if not isinstance(p.restart, bool):
        raise TypeError(f"restart must be a bool, got {type(p.restart).__name__}")
    _check_float(p, "restart_sigmas", 0.0, math.inf, lo_open=True, hi_open=False,
                 allow_inf=True)
    _check_float(p, "restart_moved", 0.0, math.inf, lo_open=True, hi_open=False,
                 allow_inf=True)
    if not isinstance(p.restart_degenerate, bool):
        raise TypeError(
            f"restart_degenerate must be a bool, got {type(p.restart_degenerate).__name__}")
    _check_float(p, "restart_translation", 0.0, math.inf, lo_open=True, hi_open=True)
    _check_float(p, "restart_rotation", 0.0, math.pi, lo_open=True, hi_open=False)
    _check_float(p, "restart_truncation", 0.0, math.inf, lo_open=True, hi_open=True)




@dataclass(frozen=True, slots=True)
class ICPParams:
    """Parameters of point-to-point ICP (`processing.matching.icp`).

    Parameters
    ----------
    max_iterations : int
        Iterations before giving up (status ``"max_iterations"``), >= 1.
    epsilon_xy : float
        Stop when the translation changes by less than this between iterations, metres.
    epsilon_theta : float
        ... and the heading by less than this, radians.
    max_correspondence_distance : float
        Hard distance gate: a current point farther than this from its nearest reference point
        has no correspondence, metres (``inf`` disables).
    min_correspondence_distance : float
        The adaptive gate never shrinks below this, metres.
    gate_factor : float
        Adaptive gate (Zhang 1994, "Iterative point matching for registration of free-form
        curves and surfaces", IJCV 13(2)): after the first iteration the gate becomes
        ``max(min_correspondence_distance, gate_factor * rms)`` of the previous iteration's
        nearest-point distances, capped at ``max_correspondence_distance``; ``inf`` keeps the
        hard gate only.
    trim_fraction : float
        Fraction of the gated correspondences with the smallest residuals kept in each solve
        (Chetverikov et al. 2002, "The Trimmed Iterative Closest Point algorithm"), in (0, 1].
    min_correspondences : int
        Fewer inliers than this end the match with status ``"too_few_points"``, >= 3.
    range_sigma : float
        Standard deviation of every range reading, metres, for the covariance (Censi 2007).
    degeneracy_threshold : float
        A direction whose eigenvalue of the scale-normalised geometric information matrix is
        below ``degeneracy_threshold`` times the largest one is reported unobservable, in
        [0, 1).
    unobservable_variance : float
        Variance added along each unobservable direction (and used for a failed match), m²
        in heading-scaled coordinates ``(x, y, rms_range * theta)``, > 0. The default,
        (100 m)², dwarfs any room.
    breakpoint_angle : float
        Consecutive reference points are joined by a surface unless the gap between them is
        larger than what a surface seen at this grazing angle would give (Borges & Aldon 2004,
        adaptive breakpoint detector), radians in (0, pi/2).
    normal_window : int
        Neighbours on each side (in beam order, not across breakpoints) used to estimate the
        reference surface normals that decide degeneracy, and to find corners, >= 1.
    corner_angle : float
        Consecutive reference points are not on one straight surface when the lines fitted
        on either side of them turn by more than this, radians in (0, pi/2); PL-ICP never
        uses a segment across such a corner (it would cut the corner and bias the match).
    accelerate : bool
        Besl & McKay's (1992) accelerated ICP: extrapolate along consistent steps (ICP only).
    levels : int
        Multi-resolution levels (Jost & Hügli 2002; ICP only): iterate first on every
        ``2**(levels - 1)``-th current point, halving the stride each time the steps fall
        below ten times epsilon; 1 uses all points throughout. >= 1.
    segments : bool
        Pair each current point with the closest point on the reference polyline (segments
        between joined neighbours, never across a breakpoint or corner), Besl & McKay's
        (1992) closest point on a line-segment set, instead of the nearest reference sample
        (ICP only). Pairing with samples locks the estimate onto them (an error up to half
        the sample spacing), worst along a corridor where only a few points constrain its
        axis.
    restart : bool
        Restart a doubtful match and keep the best solution (CSM's ``restart`` rule; see
        `processing.matching.restart`). A converged match is doubtful when it moved farther
        than ``restart_moved`` from the guess, when its RMS residual exceeds
        ``restart_sigmas`` times ``range_sigma``, or (``restart_degenerate``) when it is
        ``degenerate``.
    restart_moved : float
        A solution farther than this from the guess restarts, metres (``inf``: never). The
        guess vouches for a neighbourhood of the truth; a match that left it may have slid
        into another minimum (along a corridor, say).
    restart_sigmas : float
        RMS residual above which the match restarts, in units of ``range_sigma`` (CSM's
        ``restart_threshold_mean_error``, there in metres); ``inf`` (the default) leaves this
        test out: on real scans with clutter and people many good matches have residuals
        above any threshold that would catch a wrong minimum in a clean simulation.
    restart_degenerate : bool
        Whether a ``degenerate`` result restarts along its unobservable directions (default
        True for ICP, whose nearest-point pairs can stall along a corridor once the few pairs
        that pin its axis are cut; False for PL-ICP, whose restarts would then run at every
        match along a featureless corridor).
    restart_translation : float
        Perturbation of the restarts in position, metres (CSM's ``restart_dt``, 1 m).
    restart_rotation : float
        ... and in heading, radians in (0, pi] (CSM's ``restart_dtheta``, 0.1 rad).
    restart_truncation : float
        Truncation distance ``tau`` of the cost that compares the solutions, metres
        (`processing.matching.restart.truncated_cost`).

    Examples
    --------
    >>> ICPParams(max_iterations=20).max_iterations
    20
    >>> ICPParams(trim_fraction=0.0)
    Traceback (most recent call last):
    ...
    ValueError: trim_fraction must be in (0.0, 1.0], got 0.0
    """

    max_iterations: int = 60
    epsilon_xy: float = 1e-4
    epsilon_theta: float = 1e-5
    max_correspondence_distance: float = 2.0
    min_correspondence_distance: float = 0.1
    gate_factor: float = 3.0
    trim_fraction: float = 1.0
    min_correspondences: int = 10
    range_sigma: float = 0.01
    degeneracy_threshold: float = 0.01
    unobservable_variance: float = 1e4
    breakpoint_angle: float = math.radians(10.0)
    normal_window: int = 4
    corner_angle: float = math.radians(30.0)
    accelerate: bool = True
    levels: int = 3
    segments: bool = True
    restart: bool = True
    restart_moved: float = 1.0
    restart_sigmas: float = math.inf
    restart_degenerate: bool = True
    restart_translation: float = 1.0
    restart_rotation: float = 0.1
    restart_truncation: float = 0.1

    def __post_init__(self) -> None:
        _validate(self)
        _check_int(self, "levels", 1)
        for name in ("accelerate", "segments"):
            v = getattr(self, name)
            if not isinstance(v, bool):
                raise TypeError(f"{name} must be a bool, got {type(v).__name__}")


@dataclass(frozen=True, slots=True)
class PLICPParams:
    """Parameters of point-to-line ICP (`processing.matching.plicp`).

    The fields mean the same as in `ICPParams` (which has three more, ``accelerate``,
    ``levels`` and ``segments``, that only point-to-point ICP needs); some defaults differ: 30
    iterations and epsilons of 1e-4 m and 1e-4 rad (PL-ICP converges quadratically, Censi
    2008), and ``restart_degenerate`` is False. Three fields are PL-ICP's own:

    line_fit : bool
        Match each point to the least-squares line through the neighbourhood of its nearest
        reference point (`processing.matching.prepared.PreparedScan.line_normals`) rather than
        to the segment through that point and its neighbour ``j2`` (Censi 2008). Two
        consecutive points of a dense scan can be closer than a few range sigmas (1.7 cm
        apart at 1 m for a 1-degree scan, with 1 cm noise), and the segment's normal is then
        noise: on the walls next to the sensor it can point along a corridor, and those pairs
        hold the estimate back along its axis. Fitted lines are the normals of point-to-plane
        ICP (Chen & Medioni 1992).
    line_window : int
        At most this many joined neighbours on each side go into a fitted line, >= 1.
    line_span : float
        ... which stops growing once its ends are this far apart, metres, > 0.

    Examples
    --------
    >>> PLICPParams().max_iterations
    30
    >>> PLICPParams(range_sigma=-1.0)
    Traceback (most recent call last):
    ...
    ValueError: range_sigma must be in (0.0, inf), got -1.0
    """

    max_iterations: int = 30
    epsilon_xy: float = 1e-4
    epsilon_theta: float = 1e-4
    max_correspondence_distance: float = 2.0
    min_correspondence_distance: float = 0.1
    gate_factor: float = 3.0
    trim_fraction: float = 1.0
    min_correspondences: int = 10
    range_sigma: float = 0.01
    degeneracy_threshold: float = 0.01
    unobservable_variance: float = 1e4
    breakpoint_angle: float = math.radians(10.0)
    normal_window: int = 4
    corner_angle: float = math.radians(30.0)
    restart: bool = True
    restart_moved: float = 1.0
    restart_sigmas: float = math.inf
    restart_degenerate: bool = False
    restart_translation: float = 1.0
    restart_rotation: float = 0.1
    restart_truncation: float = 0.1
    line_fit: bool = True
    line_window: int = 8
    line_span: float = 0.3

    def __post_init__(self) -> None:
        _validate(self)
        if not isinstance(self.line_fit, bool):
            raise TypeError(f"line_fit must be a bool, got {type(self.line_fit).__name__}")
        _check_int(self, "line_window", 1)
        _check_float(self, "line_span", 0.0, math.inf, lo_open=True, hi_open=True)
