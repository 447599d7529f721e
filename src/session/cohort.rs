//! Reading many sessions at once: a sessions folder (one session per subfolder), a
//! single session folder, or several of either, grouped by participant.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::data::TrainingEpisode;
use super::error::SessionError;
use super::format::{META_FILE, TIMELINE_FILE};
use super::format::{ReactionOrigin, ReactionRows, Status};
use super::open::Session;
use crate::mapping::config::Target;
use crate::mapping::dataset::{
    Cohort, EpisodeFrames, EpisodeKey, Label, LabelledEvent, Provenance, RewardClass,
    SessionSource, SimulatedPopulation,
};
use crate::reactions::features::Stride;
use crate::robotaxi::record::RecordedStep;
use crate::robotaxi::statistics::{
    Behaviour, RolloutSettings, StepStatistics, TaskStatistic, episode_statistics,
};
use crate::robotaxi::{Action, RewardConfig};

/// The sessions found, and those that could not be read.
#[derive(Debug, Default)]
pub struct SessionSet {
    /// In folder-name order within each given path, paths in the order given.
    pub sessions: Vec<Session>,
    pub unusable: Vec<Unusable>,
    /// Whether training takes aborted and never-finalised sessions too (each is then
    /// flagged in the provenance); by default they are left out.
    pub include_incomplete: bool,
    /// Which reaction rows training uses ([`Self::use_reactions`]); live by default.
    pub reactions: ReactionRows,
}

/// What training makes of one readable session.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Selection {
    /// Trained on; `incomplete` says why it is flagged when it is aborted or partial.
    Used { incomplete: Option<String> },
    /// Left out, and why.
    LeftOut(String),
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

    /// Chooses the reaction rows every session gives: with [`ReactionRows::Final`],
    /// OpenFace's final files, and sessions without one are left out, saying so.
    pub fn use_reactions(&mut self, rows: ReactionRows) {
        self.reactions = rows;
        if rows == ReactionRows::Final {
            for session in &mut self.sessions {
                session.use_final_rows();
            }
        }
    }

    /// The sessions of each participant, participants in name order.
    pub fn by_participant(&self) -> BTreeMap<&str, Vec<&Session>> {
        let mut groups: BTreeMap<&str, Vec<&Session>> = BTreeMap::new();
        for session in &self.sessions {
            groups.entry(session.meta.participant.as_str()).or_default().push(session);
        }
        groups
    }

    /// For each session (in [`Self::sessions`] order) whether training uses it: not when
    /// it cannot ([`Session::untrainable`]), not when it is aborted or never finalised
    /// (unless [`Self::include_incomplete`]), and of two sessions of the same participant
    /// and episode only one (the complete one, else the one with more steps, else the
    /// first), so the same person watching the same episode never lands in two roles of
    /// a split.
    pub fn selection(&self) -> Vec<Selection> {
        let mut selection: Vec<Selection> = self
            .sessions
            .iter()
            .map(|session| {
                if let Some(reason) = session.untrainable() {
                    return Selection::LeftOut(reason);
                }
                match session.incomplete() {
                    Some(reason) if !self.include_incomplete => Selection::LeftOut(format!(
                        "{reason}; only whole sessions are trained on (--include-aborted \
                         takes it too)"
                    )),
                    incomplete => Selection::Used { incomplete },
                }
            })
            .collect();
        let mut kept: BTreeMap<(&str, &str), usize> = BTreeMap::new();
        for (index, session) in self.sessions.iter().enumerate() {
            if !matches!(selection[index], Selection::Used { .. }) {
                continue;
            }
            let key = (session.meta.participant.as_str(), session.meta.episode.as_str());
            let Some(&other) = kept.get(&key) else {
                kept.insert(key, index);
                continue;
            };
            let rank = |s: &Session| (s.meta.status == Status::Complete, s.step_count());
            let (used, dropped) = if rank(session) > rank(&self.sessions[other]) {
                kept.insert(key, index);
                (index, other)
            } else {
                (other, index)
            };
            selection[dropped] = Selection::LeftOut(format!(
                "participant {} watched episode {} in session {} too, which is used: the same \
                 person and episode never go to two roles of a split",
                key.0, key.1, self.sessions[used].meta.id
            ));
        }
        selection
    }

    /// The training data of every session [`Self::selection`] uses, grouped by
    /// participant (participants in name order), with the reasons others were left out.
    pub fn training_episodes(&self, stride: Stride) -> (Vec<TrainingEpisode>, Vec<String>) {
        let (trainable, skipped) = self.trainable(stride);
        (trainable.into_iter().map(|used| used.episode).collect(), skipped)
    }

    /// [`Self::training_episodes`] with the session each came from.
    fn trainable(&self, stride: Stride) -> (Vec<Used<'_>>, Vec<String>) {
        let selection = self.selection();
        let mut order: Vec<usize> = (0..self.sessions.len()).collect();
        order.sort_by(|&a, &b| {
            self.sessions[a].meta.participant.cmp(&self.sessions[b].meta.participant)
        });
        let mut episodes = Vec::new();
        let mut skipped = Vec::new();
        for index in order {
            let session = &self.sessions[index];
            match &selection[index] {
                Selection::LeftOut(reason) => {
                    skipped.push(format!("{}: {reason}", session.dir.display()));
                }
                Selection::Used { incomplete } => match session.training_episode(stride) {
                    Ok(episode) => {
                        episodes.push(Used { session, episode, incomplete: incomplete.clone() });
                    }
                    Err(reason) => skipped.push(reason),
                },
            }
        }
        skipped.extend(self.unusable.iter().map(|u| crate::report::one_line(&u.error)));
        (episodes, skipped)
    }
}

