"""Benchmark runner scaling: one suite on 1 and 2 local workers, and on Ray, in one run.

The same suite (default ``matching``: 96 cells, 20 to 30 seconds on one core) runs three times
into fresh results databases:

* ``local``, 1 worker: one spawned worker process (the reference);
* ``local``, 2 workers: two spawned worker processes -- the goal is at least 1.8 times
  faster than one on a 2-core machine;
* ``ray``, a local Ray instance of 2 CPUs on this machine -- the goal is within 15 % of the
  2-worker local run. Starting Ray is timed apart (a cluster is already up in real use);
  the run itself includes Ray's workers importing scanbench, as the local run includes its
  spawned workers doing so.

Every time is the wall-clock time of `sim.bench.run_suite`, worker start-up included; the
CPU seconds the cells used are summed too, to tell a busy machine from poor scaling. After
the runs the script checks that all three gave the same figures (every non-timing metric of
every cell, bit for bit). With ``--repeats N`` each configuration runs N times in turn and
the median is reported. Absolute times on a shared machine mean little; read the ratios.

Run: ``.venv/bin/python benchmarks/bench_scaling.py`` (``--suite smoke`` for a quick check,
``--no-ray`` without Ray).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.bench import run_suite
from sim.bench_backends import default_workers
from sim.bench_report import metric_specs
from sim.bench_store import Store
from sim.bench_suite import load_suite


def figures(db: Path) -> dict[str, dict[str, float]]:
    """Cell key -> non-timing metrics (``nan`` as None so that equal means equal)."""
    with Store(db, readonly=True) as store:
        rows = store.rows()
    out = {}
    for r in rows:
        timing = {m for m, s in metric_specs(r["task"]).items() if s.timing}
        out[r["cell_key"]] = {k: None if math.isnan(v) else v
                              for k, v in r["metrics"].items() if k not in timing}
    return out


def timed(suite, db: Path, **kwargs) -> tuple[float, int, float]:
    """Wall seconds of the run, failed cells, and the CPU seconds the cells took in all."""
    t0 = time.perf_counter()
    summary = run_suite(suite, db, force=True, **kwargs)
    wall = time.perf_counter() - t0
    with Store(db, readonly=True) as store:
        cpu = sum(r["cpu_time"] for r in store.rows())
    return wall, summary.failed, cpu


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default="matching", help="suite to run (default matching)")
    p.add_argument("--repeats", type=int, default=1, help="runs per configuration (median)")
    p.add_argument("--no-ray", action="store_true", help="skip the Ray backend")
    args = p.parse_args()
    suite = load_suite(args.suite)
    n = len(suite.cells())
    print(f"suite {suite.name}: {n} cells; {default_workers()} cores available")
    configs = [("local", 1), ("local", 2)] + ([] if args.no_ray else [("ray", 2)])
    times: dict[tuple[str, int], list[float]] = {c: [] for c in configs}
    cpus: dict[tuple[str, int], list[float]] = {c: [] for c in configs}
    ray_start = []
    dbs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeats):
            for backend, workers in configs:
                if backend == "ray":  # Ray runs only for its own turn, started untimed
                    import ray

                    t0 = time.perf_counter()
                    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                             configure_logging=False)
                    ray_start.append(time.perf_counter() - t0)
                db = Path(tmp) / f"{backend}-{workers}-{rep}.sqlite"
                try:
                    wall, failed, cpu = timed(suite, db, backend=backend, workers=workers)
                finally:
                    if backend == "ray":
                        ray.shutdown()
                if failed:
                    print(f"warning: {failed} cells failed on {backend} x{workers}")
                times[(backend, workers)].append(wall)
                cpus[(backend, workers)].append(cpu)
                dbs[(backend, workers)] = db
                print(f"  run {rep + 1}: {backend:<5} {workers} workers  {wall:7.2f} s wall, "
                      f"cells used {cpu:6.1f} CPU s", flush=True)
        same = len({repr(sorted(figures(db).items())) for db in dbs.values()}) == 1

    med = {c: statistics.median(t) for c, t in times.items()}
    print()
    print(f"{'backend':<8} {'workers':>7} {'cells':>6} {'wall s':>8} {'cells/s':>8} "
          f"{'cell CPU s':>10} {'CPU/(wall*workers)':>18}")
    for (backend, workers), t in med.items():
        cpu = statistics.median(cpus[(backend, workers)])
        print(f"{backend:<8} {workers:>7} {n:>6} {t:>8.2f} {n / t:>8.2f} {cpu:>10.1f} "
              f"{cpu / (t * workers):>18.2f}")
    print("(the last column is the share of its cores the run got: well below 1 means other "
          "processes took CPU time, and the ratios below understate the scaling)")
    one, two = med[("local", 1)], med[("local", 2)]
    print(f"\nlocal, 2 workers vs 1: {one / two:.2f}x faster (goal >= 1.8x)")
    if not args.no_ray:
        r = med[("ray", 2)]
        print(f"ray vs local, 2 workers each: {r / two:.3f} of the local time, "
              f"{100 * (r / two - 1):+.1f} % (goal within 15 %); starting Ray took "
              f"{statistics.median(ray_start):.1f} s (not counted)")
    print(f"same figures on every backend: {'yes' if same else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
