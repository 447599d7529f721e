//! Samples for the mapping: windows of pooled frames around labelled moments (the
//! non-zero-reward events, or every step for a task statistic), grouped by (subject,
//! episode), built from what a recorded session provides, with where the data came from.

use serde::{Deserialize, Serialize};

use super::config::{Target, WindowSpec};

/// Episodes each participant needs: one holdout, one for validation or the test half,
/// one for training (Appx. F.1).
pub const EPISODES_PER_PARTICIPANT: usize = 3;
use crate::reactions::annotations::{Annotations, window_channels};
use crate::reactions::features::PooledFrame;
use crate::reactions::observer::Difficulty;
use crate::reactions::windows::{self, event_frame};
use crate::robotaxi::statistics::{RolloutSettings, TaskStatistic};
use crate::session::format::ReactionRows;

/// The reward classes, in the network's output order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum RewardClass {
    Minus5,
    Minus1,
    Plus6,
}

impl RewardClass {
    pub const ALL: [Self; 3] = [Self::Minus5, Self::Minus1, Self::Plus6];

    /// The class of a reward value, `None` for zero or any other value.
    pub fn from_reward(value: f64) -> Option<Self> {
        Self::ALL.into_iter().find(|class| class.reward().total_cmp(&value).is_eq())
    }

    /// Index of the class in the network's output.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The reward value the class stands for.
    pub fn reward(self) -> f64 {
        [-5.0, -1.0, 6.0][self.index()]
    }
}

/// What a sample is labelled with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Label {
    /// The reward class of an event.
    Reward(RewardClass),
    /// Whether the step's action was optimal (the optimality statistic).
    Optimal(bool),
    /// The value of a real-valued task statistic of the step.
    Value(f32),
}

impl Label {
    /// The class index for a classification label, `None` for a value.
    pub fn class(self) -> Option<usize> {
        match self {
            Self::Reward(class) => Some(class.index()),
            Self::Optimal(optimal) => Some(usize::from(optimal)),
            Self::Value(_) => None,
        }
    }

    /// The number a value label carries, `None` for a class.
    pub fn value(self) -> Option<f32> {
        match self {
            Self::Value(value) => Some(value),
            _ => None,
        }
    }

    /// Whether a network for `target` can learn this label.
    pub fn fits(self, target: Target) -> bool {
        match self {
            Self::Reward(_) => target == Target::Reward,
            Self::Optimal(_) => target == Target::Statistic(TaskStatistic::Optimality),
            Self::Value(_) => target.classes().is_none(),
        }
    }
}

/// One training sample: a window and its targets.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// `frames x 35` FAU values, frame by frame.
    pub fau: Vec<f32>,
    /// `frames x 54` head-motion values, frame by frame.
    pub head: Vec<f32>,
    pub label: Label,
    /// `frames x 10` annotation bits (0/1), frame by frame; `None` for unannotated sessions.
    pub annotations: Option<Vec<f32>>,
}

/// Which observed episode samples come from.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct EpisodeKey {
    pub subject: String,
    pub episode: String,
}

/// The samples of one observed episode, in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeSamples {
    pub key: EpisodeKey,
    pub samples: Vec<Sample>,
    /// Events outside the recorded reactions (no pooled frame contains them).
    pub dropped_events: usize,
}

/// Samples of a cohort for one window.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleSet {
    pub window: WindowSpec,
    pub episodes: Vec<EpisodeSamples>,
}

/// A labelled moment the observer saw (a non-zero reward, or a step with its task
/// statistic), on the reaction stream's (OpenFace) clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelledEvent {
    pub time_s: f64,
    pub label: Label,
}

/// What a session provides for training: the pooled frames of its reaction stream, the
/// labelled events placed on the same clock, and its annotations if it was annotated.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeFrames {
    pub key: EpisodeKey,
    pub frames: Vec<PooledFrame>,
    pub events: Vec<LabelledEvent>,
    pub annotations: Option<Annotations>,
}

fn to_f32(values: &[f64]) -> Vec<f32> {
    values.iter().map(|&v| v as f32).collect()
}

