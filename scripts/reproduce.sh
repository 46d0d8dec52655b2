#!/usr/bin/env bash
# Runs every experiment that is built so far, for the profile given (quick | paper), into
# runs/<profile>/<experiment>/seed-<n>/: train (resuming a run that stopped), build the landmark
# map, evaluate with and without the planner. Re-running skips finished work.
set -euo pipefail
cd "$(dirname "$0")/.."
profile=${1:-quick}
case "$profile" in
  quick | paper) ;;
  *) echo "reproduce: unknown profile '$profile' (quick | paper)" >&2; exit 2 ;;
esac
bin="${CARGO_TARGET_DIR:-target}/debug"
seeds=(1 2 3)

for exp in fourroom reach2d push2d pointmaze; do
  for seed in "${seeds[@]}"; do
    run="runs/$profile/$exp/seed-$seed"
    args=(--config "experiments/$exp.toml" --profile "$profile" --set "train.seed=$seed" --out "$run")
    if [ -f "$run/config.toml" ]; then
      echo "reproduce: $run: train (resuming)"
      "$bin/train" "${args[@]}" --resume
    else
      echo "reproduce: $run: train"
      "$bin/train" "${args[@]}"
    fi
    if [ ! -f "$run/eval.parquet" ]; then
      "$bin/build-map" --run "$run"
      "$bin/evaluate" --run "$run" --planner both
    fi
  done
done

echo "reproduce: done. Results are in runs/$profile/*/seed-*/{metrics,eval}.parquet; the report and the"
echo "remaining experiments arrive with issues 4-6 (README, Status)."
