//! One episode of online learning: the belief-driven agent steps Robotaxi, its pickups
//! go to the [`Learner`], and every belief update re-plans the agent. The authors'
//! online agent runs in the same loop with its own timing (INFERENCE.md).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::learner::{BeliefUpdate, Learner};
use super::{OnlineAgent, OnlineError};
use crate::inference::{RANKING_COUNT, TRUE_RANKING, ranking_tau};
use crate::reactions::openface::Frame;
use crate::robotaxi::agents::{Agent, AuthorsOnlineAgent, BeliefDrivenAgent, BeliefError};
use crate::robotaxi::dynamics::{Action, StepOutcome};
use crate::robotaxi::episode::{EpisodeRunner, seeded_rngs};
use crate::robotaxi::field::Field;
use crate::robotaxi::record::RecordedStep;
use crate::robotaxi::{Env, EpisodeConfig, ObjectKind, RewardMapping};
use crate::session::format::{TimelineStep, unix_ms_at};
use crate::session::plan::ActionLog;
use crate::timeline::{EventKind, TimedEvent};

/// What one step showed and what the agent believed when it was shown.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OnlineStep {
    /// 0 for the initial field.
    pub step: usize,
    /// When it was shown, seconds on the session clock.
    pub t_s: f64,
    pub reward: i32,
    /// The return so far.
    pub total: i64,
    /// The belief over [`RewardMapping::RANKINGS`] with every update that had arrived.
    pub belief: [f64; RANKING_COUNT],
    pub entropy: f64,
    /// The most probable ranking (ties broken with the run's seeded RNG).
    pub map: usize,
    /// Kendall's tau of the MAP ranking against the truth.
    pub map_tau: f64,
    /// Pickups taken into the belief so far.
    pub events: usize,
    /// The ranking whose policy chose this step's move (none for the initial field).
    pub following: Option<usize>,
}

/// How long the authors' game stood still once their agent noticed a pickup: a 0.5 s
/// freeze, then a 1.6 s wait before it read the detector.
pub const AUTHORS_PAUSE_S: f64 = 2.1;

/// The agent that learns.
#[derive(Debug)]
enum Driver {
    Principled(BeliefDrivenAgent),
    Authors(AuthorsOnlineAgent),
}

impl Driver {
    fn set_belief(&mut self, belief: [f64; RANKING_COUNT]) -> Result<(), BeliefError> {
        match self {
            Self::Principled(agent) => agent.set_belief(belief),
            Self::Authors(agent) => agent.set_belief(belief),
        }
    }

    fn active_ranking(&self) -> usize {
        match self {
            Self::Principled(agent) => agent.active_ranking(),
            Self::Authors(agent) => agent.active_ranking(),
        }
    }
}

impl Agent for Driver {
    fn act(&mut self, field: &Field) -> Action {
        match self {
            Self::Principled(agent) => agent.act(field),
            Self::Authors(agent) => agent.act(field),
        }
    }

    fn observe(&mut self, outcome: &StepOutcome) {
        match self {
            Self::Principled(agent) => agent.observe(outcome),
            Self::Authors(agent) => agent.observe(outcome),
        }
    }
}

/// The belief-driven agent on one episode, learning from the reactions it is given.
#[derive(Debug)]
pub struct OnlineRun {
    runner: EpisodeRunner<ActionLog<Driver>>,
    learner: Learner,
    log: Vec<OnlineStep>,
    updates: Vec<BeliefUpdate>,
    map_rng: ChaCha8Rng,
    /// The authors' agent: the last step's pickup, which it notices a step late.
    unnoticed: Option<(usize, ObjectKind)>,
    /// Seconds the game stands still before the next step.
    pause_s: f64,
}

impl OnlineRun {
    /// Episode `seed` (`seeded_rngs(seed, 0)`: the fields the random baseline of the
    /// same seed sees), driven by `agent` sampling the belief for `sample_share` of its
    /// choices; logs the initial field as shown at `t_s`. The authors' agent (with
    /// [`Learner::authors`]) notices each pickup one step late, the game then stands still
    /// [`AUTHORS_PAUSE_S`] (see [`OnlineRun::take_pause`]) and the detector is read at its
    /// end.
    pub fn new(
        agent: OnlineAgent,
        config: EpisodeConfig,
        seed: u64,
        sample_share: f64,
        learner: Learner,
        t_s: f64,
    ) -> Result<Self, OnlineError> {
        let (env_rng, agent_rng) = seeded_rngs(seed, 0);
        let agent = match agent {
            OnlineAgent::Principled => {
                Driver::Principled(BeliefDrivenAgent::new(sample_share, agent_rng)?)
            }
            OnlineAgent::Authors => {
                Driver::Authors(AuthorsOnlineAgent::new(sample_share, agent_rng)?)
            }
        };
        let runner = EpisodeRunner::new(Env::new(config, env_rng), ActionLog::new(agent));
        let mut map_rng = ChaCha8Rng::seed_from_u64(seed);
        map_rng.set_stream(RANKING_COUNT as u64);
        let mut run = Self {
            runner,
            learner,
            log: Vec::new(),
            updates: Vec::new(),
            map_rng,
            unnoticed: None,
            pause_s: 0.0,
        };
        run.log_step(0, t_s, None);
        Ok(run)
    }

