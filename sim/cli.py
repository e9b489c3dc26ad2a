"""The ``scanbench`` command line: run scenarios, list worlds and sensors, open recordings.

Every bad argument or input file ends in one line on stderr and exit code 2; a run prints a
summary on stdout. A progress bar shows on a terminal for runs longer than a few seconds.
Output paths are checked before anything runs (`check_output`): a file name that is an
existing directory, or a directory name that is an existing file, is refused; missing
parent directories are created when the output is written.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sim.argtypes import nonnegative_int, positive_float
from sim.errors import ScanbenchError

__all__ = ["check_output", "main"]

_log = logging.getLogger(__name__)

#: Exit code for bad usage or bad input (as argparse).
EXIT_USAGE = 2


class _UsageError(ValueError):
    """A bad argument: reported in one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump
        raise _UsageError(message)


def _one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (YAML and SQLite errors span several)."""
    text = " ".join(part.strip() for part in str(exc).splitlines() if part.strip())
    return text or type(exc).__name__


def check_output(flag: str, path: Path, *, directory: bool = False) -> Path:
    """Check an output path before anything runs; the path.

    Parameters
    ----------
    flag : str
        The option that named it (``"--rrd"``), for the message.
    path : pathlib.Path
        A file to write (``directory=False``) or a directory to write into.
    directory : bool
        Whether ``path`` names a directory.

    Raises
    ------
    ValueError
        A file name that is an existing directory, a directory name that is an existing
        file, or a missing parent below something that is not a writable directory.
    """
    path = Path(path)
    if directory and path.exists() and not path.is_dir():
        raise _UsageError(f"{flag} {path}: exists and is not a directory")
    if not directory and path.is_dir():
        raise _UsageError(f"{flag} {path}: is a directory; expected a file name")
    ancestor = path if directory else path.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    ancestor = ancestor if str(ancestor) else Path(".")
    if not ancestor.is_dir():
        raise _UsageError(f"{flag} {path}: {ancestor} is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise _UsageError(f"{flag} {path}: directory {ancestor} is not writable")
    return path


def _parent_made(path: Path) -> Path:
    """``path``, after creating its missing parent directories."""
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def _seeds(text: str) -> tuple[int, ...] | int:
    """``--seeds``: a count N >= 1, or a comma-separated list of distinct seeds >= 0."""
    if "," not in text:
        n = nonnegative_int(text)
        if n < 1:
            raise argparse.ArgumentTypeError(f"expected a count >= 1 or a list, got {text!r}")
        return n
    seeds = tuple(nonnegative_int(t.strip()) for t in text.split(",") if t.strip())
    if not seeds or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"expected distinct seeds, got {text!r}")
    return seeds


#: Built-in names shown in the help (kept in step with the scorers by a test).
_LOCALIZER_NAMES = ("dead_reckoning", "scan_odometry", "ekf_cox", "ekf_icl", "mcl", "mcl_beam",
                    "mcl_global")
_FILTER_NAMES = ("median", "shadow", "speckle", "speckle_radius", "line")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="scanbench", description="A simulated-lidar testbed.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser(
        "run", help="run a scenario, score algorithms on it and print a summary",
        description="Simulate a scenario and score built-in or user algorithms on it. An "
        "algorithm is a built-in name or an import path module:attribute (the current "
        "directory is importable). Without --world, --tracker alone runs the tracking "
        "scenario (a stationary SICK TiM571 in 'hall' with about 10 people, 60 s); "
        "otherwise the office tour among a few people (30 s), which also suits --localizer. "
        "Exit code 0 even when an algorithm fails (its failure is reported), unless "
        "--strict; 2 for bad arguments.")
    r.add_argument("--world", default=None,
                   help="built-in world name or world file (default: the office tour, or "
                        "'hall' for --tracker alone)")
    r.add_argument("--sensor", default=None, help="sensor preset (see `scanbench sensors`)")
    r.add_argument("--noise", choices=("default", "none"), default="default",
                   help="the sensor's own noise model, or none")
    r.add_argument("--seed", type=nonnegative_int, default=0, help="random seed (default 0)")
    r.add_argument("--seeds", type=_seeds, default=None, metavar="N|LIST",
                   help="run over N seeds from --seed on, or over a comma-separated list "
                        "(e.g. 0,3,7); scores are the mean and spread over the seeds")
    r.add_argument("--people", type=nonnegative_int, default=None, metavar="N",
                   help="people in the world at the start (0: none; default 4, or about 10 "
                        "in the tracking scenario)")
    r.add_argument("--duration", type=positive_float, default=None,
                   help="simulated seconds (default 30; 60 in the tracking scenario)")
    r.add_argument("--localizer", action="append", default=[], metavar="NAME",
                   help="score a localiser (repeatable): built-in "
                        f"{', '.join(_LOCALIZER_NAMES)}, or module:Class (a class or factory "
                        "taking a LocalizerContext, or an object following "
                        "processing.localization.Localizer)")
    r.add_argument("--tracker", default=None, metavar="NAME",
                   help="score a people tracker: 'default' (the people pipeline), "
                        "'particle' (the same with a particle filter per person), or "
                        "module:attr (an object with update(scan) -> tracks, a class or "
                        "factory building one, or PipelineParams)")
    r.add_argument("--filter", default=None, metavar="NAME",
                   help="apply a scan filter before the other algorithms and score it: "
                        f"{', '.join(_FILTER_NAMES)}, or module:function (Scan -> Scan)")
    r.add_argument("--features", action="store_true",
                   help="score the line extractors and corners (and, without --filter, the "
                        "built-in filters) on every 4th scan")
    r.add_argument("--json", type=Path, default=None, metavar="FILE",
                   help="write the scores, the scenario, the seeds and package versions")
    r.add_argument("--details", action="store_true",
                   help="also print each scorer's own tables for the first seed")
    r.add_argument("--strict", action="store_true",
                   help="exit code 1 when an algorithm failed on any seed")
    r.add_argument("--out", type=Path, default=None,
                   help="directory to save the (first seed's) recording in (recording.npz)")
    r.add_argument("--rrd", type=Path, default=None,
                   help="write a rerun recording of the first seed's run here")
    r.add_argument("--no-progress", action="store_true", help="never show a progress bar")

    sub.add_parser("worlds", help="list the built-in worlds and their purpose")
    sub.add_parser("sensors", help="list the sensor presets")
    _add_replay_arguments(sub.add_parser(
        "replay", help="run the processing pipeline over a CARMEN log or ROS bag"))
    v = sub.add_parser("view", help="open a rerun recording in the rerun viewer")
    v.add_argument("file", type=Path, help="a .rrd file")
    from sim.bench import add_bench_parsers

    add_bench_parsers(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        args = _parser().parse_args(argv)
        return _COMMANDS[args.command](args)
    except KeyboardInterrupt:
        print("scanbench: interrupted", file=sys.stderr)
        return 130
    except (ValueError, TypeError, OSError, ScanbenchError) as exc:
        # Usage errors and the validation errors of worlds, scenarios, sensors, suites and
        # files carry a full message.
        print(f"scanbench: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE


def _cmd_worlds(args) -> int:
    import worlds

    cat = worlds.catalog()
    width = max(map(len, cat))
    for name, purpose in cat.items():
        print(f"{name:<{width}}  {purpose}")
    return 0


def _cmd_sensors(args) -> int:
    from sim.lidar_presets import PRESETS

    print(f"{'preset':<18} {'beams':>5} {'fov deg':>7} {'range m':>11} {'rate Hz':>7}")
    for name, s in PRESETS.items():
        print(f"{name:<18} {s.beams:>5} {np.degrees(s.fov):>7.1f} "
              f"{s.range_min:>4.2f}-{s.range_max:<6.1f} {s.scan_rate:>7.1f}")
    return 0


#: The first bytes of a rerun recording file (``RRF0``, ``RRF1``, ``RRF2``, ...).
_RRD_MAGIC = b"RRF"


def _cmd_view(args) -> int:
    from sim.viz import open_viewer

    path = args.file
    if path.is_file():
        with path.open("rb") as f:
            head = f.read(len(_RRD_MAGIC))
        if head != _RRD_MAGIC:
            raise _UsageError(f"{path}: not a rerun recording (.rrd) file")
    code = open_viewer(path).returncode
    if code:
        print(f"scanbench: the rerun viewer exited with code {code}", file=sys.stderr)
        return 1
    return 0


def _cmd_run(args) -> int:
    from sim import evaluate as ev

    try:
        localizers = [ev.localizer_choice(t) for t in args.localizer]
        tracker = None if args.tracker is None else ev.tracker_choice(args.tracker)
        scan_filter = None if args.filter is None else ev.filter_choice(args.filter)
    except ev.PluginError as exc:
        raise _UsageError(str(exc)) from None
    dup = sorted({t for t in args.localizer if args.localizer.count(t) > 1})
    if dup:
        raise _UsageError(f"--localizer {dup[0]}: given twice")
    scenario = _run_scenario(args, tracking=tracker is not None and not localizers)
    spec = scenario.world_spec()  # fail on a bad world before anything runs
    scenario.lidar_spec()
    if tracker is not None and scenario.crowd is None:
        raise _UsageError("--tracker: the scenario has no people to track (--people 0)")
    if args.out is not None:
        check_output("--out", args.out, directory=True)
    for flag, path in (("--json", args.json), ("--rrd", args.rrd)):
        if path is not None:
            check_output(flag, path)
    if isinstance(args.seeds, tuple):
        seeds = args.seeds
    else:
        seeds = tuple(range(args.seed, args.seed + (args.seeds or 1)))

    with _Progress(enabled=not args.no_progress and sys.stderr.isatty()) as progress:
        result = ev.evaluate(scenario.replace(world=spec), seeds, localizers=localizers,
                             tracker=tracker, scan_filter=scan_filter, features=args.features,
                             progress=progress.update)
    recording = result.first["recording"]
    print(_summary(recording, result.runs[0].wall_seconds))
    for r in result.runs[1:]:
        print(f"seed {r.seed}: steps {r.steps}   scans {r.scans}   collisions {r.collisions}"
              f"   people seen {r.people_seen}   {r.wall_seconds:.2f} s wall")
    if args.details:
        for key in ("filter", "localization", "tracking", "features"):
            report = result.first.get(key)
            if report is not None and hasattr(report, "format_table"):
                print()
                print(report.format_table())
    table = result.format_table() if result.rows or result.failures else None
    if table is not None:
        print()
        print(table)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        path = recording.save(args.out / "recording.npz")
        print(f"recording: {path}")
    if args.json is not None:
        tmp = _parent_made(args.json).with_name(args.json.name + ".part")
        tmp.write_text(json.dumps(result.to_dict(), indent=1, allow_nan=False) + "\n",
                       encoding="utf-8")
        tmp.replace(args.json)
        print(f"json: {args.json}")
    if args.rrd is not None:
        from sim.viz import write_run_rrd

        first = result.first
        print("rerun: " + str(write_run_rrd(
            recording, spec, _parent_made(args.rrd), localization=first.get("localization"),
            features=first.get("features"), tracking=first.get("tracking"), scores=table)))
    return 1 if args.strict and not result.ok else 0


def _run_scenario(args, *, tracking: bool):
    """The scenario of ``scanbench run`` from its arguments (seed: ``--seed``)."""
    from sim.people_spec import CrowdSpec
    from sim.scenario import DEFAULT_SCENARIO

    changes = {"seed": args.seed, "noise": args.noise}
    try:
        if tracking and args.world is None:
            from sim.score_tracking import TRACKING_SCENARIO, hall_crowd

            base = TRACKING_SCENARIO.replace(duration=60.0)
            crowd = None if args.people == 0 else hall_crowd(args.people or 10)
        else:
            base = DEFAULT_SCENARIO
            crowd = None if args.people == 0 else (
                CrowdSpec(initial=args.people, arrival_rate=0.01 * args.people) if args.people
                else base.crowd)
    except ValueError as exc:
        raise _UsageError(f"--people {args.people}: {_one_line(exc)}") from None
    if args.people is not None:
        changes["crowd"] = crowd
    if args.world is not None:
        changes["world"] = args.world
    if args.sensor is not None:
        changes["sensor"] = args.sensor
    if args.duration is not None:
        changes["duration"] = args.duration
    return base.replace(**changes)


def _summary(recording, wall: float) -> str:
    from sim.lidar import Corruption

    meta = recording.metadata
    steps = recording.times.size - 1
    sim_s = recording.duration
    corr = np.bincount(recording.truth["corruption"].ravel(), minlength=len(Corruption))
    beams = int(recording.scan_ranges.size)
    lines = [
        f"world {meta['world_name']}, sensor {meta['scenario']['sensor']['name']}, "
        f"seed {meta['scenario']['seed']}",
        f"steps {steps}   scans {recording.num_scans}   beams {beams}",
        f"simulated {sim_s:.1f} s in {wall:.2f} s wall: {sim_s / max(wall, 1e-9):.1f} "
        f"simulated s per wall s",
        f"collisions {int(recording.collisions[-1]) if steps else 0}   "
        f"people seen {np.unique(recording.people['id']).size}",
        "beams by corruption:",
    ]
    for c in Corruption:
        n = int(corr[c])
        share = 100.0 * n / beams if beams else 0.0
        lines.append(f"  {c.name.lower():<12} {n:>9}  {share:6.2f} %")
    return "\n".join(lines)


def _add_replay_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``scanbench replay`` arguments to a (sub)parser."""
    parser.add_argument("source", type=Path,
                        help="a CARMEN log (.clf/.log, optionally gzipped) or a ROS bag")
    from processing.io.carmen import LASER_KINDS, SICK_MAX_RANGE
    from sim.replay import FILTERS

    parser.add_argument("--kind", default="FLASER", choices=LASER_KINDS,
                        help="CARMEN laser message type (default FLASER)")
    parser.add_argument("--max-range", type=float, default=SICK_MAX_RANGE,
                        help="CARMEN FLASER max reading = no return, m (default 81.91)")
    parser.add_argument("--topic", default=None, help="bag LaserScan topic")
    parser.add_argument("--odometry-topic", default=None, help="bag Odometry topic")
    parser.add_argument("--filters", default="",
                        help=f"comma-separated filters to run first: {', '.join(FILTERS)}")
    parser.add_argument("--no-lines", action="store_true", help="skip line extraction")
    parser.add_argument("--no-corners", action="store_true", help="skip corner extraction")
    parser.add_argument("--no-odometry", action="store_true", help="skip scan odometry")
    people = parser.add_mutually_exclusive_group()
    people.add_argument("--people", dest="people", action="store_const", const=True,
                        default=None, help="run people tracking")
    people.add_argument("--no-people", dest="people", action="store_const", const=False,
                        help="never run people tracking (default: only without odometry)")
    parser.add_argument("--gate", type=float, default=1.0,
                        help="scan-odometry gate probability in (0, 1]; 1 accepts all matches")
    parser.add_argument("--max-scans", type=int, default=None, help="stop after N scans")
    parser.add_argument("--skip-errors", action="store_true",
                        help="skip malformed records (counted) instead of failing")
    parser.add_argument("--rrd", type=Path, default=None, help="write a rerun recording")
    parser.add_argument("--summary", type=Path, default=None, help="write the summary as JSON")
    parser.add_argument("--tum", type=Path, default=None,
                        help="directory for estimate.tum and reference.tum")
    parser.add_argument("--png", type=Path, default=None,
                        help="draw both trajectories into a PNG (needs matplotlib)")


