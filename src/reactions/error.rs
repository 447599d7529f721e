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
    #[error("{file}: {}", missing_columns(missing))]
    MissingColumns { file: String, missing: Vec<&'static str> },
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
    #[error(transparent)]
    Lsl(#[from] crate::lsl::LslError),
}

/// Which needed columns a header lacks and which FeatureExtraction flags add them:
/// "missing column `AU01_c` and 34 more AU columns (...)".
fn missing_columns(missing: &[&'static str]) -> String {
    let Some(&first) = missing.first() else {
        return "no column is missing".to_owned();
    };
    let is_au = |c: &str| c.starts_with("AU");
    let is_pose = |c: &str| c.starts_with("pose_");
    let aus = missing.iter().filter(|c| is_au(c)).count();
    let poses = missing.iter().filter(|c| is_pose(c)).count();
    let others: Vec<&str> = missing.iter().copied().filter(|c| !is_au(c) && !is_pose(c)).collect();
    let mut more_columns = Vec::new();
    for (count, what, first_counted) in
        [(aus, "AU columns", is_au(first)), (poses, "pose columns", is_pose(first))]
    {
        let count = count - usize::from(first_counted);
        if count > 0 {
            let more = if first_counted { " more" } else { "" };
            more_columns.push(format!("{count}{more} {what}"));
        }
    }
    let listed: Vec<String> =
        others.iter().filter(|c| **c != first).map(|c| format!("`{c}`")).collect();
    if !listed.is_empty() {
        more_columns.push(listed.join(", "));
    }
    let mut flags = Vec::new();
    if aus > 0 {
        flags.push("the AU columns with -aus");
    }
    if poses > 0 {
        flags.push("the pose columns with -pose");
    }
    let advice = if others.is_empty() {
        format!("OpenFace's FeatureExtraction writes {}", flags.join(" and "))
    } else {
        "not an OpenFace FeatureExtraction CSV of a video or camera, which always has \
         frame, timestamp, confidence and success; it writes the AU columns with -aus and \
         the pose columns with -pose"
            .to_owned()
    };
    let more = if more_columns.is_empty() {
        String::new()
    } else {
        format!(" and {}", more_columns.join(", "))
    };
    format!("missing column `{first}`{more} ({advice})")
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
