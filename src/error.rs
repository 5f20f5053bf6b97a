//! The library's error type.

use std::path::PathBuf;

/// Everything that can go wrong in the library. [`Error::is_input`] tells bad input
/// (exit status 2) from failures while running (exit status 1).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A problem in a user's file, located at `file:line` (line 0 = the whole file).
    #[error("{}{}: {message}", file.display(), if *line > 0 { format!(":{line}") } else { String::new() })]
    Input {
        /// The file that is wrong.
        file: PathBuf,
        /// 1-based line, or 0 where the file as a whole is wrong.
        line: usize,
        /// What was found and what was expected.
        message: String,
    },
    /// A bad command-line value or combination of options.
    #[error("{0}")]
    Usage(String),
    /// Writing output or reading a file failed for a reason that is not the input's fault.
    /// The OS error is in the message and not also a `source`, so a chain printed with
    /// its causes says it once.
    #[error("{context}: {cause}")]
    Io {
        /// What was being done.
        context: String,
        /// The underlying error (in the message; not a `source`, which `thiserror`
        /// would make of a field named so).
        cause: std::io::Error,
    },
    /// Encoding an image failed.
    #[error("encoding {}: {cause}", path.display())]
    Encode {
        /// The image being written.
        path: PathBuf,
        /// The encoder's error (in the message).
        cause: image::ImageError,
    },
    /// A Vulkan (GPU) failure.
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
    /// A bug in lumel caught before it reached a file: a non-finite value, a panic in a
    /// dependency (exit status 1).
    #[error("internal error: {0}")]
    Internal(String),
    /// A failure in one stage of a bake, named.
    #[error("{stage}: {cause}")]
    Stage {
        /// The stage (e.g. "light pass").
        stage: &'static str,
        /// What went wrong there (in the message, not also a `source`).
        cause: Box<Error>,
    },
}

impl Error {
    /// Shorthand for an [`Error::Input`].
    pub fn input(file: impl Into<PathBuf>, line: usize, message: impl Into<String>) -> Self {
        Error::Input {
            file: file.into(),
            line,
            message: message.into(),
        }
    }

    /// True when the error is the user's input or usage (exit status 2).
    pub fn is_input(&self) -> bool {
        match self {
            Error::Input { .. } | Error::Usage(_) => true,
            Error::Gpu(g) => g.is_input(),
            Error::Stage { cause, .. } => cause.is_input(),
            _ => false,
        }
    }
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
