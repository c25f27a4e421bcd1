name: handreach
description: >
  Fig. 3 on HandReach at the calibrated budget: the paper's shape (20 virtual workers x 2 rollouts,
  50 cycles of 40 batches of 64 per worker, 200 test episodes per epoch) for 10 epochs instead of
  50. HER, CHER (lambda0 = 1), HEREBP and DDPG, 5 seeds (20 trials), seed by seed. HER learns from
  about epoch 7 (search_spaces/handreach_calibration.yaml, reports/budgets.md). About
  1 test goal in 10 is the initial pose, met at reset (test/met_at_reset), so 0.10 is the floor.
  About 3 core-min per epoch, 30 per trial, 10 core-hours in all: about 5 h on 2 cores.
scale: paper
base:
  env: HandReach-v3
  epochs: 10
grid:
  method: [cher, herebp, ddpg, her]
seeds: 5
