//! The Replay view's state: any recorded session (a Robotaxi episode or a robot
//! trajectory) played back index by index, the reaction panels recomputed from the
//! recording at the moment on screen, and a timeline of the episode's events.

use super::action::Action;
use super::keymap::{Binding, REPLAY_EVENTS};
use super::observe::{MappingTrace, NO_CHECKPOINT, PanelsSnapshot, ReactionPanels, shown_at};
use super::robotaxi_playback::RobotaxiPlayback;
use super::trajectory::TrajectoryPlayback;
use super::view::{Outcome, View};
use crate::reactions::features::Stride;
use crate::robotaxi::record::Recording;
use crate::robotaxi::{ObjectKind, episode::STUDY_STEPS_PER_SECOND};
use crate::session::format::Task;
use crate::session::open::ShownTrajectory;
use crate::session::{Session, SessionError};
use crate::sorting::trajectory::{RobotEvent, SAMPLE_HZ};

/// Why a robot session has no mapping panel: the belief is over Robotaxi rankings.
const ROBOT_UNMAPPED: &str = "a robot session: the belief ranks Robotaxi objects";
const NO_REACTIONS: &str = "no reactions recorded";

/// What the replayed session showed.
#[derive(Debug, Clone)]
pub enum Replayed {
    Episode(RobotaxiPlayback),
    Robot(TrajectoryPlayback),
}

/// One event on the timeline, at the index (step or sample) it happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mark {
    pub index: usize,
    pub kind: MarkKind,
}

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkKind {
    /// The bus reached an object and earned `reward`.
    Pickup { object: ObjectKind, reward: i32 },
    /// The arm took an object.
    Grasp,
    /// The arm let an object go, into the bin or not, earning `reward`.
    Release { into_bin: bool, reward: i32 },
    /// The arm gave up what it was doing.
    PlanChange,
}

/// A session replayed.
#[derive(Debug, Clone)]
pub struct ReplayState {
    shown: Replayed,
    /// When each index was shown, session seconds.
    times: Vec<f64>,
    panels: ReactionPanels,
    marks: Vec<Mark>,
}

/// What the Replay view shows at the moment on screen.
#[derive(Debug, Clone)]
pub struct ReplaySnapshot<'a> {
    pub shown: &'a Replayed,
    pub session_s: f64,
    pub index: usize,
    pub last: usize,
    pub marks: &'a [Mark],
    pub panels: PanelsSnapshot<'a>,
}

impl ReplayState {
    /// A session of either task, with `mapping`'s reading of its reactions if any (a
    /// robot session has none: the belief ranks Robotaxi objects; one learning online
    /// has the belief it recorded), played at the pace it was shown at.
    pub fn of(
        session: &Session,
        mapping: Option<MappingTrace>,
        stride: Stride,
    ) -> Result<Self, SessionError> {
        let title = session.meta.id.clone();
        if let (Task::Sorting, Some(shown)) = (&session.meta.task, &session.sorting) {
            let playback =
                TrajectoryPlayback::new(title, shown.trajectory.clone(), shown.table.clone());
            return Ok(Self {
                shown: Replayed::Robot(playback),
                times: sample_times(shown),
                panels: ReactionPanels::of(session, None, ROBOT_UNMAPPED, stride)?,
                marks: robot_marks(&shown.trajectory, &shown.table),
            });
        }
        let pace = session.meta.steps_per_second.unwrap_or(STUDY_STEPS_PER_SECOND);
        let rankings = session.steps.iter().map(|step| step.ranking).collect();
        let replay =
            RobotaxiPlayback::at_pace(title, session.recording(), pace).following(rankings);
        let marks = episode_marks(&replay);
        let unmapped = if session.frame_count() == 0 { NO_REACTIONS } else { NO_CHECKPOINT };
        // A session learning online shows the belief it recorded, not a mapping's.
        let mapping = MappingTrace::recorded(session).or(mapping);
        let panels = ReactionPanels::of(session, mapping, unmapped, stride)?;
        Ok(Self { shown: Replayed::Episode(replay), times: session.step_times(), panels, marks })
    }

