name: fetchreach
description: >
  Fig. 2a: DDPG, DDPG+HER, DDPG+HEREBP and DDPG+CHER on FetchReach-v4, 5 seeds (20 trials),
  1 worker x 2 rollouts as in the paper; CHER's selection snapshots for Fig. 2b/c.
  Laptop scale: the calibrated budget (5 epochs x 2 cycles, 100 test episodes per epoch;
  reports/budgets.md), where HER is half-way, so faster learning shows in final success and
  AUC: about 40 s per trial, about 7-10 min on this 2-core machine (two trials at once). Paper
  scale (50 x 50): about 15-20 min per trial, about 5 core-hours (see --dry-run).
scale: laptop
base:
  env: FetchReach-v4
  snapshot_epochs: [1, 5, 10, 25, 50]   # only CHER writes snapshots; epochs past the budget never fire
grid:
  method: [ddpg, her, herebp, cher]
seeds: 5
