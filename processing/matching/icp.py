"""Point-to-point ICP for planar scans.

Besl & McKay, "A method for registration of 3-D shapes", IEEE PAMI 14(2), 1992, in 2D: each
iteration pairs every current point (moved by the current estimate) with its closest point on
the reference shape: by default (``ICPParams.segments``) the polyline of the reference scan, a
line-segment set as Besl & McKay allow, found from the nearest reference sample (scipy's
``cKDTree``, built once per reference) and its two segments; else that sample itself. It drops
pairs beyond the distance gate and the worst ones by trimming, and solves the least-squares
rigid motion in closed form (the 2D case of Arun, Huang & Blostein 1987 / Horn 1987:
``theta = atan2(Σ q' × m', Σ q' · m')`` on centred pairs). That increment ``delta`` acts on points
already moved by the estimate ``T``, so it composes on the left, ``T <- delta @ T``. Two
speed-ups from the literature: Besl & McKay's accelerated update (extrapolating along consistent
steps) and a multi-resolution start on a subsample of the current points (Jost & Hügli, "A
multi-resolution scheme ICP algorithm for fast shape registration", 3DPVT 2002). The loop stops
when ``delta`` falls below epsilon (or when a set of pairs repeats, so the iteration cycles),
never on a residual computed between index-aligned points. The adaptive distance gate is not
allowed to shrink a set of pairs that constrains every direction into one that does not (the
guard PL-ICP has, see `processing.matching.plicp`). A converged match that moved farther from
the guess than ``restart_moved``, or came out ``degenerate``, restarts from perturbed starts and
the best solution is kept (CSM's restart rule, `processing.matching.restart`).
"""

from __future__ import annotations

import itertools
import math

import numba
import numpy as np

from processing.matching.covariance import point_to_line_unchecked
from processing.matching.finish import failure, finish
from processing.matching.params import ICPParams
from processing.matching.prepared import PreparedScan, as_guess, prepare_scan, readings
from processing.matching.restart import match_with_restarts
from processing.matching.result import MatchResult
from processing.matching.search import nearest_by_bearing
from processing.matching.steps import (
    closest_on_polyline,
    cuts_constraints,
    inverse_condition,
    line_pairs,
    line_step,
    next_gate,
    select,
    transform,
)
from processing.types import Pose2D

__all__ = ["icp"]


@numba.njit(cache=True)
def _rigid_step(q, m, idx, jdx):  # pragma: no cover - numba
    """Least-squares rigid motion taking q[idx] onto m[jdx] (2D Horn/Arun).

    Returns (dx, dy, dtheta, mse_after): the motion and the mean square pair distance after it.
    """
    k = idx.size
    qx = 0.0
    qy = 0.0
    mx = 0.0
    my = 0.0
    for t in range(k):
        qx += q[idx[t], 0]
        qy += q[idx[t], 1]
        mx += m[jdx[t], 0]
        my += m[jdx[t], 1]
    qx /= k
    qy /= k
    mx /= k
    my /= k
    sdot = 0.0
    scross = 0.0
    for t in range(k):
        ax = q[idx[t], 0] - qx
        ay = q[idx[t], 1] - qy
        bx = m[jdx[t], 0] - mx
        by = m[jdx[t], 1] - my
        sdot += ax * bx + ay * by
        scross += ax * by - ay * bx
    th = math.atan2(scross, sdot)
    c = math.cos(th)
    s = math.sin(th)
    dx = mx - (c * qx - s * qy)
    dy = my - (s * qx + c * qy)
    mse = 0.0
    for t in range(k):
        ex = dx + c * q[idx[t], 0] - s * q[idx[t], 1] - m[jdx[t], 0]
        ey = dy + s * q[idx[t], 0] + c * q[idx[t], 1] - m[jdx[t], 1]
        mse += ex * ex + ey * ey
    return dx, dy, th, mse / k


