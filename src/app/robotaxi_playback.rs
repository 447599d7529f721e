//! A Robotaxi episode played back (in Observe, Proxy and Replay): which step is shown,
//! playing or paused, how fast.

use super::action::Action;
use super::cursor::Cursor;
use super::episode::{EpisodeSnapshot, Playback};
use super::keymap::{Binding, REPLAY};
use super::view::{Outcome, View};
use crate::robotaxi::episode::STUDY_STEPS_PER_SECOND;
use crate::robotaxi::planner::RewardMapping;
use crate::robotaxi::record::{RecordedStep, Recording};
use crate::robotaxi::{EpisodeConfig, ObjectKind};

/// Playback speeds as multiples of the pace the episode was shown at (the study's 1.2
/// steps per second for a bare recording).
const SPEEDS: [f64; 7] = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0];
const OWN_PACE: usize = 2;

/// A recorded episode being replayed.
#[derive(Debug, Clone)]
pub struct RobotaxiPlayback {
    title: String,
    recording: Recording,
    config: EpisodeConfig,
    returns: Vec<i64>,
    /// Steps per second it was shown at.
    pace: f64,
    /// The ranking a belief-driven agent followed at each step, when it was recorded.
    rankings: Vec<Option<usize>>,
    cursor: Cursor,
}

impl RobotaxiPlayback {
    /// Starts paused on the initial field at the study's pace.
    pub fn new(title: impl Into<String>, recording: Recording) -> Self {
        Self::at_pace(title, recording, STUDY_STEPS_PER_SECOND)
    }

    /// Starts paused on the initial field at `pace` steps per second, the pace it was
    /// shown at (the study's for a pace that is not a positive number).
    pub fn at_pace(title: impl Into<String>, recording: Recording, pace: f64) -> Self {
        let pace = if pace.is_finite() && pace > 0.0 { pace } else { STUDY_STEPS_PER_SECOND };
        let config = recording.episode_config();
        let last = recording.steps.len().saturating_sub(1);
        let returns = recording
            .steps
            .iter()
            .scan(0_i64, |total, step| {
                *total += i64::from(step.reward);
                Some(*total)
            })
            .collect();
        Self {
            title: title.into(),
            recording,
            config,
            returns,
            pace,
            rankings: Vec::new(),
            cursor: Cursor::new(last, &SPEEDS, OWN_PACE, pace),
        }
    }

    /// The same, showing at each step the ranking a belief-driven agent followed
    /// (`rankings[step]`, none where it was not recorded).
    pub fn following(self, rankings: Vec<Option<usize>>) -> Self {
        Self { rankings, ..self }
    }

    /// Shows block `step`, pausing playback (clamped to the episode).
    pub fn seek(&mut self, step: usize) {
        self.cursor.seek(step);
    }

    pub fn title(&self) -> &str {
        &self.title
    }

    /// The block on screen.
    pub fn current(&self) -> &RecordedStep {
        &self.recording.steps[self.cursor.index()]
    }

    /// Step number on screen (0: the initial field) and the episode's length.
    pub fn position(&self) -> (usize, usize) {
        (self.cursor.index(), self.cursor.last())
    }

    pub fn return_so_far(&self) -> i64 {
        self.returns.get(self.cursor.index()).copied().unwrap_or_default()
    }

    /// The object the step on screen reached, told apart by its reward.
    pub fn taken(&self) -> Option<ObjectKind> {
        let reward = self.current().reward;
        (reward != 0)
            .then(|| ObjectKind::ALL.into_iter().find(|&k| self.config.rewards.reward(k) == reward))
            .flatten()
    }

    /// The active policy's favourite object, when the recording names the policy or the
    /// ranking followed.
    pub fn policy_target(&self) -> Option<ObjectKind> {
        match self.current().policy {
            Some(policy) => RewardMapping::PSEUDO_OPTIMAL.get(usize::from(policy)),
            None => RewardMapping::RANKINGS.get(self.ranking()?),
        }
        .map(|m| m.favourite())
    }

    /// The ranking a belief-driven agent followed at the step on screen, when recorded.
    pub fn ranking(&self) -> Option<usize> {
        self.rankings.get(self.cursor.index()).copied().flatten()
    }

    pub fn config(&self) -> EpisodeConfig {
        self.config
    }

