# Figure 1 of the paper: the hopper starts too close to a gap to leap it directly and, under
# the reactive control relation, backs up to get a longer running start.  The gap is that
# of Figure 6(b), 0.3 m wide (x from 1.0 to 1.3 m); as in Section 5 the obstacle segment
# spans the gap's horizontal width and sits one leg length (0.32 m, the touchdown height)
# above the ground at the gap's rims (y = 0).  The robot parameters are those of Section 5
# except the acceleration limit, which the paper raised to 1.0 m/s^2 for this experiment.
#
# From the start state below, 0.4 m before the gap and moving towards it at 0.2 m/s:
#   navreach simulate reversal.h5 --start 0.6,0.2 --policy navreach
# brakes and reverses (the apex xdot goes from 0.2 to 0.0 and then -0.19 m/s, against
# sigma = +1), comes back with a run-up and reaches G after 6 strides (min J_q = 6);
#   navreach simulate reversal.h5 --start 0.6,0.2 --policy max-accel
# accelerates at 1.0 m/s^2 straight at the gap: after one stride no control can save it
# (lost) and after the second it is in O (falls into the gap).
name: reversal
description: Back up to get a running start at a 0.3 m gap that is too close to leap
gravity: 9.81                    # optional, m/s^2, must be > 0
hopper:
  apex_height: 0.65              # y, m
  touchdown_height: 0.32         # y_TD, m
  stance_time: 0.2               # u_T, s
  accel_limits: [-1.0, 1.0]      # [u_min, u_max], m/s^2 (Figure 1)
task:
  direction: 1                   # sigma: forwards in x
  obstacle:                      # p >= 1 line segments [[x1, y1], [x2, y2]]
    - [[1.0, 0.32], [1.3, 0.32]]
  domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}
  max_steps: 20                  # K
terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.5, 0.0]]   # optional, figures only
start: {x: 0.6, xdot: 0.2}       # too close to leap: navreach backs up, max-accel falls in
