//! The recording half of a live session, whatever it shows: where the reactions come
//! from ([`ReactionPlan`]), the session folder, the reaction source (polled, never
//! blocking) and how it is doing ([`SourceStatus`]), the clock alignment and the
//! simulated observer's ear.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{Sender, channel};
use std::time::{Duration, Instant};

use crate::lsl::Lsl;
use crate::reactions::annotations::Annotations;
use crate::reactions::live::{LiveEvent, LiveSource, LiveStats, LslSeen, RestartCause, Wakeup};
use crate::reactions::observer::Population;
use crate::reactions::openface::{Frame, other_faces_note};
use crate::reactions::process::{
    self, OpenFaceChild, OpenFaceInput, OpenFaceLaunch, OpenFaceState, VIDEO_END_WAIT,
};
use crate::session::clock::{ClockEstimate, ClockEstimator, SPREAD_WARNING_S, spread_warning};
use crate::session::format::{
    ClockSample, ClockSetting, EndNote, ReactionOrigin, SessionMeta, Status, round_us,
};
use crate::session::outlets::{Outlets, Publisher};
use crate::session::recorder::save_annotations;
use crate::session::{Recorder, SessionError};
use crate::sorting::Trajectory;
use crate::timeline::TimedEvent;

/// Where the reactions come from.
#[derive(Debug, Clone)]
pub enum ReactionPlan {
    /// A CSV OpenFace is writing (`FeatureExtraction -device 0 -of FILE`); the rows of
    /// `face` (`face_id`) are the reactions.
    Follow { path: PathBuf, face: u32 },
    /// OpenFace lines on standard input, the rows of `face` used.
    Stdin { face: u32 },
    /// OpenFace started by the session ([`crate::reactions::process`]), writing into the
    /// session folder, its CSV followed; the rows of `face` used.
    Started { launch: OpenFaceLaunch, face: u32 },
    /// OpenFace rows from the LSL stream named `stream` (`--lsl-openface`), the rows of
    /// `face` used; each session opens its own inlet.
    Lsl { lsl: Lsl, stream: String, face: u32 },
    /// The simulated observer, paced in real time.
    Simulated { population: Population, person: usize, session: u64 },
}

impl ReactionPlan {
    /// The face whose rows are the reactions (the simulated observer has one).
    pub fn face(&self) -> u32 {
        match self {
            Self::Follow { face, .. }
            | Self::Stdin { face }
            | Self::Started { face, .. }
            | Self::Lsl { face, .. } => *face,
            Self::Simulated { .. } => 0,
        }
    }
}

/// How the reaction source is doing, for the status line.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SourceStatus<'a> {
    pub label: &'a str,
    pub simulated: bool,
    pub frames: u64,
    pub fps: f64,
    pub since_last_frame: Option<Duration>,
    pub tracking: Option<f64>,
    pub bad_lines: u64,
    pub clock: Option<ClockEstimate>,
    /// Times the OpenFace output started over, and why it last did.
    pub restarts: usize,
    pub restart_cause: Option<RestartCause>,
    /// OpenFace's rewrite of its file at the end (`-aus`), once seen.
    pub rewrite: Option<RewriteSeen>,
    /// The face read and the rows of other faces left out (recorded, not used).
    pub face: u32,
    pub other_faces: u64,
    /// The followed file, while it does not exist (waiting for OpenFace to create it).
    pub missing_file: Option<&'a str>,
    /// An LSL source: its clock correction and dropped rows.
    pub lsl: Option<&'a LslSeen>,
    /// The source ended or failed: why.
    pub problem: Option<&'a str>,
    /// The OpenFace the session started, where it stands (`None` for other sources).
    pub openface: Option<&'a str>,
    /// For a video: its frame rate from OpenFace's timestamps (`fps` above is the rate
    /// OpenFace processes it at).
    pub video_fps: Option<f64>,
}

/// What was seen of OpenFace rewriting its file (its `-aus` post-processing).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RewriteSeen {
    /// Its rows and whether it was complete, once handed over (when the source stopped).
    pub final_rows: Option<(usize, bool)>,
    /// The rows received live in the segment it rewrites.
    pub live_rows: usize,
}

