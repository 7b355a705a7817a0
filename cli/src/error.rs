//! The study engine's one error type: every variant says what failed and where (file, line,
//! field, value), and [`Error::class`] sorts it for the command line's exit codes.

use std::path::PathBuf;

/// What went wrong in the study engine.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read, written, created or renamed.
    #[error("{action} {}: {source}", path.display())]
    Io {
        /// What was being done (`reading`, `writing`, `creating`, …).
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A file's content is wrong: `FILE:LINE: message` (line 0 when the whole file is meant).
    #[error("{}{}: {message}", path.display(), if *line > 0 { format!(":{line}") } else { String::new() })]
    File {
        /// The file.
        path: PathBuf,
        /// The line (1 = the header of a CSV), 0 for the whole file.
        line: u64,
        /// What is wrong, naming the column or field and the value.
        message: String,
    },
    /// A value given by the caller (a flag, a setting) is out of range or malformed.
    #[error("{field} {value}: {reason}")]
    Invalid {
        /// The flag or field (`--height`, `theta`, …).
        field: String,
        /// The value as given.
        value: String,
        /// What it must be.
        reason: String,
    },
    /// A resumed session was started with other settings.
    #[error("{} was started with {field} {stored}, not {given}", path.display())]
    Mismatch {
        /// The session record.
        path: PathBuf,
        /// The setting (`--budget`, `--seed`, …).
        field: &'static str,
        /// What the record holds.
        stored: String,
        /// What was given now.
        given: String,
    },
    /// Another process holds the lock of a state file or session folder.
    #[error("{} is in use by process {pid} (nothing was changed)", path.display())]
    Locked {
        /// The locked file or folder.
        path: PathBuf,
        /// The process that holds it (0 when unknown).
        pid: u32,
    },
    /// A DMP could not be learned, set up or stepped.
    #[error("{context}: {source}")]
    Dmp {
        /// Where (file, cycle, flag).
        context: String,
        /// The `dmps` error.
        #[source]
        source: dmps::DmpError,
    },
    /// The optimiser refused a call or a state.
    #[error("{context}: {source}")]
    Glis {
        /// Where.
        context: String,
        /// The `glis` error.
        #[source]
        source: glis::GlispError,
    },
    /// The metrics could not be computed.
    #[error("{context}: {source}")]
    Metrics {
        /// Where (the files, the participant).
        context: String,
        /// The `ergo-metrics` error.
        #[source]
        source: ergo_metrics::MetricsError,
    },
    /// The robot, its connection or the simulator failed.
    #[error("{context}: {source}")]
    Robot {
        /// What was being done.
        context: String,
        /// The `ur-rtde` error.
        #[source]
        source: ur_rtde::Error,
    },
    /// The hand source failed (no data, a socket error).
    #[error("hand {0}")]
    Hand(String),
    /// Something at run time that is none of the above (a worker thread panicked, a run that
    /// executed no cycle).
    #[error("{0}")]
    Runtime(String),
}

/// How the command line sorts an error into exit codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorClass {
    /// Bad input: a file's content or a file that cannot be read, a flag's value, a
    /// mismatching resume, a lock held.
    Input,
    /// A failure at run time: the robot, the connection, the hand, the disk.
    Runtime,
}

impl Error {
    /// Whether the error is the caller's input or a failure while running.
    ///
    /// # Examples
    /// ```
    /// use copaint::{Error, ErrorClass};
    /// let e = Error::Invalid { field: "--height".into(), value: "180".into(), reason: "metres".into() };
    /// assert_eq!(e.class(), ErrorClass::Input);
    /// assert_eq!(e.to_string(), "--height 180: metres");
    /// ```
    pub fn class(&self) -> ErrorClass {
        match self {
            Error::File { .. }
            | Error::Invalid { .. }
            | Error::Mismatch { .. }
            | Error::Locked { .. }
            | Error::Dmp { .. }
            | Error::Glis { .. }
            | Error::Metrics { .. } => ErrorClass::Input,
            // A file that cannot be read is the caller's input; one that cannot be written is
            // the disk's failure.
            Error::Io { action, .. }
                if action.starts_with("reading") || action.starts_with("opening") =>
            {
                ErrorClass::Input
            }
            Error::Io { .. } | Error::Robot { .. } | Error::Hand(_) | Error::Runtime(_) => {
                ErrorClass::Runtime
            }
        }
    }

    /// An [`Error::Invalid`] for `field` = `value`.
    pub fn invalid(
        field: impl Into<String>,
        value: impl ToString,
        reason: impl Into<String>,
    ) -> Self {
        Error::Invalid {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// An [`Error::File`] at `path:line`.
    pub fn file(path: impl Into<PathBuf>, line: u64, message: impl Into<String>) -> Self {
        Error::File {
            path: path.into(),
            line,
            message: message.into(),
        }
    }

    /// An [`Error::Io`].
    pub fn io(action: &'static str, path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            action,
            path: path.into(),
            source,
        }
    }

    /// An [`Error::Robot`] with what was being done.
    pub fn robot(context: impl Into<String>, source: ur_rtde::Error) -> Self {
        Error::Robot {
            context: context.into(),
            source,
        }
    }

    /// An [`Error::Dmp`] with where it happened.
    pub fn dmp(context: impl Into<String>, source: dmps::DmpError) -> Self {
        Error::Dmp {
            context: context.into(),
            source,
        }
    }

    /// An [`Error::Glis`] with where it happened.
    pub fn glis(context: impl Into<String>, source: glis::GlispError) -> Self {
        Error::Glis {
            context: context.into(),
            source,
        }
    }
}

/// The study engine's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;
