"""Episodic evaluation: built-in and user algorithms run on a scenario over seeds, scored.

This is what ``scanbench run --localizer ... --tracker ... --filter ... --features --seeds N``
does. For every seed the scenario is simulated once (`sim.scenario.run`); then

1. the scan filter, if one is chosen, is applied to every scan and scored against the
   per-beam truth (outlier recall and precision, good beams removed, RMS range error
   before and after: `processing.metrics.filters`); the algorithms below get the filtered
   scans (if the filter fails, they get the unfiltered scans of that seed, and the
   failure says so);
2. the localisers are replayed and scored (`sim.score_localization.evaluate_localizers`,
   started at the true pose);
3. the tracker is run and scored (`sim.score_tracking.score_tracking`);
4. with ``features``, the line extractors, corners and (without a chosen filter) the
   built-in filters are scored on every 4th scan (`sim.score_features.score_features`).

`Evaluation.format_table` prints one table: per algorithm the mean and standard deviation
over the seeds of its metrics; `Evaluation.to_dict` gives the same with every seed's value,
the scenario, the seeds and the package versions, for ``--json``.

User algorithms
---------------
An algorithm is given by a built-in name or an import path ``"package.module:attribute"``
(`load_object`; the current directory is importable, as for ``python -m``):

* localiser (`localizer_choice`): a built-in name of `sim.score_localization.LOCALIZERS`, a
  class or factory called with a `sim.score_localization.LocalizerContext` (or with no
  arguments when it takes none) for every seed, or an object following
  `processing.localization.Localizer` (reset for every seed);
* tracker (`tracker_choice`): ``"default"`` (the people pipeline with
  `sim.score_tracking.TRACKING_PARAMS`), ``"particle"`` (the same with a
  `processing.people.ParticleTracker`), a `processing.people.PipelineParams` (the pipeline
  with those parameters), a class or factory called with no arguments for every seed, or
  an object with ``update(scan) -> tracks`` (its ``reset()``, when it has one, is called
  before every seed); see `sim.score_tracking.score_tracking` for what tracks are;
* scan filter (`filter_choice`): a name of `sim.score_features.FILTERS` or a callable
  ``Scan -> Scan`` that keeps the beams (removed readings as ``nan``, REP 117); a class is
  instantiated with no arguments.

An algorithm that raises, or returns something else than it should (a non-`Estimate`, a
non-finite pose, tracks without an int id or with a non-finite position, a filter output
that is no `Scan` of the same beams), is a `Failure` naming the algorithm, the seed, the
step and what was wrong; the results of the other algorithms are kept. A bad import path
is a `PluginError` (a ValueError) at once, before anything runs.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import inspect
import logging
import math
import os
import re
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from processing.localization import Estimate, Localizer
from processing.metrics.filters import range_rms, score_outlier_removal
from processing.people import ParticleTracker, PipelineParams, StationaryPipeline
from processing.types import Scan
from sim.recording import Recording
from sim.scenario import Scenario, run
from sim.score_features import FILTERS, FilterReport, score_features
from sim.score_localization import LOCALIZERS, evaluate_localizers

__all__ = [
    "FEATURES_EVERY",
    "Algorithm",
    "Evaluation",
    "Failure",
    "PluginError",
    "SeedRun",
    "evaluate",
    "filter_choice",
    "load_object",
    "localizer_choice",
    "run_versions",
    "tracker_choice",
]

logger = logging.getLogger(__name__)

#: Feature extractors are scored on every ``FEATURES_EVERY``-th scan.
FEATURES_EVERY = 4

#: Name of the built-in tracker (the people pipeline with ``TRACKING_PARAMS``).
DEFAULT_TRACKER = "default"
#: Name of the built-in particle-filter tracker (the same pipeline, a `ParticleTracker`).
PARTICLE_TRACKER = "particle"


def _particle_pipeline() -> StationaryPipeline:
    """The people pipeline with ``TRACKING_PARAMS`` and 300 particles per person (seed 0)."""
    from sim.score_tracking import TRACKING_PARAMS

    return StationaryPipeline(TRACKING_PARAMS, tracker=ParticleTracker(
        TRACKING_PARAMS.tracker, n_particles=300, rng=0))  # fmt: skip


class PluginError(ValueError):
    """An algorithm argument that names nothing usable (the message names the argument)."""


# -- choosing algorithms ------------------------------------------------------------------------


def load_object(path: str, *, argument: str = "algorithm") -> Any:
    """The object an import path ``"package.module:attribute"`` names.

    The attribute may be dotted (``"mod:Outer.inner"``). The current directory is put on
    ``sys.path`` (at the end) when it is not there, so a module next to the user imports.

    Parameters
    ----------
    path : str
        ``"module:attribute"``.
    argument : str
        What the path was given as (``"--localizer"``), for the messages.

    Raises
    ------
    PluginError
        Not of the form ``module:attribute``, no such module (or it fails to import), or
        no such attribute.

    Examples
    --------
    >>> load_object("math:pi")
    3.141592653589793
    """
    if not isinstance(path, str) or path.count(":") != 1:
        raise PluginError(f"{argument} {path}: expected an import path module:attribute")
    module_name, attr = path.split(":")
    if not module_name or not attr:
        raise PluginError(f"{argument} {path}: expected an import path module:attribute")
    cwd = os.getcwd()
    if cwd not in sys.path and "" not in sys.path:
        sys.path.append(cwd)
    try:
        obj = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise PluginError(f"{argument} {path}: no module named {exc.name!r}") from None
    except Exception as exc:  # a user's module may fail in any way while it imports
        raise PluginError(f"{argument} {path}: importing {module_name} failed: "
                          f"{type(exc).__name__}: {exc}") from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise PluginError(f"{argument} {path}: {type(obj).__name__} "
                              f"{getattr(obj, '__name__', '?')!r} has no attribute {part!r}")
        obj = getattr(obj, part)
    return obj


@dataclass(frozen=True, slots=True, eq=False)
class Algorithm:
    """One chosen algorithm.

    Parameters
    ----------
    kind : {"filter", "localizer", "tracker"}
    name : str
        The name it was chosen by (a built-in name or the import path); its row's label.
    value : object
        What the scorer gets: a built-in name, a factory, an object, or (trackers) a
        `PipelineParams`.
    builtin : bool
        Whether it is one of scanbench's own.
    per_seed : bool
        Whether ``value`` is a factory called afresh for every seed (trackers and filters).
    """

    kind: str
    name: str
    value: Any
    builtin: bool
    per_seed: bool = False


def _takes(fn, n: int) -> bool:
    """Whether ``fn`` can be called with ``n`` positional arguments."""
    try:
        inspect.signature(fn).bind(*range(n))
    except TypeError:
        return False
    except ValueError:  # no signature (a builtin): assume it can
        return True
    return True


def localizer_choice(text: str) -> Algorithm:
    """A ``--localizer`` argument: a built-in name or ``module:attribute``.

    A class or function is a factory: called with the `LocalizerContext` when it takes one
    positional argument, with none when it takes none. Any other object must follow
    `processing.localization.Localizer`.

    Raises
    ------
    PluginError
        Unknown name, bad import path, or an object that is neither.
    """
    arg = "--localizer"
    if ":" not in text:
        if text in LOCALIZERS:
            return Algorithm("localizer", text, text, True)
        raise PluginError(f"{arg} {text}: unknown localiser; built-in ones are "
                          f"{', '.join(LOCALIZERS)}, or give an import path module:Class")
    obj = load_object(text, argument=arg)
    if inspect.isclass(obj) or inspect.isroutine(obj):
        # Always a plain function: a class has the protocol's attributes, so it would pass
        # for a localiser object itself (`isinstance(cls, Localizer)` is True).
        if _takes(obj, 1):
            def factory(ctx, _make=obj):
                return _GuardedLocalizer(_make(ctx))
        elif _takes(obj, 0):
            def factory(ctx, _make=obj):
                return _GuardedLocalizer(_make())
        else:
            raise PluginError(f"{arg} {text}: {obj.__name__} takes neither a LocalizerContext "
                              "nor no arguments")
        return Algorithm("localizer", text, factory, False)
    if isinstance(obj, Localizer):
        return Algorithm("localizer", text, _GuardedLocalizer(obj), False)
    raise PluginError(f"{arg} {text}: a {type(obj).__name__} is not a localiser class, factory "
                      "or object (reset, update, estimate)")


class _GuardedLocalizer:
    """A user's localiser, passed through, whose estimates must have a finite pose.

    `evaluate_localizers` checks that an update returns an `Estimate`; a pose built past
    `Pose2D`'s checks could still be NaN and would spoil the whole report, so it is an
    error of that update here. Other attributes (``particles``) are the wrapped object's.
    """

    def __init__(self, inner) -> None:
        self._inner = inner

    def __getattr__(self, name: str):
        if name == "_inner":
            raise AttributeError(name)
        return getattr(self._inner, name)

    @property
    def estimate(self):
        return self._inner.estimate

    def reset(self, map, initial=None, initial_cov=None) -> None:
        if not isinstance(self._inner, Localizer):
            raise TypeError(f"{type(self._inner).__name__} does not follow the Localizer "
                            "protocol (reset, update, estimate)")
        self._inner.reset(map, initial, initial_cov)

    def update(self, scan, odometry_delta):
        est = self._inner.update(scan, odometry_delta)
        if isinstance(est, Estimate):
            p = est.pose
            xyz = [p.x, p.y, p.theta]
            if not all(isinstance(v, float | int) and math.isfinite(v) for v in xyz):
                raise ValueError(f"returned a non-finite pose {xyz}")
        return est


def tracker_choice(text: str) -> Algorithm:
    """A ``--tracker`` argument: ``"default"``, ``"particle"`` or ``module:attribute``.

    Raises
    ------
    PluginError
        Unknown name, bad import path, or an object that is no `PipelineParams`, has no
        ``update`` method and is not callable without arguments.
    """
    arg = "--tracker"
    if ":" not in text:
        if text == DEFAULT_TRACKER:
            return Algorithm("tracker", text, None, True)
        if text == PARTICLE_TRACKER:
            return Algorithm("tracker", text, _particle_pipeline, True, per_seed=True)
        raise PluginError(f"{arg} {text}: unknown tracker; the built-in ones are "
                          f"{DEFAULT_TRACKER!r} and {PARTICLE_TRACKER!r}, or give an import "
                          "path module:Class")
    obj = load_object(text, argument=arg)
    if isinstance(obj, PipelineParams):
        return Algorithm("tracker", text, obj, False)
    if inspect.isclass(obj) or (inspect.isroutine(obj) and not hasattr(obj, "update")):
        if not _takes(obj, 0):
            raise PluginError(f"{arg} {text}: {obj.__name__} must be callable with no "
                              "arguments to build a tracker")
        return Algorithm("tracker", text, obj, False, per_seed=True)
    if callable(getattr(obj, "update", None)):
        return Algorithm("tracker", text, obj, False)
    raise PluginError(f"{arg} {text}: a {type(obj).__name__} is not a tracker (no update "
                      "method), a tracker class or factory, or PipelineParams")


def filter_choice(text: str) -> Algorithm:
    """A ``--filter`` argument: a name of `FILTERS` or ``module:attribute``.

    Raises
    ------
    PluginError
        Unknown name, bad import path, or an object that is not callable.
    """
    arg = "--filter"
    if ":" not in text:
        if text in FILTERS:
            return Algorithm("filter", text, text, True)
        raise PluginError(f"{arg} {text}: unknown filter; built-in ones are "
                          f"{', '.join(FILTERS)}, or give an import path module:function")
    obj = load_object(text, argument=arg)
    if inspect.isclass(obj):
        if not _takes(obj, 0):
            raise PluginError(f"{arg} {text}: {obj.__name__} must be callable with no "
                              "arguments to build a filter")
        return Algorithm("filter", text, obj, False, per_seed=True)
    if callable(obj):
        return Algorithm("filter", text, obj, False)
    raise PluginError(f"{arg} {text}: a {type(obj).__name__} is not callable (a filter is a "
                      "function Scan -> Scan)")


# -- results ------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Failure:
    """An algorithm that failed on one seed.

    Parameters
    ----------
    kind, name : str
        The algorithm (`Algorithm.kind`, `Algorithm.name`).
    seed : int
    step : int or None
        The update or scan index at which it failed (None: while being built).
    message : str
        What happened, with where.
    """

    kind: str
    name: str
    seed: int
    step: int | None
    message: str

    def describe(self) -> str:
        """One line: ``kind name, seed s: message``."""
        return f"{self.kind} {self.name}, seed {self.seed}: {self.message}"


@dataclass(frozen=True, slots=True)
class SeedRun:
    """What one seed's simulation was: its size and how long it took (wall seconds)."""

    seed: int
    wall_seconds: float
    steps: int
    scans: int
    collisions: int
    people_seen: int


