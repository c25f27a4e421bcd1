name: fetchreach_cher
description: >
  Fig. 2a / Fig. 5 on FetchReach: DDPG+CHER with its curriculum (lambda0 = 1), as in fetchreach.yaml (without its selection snapshots).
  One configuration at the calibrated laptop budget (reports/budgets.md), for a plan of
  python -m cher_sweep.decide (reports/plans/), which adds its seeds a look at a time. About 40 s
  per trial.
scale: laptop
base:
  env: FetchReach-v4
  method: cher

seeds: 5
