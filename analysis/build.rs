//! Run-time search paths for libtorch and libmujoco, which the `landmark` library links: the
//! report binary and the tests load them without LD_LIBRARY_PATH, as the pipeline's own
//! binaries do (pipeline/build.rs). The folders come from .cargo/config.toml's env.
use std::path::Path;

fn rpath(dir: &Path) {
    let real = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    println!("cargo:rustc-link-arg=-Wl,-rpath,{}", real.display());
}

fn main() {
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    println!("cargo:rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("LIBTORCH") {
        rpath(&Path::new(&dir).join("lib"));
    }
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        rpath(Path::new(&dir));
    }
}
