#!/usr/bin/env bash
# Runs every paper experiment for the profile given (quick | paper | smoke) into
# runs/<profile>/<experiment>/seed-<n>/, then writes the report (report/<profile>/index.md).
#
# Per run: train (resuming a run that stopped), build the landmark map, evaluate with and
# without the planner, and the experiment's extra step (multi-level evaluation, ablation sweep,
# or AntMaze's sweeps over its kept checkpoints: scripts/checkpoint-sweeps.sh).
# Experiments with a planner also run as `<name>-her`, the same config with the planner off
# (the HER baseline). A run whose last step is done is skipped, so re-running resumes.
#
# ENGINE=local (default): JOBS runs in parallel (default 2, one per core; each run is
# single-threaded). Each run's output goes to its folder's log.txt; this script prints one line
# per run started and done. A run that fails (a stage exits non-zero or dies by a signal) is
# reported FAILED and the script exits 1 after the report; re-running resumes it, and
# `train --resume` on a run whose training had finished returns at once.
#
# ENGINE=slurm: submits one Slurm array task per unfinished run (the same chain as above, via
# `reproduce.sh PROFILE --task I`), the ablation sweeps as arrays of `ablate --shard` tasks with a
# merge job after them, and the report as a job that runs after all of them (afterany) and lists
# the runs that did not finish. It prints the job ids and returns; `squeue` shows progress.
# Tasks ask for --cpus-per-task = the run's `train.threads`, are requeued after a preemption
# (--requeue) and, ahead of a time limit (SIGUSR1 120 s before), requeue themselves to resume
# from their last checkpoint. SLURM_ARGS adds sbatch flags to every job (e.g.
# "--partition=cpu --account=lab --time=12:00:00 --mem=8G"); sbatch's own SBATCH_* input
# variables apply too. Logs: each run's log.txt, and Slurm's own output in RUNS/.slurm/.
# Re-submitting skips finished runs and resumes the others.
set -euo pipefail
cd "$(dirname "$0")/.."
profile=${1:-quick}
case "$profile" in
  quick | paper | smoke) ;;
  *) echo "reproduce: unknown profile '$profile' (quick | paper | smoke)" >&2; exit 2 ;;
esac
mode=${2:-all}
engine=${ENGINE:-local}
case "$engine" in
  local | slurm) ;;
  *) echo "reproduce: unknown ENGINE '$engine' (local | slurm)" >&2; exit 2 ;;
esac
jobs=${JOBS:-2}
bin="${CARGO_TARGET_DIR:-target}/debug"
# RUNS and REPORT move the runs and the report elsewhere (tests use them).
root=${RUNS:-runs/$profile}
report_dir=${REPORT:-report/$profile}

# name | config | seeds (quick and smoke) | HER baseline too (`her`), or a hierarchical learner
# that has no landmark planner (`hier`: trained and evaluated without it) | extra step
# The quick seeds keep the whole profile near an hour on 2 cores; the paper profile uses the
# config's own seed list (1 2 3).
experiments=(
  "reach2d|reach2d|1 2 3|her|"
  "fourroom|fourroom|1 2 3||"
  "push2d|push2d|1 2|her|"
  "pointmaze|pointmaze|1|her|"
  "antmaze|antmaze|1|her|checkpoints"
  "antmaze-complex|antmaze-complex|1|her|"
  "acrobot|acrobot|1|her|"
  "fetch-reach-blocked|fetch-reach-blocked|1|her|"
  "fetch-push|fetch-push|1|her|"
  "antmaze-large|antmaze-large|1||"
  "antmaze-large-dense|antmaze-large-dense|1||"
  "antmaze-large-hiro|antmaze-large-hiro|1|hier|"
  "antmaze-large-hiro-dense|antmaze-large-hiro-dense|1|hier|"
  "antmaze-large-hac|antmaze-large-hac|1|hier|"
  "antmaze-levels|antmaze-levels|1||levels"
  "antmaze-fps|antmaze-fps|1||samplers"
  "reach2d-heatmap|reach2d-heatmap|1||heatmap"
)

# The ablation sweep of an extra step, as `ablate` flags (τ in steps; smoke sweeps stay tiny).
sweep() {
  case "$1:$profile" in
    samplers:smoke) echo "--taus 48 --landmarks 4,8 --samplers fps,uniform --seeds 1 --episodes 1" ;;
    heatmap:smoke) echo "--taus 2,4 --landmarks 4,8 --samplers fps --seeds 1 --episodes 1" ;;
    samplers:*) echo "--taus 48 --landmarks 25,50,100 --samplers fps,uniform --seeds 1,2 --episodes 2" ;;
    heatmap:*) echo "--taus 2,3,4,6,8 --landmarks 25,50,100,200 --samplers fps --seeds 1 --episodes 5" ;;
  esac
}
# Shards a Slurm sweep is split into.
shards=${SHARDS:-4}

