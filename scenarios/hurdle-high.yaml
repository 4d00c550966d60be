# A hurdle too wide for the cruising apex height: apex-height modes (hopper.apex_heights).
#
# The hurdle is 0.2 m wide (x from 1.0 to 1.2 m) and 0.30 m tall; as in Section 5 its
# obstacle segment reaches one leg length (0.32 m) above its top: y = 0.62 m.  At the
# paper's 0.65 m apex the mass center stays above 0.62 m for only
# sqrt(2 * 0.03 / 9.81) = 0.078 s either side of the apex, so passing over both endpoints,
# 0.2 m apart, needs a forward apex speed of 0.2 / (2 * 0.078) = 1.28 m/s: at 0.1 m/s more
# per stride (0.5 m/s^2 for 0.2 s), far too many strides to build up from a walking start
# before the hurdle.  At a 0.85 m apex the mass center stays above the segment for 0.217 s
# either side, and 0.46 m/s is enough.
#
# So the hopper may change its apex height each stride, between 0.65 m and 0.85 m: the
# apex map from height y_h to y_h' stays affine (src/navreach/hopper.py).  From the
# documented start at the end (x = -0.5 m at 0.3 m/s, at the 0.65 m apex) the task takes
# 4 strides, rising to 0.85 m for the leap; with the one apex height 0.65 m
# (apex_height: 0.65) the start is in no R_k at all: that problem reaches its fixed
# point at k = 3, winning only from 0.0886 (m * m/s) of fast states just before the hurdle.
name: hurdle-high
description: Leap a 0.2 m wide hurdle by rising from a 0.65 m to a 0.85 m apex
gravity: 9.81
hopper:
  apex_heights: [0.65, 0.85]     # y_1, y_2 in m: the apex height is a discrete mode
  touchdown_height: 0.32         # y_TD, m
  stance_time: 0.2               # u_T, s
  accel_limits: [-0.5, 0.5]      # [u_min, u_max], m/s^2
task:
  direction: 1                   # sigma: forwards in x
  obstacle:
    - [[1.0, 0.62], [1.2, 0.62]]
  domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}
  max_steps: 20                  # K
terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, 0.3], [1.2, 0.3], [1.2, 0.0], [2.5, 0.0]]
start: {x: -0.5, xdot: 0.3, height: 0.65}   # 4 strides with two apex heights; none with one
