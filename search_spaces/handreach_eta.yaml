name: handreach_eta
description: >
  lambda's pace on HandReach (not in the paper's figures): growth over an epoch
  (cher.lambda_growth_per_epoch) of 1, 1.0207, 1.2274 (the authors' eta = 1e-4 at 2 050 sampler calls
  per epoch), 7.752 and 7.153e8, lambda0 = 1, against HER (once per seed), 5 seeds (6 x 5 = 30
  trials), at laptop scale (the paper's shape for 10 epochs on HandReach; reports/budgets.md). About
  32 core-min per trial; --dry-run prices it.
scale: laptop
base:
  env: HandReach-v3
grid:
  - {method: [cher], cher.lambda_growth_per_epoch: [1.0, 1.0207, 1.2274, 7.752, 7.153e8]}
  - {method: [her]}                   # the reference, once per seed
seeds: 5
