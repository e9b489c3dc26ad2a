"""Scan matching on simulated scans of a built-in world: PL-ICP and ICP against a brute-force peer.

Scans: the simulator's lidar (`sim.lidar.simulate_scan`) in a built-in world (``office`` by
default), a 360-beam full-circle sensor like an RPLIDAR (1 degree, 0.15-12 m) with Gaussian
range noise of 1 cm only (``GaussianRange(0.01, 0)``), taken at standstill. Reference poses
are the true poses of a `sim.scenario.Simulation` of the world's route, one every metre
driven, with the world's sensor mount; each current pose is the reference moved by a motion
(in the sensor frame), kept only when the straight move does not pass through a wall and the
current pose is at least 0.25 m from everything (else the next reference pose is tried).

Peer: the scipy-only brute-force point-to-point ICP of ``benchmarks/matching.py`` (no 2D ICP
package is listed in the package index this project uses). Also timed in the same run, the
matchers as they were before 2026-12-13 (`BEFORE`: PL-ICP on Censi's two-point segments, ICP
paired with the nearest samples, neither restarting), so the changes show as ratios.

Blocks (every match starts from the identity, from two `Scan` objects, everything timed):

* ``0.5 m / 10 deg``: motions of 0.5 m in evenly spread directions and +-10 degrees; median
  position and heading errors, iterations, time per match and the peer/ours time ratio.
* ``1 m / 30 deg band``: random motions up to 1 m and 30 degrees; a match succeeds with an
  error below 20 mm and 0.5 degrees. Every pair counts (a ``degenerate`` one too); the
  statuses the matchers reported are printed beside the counts.

Goals (issue "scan matching and localisation"): PL-ICP <= 2 mm, <= 0.02 deg, <= 10
iterations, <= 2.5 ms per match, 40 of 40 in the band; ICP <= 5 mm, <= 0.2 deg, <= 5 ms,
>= 38 of 40.

Run: ``.venv/bin/python benchmarks/plicp_worlds.py`` (``--quick``, ``--world NAME``,
``--seed N``).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from matching import peer_icp  # benchmarks/matching.py

import worlds
from processing.geometry import build_segment_index, cast_scan
from processing.matching import ICPParams, PLICPParams, icp, plicp, prepare_scan
from processing.matching.steps import inverse_condition
from processing.types import Pose2D, Scan
from sim.lidar import simulate_scan
from sim.lidar_scene import StaticScene, SweepScene
from sim.lidar_spec import LidarSpec
from sim.noise import GaussianRange, NoiseSpec
from sim.scenario import Scenario, Simulation

SIGMA = 0.01
BEAMS = 360
CLEARANCE = 0.25
#: A reference scan whose own geometry has an inverse condition below this is "weak" (a
#: corridor: little pins the position along it); see `conditioning`.
WEAK = 0.2
LIDAR = LidarSpec.from_fov("rplidar-like 360", 2 * math.pi, beams=BEAMS, angle_min=-math.pi,
                           range_min=0.15, range_max=12.0, scan_rate=10.0)
NOISE = NoiseSpec((GaussianRange(SIGMA, 0.0),))
#: The matchers before 2026-12-13, for comparison in the same run: PL-ICP on Censi's segments
#: through two neighbouring points, ICP paired with the nearest samples and stopping at 1e-5 m /
#: 1e-6 rad, neither restarting.
BEFORE = {
    "PL-ICP, before": (plicp, PLICPParams(line_fit=False, restart=False)),
    "ICP, before": (icp, ICPParams(segments=False, restart=False, epsilon_xy=1e-5,
                                   epsilon_theta=1e-6)),
}
OURS = {"PL-ICP": (plicp, None), "ICP": (icp, None)}


@dataclass
class Scene:
    """A world ready to be scanned: static shapes, a caster index and reference poses."""

    name: str
    static: StaticScene
    index: object
    circles: np.ndarray
    references: list[Pose2D]

    def scan(self, sensor: Pose2D, rng) -> Scan:
        """A noisy scan from a still sensor at ``sensor``."""
        return simulate_scan(LIDAR, NOISE, SweepScene(self.static, sensor), rng)[0]

    def reachable(self, a: Pose2D, b: Pose2D) -> bool:
        """Whether the straight move a -> b is free and b has `CLEARANCE` all round."""
        d = math.hypot(b.x - a.x, b.y - a.y)
        circles = self.circles if self.circles.shape[0] else None
        if d > 0:
            ray = cast_scan(Pose2D(a.x, a.y, math.atan2(b.y - a.y, b.x - a.x)),
                            np.zeros(1), d + CLEARANCE, index=self.index, circles=circles)
            if np.isfinite(ray.ranges[0]):
                return False
        ring = cast_scan(b, np.linspace(-math.pi, math.pi, 72, endpoint=False), CLEARANCE,
                         index=self.index, circles=circles)
        return not np.any(np.isfinite(ring.ranges))


def world_scene(name: str, step: float = 1.0, duration: float = 120.0) -> Scene:
    """The world's static scene and sensor poses every ``step`` metres along its route."""
    spec = worlds.load(name)
    g = spec.geometry()
    index = build_segment_index(g.segments)
    sim = Simulation(Scenario(world=spec, duration=duration, noise="none"))
    mount = Pose2D(*spec.sensor_mount)
    refs, last, travelled = [], None, 0.0
    for _ in range(round(duration * sim.scenario.physics_rate)):
        sim.step()
        p = sim.robot.pose
        if last is not None:
            travelled += p.distance(last)
        last = p
        if travelled >= step * (len(refs) + 1):
            refs.append(p @ mount)
    return Scene(name, StaticScene.from_geometry(g, index), index,
                 np.asarray(g.circles, dtype=np.float64).reshape(-1, 3), refs)


