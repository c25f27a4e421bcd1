name: optuna
description: >
  Optuna TPE over CHER's lambda0 and lambda's growth per epoch on HandReach-v3 at a small budget
  (laptop scale: 2 workers, 10 epochs x 10 cycles). Each suggestion trains 3 seeds in lockstep
  inside one trial; the objective and ASHA's pruning use the seed median of test/success_auc (the
  running mean of test success over epochs, so learning sooner counts). No laptop budget is known
  to make HandReach learn (README "Budgets that learn"): run it at a larger scale for an answer.
  12 suggestions x 3 seeds: about 3 min per unpruned trial, at most about 20 min on this
  2-core machine (ASHA stops the weaker ones after 2, 4 and 8 epochs).
scale: laptop
base:
  env: HandReach-v3
  method: cher
seeds: [0, 1, 2]
search:
  algorithm: optuna
  metric: test/success_auc            # mean test success over the epochs so far: rewards learning sooner
  mode: max
  num_samples: 12
  seeds_per_trial: 3
  pruner: asha
  grace_period: 2
  reduction_factor: 2
  seed: 0
  space:
    cher.lambda0: {type: loguniform, low: 0.01, high: 10}
    cher.lambda_growth_per_epoch: {type: loguniform, low: 1.0, high: 1000.0}   # λ's growth over an epoch
