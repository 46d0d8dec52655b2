#!/usr/bin/env bash
# The Slurm engine, tested against a real Slurm (part of `make test`):
#  1. starts a private single-node cluster (scripts/slurm-cluster.sh, its own SLURM_CONF);
#  2. runs the smoke profile with the local engine, then with ENGINE=slurm;
#  3. kills one run's `train` mid-run (kill -9 after its first checkpoint): its task fails and
#     the report job lists the run as not finished;
#  4. re-submits: only that run is submitted again, it resumes and completes;
#  5. checks that every result table equals the local engine's (scripts/compare-runs.py);
#  6. measures the overhead per Slurm task with an array of no-op tasks; shuts the cluster down.
# Where Slurm cannot run (not root, packages missing and not installable) it prints SKIPPED
# with the reason and exits 0; anything else that goes wrong exits 1. Its last line is cargo's
# summary form, `test result: ... N passed; N failed; N skipped`, so a skip reads as a skip in
# CI's summary, never as a pass.
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${CARGO_TARGET_DIR:-target}/debug"
skip() {
  echo "test-slurm: SKIPPED: $*"
  echo "test result: SKIPPED. 0 passed; 0 failed; 1 skipped (the Slurm engine: $*)"
  exit 0
}
fail() {
  echo "test-slurm: FAILED: $*" >&2
  echo "test result: FAILED. 0 passed; 1 failed; 0 skipped (the Slurm engine)"
  exit 1
}

[ "$(id -u)" = 0 ] || skip "the private cluster runs slurmctld, slurmd and munged as root; this user is $(id -un)"
for tool in sbatch squeue scontrol slurmctld slurmd munged; do
  command -v "$tool" > /dev/null || skip "'$tool' is missing (make setup installs Debian's slurm-wlm and munge where it can)"
done
[ -x "$bin/train" ] && [ -x "$bin/report" ] || fail "no binaries in $bin (run make build)"
[ -x .venv/bin/python ] || fail "no .venv (run make setup)"

work=$(mktemp -d /tmp/landmark-slurm-test.XXXXXX)
export SLURM_CONF=$work/cluster/slurm.conf
cleanup() {
  bash scripts/slurm-cluster.sh stop "$work/cluster" || true
  rm -rf "$work"
}
trap cleanup EXIT
bash scripts/slurm-cluster.sh start "$work/cluster"

# Wait until the cluster has no job left (pending, running or completing).
drain() {
  local limit=$1 waited=0
  while [ -n "$(squeue -h -o %i 2> /dev/null)" ]; do
    sleep 0.5
    waited=$((waited + 1))
    [ $waited -lt $((limit * 2)) ] || fail "jobs still queued after $limit s: $(squeue -h | head -5)"
  done
}

t0=$SECONDS
RUNS=$work/local/runs REPORT=$work/local/report ENGINE=local JOBS=2 bash scripts/reproduce.sh smoke > "$work/local.log" 2>&1 \
  || { tail -20 "$work/local.log"; fail "the local smoke reproduce failed"; }
local_s=$((SECONDS - t0))
# Every experiment's smoke runs, as the local engine counted them.
total=$(sed -n 's/^reproduce: \([0-9]*\) runs, .*/\1/p' "$work/local.log")
[ -n "$total" ] || { tail -20 "$work/local.log"; fail "the local smoke reproduce printed no run count"; }

export RUNS=$work/slurm/runs REPORT=$work/slurm/report ENGINE=slurm
victim=$RUNS/antmaze-complex/seed-1
t0=$SECONDS
bash scripts/reproduce.sh smoke > "$work/submit.log" 2>&1 || { cat "$work/submit.log"; fail "submitting failed"; }
grep -q "$total of $total run(s) submitted" "$work/submit.log" || { cat "$work/submit.log"; fail "not every run was submitted"; }
# Catch the victim's train after its first checkpoint and kill it, as a node failure would.
killed=no
for _ in $(seq 1200); do
  pid=$(pgrep -f -- "--out $victim( |$)" | head -1 || true)
  if [ -n "$pid" ] && [ -d "$victim/checkpoints/ckpt-00000002" ]; then
    kill -9 "$pid" && killed=yes
    break
  fi
  [ -f "$victim/eval.parquet" ] && break
  sleep 0.05
done
[ $killed = yes ] || fail "could not catch $victim's train mid-run"
drain 600
slurm_s=$((SECONDS - t0))
report_log=$(ls "$RUNS"/.slurm/landmark-smoke-report-*.out)
grep -q "1 of $total run(s) not finished" "$report_log" || { cat "$report_log"; fail "the report job did not list the killed run"; }
grep -q "$victim" "$report_log" || fail "the report job did not name $victim"
[ -f "$victim/eval.parquet" ] && fail "the killed run finished anyway"

bash scripts/reproduce.sh smoke > "$work/resubmit.log" 2>&1 || { cat "$work/resubmit.log"; fail "re-submitting failed"; }
grep -q "1 of $total run(s) submitted ($((total - 1)) already finished)" "$work/resubmit.log" \
  || { cat "$work/resubmit.log"; fail "re-submission did not pick exactly the unfinished run"; }
drain 300
[ -f "$victim/eval.parquet" ] || { tail -20 "$victim/log.txt"; fail "the re-submitted run did not complete"; }

.venv/bin/python scripts/compare-runs.py "$work/local/runs" "$RUNS" > "$work/compare.log" \
  || { cat "$work/compare.log"; fail "the Slurm engine's tables differ from the local engine's"; }
tail -1 "$work/compare.log"

# Overhead per task: an array of no-op tasks, two at a time on this node.
n=20
t0=$(date +%s.%N)
sbatch --parsable --array=1-$n --cpus-per-task=1 --output=/dev/null --wrap true > /dev/null
drain 120
t1=$(date +%s.%N)
per_task=$(awk -v a="$t0" -v b="$t1" -v c="$(nproc)" -v n=$n 'BEGIN {print (b - a) * c / n}')
printf 'test-slurm: smoke profile (%d runs) local %d s, Slurm %d s (first submission to an empty queue); %.2f s of Slurm overhead per task (%d no-op tasks); Slurm %s\n' \
  "$total" "$local_s" "$slurm_s" "$per_task" "$n" "$(sbatch --version | cut -d' ' -f2)"
echo "test-slurm: ok"
echo "test result: ok. 1 passed; 0 failed; 0 skipped (the Slurm engine)"
