# The 1,000-evaluation sweep whose wall time docs/sweeps.md reports: a Latin hypercube of 100
# points over the hit, torque and vibration weights and the torque barrier's weight α, on the 10
# built-in tasks, tloc (the thesis' four iterations) open loop in the nominal plant.
#   doggy sweep --config experiments/sweeps/thousand.yaml --db thousand.sqlite
design:
  type: latin-hypercube
  n: 100
  seed: 1
parameters:
  - name: w_p
    range: [1.0e5, 1.0e8]
    scale: log
  - name: w_u
    range: [1.0e-4, 1.0e-1]
    scale: log
  - name: w_vib
    range: [1.0, 500.0]
    scale: log
  - name: alpha
    range: [10.0, 5000.0]
    scale: log
tasks: [default]
plants: [nominal]
solvers: [tloc]
