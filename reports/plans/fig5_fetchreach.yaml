# Issue 20: Fig. 5 on FetchReach at the laptop budget, on fresh seeds (the committed sweeps use seeds
# 0-19): the curriculum against the ends of the fixed-λ range. Written before its first look;
# python -m cher_sweep.decide refuses it once edited.
name: fig5_fetchreach
claim: Fig. 5
text: some fixed λ is worse than the curriculum (λ = 0 and λ = ∞, the ends of the range)
alpha: 0.05
measures: [auc, final]
combine: any   # as analysis.claims states Fig. 5: one fixed λ worse is enough, none better
seeds: {start: 3000, count: 60}
arms:
  curriculum: {spec: search_spaces/fetchreach_cher.yaml}
  fixed_0: {spec: search_spaces/fetchreach_cher_fixed_0.yaml}
  fixed_inf: {spec: search_spaces/fetchreach_cher_fixed_inf.yaml}
checks:
  - {x: curriculum, y: fixed_0, expect: ">", seeds_per_look: 20, max_looks: 3}
  - {x: curriculum, y: fixed_inf, expect: ">", seeds_per_look: 20, max_looks: 3}
