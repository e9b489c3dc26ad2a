"""The benchmark runner: run a suite's cells on a backend into a results database, report them.

`run_suite` expands a suite (`sim.bench_suite`) into cells, skips those the database already
holds (by cell key), runs the others on a backend (`sim.bench_backends`: local worker
processes, Ray, or inline) and writes each result as it arrives (`sim.bench_store`), with a
progress display. The command-line side -- ``scanbench bench``, ``scanbench report``,
``scanbench export`` -- is `add_bench_parsers` plus the handlers in `BENCH_COMMANDS`, for
`sim.cli`; ``python -m sim.bench`` runs the same commands on their own.

Exit codes: 0 success; 1 a regression gate failed or (without ``--allow-failures``) a cell
failed; 2 bad usage or a bad suite, database or baseline file (one line on stderr).
"""

from __future__ import annotations

import argparse
import logging
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from sim.argtypes import nonnegative_float, positive_int
from sim.bench_gates import Gate, GateError, check_baseline, check_gates, load_baseline, parse_gate
from sim.bench_report import (
    BY_COLUMNS,
    DEFAULT_BY,
    leaderboard,
    metric_specs,
    render_markdown,
    render_rich,
    tables,
)
from sim.errors import ScanbenchError

if TYPE_CHECKING:  # the rest is imported when a command runs, so `scanbench` starts fast
    from sim.bench_suite import Suite
    from sim.bench_worker import CellResult

__all__ = ["BENCH_COMMANDS", "BenchUsageError", "RunSummary", "add_bench_parsers", "cmd_bench",
           "cmd_export", "cmd_report", "git_revision", "main", "run_suite"]

_log = logging.getLogger(__name__)

#: Default results database of ``scanbench bench`` and ``scanbench report``.
DEFAULT_DB = Path("bench.sqlite")
#: Exit code of a failed gate or failed cells.
EXIT_FAILED = 1
#: The backends of `sim.bench_backends.BACKENDS`.
BACKEND_NAMES = ("local", "ray", "inline")


class BenchUsageError(ScanbenchError, ValueError):
    """A bad command-line argument of the bench commands (exit code 2)."""


@dataclass(frozen=True, slots=True)
class RunSummary:
    """What `run_suite` did.

    Attributes
    ----------
    suite : str
    total : int
        Cells in the suite.
    skipped : int
        Cells already done in the database (not run again).
    ran, failed : int
        Cells run now, and how many of them failed.
    wall_time : float
        Seconds the run took.
    """

    suite: str
    total: int
    skipped: int
    ran: int
    failed: int
    wall_time: float


def git_revision() -> str | None:
    """The git revision of the scanbench checkout (``"+dirty"`` with local changes), or None."""
    root = Path(__file__).resolve().parents[1]
    if not (root / ".git").exists():
        return None
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return rev + ("+dirty" if dirty else "") if rev else None


def run_suite(suite: Suite, db: str | Path = DEFAULT_DB, *, backend: str = "local",
              workers: int | None = None, address: str | None = None, force: bool = False,
              progress: Callable[[str, object], None] | None = None) -> RunSummary:
    """Run the cells of ``suite`` not yet done in ``db``, writing each result as it comes.

    Parameters
    ----------
    suite : Suite
    db : str or Path
        The results database (created when missing).
    backend : {"local", "ray", "inline"}
    workers : int, optional
        Worker processes (local) or CPUs of a local Ray instance (default: the core count).
    address : str, optional
        Address of a Ray cluster.
    force : bool
        Run every cell again, done or not.
    progress : callable, optional
        ``progress(event, value)`` with events ``"start"`` (value: (to run, total)),
        ``"result"`` (a `CellResult`) and ``"end"`` (the `RunSummary`).

    Returns
    -------
    RunSummary
    """
    from sim.bench_backends import BACKENDS
    from sim.bench_store import Store

    if backend not in BACKENDS:
        raise BenchUsageError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    cells = suite.cells()
    start = time.perf_counter()
    revision = git_revision()
    with Store(db) as store:
        store.record_suite(suite.describe() | {"cells": sorted(c.key for c in cells)})
        status = store.status(suite.name)
        todo = [c for c in cells if force or status.get(c.key) != "ok"]
        if progress is not None:
            progress("start", (len(todo), len(cells)))
        failed = ran = 0
        if todo:
            for result in BACKENDS[backend](todo, workers=workers, address=address):
                store.put(result, git_revision=revision, backend=backend)
                ran += 1
                failed += result.status != "ok"
                if progress is not None:
                    progress("result", result)
    summary = RunSummary(suite.name, len(cells), len(cells) - len(todo), ran, failed,
                         time.perf_counter() - start)
    if progress is not None:
        progress("end", summary)
    return summary


