"""Regression gates for CI: thresholds on leaderboard means, and comparison with a baseline.

A threshold ``[ALGORITHM:]METRIC=VALUE`` applies to every leaderboard row (one algorithm in
one world at one noise level, averaged over seeds, see `sim.bench_report.leaderboard`) that
has the metric, or only to the rows of ``ALGORITHM``: ``fail_under`` fails a row whose mean
is below the value (for higher-is-better metrics), ``fail_over`` one whose mean is above it
(lower-is-better). Suites can carry their own thresholds (``gates:`` per task); the command
line adds ``--fail-under`` and ``--fail-over``.

A baseline is a results file exported earlier (``scanbench export DB OLD.json``). Its rows
are aggregated like the new ones, and every row mean that got worse beyond the tolerance
(``|new - old| > abs_tol + rel_tol * |old|`` in the bad direction, by the metric's
``better``), every row with more failed cells than before and every row that disappeared is
reported. Timings (`sim.bench_tasks.Metric.timing`) are left out unless asked for.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from sim.errors import ScanbenchError

__all__ = [
    "Gate",
    "GateError",
    "Violation",
    "check_baseline",
    "check_gates",
    "load_baseline",
    "parse_gate",
]

_GATE = re.compile(r"\s*(?:(?P<alg>[^:=\s]+(?::[^:=\s]+)?)\s*:\s*)??(?P<metric>[A-Za-z_]\w*)"
                   r"\s*=\s*(?P<value>\S+)\s*\Z")


class GateError(ScanbenchError, ValueError):
    """A gate or a baseline file is malformed, or names a metric that no result has."""


@dataclass(frozen=True, slots=True)
class Gate:
    """A threshold on the leaderboard means of one metric.

    Parameters
    ----------
    metric : str
    bound : {"under", "over"}
        ``"under"``: fail when a mean is below ``value``; ``"over"``: above it.
    value : float
    algorithm : str, optional
        Only rows of this algorithm (default: every algorithm).
    task : str, optional
        Only rows of this task (suite gates are per task).
    """

    metric: str
    bound: str
    value: float
    algorithm: str | None = None
    task: str | None = None

    def __post_init__(self) -> None:
        if self.bound not in ("under", "over"):
            raise GateError(f"bound must be 'under' or 'over', got {self.bound!r}")
        if not math.isfinite(self.value):
            raise GateError(f"gate value must be finite, got {self.value!r}")

    def describe(self) -> str:
        """``"fail-under plicp:success_rate=0.9"``."""
        who = f"{self.algorithm}:" if self.algorithm else ""
        return f"fail-{self.bound} {who}{self.metric}={self.value:g}"


@dataclass(frozen=True, slots=True)
class Violation:
    """A leaderboard row that failed a gate or got worse than the baseline."""

    row: str
    metric: str
    message: str

    def __str__(self) -> str:
        return f"{self.row}: {self.message}"


def parse_gate(text: str, bound: str) -> Gate:
    """A gate from ``"[ALGORITHM:]METRIC=VALUE"`` (the algorithm may be an import path).

    Examples
    --------
    >>> parse_gate("plicp:success_rate=0.9", "under")
    Gate(metric='success_rate', bound='under', value=0.9, algorithm='plicp', task=None)
    >>> parse_gate("trans_error_median = 0.05", "over").describe()
    'fail-over trans_error_median=0.05'
    """
    m = _GATE.match(text)
    if m is None:
        raise GateError(f"expected [ALGORITHM:]METRIC=VALUE, got {text!r}")
    try:
        value = float(m["value"])
    except ValueError:
        raise GateError(f"expected a number after '=', got {m['value']!r} in {text!r}") from None
    if not math.isfinite(value):
        raise GateError(f"expected a finite number after '=', got {m['value']!r}")
    return Gate(m["metric"], bound, value, m["alg"])


def _row_name(group) -> str:
    return " ".join(f"{k}={v}" for k, v in group.keys.items())


def check_gates(groups: Sequence, gates: Iterable[Gate]) -> list[Violation]:
    """The leaderboard rows that fail a threshold.

    Parameters
    ----------
    groups : sequence of sim.bench_report.Group
    gates : iterable of Gate

    Raises
    ------
    GateError
        For a gate whose metric (or algorithm) is in no row, suggesting the nearest metric.
    """
    from sim.bench_report import metric_specs
    from worlds.errors import did_you_mean

    declared = {t: metric_specs(t) for t in {str(g.keys.get("task")) for g in groups}}
    out = []
    for gate in gates:
        rows = [g for g in groups
                if (gate.metric in g.stats or gate.metric in declared[str(g.keys.get("task"))])
                and (gate.algorithm is None or g.keys.get("algorithm") == gate.algorithm)
                and (gate.task is None or g.keys.get("task") == gate.task)]
        if not rows:
            metrics = sorted({m for g in groups for m in g.stats}
                             | {m for d in declared.values() for m in d})
            algs = sorted({str(g.keys.get("algorithm")) for g in groups})
            if gate.metric not in metrics:
                raise GateError(f"{gate.describe()}: no result has metric {gate.metric!r}; "
                                f"{did_you_mean(gate.metric, metrics)}")
            where = f" of task {gate.task}" if gate.task else ""
            raise GateError(f"{gate.describe()}: no result of algorithm {gate.algorithm!r}"
                            f"{where} has it; algorithms: {', '.join(algs)}")
        for g in rows:
            stat = g.stats.get(gate.metric)
            mean = math.nan if stat is None else stat.mean
            if math.isnan(mean):  # no value at all fails any threshold
                out.append(Violation(_row_name(g), gate.metric,
                                     f"{gate.metric} has no value ({g.cells} cells ok, "
                                     f"{g.failed} failed; {gate.describe()})"))
            elif mean < gate.value if gate.bound == "under" else mean > gate.value:
                cmp = "<" if gate.bound == "under" else ">"
                out.append(Violation(_row_name(g), gate.metric,
                                     f"{gate.metric} = {mean:.6g} {cmp} {gate.value:g} "
                                     f"({gate.describe()})"))
    return out


def load_baseline(path: str | Path) -> list[dict]:
    """The result rows of a JSON export (`sim.bench_store.export_rows`).

    Raises
    ------
    GateError
        When the file is missing, not JSON, or not a scanbench results export.
    """
    from sim.bench_store import EXPORT_FORMAT

    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise GateError(f"{path}: no such baseline file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise GateError(f"{path}: not a readable JSON baseline ({exc})") from None
    if not isinstance(data, Mapping) or data.get("format") != EXPORT_FORMAT \
            or not isinstance(data.get("rows"), list):
        raise GateError(f"{path}: not a scanbench results export (expected format "
                        f"{EXPORT_FORMAT!r}; write one with `scanbench export DB FILE.json`)")
    rows = []
    for i, r in enumerate(data["rows"]):
        if not isinstance(r, Mapping) or not isinstance(r.get("metrics"), Mapping):
            raise GateError(f"{path}: malformed result row {str(r)[:60]!r}")
        metrics = {k: _metric_value(v, path, i, k) for k, v in r["metrics"].items()}
        rows.append(dict(r) | {"metrics": metrics})
    return rows


def _metric_value(value, path, row: int, name: str) -> float:
    """A baseline metric as a float (None is NaN); anything else is refused, named."""
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise GateError(f"{path}: row {row}: metric {name!r} must be a number or null, "
                        f"got {value!r}")
    return float(value)


def check_baseline(new: Sequence, old: Sequence, metrics: Mapping, *, rel_tol: float = 0.05,
                   abs_tol: float = 1e-9, timing: bool = False) -> list[Violation]:
    """Leaderboard rows that got worse than in the baseline (see the module docstring).

    Parameters
    ----------
    new, old : sequence of sim.bench_report.Group
        The current and the baseline leaderboard, aggregated over the same columns.
    metrics : Mapping[str, sim.bench_tasks.Metric]
        Declarations by metric name (metrics without one are not compared).
    rel_tol, abs_tol : float
        Tolerance, relative to the baseline mean and absolute (>= 0).
    timing : bool
        Compare timing metrics too.
    """
    if not (rel_tol >= 0 and abs_tol >= 0):
        raise GateError(f"tolerances must be >= 0, got {rel_tol!r} and {abs_tol!r}")
    current = {tuple(g.keys.items()): g for g in new}
    out = []
    for g_old in old:
        name = _row_name(g_old)
        g_new = current.get(tuple(g_old.keys.items()))
        if g_new is None:
            out.append(Violation(name, "", "missing from the new results"))
            continue
        if g_new.failed > g_old.failed:
            out.append(Violation(name, "", f"failed cells {g_old.failed} -> {g_new.failed}"))
        for metric, s_old in g_old.stats.items():
            spec = metrics.get(metric)
            if spec is None or (spec.timing and not timing) or metric not in g_new.stats:
                continue
            a, b = s_old.mean, g_new.stats[metric].mean
            if _worse(a, b, spec.better, rel_tol, abs_tol):
                out.append(Violation(name, metric, f"{metric} {a:.6g} -> {b:.6g} "
                                     f"({spec.better} is better)"))
    return out


def _worse(old: float, new: float, better: str, rel_tol: float, abs_tol: float) -> bool:
    if math.isnan(new):
        return not math.isnan(old)
    if math.isnan(old) or old == new:
        return False
    if math.isinf(old) or math.isinf(new):
        return new > old if better == "lower" else new < old
    margin = abs_tol + rel_tol * abs(old)
    return new > old + margin if better == "lower" else new < old - margin