impl EpisodeFrames {
    /// SHA-256 (hex) of everything a model learns from the episode: its frames, its
    /// labelled events and its annotations. Another clock offset or other reactions give
    /// another digest.
    pub fn digest(&self) -> String {
        use sha2::{Digest as _, Sha256};
        use std::fmt::Write as _;
        let mut hasher = Sha256::new();
        for frame in &self.frames {
            hasher.update(frame.frame.to_le_bytes());
            hasher.update(frame.timestamp.to_le_bytes());
            for value in frame.values {
                hasher.update(value.to_le_bytes());
            }
        }
        for event in &self.events {
            hasher.update(event.time_s.to_le_bytes());
            let (kind, number) = match event.label {
                Label::Reward(class) => (0u8, class.reward()),
                Label::Optimal(optimal) => (1, f64::from(u8::from(optimal))),
                Label::Value(value) => (2, f64::from(value)),
            };
            hasher.update([kind]);
            hasher.update(number.to_le_bytes());
        }
        if let Some(annotations) = &self.annotations {
            hasher.update(serde_json::to_vec(annotations).unwrap_or_default());
        }
        hasher.finalize().iter().fold(String::with_capacity(64), |mut hex, byte| {
            let _ = write!(hex, "{byte:02x}");
            hex
        })
    }

    /// One sample per event: the window around the pooled frame containing the event
    /// (FEATURES.md; edge windows repeat the first or last frame).
    pub fn samples(&self, window: WindowSpec) -> EpisodeSamples {
        let channels = self.annotations.as_ref().map(|a| a.channels(&self.frames));
        let mut samples = Vec::with_capacity(self.events.len());
        for event in &self.events {
            let Some(anchor) = event_frame(&self.frames, event.time_s) else { continue };
            let Some(cut) = windows::window(&self.frames, anchor, window) else { continue };
            let annotations = channels
                .as_deref()
                .and_then(|channels| window_channels(channels, anchor, window))
                .map(|bits| to_f32(&bits));
            samples.push(Sample {
                fau: to_f32(&cut.fau),
                head: to_f32(&cut.head),
                label: event.label,
                annotations,
            });
        }
        let dropped_events = self.events.len() - samples.len();
        EpisodeSamples { key: self.key.clone(), samples, dropped_events }
    }
}

/// The episodes of a cohort, before windows are cut (a search tries several windows).
#[derive(Debug, Clone, PartialEq)]
pub struct Cohort {
    /// Raw OpenFace rows per pooled frame of every episode's features.
    pub stride: usize,
    pub episodes: Vec<EpisodeFrames>,
    pub provenance: Provenance,
}

/// Where a cohort's data came from. Every result trained on it carries this, so results
/// on simulated reactions always say so, with the population's seed and difficulty.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// Sessions whose reactions come from the simulated observer.
    pub simulated_sessions: usize,
    pub sessions: usize,
    /// The simulated populations of those sessions, in first-seen order.
    pub populations: Vec<SimulatedPopulation>,
    /// What the labels are.
    pub target: Target,
    /// How the per-step task statistics were estimated (statistic targets only).
    pub rollouts: Option<RolloutSettings>,
    /// Every session used, in cohort order.
    pub sources: Vec<SessionSource>,
    /// Which reaction rows the sessions gave: as received live (what the agent saw), or
    /// OpenFace's final files. Absent in files written before the choice existed: live.
    #[serde(default)]
    pub reactions: ReactionRows,
}

/// A population of simulated persons (OBSERVER.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulatedPopulation {
    pub seed: u64,
    pub difficulty: Difficulty,
}

/// One session of a cohort.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionSource {
    pub participant: String,
    pub session: String,
    /// The episode shown.
    pub episode: String,
    /// Who or what produced the reactions (simulated sources say so).
    pub reactions: String,
    pub simulated: bool,
    /// The simulated population, for simulated reactions.
    pub population: Option<SimulatedPopulation>,
    /// Why the session is incomplete (aborted, never finalised), when it was trained on
    /// anyway (`--include-aborted`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub incomplete: Option<String>,
    /// SHA-256 of the training data taken from the session ([`EpisodeFrames::digest`]):
    /// a continued run checks that its sessions did not change.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub data_digest: String,
}

