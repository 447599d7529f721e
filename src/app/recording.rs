//! A live session: an episode shown step by step at the study's pace while reactions
//! stream in and everything is recorded as it happens.
//!
//! [`RecordingSession`] is driven by [`Action`]s like every state: `Tick`s advance the
//! episode and poll the reaction source (never blocking), space pauses, `q` quits. The
//! simulated observer is told each event as it is shown (rewards, plan changes, and an
//! approach before the object is reached), so it reacts to what it sees. The view draws
//! [`RecordingSession::snapshot`]; the caller ends with [`RecordingSession::finish`].

use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use super::action::Action;
use super::capture::{Capture, Captured, ReactionPlan, SourceStatus, reaction_origin};
use super::episode::{EpisodeSnapshot, Playback};
use super::trajectory_snapshot::TrajectorySnapshot;
use crate::reactions::live::Wakeup;
use crate::reactions::process::VIDEO_END_WAIT;
use crate::robotaxi::episode::{Summary, observer_timeline};
use crate::robotaxi::planner::RewardMapping;
use crate::robotaxi::record::RecordedStep;
use crate::robotaxi::{ObjectKind, Recording};
use crate::session::clock::ClockEstimate;
use crate::session::format::{ClockSetting, EndNote, ReactionOrigin, SessionMeta, Status, rfc3339};
use crate::session::outlets::Outlets;
use crate::session::plan::Feed;
use crate::session::{SessionError, name};
use crate::timeline::{EventKind, TimedEvent};

/// Reactions last up to about 3.6 s after an event (paper Appx. D).
pub const DEFAULT_TAIL: Duration = Duration::from_secs(4);

/// What a live session needs to start.
#[derive(Debug, Clone)]
pub struct RecordingSetup {
    /// The sessions folder the session is written into.
    pub sessions_dir: PathBuf,
    /// The session's name; by default `<participant>-<episode>`.
    pub name: Option<String>,
    pub participant: String,
    pub condition: String,
    pub notes: String,
    pub episode: Feed,
    pub steps_per_second: f64,
    pub reactions: ReactionPlan,
    /// How long reactions are still recorded after the last step.
    pub tail: Duration,
    /// The LSL outlets the session is published on as it happens (`--lsl`).
    pub outlets: Option<Outlets>,
}

/// Where the recording stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RecordingState<'a> {
    Recording,
    /// The episode is over; reactions are recorded a little longer.
    Tail {
        remaining: Duration,
    },
    /// The episode and its tail are recorded; the OpenFace the session started is
    /// finishing its video (and rewriting its file), awaited a little longer.
    OpenFaceFinishing {
        remaining: Duration,
    },
    /// Everything is recorded; the session can be finished.
    Done,
    /// Writing failed; the episode is paused.
    Failed(&'a str),
}

/// What a live session shows: a Robotaxi episode or a robot trajectory.
#[derive(Debug, Clone)]
pub enum ShownSnapshot<'a> {
    Robotaxi(EpisodeSnapshot<'a>),
    Sorting(TrajectorySnapshot<'a>),
}

/// What the live view shows.
#[derive(Debug, Clone)]
pub struct RecordingSnapshot<'a> {
    pub episode: ShownSnapshot<'a>,
    pub session: &'a str,
    pub source: SourceStatus<'a>,
    pub recording: RecordingState<'a>,
}

/// How a finished session turned out.
#[derive(Debug, Clone)]
pub struct Finished {
    pub dir: PathBuf,
    pub status: Status,
    pub summary: Summary,
    pub frames: u64,
    /// The first segment's clock offset over all its lines, as stored.
    pub clock: Option<ClockEstimate>,
    /// What was left out of output of several faces.
    pub faces_note: Option<String>,
}

impl Finished {
    /// Where it was saved and what it holds: `DIR: status, N steps, return +R, F reaction
    /// frames`.
    pub fn outline(&self) -> String {
        format!(
            "{}: {}, {} steps, return {:+}, {} reaction frames",
            self.dir.display(),
            self.status.name(),
            self.summary.steps,
            self.summary.total,
            self.frames
        )
    }
}

