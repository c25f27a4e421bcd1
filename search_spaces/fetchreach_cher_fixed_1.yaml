name: fetchreach_cher_fixed_1
description: >
  Fig. 5 on FetchReach: DDPG+CHER with lambda fixed at 1, as in fetchreach_fixed_lambda.yaml.
  One configuration at the calibrated laptop budget (reports/budgets.md), for a plan of
  python -m analysis.decide (reports/plans/), which adds its seeds a look at a time. About 40 s
  per trial.
scale: laptop
base:
  env: FetchReach-v4
  method: cher
  cher:
    lambda_schedule: fixed
    fixed_lambda: 1
seeds: 5
