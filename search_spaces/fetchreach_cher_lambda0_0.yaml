name: fetchreach_cher_lambda0_0
description: >
  Fig. 4 on FetchReach: DDPG+CHER with lambda0 = 0, as in fetchreach_lambda0.yaml.
  One configuration at the calibrated laptop budget (reports/budgets.md), for a plan of
  python -m cher_sweep.decide (reports/plans/), which adds its seeds a look at a time. About 40 s
  per trial.
scale: laptop
base:
  env: FetchReach-v4
  method: cher
  cher:
    lambda0: 0
seeds: 5
