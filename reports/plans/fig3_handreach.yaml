# Issue 20: Fig. 3 on HandReach at its laptop budget (the paper's shape for 10 epochs, about 32 core-min
# a trial). Written before its first look; python -m cher_sweep.decide refuses it once edited.
name: fig3_handreach
claim: Fig. 3
text: CHER > HER > DDPG on the hand tasks (HandReach here); HEREBP ≈ HER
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
  herebp:
    spec: search_spaces/handreach_herebp.yaml
    existing:
      - {data: reports/partial/handreach, seeds: [0]}
  ddpg:
    spec: search_spaces/handreach_ddpg.yaml
    existing:
      - {data: reports/partial/handreach, seeds: [0]}   # stopped at epoch 5 of 10: not finished, trained again
checks:
  - {x: cher, y: her, expect: ">", seeds_per_look: 5, max_looks: 4}
  - {x: her, y: ddpg, expect: ">", seeds_per_look: 5, max_looks: 1}
  - {x: herebp, y: her, expect: "≈", seeds_per_look: 5, max_looks: 1}
