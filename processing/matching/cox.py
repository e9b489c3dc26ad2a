"""Map-based pose correction against an a priori map of lines: Cox's method and ICL.

**Cox's method** (I. J. Cox, "Blanche -- an experiment in guidance and navigation of an
autonomous robot vehicle", IEEE Trans. Robotics and Automation 7(2), 1991). The map's segments
are taken as infinite lines ``u_i . v = r_i`` (unit normal ``u_i``, distance ``r_i``), while the
segment's extent decides the correspondence: each scan point, placed in the map by the current
pose estimate, goes to the segment nearest to it (point-to-segment distance), and is dropped
when that distance exceeds a gate. The correction ``b = (t_x, t_y, dtheta)`` -- a rotation by
``dtheta`` about the centroid ``v_m`` of the matched points followed by a translation -- is the
least-squares solution of the linearised point-to-line distances::

    X_i = [u_ix, u_iy, u_i . perp(v_i - v_m)],   y_i = r_i - u_i . v_i,   b = (X^T X)^-1 X^T y

with ``perp(x, y) = (-y, x)``. It is applied, the correspondences are found again, and so on
until the correction falls below epsilon, or the correspondences come back to a set met
before (a cycle; Gauss-Newton on the point-to-line distances). Cox's
covariance of the correction is ``s^2 (X^T X)^-1`` with the residual variance
``s^2 = |y - X b|^2 / (n - 4)`` of the ``n`` matched points; it is carried over to the pose
``(x, y, theta)`` through the Jacobian of the rotation about ``v_m``.

**ICL** (iterative closest line; the line-based variant of Cox's matching, with the line
measurement model of K. O. Arras, "Feature-based robot navigation in known and unknown
environments", PhD thesis, EPFL 2003, and of Siegwart & Nourbakhsh, *Introduction to Autonomous
Mobile Robots*, section 5.6.8). Lines extracted from the scan (`processing.features.
extract_lines`, in the sensor frame, with their ``(rho, alpha)`` covariance ``R``) are
compared in ``(rho, alpha)`` space with the map lines predicted into the sensor frame::

    alpha^ = alpha_m - theta,   rho^ = rho_m - (x cos alpha_m + y sin alpha_m)

Each extracted line goes to the map line with the smallest normalised innovation inside the
gates whose segment overlaps the extracted segment; the pose correction is the weighted least
squares (Gauss-Newton) step ``(sum H^T R^-1 H)^-1 sum H^T R^-1 nu``, iterated to convergence,
and its covariance ``(sum H^T R^-1 H)^-1``. ``R`` is each line's covariance plus a small
diagonal model error (`ICLParams.model_sigma_rho`, `ICLParams.model_sigma_alpha`).

Both return a `processing.matching.MatchResult` whose ``pose`` is the *sensor's* pose in the map
frame (the map is the reference frame), with an honest status: ``converged``,
``max_iterations``, ``too_few_points`` (not enough points/lines or correspondences; the pose is
then the guess) or ``degenerate`` (the geometry leaves a direction unobservable, e.g. a
corridor: no step is taken along it and its variance is ``unobservable_variance``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.stats import chi2

from processing.features import ExtractedLine, LineExtraction, LineParams, extract_lines
from processing.geometry import SegmentIndex, build_segment_index
from processing.matching.result import MatchResult
from processing.types import Pose2D, Scan

__all__ = ["CoxParams", "ICLParams", "LineMap", "cox_match", "icl_match", "prepare_line_map"]


# ----------------------------------------------------------------------------- parameters


def _check_int(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an int, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def _check_float(value, name: str, *, low: float = 0.0, strict: bool = True,
                 high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < low or (strict and v == low) or v >= high:
        lb = "(" if strict else "["
        raise ValueError(f"{name} must be finite and in {lb}{low}, {high}), got {v}")
    return v


@dataclass(frozen=True, slots=True)
class CoxParams:
    """Parameters of `cox_match`.

    Parameters
    ----------
    max_distance : float
        Correspondence gate: a point farther than this from every segment is dropped, metres.
    max_iterations : int
        Gauss-Newton iterations before giving up (status ``"max_iterations"``), >= 1.
    epsilon_xy : float
        Converged when the translation of a correction is below this, metres ...
    epsilon_theta : float
        ... and its rotation below this, radians.
    min_points : int
        Fewer valid points or matched points than this give ``"too_few_points"``, >= 5
        (Cox's ``s^2`` divides by ``n - 4``).
    degeneracy_threshold : float
        A direction whose eigenvalue of the scale-normalised ``X^T X`` (rotation column scaled
        by the RMS distance of the points from their centroid) is below this fraction of the
        largest is unobservable, in [0, 1).
    unobservable_variance : float
        Variance given to unobservable directions and to a failed match, > 0.

    Examples
    --------
    >>> CoxParams(max_distance=0.3).min_points
    10
    >>> CoxParams(min_points=3)
    Traceback (most recent call last):
    ...
    ValueError: min_points must be >= 5, got 3
    """

    max_distance: float = 0.5
    max_iterations: int = 30
    epsilon_xy: float = 1e-5
    epsilon_theta: float = 1e-6
    min_points: int = 10
    degeneracy_threshold: float = 1e-3
    unobservable_variance: float = 1e6

    def __post_init__(self) -> None:
        object.__setattr__(self, "max_distance", _check_float(self.max_distance, "max_distance"))
        object.__setattr__(self, "max_iterations",
                           _check_int(self.max_iterations, "max_iterations", 1))
        for name in ("epsilon_xy", "epsilon_theta"):
            object.__setattr__(self, name, _check_float(getattr(self, name), name, strict=False))
        object.__setattr__(self, "min_points", _check_int(self.min_points, "min_points", 5))
        object.__setattr__(self, "degeneracy_threshold",
                           _check_float(self.degeneracy_threshold, "degeneracy_threshold",
                                        strict=False, high=1.0))
        object.__setattr__(self, "unobservable_variance",
                           _check_float(self.unobservable_variance, "unobservable_variance"))


@dataclass(frozen=True, slots=True)
class ICLParams:
    """Parameters of `icl_match`.

    Parameters
    ----------
    gate_rho : float
        An extracted line matches a map line only when their ``rho`` differ by less than
        this, metres ...
    gate_alpha : float
        ... and their ``alpha`` by less than this, radians.
    model_sigma_rho : float
        Standard deviation of the map and model error added to every extracted line's ``rho``
        variance, metres, >= 0: lines are never exactly straight nor maps exact, and without
        it a short line with strongly correlated ``(rho, alpha)`` errors can outweigh all the
        others (one wrong association then drags the whole solution).
    model_sigma_alpha : float
        The same for ``alpha``, radians, >= 0.
    overlap_margin : float
        The extracted segment, placed in the map, must overlap the map segment extended by this
        at both ends (measured along the map line), metres, >= 0.
    max_iterations : int
        Iterations before giving up, >= 1.
    epsilon_xy, epsilon_theta : float
        Convergence thresholds of a correction, metres and radians.
    gate_probability : float
        With a ``guess_covariance``, an extracted line matches a map line only when the
        Mahalanobis distance of their innovation, ``nu^T (H P H^T + R)^-1 nu``, is below the
        chi-square (2 degrees of freedom) quantile of this probability, in (0, 1).
    min_lines : int
        Fewer extracted lines or matched lines than this give ``"too_few_points"``, >= 2.
    degeneracy_threshold : float
        As in `CoxParams` (rotation scaled by the mean ``rho`` of the matched lines).
    unobservable_variance : float
        As in `CoxParams`.
    line_params : LineParams, optional
        Used to extract lines when `icl_match` is given a `Scan`.

    Examples
    --------
    >>> ICLParams().min_lines
    2
    """

    gate_rho: float = 0.5
    gate_alpha: float = 0.3
    model_sigma_rho: float = 0.02
    model_sigma_alpha: float = 0.01
    overlap_margin: float = 0.2
    max_iterations: int = 30
    epsilon_xy: float = 1e-5
    epsilon_theta: float = 1e-6
    gate_probability: float = 0.999
    min_lines: int = 2
    degeneracy_threshold: float = 1e-3
    unobservable_variance: float = 1e6
    line_params: LineParams | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "gate_rho", _check_float(self.gate_rho, "gate_rho"))
        object.__setattr__(self, "gate_alpha",
                           _check_float(self.gate_alpha, "gate_alpha", high=math.pi))
        for name in ("model_sigma_rho", "model_sigma_alpha"):
            object.__setattr__(self, name, _check_float(getattr(self, name), name, strict=False))
        object.__setattr__(self, "overlap_margin",
                           _check_float(self.overlap_margin, "overlap_margin", strict=False))
        object.__setattr__(self, "max_iterations",
                           _check_int(self.max_iterations, "max_iterations", 1))
        for name in ("epsilon_xy", "epsilon_theta"):
            object.__setattr__(self, name, _check_float(getattr(self, name), name, strict=False))
        object.__setattr__(self, "gate_probability",
                           _check_float(self.gate_probability, "gate_probability", high=1.0))
        object.__setattr__(self, "min_lines", _check_int(self.min_lines, "min_lines", 2))
        object.__setattr__(self, "degeneracy_threshold",
                           _check_float(self.degeneracy_threshold, "degeneracy_threshold",
                                        strict=False, high=1.0))
        object.__setattr__(self, "unobservable_variance",
                           _check_float(self.unobservable_variance, "unobservable_variance"))
        if self.line_params is not None and not isinstance(self.line_params, LineParams):
            raise TypeError(f"line_params must be a LineParams or None, got "
                            f"{type(self.line_params).__name__}")


# ----------------------------------------------------------------------------- the map


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, slots=True, eq=False)
class LineMap:
    """Map segments prepared for `cox_match` and `icl_match`; make one with `prepare_line_map`.

    Attributes
    ----------
    segments : numpy.ndarray, shape (M, 4)
        The segments of non-zero length, ``[x1, y1, x2, y2]``, metres.
    normals : numpy.ndarray, shape (M, 2)
        Unit normals ``(cos alpha, sin alpha)`` of the infinite lines.
    rho : numpy.ndarray, shape (M,)
        Distances of the lines from the origin, metres, >= 0 (``normals . p = rho``).
    alpha : numpy.ndarray, shape (M,)
        Normal angles, radians in (-pi, pi].
    index : SegmentIndex
        Uniform grid over the segments, for the nearest-segment search.
    """

    segments: np.ndarray
    normals: np.ndarray
    rho: np.ndarray
    alpha: np.ndarray
    index: SegmentIndex

    def __len__(self) -> int:
        return int(self.segments.shape[0])


def prepare_line_map(segments) -> LineMap:
    """Prepare map segments for Cox/ICL matching (zero-length segments are dropped).

    Parameters
    ----------
    segments : array_like, shape (M, 4)
        ``[x1, y1, x2, y2]`` rows, metres, finite, at least one of non-zero length.

    Returns
    -------
    LineMap

    Raises
    ------
    ValueError
        For a malformed array or a map without any segment of non-zero length.

    Examples
    --------
    >>> lm = prepare_line_map([[2.0, -1.0, 2.0, 1.0]])
    >>> lm.rho.tolist(), lm.alpha.tolist()
    ([2.0], [0.0])
    """
    if isinstance(segments, LineMap):
        return segments
    seg = np.asarray(segments)
    if seg.dtype.kind not in "fiu":
        raise TypeError(f"segments must be numeric, got dtype {seg.dtype}")
    seg = np.asarray(seg, dtype=np.float64)
    if seg.size == 0:
        seg = seg.reshape(0, 4)
    if seg.ndim != 2 or seg.shape[1] != 4:
        raise ValueError(f"segments must have shape (M, 4), got {seg.shape}")
    if not np.all(np.isfinite(seg)):
        bad = int(np.argmax(~np.all(np.isfinite(seg), axis=1)))
        raise ValueError(f"segments must be finite, got row {bad}: {seg[bad].tolist()}")
    dx = seg[:, 2] - seg[:, 0]
    dy = seg[:, 3] - seg[:, 1]
    keep = np.hypot(dx, dy) > 0
    if not np.any(keep):
        raise ValueError("segments must hold at least one segment of non-zero length, got "
                         f"{seg.shape[0]} segments and none")
    seg, dx, dy = seg[keep], dx[keep], dy[keep]
    alpha = np.arctan2(dx, -dy)
    rho = np.cos(alpha) * seg[:, 0] + np.sin(alpha) * seg[:, 1]
    flip = rho < 0
    rho = np.abs(rho)
    alpha = np.where(flip, alpha + np.pi, alpha)
    alpha = np.mod(alpha + np.pi, 2.0 * np.pi) - np.pi
    alpha = np.where(alpha <= -np.pi, alpha + 2.0 * np.pi, alpha)
    normals = np.column_stack([np.cos(alpha), np.sin(alpha)])
    return LineMap(_ro(seg), _ro(normals), _ro(rho), _ro(alpha), build_segment_index(seg))


# ----------------------------------------------------------------------------- kernels


@numba.njit(cache=True)
def _nearest_segments(q, seg, grid, cell_start, cell_items, gate):  # pragma: no cover - numba
    """For each point the nearest segment within ``gate`` (-1 when none) and its distance."""
    n = q.shape[0]
    out_i = np.full(n, -1, dtype=np.int64)
    out_d = np.full(n, np.inf)
    x0, y0, h = grid[0], grid[1], grid[2]
    nx = int(grid[4])
    ny = int(grid[5])
    for k in range(n):
        px = q[k, 0]
        py = q[k, 1]
        i0 = math.floor((px - gate - x0) / h)
        i1 = math.floor((px + gate - x0) / h)
        j0 = math.floor((py - gate - y0) / h)
        j1 = math.floor((py + gate - y0) / h)
        if i1 < 0 or j1 < 0 or i0 >= nx or j0 >= ny:
            continue
        i0 = max(i0, 0)
        j0 = max(j0, 0)
        i1 = min(i1, nx - 1)
        j1 = min(j1, ny - 1)
        best = gate
        bi = -1
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                c = j * nx + i
                for t in range(cell_start[c], cell_start[c + 1]):
                    s = cell_items[t]
                    ax = seg[s, 0]
                    ay = seg[s, 1]
                    ex = seg[s, 2] - ax
                    ey = seg[s, 3] - ay
                    u = ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey)
                    u = min(max(u, 0.0), 1.0)
                    d = math.hypot(px - ax - u * ex, py - ay - u * ey)
                    if d < best or (d == best and bi >= 0 and s < bi):
                        best = d
                        bi = s
        if bi >= 0:
            out_i[k] = bi
            out_d[k] = best
    return out_i, out_d


# ----------------------------------------------------------------------------- shared


def _as_guess(guess) -> Pose2D:
    if isinstance(guess, Pose2D):
        return guess
    try:
        g = np.asarray(guess, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"guess must be a Pose2D or an array [x, y, theta], got {guess!r}"
                        ) from None
    if g.shape != (3,):
        raise ValueError(f"guess must have shape (3,), got {g.shape}")
    if not np.all(np.isfinite(g)):
        raise ValueError(f"guess must be finite, got {g.tolist()}")
    return Pose2D.from_array(g)


def _points(scan) -> np.ndarray:
    if isinstance(scan, Scan):
        return np.ascontiguousarray(scan.points())
    try:
        p = np.asarray(scan, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"scan must be a Scan or an (N, 2) array of points, got "
                        f"{type(scan).__name__}") from None
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"scan points must have shape (N, 2), got {p.shape}")
    return np.ascontiguousarray(p[np.all(np.isfinite(p), axis=1)])


def _failure(guess: Pose2D, var: float, it: int, n: int, message: str) -> MatchResult:
    return MatchResult(pose=guess, covariance=np.eye(3) * var, information=np.zeros((3, 3)),
                       status="too_few_points", converged=False, iterations=it,
                       residual=math.nan, n_correspondences=n, inverse_condition=math.nan,
                       degenerate_directions=np.eye(3), message=message)


def _split(info_n: np.ndarray, threshold: float):
    """Eigen-split of a normalised information matrix: (w, V, observable mask, inv. cond.)."""
    w, v = np.linalg.eigh(0.5 * (info_n + info_n.T))
    top = float(w[-1])
    if not top > 0:
        return w, v, np.zeros(3, dtype=bool), 0.0
    obs = w > threshold * top
    return w, v, obs, max(float(w[0]), 0.0) / top


def _pinv(w, v, obs) -> np.ndarray:
    vo = v[:, obs]
    return (vo / w[obs]) @ vo.T


def _observable_part(w, v, obs) -> np.ndarray:
    vo = v[:, obs]
    return (vo * w[obs]) @ vo.T


def _unobservable(v, obs, var) -> tuple[np.ndarray, np.ndarray]:
    vu = v[:, ~obs]
    return var * (vu @ vu.T), np.ascontiguousarray(vu.T)


def _status(degenerate: bool, converged: bool) -> str:
    if degenerate:
        return "degenerate"
    return "converged" if converged else "max_iterations"


# ----------------------------------------------------------------------------- Cox


def cox_match(scan, line_map, guess, params: CoxParams | None = None) -> MatchResult:
    """Correct a pose guess by matching scan points to map lines with Cox's method.

    Parameters
    ----------
    scan : Scan or array_like, shape (N, 2)
        The scan (its valid readings) or points in the sensor frame, metres.
    line_map : LineMap or array_like, shape (M, 4)
        The map segments (prepare them once with `prepare_line_map` when matching often).
    guess : Pose2D or array_like, shape (3,)
        Initial sensor pose in the map frame (e.g. from odometry), finite.
    params : CoxParams, optional

    Returns
    -------
    MatchResult
        ``pose`` is the sensor's pose in the map frame; ``covariance`` Cox's
        ``s^2 (X^T X)^-1`` carried to ``(x, y, theta)`` (plus ``unobservable_variance`` along
        unobservable directions); ``information`` its inverse on the observable directions
        and zero along the others; ``residual`` the RMS point-to-line distance of the matched
        points after the last correction (metres).

    Raises
    ------
    TypeError, ValueError
        For a malformed scan, map, guess or params.

    Examples
    --------
    A sensor in the corner of a 4 m x 3 m room, guessed 5 cm and 0.02 rad off:

    >>> room = [[0, 0, 4, 0], [4, 0, 4, 3], [4, 3, 0, 3], [0, 3, 0, 0]]
    >>> a = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    >>> truth = Pose2D(1.0, 1.0, 0.3)
    >>> from processing.geometry import build_segment_index, cast_scan
    >>> r = cast_scan(truth, a, 10.0, index=build_segment_index(room)).ranges
    >>> res = cox_match(Scan(ranges=r, angles=a), room, Pose2D(1.05, 0.97, 0.32))
    >>> res.status, res.pose.is_close(truth, atol=1e-6)
    ('converged', True)
    """
    params = CoxParams() if params is None else params
    if not isinstance(params, CoxParams):
        raise TypeError(f"params must be a CoxParams, got {type(params).__name__}")
    lm = prepare_line_map(line_map)
    guess = _as_guess(guess)
    pts = _points(scan)
    var = params.unobservable_variance
    need = params.min_points
    if pts.shape[0] < need:
        return _failure(guess, var, 0, 0, f"too few valid points: {pts.shape[0]}, need {need}")
    idx_arrays = (lm.index.grid, lm.index.cell_start, lm.index.cell_items)
    x, y, th = guess.x, guess.y, guess.theta
    converged = False
    seen: set[bytes] = set()
    last = b""
    it = 0
    for it in range(1, params.max_iterations + 1):
        c, s = math.cos(th), math.sin(th)
        q = np.empty_like(pts)
        q[:, 0] = x + c * pts[:, 0] - s * pts[:, 1]
        q[:, 1] = y + s * pts[:, 0] + c * pts[:, 1]
        near, _ = _nearest_segments(q, lm.segments, *idx_arrays, params.max_distance)
        m = near >= 0
        n = int(np.count_nonzero(m))
        if n < need:
            return _failure(guess, var, it, n, f"{n} points within {params.max_distance:.3g} m "
                                               f"of a map segment, need {need}")
        qm = q[m]
        u = lm.normals[near[m]]
        vm = qm.mean(axis=0)
        d = qm - vm
        xm = np.column_stack([u[:, 0], u[:, 1], u[:, 1] * d[:, 0] - u[:, 0] * d[:, 1]])
        ym = lm.rho[near[m]] - np.einsum("ij,ij->i", u, qm)
        scale = max(math.sqrt(float(np.mean(np.einsum("ij,ij->i", d, d)))), 1e-9)
        dn = np.array([1.0, 1.0, 1.0 / scale])
        a_n = (xm.T @ xm) * np.outer(dn, dn)
        w, v, obs, inv_cond = _split(a_n, params.degeneracy_threshold)
        if not np.any(obs):
            return _failure(guess, var, it, n, "the matched points constrain no direction")
        b = dn * (_pinv(w, v, obs) @ (dn * (xm.T @ ym)))
        tx, ty, dth = float(b[0]), float(b[1]), float(b[2])
        # Rotate the sensor position about the centroid by dth, then translate.
        cd, sd = math.cos(dth), math.sin(dth)
        rx, ry = x - vm[0], y - vm[1]
        x = vm[0] + cd * rx - sd * ry + tx
        y = vm[1] + sd * rx + cd * ry + ty
        th = math.remainder(th + dth, 2.0 * math.pi)
        if math.hypot(tx, ty) < params.epsilon_xy and abs(dth) < params.epsilon_theta:
            converged = True
            break
        # A correspondence set met before, not in the last iteration: the iteration cycles
        # (points toggling between two lines, at the precision of the data); stop there
        # (the loop detection of CSM's ICP).
        key = near.tobytes()
        if key in seen and key != last:
            converged = True
            break
        seen.add(key)
        last = key
    resid = ym - xm @ b
    s2 = float(resid @ resid) / (n - 4)
    cov_n = s2 * _pinv(w, v, obs)
    extra, dirs = _unobservable(v, obs, var)
    cov_b = (cov_n + extra) * np.outer(dn, dn)
    jac = np.array([[1.0, 0.0, -(y - vm[1])], [0.0, 1.0, x - vm[0]], [0.0, 0.0, 1.0]])
    cov = jac @ cov_b @ jac.T
    # Information: the inverse of the covariance on the observable directions, zero elsewhere.
    info_b = _observable_part(w, v, obs) / max(s2, 1e-30) / np.outer(dn, dn)
    jac_inv = np.linalg.inv(jac)
    info = jac_inv.T @ info_b @ jac_inv
    degenerate = not bool(np.all(obs))
    status = _status(degenerate, converged)
    msg = {"converged": f"converged after {it} iterations",
           "max_iterations": f"no convergence within {it} iterations",
           "degenerate": f"{dirs.shape[0]} unobservable direction(s)"}[status]
    return MatchResult(pose=Pose2D(x, y, th), covariance=0.5 * (cov + cov.T),
                       information=0.5 * (info + info.T), status=status,
                       converged=converged, iterations=it,
                       residual=math.sqrt(float(resid @ resid) / n), n_correspondences=n,
                       inverse_condition=inv_cond, degenerate_directions=dirs, message=msg)


# ----------------------------------------------------------------------------- ICL


def _mahalanobis(nu_rho, nu_alpha, normals, sign, p, r_cov) -> np.ndarray:
    """``nu^T (H P H^T + R_k)^-1 nu`` for every (extracted k, map m) pair, shape (K, M).

    ``H_m = [[-s cos a, -s sin a, 0], [0, 0, -1]]`` (``s`` the sign flip of the prediction).
    """
    c, sn = normals[:, 0], normals[:, 1]
    hph00 = c * c * p[0, 0] + 2.0 * c * sn * p[0, 1] + sn * sn * p[1, 1]
    hph01 = sign * (c * p[0, 2] + sn * p[1, 2])
    hph11 = p[2, 2]
    s00 = hph00[None, :] + r_cov[:, None, 0, 0]
    s01 = hph01[None, :] + r_cov[:, None, 0, 1]
    s11 = hph11 + r_cov[:, None, 1, 1]
    det = s00 * s11 - s01 * s01
    with np.errstate(divide="ignore", invalid="ignore"):
        d2 = (s11 * nu_rho**2 - 2.0 * s01 * nu_rho * nu_alpha + s00 * nu_alpha**2) / det
    return np.where(det > 0, d2, np.inf)


def _lines_of(lines, params: ICLParams) -> tuple[ExtractedLine, ...]:
    if isinstance(lines, Scan):
        return extract_lines(lines, params.line_params).lines
    if isinstance(lines, LineExtraction):
        return lines.lines
    if isinstance(lines, tuple | list) and all(isinstance(ln, ExtractedLine) for ln in lines):
        return tuple(lines)
    raise TypeError("lines must be a Scan, a LineExtraction or a sequence of ExtractedLine, "
                    f"got {type(lines).__name__}")


def icl_match(lines, line_map, guess, params: ICLParams | None = None, *,
              guess_covariance=None) -> MatchResult:
    """Correct a pose guess by matching extracted lines to map lines in ``(rho, alpha)`` space.

    Parameters
    ----------
    lines : Scan, LineExtraction or sequence of ExtractedLine
        Lines in the sensor frame with their covariances (a `Scan` is first run through
        `processing.features.extract_lines` with ``params.line_params``).
    line_map : LineMap or array_like, shape (M, 4)
        The map segments.
    guess : Pose2D or array_like, shape (3,)
        Initial sensor pose in the map frame, finite.
    params : ICLParams, optional
    guess_covariance : array_like, shape (3, 3), optional
        Covariance ``P`` of the guess (e.g. an EKF's prediction). With it, candidate matches
        must also pass the Mahalanobis gate of ``params.gate_probability`` with the innovation
        covariance ``H P H^T + R`` (Arras 2003), and the nearest in that metric wins;
        without it, the nearest in gate-normalised ``(rho, alpha)`` distance.

    Returns
    -------
    MatchResult
        ``pose`` is the sensor's pose in the map frame, ``covariance`` the weighted
        least-squares ``(sum H^T R^-1 H)^-1`` (``information`` its inverse, zero along
        unobservable directions), ``n_correspondences`` the number of matched
        lines and ``residual`` the RMS ``rho`` innovation of the last iteration (metres).

    Examples
    --------
    >>> room = [[0, 0, 4, 0], [4, 0, 4, 3], [4, 3, 0, 3], [0, 3, 0, 0]]
    >>> a = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    >>> truth = Pose2D(1.0, 1.0, 0.3)
    >>> from processing.geometry import build_segment_index, cast_scan
    >>> r = cast_scan(truth, a, 10.0, index=build_segment_index(room)).ranges
    >>> res = icl_match(Scan(ranges=r, angles=a), room, Pose2D(1.1, 0.95, 0.35))
    >>> res.status, res.pose.is_close(truth, atol=1e-3)
    ('converged', True)
    """
    params = ICLParams() if params is None else params
    if not isinstance(params, ICLParams):
        raise TypeError(f"params must be an ICLParams, got {type(params).__name__}")
    lm = prepare_line_map(line_map)
    guess = _as_guess(guess)
    extracted = _lines_of(lines, params)
    prior = None
    if guess_covariance is not None:
        prior = np.asarray(guess_covariance, dtype=np.float64)
        if prior.shape != (3, 3) or not np.all(np.isfinite(prior)):
            raise ValueError(f"guess_covariance must be a finite (3, 3) array, got shape "
                             f"{prior.shape}")
        maha_gate = float(chi2.ppf(params.gate_probability, 2))
    var = params.unobservable_variance
    need = params.min_lines
    if len(extracted) < need:
        return _failure(guess, var, 0, 0, f"too few lines: {len(extracted)}, need {need}")
    z = np.array([[ln.rho, ln.alpha] for ln in extracted])
    model = np.diag([params.model_sigma_rho**2, params.model_sigma_alpha**2])
    r_cov = np.array([ln.covariance + model for ln in extracted])
    r_inv = np.array([np.linalg.pinv(c) for c in r_cov])
    ends = np.array([np.concatenate((ln.start, ln.end)) for ln in extracted])
    seg = lm.segments
    direction = (seg[:, 2:] - seg[:, :2])
    length = np.hypot(direction[:, 0], direction[:, 1])
    direction = direction / length[:, None]
    x, y, th = guess.x, guess.y, guess.theta
    converged = False
    it = 0
    for it in range(1, params.max_iterations + 1):
        # Map lines predicted into the sensor frame, sign-normalised to rho >= 0.
        rho_p = lm.rho - (x * lm.normals[:, 0] + y * lm.normals[:, 1])
        sign = np.where(rho_p < 0, -1.0, 1.0)
        alpha_p = lm.alpha - th + np.where(sign < 0, np.pi, 0.0)
        nu_rho = z[:, None, 0] - np.abs(rho_p)[None, :]
        nu_alpha = np.remainder(z[:, None, 1] - alpha_p[None, :] + np.pi, 2 * np.pi) - np.pi
        # Overlap of the extracted segments (placed in the map) with the map segments.
        c, s = math.cos(th), math.sin(th)
        wx = x + c * ends[:, [0, 2]] - s * ends[:, [1, 3]]
        wy = y + s * ends[:, [0, 2]] + c * ends[:, [1, 3]]
        t = ((wx[:, None, :] - seg[None, :, 0, None]) * direction[None, :, 0, None]
             + (wy[:, None, :] - seg[None, :, 1, None]) * direction[None, :, 1, None])
        lo, hi = t.min(axis=2), t.max(axis=2)
        mg = params.overlap_margin
        overlap = (hi >= -mg) & (lo <= length[None, :] + mg)
        ok = (np.abs(nu_rho) < params.gate_rho) & (np.abs(nu_alpha) < params.gate_alpha) & overlap
        if prior is None:
            score = (nu_rho / params.gate_rho) ** 2 + (nu_alpha / params.gate_alpha) ** 2
        else:
            score = _mahalanobis(nu_rho, nu_alpha, lm.normals, sign, prior, r_cov)
            ok &= score < maha_gate
        score = np.where(ok, score, np.inf)
        best = np.argmin(score, axis=1)
        k = np.flatnonzero(np.isfinite(score[np.arange(len(extracted)), best]))
        n = int(k.size)
        if n < need:
            return _failure(guess, var, it, n, f"{n} lines matched within the gates, "
                                               f"need {need}")
        mm = best[k]
        info = np.zeros((3, 3))
        grad = np.zeros(3)
        nus = np.empty((n, 2))
        for row, (ki, mi) in enumerate(zip(k.tolist(), mm.tolist(), strict=True)):
            h = np.array([[-sign[mi] * lm.normals[mi, 0], -sign[mi] * lm.normals[mi, 1], 0.0],
                          [0.0, 0.0, -1.0]])
            nu = np.array([nu_rho[ki, mi], nu_alpha[ki, mi]])
            nus[row] = nu
            info += h.T @ r_inv[ki] @ h
            grad += h.T @ r_inv[ki] @ nu
        scale = max(float(np.mean(z[k, 0])), 0.1)
        dn = np.array([1.0, 1.0, 1.0 / scale])
        w, v, obs, inv_cond = _split(info * np.outer(dn, dn), params.degeneracy_threshold)
        if not np.any(obs):
            return _failure(guess, var, it, n, "the matched lines constrain no direction")
        # Gauss-Newton step on h(x) = z: x += (H^T R^-1 H)^-1 H^T R^-1 nu.
        step = dn * (_pinv(w, v, obs) @ (dn * grad))
        x, y = x + float(step[0]), y + float(step[1])
        th = math.remainder(th + float(step[2]), 2.0 * math.pi)
        if math.hypot(step[0], step[1]) < params.epsilon_xy and abs(step[2]) < (
                params.epsilon_theta):
            converged = True
            break
    extra, dirs = _unobservable(v, obs, var)
    cov = (_pinv(w, v, obs) + extra) * np.outer(dn, dn)
    info = _observable_part(w, v, obs) / np.outer(dn, dn)
    degenerate = not bool(np.all(obs))
    status = _status(degenerate, converged)
    msg = {"converged": f"converged after {it} iterations",
           "max_iterations": f"no convergence within {it} iterations",
           "degenerate": f"{dirs.shape[0]} unobservable direction(s)"}[status]
    return MatchResult(pose=Pose2D(x, y, th), covariance=0.5 * (cov + cov.T),
                       information=0.5 * (info + info.T), status=status,
                       converged=converged, iterations=it,
                       residual=math.sqrt(float(np.mean(nus[:, 0] ** 2))), n_correspondences=n,
                       inverse_condition=inv_cond, degenerate_directions=dirs, message=msg)
