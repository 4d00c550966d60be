# Obstacles from the terrain of scan-course.csv, found by `navreach terrain` with the hopper of gap.yaml.
# Heights y are in the frame of the touchdown and apex heights, as the terrain gives them.
# Profile: bins of 0.02 m in x, each at the 0.9 quantile of its heights (bins with fewer than 3 returns are empty); no returns over more than 0.05 m is a gap.
# Features: maximal x-intervals where the profile leaves the running ground level by more than 0.02 m;
#   ground: flat runs (heights within 0.02 m) of at least 1.078 m, a stride at 1.5 m/s.
# Segments: the upper convex hull of each feature's profile from rim to rim, raised by the leg length 0.31497 m (the touchdown height 0.32 m above the approach's ground at y = 0.00503 m).
#   gap: x from 1 to 1.3 m, rims at y = 0.00023 and 0.00364 m, no returns, highest -0.313 m; 1 segment up to y = 0.3186 m
#   step-up: x from 2.38 to 2.4 m, rims at y = 0.00668 and 0.1527 m, lowest 0.04306 m, highest 0.04306 m; 1 segment up to y = 0.4677 m
#   hurdle: x from 3.78 to 3.94 m, rims at y = 0.1546 and 0.1538 m, lowest 0.1911 m, highest 0.2555 m; 6 segments up to y = 0.5705 m
name: scan-course
description: "Obstacles found in scan-course.csv by navreach terrain"
gravity: 9.81
hopper:
  apex_height: 0.65              # y, m
  touchdown_height: 0.32         # y_TD, m
  stance_time: 0.2              # u_T, s
  accel_limits: [-0.5, 0.5]      # [u_min, u_max], m/s^2
  leg_length: 0.31497               # m, the raise of every segment
task:
  domain: {x: [-1.5, 6.0], xdot: [-1.5, 1.5]}   # x: the terrain's extent
  max_steps: 30
  obstacles:                     # in crossing order
    # gap: x from 1 to 1.3 m
    - {name: gap, direction: 1, segments: [[[1.0, 0.3152], [1.3, 0.31861]]]}
    # step-up: x from 2.38 to 2.4 m
    - {name: step-up, direction: 1, segments: [[[2.38, 0.35803], [2.4, 0.46772]]]}
    # hurdle: x from 3.78 to 3.94 m
    - {name: hurdle, direction: 1, segments: [[[3.78, 0.51158], [3.8, 0.5688]], [[3.8, 0.5688], [3.86, 0.57048]], [[3.86, 0.57048], [3.88, 0.57048]], [[3.88, 0.57048], [3.9, 0.56907]], [[3.9, 0.56907], [3.92, 0.54339]], [[3.92, 0.54339], [3.94, 0.5061]]]}
terrain: {points: scan-course.csv, bin_width: 0.02, quantile: 0.9, max_dropout: 0.05, min_returns: 3}
