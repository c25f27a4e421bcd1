name: fetchreach_b5_relabel_all
description: >
  B5 on FetchReach (docs/faithfulness.md): the authors' CHER with one switch to the paper's equations,
  every candidate relabelled before selection (Alg. 2, B5.7), as in fetchreach_cher_variants.yaml. One configuration at the calibrated laptop budget, for
  the plan reports/plans/b5_fetchreach.yaml of python -m analysis.decide. About 40 s per trial.
scale: laptop
base:
  env: FetchReach-v4
  method: cher
  cher:
    relabel_all: true
seeds: 5