impl SourceStatus<'_> {
    /// What the experimenter must know besides the rates: restarts, OpenFace's rewrite,
    /// the source's problem. Shown by the views and the progress lines alike.
    pub fn notes(&self) -> Vec<String> {
        let mut notes = Vec::new();
        if let Some(openface) = self.openface {
            notes.push(format!("OpenFace {openface}"));
        }
        if let Some(video_fps) = self.video_fps {
            notes.push(format!(
                "video {video_fps:.1} fps, processed at {:.1} fps: the timeline is the video's \
                 time",
                self.fps
            ));
        } else if let Some(clock) = self.clock.filter(|c| c.spread_s > SPREAD_WARNING_S) {
            notes.push(spread_warning(clock.spread_s));
        }
        if self.restarts > 0 {
            let cause =
                self.restart_cause.map_or_else(String::new, |c| format!(" ({})", c.describe()));
            notes.push(format!("restarted {}x: new segment{cause}", self.restarts));
        }
        if let Some(rewrite) = self.rewrite {
            let state = match rewrite.final_rows {
                None => "its final file is kept when the session ends".to_owned(),
                Some((rows, true)) if rows > rewrite.live_rows => format!(
                    "final file of {rows} rows kept ({} rows were rewritten before they were \
                     read live: they are only in the final file)",
                    rows - rewrite.live_rows
                ),
                Some((rows, true)) => format!("final file of {rows} rows kept"),
                Some((rows, false)) => format!(
                    "its rewrite was unfinished ({rows} of {} rows): no final file",
                    rewrite.live_rows
                ),
            };
            notes.push(format!(
                "OpenFace rewrote its CSV (-aus post-processing): the {} live rows stay as \
                 received, {state}",
                rewrite.live_rows
            ));
        }
        if let Some(lsl) = self.lsl {
            notes.push(lsl.describe());
        }
        if let Some(problem) = self.problem {
            notes.push(problem.to_owned());
        }
        notes
    }
}

/// How often a clock-alignment sample is written.
const CLOCK_SAMPLE_EVERY_S: f64 = 1.0;
/// How long finishing waits for the reaction source's last words.
const CLOSE_WAIT: Duration = Duration::from_millis(200);

/// A session folder being written while reactions stream in.
#[derive(Debug)]
pub struct Capture {
    recorder: Recorder,
    start: Instant,
    source: Option<LiveSource>,
    observer: Option<Sender<TimedEvent>>,
    stats: LiveStats,
    clock: ClockEstimator,
    source_label: String,
    restarts: usize,
    restart_cause: Option<RestartCause>,
    rewrite: Option<RewriteSeen>,
    /// Data lines received live in the current segment (bad ones included).
    segment_rows: usize,
    /// The face whose rows are the reactions, and the rows of other faces seen.
    face: u32,
    other_faces: u64,
    /// The followed file, while it does not exist.
    missing_file: Option<String>,
    lsl: Option<LslSeen>,
    source_problem: Option<String>,
    last_pair: Option<(f64, f64)>,
    next_clock_sample_s: f64,
    failure: Option<String>,
    /// The simulated observer's latest gesture marks, saved with the session.
    annotations: Option<Annotations>,
    /// The OpenFace the session started, and where it stands, for the views.
    openface: Option<StartedOpenFace>,
    /// For a video: its time placed on the session clock.
    video: Option<VideoTime>,
}

/// An OpenFace the session started, as last seen.
#[derive(Debug)]
struct StartedOpenFace {
    child: OpenFaceChild,
    shown: String,
    /// It ended by itself (not stopped by the session).
    exited: bool,
}

/// A video's time on the session clock: its first frame is placed when it arrived (the
/// episode waits for it), each later one by its timestamp; the rate is its timestamps'.
#[derive(Debug, Default)]
struct VideoTime {
    offset_s: Option<f64>,
    /// Timestamps of the frames that arrived in the last [`VIDEO_FPS_WINDOW`].
    recent: std::collections::VecDeque<(Instant, f64)>,
}

/// Over how much arrival time a video's own frame rate is measured.
const VIDEO_FPS_WINDOW: Duration = Duration::from_secs(2);

impl VideoTime {
    /// Notes a frame; returns the offset when it is the first.
    fn push(&mut self, arrival_s: f64, arrived: Instant, timestamp_s: f64) -> Option<f64> {
        self.recent.push_back((arrived, timestamp_s));
        while self
            .recent
            .front()
            .is_some_and(|(at, _)| arrived.saturating_duration_since(*at) > VIDEO_FPS_WINDOW)
        {
            self.recent.pop_front();
        }
        if self.offset_s.is_some() {
            return None;
        }
        self.offset_s = Some(arrival_s - timestamp_s);
        self.offset_s
    }

