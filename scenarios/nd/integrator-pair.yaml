# Two decoupled double integrators (a point mass in the plane, time step 1):
# q = (x, vx, z, vz), q+ = A q + B u with one bounded acceleration per axis.  Bring the
# mass near rest at the origin without entering the box obstacle 1.5 <= x <= 3,
# -1 <= z <= 1 (a pillar in front of the goal, any velocity).
kind: affine
name: integrator-pair
description: Bring a point mass in the plane to rest at the origin around a box obstacle
system:
  A: [[1, 1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 1], [0, 0, 0, 1]]
  B: [[0.5, 0], [1, 0], [0, 0.5], [0, 1]]
  c: [0, 0, 0, 0]
controls: {lower: [-1, -1], upper: [1, 1]}
domain: {lower: [-5, -2, -5, -2], upper: [5, 2, 5, 2]}
goal:
  - {lower: [-0.5, -0.5, -0.5, -0.5], upper: [0.5, 0.5, 0.5, 0.5]}
obstacles:
  - {lower: [1.5, -2, -1, -2], upper: [3, 2, 1, 2]}
max_steps: 10
state_names: [x, vx, z, vz]
control_names: [ax, az]
units: [m, m/s, m, m/s]
start: [4.5, 0.0, 0.5, 0.0]
