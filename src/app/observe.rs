//! The Observe view's state: a recorded session played on its own clock (the Robotaxi
//! episode, the reactions recorded while it was watched, what the mapping read in them
//! and the belief it led to) beside a robot trajectory played on the same clock.

use std::ops::Range;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::action::Action;
use super::cursor::Cursor;
use super::keymap::{Binding, OBSERVE};
use super::robotaxi_playback::RobotaxiPlayback;
use super::trajectory_snapshot::{TrajectoryOnTable, TrajectorySnapshot};
use super::view::{Outcome, View};
use crate::inference::{Belief, RANKING_COUNT, UpdateRule, map_preferring};
use crate::mapping::MappingError;
use crate::mapping::model::ReactionNet;
use crate::mapping::predict::predict_events;
use crate::reactions::features::Stride;
use crate::reactions::trace::{PLOT_SPAN_S, Points, ReactionTrace, Spectrum};
use crate::robotaxi::field::Field;
use crate::session::data::RewardEvent;
use crate::session::format::EpisodeOrigin;
use crate::session::{Session, SessionError};
use crate::sorting::table::Table;
use crate::sorting::trajectory::{SAMPLE_HZ, Trajectory};

/// Playback speeds, times real time.
pub const SPEEDS: [f64; 5] = [0.25, 0.5, 1.0, 2.0, 4.0];
const REAL_TIME: usize = 2;
/// The clock moves in tenths of a second; the step keys move one second.
const TICKS_PER_S: f64 = 10.0;
const STEP_TICKS: usize = 10;

/// One event as the belief took it in.
#[derive(Debug, Clone, PartialEq)]
pub struct BeliefPoint {
    pub event: RewardEvent,
    /// The mapping's `[P(-5), P(-1), P(+6)]` for the event's window (`None` when a
    /// session recorded the belief but not the mapping's reading).
    pub probabilities: Option<[f32; 3]>,
    /// When the window after the event had been seen (reaction clock).
    pub ready_s: f64,
    /// The posterior over the six rankings after this event, its entropy and MAP.
    pub posterior: [f64; RANKING_COUNT],
    pub entropy: f64,
    pub map: usize,
}

/// What the mapping and the belief made of the session's events.
#[derive(Debug, Clone)]
pub struct MappingTrace {
    /// Names the checkpoint, for the panels' titles.
    pub name: String,
    pub rule: UpdateRule,
    pub points: Vec<BeliefPoint>,
}

impl MappingTrace {
    /// Runs `net` over the session's reactions and takes each event it reads into a
    /// belief under `rule`, in the order the windows complete.
    pub fn of(
        name: impl Into<String>,
        net: &ReactionNet,
        session: &Session,
        stride: Stride,
        rule: UpdateRule,
    ) -> Result<Self, MappingError> {
        let frames = session.pooled_frames(stride).map_err(|error| MappingError::File {
            path: session.dir.clone(),
            message: crate::report::one_line(&error),
        })?;
        let events: Vec<RewardEvent> =
            session.reward_events().into_iter().filter(|e| e.reaction_s.is_some()).collect();
        let times: Vec<f64> = events.iter().filter_map(|e| e.reaction_s).collect();
        let predictions = predict_events(net, &frames, &times)?;
        let mut belief = Belief::uniform(rule);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut points = Vec::new();
        for prediction in predictions {
            let Some(event) = events.iter().find(|e| e.reaction_s == Some(prediction.time_s))
            else {
                continue;
            };
            let Some(kind) = event.object else { continue };
            let probabilities = prediction.probabilities.map(f64::from);
            let sum: f64 = probabilities.iter().sum();
            belief
                .update(kind, probabilities.map(|p| p / sum))
                .map_err(|error| MappingError::Protocol(error.to_string()))?;
            points.push(BeliefPoint {
                event: *event,
                probabilities: Some(prediction.probabilities),
                ready_s: prediction.ready_s,
                posterior: belief.probabilities(),
                entropy: belief.entropy(),
                map: belief.map_ranking(&mut rng),
            });
        }
        Ok(Self { name: name.into(), rule, points })
    }

    /// The belief a session learning online recorded as each step was shown (`None` for
    /// any other session): a point at every step whose belief moved, each taken for the
    /// next pickup in order. The mapping's class probabilities were not recorded.
    pub fn recorded(session: &Session) -> Option<Self> {
        let EpisodeOrigin::Online { model, learning, .. } = &session.meta.episode_origin else {
            return None;
        };
        let rule = UpdateRule::from_label(learning.split(';').next().unwrap_or_default())?;
        let offset = session.offset_s().unwrap_or_default();
        let mut events = session.reward_events().into_iter().filter(|e| e.object.is_some());
        let mut before = [1.0 / RANKING_COUNT as f64; RANKING_COUNT];
        let mut points = Vec::new();
        for step in &session.steps {
            let (Some(belief), Some(entropy)) = (step.belief, step.entropy) else { continue };
            let moved = belief.iter().zip(&before).any(|(now, then)| (now - then).abs() > 1e-12);
            if !moved {
                continue;
            }
            let Some(event) = events.next() else { continue };
            before = belief;
            points.push(BeliefPoint {
                event,
                probabilities: None,
                ready_s: step.t_s - offset,
                posterior: belief,
                entropy,
                map: map_preferring(&belief, step.ranking.unwrap_or_default()),
            });
        }
        Some(Self { name: format!("{model}, as recorded"), rule, points })
    }
}

