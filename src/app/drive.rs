//! A person drives the bus with the arrow keys (the study's practice episode): the
//! episode runs at a steady pace and the last arrow pressed before a step steers it.

use std::time::Duration;

use super::action::Action;
use super::episode::{EpisodeSnapshot, Playback};
use super::keymap::{Binding, DRIVE};
use super::view::{Outcome, View};
use crate::robotaxi::episode::EpisodeRunner;
use crate::robotaxi::{Env, KeyboardDriver, ObjectKind, Recording};

/// A driven episode.
#[derive(Debug)]
pub struct DriveState {
    title: String,
    runner: EpisodeRunner<KeyboardDriver>,
    steps_per_second: f64,
    running: bool,
    since_step: Duration,
    elapsed: Duration,
    step_times: Vec<Duration>,
    total: i64,
}

impl DriveState {
    /// Waits for the first key (or space) before the bus starts moving.
    pub fn new(title: impl Into<String>, env: Env, steps_per_second: f64) -> Self {
        Self {
            title: title.into(),
            runner: EpisodeRunner::new(env, KeyboardDriver::default()),
            steps_per_second,
            running: false,
            since_step: Duration::ZERO,
            elapsed: Duration::ZERO,
            step_times: vec![Duration::ZERO],
            total: 0,
        }
    }

    fn apply(&mut self, action: Action) -> Outcome {
        match action {
            Action::TogglePlay => self.running = !self.running && !self.runner.is_done(),
            Action::Steer(heading) => {
                self.runner.agent_mut().steer(heading);
                self.running = !self.runner.is_done();
            }
            Action::Tick(elapsed) => self.advance(elapsed),
            _ => return Outcome::Ignored,
        }
        Outcome::Used
    }

    fn advance(&mut self, elapsed: Duration) {
        if !self.running {
            return;
        }
        self.elapsed += elapsed;
        self.since_step += elapsed;
        let period = Duration::from_secs_f64(1.0 / self.steps_per_second);
        while self.since_step >= period && !self.runner.is_done() {
            self.since_step -= period;
            if let Some(block) = self.runner.step() {
                self.total += i64::from(block.reward);
            }
            self.step_times.push(self.elapsed.saturating_sub(self.since_step));
        }
        if self.runner.is_done() {
            self.running = false;
        }
    }

    pub fn is_running(&self) -> bool {
        self.running
    }

    pub fn is_finished(&self) -> bool {
        self.runner.is_done()
    }

    /// When each block was shown, from the first step's start.
    pub fn step_times(&self) -> &[Duration] {
        &self.step_times
    }

    /// The episode so far, with its closing statistics.
    pub fn into_recording(self) -> Recording {
        self.runner.finish()
    }

    pub fn snapshot(&self) -> EpisodeSnapshot<'_> {
        let recording = self.runner.recording();
        let current = recording.steps.last().unwrap_or(&recording.steps[0]);
        let rewards = recording.episode_config().rewards;
        let taken = ObjectKind::ALL
            .into_iter()
            .find(|&k| current.reward != 0 && rewards.reward(k) == current.reward);
        let steps_per_second = self.steps_per_second;
        let playback = if self.runner.is_done() {
            Playback::Finished
        } else if self.running {
            Playback::Driving { steps_per_second }
        } else {
            Playback::Paused { steps_per_second }
        };
        EpisodeSnapshot {
            title: &self.title,
            field: &current.field,
            step: recording.step_count(),
            last: recording.step_limit as usize,
            reward: current.reward,
            total: self.total,
            taken,
            policy_target: None,
            rewards,
            playback,
        }
    }
}

impl View for DriveState {
    fn keys(&self) -> Vec<Binding> {
        let finished = self.runner.is_done();
        DRIVE.iter().map(|&binding| binding.when(!finished)).collect()
    }

    fn update(&mut self, action: Action) -> Outcome {
        self.apply(action)
    }

    fn animating(&self) -> bool {
        self.running
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::robotaxi::verify::verify;
    use crate::robotaxi::{EpisodeConfig, Heading};

    fn drive() -> DriveState {
        let env = Env::new(EpisodeConfig::STUDY, ChaCha8Rng::seed_from_u64(4));
        DriveState::new("practice", env, 1.2)
    }

    #[test]
    fn waits_for_a_key_then_steps_at_the_pace() {
        let mut state = drive();
        state.update(Action::Tick(Duration::from_secs(10)));
        assert_eq!(state.snapshot().step, 0, "nothing moves before the first key");
        state.update(Action::Steer(Heading::East));
        state.update(Action::Tick(Duration::from_millis(2600)));
        assert_eq!(state.snapshot().step, 3);
        assert_eq!(state.step_times().len(), 4);
        assert!((state.step_times()[3].as_secs_f64() - 2.5).abs() < 1e-6);
    }

    #[test]
    fn a_driven_episode_obeys_the_rules_to_the_end() {
        let mut state = drive();
        for (i, heading) in Heading::ALL.iter().cycle().take(300).enumerate() {
            state.update(Action::Steer(*heading));
            state.update(Action::Tick(Duration::from_millis(if i % 2 == 0 { 900 } else { 700 })));
        }
        assert!(state.is_finished() && !state.is_running());
        assert_eq!(state.snapshot().playback, Playback::Finished);
        let total = state.snapshot().total;
        let recording = state.into_recording();
        assert_eq!(recording.step_count(), 200);
        assert_eq!(verify(&recording, EpisodeConfig::STUDY).violations, vec![]);
        assert_eq!(recording.statistic("sum_episode_rewards"), Some(total));
    }

    #[test]
    fn pausing_stops_the_clock() {
        let mut state = drive();
        state.update(Action::Steer(Heading::North));
        state.update(Action::TogglePlay);
        state.update(Action::Tick(Duration::from_secs(5)));
        assert_eq!(state.snapshot().step, 0);
    }
}
