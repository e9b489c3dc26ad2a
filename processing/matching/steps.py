"""Per-iteration steps shared by the matchers: moving points, gating and trimming pairs."""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["closest_on_polyline", "cuts_constraints", "fitted_line_pairs", "inverse_condition",
           "line_pairs", "line_step", "next_gate", "select", "transform"]


@numba.njit(cache=True)
def transform(p, x, y, th):  # pragma: no cover - numba
    """Points ``p`` (K, 2) moved by the pose ``(x, y, th)``: ``R(th) p + (x, y)``."""
    c = math.cos(th)
    s = math.sin(th)
    out = np.empty_like(p)
    for i in range(p.shape[0]):
        out[i, 0] = x + c * p[i, 0] - s * p[i, 1]
        out[i, 1] = y + s * p[i, 0] + c * p[i, 1]
    return out


@numba.njit(cache=True)
def select(score, ok, fraction):  # pragma: no cover - numba
    """Indices of the pairs with ``ok``, trimmed to the ``fraction`` with the smallest score.

    Trimming after Chetverikov, Svirko, Stepanov & Krsek, "The Trimmed Iterative Closest Point
    algorithm", ICPR 2002: keep the ``ceil(fraction * n)`` best of the ``n`` candidate pairs.
    Ties at the threshold are broken by index, so the result is deterministic.
    """
    n = 0
    for i in range(ok.size):
        if ok[i]:
            n += 1
    idx = np.empty(n, dtype=np.int64)
    t = 0
    for i in range(ok.size):
        if ok[i]:
            idx[t] = i
            t += 1
    if n == 0:
        return idx
    vals = np.empty(n)
    for t in range(n):
        vals[t] = score[idx[t]]
    k = math.ceil(fraction * n)
    if k >= n:
        return idx
    thr = np.partition(vals.copy(), k - 1)[k - 1]
    out = np.empty(k, dtype=np.int64)
    m = 0
    for t in range(n):
        if vals[t] < thr:
            out[m] = idx[t]
            m += 1
    for t in range(n):
        if m >= k:
            break
        if vals[t] == thr:
            out[m] = idx[t]
            m += 1
    out.sort()
    return out


@numba.njit(cache=True)
def _rms(d, idx):  # pragma: no cover - numba
    s = 0.0
    for t in range(idx.size):
        s += d[idx[t]] * d[idx[t]]
    return math.sqrt(s / idx.size) if idx.size else 0.0


def next_gate(d: np.ndarray, idx: np.ndarray, params) -> float:
    """The next correspondence gate: ``gate_factor`` times the RMS inlier distance, clipped.

    An adaptive distance threshold in the spirit of Zhang (1994, "Iterative point matching for
    registration of free-form curves and surfaces", IJCV 13(2)), which sets the threshold from
    the statistics of the current distances: here a multiple of their RMS, kept within
    ``[min_correspondence_distance, max_correspondence_distance]``.
    """
    if not math.isfinite(params.gate_factor) or idx.size == 0:
        return params.max_correspondence_distance
    rms = _rms(d, idx)
    return min(params.max_correspondence_distance,
               max(params.min_correspondence_distance, params.gate_factor * rms))


@numba.njit(cache=True)
def _pair_information(q, normals, idx, jdx, tx, ty, scale):  # pragma: no cover - numba
    """``Σ c cᵀ`` over pairs ``q[idx[t]] -> normals[jdx[t]]`` (rows with nan normals skipped).

    ``c = (n_x, n_y, n · perp(q - t) / scale)``: the same matrix as
    `processing.matching.covariance.geometric_information` of those pairs.
    """
    info = np.zeros((3, 3))
    for t in range(idx.size):
        i = idx[t]
        j = jdx[t]
        nx = normals[j, 0]
        ny = normals[j, 1]
        if not (math.isfinite(nx) and math.isfinite(ny)):
            continue
        c2 = (-nx * (q[i, 1] - ty) + ny * (q[i, 0] - tx)) / scale
        info[0, 0] += nx * nx
        info[0, 1] += nx * ny
        info[0, 2] += nx * c2
        info[1, 1] += ny * ny
        info[1, 2] += ny * c2
        info[2, 2] += c2 * c2
    info[1, 0] = info[0, 1]
    info[2, 0] = info[0, 2]
    info[2, 1] = info[1, 2]
    return info


