name: smoke
description: >
  CI smoke test, seconds per trial: the four methods on FetchReach at the smoke budget
  (2 epochs x 2 cycles x 5 batches, 1 test rollout, 1 worker), plus CHER's paper variant,
  with a selection snapshot at epoch 2. About 30 s on this 2-core machine, Ray start included.
scale: smoke
base:
  env: FetchReach-v4
  snapshot_epochs: [2]
grid:
  - method: [ddpg, her, herebp, cher]
  - method: [cher]
    cher.variant: [paper]
seeds: [0]
