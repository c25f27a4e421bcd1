name: fetchreach_her
description: >
  Fig. 2a / Fig. 4 / Fig. 5 on FetchReach: DDPG+HER, as in fetchreach.yaml (without its selection snapshots).
  One configuration at the calibrated laptop budget (reports/budgets.md), for a plan of
  python -m cher_sweep.decide (reports/plans/), which adds its seeds a look at a time. About 40 s
  per trial.
scale: laptop
base:
  env: FetchReach-v4
  method: her

seeds: 5
