# Issue 27 part 2: B5 on FetchReach. Each switch from the authors' code to the paper's equations alone,
# and the paper variant (all of them), against the authors' CHER, paired by seed: does it perform alike,
# within a margin? Written and committed before any of its seeds trained; python -m cher_sweep.decide
# refuses it once edited.
#
# - Seeds 6000-6039: no committed run uses them (fig2a 1000-1099, fig4 2000-2059, fig5 3000-3059, the
#   Fig. 5 spread 5000-5029, the sweeps 0-19, HandReach 100-114).
# - "≈" checks: d = X − Y per seed, X the switch, Y the authors'; the two one-sided signed-rank tests of d
#   against ±margin as one z (analysis.paired.equivalence_test), against O'Brien-Fleming-type boundaries at
#   t = pairs / 40. Supported when both margins are cleared (the repeated CI of d lies inside ±margin);
#   contradicted when d lies beyond one of them; else "cannot tell" at look 2.
# - AUC only: on the committed sweep (fetchreach_cher_variants, seeds 0-9) the sd of d is 0.03-0.07 on AUC
#   but 0.15-0.29 on final success (one epoch of test episodes), too wide for any useful margin.
# - The margin, 0.05 of AUC in success-rate units, is the one the HandReach plan gives its "≤" check. The
#   authors' median AUC is about 0.13 at this budget, so a smaller one would ask for more seeds than the
#   question is worth.
# - The family: the one claim below, 10 checks, Holm with α recycled at α 0.05, so a first rejection is at
#   0.005. At σ_d 0.065 and d = 0 an equivalence then has, by the normal approximation, ≈ 25 % power
#   at look 1 (20 pairs) and ≈ 95 % by look 2 (40); a switch with |d| near the margin stays "cannot tell". Looks of fewer than 20 pairs can't
#   clear 0.005 at an O'Brien-Fleming boundary with the exact signed-rank p.
# - An arm stops training once its check has stopped; the authors' arm trains while any check is open.
#   Worst case: 11 arms × 40 seeds = 440 trials, about 2.6 core-hours (0.35 core-min a trial, from --dry-run).
name: b5_fetchreach
text: B5 on FetchReach at its laptop budget, each deviation alone and all of them, on fresh seeds, paired by seed
pairing: seed
alpha: 0.05
measures: [auc]
seeds: {start: 6000, count: 40}
arms:
  authors: {spec: search_spaces/fetchreach_cher.yaml}   # the authors' defaults: the curriculum, λ0 = 1
  paper: {spec: search_spaces/fetchreach_b5_paper.yaml}   # every switch below that the paper states
  no_quirk: {spec: search_spaces/fetchreach_b5_no_quirk.yaml}
  self_similarity: {spec: search_spaces/fetchreach_b5_self_similarity.yaml}
  graph_k7: {spec: search_spaces/fetchreach_b5_graph_k7.yaml}
  rbf: {spec: search_spaces/fetchreach_b5_rbf.yaml}
  rbf_fitted: {spec: search_spaces/fetchreach_b5_rbf_fitted.yaml}
  relabel_all: {spec: search_spaces/fetchreach_b5_relabel_all.yaml}
  per_episode: {spec: search_spaces/fetchreach_b5_per_episode.yaml}
  per_call: {spec: search_spaces/fetchreach_b5_per_call.yaml}
  plain_normalizer: {spec: search_spaces/fetchreach_b5_plain_normalizer.yaml}
checks:
  paper_vs_authors: {x: paper, y: authors, expect: "≈", margin: {auc: 0.05}, pairs_per_look: 20, max_looks: 2}
  no_quirk_vs_authors: {x: no_quirk, y: authors, expect: "≈", margin: {auc: 0.05}, pairs_per_look: 20, max_looks: 2}
  self_similarity_vs_authors: {x: self_similarity, y: authors, expect: "≈", margin: {auc: 0.05},
                               pairs_per_look: 20, max_looks: 2}
  graph_k7_vs_authors: {x: graph_k7, y: authors, expect: "≈", margin: {auc: 0.05}, pairs_per_look: 20, max_looks: 2}
  rbf_vs_authors: {x: rbf, y: authors, expect: "≈", margin: {auc: 0.05}, pairs_per_look: 20, max_looks: 2}
  rbf_fitted_vs_authors: {x: rbf_fitted, y: authors, expect: "≈", margin: {auc: 0.05}, pairs_per_look: 20,
                          max_looks: 2}
  relabel_all_vs_authors: {x: relabel_all, y: authors, expect: "≈", margin: {auc: 0.05}, pairs_per_look: 20,
                           max_looks: 2}
  per_episode_vs_authors: {x: per_episode, y: authors, expect: "≈", margin: {auc: 0.05}, pairs_per_look: 20,
                           max_looks: 2}
  per_call_vs_authors: {x: per_call, y: authors, expect: "≈", margin: {auc: 0.05}, pairs_per_look: 20, max_looks: 2}
  plain_normalizer_vs_authors: {x: plain_normalizer, y: authors, expect: "≈", margin: {auc: 0.05},
                                pairs_per_look: 20, max_looks: 2}
claims:
  B5: {text: "the authors' code and the paper's equations perform alike (each deviation alone, and all)",
       rule: {all: [paper_vs_authors, no_quirk_vs_authors, self_similarity_vs_authors, graph_k7_vs_authors,
                    rbf_vs_authors, rbf_fitted_vs_authors, relabel_all_vs_authors, per_episode_vs_authors,
                    per_call_vs_authors, plain_normalizer_vs_authors]}}