    /// A bare Robotaxi recording (no reactions), its steps on the study's clock.
    pub fn recording(title: impl Into<String>, recording: Recording) -> Self {
        let times = (0..recording.steps.len()).map(|i| i as f64 / STUDY_STEPS_PER_SECOND).collect();
        let replay = RobotaxiPlayback::new(title, recording);
        let marks = episode_marks(&replay);
        Self {
            shown: Replayed::Episode(replay),
            times,
            panels: ReactionPanels::none("a recording without reactions", NO_REACTIONS),
            marks,
        }
    }

    fn inner(&self) -> &dyn View {
        match &self.shown {
            Replayed::Episode(replay) => replay,
            Replayed::Robot(playback) => playback,
        }
    }

    fn inner_mut(&mut self) -> &mut dyn View {
        match &mut self.shown {
            Replayed::Episode(replay) => replay,
            Replayed::Robot(playback) => playback,
        }
    }

    /// The index on screen (a step or a sample) and the last one.
    pub fn position(&self) -> (usize, usize) {
        match &self.shown {
            Replayed::Episode(replay) => replay.position(),
            Replayed::Robot(playback) => {
                (playback.index(), playback.trajectory().samples.len().saturating_sub(1))
            }
        }
    }

    /// Shows index `index` (clamped), pausing.
    pub fn seek(&mut self, index: usize) {
        match &mut self.shown {
            Replayed::Episode(replay) => replay.seek(index),
            Replayed::Robot(playback) => playback.seek(index),
        }
    }

    /// Shows what was on screen at session second `time_s`, pausing.
    pub fn seek_time(&mut self, time_s: f64) {
        self.seek(shown_at(&self.times, time_s));
    }

    /// Session seconds on screen.
    pub fn time_s(&self) -> f64 {
        self.times.get(self.position().0).copied().unwrap_or_default()
    }

    pub fn is_playing(&self) -> bool {
        self.inner().animating()
    }

    pub fn shown(&self) -> &Replayed {
        &self.shown
    }

    pub fn marks(&self) -> &[Mark] {
        &self.marks
    }

    /// The next event after the index on screen, or the last before it.
    fn neighbour(&self, forward: bool) -> Option<usize> {
        let now = self.position().0;
        if forward {
            self.marks.iter().map(|m| m.index).find(|&i| i > now)
        } else {
            self.marks.iter().rev().map(|m| m.index).find(|&i| i < now)
        }
    }

    pub fn snapshot(&self) -> ReplaySnapshot<'_> {
        let (index, last) = self.position();
        let session_s = self.time_s();
        ReplaySnapshot {
            shown: &self.shown,
            session_s,
            index,
            last,
            marks: &self.marks,
            panels: self.panels.at(session_s),
        }
    }
}

/// When each sample of a robot session's trajectory was shown, session seconds; a
/// sample never shown (the session ended early) keeps the trajectory's own pace.
fn sample_times(shown: &ShownTrajectory) -> Vec<f64> {
    let samples = &shown.trajectory.samples;
    let shift = shown
        .shown
        .first()
        .map_or(0.0, |s| s.t_s - samples.get(s.sample).map_or(0.0, |x| x.time_s));
    let mut times: Vec<f64> = samples.iter().map(|s| s.time_s + shift).collect();
    for sample in &shown.shown {
        if let Some(time) = times.get_mut(sample.sample) {
            *time = sample.t_s;
        }
    }
    times
}

/// The pickups of an episode, at the steps that reached them.
fn episode_marks(replay: &RobotaxiPlayback) -> Vec<Mark> {
    let rewards = replay.config().rewards;
    let mut shown = replay.clone();
    let (_, last) = replay.position();
    (1..=last)
        .filter_map(|index| {
            shown.seek(index);
            let reward = shown.current().reward;
            let object = ObjectKind::ALL
                .into_iter()
                .find(|&k| reward != 0 && rewards.reward(k) == reward)?;
            Some(Mark { index, kind: MarkKind::Pickup { object, reward } })
        })
        .collect()
}

