# Figure 6(c) of the paper: a hurdle 0.1 m wide (x from 1.0 to 1.1 m) and 0.25 m tall,
# crossed forwards.
#
# As in Section 5, the obstacle segment spans the hurdle's horizontal width and reaches
# one leg length (0.32 m) above its top: y = 0.25 + 0.32 = 0.57 m.  That is below the
# 0.65 m apex height, as the task space of Section 4 requires, but only by 0.08 m: the
# mass center stays above 0.57 m for sqrt(2 * 0.08 / 9.81) = 0.128 s either side of the
# apex, so passing over both 0.1 m apart endpoints needs a forward apex speed of at least
# 0.1 / (2 * 0.128) = 0.39 m/s.
#
# From the documented start state at the end (x = -0.5 m, 1.5 m before the obstacle, at
# 0.3 m/s, min J_q = 5), `navreach simulate hurdle.h5 --start=-0.5,0.3` reaches G after
# 5 strides; `--policy max-accel` enters O after 4 (the failing trajectory of Figure 6(c)).
name: hurdle
description: Leap a 0.1 m wide, 0.25 m tall hurdle from a running start
gravity: 9.81
hopper:
  apex_height: 0.65              # y, m
  touchdown_height: 0.32         # y_TD, m
  stance_time: 0.2               # u_T, s
  accel_limits: [-0.5, 0.5]      # [u_min, u_max], m/s^2
task:
  direction: 1                   # sigma: forwards in x
  obstacle:
    - [[1.0, 0.57], [1.1, 0.57]]
  domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}
  max_steps: 20                  # K
terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, 0.25], [1.1, 0.25], [1.1, 0.0], [2.5, 0.0]]
start: {x: -0.5, xdot: 0.3}      # navreach reaches G in 5 strides; max-accel enters O
