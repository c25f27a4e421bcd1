# Issue 20: Fig. 3 on HandReach at its laptop budget (the paper's shape for 10 epochs, about 32 core-min
# a trial). Written before its first look; python -m cher_sweep.decide refuses it once edited.
# The checks are analysis.claims' Fig. 3 claim. HEREBP is not in it: HEREBP vs HER at 5 seeds per arm can
# never be shown alike (no CI fits (0.29, 0.71) at 5 vs 5), so it would only hold the verdict open; its
# curves for the figure come from search_spaces/handreach_herebp.yaml --seeds 0,1,2,3,4.
name: fig3_handreach
claim: Fig. 3
text: CHER > HER > DDPG on the hand tasks (HandReach here)
alpha: 0.05
measures: [auc, final]
seeds: {start: 0, count: 20}
arms:
  cher:
    spec: search_spaces/handreach_cher.yaml
    existing:
      - {data: reports/partial/handreach, seeds: [0]}
      - {data: reports/data/handreach_cher, seeds: [1, 2, 3, 4]}   # the lead's run of seeds 1-4, exported there
  her:
    spec: search_spaces/handreach_her.yaml
    existing:
      - {data: reports/data/handreach_calibration, seeds: [0, 1, 2, 3, 4]}
  ddpg:
    spec: search_spaces/handreach_ddpg.yaml
    existing:
      - {data: reports/partial/handreach, seeds: [0]}   # stopped at epoch 5 of 10: not finished, trained again
checks:
  - {x: cher, y: her, expect: ">", seeds_per_look: 5, max_looks: 4}
  - {x: her, y: ddpg, expect: ">", seeds_per_look: 5, max_looks: 1}