# -- progress -------------------------------------------------------------------------------


class _Progress:
    """Completed/total cells, failures and ETA: a rich bar on a terminal, else a few lines."""

    def __init__(self, suite: str, *, rich: bool, stream=None, every: float = 30.0) -> None:
        self.suite, self.rich, self.every = suite, rich, every
        self.stream = stream or sys.stderr
        self.total = self.done = self.failed = 0
        self.t0 = time.perf_counter()
        self._last_line = self.t0
        self._last_tenth = 0
        self._bar = self._task = None

    def __call__(self, event: str, value) -> None:
        if event == "start":
            self.total, everything = value
            self.t0 = time.perf_counter()
            skipped = everything - self.total
            self._line(f"bench {self.suite}: {everything} cells, {skipped} done before, "
                       f"{self.total} to run")
            if self.rich and self.total:
                from rich.console import Console
                from rich.progress import (
                    BarColumn,
                    MofNCompleteColumn,
                    Progress,
                    TextColumn,
                    TimeElapsedColumn,
                    TimeRemainingColumn,
                )

                self._bar = Progress(
                    TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("cells  [red]{task.fields[failed]} failed[/red]"),
                    TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                    console=Console(file=self.stream),
                )
                self._bar.start()
                self._task = self._bar.add_task(self.suite, total=self.total, failed=0)
        elif event == "result":
            self._result(value)
        elif event == "end":
            if self._bar is not None:
                self._bar.stop()
            s = value
            self._line(f"bench {s.suite}: ran {s.ran} cells ({s.failed} failed), skipped "
                       f"{s.skipped} done before, in {s.wall_time:.1f} s")

    def _result(self, result: CellResult) -> None:
        self.done += 1
        if result.status != "ok":
            self.failed += 1
            self._line(f"FAILED {result.cell.label()}: {result.error}")
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, failed=self.failed)
            return
        now = time.perf_counter()
        tenth = (10 * self.done) // max(1, self.total)
        if tenth > self._last_tenth or now - self._last_line >= self.every \
                or self.done == self.total:
            self._last_tenth = tenth
            self._line(f"bench {self.suite}: {self.done}/{self.total} cells, {self.failed} "
                       f"failed, ETA {self._eta(now)}")

    def _eta(self, now: float) -> str:
        left = self.total - self.done
        if left == 0:
            return "0 s"
        rate = (now - self.t0) / max(1, self.done)
        return f"{rate * left:.0f} s"

    def _line(self, text: str) -> None:
        self._last_line = time.perf_counter()
        if self._bar is not None:
            self._bar.console.print(text, markup=False, highlight=False)
        else:
            print(text, file=self.stream, flush=True)


# -- command line ---------------------------------------------------------------------------


def _gate_type(bound: str):
    def parse(text: str) -> Gate:
        try:
            return parse_gate(text, bound)
        except GateError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    parse.__name__ = f"fail-{bound} gate"
    return parse


