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
declare -A SPEC=([fig2a]=fetchreach [lambda0]=fetchreach_lambda0 [fixed_lambda]=fetchreach_fixed_lambda
                 [eta]=fetchreach_eta [variants]=fetchreach_cher_variants [calibration]=handreach_calibration
                 [fig3]=handreach)
declare -A SEEDS=([fig2a]=20 [lambda0]=10 [fixed_lambda]=10 [eta]=10 [variants]=10 [calibration]=5 [fig3]=5)
ORDER=(fig2a lambda0 fixed_lambda variants eta calibration fig3)
ROWS=("${@:-${ORDER[@]}}")

for row in "${ROWS[@]}"; do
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
