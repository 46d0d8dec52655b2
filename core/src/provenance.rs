//! Where a table came from, written into every table's footer by [`crate::table::TableMeta::new`]
//! under `landmark.*` keys: the build (git revision and dirty flag, embedded by `build.rs`; the
//! crate version), the machine (CPU model and the instruction sets that pick kernels), the
//! process's command line, and what the process [`record`]s (threads, the libtorch and MuJoCo
//! versions, set by the stages).
use std::collections::BTreeMap;
use std::sync::{LazyLock, Mutex};

/// Git revision of the source tree the binary was built from (`unknown` outside a checkout).
pub const REVISION: &str = env!("LANDMARK_GIT_REVISION");

/// Whether tracked files differed from that revision when it was built (`true`, `false` or
/// `unknown`; see `core/build.rs` for when it is refreshed).
pub const DIRTY: &str = env!("LANDMARK_GIT_DIRTY");

/// The instruction sets whose presence changes which kernels run (Floyd–Warshall, MKL,
/// bfloat16), as `/proc/cpuinfo` names them.
const KERNEL_FLAGS: &[&str] = &["avx2", "fma", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16"];

static RECORDED: LazyLock<Mutex<BTreeMap<String, String>>> = LazyLock::new(Default::default);

/// CPU model and kernel-picking flags, read once.
static MACHINE: LazyLock<(String, String)> = LazyLock::new(|| {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |name: &str| {
        info.lines()
            .find(|l| l.split(':').next().is_some_and(|k| k.trim() == name))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
    };
    let model = field("model name").unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let flags = field("flags").unwrap_or_default();
    let have: Vec<&str> =
        KERNEL_FLAGS.iter().copied().filter(|f| flags.split(' ').any(|x| x == *f)).collect();
    (model, have.join(" "))
});

/// Record `value` under `landmark.<key>` for the tables this process writes from now on.
pub fn record(key: &str, value: impl ToString) {
    RECORDED.lock().unwrap_or_else(|e| e.into_inner()).insert(format!("landmark.{key}"), value.to_string());
}

/// The process's command line, each argument quoted where a shell would need it.
pub fn command_line() -> String {
    std::env::args().map(|a| shell_quote(&a)).collect::<Vec<_>>().join(" ")
}

fn shell_quote(arg: &str) -> String {
    let plain = !arg.is_empty() && arg.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain { arg.to_string() } else { format!("'{}'", arg.replace('\'', r"'\''")) }
}

/// Every provenance entry, by key.
pub fn entries() -> BTreeMap<String, String> {
    let mut out = RECORDED.lock().unwrap_or_else(|e| e.into_inner()).clone();
    let (model, flags) = &*MACHINE;
    for (key, value) in [
        ("landmark.revision", REVISION.to_string()),
        ("landmark.dirty", DIRTY.to_string()),
        ("landmark.version", env!("CARGO_PKG_VERSION").to_string()),
        ("landmark.cpu", model.clone()),
        ("landmark.cpu_flags", flags.clone()),
        ("landmark.command", command_line()),
    ] {
        out.insert(key.to_string(), value);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn provenance_names_the_build_the_machine_and_what_was_recorded() {
        record("test_key", 42);
        let e = entries();
        assert_eq!(e["landmark.test_key"], "42");
        // Built from a git checkout: a 40-digit revision and a definite dirty flag (from a
        // source tarball: both unknown).
        let hex = REVISION.len() == 40 && REVISION.chars().all(|c| c.is_ascii_hexdigit());
        assert!(hex && ["true", "false"].contains(&DIRTY) || (REVISION, DIRTY) == ("unknown", "unknown"));
        assert!(!e["landmark.cpu"].is_empty() && e["landmark.command"].contains("landmark_core"));
        assert_eq!(shell_quote("a b'c"), r"'a b'\''c'");
        assert_eq!(shell_quote("--set=x.y"), "--set=x.y");
    }
}
