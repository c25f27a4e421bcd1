name: handreach_ddpg
description: >
  Fig. 3 on HandReach, DDPG's arm alone, at the calibrated budget of search_spaces/handreach.yaml:
  the paper's shape (20 virtual workers x 2 rollouts, 50 cycles of 40 batches of 64 per worker, 200
  test episodes per epoch) for 10 epochs. One configuration, for reports/plans/fig3_handreach.yaml
  (python -m cher_sweep.decide adds its seeds a look at a time); runs are deterministic, so its seed s
  repeats seed s of handreach.yaml. About 32 core-min per trial.
scale: paper
base:
  env: HandReach-v3
  method: ddpg
  epochs: 10
seeds: 5