    fn estimate(&self, frames: u64) -> Option<ClockEstimate> {
        let offset_s = self.offset_s?;
        Some(ClockEstimate {
            offset_s,
            spread_s: 0.0,
            samples: usize::try_from(frames).unwrap_or(usize::MAX),
        })
    }

    fn fps(&self) -> Option<f64> {
        let (first, last) = (self.recent.front()?, self.recent.back()?);
        let span = last.1 - first.1;
        (self.recent.len() > 1 && span > 0.0).then(|| (self.recent.len() - 1) as f64 / span)
    }
}

/// What finishing a capture leaves.
#[derive(Debug, Clone)]
pub struct Captured {
    pub dir: PathBuf,
    pub frames: u64,
    /// The first segment's clock offset over all its lines, as stored.
    pub clock: Option<ClockEstimate>,
    /// What was left out of output of several faces, for the user.
    pub faces_note: Option<String>,
}

impl Capture {
    /// Creates the session `base` (or `base-2`, ...) in `sessions_dir` and starts the
    /// reaction source; `start` is the moment the session clock reads 0.
    pub fn start(
        sessions_dir: &Path,
        base: &str,
        mut meta: SessionMeta,
        plan: &ReactionPlan,
        start: Instant,
    ) -> Result<Self, SessionError> {
        meta.face = plan.face();
        let launch = match plan {
            ReactionPlan::Started { launch, .. } => {
                process::check(launch)?;
                Some(launch)
            }
            _ => None,
        };
        let video = launch.is_some_and(|l| matches!(l.input, OpenFaceInput::Video(_)));
        if video {
            // Video time is the timeline: the offset is fixed by the first frame.
            meta.clock = ClockSetting::Given { offset_s: 0.0 };
        }
        let source_label = meta.reactions.label();
        let mut recorder = Recorder::create(sessions_dir, base, meta)?;
        let openface = match launch.map(|launch| start_openface(launch, &mut recorder)) {
            Some(Err(error)) => {
                recorder.discard();
                return Err(error);
            }
            Some(Ok(started)) => Some(started),
            None => None,
        };
        let (source, observer) = start_source(plan, recorder.dir());
        Ok(Self {
            recorder,
            start,
            source: Some(source),
            observer,
            stats: LiveStats::default(),
            clock: ClockEstimator::default(),
            source_label,
            restarts: 0,
            restart_cause: None,
            rewrite: None,
            segment_rows: 0,
            face: plan.face(),
            other_faces: 0,
            missing_file: None,
            lsl: None,
            source_problem: None,
            last_pair: None,
            next_clock_sample_s: CLOCK_SAMPLE_EVERY_S,
            failure: None,
            annotations: None,
            openface,
            video: video.then(VideoTime::default),
        })
    }

    /// Publishes the session on `outlets` from now on (`trajectory`: the one a robot
    /// session shows, for its release markers).
    pub fn publish(&mut self, outlets: &Outlets, trajectory: Option<Trajectory>) {
        let publisher = Publisher::new(outlets, self.recorder.meta(), self.start, trajectory);
        self.recorder.publish(publisher);
    }

    /// Where the timeline and the copies of what is shown are written.
    pub fn recorder(&mut self) -> &mut Recorder {
        &mut self.recorder
    }

    pub fn meta(&self) -> &SessionMeta {
        self.recorder.meta()
    }

    pub fn dir(&self) -> &Path {
        self.recorder.dir()
    }

    /// Keeps the first write error: nothing more can be recorded after it.
    pub fn record(&mut self, outcome: Result<(), SessionError>) {
        if let Err(error) = outcome {
            if self.failure.is_none() {
                self.failure = Some(crate::report::one_line(&error));
            }
        }
    }

    /// Why recording stopped, if writing failed.
    pub fn failure(&self) -> Option<&str> {
        self.failure.as_deref()
    }

    /// Tells the simulated observer (if it is the source) what it sees happen.
    pub fn tell(&self, event: TimedEvent) {
        if let Some(observer) = &self.observer {
            // A simulated source that has stopped no longer needs to know.
            let _ = observer.send(event);
        }
    }

    /// Calls `wakeup` whenever the reaction source has sent something not yet polled.
    pub fn wake_with(&self, wakeup: Wakeup) {
        if let Some(source) = &self.source {
            source.wake_with(wakeup);
        }
    }