/// What every live run keeps beside what it shows: the session folder being written
/// with its reaction source, the session clock (the sum of the ticks), when the
/// episode ended and how long reactions are recorded after it.
#[derive(Debug)]
pub struct RecordingCore {
    pub capture: Capture,
    pub elapsed: Duration,
    pub finished_at: Option<Duration>,
    pub tail: Duration,
    pub started_unix_ms: u64,
}

impl RecordingCore {
    /// A run recording into `capture`, its clock at 0, started at `started_unix_ms`.
    pub fn new(capture: Capture, tail: Duration, started_unix_ms: u64) -> Self {
        Self { capture, elapsed: Duration::ZERO, finished_at: None, tail, started_unix_ms }
    }

    /// Marks the episode shown to the end now.
    pub fn finish_showing(&mut self) {
        self.finished_at = Some(self.elapsed);
    }

    /// How long ago the tail after the episode ended, once it has.
    fn past_tail(&self) -> Option<Duration> {
        let end = self.finished_at? + self.tail;
        self.elapsed.checked_sub(end)
    }
}

/// What recording a session asks of it, whatever it shows: the record command's loop,
/// the study and the Live view drive Robotaxi and robot sessions alike through this.
/// A run supplies what it shows; the rest comes from its [`RecordingCore`].
pub trait RecordingRun {
    fn core(&self) -> &RecordingCore;
    fn core_mut(&mut self) -> &mut RecordingCore;
    /// Handles an action other than help and quit.
    fn act(&mut self, action: Action);
    /// What is on screen.
    fn shown(&self) -> ShownSnapshot<'_>;
    /// The step (or sample) on screen and the last one.
    fn position(&self) -> (usize, usize);
    /// What [`RecordingRun::position`] counts.
    fn unit(&self) -> &'static str {
        "step"
    }
    /// The return so far.
    fn total(&self) -> i64;

    /// Calls `wakeup` whenever reactions arrived that the next tick takes in.
    fn wake_on_reactions(&self, wakeup: Wakeup) {
        self.core().capture.wake_with(wakeup);
    }

    fn update(&mut self, action: Action) {
        // Help and quit are the application's: its shell takes them before any view.
        if !matches!(action, Action::Quit | Action::ToggleHelp) {
            self.act(action);
        }
    }
    /// What the live view shows now.
    fn snapshot(&self) -> RecordingSnapshot<'_> {
        let core = self.core();
        RecordingSnapshot {
            episode: self.shown(),
            session: core.capture.meta().id.as_str(),
            source: self.source_status(),
            recording: recording_state(self.failure(), core),
        }
    }
    /// The session clock.
    fn elapsed(&self) -> Duration {
        self.core().elapsed
    }
    /// Shown to the end and the reactions after it recorded.
    fn is_complete(&self) -> bool {
        let core = self.core();
        core.past_tail().is_some_and(|waited| core.capture.settled(waited))
    }
    /// Why recording stopped, if writing failed.
    fn failure(&self) -> Option<&str> {
        self.core().capture.failure()
    }
    fn source_status(&self) -> SourceStatus<'_> {
        let core = self.core();
        core.capture.source_status(core.elapsed)
    }
    fn dir(&self) -> &std::path::Path {
        self.core().capture.dir()
    }
}

impl RecordingRun for RecordingSession {
    fn core(&self) -> &RecordingCore {
        &self.core
    }
    fn core_mut(&mut self) -> &mut RecordingCore {
        &mut self.core
    }
    fn act(&mut self, action: Action) {
        match action {
            Action::TogglePlay => {
                self.running = !self.running && !self.episode_over() && self.failure().is_none();
            }
            Action::Steer(heading) if self.episode.is_driven() => {
                self.episode.steer(heading);
                self.running = !self.episode_over() && self.failure().is_none();
            }
            Action::Tick(elapsed) => self.tick(elapsed),
            _ => {}
        }
    }
    fn shown(&self) -> ShownSnapshot<'_> {
        ShownSnapshot::Robotaxi(self.episode_snapshot())
    }
    fn position(&self) -> (usize, usize) {
        (self.shown, self.last_block())
    }
    fn total(&self) -> i64 {
        self.total
    }
}

