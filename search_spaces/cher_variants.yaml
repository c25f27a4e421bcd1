name: cher_variants
description: >
  The authors' code against the paper's equations (docs/algorithm.md B5), one switch at a time from
  the authors' variant, then all of them (cher.variant = paper): coverage quirk off, self-coverage,
  a K = 7 graph, RBF proximity to the desired goal (with the graph's bandwidth, then with one
  fitted to goal-to-desired distances), every candidate relabelled (Alg. 2), the per-episode and
  the no-reset per-call lambda schedules, plain-HER normaliser samples. HandReach and Pen
  (lambda0 = 1), 5 seeds: 11 variants x 2 envs x 5 seeds = 110 trials. At laptop scale HandReach runs the paper's shape for 10 epochs, where HER learns (median 0.28 over 5 seeds, floor 0.10; reports/budgets.md), about 32 core-min per trial; Pen keeps 2 workers x 10 epochs x 10 cycles, about 2 min per trial, where no budget that fits this machine is known to make them learn, so expect the analysis to say it cannot compare them there.
  About 33 core-hours by --dry-run (16 h on 2 cores); paper scale about 575 core-hours.
scale: laptop
base:
  method: cher
grid:
  - {env: &envs [HandReach-v3, HandManipulatePenRotate-v1], cher.variant: [authors, paper]}
  - {env: *envs, cher.coverage_quirk: [false]}
  - {env: *envs, cher.self_similarity: [true]}
  - {env: *envs, cher.graph_k: [7]}
  - {env: *envs, cher.proximity: [rbf_to_desired]}
  - {env: *envs, cher.proximity: [rbf_to_desired], cher.proximity_bandwidth: [to_desired]}
  - {env: *envs, cher.relabel_all: [true]}
  - {env: *envs, cher.lambda_schedule: [per_episode, per_call]}
  - {env: *envs, cher.select_normalizer: [false]}
seeds: 5