    /// Records what the source has sent, a clock sample when one is due, and flushes;
    /// `now_s` is the session clock. Returns the frames that arrived, for a learner.
    pub fn poll(&mut self, now_s: f64) -> Vec<Frame> {
        let frames = match &mut self.source {
            Some(source) => {
                let events = source.poll();
                self.take_events(events)
            }
            None => Vec::new(),
        };
        self.sample_clock(now_s);
        self.watch_openface(now_s);
        let flushed = self.recorder.flush();
        self.record(flushed);
        frames
    }

    /// Records the events; returns their frames.
    fn take_events(&mut self, events: Vec<LiveEvent>) -> Vec<Frame> {
        let mut frames = Vec::new();
        for event in events {
            if matches!(event, LiveEvent::Frame { .. } | LiveEvent::BadLine { .. }) {
                self.segment_rows += 1;
            }
            if let LiveEvent::Frame { line, frame, arrived, .. } = &event {
                if frame.face_id != self.face {
                    // Recorded as received, but not this person's reactions.
                    self.other_faces += 1;
                    let a = arrived.saturating_duration_since(self.start).as_secs_f64();
                    let written = self.recorder.other_face(line, a);
                    self.record(written);
                    continue;
                }
            }
            self.stats.record(&event);
            let arrival = |at: Instant| at.saturating_duration_since(self.start).as_secs_f64();
            let written = match event {
                LiveEvent::Header { line, arrived } => {
                    self.missing_file = None;
                    self.recorder.header(&line, arrival(arrived))
                }
                LiveEvent::Missing { path } => {
                    self.missing_file = Some(path.display().to_string());
                    Ok(())
                }
                LiveEvent::Frame { line, frame, arrived, .. } => {
                    let a = arrival(arrived);
                    if let Some(video) = &mut self.video {
                        if let Some(offset_s) = video.push(a, arrived, frame.timestamp) {
                            let set = self.recorder.set_clock_offset(offset_s);
                            self.record(set);
                        }
                    }
                    self.clock.push(a, frame.timestamp);
                    self.last_pair = Some((a, frame.timestamp));
                    let written = self.recorder.frame(&line, a, frame.timestamp);
                    frames.push(frame);
                    written
                }
                LiveEvent::BadLine { line, arrived, .. } => {
                    self.recorder.bad_line(&line, arrival(arrived))
                }
                LiveEvent::Restarted { cause, .. } => {
                    // The frames before a restart belong to the old OpenFace run.
                    frames.clear();
                    self.clock.reset();
                    self.last_pair = None;
                    self.restarts += 1;
                    self.restart_cause = Some(cause);
                    self.segment_rows = 0;
                    self.recorder.restart_reactions()
                }
                LiveEvent::Rewrite { .. } => {
                    self.rewrite =
                        Some(RewriteSeen { final_rows: None, live_rows: self.segment_rows });
                    Ok(())
                }
                LiveEvent::FinalFile(final_file) => {
                    self.rewrite = Some(RewriteSeen {
                        final_rows: Some((final_file.rows, final_file.complete)),
                        live_rows: final_file.live_rows,
                    });
                    if final_file.complete {
                        self.recorder.final_file(&final_file.bytes)
                    } else {
                        Ok(())
                    }
                }
                LiveEvent::Ended { torn } => {
                    self.source_problem = Some(match torn {
                        Some(torn) => format!("the source ended; {torn}"),
                        None => "the source ended".to_owned(),
                    });
                    Ok(())
                }
                LiveEvent::Annotations(marks) => {
                    self.annotations = Some(marks);
                    Ok(())
                }
                LiveEvent::Lsl(seen) => {
                    self.lsl = Some(seen);
                    Ok(())
                }
                LiveEvent::Failed(error) => {
                    self.source_problem = Some(format!("the source failed: {error}"));
                    Ok(())
                }
            };
            self.record(written);
        }
        frames
    }

    /// Whether the episode waits: the OpenFace the session started has not delivered
    /// its first row yet (it loads its models, opens its input).
    pub fn holding(&self) -> bool {
        self.openface.as_ref().is_some_and(|o| !o.exited)
            && self.stats.frames() == 0
            && self.failure.is_none()
    }

    /// Whether nothing more is to come from the OpenFace the session started once the
    /// episode has been shown and its tail recorded `waited` ago: a video run ends by
    /// itself (and rewrites its file), awaited up to [`VIDEO_END_WAIT`]; a camera runs
    /// until stopped.
    pub fn settled(&self, waited: Duration) -> bool {
        self.openface
            .as_ref()
            .is_none_or(|o| o.exited || !o.child.reads_video() || waited >= VIDEO_END_WAIT)
    }