def _accelerate(states, mses, scale: float, v_max_factor: float = 25.0,
                max_angle: float = math.radians(10.0)):
    """Besl & McKay's (1992, Sec. IV-C) accelerated update, or None when it does not apply.

    ``states`` are the last four registration vectors ``(x, y, theta)`` (oldest first) and
    ``mses`` the mean square errors of the last three; heading is scaled by ``scale`` (metres)
    so the vector has one unit. When the last three steps point the same way (successive
    angles below ``max_angle``), a line and a parabola are fitted to the error against arc
    length and the estimate jumps along the last step to the predicted minimum, at most
    ``v_max_factor`` steps far.
    """
    s = [(x, y, scale * th) for x, y, th in states]
    d = [tuple(b[i] - a[i] for i in range(3)) for a, b in itertools.pairwise(s)]
    n = [math.sqrt(sum(c * c for c in v)) for v in d]
    if min(n) <= 0.0:
        return None
    cos_min = math.cos(max_angle)
    for a, b, na, nb in ((d[1], d[2], n[1], n[2]), (d[0], d[1], n[0], n[1])):
        if sum(p * q for p, q in zip(a, b, strict=True)) < cos_min * na * nb:
            return None
    # Arc lengths of the last three estimates (0 for the newest) and their errors.
    v = (-(n[2] + n[1]), -n[2], 0.0)
    e = tuple(mses)
    vm = sum(v) / 3.0
    em = sum(e) / 3.0
    sxx = sum((vi - vm) ** 2 for vi in v)
    a1 = sum((vi - vm) * (ei - em) for vi, ei in zip(v, e, strict=True)) / sxx
    b1 = em - a1 * vm
    # Parabola through the three points (divided differences), as a2 v^2 + b2 v + c2.
    f01 = (e[1] - e[0]) / (v[1] - v[0])
    f12 = (e[2] - e[1]) / (v[2] - v[1])
    a2 = (f12 - f01) / (v[2] - v[0])
    b2 = f12 - a2 * (v[1] + v[2])
    v_max = v_max_factor * n[2]
    v1 = -b1 / a1 if a1 != 0.0 else math.inf
    v2 = -b2 / (2.0 * a2) if a2 > 0.0 else -math.inf
    if 0.0 < v2 < v1 and v2 < v_max:
        step = v2
    elif 0.0 < v1 < v_max:
        step = v1
    elif v1 >= v_max and v2 >= v_max:
        step = v_max
    else:
        return None
    f = step / n[2]
    return (s[3][0] + f * d[2][0], s[3][1] + f * d[2][1], (s[3][2] + f * d[2][2]) / scale)


#: A coarse level is left once its steps are below this many times epsilon.
_COARSE_TOLERANCE = 10.0


def compose(a: tuple[float, float, float], b: tuple[float, float, float]):
    """``a @ b`` for poses given as ``(x, y, theta)`` tuples (same as `Pose2D.__matmul__`).

    Examples
    --------
    >>> compose((1.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0))
    (1.0, 1.0, 1.5707963267948966)
    """
    c, s = math.cos(a[2]), math.sin(a[2])
    th = math.remainder(a[2] + b[2], 2.0 * math.pi)
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1],
            math.pi if th == -math.pi else th)


