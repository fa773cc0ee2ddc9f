# An example sweep (docs/sweeps.md describes every key): 40 Latin-hypercube points over the
# weights the thesis found hardest to choose — the hit weight w_p (w_v follows it only if swept
# too), the torque weight w_u, the torque barrier α and its shape, the joint barrier's steepness
# γ_x, the command damping δ and the TLOC iteration count — on the 10 built-in tasks, in the
# nominal plant and with the flexible bearing, tloc open loop (Pseudo Code 2): 800 evaluations.
#   doggy sweep --config experiments/sweeps/example.yaml --db example.sqlite
#   doggy sweep report --db example.sqlite --out example-report
design:
  type: latin-hypercube   # grid | random | latin-hypercube
  n: 40                   # points (random, latin-hypercube)
  seed: 1
parameters:
  - name: w_p             # hit position weight (1/m²)
    range: [1.0e5, 1.0e8]
    scale: log
  - name: w_u             # torque weight (1/(N m)²)
    range: [1.0e-4, 1.0e-1]
    scale: log
  - name: alpha           # torque barrier weight α
    range: [10.0, 5000.0]
    scale: log
  - name: torque_barrier_shape
    values: [power, cosh]
  - name: gamma_x         # joint barrier steepness γ_x
    range: [2.0, 12.0]
  - name: delta           # command damping δ (1/(N m)²)
    range: [0.01, 10.0]
    scale: log
  - name: iterations      # tloc's fixed number of full steps (thesis: 4)
    range: [2, 8]
tasks: [default]          # task-set files relative to this file, or default (experiments/tasks/default.csv)
plants: [nominal, bearing]
solvers: [tloc]
mode: open-loop           # or mpc (Pseudo Code 1)
repeats: 1