    /// Notes where the OpenFace the session started stands; one that ends before its
    /// first row fails the session.
    fn watch_openface(&mut self, now_s: f64) {
        let frames = self.stats.frames();
        let tracking = self.stats.success_rate(self.start + Duration::from_secs_f64(now_s));
        let Some(started) = &mut self.openface else { return };
        started.shown = match started.child.state() {
            OpenFaceState::Starting => "starting (loading its models, opening its input)".into(),
            OpenFaceState::Running if frames == 0 => "started, no row yet".into(),
            OpenFaceState::Running if tracking.is_some_and(|rate| rate < 0.5) => {
                "LOST THE FACE (most recent frames not tracked)".into()
            }
            OpenFaceState::Running => "tracking".into(),
            OpenFaceState::Exited { how, last_lines } => {
                started.exited = true;
                if frames == 0 && self.failure.is_none() {
                    let error = SessionError::OpenFaceEnded {
                        how: how.clone(),
                        last_lines: last_lines.clone(),
                    };
                    self.failure = Some(error.to_string());
                }
                let last = last_lines.last().map_or_else(String::new, |l| format!(": {l}"));
                format!("{how}{last}")
            }
        };
    }

    fn sample_clock(&mut self, now_s: f64) {
        if self.video.is_some() || now_s < self.next_clock_sample_s {
            return;
        }
        self.next_clock_sample_s = now_s + CLOCK_SAMPLE_EVERY_S;
        let (Some(estimate), Some((arrival_s, timestamp_s))) =
            (self.clock.estimate(), self.last_pair)
        else {
            return;
        };
        let sample = ClockSample {
            segment: self.recorder.segment(),
            arrival_s: round_us(arrival_s),
            timestamp_s,
            offset_s: estimate.offset_s,
            spread_s: estimate.spread_s,
        };
        let written = self.recorder.clock_sample(&sample);
        self.record(written);
    }

    /// How the reaction source is doing at `elapsed` on the session clock.
    pub fn source_status(&self, elapsed: Duration) -> SourceStatus<'_> {
        let now = self.start + elapsed;
        SourceStatus {
            label: &self.source_label,
            simulated: self.recorder.meta().simulated,
            frames: self.stats.frames(),
            fps: self.stats.fps(now),
            since_last_frame: self.stats.since_last_frame(now),
            tracking: self.stats.success_rate(now),
            bad_lines: self.stats.bad_lines(),
            clock: match &self.video {
                Some(video) => video.estimate(self.stats.frames()),
                None => self.clock.estimate(),
            },
            restarts: self.restarts,
            restart_cause: self.restart_cause,
            rewrite: self.rewrite,
            face: self.face,
            other_faces: self.other_faces,
            missing_file: self.missing_file.as_deref(),
            lsl: self.lsl.as_ref(),
            problem: self.source_problem.as_deref(),
            openface: self.openface.as_ref().map(|o| o.shown.as_str()),
            video_fps: self.video.as_ref().and_then(VideoTime::fps),
        }
    }

    /// Stops the source, takes its last lines and finalises the session.
    pub fn finish(mut self, status: Status, end: EndNote) -> Result<Captured, SessionError> {
        if let Some(source) = &mut self.source {
            let events = source.poll();
            // The session is ending: its last frames are recorded, not learned from.
            let _ = self.take_events(events);
        }
        self.observer = None;
        if let Some(started) = &mut self.openface {
            started.child.stop();
            let stopped = self.recorder.set_openface(started.child.record());
            self.record(stopped);
        }
        if let Some(source) = self.source.take() {
            let last = source.close(CLOSE_WAIT);
            let _ = self.take_events(last);
        }
        let frames = self.stats.frames();
        let faces_note = other_faces_note(
            &self.source_label,
            self.face,
            usize::try_from(frames).unwrap_or(usize::MAX),
            usize::try_from(self.other_faces).unwrap_or(usize::MAX),
        );
        if let Some(error) = self.openface.as_ref().and_then(|o| o.ended_before_a_row(frames)) {
            self.recorder.discard();
            return Err(error);
        }
        let clock = match &self.video {
            Some(video) => video.estimate(frames),
            None => self.recorder.clock_estimates().first().copied(),
        };
        let dir = self.recorder.finish(status, end, None)?;
        if let Some(annotations) = &self.annotations {
            save_annotations(&dir, annotations)?;
        }
        Ok(Captured { dir, frames, clock, faces_note })
    }
}

