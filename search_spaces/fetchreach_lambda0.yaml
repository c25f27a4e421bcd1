name: fetchreach_lambda0
description: >
  Fig. 4 on FetchReach, where a laptop budget learns: DDPG+CHER with lambda0 in
  {0, 0.01, 0.1, 1, 10} against HER (once per seed), 5 seeds (6 x 5 = 30 trials). The laptop
  budget is the calibrated one (reports/budgets.md), where HER is still short of 1.0, so
  faster learning shows in final success and AUC. About 40 s per trial, about 10 min on this
  2-core machine.
scale: laptop
base:
  env: FetchReach-v4
grid:
  - {method: [cher], cher.lambda0: [0, 0.01, 0.1, 1, 10]}
  - {method: [her]}                   # the reference, once per seed
seeds: 5