    /// What the episode view shows now.
    pub fn snapshot(&self) -> EpisodeSnapshot<'_> {
        let (step, last) = self.position();
        let steps_per_second = self.steps_per_second();
        let playback = if self.cursor.is_playing() {
            Playback::Playing { steps_per_second }
        } else {
            Playback::Paused { steps_per_second }
        };
        EpisodeSnapshot {
            title: &self.title,
            field: &self.current().field,
            step,
            last,
            reward: self.current().reward,
            total: self.return_so_far(),
            taken: self.taken(),
            policy_target: self.policy_target(),
            ranking: self.ranking(),
            rewards: self.config.rewards,
            playback,
        }
    }

    pub fn is_playing(&self) -> bool {
        self.cursor.is_playing()
    }

    pub fn steps_per_second(&self) -> f64 {
        self.pace * self.cursor.speed()
    }
}

impl View for RobotaxiPlayback {
    fn keys(&self) -> Vec<Binding> {
        REPLAY.iter().map(|&binding| binding.when(self.cursor.can(binding.action))).collect()
    }

    fn update(&mut self, action: Action) -> Outcome {
        self.cursor.apply(action, 1)
    }

    fn animating(&self) -> bool {
        self.is_playing()
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::robotaxi::{Env, MixedAgent, episode::play};

    fn state() -> RobotaxiPlayback {
        let env = Env::new(EpisodeConfig::STUDY, ChaCha8Rng::seed_from_u64(1));
        let recording = play(env, MixedAgent::new(ChaCha8Rng::seed_from_u64(2)));
        RobotaxiPlayback::new("test", recording)
    }

    #[test]
    fn plays_at_the_chosen_pace_and_stops_at_the_end() {
        let mut replay = state();
        replay.update(Action::TogglePlay);
        replay.update(Action::Tick(Duration::from_millis(2500)));
        assert_eq!(replay.position().0, 3, "1.2 steps/s for 2.5 s");
        replay.update(Action::Faster);
        replay.update(Action::Tick(Duration::from_secs(1000)));
        assert_eq!(replay.position(), (200, 200));
        assert!(!replay.is_playing());
        replay.update(Action::TogglePlay);
        assert_eq!(replay.position().0, 0, "playing from the end starts over");
    }

    #[test]
    fn keys_that_would_do_nothing_are_disabled() {
        let mut replay = state();
        let enabled = |replay: &RobotaxiPlayback, action| {
            replay.keys().iter().any(|b| b.action == action && b.enabled)
        };
        assert!(!enabled(&replay, Action::StepBack) && enabled(&replay, Action::StepForward));
        replay.update(Action::Last);
        assert!(enabled(&replay, Action::StepBack) && !enabled(&replay, Action::StepForward));
        assert_eq!(replay.update(Action::Confirm), Outcome::Ignored);
    }

    #[test]
    fn stepping_pauses_and_clamps() {
        let mut replay = state();
        replay.update(Action::TogglePlay);
        replay.update(Action::StepBack);
        assert_eq!(replay.position().0, 0);
        assert!(!replay.is_playing());
        replay.update(Action::Last);
        replay.update(Action::StepForward);
        assert_eq!(replay.position().0, 200);
    }

    #[test]
    fn return_so_far_adds_the_rewards_shown() {
        let mut replay = state();
        let mut total = 0;
        for step in 0..=200 {
            replay.seek(step);
            total += i64::from(replay.current().reward);
            assert_eq!(replay.return_so_far(), total);
            assert_eq!(replay.taken().is_some(), replay.current().reward != 0);
        }
    }

    #[test]
    fn speed_stays_within_its_range() {
        let mut replay = state();
        for _ in 0..20 {
            replay.update(Action::Slower);
        }
        assert!((replay.steps_per_second() - 0.3).abs() < 1e-12);
        for _ in 0..20 {
            replay.update(Action::Faster);
        }
        assert!((replay.steps_per_second() - 19.2).abs() < 1e-12);
    }

    #[test]
    fn an_episode_plays_at_the_pace_it_was_shown_at() {
        let recording = state().recording;
        let mut replay = RobotaxiPlayback::at_pace("ten", recording.clone(), 10.0);
        assert!((replay.steps_per_second() - 10.0).abs() < 1e-12);
        replay.update(Action::TogglePlay);
        replay.update(Action::Tick(std::time::Duration::from_millis(1050)));
        assert_eq!(replay.position().0, 10, "ten steps a second");
        replay.update(Action::Faster);
        assert!((replay.steps_per_second() - 20.0).abs() < 1e-12);
        let unusable = RobotaxiPlayback::at_pace("zero", recording, 0.0);
        assert!((unusable.steps_per_second() - 1.2).abs() < 1e-12, "the study's pace");
    }
}
