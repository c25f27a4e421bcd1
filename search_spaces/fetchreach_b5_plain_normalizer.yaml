name: fetchreach_b5_plain_normalizer
description: >
  B5 on FetchReach (docs/faithfulness.md): the authors' CHER with one switch to the paper's equations,
  plain-HER normaliser samples, no selection for them (B5.8), as in fetchreach_cher_variants.yaml. One configuration at the calibrated laptop budget, for
  the plan reports/plans/b5_fetchreach.yaml of python -m analysis.decide. About 40 s per trial.
scale: laptop
base:
  env: FetchReach-v4
  method: cher
  cher:
    select_normalizer: false
seeds: 5
