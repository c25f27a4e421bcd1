name: fixed_lambda
description: >
  Fig. 5: DDPG+CHER with lambda held fixed (no curriculum) at {0, 0.1, 1, 10, inf} on the four
  hand tasks, against HER and the curriculum CHER (Fig. 3's settings), each once per env and seed,
  5 seeds (4 x (5 + 2) x 5 = 140 trials); inf ranks by proximity only (docs/algorithm.md B5.11).
  Paper scale, for a cluster (about 900 core-hours by --dry-run): Block, Egg and Pen learn at no budget
  this machine can run, so the spec never starts them below paper scale by default; on a laptop,
  handreach_fixed_lambda.yaml runs the HandReach part (`make ablation ENVS=hand`).
scale: paper
grid:
  - {env: &envs [HandReach-v3, HandManipulateBlockRotateXYZ-v1, HandManipulateEggFull-v1, HandManipulatePenRotate-v1],
     method: [cher], cher.lambda_schedule: [fixed], cher.fixed_lambda: [0, 0.1, 1, 10, inf]}
  - {env: *envs, method: [her, cher]}  # the references: HER, and CHER with its curriculum
seeds: 5
