name: fetchreach_b5_rbf_fitted
description: >
  B5 on FetchReach (docs/faithfulness.md): the authors' CHER with one switch to the paper's equations,
  RBF proximity to the desired goal (Eq. 4, B5.1), with a bandwidth fitted to goal-to-desired distances, as in fetchreach_cher_variants.yaml. One configuration at the calibrated laptop budget, for
  the plan reports/plans/b5_fetchreach.yaml of python -m analysis.decide. About 40 s per trial.
scale: laptop
base:
  env: FetchReach-v4
  method: cher
  cher:
    proximity: rbf_to_desired
    proximity_bandwidth: to_desired
seeds: 5
