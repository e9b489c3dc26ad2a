"""Point-to-line ICP (PL-ICP) for planar scans.

A. Censi, "An ICP variant using a point-to-line metric", ICRA 2008. The reference scan is read
as the polyline through its points in beam order. Each iteration moves the current points by the
estimate ``q_k``; for every point the nearest reference point ``j1`` and, of its two beam-order
neighbours on the same surface, the one nearer to the point, ``j2``, give a segment with normal
``n``. By default (``PLICPParams.line_fit``) the pair's line is not that two-point segment but
the least-squares line through ``j1``'s neighbourhood on the same surface (the fitted normals of
point-to-plane ICP, Chen & Medioni 1992): on a dense scan two neighbours can be closer than a
few range sigmas, and their segment's normal is then noise. ``j1`` comes from an exact search in
beam order with Censi's early termination (`processing.matching.search`, about five times faster
than scipy's ``cKDTree``, which is the fallback for point arrays out of bearing order). Segments
across breakpoints and corners are not used (`prepare_scan`), and a point whose nearest
reference point ends a surface at a corner gets no pair. The next estimate minimises the
point-to-line error

    J(q) = Σ_i (n_iᵀ (R(θ) p_i + t - p_j1))²

exactly: with ``x = (t_x, t_y, cos θ, sin θ)`` the error is a quadratic form in ``x`` under the
constraint ``x_3² + x_4² = 1``, and the Lagrange condition reduces to a fourth-order polynomial
in the multiplier whose real roots give the candidates (Censi 2008, Sec. IV). ``J`` is written
in the current scan's own coordinates, so every solve gives the full pose directly (no
increments to compose). It stops when the pose changes by less than epsilon, or, as CSM does,
when a set of correspondences repeats (the iteration would cycle).

Outlier rejection: a distance gate on the nearest-point distance (adaptive, see
`processing.matching.steps.next_gate`) and optional trimming of the worst point-to-line
residuals (``trim_fraction``). One guard on the adaptive gate: it may not shrink a set of pairs
that constrains every direction into one that leaves a direction free (the test that decides
the ``degenerate`` status; `processing.matching.steps.cuts_constraints`); the previous gate is
kept instead. In a corridor with doors, the few pairs on door frames and room walls are the
only ones that fix the position along it, and they are the farthest from their matches while
the estimate is still off along the corridor: cutting them stalled the iteration there, and
the match came back "degenerate" at a wrong pose. A converged match that moved farther from
the guess than ``restart_moved`` restarts from perturbed starts, and the best is kept (CSM's
restart rule, `processing.matching.restart`). Covariance: `processing.matching.covariance`
(Censi's closed form for the two-point segments, also used with fitted lines, where it is
slightly conservative: the fitted line is less noisy than the segment it stands for).
"""

from __future__ import annotations

import math

import numpy as np

from processing.matching.covariance import point_to_line_unchecked
from processing.matching.finish import failure, finish
from processing.matching.params import PLICPParams
from processing.matching.prepared import PreparedScan, as_guess, prepare_scan, readings
from processing.matching.restart import match_with_restarts
from processing.matching.result import MatchResult
from processing.matching.search import nearest_by_bearing
from processing.matching.steps import (
    cuts_constraints,
    fitted_line_pairs,
    inverse_condition,
    line_pairs,
    line_step,
    next_gate,
    select,
    transform,
)
from processing.types import Pose2D

__all__ = ["plicp", "solve_point_to_line"]


def _nearest(ref: PreparedScan, q: np.ndarray, gate: float):
    """Nearest reference points: beam-order search when the bearings allow, else the k-d tree."""
    if ref.ordered:
        return nearest_by_bearing(q, ref.points, ref.angles, gate)
    return ref.tree.query(q, distance_upper_bound=gate)


