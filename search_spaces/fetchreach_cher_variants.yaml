name: fetchreach_cher_variants
description: >
  The authors' code against the paper's equations (docs/algorithm.md B5) on FetchReach, where the
  calibrated laptop budget learns (reports/budgets.md): one switch at a time from the
  authors' variant, then all of them (cher.variant = paper): coverage quirk off, self-coverage, a
  K = 7 graph, RBF proximity to the desired goal (with the graph's bandwidth, then with one fitted
  to goal-to-desired distances), every candidate relabelled (Alg. 2), the per-episode and the
  no-reset per-call lambda schedules, plain-HER normaliser samples. lambda0 = 1, 5 seeds:
  11 variants x 5 seeds = 55 trials, about 40 s each, about 20 min on this 2-core machine.
scale: laptop
base:
  env: FetchReach-v4
  method: cher
grid:
  - {cher.variant: [authors, paper]}
  - {cher.coverage_quirk: [false]}
  - {cher.self_similarity: [true]}
  - {cher.graph_k: [7]}
  - {cher.proximity: [rbf_to_desired]}
  - {cher.proximity: [rbf_to_desired], cher.proximity_bandwidth: [to_desired]}
  - {cher.relabel_all: [true]}
  - {cher.lambda_schedule: [per_episode, per_call]}
  - {cher.select_normalizer: [false]}
seeds: 5
