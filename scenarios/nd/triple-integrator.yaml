# The triple integrator (jerk control), discretized exactly with time step 1:
# q = (p, v, a), q+ = exp(J) q + (1/6, 1/2, 1) u, |u| <= 1.  Bring the state near rest at
# the origin from anywhere in the box |q| <= 5.  B's first entry is 1/6 as Python prints
# it; exact mode reads it as 1/6 (the simplest rational that rounds to that double).
kind: affine
name: triple-integrator
description: Bring a triple integrator near rest at the origin
system:
  A: [[1, 1, 0.5], [0, 1, 1], [0, 0, 1]]
  B: [[0.16666666666666666], [0.5], [1]]
  c: [0, 0, 0]
controls: {lower: [-1], upper: [1]}
domain: {lower: [-5, -5, -5], upper: [5, 5, 5]}
goal:
  - {lower: [-0.5, -0.5, -0.5], upper: [0.5, 0.5, 0.5]}
obstacles: []
max_steps: 10
state_names: [p, v, a]
control_names: [j]
units: [m, m/s, m/s^2]
start: [4.0, 0.0, 0.0]