def _cmd_replay(args: argparse.Namespace) -> int:
    """``scanbench replay``: a real log or bag through the processing pipeline."""
    from sim.replay import ReplayOptions, detect_format, replay
    from sim.viz import plot_trajectories

    if not args.source.exists():
        raise _UsageError(f"{args.source}: no such log or bag")
    if detect_format(args.source) == "carmen":
        for flag, value in (("--topic", args.topic), ("--odometry-topic", args.odometry_topic)):
            if value is not None:
                raise _UsageError(f"{flag} {value}: {args.source} is a CARMEN log, which has "
                                  "no topics (topics are for ROS bags: .bag, .db3, .mcap or a "
                                  "bag directory)")
    for flag, path in (("--rrd", args.rrd), ("--summary", args.summary), ("--png", args.png)):
        if path is not None:
            check_output(flag, path)
    if args.tum is not None:
        check_output("--tum", args.tum, directory=True)
    if args.png is not None:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise _UsageError("--png needs matplotlib, which is not installed") from None
    filters = tuple(f.strip() for f in args.filters.split(",") if f.strip())
    options = ReplayOptions(
        source=args.source, kind=args.kind, max_range=args.max_range, topic=args.topic,
        odometry_topic=args.odometry_topic, filters=filters, lines=not args.no_lines,
        corners=not args.no_corners, odometry=not args.no_odometry, people=args.people,
        gate_probability=args.gate, max_scans=args.max_scans,
        errors="skip" if args.skip_errors else "raise")  # fmt: skip
    summary = replay(options, rrd=None if args.rrd is None else _parent_made(args.rrd))
    print(summary.to_text())
    if args.summary is not None:
        tmp = _parent_made(args.summary).with_name(args.summary.name + ".part")
        tmp.write_text(json.dumps(summary.to_dict(), indent=1), encoding="utf-8")
        tmp.replace(args.summary)
        print(f"summary: {args.summary}")
    if args.tum is not None:
        from processing.io.tum import write_tum

        args.tum.mkdir(parents=True, exist_ok=True)
        for name, traj in (("estimate", summary.estimate), ("reference", summary.reference)):
            if traj is not None:
                target = args.tum / f"{name}.tum"
                tmp = target.with_name(target.name + ".part")
                write_tum(tmp, traj, header=f"scanbench replay {name} of {summary.source}")
                tmp.replace(target)
                print(f"tum: {target}")
    if args.png is not None:
        print(f"png: {plot_trajectories(summary, _parent_made(args.png))}")
    return 0


class _Progress:
    """A rich progress bar on a terminal once a run has taken more than a second; else silent."""

    def __init__(self, *, enabled: bool) -> None:
        self.enabled = enabled
        self._bar = None
        self._task = None
        self._start = time.perf_counter()
        self._last = 0.0

    def __enter__(self) -> _Progress:
        return self

    def update(self, fraction: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if self._bar is None:
            if now - self._start < 1.0:
                return
            from rich.progress import Progress

            self._bar = Progress(transient=True)
            self._bar.start()
            self._task = self._bar.add_task("simulating", total=1.0)
        if now - self._last > 0.1 or fraction >= 1.0:
            self._bar.update(self._task, completed=fraction)
            self._last = now

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.stop()


def _bench_commands() -> dict:
    from sim.bench import BENCH_COMMANDS

    return dict(BENCH_COMMANDS)


_COMMANDS = {"run": _cmd_run, "worlds": _cmd_worlds, "sensors": _cmd_sensors,
             "view": _cmd_view, "replay": _cmd_replay, **_bench_commands()}

if __name__ == "__main__":
    sys.exit(main())
