name: handreach_cher
description: >
  Fig. 3 on HandReach, CHER's arm alone (lambda0 = 1), at the calibrated budget of
  search_spaces/handreach.yaml: the paper's shape (20 virtual workers x 2 rollouts, 50 cycles of
  40 batches of 64 per worker, 200 test episodes per epoch) for 10 epochs. Run with --seeds to add
  CHER seeds to the Fig. 3 comparison one look at a time (issue 20); runs are deterministic, so its
  seed s repeats seed s of handreach.yaml. About 32 core-min per trial.
scale: paper
base:
  env: HandReach-v3
  method: cher
  epochs: 10
seeds: 5