def _by(text: str) -> tuple[str, ...]:
    cols = tuple(c.strip() for c in text.split(",") if c.strip())
    bad = [c for c in cols if c not in BY_COLUMNS]
    if not cols or bad:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated columns of {', '.join(BY_COLUMNS)}, got {text!r}")
    return cols


def _add_report_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--by", type=_by, default=DEFAULT_BY,
                   help="leaderboard rows: comma-separated columns (default "
                        "algorithm,world,noise; suite and task always)")
    p.add_argument("--markdown", type=Path, default=None, metavar="FILE",
                   help="also write the leaderboard as Markdown")
    p.add_argument("--plots", type=Path, default=None, metavar="DIR",
                   help="write PNG plots (error against noise, per world, runtime)")
    p.add_argument("--fail-under", type=_gate_type("under"), action="append", default=[],
                   metavar="[ALG:]METRIC=VALUE",
                   help="exit 1 when a leaderboard mean is below VALUE (repeatable)")
    p.add_argument("--fail-over", type=_gate_type("over"), action="append", default=[],
                   metavar="[ALG:]METRIC=VALUE",
                   help="exit 1 when a leaderboard mean is above VALUE (repeatable)")
    p.add_argument("--baseline", type=Path, default=None, metavar="OLD.json",
                   help="exit 1 when a metric got worse than in this export")
    p.add_argument("--tolerance", type=nonnegative_float, default=0.05,
                   help="relative tolerance of --baseline (default 0.05)")
    p.add_argument("--include-timing", action="store_true",
                   help="compare timing metrics with --baseline too")
    p.add_argument("--no-suite-gates", action="store_true",
                   help="ignore the thresholds written in the suites")


def add_bench_parsers(subparsers) -> None:
    """Add the ``bench``, ``report`` and ``export`` subcommands to ``scanbench``'s parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers`` returned; each command's handler is
        `BENCH_COMMANDS` [name].
    """
    b = subparsers.add_parser("bench", help="run a benchmark suite into a results database")
    b.add_argument("suite", nargs="?", default=None,
                   help="built-in suite name (see --list) or suite file")
    b.add_argument("--list", action="store_true", help="list the built-in suites and exit")
    b.add_argument("--db", type=Path, default=DEFAULT_DB,
                   help=f"results database (default {DEFAULT_DB}); done cells are skipped")
    b.add_argument("--backend", choices=BACKEND_NAMES, default="local",
                   help="local worker processes (default), a Ray cluster, or inline")
    b.add_argument("--workers", type=positive_int, default=None,
                   help="worker processes, or CPUs of a local Ray instance (default: cores)")
    b.add_argument("--address", default=None,
                   help="Ray cluster address (default: start a local Ray instance)")
    b.add_argument("--force", action="store_true", help="run every cell again")
    b.add_argument("--dry-run", action="store_true",
                   help="check the suite and count its cells, run nothing")
    b.add_argument("--no-progress", action="store_true", help="no progress display")
    b.add_argument("--allow-failures", action="store_true",
                   help="exit 0 even when cells failed")
    _add_report_args(b)

    r = subparsers.add_parser("report", help="leaderboard, plots and gates of a results "
                                             "database")
    r.add_argument("db", type=Path, help="results database")
    r.add_argument("--suite", default=None, help="only this suite")
    r.add_argument("--failures", action="store_true", help="list the failed cells")
    _add_report_args(r)

    e = subparsers.add_parser("export", help="export a results database to CSV, Parquet or "
                                             "JSON")
    e.add_argument("db", type=Path, help="results database")
    e.add_argument("out", type=Path, help="output file (.csv, .parquet or .json)")
    e.add_argument("--suite", default=None, help="only this suite")
    e.add_argument("--format", choices=("csv", "parquet", "json"), default=None,
                   help="default: from the output file's suffix")


def _console(stream=None):
    from rich.console import Console

    stream = stream or sys.stdout
    tty = hasattr(stream, "isatty") and stream.isatty()
    return Console(file=stream, width=None if tty else 160, highlight=False)


