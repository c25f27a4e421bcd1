# Issue 20: Fig. 4 on FetchReach at the laptop budget, on fresh seeds (the committed sweeps use seeds
# 0-19). Written before its first look; python -m cher_sweep.decide refuses it once edited.
name: fig4_fetchreach
claim: Fig. 4
text: λ0 = 0 degrades performance, and too large a λ0 (10) does not help
alpha: 0.05
measures: [auc, final]
seeds: {start: 2000, count: 60}
arms:
  lambda0_1: {spec: search_spaces/fetchreach_cher.yaml}
  lambda0_0: {spec: search_spaces/fetchreach_cher_lambda0_0.yaml}
  lambda0_10: {spec: search_spaces/fetchreach_cher_lambda0_10.yaml}
checks:
  - {x: lambda0_1, y: lambda0_0, expect: ">", seeds_per_look: 20, max_looks: 3}
  - {x: lambda0_10, y: lambda0_1, expect: "≤", seeds_per_look: 20, max_looks: 3}
