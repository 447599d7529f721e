//! A live robot sorting session: a trajectory played at its 40 Hz while reactions
//! stream in, everything recorded as it happens (the robot counterpart of
//! [`super::recording::RecordingSession`]).
//!
//! The simulated observer is told each event of the trajectory's timeline (an arm
//! heading for an object, an object landing in the bin, a change of plan) when the
//! sample it belongs to is shown.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use super::action::Action;
use super::capture::ReactionPlan;
use super::capture::{Capture, Captured, reaction_origin};
use super::recording::{RecordingCore, RecordingRun, ShownSnapshot, session_base, unix_ms_now};
use super::trajectory_snapshot::TrajectoryOnTable;
use crate::session::format::{
    ClockSetting, EndNote, SessionMeta, ShownSample, Status, TABLE_FILE, TRAJECTORY_FILE, rfc3339,
    round_us, unix_ms_at,
};
use crate::session::outlets::Outlets;
use crate::session::{SessionError, name};
use crate::sorting::trajectory::SAMPLE_HZ;
use crate::sorting::{Table, Trajectory};
use crate::timeline::{EventKind, TimedEvent, Timeline};

/// What a live robot sorting session needs to start.
#[derive(Debug, Clone)]
pub struct TrajectorySetup {
    pub sessions_dir: PathBuf,
    /// The session's name; by default `<participant>-<trajectory>`.
    pub name: Option<String>,
    pub participant: String,
    pub condition: String,
    pub notes: String,
    /// The trajectory (checked against its table) and the file it came from.
    pub trajectory: Trajectory,
    pub table: Table,
    pub file: PathBuf,
    pub reactions: ReactionPlan,
    /// How long reactions are still recorded after the last sample.
    pub tail: Duration,
    /// The LSL outlets the session is published on as it happens (`--lsl`).
    pub outlets: Option<Outlets>,
}

/// How a finished robot sorting session turned out.
#[derive(Debug, Clone)]
pub struct TrajectoryFinished {
    pub dir: PathBuf,
    pub status: Status,
    /// Samples shown and their return.
    pub samples: usize,
    pub total: i32,
    pub frames: u64,
    /// What was left out of output of several faces.
    pub faces_note: Option<String>,
}

/// A robot trajectory being shown and recorded.
#[derive(Debug)]
pub struct TrajectorySession {
    title: String,
    trajectory: Trajectory,
    table: Table,
    /// What the observer perceives, on the trajectory's clock.
    timeline: Timeline,
    /// The observer events told so far.
    told: usize,
    /// The sample on screen.
    shown: usize,
    running: bool,
    since_sample: Duration,
    core: RecordingCore,
}

/// Time between samples.
const PERIOD: Duration = Duration::from_millis(25);

impl TrajectorySession {
    /// Creates the session folder (with copies of the trajectory and its table), starts
    /// the reaction source and shows the first sample; `start` is when the session
    /// clock reads 0, and the ticks must add up to the time since then.
    pub fn start(setup: TrajectorySetup, start: Instant) -> Result<Self, SessionError> {
        name::check("participant", &setup.participant)?;
        let trajectory = setup.trajectory;
        if trajectory.samples.is_empty() {
            return Err(SessionError::Invalid {
                file: setup.file,
                problem: "the trajectory has no samples to show".to_owned(),
            });
        }
        let base = session_base(setup.name.as_deref(), &setup.participant, &trajectory.id)?;
        let started_unix_ms = unix_ms_now();
        let clock = ClockSetting::Estimated { segments: Vec::new() };
        let meta = SessionMeta {
            condition: setup.condition,
            started_at: Some(rfc3339(started_unix_ms)),
            started_unix_ms: Some(started_unix_ms),
            notes: setup.notes,
            ..SessionMeta::for_trajectory(
                &setup.participant,
                &trajectory,
                &setup.file.display().to_string(),
                reaction_origin(&setup.reactions),
                clock,
            )
        };
        let mut capture =
            Capture::start(&setup.sessions_dir, &base, meta, &setup.reactions, start)?;
        if let Some(outlets) = &setup.outlets {
            capture.publish(outlets, Some(trajectory.clone()));
        }
        capture.recorder().add_file(TRAJECTORY_FILE, trajectory.to_csv().as_bytes())?;
        capture.recorder().add_file(TABLE_FILE, setup.table.to_json().as_bytes())?;
        let first = ShownSample { sample: 0, t_s: 0.0, unix_ms: Some(started_unix_ms) };
        capture.recorder().shown_sample(&first)?;
        capture.recorder().flush()?;
        let timeline = trajectory.timeline(&setup.table);
        let mut session = Self {
            title: format!("{} · {}", setup.participant, trajectory.id),
            trajectory,
            table: setup.table,
            timeline,
            told: 0,
            shown: 0,
            running: true,
            since_sample: Duration::ZERO,
            core: RecordingCore::new(capture, setup.tail, started_unix_ms),
        };
        session.tell_observer();
        Ok(session)
    }

    fn tick(&mut self, elapsed: Duration) {
        self.core.elapsed += elapsed;
        if self.running && !self.core.capture.holding() {
            self.since_sample += elapsed;
            while self.since_sample >= PERIOD && !self.over() && self.failure().is_none() {
                self.since_sample -= PERIOD;
                self.show(self.shown + 1);
            }
        }
        self.core.capture.poll(self.core.elapsed.as_secs_f64());
        if self.failure().is_some() {
            self.running = false;
        }
    }

