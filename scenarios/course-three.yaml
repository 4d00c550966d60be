# An obstacle course of three: the gap of Figure 6(b) (scenarios/gap.yaml), a ledge up
# 0.15 m (as the ledge of Figure 6(a), scenarios/ledge.yaml, without its gap), and a
# hurdle standing on the ledge, all crossed forwards, with the robot parameters of every
# experiment in Section 5.
#
# The segments follow Section 5: each spans its feature's horizontal width one leg length
# (0.32 m, the touchdown height) above the terrain.
# - gap: x from 1.0 to 1.3 m, at y = 0.32 (the gap's rims are at y = 0);
# - ledge: its face at x = 2.2 m; the segment slopes up with the terrain, from one leg
#   length above the approach 0.2 m before the face, (2.0, 0.32), to one leg length above
#   the top edge, (2.2, 0.15 + 0.32);
# - hurdle: 0.1 m tall on the 0.15 m ledge, x from 3.0 to 3.1 m, at y = 0.15 + 0.1 + 0.32 =
#   0.57, below the 0.65 m apex height (the paper's hurdle segment, on higher ground).
#
# K = 20 strides to the end of the course (not a fixed point; the sets of larger k only
# widen the funnels far from the obstacles, and keep the firmware within its budgets).
# Both stages before the last have a deadlock set (`navreach compute`: 0.218 behind the
# gap, 0.117 behind the ledge): leaping the gap or the ledge too fast lands where the next
# obstacle can no longer be set up.  From the documented start at the end (x = -0.5 m at
# 0.3 m/s) the course takes 9 strides.
name: course-three
description: A gap, a ledge up and a hurdle on the ledge
gravity: 9.81                    # optional, m/s^2, must be > 0
hopper:
  apex_height: 0.65              # y, m
  touchdown_height: 0.32         # y_TD, m
  stance_time: 0.2               # u_T, s
  accel_limits: [-0.5, 0.5]      # [u_min, u_max], m/s^2
task:
  domain: {x: [-1.0, 5.0], xdot: [-1.5, 1.5]}
  max_steps: 20                  # K, strides to the end of the whole course
  obstacles:                     # in the order they are crossed
    - {name: gap, direction: 1, segments: [[[1.0, 0.32], [1.3, 0.32]]]}
    - {name: ledge, direction: 1, segments: [[[2.0, 0.32], [2.2, 0.47]]]}
    - {name: hurdle, direction: 1, segments: [[[3.0, 0.57], [3.1, 0.57]]]}
terrain: [[-1.5, 0.0], [1.0, 0.0], [1.0, -0.6], [1.3, -0.6], [1.3, 0.0], [2.2, 0.0], [2.2, 0.15], [3.0, 0.15], [3.0, 0.25], [3.1, 0.25], [3.1, 0.15], [5.5, 0.15]]   # optional, figures only
start: {x: -0.5, xdot: 0.3}      # the course takes 9 strides
