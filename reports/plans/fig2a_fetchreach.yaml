# Issue 20: Fig. 2a's speed claim on FetchReach at the laptop budget, on fresh seeds (the committed sweeps
# use seeds 0-19). Written before its first look; python -m cher_sweep.decide refuses it once edited.
name: fig2a_fetchreach
claim: Fig. 2a
text: CHER learns faster than HER (AUC of the test success curve)
alpha: 0.05
measures: [auc]
seeds: {start: 1000, count: 100}
arms:
  cher: {spec: search_spaces/fetchreach_cher.yaml}
  her: {spec: search_spaces/fetchreach_her.yaml}
checks:
  - {x: cher, y: her, expect: ">", seeds_per_look: 20, max_looks: 5}