/// Where the reactions on screen come from.
#[derive(Debug, Clone)]
pub struct Source {
    /// How the session names its reactions (simulated sources say so).
    pub label: String,
    pub simulated: bool,
    /// Session time minus reaction time.
    pub offset_s: Option<f64>,
    /// Reaction frames per second over the whole stream.
    pub fps: f64,
    /// Lines dropped as unusable when they arrived.
    pub dropped: usize,
}

/// The panels every view of a recorded session shows beside its playback: the
/// reactions around the moment on screen, what the mapping read in the events so far
/// and the belief it led to, and where the reactions come from.
#[derive(Debug, Clone)]
pub struct ReactionPanels {
    trace: ReactionTrace,
    source: Source,
    mapping: Option<MappingTrace>,
    /// Why there is no mapping, shown in its place.
    unmapped: &'static str,
}

/// The panels at one moment.
#[derive(Debug, Clone)]
pub struct PanelsSnapshot<'a> {
    /// The reaction-clock span the plots show, ending now.
    pub span: Range<f64>,
    pub aus: Vec<(&'static str, Points)>,
    pub energy: [Points; 2],
    pub spectrum: Option<Spectrum>,
    pub confidence: Points,
    pub source: &'a Source,
    pub mapping: Option<&'a MappingTrace>,
    /// Why `mapping` is `None`.
    pub unmapped: &'static str,
    /// Events the belief has taken by now.
    pub taken: &'a [BeliefPoint],
}

/// Why a panel has no mapping when no checkpoint was given.
pub const NO_CHECKPOINT: &str = "no checkpoint loaded";

impl ReactionPanels {
    /// The reactions `session` recorded, with the mapping's reading of them if any;
    /// `unmapped` says why there is none.
    pub fn of(
        session: &Session,
        mapping: Option<MappingTrace>,
        unmapped: &'static str,
        stride: Stride,
    ) -> Result<Self, SessionError> {
        let frames = session.placed_frames()?;
        let fps = match (frames.first(), frames.last()) {
            (Some(first), Some(last)) if last.timestamp > first.timestamp => {
                (frames.len() - 1) as f64 / (last.timestamp - first.timestamp)
            }
            _ => 0.0,
        };
        let source = Source {
            label: session.meta.reactions.label(),
            simulated: session.meta.simulated,
            offset_s: session.offset_s(),
            fps,
            dropped: session.segments.iter().map(|s| s.bad_lines).sum(),
        };
        let trace = ReactionTrace::new(frames, session.pooled_frames(stride)?);
        Ok(Self { trace, source, mapping, unmapped })
    }

    /// No reactions at all (a bare episode recording), `label` and `unmapped` saying so.
    pub fn none(label: impl Into<String>, unmapped: &'static str) -> Self {
        let source =
            Source { label: label.into(), simulated: false, offset_s: None, fps: 0.0, dropped: 0 };
        Self { trace: ReactionTrace::default(), source, mapping: None, unmapped }
    }

    pub fn source(&self) -> &Source {
        &self.source
    }

    /// The reaction-clock seconds the stream spans, if it has frames.
    pub fn time_range(&self) -> Option<(f64, f64)> {
        self.trace.time_range()
    }

    /// The panels when session second `session_s` is on screen.
    pub fn at(&self, session_s: f64) -> PanelsSnapshot<'_> {
        self.at_reaction_time(session_s - self.source.offset_s.unwrap_or_default())
    }

    /// The panels when reaction-clock second `now` is on screen.
    pub fn at_reaction_time(&self, now: f64) -> PanelsSnapshot<'_> {
        let span = now - PLOT_SPAN_S..now;
        let taken = self
            .mapping
            .as_ref()
            .map_or(&[][..], |m| &m.points[..m.points.partition_point(|p| p.ready_s <= now)]);
        PanelsSnapshot {
            aus: self.trace.plotted_aus(&span),
            energy: self.trace.head_energy(span.clone()),
            spectrum: self.trace.spectrum_at(now),
            confidence: self.trace.confidence(span.clone()),
            span,
            source: &self.source,
            mapping: self.mapping.as_ref(),
            unmapped: self.unmapped,
            taken,
        }
    }
}

/// A recorded session observed.
#[derive(Debug, Clone)]
pub struct ObserveState {
    replay: RobotaxiPlayback,
    step_times: Vec<f64>,
    panels: ReactionPanels,
    robot_title: String,
    robot: Trajectory,
    table: Table,
    cursor: Cursor,
}

/// What the Observe view shows at the moment on screen.
#[derive(Debug, Clone)]
pub struct ObserveSnapshot<'a> {
    pub title: &'a str,
    pub session_s: f64,
    pub field: &'a Field,
    pub step: usize,
    pub last: usize,
    pub total: i64,
    pub robot: TrajectorySnapshot<'a>,
    pub panels: PanelsSnapshot<'a>,
    pub playing: bool,
    pub speed: f64,
}