def inverse_condition(q, normals, idx, jdx, x, scale: float) -> float:
    """Smallest over largest eigenvalue of the geometric information of pairs (0 for none).

    The pairs ``q[idx] -> normals[jdx]`` (points in the reference frame at the estimate ``x``,
    fitted reference normals) give the scale-normalised information that
    `processing.matching.finish` tests against ``degeneracy_threshold`` to decide the
    ``degenerate`` status.
    """
    if idx.size == 0:
        return 0.0
    info = _pair_information(q, normals, idx, jdx, x[0], x[1], scale if scale > 0 else 1.0)
    w = np.linalg.eigvalsh(info)
    return float(w[0] / w[-1]) if w[-1] > 0.0 else 0.0


def cuts_constraints(before: float, after: float, threshold: float) -> bool:
    """Whether a smaller gate turns pairs that constrain every direction into degenerate ones.

    ``before`` and ``after`` are the `inverse_condition` of the pairs with the previous and the
    new gate; the new gate cuts constraints when ``before >= threshold > after`` (the test of
    the ``degenerate`` status, `processing.matching.finish`).

    Examples
    --------
    >>> cuts_constraints(0.03, 1e-7, 0.01), cuts_constraints(1e-3, 1e-7, 0.01)
    (True, False)
    """
    return before >= threshold > after


@numba.njit(cache=True)
def line_pairs(q, m, joined, corner, wrap, j1):  # pragma: no cover - numba
    """Censi's (2008) second point j2, point-to-line error and segment normal of each point.

    ``j1[i]`` is the reference point nearest to ``q[i]`` (``len(m)`` when none); ``j2[i]`` is
    whichever of its two beam-order neighbours on the same straight surface (``joined``) is
    nearer to ``q[i]``, or -1 when neither is. One refinement: a point whose nearest reference
    point ends a surface at a corner (``corner``) gets no pair, since it may well lie on the
    surface across the corner. Returns ``(j2, err, normals)`` with ``err`` the signed distance
    of ``q[i]`` to the line through ``m[j1]`` and ``m[j2]``.
    """
    nq = q.shape[0]
    nm = m.shape[0]
    j2 = np.full(nq, -1, dtype=np.int64)
    err = np.zeros(nq)
    nrm = np.zeros((nq, 2))
    for i in range(nq):
        j = j1[i]
        if j >= nm:
            continue
        prev = j - 1 if j > 0 else (nm - 1 if wrap else -1)
        if corner[j] or (prev >= 0 and corner[prev]):
            continue
        best = -1
        bd = np.inf
        prev_ok = prev >= 0 and joined[prev]
        if prev_ok:
            dx = q[i, 0] - m[prev, 0]
            dy = q[i, 1] - m[prev, 1]
            bd = dx * dx + dy * dy
            best = prev
        nxt = j + 1 if j + 1 < nm else (0 if wrap else -1)
        next_ok = nxt >= 0 and nxt != prev and joined[j]
        if next_ok:
            dx = q[i, 0] - m[nxt, 0]
            dy = q[i, 1] - m[nxt, 1]
            if dx * dx + dy * dy < bd:
                best = nxt
        if best < 0:
            continue
        tx = m[best, 0] - m[j, 0]
        ty = m[best, 1] - m[j, 1]
        ln = math.hypot(tx, ty)
        if ln <= 0.0:
            continue
        nx = -ty / ln
        ny = tx / ln
        j2[i] = best
        nrm[i, 0] = nx
        nrm[i, 1] = ny
        err[i] = nx * (q[i, 0] - m[j, 0]) + ny * (q[i, 1] - m[j, 1])
    return j2, err, nrm


