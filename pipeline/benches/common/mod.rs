//! What every bench shares: the smoke switch.

/// Whether `BENCH_SMOKE` is set (to anything but `0`): run each case once at its smallest size,
/// to prove the bench still runs (`make test` does this), not to measure anything.
pub fn smoke() -> bool {
    std::env::var_os("BENCH_SMOKE").is_some_and(|v| v != "0")
}

/// `full` when measuring, `tiny` under [`smoke`].
pub fn sized<T>(full: T, tiny: T) -> T {
    if smoke() { tiny } else { full }
}

/// The overrides of a bench's fresh run of `total` episodes: one evaluation and checkpoint at
/// the end, no kept checkpoints (they would not fall on the bench's cadence), one thread, and
/// under [`smoke`] tiny updates, evaluations and maps.
// Every bench compiles this module; only the ones that train call this.
#[allow(dead_code)]
pub fn fresh_run_overrides(total: u64) -> Vec<String> {
    let mut sets = vec![
        format!("train.episodes={total}"),
        format!("train.eval_every={total}"),
        format!("train.checkpoint_every={total}"),
        "train.keep_every=0".to_string(),
        "train.threads=1".to_string(),
    ];
    if smoke() {
        let tiny = [
            "train.updates_per_episode=2",
            "train.eval_episodes=1",
            "planner.eval_maps=1",
            "planner.landmarks=8",
        ];
        sets.extend(tiny.map(String::from));
    }
    sets
}

/// The CPU model, core count, kernel-picking instruction sets and the source revision, for a
/// bench's first line (a figure without its machine and build cannot be compared).
pub fn machine() -> String {
    let e = landmark_core::provenance::entries();
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let dirty = if landmark_core::provenance::DIRTY == "true" { " (dirty)" } else { "" };
    format!(
        "{}, {cores} cores [{}]; revision {}{dirty}",
        e["landmark.cpu"],
        e["landmark.cpu_flags"],
        &landmark_core::provenance::REVISION[..landmark_core::provenance::REVISION.len().min(12)]
    )
}
