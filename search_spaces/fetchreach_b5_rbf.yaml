name: fetchreach_b5_rbf
description: >
  B5 on FetchReach (docs/faithfulness.md): the authors' CHER with one switch to the paper's equations,
  RBF proximity to the desired goal (Eq. 4, B5.1), with the graph's bandwidth, as in fetchreach_cher_variants.yaml. One configuration at the calibrated laptop budget, for
  the plan reports/plans/b5_fetchreach.yaml of python -m analysis.decide. About 40 s per trial.
scale: laptop
base:
  env: FetchReach-v4
  method: cher
  cher:
    proximity: rbf_to_desired
seeds: 5
