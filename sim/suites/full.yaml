# Everything once: every task on the built-in worlds and two generated ones, every noise
# level, with and without a crowd, two seeds: 1,220 cells, about 15 CPU minutes (13 minutes
# on two shared cores); for more seeds, sensors or worlds copy this file and run it on a cluster
# (scanbench bench my_full.yaml --backend ray --address ...).
version: 1
description: every task on built-in and generated worlds, all noise levels, with crowds
duration: 20.0
worlds:
  - corridor
  - office
  - hall
  - loop
  - junction
  - {generator: office, seeds: 1}
  - {generator: maze, seeds: 1}
sensors: [hokuyo_utm_30lx]
noise: [none, low, default, high]
crowd: [0, 8]
seeds: 2
tasks:
  matching:
    algorithms: [icp, plicp]
    metrics: [success_rate, trans_error_median, rot_error_median, iterations_mean, cpu_per_match]
    duration: 10.0
    options: {pairs: 20, interval: 0.5, guess: odometry}
  localization:
    algorithms: [dead_reckoning, scan_odometry, ekf_cox, ekf_icl, mcl, mcl_beam]
    metrics: [ate_position_rmse, ate_heading_rmse, rpe_trans_drift, failure_rate, cpu_per_update]
    worlds: [corridor, office, loop, {generator: maze, seeds: 1}]
    noise: [default, high]
    options: {scan_step: 4}
  tracking:
    # default: the library's PipelineParams(); the hall-tuned parameters by import path
    algorithms: [default, "sim.score_tracking:TRACKING_PARAMS"]
    metrics: [mota, idf1, motp, switches_per_5min, person_ap, seconds_per_scan]
    worlds: [hall, junction]
    sensors: [sick_tim571]
    noise: [default, high]
    crowd: [5, 10, 20]
    duration: 60.0
  features:
    algorithms: [split_and_merge, hough, ransac]
    metrics: [tp_rate, fp_rate, sigma_rho, sigma_alpha, length_recall, cpu_per_scan]
    duration: 10.0
  filters:
    algorithms: [median, shadow, speckle, speckle_radius, line]
    noise: [low, default, high]
    duration: 10.0
