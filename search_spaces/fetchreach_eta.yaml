name: fetchreach_eta
description: >
  lambda's pace on FetchReach: growth over an epoch (cher.lambda_growth_per_epoch) of 1, 1.0207,
  1.2274 (the authors' eta = 1e-4 at 2 050 calls per epoch), 7.752 and 7.153e8 (eta = 0, 1e-5,
  1e-4, 1e-3, 1e-2 per call at paper scale), lambda0 = 1, against HER (once per seed), 5 seeds
  (6 x 5 = 30 trials), at the calibrated laptop budget (reports/budgets.md). About 40 s
  per trial, about 10 min on this 2-core machine.
scale: laptop
base:
  env: FetchReach-v4
grid:
  - {method: [cher], cher.lambda_growth_per_epoch: [1.0, 1.0207, 1.2274, 7.752, 7.153e8]}
  - {method: [her]}                   # the reference, once per seed
seeds: 5