@numba.njit(cache=True)
def line_step(p, m, nrm, idx, jdx):  # pragma: no cover - numba
    """Censi's (2008) closed-form minimiser of ``Σ_t (n_i · (R p_i + t - m_j))²``.

    Pairs ``i = idx[t]``, ``j = jdx[t]``; ``nrm[i]`` is the unit normal of the target line
    through ``m[j]``. With ``x = (t_x, t_y, cos θ, sin θ)`` the cost is ``xᵀ M x - 2 gᵀ x``
    under ``x_3² + x_4² = 1``; eliminating ``t`` leaves ``(S + λ I) r = h`` for the rotation
    part ``r``, and ``|r| = 1`` is a fourth-order polynomial in the multiplier ``λ``. Every real
    root is tried and the one with the least cost kept. Returns ``(x, y, theta, ok)``.
    """
    mm = np.zeros((4, 4))
    gv = np.zeros(4)
    for t in range(idx.size):
        i = idx[t]
        j = jdx[t]
        nx = nrm[i, 0]
        ny = nrm[i, 1]
        px = p[i, 0]
        py = p[i, 1]
        v0 = nx
        v1 = ny
        v2 = nx * px + ny * py
        v3 = ny * px - nx * py
        b = nx * m[j, 0] + ny * m[j, 1]
        vv = (v0, v1, v2, v3)
        for r in range(4):
            gv[r] += b * vv[r]
            for c in range(r, 4):
                mm[r, c] += vv[r] * vv[c]
    for r in range(4):
        for c in range(r):
            mm[r, c] = mm[c, r]
    # Schur complement of the translation block: S = D - B^T A^-1 B, h = g_r - B^T A^-1 g_t.
    # A is regularised so that a degenerate (corridor) geometry stays solvable.
    reg = 1e-12 * (mm[0, 0] + mm[1, 1]) + 1e-300
    a00 = mm[0, 0] + reg
    a11 = mm[1, 1] + reg
    a01 = mm[0, 1]
    det_a = a00 * a11 - a01 * a01
    ainv = np.empty((2, 2))
    ainv[0, 0] = a11 / det_a
    ainv[1, 1] = a00 / det_a
    ainv[0, 1] = -a01 / det_a
    ainv[1, 0] = -a01 / det_a
    bb = mm[:2, 2:].copy()
    # W = A^-1 B (2x2), then S = D - B^T W.
    w = np.empty((2, 2))
    for r in range(2):
        for c in range(2):
            w[r, c] = ainv[r, 0] * bb[0, c] + ainv[r, 1] * bb[1, c]
    s = np.empty((2, 2))
    h = np.empty(2)
    for r in range(2):
        for c in range(2):
            s[r, c] = mm[2 + r, 2 + c] - (bb[0, r] * w[0, c] + bb[1, r] * w[1, c])
        h[r] = gv[2 + r] - (w[0, r] * gv[0] + w[1, r] * gv[1])
    tr = s[0, 0] + s[1, 1]
    det = s[0, 0] * s[1, 1] - s[0, 1] * s[1, 0]
    adj_h0 = s[1, 1] * h[0] - s[0, 1] * h[1]
    adj_h1 = -s[1, 0] * h[0] + s[0, 0] * h[1]
    hh = h[0] * h[0] + h[1] * h[1]
    ah = adj_h0 * h[0] + adj_h1 * h[1]
    aa = adj_h0 * adj_h0 + adj_h1 * adj_h1
    coeffs = np.array([1.0, 2.0 * tr, tr * tr + 2.0 * det - hh, 2.0 * tr * det - 2.0 * ah,
                       det * det - aa])
    roots = np.roots(coeffs.astype(np.complex128))
    best_j = np.inf
    best_c = 1.0
    best_s = 0.0
    ok = False
    for k in range(roots.size):
        lam = roots[k].real
        m00 = s[0, 0] + lam
        m11 = s[1, 1] + lam
        dt = m00 * m11 - s[0, 1] * s[1, 0]
        if dt == 0.0:
            continue
        rc = (m11 * h[0] - s[0, 1] * h[1]) / dt
        rs = (-s[1, 0] * h[0] + m00 * h[1]) / dt
        nr = math.hypot(rc, rs)
        if not nr > 0.0 or not math.isfinite(nr):
            continue
        rc /= nr
        rs /= nr
        jv = (s[0, 0] * rc * rc + 2.0 * s[0, 1] * rc * rs + s[1, 1] * rs * rs
              - 2.0 * (h[0] * rc + h[1] * rs))
        if jv < best_j:
            best_j = jv
            best_c = rc
            best_s = rs
            ok = True
    g0 = gv[0] - bb[0, 0] * best_c - bb[0, 1] * best_s
    g1 = gv[1] - bb[1, 0] * best_c - bb[1, 1] * best_s
    tx = ainv[0, 0] * g0 + ainv[0, 1] * g1
    ty = ainv[1, 0] * g0 + ainv[1, 1] * g1
    return tx, ty, math.atan2(best_s, best_c), ok


