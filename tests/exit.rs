//! Stage binaries end by returning an exit code, never by a signal: many short runs of `train`
//! (with and without the planner, 1 and 2 threads), `build-map` and `evaluate`, each of which
//! must exit 0. A process that dies at teardown (a library's exit-time destructor crashing
//! after all the work is written) fails here, not in a user's `make reproduce`.
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Command, Output};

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

#[test]
fn stage_binaries_never_die_by_signal() {
    let tmp = tempfile::tempdir().unwrap();
    let mut runs = 0;
    for round in 0..3u32 {
        for (config, planner) in [("reach2d", true), ("reach2d", false), ("fourroom", false)] {
            for threads in [1, 2] {
                let run = tmp.path().join(format!("{config}-{planner}-{threads}-{round}"));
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
                clean_exit(
                    env!("CARGO_BIN_EXE_evaluate"),
                    &["--run", run_s, "--planner", setting, "--episodes", "2"],
                );
                runs += 1;
            }
        }
    }
    assert_eq!(runs, 18);
}
