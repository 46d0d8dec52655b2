#!/usr/bin/env bash
# One Table 1 point of a Large AntMaze run (issue 34), evaluation only: choose the planner rule
# on the validation far pairs, then score the chosen rule once on the test draws.
#
#   scripts/table1-point.sh RUN EPISODE            (N=50 MAPS=5 as in scripts/rule-sweep.sh)
#
# 1. scripts/rule-sweep.sh RUN EPISODE validation over RULES (default below; NAME=FLAGS each).
# 2. The rule other than `off` with the highest validation success (the first listed on a tie),
#    then once: the env's test pair 20 times over MAPS maps, with and without the planner
#    (SNAP/eval-test20-EPISODE-RULE.parquet), and the far test pairs (pairs seed 2) with it and
#    without it (rule-sweep.sh RUN EPISODE test RULE off).
# Everything lands in the snapshot RUN-snap-EPISODE that rule-sweep.sh makes; the last line says
# which rule was chosen and its scores. A HIRO or HAC run (`algo` "hiro" or "hac" in its
# config.toml) has no planner rule to choose: it is scored once on the same test draws without
# the planner (the far test pairs, then the test pair 20 times, `...-off.parquet`).
set -euo pipefail
cd "$(dirname "$0")/.."
fail() { echo "table1-point: $*" >&2; exit 2; }
[ $# -eq 2 ] || fail "usage: table1-point.sh RUN EPISODE"
run=$1 episode=$2
default_rules=(
  "off="
  "tau24s=--set planner.tau=24 --set planner.stall_steps=20"
  "tau16s=--set planner.tau=16 --set planner.stall_steps=20"
  "tau38s-reach2.5=--set planner.tau=38 --set planner.stall_steps=20 --set planner.reach_radius=2.5"
)
if [ -n "${RULES:-}" ]; then mapfile -t rules <<< "$RULES"; else rules=("${default_rules[@]}"); fi
maps=${MAPS:-5}
snap="$run-snap-$episode"
bin="${CARGO_TARGET_DIR:-target}/debug"

if grep -qE '^algo *= *"(hiro|hac)"' "$run/config.toml" 2>/dev/null; then
  bash scripts/rule-sweep.sh "$run" "$episode" test "off=" | sed 's/^/far test pairs, /'
  "$bin/evaluate" --run "$snap" --checkpoint "$episode" --threads 1 --planner off --episodes 20 \
    --out "eval-test20-$episode-off.parquet" | grep -v '^wrote' | sed 's/^/test pair, off: /'
  exit 0
fi

sweep=$(bash scripts/rule-sweep.sh "$run" "$episode" validation "${rules[@]}")
echo "$sweep"
# The first success rate on each rule's line; the best rule that plans.
best=$(echo "$sweep" | awk -F': ' '$1 != "off" {
  if (match($0, /success rate [^:]*: [0-9.]+/)) {
    split(substr($0, RSTART, RLENGTH), p, ": "); rate = p[2] + 0
    if (best == "" || rate > top) { best = $1; top = rate }
  }
} END { print best }')
[ -n "$best" ] || fail "no rule that plans scored on validation"
for r in "${rules[@]}"; do [ "${r%%=*}" = "$best" ] && flags=${r#*=}; done
echo "chosen on validation: $best"

# shellcheck disable=SC2086
"$bin/evaluate" --run "$snap" --checkpoint "$episode" --threads 1 --planner both --episodes 20 \
  --maps "$maps" --out "eval-test20-$episode-$best.parquet" --hops "hops-test20-$episode-$best.parquet" \
  $flags | grep -v '^wrote' | sed "s/^/test pair, $best: /"
off_rule=""
for r in "${rules[@]}"; do [ "${r%%=*}" = off ] && off_rule=$r; done
bash scripts/rule-sweep.sh "$run" "$episode" test "$best=$flags" ${off_rule:+"$off_rule"} | sed 's/^/far test pairs, /'
