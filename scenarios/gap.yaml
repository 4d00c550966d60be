# Figure 6(b) of the paper: a simple gap, 0.3 m wide (x from 1.0 to 1.3 m), crossed
# forwards from a running start.  As in Section 5, the obstacle segment is user-chosen to
# span the gap's horizontal width and to sit one leg length (0.32 m, the touchdown height)
# above the ground at the gap's rims (y = 0), so that the leg clears the edges in flight.
# The robot parameters are those of every experiment in Section 5.
#
# From the documented start state at the end (x = -0.5 m, 1.5 m before the obstacle, at
# 0.3 m/s, min J_q = 5), `navreach simulate gap.h5 --start=-0.5,0.3` reaches G after
# 5 strides; `--policy max-accel` enters O after 4 (the failing trajectory of Figure 6(b)).
name: gap
description: Leap a 0.3 m gap from a running start
gravity: 9.81                    # optional, m/s^2, must be > 0
hopper:
  apex_height: 0.65              # y, m
  touchdown_height: 0.32         # y_TD, m
  stance_time: 0.2               # u_T, s
  accel_limits: [-0.5, 0.5]      # [u_min, u_max]
task:
  direction: 1                   # sigma
  obstacle:                      # p >= 1 line segments [[x1, y1], [x2, y2]]
    - [[1.0, 0.32], [1.3, 0.32]]
  domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}
  max_steps: 20                  # K
terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.5, 0.0]]   # optional, figures only
start: {x: -0.5, xdot: 0.3}      # navreach reaches G in 5 strides; max-accel enters O