def _list_suites() -> int:
    from sim.bench_suite import available_suites, load_suite

    for name in available_suites():
        suite = load_suite(name)
        print(f"{name:<14} {len(suite.cells()):>5} cells  {suite.description}")
    return 0


def cmd_bench(args) -> int:
    """``scanbench bench``: run a suite (see `add_bench_parsers`)."""
    if args.list:
        return _list_suites()
    if args.suite is None:
        raise BenchUsageError("bench needs a SUITE (a built-in name or a file; see "
                              "`scanbench bench --list`)")
    if args.address is not None and args.backend != "ray":
        raise BenchUsageError("--address goes with --backend ray")
    from sim.bench_store import Store
    from sim.bench_suite import load_suite
    from sim.cli import check_output

    suite = load_suite(args.suite)
    check_output("--db", args.db)
    baseline = _check_report_args(args)
    if args.dry_run:
        return _dry_run(suite, args.db)
    args.db.parent.mkdir(parents=True, exist_ok=True)
    tty = sys.stderr.isatty()
    progress = None if args.no_progress else _Progress(suite.name, rich=tty)
    summary = run_suite(suite, args.db, backend=args.backend, workers=args.workers,
                        address=args.address, force=args.force, progress=progress)
    with Store(args.db, readonly=True) as store:
        rows = store.rows(suite.name)
        definitions = store.suites()
    code = _report(_current(rows, definitions), {suite.name: definitions[suite.name]}, args,
                   baseline)
    if summary.failed and not args.allow_failures:
        print(f"{summary.failed} cells failed (see `scanbench report {args.db} --failures`)",
              file=sys.stderr)
        code = EXIT_FAILED
    return code


def _dry_run(suite: Suite, db: Path) -> int:
    from sim.bench_store import Store

    cells = suite.cells()
    done = {}
    if db.exists():
        with Store(db, readonly=True) as store:
            done = store.status(suite.name)
    for plan in suite.plans:
        mine = plan.cells(suite.name)
        ok = sum(done.get(c.key) == "ok" for c in mine)
        print(f"{plan.task:<14} {len(mine):>5} cells ({ok} done): {len(plan.worlds)} worlds x "
              f"{len(plan.sensors)} sensors x {len(plan.noise)} noise x {len(plan.crowd)} crowd "
              f"x {len(plan.seeds)} seeds x {len(plan.algorithms)} algorithms")
    print(f"suite {suite.name}: {len(cells)} cells, "
          f"{sum(done.get(c.key) == 'ok' for c in cells)} done")
    return 0


def _check_report_args(args) -> list[dict] | None:
    """Check the output paths and read the ``--baseline`` before anything runs; the baseline.

    A bad ``--markdown`` or ``--plots`` path, or a missing or unreadable baseline, fails
    before a suite runs, not after.
    """
    from sim.cli import check_output

    if args.markdown is not None:
        check_output("--markdown", args.markdown)
    if args.plots is not None:
        check_output("--plots", args.plots, directory=True)
    return None if args.baseline is None else load_baseline(args.baseline)


def cmd_report(args) -> int:
    """``scanbench report``: leaderboard, Markdown, plots and gates of a database."""
    from sim.bench_store import Store

    baseline = _check_report_args(args)
    with Store(args.db, readonly=True) as store:
        definitions = store.suites()
        if args.suite is not None and args.suite not in definitions:
            from worlds.errors import did_you_mean

            raise BenchUsageError(f"{args.db} holds no suite {args.suite!r}; "
                                  f"{did_you_mean(args.suite, definitions)}")
        rows = store.rows(args.suite)
    if args.suite is not None:
        definitions = {args.suite: definitions[args.suite]}
    rows = _current(rows, definitions)
    if not rows:
        raise BenchUsageError(f"{args.db} holds no results" +
                              (f" of suite {args.suite}" if args.suite else ""))
    if args.failures:
        for r in rows:
            if r["status"] != "ok":
                print(f"{r['suite']} {r['task']}/{r['algorithm']} {r['world']} {r['sensor']} "
                      f"noise={r['noise']} crowd={r['crowd']} seed={r['seed']}: {r['error']}")
    return _report(rows, definitions, args, baseline)


