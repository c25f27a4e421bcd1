#!/usr/bin/env bash
# A plan's looks trained detached, every finished trial committed as it finishes (the way the HandReach
# plans ran, over many sessions and machines):
#   bash reports/decide_detached.sh start PLAN [DECIDE FLAGS]   # e.g. start handreach_ablations --num-cpus 2 --arms-at-once
#   bash reports/decide_detached.sh status
#   bash reports/decide_detached.sh stop
# RUNS (default $HOME/cher_sweep_runs; outside the checkout, so no sweep command takes it for a sweep) holds
#   clone/    a clone of this checkout at its HEAD: `analysis.decide reports/plans/PLAN.yaml` trains from it,
#             so one fixed commit trains while this checkout is edited (its Ray workers import the clone's
#             code: they start in its folder). A clone already there is reused at its commit.
#   storage/  the Tune folders (checkpoints: never committed); decide resumes them.
#   *.log, *.pid
# A loop in this checkout, every EVERY seconds (default 300), exports each look's finished trials from
# storage/PLAN/look<k>/ to reports/data/PLAN/look<k>/ (analysis.export --finished-only --merge), records what
# the committed runs allow (analysis.decide --no-train), and regenerates reports/README.md: three commits,
# each of its own paths only, so a commit of yours in between is never swept in. Pause it (kill -STOP) while
# you edit what shapes reports/README.md.
# stop: SIGINT to decide's runs (each checkpoints and exits 130; decide stops with them), then the loop's last
# round commits what finished, and it ends. A later `start` resumes, on this machine; on a fresh one only the
# trials in flight are lost, since decide trains only what reports/data does not hold.
# Nothing here deletes a file.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
RUNS=${RUNS:-$HOME/cher_sweep_runs}
EVERY=${EVERY:-300}
PY=.venv/bin/python

die() { echo "error: decide_detached.sh: $*" >&2; exit 2; }
alive() { [ -f "$RUNS/$1.pid" ] && kill -0 "$(cat "$RUNS/$1.pid")" 2>/dev/null; }

commit_paths() {  # message paths...: commit exactly these paths where they changed
  local msg=$1; shift
  [ -n "$(git status --porcelain -- "$@")" ] || return 0
  git add -- "$@" && git commit -q -m "$msg" -- "$@" && echo "$(date -u +%T) committed: $msg"
}

round() {  # plan: one export → record → README round, in this checkout
  local plan=$1 dir look arm n what
  for dir in "$RUNS/storage/$plan"/look*/*/; do
    [ -f "$dir/sweep.json" ] || continue
    look=$(basename "$(dirname "$dir")") arm=$(basename "$dir")
    "$PY" -m analysis.export "$dir" --to "reports/data/$plan/$look" --finished-only --merge >/dev/null || continue
    # new trial folders, counted before they are added; where none, only sweep.json changed (a run began)
    n=$(git status --porcelain -uall -- "reports/data/$plan/$look/$arm" | grep -c '^?? .*/curves\.csv$' || true)
    what="$n finished trial(s) exported from the look's Tune folder"
    [ "$n" -gt 0 ] || what="sweep.json: the parts that trained it (a run began; no trial finished)"
    commit_paths "reports/data/$plan: $look, arm $arm — $what ($(date -u +%H:%M) UTC)" "reports/data/$plan/$look/$arm"
  done
  # record and README cost ≈ 40 CPU-s a round, taken from the trials: only where HEAD moved (a commit of this
  # loop's or yours) since they last succeeded; RECORDED starts empty, as a session may have ended between a
  # data commit and its record
  [ "$(git rev-parse HEAD)" != "${RECORDED:-}" ] || return 0
  if "$PY" -m analysis.decide "reports/plans/$plan.yaml" --no-train >"$RUNS/no_train.log" 2>&1; then
    commit_paths "$plan: what the committed runs allow recorded (python -m analysis.decide reports/plans/$plan.yaml --no-train; trains nothing)" \
      "reports/data/$plan/looks.json" "reports/$plan"
  fi
  "$PY" -m analysis.claims reports/data --readme reports/README.md >/dev/null &&
    commit_paths "reports/README.md: regenerated from the committed data (python -m analysis.claims reports/data --readme reports/README.md)" \
      reports/README.md reports/claims && RECORDED=$(git rev-parse HEAD)
}

