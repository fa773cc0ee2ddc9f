# doggy tune on the ball game (docs/tuning.md, "Tuning on the game"): Nelder-Mead over the hit
# weights w_p and w_v and the torque weight w_u, from the shipped batting config
# (problems/batting.yaml), each objective evaluation a game of the same 40 training throws
# (seed 1) as `doggy play --perception model` plays it; the result judged on 40 other throws
# (seed 2). The objective: a percent of missed reachable throws and a centimetre of median
# landing error each cost 1, a diverged throw in a hundred 10 (tune_config.hpp).
parameters:
  - name: w_p
    range: [1.0e5, 1.0e9]
    scale: log
  - name: w_v
    range: [1.0e3, 1.0e7]
    scale: log
  - name: w_u
    range: [1.0e-5, 1.0e-1]
    scale: log
evaluation: game
game:
  throws: 40
  seed: 1
  held_out_seed: 2
plants: [nominal]
solvers: [tloc]
tuning:
  algorithm: nelder-mead
  max_evaluations: 12