def icp(reference, current, guess=None, params: ICPParams | None = None) -> MatchResult:
    """Match ``current`` against ``reference`` with point-to-point ICP.

    Parameters
    ----------
    reference : Scan, PreparedScan or array_like, shape (N, 2)
        The reference scan (prepare it once with `prepare_scan` when it is matched often).
        Point arrays are in the sensor frame with the sensor at the origin, in beam order.
    current : Scan or array_like, shape (M, 2)
        The scan to align, same conventions.
    guess : Pose2D or array_like, shape (3,), optional
        Initial ``ref_T_cur`` (e.g. the odometry increment); identity when omitted.
    params : ICPParams, optional

    Returns
    -------
    MatchResult
        ``pose`` is ``ref_T_cur`` (see `processing.matching.result`), with covariance and
        status. The covariance is Censi's (2007) closed form for the point-to-line reading of
        the final pairs plus the outer product of the gap to its optimum (the error of pairing
        with samples; see `_covariance`), which keeps it honest where point-to-point ICP locks
        onto the samples (short moves, turns on the spot).

    Raises
    ------
    TypeError, ValueError
        For a malformed scan, guess or params (a non-finite guess among them).

    Examples
    --------
    A sensor in an L-shaped corner moves by (2, -1) cm and turns 0.01 rad:

    >>> import numpy as np
    >>> from processing.types import Pose2D
    >>> wall = np.linspace(-2.0, 2.0, 81)
    >>> world = np.vstack([np.column_stack([wall, np.full(81, 2.0)]),
    ...                    np.column_stack([np.full(81, 2.5), wall])])
    >>> truth = Pose2D(0.02, -0.01, 0.01)
    >>> cur = truth.inverse().transform(world)
    >>> res = icp(world, cur)
    >>> res.status, res.pose.is_close(truth, atol=1e-4)  # epsilon: 0.1 mm, 1e-5 rad
    ('converged', True)
    """
    params = ICPParams() if params is None else params
    if not isinstance(params, ICPParams):
        raise TypeError(f"params must be an ICPParams, got {type(params).__name__}")
    guess = as_guess(guess)
    ref = reference if isinstance(reference, PreparedScan) else prepare_scan(
        reference, breakpoint_angle=params.breakpoint_angle, range_sigma=params.range_sigma,
        normal_window=params.normal_window, corner_angle=params.corner_angle,
    )
    cur_pts, cur_r, cur_a, _ = readings(current, "current")
    return match_with_restarts(
        lambda start: _iterate(ref, cur_pts, cur_r, cur_a, start, params),
        ref, cur_pts, guess, params)


def _iterate(ref: PreparedScan, cur_pts, cur_r, cur_a, guess: Pose2D, params) -> MatchResult:
    """One run of the iteration from ``guess`` (the matcher without restarts)."""
    need = params.min_correspondences
    x = (guess.x, guess.y, guess.theta)
    gate = params.max_correspondence_distance
    converged = False
    it = 0
    # Multi-resolution (Jost & Hügli 2002): start on every 2^level-th current point, refine
    # once the coarse level settles, finish on all of them.
    level = params.levels - 1
    while level > 0 and cur_r.size // (1 << level) < 4 * need:
        level -= 1
    pts = cur_pts[:: 1 << level]
    states = [x]
    mses: list[float] = []
    seen: set[int] = set()
    def pairs(pts, x, gate):
        q = transform(pts, *x)
        # Exact nearest samples: in beam order with Censi's early termination when the
        # bearings allow (`processing.matching.search`), else the k-d tree.
        if ref.ordered:
            d, j = nearest_by_bearing(q, ref.points, ref.angles, gate)
        else:
            d, j = ref.tree.query(q, distance_upper_bound=gate)
        if params.segments:
            foot, d = closest_on_polyline(q, ref.points, ref.joined, ref.wrap, j)
        else:
            foot = None
        idx = select(d, np.isfinite(d), params.trim_fraction)
        ic = inverse_condition(q, ref.normals, idx, j[idx], x, ref.rms_range)
        return q, d, j, idx, ic, foot

    def step(q, j, idx, foot):
        if foot is None:
            return _rigid_step(q, ref.points, idx, j[idx])
        return _rigid_step(q, foot, idx, idx)

    thr = params.degeneracy_threshold
    last_gate, last_ic = gate, 0.0
    for it in range(1, params.max_iterations + 1):
        q, d, j, idx, ic, foot = pairs(pts, x, gate)
        if gate < last_gate and cuts_constraints(last_ic, ic, thr):
            # As in PL-ICP: the adaptive gate may not cut the only pairs that pin a
            # direction down; keep the previous gate.
            gate = last_gate
            q, d, j, idx, ic, foot = pairs(pts, x, gate)
        last_gate, last_ic = gate, ic
        if idx.size < need:
            return failure(guess, params, it, idx.size,
                           f"{idx.size} correspondences within {gate:.3g} m, need {need}")
        dx, dy, dth, mse = step(q, j, idx, foot)
        x = compose((dx, dy, dth), x)
        gate = next_gate(d, idx, params)
        tol = _COARSE_TOLERANCE if level else 1.0
        settled = (math.hypot(dx, dy) < tol * params.epsilon_xy
                   and abs(dth) < tol * params.epsilon_theta)
        # A repeated set of pairs means the iteration cycles (as CSM detects for PL-ICP). Not
        # so with closest points on segments: the same nearest samples give other feet when
        # the points move, and the iteration goes on converging.
        key = hash((idx.tobytes(), j[idx].tobytes()))
        settled = settled or (foot is None and key in seen)
        if settled and level == 0:
            converged = True
            break
        if settled:
            level -= 1
            pts = cur_pts[:: 1 << level]
            states, mses, seen = [x], [], set()
            continue
        seen.add(key)
        states.append(x)
        mses.append(mse)
        if params.accelerate and len(states) >= 4:
            jump = _accelerate(states[-4:], mses[-3:], ref.rms_range)
            if jump is not None:
                x = jump
                states = [x]
                mses = []
    # Correspondences at the final pose for residual, covariance and observability.
    q, d, j, idx, ic, _ = pairs(cur_pts, x, gate)
    if gate < last_gate and cuts_constraints(last_ic, ic, thr):
        q, d, j, idx, ic, _ = pairs(cur_pts, x, last_gate)
    if idx.size < need:
        return failure(guess, params, it, idx.size,
                       f"{idx.size} correspondences at the final pose, need {need}")
    pose = Pose2D(*x)
    jj = j[idx]
    cov = _covariance(x, cur_pts, cur_r, cur_a, ref, q, j, idx, params)
    return finish(
        pose, cov, q=q[idx], normals=ref.normals[jj], scale=ref.rms_range, params=params,
        converged=converged, iterations=it, residual=float(np.sqrt(np.mean(d[idx] ** 2))),
        n_corr=idx.size,
    )


