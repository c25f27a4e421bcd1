name: handreach
description: >
  Fig. 3 on HandReach at the paper's shape (20 workers x 2 rollouts, 50 cycles of 40 batches of
  64 per worker, 200 test episodes per epoch) for 15 epochs instead of 50: HER, CHER (lambda0 = 1),
  HEREBP and DDPG, 5 seeds (20 trials). Not yet calibrated over 5 seeds: one HER seed
  (python -m cher_sweep.train --env HandReach-v3 --method her --scale paper --epochs 6) had test
  success 0.00, 0.08, 0.11, 0.09, 0.12, 0.08 at epochs 1-6 (reports/handreach_probe.txt); CHER seed 0 scores the same on the
  same test goals at epochs 1-3, so that is not yet learning. An epoch costs about 3 core-min (2 000 updates of a 1 280-row batch dominate), so about
  45 core-min per trial, 1.5 core-hours by --dry-run under load; run it on a cluster, or one
  method at a time (--set method=her) here.
scale: paper
base:
  env: HandReach-v3
  epochs: 15
grid:
  method: [her, cher, herebp, ddpg]
seeds: 5