@numba.njit(cache=True)
def closest_on_polyline(q, m, joined, wrap, j1):  # pragma: no cover - numba
    """Closest point of each ``q[i]`` on the reference polyline near its nearest sample.

    Besl & McKay (1992, Sec. III-B) define ICP's closest point on a *set of line segments*,
    not only on a point set; the reference scan read as a polyline (segments between
    ``joined`` neighbours, never across breakpoints or corners) is such a set. The closest
    point lies on one of the (at most two) segments that end at the nearest sample
    ``j1[i]`` whenever the polyline is convex there, and at the sample itself otherwise; both
    are tried and the nearer kept. ``j1[i] >= len(m)`` marks a point without a sample.

    Returns ``(foot, dist)``: ``foot`` (K, 2) the closest points (the sample when no segment
    is nearer; undefined where ``j1[i]`` is out of range) and ``dist`` (K,) their distances
    (``inf`` where ``j1[i]`` is out of range).
    """
    nq = q.shape[0]
    nm = m.shape[0]
    foot = np.zeros((nq, 2))
    dist = np.full(nq, np.inf)
    for i in range(nq):
        j = j1[i]
        if j >= nm:
            continue
        bx = m[j, 0]
        by = m[j, 1]
        best = (q[i, 0] - bx) ** 2 + (q[i, 1] - by) ** 2
        fx = bx
        fy = by
        prev = j - 1 if j > 0 else (nm - 1 if wrap else -1)
        nxt = j + 1 if j + 1 < nm else (0 if wrap else -1)
        for k in range(2):
            o = prev if k == 0 else nxt
            if o < 0 or o == j:
                continue
            if k == 0 and not joined[prev]:
                continue
            if k == 1 and not joined[j]:
                continue
            ux = m[o, 0] - bx
            uy = m[o, 1] - by
            uu = ux * ux + uy * uy
            if uu <= 0.0:
                continue
            t = ((q[i, 0] - bx) * ux + (q[i, 1] - by) * uy) / uu
            if t <= 0.0:
                continue
            if t > 1.0:
                t = 1.0
            px = bx + t * ux
            py = by + t * uy
            d2 = (q[i, 0] - px) ** 2 + (q[i, 1] - py) ** 2
            if d2 < best:
                best = d2
                fx = px
                fy = py
        foot[i, 0] = fx
        foot[i, 1] = fy
        dist[i] = math.sqrt(best)
    return foot, dist


@numba.njit(cache=True)
def fitted_line_pairs(q, j1, j2, err, nrm, line_normals, line_feet):  # pragma: no cover
    """Replace each pair's segment ``(j1, j2)`` by the line fitted around ``j1``.

    For every point with a pair (``j2[i] >= 0``) whose reference point has a fitted line
    (`processing.matching.prepared.PreparedScan.line_normals`), the normal becomes that line's
    and the error the signed distance of ``q[i]`` to it. Returns new ``(err, nrm)``.
    """
    e = err.copy()
    out = nrm.copy()
    for i in range(q.shape[0]):
        if j2[i] < 0:
            continue
        j = j1[i]
        nx = line_normals[j, 0]
        ny = line_normals[j, 1]
        if not (math.isfinite(nx) and math.isfinite(ny)):
            continue
        out[i, 0] = nx
        out[i, 1] = ny
        e[i] = nx * (q[i, 0] - line_feet[j, 0]) + ny * (q[i, 1] - line_feet[j, 1])
    return e, out