def _current(rows: list[dict], definitions: dict) -> list[dict]:
    """The rows of the cells each suite has now.

    A suite file edited since an earlier run leaves cells of its old matrix in the database;
    they are not reported.
    """
    keep = {name: set(d["cells"]) for name, d in definitions.items() if "cells" in d}
    out = [r for r in rows if r["suite"] not in keep or r["cell_key"] in keep[r["suite"]]]
    if len(out) < len(rows):
        print(f"({len(rows) - len(out)} stored cells of earlier versions of the suites are "
              "not reported)", file=sys.stderr)
    return out


def _report(rows: list[dict], definitions: dict, args, baseline: list[dict] | None = None) -> int:
    """Print the leaderboard, write Markdown and plots, check the gates; the exit code.

    ``baseline`` is the ``--baseline`` file's rows, read beforehand (`_check_report_args`).
    """
    selected = {name: d.get("metrics", {}) for name, d in definitions.items()}
    groups = leaderboard(rows, by=args.by)
    ts = tables(groups, selected)
    render_rich(ts, _console())
    if args.markdown is not None:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(render_markdown(ts), encoding="utf-8")
        print(f"markdown: {args.markdown}")
    if args.plots is not None:
        from sim.bench_plots import write_plots

        files = write_plots(rows, args.plots, selected)
        print(f"plots: {len(files)} PNG files in {args.plots}")
    gates = list(args.fail_under) + list(args.fail_over)
    if not args.no_suite_gates:
        gates += [Gate(**g) for d in definitions.values() for g in d.get("gates", [])]
    violations = check_gates(groups, gates)
    if args.baseline is not None:
        old = load_baseline(args.baseline) if baseline is None else baseline
        tasks = {r["task"] for r in rows} | {r["task"] for r in old}
        specs = {}
        for t in sorted(tasks):
            specs |= metric_specs(t)
        violations += check_baseline(groups, leaderboard(old, by=args.by), specs,
                                     rel_tol=args.tolerance, timing=args.include_timing)
    if gates or args.baseline is not None:
        for v in violations:
            print(f"REGRESSION {v}")
        checks = f"{len(gates)} thresholds" + (", baseline" if args.baseline else "")
        print(f"gates: {len(violations)} failed ({checks})" if violations
              else f"gates: passed ({checks})")
    return EXIT_FAILED if violations else 0


def cmd_export(args) -> int:
    """``scanbench export``: write a database's results as CSV, Parquet or JSON."""
    from sim.bench_store import Store, export_rows
    from sim.cli import check_output

    check_output("output file", args.out)
    with Store(args.db, readonly=True) as store:
        rows = store.rows(args.suite)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    path = export_rows(rows, args.out, args.format)
    print(f"exported {len(rows)} cells to {path}")
    return 0


#: Subcommand name -> handler, for `sim.cli`.
BENCH_COMMANDS = {"bench": cmd_bench, "report": cmd_report, "export": cmd_export}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump (as sim.cli)
        raise BenchUsageError(message)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sim.bench bench|report|export ...``: the bench commands on their own."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    parser = _Parser(prog="scanbench", description="scanbench benchmark runner")
    add_bench_parsers(parser.add_subparsers(dest="command", required=True,
                                            parser_class=_Parser))
    try:
        args = parser.parse_args(argv)
        return BENCH_COMMANDS[args.command](args)
    except KeyboardInterrupt:
        print("scanbench: interrupted", file=sys.stderr)
        return 130
    except (ValueError, TypeError, OSError, ScanbenchError) as exc:
        from sim.cli import _one_line

        print(f"scanbench: error: {_one_line(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
