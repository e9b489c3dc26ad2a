"""People tracker with one particle filter per person instead of a Kalman filter.

`ParticleTracker` is `PeopleTracker` (gating, Hungarian assignment, M-of-N confirmation,
deletion, leg sub-states, line of sight, relinking: the same steps, the same parameters)
with each person's ``[x, y, vx, vy]`` carried by ``n_particles`` samples, a sampling
importance resampling (SIR) filter (N. Gordon, D. Salmond and A. Smith, "Novel approach to
nonlinear/non-Gaussian Bayesian state estimation", IEE Proceedings F 140(2), 1993):

- **prediction**: every particle moves with its velocity and a random acceleration, drawn
  exactly from the continuous white-noise acceleration model of spectral density
  ``accel_noise`` (per axis, position and velocity increments with covariance
  ``q [[dt^3/3, dt^2/2], [dt^2/2, dt]]``), the same motion model as the Kalman tracker's;
- **update**: an assigned detection weights the particles by its Gaussian likelihood
  (standard deviation ``measurement_sigma`` for two legs, ``single_leg_sigma`` for one);
  they are then resampled (systematic resampling, G. Kitagawa, J. Comput. Graph. Stat. 5(1),
  1996) to equal weights;
- **gating and assignment** use the particles' mean and covariance, so the association is
  that of the Kalman tracker (one filter per track with global nearest-neighbour
  assignment: a sample-based tracker in the spirit of D. Schulz, W. Burgard, D. Fox and
  A. Cremers, "People tracking with mobile robots using sample-based joint probabilistic data
  association filters", IJRR 22(2), 2003, without the joint probabilistic association).

The reported position, velocity and covariance of a track are the particles' mean and
covariance. A new track's particles are drawn from the Gaussian a new Kalman track starts with.
Random draws come from the generator given at construction: the same seed gives the same
tracks.
"""

from __future__ import annotations

import numpy as np

from processing.people._checks import check_int
from processing.people.tracker import PeopleTracker, TrackerParams

__all__ = ["ParticleTracker"]


class ParticleTracker(PeopleTracker):
    """Multi-person tracker with a particle filter per track (see the module docstring).

    Parameters
    ----------
    params : TrackerParams, optional
        Parameters (defaults: ``TrackerParams()``), as for `PeopleTracker`.
    n_particles : int
        Particles per track, >= 2.
    rng : numpy.random.Generator or int or None
        Source of the random draws (an int seeds a new generator; ``None``: seed 0).

    Examples
    --------
    One person walking along x at 1 m/s, seen at 10 Hz:

    >>> from processing.people.pairing import PersonDetections
    >>> tr = ParticleTracker(n_particles=500, rng=1)
    >>> for k in range(20):
    ...     tracks = tr.update(PersonDetections.from_positions([[0.1 * k, 2.0]]), 0.1 * k)
    >>> [(t.id, t.confirmed) for t in tracks]
    [(1, True)]
    >>> tracks[0].position.round(1).tolist(), tracks[0].velocity.round(0).tolist()
    ([1.9, 2.0], [1.0, 0.0])
    """

    def __init__(self, params: TrackerParams | None = None, *, n_particles: int = 300,
                 rng: np.random.Generator | int | None = None) -> None:  # fmt: skip
        self._n = check_int(n_particles, "n_particles", 2)
        if rng is None or (isinstance(rng, int | np.integer) and not isinstance(rng, bool)):
            rng = np.random.default_rng(0 if rng is None else int(rng))
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, an int or None, got "
                            f"{type(rng).__name__}")  # fmt: skip
        self._rng = rng
        super().__init__(params)

    @property
    def n_particles(self) -> int:
        """Particles per track."""
        return self._n

    def particles(self) -> np.ndarray:
        """The particles of the live tracks (in the order of `tracks`), ``[x, y, vx, vy]``.

        Returns
        -------
        numpy.ndarray, shape (T, N, 4)
            Metres and m/s, read-only.
        """
        out = self._q[np.argsort(self._id, kind="stable")]
        out.flags.writeable = False
        return out

    def reset(self) -> None:
        """Drop all tracks and restart the track numbers at 1 (the generator goes on)."""
        super().reset()
        self._q = np.empty((0, self._n, 4))

    # ------------------------------------------------------------------------- the filter
    def _moments(self, rows=slice(None)) -> None:
        """Set the tracks' state and covariance to their particles' mean and covariance."""
        q = self._q[rows]
        mean = q.mean(axis=1)
        d = q - mean[:, None, :]
        self._x[rows] = mean
        self._P[rows] = np.einsum("tni,tnj->tij", d, d) / (self._n - 1)

    def _predict_state(self, dt: float) -> None:
        qn = self._p.accel_noise
        # Exact increments of the white-noise acceleration model, per axis.
        c = np.linalg.cholesky(qn * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]]))
        w = self._rng.standard_normal((*self._q.shape[:2], 2, 2)) @ c.T  # (T, N, axis, [dx, dv])
        self._q[..., :2] += dt * self._q[..., 2:] + w[..., 0]
        self._q[..., 2:] += w[..., 1]
        self._moments()

    def _measure(self, rows: np.ndarray, z: np.ndarray, rvar: np.ndarray) -> None:
        q = self._q[rows]  # (k, N, 4)
        d2 = ((q[..., :2] - z[:, None, :]) ** 2).sum(axis=2) / rvar[:, None]
        logw = -0.5 * (d2 - d2.min(axis=1, keepdims=True))
        w = np.exp(logw)
        w /= w.sum(axis=1, keepdims=True)
        # Systematic resampling: one uniform draw per track, N evenly spaced pointers.
        u = (self._rng.random(len(rows))[:, None] + np.arange(self._n)[None, :]) / self._n
        cum = np.cumsum(w, axis=1)
        cum[:, -1] = 1.0
        idx = np.array([np.searchsorted(cum[k], u[k]) for k in range(len(rows))], dtype=np.int64)
        self._q[rows] = np.take_along_axis(q, idx[..., None], axis=1)
        self._moments(rows)
        self._last_x[rows] = self._x[rows]
        self._last_P[rows] = self._P[rows]
        self._last_t[rows] = self._stamp

    def _select(self, keep: np.ndarray) -> None:
        if not keep.all():
            self._q = self._q[keep]
        super()._select(keep)

    def _spawn(self, det, free: np.ndarray) -> None:
        first = self._x.shape[0]
        super()._spawn(det, free)
        new = self._x.shape[0] - first
        if new == 0:
            return
        # Particles from each new track's Gaussian (diagonal: position and speed sigmas).
        sd = np.sqrt(np.diagonal(self._P[first:], axis1=1, axis2=2))  # (new, 4)
        draw = self._rng.standard_normal((new, self._n, 4)) * sd[:, None, :]
        self._q = np.concatenate((self._q, self._x[first:, None, :] + draw))
        self._moments(slice(first, None))
