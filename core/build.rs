//! Embeds the git revision of the source tree, and whether it had uncommitted changes to
//! tracked files, as `LANDMARK_GIT_REVISION` and `LANDMARK_GIT_DIRTY` (`unknown` outside a git
//! checkout), for the provenance every table records (`provenance`). The script reruns when the
//! checkout's HEAD, current branch or index changes: an edit not yet staged or committed since the
//! last build is not seen (the index is what `git add` and `git commit` touch).
use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    // `--no-optional-locks`: `git status` would otherwise refresh the index it is watched by,
    // and every build after it would rerun this script and recompile the crates above it.
    let out = Command::new("git")
        .arg("--no-optional-locks")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()?;
    if !out.status.success() {
        let why = String::from_utf8_lossy(&out.stderr);
        println!("cargo:warning=git {} failed: {}", args.join(" "), why.trim());
    }
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let revision = git(&["rev-parse", "HEAD"]);
    let dirty = match &revision {
        Some(_) => {
            git(&["status", "--porcelain", "--untracked-files=no"]).map(|s| (!s.is_empty()).to_string())
        }
        None => None,
    };
    println!("cargo:rustc-env=LANDMARK_GIT_REVISION={}", revision.as_deref().unwrap_or("unknown"));
    println!("cargo:rustc-env=LANDMARK_GIT_DIRTY={}", dirty.as_deref().unwrap_or("unknown"));
    match git(&["rev-parse", "--absolute-git-dir"]) {
        Some(git_dir) => {
            let dir = Path::new(&git_dir);
            for file in ["HEAD", "index"] {
                println!("cargo:rerun-if-changed={}", dir.join(file).display());
            }
            if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
                println!("cargo:rerun-if-changed={}", dir.join(branch).display());
            }
        }
        // Git failed (or this is no checkout): watch where the workspace's HEAD would be, so a
        // build once git works again records the revision instead of keeping `unknown`.
        None => println!(
            "cargo:rerun-if-changed={}",
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../.git/HEAD").display()
        ),
    }
    println!("cargo:rerun-if-changed=build.rs");
}
