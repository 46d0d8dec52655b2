#!/usr/bin/env bash
# The planner ablations of paper Fig. 6 over a trained run's kept checkpoints (AntMaze in
# `make reproduce`; any run works):
# - the τ × landmarks grid on the checkpoint nearest HEATMAP_STEPS env steps (default 800000,
#   the paper's 0.8M) -> RUN/ablation-heatmap.parquet;
# - FPS against uniform landmarks on every kept checkpoint -> RUN/ablation-samplers-<episode>.parquet
#   (the report draws success against the checkpoints' env steps).
# The run keeps its checkpoints through `train.keep_every` (AntMaze paper: every 500 episodes).
# Grids are in steps (τ) and sized by PROFILE (smoke | quick | paper). Each `ablate` call skips
# the cells its table already holds, so re-running finishes what an interrupted call left.
# A run still training is refused by ablate's run lock (exit 2); sweep it once training ends.
#
#   scripts/checkpoint-sweeps.sh PROFILE RUN...
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { echo "usage: checkpoint-sweeps.sh PROFILE RUN..." >&2; exit 2; }
profile=$1
shift
bin="${CARGO_TARGET_DIR:-target}/debug"
case "$profile" in
  smoke)
    heatmap=(--taus 24,48 --landmarks 4,8 --seeds 1 --episodes 1)
    samplers=(--taus 48 --landmarks 8 --seeds 1 --episodes 1) ;;
  quick)
    heatmap=(--taus 24,48,96 --landmarks 25,50,100 --seeds 1 --episodes 2)
    samplers=(--taus 48 --landmarks 100 --seeds 1,2 --episodes 2) ;;
  paper)
    # τ 48 steps is the authors' AntMaze clip (−V 38); landmarks up to twice the trained 400.
    heatmap=(--taus 12,24,48,96,192 --landmarks 50,100,200,400,800 --seeds 1,2 --episodes 5)
    samplers=(--taus 48 --landmarks 400 --seeds 1,2,3 --episodes 5) ;;
  *) echo "checkpoint-sweeps: unknown profile '$profile' (smoke | quick | paper)" >&2; exit 2 ;;
esac
target=${HEATMAP_STEPS:-800000}
for run in "$@"; do
  [ -d "$run/checkpoints" ] || { echo "checkpoint-sweeps: '$run' has no checkpoints/ folder" >&2; exit 2; }
  # "episode env_steps" of every kept checkpoint, from its trainer.json.
  kept=$(for c in "$run"/checkpoints/ckpt-*/trainer.json; do
    [ -f "$c" ] || continue
    awk -F'[:,]' '/"episode"/ {e = $2 + 0} /"env_steps"/ {s = $2 + 0} END {print e, s}' "$c"
  done | sort -n)
  [ -n "$kept" ] || { echo "checkpoint-sweeps: '$run' has no checkpoint" >&2; exit 2; }
  nearest=$(echo "$kept" | awk -v t="$target" '{d = $2 - t; if (d < 0) d = -d; if (best == "" || d < best) {best = d; e = $1}} END {print e}')
  while read -r episode _; do
    echo "checkpoint-sweeps: $run: fps vs uniform on the checkpoint of episode $episode"
    "$bin/ablate" --run "$run" --checkpoint "$episode" --samplers fps,uniform "${samplers[@]}" \
      --out "ablation-samplers-$episode.parquet"
  done <<< "$kept"
  # Last, so that its table's presence says the run's sweeps are done (reproduce.sh checks it).
  echo "checkpoint-sweeps: $run: heatmap on the checkpoint of episode $nearest"
  "$bin/ablate" --run "$run" --checkpoint "$nearest" --samplers fps "${heatmap[@]}" --out ablation-heatmap.parquet
done
