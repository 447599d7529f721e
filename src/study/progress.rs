//! Where a participant is in a study, saved after every step of the flow so that an
//! aborted or interrupted study resumes at the next episode with its ledger.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::ledger::{Entry, Ledger};
use super::protocol::Payout;

/// The progress file's format version.
pub const FORMAT_VERSION: u32 = 1;

/// How a study run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    InProgress,
    Aborted,
    Complete,
}

/// One finished episode of the study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Done {
    /// 0-based index into the study's episodes.
    pub episode: usize,
    /// The session folder it was recorded in.
    pub session: String,
    pub vehicle: String,
    pub points: i64,
}

/// A participant's progress through one study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    pub format_version: u32,
    pub study: String,
    pub participant: String,
    pub status: Status,
    /// The practice episode's session, once driven.
    pub practice: Option<String>,
    pub episodes: Vec<Done>,
    /// The sessions of the robot trajectories watched, in the study's order.
    #[serde(default)]
    pub trajectories: Vec<String>,
}

/// A progress file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ProgressError {
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{path} is not a progress file: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error(
        "{path} belongs to study {found:?}, not {expected:?}; use another sessions folder or participant"
    )]
    OtherStudy { path: PathBuf, found: String, expected: String },
}

impl Progress {
    pub fn new(study: &str, participant: &str) -> Self {
        Self {
            format_version: FORMAT_VERSION,
            study: study.to_owned(),
            participant: participant.to_owned(),
            status: Status::InProgress,
            practice: None,
            episodes: Vec::new(),
            trajectories: Vec::new(),
        }
    }

    /// The progress file of `participant` in a sessions folder.
    pub fn path(sessions: &Path, participant: &str) -> PathBuf {
        sessions.join(format!("{participant}.study.json"))
    }

    /// Loads the participant's progress, or starts it when there is none.
    pub fn load_or_new(path: &Path, study: &str, participant: &str) -> Result<Self, ProgressError> {
        if !path.exists() {
            return Ok(Self::new(study, participant));
        }
        let text = std::fs::read_to_string(path)
            .map_err(|source| ProgressError::Read { path: path.to_owned(), source })?;
        let progress: Self = serde_json::from_str(&text).map_err(|e| ProgressError::Invalid {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        if progress.format_version != FORMAT_VERSION {
            let message = format!(
                "format_version {} (this tool reads {FORMAT_VERSION})",
                progress.format_version
            );
            return Err(ProgressError::Invalid { path: path.to_owned(), message });
        }
        if progress.study != study {
            return Err(ProgressError::OtherStudy {
                path: path.to_owned(),
                found: progress.study,
                expected: study.to_owned(),
            });
        }
        Ok(progress)
    }

    /// Writes the file atomically (a temporary file renamed over it).
    pub fn save(&self, path: &Path) -> Result<(), ProgressError> {
        let write = |source| ProgressError::Write { path: path.to_owned(), source };
        let text =
            serde_json::to_string_pretty(self).map_err(|e| write(std::io::Error::other(e)))?;
        let temporary = path.with_extension("json.tmp");
        std::fs::write(&temporary, text + "\n").map_err(write)?;
        std::fs::rename(&temporary, path).map_err(write)
    }

    /// The first episode not yet done.
    pub fn next_episode(&self) -> usize {
        self.episodes.iter().map(|d| d.episode + 1).max().unwrap_or(0)
    }

    /// The ledger the finished episodes give.
    pub fn ledger(&self, payout: Payout) -> Ledger {
        let mut ledger = Ledger::new(payout);
        for done in &self.episodes {
            ledger.settle(&done.vehicle, done.points);
        }
        ledger
    }

    /// Records a finished episode and returns its ledger entry.
    pub fn settle(&mut self, done: Done, payout: Payout) -> Entry {
        let entry = self.ledger(payout).settle(&done.vehicle, done.points).clone();
        self.episodes.push(done);
        entry
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn done(episode: usize, points: i64) -> Done {
        Done { episode, session: format!("p1-e{episode}"), vehicle: "green van".into(), points }
    }

    #[test]
    fn saves_loads_and_resumes_with_the_ledger() {
        let dir = tempfile::tempdir().unwrap();
        let path = Progress::path(dir.path(), "p1");
        let mut progress = Progress::load_or_new(&path, "pilot", "p1").unwrap();
        assert_eq!(progress.next_episode(), 0);
        let entry = progress.settle(done(0, -3), Payout::PAPER);
        assert!((entry.balance - 5.0).abs() < 1e-12);
        progress.save(&path).unwrap();
        let reloaded = Progress::load_or_new(&path, "pilot", "p1").unwrap();
        assert_eq!(reloaded, progress);
        assert_eq!(reloaded.next_episode(), 1);
        assert!((reloaded.ledger(Payout::PAPER).balance() - 5.0).abs() < 1e-12);
    }

    #[test]
    fn refuses_another_studys_file_and_garbage() {
        let dir = tempfile::tempdir().unwrap();
        let path = Progress::path(dir.path(), "p1");
        Progress::new("pilot", "p1").save(&path).unwrap();
        let message = Progress::load_or_new(&path, "main study", "p1").unwrap_err().to_string();
        assert!(message.contains("pilot") && message.contains("p1.study.json"), "{message}");
        std::fs::write(&path, "{\"format_version\": 1").unwrap();
        let message = Progress::load_or_new(&path, "pilot", "p1").unwrap_err().to_string();
        assert!(message.contains("not a progress file"), "{message}");
    }
}