def rigid_motion(rng, max_dist: float, max_angle: float) -> Pose2D:
    """A motion up to ``max_dist`` metres (uniform over the disc) and ``max_angle`` radians."""
    r = max_dist * math.sqrt(rng.random())
    phi = rng.uniform(-math.pi, math.pi)
    return Pose2D(r * math.cos(phi), r * math.sin(phi), rng.uniform(-max_angle, max_angle))


def pairs(scene: Scene, motions, start: int = 0):
    """``(reference pose, motion)`` for each motion, on the next reference pose it fits."""
    out, k = [], start
    for m in motions:
        for _ in range(len(scene.references)):
            a = scene.references[k % len(scene.references)]
            k += 1
            if scene.reachable(a, a @ m):
                out.append((a, m))
                break
        else:
            raise RuntimeError(f"no reference pose in {scene.name} fits the motion {m}")
    return out


def conditioning(scan: Scan) -> float:
    """Inverse condition of a scan's own geometry: its points against their fitted normals.

    The scale-normalised information ``Σ c cᵀ`` of `processing.matching.covariance` with every
    point paired to itself; 0.07 to 0.2 in the office corridor (the position along it rests on
    a few door frames), 0.2 to 0.5 in its rooms.
    """
    ref = prepare_scan(scan)
    idx = np.arange(len(ref))
    return inverse_condition(ref.points, ref.normals, idx, idx, (0.0, 0.0, 0.0), ref.rms_range)


def _error(est: Pose2D, truth: Pose2D) -> tuple[float, float]:
    d = truth.inverse() @ est
    return math.hypot(d.x, d.y), abs(d.theta)


