#!/usr/bin/env bash
# Copies the small result tables of the runs under RUNS (default runs/paper) into the
# repository's results folder (default results/paper), one folder per run:
# results/paper/<experiment>/seed-<n>/{config.toml, metrics.parquet, eval*.parquet (`evaluate`'s
# tables, the rule ablation's eval-rule-* among them), hops*.parquet, ablation*.parquet}, whichever
# the run has.
# Replay shards, checkpoints, maps and the shards of a sharded sweep (NAME-i-of-n.parquet,
# merged into NAME.parquet) stay behind.
# Safe on runs still training: the trainer replaces metrics.parquet by rename, and each copy
# lands under a temporary name first.
#
#   scripts/keep-results.sh [RUNS] [DEST]      (or: make results RUNS=... )
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-runs/paper}
dest=${2:-results/paper}
[ -d "$runs" ] || { echo "keep-results: no run folder '$runs'" >&2; exit 2; }
kept=0
while IFS= read -r config; do
  run=$(dirname "$config")
  rel=${run#"$runs"/}
  out="$dest/$rel"
  mkdir -p "$out"
  for path in "$run"/config.toml "$run"/metrics.parquet "$run"/eval*.parquet "$run"/hops*.parquet "$run"/ablation*.parquet; do
    [ -f "$path" ] || continue
    table=$(basename "$path")
    [[ "$table" =~ -[0-9]+-of-[0-9]+\.parquet$ ]] && continue
    cp "$path" "$out/.$table.tmp"
    mv "$out/.$table.tmp" "$out/$table"
  done
  kept=$((kept + 1))
done < <(find "$runs" -mindepth 1 -name config.toml -not -path '*/checkpoints/*' | sort)
echo "keep-results: $kept run(s) from $runs into $dest"
