#!/usr/bin/env bash
# The sweeps behind reports/: each runs (or, when its folder exists, resumes) into $STORAGE, then its
# small data (sweep.json, per trial curves.csv + provenance.json; never checkpoints) is copied to
# reports/data/<sweep>/ and its tables and figures are regenerated under reports/<sweep>/.
#   bash reports/sweeps.sh              # every row, in order
#   bash reports/sweeps.sh fig2a eta    # some rows
# STORAGE (default results/reports, ignored by git) holds the full sweeps: keep it to resume.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
STORAGE=${STORAGE:-$PWD/results/reports}

# row: spec seeds  (rows of issue 12; the spec's name is the sweep's folder)
# (calibration and fig3: issue 10's HandReach rows, about 32 core-min per trial)
# (herebp: HEREBP's arm of Fig. 3 alone, which reports/plans/fig3_handreach.yaml leaves out; its seed 0 ran in
#  reports/partial/handreach, so the committed copy holds seeds 1-4. fig3_methods trains nothing: it pools the
#  plan's runs and HEREBP's, the folders of reports/pools/fig3_handreach_methods.txt, into Fig. 3's
#  four-method figure, reports/fig3_handreach_methods/.)
declare -A SPEC=([fig2a]=fetchreach [lambda0]=fetchreach_lambda0 [fixed_lambda]=fetchreach_fixed_lambda
                 [eta]=fetchreach_eta [variants]=fetchreach_cher_variants [calibration]=handreach_calibration
                 [fig3]=handreach [herebp]=handreach_herebp [fig3_methods]=- [optuna]=optuna)
declare -A SEEDS=([fig2a]=20 [lambda0]=10 [fixed_lambda]=10 [eta]=10 [variants]=10 [calibration]=5 [fig3]=5
                  [herebp]=5 [optuna]=3)
ORDER=(fig2a lambda0 fixed_lambda variants eta calibration fig3 herebp fig3_methods optuna)
ROWS=("${@:-${ORDER[@]}}")

for row in "${ROWS[@]}"; do
  if [ "$row" = fig3_methods ]; then
    # The plan decides Fig. 3 (reports/fig3_handreach/decision.md); this pool is its figure with HEREBP beside
    # it, and descriptive tables with no decisions of their own (a pool of a plan's looks makes none).
    # shellcheck disable=SC2046  # the globs of the list expand here, as intended
    "$PY" -m analysis $(grep -v '^#' reports/pools/fig3_handreach_methods.txt) \
      --pool fig3_handreach_methods --out reports --quiet
    continue
  fi
  spec=${SPEC[$row]:?unknown row $row (rows: ${ORDER[*]})}
  if [ -d "$STORAGE/$spec" ]; then mode=(--resume); else mode=(--seeds "${SEEDS[$row]}"); fi
  start=$(date +%s)
  "$PY" -m cher_sweep.run "search_spaces/$spec.yaml" --storage "$STORAGE" --verbose 0 "${mode[@]}"
  echo "$row: $spec took $(( $(date +%s) - start )) s wall" >&2
  snaps=(); [ "$row" = fig2a ] && snaps=(--snapshots)   # Fig. 2b/c: CHER's selection
  "$PY" -m analysis.export "$STORAGE/$spec" --to reports/data "${snaps[@]}"
  "$PY" -m analysis "reports/data/$spec" --out reports --quiet
  if [ "$row" = calibration ]; then   # every epoch read as a budget: reports/budgets.md
    "$PY" -m analysis.calibration "reports/data/$spec" > "reports/$spec/budgets.md"
  fi
done
"$PY" -m analysis.claims reports/data --readme reports/README.md
