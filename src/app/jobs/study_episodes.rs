//! A study's background work: its episodes started and finalised as sessions, and the
//! participant's progress saved. The study asks for each as a [`StudyEffect`]; the
//! runtime performs it with [`perform`], through the command's [`EpisodeStarter`] (so
//! the study does not know how reactions are recorded), and reports a [`StudyMessage`].

use std::path::PathBuf;
use std::time::Instant;

use crate::app::action::Action;
use crate::app::recording::{COMPLETED, RecordingRun, RecordingSession, RecordingSnapshot};
use crate::app::trajectory_recording::TrajectorySession;
use crate::session::format::Status as SessionStatus;
use crate::study::progress::Progress;
use crate::study::protocol::{EpisodePlan, TrajectoryPlan};

/// Why an episode could not start or be saved.
pub type EpisodeError = Box<dyn std::error::Error + Send + Sync>;

/// An episode shown during the study (practice or observed), recorded as a session.
pub trait StudyEpisode: std::fmt::Debug + Send {
    fn update(&mut self, action: Action);
    /// The episode, the reaction source and the recording, for the view.
    fn snapshot(&self) -> RecordingSnapshot<'_>;
    /// The episode is over and its session recorded to the end.
    fn is_finished(&self) -> bool;
    /// Finalises the session: complete if the episode ran to its end, else aborted
    /// because of `stopped`.
    fn finish(self: Box<Self>, stopped: &str) -> Result<Recorded, EpisodeError>;
}

impl StudyEpisode for RecordingSession {
    fn update(&mut self, action: Action) {
        RecordingRun::update(self, action);
    }

    fn snapshot(&self) -> RecordingSnapshot<'_> {
        RecordingRun::snapshot(self)
    }

    fn is_finished(&self) -> bool {
        self.is_complete()
    }

    fn finish(self: Box<Self>, stopped: &str) -> Result<Recorded, EpisodeError> {
        let (status, reason) = ending(self.is_complete(), stopped);
        let finished = self.finish_as(status, reason)?;
        Ok(Recorded::of(&finished.dir, finished.summary.total))
    }
}

impl StudyEpisode for TrajectorySession {
    fn update(&mut self, action: Action) {
        RecordingRun::update(self, action);
    }

    fn snapshot(&self) -> RecordingSnapshot<'_> {
        RecordingRun::snapshot(self)
    }

    fn is_finished(&self) -> bool {
        self.is_complete()
    }

    fn finish(self: Box<Self>, stopped: &str) -> Result<Recorded, EpisodeError> {
        let (status, reason) = ending(self.is_complete(), stopped);
        let finished = self.finish_as(status, reason)?;
        Ok(Recorded::of(&finished.dir, i64::from(finished.total)))
    }
}

/// How a study episode's session ends: complete only when recorded to the end of its
/// tail, since a study run again repeats any episode it did not finish (an episode cut
/// in its tail saved as complete would be a second complete session of it).
fn ending(complete: bool, stopped: &str) -> (SessionStatus, &str) {
    if complete { (SessionStatus::Complete, COMPLETED) } else { (SessionStatus::Aborted, stopped) }
}

/// A finalised episode.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recorded {
    pub session: String,
    pub points: i64,
}

impl Recorded {
    /// The session in `dir` (named by its folder), earning `points`.
    fn of(dir: &std::path::Path, points: i64) -> Self {
        let session =
            dir.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        Self { session, points }
    }
}

/// Starts the study's episodes, each as a new session whose clock starts at `start`.
pub trait EpisodeStarter {
    fn practice(
        &mut self,
        seed: u64,
        start: Instant,
    ) -> Result<Box<dyn StudyEpisode>, EpisodeError>;
    fn observed(
        &mut self,
        index: usize,
        plan: &EpisodePlan,
        vehicle: &str,
        start: Instant,
    ) -> Result<Box<dyn StudyEpisode>, EpisodeError>;
    /// Robot trajectory `index` of the study.
    fn trajectory(
        &mut self,
        index: usize,
        plan: &TrajectoryPlan,
        start: Instant,
    ) -> Result<Box<dyn StudyEpisode>, EpisodeError>;
}

/// The episode a study asks to start.
#[derive(Debug, Clone)]
pub enum EpisodeAsk {
    /// The practice drive on the field of `seed`.
    Practice { seed: u64 },
    /// Observed episode `index` (from 0), under the leased `vehicle`.
    Observed { index: usize, plan: EpisodePlan, vehicle: String },
    /// Robot trajectory `index` (from 0).
    Trajectory { index: usize, plan: TrajectoryPlan },
}

/// Work a study asks for.
#[derive(Debug)]
pub enum StudyEffect {
    /// Start an episode as a new session on the loop's clock, reporting
    /// [`StudyMessage::Started`].
    Start(EpisodeAsk),
    /// Finalise an episode's session, aborted for `reason` unless it ran to its end,
    /// reporting [`StudyMessage::Finished`].
    Finish { episode: Box<dyn StudyEpisode>, reason: String },
    /// Write the participant's progress to `path`, reporting
    /// [`StudyMessage::ProgressSaved`].
    SaveProgress { path: PathBuf, progress: Box<Progress> },
}

/// What a study's work reports.
#[derive(Debug)]
pub enum StudyMessage {
    /// The episode asked for started, or why it could not.
    Started(Result<Box<dyn StudyEpisode>, String>),
    /// The episode's session was finalised (what it earned), or why not.
    Finished(Result<Recorded, String>),
    /// The progress was written, or why not.
    ProgressSaved(Result<(), String>),
}

/// Performs `effect`, an episode started by `starter` on the loop's clock at `now`.
pub fn perform(
    effect: StudyEffect,
    starter: &mut dyn EpisodeStarter,
    now: Instant,
) -> StudyMessage {
    match effect {
        StudyEffect::Start(ask) => {
            let started = match &ask {
                EpisodeAsk::Practice { seed } => starter.practice(*seed, now),
                EpisodeAsk::Observed { index, plan, vehicle } => {
                    starter.observed(*index, plan, vehicle, now)
                }
                EpisodeAsk::Trajectory { index, plan } => starter.trajectory(*index, plan, now),
            };
            StudyMessage::Started(started.map_err(|e| e.to_string()))
        }
        StudyEffect::Finish { episode, reason } => {
            StudyMessage::Finished(episode.finish(&reason).map_err(|e| e.to_string()))
        }
        StudyEffect::SaveProgress { path, progress } => {
            StudyMessage::ProgressSaved(progress.save(&path).map_err(|e| e.to_string()))
        }
    }
}
