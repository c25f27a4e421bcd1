name: lambda0
description: >
  Fig. 4: DDPG+CHER with initial proximity weights lambda0 in {0, 0.01, 0.1, 1, 10} on the four
  hand tasks, 5 seeds (100 trials; the paper's values appear only in its plots, so these are
  log-spaced around its default 1). The grid overrides Block's preset lambda0 = 0.
  Laptop scale: about 1-2 min per trial, about 2 h on this 2-core machine.
scale: laptop
base:
  method: cher
grid:
  env: [HandReach-v3, HandManipulateBlockRotateXYZ-v1, HandManipulateEggFull-v1, HandManipulatePenRotate-v1]
  cher.lambda0: [0, 0.01, 0.1, 1, 10]
seeds: 5