impl Provenance {
    /// The provenance of the sessions `sources`, labelled for `target`.
    pub fn of(
        sources: Vec<SessionSource>,
        target: Target,
        rollouts: Option<RolloutSettings>,
    ) -> Self {
        let mut populations = Vec::new();
        for population in sources.iter().filter_map(|s| s.population) {
            if !populations.contains(&population) {
                populations.push(population);
            }
        }
        Self {
            simulated_sessions: sources.iter().filter(|s| s.simulated).count(),
            sessions: sources.len(),
            populations,
            target,
            rollouts,
            sources,
            reactions: ReactionRows::Live,
        }
    }

    /// Whether any of the reactions are simulated.
    pub fn simulated(&self) -> bool {
        self.simulated_sessions > 0
    }

    /// One line on what the data is, for summaries; simulated data always says so.
    pub fn statement(&self) -> String {
        let populations: Vec<String> = self
            .populations
            .iter()
            .map(|p| format!("population seed {}, difficulty {}", p.seed, p.difficulty))
            .collect();
        let populations = populations.join("; ");
        if self.sessions == 0 {
            "a cohort built in code, not read from sessions".to_owned()
        } else if self.simulated_sessions == self.sessions {
            format!(
                "SIMULATED reactions: all {} sessions come from the simulated observer \
                 ({populations}); these are not human results",
                self.sessions
            )
        } else if self.simulated() {
            format!(
                "SIMULATED reactions in {} of {} sessions ({populations}); results mix \
                 simulated and recorded reactions",
                self.simulated_sessions, self.sessions
            )
        } else {
            format!("recorded reactions ({} sessions, none simulated)", self.sessions)
        }
    }
}

impl Cohort {
    /// Cuts every episode's samples for `window`.
    pub fn samples(&self, window: WindowSpec) -> SampleSet {
        SampleSet {
            window,
            episodes: self.episodes.iter().map(|episode| episode.samples(window)).collect(),
        }
    }

    /// The (subject, episode) keys, in cohort order.
    pub fn keys(&self) -> Vec<EpisodeKey> {
        self.episodes.iter().map(|episode| episode.key.clone()).collect()
    }

    /// Leaves out participants with fewer usable episodes than the protocol needs
    /// ([`EPISODES_PER_PARTICIPANT`]) and says why for each; an error when none is left.
    pub fn keep_complete_participants(&mut self) -> Result<Vec<String>, super::MappingError> {
        let mut counts = std::collections::BTreeMap::<String, usize>::new();
        for episode in &self.episodes {
            *counts.entry(episode.key.subject.clone()).or_default() += 1;
        }
        let short: Vec<(&String, &usize)> =
            counts.iter().filter(|(_, n)| **n < EPISODES_PER_PARTICIPANT).collect();
        let notes = short
            .iter()
            .map(|(participant, sessions)| {
                format!(
                    "left out: participant {participant} has {sessions} usable session(s); the \
                     protocol needs {EPISODES_PER_PARTICIPANT} per participant (one holdout, one \
                     for validation or the test half, one for training)"
                )
            })
            .collect();
        if short.len() == counts.len() {
            return Err(super::MappingError::TooFewSessions {
                needed: EPISODES_PER_PARTICIPANT,
                usable: counts.into_iter().collect(),
            });
        }
        let short: Vec<String> = short.into_iter().map(|(p, _)| p.clone()).collect();
        self.retain_subjects(|subject| !short.iter().any(|s| s == subject));
        Ok(notes)
    }

    /// Leaves out the episodes with fewer pooled frames than a window of `frames` takes:
    /// every window around their events would be mostly the repeated first or last frame
    /// (padding). Says which, with their frame counts.
    pub fn leave_out_shorter_than(&mut self, frames: usize) -> Vec<String> {
        let stride = self.stride;
        let short = |episode: &EpisodeFrames| episode.frames.len() < frames;
        let notes = self
            .episodes
            .iter()
            .filter(|episode| short(episode))
            .map(|episode| {
                format!(
                    "left out: participant {}, session {}: {} pooled frames at stride {stride}, \
                     fewer than the {frames} of a window (its windows would be padding; a \
                     smaller --stride pools fewer rows per frame)",
                    episode.key.subject,
                    episode.key.episode,
                    episode.frames.len()
                )
            })
            .collect();
        let kept: Vec<EpisodeKey> =
            self.episodes.iter().filter(|e| !short(e)).map(|e| e.key.clone()).collect();
        self.episodes.retain(|episode| !short(episode));
        let provenance = std::mem::take(&mut self.provenance);
        let sources = provenance
            .sources
            .into_iter()
            .filter(|source| {
                kept.iter().any(|k| k.subject == source.participant && k.episode == source.session)
            })
            .collect();
        self.provenance = Provenance::of(sources, provenance.target, provenance.rollouts);
        notes
    }

