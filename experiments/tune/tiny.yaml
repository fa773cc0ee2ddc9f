# The tiny tuning the tests run (docs/tuning.md): COBYLA over w_p and w_u on two built-in tasks,
# judged on two others, 6 evaluations: a few seconds.
parameters:
  - name: w_p
    range: [1.0e5, 1.0e8]
    scale: log
  - name: w_u
    range: [1.0e-4, 1.0e-1]
    scale: log
tasks: [../sweeps/tiny-tasks.csv]
held_out: [tiny-held-out.csv]
plants: [nominal]
solvers: [tloc]
tuning:
  algorithm: cobyla
  max_evaluations: 6
