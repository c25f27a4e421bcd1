name: fetchreach_fixed_lambda
description: >
  Fig. 5 on FetchReach: DDPG+CHER with lambda fixed at {0, 0.1, 1, 10, inf} against HER and the
  curriculum CHER (once per seed each), 5 seeds (7 x 5 = 35 trials), at the calibrated laptop
  budget (reports/budgets.md). About 40 s per trial, about 12 min on this 2-core machine.
scale: laptop
base:
  env: FetchReach-v4
grid:
  - {method: [cher], cher.lambda_schedule: [fixed], cher.fixed_lambda: [0, 0.1, 1, 10, inf]}
  - {method: [her, cher]}             # the references: HER, and CHER with its curriculum
seeds: 5
