//! A run folder: its layout (`landmark_core::layout`, re-exported here: [`checkpoint_dir`],
//! [`map_dir`], ...), how to open a checkpoint's learner and replay ([`load`]), and the lock
//! that keeps two writers off one folder ([`lock`]), and a run started from another's
//! checkpoint ([`fork`]).
//!
//! ```text
//! RUN/config.toml                the resolved config (every value explicit)
//! RUN/metrics.parquet            the training curves (also inside every checkpoint)
//! RUN/replay/part-NNNNN.parquet  the replay, append-only shards
//! RUN/checkpoints/ckpt-N/        learner weights, trainer.json, metrics.parquet
//! RUN/map/                       build-map's landmarks, edges and distances tables
//! RUN/maps/ckpt-N/               the map the trainer evaluated with at checkpoint N
//! RUN/eval.parquet               evaluate's table (or --out NAME)
//! RUN/ablation.parquet           ablate's table (a shard's: RUN/ablation-i-of-n.parquet;
//!                                 with --out NAME.parquet: NAME.parquet, NAME-i-of-n.parquet)
//! RUN/.lock                      the run-folder lock
//! ```
pub mod fork;
pub mod load;
pub mod lock;

pub use landmark_core::layout::*;

/// Size libtorch's and rayon's thread pools to `threads` and record, for the provenance of
/// every table this process writes, the threads, the libtorch and MuJoCo versions and the MKL
/// switches in the environment.
pub fn set_threads(threads: u32) {
    tch::set_num_threads(threads as i32);
    crate::cli::set_threads(threads);
    landmark_core::provenance::record("threads", threads);
    landmark_core::provenance::record("libtorch", env!("LANDMARK_LIBTORCH_VERSION"));
    landmark_core::provenance::record("mujoco", crate::env::sim::mujoco_version());
    // The switches that change MKL's numerics (agent::mkl).
    for var in ["LANDMARK_MKL_INTEL_PATH", "MKL_CBWR"] {
        let value = std::env::var(var).unwrap_or_else(|_| "unset".to_string());
        landmark_core::provenance::record(&format!("env.{var}"), value);
    }
}
pub use load::{Learner, Progress, Window, load_agent, load_replay, push_warm_start, read_progress};
