"""Value types shared by the whole library: poses, scans, segments and lines.

Conventions (DESIGN.md): SI units, angles counter-clockwise with 0 along +x of the frame,
headings wrapped to (-pi, pi]; points are ``(N, 2) float64`` rows; a `Scan` follows
``sensor_msgs/LaserScan`` and REP 117 (``+inf`` no return within range, ``nan`` an erroneous
reading, ``-inf`` too close to measure). Every array held by a value is read-only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Line",
    "Pose2D",
    "Scan",
    "Segment",
    "cartesian_to_polar",
    "polar_to_cartesian",
    "sweep_poses",
    "wrap_angle",
]


def wrap_angle(angle):
    """Wrap angles to the half-open interval (-pi, pi].

    Parameters
    ----------
    angle : float or array_like
        Angle(s) in radians.

    Returns
    -------
    float or numpy.ndarray
        The same angle(s) in (-pi, pi] (a float for scalar input).

    Examples
    --------
    >>> wrap_angle(3 * math.pi / 2)
    -1.5707963267948966
    >>> float(wrap_angle(-math.pi))
    3.141592653589793
    """
    if isinstance(angle, float | int) and not isinstance(angle, bool):
        w = math.fmod(angle + math.pi, 2.0 * math.pi)
        w = w + math.pi if w <= 0.0 else w - math.pi  # fmod keeps the sign: now in (-pi, pi]
        return math.pi if w <= -math.pi else w
    a = np.asarray(angle, dtype=np.float64)
    w = np.mod(a + np.pi, 2.0 * np.pi) - np.pi  # in [-pi, pi)
    w = np.where(w <= -np.pi, w + 2.0 * np.pi, w)
    return float(w) if w.ndim == 0 else w


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64, copy=True)
    a.flags.writeable = False
    return a


def _as_points(points, name: str = "points") -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {p.shape}")
    return p


def _finite_float(value, name: str) -> float:
    if type(value) is float and math.isfinite(value):
        return value
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


@dataclass(frozen=True, slots=True)
class Pose2D:
    """A rigid 2D pose: position in metres and heading in radians.

    ``a @ b`` composes (``b`` expressed in ``a``'s frame), ``a.inverse()`` inverts, and the
    relative motion from ``a`` to ``b`` is ``a.inverse() @ b``. ``theta`` is wrapped to
    (-pi, pi] on construction.

    Parameters
    ----------
    x, y : float
        Position of the frame origin, metres.
    theta : float
        Heading, radians, counter-clockwise from +x.

    Examples
    --------
    >>> a = Pose2D(1.0, 0.0, math.pi / 2)
    >>> a @ Pose2D(1.0, 0.0, 0.0)
    Pose2D(x=1.0, y=1.0, theta=1.5707963267948966)
    >>> (a @ a.inverse()).is_close(Pose2D())
    True
    """

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", _finite_float(self.x, "Pose2D.x"))
        object.__setattr__(self, "y", _finite_float(self.y, "Pose2D.y"))
        theta = _finite_float(self.theta, "Pose2D.theta")
        object.__setattr__(self, "theta", wrap_angle(theta))

    @classmethod
    def _trusted(cls, x: float, y: float, theta: float) -> Pose2D:
        """Build from values the caller guarantees, without checks (private).

        For hot loops that read poses they know to be valid (a simulated body once per
        physics step): the result equals ``Pose2D(x, y, t)`` when ``x``, ``y`` and ``t`` are
        finite Python floats and ``theta`` is ``wrap_angle(t)``. Nothing is checked.
        """
        pose = object.__new__(cls)
        set_ = object.__setattr__
        set_(pose, "x", x)
        set_(pose, "y", y)
        set_(pose, "theta", theta)
        return pose

    @classmethod
    def from_array(cls, a) -> Pose2D:
        """Build a pose from an array ``[x, y, theta]`` (metres, metres, radians)."""
        v = np.asarray(a, dtype=np.float64)
        if v.shape != (3,):
            raise ValueError(f"pose array must have shape (3,), got {v.shape}")
        return cls(float(v[0]), float(v[1]), float(v[2]))

    def as_array(self) -> np.ndarray:
        """Return ``[x, y, theta]`` as a new ``(3,) float64`` array."""
        return np.array([self.x, self.y, self.theta], dtype=np.float64)

    @property
    def position(self) -> np.ndarray:
        """Position ``[x, y]`` in metres, shape ``(2,)``."""
        return np.array([self.x, self.y], dtype=np.float64)

    def rotation(self) -> np.ndarray:
        """The 2x2 rotation matrix of the heading."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return np.array([[c, -s], [s, c]])

    def __matmul__(self, other: Pose2D) -> Pose2D:
        if not isinstance(other, Pose2D):
            return NotImplemented
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            self.theta + other.theta,
        )

    def inverse(self) -> Pose2D:
        """The inverse pose, so that ``p @ p.inverse()`` is the identity."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(-c * self.x - s * self.y, s * self.x - c * self.y, -self.theta)

    def transform(self, points) -> np.ndarray:
        """Map points from this pose's frame into the parent frame.

        Parameters
        ----------
        points : array_like, shape (N, 2)
            Points in this frame, metres.

        Returns
        -------
        numpy.ndarray, shape (N, 2)
            The points in the parent frame, metres.
        """
        p = _as_points(points)
        c, s = math.cos(self.theta), math.sin(self.theta)
        out = np.empty_like(p)
        out[:, 0] = self.x + c * p[:, 0] - s * p[:, 1]
        out[:, 1] = self.y + s * p[:, 0] + c * p[:, 1]
        return out

    def interpolate(self, other: Pose2D, s: float) -> Pose2D:
        """Pose a fraction ``s`` of the way to ``other`` (linear in x, y and wrapped heading)."""
        dth = wrap_angle(other.theta - self.theta)
        return Pose2D(
            self.x + s * (other.x - self.x),
            self.y + s * (other.y - self.y),
            self.theta + s * dth,
        )

    def distance(self, other: Pose2D) -> float:
        """Euclidean distance between the two positions, metres."""
        return math.hypot(other.x - self.x, other.y - self.y)

    def is_close(self, other: Pose2D, atol: float = 1e-9) -> bool:
        """Whether positions agree within ``atol`` metres and headings within ``atol`` rad."""
        return (
            abs(self.x - other.x) <= atol
            and abs(self.y - other.y) <= atol
            and abs(wrap_angle(self.theta - other.theta)) <= atol
        )


def sweep_poses(start: Pose2D, end: Pose2D, n: int) -> np.ndarray:
    """Sensor poses of the ``n`` beams of a sweep taken while moving from ``start`` to ``end``.

    The sensor moves at constant velocity over the sweep: beam ``i`` is at the fraction
    ``i / (n - 1)`` of the way from ``start`` (the first beam's pose) to ``end`` (the last
    beam's), linear in x, y and the wrapped heading (`Pose2D.interpolate`). Casting or
    projecting each beam from its own pose corrects the motion distortion of a scan taken
    while moving (deskewing).

    Parameters
    ----------
    start, end : Pose2D
        Sensor poses at the first and the last beam.
    n : int
        Number of beams, >= 1.

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        ``[x, y, theta]`` per beam, metres and radians (theta wrapped to (-pi, pi]).

    Examples
    --------
    >>> sweep_poses(Pose2D(0.0, 0.0, 3.0), Pose2D(1.0, 0.0, -2.9), 3).round(3).tolist()
    [[0.0, 0.0, 3.0], [0.5, 0.0, -3.092], [1.0, 0.0, -2.9]]
    """
    for name, pose in (("start", start), ("end", end)):
        if not isinstance(pose, Pose2D):
            raise TypeError(f"{name} must be a Pose2D, got {type(pose).__name__}")
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n must be an int >= 1, got {n!r}")
    s = np.arange(n) / max(n - 1, 1)
    out = np.empty((n, 3))
    out[:, 0] = start.x + s * (end.x - start.x)
    out[:, 1] = start.y + s * (end.y - start.y)
    out[:, 2] = wrap_angle(start.theta + s * wrap_angle(end.theta - start.theta))
    return out


def polar_to_cartesian(ranges, angles, pose: Pose2D | None = None) -> np.ndarray:
    """Turn polar readings into points with the lecture's formula.

    ``x_i = x + cos(theta) r_i cos(alpha_i) - sin(theta) r_i sin(alpha_i)``,
    ``y_i = y + sin(theta) r_i cos(alpha_i) + cos(theta) r_i sin(alpha_i)``.

    Parameters
    ----------
    ranges : array_like, shape (N,)
        Distances, metres.
    angles : array_like, shape (N,)
        Beam angles in the sensor frame, radians.
    pose : Pose2D, optional
        Sensor pose in the target frame (identity when omitted).

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        Points in the target frame, metres.
    """
    r = np.asarray(ranges, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    if r.ndim != 1 or a.shape != r.shape:
        raise ValueError(
            f"ranges and angles must both have shape (N,), got {r.shape} and {a.shape}"
        )
    pose = Pose2D() if pose is None else pose
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    rc, rs = r * np.cos(a), r * np.sin(a)
    out = np.empty((r.size, 2))
    out[:, 0] = pose.x + c * rc - s * rs
    out[:, 1] = pose.y + s * rc + c * rs
    return out


def cartesian_to_polar(points, pose: Pose2D | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Turn points into (range, angle) pairs as seen from a sensor pose.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Points in the frame of ``pose``, metres.
    pose : Pose2D, optional
        Sensor pose (identity when omitted).

    Returns
    -------
    ranges : numpy.ndarray, shape (N,)
        Distances from the sensor, metres.
    angles : numpy.ndarray, shape (N,)
        Angles in the sensor frame, radians in (-pi, pi].
    """
    p = _as_points(points)
    pose = Pose2D() if pose is None else pose
    local = pose.inverse().transform(p)
    ranges = np.hypot(local[:, 0], local[:, 1])
    angles = wrap_angle(np.arctan2(local[:, 1], local[:, 0]))
    return ranges, np.atleast_1d(angles)


@dataclass(frozen=True, slots=True)
class Scan:
    """One sweep of a planar laser rangefinder, following ``sensor_msgs/LaserScan`` and REP 117.

    Only ``ranges`` and ``angles`` are stored; ``angle_min``, ``angle_max`` (angle of the
    last beam) and ``angle_increment`` are derived from ``angles``.

    Parameters
    ----------
    ranges : array_like, shape (N,)
        Readings in metres: ``+inf`` no return within range, ``nan`` an erroneous reading,
        ``-inf`` too close to measure. Stored read-only.
    angles : array_like, shape (N,)
        Beam angles in the sensor frame, radians, strictly increasing. Stored read-only.
    stamp : float
        Time of the first beam, seconds.
    time_increment : float
        Time between consecutive beams, seconds (0 for an instantaneous scan).
    scan_time : float
        Time between two scans, seconds (0 when unknown).
    range_min, range_max : float
        The sensor's valid range interval, metres.
    frame_id : str
        Name of the sensor frame.

    Examples
    --------
    >>> s = Scan.uniform(-math.pi / 2, math.pi / 2, [1.0, 2.0, math.inf], range_max=10.0)
    >>> s.angle_max
    1.5707963267948966
    >>> s.points().round(12).tolist()
    [[0.0, -1.0], [2.0, 0.0]]
    """

    ranges: np.ndarray
    angles: np.ndarray
    stamp: float = 0.0
    time_increment: float = 0.0
    scan_time: float = 0.0
    range_min: float = 0.0
    range_max: float = math.inf
    frame_id: str = "laser"
    _valid: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        r = np.asarray(self.ranges)
        a = np.asarray(self.angles)
        if r.dtype.kind not in "fiu" or a.dtype.kind not in "fiu":
            raise TypeError(
                f"ranges and angles must be numeric, got dtypes {r.dtype} and {a.dtype}"
            )
        if r.ndim != 1:
            raise ValueError(f"ranges must have shape (N,), got {r.shape}")
        if a.shape != r.shape:
            raise ValueError(f"angles must have shape {r.shape} like ranges, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError("angles must be finite")
        if a.size > 1 and not np.all(np.diff(a) > 0):
            i = int(np.argmin(np.diff(a) > 0))
            raise ValueError(
                f"angles must be strictly increasing, got angles[{i}]={a[i]} "
                f">= angles[{i + 1}]={a[i + 1]}"
            )
        if a.size > 1 and a[-1] - a[0] >= 2 * np.pi + 1e-9:
            raise ValueError(f"angles must span less than 2*pi, got {a[-1] - a[0]}")
        for name in ("stamp", "time_increment", "scan_time"):
            object.__setattr__(self, name, _finite_float(getattr(self, name), name))
        if self.time_increment < 0 or self.scan_time < 0:
            raise ValueError(
                f"time_increment and scan_time must be >= 0, got {self.time_increment} "
                f"and {self.scan_time}"
            )
        rmin = float(self.range_min)
        rmax = float(self.range_max)
        if not (math.isfinite(rmin) and rmin >= 0):
            raise ValueError(f"range_min must be finite and >= 0, got {rmin}")
        if not rmax > rmin:
            raise ValueError(f"range_max must be > range_min={rmin}, got {rmax}")
        if not isinstance(self.frame_id, str):
            raise TypeError(f"frame_id must be a str, got {type(self.frame_id).__name__}")
        ranges = _readonly(r)
        object.__setattr__(self, "ranges", ranges)
        object.__setattr__(self, "angles", _readonly(a))
        object.__setattr__(self, "range_min", rmin)
        object.__setattr__(self, "range_max", rmax)
        with np.errstate(invalid="ignore"):
            valid = np.isfinite(ranges) & (ranges >= rmin) & (ranges <= rmax)
        valid.flags.writeable = False
        object.__setattr__(self, "_valid", valid)

    @classmethod
    def _trusted(
        cls,
        ranges: np.ndarray,
        angles: np.ndarray,
        stamp: float,
        time_increment: float,
        scan_time: float,
        range_min: float,
        range_max: float,
        frame_id: str,
        valid: np.ndarray,
    ) -> Scan:
        """Build from values the caller guarantees, without checks or copies (private).

        For producers that make every field themselves (the simulated sensor): the result
        equals ``Scan(ranges, angles, stamp, ...)`` when ``ranges`` and ``angles`` are
        read-only float64 arrays of one shape (N,), ``angles`` strictly increasing and
        spanning less than 2 pi, the numbers Python floats (finite, ``time_increment`` and
        ``scan_time`` >= 0, ``0 <= range_min < range_max``), ``frame_id`` a str, and
        ``valid`` the read-only bool mask ``isfinite(ranges) & (ranges >= range_min) &
        (ranges <= range_max)``. Nothing of this is checked; the arrays are kept as given.
        """
        scan = object.__new__(cls)
        set_ = object.__setattr__
        set_(scan, "ranges", ranges)
        set_(scan, "angles", angles)
        set_(scan, "stamp", stamp)
        set_(scan, "time_increment", time_increment)
        set_(scan, "scan_time", scan_time)
        set_(scan, "range_min", range_min)
        set_(scan, "range_max", range_max)
        set_(scan, "frame_id", frame_id)
        set_(scan, "_valid", valid)
        return scan

    @classmethod
    def uniform(cls, angle_min: float, angle_increment: float, ranges, **kwargs) -> Scan:
        """Build a scan whose beams are evenly spaced from ``angle_min``.

        Parameters
        ----------
        angle_min : float
            Angle of the first beam, radians.
        angle_increment : float
            Angle between beams, radians, > 0.
        ranges : array_like, shape (N,)
            Readings, metres.
        **kwargs
            Any other `Scan` field.
        """
        angle_min = _finite_float(angle_min, "angle_min")
        angle_increment = _finite_float(angle_increment, "angle_increment")
        if angle_increment <= 0:
            raise ValueError(f"angle_increment must be > 0, got {angle_increment}")
        n = np.asarray(ranges).shape[0] if np.ndim(ranges) else 0
        angles = angle_min + angle_increment * np.arange(n, dtype=np.float64)
        return cls(ranges=ranges, angles=angles, **kwargs)

    def __len__(self) -> int:
        return int(self.ranges.size)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Scan):
            return NotImplemented
        return (
            np.array_equal(self.ranges, other.ranges, equal_nan=True)
            and np.array_equal(self.angles, other.angles)
            and (self.stamp, self.time_increment, self.scan_time)
            == (other.stamp, other.time_increment, other.scan_time)
            and (self.range_min, self.range_max, self.frame_id)
            == (other.range_min, other.range_max, other.frame_id)
        )

    __hash__ = None

    @property
    def angle_min(self) -> float:
        """Angle of the first beam, radians."""
        return float(self.angles[0]) if self.angles.size else 0.0

    @property
    def angle_max(self) -> float:
        """Angle of the last beam, radians."""
        return float(self.angles[-1]) if self.angles.size else 0.0

    @property
    def angle_increment(self) -> float:
        """Mean angle between consecutive beams, radians (0 for fewer than two beams)."""
        n = self.angles.size
        return float((self.angles[-1] - self.angles[0]) / (n - 1)) if n > 1 else 0.0

    @property
    def is_full_circle(self) -> bool:
        """Whether the beams cover the whole circle (the last beam neighbours the first)."""
        n = self.angles.size
        return n > 1 and (self.angles[-1] - self.angles[0]) + 1.5 * self.angle_increment > (
            2 * np.pi
        )

    @property
    def valid(self) -> np.ndarray:
        """Read-only mask of beams with a finite reading inside [range_min, range_max]."""
        return self._valid

    @property
    def beam_times(self) -> np.ndarray:
        """Time of each beam, seconds: ``stamp + i * time_increment``, shape (N,)."""
        return self.stamp + self.time_increment * np.arange(self.ranges.size)

    def points(self, pose: Pose2D | None = None) -> np.ndarray:
        """Cartesian points of the valid beams (see `valid`), in beam order.

        Parameters
        ----------
        pose : Pose2D, optional
            Sensor pose in the target frame (identity when omitted).

        Returns
        -------
        numpy.ndarray, shape (M, 2)
            One row per valid beam, metres; ``M = scan.valid.sum()``.
        """
        v = self._valid
        return polar_to_cartesian(self.ranges[v], self.angles[v], pose)

    def with_ranges(self, ranges) -> Scan:
        """A copy of this scan with other readings (same beams, times and limits)."""
        return Scan(
            ranges=ranges,
            angles=self.angles,
            stamp=self.stamp,
            time_increment=self.time_increment,
            scan_time=self.scan_time,
            range_min=self.range_min,
            range_max=self.range_max,
            frame_id=self.frame_id,
        )

    def to_legacy(self) -> np.ndarray:
        """Readings in the legacy form: no return and too-close as ``range_max``, errors ``nan``.

        Returns
        -------
        numpy.ndarray, shape (N,)
            A new writable array, metres.
        """
        if not math.isfinite(self.range_max):
            raise ValueError("to_legacy needs a finite range_max")
        r = np.array(self.ranges)
        r[np.isinf(r)] = self.range_max
        return r

    @classmethod
    def from_legacy(cls, ranges, angles, *, range_max: float, **kwargs) -> Scan:
        """Read a legacy scan where no return is written as a reading >= ``range_max``.

        Readings >= ``range_max`` become ``+inf``; readings below ``range_min`` (when given)
        become ``-inf``; everything else is kept.
        """
        r = np.array(ranges, dtype=np.float64)
        rmin = float(kwargs.get("range_min", 0.0))
        with np.errstate(invalid="ignore"):
            r[r >= range_max] = np.inf
            r[r < rmin] = -np.inf
        return cls(ranges=r, angles=angles, range_max=range_max, **kwargs)


@dataclass(frozen=True, slots=True)
class Segment:
    """A straight line segment between two points, metres.

    Examples
    --------
    >>> Segment(0.0, 0.0, 3.0, 4.0).length
    5.0
    """

    x1: float
    y1: float
    x2: float
    y2: float

    def __post_init__(self) -> None:
        for name in ("x1", "y1", "x2", "y2"):
            object.__setattr__(self, name, _finite_float(getattr(self, name), f"Segment.{name}"))

    @classmethod
    def from_array(cls, a) -> Segment:
        """Build from ``[x1, y1, x2, y2]``."""
        v = np.asarray(a, dtype=np.float64)
        if v.shape != (4,):
            raise ValueError(f"segment array must have shape (4,), got {v.shape}")
        return cls(*map(float, v))

    def as_array(self) -> np.ndarray:
        """Return ``[x1, y1, x2, y2]`` as a ``(4,) float64`` array."""
        return np.array([self.x1, self.y1, self.x2, self.y2])

    @property
    def start(self) -> np.ndarray:
        """First endpoint, shape (2,)."""
        return np.array([self.x1, self.y1])

    @property
    def end(self) -> np.ndarray:
        """Second endpoint, shape (2,)."""
        return np.array([self.x2, self.y2])

    @property
    def length(self) -> float:
        """Length, metres."""
        return math.hypot(self.x2 - self.x1, self.y2 - self.y1)

    def line(self) -> Line:
        """The infinite line through the segment, in Hessian normal form."""
        if self.length == 0:
            raise ValueError("a zero-length segment has no line")
        # Normal of the direction (dx, dy) is (-dy, dx); rho = n . p1.
        dx, dy = self.x2 - self.x1, self.y2 - self.y1
        alpha = math.atan2(dx, -dy)
        return Line.from_normal(alpha, math.cos(alpha) * self.x1 + math.sin(alpha) * self.y1)


@dataclass(frozen=True, slots=True)
class Line:
    """An infinite line in Hessian normal form: ``x cos(alpha) + y sin(alpha) = rho``.

    ``rho >= 0`` is the distance from the origin (metres) and ``alpha`` (radians, wrapped to
    (-pi, pi]) the direction of the normal from the origin to the line. For a line through the
    origin (``rho == 0``) both normals are equivalent; the one with ``alpha`` in (-pi/2, pi/2]
    is kept.

    Examples
    --------
    >>> Line.from_normal(math.pi, 2.0)
    Line(rho=2.0, alpha=3.141592653589793)
    >>> Line.from_normal(0.0, -2.0)
    Line(rho=2.0, alpha=3.141592653589793)
    """

    rho: float
    alpha: float

    def __post_init__(self) -> None:
        rho = _finite_float(self.rho, "Line.rho")
        alpha = _finite_float(self.alpha, "Line.alpha")
        if rho < 0:
            raise ValueError(f"Line.rho must be >= 0, got {rho} (use Line.from_normal)")
        alpha = wrap_angle(alpha)
        if rho == 0 and not (-math.pi / 2 < alpha <= math.pi / 2):
            alpha = wrap_angle(alpha + math.pi)
        object.__setattr__(self, "rho", rho)
        object.__setattr__(self, "alpha", alpha)

    @classmethod
    def from_normal(cls, alpha: float, rho: float) -> Line:
        """Build from any signed ``rho``: a negative one flips the normal by pi."""
        rho = _finite_float(rho, "rho")
        alpha = _finite_float(alpha, "alpha")
        if rho < 0:
            return cls(-rho, alpha + math.pi)
        return cls(rho, alpha)

    @property
    def normal(self) -> np.ndarray:
        """Unit normal ``[cos(alpha), sin(alpha)]``."""
        return np.array([math.cos(self.alpha), math.sin(self.alpha)])

    def distance(self, points) -> np.ndarray:
        """Signed distances of points to the line, metres (positive beyond the line).

        Parameters
        ----------
        points : array_like, shape (N, 2)
            Points, metres.

        Returns
        -------
        numpy.ndarray, shape (N,)
        """
        p = _as_points(points)
        return p[:, 0] * math.cos(self.alpha) + p[:, 1] * math.sin(self.alpha) - self.rho

    def project(self, points) -> np.ndarray:
        """Orthogonal projections of points onto the line, shape (N, 2), metres."""
        p = _as_points(points)
        return p - np.outer(self.distance(p), self.normal)

    def transformed(self, pose: Pose2D) -> Line:
        """The same line expressed in the parent frame of ``pose``.

        A line given in the frame of ``pose`` is mapped into the frame that ``pose`` is
        expressed in.
        """
        alpha = self.alpha + pose.theta
        rho = self.rho + pose.x * math.cos(alpha) + pose.y * math.sin(alpha)
        return Line.from_normal(alpha, rho)