@dataclass(frozen=True, slots=True, eq=False)
class Evaluation:
    """Scores of every algorithm over the seeds (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        The scenario (its seed is the first seed's).
    seeds : tuple of int
    rows : tuple of (kind, name, builtin)
        The algorithms in table order (filter, localisers, tracker, features).
    metrics : Mapping[(kind, name), tuple of dict or None]
        Per algorithm and seed, its metrics (SI units: metres, radians, seconds,
        fractions); None for a seed it failed on.
    failures : tuple of Failure
    runs : tuple of SeedRun
    first : Mapping[str, object]
        The first seed's ``recording`` and its reports (``localization``, ``tracking``,
        ``features``, ``filter``) where they ran, for the rerun recording.
    """

    scenario: Scenario
    seeds: tuple[int, ...]
    rows: tuple[tuple[str, str, bool], ...]
    metrics: MappingProxyType
    failures: tuple[Failure, ...]
    runs: tuple[SeedRun, ...]
    first: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))

    @property
    def ok(self) -> bool:
        """Whether no algorithm failed."""
        return not self.failures

    def summary(self, kind: str, name: str) -> dict[str, dict[str, float]]:
        """Per metric of one algorithm: ``mean``, ``std``, ``min``, ``max`` and ``n``.

        Over the seeds where it ran and the value is finite; ``std`` with ddof 1 (nan for
        one value).
        """
        per_seed = self.metrics[(kind, name)]
        keys: list[str] = []
        for m in per_seed:
            for k in m or {}:
                if k not in keys:
                    keys.append(k)
        out = {}
        for k in keys:
            v = np.array([m[k] for m in per_seed if m is not None and k in m], dtype=float)
            v = v[np.isfinite(v)]
            out[k] = {
                "mean": float(v.mean()) if v.size else math.nan,
                "std": float(v.std(ddof=1)) if v.size > 1 else math.nan,
                "min": float(v.min()) if v.size else math.nan,
                "max": float(v.max()) if v.size else math.nan,
                "n": int(v.size),
            }
        return out

    def format_table(self) -> str:
        """The one score table: a section per kind, a row per algorithm, ``mean±std``."""
        n = len(self.seeds)
        head = (f"scores over {n} seed{'s' if n > 1 else ''} ({_seed_list(self.seeds)})"
                + (": mean±std over the seeds each algorithm completed" if n > 1 else ""))
        out = [head]
        for kind in _KIND_ORDER:
            names = [(nm, b) for k, nm, b in self.rows if k == kind]
            if not names:
                continue
            cols = _COLUMNS[kind]
            rows = []
            for nm, _ in names:
                per_seed = self.metrics[(kind, nm)]
                done = sum(m is not None for m in per_seed)
                if done == 0:
                    rows.append([nm, f"0/{n}", "FAILED (see below)"])
                    continue
                s = self.summary(kind, nm)
                cells = [nm, f"{done}/{n}"]
                for key, _, scale, fmt in cols:
                    cells.append(_cell(s.get(key), scale, fmt))
                rows.append(cells)
            out += ["", *_table([_KIND_TITLES[kind], "seeds", *(c[1] for c in cols)], rows)]
        if self.failures:
            out += ["", f"failures ({len(self.failures)}; the other results are kept):"]
            out += [f"  {f.describe()}" for f in self.failures]
        return "\n".join(out)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description: scenario, seeds, versions, runs, scores and failures.

        Non-finite numbers become None (JSON has no NaN).
        """
        algorithms = []
        for kind, name, builtin in self.rows:
            per_seed = self.metrics[(kind, name)]
            summary = self.summary(kind, name)
            metrics = {}
            for key, stats in summary.items():
                values = [None if m is None or key not in m else m[key] for m in per_seed]
                metrics[key] = stats | {"values": values}
            algorithms.append({
                "kind": kind, "name": name, "source": "built-in" if builtin else "import path",
                "seeds_completed": sum(m is not None for m in per_seed), "metrics": metrics,
            })
        describe = self.scenario.describe()
        describe.pop("seed", None)
        return _jsonable({
            "format": "scanbench-run/1",
            "scenario": describe,
            "seeds": list(self.seeds),
            "versions": run_versions(),
            "runs": [dataclasses.asdict(r) for r in self.runs],
            "algorithms": algorithms,
            "failures": [dataclasses.asdict(f) for f in self.failures],
        })


_KIND_ORDER = ("filter", "localizer", "tracker", "features")
_KIND_TITLES = {"filter": "filter", "localizer": "localiser", "tracker": "tracker",
                "features": "features"}
_DEG = 180.0 / math.pi

#: Per kind, the table's columns: (metric key, header, display scale, format).
_COLUMNS = {
    "filter": [
        ("outlier_recall", "outliers removed %", 100.0, ".1f"),
        ("outlier_precision", "precision %", 100.0, ".1f"),
        ("good_removed", "good removed %", 100.0, ".2f"),
        ("rms_before_m", "rms before mm", 1e3, ".1f"),
        ("rms_after_m", "rms after mm", 1e3, ".1f"),
        ("points_kept", "kept %", 100.0, ".1f"),
    ],
    "localizer": [
        ("ate_position_rmse_m", "ATE m", 1.0, ".4f"),
        ("ate_position_max_m", "max m", 1.0, ".3f"),
        ("ate_heading_rmse_rad", "head° rmse", _DEG, ".3f"),
        ("rpe_m_per_m", "RPE m/m", 1.0, ".4f"),
        ("rpe_rad_per_m", "°/m", _DEG, ".3f"),
        ("failure_rate", "fail %", 100.0, ".1f"),
        ("cpu_median_s", "CPU ms", 1e3, ".2f"),
    ],
    "tracker": [
        ("mota", "MOTA", 1.0, ".3f"),
        ("motp_m", "MOTP m", 1.0, ".3f"),
        ("idf1", "IDF1", 1.0, ".3f"),
        ("id_switches", "IDsw", 1.0, ".1f"),
        ("false_positives", "FP", 1.0, ".0f"),
        ("misses", "miss", 1.0, ".0f"),
        ("person_ap_0.5", "AP@0.5", 1.0, ".3f"),
        ("scans_per_s", "scans/s", 1.0, ".0f"),
    ],
    "features": [
        ("tp_rate", "TP %", 100.0, ".1f"),
        ("fp_rate", "FP %", 100.0, ".1f"),
        ("sigma_rho_m", "σρ mm", 1e3, ".1f"),
        ("sigma_alpha_rad", "σα deg", _DEG, ".3f"),
        ("length_recall", "len rec %", 100.0, ".1f"),
        ("mean_error_m", "corner err mm", 1e3, ".1f"),
    ],
}


def _cell(stats, scale: float, fmt: str) -> str:
    if stats is None or stats["n"] == 0:
        return "-"
    text = format(stats["mean"] * scale, fmt)
    if math.isfinite(stats["std"]):
        text += "±" + format(stats["std"] * scale, fmt)
    return text


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    full = [r for r in rows if len(r) == len(header)]
    widths = [max([len(h)] + [len(r[i]) for r in full]) for i, h in enumerate(header)]
    widths[0] = max([widths[0]] + [len(r[0]) for r in rows])

    def fmt(cells):
        if len(cells) != len(header):
            return "  ".join([cells[0].ljust(widths[0]), *cells[1:]])
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths, strict=True))).rstrip()

    return [fmt(header), "  ".join("-" * w for w in widths), *(fmt(r) for r in rows)]


def _seed_list(seeds: Sequence[int]) -> str:
    s = list(seeds)
    if len(s) > 2 and s == list(range(s[0], s[-1] + 1)):
        return f"{s[0]}-{s[-1]}"
    return ", ".join(map(str, s))


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer | np.bool_):
        return value.item()
    if isinstance(value, str) and value in ("inf", "-inf", "nan"):
        return None
    return value


def run_versions() -> dict[str, Any]:
    """Python and package versions behind a run's numbers.

    `sim.bench_worker.worker_versions` (python, platform, scanbench, numpy, numba, pymunk,
    scipy) plus gymnasium and rerun-sdk.
    """
    from importlib import metadata as md

    from sim.bench_worker import worker_versions

    out = dict(worker_versions())
    out.pop("ray", None)
    for pkg in ("gymnasium", "rerun-sdk"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


# -- metrics of each scorer ---------------------------------------------------------------------


def _localizer_metrics(row) -> dict[str, float]:
    a, pm = row.ate, row.rpe_per_metre
    return {
        "ate_position_rmse_m": a.position_rmse, "ate_position_mean_m": a.position_mean,
        "ate_position_max_m": a.position_max, "ate_heading_rmse_rad": a.heading_rmse,
        "ate_heading_max_rad": a.heading_max, "rpe_m_per_m": pm.trans_drift,
        "rpe_rad_per_m": pm.rot_drift, "rpe_m_per_s": row.rpe_per_second.trans_drift,
        "rpe_rad_per_s": row.rpe_per_second.rot_drift,
        "time_to_converge_s": row.time_to_converge, "failure_rate": row.failure_rate,
        "cpu_median_s": row.cpu_median, "updates": float(row.updates),
    }


def _tracking_metrics(report, with_detections: bool) -> dict[str, float]:
    m = report.mot["coast"]
    out = {
        "mota": m.mota, "motp_m": m.motp, "idf1": m.idf1, "id_switches": float(m.num_switches),
        "id_switches_per_5min": report.switches_per_5min("coast"),
        "fragmentations": float(m.num_fragmentations),
        "false_positives": float(m.num_false_positives), "misses": float(m.num_misses),
        "precision": m.precision, "recall": m.recall, "scans_per_s": report.pipeline_rate,
        "frames": float(report.n_frames),
    }
    if with_detections:
        for t, d in report.person_detection.items():
            out[f"person_ap_{t:g}"] = d.average_precision
        for t, d in report.leg_detection.items():
            out[f"leg_ap_{t:g}"] = d.average_precision
    return out


def _filter_metrics(f: FilterReport) -> dict[str, float]:
    o = f.outliers
    out = {
        "outlier_recall": o.recall, "outlier_precision": o.precision,
        "good_removed": o.false_removal_rate, "rms_before_m": f.rms_before,
        "rms_after_m": f.rms_after,
        "points_kept": f.points_after / f.points_before if f.points_before else math.nan,
    }
    for kind, k in o.kinds.items():
        if k.count and kind not in ("clean", "noise"):
            out[f"recall_{kind}"] = k.recall
    return out


def _feature_metrics(report) -> dict[str, dict[str, float]]:
    out = {}
    for name, s in report.lines.items():
        out[name] = {"tp_rate": s.true_positive_rate, "fp_rate": s.false_positive_rate,
                     "sigma_rho_m": s.sigma_rho, "sigma_alpha_rad": s.sigma_alpha,
                     "length_recall": s.length_recall}
    c = report.corners
    if c is not None:
        out["corners"] = {"tp_rate": c.recall, "fp_rate": c.false_positive_rate,
                          "mean_error_m": c.mean_error}
    return out


# -- running ------------------------------------------------------------------------------------


class _StepError(Exception):
    """An algorithm failed at a step; ``step`` and the message say where and how."""

    def __init__(self, step: int | None, message: str) -> None:
        super().__init__(message)
        self.step = step


def _builtin_filter(name: str) -> Callable[[Scan], Scan]:
    from sim.score_features import DEFAULT_PARAMS, _filter_fns

    return _filter_fns((name,), dict(DEFAULT_PARAMS))[name]


def _apply_filter(recording: Recording, fn: Callable[[Scan], Scan]):
    """``(filtered recording, FilterReport)``; raises `_StepError` on a bad output.

    Scored as `sim.score_features` scores its filters: outlier removal pooled over the
    scans, the median over the scans of the RMS range error before and after.
    """
    n = recording.beam_angles.size
    ranges = np.empty_like(recording.scan_ranges)
    corr, removed, valid, rms_b, rms_a = [], [], [], [], []
    for i in range(recording.num_scans):
        scan = recording.scan(i)
        where = f"scan {i} (t = {scan.stamp:.3f} s)"
        try:
            after = fn(scan)
        except Exception as exc:  # a user's filter may raise anything
            raise _StepError(i, f"{where}: {type(exc).__name__}: {exc}") from exc
        if not isinstance(after, Scan):
            raise _StepError(i, f"{where}: returned {type(after).__name__}, expected a Scan")
        if len(after) != n or not np.array_equal(after.angles, scan.angles):
            raise _StepError(i, f"{where}: returned a Scan of {len(after)} beams with other "
                                f"angles; a filter must keep the {n} beams (nan = removed)")
        truth = recording.beam_truth(i)
        before_valid = np.array(scan.valid)
        after_valid = np.array(after.valid)
        corr.append(truth.corruption)
        removed.append(before_valid & ~after_valid)
        valid.append(before_valid)
        rms_b.append(range_rms(scan.ranges, truth.true_range, before_valid))
        rms_a.append(range_rms(after.ranges, truth.true_range, after_valid))
        ranges[i] = after.ranges
    filtered = dataclasses.replace(recording, scan_ranges=ranges)
    def cat(parts, dtype):
        return np.concatenate(parts) if parts else np.zeros(0, dtype)

    out = score_outlier_removal(cat(corr, np.int8), cat(removed, bool), valid=cat(valid, bool))
    report = FilterReport(
        name="", outliers=out, rms_before=_nanmedian(rms_b), rms_after=_nanmedian(rms_a),
        points_before=int(sum(v.sum() for v in valid)),
        points_after=int(sum((v & ~r).sum() for v, r in zip(valid, removed, strict=True))),
    )
    return filtered, report


def _nanmedian(values) -> float:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else math.nan


class _GuardedTracker:
    """Passes ``update`` on to a user's tracker; what it raises is a `_StepError`.

    ``update`` has the signature of the tracker's own (``functools.wraps``), so that the
    scorer sees whether it takes a sweep's ``end_pose``.
    """

    def __init__(self, inner) -> None:
        self.inner = inner
        self.calls = 0

        @functools.wraps(inner.update)
        def update(scan, *args, **kwargs):
            i = self.calls
            self.calls += 1
            try:
                return inner.update(scan, *args, **kwargs)
            except Exception as exc:  # a user's tracker may raise anything
                raise _StepError(i, f"scan {i} (t = {scan.stamp:.3f} s): "
                                    f"{type(exc).__name__}: {exc}") from exc

        self.update = update


_STEP = re.compile(r"^(?:update|scan) (\d+)")


def _step_of(message: str) -> int | None:
    m = _STEP.match(message)
    return int(m.group(1)) if m else None


def evaluate(scenario: Scenario, seeds: Sequence[int], *,
             localizers: Sequence[Algorithm] = (), tracker: Algorithm | None = None,
             scan_filter: Algorithm | None = None, features: bool = False,
             progress: Callable[[float], None] | None = None) -> Evaluation:
    """Run ``scenario`` for every seed and score the chosen algorithms on each run.

    Parameters
    ----------
    scenario : Scenario
        What to simulate (its seed is replaced by each of ``seeds``).
    seeds : sequence of int
        Seeds (>= 0), at least one, distinct.
    localizers : sequence of Algorithm
        From `localizer_choice`; distinct names.
    tracker : Algorithm, optional
        From `tracker_choice` (the scenario needs a crowd).
    scan_filter : Algorithm, optional
        From `filter_choice`.
    features : bool
        Score the line extractors and corners (and the built-in filters without a
        ``scan_filter``) on every `FEATURES_EVERY`-th scan.
    progress : callable, optional
        Called with the fraction of the simulation done over all seeds, in [0, 1].

    Returns
    -------
    Evaluation
        The first seed's recording and reports are kept in ``first``.

    Raises
    ------
    ValueError
        Bad seeds or algorithms, or a run too short to hold one complete scan when there is
        something to score.
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ValueError("seeds must hold at least one seed")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct, got {list(seeds)}")
    for alg, kind in [(a, "localizer") for a in localizers] + [(tracker, "tracker"),
                                                                (scan_filter, "filter")]:
        if alg is not None and (not isinstance(alg, Algorithm) or alg.kind != kind):
            raise TypeError(f"{kind} must be an Algorithm of kind {kind!r}, got {alg!r}")
    names = [a.name for a in localizers]
    if len(set(names)) != len(names):
        raise ValueError(f"localizers must have distinct names, got {names}")
    spec = scenario.world_spec()
    base = scenario.replace(world=spec)
    rows: list[tuple[str, str, bool]] = []
    if scan_filter is not None:
        rows.append(("filter", scan_filter.name, scan_filter.builtin))
    rows += [("localizer", a.name, a.builtin) for a in localizers]
    if tracker is not None:
        rows.append(("tracker", tracker.name, tracker.builtin))
    metrics: dict[tuple[str, str], list] = {}
    failures: list[Failure] = []
    runs: list[SeedRun] = []
    first: dict[str, Any] = {}

    def put(kind: str, name: str, k: int, values: dict | None) -> None:
        metrics.setdefault((kind, name), [None] * len(seeds))[k] = values

    def fail(alg_kind: str, name: str, seed: int, step, message: str) -> None:
        failures.append(Failure(alg_kind, name, seed, step, message))
        logger.warning("%s %s failed on seed %d: %s", alg_kind, name, seed, message)

    for k, seed in enumerate(seeds):
        for kind, name, _ in rows:
            put(kind, name, k, None)
        t0 = time.perf_counter()
        recording = run(base.replace(seed=seed), progress=None if progress is None else (
            lambda f, k=k: progress((k + f) / len(seeds))))
        wall = time.perf_counter() - t0
        steps = recording.times.size - 1
        runs.append(SeedRun(seed, wall, steps, recording.num_scans,
                            int(recording.collisions[-1]) if steps else 0,
                            int(np.unique(recording.people["id"]).size)))
        if recording.num_scans == 0 and (rows or features):
            lidar = base.lidar_spec()
            raise ValueError(
                f"seed {seed}: the {base.duration:g} s run holds no complete scan (a "
                f"{lidar.name} scan takes {1.0 / lidar.scan_rate:g} s), so there is nothing "
                "to score; give a longer duration")
        keep = k == 0
        if keep:
            first["recording"] = recording
        scans = recording
        if scan_filter is not None:
            fn = scan_filter.value
            try:
                if scan_filter.builtin:
                    fn = _builtin_filter(fn)
                elif scan_filter.per_seed:
                    fn = fn()
                    if not callable(fn):
                        raise _StepError(None, f"built a {type(fn).__name__}, which is not "
                                               "callable")
                scans, freport = _apply_filter(recording, fn)
            except _StepError as exc:
                fail("filter", scan_filter.name, seed, exc.step,
                     f"{exc}; this seed's other algorithms ran on the unfiltered scans")
            except Exception as exc:  # building the filter may raise anything
                fail("filter", scan_filter.name, seed, None,
                     f"construction: {type(exc).__name__}: {exc}")
            else:
                put("filter", scan_filter.name, k, _filter_metrics(freport))
                if keep:
                    first["filter"] = dataclasses.replace(freport, name=scan_filter.name)
        if localizers:
            report = evaluate_localizers(scans, spec, [(a.name, a.value) for a in localizers],
                                         initial="truth", seed=seed)
            for row in report.rows:
                if row.ok:
                    put("localizer", row.name, k, _localizer_metrics(row))
                else:
                    fail("localizer", row.name, seed, _step_of(row.error), row.error)
            if keep:
                first["localization"] = report
        if tracker is not None:
            result, pipeline = _run_tracker(tracker, scans, spec, seed, fail)
            if result is not None:
                put("tracker", tracker.name, k, _tracking_metrics(result, pipeline))
                if keep:
                    first["tracking"] = result
        if features:
            try:
                freport = score_features(scans, spec, every=FEATURES_EVERY,
                                         filters=() if scan_filter is not None else FILTERS)
            except Exception as exc:  # a bug in a built-in scorer must not lose the rest
                fail("features", "score_features", seed, None, f"{type(exc).__name__}: {exc}")
            else:
                for name, values in _feature_metrics(freport).items():
                    if ("features", name) not in metrics:
                        rows.append(("features", name, True))
                        metrics[("features", name)] = [None] * len(seeds)
                    put("features", name, k, values)
                for name, f in freport.filters.items():
                    if ("filter", name) not in metrics:
                        rows.append(("filter", name, True))
                        metrics[("filter", name)] = [None] * len(seeds)
                    put("filter", name, k, _filter_metrics(f))
                if keep:
                    first["features"] = freport
    order = {kind: i for i, kind in enumerate(_KIND_ORDER)}
    rows.sort(key=lambda r: order[r[0]])  # stable: the order given within a kind
    for key in metrics:
        metrics[key] = tuple(metrics[key])
    return Evaluation(scenario=base.replace(seed=seeds[0]), seeds=seeds, rows=tuple(rows),
                      metrics=MappingProxyType(metrics), failures=tuple(failures),
                      runs=tuple(runs), first=MappingProxyType(first))


