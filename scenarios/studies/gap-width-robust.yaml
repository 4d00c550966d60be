# gap-width.yaml over gap-robust.yaml: the robust sets C_k, whatever the apex error
# W of +-1 cm and +-1 cm/s per stride.  Which gaps can the hopper clear from a standing start at x = -0.5 m, 1.5 m before the near rim, for which acceleration limit?
# The near rim stays at x = 1.0 m; the far rim moves from 1.1 to 1.8 m (gap widths
# 0.1 to 0.8 m, the terrain's pit with it, for figures), and the stance acceleration
# limits u_min = -a, u_max = a move together for a from 0.25 to 2.0 m/s^2:
# 29 x 15 = 435 scenarios.
#
#   navreach sweep scenarios/studies/gap-width-robust.yaml -o gap-width-robust.parquet
#   navreach plot-sweep gap-width-robust.parquet --x "task.obstacle[0][1][0]" --y "hopper.accel_limits[1]" --measure start0_steps
name: gap-width-robust
description: "Gap width 0.1-0.8 m x acceleration limit 0.25-2.0 m/s^2 from a standing start, robust to an apex error of 1 cm and 1 cm/s"
base: ../gap-robust.yaml         # relative to this file: W = +-1 cm, +-1 cm/s per stride
axes:
  - zip:                         # the far rim of the gap: width = x - 1.0 m
      - {key: "task.obstacle[0][1][0]", from: 1.1, to: 1.8, step: 0.025}
      - {key: "terrain[3][0]", from: 1.1, to: 1.8, step: 0.025}
      - {key: "terrain[4][0]", from: 1.1, to: 1.8, step: 0.025}
  - zip:                         # the acceleration limits [-a, a]
      - {key: "hopper.accel_limits[0]", from: -0.25, to: -2.0, num: 15}
      - {key: "hopper.accel_limits[1]", from: 0.25, to: 2.0, num: 15}
start:
  - {x: -0.5, xdot: 0.0}         # standing, 1.5 m before the near rim
