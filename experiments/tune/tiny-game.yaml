# The tests' game tuning (tests/unit/test_tune_command.cpp): COBYLA over w_p alone, 2 objective
# evaluations, each a game of 3 throws (seed 3); judged on 3 other throws (seed 4).
parameters:
  - name: w_p
    range: [1.0e5, 1.0e8]
    scale: log
evaluation: game
game:
  throws: 3
  seed: 3
  held_out_seed: 4
plants: [nominal]
solvers: [tloc]
tuning:
  algorithm: cobyla
  max_evaluations: 2
