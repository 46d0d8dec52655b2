//! The run-folder lock: every stage that writes into a run folder holds an OS file lock on
//! `RUN/.lock` while it works, so two writers never share a folder.
//!
//! The lock is `flock(2)` (through [`std::fs::File::try_lock`]): the kernel releases it when the
//! holding process ends, however it ends, so a `kill -9` leaves no stale lock behind. Stages take
//! it exclusively, except a sharded `ablate`, which only reads the run and writes its own shard
//! table: shards share the run lock (so they run side by side, and no exclusive writer runs
//! beside them) and each holds an exclusive lock on its shard's own lock file.
//!
//! The lock file holds one line per holder, `pid stage`, so a refused writer can name them.
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// File name of the run lock inside a run folder.
pub const FILE: &str = ".lock";

/// How a stage holds the run folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// The only process in the folder.
    Exclusive,
    /// Beside other shared holders, never beside an exclusive one.
    Shared,
}

/// A held lock; dropping it releases the lock.
#[derive(Debug)]
pub struct RunLock {
    _file: File,
    path: PathBuf,
}

impl RunLock {
    /// Lock `run` (created if missing) for `stage`, or fail at once with an [`Error::Input`]
    /// naming the holders' pids.
    pub fn acquire(run: &Path, stage: &str, access: Access) -> Result<RunLock> {
        std::fs::create_dir_all(run)
            .map_err(|e| Error::input(format!("cannot write to {}: {e}", run.display())))?;
        lock_file(&run.join(FILE), run, stage, access)
    }

    /// Lock the file `name` inside `run` exclusively for `stage` (a shard's own lock).
    pub fn acquire_named(run: &Path, name: &str, stage: &str) -> Result<RunLock> {
        lock_file(&run.join(name), run, stage, Access::Exclusive)
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

fn lock_file(path: &Path, run: &Path, stage: &str, access: Access) -> Result<RunLock> {
    // Never truncate on open: the file names the current holders until the lock is ours.
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|e| Error::input(format!("cannot write to {}: {e}", run.display())))?;
    let attempt = match access {
        Access::Exclusive => file.try_lock(),
        Access::Shared => file.try_lock_shared(),
    };
    match attempt {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            let why = match access {
                _ if path.file_name() != Some(FILE.as_ref()) => "the same work is already running there",
                Access::Exclusive => "it needs the folder to itself",
                Access::Shared => "it cannot run beside a writer",
            };
            return Err(Error::input(format!(
                "{} is in use by {}; wait for it to finish or stop it (`{stage}`: {why})",
                run.display(),
                holders(&mut file)
            )));
        }
        Err(TryLockError::Error(e)) => return Err(Error::io(path, e)),
    }
    let line = format!("{} {stage}\n", std::process::id());
    let written = match access {
        // Sole holder: the file names only us.
        Access::Exclusive => file.set_len(0).and_then(|()| file.write_all(line.as_bytes())),
        // Other shared holders may be listed; add ourselves after them.
        Access::Shared => file.seek(SeekFrom::End(0)).and_then(|_| file.write_all(line.as_bytes())),
    };
    written.map_err(|e| Error::io(path, e))?;
    Ok(RunLock { _file: file, path: path.to_path_buf() })
}

/// "pid 123 (train)" for each live process the lock file names; lines of processes that have
/// ended (a shared holder's line outlives it) are left out.
fn holders(file: &mut File) -> String {
    let mut text = String::new();
    let _ = file.read_to_string(&mut text);
    let live: Vec<String> = text
        .lines()
        .filter_map(|l| {
            let (pid, stage) = l.split_once(' ')?;
            let pid: u32 = pid.parse().ok()?;
            Path::new(&format!("/proc/{pid}")).exists().then(|| format!("pid {pid} ({stage})"))
        })
        .collect();
    if live.is_empty() {
        "another process".to_string()
    } else {
        format!("another process: {}", live.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_exclusive_holder_is_refused_naming_the_first() {
        let dir = tempfile::tempdir().unwrap();
        let held = RunLock::acquire(dir.path(), "train", Access::Exclusive).unwrap();
        let err = RunLock::acquire(dir.path(), "evaluate", Access::Exclusive).unwrap_err();
        let msg = err.to_string();
        assert_eq!(err.exit_code(), 2);
        assert!(msg.contains(&format!("pid {} (train)", std::process::id())), "{msg}");
        assert!(msg.contains("(`evaluate`: it needs the folder to itself)"), "{msg}");
        let msg = RunLock::acquire(dir.path(), "ablate", Access::Shared).unwrap_err().to_string();
        assert!(msg.contains("(`ablate`: it cannot run beside a writer)"), "{msg}");
        drop(held);
        RunLock::acquire(dir.path(), "evaluate", Access::Exclusive).unwrap();
    }

    #[test]
    fn shared_holders_coexist_and_keep_exclusive_ones_out() {
        let dir = tempfile::tempdir().unwrap();
        let a = RunLock::acquire(dir.path(), "ablate 1/2", Access::Shared).unwrap();
        let b = RunLock::acquire(dir.path(), "ablate 2/2", Access::Shared).unwrap();
        let msg = RunLock::acquire(dir.path(), "train", Access::Exclusive).unwrap_err().to_string();
        assert!(msg.contains("(ablate 1/2)") && msg.contains("(ablate 2/2)"), "{msg}");
        drop((a, b));
        let c = RunLock::acquire(dir.path(), "train", Access::Exclusive).unwrap();
        // The exclusive holder's file names it alone.
        let text = std::fs::read_to_string(c.path()).unwrap();
        assert_eq!(text, format!("{} train\n", std::process::id()));
    }

    #[test]
    fn a_named_lock_is_separate_from_the_run_lock() {
        let dir = tempfile::tempdir().unwrap();
        let _run = RunLock::acquire(dir.path(), "ablate 1/2", Access::Shared).unwrap();
        let _one = RunLock::acquire_named(dir.path(), ".lock-ablation-1-of-2", "ablate 1/2").unwrap();
        let msg = RunLock::acquire_named(dir.path(), ".lock-ablation-1-of-2", "ablate 1/2")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("(`ablate 1/2`: the same work is already running there)"), "{msg}");
        RunLock::acquire_named(dir.path(), ".lock-ablation-2-of-2", "ablate 2/2").unwrap();
    }
}
