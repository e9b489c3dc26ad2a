"""Localisation on simulated runs of the built-in worlds, scored against the simulator's truth.

Every number here comes from `sim.score_localization.evaluate_localizers` on recordings of
`sim.scenario.run` (default sensor: the Hokuyo UTM-30LX preset, 1081 beams, 40 Hz, with its
datasheet noise; default odometry noise), medians over seeds. Sections:

1. **Scan matching** in ``office`` (``benchmarks/plicp_worlds.py``): PL-ICP and ICP on
   simulated 360-beam scans with 1 cm noise.
2. **Map tracking** in ``office`` along its whole route (100 s, 50 m, one lap): dead
   reckoning, scan odometry, EKF with Cox and with ICL, MCL with the likelihood field and with
   the beam model, all started at the true pose. Goal: EKF + Cox and MCL ATE RMSE <= 5 cm and
   <= 1 degree. The CPU time per update gives MCL's rate (2,000 particles, 60 beams; goal >=
   20 updates/s).
3. **Global localisation** in ``loop`` (``mcl_global``: uniform prior, KLD-sampling, augmented
   MCL), no initial pose. Goal: within 0.25 m and 0.25 rad in under 10 s in >= 95 % of 20
   seeds. ``loop``'s walls are symmetric under a half turn about (12, 8) m; one cabinet
   breaks the symmetry. As shipped, the cabinet stands against the inner block next to the
   world's start, in view from it: the goal is measured from there. Also measured, the layout before
   2026-12-13 (`ORIGINAL_CABINET`, on the east side): from the world's start the robot cannot
   tell the truth from its half-turn twin until it sees the cabinet (about 40 s into the
   run), so the goal is ill posed there and any localiser is right by chance only; reported
   as scored (the goal as stated), scored up to the symmetry (within the thresholds of the
   truth or of its twin), and from a start on the route in view of that cabinet.
4. **Kidnapped robot** in ``office`` (`sim.score_localization.kidnapped_scenario_recording`):
   at 25 s the robot is carried from the corridor into room S3; recovery time of MCL without
   and with augmented-MCL recovery, and of EKF + Cox.

Localisers update at 20 Hz (every second scan) in sections 2 and 4 and at 10 Hz in section 3,
as map-based localisers usually do (the scans come at 40 Hz); the matching section uses single
scans.

Peers: none for localisation is installed in this environment (no AMCL or particle filter
package); section 1 times the scipy-only brute-force ICP peer of ``benchmarks/matching.py``.

Run: ``.venv/bin/python benchmarks/localization_worlds.py`` (``--quick``: fewer seeds and a
shorter tracking run; ``--skip-matching``; ``--seeds N``; ``--sections 23`` runs sections 2
and 3 only). The full run takes about 30 minutes on two cores.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import plicp_worlds  # benchmarks/plicp_worlds.py

import worlds
from processing.types import Pose2D
from sim.scenario import Scenario, run
from sim.score_localization import evaluate_localizers, kidnapped_scenario_recording
from worlds.shapes import Box

OFFICE_LAP = 100.0  # seconds for the office route from the start back to its first waypoint
TRACKERS = ["dead_reckoning", "scan_odometry", "ekf_cox", "ekf_icl", "mcl", "mcl_beam"]
CONVERGE = {"converge_position": 0.25, "converge_heading": 0.25, "converge_within": 10.0}
SCAN_STEP = 2  # tracking and kidnapping: 20 Hz updates
GLOBAL_STEP = 4  # global localisation: 10 Hz updates
#: The loop's cabinet before 2026-12-13: on the east side, out of sight from the start.
ORIGINAL_CABINET = Box(center=(23.7, 4.0), size=(0.5, 1.0))
#: A start on the loop's east leg with `ORIGINAL_CABINET` in view.
LOOP_START_IN_VIEW = worlds.Pose(23.0, 2.0, math.pi / 2)
#: Where the kidnapped robot is put: room S3 of the office, on the route, facing north.
KIDNAP_TO = Pose2D(16.45, 4.0, math.pi / 2)


def _median(values) -> float:
    v = [x for x in values if not math.isnan(x)]
    return statistics.median(v) if v else math.nan


def _verdict(ok: bool) -> str:
    return "ok" if ok else "MISSED"


def tracking(seeds: list[int], duration: float) -> list[tuple[str, str, bool]]:
    """Section 2: every tracker on the office route; returns the goals."""
    print(f"\n== 2. map tracking in 'office' along its route ({duration:.0f} s), started at the "
          f"true pose, {len(seeds)} seeds, updates at {40 / SCAN_STEP:.0f} Hz ==")
    rows: dict[str, list] = {n: [] for n in TRACKERS}
    for k, seed in enumerate(seeds):
        rec = run(Scenario(world="office", duration=duration, seed=seed))
        rep = evaluate_localizers(rec, None, TRACKERS, scan_step=SCAN_STEP, seed=seed)
        if k == 0:
            print(f"\nseed {seed}:")
            print(rep.format_table())
        for r in rep.rows:
            rows[r.name].append(r)
    print(f"\nmedians over seeds {seeds}:")
    hdr = (f"{'localiser':<16}{'ATE m':>8}{'max m':>8}{'head deg':>10}{'RPE m/m':>9}"
           f"{'fail':>7}{'CPU ms':>8}{'upd/s':>8}{'errors':>8}")
    print(hdr)
    print("-" * len(hdr))
    med = {}
    for name, rs in rows.items():
        good = [r for r in rs if r.ok]
        m = {
            "ate": _median([r.ate.position_rmse for r in good]),
            "max": _median([r.ate.position_max for r in good]),
            "head": _median([math.degrees(r.ate.heading_rmse) for r in good]),
            "rpe": _median([r.rpe_per_metre.trans_drift for r in good]),
            "fail": _median([r.failure_rate for r in good]),
            "cpu": _median([r.cpu_median for r in good]),
        }
        med[name] = m
        print(f"{name:<16}{m['ate']:8.4f}{m['max']:8.4f}{m['head']:10.3f}{m['rpe']:9.4f}"
              f"{100 * m['fail']:6.1f}%{1e3 * m['cpu']:8.2f}{1 / m['cpu']:8.0f}"
              f"{len(rs) - len(good):8d}")
    goals = []
    for name in ("ekf_cox", "mcl"):
        m = med[name]
        goals.append((f"{name} ATE RMSE <= 5 cm", f"{100 * m['ate']:.2f} cm", m["ate"] <= 0.05))
        goals.append((f"{name} heading RMSE <= 1 deg", f"{m['head']:.3f} deg", m["head"] <= 1.0))
    rate = 1.0 / med["mcl"]["cpu"]
    goals.append(("MCL 2,000 particles x 60 beams >= 20 updates/s", f"{rate:.0f} /s",
                  rate >= 20.0))
    rate_b = 1.0 / med["mcl_beam"]["cpu"]
    goals.append(("  (beam model, same) >= 20 updates/s", f"{rate_b:.0f} /s", rate_b >= 20.0))
    return goals


def _twin(poses: np.ndarray) -> np.ndarray:
    """The loop's half turn about (12, 8) m: (x, y, theta) -> (24 - x, 16 - y, theta + pi)."""
    return np.column_stack([24.0 - poses[:, 0], 16.0 - poses[:, 1], poses[:, 2] + math.pi])


