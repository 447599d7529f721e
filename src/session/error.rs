//! Errors of the sessions module: each names the session file, and the line when there
//! is one, and says what to do when that is not obvious.

use std::path::PathBuf;

use crate::reactions::ReactionsError;
use crate::robotaxi::RecordError;

/// What went wrong creating, writing or reading a session.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error("bad {what} {name:?}: {reason}")]
    BadName { what: &'static str, name: String, reason: &'static str },
    #[error("cannot create {}", path.display())]
    Create {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot write {}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot read {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{} is not a session folder (it has no session.json)", dir.display())]
    NotASession { dir: PathBuf },
    #[error("{}:{line}: {problem}", file.display())]
    Corrupt { file: PathBuf, line: usize, problem: String },
    #[error(
        "{}: session format version {found} is not supported (this build reads {supported}); \
         use a newer empathic",
        file.display()
    )]
    Version { file: PathBuf, found: u32, supported: u32 },
    #[error("{}: {problem}", file.display())]
    Invalid { file: PathBuf, problem: String },
    #[error("the pace must be a positive number of steps per second (got {0})")]
    BadPace(f64),
    #[error("{}: {problem}", file.display())]
    Xdf { file: PathBuf, problem: crate::xdf::XdfError },
    #[error(transparent)]
    Reactions(#[from] ReactionsError),
    #[error(transparent)]
    TooMuchToSimulate(#[from] crate::reactions::observer::TooMuchToSimulate),
    #[error(transparent)]
    Record(#[from] RecordError),
    #[error("publishing on LSL: {0}")]
    Lsl(#[from] crate::lsl::LslError),
    #[error(transparent)]
    OpenFace(#[from] crate::reactions::process::ProcessError),
    #[error(
        "OpenFace {how} before its first row, so nothing was recorded (the session folder was \
         removed); its last lines: {}",
        if last_lines.is_empty() { "none".to_owned() } else { last_lines.join(" | ") }
    )]
    OpenFaceEnded { how: String, last_lines: Vec<String> },
}

/// Something the reader had to repair or leave out, to be shown to the user.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recovery {
    pub file: PathBuf,
    /// 1-based line the note is about, 0 for the whole file.
    pub line: usize,
    pub message: String,
}

impl Recovery {
    /// The note for a dropped last line cut off mid-write, `kept` items of `what`
    /// before it.
    pub fn torn(file: &std::path::Path, line: usize, kept: usize, what: &str) -> Self {
        Self {
            file: file.to_owned(),
            line,
            message: format!(
                "the last line was cut off mid-write (the recording stopped); dropped it and kept \
                 the {kept} {what} before it"
            ),
        }
    }
}

impl std::fmt::Display for Recovery {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file.display(), self.message)
        } else {
            write!(f, "{}:{}: {}", self.file.display(), self.line, self.message)
        }
    }
}
