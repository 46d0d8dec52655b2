//! Embeds run-time search paths for libtorch and libmujoco into every binary and test of this
//! package, so nothing needs LD_LIBRARY_PATH. The paths come from torch-sys (`links = "tch"`
//! exports DEP_TCH_LIBTORCH_LIB) and from MUJOCO_DYNAMIC_LINK_DIR, which .cargo/config.toml sets.
//! Also exports `agent::mkl`'s probe from every binary.
use std::path::{Path, PathBuf};

fn rpath(dir: &str) -> PathBuf {
    // Canonicalise: .deps/libtorch is a link into the venv, and libtorch finds its CUDA runtime
    // wheels relative to its real location ($ORIGIN/../../nvidia/...).
    let real = Path::new(dir).canonicalize().unwrap_or_else(|_| Path::new(dir).to_path_buf());
    println!("cargo:rustc-link-arg=-Wl,-rpath,{}", real.display());
    real
}

fn main() {
    // `agent::mkl` interposes MKL's CPU-vendor probe: keep the symbol and export it, so the
    // dynamic linker resolves libtorch's call to ours.
    println!("cargo:rustc-link-arg=-Wl,--undefined=mkl_serv_intel_cpu_true");
    println!("cargo:rustc-link-arg=-Wl,--export-dynamic-symbol=mkl_serv_intel_cpu_true");
    println!("cargo:rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    match std::env::var("DEP_TCH_LIBTORCH_LIB") {
        Ok(dir) => {
            // Where `agent::load_cuda` looks for libtorch_cuda.so by default.
            let real = rpath(&dir);
            println!("cargo:rustc-env=LANDMARK_LIBTORCH_LIB={}", real.display());
            // The version the tables' provenance names: torch's version.py beside lib/.
            let version = std::fs::read_to_string(real.join("../version.py"))
                .ok()
                .and_then(|text| {
                    let line = text.lines().find(|l| l.starts_with("__version__"))?;
                    Some(line.split(['\'', '"']).nth(1)?.to_string())
                })
                .unwrap_or_else(|| "unknown".to_string());
            println!("cargo:rustc-env=LANDMARK_LIBTORCH_VERSION={version}");
        }
        Err(_) => {
            println!("cargo:rustc-env=LANDMARK_LIBTORCH_VERSION=unknown");
            println!("cargo:warning=torch-sys did not export its libtorch folder; run `make setup`")
        }
    }
    match std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        Ok(dir) => {
            rpath(&dir);
        }
        Err(_) => println!("cargo:warning=MUJOCO_DYNAMIC_LINK_DIR is not set; run `make setup`"),
    }
}
