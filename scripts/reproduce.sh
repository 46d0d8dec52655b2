#!/usr/bin/env bash
# Runs every paper experiment for the profile given (quick | paper) into
# runs/<profile>/<experiment>/seed-<n>/, then writes the report (report/<profile>/index.md).
#
# Per run: train (resuming a run that stopped), build the landmark map, evaluate with and
# without the planner, and the experiment's extra step (multi-level evaluation, ablation sweep).
# Experiments with a planner also run as `<name>-her`, the same config with the planner off
# (the HER baseline). A run whose last step is done is skipped, so re-running resumes.
#
# JOBS runs go in parallel (default 2, one per core; each run is single-threaded). Each run's
# output goes to its folder's log.txt; this script prints one line per run started and done.
# A run that fails (a stage exits non-zero or dies by a signal) is reported FAILED and the
# script exits 1 after the report; re-running resumes it, and `train --resume` on a run whose
# training had finished returns at once.
set -euo pipefail
cd "$(dirname "$0")/.."
profile=${1:-quick}
case "$profile" in
  quick | paper) ;;
  *) echo "reproduce: unknown profile '$profile' (quick | paper)" >&2; exit 2 ;;
esac
jobs=${JOBS:-2}
bin="${CARGO_TARGET_DIR:-target}/debug"
# RUNS and REPORT move the runs and the report elsewhere (tests use them).
root=${RUNS:-runs/$profile}
report_dir=${REPORT:-report/$profile}

# name | config | seeds (quick) | HER baseline too | extra step
# The quick seeds keep the whole profile near an hour on 2 cores; the paper profile uses the
# config's own seed list (1 2 3).
experiments=(
  "reach2d|reach2d|1 2 3|her|"
  "fourroom|fourroom|1 2 3||"
  "push2d|push2d|1 2|her|"
  "pointmaze|pointmaze|1|her|"
  "antmaze|antmaze|1|her|"
  "antmaze-complex|antmaze-complex|1|her|"
  "acrobot|acrobot|1|her|"
  "fetch-reach-blocked|fetch-reach-blocked|1|her|"
  "fetch-push|fetch-push|1|her|"
  "antmaze-large|antmaze-large|1||"
  "antmaze-large-dense|antmaze-large-dense|1||"
  "antmaze-levels|antmaze-levels|1||levels"
  "antmaze-fps|antmaze-fps|1||samplers"
  "reach2d-heatmap|reach2d-heatmap|1||heatmap"
)

# One run, start to end; every step is skipped when its output exists.
one_run() {
  local name=$1 config=$2 seed=$3 extra=$4 planner=$5
  local run="$root/$name/seed-$seed"
  mkdir -p "$run"
  local args=(--config "experiments/$config.toml" --profile "$profile" --set "train.seed=$seed" --out "$run")
  [ "$planner" = off ] && args+=(--set planner.enabled=false)
  {
    if [ -f "$run/eval.parquet" ]; then
      :
    elif [ -f "$run/config.toml" ]; then
      "$bin/train" "${args[@]}" --resume
    else
      "$bin/train" "${args[@]}"
    fi
    local setting=both
    [ "$planner" = off ] && setting=off
    if [ ! -f "$run/eval.parquet" ]; then
      [ "$planner" = off ] || "$bin/build-map" --run "$run"
      local levels=()
      [ "$extra" = levels ] && levels=(--levels)
      "$bin/evaluate" --run "$run" --planner "$setting" "${levels[@]}"
    fi
    case "$extra" in
      samplers) "$bin/ablate" --run "$run" --taus 38 --landmarks 25,50,100 --samplers fps,uniform --seeds 1,2 --episodes 2 ;;
      heatmap) "$bin/ablate" --run "$run" --taus 2,3,4,6,8 --landmarks 25,50,100,200 --samplers fps --seeds 1 --episodes 5 ;;
    esac
  } >> "$run/log.txt" 2>&1
}

queue=()
for entry in "${experiments[@]}"; do
  IFS='|' read -r name config quick_seeds her extra <<< "$entry"
  seeds=$quick_seeds
  [ "$profile" = paper ] && seeds="1 2 3"
  for seed in $seeds; do
    queue+=("$name|$config|$seed|$extra|on")
    [ "$her" = her ] && queue+=("$name-her|$config|$seed||off")
  done
done

total=${#queue[@]}
started=0
finished=0
failed=0
t0=$SECONDS
declare -A names
wait_one() {
  local pid
  if wait -n -p pid; then
    finished=$((finished + 1))
    echo "reproduce: [$finished/$total] done ${names[$pid]} ($((SECONDS - t0)) s)"
  else
    failed=$((failed + 1))
    finished=$((finished + 1))
    echo "reproduce: [$finished/$total] FAILED ${names[$pid]}: see its log.txt" >&2
  fi
}
# Count outstanding runs ourselves: `jobs -r` omits a run that has ended but not been waited
# for, and its status (a crash) would then never be counted.
for item in "${queue[@]}"; do
  IFS='|' read -r name config seed extra planner <<< "$item"
  while [ $((started - finished)) -ge "$jobs" ]; do wait_one; done
  started=$((started + 1))
  echo "reproduce: [$started/$total] start $root/$name/seed-$seed"
  one_run "$name" "$config" "$seed" "$extra" "$planner" &
  names[$!]="$root/$name/seed-$seed"
done
while [ "$finished" -lt "$started" ]; do wait_one; done

echo "reproduce: $total runs, $failed failed, $((SECONDS - t0)) s; writing the report"
"$bin/report" --runs "$root" --out "$report_dir"
[ "$failed" -eq 0 ] || { echo "reproduce: $failed run(s) failed; re-run to resume them" >&2; exit 1; }
