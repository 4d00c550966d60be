# An obstacle course with apex-height modes: the gap of Figure 6(b) (scenarios/gap.yaml),
# then the hurdle too wide for the cruising apex height of scenarios/hurdle-high.yaml,
# both crossed forwards.  The mode is the pair (stage, apex height).
#
# The hurdle is 0.2 m wide (x from 2.2 to 2.4 m) and 0.30 m tall; its obstacle segment
# reaches one leg length (0.32 m) above its top: y = 0.62 m.  At the paper's 0.65 m apex
# the mass center stays above 0.62 m for only 0.078 s either side of the apex, so passing
# over both endpoints needs a forward apex speed of 1.28 m/s; at 0.1 m/s more per stride
# that cannot be built up between the gap and the hurdle.  At a 0.85 m apex 0.46 m/s is
# enough.  So the hopper may change its apex height each stride, between 0.65 m and 0.85 m.
#
# With the one apex height 0.65 m (apex_heights: [0.65]) the course reaches its fixed
# point at k = 4 with every R_4 empty: only 0.166 (m * m/s) of stage 0 wins, and the
# documented start below is in the deadlock set (the gap alone can be crossed from it,
# the course cannot).  With both heights the start takes 6 strides.
#
# K is 6, which the start needs: the sets with two heights grow for many more steps (no
# fixed point by k = 12, about 13 s of CPU), so the recursion stops at K = max_steps.
name: course-high
description: The paper's gap, then a hurdle that only a higher apex clears at walking speed
gravity: 9.81                    # m/s^2
hopper:
  apex_heights: [0.65, 0.85]     # y_1, y_2 in m: the apex height is a discrete mode
  touchdown_height: 0.32         # y_TD, m
  stance_time: 0.2               # u_T, s
  accel_limits: [-0.5, 0.5]      # [u_min, u_max], m/s^2
task:
  domain: {x: [-1.0, 3.5], xdot: [-1.5, 1.5]}
  max_steps: 6                   # K, strides to the end of the whole course
  obstacles:                     # in the order they are crossed
    - {name: gap, direction: 1, segments: [[[1.0, 0.32], [1.3, 0.32]]]}
    - {name: hurdle, direction: 1, segments: [[[2.2, 0.62], [2.4, 0.62]]]}
terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.2, 0.0], [2.2, 0.3], [2.4, 0.3], [2.4, 0.0], [4.0, 0.0]]   # figures only
start: {x: -0.5, xdot: 0.3, height: 0.65}   # 6 strides with two apex heights; none with one
