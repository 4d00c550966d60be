# The gap of Figure 6(b) (scenarios/gap.yaml) with a bounded error on the apex map:
# each stride lands within +-1 cm of the apex position and +-1 cm/s of the apex speed that
# Equation 2 predicts, q+ = f(q, u) + w with w in the box W below.  This is our reading of
# the stride-to-stride spread of the apex states in Figures 4 and 5 (the text gives no
# number).  With the disturbance key, `navreach compute` gives the robust sets C_k: from a
# state of C_k the leap is done within k strides whatever the error; `--nominal` gives
# the sets of gap.yaml for the same file.
#
# From the documented start (x = -0.5 m at 0.3 m/s), under uniform noise of this size the
# nominal controller (min J_q = 5) fails about a third of its runs: it reaches O or a lost
# state.  The robust controller (robust steps 20) backs up to a longer run-up and reaches
# G in every run, after 19 strides.
name: gap-robust
description: Leap a 0.3 m gap from a running start, whatever an apex error of 1 cm and 1 cm/s
gravity: 9.81
hopper:
  apex_height: 0.65              # y, m
  touchdown_height: 0.32         # y_TD, m
  stance_time: 0.2               # u_T, s
  accel_limits: [-0.5, 0.5]      # [u_min, u_max]
task:
  direction: 1                   # sigma
  obstacle:
    - [[1.0, 0.32], [1.3, 0.32]]
  domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}
  max_steps: 20                  # K
disturbance: {x: [-0.01, 0.01], xdot: [-0.01, 0.01]}   # W: m and m/s, per stride
terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.5, 0.0]]
start: {x: -0.5, xdot: 0.3}
