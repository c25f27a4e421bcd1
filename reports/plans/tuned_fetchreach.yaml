# Issue 27 part 3: does tuning find something real? The best suggestion of the Optuna search
# (search_spaces/optuna.yaml, 12 suggestions × seeds 0-2; reports/data/optuna) against the authors'
# defaults, paired by seed, on fresh seeds. Written and committed after the search and before any of its
# seeds trained; python -m cher_sweep.decide refuses it once edited.
#
# - Why a plan: the search picked its winner on seeds 0-2 (its objective, the seed median of AUC, 0.30
#   against the authors' median AUC of about 0.13 in the committed sweeps), so those seeds can't tell a
#   real gain from a winner's curse. Seeds 7000-7029: no committed run uses them.
# - The check: tuned > authors, Wilcoxon signed-rank on per-seed differences (zeros by Pratt; the exact p),
#   O'Brien-Fleming-type boundaries at t = pairs / 30, Holm with α recycled over AUC and final success
#   at α 0.05. Looks of 15 pairs, at most 2: with 10 pairs at t = 1/3 even the smallest exact p (2/1024)
#   can't clear the first boundary, so a look of 10 would be spent for nothing.
# - Outcomes: supported when separated with tuned better; contradicted when separated with the authors'
#   better; otherwise "cannot tell" at look 2, with the CI of the difference (a gain above its upper end is
#   ruled out). No futility stop.
# - Worst case: 2 arms × 30 seeds = 60 trials, about 21 core-min (0.35 core-min a trial).
name: tuned_fetchreach
text: Optuna's best suggestion against the authors' defaults on FetchReach at its laptop budget, fresh seeds, paired by seed
pairing: seed
alpha: 0.05
measures: [auc, final]
seeds: {start: 7000, count: 30}
arms:
  tuned: {spec: search_spaces/fetchreach_tuned.yaml}   # λ0 = 0.443, growth 139.8 per epoch
  authors: {spec: search_spaces/fetchreach_cher.yaml}  # λ0 = 1, growth 1.227 per epoch
checks:
  tuned_vs_authors: {x: tuned, y: authors, expect: ">", pairs_per_look: 15, max_looks: 2}
claims:
  Tuning: {text: "Optuna's best suggestion beats the authors' defaults (not a claim of the paper)",
           rule: tuned_vs_authors}
