# doggy tune's example (docs/tuning.md): BOBYQA over five of the cost weights, from the shipped
# batting config (problems/batting.yaml, the thesis-style weights), on the built-in 10 tasks,
# judged on 20 held-out tasks (experiments/tasks/held-out.csv: doggy tasks generate --n 20
# --seed 2), tloc open loop in the nominal plant. 40 evaluations of 10 runs: about a minute on
# two cores.
parameters:
  - name: w_p
    range: [1.0e5, 1.0e9]
    scale: log
  - name: w_v
    range: [1.0e4, 1.0e8]
    scale: log
  - name: w_u
    range: [1.0e-5, 1.0e-1]
    scale: log
  - name: alpha
    range: [1.0, 1.0e4]
    scale: log
  - name: delta
    range: [1.0e-2, 1.0e2]
    scale: log
tasks: [default]
held_out: [../tasks/held-out.csv]
plants: [nominal]
solvers: [tloc]
tuning:
  algorithm: bobyqa
  max_evaluations: 40
