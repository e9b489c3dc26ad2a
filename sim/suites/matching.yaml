# Scan matching across worlds and noise levels: 96 cells of 30 scan pairs each, 20 to 30
# seconds on one core. benchmarks/bench_scaling.py times it on 1 and 2 workers and on Ray.
version: 1
description: ICP and PL-ICP on scan pairs, 4 worlds x 4 noise levels x 3 seeds (20-30 s on 1 core)
duration: 6.0
worlds:
  - corridor
  - office
  - hall
  - {generator: maze, seeds: [0]}
sensors: [hokuyo_utm_30lx]
noise: [none, low, default, high]
seeds: 3
tasks:
  matching:
    algorithms: [icp, plicp]
    metrics: [success_rate, trans_error_median, rot_error_median, iterations_mean, cpu_per_match]
    options: {pairs: 30, interval: 0.5, guess: odometry}
