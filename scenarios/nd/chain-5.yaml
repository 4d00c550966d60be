# The integrator chain of order 5, discretized exactly with time step 1 (A = exp(J),
# B = (1/120, 1/24, 1/6, 1/2, 1)), |u| <= 1: bring the state near rest at the origin.
kind: affine
name: chain-5
description: Bring an integrator chain of order 5 near rest at the origin
system:
  A: [[1, 1, 0.5, 0.16666666666666666, 0.041666666666666664], [0, 1, 1, 0.5, 0.16666666666666666], [0, 0, 1, 1, 0.5], [0, 0, 0, 1, 1], [0, 0, 0, 0, 1]]
  B: [[0.008333333333333333], [0.041666666666666664], [0.16666666666666666], [0.5], [1]]
  c: [0, 0, 0, 0, 0]
controls: {lower: [-1], upper: [1]}
domain: {lower: [-5, -5, -5, -5, -5], upper: [5, 5, 5, 5, 5]}
goal:
  - {lower: [-0.5, -0.5, -0.5, -0.5, -0.5], upper: [0.5, 0.5, 0.5, 0.5, 0.5]}
obstacles: []
max_steps: 2
state_names: [p, v, a, j, s]
control_names: [c]
start: [0.5, 0.5, 0.5, 0.5, 0.5]
