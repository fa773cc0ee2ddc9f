# The tiny sweep the tests and CI run (docs/sweeps.md): a 2 x 2 grid of the hit-position weight
# w_p and the torque weight w_u on two built-in tasks, tloc open loop in the nominal plant:
# 8 evaluations, about a second on two cores.
design:
  type: grid
parameters:
  - name: w_p
    values: [1.0e6, 1.0e7]
  - name: w_u
    values: [1.0e-3, 1.0e-2]
tasks: [tiny-tasks.csv]
plants: [nominal]
solvers: [tloc]