def solve_point_to_line(points, targets, normals) -> Pose2D:
    """Censi's closed-form minimiser of ``Σ_i (n_i · (R p_i + t - m_i))²``.

    Parameters
    ----------
    points : array_like, shape (K, 2)
        Points ``p_i`` in their own frame, metres.
    targets : array_like, shape (K, 2)
        A point ``m_i`` on each target line, metres.
    normals : array_like, shape (K, 2)
        Unit normals ``n_i`` of the target lines.

    Returns
    -------
    Pose2D
        The rigid motion ``(t, θ)`` minimising the point-to-line error.

    Examples
    --------
    Points on the walls x = 1 and y = 2, moved by a known motion, are put back exactly:

    >>> import numpy as np
    >>> from processing.types import Pose2D
    >>> m = np.array([[1.0, -1.0], [1.0, 0.5], [1.0, 1.5], [-1.0, 2.0], [0.5, 2.0]])
    >>> n = np.array([[1.0, 0.0]] * 3 + [[0.0, 1.0]] * 2)
    >>> truth = Pose2D(0.2, -0.1, 0.3)
    >>> p = truth.inverse().transform(m)
    >>> solve_point_to_line(p, m, n).is_close(truth, atol=1e-9)
    True
    """
    p = np.ascontiguousarray(points, dtype=np.float64)
    m = np.ascontiguousarray(targets, dtype=np.float64)
    n = np.ascontiguousarray(normals, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or m.shape != p.shape or n.shape != p.shape:
        raise ValueError(
            f"points, targets and normals must share a shape (K, 2), got {p.shape}, "
            f"{m.shape} and {n.shape}"
        )
    if p.shape[0] < 3:
        raise ValueError(f"points must have at least 3 rows, got {p.shape[0]}")
    if not (np.isfinite(p).all() and np.isfinite(m).all() and np.isfinite(n).all()):
        raise ValueError("points, targets and normals must be finite")
    idx = np.arange(p.shape[0])
    x, y, th, ok = line_step(p, m, n, idx, idx)
    if not ok:
        raise ValueError("the point-to-line problem has no solution (degenerate input)")
    return Pose2D(x, y, th)


def plicp(reference, current, guess=None, params: PLICPParams | None = None) -> MatchResult:
    """Match ``current`` against ``reference`` with point-to-line ICP (Censi 2008).

    Parameters
    ----------
    reference : Scan, PreparedScan or array_like, shape (N, 2)
        The reference scan, read as a polyline in beam order (prepare it once with
        `prepare_scan` when it is matched often). Point arrays are in the sensor frame with the
        sensor at the origin, rows in beam order.
    current : Scan or array_like, shape (M, 2)
        The scan to align, same conventions.
    guess : Pose2D or array_like, shape (3,), optional
        Initial ``ref_T_cur`` (e.g. the odometry increment); identity when omitted.
    params : PLICPParams, optional

    Returns
    -------
    MatchResult
        ``pose`` is ``ref_T_cur`` (see `processing.matching.result`), with covariance (Censi
        2007) and status.

    Raises
    ------
    TypeError, ValueError
        For a malformed scan, guess or params (a non-finite guess among them).

    Examples
    --------
    >>> import numpy as np
    >>> from processing.types import Pose2D
    >>> wall = np.linspace(-2.0, 2.0, 41)
    >>> world = np.vstack([np.column_stack([wall, np.full(41, 2.0)]),
    ...                    np.column_stack([np.full(41, 2.5), wall[::-1]])])
    >>> truth = Pose2D(0.1, 0.05, 0.05)
    >>> res = plicp(world, truth.inverse().transform(world))
    >>> res.status, res.pose.is_close(truth, atol=1e-6)
    ('converged', True)
    """
    params = PLICPParams() if params is None else params
    if not isinstance(params, PLICPParams):
        raise TypeError(f"params must be a PLICPParams, got {type(params).__name__}")
    guess = as_guess(guess)
    ref = reference if isinstance(reference, PreparedScan) else prepare_scan(
        reference, breakpoint_angle=params.breakpoint_angle, range_sigma=params.range_sigma,
        normal_window=params.normal_window, corner_angle=params.corner_angle,
        line_window=params.line_window, line_span=params.line_span,
    )
    cur_pts, cur_r, cur_a, _ = readings(current, "current")
    return match_with_restarts(
        lambda start: _iterate(ref, cur_pts, cur_r, cur_a, start, params),
        ref, cur_pts, guess, params)


def _iterate(ref: PreparedScan, cur_pts, cur_r, cur_a, guess: Pose2D, params) -> MatchResult:
    """One run of the iteration from ``guess`` (the matcher without restarts)."""
    need = params.min_correspondences
    x = (guess.x, guess.y, guess.theta)

    def pairs(x, gate):
        q = transform(cur_pts, *x)
        d, j1 = _nearest(ref, q, gate)
        j2, err, nrm = line_pairs(q, ref.points, ref.joined, ref.corner, ref.wrap, j1)
        if params.line_fit:
            err, nrm = fitted_line_pairs(q, j1, j2, err, nrm, ref.line_normals, ref.line_feet)
        idx = select(np.abs(err), j2 >= 0, params.trim_fraction)
        ic = inverse_condition(q, ref.normals, idx, j1[idx], x, ref.rms_range)
        return q, d, j1, j2, err, nrm, idx, ic

    targets = ref.line_feet if params.line_fit else ref.points
    thr = params.degeneracy_threshold
    gate = params.max_correspondence_distance
    last_gate, last_ic = gate, 0.0
    converged = False
    it = 0
    seen: set[int] = set()
    for it in range(1, params.max_iterations + 1):
        q, d, j1, j2, err, nrm, idx, ic = pairs(x, gate)
        if gate < last_gate and cuts_constraints(last_ic, ic, thr):
            # The adaptive gate would drop the only pairs that pin a direction down (the door
            # frames along a corridor, say) before the estimate has moved along it: keep the
            # previous gate. Without this the iteration stalls where those pairs were cut off
            # and then reports that pose as "degenerate".
            gate = last_gate
            q, d, j1, j2, err, nrm, idx, ic = pairs(x, gate)
        last_gate, last_ic = gate, ic
        if idx.size < need:
            return failure(guess, params, it, idx.size,
                           f"{idx.size} point-to-line correspondences within {gate:.3g} m, "
                           f"need {need}")
        tx, ty, th, ok = line_step(cur_pts, targets, nrm, idx, j1[idx])
        if not ok:
            return failure(guess, params, it, idx.size, "the point-to-line solve failed")
        gate = next_gate(d, idx, params)
        step_xy = math.hypot(tx - x[0], ty - x[1])
        step_th = abs(math.remainder(th - x[2], 2.0 * math.pi))
        x = (tx, ty, th)
        if step_xy < params.epsilon_xy and step_th < params.epsilon_theta:
            converged = True
            break
        # Censi's CSM stops when a set of correspondences repeats: from then on the iteration
        # cycles through the same few solutions.
        key = hash((idx.tobytes(), j1[idx].tobytes(), j2[idx].tobytes()))
        if key in seen:
            converged = True
            break
        seen.add(key)
    q, d, j1, j2, err, _, idx, ic = pairs(x, gate)
    if gate < last_gate and cuts_constraints(last_ic, ic, thr):
        q, d, j1, j2, err, _, idx, ic = pairs(x, last_gate)
    if idx.size < need:
        return failure(guess, params, it, idx.size,
                       f"{idx.size} correspondences at the final pose, need {need}")
    ja = j1[idx]
    var = np.full(cur_r.size + len(ref), params.range_sigma**2)
    cov = point_to_line_unchecked(x, cur_r, cur_a, ref.ranges, ref.angles, idx, ja, j2[idx],
                                  var, ref.rms_range)
    return finish(
        Pose2D(*x), cov, q=q[idx], normals=ref.normals[ja], scale=ref.rms_range,
        params=params, converged=converged, iterations=it,
        residual=float(np.sqrt(np.mean(err[idx] ** 2))), n_corr=idx.size,
    )
