//! Errors of the reactions module: every one names the file, and the line when there is one.

use std::path::PathBuf;

/// What went wrong reading, parsing or writing reaction data.
#[derive(Debug, thiserror::Error)]
pub enum ReactionsError {
    #[error("cannot read {}", path.display())]
    Read {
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
    #[error("{file}: no header line (the file is empty)")]
    NoHeader { file: String },
    #[error(
        "{file}: missing column `{column}` (OpenFace's FeatureExtraction writes it with -aus -pose)"
    )]
    MissingColumn { file: String, column: &'static str },
    #[error("{file}: column `{column}` appears twice in the header")]
    DuplicateColumn { file: String, column: &'static str },
    #[error("{file}:{line}: {problem}")]
    Malformed { file: String, line: usize, problem: LineProblem },
    #[error("{file}: not a valid annotations file")]
    AnnotationsJson {
        file: String,
        #[source]
        source: serde_json::Error,
    },
    #[error("{file}: annotation {index} ({channel}): {problem}")]
    BadInterval { file: String, index: usize, channel: &'static str, problem: &'static str },
    #[error(
        "{file}: unsupported annotations format version {found} (this build reads {supported})"
    )]
    AnnotationsVersion { file: String, found: u32, supported: u32 },
    #[error(
        "{file}: no rows of face {face} (`face_id`), only {} of other faces (--face picks the \
         face; 0 is the first)",
        crate::report::counted(*.other_rows, "row", "rows")
    )]
    NoSuchFace { file: String, face: u32, other_rows: usize },
    #[error("stride must be at least 1 (got {0})")]
    ZeroStride(usize),
}

/// Why one CSV line could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LineProblem {
    #[error("expected {expected} fields as in the header, found {found}")]
    FieldCount { expected: usize, found: usize },
    #[error("column `{column}`: `{text}` is not a number")]
    NotANumber { column: &'static str, text: String },
    #[error("column `{column}`: {value} is not a finite number")]
    NotFinite { column: &'static str, value: f64 },
    #[error("column `frame`: `{text}` is not a frame number")]
    BadFrameNumber { text: String },
    #[error("the line is not valid UTF-8 text")]
    NotUtf8,
}
