#!/usr/bin/env bash
# Behaviour unchanged by a refactor: run the same chain with the binaries of two builds and
# compare every table they write. For each experiment (default: reach2d fourroom), seed 1, one
# thread, quick profile: train → build-map → evaluate (fixed test, 10 episodes) → evaluate over 2
# fresh maps → ablate (τ 4, 8 × 20 landmarks). Then `scripts/compare-runs.py` on the two trees
# (wall-clock fields left out). Exit 0 when every table is equal.
#
#   scripts/compare-builds.sh OLD_BIN_DIR NEW_BIN_DIR OUT [EXPERIMENT ...]
#   e.g. git worktree add /tmp/old <rev> && (cd /tmp/old && cargo build --bins) and
#        scripts/compare-builds.sh /tmp/old/target/debug target/debug /tmp/compare
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 3 ] || { sed -n 2,11p "$0" >&2; exit 2; }
old=$1 new=$2 out=$3
shift 3
experiments=("$@")
[ $# -eq 0 ] && experiments=(reach2d fourroom)
[ -e "$out" ] && { echo "compare-builds: $out exists; choose a new folder" >&2; exit 2; }
python=.venv/bin/python
[ -x "$python" ] || python=python3
chain() { # BIN RUN EXPERIMENT
  "$1/train" --config "experiments/$3.toml" --profile quick --set train.seed=1 --set train.threads=1 --out "$2"
  "$1/build-map" --run "$2"
  "$1/evaluate" --run "$2" --planner both --episodes 10
  "$1/evaluate" --run "$2" --planner on --maps 2 --episodes 10 --out eval-maps.parquet
  "$1/ablate" --run "$2" --taus 4,8 --landmarks 20 --episodes 5
}
for exp in "${experiments[@]}"; do
  for side in old new; do
    bin=$old
    [ "$side" = new ] && bin=$new
    mkdir -p "$out/$side/$exp"
    echo "compare-builds: $exp with $side binaries ($bin)"
    chain "$bin" "$out/$side/$exp/seed-1" "$exp" > "$out/$side-$exp.log" 2>&1 ||
      { echo "compare-builds: the $side chain of $exp failed; see $out/$side-$exp.log" >&2; exit 1; }
  done
done
"$python" scripts/compare-runs.py "$out/old" "$out/new"