queue=()
for entry in "${experiments[@]}"; do
  IFS='|' read -r name config quick_seeds her extra <<< "$entry"
  seeds=$quick_seeds
  [ "$profile" = paper ] && seeds="1 2 3"
  for seed in $seeds; do
    main=on
    [ "$her" = hier ] && main=off
    queue+=("$name|$config|$seed|$extra|$main")
    [ "$her" = her ] && queue+=("$name-her|$config|$seed||off")
  done
done
total=${#queue[@]}

run_dir() { echo "$root/$1/seed-$2"; }

# Whether a run's whole chain is done: evaluated, and its sweep merged where it has one.
run_done() {
  local run=$1 extra=$2
  [ -f "$run/eval.parquet" ] || return 1
  case "$extra" in
    samplers | heatmap) [ -f "$run/ablation.parquet" ] ;;
    checkpoints) [ -f "$run/ablation-heatmap.parquet" ] ;;
  esac
}

# Train, map and evaluate one run; every step is skipped when its output exists. With
# `with_sweep` = yes the run's ablation sweep follows (the Slurm engine shards it instead).
run_chain() {
  local name=$1 config=$2 seed=$3 extra=$4 planner=$5 with_sweep=$6
  local run
  run=$(run_dir "$name" "$seed")
  mkdir -p "$run"
  local args=(--config "experiments/$config.toml" --profile "$profile" --set "train.seed=$seed" --out "$run")
  [ "$planner" = off ] && args+=(--set planner.enabled=false)
  {
    if [ -f "$run/eval.parquet" ]; then
      :
    elif [ -f "$run/config.toml" ]; then
      "$bin/train" "${args[@]}" --resume
    else
      "$bin/train" "${args[@]}"
    fi
    local setting=both
    [ "$planner" = off ] && setting=off
    if [ ! -f "$run/eval.parquet" ]; then
      [ "$planner" = off ] || "$bin/build-map" --run "$run"
      local levels=()
      [ "$extra" = levels ] && levels=(--levels)
      "$bin/evaluate" --run "$run" --planner "$setting" "${levels[@]}"
    fi
    if [ "$with_sweep" = yes ] && [ -n "$(sweep "$extra")" ]; then
      # shellcheck disable=SC2046 # the sweep's flags split into words on purpose
      "$bin/ablate" --run "$run" $(sweep "$extra")
    fi
    if [ "$with_sweep" = yes ] && [ "$extra" = checkpoints ]; then
      bash scripts/checkpoint-sweeps.sh "$profile" "$run"
    fi
  } >> "$run/log.txt" 2>&1
}

# The runs not done, one line each: "index run-folder".
unfinished() {
  local i=0 item name config seed extra planner
  for item in "${queue[@]}"; do
    IFS='|' read -r name config seed extra planner <<< "$item"
    run_done "$(run_dir "$name" "$seed")" "$extra" || echo "$i $(run_dir "$name" "$seed")"
    i=$((i + 1))
  done
}

write_report() {
  local missing
  missing=$(unfinished)
  if [ -n "$missing" ]; then
    echo "reproduce: $(echo "$missing" | wc -l) of $total run(s) not finished:"
    echo "$missing" | cut -d' ' -f2- | sed 's/^/  /'
  fi
  "$bin/report" --runs "$root" --out "$report_dir"
}

# --- modes used by the Slurm jobs -------------------------------------------------------------
if [ "$mode" = --task ]; then
  index=${3:?--task needs the run index}
  IFS='|' read -r name config seed extra planner <<< "${queue[$index]}"
  if [ -n "${SLURM_JOB_ID:-}" ]; then
    # Ahead of the time limit Slurm sends USR1 (--signal): stop the stage running (SIGTERM: train
    # writes a checkpoint and exits, which ends the chain), then requeue, so the task resumes
    # from that checkpoint in a new allocation. The chain runs in the background so the trap can
    # fire; pkill is procps'.
    trap 'pkill -TERM -P "$chain"; wait "$chain" || true; scontrol requeue "${SLURM_ARRAY_JOB_ID:-$SLURM_JOB_ID}_${SLURM_ARRAY_TASK_ID:-0}"; exit 0' USR1
    run_chain "$name" "$config" "$seed" "$extra" "$planner" no &
    chain=$!
    wait "$chain"
  else
    run_chain "$name" "$config" "$seed" "$extra" "$planner" no
  fi
  exit
fi
if [ "$mode" = --report ]; then
  write_report
  exit
fi

