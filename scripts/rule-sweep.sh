#!/usr/bin/env bash
# Evaluation-only planner-rule checks on one checkpoint of a run (issue 34): each VARIANT is
# NAME=FLAGS (evaluate flags, e.g. 'tau32=--set planner.tau=32 --set planner.stall_steps=20';
# NAME 'off' runs without the planner), evaluated on a snapshot of the checkpoint
# (scripts/eval-snapshot.sh) over far pairs of the split's seed, into
# SNAP/eval-far<N>-<split>-<episode>-<NAME>.parquet (the names the report reads), with the
# planned episodes' hops in SNAP/hops-far<N>-<split>-<episode>-<NAME>.parquet. Prints one line per variant: success at any step,
# at the last step, and the hops' reached share by oracle length.
#
#   scripts/rule-sweep.sh RUN EPISODE SPLIT VARIANT...      (N=50 MAPS=5 pairs by default)
#
# SPLIT is validation (pairs seed 1: choose here) or test (pairs seed 2: report the choice once).
set -euo pipefail
cd "$(dirname "$0")/.."
fail() { echo "rule-sweep: $*" >&2; exit 2; }
[ $# -ge 4 ] || fail "usage: rule-sweep.sh RUN EPISODE SPLIT NAME=FLAGS..."
run=$1 episode=$2 split=$3
shift 3
case "$split" in
  validation) seed=1 ;;
  test) seed=2 ;;
  *) fail "unknown split '$split' (validation, test)" ;;
esac
n=${N:-50} maps=${MAPS:-5}
snap="$run-snap-$episode"
[ -d "$snap" ] || bash scripts/eval-snapshot.sh "$run" "$episode" "$snap" --planner off --pairs far:1 --out eval-snapshot-check.parquet > /dev/null
bin="${CARGO_TARGET_DIR:-target}/debug"
for variant in "$@"; do
  name=${variant%%=*} flags=${variant#*=}
  [[ "$variant" == *=* && "$name" =~ ^[A-Za-z0-9_.+-]+$ ]] || fail "variant '$variant' is not NAME=FLAGS"
  out="eval-far$n-$split-$episode-$name.parquet"
  if [ "$name" = off ]; then
    # shellcheck disable=SC2086
    line=$("$bin/evaluate" --run "$snap" --checkpoint "$episode" --threads 1 --pairs "far:$n" \
      --pairs-seed "$seed" --planner off --out "$out" $flags | sed -n 1p)
    echo "$name: $line"
  else
    # shellcheck disable=SC2086
    lines=$("$bin/evaluate" --run "$snap" --checkpoint "$episode" --threads 1 --pairs "far:$n" \
      --pairs-seed "$seed" --planner on --maps "$maps" --out "$out" \
      --hops "hops-far$n-$split-$episode-$name.parquet" $flags | grep -v '^wrote')
    echo "$name: $(echo "$lines" | tr '\n' ';')"
  fi
done