/// A session being shown and recorded.
#[derive(Debug)]
pub struct RecordingSession {
    title: String,
    episode: Feed,
    /// Per block: what the observer is told when it is shown (times in blocks).
    /// A driven episode's cues are added as its steps are taken.
    cues: Vec<Vec<EventKind>>,
    /// The block on screen.
    shown: usize,
    total: i64,
    steps_per_second: f64,
    /// Time between steps at that pace.
    period: Duration,
    running: bool,
    since_step: Duration,
    core: RecordingCore,
}

impl RecordingSession {
    /// Creates the session folder, starts the reaction source and shows the initial
    /// field; `start` is the moment the session clock reads 0. The ticks must add up to
    /// the time since `start`, so steps and reaction arrivals share one clock.
    pub fn start(setup: RecordingSetup, start: Instant) -> Result<Self, SessionError> {
        name::check("participant", &setup.participant)?;
        let period = step_period(setup.steps_per_second)?;
        let shown = setup.episode.shown();
        if shown.recording.steps.is_empty() {
            return Err(SessionError::Invalid {
                file: shown.id.clone().into(),
                problem: "the episode has no field to show".to_owned(),
            });
        }
        let base = session_base(setup.name.as_deref(), &setup.participant, &shown.id)?;
        let started_unix_ms = unix_ms_now();
        let meta = session_meta(&setup, reaction_origin(&setup.reactions), started_unix_ms);
        let mut capture =
            Capture::start(&setup.sessions_dir, &base, meta, &setup.reactions, start)?;
        if let Some(outlets) = &setup.outlets {
            capture.publish(outlets, None);
        }
        if let Some(step) = shown.timeline_step_at(0, 0.0, Some(started_unix_ms)) {
            capture.recorder().step(&step)?;
        }
        capture.recorder().flush()?;
        let cues =
            if setup.episode.is_driven() { vec![Vec::new()] } else { cues(&shown.recording) };
        let title = format!("{} · {}", setup.participant, shown.id);
        let running = !setup.episode.is_driven();
        let session = Self {
            title,
            episode: setup.episode,
            cues,
            shown: 0,
            total: 0,
            steps_per_second: setup.steps_per_second,
            period,
            running,
            since_step: Duration::ZERO,
            core: RecordingCore::new(capture, setup.tail, started_unix_ms),
        };
        session.tell_observer(0);
        Ok(session)
    }

    fn tick(&mut self, elapsed: Duration) {
        self.core.elapsed += elapsed;
        if self.running && !self.core.capture.holding() {
            self.since_step += elapsed;
            while self.since_step >= self.period && !self.episode_over() && self.failure().is_none()
            {
                self.since_step -= self.period;
                self.show(self.shown + 1);
            }
        }
        self.core.capture.poll(self.core.elapsed.as_secs_f64());
        self.stop_on_failure();
    }

    fn last_block(&self) -> usize {
        self.episode.last_block()
    }

    fn episode_over(&self) -> bool {
        self.shown >= self.last_block()
    }

    fn show(&mut self, index: usize) {
        let t = self.core.elapsed.as_secs_f64();
        if self.episode.is_driven() {
            self.episode.reach(index);
            let recording = &self.episode.shown().recording;
            if let [.., before, after] = recording.steps.as_slice() {
                self.cues.push(driven_cues(before, after));
            }
        }
        let shown = self.episode.shown();
        let Some(step) = shown.timeline_step_at(index, t, Some(self.core.started_unix_ms)) else {
            return;
        };
        let written = self.core.capture.recorder().step(&step);
        self.core.capture.record(written);
        self.stop_on_failure();
        self.shown = index;
        self.total += i64::from(step.reward);
        self.tell_observer(index);
        if self.episode_over() {
            self.running = false;
            self.core.finish_showing();
        }
    }

    /// Sends the simulated observer what block `index` shows, timed now.
    fn tell_observer(&self, index: usize) {
        let kinds = self.cues.get(index).map_or(&[][..], Vec::as_slice);
        let now = self.core.elapsed.as_secs_f64();
        for event in shown_events(kinds, index, now, self.steps_per_second) {
            self.core.capture.tell(event);
        }
    }

    /// A write error pauses the episode: nothing more can be recorded.
    fn stop_on_failure(&mut self) {
        if self.failure().is_some() {
            self.running = false;
        }
    }

