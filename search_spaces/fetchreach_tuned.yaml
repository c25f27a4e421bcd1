name: fetchreach_tuned
description: >
  Issue 27 part 3: the best suggestion of the Optuna search search_spaces/optuna.yaml (12 suggestions ×
  seeds 0-2, TPE, ASHA; its data in reports/data/optuna): CHER with lambda0 = 0.443 and lambda's growth
  139.8 per epoch (the authors' default: lambda0 = 1, 1.227 per epoch), at the calibrated laptop budget,
  for the plan reports/plans/tuned_fetchreach.yaml, which tests it against the defaults on fresh seeds.
  The values are the search's own, to the digit (its heldout.yaml). About 40 s per trial.
scale: laptop
base:
  env: FetchReach-v4
  method: cher
  cher:
    lambda0: 0.44303752452182665
    lambda_growth_per_epoch: 139.81961408994042
seeds: 5
