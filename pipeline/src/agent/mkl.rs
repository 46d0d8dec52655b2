//! Which code path Intel MKL takes on AMD processors.
//!
//! libtorch's CPU wheels link MKL for `f32` matrix products. On an AMD processor MKL picks its
//! generic `mkl_blas_def_sgemm_kernel_0_zen` whatever the vector units: on one Zen 5 core that
//! kernel was 59% of a DDPG update's time, and the update took 1.7× as long as with MKL's own
//! AVX-512 path (`perf` and `cargo test --bench ddpg_update -- 1`, BENCHMARKS.md, "Where a
//! DDPG update's time goes"). MKL asks `mkl_serv_intel_cpu_true()` whether it runs on an Intel
//! CPU. Every binary of this package defines that symbol and exports it (build.rs), so the
//! dynamic linker resolves libtorch's call to this one: with `LANDMARK_MKL_INTEL_PATH=1` it
//! answers yes and MKL dispatches on the CPU's own features (AVX-512 on Zen 4 and 5, AVX2 on
//! Zen 1–3); otherwise it returns MKL's own answer, so nothing changes unless asked.
//!
//! Opt-in because the matrix products then round differently on AMD machines (as they do on
//! another CPU), MKL's AVX-512 kernels can differ in the last bit between two processes
//! computing the same product, and that the paper runs learn the same with it is not yet
//! measured.
use std::ffi::c_void;
use std::sync::OnceLock;

/// The environment variable that turns MKL's Intel code path on (`1`).
pub const INTEL_PATH_ENV: &str = "LANDMARK_MKL_INTEL_PATH";

/// Whether this process asked for MKL's Intel code path.
pub fn intel_path_requested() -> bool {
    std::env::var_os(INTEL_PATH_ENV).is_some_and(|v| v == "1")
}

/// MKL's "is this an Intel CPU?" probe, interposed: see the module documentation.
#[unsafe(no_mangle)]
pub extern "C" fn mkl_serv_intel_cpu_true() -> i32 {
    static ANSWER: OnceLock<i32> = OnceLock::new();
    *ANSWER.get_or_init(|| {
        if intel_path_requested() {
            return 1;
        }
        // SAFETY: `dlsym(RTLD_NEXT, …)` looks the name up in the objects loaded after this
        // binary (libtorch's MKL); the symbol there has this function's signature.
        unsafe {
            let next = libc::dlsym(libc::RTLD_NEXT, c"mkl_serv_intel_cpu_true".as_ptr());
            if next.is_null() {
                0
            } else {
                std::mem::transmute::<*mut c_void, extern "C" fn() -> i32>(next)()
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_probe_this_binary_exports_is_the_one_libtorch_resolves() {
        // The global lookup (what libtorch's call resolves to) finds this binary's definition,
        // not MKL's: without the exported symbol (build.rs) it would find libtorch's.
        let _ = tch::Tensor::zeros([1], (tch::Kind::Float, tch::Device::Cpu)); // libtorch is loaded
        // SAFETY: a plain symbol lookup.
        let found = unsafe { libc::dlsym(libc::RTLD_DEFAULT, c"mkl_serv_intel_cpu_true".as_ptr()) };
        assert_eq!(found as usize, mkl_serv_intel_cpu_true as *const () as usize);
        // MKL's own definition is still there behind it, for the default answer.
        // SAFETY: as above.
        let next = unsafe { libc::dlsym(libc::RTLD_NEXT, c"mkl_serv_intel_cpu_true".as_ptr()) };
        assert!(!next.is_null(), "libtorch's MKL probe is not behind ours");
        assert_ne!(next as usize, found as usize);
    }
}
