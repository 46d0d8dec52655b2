#!/usr/bin/env bash
# Runs every experiment that is built so far, for the profile given (quick | paper), into
# runs/<profile>/. Resumable: a step whose output already exists is skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
profile=${1:-quick}
case "$profile" in
  quick) episodes=200 ;;
  paper) episodes=2000 ;;
  *) echo "reproduce: unknown profile '$profile' (quick | paper)" >&2; exit 2 ;;
esac
bin="${CARGO_TARGET_DIR:-target}/debug"
seeds=(1 2 3)

for env in fourroom reach2d push2d; do
  for seed in "${seeds[@]}"; do
    run="runs/$profile/$env/seed-$seed"
    if compgen -G "$run/replay/part-*.parquet" >/dev/null; then
      echo "reproduce: $run: replay present, skipped"
      continue
    fi
    echo "reproduce: $run: collect $episodes random episodes"
    "$bin/collect" --env "$env" --episodes "$episodes" --seed "$seed" --out "$run"
  done
done

echo "reproduce: done with what is built; training, maps, evaluation and the report arrive with issues 3-6 (README, Status)."