# --- the Slurm engine ---------------------------------------------------------------------------
if [ "$engine" = slurm ]; then
  command -v sbatch > /dev/null || { echo "reproduce: ENGINE=slurm but sbatch is not on PATH" >&2; exit 2; }
  mkdir -p "$root/.slurm"
  # shellcheck disable=SC2206 # SLURM_ARGS is a list of flags
  common=(--parsable --output="$root/.slurm/%x-%A_%a.out" ${SLURM_ARGS:-})
  env_vars="RUNS=$root,REPORT=$report_dir,CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-target},ENGINE=slurm"
  threads_of() { awk -F= '/^\[train\]/ {t = 1; next} /^\[/ {t = 0} t && $1 ~ /^threads *$/ {gsub(/ /, "", $2); print $2; exit}' "experiments/$1.toml"; }
  # One array per CPU count (all experiments use 1 thread today), one task per unfinished run;
  # the task id is the run's index in the queue.
  declare -A arrays task_job
  pending=()
  while read -r index run; do
    [ -n "$index" ] || continue
    pending+=("$index")
    IFS='|' read -r name config seed extra planner <<< "${queue[$index]}"
    cpus=$(threads_of "$config")
    # Configs that extend another inherit its threads; 1 when neither says.
    arrays[${cpus:-1}]+="$index,"
  done < <(unfinished)
  deps=()
  for cpus in "${!arrays[@]}"; do
    list=${arrays[$cpus]%,}
    job=$(sbatch "${common[@]}" --job-name="landmark-$profile" --array="$list" --cpus-per-task="$cpus" \
      --requeue --signal=B:USR1@120 --export="ALL,$env_vars" \
      --wrap "exec bash scripts/reproduce.sh $profile --task \$SLURM_ARRAY_TASK_ID")
    job=${job%%;*}
    deps+=("$job")
    for index in ${list//,/ }; do task_job[$index]=$job; done
    echo "reproduce: submitted job $job, tasks $list ($cpus CPU(s) each)"
  done
  for index in "${pending[@]}"; do
    IFS='|' read -r name config seed extra planner <<< "${queue[$index]}"
    run=$(run_dir "$name" "$seed")
    if [ "$extra" = checkpoints ]; then
      sweeps_job=$(sbatch "${common[@]}" --job-name="landmark-$profile-checkpoints" \
        --dependency="afterok:${task_job[$index]}_$index" --requeue --export="ALL,$env_vars" \
        --wrap "bash scripts/checkpoint-sweeps.sh $profile $run >> $run/log.txt 2>&1")
      sweeps_job=${sweeps_job%%;*}
      echo "reproduce: submitted the checkpoint sweeps of $run (job $sweeps_job)"
      deps+=("$sweeps_job")
      continue
    fi
    [ -n "$(sweep "$extra")" ] || continue
    # The sweep's shards after the run's chain, then the merge (an unsharded ablate call gathers
    # the shard files and runs any cell still missing).
    shard_job=$(sbatch "${common[@]}" --job-name="landmark-$profile-sweep" --array="1-$shards" \
      --dependency="afterok:${task_job[$index]}_$index" --requeue --export="ALL,$env_vars" \
      --wrap "$bin/ablate --run $run $(sweep "$extra") --shard \$SLURM_ARRAY_TASK_ID/$shards >> $run/log.txt 2>&1")
    shard_job=${shard_job%%;*}
    merge_job=$(sbatch "${common[@]}" --job-name="landmark-$profile-merge" --dependency="afterany:$shard_job" \
      --requeue --export="ALL,$env_vars" --wrap "$bin/ablate --run $run $(sweep "$extra") >> $run/log.txt 2>&1")
    merge_job=${merge_job%%;*}
    echo "reproduce: submitted the sweep of $run ($shards shards: job $shard_job; merge: job $merge_job)"
    deps+=("$shard_job" "$merge_job")
  done
  submitted=${#pending[@]}
  after=()
  [ ${#deps[@]} -gt 0 ] && after=(--dependency="afterany:$(IFS=:; echo "${deps[*]}")")
  report_job=$(sbatch "${common[@]}" --job-name="landmark-$profile-report" "${after[@]}" \
    --export="ALL,$env_vars" --wrap "bash scripts/reproduce.sh $profile --report")
  echo "reproduce: $submitted of $total run(s) submitted ($((total - submitted)) already finished); report: job ${report_job%%;*} -> $report_dir/index.md"
  exit 0
fi

# --- the local engine ---------------------------------------------------------------------------
started=0
finished=0
failed=0
t0=$SECONDS
declare -A names
wait_one() {
  local pid
  if wait -n -p pid; then
    finished=$((finished + 1))
    echo "reproduce: [$finished/$total] done ${names[$pid]} ($((SECONDS - t0)) s)"
  else
    failed=$((failed + 1))
    finished=$((finished + 1))
    echo "reproduce: [$finished/$total] FAILED ${names[$pid]}: see its log.txt" >&2
  fi
}
# Count outstanding runs ourselves: `jobs -r` omits a run that has ended but not been waited
# for, and its status (a crash) would then never be counted.
for item in "${queue[@]}"; do
  IFS='|' read -r name config seed extra planner <<< "$item"
  while [ $((started - finished)) -ge "$jobs" ]; do wait_one; done
  started=$((started + 1))
  echo "reproduce: [$started/$total] start $(run_dir "$name" "$seed")"
  run_chain "$name" "$config" "$seed" "$extra" "$planner" yes &
  names[$!]=$(run_dir "$name" "$seed")
done
while [ "$finished" -lt "$started" ]; do wait_one; done

echo "reproduce: $total runs, $failed failed, $((SECONDS - t0)) s; writing the report"
"$bin/report" --runs "$root" --out "$report_dir"
[ "$failed" -eq 0 ] || { echo "reproduce: $failed run(s) failed; re-run to resume them" >&2; exit 1; }