    /// Seconds the game stands still before the next step (taken once): the authors'
    /// agent's pause after noticing a pickup, 0 otherwise.
    pub fn take_pause(&mut self) -> f64 {
        std::mem::take(&mut self.pause_s)
    }

    /// Takes the next step, shown at `t_s` on the session clock; returns what the
    /// observer sees happen (a reward, or a change of plan without one), `None` once
    /// the episode is over.
    pub fn step(&mut self, t_s: f64) -> Option<Vec<TimedEvent>> {
        let before = self.active_ranking();
        let reward = self.runner.step()?.reward;
        let index = self.runner.recording().steps.len() - 1;
        let rewards = self.runner.recording().episode_config().rewards;
        let taken =
            ObjectKind::ALL.into_iter().find(|&kind| reward != 0 && rewards.reward(kind) == reward);
        match self.runner.agent().agent {
            Driver::Principled(_) => {
                if let Some(kind) = taken {
                    self.learner.pickup(index, kind, t_s);
                }
            }
            Driver::Authors(_) => {
                if let Some((step, kind)) = self.unnoticed.take() {
                    self.learner.pickup(step, kind, t_s + AUTHORS_PAUSE_S);
                    self.pause_s = AUTHORS_PAUSE_S;
                }
                self.unnoticed = taken.map(|kind| (index, kind));
            }
        }
        self.log_step(index, t_s, Some(self.active_ranking()));
        let kind = if reward != 0 {
            Some(EventKind::Reward { value: f64::from(reward) })
        } else {
            (self.active_ranking() != before).then_some(EventKind::PlanChange)
        };
        Some(kind.into_iter().map(|kind| TimedEvent { time_s: t_s, kind }).collect())
    }

    /// Takes the next OpenFace row; a completed window updates the belief and the agent
    /// re-plans before its next step.
    pub fn push_frame(&mut self, frame: &Frame) -> Result<&[BeliefUpdate], OnlineError> {
        let new = self.learner.push_frame(frame)?;
        let first = self.updates.len();
        if !new.is_empty() {
            self.runner.agent_mut().agent.set_belief(self.learner.belief().probabilities())?;
        }
        self.updates.extend(new);
        Ok(&self.updates[first..])
    }

    /// See [`Learner::restart`].
    pub fn restart_reactions(&mut self) {
        self.learner.restart();
    }

    /// See [`Learner::set_clock_offset`].
    pub fn set_clock_offset(&mut self, offset_s: f64) {
        self.learner.set_clock_offset(offset_s);
    }

    /// Block `index` as a session timeline line, with the ranking that chose its move
    /// and the belief it was shown under, in a session started at `started_unix_ms`.
    pub fn timeline_step(
        &self,
        index: usize,
        started_unix_ms: Option<u64>,
    ) -> Option<TimelineStep> {
        let block = self.runner.recording().steps.get(index)?;
        let logged = self.log.get(index)?;
        let action = self.runner.agent().actions.get(index).copied().flatten();
        let unix_ms = unix_ms_at(started_unix_ms, logged.t_s);
        Some(TimelineStep {
            ranking: logged.following,
            belief: Some(logged.belief),
            entropy: Some(logged.entropy),
            ..TimelineStep::from_block(index, block, action, logged.t_s, unix_ms)
        })
    }

    fn log_step(&mut self, step: usize, t_s: f64, following: Option<usize>) {
        let belief = self.learner.belief();
        let map = belief.map_ranking(&mut self.map_rng);
        let reward = self.runner.recording().steps.last().map_or(0, |block| block.reward);
        let total = self.log.last().map_or(0, |last| last.total) + i64::from(reward);
        self.log.push(OnlineStep {
            step,
            t_s,
            reward,
            total,
            belief: belief.probabilities(),
            entropy: belief.entropy(),
            map,
            map_tau: ranking_tau(
                RewardMapping::RANKINGS[map],
                RewardMapping::RANKINGS[TRUE_RANKING],
            ),
            events: belief.events(),
            following,
        });
    }

    pub fn is_done(&self) -> bool {
        self.runner.is_done()
    }

    /// The steps so far, each with the belief it was shown under.
    pub fn log(&self) -> &[OnlineStep] {
        &self.log
    }

    /// Every update so far, in the order they arrived.
    pub fn updates(&self) -> &[BeliefUpdate] {
        &self.updates
    }

    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// The ranking the agent follows.
    pub fn active_ranking(&self) -> usize {
        self.runner.agent().agent.active_ranking()
    }

    /// The blocks so far, in the legacy form.
    pub fn blocks(&self) -> &[RecordedStep] {
        &self.runner.recording().steps
    }