/// Starts `launch` writing into the session folder, named in `session.json`.
fn start_openface(
    launch: &OpenFaceLaunch,
    recorder: &mut Recorder,
) -> Result<StartedOpenFace, SessionError> {
    let child = OpenFaceChild::start(launch, recorder.dir())?;
    recorder.set_openface(child.record())?;
    Ok(StartedOpenFace { child, shown: "starting".to_owned(), exited: false })
}

impl StartedOpenFace {
    /// The error of a session whose OpenFace ended by itself before its first row.
    fn ended_before_a_row(&self, frames: u64) -> Option<SessionError> {
        if frames > 0 || !self.exited {
            return None;
        }
        let record = self.child.record();
        Some(SessionError::OpenFaceEnded {
            how: record.ended.unwrap_or_else(|| "ended".to_owned()),
            last_lines: self.child.last_lines(),
        })
    }
}

/// Starts following what `plan` names; the OpenFace a session starts writes into the
/// session folder `dir`.
fn start_source(plan: &ReactionPlan, dir: &Path) -> (LiveSource, Option<Sender<TimedEvent>>) {
    match plan {
        ReactionPlan::Follow { path, .. } => (LiveSource::follow(path.clone()), None),
        ReactionPlan::Stdin { .. } => (LiveSource::stdin(), None),
        ReactionPlan::Started { .. } => (LiveSource::follow(OpenFaceChild::output(dir)), None),
        ReactionPlan::Lsl { lsl, stream, .. } => {
            (LiveSource::lsl(lsl.clone(), stream.clone()), None)
        }
        ReactionPlan::Simulated { population, person, session } => {
            let (sender, receiver) = channel();
            let person = population.person(*person);
            (LiveSource::simulated(&person, *session, receiver, None), Some(sender))
        }
    }
}

/// How a plan's reactions are named in the session.
pub fn reaction_origin(plan: &ReactionPlan) -> ReactionOrigin {
    match plan {
        ReactionPlan::Follow { path, .. } => {
            ReactionOrigin::Followed { file: path.display().to_string() }
        }
        ReactionPlan::Stdin { .. } => ReactionOrigin::Stdin,
        ReactionPlan::Started { launch, .. } => {
            ReactionOrigin::Started { input: launch.input.describe() }
        }
        ReactionPlan::Lsl { stream, .. } => ReactionOrigin::Lsl { stream: stream.clone() },
        ReactionPlan::Simulated { population, person, session } => ReactionOrigin::Simulated {
            live: true,
            population_seed: population.seed,
            difficulty: population.difficulty,
            person: *person,
            session: *session,
            parameters: Box::new(population.person(*person)),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn notes_warn_of_a_wide_clock_spread_and_say_what_openface_did() {
        let status = SourceStatus {
            label: "OpenFace cam.csv",
            frames: 10,
            fps: 30.0,
            clock: Some(ClockEstimate { offset_s: 1.0, spread_s: 0.8, samples: 10 }),
            restarts: 1,
            restart_cause: Some(RestartCause::Replaced),
            rewrite: Some(RewriteSeen { final_rows: Some((12, true)), live_rows: 10 }),
            ..SourceStatus::default()
        };
        let notes = status.notes();
        assert!(notes[0].starts_with("CLOCK SPREAD 0.80 s > 0.5 s"), "{notes:?}");
        assert!(notes[1].contains("the file was replaced by a new OpenFace run"), "{notes:?}");
        assert!(notes[2].contains("2 rows were rewritten before they were read live"), "{notes:?}");
        let calm = SourceStatus {
            clock: Some(ClockEstimate { offset_s: 1.0, spread_s: 0.02, samples: 10 }),
            restarts: 0,
            rewrite: None,
            ..status
        };
        assert!(calm.notes().is_empty());
    }

    #[test]
    fn notes_say_an_lsl_stream_s_clock_correction_and_dropped_rows() {
        let seen = LslSeen { stream: "OF".to_owned(), correction_s: None, dropped: 0 };
        let measured = LslSeen { correction_s: Some(-0.000_012), dropped: 3, ..seen.clone() };
        let status = |lsl| SourceStatus {
            label: "OpenFace over LSL, stream OF",
            lsl,
            ..SourceStatus::default()
        };
        assert_eq!(
            status(Some(&seen)).notes(),
            ["LSL stream OF: clock offset not measured yet, 0 dropped"]
        );
        assert_eq!(
            status(Some(&measured)).notes(),
            ["LSL stream OF: clock offset -0.012 ms (LSL time_correction), 3 dropped"]
        );
    }
}
