name: fixed_lambda
description: >
  Fig. 5: DDPG+CHER with lambda held fixed (no curriculum) at {0, 0.1, 1, 10, inf} on the four
  hand tasks, 5 seeds (100 trials); inf ranks by proximity only (ALGORITHM.md B5.11).
  Laptop scale: about 1-2 min per trial, about 2 h on this 2-core machine.
scale: laptop
base:
  method: cher
  cher.lambda_schedule: fixed
grid:
  env: [HandReach-v3, HandManipulateBlockRotateXYZ-v1, HandManipulateEggFull-v1, HandManipulatePenRotate-v1]
  cher.fixed_lambda: [0, 0.1, 1, 10, inf]
seeds: 5
