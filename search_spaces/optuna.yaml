name: optuna
description: >
  Optuna TPE over CHER's lambda0 and lambda's growth per epoch on FetchReach-v4 at the calibrated
  laptop budget, where HER is half-way to 1.0 (reports/budgets.md; HandReach's laptop
  budget learns but costs about 32 core-min per trial, and Block/Egg/Pen's learn nothing, where TPE
  would optimise a flat zero). Each suggestion trains 3
  seeds in lockstep inside one trial; the objective and ASHA's pruning use the seed median of
  test/success_auc (the running mean of test success over epochs, so learning sooner counts).
  12 suggestions x 3 seeds: about 2 min per unpruned trial, at most about 15 min on this 2-core
  machine.
scale: laptop
base:
  env: FetchReach-v4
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