def _bad(est: np.ndarray, ref: np.ndarray) -> np.ndarray:
    pos = np.hypot(*(est[:, :2] - ref[:, :2]).T)
    head = np.abs(np.remainder(est[:, 2] - ref[:, 2] + np.pi, 2 * np.pi) - np.pi)
    return (pos > CONVERGE["converge_position"]) | (head > CONVERGE["converge_heading"])


def _settle_time(bad: np.ndarray, stamps: np.ndarray) -> float:
    """Seconds from the first stamp until ``bad`` stays False to the end (inf: never)."""
    if bad[-1]:
        return math.inf
    last = np.flatnonzero(bad)
    return 0.0 if not last.size else float(stamps[last[-1] + 1] - stamps[0])


def global_localisation(seeds: list[int], duration: float, spec: worlds.WorldSpec,
                        label: str, *, twin: bool) -> dict:
    """Runs of ``mcl_global`` from no initial pose; times to converge (and up to the twin)."""
    times, twin_times, cpu = [], [], []
    for seed in seeds:
        rec = run(Scenario(world=spec, duration=duration, seed=seed))
        rep = evaluate_localizers(rec, spec, ["mcl_global"], initial="none",
                                  scan_step=GLOBAL_STEP, seed=seed, **CONVERGE)
        row = rep.row("mcl_global")
        times.append(row.time_to_converge)
        cpu.append(row.cpu_median)
        if twin:
            # Within the thresholds of the truth or of its half-turn image at every update.
            est, truth = rep.estimates["mcl_global"].poses, rep.truth.poses
            bad = _bad(est, truth) & _bad(est, _twin(truth))
            twin_times.append(_settle_time(bad, rep.truth.stamps))
    within = CONVERGE["converge_within"]
    ok = sum(t <= within for t in times)
    print(f"\n{label}: {len(seeds)} seeds, {duration:.0f} s each")
    print(f"  time to converge (s): median {_fmt(_median(times))}, "
          f"{ok} of {len(seeds)} within {within:.0f} s "
          f"({100 * ok / len(seeds):.0f} %); all: {', '.join(_fmt(t) for t in times)}")
    if twin:
        ok_t = sum(t <= within for t in twin_times)
        print(f"  to the truth or its half-turn twin (s): median {_fmt(_median(twin_times))}, "
              f"{ok_t} of {len(seeds)} within {within:.0f} s; all: "
              f"{', '.join(_fmt(t) for t in twin_times)}")
    print(f"  CPU per update: median {1e3 * _median(cpu):.1f} ms")
    return {"ok": ok, "n": len(seeds), "times": times, "twin_times": twin_times}


