"""People tracking: the whole stationary pipeline on synthetic 720-beam scans with 10 people.

Scans are cast exactly (``processing.geometry.cast_scan``) in a 13 m x 12 m room with ten
people walking on two legs (leg circles of 6 cm radius), 1 cm range noise, 10 Hz. The
background model trains on 30 scans of the empty room; then the full pipeline
(`StationaryPipeline.update`: gliding background, clustering, legs, pairing, tracking) runs
over the scans and its rate is printed, with the time per stage and the tracking figures
(CLEAR MOT against the planted people, so that the speed is of a pipeline that works).

Peers: no leg-detector / people-tracker package for planar scans exists on PyPI to run in
the same process, so the pipeline is timed alone. For the metrics, py-motmetrics is the peer:
when it is importable, the same MOT evaluation is timed with both and the ratio printed;
otherwise the table says it is absent (benchmarks install nothing).

Run: ``.venv/bin/python benchmarks/people.py`` (``--quick`` for fewer scans).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from processing.geometry import build_segment_index, cast_scan
from processing.metrics import MotAccumulator, evaluate_mot, position_distances
from processing.people import (
    BackgroundParams,
    LegParams,
    PipelineParams,
    StationaryPipeline,
    TrackerParams,
    cluster_scan,
    detect_legs,
    pair_legs,
)
from processing.types import Pose2D, Scan

BEAMS = 720
PEOPLE = 10
DT = 0.1
RANGE_MAX = 30.0
LEG_RADIUS = 0.06
ROOM = np.array([[-1.0, -6.0, 12.0, -6.0], [12.0, -6.0, 12.0, 6.0], [12.0, 6.0, -1.0, 6.0],
                 [-1.0, 6.0, -1.0, -6.0]])  # fmt: skip


def walkers(rng: np.random.Generator, n: int):
    """Start points and velocities of people bouncing around inside the room."""
    start = np.column_stack((rng.uniform(1.0, 10.0, n), rng.uniform(-4.5, 4.5, n)))
    heading = rng.uniform(-math.pi, math.pi, n)
    speed = rng.uniform(0.6, 1.4, n)
    return start, np.column_stack((speed * np.cos(heading), speed * np.sin(heading)))


def bounce(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    span = hi - lo
    y = np.mod(x - lo, 2 * span)
    return lo + np.where(y > span, 2 * span - y, y)


def scene(n_scans: int, seed: int = 0):
    """Scans (training + running) and the true people centres per running scan."""
    rng = np.random.default_rng(seed)
    index = build_segment_index(ROOM)
    angles = -math.pi / 2 + math.pi / (BEAMS - 1) * np.arange(BEAMS)
    start, vel = walkers(rng, PEOPLE)
    phase = rng.uniform(0, 2 * math.pi, PEOPLE)
    scans, truth = [], []
    for k in range(30):
        r = cast_scan(Pose2D(), angles, RANGE_MAX, index=index).ranges
        scans.append(Scan(r + 0.01 * rng.standard_normal(BEAMS), angles, stamp=DT * k,
                          range_max=RANGE_MAX))  # fmt: skip
    for k in range(n_scans):
        t = DT * k
        c = start + t * vel
        c = np.column_stack((bounce(c[:, 0], 1.0, 10.5), bounce(c[:, 1], -5.0, 5.0)))
        u = vel / np.hypot(vel[:, 0], vel[:, 1])[:, None]
        nrm = np.column_stack((-u[:, 1], u[:, 0]))
        swing = 0.2 * np.sin(2 * math.pi * t + phase)[:, None]
        legs = np.vstack((c + 0.1 * nrm + swing * u, c - 0.1 * nrm - swing * u))
        circles = np.column_stack((legs, np.full(len(legs), LEG_RADIUS)))
        r = cast_scan(Pose2D(), angles, RANGE_MAX, index=index, circles=circles).ranges
        scans.append(Scan(r + 0.01 * rng.standard_normal(BEAMS), angles, stamp=DT * (30 + k),
                          range_max=RANGE_MAX))  # fmt: skip
        truth.append(c)
    return scans, truth


#: The options of ``sim.score_tracking.TRACKING_PARAMS`` that cost time (leg-level
#: association, neighbouring-beam background test, shadow points, one-point legs).
LEG_TRACKING = PipelineParams(
    background=BackgroundParams(train_scans=30, edge_beams=1, min_return_fraction=0.03),
    legs=LegParams(min_points=1, count_factor=4.0), tracker=TrackerParams(spawn_min_points=2),
    leg_association=True, drop_shadows=True,
)  # fmt: skip


def time_pipeline(scans, truth, repeats: int, params: PipelineParams | None = None):
    rates, outs = [], None
    params = PipelineParams(background=BackgroundParams(train_scans=30)) if params is None \
        else params
    for _ in range(repeats):
        pipe = StationaryPipeline(params)
        for s in scans[:30]:
            pipe.update(s)
        t0 = time.perf_counter()
        outs = [pipe.update(s) for s in scans[30:]]
        rates.append(len(outs) / (time.perf_counter() - t0))
    return statistics.median(rates), outs


def time_stages(scans, repeats: int) -> dict[str, float]:
    """Milliseconds per scan of each stage, on the running scans (median of repeats)."""
    pipe = StationaryPipeline(PipelineParams(background=BackgroundParams(train_scans=30)))
    for s in scans[:30]:
        pipe.update(s)
    bg, tracker = pipe.background, pipe.tracker
    run = scans[30:]
    out: dict[str, list[float]] = {k: [] for k in ("background", "clusters", "legs", "pairing",
                                                   "tracking")}  # fmt: skip
    for _ in range(repeats):
        tracker.reset()
        times = dict.fromkeys(out, 0.0)
        for s in run:
            t0 = time.perf_counter()
            fg = bg.foreground(s)
            t1 = time.perf_counter()
            c = cluster_scan(s, fg, 0.13)
            t2 = time.perf_counter()
            legs = detect_legs(c)
            t3 = time.perf_counter()
            people = pair_legs(legs)
            t4 = time.perf_counter()
            tracker.update(people, s.stamp)
            t5 = time.perf_counter()
            for k, dt in zip(out, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4), strict=True):
                times[k] += dt
        for k in out:
            out[k].append(1e3 * times[k] / len(run))
    return {k: statistics.median(v) for k, v in out.items()}


def mot_frames(outs, truth):
    frames = []
    for o, c in zip(outs, truth, strict=True):
        conf = o.confirmed
        frames.append((list(range(PEOPLE)), c, [t.id for t in conf],
                       np.array([t.position for t in conf]).reshape(-1, 2)))  # fmt: skip
    return frames


def time_metrics(frames, repeats: int):
    def ours():
        acc = MotAccumulator(0.75)
        for g, gp, h, hp in frames:
            acc.update(g, gp, h, hp)
        return acc.metrics()

    t_ours = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ours()
        t_ours.append(time.perf_counter() - t0)
    try:
        import motmetrics as mm
    except ImportError:
        return statistics.median(t_ours), None
    names = ["mota", "motp", "num_switches", "idf1", "num_fragmentations", "mostly_tracked"]
    t_peer = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        acc = mm.MOTAccumulator()
        for f, (g, gp, h, hp) in enumerate(frames):
            acc.update(g, h, position_distances(gp, hp, 0.75), frameid=f)
        mm.metrics.create().compute(acc, metrics=names)
        t_peer.append(time.perf_counter() - t0)
    return statistics.median(t_ours), statistics.median(t_peer)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer scans and repeats")
    args = ap.parse_args(argv)
    n_scans, repeats = (200, 2) if args.quick else (600, 5)
    scans, truth = scene(n_scans)
    time_pipeline(scans[:60], truth[:30], 1)  # warm the numba kernels
    rate, outs = time_pipeline(scans, truth, repeats)
    rate_legs, outs_legs = time_pipeline(scans, truth, repeats, LEG_TRACKING)
    stages = time_stages(scans, repeats)
    frames = mot_frames(outs, truth)
    m = evaluate_mot(frames)
    print(f"people pipeline: {BEAMS} beams, {PEOPLE} people, {n_scans} scans "
          f"(median of {repeats} runs)")  # fmt: skip
    print(f"  scanbench StationaryPipeline.update: {rate:8.0f} scans/s "
          f"({1e3 / rate:.2f} ms/scan; goal >= 200 scans/s)")  # fmt: skip
    m_legs = evaluate_mot(mot_frames(outs_legs, truth))
    print(f"  the same with leg-level association (hall options): {rate_legs:8.0f} scans/s "
          f"({1e3 / rate_legs:.2f} ms/scan; MOTA {m_legs.mota:.3f}, MOTP {m_legs.motp:.3f} m, "
          f"ID switches {m_legs.num_switches})")  # fmt: skip
    print("  peer: none (no planar-laser leg detector / people tracker on PyPI)")
    print("  per stage, ms/scan: " + ", ".join(f"{k} {v:.3f}" for k, v in stages.items()))
    print(f"  tracking quality: MOTA {m.mota:.3f}, MOTP {m.motp:.3f} m, "
          f"ID switches {m.num_switches}, IDF1 {m.idf1:.3f}, "
          f"mostly tracked {m.mostly_tracked}/{PEOPLE}")  # fmt: skip
    t_ours, t_peer = time_metrics(frames, repeats)
    print(f"MOT metrics over {n_scans} frames x {PEOPLE} people:")
    print(f"  scanbench MotAccumulator: {1e3 * t_ours:8.1f} ms")
    if t_peer is None:
        print("  py-motmetrics: not installed in this environment (not timed)")
    else:
        print(f"  py-motmetrics:            {1e3 * t_peer:8.1f} ms "
              f"(scanbench {t_peer / t_ours:.1f}x faster)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
