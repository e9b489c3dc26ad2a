"""Numba kernels of split-and-merge: orthogonal regression lines, grouping, split and merge.

A line is fitted by total least squares (orthogonal regression) in Hessian normal form,
``x cos(alpha) + y sin(alpha) = rho``: with the centred second moments ``cxx, cxy, cyy`` of the
points, ``alpha = atan2(-2 cxy, cyy - cxx) / 2`` and ``rho = mean_x cos(alpha) + mean_y sin(alpha)``
(Arras & Siegwart 1997, eq. 3-4). The sum of squared orthogonal residuals is the smaller
eigenvalue of the scatter matrix, so ``sigma = sqrt(lambda_min / n)`` is the RMS orthogonal
distance of the points to their line. Moments come from prefix sums, so the fit of any run of
consecutive points costs O(1); pieces are merged by adding their centred moments (the
parallel-axis rule), so a merge test costs O(1) too.

The steps themselves (grouping with bridges over dropouts and isolated readings, split,
merge) are described in `processing.features.lines`.

References
----------
K. O. Arras and R. Y. Siegwart, "Feature extraction and scene interpretation for map-based
navigation and map building", Proc. SPIE 3210, Mobile Robots XII, 1997.
V. Nguyen, A. Martinelli, N. Tomatis and R. Siegwart, "A comparison of line extraction
algorithms using 2D laser rangefinder for indoor mobile robotics", IROS 2005.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "fit_line_sets",
    "fit_lines",
    "fit_sums",
    "hessian",
    "split_and_merge",
    "valid_points",
]

# Relative anisotropy below which a set of points has no direction (all points coincide).
_ISOTROPIC = 1e-12


@njit(cache=True)
def fit_sums(n, sx, sy, sxx, sxy, syy):
    """Orthogonal regression from raw sums of ``n`` points (coordinates relative to any origin).

    Returns ``(mean_x, mean_y, alpha, lambda_min, lambda_max)``: the centroid (same origin as
    the sums), the normal direction ``alpha`` in (-pi/2, pi/2] (not yet oriented, see
    `hessian`) and the two eigenvalues of the scatter matrix (m^2).
    """
    mx = sx / n
    my = sy / n
    cxx = max(sxx - sx * mx, 0.0)
    cyy = max(syy - sy * my, 0.0)
    cxy = sxy - sx * my
    alpha = 0.5 * math.atan2(-2.0 * cxy, cyy - cxx)
    half = 0.5 * (cxx + cyy)
    disc = math.sqrt(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy)
    return mx, my, alpha, max(half - disc, 0.0), half + disc


@njit(cache=True)
def hessian(mx, my, alpha):
    """Orient a normal so that ``rho >= 0``; returns ``(rho, alpha)`` with alpha in (-pi, pi]."""
    rho = mx * math.cos(alpha) + my * math.sin(alpha)
    if rho < 0.0:
        rho = -rho
        alpha += math.pi
    if alpha > math.pi:
        alpha -= 2.0 * math.pi
    elif alpha <= -math.pi:
        alpha += 2.0 * math.pi
    return rho, alpha


@njit(cache=True)
def _is_line(n, lmin, lmax, min_points, max_sigma):
    """Acceptance test: enough points, RMS orthogonal residual below max_sigma, a direction."""
    if n < min_points:
        return False
    if not lmax > 0.0 or lmax - lmin <= _ISOTROPIC * lmax:
        return False
    return math.sqrt(lmin / n) < max_sigma


@njit(cache=True)
def _eig(cxx, cxy, cyy):
    """Eigenvalues ``(lambda_min, lambda_max)`` of a centred scatter matrix."""
    half = 0.5 * (cxx + cyy)
    disc = math.sqrt(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy)
    return max(half - disc, 0.0), half + disc


# --------------------------------------------------------------------------- points


@njit(cache=True)
def valid_points(ranges, angles, valid):
    """Beam indices, points ``r (cos a, sin a)`` (metres) and angles of the valid beams."""
    n = ranges.size
    c = 0
    for i in range(n):
        if valid[i]:
            c += 1
    beams = np.empty(c, dtype=np.int64)
    x = np.empty(c)
    y = np.empty(c)
    t = np.empty(c)
    c = 0
    for i in range(n):
        if valid[i]:
            r, a = ranges[i], angles[i]
            beams[c] = i
            x[c] = r * math.cos(a)
            y[c] = r * math.sin(a)
            t[c] = a
            c += 1
    return beams, x, y, t


# --------------------------------------------------------------------------- grouping


@njit(cache=True)
def _steps(beam, i, j, n_beams):
    """Beam steps from point i forward to point j (cyclically in a full circle)."""
    s = beam[j] - beam[i]
    if s <= 0:
        s += n_beams
    return s


# A gap of s beam steps is bridged when it is at most s times this factor times the spacing of
# the points next to it (the surface goes on at about the same spacing behind the gap).
_SPACING_SLACK = 1.5


@njit(cache=True)
def _joinable(x, y, beam, i, j, n_beams, spacing, max_dist, max_skip, bridge):
    """Whether points i and j (j later in the sweep) may be neighbours of one group.

    With ``bridge`` False, i and j are consecutive valid points: they may when they are at
    most ``max_dist`` apart (the lecture's rule, whatever invalid beams lie between), or
    when at most ``max_skip`` invalid beams lie between them and they are at most
    ``s * min(max_dist, 1.5 * spacing)`` apart, ``s`` the beam steps from i to j and
    ``spacing`` the distance between neighbouring points next to the gap (0 when unknown).
    With ``bridge`` True, valid points lie between them: at most ``max_skip`` beams may, and
    the same two distance rules apply.
    """
    s = _steps(beam, i, j, n_beams)
    if bridge and s - 1 > max_skip:
        return False
    d2 = (x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2
    if d2 <= max_dist * max_dist:
        return True
    if s - 1 > max_skip:
        return False
    lim = s * min(max_dist, _SPACING_SLACK * spacing)
    return d2 <= lim * lim


@njit(cache=True)
def _dist(x, y, i, j):
    return math.hypot(x[j] - x[i], y[j] - y[i])


@njit(cache=True)
def _side_spacing(x, y, seq, prev, p, r, stop, max_dist):
    """Spacing next to the gap between positions p and r of ``seq``.

    The larger of the distances prev-p (``prev`` the kept position before p in its group, or
    -1) and r-(r + 1) (when r + 1 < stop), counting only distances up to ``max_dist``.
    """
    m = seq.size
    sp = 0.0
    if prev >= 0:
        d = _dist(x, y, seq[prev % m], seq[p % m])
        if d <= max_dist:
            sp = d
    if r + 1 < stop:
        d = _dist(x, y, seq[r % m], seq[(r + 1) % m])
        if d <= max_dist:
            sp = max(sp, d)
    return sp


@njit(cache=True)
def _bridge(x, y, beam, n_beams, seq, prev, p, stop, max_dist, max_skip):
    """Bridge a cut after position p: the first later position r that may join it.

    ``r`` runs from ``p + 2`` up to ``stop`` (exclusive, positions taken modulo ``seq.size``)
    while at most ``max_skip`` beams lie between p and r (`_joinable`); the positions
    strictly between them would be left out, and must be isolated (farther than
    ``max_dist`` from p and from r). Returns -1 when there is none.
    """
    m = seq.size
    for r in range(p + 2, stop):
        if _steps(beam, seq[p % m], seq[r % m], n_beams) - 1 > max_skip:
            break
        sp = _side_spacing(x, y, seq, prev, p, r, stop, max_dist)
        if not _joinable(x, y, beam, seq[p % m], seq[r % m], n_beams, sp, max_dist, max_skip,
                         True):  # fmt: skip
            continue
        # The points left out must be isolated: farther than max_dist from both ends (else
        # they begin the surface that r is on).
        isolated = True
        for k in range(p + 1, r):
            if (_dist(x, y, seq[k % m], seq[r % m]) <= max_dist
                    or _dist(x, y, seq[k % m], seq[p % m]) <= max_dist):  # fmt: skip
                isolated = False
                break
        if isolated:
            return r
    return -1


@njit(cache=True)
def _group_pass(x, y, beam, n_beams, seq, keep, brk, max_dist, max_skip):
    """Group the points ``seq`` (in sweep order) greedily from the first one.

    Consecutive points are neighbours when `_joinable` (across invalid beams only). A cut
    after a point is bridged when a later point within ``max_skip`` beams may join it; the
    points between are then left out (``keep`` False). ``brk[p]`` marks the last position of
    each group but the last.
    """
    m = seq.size
    d2max = max_dist * max_dist
    p = 0
    prev = -1
    while p < m - 1:
        i, j = seq[p], seq[p + 1]
        if (x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2 <= d2max or (
            max_skip > 0
            and _joinable(x, y, beam, i, j, n_beams,
                          _side_spacing(x, y, seq, prev, p, p + 1, m, max_dist),
                          max_dist, max_skip, False)
        ):  # fmt: skip
            prev = p
            p += 1
            continue
        r = _bridge(x, y, beam, n_beams, seq, prev, p, m, max_dist, max_skip) if max_skip else -1
        if r >= 0:
            keep[p + 1 : r] = False
            prev = p
            p = r
        else:
            brk[p] = True
            prev = -1
            p += 1


@njit(cache=True)
def _farthest_point(x, y, i, keep):
    """Index of the kept point farthest from point i."""
    best, k = -1.0, i
    for p in range(x.size):
        if not keep[p]:
            continue
        d = (x[p] - x[i]) ** 2 + (y[p] - y[i]) ** 2
        if d > best:
            best, k = d, p
    return k


@njit(cache=True)
def _grouping(x, y, beam, n_beams, full_circle, max_dist, max_skip):
    """Processing order, kept points and group ends (see `split_and_merge`)."""
    m = x.size
    seq = np.arange(m)
    keep = np.ones(m, dtype=np.bool_)
    brk = np.zeros(m, dtype=np.bool_)
    _group_pass(x, y, beam, n_beams, seq, keep, brk, max_dist, max_skip)
    ring = False
    if full_circle and m >= 3:
        first = -1
        for p in range(m - 1):
            if brk[p]:
                first = p
                break
        if first >= 0:
            # Start after the first cut, so that a wall across the seam is one group.
            seq = np.concatenate((seq[first + 1 :], seq[: first + 1]))
            keep[:] = True
            brk[:] = False
            _group_pass(x, y, beam, n_beams, seq, keep, brk, max_dist, max_skip)
        elif _joinable(x, y, beam, m - 1, 0, n_beams,
                       _side_spacing(x, y, seq, m - 2, m - 1, m, 2 * m - 2, max_dist),
                       max_dist, max_skip, False):  # fmt: skip
            ring = True
        else:
            # The seam itself: bridge it over points at the start of the sweep.
            r = _bridge(x, y, beam, n_beams, seq, m - 2, m - 1, 2 * m - 2, max_dist, max_skip)
            if r >= 0:
                keep[: r - m] = False
                ring = True
        if ring:
            nk = 0
            f0 = -1
            for p in range(m):
                if keep[p]:
                    nk += 1
                    if f0 < 0:
                        f0 = p
            if nk < 3:
                ring = False
            else:
                # A closed contour: start it at one end of a long chord (the point farthest
                # from the point farthest from the first point); for polygonal rooms a corner.
                k1 = _farthest_point(x, y, f0, keep)
                k2 = _farthest_point(x, y, k1, keep)
                seq = np.concatenate((seq[k2:], seq[:k2]))
                keep = np.concatenate((keep[k2:], keep[:k2]))
                brk[:] = False
    if m > 0 and not ring:
        brk[m - 1] = True
    # Compact: the kept points in processing order, and the group of each.
    nk = 0
    for p in range(m):
        if keep[p]:
            nk += 1
    order = np.empty(nk, dtype=np.int64)
    group_start = np.empty(nk + 1, dtype=np.int64)
    group_end = np.empty(nk + 1, dtype=np.int64)
    ng = 0
    c = 0
    gs = 0
    for p in range(m):
        if keep[p]:
            order[c] = seq[p]
            c += 1
        if brk[p] and c > gs:
            group_start[ng], group_end[ng] = gs, c - 1
            ng += 1
            gs = c
    if ring and nk > 0:
        group_start[0], group_end[0] = 0, nk - 1
        ng = 1
    return order, ring, group_start[:ng].copy(), group_end[:ng].copy()


# --------------------------------------------------------------------------- split


@njit(cache=True)
def _range_sums(pre, s, e):
    """Sums over positions s..e (inclusive)."""
    out = np.empty(6)
    for j in range(6):
        out[j] = pre[e + 1, j] - pre[s, j]
    return out


@njit(cache=True)
def _farthest_from_chord(xs, ys, s, e):
    """Interior position of s..e farthest from the chord s-e (from point s if they coincide)."""
    x0, y0 = xs[s], ys[s]
    dx, dy = xs[e] - x0, ys[e] - y0
    chord = math.hypot(dx, dy)
    best, kbest = -1.0, s + 1
    for k in range(s + 1, e):
        if chord > 0.0:
            d = abs((xs[k] - x0) * dy - (ys[k] - y0) * dx)
        else:
            d = math.hypot(xs[k] - x0, ys[k] - y0)
        if d > best:
            best, kbest = d, k
    return kbest


@njit(cache=True)
def _moments(pre, s, e, x0, y0):
    """``[n, mean_x, mean_y, cxx, cxy, cyy]`` of positions s..e (absolute mean, centred)."""
    t = _range_sums(pre, s, e)
    n = t[0]
    mx, my = t[1] / n, t[2] / n
    out = np.empty(6)
    out[0] = n
    out[1], out[2] = mx + x0, my + y0
    out[3] = max(t[3] - t[1] * mx, 0.0)
    out[4] = t[4] - t[1] * my
    out[5] = max(t[5] - t[2] * my, 0.0)
    return out


@njit(cache=True)
def _combine(a, b):
    """Moments of the union of two point sets (parallel-axis rule)."""
    n = a[0] + b[0]
    dx, dy = b[1] - a[1], b[2] - a[2]
    f = a[0] * b[0] / n
    out = np.empty(6)
    out[0] = n
    out[1] = a[1] + dx * b[0] / n
    out[2] = a[2] + dy * b[0] / n
    out[3] = a[3] + b[3] + f * dx * dx
    out[4] = a[4] + b[4] + f * dx * dy
    out[5] = a[5] + b[5] + f * dy * dy
    return out


@njit(cache=True)
def _moments_ok(mo, min_points, max_sigma):
    lmin, lmax = _eig(mo[3], mo[4], mo[5])
    return _is_line(mo[0], lmin, lmax, min_points, max_sigma)


@njit(cache=True)
def _without(mo, x, y):
    """Moments of a point set without one of its points ``(x, y)``.

    The parallel-axis rule backwards; the set must hold at least two points.
    """
    n = mo[0]
    n1 = n - 1.0
    dx, dy = x - mo[1], y - mo[2]
    f = n / n1
    out = np.empty(6)
    out[0] = n1
    out[1] = mo[1] - dx / n1
    out[2] = mo[2] - dy / n1
    out[3] = max(mo[3] - f * dx * dx, 0.0)
    out[4] = mo[4] - f * dx * dy
    out[5] = max(mo[5] - f * dy * dy, 0.0)
    return out


@njit(cache=True)
def _with(mo, x, y):
    """Moments of a point set with the point ``(x, y)`` added."""
    one = np.zeros(6)
    one[0], one[1], one[2] = 1.0, x, y
    return _combine(mo, one)


# Floor of |cos| of the angle between a beam and a line's normal in the breakpoint test (a
# line nearly along the beams would otherwise give its points no noise at all).
_MIN_COS = 0.05


@njit(cache=True)
def _scaled_residual(mo, x, y):
    """Squared orthogonal distance of ``(x, y)`` from the regression line of the moments, scaled.

    In units of the orthogonal noise a range error gives there: divided by ``|cos|`` of the
    angle between the point's beam and the line's normal (at least `_MIN_COS`).
    """
    a = 0.5 * math.atan2(-2.0 * mo[4], mo[5] - mo[3])
    ca, sa = math.cos(a), math.sin(a)
    d = (x - mo[1]) * ca + (y - mo[2]) * sa
    r = math.hypot(x, y)
    c = abs(x * ca + y * sa) / r if r > 0.0 else 1.0
    c = max(c, _MIN_COS)
    return (d / c) ** 2


@njit(cache=True)
def _refine_breakpoints(xs, ys, gid, ps, pe, head, tail, first, last, mom, nl, min_points,
                        max_sigma):  # fmt: skip
    """Move the junction of every two touching lines to where the points fit best.

    Lines ``w`` and ``w + 1`` touch when the first position of ``w + 1`` follows the last
    one of ``w`` in the same group. The ``h`` points on each side of the junction (``h`` =
    ``min_points``, at most half of either line and fewer than its end piece) form a window;
    both lines are fitted without them, and the junction moves to the place in the window
    where the squared orthogonal distances of the window points to the line they are given
    to, each over the orthogonal noise of a range error (`_scaled_residual`), sum to the
    least (the likelihood of the window for independent range errors of one standard
    deviation). The current junction wins ties, and a move is kept only when both lines stay
    lines (``min_points``, ``sigma < max_sigma``). Updates the piece ranges, the line ends
    and the moments in place; returns the number of points moved.
    """
    moved = 0
    for w in range(nl - 1):
        v = w + 1
        j0 = last[w]
        if gid[j0] != gid[first[v]] or first[v] != j0 + 1:
            continue
        na, nb = int(mom[w, 0]), int(mom[v, 0])
        h = min(min_points, na // 2, nb // 2, pe[tail[w]] - ps[tail[w]],
                pe[head[v]] - ps[head[v]])  # fmt: skip
        if h < 1:
            continue
        core_a = mom[w].copy()
        core_b = mom[v].copy()
        for q in range(h):
            core_a = _without(core_a, xs[j0 - q], ys[j0 - q])
            core_b = _without(core_b, xs[j0 + 1 + q], ys[j0 + 1 + q])
        # cost(j): window points up to j go to w, the others to v; j in j0 - h .. j0 + h.
        cost = 0.0
        for q in range(j0 - h + 1, j0 + h + 1):
            if q <= j0:
                cost += _scaled_residual(core_a, xs[q], ys[q])
            else:
                cost += _scaled_residual(core_b, xs[q], ys[q])
        best, best_j = cost, j0
        c = cost
        for j in range(j0 + 1, j0 + h + 1):  # point j moves from v to w
            c += _scaled_residual(core_a, xs[j], ys[j]) - _scaled_residual(core_b, xs[j], ys[j])
            if c < best:
                best, best_j = c, j
        c = cost
        for j in range(j0 - 1, j0 - h - 1, -1):  # point j + 1 moves from w to v
            q = j + 1
            c += _scaled_residual(core_b, xs[q], ys[q]) - _scaled_residual(core_a, xs[q], ys[q])
            if c < best:
                best, best_j = c, j
        k = j0 - best_j  # points moved from w to v (negative: from v to w)
        if k == 0:
            continue
        a = mom[w].copy()
        b = mom[v].copy()
        if k > 0:
            for q in range(best_j + 1, j0 + 1):
                a = _without(a, xs[q], ys[q])
                b = _with(b, xs[q], ys[q])
        else:
            for q in range(j0 + 1, best_j + 1):
                b = _without(b, xs[q], ys[q])
                a = _with(a, xs[q], ys[q])
        if not (_moments_ok(a, min_points, max_sigma) and _moments_ok(b, min_points,
                                                                      max_sigma)):  # fmt: skip
            continue
        mom[w] = a
        mom[v] = b
        pe[tail[w]] -= k
        ps[head[v]] -= k
        last[w] -= k
        first[v] -= k
        moved += abs(k)
    return moved


@njit(cache=True)
def _chain_scale(xs, ys, ps, pe, nxt, head, mo, skip):
    """Mean scaled squared residual (`_scaled_residual`) of a line's points but ``skip``."""
    total = 0.0
    count = 0
    q = head
    while q >= 0:
        for p in range(ps[q], pe[q] + 1):
            if p != skip:
                total += _scaled_residual(mo, xs[p], ys[p])
                count += 1
        q = nxt[q]
    return total / count if count > 0 else 0.0


@njit(cache=True)
def _trim_ends(xs, ys, ps, pe, nxt, head, tail, first, last, mom, nl, min_points, max_sigma,
               end_sigmas, noise_floor):  # fmt: skip
    """Unassign end points that are outliers of their line; returns how many.

    The last point of a line, then its first point, is tested against the regression line
    of the other points: it is dropped when its scaled squared residual
    (`_scaled_residual`) exceeds ``end_sigmas**2`` times the mean of those of the other
    points, or of ``noise_floor**2`` (m^2) if that is larger (an ``end_sigmas``-sigma test in
    the noise of a range error across the line, never finer than the stated range noise),
    while the line keeps ``min_points`` points, its end piece a point, and stays a line.
    Each end is tested again after a drop.
    """
    k2 = end_sigmas * end_sigmas
    floor2 = noise_floor * noise_floor
    dropped = 0
    for w in range(nl):
        for side in range(2):
            while mom[w, 0] - 1.0 >= min_points:
                if side == 0:
                    if pe[tail[w]] <= ps[tail[w]]:
                        break
                    p = last[w]
                else:
                    if pe[head[w]] <= ps[head[w]]:
                        break
                    p = first[w]
                rest = _without(mom[w], xs[p], ys[p])
                e2 = _scaled_residual(rest, xs[p], ys[p])
                s2 = max(_chain_scale(xs, ys, ps, pe, nxt, head[w], rest, p), floor2)
                if not (e2 > k2 * s2 and _moments_ok(rest, min_points, max_sigma)):
                    break
                mom[w] = rest
                if side == 0:
                    pe[tail[w]] -= 1
                    last[w] -= 1
                else:
                    ps[head[w]] += 1
                    first[w] += 1
                dropped += 1
    return dropped


@njit(cache=True)
def _adjacent(xs, ys, bs, n_beams, gid, ring, a, b, max_dist, max_skip):
    """Whether the line ending at position a and the one starting at position b are neighbours.

    Consecutive positions of one group always are (in a closed contour also the last and the
    first position); otherwise (points left out or unassigned between them, or a cut) the
    two points must be `_joinable`, with the spacing of the lines' own points next to them.
    """
    m = xs.size
    if gid[a] == gid[b] and (b == a + 1 or (ring and a == m - 1 and b == 0)):
        return True
    sp = 0.0
    if a >= 1 and gid[a - 1] == gid[a]:
        d = _dist(xs, ys, a - 1, a)
        if d <= max_dist:
            sp = d
    if b + 1 < m and gid[b + 1] == gid[b]:
        d = _dist(xs, ys, b, b + 1)
        if d <= max_dist:
            sp = max(sp, d)
    return _joinable(xs, ys, bs, a, b, n_beams, sp, max_dist, max_skip, True)


@njit(cache=True)
def _merge_lines(xs, ys, bs, n_beams, gid, ring, full_circle, nxt, head, tail, first, last, mom,
                 nl, max_dist, max_skip, min_points, max_sigma):  # fmt: skip
    """Merge neighbouring lines while their union is a line, until nothing changes.

    Each line is a chain of pieces (``head``, ``nxt``, ``tail``); the arrays of the first
    ``nl`` lines are updated in place. Returns the number of lines left.
    """
    changed = nl > 1
    while changed:
        changed = False
        w = 0
        for r in range(1, nl):
            if _adjacent(xs, ys, bs, n_beams, gid, ring, last[w], first[r], max_dist,
                         max_skip):  # fmt: skip
                both = _combine(mom[w], mom[r])
                if _moments_ok(both, min_points, max_sigma):
                    mom[w] = both
                    nxt[tail[w]] = head[r]
                    tail[w] = tail[r]
                    last[w] = last[r]
                    changed = True
                    continue
            w += 1
            mom[w] = mom[r]
            head[w], tail[w], first[w], last[w] = head[r], tail[r], first[r], last[r]
        nl = w + 1
        if full_circle and nl >= 2:
            w = nl - 1
            if _adjacent(xs, ys, bs, n_beams, gid, ring, last[w], first[0], max_dist,
                         max_skip):  # fmt: skip
                both = _combine(mom[w], mom[0])
                if _moments_ok(both, min_points, max_sigma):
                    # Across the seam: the last line absorbs the first.
                    mom[w] = both
                    nxt[tail[w]] = head[0]
                    tail[w] = tail[0]
                    last[w] = last[0]
                    for r in range(nl - 1):
                        mom[r] = mom[r + 1]
                        head[r], tail[r] = head[r + 1], tail[r + 1]
                        first[r], last[r] = first[r + 1], last[r + 1]
                    nl -= 1
                    changed = nl > 1

    return nl


@njit(cache=True)
def split_and_merge(x, y, beam, n_beams, full_circle, max_dist, max_sigma, min_points, merge,
                    max_skip, min_length, refine, end_sigmas, noise_floor):  # fmt: skip
    """Group, split and merge points given in beam order.

    Parameters
    ----------
    x, y : ndarray, shape (M,)
        Valid points in beam order, metres.
    beam : ndarray, shape (M,) int64
        Beam index of each point (strictly increasing).
    n_beams : int
        Beams in the scan (for the steps across the seam of a full circle).
    full_circle : bool
        Whether the last point neighbours the first (a 360-degree scan).
    max_dist, max_sigma : float
        Grouping distance and acceptance threshold, metres.
    min_points : int
        Fewest points on a line.
    merge : bool
        Whether adjacent collinear pieces are merged.
    max_skip : int
        Most beams (invalid readings or isolated points) a group or a merge bridges.
    min_length : float
        Shortest line kept after the merge, metres (0 keeps all).
    refine : bool
        Whether the points where two lines touch are moved to the line they fit best
        (`_refine_breakpoints`), after the merge and before the length test.
    end_sigmas : float
        End points farther than this many sigmas from their line are unassigned
        (`_trim_ends`), after the breakpoints; 0 keeps them.
    noise_floor : float
        Smallest noise scale of that test, metres (the stated range noise).

    Returns
    -------
    order : ndarray, shape (K,) int64
        ``order[pos]`` is the input point at position ``pos`` of the processing order: the
        kept points (those not skipped by a bridge) in beam order, in a full circle rotated to
        start after a cut, or, without any cut, at the point farthest from the point farthest
        from the first point.
    ring : bool
        True when a full circle has no cut at all (one cyclic group).
    group_start, group_end : ndarray, shape (G,) int64
        Inclusive position ranges of the groups.
    line_pos : ndarray, shape (P,) int64
        Positions of the points of every line, line after line, each in sweep order (a line
        merged across the seam of a full circle runs from late to early positions).
    line_off : ndarray, shape (L + 1,) int64
        Line ``l`` is ``line_pos[line_off[l]:line_off[l + 1]]``; lines in processing order.
    """
    order, ring, group_start, group_end = _grouping(
        x, y, beam, n_beams, full_circle, max_dist, max_skip
    )
    m = order.size
    ng = group_start.size
    xs = x[order]
    ys = y[order]
    bs = beam[order]
    gid = np.empty(m, dtype=np.int64)
    for g in range(ng):
        gid[group_start[g] : group_end[g] + 1] = g

    # Prefix sums relative to each group's first point.
    pre = np.zeros((m + 1, 6))
    for g in range(ng):
        gs = group_start[g]
        for p in range(gs, group_end[g] + 1):
            xr = xs[p] - xs[gs]
            yr = ys[p] - ys[gs]
            pre[p + 1, 0] = pre[p, 0] + 1.0
            pre[p + 1, 1] = pre[p, 1] + xr
            pre[p + 1, 2] = pre[p, 2] + yr
            pre[p + 1, 3] = pre[p, 3] + xr * xr
            pre[p + 1, 4] = pre[p, 4] + xr * yr
            pre[p + 1, 5] = pre[p, 5] + yr * yr

    # Split: accepted pieces in processing order with their moments.
    ps = np.empty(m + 1, dtype=np.int64)
    pe = np.empty(m + 1, dtype=np.int64)
    mom = np.empty((m + 1, 6))
    npc = 0
    stack_s = np.empty(m + 1, dtype=np.int64)
    stack_e = np.empty(m + 1, dtype=np.int64)
    for g in range(ng):
        gs0 = group_start[g]
        if ring:
            # A closed contour: cut it first at the point farthest from its first point.
            best, k = -1.0, 1
            for p in range(m):
                d = (xs[p] - xs[0]) ** 2 + (ys[p] - ys[0]) ** 2
                if d > best:
                    best, k = d, p
            k = min(max(k, 1), m - 2)
            stack_s[0], stack_e[0] = k + 1, m - 1
            stack_s[1], stack_e[1] = 0, k
            top = 2
        else:
            stack_s[0], stack_e[0] = gs0, group_end[g]
            top = 1
        while top > 0:
            top -= 1
            s, e = stack_s[top], stack_e[top]
            if e - s + 1 < min_points:
                continue
            mo = _moments(pre, s, e, xs[gs0], ys[gs0])
            if _moments_ok(mo, min_points, max_sigma):
                ps[npc], pe[npc] = s, e
                mom[npc] = mo
                npc += 1
            elif e - s >= 2:
                # Split at the point farthest from the chord; it stays with the left part.
                k = _farthest_from_chord(xs, ys, s, e)
                stack_s[top], stack_e[top] = k + 1, e
                stack_s[top + 1], stack_e[top + 1] = s, k
                top += 2

    # Merge neighbouring lines while their union is a line, until nothing changes. Each line
    # is a chain of pieces: head piece, next piece, ...
    nxt = np.full(npc, -1, dtype=np.int64)
    head = np.arange(npc)
    tail = np.arange(npc)
    first = ps[:npc].copy()
    last = pe[:npc].copy()
    nl = npc
    if merge:
        nl = _merge_lines(xs, ys, bs, n_beams, gid, ring, full_circle, nxt, head, tail, first,
                          last, mom, nl, max_dist, max_skip, min_points, max_sigma)  # fmt: skip

    # Breakpoints: the points where two lines touch go to the line they fit best.
    if refine and nl > 1:
        _refine_breakpoints(xs, ys, gid, ps, pe, head, tail, first, last, mom, nl, min_points,
                            max_sigma)  # fmt: skip

    # End points that are outliers of their line (mixed pixels, the first point behind a jump
    # edge) are unassigned. The lines are not merged again (a round object's chords, cut at
    # their ends, would be).
    if end_sigmas > 0.0:
        _trim_ends(xs, ys, ps, pe, nxt, head, tail, first, last, mom, nl, min_points, max_sigma,
                   end_sigmas, noise_floor)  # fmt: skip

    # Drop the lines shorter than min_length (the distance between the projections of their
    # first and last point onto the line).
    if min_length > 0.0:
        w = 0
        for r in range(nl):
            mo = mom[r]
            a = 0.5 * math.atan2(-2.0 * mo[4], mo[5] - mo[3])
            ca, sa = math.cos(a), math.sin(a)
            pf, pl = first[r], last[r]
            length = abs((xs[pl] - xs[pf]) * -sa + (ys[pl] - ys[pf]) * ca)
            if length >= min_length:
                head[w] = head[r]
                w += 1
        nl = w

    # Flatten the chains.
    line_off = np.zeros(nl + 1, dtype=np.int64)
    count = 0
    for li in range(nl):
        q = head[li]
        while q >= 0:
            count += pe[q] - ps[q] + 1
            q = nxt[q]
        line_off[li + 1] = count
    line_pos = np.empty(count, dtype=np.int64)
    c = 0
    for li in range(nl):
        q = head[li]
        while q >= 0:
            for p in range(ps[q], pe[q] + 1):
                line_pos[c] = p
                c += 1
            q = nxt[q]
    return order, ring, group_start, group_end, line_pos, line_off


# --------------------------------------------------------------------------- final fit


@njit(cache=True)
def fit_line_sets(xs, ys, ts, sig, pos, off):
    """Final fit, endpoints and (rho, alpha) covariance of every line.

    Parameters
    ----------
    xs, ys, ts, sig : ndarray, shape (M,)
        Points (metres), beam angles (radians) and range standard deviations (metres).
    pos : ndarray, shape (P,) int64
        Indices into the points of every line, line after line, each in sweep order.
    off : ndarray, shape (L + 1,) int64
        Line ``l`` is ``pos[off[l]:off[l + 1]]`` (at least two points each).

    Returns
    -------
    rho, alpha, sigma : ndarray, shape (L,)
        Hessian normal form (m, rad) and RMS orthogonal residual (m) of each line.
    ends : ndarray, shape (L, 4)
        ``[x1, y1, x2, y2]``: projections of the first and last point onto the line, metres.
    cov : ndarray, shape (L, 3)
        ``[var(rho), cov(rho, alpha), var(alpha)]`` in m^2, m rad, rad^2, by first-order
        propagation of independent range errors through the regression (angles exact).
    """
    nl = off.size - 1
    rho = np.empty(nl)
    alpha = np.empty(nl)
    sigma = np.empty(nl)
    ends = np.empty((nl, 4))
    cov = np.empty((nl, 3))
    for li in range(nl):
        s, e = off[li], off[li + 1]
        n = e - s
        pf, pl = pos[s], pos[e - 1]
        x0, y0 = xs[pf], ys[pf]
        sx = sy = sxx = sxy = syy = 0.0
        for q in range(s, e):
            p = pos[q]
            xr, yr = xs[p] - x0, ys[p] - y0
            sx += xr
            sy += yr
            sxx += xr * xr
            sxy += xr * yr
            syy += yr * yr
        mxr, myr, a0, lmin, _lmax = fit_sums(float(n), sx, sy, sxx, sxy, syy)
        mx, my = mxr + x0, myr + y0
        r, a = hessian(mx, my, a0)
        ca, sa = math.cos(a), math.sin(a)
        rho[li], alpha[li] = r, a
        sigma[li] = math.sqrt(lmin / n)
        d = xs[pf] * ca + ys[pf] * sa - r
        ends[li, 0], ends[li, 1] = xs[pf] - d * ca, ys[pf] - d * sa
        d = xs[pl] * ca + ys[pl] * sa - r
        ends[li, 2], ends[li, 3] = xs[pl] - d * ca, ys[pl] - d * sa

        # First-order propagation (Arras & Siegwart 1997): d(alpha)/d(r_i), d(rho)/d(r_i).
        cxx = sxx - sx * mxr
        cyy = syy - sy * myr
        cxy = sxy - sx * myr
        nn = cyy - cxx
        dd = -2.0 * cxy
        den = nn * nn + dd * dd
        vrr = vra = vaa = 0.0
        if den > 0.0:
            lever = my * ca - mx * sa
            for q in range(s, e):
                p = pos[q]
                c, sn = math.cos(ts[p]), math.sin(ts[p])
                dx, dy = xs[p] - mx, ys[p] - my
                dn = 2.0 * (dy * sn - dx * c)
                ddd = -2.0 * (dy * c + dx * sn)
                da = 0.5 * (nn * ddd - dd * dn) / den
                dr = (c * ca + sn * sa) / n + lever * da
                v = sig[p] * sig[p]
                vrr += v * dr * dr
                vra += v * dr * da
                vaa += v * da * da
        else:
            vrr = vra = vaa = np.inf
        cov[li, 0], cov[li, 1], cov[li, 2] = vrr, vra, vaa
    return rho, alpha, sigma, ends, cov


@njit(cache=True)
def fit_lines(xs, ys, ts, sig, piece_start, piece_end, piece_line):
    """`fit_line_sets` of the accepted runs of consecutive positions.

    Parameters
    ----------
    xs, ys, ts, sig : ndarray, shape (M,)
        Points (metres), beam angles (radians) and range standard deviations (metres) in
        processing order (positions).
    piece_start, piece_end, piece_line : ndarray, shape (P,)
        Inclusive position ranges and whether each is a line; a range with
        ``piece_end >= M`` wraps around (positions taken modulo M).

    Returns
    -------
    rho, alpha, sigma, ends, cov
        As `fit_line_sets`, one row per accepted piece.
    """
    m = xs.size
    nl = 0
    count = 0
    for i in range(piece_line.size):
        if piece_line[i]:
            nl += 1
            count += piece_end[i] - piece_start[i] + 1
    pos = np.empty(count, dtype=np.int64)
    off = np.zeros(nl + 1, dtype=np.int64)
    c = 0
    li = 0
    for i in range(piece_line.size):
        if not piece_line[i]:
            continue
        for q in range(piece_start[i], piece_end[i] + 1):
            pos[c] = q % m
            c += 1
        li += 1
        off[li] = c
    return fit_line_sets(xs, ys, ts, sig, pos, off)
