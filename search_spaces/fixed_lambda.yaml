name: fixed_lambda
description: >
  Fig. 5: DDPG+CHER with lambda held fixed (no curriculum) at {0, 0.1, 1, 10, inf} on the four
  hand tasks, against HER and the curriculum CHER (Fig. 3's settings), each once per env and seed,
  5 seeds (4 x (5 + 2) x 5 = 140 trials); inf ranks by proximity only (ALGORITHM.md B5.11).
  No budget that fits this machine is known to make the hand envs learn (README "Budgets that
  learn"). Laptop scale: about 1-2 min per trial, about 3 h on this 2-core machine; paper scale
  about 900 core-hours (--dry-run).
scale: laptop
grid:
  - {env: &envs [HandReach-v3, HandManipulateBlockRotateXYZ-v1, HandManipulateEggFull-v1, HandManipulatePenRotate-v1],
     method: [cher], cher.lambda_schedule: [fixed], cher.fixed_lambda: [0, 0.1, 1, 10, inf]}
  - {env: *envs, method: [her, cher]}  # the references: HER, and CHER with its curriculum
seeds: 5