    pub fn total(&self) -> i64 {
        self.log.last().map_or(0, |last| last.total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inference::UpdateRule;
    use crate::online::learner::tests::{frame, untrained_net};
    use crate::reactions::features::Stride;
    use crate::robotaxi::agents::REFERENCE_SAMPLE_SHARE;

    #[test]
    fn timeline_lines_carry_the_ranking_followed_and_the_time_they_were_shown() {
        let learner =
            Learner::new(untrained_net(4), Stride::new(1).unwrap(), UpdateRule::BAYES).unwrap();
        let config = EpisodeConfig { steps: 5, ..EpisodeConfig::STUDY };
        let mut run =
            OnlineRun::new(OnlineAgent::Principled, config, 9, 0.0, learner, 0.0).unwrap();
        for step in 1..=5 {
            run.step(f64::from(step) * 0.1);
        }
        let start = 1_700_000_000_000;
        let lines: Vec<TimelineStep> =
            (0..=5).map(|index| run.timeline_step(index, Some(start)).unwrap()).collect();
        let times: Vec<u64> = lines.iter().map(|line| line.unix_ms.unwrap() - start).collect();
        assert_eq!(times, [0, 100, 200, 300, 400, 500]);
        assert_eq!(lines[0].ranking, None, "nothing chose the initial field");
        assert_eq!(lines[5].ranking, Some(run.active_ranking()));
        assert!(lines[1..].iter().all(|line| line.ranking.is_some_and(|r| r < RANKING_COUNT)));
        assert_eq!(run.timeline_step(1, None).unwrap().unix_ms, None);
    }

    #[test]
    fn updates_reach_the_log_and_the_agent_replans() {
        let learner =
            Learner::new(untrained_net(4), Stride::new(1).unwrap(), UpdateRule::BAYES).unwrap();
        let config = EpisodeConfig { steps: 60, ..EpisodeConfig::STUDY };
        let mut run = OnlineRun::new(
            OnlineAgent::Principled,
            config,
            9,
            REFERENCE_SAMPLE_SHARE,
            learner,
            0.0,
        )
        .unwrap();
        run.set_clock_offset(0.0);
        let mut frames = 0_u64;
        let mut step = 0;
        while !run.is_done() {
            step += 1;
            let t = f64::from(step) / 1.2;
            run.step(t);
            while (frames as f64) / 30.0 < t + 1.0 / 1.2 {
                frames += 1;
                run.push_frame(&frame(frames, frames as f64 / 30.0, (frames % 7) as f64 / 2.0))
                    .unwrap();
            }
        }
        let log = run.log();
        assert_eq!(log.len(), 61);
        let pickups = log.iter().filter(|s| s.reward != 0).count();
        assert!(pickups > 0, "60 steps take something");
        assert_eq!(run.updates().len() + run.learner().waiting(), pickups);
        assert_eq!(log.last().unwrap().total, log.iter().map(|s| i64::from(s.reward)).sum::<i64>());
        // The belief a step shows holds exactly the updates that had arrived.
        for pair in log.windows(2) {
            assert!(pair[1].events >= pair[0].events);
        }
        let moved = log.iter().any(|s| (s.entropy - 6_f64.ln()).abs() > 1e-6);
        assert!(moved, "the belief moved");
    }

    #[test]
    fn the_authors_agent_notices_a_pickup_a_step_late_and_pauses() {
        let learner = Learner::authors(untrained_net(5), Stride::new(1).unwrap()).unwrap();
        let config = EpisodeConfig { steps: 80, ..EpisodeConfig::STUDY };
        let mut run =
            OnlineRun::new(OnlineAgent::Authors, config, 9, REFERENCE_SAMPLE_SHARE, learner, 0.0)
                .unwrap();
        run.set_clock_offset(0.0);
        let (mut t, mut frames) = (0.0, 0_u64);
        let mut pauses = Vec::new();
        while !run.is_done() {
            let pause = run.take_pause();
            if pause > 0.0 {
                pauses.push(run.log().len() - 1);
            }
            t += 1.0 / 1.2 + pause;
            while (frames as f64) / 30.0 < t {
                frames += 1;
                run.push_frame(&frame(frames, frames as f64 / 30.0, (frames % 5) as f64)).unwrap();
            }
            run.step(t);
        }
        let log = run.log();
        let pickups: Vec<usize> = log.iter().filter(|s| s.reward != 0).map(|s| s.step).collect();
        // Every pickup but one on the last step is noticed at the next step, which the
        // pause follows.
        let noticed: Vec<usize> =
            pickups.iter().map(|p| p + 1).filter(|&p| p < log.len() - 1).collect();
        assert!(!noticed.is_empty());
        assert_eq!(pauses, noticed);
        for update in run.updates() {
            assert!(pickups.contains(&update.step));
        }
        assert_eq!(run.updates().len(), noticed.len(), "each read before the next step");
        let mut expected = crate::inference::Belief::uniform(UpdateRule::AuthorsOnline);
        for update in run.updates() {
            expected.update(update.kind, update.probabilities).unwrap();
        }
        assert_eq!(run.learner().belief(), &expected);
    }
}