def _run_tracker(alg: Algorithm, recording: Recording, spec, seed: int, fail):
    """``(report, ran the pipeline)`` of one seed; ``(None, False)`` after a failure."""
    from sim.score_tracking import score_tracking

    params, obj = None, None
    try:
        value = alg.value
        if alg.per_seed:
            value = value()
        if isinstance(value, PipelineParams):
            params = value
        elif value is not None:
            if not callable(getattr(value, "update", None)):
                raise TypeError(f"built a {type(value).__name__}, which has no update method")
            if callable(getattr(value, "reset", None)):
                value.reset()
            obj = _GuardedTracker(value)
    except Exception as exc:  # a user's factory or reset may raise anything
        fail("tracker", alg.name, seed, None, f"construction: {type(exc).__name__}: {exc}")
        return None, False
    try:
        report = score_tracking(recording, params=params, tracker=obj, spec=spec)
        return report, obj is None or isinstance(value, StationaryPipeline)
    except _StepError as exc:
        fail("tracker", alg.name, seed, exc.step, str(exc))
    except (TypeError, ValueError) as exc:
        msg = str(exc)
        step = _step_of(msg)
        fail("tracker", alg.name, seed, step,
             msg if step is not None else f"{type(exc).__name__}: {msg}")
    return None, False
