//! The crate's error type. Every error knows the exit code a stage binary reports for it:
//! 2 for bad input (config, flags, tables, data), 1 for a failure at run time (a diverged
//! learner, an I/O error, a failure of ours or of a dependency), 130 for a run stopped on
//! request after its checkpoint; 0 is success.
use std::path::{Path, PathBuf};

/// Errors raised by the library. Binaries print the message and exit with [`Error::exit_code`].
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input from the user: an unknown name, an out-of-range value, an unusable path.
    #[error("{0}")]
    Input(String),
    /// A table that is missing, corrupt, or does not match the schema it claims.
    #[error("{path}: {message}")]
    Table {
        /// The file that was rejected.
        path: PathBuf,
        /// What was wrong with it.
        message: String,
    },
    /// Non-finite numbers in input data: a table, a replay episode, landmark coordinates.
    #[error("non-finite value: {0}")]
    NonFinite(String),
    /// A learner produced non-finite numbers (a loss, an action, a value): the run diverged.
    /// The message names the last good checkpoint where the trainer knows it.
    #[error("diverged: {0}")]
    Diverged(String),
    /// A run stopped on request (SIGINT, SIGTERM) after writing a checkpoint it resumes from.
    #[error("interrupted: {0}")]
    Interrupted(String),
    /// An operating-system error on a file that should have been usable.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder involved.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Anything else at run time: a failure of ours or of a dependency, with its cause when a
    /// dependency raised one (printed after the message by the stage binaries).
    #[error("{message}")]
    Runtime {
        /// What we were doing.
        message: String,
        /// The dependency's error.
        #[source]
        source: Option<Box<dyn std::error::Error + Send + Sync>>,
    },
}

impl Error {
    /// The process exit code a stage binary uses for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Input(_) | Error::Table { .. } | Error::NonFinite(_) => 2,
            Error::Diverged(_) | Error::Io { .. } | Error::Runtime { .. } => 1,
            // 128 + SIGINT, as shells report a process stopped by Ctrl-C.
            Error::Interrupted(_) => 130,
        }
    }

    /// A bad-input error with the given message.
    pub fn input(message: impl Into<String>) -> Self {
        Error::Input(message.into())
    }

    /// A rejected-table error for `path`.
    pub fn table(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        Error::Table { path: path.as_ref().to_path_buf(), message: message.into() }
    }

    /// A run-time failure of ours, with no cause below it.
    pub fn runtime(message: impl Into<String>) -> Self {
        Error::Runtime { message: message.into(), source: None }
    }

    /// A run-time failure while doing `message`, caused by a dependency's `source`.
    pub fn caused(
        message: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        Error::Runtime { message: message.into(), source: Some(Box::new(source)) }
    }

    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io { path: path.as_ref().to_path_buf(), source }
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
