"""Scan-to-scan odometry: chain scan matches between consecutive scans.

Each scan is matched against the previous one with point-to-line ICP (Censi, "An ICP variant
using a point-to-line metric", ICRA 2008) or point-to-point ICP, from
`processing.matching`, with the odometry increment (moved into the sensor frame) as the guess.
The match ``ref_T_cur`` of the sensor is moved back into the robot frame,
``delta = offset @ ref_T_cur @ offset.inverse()``, and composed onto the pose; the covariance is
propagated through the composition (Smith, Self & Cheeseman 1990) from the matcher's Censi
covariance.

What is composed depends on the match's status:

* ``converged``: the match.
* ``degenerate`` (a corridor): the match and the odometry increment fused in information form,
  so that the odometry fills in the directions the scans do not constrain (the match's
  information is zero along them); with a noiseless motion model the odometry wins outright.
* ``max_iterations`` or ``too_few_points``: the odometry increment, with the motion model's
  covariance.

A converged or degenerate match that disagrees with the odometry increment beyond a
chi-square gate (on the directions it observes, against the motion model's covariance plus the
match's) is rejected in favour of the odometry: a matcher can converge to a wrong local
minimum, and one bad increment would bend the whole trajectory.

The map is not used: this drifts like any odometry, only more slowly.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2

from processing.localization._checks import (
    check_covariance,
    check_pose,
    check_probability,
    check_scan,
)
from processing.localization._fusion import fuse, innovation_test
from processing.localization._se2 import compose_jacobians
from processing.localization.maps import MapSpec
from processing.localization.motion import DEFAULT_MOTION, OdometryModel, predict_covariance
from processing.localization.protocol import Estimate
from processing.matching import ICPParams, PLICPParams, icp, plicp, prepare_scan
from processing.types import Pose2D, Scan

__all__ = ["ScanOdometry"]


class ScanOdometry:
    """Scan-to-scan odometry by PL-ICP or ICP (module docstring).

    Parameters
    ----------
    method : {"plicp", "icp"}
        The matcher.
    params : PLICPParams or ICPParams, optional
        Its parameters (the matcher's defaults when omitted).
    motion : OdometryModel, optional
        Noise of the odometry increments, for the fallback and the fusion (default
        `DEFAULT_MOTION`).
    sensor_offset : Pose2D, optional
        The laser's pose in the robot frame (identity when omitted).
    gate_probability : float
        A match whose disagreement with the odometry increment (normalised innovation
        squared on the directions the match observes) exceeds the chi-square quantile of this
        probability is rejected and the odometry used instead; in (0, 1], 1 accepts every
        match. The default (chi-square quantile about 31 for 3 degrees of freedom) only rejects
        gross disagreements: the odometry covariance is evaluated at the measured, noisy
        increment, so it is now and then too small, and a stricter gate would reject good
        matches.
    """

    def __init__(self, method: str = "plicp", params: PLICPParams | ICPParams | None = None,
                 motion: OdometryModel | None = None, sensor_offset: Pose2D | None = None,
                 gate_probability: float = 1.0 - 1e-6) -> None:
        if method not in ("plicp", "icp"):
            raise ValueError(f"method must be 'plicp' or 'icp', got {method!r}")
        self.method = method
        want = PLICPParams if method == "plicp" else ICPParams
        self.params = want() if params is None else params
        if not isinstance(self.params, want):
            raise TypeError(f"params must be a {want.__name__} for method {method!r}, got "
                            f"{type(self.params).__name__}")
        self.motion = DEFAULT_MOTION if motion is None else motion
        if not isinstance(self.motion, OdometryModel):
            raise TypeError(f"motion must be an OdometryModel, got {type(self.motion).__name__}")
        self.sensor_offset = Pose2D() if sensor_offset is None else check_pose(
            sensor_offset, "sensor_offset")
        self.gate_probability = check_probability(gate_probability, "gate_probability",
                                                  open_low=True)
        self._reference = None
        self._estimate = Estimate(Pose2D(), np.zeros((3, 3)))

    def _gate(self, dof: int) -> float:
        if self.gate_probability == 1.0:
            return np.inf
        return float(chi2.ppf(self.gate_probability, dof))

    @property
    def estimate(self) -> Estimate:
        """The latest estimate."""
        return self._estimate

    def reset(self, map: MapSpec | None = None, initial: Pose2D | None = None,
              initial_cov=None) -> None:
        """Start at ``initial`` (the origin when None) with ``initial_cov`` (zero when None).

        The map is not used (it may be None). The next scan becomes the first reference.
        """
        if map is not None and not isinstance(map, MapSpec):
            raise TypeError(f"map must be a MapSpec or None, got {type(map).__name__}")
        pose = Pose2D() if initial is None else check_pose(initial, "initial")
        cov = np.zeros((3, 3)) if initial_cov is None else check_covariance(initial_cov,
                                                                            "initial_cov")
        self._reference = None
        self._estimate = Estimate(pose, cov, 0.0, {"match_status": "none"})

    def _prepare(self, scan: Scan):
        p = self.params
        lines = {"line_window": p.line_window, "line_span": p.line_span} if hasattr(
            p, "line_window") else {}
        return prepare_scan(scan, breakpoint_angle=p.breakpoint_angle,
                            range_sigma=p.range_sigma, normal_window=p.normal_window,
                            corner_angle=p.corner_angle, **lines)

    def update(self, scan: Scan, odometry_delta: Pose2D) -> Estimate:
        """Match ``scan`` to the previous scan and compose the result onto the pose.

        Returns
        -------
        Estimate
            Extras: ``match_status`` (the matcher's status, ``"none"`` for the first scan),
            ``used`` (``"match"``, ``"fused"``, ``"odometry"`` or ``"odometry (match
            rejected)"``), ``nis`` (the gate's statistic), ``residual``, ``n_correspondences``.
        """
        check_scan(scan)
        check_pose(odometry_delta, "odometry_delta")
        prev = self._estimate
        odo_cov = predict_covariance(Pose2D(), np.zeros((3, 3)), odometry_delta, self.motion)
        current = self._prepare(scan)
        delta, delta_cov = odometry_delta, odo_cov
        extras: dict = {"match_status": "none", "used": "odometry", "residual": float("nan"),
                        "n_correspondences": 0, "nis": float("nan")}
        if self._reference is not None:
            off = self.sensor_offset
            guess = off.inverse() @ odometry_delta @ off
            match = plicp if self.method == "plicp" else icp
            res = match(self._reference, current, guess, self.params)
            extras.update(match_status=res.status, residual=res.residual,
                          n_correspondences=res.n_correspondences)
            if res.status in ("converged", "degenerate"):
                # Back to the robot frame: delta = off @ m @ off^-1.
                m = res.pose
                j_outer, _ = compose_jacobians(off @ m, off.inverse())
                _, j_inner = compose_jacobians(off, m)
                j = j_outer @ j_inner
                m_delta = off @ m @ off.inverse()
                j_inv = np.linalg.inv(j)
                m_info = j_inv.T @ res.information @ j_inv
                nis, dof = innovation_test(odometry_delta, odo_cov, m_delta, m_info)
                extras["nis"] = nis
                if dof and nis > self._gate(dof):
                    extras["used"] = "odometry (match rejected)"
                elif res.status == "converged":
                    delta, delta_cov = m_delta, j @ res.covariance @ j.T
                    extras["used"] = "match"
                else:
                    delta, delta_cov = fuse(odometry_delta, odo_cov, m_delta, m_info)
                    extras["used"] = "fused"
        self._reference = current
        ja, jb = compose_jacobians(prev.pose, delta)
        cov = ja @ prev.covariance @ ja.T + jb @ delta_cov @ jb.T
        self._estimate = Estimate(prev.pose @ delta, 0.5 * (cov + cov.T), scan.stamp, extras)
        return self._estimate
