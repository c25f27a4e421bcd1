name: fetchreach_b5_graph_k7
description: >
  B5 on FetchReach (docs/faithfulness.md): the authors' CHER with one switch to the paper's equations,
  a K = 7 graph for Eq. 5 (B5.2), as in fetchreach_cher_variants.yaml. One configuration at the calibrated laptop budget, for
  the plan reports/plans/b5_fetchreach.yaml of python -m analysis.decide. About 40 s per trial.
scale: laptop
base:
  env: FetchReach-v4
  method: cher
  cher:
    graph_k: 7
seeds: 5