/// A session training uses, its data, and why it is flagged if it is incomplete.
struct Used<'a> {
    session: &'a Session,
    episode: TrainingEpisode,
    incomplete: Option<String>,
}

impl SessionSet {
    /// The mapping's training cohort: every trainable session as one episode keyed by
    /// participant and session name (participants in name order), its pooled frames at
    /// `stride`, its rewards placed on the reaction clock, its annotations. Returns too
    /// why sessions or events were left out (rewards outside -5, -1, +6 have no class).
    pub fn mapping_cohort(&self, stride: Stride) -> (Cohort, Vec<String>) {
        let (trainable, mut skipped) = self.trainable(stride);
        let mut used = Vec::new();
        let episodes: Vec<EpisodeFrames> = trainable
            .into_iter()
            .map(|Used { session, episode, incomplete }| {
                used.push((session, incomplete));
                let rewards = episode.placed_rewards();
                let events: Vec<LabelledEvent> = rewards
                    .iter()
                    .filter_map(|&(time_s, value)| {
                        let class = RewardClass::from_reward(value)?;
                        Some(LabelledEvent { time_s, label: Label::Reward(class) })
                    })
                    .collect();
                if events.len() < rewards.len() {
                    skipped.push(format!(
                        "{}: {} reward events with values other than -5, -1, +6 left out",
                        episode.session,
                        rewards.len() - events.len()
                    ));
                }
                episode_frames(episode, events)
            })
            .collect();
        let provenance = Provenance {
            reactions: self.reactions,
            ..provenance(&used, &episodes, Target::Reward, None)
        };
        (Cohort { stride: stride.rows(), episodes, provenance }, skipped)
    }

