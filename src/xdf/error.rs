//! Errors of XDF reading: each names the chunk (its tag and stream) and the byte offset
//! where it starts.

use super::Tag;

/// What is wrong with an XDF file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum XdfError {
    #[error("not an XDF file: it does not start with `XDF:`")]
    NotXdf,
    #[error("the chunk at byte {offset}: {problem}")]
    Length { offset: u64, problem: String },
    #[error("the {tag} chunk{} at byte {offset}: {problem}", stream_name(*stream))]
    Chunk { tag: Tag, stream: Option<u32>, offset: u64, problem: String },
    #[error("no FileHeader chunk: the first chunk (byte 4) is a {found} chunk")]
    NoFileHeader { found: Tag },
}

fn stream_name(stream: Option<u32>) -> String {
    stream.map(|id| format!(" of stream {id}")).unwrap_or_default()
}