def _fmt(t: float) -> str:
    return "never" if math.isinf(t) else f"{t:.1f}"


def global_section(seeds: list[int]) -> list[tuple[str, str, bool]]:
    print("\n== 3. global localisation in 'loop' (mcl_global: uniform prior, KLD 500-50,000 "
          f"particles, augmented MCL), no initial pose, updates at {40 / GLOBAL_STEP:.0f} Hz ==")
    loop = worlds.load("loop")
    shipped = global_localisation(seeds, 30.0, loop, "as shipped: from the world's start (3, 1) "
                                  "facing east, the cabinet next to it (x 3.5..5 m) in view",
                                  twin=True)
    old = dataclasses.replace(loop, obstacles=(ORIGINAL_CABINET,))
    own = global_localisation(seeds, 50.0, old, "layout before 2026-12-13 (cabinet at (23.7, 4)):"
                              " from the world's start, the cabinet out of sight for 40 s",
                              twin=True)
    moved = dataclasses.replace(old, robot=dataclasses.replace(old.robot,
                                                               start=LOOP_START_IN_VIEW))
    seen = global_localisation(seeds, 15.0, moved, "  same layout, from (23, 2) facing north, "
                               "the cabinet in view", twin=False)
    need = math.ceil(0.95 * len(seeds))
    return [
        ("global in loop (world start): >= 95 % within 10 s", f"{shipped['ok']}/{shipped['n']}",
         shipped["ok"] >= need),
        ("  old layout, world start (ill posed)", f"{own['ok']}/{own['n']}", own["ok"] >= need),
        ("  old layout, same up to the half-turn twin",
         f"{sum(t <= 10.0 for t in own['twin_times'])}/{own['n']}",
         sum(t <= 10.0 for t in own["twin_times"]) >= need),
        ("  old layout, cabinet in view from the start", f"{seen['ok']}/{seen['n']}",
         seen["ok"] >= need),
    ]


def kidnap_section(seeds: list[int]) -> list[tuple[str, str, bool]]:
    names = ["ekf_cox", "mcl", "mcl_global"]
    print(f"\n== 4. kidnapped robot in 'office': carried at 25 s from the corridor to "
          f"({KIDNAP_TO.x}, {KIDNAP_TO.y}), {len(seeds)} seeds, 45 s runs ==")
    rec_times: dict[str, list[float]] = {n: [] for n in names}
    for k, seed in enumerate(seeds):
        rec = kidnapped_scenario_recording(Scenario(world="office", duration=45.0, seed=seed),
                                           25.0, KIDNAP_TO)
        rep = evaluate_localizers(rec, None, names, scan_step=SCAN_STEP, seed=seed, **CONVERGE)
        if k == 0:
            print(rep.format_table())
        for r in rep.rows:
            rec_times[r.name].append(r.recovery_time)
    within = CONVERGE["converge_within"]
    for name, ts in rec_times.items():
        ok = sum(t <= within for t in ts)
        print(f"  {name:<12} recovery (s): {', '.join(_fmt(t) for t in ts)}; {ok} of "
              f"{len(ts)} within {within:.0f} s")
    ok = sum(t <= within for t in rec_times["mcl_global"])
    return [("kidnap: augmented MCL recovers within 10 s", f"{ok}/{len(seeds)}",
             ok == len(seeds))]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer seeds, shorter runs")
    ap.add_argument("--skip-matching", action="store_true", help="leave out section 1")
    ap.add_argument("--seeds", type=int, default=None, help="seeds for sections 2 and 4")
    ap.add_argument("--sections", default="1234", help="which sections to run (default 1234)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    n_track = args.seeds or (2 if args.quick else 5)
    n_global = 5 if args.quick else 20
    goals = []
    sections = set(args.sections) - ({"1"} if args.skip_matching else set())
    if "1" in sections:
        print("== 1. scan matching ==")
        goals += [(g, m, ok) for g, m, ok in plicp_worlds.run("office", quick=args.quick)]
    if "2" in sections:
        goals += tracking(list(range(n_track)), 50.0 if args.quick else OFFICE_LAP)
    if "3" in sections:
        goals += global_section(list(range(n_global)))
    if "4" in sections:
        goals += kidnap_section(list(range(n_track)))
    print("\n== goals ==")
    for goal, measured, met in goals:
        print(f"  {goal:<52} {measured:>14}  {_verdict(met)}")
    print(f"\n(total wall time {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
