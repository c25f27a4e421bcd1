name: handreach_lambda0
description: >
  Fig. 4 on HandReach, the one hand task that learns at a budget this machine can run: DDPG+CHER with
  lambda0 in {0, 0.01, 0.1, 1, 10} against HER (once per seed), 5 seeds (6 x 5 = 30 trials), at laptop
  scale, which on HandReach is the paper's shape for 10 epochs (HER's median 0.28 over 5 seeds, floor
  0.10; reports/budgets.md). About 32 core-min per trial; --dry-run prices it.
  `make ablation ENVS=hand` runs it with handreach_fixed_lambda and handreach_eta.
scale: laptop
base:
  env: HandReach-v3
grid:
  - {method: [cher], cher.lambda0: [0, 0.01, 0.1, 1, 10]}
  - {method: [her]}                   # the reference, once per seed
seeds: 5