# The whole command is one function, parsed before it runs: a loop running for days is not
# disturbed when this file is edited or checked out under it.
main() {
case ${1:-} in
  start)
    plan=${2:-}; shift 2 || die "start: no plan; allowed: start PLAN [analysis.decide flags], PLAN one of reports/plans/*.yaml"
    [ -f "reports/plans/$plan.yaml" ] || die "start: reports/plans/$plan.yaml: no such plan; allowed: $(cd reports/plans && ls -- *.yaml | sed 's/\.yaml$//' | tr '\n' ' ')"
    alive decide && die "start: a decide already runs (pid $(cat "$RUNS/decide.pid")); stop it first"
    alive loop && die "start: an export loop already runs (pid $(cat "$RUNS/loop.pid")); stop it first"
    [ -x "$PY" ] || make install
    mkdir -p "$RUNS/storage"
    if [ ! -d "$RUNS/clone/.git" ]; then
      git clone -q "$ROOT" "$RUNS/clone" && git -C "$RUNS/clone" checkout -q "$(git rev-parse HEAD)"
      [ -e "$RUNS/clone/.venv" ] || ln -s "$ROOT/.venv" "$RUNS/clone/.venv"
    fi
    echo "trains from $RUNS/clone at $(git -C "$RUNS/clone" rev-parse --short HEAD)" >&2
    flags=(--storage "$RUNS/storage" --data "$RUNS/clone/reports/data" --reports "$RUNS/clone/reports" "$@")
    (cd "$RUNS/clone" && "$PY" -m analysis.decide "reports/plans/$plan.yaml" "${flags[@]}" --dry-run) || exit $?
    # a simple command sent to the background, so that $! is decide itself (setsid, nohup and nice exec it):
    # its pid is its process group's, which stop signals
    (cd "$RUNS/clone" || exit 1
     RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 setsid nohup nice -n 5 \
       "$PY" -m analysis.decide "reports/plans/$plan.yaml" "${flags[@]}" >>"$RUNS/decide.log" 2>&1 </dev/null &
     echo $! >"$RUNS/decide.pid")
    setsid nohup nice -n 10 bash "$0" loop "$plan" >>"$RUNS/loop.log" 2>&1 </dev/null &
    echo $! >"$RUNS/loop.pid"
    echo "decide: pid $(cat "$RUNS/decide.pid"), log $RUNS/decide.log; export loop: pid $(cat "$RUNS/loop.pid"), log $RUNS/loop.log" >&2
    ;;
  loop)  # started by start
    plan=$2
    # a failed round (say, git's index lock held by your own commit) is retried next round, not fatal
    set +e
    while alive decide; do round "$plan"; sleep "$EVERY" & wait $!; done
    round "$plan"  # what finished before decide stopped
    echo "$(date -u +%T) decide has stopped; the loop ends"
    ;;
  stop)
    alive decide || die "stop: no decide runs from $RUNS"
    pid=$(cat "$RUNS/decide.pid")
    # decide, started detached, ignores SIGINT; its runs (children in its process group) stop where they resume
    kill -INT -- -"$pid"
    while kill -0 "$pid" 2>/dev/null; do sleep 2; done
    echo "decide stopped; the export loop commits what finished and ends" >&2
    while alive loop; do sleep 2; done
    ;;
  status)
    for job in decide loop; do
      if alive "$job"; then echo "$job: runs (pid $(cat "$RUNS/$job.pid"))"; else echo "$job: not running"; fi
      if [ -f "$RUNS/$job.log" ]; then tail -n 3 "$RUNS/$job.log" | sed "s/^/  /"; fi
    done
    ;;
  *) die "${1:-no command}: allowed: start PLAN [analysis.decide flags], status, stop" ;;
esac
}
main "$@"; exit  # on main's line: bash has read it before main runs, so nothing after is read from an edited file