    pub fn is_running(&self) -> bool {
        self.running
    }

    fn episode_snapshot(&self) -> EpisodeSnapshot<'_> {
        let recording = &self.episode.shown().recording;
        // `start` refused episodes without blocks, and `shown` never passes the blocks known.
        let block = &recording.steps[self.shown.min(recording.steps.len() - 1)];
        let rewards = recording.episode_config().rewards;
        let taken = ObjectKind::ALL
            .into_iter()
            .find(|&k| block.reward != 0 && rewards.reward(k) == block.reward);
        let policy_target = block
            .policy
            .and_then(|p| RewardMapping::PSEUDO_OPTIMAL.get(usize::from(p)))
            .map(|m| m.favourite());
        let steps_per_second = self.steps_per_second;
        let playback = if self.episode_over() {
            Playback::Finished
        } else if self.running && self.episode.is_driven() {
            Playback::Driving { steps_per_second }
        } else if self.running {
            Playback::Playing { steps_per_second }
        } else {
            Playback::Paused { steps_per_second }
        };
        EpisodeSnapshot {
            title: &self.title,
            field: &block.field,
            step: self.shown,
            last: self.last_block(),
            reward: block.reward,
            total: self.total,
            taken,
            policy_target,
            ranking: None,
            rewards,
            playback,
        }
    }

    /// Stops the source and finalises the session: `complete` when the whole episode
    /// was shown, else `aborted` with `reason`.
    pub fn finish(self, reason: &str) -> Result<Finished, SessionError> {
        let status = if self.episode_over() { Status::Complete } else { Status::Aborted };
        self.finish_as(status, reason)
    }

    /// Stops the source and finalises the session as `status`, ended for `reason`.
    pub fn finish_as(self, status: Status, reason: &str) -> Result<Finished, SessionError> {
        let recording = &self.episode.shown().recording;
        let shown = Recording {
            steps: recording.steps[..=self.shown.min(recording.steps.len() - 1)].to_vec(),
            ..recording.clone()
        };
        let summary = Summary::of(&shown, shown.episode_config().rewards);
        let end = EndNote { reason: reason.to_owned(), steps: summary.steps, total: summary.total };
        let Captured { dir, frames, clock, faces_note } = self.core.capture.finish(status, end)?;
        Ok(Finished { dir, status, summary, frames, clock, faces_note })
    }
}

/// The time between steps at `steps_per_second`; an error for a pace that has none.
pub fn step_period(steps_per_second: f64) -> Result<Duration, SessionError> {
    Duration::try_from_secs_f64(1.0 / steps_per_second)
        .ok()
        .filter(|p| !p.is_zero())
        .ok_or(SessionError::BadPace(steps_per_second))
}

/// Why a run ends by itself now, if it does: shown and recorded to the end, or writing
/// failed.
pub fn self_ending(run: &impl RecordingRun) -> Option<&'static str> {
    if run.is_complete() {
        Some(COMPLETED)
    } else if run.failure().is_some() {
        Some(RECORDING_FAILED)
    } else {
        None
    }
}

/// Why a session ended when it was shown to the end and its tail recorded.
pub const COMPLETED: &str = "completed";
/// Why a session ended when writing it failed.
pub const RECORDING_FAILED: &str = "recording failed";

/// Where a recording stands: failed, in the tail after the episode, done, or going.
pub fn recording_state<'a>(failure: Option<&'a str>, core: &RecordingCore) -> RecordingState<'a> {
    if let Some(failure) = failure {
        return RecordingState::Failed(failure);
    }
    let Some(at) = core.finished_at else { return RecordingState::Recording };
    match core.past_tail() {
        None => RecordingState::Tail { remaining: (at + core.tail).saturating_sub(core.elapsed) },
        Some(waited) if !core.capture.settled(waited) => {
            RecordingState::OpenFaceFinishing { remaining: VIDEO_END_WAIT.saturating_sub(waited) }
        }
        Some(_) => RecordingState::Done,
    }
}