def _covariance(x, cur_pts, cur_r, cur_a, ref: PreparedScan, q, j, idx, params) -> np.ndarray:
    """Covariance of a point-to-point estimate ``x`` with nearest-point pairs ``idx -> j``.

    Censi's closed form taken literally for the point-to-point cost is far too small once
    points are re-matched to the nearest sample (Bonnabel, Barczyk & Goulette, "On the
    covariance of ICP-based scan-matching techniques", ACC 2016, show it is valid for the
    point-to-plane cost). So: the same pairs are read as point-to-line pairs (the reference
    segment at each nearest point), ``x_pl`` minimises that cost and Censi's formula gives its
    covariance ``P``; the point-to-point estimate differs from it by ``δ = x - x_pl``, the
    error of pairing with samples instead of surfaces. The result is ``P + δ δᵀ``, the second
    moment of ``x - truth`` when ``x_pl - truth ~ N(0, P)``.
    """
    jn = np.full(j.size, len(ref), dtype=np.int64)
    jn[idx] = j[idx]
    j2, _, nrm = line_pairs(q, ref.points, ref.joined, ref.corner, ref.wrap, jn)
    lin = idx[j2[idx] >= 0]
    var = np.full(cur_r.size + len(ref), params.range_sigma**2)
    if lin.size < 3:
        return np.eye(3) * params.unobservable_variance
    tx, ty, th, ok = line_step(cur_pts, ref.points, nrm, lin, j[lin])
    x_pl = (tx, ty, th) if ok else x
    cov = point_to_line_unchecked(x_pl, cur_r, cur_a, ref.ranges, ref.angles, lin, j[lin],
                                  j2[lin], var, ref.rms_range)
    delta = np.array([x[0] - x_pl[0], x[1] - x_pl[1], math.remainder(x[2] - x_pl[2], 2 * math.pi)])
    return cov + np.outer(delta, delta)
