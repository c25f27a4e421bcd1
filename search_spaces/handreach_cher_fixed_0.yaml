name: handreach_cher_fixed_0
description: >
  Fig. 4 / Fig. 5 on HandReach: DDPG+CHER with fixed λ = 0 (the same configuration as lambda0 = 0, under any η), at the calibrated budget
  of search_spaces/handreach.yaml (the paper's shape for 10 epochs). One configuration, for
  reports/plans/handreach_ablations.yaml (python -m cher_sweep.decide adds its seeds a look at a
  time). About 35 core-min per trial.
scale: paper
base:
  env: HandReach-v3
  method: cher
  epochs: 10
  cher:
    lambda_schedule: fixed
    fixed_lambda: 0
seeds: 5
