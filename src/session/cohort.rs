//! Reading many sessions at once: a sessions folder (one session per subfolder), a
//! single session folder, or several of either, grouped by participant.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::data::TrainingEpisode;
use super::error::SessionError;
use super::format::{META_FILE, TIMELINE_FILE};
use super::open::Session;
use crate::mapping::dataset::{Cohort, EpisodeFrames, EpisodeKey, RewardClass, RewardEvent};
use crate::reactions::features::Stride;

/// The sessions found, and those that could not be read.
#[derive(Debug, Default)]
pub struct SessionSet {
    /// In folder-name order within each given path, paths in the order given.
    pub sessions: Vec<Session>,
    pub unusable: Vec<Unusable>,
}

/// A folder that looked like a session but could not be read.
#[derive(Debug)]
pub struct Unusable {
    pub dir: PathBuf,
    pub error: SessionError,
}

impl SessionSet {
    /// Opens every session under `paths`: each is a session folder (it has a
    /// `session.json`) or a sessions folder (its subfolders are sessions).
    ///
    /// Fails only when a path cannot be listed; broken sessions land in `unusable`.
    pub fn open(paths: &[PathBuf]) -> Result<Self, SessionError> {
        let mut folders = Vec::new();
        for path in paths {
            folders.extend(session_folders(path)?);
        }
        let opened: Vec<(PathBuf, Result<Session, SessionError>)> = folders
            .into_par_iter()
            .map(|dir| {
                let session = Session::open(&dir);
                (dir, session)
            })
            .collect();
        let mut set = Self::default();
        for (dir, outcome) in opened {
            match outcome {
                Ok(session) => set.sessions.push(session),
                Err(error) => set.unusable.push(Unusable { dir, error }),
            }
        }
        Ok(set)
    }

    /// The sessions of each participant, participants in name order.
    pub fn by_participant(&self) -> BTreeMap<&str, Vec<&Session>> {
        let mut groups: BTreeMap<&str, Vec<&Session>> = BTreeMap::new();
        for session in &self.sessions {
            groups.entry(session.meta.participant.as_str()).or_default().push(session);
        }
        groups
    }

    /// The training data of every session that has placed reactions, grouped by
    /// participant (participants in name order), with the reasons others were left out.
    pub fn training_episodes(&self, stride: Stride) -> (Vec<TrainingEpisode>, Vec<String>) {
        let mut episodes = Vec::new();
        let mut skipped = Vec::new();
        for sessions in self.by_participant().into_values() {
            for session in sessions {
                match session.training_episode(stride) {
                    Ok(episode) => episodes.push(episode),
                    Err(reason) => skipped.push(reason),
                }
            }
        }
        skipped.extend(self.unusable.iter().map(|u| super::check::chain(&u.error)));
        (episodes, skipped)
    }
}

impl SessionSet {
    /// The mapping's training cohort: every trainable session as one episode keyed by
    /// participant and session name (participants in name order), its pooled frames at
    /// `stride`, its rewards placed on the reaction clock, its annotations. Returns too
    /// why sessions or events were left out (rewards outside -5, -1, +6 have no class).
    pub fn mapping_cohort(&self, stride: Stride) -> (Cohort, Vec<String>) {
        let (episodes, mut skipped) = self.training_episodes(stride);
        let episodes = episodes
            .into_iter()
            .map(|episode| {
                let rewards = episode.placed_rewards();
                let events: Vec<RewardEvent> = rewards
                    .iter()
                    .filter_map(|&(time_s, value)| {
                        Some(RewardEvent { time_s, class: RewardClass::from_reward(value)? })
                    })
                    .collect();
                if events.len() < rewards.len() {
                    skipped.push(format!(
                        "{}: {} reward events with values other than -5, -1, +6 left out",
                        episode.session,
                        rewards.len() - events.len()
                    ));
                }
                EpisodeFrames {
                    key: EpisodeKey { subject: episode.participant, episode: episode.session },
                    frames: episode.frames,
                    events,
                    annotations: episode.annotations,
                }
            })
            .collect();
        (Cohort { stride: stride.rows(), episodes }, skipped)
    }
}

/// The session folders at `path`: itself, or its subfolders that hold session files.
fn session_folders(path: &Path) -> Result<Vec<PathBuf>, SessionError> {
    if path.join(META_FILE).exists() {
        return Ok(vec![path.to_owned()]);
    }
    let entries = std::fs::read_dir(path)
        .map_err(|source| SessionError::Read { path: path.to_owned(), source })?;
    let mut folders: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|entry| entry.path())
        .filter(|dir| dir.join(META_FILE).exists() || dir.join(TIMELINE_FILE).exists())
        .collect();
    folders.sort();
    Ok(folders)
}