def _timed(fn, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, statistics.median(times)


def accuracy_block(scene: Scene, trials: int, repeats: int, rng) -> dict:
    """0.5 m / 10 deg motions in evenly spread directions, from the identity."""
    motions = [Pose2D(0.5 * math.cos(2 * math.pi * k / trials),
                      0.5 * math.sin(2 * math.pi * k / trials),
                      math.radians(10.0) * (1 if k % 2 else -1)) for k in range(trials)]
    matchers = {**OURS, **BEFORE}
    rows = {n: {"xy": [], "th": [], "it": [], "t": [], "status": [], "weak": [], "restarts": 0}
            for n in (*matchers, "peer ICP (brute force)")}
    for a, m in pairs(scene, motions):
        ref, cur = scene.scan(a, rng), scene.scan(a @ m, rng)
        weak = conditioning(ref) < WEAK
        for row in rows.values():
            row["weak"].append(weak)
        for name, (fn, params) in matchers.items():
            res, t = _timed(lambda r=ref, c=cur, f=fn, p=params: f(r, c, None, p), repeats)
            e_xy, e_th = _error(res.pose, m)
            row = rows[name]
            row["xy"].append(e_xy)
            row["th"].append(e_th)
            row["it"].append(res.iterations)
            row["t"].append(t)
            row["status"].append(res.status)
            row["restarts"] += "restarts" in res.message
        (est, its), t = _timed(lambda r=ref, c=cur: peer_icp(r.points(), c.points()),
                               max(1, repeats // 3))
        e_xy, e_th = _error(est, m)
        row = rows["peer ICP (brute force)"]
        row["xy"].append(e_xy)
        row["th"].append(e_th)
        row["it"].append(its)
        row["t"].append(t)
    return rows


def band_block(scene: Scene, trials: int, rng) -> tuple[dict, list, dict]:
    """Random motions up to 1 m / 30 deg from the identity: successes, failures, statuses.

    Every pair counts; a failed match is listed with the status its matcher reported, and the
    statuses (``degenerate`` among them) are counted per matcher.
    """
    motions = [rigid_motion(rng, 1.0, math.radians(30.0)) for _ in range(trials)]
    matchers = {**OURS, **BEFORE}
    ok = {n: 0 for n in (*matchers, "peer ICP (brute force)")}
    statuses: dict[str, dict[str, int]] = {n: {} for n in matchers}
    failures = []
    for a, m in pairs(scene, motions, start=1):
        ref, cur = scene.scan(a, rng), scene.scan(a @ m, rng)
        weak = conditioning(ref) < WEAK
        results = {n: fn(ref, cur, None, p) for n, (fn, p) in matchers.items()}
        ests = {n: r.pose for n, r in results.items()}
        ests["peer ICP (brute force)"] = peer_icp(ref.points(), cur.points())[0]
        for name, est in ests.items():
            e_xy, e_th = _error(est, m)
            good = e_xy < 0.02 and e_th < math.radians(0.5)
            ok[name] += good
            if name in results:
                st = results[name].status
                statuses[name][st] = statuses[name].get(st, 0) + 1
            if not good and name in OURS:
                failures.append((name, a, m, e_xy, e_th, results[name].status, weak))
    return ok, failures, statuses


def goals(rows: dict, ok: dict, band: int) -> list[tuple[str, str, bool]]:
    """``(goal, measured, met)`` for every matching goal."""
    pl, ic = rows["PL-ICP"], rows["ICP"]

    def med(r, k, f=1.0):
        return f * statistics.median(r[k])

    return [
        ("PL-ICP error <= 2 mm", f"{med(pl, 'xy', 1e3):.2f} mm", med(pl, "xy") <= 0.002),
        ("PL-ICP error <= 0.02 deg", f"{math.degrees(med(pl, 'th')):.4f} deg",
         math.degrees(med(pl, "th")) <= 0.02),
        ("PL-ICP <= 10 iterations", f"{med(pl, 'it'):.1f}", med(pl, "it") <= 10),
        ("PL-ICP <= 2.5 ms per match", f"{med(pl, 't', 1e3):.2f} ms", med(pl, "t") <= 0.0025),
        (f"PL-ICP {band} of {band} in the 1 m / 30 deg band", f"{ok['PL-ICP']}/{band}",
         ok["PL-ICP"] == band),
        ("ICP error <= 5 mm", f"{med(ic, 'xy', 1e3):.2f} mm", med(ic, "xy") <= 0.005),
        ("ICP error <= 0.2 deg", f"{math.degrees(med(ic, 'th')):.4f} deg",
         math.degrees(med(ic, "th")) <= 0.2),
        ("ICP <= 5 ms per match", f"{med(ic, 't', 1e3):.2f} ms", med(ic, "t") <= 0.005),
        (f"ICP >= {band - 2} of {band} in the band", f"{ok['ICP']}/{band}",
         ok["ICP"] >= band - 2),
    ]


def run(world: str = "office", *, quick: bool = False, seed: int = 2024) -> list:
    """Print the blocks and return the goals (`goals`)."""
    trials, repeats, band = (12, 3, 40) if quick else (40, 7, 40)
    rng = np.random.default_rng(seed)
    scene = world_scene(world)
    # Warm up the numba kernels (compilation is not what is measured).
    a = scene.references[0]
    w_ref, w_cur = scene.scan(a, rng), scene.scan(a @ Pose2D(0.05, 0.0, 0.02), rng)
    for fn, params in (*OURS.values(), *BEFORE.values()):
        fn(w_ref, w_cur, None, params)
    rows = accuracy_block(scene, trials, repeats, rng)
    ok, failures, band_status = band_block(scene, band, rng)
    peer_t = statistics.median(rows["peer ICP (brute force)"]["t"])
    print(f"scan matching in {world!r}: simulated {BEAMS}-beam full-circle scans, "
          f"{SIGMA * 100:.0f} cm Gaussian range noise, {len(scene.references)} reference poses "
          "along the route, start from identity")
    print(f"\n0.5 m / 10 deg, {trials} motions, medians (time: median of {repeats} repeats)")
    hdr = f"{'matcher':<24}{'err mm':>8}{'err deg':>9}{'iters':>7}{'ms/match':>10}{'peer/ours':>11}"
    print(hdr)
    print("-" * len(hdr))
    for name, r in rows.items():
        t = statistics.median(r["t"])
        print(f"{name:<24}{1e3 * statistics.median(r['xy']):8.2f}"
              f"{math.degrees(statistics.median(r['th'])):9.4f}"
              f"{statistics.median(r['it']):7.1f}{1e3 * t:10.3f}{peer_t / t:11.1f}")
    weak = np.array(rows["PL-ICP"]["weak"])
    print(f"by place: {int(weak.sum())} references with a weak geometry (inverse condition < "
          f"{WEAK}, the corridor), {int((~weak).sum())} well conditioned (rooms)")
    for name in rows:
        if name.startswith("peer"):
            continue
        r = rows[name]
        for label, sel in (("weak", weak), ("well conditioned", ~weak)):
            if not np.any(sel):
                continue
            pick = [v for v, k in zip(r["xy"], sel, strict=True) if k]
            pick_th = [v for v, k in zip(r["th"], sel, strict=True) if k]
            pick_it = [v for v, k in zip(r["it"], sel, strict=True) if k]
            print(f"  {name + ', ' + label:<34}{1e3 * statistics.median(pick):8.2f}"
                  f"{math.degrees(statistics.median(pick_th)):9.4f}"
                  f"{statistics.median(pick_it):7.1f}")
    for name in OURS:
        st = rows[name]["status"]
        print(f"{name} statuses: { {s: st.count(s) for s in sorted(set(st))} }, "
              f"{rows[name]['restarts']} of {len(st)} matches restarted (CSM rule)")
    print(f"\n1 m / 30 deg band, {band} random motions: converged (< 20 mm and < 0.5 deg)")
    for name, n in ok.items():
        st = band_status.get(name)
        print(f"{name:<24}{n:>3} / {band}" + (f"   statuses {st}" if st else ""))
    for name, a, m, e_xy, e_th, status, weak in failures:
        print(f"  {name} missed: reference ({a.x:.2f}, {a.y:.2f}, {math.degrees(a.theta):.0f}"
              f" deg){' (weak)' if weak else ''}, motion ({m.x:.2f}, {m.y:.2f}, "
              f"{math.degrees(m.theta):.1f} deg): {1e3 * e_xy:.1f} mm, "
              f"{math.degrees(e_th):.2f} deg, {status}")
    result = goals(rows, ok, band)
    print()
    for goal, measured, met in result:
        print(f"  {goal:<44} {measured:>12}  {'ok' if met else 'MISSED'}")
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer trials and repeats")
    ap.add_argument("--world", default="office", help="built-in world (default office)")
    ap.add_argument("--seed", type=int, default=2024)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    run(args.world, quick=args.quick, seed=args.seed)
    print(f"\n(total wall time {time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
