"""Restarting a scan match that ended in a doubtful minimum (Censi's CSM ``restart`` rule).

ICP and PL-ICP converge to the nearest local minimum of their cost. Censi's C implementation,
CSM (``sm_icp``, options ``restart``, ``restart_threshold_mean_error``, ``restart_dt``,
``restart_dtheta``), restarts the iteration when the final mean error is above a threshold,
from the solution perturbed by ``±dt`` along x and y and by ``±dtheta`` in heading, and keeps
the best of the seven solutions. Only a run that converged restarts (one that used up
``max_iterations`` is unfinished, not in a doubtful minimum). The residual test is kept
(``restart_sigmas``) but off by default: on real scans many good matches have high
residuals. Four additions here:

* a solution that moved farther from the guess than ``restart_moved`` restarts (in the office
  corridor PL-ICP once slid 2.4 m from the guess into a minimum 2 m from the truth);
* the same perturbations are also applied to the initial guess (`restart_starts`);
* with ``restart_degenerate``, a ``degenerate`` result restarts, from the solution moved by
  ``±dt`` along each unobservable direction: near a corridor with doors a match that dropped the
  few pairs on the door frames stalls at a wrong place along the axis and calls it degenerate,
  while started from the other side of the truth it finds the door frames again;
* the solutions are compared by one criterion that does not favour a solution for pairing
  fewer points: the truncated quadratic cost (a robust M-estimator, e.g. Zhang 1994) of *all*
  current points against the reference polyline, ``mean(min(d_i, tau)²)``, ``d_i`` the distance
  of point ``i`` to the closest point of the reference polyline
  (`processing.matching.steps.closest_on_polyline`). A restart replaces the first solution
  only when it lowers that cost by more than `IMPROVEMENT` (along a featureless corridor every
  start scores alike, and the first solution is kept); among those, a ``converged`` one is
  preferred to one that is not (degenerate or out of iterations), then the lower cost.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from processing.matching.finish import failure
from processing.matching.prepared import PreparedScan
from processing.matching.result import MatchResult
from processing.matching.steps import closest_on_polyline, transform
from processing.types import Pose2D

__all__ = ["IMPROVEMENT", "best_restart", "match_with_restarts", "needs_restart", "restart_starts",
           "truncated_cost"]

#: A restart is kept only when its truncated cost is below this fraction of the first one's.
IMPROVEMENT = 0.9


def truncated_cost(ref: PreparedScan, cur_pts: np.ndarray, pose: Pose2D, tau: float) -> float:
    """``mean(min(d_i, tau)²)`` over all current points, m² (``d_i``: to the reference polyline).

    Parameters
    ----------
    ref : PreparedScan
        The reference scan.
    cur_pts : numpy.ndarray, shape (M, 2)
        Current points in their own sensor frame, metres.
    pose : Pose2D
        Candidate ``ref_T_cur``.
    tau : float
        Truncation distance, metres, > 0.
    """
    if cur_pts.shape[0] == 0:
        return tau * tau
    q = transform(cur_pts, pose.x, pose.y, pose.theta)
    _, j = ref.tree.query(q, distance_upper_bound=tau)
    _, d = closest_on_polyline(q, ref.points, ref.joined, ref.wrap, j)
    return float(np.mean(np.minimum(d, tau) ** 2))


def needs_restart(res: MatchResult, guess: Pose2D, params) -> bool:
    """Whether a result is doubtful: moved far from the guess, a high residual, or degenerate.

    The tests are ``restart_moved``, ``restart_sigmas`` (CSM's rule) and
    ``restart_degenerate`` of the matcher's params; only a converged run restarts.
    """
    if not params.restart or not res.converged:
        # A run that used up its iterations is unfinished rather than in a doubtful minimum,
        # and restarting it would multiply the iteration budget the caller set.
        return False
    moved = math.hypot(res.pose.x - guess.x, res.pose.y - guess.y)
    return (moved > params.restart_moved
            or not res.residual <= params.restart_sigmas * params.range_sigma
            or (params.restart_degenerate and res.status == "degenerate"))


def restart_starts(res: MatchResult, guess: Pose2D, params, scale: float) -> list[Pose2D]:
    """Starting poses of the restarts: CSM's six perturbations, or along unobservable directions.

    The perturbations are applied to the solution (as CSM does) and to the initial ``guess``:
    a wrong minimum can be wider than the perturbation (in the office corridor one lay 1.7 m
    from the truth, which itself was 0.8 m from the guess). ``scale`` is the lever arm
    (metres) that turns the heading part of a degenerate direction (given in
    ``(x, y, scale * theta)``) back into radians.
    """
    dt, dth = params.restart_translation, params.restart_rotation
    if res.status == "degenerate":
        s = np.array([1.0, 1.0, scale if scale > 0 else 1.0])
        steps = []
        for v in res.degenerate_directions:
            u = v / s
            # Move by dt in position (or dth in heading for a pure rotation direction).
            norm_xy = math.hypot(u[0], u[1])
            u = u * (dt / norm_xy if norm_xy > 1e-9 else dth / abs(u[2]))
            steps += [u, -u]
    else:
        steps = [np.array(v, dtype=np.float64) for v in
                 ((dt, 0, 0), (-dt, 0, 0), (0, dt, 0), (0, -dt, 0), (0, 0, dth), (0, 0, -dth))]
    return [Pose2D(float(x[0] + u[0]), float(x[1] + u[1]), float(x[2] + u[2]))
            for x in (res.pose.as_array(), guess.as_array()) for u in steps]


def best_restart(first: MatchResult, guess: Pose2D, run, ref: PreparedScan,
                 cur_pts: np.ndarray, params, tau: float) -> MatchResult:
    """Run the restarts of ``first`` (``run(start) -> MatchResult``) and keep the best.

    The returned result counts the iterations of all runs and says in its message how many
    restarts ran and whether one was kept.
    """
    starts = restart_starts(first, guess, params, ref.rms_range)
    first_cost = truncated_cost(ref, cur_pts, first.pose, tau)
    limit = IMPROVEMENT * first_cost
    best, best_key = first, (first.status != "converged", first_cost)
    total = first.iterations
    for start in starts:
        res = run(start)
        total += res.iterations
        if res.status == "too_few_points":
            continue
        cost = truncated_cost(ref, cur_pts, res.pose, tau)
        key = (res.status != "converged", cost)
        if cost < limit and key < best_key:
            best, best_key = res, key
    kept = "a restart kept" if best is not first else "the first solution kept"
    return dataclasses.replace(
        best, iterations=total,
        message=f"{best.message}; {len(starts)} restarts (CSM rule), {kept}",
    )


def match_with_restarts(run, ref: PreparedScan, cur_pts: np.ndarray, guess: Pose2D,
                        params) -> MatchResult:
    """The driver shared by ICP and PL-ICP: check the point counts, run, restart if doubtful.

    Parameters
    ----------
    run : callable
        ``run(start: Pose2D) -> MatchResult``, one run of the matcher's iteration from
        ``start`` (no restarts).
    ref : PreparedScan
        The reference scan.
    cur_pts : numpy.ndarray, shape (M, 2)
        The valid current points in their own sensor frame, metres.
    guess : Pose2D
        The initial ``ref_T_cur``.
    params : ICPParams or PLICPParams

    Returns
    -------
    MatchResult
        A `processing.matching.finish.failure` when the reference or the current scan has
        fewer than ``params.min_correspondences`` points; else the first run's result, or the
        best of it and its restarts (`best_restart`) when `needs_restart` says so.
    """
    need = params.min_correspondences
    if len(ref) < need or cur_pts.shape[0] < need:
        return failure(guess, params, 0, 0,
                       f"too few valid points: reference {len(ref)}, current {cur_pts.shape[0]}, "
                       f"need {need}")
    first = run(guess)
    if not needs_restart(first, guess, params):
        return first
    return best_restart(first, guess, run, ref, cur_pts, params, params.restart_truncation)
