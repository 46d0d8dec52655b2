//! Stage binaries end with an exit code, never by a signal. They leave through
//! `landmark::cli::exit`, which skips the exit-time finalisers of the native libraries they link
//! (one of them intermittently crashed `train` after its work was written): the first test shows
//! that a crashing finaliser cannot kill a process that ends that way, and would kill one that
//! ends through a plain `exit`; the second runs the stage binaries many times (short runs of
//! `train` with and without the planner, 1 and 2 threads, resumed, `build-map`, `evaluate`, bad
//! flags) and fails on any death by signal.
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set only in a child run of this test binary: then its finaliser aborts, as a crashing
/// library finaliser would.
static ARMED: AtomicBool = AtomicBool::new(false);

extern "C" fn crashing_finaliser() {
    if ARMED.load(Ordering::SeqCst) {
        std::process::abort();
    }
}

// An entry in this executable's `.fini_array`: the dynamic loader's finaliser pass (`_dl_fini`,
// where the reported crash was) runs it after `main`, as it runs the libraries' finalisers.
#[used]
#[unsafe(link_section = ".fini_array")]
static FINALISER: extern "C" fn() = crashing_finaliser;

const CHILD: &str = "LANDMARK_EXIT_TEST_CHILD";

#[test]
fn ending_through_cli_exit_skips_a_crashing_finaliser() {
    if let Ok(how) = std::env::var(CHILD) {
        ARMED.store(true, Ordering::SeqCst);
        match how.as_str() {
            "cli" => landmark::cli::exit(3),
            _ => std::process::exit(3),
        }
    }
    let child = |how: &str| {
        Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "ending_through_cli_exit_skips_a_crashing_finaliser", "--test-threads=1"])
            .env(CHILD, how)
            .output()
            .unwrap()
    };
    let quick = child("cli");
    assert_eq!((quick.status.code(), quick.status.signal()), (Some(3), None));
    // The control: a plain exit runs the finaliser, which aborts.
    let plain = child("std");
    assert_eq!(plain.status.signal(), Some(libc::SIGABRT), "{:?}", plain.status);
}

fn experiment(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../experiments")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}

/// Run `exe` with `args` in an empty environment and require a clean exit 0.
fn clean_exit(exe: &str, args: &[&str]) -> Output {
    let out = Command::new(exe).env_clear().args(args).output().expect("run stage binary");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.signal().is_none(),
        "{exe} {args:?} died by signal {:?} (core dumped: {}):\n{stderr}",
        out.status.signal(),
        out.status.core_dumped()
    );
    assert_eq!(out.status.code(), Some(0), "{exe} {args:?}:\n{stderr}");
    out
}

/// One case of [`stage_binaries_never_die_by_signal`]: a short `train` run in `tmp`, the same
/// run resumed once finished, `build-map` when it plans, and `evaluate`.
fn run_case(tmp: &Path, round: u32, config: &str, planner: bool, threads: u32) {
    let run = tmp.join(format!("{config}-{planner}-{threads}-{round}"));
    let run_s = run.to_str().unwrap();
    let seed = format!("train.seed={}", round + 1);
    let threads = format!("train.threads={threads}");
    let planner_set = format!("planner.enabled={planner}");
    let cfg = experiment(config);
    let mut args = vec!["--config", cfg.as_str(), "--out", run_s];
    for set in [
        "train.episodes=12",
        "train.warmup_episodes=2",
        "train.updates_per_episode=10",
        "train.checkpoint_every=6",
        "train.eval_every=6",
        "train.eval_episodes=2",
        "planner.warmup_episodes=4",
        "planner.eval_maps=1",
        seed.as_str(),
        threads.as_str(),
        planner_set.as_str(),
    ] {
        args.extend(["--set", set]);
    }
    clean_exit(env!("CARGO_BIN_EXE_train"), &args);
    // A finished run resumed exits at once, through the same teardown.
    args.push("--resume");
    clean_exit(env!("CARGO_BIN_EXE_train"), &args);
    if planner {
        clean_exit(env!("CARGO_BIN_EXE_build-map"), &["--run", run_s]);
    }
    let setting = if planner { "both" } else { "off" };
    clean_exit(env!("CARGO_BIN_EXE_evaluate"), &["--run", run_s, "--planner", setting, "--episodes", "2"]);
}

#[test]
fn stage_binaries_never_die_by_signal() {
    let tmp = tempfile::tempdir().unwrap();
    let mut cases = Vec::new();
    for round in 0..3u32 {
        for (config, planner) in [("reach2d", true), ("reach2d", false), ("fourroom", false)] {
            for threads in [1, 2] {
                cases.push((round, config, planner, threads));
            }
        }
    }
    // Two cases at a time (each thread every other case): each is a chain of short processes,
    // mostly libtorch's start-up.
    let runs: usize = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..2)
            .map(|first| {
                let cases = &cases;
                let tmp = tmp.path();
                scope.spawn(move || {
                    let mine = cases.iter().skip(first).step_by(2);
                    mine.map(|&(round, config, planner, threads)| {
                        run_case(tmp, round, config, planner, threads)
                    })
                    .count()
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().expect("a case failed")).sum()
    });
    assert_eq!(runs, 18);
    // Help, and bad flags (exit 2), end the same way.
    for exe in [env!("CARGO_BIN_EXE_train"), env!("CARGO_BIN_EXE_evaluate"), env!("CARGO_BIN_EXE_ablate")] {
        clean_exit(exe, &["--help"]);
        let bad = Command::new(exe).env_clear().arg("--no-such-flag").output().unwrap();
        assert_eq!((bad.status.code(), bad.status.signal()), (Some(2), None), "{exe}");
    }
}
