name: fetchreach
description: >
  Fig. 2a: DDPG, DDPG+HER, DDPG+HEREBP and DDPG+CHER on FetchReach-v4, 5 seeds (20 trials),
  1 worker x 2 rollouts as in the paper; CHER's selection snapshots for Fig. 2b/c.
  Laptop scale (10 epochs x 10 cycles): about 45-60 s per trial, about 10-12 min on this
  2-core machine (two trials at once). Paper scale (50 x 50): about 15-20 min per trial,
  about 6 core-hours (see --dry-run).
scale: laptop
base:
  env: FetchReach-v4
  snapshot_epochs: [1, 5, 10, 25, 50]   # only CHER writes snapshots; epochs past the budget never fire
grid:
  method: [ddpg, her, herebp, cher]
seeds: 5
