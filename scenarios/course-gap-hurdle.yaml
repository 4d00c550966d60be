# An obstacle course: the gap of Figure 6(b) (scenarios/gap.yaml), then the hurdle of
# Figure 6(c) (scenarios/hurdle.yaml), both crossed forwards, with the robot parameters
# of every experiment in Section 5.  The hurdle stands 0.7 m after the gap's far rim
# (x from 2.0 to 2.1 m), which is close enough that clearing the gap too fast makes the
# hurdle unavoidable: the deadlock set of stage 0 is not empty.
#
# Why: the hurdle segment sits only 0.08 m below the apex, so an orbit passes over both of
# its endpoints only from an apex within about 0.13 xdot of them: a window of apex
# positions about 0.2 m wide at 0.8 m/s.  A leap over the gap at 0.8 to 0.95 m/s lands
# 0.1 to 0.35 m before the hurdle, where the next stride (0.72 xdot, about 0.6 m) carries
# the apex past that window, and braking takes off at most 0.1 m/s per stride (0.5 m/s^2 for
# 0.2 s): too little to shorten the stride in time.  Backing up to try again is no way
# out, as it falls back into the gap (the set B_1).  So from every such leap the hurdle is
# hit or passed wrongly, although the gap alone is crossed.  Slower leaps (up to about
# 0.75 m/s) have room to set up the hurdle; faster ones (above 1 m/s) partly leap it
# straight away.  `navreach compute` gives a deadlock area of 0.206 for stage 0 (0 for
# stage 1, the last stage, which is its own one-obstacle problem); with the hurdle at 3.0 m
# it is 0.05.
#
# From the documented start at the end (x = -0.4 m at 0.6 m/s) the course takes 5 strides
# (the gap alone would take 3): navreach brakes before the gap and again between the
# obstacles, while accelerating at the maximum (max-accel) clears the gap at 0.9 m/s,
# lands in the deadlock set and hits the hurdle.  From x = -0.5 m at 0.3 m/s the course
# takes 7 strides (the gap alone 5).  From x = 0.45 m at 0.9 m/s the gap alone is crossed
# in one stride, but that state is in the deadlock set: the course can no longer be
# finished.
name: course-gap-hurdle
description: The paper's gap, then its hurdle 0.7 m further on
gravity: 9.81                    # optional, m/s^2, must be > 0
hopper:
  apex_height: 0.65              # y, m
  touchdown_height: 0.32         # y_TD, m
  stance_time: 0.2               # u_T, s
  accel_limits: [-0.5, 0.5]      # [u_min, u_max], m/s^2
task:
  domain: {x: [-1.0, 4.0], xdot: [-1.5, 1.5]}
  max_steps: 30                  # K, strides to the end of the whole course
  obstacles:                     # in the order they are crossed
    - {name: gap, direction: 1, segments: [[[1.0, 0.32], [1.3, 0.32]]]}
    - {name: hurdle, direction: 1, segments: [[[2.0, 0.57], [2.1, 0.57]]]}
terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.0, 0.0], [2.0, 0.25], [2.1, 0.25], [2.1, 0.0], [4.5, 0.0]]   # optional, figures only
start: {x: -0.4, xdot: 0.6}      # the course takes 5 strides; max-accel hits the hurdle
