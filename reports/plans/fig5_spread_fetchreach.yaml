# Issue 27 part 2: Fig. 5's "a fixed λ varies in performance" on FetchReach, over all five fixed λ the
# sweep fetchreach_fixed_lambda ran (0, 0.1, 1, 10, ∞), paired by seed. Written and committed before any of
# its seeds trained; python -m cher_sweep.decide refuses it once edited.
#
# - Seeds 5000-5029: no committed run uses them (fig2a 1000-1099, fig4 2000-2059, fig5 3000-3059, the
#   sweeps 0-19, HandReach 100-114).
# - One spread check: Friedman's test over the five arms with the seeds as blocks (each seed shares its
#   weights, resets and test goals across the arms), its p as z = Φ⁻¹(1 − p/2) against O'Brien-Fleming-type
#   boundaries at t = pairs / 30. Its effect: the range of the five arms' medians (success-rate units),
#   Kendall's W, and the best and worst arm by mean rank.
# - Design: on the committed sweep (seeds 0-9), Kendall's W was 0.32 on AUC (Friedman p 0.011) and 0.23 on
#   final success (p 0.061); a fixed design of 80 % power needs 10 seeds on AUC at α 0.05 and 14 on final
#   success at 0.025 (analysis.paired.spread_seeds_needed, a bootstrap of those seed blocks). Looks of 10
#   seeds, at most 3, so a look 2 of 20 has room for final success under Holm.
# - The family: the claim below, one check × two measures (AUC, final), Holm with α recycled at α 0.05.
#   Supported when separated; otherwise "cannot tell" at look 3. There is no futility stop.
# - Worst case: 5 arms × 30 seeds = 150 trials, about 60 core-min (0.4 core-min a trial, from --dry-run).
name: fig5_spread_fetchreach
text: Fig. 5's spread on FetchReach at its laptop budget, all five fixed λ, on fresh seeds, paired by seed
pairing: seed
alpha: 0.05
measures: [auc, final]
seeds: {start: 5000, count: 30}
arms:
  fixed_0: {spec: search_spaces/fetchreach_cher_fixed_0.yaml}
  fixed_0_1: {spec: search_spaces/fetchreach_cher_fixed_0_1.yaml}
  fixed_1: {spec: search_spaces/fetchreach_cher_fixed_1.yaml}
  fixed_10: {spec: search_spaces/fetchreach_cher_fixed_10.yaml}
  fixed_inf: {spec: search_spaces/fetchreach_cher_fixed_inf.yaml}
checks:
  fixed_lambda_spread: {expect: spread, arms: [fixed_0, fixed_0_1, fixed_1, fixed_10, fixed_inf],
                        pairs_per_look: 10, max_looks: 3}
claims:
  # Fig. 5's other part, "some fixed λ is worse than the curriculum", stays with fig5_fetchreach.
  Fig. 5: {text: "a fixed λ varies in performance (λ = 0, 0.1, 1, 10, ∞)", rule: fixed_lambda_spread}