    /// The cohort for a per-step task statistic (Appx. J): every step of every trainable
    /// session is a sample, anchored when the step was shown, labelled with the statistic
    /// of the action taken (see [`crate::robotaxi::statistics`]) under the session's
    /// rewards, with the episode's agent as the behaviour policy. Sessions that show the
    /// same episode share one computation. For [`Target::Reward`] this is
    /// [`Self::mapping_cohort`].
    pub fn statistics_cohort(
        &self,
        stride: Stride,
        target: Target,
        rollouts: &RolloutSettings,
    ) -> (Cohort, Vec<String>) {
        let Some(statistic) = target.statistic() else {
            return self.mapping_cohort(stride);
        };
        let (trainable, mut skipped) = self.trainable(stride);
        let sessions: Vec<&Session> = trainable.iter().map(|used| used.session).collect();
        let statistics = shared_statistics(&sessions, rollouts);
        let mut used = Vec::new();
        let mut kept = Vec::new();
        for (Used { session, episode, incomplete }, stats) in trainable.into_iter().zip(statistics)
        {
            let stats = match stats {
                Ok(stats) => stats,
                Err(reason) => {
                    skipped.push(format!("{}: {reason}", session.dir.display()));
                    continue;
                }
            };
            let offset = session.offset_s().unwrap_or(0.0);
            let events = stats
                .iter()
                .filter_map(|step| {
                    let shown = session.steps.get(step.step)?;
                    let label = if statistic == TaskStatistic::Optimality {
                        Label::Optimal(step.optimal)
                    } else {
                        Label::Value(statistic.value(step) as f32)
                    };
                    Some(LabelledEvent { time_s: shown.t_s - offset, label })
                })
                .collect();
            kept.push(episode_frames(episode, events));
            used.push((session, incomplete));
        }
        let provenance = Provenance {
            reactions: self.reactions,
            ..provenance(&used, &kept, target, Some(*rollouts))
        };
        (Cohort { stride: stride.rows(), episodes: kept, provenance }, skipped)
    }
}

fn episode_frames(episode: TrainingEpisode, events: Vec<LabelledEvent>) -> EpisodeFrames {
    EpisodeFrames {
        key: EpisodeKey { subject: episode.participant, episode: episode.session },
        frames: episode.frames,
        events,
        annotations: episode.annotations,
    }
}

/// The task statistics of each session's episode, computed once per distinct episode
/// (the same blocks, rewards and agent), the distinct ones in parallel.
fn shared_statistics(
    sessions: &[&Session],
    rollouts: &RolloutSettings,
) -> Vec<Result<Vec<StepStatistics>, String>> {
    type Key = (Vec<RecordedStep>, RewardConfig, Result<Behaviour, String>);
    let keys: Vec<Key> =
        sessions.iter().map(|s| (s.blocks(), s.meta.robotaxi_rewards(), s.behaviour())).collect();
    let mut distinct: Vec<usize> = Vec::new();
    let owner: Vec<usize> = keys
        .iter()
        .enumerate()
        .map(|(i, key)| {
            distinct.iter().position(|&d| keys[d] == *key).unwrap_or_else(|| {
                distinct.push(i);
                distinct.len() - 1
            })
        })
        .collect();
    let computed: Vec<Result<Vec<StepStatistics>, String>> = distinct
        .par_iter()
        .map(|&i| {
            let session = sessions[i];
            let (blocks, rewards, behaviour) = &keys[i];
            let actions: Vec<Option<Action>> = session.steps.iter().map(|s| s.action).collect();
            episode_statistics(blocks, &actions, *rewards, behaviour.clone()?, rollouts)
                .map_err(|error| error.to_string())
        })
        .collect();
    owner.into_iter().map(|d| computed[d].clone()).collect()
}

/// Where the data of `sessions` came from (`episodes`: what each gave, in the same order).
fn provenance(
    sessions: &[(&Session, Option<String>)],
    episodes: &[EpisodeFrames],
    target: Target,
    rollouts: Option<RolloutSettings>,
) -> Provenance {
    let sources = sessions
        .iter()
        .zip(episodes)
        .map(|((s, incomplete), episode)| SessionSource {
            incomplete: incomplete.clone(),
            data_digest: episode.digest(),
            ..session_source(s)
        })
        .collect();
    Provenance::of(sources, target, rollouts)
}

/// Who watched what in `session`, and where its reactions came from.
pub(crate) fn session_source(session: &Session) -> SessionSource {
    let meta = &session.meta;
    SessionSource {
        participant: meta.participant.clone(),
        session: meta.id.clone(),
        episode: meta.episode.clone(),
        reactions: meta.reactions.label(),
        simulated: meta.simulated,
        population: match &meta.reactions {
            ReactionOrigin::Simulated { population_seed, difficulty, .. } => {
                Some(SimulatedPopulation { seed: *population_seed, difficulty: *difficulty })
            }
            _ => None,
        },
        incomplete: None,
        data_digest: String::new(),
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
