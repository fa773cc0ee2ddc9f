# A game sweep (docs/sweeps.md, "A game as the evaluation"): 10 Latin-hypercube points over the
# hit weights w_p and w_v and the torque weight w_u, each playing the same 50 random throws of
# the ball game as `doggy play --perception model` plays them (seed 1, the plain scene; docs/game.md),
# tloc in the nominal plant: 10 games. The metrics are the game's figures: hit rate, landing
# error, divergences, solve times.
#   doggy sweep --config experiments/sweeps/game.yaml --db game.sqlite
#   doggy sweep report --db game.sqlite --out game-report
design:
  type: latin-hypercube
  n: 10
  seed: 1
parameters:
  - name: w_p             # hit position weight (1/m²)
    range: [1.0e5, 1.0e8]
    scale: log
  - name: w_v             # hit velocity weight (s²/m²): the rebound's direction and speed
    range: [1.0e4, 1.0e7]
    scale: log
  - name: w_u             # torque weight (1/(N m)²)
    range: [1.0e-4, 1.0e-1]
    scale: log
evaluation: game
game:
  throws: 50
  seed: 1
  scene: plain
plants: [nominal]
solvers: [tloc]
