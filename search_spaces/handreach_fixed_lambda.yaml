name: handreach_fixed_lambda
description: >
  Fig. 5 on HandReach: DDPG+CHER with lambda fixed at {0, 0.1, 1, 10, inf} against HER and the
  curriculum CHER (once per seed each), 5 seeds (7 x 5 = 35 trials), at laptop scale (the paper's
  shape for 10 epochs on HandReach; reports/budgets.md); inf ranks by proximity only (docs/algorithm.md
  B5.11). About 32 core-min per trial; --dry-run prices it.
scale: laptop
base:
  env: HandReach-v3
grid:
  - {method: [cher], cher.lambda_schedule: [fixed], cher.fixed_lambda: [0, 0.1, 1, 10, inf]}
  - {method: [her, cher]}             # the references: HER, and CHER with its curriculum
seeds: 5
