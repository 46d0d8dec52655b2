#!/usr/bin/env bash
# Evaluates one checkpoint of a run that may still be training, on a snapshot of it: a run in
# training holds its lock (evaluate refuses it) and its eval tables belong to its own schedule.
# The snapshot SNAP gets the run's config.toml, the checkpoint, and the replay shards written up
# to that checkpoint (its trainer.json's replay_shards), so maps built there (`--maps N`) see the
# replay the checkpoint saw. Then `evaluate --run SNAP --checkpoint EPISODE ARGS...` runs on it.
#
#   scripts/eval-snapshot.sh RUN EPISODE SNAP [evaluate args, e.g. --planner off --pairs random:20]
set -euo pipefail
cd "$(dirname "$0")/.."
fail() { echo "eval-snapshot: $*" >&2; exit 2; }
[ $# -ge 3 ] || fail "usage: eval-snapshot.sh RUN EPISODE SNAP [evaluate args...]"
run=$1 episode=$2 snap=$3
shift 3
[[ "$episode" =~ ^[0-9]+$ ]] || fail "EPISODE must be a number, not '$episode'"
ckpt=$(printf '%s/checkpoints/ckpt-%08d' "$run" "$((10#$episode))")
[ -f "$run/config.toml" ] || fail "'$run' has no config.toml"
[ -f "$ckpt/trainer.json" ] || fail "'$run' has no checkpoint of episode $episode (no $ckpt/trainer.json)"
if [ -e "$snap" ] && [ -n "$(ls -A "$snap")" ]; then fail "'$snap' exists and is not empty"; fi
shards=$(awk -F'[:,]' '/"replay_shards"/ {print $2 + 0}' "$ckpt/trainer.json")
[ -n "$shards" ] || fail "$ckpt/trainer.json has no replay_shards"
mkdir -p "$snap/checkpoints" "$snap/replay"
cp "$run/config.toml" "$snap/"
cp -r "$ckpt" "$snap/checkpoints/"
for ((i = 0; i < shards; i++)); do
  shard=$(printf '%s/replay/part-%05d.parquet' "$run" "$i")
  [ -f "$shard" ] || fail "'$run' lacks replay shard $shard of the checkpoint"
  cp "$shard" "$snap/replay/"
done
bin="${CARGO_TARGET_DIR:-target}/debug"
exec "$bin/evaluate" --run "$snap" --checkpoint "$episode" "$@"
