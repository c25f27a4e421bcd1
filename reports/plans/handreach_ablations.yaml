# Issue 27: the paper's HandReach claims on fresh seeds, one paired program. Written and committed before
# any of its seeds trained; python -m cher_sweep.decide refuses it once edited.
#
# - Seeds 100-114: no committed run uses them (the Fig. 3 plan and the calibration used 0-19), so this is
#   a confirmation of fig3_handreach on seeds nobody has seen, and Fig. 4 / Fig. 5 where they learn.
# - Paired (pairing: seed): arms that share a seed share weights, resets and test goals, so a check tests
#   the complete pairs: the Wilcoxon signed-rank test on X - Y per seed (zeros by Pratt), its z per look
#   against O'Brien-Fleming-type alpha-spending boundaries at t = pairs / max pairs. A seed one arm lacks
#   is trained, never dropped. The effect reported: the Hodges-Lehmann median of X - Y, in success-rate
#   units, with its repeated CI at the level in force, beside the share of seeds at which X beats Y.
# - Families: each claim below is one Holm family (alpha recycled) over its checks x measures, at its own
#   alpha; the level in force for a hypothesis is alpha over the family's hypotheses not yet rejected, and
#   a "≤" check's hypothesis is rejected (supported) when its repeated CI's upper end is under the margin.
#   The check curriculum > fixed λ = 0 (λ0 = 0 is that configuration) is one test on one set of runs,
#   counted in Fig. 4's family and in Fig. 5's.
# - A check stops when it is separated (either direction), when a "≤" check's repeated CI of X - Y lies
#   under its margin, or at its last look. There is no futility stop: at 3 looks it saves little.
# - Outcomes: ">": supported when separated with X better, contradicted when separated with Y better, else
#   "not separated" with the CI of X - Y (a gain above its upper end is ruled out). "≤": supported when the
#   CI's upper end is under the margin, contradicted when separated with X better, else cannot tell. "≠":
#   supported when separated either way, else cannot tell. A claim's rule combines its checks as
#   analysis.claims does (all / any, three-valued; a check holds only on every measure), and the claim
#   says which of its parts this plan decided.
# - An arm stops training once every check that uses it has stopped. Worst case: 5 arms x 15 seeds = 75
#   trials, about 44 core-hours.
name: handreach_ablations
text: Fig. 3, Fig. 4 and Fig. 5 on HandReach at its laptop budget, on fresh seeds, paired by seed
pairing: seed
alpha: 0.05   # per claim
measures: [auc, final]
seeds: {start: 100, count: 15}
arms:
  cher: {spec: search_spaces/handreach_cher.yaml}             # the authors' defaults: the curriculum, λ0 = 1
  her: {spec: search_spaces/handreach_her.yaml}
  fixed_0: {spec: search_spaces/handreach_cher_fixed_0.yaml}   # fixed λ = 0, the same configuration as λ0 = 0
  lambda0_10: {spec: search_spaces/handreach_cher_lambda0_10.yaml}
  fixed_inf: {spec: search_spaces/handreach_cher_fixed_inf.yaml}
checks:
  cher_vs_her: {x: cher, y: her, expect: ">", pairs_per_look: 5, max_looks: 3}
  cher_vs_fixed_0: {x: cher, y: fixed_0, expect: ">", pairs_per_look: 5, max_looks: 3}
  lambda0_10_vs_cher: {x: lambda0_10, y: cher, expect: "≤", margin: {auc: 0.05, final: 0.10},
                       pairs_per_look: 5, max_looks: 3}
  cher_vs_fixed_inf: {x: cher, y: fixed_inf, expect: ">", pairs_per_look: 5, max_looks: 3}
  fixed_0_vs_fixed_inf: {x: fixed_0, y: fixed_inf, expect: "≠", pairs_per_look: 5, max_looks: 3}
claims:
  # The HER > DDPG part of Fig. 3 stays with fig3_handreach (decided at its look 1); this plan confirms CHER > HER.
  Fig. 3: {text: "CHER > HER on the hand tasks (HandReach, fresh seeds)", rule: cher_vs_her}
  # Fig. 4's λ0 = 0 arm is fixed λ = 0. The margin of "λ0 = 10 does not help": final success is one epoch of
  # 200 test episodes (a binomial sd of ≈ 0.035 a run), so its margin is twice the AUC's.
  Fig. 4: {text: "λ0 = 0 degrades performance, and too large a λ0 (10) does not help",
           rule: {all: [cher_vs_fixed_0, lambda0_10_vs_cher]}}
  # "varies" (the two ends of the fixed-λ range differ) AND "some fixed λ is worse than the curriculum"
  # (any of the two ends), as analysis.claims states Fig. 5 with the fixed λ at its ends only.
  Fig. 5: {text: "a fixed λ varies in performance, and some fixed λ is worse than the curriculum",
           rule: {all: [fixed_0_vs_fixed_inf, {any: [cher_vs_fixed_0, cher_vs_fixed_inf]}]}}
