#!/usr/bin/env bash
# The planner-rule ablation on held-out start–goal pairs (issue 14): for each trained run given,
# evaluate the paper's rule, each addition of ours alone on top of it, all of ours together, and
# (for `<experiment>-her` runs) HER alone, on two disjoint draws of far pairs:
#   validation  `--pairs far:N --pairs-seed 1`   (choose the rule here)
#   test        `--pairs far:N --pairs-seed 2`   (report it here)
# into RUN/eval-rule-<variant>-<split>.parquet, each over MAPS maps built afresh from the run's
# latest checkpoint. `report` gathers them ("Planner rules on held-out far pairs").
#
#   scripts/rule-ablation.sh RUN [RUN ...]      (N=50 MAPS=5 by default)
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${CARGO_TARGET_DIR:-target}/debug"
n=${N:-50}
maps=${MAPS:-5}
[ $# -gt 0 ] || { echo "usage: $0 RUN [RUN ...]" >&2; exit 2; }

additions=(min_edge best_incoming replan_stuck follow_route nearest_fallback)
# The `--set` flags of a variant: `paper`, `ours` (the run's own settings), or `paper+X`.
variant_sets() {
  case "$1" in
    paper) echo "--set planner.rule=paper" ;;
    ours) echo "--set planner.rule=ours" ;;
    paper+*)
      local on=${1#paper+} flags="--set planner.rule=ours" a
      for a in "${additions[@]}"; do
        case "$a:$on" in
          min_edge:min_edge) flags+=" --set planner.min_edge=1" ;;
          min_edge:*) flags+=" --set planner.min_edge=0" ;;
          "$on:$on") flags+=" --set planner.$a=true" ;;
          *) flags+=" --set planner.$a=false" ;;
        esac
      done
      echo "$flags"
      ;;
  esac
}

for run in "$@"; do
  [ -f "$run/config.toml" ] || { echo "rule-ablation: $run holds no run" >&2; exit 2; }
  for split in validation:1 test:2; do
    name=${split%%:*}
    seed=${split##*:}
    pairs=(--pairs "far:$n" --pairs-seed "$seed")
    if grep -q '^enabled = false' <(sed -n '/^\[planner\]/,/^\[/p' "$run/config.toml"); then
      "$bin/evaluate" --run "$run" --planner off "${pairs[@]}" --out "eval-rule-her-$name.parquet" | tail -2
      continue
    fi
    for variant in paper ours $(printf 'paper+%s ' "${additions[@]}"); do
      # shellcheck disable=SC2046 # the variant's flags split into words on purpose
      "$bin/evaluate" --run "$run" --planner on "${pairs[@]}" --maps "$maps" $(variant_sets "$variant") \
        --out "eval-rule-$variant-$name.parquet" | sed "s|^|$run $variant $name: |" | head -1
    done
  done
done
