# A discrete-time double integrator (time step 1): position p and velocity v driven by a
# bounded acceleration a, q+ = A q + B u with q = (p, v) and u = a.  The task is to bring
# the state near rest at the origin without ever reaching p <= -3 (a cliff on the left).
kind: affine
name: double-integrator
description: Bring a double integrator to rest near the origin without falling off the cliff at p = -3
system:
  A: [[1, 1], [0, 1]]
  B: [[0.5], [1]]
  c: [0, 0]
controls: {lower: [-1], upper: [1]}                  # |a| <= 1
domain: {lower: [-5, -2], upper: [5, 2]}            # |p| <= 5, |v| <= 2
goal:
  - {lower: [-0.5, -0.5], upper: [0.5, 0.5]}
obstacles:
  - {A: [[1, 0]], b: [-3]}                           # p <= -3
max_steps: 10
state_names: [p, v]
control_names: [a]
units: [m, m/s]
start: [4.0, 0.0]