    fn last(&self) -> usize {
        self.trajectory.samples.len() - 1
    }

    fn over(&self) -> bool {
        self.shown >= self.last()
    }

    fn show(&mut self, index: usize) {
        let t_s = round_us(self.core.elapsed.as_secs_f64());
        let line = ShownSample {
            sample: index,
            t_s,
            unix_ms: unix_ms_at(Some(self.core.started_unix_ms), t_s),
        };
        let written = self.core.capture.recorder().shown_sample(&line);
        self.core.capture.record(written);
        self.shown = index;
        self.tell_observer();
        if self.over() {
            self.running = false;
            self.core.finish_showing();
        }
    }

    /// Tells the observer the timeline's events up to the sample on screen, timed now.
    fn tell_observer(&mut self) {
        let shown_s = self.trajectory.samples[self.shown].time_s;
        let now = self.core.elapsed.as_secs_f64();
        while let Some(event) = self.timeline.events.get(self.told) {
            if event.time_s > shown_s + 0.5 / SAMPLE_HZ {
                break;
            }
            let kind = match event.kind {
                EventKind::Anticipation { value, arrival_s } => {
                    EventKind::Anticipation { value, arrival_s: now + (arrival_s - event.time_s) }
                }
                ref other => other.clone(),
            };
            self.core.capture.tell(TimedEvent { time_s: now, kind });
            self.told += 1;
        }
    }

    pub fn is_running(&self) -> bool {
        self.running
    }

    /// Stops the source and finalises the session: `complete` when the whole
    /// trajectory was shown, else `aborted` with `reason`.
    pub fn finish(self, reason: &str) -> Result<TrajectoryFinished, SessionError> {
        let status = if self.over() { Status::Complete } else { Status::Aborted };
        self.finish_as(status, reason)
    }

    /// Stops the source and finalises the session as `status`, ended for `reason`.
    pub fn finish_as(
        self,
        status: Status,
        reason: &str,
    ) -> Result<TrajectoryFinished, SessionError> {
        let total = self.trajectory.return_at(self.trajectory.samples[self.shown].time_s);
        let samples = self.shown + 1;
        let end = EndNote { reason: reason.to_owned(), steps: samples, total: i64::from(total) };
        let Captured { dir, frames, faces_note, .. } = self.core.capture.finish(status, end)?;
        Ok(TrajectoryFinished { dir, status, samples, total, frames, faces_note })
    }
}

impl RecordingRun for TrajectorySession {
    fn core(&self) -> &RecordingCore {
        &self.core
    }
    fn core_mut(&mut self) -> &mut RecordingCore {
        &mut self.core
    }
    fn act(&mut self, action: Action) {
        match action {
            Action::TogglePlay => {
                self.running = !self.running && !self.over() && self.failure().is_none();
            }
            Action::Tick(elapsed) => self.tick(elapsed),
            _ => {}
        }
    }
    fn shown(&self) -> ShownSnapshot<'_> {
        let shown = TrajectoryOnTable {
            title: &self.title,
            trajectory: &self.trajectory,
            table: &self.table,
        };
        ShownSnapshot::Sorting(shown.at(self.shown, self.running, 1.0))
    }
    fn position(&self) -> (usize, usize) {
        (self.shown, self.last())
    }
    fn unit(&self) -> &'static str {
        "sample"
    }
    fn total(&self) -> i64 {
        i64::from(self.trajectory.return_at(self.trajectory.samples[self.shown].time_s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reactions::observer::{Difficulty, Population};
    use crate::sorting::builtin::builtin;

    fn started(dir: &std::path::Path) -> TrajectorySession {
        let setup = TrajectorySetup {
            sessions_dir: dir.to_owned(),
            name: None,
            participant: "p1".to_owned(),
            condition: "observe".to_owned(),
            notes: String::new(),
            trajectory: builtin().unwrap().remove(0),
            table: Table::standard(),
            file: "recycle-can.csv".into(),
            reactions: ReactionPlan::Simulated {
                population: Population::new(0, Difficulty::Easy),
                person: 0,
                session: 0,
            },
            tail: Duration::from_millis(100),
            outlets: None,
        };
        TrajectorySession::start(setup, Instant::now()).unwrap()
    }

    #[test]
    fn shows_forty_samples_a_second_and_pauses() {
        let dir = tempfile::tempdir().unwrap();
        let mut live = started(dir.path());
        live.update(Action::Tick(Duration::from_millis(500)));
        assert_eq!(live.position().0, 20);
        live.update(Action::TogglePlay);
        assert!(!live.is_running());
        live.update(Action::Tick(Duration::from_secs(2)));
        assert_eq!(live.position().0, 20, "paused: no samples shown");
        live.update(Action::TogglePlay);
        live.update(Action::Tick(Duration::from_millis(250)));
        assert_eq!(live.position().0, 30);
        let finished = live.finish("stopped by the user").unwrap();
        assert_eq!((finished.status, finished.samples), (Status::Aborted, 31));
    }

    #[test]
    fn the_whole_trajectory_completes_with_its_return() {
        let dir = tempfile::tempdir().unwrap();
        let mut live = started(dir.path());
        for _ in 0..100 {
            live.update(Action::Tick(Duration::from_millis(100)));
        }
        assert!(live.is_complete());
        let finished = live.finish("completed").unwrap();
        assert_eq!((finished.status, finished.total), (Status::Complete, 2));
    }
}
