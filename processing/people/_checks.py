"""Argument checks shared by the people-tracking modules.

Every helper raises `TypeError` for a value of the wrong kind and `ValueError` for a value out
of range, with a message that names the argument, what was expected and what came.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from processing.features._params import check_int, check_positive, check_range, check_scan
from processing.types import Pose2D

__all__ = [
    "check_bool",
    "check_int",
    "check_nonnegative",
    "check_points",
    "check_pose",
    "check_positive",
    "check_range",
    "check_scan",
    "check_stamp",
    "check_sweep_pose",
    "readonly",
]


def check_bool(value, name: str) -> bool:
    """Return ``value`` as a bool if it is a bool (numpy bools included)."""
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be a bool, got {value!r}")
    return bool(value)


def check_nonnegative(value, name: str, *, allow_inf: bool = False) -> float:
    """Return ``value`` as a float if it is a real number >= 0 (``inf`` only if allowed)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if math.isnan(v) or v < 0 or (math.isinf(v) and not allow_inf):
        what = "a number >= 0" if allow_inf else "finite and >= 0"
        raise ValueError(f"{name} must be {what}, got {v}")
    return v


def check_stamp(value, name: str = "stamp") -> float:
    """Return ``value`` as a finite float (a time in seconds)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


def check_pose(pose, name: str = "pose") -> Pose2D:
    """Return ``pose`` (a `Pose2D`) or the identity pose for ``None``."""
    if pose is None:
        return Pose2D()
    if not isinstance(pose, Pose2D):
        raise TypeError(f"{name} must be a processing.types.Pose2D or None, got "
                        f"{type(pose).__name__}")  # fmt: skip
    return pose


def check_sweep_pose(pose, n: int, name: str = "pose") -> Pose2D | np.ndarray:
    """``pose`` as a `Pose2D` (identity for ``None``), or as the poses of a sweep's ``n`` beams.

    An array must be finite with shape ``(n, 3)``: ``[x, y, theta]`` of each beam (e.g.
    `processing.types.sweep_poses`); it is returned read-only as float64.
    """
    if pose is None or isinstance(pose, Pose2D):
        return check_pose(pose, name)
    try:
        a = np.array(pose, dtype=np.float64)
    except (TypeError, ValueError):
        a = None
    if a is None or a.ndim != 2:
        raise TypeError(f"{name} must be a processing.types.Pose2D, None or an ({n}, 3) array "
                        f"of beam poses, got {type(pose).__name__}")  # fmt: skip
    if a.shape != (n, 3) or not np.isfinite(a).all():
        raise ValueError(f"{name} must be a Pose2D or a finite ({n}, 3) array of beam poses "
                         f"[x, y, theta], got shape {a.shape}")  # fmt: skip
    return readonly(a)


def check_points(points, name: str) -> np.ndarray:
    """Return ``points`` as a finite ``(N, 2) float64`` array."""
    try:
        p = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be numeric with shape (N, 2)") from None
    if p.size == 0:
        return np.empty((0, 2))
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be finite")
    return p


def readonly(a: np.ndarray) -> np.ndarray:
    """Mark ``a`` read-only and return it."""
    a.flags.writeable = False
    return a
