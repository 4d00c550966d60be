# Figure 6(a) of the paper: a ledge immediately preceded by a gap, crossed forwards.  The
# ground is at y = 0 up to the gap (x from 1.0 to 1.3 m, floor at -0.6 m); beyond the gap
# the ledge top is 0.15 m higher than the approach.
#
# One obstacle segment spans the horizontal width of the whole feature (gap and ledge
# face), as in Section 5, and reaches one leg length (0.32 m) above the physical obstacle
# at both ends: above the near rim of the gap, (1.0, 0.0 + 0.32), and above the ledge's
# top edge, (1.3, 0.15 + 0.32).  The segment therefore slopes up with the terrain.  Both
# endpoints stay below the 0.65 m apex height, as the task space of Section 4 requires.
#
# From the documented start state at the end (x = -0.5 m, 1.5 m before the obstacle, at
# 0.3 m/s, min J_q = 5), `navreach simulate ledge.h5 --start=-0.5,0.3` reaches G after
# 5 strides; `--policy max-accel` enters O after 4 (the failing trajectory of Figure 6(a)).
name: ledge
description: Leap across a gap onto a 0.15 m ledge from a running start
gravity: 9.81
hopper:
  apex_height: 0.65              # y, m
  touchdown_height: 0.32         # y_TD, m
  stance_time: 0.2               # u_T, s
  accel_limits: [-0.5, 0.5]      # [u_min, u_max], m/s^2
task:
  direction: 1                   # sigma: forwards in x
  obstacle:
    - [[1.0, 0.32], [1.3, 0.47]]
  domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}
  max_steps: 20                  # K
terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.15], [2.5, 0.15]]
start: {x: -0.5, xdot: 0.3}      # navreach reaches G in 5 strides; max-accel enters O