/// What the arm does with objects, at the samples it happens.
fn robot_marks(
    trajectory: &crate::sorting::trajectory::Trajectory,
    table: &crate::sorting::table::Table,
) -> Vec<Mark> {
    trajectory
        .events(table)
        .into_iter()
        .filter_map(|(time_s, event)| {
            let kind = match event {
                RobotEvent::Grasps { .. } => MarkKind::Grasp,
                RobotEvent::Releases { into_bin, reward, .. } => {
                    MarkKind::Release { into_bin, reward }
                }
                RobotEvent::ChangesPlan => MarkKind::PlanChange,
                RobotEvent::Heads { .. } => return None,
            };
            Some(Mark { index: (time_s * SAMPLE_HZ).round() as usize, kind })
        })
        .collect()
}

impl View for ReplayState {
    fn keys(&self) -> Vec<Binding> {
        let mut keys = self.inner().keys();
        keys.extend(REPLAY_EVENTS.iter().map(|&binding| {
            let forward = binding.action == Action::NextEvent;
            binding.when(self.neighbour(forward).is_some())
        }));
        keys
    }

    fn update(&mut self, action: Action) -> Outcome {
        let target = match action {
            Action::NextEvent => self.neighbour(true),
            Action::PreviousEvent => self.neighbour(false),
            _ => return self.inner_mut().update(action),
        };
        if let Some(index) = target {
            self.seek(index);
        }
        Outcome::Used
    }

    fn animating(&self) -> bool {
        self.is_playing()
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::time::Duration;

    use super::*;

    fn bundled(name: &str) -> Session {
        Session::open(&Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions").join(name)).unwrap()
    }

    #[test]
    fn a_robotaxi_session_marks_its_pickups_and_steps_between_them() {
        let session = bundled("sim-00-mixed-seed2020");
        let mut replay = ReplayState::of(&session, None, Stride::DEFAULT).unwrap();
        let events: Vec<usize> = session.reward_events().iter().map(|e| e.step).collect();
        let marked: Vec<usize> = replay.marks().iter().map(|m| m.index).collect();
        assert_eq!(marked, events);
        replay.update(Action::NextEvent);
        assert_eq!(replay.position().0, events[0]);
        assert!((replay.time_s() - session.step_times()[events[0]]).abs() < 1e-9);
        replay.update(Action::NextEvent);
        replay.update(Action::PreviousEvent);
        assert_eq!(replay.position().0, events[0]);
        let before = replay.snapshot().panels.span.end;
        replay.update(Action::StepForward);
        assert!(replay.snapshot().panels.span.end > before, "the panels follow the cursor");
    }

    #[test]
    fn keys_for_events_that_do_not_exist_are_disabled() {
        let session = bundled("sim-00-mixed-seed2020");
        let mut replay = ReplayState::of(&session, None, Stride::DEFAULT).unwrap();
        let enabled =
            |r: &ReplayState, action| r.keys().iter().any(|b| b.action == action && b.enabled);
        assert!(enabled(&replay, Action::NextEvent) && !enabled(&replay, Action::PreviousEvent));
        replay.update(Action::Last);
        assert!(!enabled(&replay, Action::NextEvent) && enabled(&replay, Action::PreviousEvent));
    }

    #[test]
    fn a_bare_recording_plays_on_the_study_clock() {
        let session = bundled("sim-00-mixed-seed2020");
        let mut replay = ReplayState::recording("test", session.recording());
        replay.update(Action::TogglePlay);
        replay.update(Action::Tick(Duration::from_millis(2500)));
        assert_eq!(replay.position().0, 3);
        assert!((replay.time_s() - 2.5).abs() < 1e-9);
        assert!(replay.snapshot().panels.mapping.is_none());
    }
}
