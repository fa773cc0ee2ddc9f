# The tests' game sweep (tests/unit/test_sweep_command.cpp): two values of w_p, each playing the
# same 3 throws (seed 3) in the plain scene, tloc in the nominal plant: 2 games.
design:
  type: grid
parameters:
  - name: w_p
    values: [1.0e6, 1.0e7]
evaluation: game
game:
  throws: 3
  seed: 3
plants: [nominal]
solvers: [tloc]