/// The session's folder name: `custom` (checked), or `<participant>-<episode>`.
pub fn session_base(
    custom: Option<&str>,
    participant: &str,
    episode: &str,
) -> Result<String, SessionError> {
    match custom {
        Some(custom) => {
            name::check("session name", custom)?;
            Ok(custom.to_owned())
        }
        None => Ok(name::derived(&[participant, episode])),
    }
}

/// Milliseconds since the Unix epoch, now.
pub fn unix_ms_now() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
}

/// What the observer is told at each block: the study timeline computed with block
/// numbers as times, so each cue lands on the block it belongs to.
fn cues(recording: &Recording) -> Vec<Vec<EventKind>> {
    let blocks = recording.steps.len();
    let index_times: Vec<f64> = (0..blocks).map(|i| i as f64).collect();
    let mut cues = vec![Vec::new(); blocks];
    for event in observer_timeline(recording, &index_times).events {
        let index = event.time_s.round().max(0.0) as usize;
        if let Some(slot) = cues.get_mut(index) {
            slot.push(event.kind);
        }
    }
    cues
}

/// What a person sees happen in a step of a driven episode: its reward (nobody
/// knows ahead where a person will steer, so there are no approach cues).
fn driven_cues(before: &RecordedStep, after: &RecordedStep) -> Vec<EventKind> {
    let reward = (after.reward != 0).then(|| EventKind::Reward { value: f64::from(after.reward) });
    let replanned = after.policy != before.policy && before.reward == 0 && after.policy.is_some();
    reward.into_iter().chain(replanned.then_some(EventKind::PlanChange)).collect()
}

/// The events block `index` shows at session time `now`; an approach names when the
/// object will be reached at the pace.
fn shown_events(
    kinds: &[EventKind],
    index: usize,
    now: f64,
    steps_per_second: f64,
) -> impl Iterator<Item = TimedEvent> + '_ {
    kinds.iter().map(move |kind| {
        let kind = match *kind {
            EventKind::Anticipation { value, arrival_s } => EventKind::Anticipation {
                value,
                arrival_s: now + (arrival_s - index as f64) / steps_per_second,
            },
            ref other => other.clone(),
        };
        TimedEvent { time_s: now, kind }
    })
}

fn session_meta(
    setup: &RecordingSetup,
    reactions: ReactionOrigin,
    started_unix_ms: u64,
) -> SessionMeta {
    let clock = ClockSetting::Estimated { segments: Vec::new() };
    SessionMeta {
        condition: setup.condition.clone(),
        started_at: Some(rfc3339(started_unix_ms)),
        started_unix_ms: Some(started_unix_ms),
        steps_per_second: Some(setup.steps_per_second),
        notes: setup.notes.clone(),
        ..SessionMeta::new(&setup.participant, setup.episode.shown(), reactions, clock)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robotaxi::EpisodeConfig;
    use crate::robotaxi::episode::steady_step_times;
    use crate::session::plan::ShownEpisode;
    use crate::study::protocol::StudyAgent;

    #[test]
    fn the_observer_is_told_what_the_study_timeline_holds_when_each_block_is_shown() {
        let shown = ShownEpisode::play(StudyAgent::Mixed, 5, EpisodeConfig::STUDY);
        let pace = 1.2;
        let times = steady_step_times(shown.recording.steps.len(), pace);
        let expected = observer_timeline(&shown.recording, &times);
        let cues = cues(&shown.recording);
        let mut told = Vec::new();
        for (index, &now) in times.iter().enumerate() {
            told.extend(shown_events(&cues[index], index, now, pace));
        }
        assert_eq!(told.len(), expected.events.len());
        for (a, b) in told.iter().zip(&expected.events) {
            assert!((a.time_s - b.time_s).abs() < 1e-9, "{a:?} {b:?}");
            match (&a.kind, &b.kind) {
                (
                    EventKind::Anticipation { value: va, arrival_s: aa },
                    EventKind::Anticipation { value: vb, arrival_s: ab },
                ) => assert!((va - vb).abs() < 1e-12 && (aa - ab).abs() < 1e-9, "{a:?} {b:?}"),
                (ka, kb) => assert_eq!(ka, kb),
            }
        }
        assert!(told.iter().any(|e| matches!(e.kind, EventKind::Anticipation { .. })));
    }
}