    /// Keeps only the subjects for which `keep` holds, provenance included.
    pub fn retain_subjects(&mut self, keep: impl Fn(&str) -> bool) {
        self.episodes.retain(|episode| keep(&episode.key.subject));
        let provenance = std::mem::take(&mut self.provenance);
        let sources =
            provenance.sources.into_iter().filter(|source| keep(&source.participant)).collect();
        self.provenance = Provenance::of(sources, provenance.target, provenance.rollouts);
    }

    /// Pooled frames per second, from the episodes' first and last timestamps.
    pub fn pooled_rate(&self) -> Option<f64> {
        let (frames, seconds) = self
            .episodes
            .iter()
            .filter_map(|e| {
                let span = e.frames.last()?.timestamp - e.frames.first()?.timestamp;
                Some((e.frames.len().checked_sub(1)?, span))
            })
            .fold((0usize, 0.0), |(n, t), (frames, seconds)| (n + frames, t + seconds));
        (seconds > 0.0).then(|| frames as f64 / seconds)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reactions::annotations::{Channel, Interval};
    use crate::reactions::features::FRAME_LEN;

    fn episode() -> EpisodeFrames {
        let frames = (0..6)
            .map(|i| PooledFrame {
                frame: i + 1,
                timestamp: i as f64 * 0.5,
                values: [i as f64; FRAME_LEN],
            })
            .collect();
        EpisodeFrames {
            key: EpisodeKey { subject: "s1".into(), episode: "e1".into() },
            frames,
            events: vec![
                LabelledEvent { time_s: 0.7, label: Label::Reward(RewardClass::Plus6) },
                LabelledEvent { time_s: 2.4, label: Label::Reward(RewardClass::Minus5) },
                LabelledEvent { time_s: 9.0, label: Label::Reward(RewardClass::Minus1) },
            ],
            annotations: Some(Annotations::new(vec![Interval {
                channel: Channel::EyebrowFrown,
                onset_s: 0.6,
                offset_s: 1.4,
            }])),
        }
    }

    #[test]
    fn samples_follow_the_reactions_windows_and_drop_events_outside_the_recording() {
        let set = episode().samples(WindowSpec { before: 1, after: 2 });
        assert_eq!(set.dropped_events, 1);
        let first: Vec<f32> = set.samples[0].fau.chunks(35).map(|f| f[0]).collect();
        // 0.7 s falls in frame 2's span (0.5, 1.0]: window frames 1, 2, 3, 4.
        assert_eq!(first, [1.0, 2.0, 3.0, 4.0]);
        let last: Vec<f32> = set.samples[1].head.chunks(54).map(|f| f[0]).collect();
        // 2.4 s falls in frame 5 (2.0, 2.5]: frames 4, 5, 5, 5 (the edge repeats).
        assert_eq!(last, [4.0, 5.0, 5.0, 5.0]);
        let bits = set.samples[0].annotations.as_ref().unwrap();
        let frown: Vec<f32> = bits.chunks(10).map(|f| f[Channel::EyebrowFrown.index()]).collect();
        assert_eq!(frown, [0.0, 1.0, 1.0, 0.0]);
    }

    fn source(participant: &str, population: Option<SimulatedPopulation>) -> SessionSource {
        SessionSource {
            participant: participant.into(),
            session: format!("{participant}-e1"),
            episode: "e1".into(),
            reactions: "test".into(),
            simulated: population.is_some(),
            population,
            incomplete: None,
            data_digest: String::new(),
        }
    }

    #[test]
    fn the_provenance_says_when_reactions_are_simulated() {
        let easy = SimulatedPopulation { seed: 7, difficulty: Difficulty::Easy };
        let all = Provenance::of(
            vec![source("a", Some(easy)), source("b", Some(easy))],
            Target::Reward,
            None,
        );
        assert_eq!(all.populations, [easy]);
        let text = all.statement();
        assert!(text.starts_with("SIMULATED reactions: all 2 sessions"), "{text}");
        assert!(text.contains("population seed 7, difficulty easy"), "{text}");
        let mixed =
            Provenance::of(vec![source("a", Some(easy)), source("b", None)], Target::Reward, None);
        assert!(mixed.statement().starts_with("SIMULATED reactions in 1 of 2 sessions"));
        let human = Provenance::of(vec![source("a", None)], Target::Reward, None);
        assert!(!human.simulated());
        assert_eq!(human.statement(), "recorded reactions (1 sessions, none simulated)");
        let mut cohort = Cohort {
            stride: 5,
            episodes: vec![episode()],
            provenance: Provenance::of(
                vec![source("s1", None), source("s2", Some(easy))],
                Target::Reward,
                None,
            ),
        };
        cohort.retain_subjects(|subject| subject == "s1");
        assert_eq!((cohort.episodes.len(), cohort.provenance.sessions), (1, 1));
        assert!(!cohort.provenance.simulated() && cohort.provenance.populations.is_empty());
        // Six frames half a second apart: two per second.
        assert!((cohort.pooled_rate().unwrap() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn episodes_shorter_than_a_window_are_left_out_with_their_provenance() {
        // Cohort keys name the session an episode was shown in.
        let mut long = episode();
        long.key.episode = "s1-e1".into();
        let mut short = episode();
        short.key = EpisodeKey { subject: "s2".into(), episode: "s2-e1".into() };
        short.frames.truncate(3);
        let mut cohort = Cohort {
            stride: 5,
            episodes: vec![long, short],
            provenance: Provenance::of(
                vec![source("s1", None), source("s2", None)],
                Target::Reward,
                None,
            ),
        };
        let notes = cohort.leave_out_shorter_than(4);
        assert_eq!(
            notes,
            [
                "left out: participant s2, session s2-e1: 3 pooled frames at stride 5, fewer than the \
              4 of a window (its windows would be padding; a smaller --stride pools fewer rows \
              per frame)"
            ]
        );
        assert_eq!(cohort.episodes.len(), 1);
        assert_eq!(cohort.provenance.sources.len(), 1);
        assert_eq!(cohort.provenance.sources[0].participant, "s1");
        assert!(cohort.leave_out_shorter_than(6).is_empty(), "6 frames fill a window of 6");
    }

    #[test]
    fn too_few_sessions_for_many_participants_is_said_in_lines_of_bounded_length() {
        let episodes: Vec<EpisodeFrames> = (0..250)
            .flat_map(|person| {
                let sessions = if person < 200 { 2 } else { 1 };
                (0..sessions).map(move |session| {
                    let mut episode = episode();
                    let subject = format!("sim-{person:03}");
                    episode.key = EpisodeKey { episode: format!("{subject}-e{session}"), subject };
                    episode
                })
            })
            .collect();
        let mut cohort = Cohort { stride: 5, episodes, provenance: Provenance::default() };
        let error = cohort.keep_complete_participants().unwrap_err();
        assert_eq!(
            error.to_string(),
            "no participant has the 3 usable sessions the protocol needs (200 have 2, 50 have 1)"
        );
        let details = error.details();
        assert_eq!(
            details[1],
            "usable sessions per participant: sim-000: 2, sim-001: 2, sim-002: 2, sim-003: 2 \
             and 246 more"
        );
        for line in std::iter::once(error.to_string()).chain(details) {
            assert!(line.chars().count() <= 100, "{} characters: {line}", line.chars().count());
        }
    }

    #[test]
    fn reward_values_map_to_classes() {
        assert_eq!(RewardClass::from_reward(-1.0), Some(RewardClass::Minus1));
        assert_eq!(RewardClass::from_reward(0.0), None);
        assert!((RewardClass::Plus6.reward() - 6.0).abs() < 1e-12);
    }
}
