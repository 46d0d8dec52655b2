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
