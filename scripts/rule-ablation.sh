#!/usr/bin/env bash
# The planner-rule ablation on held-out start–goal pairs (issue 14): for each trained run given,
# evaluate the paper's rule, each addition of ours alone on top of it, all of ours together, and
# the planner run's own agent with the planner off (`agent`), and (for `<experiment>-her` runs)
# HER alone, on two disjoint draws of far pairs:
#   validation  `--pairs far:N --pairs-seed 1`   (choose the rule here)
#   test        `--pairs far:N --pairs-seed 2`   (report it here)
# into RUN/eval-rule-<variant>-<split>.parquet, each over MAPS maps built afresh from the run's
# latest checkpoint. Each evaluation prints its first line (the success rate); sed reads the rest,
# so no evaluate meets a closed pipe. `report` gathers them ("Planner rules on held-out far pairs").
#
#   scripts/rule-ablation.sh RUN [RUN ...]      (N=50 MAPS=5 by default)
#
# SPLITS="validation" or "test" and VARIANTS="paper ours ..." (names as in the file names above)
# run part of it, e.g. the two splits of one run in parallel on two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${CARGO_TARGET_DIR:-target}/debug"
n=${N:-50}
maps=${MAPS:-5}
[ $# -gt 0 ] || { echo "usage: $0 RUN [RUN ...]" >&2; exit 2; }

additions=(min_edge best_incoming replan_stuck follow_route nearest_fallback)
splits=${SPLITS:-validation test}
variants=${VARIANTS:-agent paper ours $(printf 'paper+%s ' "${additions[@]}")}
for variant in $variants; do
  case "$variant" in
    agent | paper | ours) ;;
    paper+*) [[ " ${additions[*]} " == *" ${variant#paper+} "* ]] || variant="" ;;
    *) variant="" ;;
  esac
  [ -n "$variant" ] || { echo "rule-ablation: unknown variant in VARIANTS='$variants' (agent, paper, ours, paper+ADDITION)" >&2; exit 2; }
done
# Pairs seed of each split: validation pairs choose the rule, test pairs report it.
pairs_seed() {
  case "$1" in
    validation) echo 1 ;;
    test) echo 2 ;;
    *) echo "rule-ablation: unknown split '$1' (validation, test)" >&2; exit 2 ;;
  esac
}
for name in $splits; do pairs_seed "$name" >/dev/null; done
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

# The run's learner with the planner off, as variant $1 (`her` on a -her run, `agent` otherwise).
unplanned() {
  "$bin/evaluate" --run "$run" --planner off "${pairs[@]}" --out "eval-rule-$1-$name.parquet" |
    sed -n "1s|^|$run $1 $name: |p"
}

for run in "$@"; do
  [ -f "$run/config.toml" ] || { echo "rule-ablation: $run holds no run" >&2; exit 2; }
  for name in $splits; do
    seed=$(pairs_seed "$name")
    pairs=(--pairs "far:$n" --pairs-seed "$seed")
    if grep -q '^enabled = false' <(sed -n '/^\[planner\]/,/^\[/p' "$run/config.toml"); then
      unplanned her
      continue
    fi
    for variant in $variants; do
      if [ "$variant" = agent ]; then
        unplanned agent
        continue
      fi
      # shellcheck disable=SC2046 # the variant's flags split into words on purpose
      "$bin/evaluate" --run "$run" --planner on "${pairs[@]}" --maps "$maps" $(variant_sets "$variant") \
        --out "eval-rule-$variant-$name.parquet" | sed -n "1s|^|$run $variant $name: |p"
    done
  done
done
