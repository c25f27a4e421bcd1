name: lambda0
description: >
  Fig. 4: DDPG+CHER with initial proximity weights lambda0 in {0, 0.01, 0.1, 1, 10} on the four
  hand tasks, against HER (trained once per env and seed), 5 seeds (4 x (5 + 1) x 5 = 120 trials;
  the paper's values appear only in its plots, so these are log-spaced around its default 1). The
  grid overrides Block's preset lambda0 = 0. lambda grows by the authors' factor per epoch at every
  scale (cher.eta_form: per_epoch). At laptop scale HandReach runs the paper's shape for 10 epochs, where HER learns (median 0.28 over 5 seeds, floor 0.10; reports/budgets.md), about 32 core-min per trial; Block, Egg and Pen keep 2 workers x 10 epochs x 10 cycles, about 2 min per trial, where no budget that fits this machine is known to make them learn, so expect the analysis to say it cannot compare them there.
  About 22 core-hours by --dry-run (11 h on 2 cores; 30 HandReach trials are most of it); paper scale about 700 core-hours (--dry-run).
scale: laptop
grid:
  - {env: &envs [HandReach-v3, HandManipulateBlockRotateXYZ-v1, HandManipulateEggFull-v1, HandManipulatePenRotate-v1],
     method: [cher], cher.lambda0: [0, 0.01, 0.1, 1, 10]}
  - {env: *envs, method: [her]}       # the reference, once per env and seed
seeds: 5
