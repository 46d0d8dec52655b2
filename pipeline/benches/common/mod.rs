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

/// The CPU model and the core count, for a bench's first line (a figure without its machine
/// cannot be compared).
pub fn machine() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".to_string());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{model}, {cores} cores")
}
