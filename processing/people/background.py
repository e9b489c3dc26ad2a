"""Background model of a stationary laser: which readings are foreground (people, new things).

The model is the lecture's: for each beam angle, the readings of a training span are
collected in a histogram of ranges and modelled as a distribution with mean ``mu`` and
standard deviation ``sigma``; a later reading is *foreground* when it is shorter than
``mu - n_sigma * max(sigma, sigma_floor)``. Two fits of the histogram are offered:

``"gaussian"``
    The mean and the (sample) standard deviation of all finite training readings of the beam.
``"robust"``
    People walking through the training span only *shorten* readings, so the background is the
    *mode* of the histogram: the fullest bin (its count taken together with its two
    neighbours'; ties go to the farthest), and ``mu``, ``sigma`` are the mean and the
    standard deviation of the readings within ``robust_window`` metres of that bin.
    Readings of passers-by far in front of the background do not move it.

A beam whose training readings are mostly "no return" (``+inf``: at least a fraction
``no_return_fraction`` of them for the Gaussian fit, at least as many as the readings in the
mode window for the robust fit) has background ``mu = +inf``: every valid
reading on it is foreground. A beam with no finite and no ``+inf`` training reading at all
(only ``nan`` or ``-inf``) is *unknown*: it is never foreground until the gliding background
adopts a reading for it.

**Gliding background.** `BackgroundModel.update` lets the background follow lasting changes,
per beam. A reading that deviates from the background (foreground, or farther than
``mu + n_sigma * sigma``, e.g. after an object was taken away; on an unknown beam any
reading) starts a *candidate* at its range. Each later scan *supports* the candidate when
its reading lies within ``adopt_tolerance`` metres of it; a foreground reading in front of
it is a passer-by hiding it and counts for nothing (people only shorten readings), as do
``nan`` and ``-inf``; a reading behind it that deviates from the background means it is
gone and starts a new candidate there; any other reading (one that agrees with the
background) counts against it. ``adopt_time`` seconds after it started, a candidate is
adopted into the background (``mu`` and ``sigma`` become the mean and the standard
deviation of its supporting readings) when at least ``adopt_fraction`` of the scans that
counted supported it (``removal_fraction`` for a candidate behind the background), and
dropped otherwise. A box put into the scene is foreground for ``adopt_time`` seconds and
then background, even with people walking in front of it; a person who pauses for
less than that stays foreground; a beam that flickers between "no return" and a surface
near the range limit learns the surface when it is seen at least ``adopt_fraction`` of the
time.

**Re-initialisation.** `BackgroundModel.reset` forgets everything (the model must be trained
again); calling `BackgroundModel.train` again refits ``mu`` and ``sigma`` from the histogram,
which discards what the gliding background had adopted.

Bad input: a scan with no beams is refused (`ValueError`); after the first training scan
the beam layout is fixed, and a scan with another number of beams or other beam angles is
refused with a `ValueError` that says so (call `reset` to re-initialise for a new layout).
Readings that are ``nan`` or ``-inf`` are never foreground.

References
----------
The lecture's background subtraction for a stationary laser; the per-pixel Gaussian
background of C. R. Wren et al., "Pfinder: real-time tracking of the human body", IEEE
TPAMI 19(7), 1997, applied per beam; the idea of a slowly adopting ("gliding") background
as in C. Stauffer and W. E. L. Grimson, "Adaptive background mixture models for real-time
tracking", CVPR 1999.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import minimum_filter1d

from processing.people._checks import (
    check_int,
    check_nonnegative,
    check_positive,
    check_range,
    check_scan,
    check_stamp,
)
from processing.types import Scan

__all__ = ["BackgroundModel", "BackgroundParams"]

_METHODS = ("robust", "gaussian")


@dataclass(frozen=True, slots=True)
class BackgroundParams:
    """Parameters of the per-beam background model.

    Parameters
    ----------
    method : {"robust", "gaussian"}
        How each beam's histogram is turned into ``(mu, sigma)`` (see the module docstring).
    n_sigma : float
        Foreground when a reading is shorter than ``mu - n_sigma * max(sigma, sigma_floor)``.
    sigma_floor : float
        Smallest ``sigma`` used in the test, metres, > 0.
    train_scans : int
        Scans needed before the model is trained (`BackgroundModel.is_trained`), >= 1.
    bin_width : float
        Width of the histogram bins, metres, > 0.
    hist_range : float
        Upper end of the histogram, metres, used when the scans have no finite ``range_max``;
        farther finite readings go into the last bin (their exact sums are kept).
    robust_window : float
        Half-width of the window around the histogram's mode for the robust fit, metres.
    no_return_fraction : float
        For the Gaussian fit: the beam's background is "no return" when at least this fraction
        of its training readings are ``+inf``; in (0, 1].
    adopt_time : float
        Seconds a deviating reading must stay still before it becomes background, >= 0;
        ``inf`` turns the gliding background off.
    adopt_tolerance : float
        How far a reading may move from where it first deviated and still count as still,
        metres, > 0.
    adopt_fraction : float
        Fraction of the counted scans of the ``adopt_time`` span whose reading must be still
        for a candidate in front of the background to be adopted, in (0, 1].
    removal_fraction : float
        The same for a candidate behind the background (something was taken away), in
        (0, 1]; higher, since a surface that is seen only part of the time is still there.
    min_return_fraction : float
        For the robust fit, in (0, 1]: a beam whose mode window holds at least this fraction
        of its training readings has that surface as background even when "no return" is
        more frequent (a glass facade or dark fabric at the range limit that returns in a
        third of the scans: its returns are background, not foreground flicker; 1: the
        more frequent wins).
    min_return_span : float
        For the robust fit, in [0, 1]: such a surface, seen less often than "no return",
        is background only when its readings are spread over at least this fraction of the
        training span (from the first scan with a reading in its mode window to the last).
        A glass facade returns now and then all through the span; a passer-by on a beam
        that sees nothing beyond returns a few scans in a row, and would otherwise become a
        "ghost" background that hides people there until the gliding background removes
        it (0: not looked at).
    edge_beams : int
        Mixed pixels at depth edges, >= 0: a reading is foreground only when it is shorter
        than the foreground threshold of its own beam *and* of the ``edge_beams`` beams on
        either side. A beam's footprint next to a depth edge of the background (a pillar,
        a desk front) returns ranges anywhere between the two surfaces; those readings are
        then background, not flickering leg-sized clutter (0: each beam on its own).

    Examples
    --------
    >>> BackgroundParams().method
    'robust'
    >>> BackgroundParams(method="median")
    Traceback (most recent call last):
    ...
    ValueError: method must be one of ('robust', 'gaussian'), got 'median'
    """

    method: str = "robust"
    n_sigma: float = 3.0
    sigma_floor: float = 0.03
    train_scans: int = 30
    bin_width: float = 0.05
    hist_range: float = 30.0
    robust_window: float = 0.2
    no_return_fraction: float = 0.5
    adopt_time: float = 10.0
    adopt_tolerance: float = 0.05
    adopt_fraction: float = 0.5
    removal_fraction: float = 0.9
    edge_beams: int = 0
    min_return_fraction: float = 1.0
    min_return_span: float = 0.0

    def __post_init__(self) -> None:
        if self.method not in _METHODS:
            raise ValueError(f"method must be one of {_METHODS}, got {self.method!r}")
        for name in ("n_sigma", "sigma_floor", "bin_width", "hist_range", "robust_window",
                     "adopt_tolerance"):  # fmt: skip
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
        object.__setattr__(self, "train_scans", check_int(self.train_scans, "train_scans", 1))
        f = check_positive(self.no_return_fraction, "no_return_fraction")
        if f > 1:
            raise ValueError(f"no_return_fraction must be in (0, 1], got {f}")
        object.__setattr__(self, "no_return_fraction", f)
        for name in ("adopt_fraction", "removal_fraction"):
            object.__setattr__(self, name, check_range(getattr(self, name), name, 0.0, 1.0))
        t = check_nonnegative(self.adopt_time, "adopt_time", allow_inf=True)
        object.__setattr__(self, "adopt_time", t)
        object.__setattr__(self, "edge_beams", check_int(self.edge_beams, "edge_beams", 0))
        object.__setattr__(self, "min_return_fraction", check_range(
            self.min_return_fraction, "min_return_fraction", 0.0, 1.0))  # fmt: skip
        span = check_nonnegative(self.min_return_span, "min_return_span")
        if span > 1.0:
            raise ValueError(f"min_return_span must be in [0, 1], got {span}")
        object.__setattr__(self, "min_return_span", span)


class BackgroundModel:
    """Per-beam background of a stationary laser, with training, test and gliding update.

    Parameters
    ----------
    params : BackgroundParams, optional
        Thresholds (defaults: ``BackgroundParams()``).

    Examples
    --------
    A wall at 4 m; a person steps in front of beams 3-5:

    >>> import numpy as np
    >>> from processing.types import Scan
    >>> bg = BackgroundModel(BackgroundParams(train_scans=3))
    >>> rng = np.random.default_rng(0)
    >>> for k in range(3):
    ...     bg.train(Scan.uniform(-0.5, 0.1, 4.0 + 0.01 * rng.standard_normal(10), stamp=k))
    >>> bg.is_trained
    True
    >>> r = np.full(10, 4.0)
    >>> r[3:6] = 2.0
    >>> np.flatnonzero(bg.foreground(Scan.uniform(-0.5, 0.1, r, stamp=3.0))).tolist()
    [3, 4, 5]
    """

    def __init__(self, params: BackgroundParams | None = None) -> None:
        params = BackgroundParams() if params is None else params
        if not isinstance(params, BackgroundParams):
            raise TypeError(f"params must be a BackgroundParams, got {type(params).__name__}")
        self._params = params
        self.reset()

    # ----------------------------------------------------------------------------- state
    @property
    def params(self) -> BackgroundParams:
        """The parameters."""
        return self._params

    @property
    def is_trained(self) -> bool:
        """Whether ``params.train_scans`` scans have been trained on since the last reset."""
        return self._n_train >= self._params.train_scans

    @property
    def n_beams(self) -> int | None:
        """Number of beams of the layout the model was set up for (``None`` before training)."""
        return None if self._angles is None else int(self._angles.size)

    @property
    def n_trained(self) -> int:
        """Number of scans trained on since the last reset."""
        return self._n_train

    @property
    def mu(self) -> np.ndarray:
        """Background range per beam, metres, shape (N,) (``inf``: no return; ``nan``: unknown)."""
        self._require_trained("mu")
        out = np.where(self._known, self._mu, np.nan)
        out.flags.writeable = False
        return out

    @property
    def sigma(self) -> np.ndarray:
        """Background standard deviation per beam (before the floor), metres, shape (N,)."""
        self._require_trained("sigma")
        out = np.where(self._known, self._sigma, np.nan)
        out.flags.writeable = False
        return out

    def histogram(self, beam: int) -> tuple[np.ndarray, np.ndarray, int]:
        """The training histogram of one beam.

        Parameters
        ----------
        beam : int
            Beam index.

        Returns
        -------
        edges : numpy.ndarray, shape (B + 1,)
            Bin edges, metres (the last bin also holds farther finite readings).
        counts : numpy.ndarray, shape (B,) int64
            Finite readings per bin.
        no_return : int
            Number of ``+inf`` readings.
        """
        if self._counts is None:
            raise ValueError("the background model has no training data yet")
        n = self._counts.shape[0]
        if isinstance(beam, bool) or not isinstance(beam, int | np.integer) or not 0 <= beam < n:
            raise ValueError(f"beam must be an int in [0, {n}), got {beam!r}")
        b = self._counts.shape[1]
        edges = np.arange(b + 1) * self._params.bin_width
        return edges, self._counts[beam].astype(np.int64), int(self._no_return[beam])

    def reset(self) -> None:
        """Forget all training and all adopted background (re-initialisation)."""
        self._n_train = 0
        self._angles: np.ndarray | None = None
        self._counts: np.ndarray | None = None
        self._sums = self._sumsq = self._first = self._last = None
        self._no_return = self._n = self._s1 = self._s2 = None
        self._mu = self._sigma = self._known = None
        self._cand_active = self._cand_anchor = self._cand_t0 = None
        self._cand_n = self._cand_support = self._cand_sum = self._cand_sumsq = None
        self._last_stamp = -math.inf

    # -------------------------------------------------------------------------- training
    def train(self, scan: Scan) -> None:
        """Add one scan to the training histogram and refit the model.

        Parameters
        ----------
        scan : Scan
            A scan of the static scene (people walking through are tolerated by the robust
            fit). Its ``nan`` and ``-inf`` readings are ignored.

        Raises
        ------
        ValueError
            If the scan has no beams, or another beam layout than earlier scans.
        """
        self._check_layout(scan, setting_up=True)
        r = np.asarray(scan.ranges)
        n_beams = r.size
        if self._counts is None:
            hist_max = scan.range_max if math.isfinite(scan.range_max) else self._params.hist_range
            n_bins = max(1, math.ceil(hist_max / self._params.bin_width))
            self._counts = np.zeros((n_beams, n_bins), dtype=np.int64)
            self._sums = np.zeros((n_beams, n_bins))
            self._sumsq = np.zeros((n_beams, n_bins))
            self._first = np.full((n_beams, n_bins), np.iinfo(np.int64).max, dtype=np.int64)
            self._last = np.full((n_beams, n_bins), -1, dtype=np.int64)
            self._no_return = np.zeros(n_beams, dtype=np.int64)
            self._n = np.zeros(n_beams, dtype=np.int64)
            self._s1 = np.zeros(n_beams)
            self._s2 = np.zeros(n_beams)
        with np.errstate(invalid="ignore"):
            finite = np.isfinite(r) & (r >= scan.range_min)
        self._no_return += r == np.inf
        beams = np.flatnonzero(finite)
        rf = r[beams]
        n_bins = self._counts.shape[1]
        bins = np.minimum((rf / self._params.bin_width).astype(np.int64), n_bins - 1)
        flat = beams * n_bins + bins  # unique per scan: one reading per beam
        self._counts.ravel()[flat] += 1
        self._sums.ravel()[flat] += rf
        self._sumsq.ravel()[flat] += rf * rf
        first = self._first.ravel()  # one reading per beam: each index once per scan
        first[flat] = np.minimum(first[flat], self._n_train)
        self._last.ravel()[flat] = self._n_train
        self._n[beams] += 1
        self._s1[beams] += rf
        self._s2[beams] += rf * rf
        self._n_train += 1
        if self.is_trained:
            self._fit()

    def _fit(self) -> None:
        p = self._params
        n_total = self._n + self._no_return
        known = n_total > 0
        if p.method == "gaussian":
            n = np.maximum(self._n, 1)
            mu = self._s1 / n
            var = np.maximum(self._s2 - self._s1 * mu, 0.0) / np.maximum(self._n - 1, 1)
            inf_bg = self._no_return >= p.no_return_fraction * np.maximum(n_total, 1)
        else:
            c = self._counts
            rows = np.arange(c.shape[0])
            half = math.ceil(p.robust_window / p.bin_width)
            smooth = c.astype(np.float64)
            smooth[:, 1:] += c[:, :-1]
            smooth[:, :-1] += c[:, 1:]
            mode = _farthest_argmax(smooth)
            spread = np.ones(c.shape[0], dtype=bool)
            if p.min_return_span > 0:
                # Where "no return" is the more frequent, the mode is the fullest window whose
                # readings are spread over enough of the training span.
                first, last = _window_extent(self._first, self._last, half)
                ok = last - first + 1 >= p.min_return_span * self._n_train
                minority = self._no_return >= _window_sum(c, mode, half)
                mode = np.where(minority, _farthest_argmax(np.where(ok, smooth, -1.0)), mode)
                spread = ~minority | ok[rows, mode]
            wn = _window_sum(c, mode, half)
            ws = _window_sum(self._sums, mode, half)
            wq = _window_sum(self._sumsq, mode, half)
            safe = np.maximum(wn, 1.0)
            mu = ws / safe
            var = np.maximum(wq / safe - mu * mu, 0.0) * wn / np.maximum(wn - 1.0, 1.0)
            sparse = (wn < p.min_return_fraction * n_total) | ~spread
            inf_bg = (self._no_return >= wn) & sparse
        mu = np.where(inf_bg, np.inf, mu)
        sigma = np.where(inf_bg, 0.0, np.sqrt(var))
        self._mu = np.where(known, mu, np.nan)
        self._sigma = np.where(known, sigma, np.nan)
        self._known = known
        n_beams = mu.size
        self._cand_active = np.zeros(n_beams, dtype=bool)
        self._cand_anchor = np.zeros(n_beams)
        self._cand_t0 = np.zeros(n_beams)
        self._cand_n = np.zeros(n_beams, dtype=np.int64)
        self._cand_support = np.zeros(n_beams, dtype=np.int64)
        self._cand_sum = np.zeros(n_beams)
        self._cand_sumsq = np.zeros(n_beams)

    # ------------------------------------------------------------------------------ test
    def _check_layout(self, scan: Scan, *, setting_up: bool = False) -> None:
        check_scan(scan)
        if len(scan) == 0:
            raise ValueError("scan has no beams; the background model needs at least one beam")
        if self._angles is None:
            if not setting_up:
                self._require_trained("foreground")
            self._angles = np.array(scan.angles)
            return
        if len(scan) != self._angles.size:
            raise ValueError(
                f"scan has {len(scan)} beams, but the background model was set up for "
                f"{self._angles.size}; call reset() to re-initialise for a new beam layout"
            )
        if not np.allclose(scan.angles, self._angles, rtol=0.0, atol=1e-6):
            raise ValueError(
                "scan's beam angles differ from those the background model was set up for; "
                "call reset() to re-initialise for a new beam layout"
            )

    def _require_trained(self, what: str) -> None:
        if not self.is_trained:
            raise ValueError(
                f"{what} needs a trained background model: {self._n_train} of "
                f"{self._params.train_scans} training scans so far (call train(scan))"
            )

    def _deviation(self, scan: Scan) -> tuple[np.ndarray, np.ndarray]:
        r = scan.ranges
        p = self._params
        band = p.n_sigma * np.maximum(self._sigma, p.sigma_floor)
        valid = scan.valid
        with np.errstate(invalid="ignore"):
            # mu = inf: band is inf too; inf - inf is nan and compares False, as wanted.
            lower = np.where(np.isinf(self._mu), np.inf, self._mu - band)
        if p.edge_beams:
            # Mixed pixels: a beam may return from its neighbours' surfaces.
            lower = minimum_filter1d(np.where(self._known, lower, np.inf),
                                     2 * p.edge_beams + 1, mode="nearest")  # fmt: skip
        with np.errstate(invalid="ignore"):
            shorter = valid & self._known & (r < lower)
            farther = self._known & np.isfinite(self._mu) & (
                (valid & (r > self._mu + band)) | (r == np.inf)
            )
        # An unknown beam deviates with any valid or no-return reading (never foreground).
        farther |= ~self._known & (valid | (r == np.inf))
        return shorter, farther

    def foreground(self, scan: Scan) -> np.ndarray:
        """Foreground mask of a scan under the current background (no state change).

        Parameters
        ----------
        scan : Scan
            A scan with the beam layout of the training scans.

        Returns
        -------
        numpy.ndarray, shape (N,) bool
            True where the reading is valid and shorter than ``mu - n_sigma * sigma``.

        Raises
        ------
        ValueError
            If the model is not trained, or the scan has another beam layout.
        """
        self._require_trained("foreground")
        self._check_layout(scan)
        return self._deviation(scan)[0]

    def update(self, scan: Scan) -> np.ndarray:
        """Gliding background step: adopt readings that stayed still, return the foreground.

        Parameters
        ----------
        scan : Scan
            The next scan; its ``stamp`` (seconds) must not be earlier than the last one's.

        Returns
        -------
        numpy.ndarray, shape (N,) bool
            The foreground mask after this step's adoptions.

        Raises
        ------
        ValueError
            If the model is not trained, the beam layout differs, or the stamp goes back.
        """
        self._require_trained("update")
        self._check_layout(scan)
        t = check_stamp(scan.stamp, "scan.stamp")
        if t < self._last_stamp:
            raise ValueError(
                f"scan.stamp must not go back in time: got {t} after {self._last_stamp}"
            )
        self._last_stamp = t
        shorter, farther = self._deviation(scan)
        p = self._params
        if math.isinf(p.adopt_time):
            return shorter
        r = scan.ranges
        deviant = shorter | farther
        active = self._cand_active
        anchor = self._cand_anchor
        finite = np.isfinite(r)
        with np.errstate(invalid="ignore"):
            near = (np.abs(r - anchor) <= p.adopt_tolerance) | ((r == np.inf) & (anchor == np.inf))
            # Foreground in front of the candidate (a person passing) hides it: no evidence.
            hidden = active & shorter & (r < anchor - p.adopt_tolerance)
        support = active & near
        # A deviation behind the candidate (it is gone) or on a beam without one starts anew.
        start = deviant & ~support & ~hidden
        active |= start
        anchor[start] = r[start]
        self._cand_t0[start] = t
        self._cand_n[start] = 0
        self._cand_support[start] = 0
        self._cand_sum[start] = 0.0
        self._cand_sumsq[start] = 0.0
        support |= start
        counted = active & ~hidden & ~(np.isnan(r) | (r == -np.inf))
        self._cand_n += counted
        self._cand_support += support
        fin = support & finite
        self._cand_sum[fin] += r[fin]
        self._cand_sumsq[fin] += r[fin] ** 2
        due = active & (t - self._cand_t0 >= p.adopt_time)
        behind = self._known & (anchor > self._mu)
        need = np.where(behind, p.removal_fraction, p.adopt_fraction)
        adopt = due & (self._cand_support >= need * np.maximum(self._cand_n, 1))
        active &= ~due
        if adopt.any():
            idx = np.flatnonzero(adopt)
            n_fin = np.isfinite(anchor[idx])
            k = np.maximum(self._cand_support[idx], 1)
            mean = self._cand_sum[idx] / k
            var = np.maximum(self._cand_sumsq[idx] / k - mean * mean, 0.0)
            self._mu[idx] = np.where(n_fin, mean, np.inf)
            self._sigma[idx] = np.where(n_fin, np.sqrt(var), 0.0)
            self._known[idx] = True
            shorter = shorter & ~adopt
        return shorter


def _farthest_argmax(a: np.ndarray) -> np.ndarray:
    """Column of each row's largest value, ties to the last (the farthest bin)."""
    return a.shape[1] - 1 - np.argmax(a[:, ::-1], axis=1)


def _window_sum(a: np.ndarray, centre: np.ndarray, half: int) -> np.ndarray:
    """Sum of each row of ``a`` over the columns ``centre - half .. centre + half`` (clipped)."""
    n_bins = a.shape[1]
    cs = np.zeros((a.shape[0], n_bins + 1))
    np.cumsum(a, axis=1, out=cs[:, 1:])
    rows = np.arange(a.shape[0])
    lo = np.maximum(centre - half, 0)
    hi = np.minimum(centre + half, n_bins - 1) + 1
    return cs[rows, hi] - cs[rows, lo]


def _window_extent(first: np.ndarray, last: np.ndarray, half: int) -> tuple[np.ndarray, np.ndarray]:
    """Earliest ``first`` and latest ``last`` of the columns within ``half`` of each column."""
    lo, hi = first.copy(), last.copy()
    for k in range(1, half + 1):
        lo[:, k:] = np.minimum(lo[:, k:], first[:, :-k])
        lo[:, :-k] = np.minimum(lo[:, :-k], first[:, k:])
        hi[:, k:] = np.maximum(hi[:, k:], last[:, :-k])
        hi[:, :-k] = np.maximum(hi[:, :-k], last[:, k:])
    return lo, hi
