"""People tracking scored against the simulator: the goals of the people-tracking issue.

Everything runs on simulated scans (`sim.score_tracking`): the people pipeline
(`processing.people.StationaryPipeline` with `sim.score_tracking.TRACKING_PARAMS`) sees only
the scans; the scores come from the simulator's ground truth. Printed:

1. **hall, 10 people, default noise** (`TRACKING_SCENARIO`: a stationary SICK TiM571 at the
   hall's robot start, on the south-west pillar looking north-east, 5 simulated minutes per
   run, several seeds, medians; the people in the hall are scored, those outside its walls
   are don't care): CLEAR MOT for
   both ground-truth variants, leg and person detection AP at 0.3 m and 0.5 m, and the goals
   (MOTA >= 0.90, MOTP <= 0.10 m, at most one identity switch per 5 minutes);
1b. the same runs with the simulator's true legs in place of the leg detector
   (``oracle_legs``, 4 cm noise): the pairing and the tracker alone, and so what detection
   costs; and the estimation floor (`estimation_floor`): each person tracked alone from its
   own true legs, so that no leg can go to a wrong track, and how far the midpoint of the
   two legs lies from the body centre;
1c. the particle-filter tracker (`processing.people.ParticleTracker`) in place of the Kalman
   filters, on three of the seeds;
2. the same for stricter ground truths, which show where the sensor's resolution ends:
   within a region of interest round the sensor (people farther than R are don't care), and
   with people visible only when their legs returned at least k measured beams;
3. how the figures fall with the **noise** (none, default, 2x and 4x Gaussian range noise and
   outliers, `scaled_noise`), the **crowd density** (5, 10, 20, 30 people) and with them the
   **occlusion** (the fraction of person-scans fully occluded), and all default-noise
   TiM571 runs grouped by that occlusion share;
4. the same scenario with the finer Hokuyo UTM-30LX (0.25 deg, 40 Hz; frame-counted tracker
   parameters scaled to its rate), for comparison;
5. the **movement graph** of ``junction`` after 30 simulated minutes (seeds 0 and 1): a
   stationary TiM571 watches one junction at a time (the cross junction X, then the T
   junction), people entering only from that junction's own arms so that every walk passes
   it; the graph is
   learnt (`processing.people.learn_movement_graph`) from the tracker's confirmed tracks, and
   for comparison from the ground-truth trajectories as seen (the `"coast"` ground truth) and
   complete (upper bound); its turning probabilities at the junction are compared with the
   world's branch probabilities;
6. the moving-sensor variant: the robot patrols the hall's route, the map replaces the
   background model, each sweep is deskewed with the odometry of its first and last beam,
   and tracking runs in the odometry frame;
7. the **speed** of the whole stationary pipeline on simulated hall scans (811 beams, and
   their central 720), goal >= 200 scans/s.

Turning probabilities from a learnt graph: learnt nodes within 2.5 m of the junction are taken
as the junction (its key points spread over the crossing); every route (the node sequence of
a track) leaving that set counts one departure, towards the true successor whose direction from
the junction is nearest to the node it goes to. ``P(next | junction)`` is the share of
departures per successor.

Peers: no people tracker for planar laser scans exists on PyPI to run in the same process, so
nothing is timed against a peer here (``benchmarks/people.py`` times the MOT metrics against
py-motmetrics when it is installed).

Runs are spread over two processes (episodes in parallel); the speed is measured afterwards in
this process alone. Run: ``.venv/bin/python benchmarks/tracking_sim.py`` (about 11 minutes;
``--quick``: 1-minute runs, 2 seeds, 5-minute junction runs).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import worlds
from processing.people import (
    LegDetections,
    ParticleTracker,
    PeopleTracker,
    PipelineParams,
    StationaryPipeline,
    learn_movement_graph,
)
from processing.types import Scan
from sim.lidar_presets import lidar_preset
from sim.people_spec import CrowdSpec
from sim.scenario import Scenario, run
from sim.score_tracking import (
    OCCLUDED,
    TRACKING_PARAMS,
    TRACKING_SCENARIO,
    TRACKING_SENSOR,
    VISIBLE,
    hall_crowd,
    scaled_noise,
    score_scenario,
)

RANGES = (4.0, 6.0, 8.0, 10.0, 12.0, math.inf)
BEAMS = (1, 2, 3, 4)
NOISES = (("none", 0.0), ("default", 1.0), ("2x", 2.0), ("4x", 4.0))
DENSITIES = (5, 10, 20, 30)
#: Bins of the share of fully occluded person-scans (percent) for the occlusion table.
OCCLUSION_BINS = ((0.0, 4.0), (4.0, 8.0), (8.0, 16.0), (16.0, 100.0))
#: Where the sensor stands to watch each junction: robot base pose (x, y, theta); the mount
#: of ``junction`` puts the sensor 0.2 m ahead. X: in the south-east corner of the crossing,
#: looking north-west over all four arms; T: against the south wall, looking north.
JUNCTIONS = {
    "X": ((10.9, -0.9, math.radians(135.0)), ("W_in", "XN_in", "XS_in")),
    "T": ((22.0, -0.85, math.radians(90.0)), ("E_in", "TN_in")),
}
ORACLE_SIGMA = 0.04  # noise of the true legs given to the tracker in section 1b, metres
PARTICLES = 300  # particles per person of the particle-filter tracker in section 1c
JUNCTION_RATE = 0.4  # people per second arriving at the watched junction's entrances
JUNCTION_RADIUS = 2.5  # learnt nodes this close to the junction are the junction, metres


def rate_params(params: PipelineParams, scan_rate: float) -> PipelineParams:
    """``params`` (tuned at 15 Hz) with its frame-counted parameters scaled to ``scan_rate``."""
    k = scan_rate / 15.0
    t = params.tracker
    hits = max(1, round(t.confirm_hits * k))
    return dataclasses.replace(
        params,
        background=dataclasses.replace(params.background,
                                       train_scans=round(params.background.train_scans * k)),
        tracker=dataclasses.replace(t, confirm_hits=hits,
                                    confirm_window=max(hits, round(t.confirm_window * k)),
                                    max_misses=round(t.max_misses * k)),
    )  # fmt: skip


# -- one hall run (in a worker) -------------------------------------------------------------------


def hall_job(job: dict) -> dict:
    """Simulate and score one hall run; return its figures (small and picklable)."""
    sensor = job.get("sensor", TRACKING_SENSOR)
    lidar = lidar_preset(sensor)
    f = job.get("noise", 1.0)
    noise = "default" if f == 1.0 else ("none" if f == 0.0 else scaled_noise(lidar, f))
    scenario = TRACKING_SCENARIO.replace(
        duration=job["duration"], seed=job["seed"], sensor=sensor, noise=noise,
        crowd=hall_crowd(job.get("people", 10)), stationary=not job.get("moving", False),
    )  # fmt: skip
    params = rate_params(job.get("params", TRACKING_PARAMS), lidar.scan_rate)
    if job.get("particles"):
        pf = ParticleTracker(params.tracker, n_particles=job["particles"], rng=job["seed"])
        rep = score_scenario(scenario, tracker=StationaryPipeline(params, tracker=pf))
    else:
        rep = score_scenario(scenario, params=params, oracle_legs=job.get("oracle"))
    out = {"job": job, "occlusion": dict(rep.occlusion), "frames": rep.n_frames}
    if job.get("oracle"):
        out["floor"] = estimation_floor(rep, params, job["oracle"], job["seed"])
    for name, m in rep.mot.items():
        out[name] = {"mota": m.mota, "motp": m.motp, "idf1": m.idf1,
                     "sw5": rep.switches_per_5min(name),
                     "sw5_short": rep.switches_per_5min(name, short=True),
                     "mt": m.mostly_tracked, "pt": m.partially_tracked, "ml": m.mostly_lost,
                     "frag": m.num_fragmentations, "objects": m.num_objects}  # fmt: skip
    out["ranges"] = {}
    for r in RANGES:
        m = rep.evaluate("coast", max_range=r)
        out["ranges"][r] = {"mota": m.mota, "motp": m.motp, "objects": m.num_objects,
                            "sw5": m.num_switches * 300.0 / rep.duration}  # fmt: skip
    out["beams"] = {}
    for b in BEAMS:
        m = rep.evaluate("coast", min_beams=b)
        out["beams"][b] = {"mota": m.mota, "motp": m.motp, "objects": m.num_objects,
                           "sw5": m.num_switches * 300.0 / rep.duration}  # fmt: skip
    out["ap"] = {(kind, t): d[t].average_precision
                 for kind, d in (("legs", rep.leg_detection), ("people", rep.person_detection))
                 for t in d}  # fmt: skip
    beams = rep.truth["leg_beams"].max(axis=1)
    vis = rep.truth["status"] == VISIBLE
    out["resolvable"] = float(np.mean(beams[vis] >= 2)) if vis.any() else math.nan
    return out


def estimation_floor(report, params: PipelineParams, sigma: float, seed: int) -> dict:
    """MOTP of the tracker's filters with association solved: each person tracked alone.

    Every person of ``report`` gets a `processing.people.PeopleTracker` of its own (the
    ``params``), fed frame by frame with only that person's true legs (those with a measured
    beam, plus Gaussian noise ``sigma`` from a generator seeded with ``seed``), so that no
    leg can go to a wrong track. In each scored frame (``VISIBLE`` or ``OCCLUDED``) the
    person's confirmed track nearest its centre is matched when within the report's match
    distance. Returns the mean match distance (metres) of the frames with both legs
    visible (``"two"``), one (``"one"``), none (``"occluded"``) and all (``"all"``), the
    share of scored frames matched (``"matched"``), and the mean distance of the
    noise-free midpoint of two visible legs from the body centre (``"midpoint"``): the swing
    of the legs about the body over a step, which a constant-velocity filter can only
    smooth.
    """
    truth = report.truth
    rng = np.random.default_rng(seed)
    frame = truth.frame_index
    ids, status, beams = truth["id"], truth["status"], truth["leg_beams"]
    legs, centre = truth["legs"], truth["centre"]
    dist = {"two": [], "one": [], "occluded": []}
    scored = matched = 0
    for person in np.unique(ids).tolist():
        tracker = PeopleTracker(params.tracker)
        for row in np.flatnonzero(ids == person).tolist():
            seen = beams[row] > 0
            z = legs[row][seen] + rng.normal(0.0, sigma, (int(seen.sum()), 2))
            tracks = tracker.update_legs(
                LegDetections.from_positions(z, n_points=beams[row][seen]),
                float(report.stamps[frame[row]]), params.pairing)  # fmt: skip
            if status[row] not in (VISIBLE, OCCLUDED):
                continue
            scored += 1
            d = min((math.dist(t.position, centre[row]) for t in tracks if t.confirmed),
                    default=math.inf)  # fmt: skip
            if d <= report.threshold:
                matched += 1
                n = int(seen.sum()) if status[row] == VISIBLE else 0
                dist[("occluded", "one", "two")[n]].append(d)
    both = (beams > 0).all(axis=1) & (status == VISIBLE)
    out = {k: float(np.mean(v)) if v else math.nan for k, v in dist.items()}
    out["all"] = float(np.mean(np.concatenate(list(dist.values())))) if matched else math.nan
    out["matched"] = matched / scored if scored else math.nan
    out["midpoint"] = float(np.mean(np.hypot(*(legs[both].mean(axis=1) - centre[both]).T)))
    return out


# -- one junction run (in a worker) ---------------------------------------------------------------


def junction_world(pose) -> worlds.WorldSpec:
    spec = worlds.load("junction")
    return dataclasses.replace(spec, robot=dataclasses.replace(spec.robot,
                                                               start=worlds.Pose(*pose)))


def turning(histories, junction, successors) -> tuple[dict, int, int]:
    """``P(next | junction)`` per true successor from the graph learnt on ``histories``."""
    graph = learn_movement_graph(list(histories.values()))
    j = np.asarray(junction, dtype=float)
    near = set(np.flatnonzero(np.hypot(*(graph.nodes - j).T) <= JUNCTION_RADIUS).tolist())
    bearing = {n: math.atan2(p[1] - j[1], p[0] - j[0]) for n, p in successors.items()}

    def arm(k: int) -> str:
        d = graph.nodes[k] - j
        a = math.atan2(d[1], d[0])
        return min(bearing, key=lambda n: abs(math.remainder(a - bearing[n], 2 * math.pi)))

    counts = dict.fromkeys(successors, 0)
    for route in graph.routes:
        for a, b in itertools.pairwise(route):
            if a in near and b not in near:
                counts[arm(b)] += 1
    n = sum(counts.values())
    return {k: v / n if n else math.nan for k, v in counts.items()}, n, graph.n_nodes


def junction_job(job: dict) -> dict:
    """Watch one junction for ``duration`` seconds; turning probabilities from three sources."""
    name = job["junction"]
    pose, entrances = JUNCTIONS[name]
    spec = junction_world(pose)
    scenario = Scenario(world=spec, sensor=TRACKING_SENSOR, duration=job["duration"],
                        seed=job["seed"], stationary=True,
                        crowd=CrowdSpec(initial=0, arrival_rate=JUNCTION_RATE,
                                        entrances=entrances))  # fmt: skip
    rep = score_scenario(scenario, params=TRACKING_PARAMS)
    graph = spec.route_graph
    position = graph.nodes[name].position
    branch = dict(graph.branch[name])
    successors = {s: graph.nodes[s].position for s in branch}
    sources = {
        "tracks": rep.track_histories(),
        "truth as seen": rep.truth_histories((VISIBLE, OCCLUDED)),
        "truth complete": rep.truth_histories((0, 1, 2, 3)),
    }
    out = {"job": job, "branch": branch, "mota": rep.mot["coast"].mota,
           "n_tracks": len(sources["tracks"]), "people": len(sources["truth complete"])}
    for key, hist in sources.items():
        probs, n, nodes = turning(hist, position, successors)
        out[key] = {"p": probs, "departures": n, "nodes": nodes}
    return out


# -- printing -------------------------------------------------------------------------------------


def med(values) -> float:
    v = [x for x in values if not math.isnan(x)]
    return statistics.median(v) if v else math.nan


def fmt(v: float, digits: int = 3) -> str:
    return "nan" if math.isnan(v) else f"{v:.{digits}f}"


def table(header, rows) -> str:
    widths = [max(len(str(h)), *(len(str(r[k])) for r in rows)) for k, h in enumerate(header)]
    lines = ["  ".join(f"{h:>{w}}" if k else f"{h:<{w}}" for k, (h, w) in
                       enumerate(zip(header, widths, strict=True)))]  # fmt: skip
    lines.append("  ".join("-" * w for w in widths))
    for r in rows:
        lines.append("  ".join(f"{c:>{w}}" if k else f"{c:<{w}}" for k, (c, w) in
                               enumerate(zip(r, widths, strict=True))))  # fmt: skip
    return "\n".join(lines)


def summary_row(label: str, runs: list[dict]) -> list[str]:
    c = [r["coast"] for r in runs]
    return [label, fmt(med(r["mota"] for r in c)), fmt(med(r["motp"] for r in c)),
            fmt(med(r["idf1"] for r in c)), fmt(med(r["sw5"] for r in c), 1),
            fmt(med(r["sw5_short"] for r in c), 1),
            fmt(med(r["visible"]["mota"] for r in runs)),
            fmt(med(r["ap"][("legs", 0.3)] for r in runs)),
            fmt(med(r["ap"][("people", 0.5)] for r in runs)),
            fmt(100 * med(r["occlusion"]["fully_occluded"] for r in runs), 1),
            fmt(med(r["occlusion"]["people_in_view"] for r in runs), 1),
            fmt(100 * med(r["resolvable"] for r in runs), 0)]  # fmt: skip


SUMMARY_HEADER = ["", "MOTA", "MOTP m", "IDF1", "IDsw/5min", "gap<=1s", "MOTA vis",
                  "legAP.3", "persAP.5", "occl %", "in view", "resolv %"]  # fmt: skip


def seed_table(runs: list[dict]) -> str:
    """One summary row per run (its seed) and their medians."""
    rows = [summary_row(f"seed {r['job']['seed']}", [r]) for r in runs]
    return table(SUMMARY_HEADER, [*rows, summary_row("median", runs)])


def goal(name: str, value: float, ok: bool) -> str:
    return f"  {name:<50s} {value:10.3f}   {'MET' if ok else 'MISSED'}"


def speed(duration: float) -> dict:
    """Scans per second of StationaryPipeline.update on simulated hall scans (this process).

    ``"720 beams, particle filter"``: the central 720 beams with the particle-filter tracker.
    """
    rec = run(TRACKING_SCENARIO.replace(duration=duration, seed=11))
    scans = list(rec.scans())
    lo = (len(scans[0]) - 720) // 2
    central = [Scan(s.ranges[lo:lo + 720], s.angles[lo:lo + 720], stamp=s.stamp,
                    time_increment=s.time_increment, scan_time=s.scan_time,
                    range_min=s.range_min, range_max=s.range_max) for s in scans]  # fmt: skip
    out = {}
    params = dataclasses.replace(TRACKING_PARAMS, background=dataclasses.replace(
        TRACKING_PARAMS.background, train_scans=30))
    for label, seq, particles in (("811 beams", scans, 0), ("720 beams", central, 0),
                                  ("720 beams, particle filter", central, PARTICLES)):  # fmt: skip
        rates = []
        for _ in range(3):
            pf = ParticleTracker(params.tracker, n_particles=particles) if particles else None
            pipe = StationaryPipeline(params, tracker=pf)
            for s in seq[:30]:
                pipe.update(s)
            t0 = time.perf_counter()
            for s in seq[30:]:
                pipe.update(s)
            rates.append((len(seq) - 30) / (time.perf_counter() - t0))
        out[label] = statistics.median(rates)
    people = np.bincount(rec.people["index"], minlength=rec.times.size)
    out["people"] = float(people[int(3 * rec.times.size / 10):].mean())
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs, fewer seeds")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    args = ap.parse_args(argv)
    dur, seeds, sweep_seeds, jdur = (60.0, (0, 1), (0, 1), 300.0) if args.quick else (
        300.0, (0, 1, 2, 3, 4), (0, 1, 2), 1800.0)
    jobs = [{"kind": "hall", "seed": s, "duration": dur} for s in seeds]
    jobs += [{"kind": "hall", "seed": s, "duration": dur, "noise": f}
             for _, f in NOISES if f != 1.0 for s in sweep_seeds]
    jobs += [{"kind": "hall", "seed": s, "duration": dur, "people": p}
             for p in DENSITIES if p != 10 for s in sweep_seeds]
    jobs += [{"kind": "hall", "seed": s, "duration": dur, "sensor": "hokuyo_utm_30lx"}
             for s in sweep_seeds[:2]]
    jobs += [{"kind": "hall", "seed": s, "duration": dur, "moving": True}
             for s in sweep_seeds[:2]]
    jobs += [{"kind": "hall", "seed": s, "duration": dur, "oracle": ORACLE_SIGMA} for s in seeds]
    jobs += [{"kind": "hall", "seed": s, "duration": dur, "particles": PARTICLES}
             for s in sweep_seeds]
    jjobs = [{"kind": "junction", "junction": j, "seed": s, "duration": jdur}
             for j in JUNCTIONS for s in (0, 1)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as ex:
        jfut = [ex.submit(junction_job, j) for j in jjobs]
        results = list(ex.map(hall_job, jobs))
        jres = [f.result() for f in jfut]
    wall = time.perf_counter() - t0
    sp = speed(60.0)

    def pick(**kw):
        out = []
        for r in results:
            j = r["job"]
            if all(j.get(k, d) == v for k, (v, d) in kw.items()):
                out.append(r)
        return out

    base = {"sensor": (TRACKING_SENSOR, TRACKING_SENSOR), "moving": (False, False),
            "oracle": (None, None), "particles": (None, None)}
    head = pick(**base, noise=(1.0, 1.0), people=(10, 10))
    lidar = lidar_preset(TRACKING_SENSOR)
    print(f"people tracking on simulated scans: hall, stationary {TRACKING_SENSOR} "
          f"({lidar.beams} beams, {math.degrees(lidar.angle_increment):.3f} deg, "
          f"{lidar.scan_rate:g} Hz) at the robot start, {dur:g} s per run, "
          f"{len(results) + len(jres)} runs in {wall:.0f} s on {args.workers} processes")
    print()
    print(f"1. hall, 10 people, default noise: seeds {', '.join(map(str, seeds))} "
          "(ground truth 'coast' unless 'vis'; medians in the last row)")
    print(seed_table(head))
    c = [r["coast"] for r in head]
    print("goals (medians over the seeds, ground truth 'coast'):")
    mota, motp = med(r["mota"] for r in c), med(r["motp"] for r in c)
    sw = med(r["sw5"] for r in c)
    print(goal("MOTA >= 0.90", mota, mota >= 0.90))
    print(goal("MOTP <= 0.10 m", motp, motp <= 0.10))
    print(goal("ID switches per 5 simulated minutes <= 1", sw, sw <= 1.0))
    print("(gap<=1s: switches of people seen within the last second; resolv %: visible "
          "person-scans with a leg of >= 2 measured beams, what a leg detector can find)")
    print()
    oracle = pick(oracle=(ORACLE_SIGMA, None))
    print(f"1b. what detection costs: the same runs with the simulator's true legs (every leg "
          f"with a measured beam, {ORACLE_SIGMA:g} m noise) in place of the leg detector "
          "(score_scenario(oracle_legs=...)): pairing and tracking alone")
    print(seed_table(oracle))
    fl = [r["floor"] for r in oracle]
    print("1b'. the estimation floor: each person tracked alone from its own true legs (the "
          "same noise and tracker parameters; no leg can go to a wrong track), medians: "
          f"MOTP {fmt(med(f['all'] for f in fl))} m (both legs visible "
          f"{fmt(med(f['two'] for f in fl))}, one {fmt(med(f['one'] for f in fl))}, "
          f"occluded {fmt(med(f['occluded'] for f in fl))}), "
          f"{fmt(100 * med(f['matched'] for f in fl), 1)} % of the scored person-scans "
          "matched; the midpoint of two visible true legs lies "
          f"{fmt(med(f['midpoint'] for f in fl))} m from the body centre on average (the "
          "legs swing about the body over a step)")
    print()
    pf = pick(particles=(PARTICLES, None))
    print(f"1c. the particle-filter tracker (ParticleTracker, {PARTICLES} particles per "
          "person, the same parameters) in place of the Kalman filters, against the Kalman "
          "tracker on the same seeds")
    kf = [r for r in head if r["job"]["seed"] in sweep_seeds]
    print(table(SUMMARY_HEADER, [summary_row("Kalman, median", kf),
                                 summary_row("particles, median", pf)]))  # fmt: skip
    print()
    print("2. hall, 10 people, default noise, stricter ground truths (the others don't "
          "care; ground truth 'coast'); medians over the seeds")
    rrows = []
    for key, label, values in (("ranges", "within {:g} m", RANGES),
                               ("beams", ">= {} beams", BEAMS)):  # fmt: skip
        for v in values:
            band = [x[key][v] for x in head]
            name = "everybody" if v in (math.inf, 1) else label.format(v)
            if key == "beams" and v == 1:
                continue
            rrows.append([name, fmt(med(b["mota"] for b in band)),
                          fmt(med(b["motp"] for b in band)), fmt(med(b["sw5"] for b in band), 1),
                          str(round(med(b["objects"] for b in band)))])  # fmt: skip
    print(table(["people", "MOTA", "MOTP m", "IDsw/5min", "objects"], rrows))
    print("(within R: people farther from the sensor are don't care; >= k beams: a person "
          "is visible when the legs returned at least k measured beams together)")
    print()
    print(f"3. how the figures fall (seeds {', '.join(map(str, sweep_seeds))}, medians)")
    nrows = []
    for label, f in NOISES:
        runs = [r for r in pick(**base, people=(10, 10), noise=(f, 1.0))
                if r["job"]["seed"] in sweep_seeds]
        nrows.append(summary_row(f"noise {label}", runs))
    for p in DENSITIES:
        runs = [r for r in pick(**base, noise=(1.0, 1.0), people=(p, 10))
                if r["job"]["seed"] in sweep_seeds]
        nrows.append(summary_row(f"{p} people", runs))
    print(table(SUMMARY_HEADER, nrows))
    print("(noise: Gaussian range sigma and outlier rates x0/x1/x2/x4 of the datasheet "
          "model; density raises the occlusion: occl % is the share of person-scans fully "
          "occluded within each person's first-to-last visible scan)")
    print()
    occ_runs = pick(**base, noise=(1.0, 1.0))
    orows = []
    for lo, hi in OCCLUSION_BINS:
        runs = [r for r in occ_runs if lo <= 100 * r["occlusion"]["fully_occluded"] < hi]
        if runs:
            orows.append(summary_row(f"occl {lo:g}-{hi:g} % ({len(runs)} runs)", runs))
    print("3b. by occlusion: every default-noise run above (all crowd sizes and seeds) grouped "
          "by its share of fully occluded person-scans, medians")
    print(table(SUMMARY_HEADER, orows))
    print()
    utm = pick(sensor=("hokuyo_utm_30lx", TRACKING_SENSOR))
    if utm:
        u = lidar_preset("hokuyo_utm_30lx")
        print(f"4. the same with a hokuyo_utm_30lx ({u.beams} beams, "
              f"{math.degrees(u.angle_increment):.2f} deg, {u.scan_rate:g} Hz; tracker "
              "frame counts scaled to the rate)")
        print(seed_table(utm))
        print()
    print(f"5. movement graph of junction after {jdur / 60:g} simulated minutes "
          f"({JUNCTION_RATE:g} people/s arriving from the watched junction's arms)")
    for r in jres:
        name = r["job"]["junction"]
        succ = list(r["branch"])
        hdr = ["source", *succ, "departures", "max |err|", "goal"]
        trows = [["truth (world)", *(fmt(r["branch"][s], 2) for s in succ), "", "", ""]]
        for key in ("tracks", "truth as seen", "truth complete"):
            p = r[key]["p"]
            err = max(abs(p[s] - r["branch"][s]) for s in succ)
            trows.append([key, *(fmt(p[s]) for s in succ), str(r[key]["departures"]),
                          fmt(err), "MET" if err <= 0.05 else "MISSED"])
        tr, full = r["tracks"]["p"], r["truth complete"]["p"]
        print(f"junction {name}, seed {r['job']['seed']}: {r['people']} people, "
              f"{r['n_tracks']} confirmed tracks, "
              f"MOTA {r['mota']:.3f}; tracks vs complete truth: max |diff| "
              f"{max(abs(tr[s] - full[s]) for s in succ):.3f}")
        print(table(hdr, trows))
    print()
    moving = pick(moving=(True, False))
    if moving:
        print("6. moving sensor: the robot patrols the hall's route at 0.5 m/s; map mask, "
              "sweeps deskewed with the odometry, tracking in the odometry frame")
        print(seed_table(moving))
        print()
    print(f"7. speed: StationaryPipeline.update on simulated hall scans "
          f"({sp['people']:.1f} people on average, median of 3 passes)")
    for label in ("811 beams", "720 beams", "720 beams, particle filter"):
        print(goal(f"{label}: scans/s (goal >= 200)", sp[label], sp[label] >= 200))
    print("  peer: none (no planar-laser people tracker on PyPI)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