impl ObserveState {
    /// The session `session` (a Robotaxi one) with its mapping's reading, beside `robot`.
    pub fn new(
        session: &Session,
        mapping: Option<MappingTrace>,
        robot: Trajectory,
        table: Table,
        stride: Stride,
    ) -> Result<Self, SessionError> {
        let recording = session.recording();
        let step_times = session.step_times();
        let panels = ReactionPanels::of(session, mapping, NO_CHECKPOINT, stride)?;
        let end_s = step_times.last().copied().unwrap_or_default();
        let last_tick = (end_s * TICKS_PER_S).ceil() as usize;
        Ok(Self {
            replay: RobotaxiPlayback::new(session.meta.id.clone(), recording),
            step_times,
            panels,
            robot_title: robot.id.clone(),
            robot,
            table,
            cursor: Cursor::new(last_tick, &SPEEDS, REAL_TIME, TICKS_PER_S),
        })
    }

    /// Session seconds on screen.
    pub fn time_s(&self) -> f64 {
        self.cursor.index() as f64 / TICKS_PER_S
    }

    /// When step `step` was shown, session seconds.
    pub fn step_time(&self, step: usize) -> Option<f64> {
        self.step_times.get(step).copied()
    }

    /// Shows session second `time_s` (clamped), pausing.
    pub fn seek_time(&mut self, time_s: f64) {
        self.cursor.seek((time_s.max(0.0) * TICKS_PER_S).round() as usize);
        self.follow();
    }

    /// Puts the episode on the step shown at the time on screen.
    fn follow(&mut self) {
        let step = shown_at(&self.step_times, self.time_s());
        self.replay.seek(step);
    }

    pub fn snapshot(&self) -> ObserveSnapshot<'_> {
        let session_s = self.time_s();
        let duration = self.robot.duration_s();
        let robot_s = if duration > 0.0 { session_s % duration } else { 0.0 };
        let shown = TrajectoryOnTable {
            title: &self.robot_title,
            trajectory: &self.robot,
            table: &self.table,
        };
        let robot = shown.at(
            (robot_s * SAMPLE_HZ).round() as usize,
            self.cursor.is_playing(),
            self.cursor.speed(),
        );
        let (step, last) = self.replay.position();
        ObserveSnapshot {
            title: self.replay.title(),
            session_s,
            field: &self.replay.current().field,
            step,
            last,
            total: self.replay.return_so_far(),
            robot,
            panels: self.panels.at(session_s),
            playing: self.cursor.is_playing(),
            speed: self.cursor.speed(),
        }
    }
}

/// The index of what was on screen at `time_s`, given when each index was shown.
pub fn shown_at(times: &[f64], time_s: f64) -> usize {
    times.partition_point(|&t| t <= time_s).saturating_sub(1)
}

impl View for ObserveState {
    fn keys(&self) -> Vec<Binding> {
        OBSERVE.iter().map(|&binding| binding.when(self.cursor.can(binding.action))).collect()
    }

    fn update(&mut self, action: Action) -> Outcome {
        let outcome = self.cursor.apply(action, STEP_TICKS);
        self.follow();
        outcome
    }

    fn animating(&self) -> bool {
        self.cursor.is_playing()
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::sorting::builtin::builtin;

    fn observe() -> ObserveState {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sim-00-mixed-seed2020");
        let session = Session::open(&dir).unwrap();
        let robot = builtin().unwrap().remove(0);
        ObserveState::new(&session, None, robot, Table::standard(), Stride::DEFAULT).unwrap()
    }

    #[test]
    fn the_episode_follows_the_clock() {
        let mut state = observe();
        assert_eq!(state.snapshot().step, 0);
        let time = state.step_time(12).unwrap();
        state.seek_time(time + 0.01);
        assert_eq!(state.snapshot().step, 12);
        state.update(Action::TogglePlay);
        state.update(Action::Tick(std::time::Duration::from_secs(5)));
        assert!((state.time_s() - (time + 5.0)).abs() < 0.11, "{}", state.time_s());
        assert!(state.snapshot().step > 12);
    }

    #[test]
    fn the_plots_end_at_the_moment_on_screen() {
        let mut state = observe();
        state.seek_time(20.0);
        let snapshot = state.snapshot().panels;
        assert!((snapshot.span.end - snapshot.span.start - PLOT_SPAN_S).abs() < 1e-9);
        let (_, points) = &snapshot.aus[0];
        assert!(!points.is_empty());
        let span = snapshot.span.start..=snapshot.span.end;
        assert!(points.iter().all(|(t, _)| span.contains(t)));
        assert!(snapshot.spectrum.is_some() && !snapshot.confidence.is_empty());
    }

    #[test]
    fn at_the_end_the_forward_keys_are_disabled() {
        let mut state = observe();
        state.update(Action::Last);
        let enabled =
            |s: &ObserveState, action| s.keys().iter().any(|b| b.action == action && b.enabled);
        assert!(!enabled(&state, Action::StepForward) && enabled(&state, Action::StepBack));
    }
}
