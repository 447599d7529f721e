//! The episode a session shows: an agent played from a seed (its actions logged) or a
//! legacy recording played back, and its steps as timeline lines.

use std::path::Path;

use super::error::SessionError;
use super::format::{EpisodeOrigin, TimelineStep, unix_ms_at};
use crate::robotaxi::dynamics::resolve_move;
use crate::robotaxi::episode::{self, EpisodeRunner};
use crate::robotaxi::{
    Action, Agent, Env, EpisodeConfig, Field, Heading, KeyboardDriver, MixedAgent,
    PseudoOptimalAgent, RandomAgent, Recording, StepOutcome,
};
use crate::study::protocol::{EpisodePlan, StudyAgent};

/// An episode ready to be shown.
#[derive(Debug, Clone)]
pub struct ShownEpisode {
    /// How sessions name it: a recording's file stem, or `<agent>-seed<S>`.
    pub id: String,
    pub origin: EpisodeOrigin,
    pub recording: Recording,
    /// The action of each block (none for the initial field, and none where a
    /// recording's move does not tell which action was chosen).
    pub actions: Vec<Option<Action>>,
}

impl ShownEpisode {
    /// The episode a study plan names, under the study's episode settings.
    pub fn from_plan(plan: &EpisodePlan, config: EpisodeConfig) -> Result<Self, SessionError> {
        match plan {
            EpisodePlan::Agent { agent, seed } => Ok(Self::play(*agent, *seed, config)),
            EpisodePlan::Recorded { path } => Self::load(path),
        }
    }

    /// `agent` plays a fresh episode from `seed` (`episode::seeded_rngs(seed, 0)`).
    ///
    /// Seeded agents do not depend on what they are shown to, so playing the episode
    /// ahead gives exactly the steps a live run would, and lets the simulated observer
    /// be told of an approach before the object is reached.
    pub fn play(agent: StudyAgent, seed: u64, config: EpisodeConfig) -> Self {
        let (env_rng, agent_rng) = episode::seeded_rngs(seed, 0);
        let agent_box: Box<dyn Agent> = match agent {
            StudyAgent::Mixed => Box::new(MixedAgent::new(agent_rng)),
            StudyAgent::Passenger => Box::new(PseudoOptimalAgent::new(0)),
            StudyAgent::Roadblock => Box::new(PseudoOptimalAgent::new(1)),
            StudyAgent::ParkedCar => Box::new(PseudoOptimalAgent::new(2)),
            StudyAgent::Random => Box::new(RandomAgent::new(agent_rng)),
        };
        let mut runner = EpisodeRunner::new(Env::new(config, env_rng), ActionLog::new(agent_box));
        while runner.step().is_some() {}
        let actions = runner.agent().actions.clone();
        Self {
            id: format!("{}-seed{seed}", agent_name(agent)),
            origin: EpisodeOrigin::Agent { agent, seed, steps: config.steps },
            recording: runner.finish(),
            actions,
        }
    }

    /// A legacy `.record` file; actions are read off the moves where only one fits.
    pub fn load(path: &Path) -> Result<Self, SessionError> {
        let recording = Recording::read(path)?;
        let id = path
            .file_stem()
            .map_or_else(|| "episode".to_owned(), |s| s.to_string_lossy().into_owned());
        let counts = [0, 1, 2].map(|i| recording.statistic(&format!("action_counter_{i}")));
        let action_counts = match counts {
            [Some(a), Some(b), Some(c)] => Some([a, b, c]),
            _ => None,
        };
        let origin = EpisodeOrigin::Recorded { file: path.display().to_string(), action_counts };
        Ok(Self::recorded(id, origin, recording))
    }

    /// Episode `episode` of the study's run, regenerated
    /// ([`crate::robotaxi::study_agent::study_episodes`]); named as the authors' file.
    pub fn study_run(episode: u32, recording: Recording) -> Self {
        Self::recorded(format!("episode_{episode}"), EpisodeOrigin::StudyRun { episode }, recording)
    }

    fn recorded(id: String, origin: EpisodeOrigin, recording: Recording) -> Self {
        let mut actions = vec![None];
        actions.extend(
            recording.steps.windows(2).map(|pair| inferred_action(&pair[0].field, &pair[1].field)),
        );
        Self { id, origin, recording, actions }
    }

    /// The timeline lines of the first `count` blocks shown at `times` (seconds on the
    /// session clock), with wall-clock times when the start is known.
    pub fn timeline_steps(&self, times: &[f64], started_unix_ms: Option<u64>) -> Vec<TimelineStep> {
        self.recording
            .steps
            .iter()
            .zip(times)
            .enumerate()
            .map(|(i, (block, &t))| self.timeline_step(i, block, t, started_unix_ms))
            .collect()
    }

    /// The timeline line of block `index` shown at `t_s`.
    pub fn timeline_step_at(
        &self,
        index: usize,
        t_s: f64,
        started_unix_ms: Option<u64>,
    ) -> Option<TimelineStep> {
        let block = self.recording.steps.get(index)?;
        Some(self.timeline_step(index, block, t_s, started_unix_ms))
    }

    fn timeline_step(
        &self,
        index: usize,
        block: &crate::robotaxi::record::RecordedStep,
        t_s: f64,
        started_unix_ms: Option<u64>,
    ) -> TimelineStep {
        let action = self.actions.get(index).copied().flatten();
        TimelineStep::from_block(index, block, action, t_s, unix_ms_at(started_unix_ms, t_s))
    }
}

/// The episode of a live session: shown from a finished episode, or stepped as it is
/// shown because someone decides while watching (a person at the keyboard).
#[derive(Debug, Clone)]
pub struct Feed(Inner);

#[derive(Debug, Clone)]
enum Inner {
    Shown(ShownEpisode),
    Driven {
        /// The blocks and actions so far (the episode grows as it is driven).
        shown: ShownEpisode,
        runner: Box<EpisodeRunner<ActionLog<KeyboardDriver>>>,
    },
}

impl From<ShownEpisode> for Feed {
    fn from(shown: ShownEpisode) -> Self {
        Self(Inner::Shown(shown))
    }
}

impl Feed {
    /// A practice episode driven with the arrow keys, on the field of `seed`.
    pub fn drive(seed: u64, config: EpisodeConfig) -> Self {
        let (env_rng, _) = episode::seeded_rngs(seed, 0);
        let runner = Box::new(EpisodeRunner::new(
            Env::new(config, env_rng),
            ActionLog::new(KeyboardDriver::default()),
        ));
        let shown = ShownEpisode {
            id: format!("practice-seed{seed}"),
            origin: EpisodeOrigin::Driven { seed, steps: config.steps },
            recording: runner.recording().clone(),
            actions: vec![None],
        };
        Self(Inner::Driven { shown, runner })
    }

    /// The episode's name, origin and the blocks known so far.
    pub fn shown(&self) -> &ShownEpisode {
        match &self.0 {
            Inner::Shown(shown) | Inner::Driven { shown, .. } => shown,
        }
    }

    /// Whether someone at the keyboard decides the steps.
    pub fn is_driven(&self) -> bool {
        matches!(self.0, Inner::Driven { .. })
    }

    /// The last block the episode will have.
    pub fn last_block(&self) -> usize {
        match &self.0 {
            Inner::Shown(shown) => shown.recording.steps.len().saturating_sub(1),
            Inner::Driven { shown, .. } => shown.recording.step_limit as usize,
        }
    }

    /// Makes block `index` known: a driven episode takes its next step.
    pub fn reach(&mut self, index: usize) {
        if let Inner::Driven { shown, runner } = &mut self.0 {
            while shown.recording.steps.len() <= index {
                let Some(block) = runner.step() else { break };
                shown.recording.steps.push(block.clone());
                shown.actions.push(runner.agent().actions.last().copied().flatten());
            }
        }
    }

    /// Steers a driven episode; the last arrow before a step decides it.
    pub fn steer(&mut self, heading: Heading) {
        if let Inner::Driven { runner, .. } = &mut self.0 {
            runner.agent_mut().agent.steer(heading);
        }
    }
}

/// The command-line and file name of an agent.
pub fn agent_name(agent: StudyAgent) -> &'static str {
    match agent {
        StudyAgent::Mixed => "mixed",
        StudyAgent::Passenger => "passenger",
        StudyAgent::Roadblock => "roadblock",
        StudyAgent::ParkedCar => "parked-car",
        StudyAgent::Random => "random",
    }
}

/// The only action that moves the bus from `before` to `after`, if only one does (at
/// a wall several can).
fn inferred_action(before: &Field, after: &Field) -> Option<Action> {
    let bus = before.bus();
    let moved = after.bus();
    let mut fitting = Action::ALL.into_iter().filter(|&a| {
        let mv = resolve_move(bus, a);
        bus.head.step(mv.heading) == moved.head && mv.heading == moved.heading
    });
    let first = fitting.next()?;
    fitting.next().is_none().then_some(first)
}

/// Passes an agent through, noting the action of every step.
#[derive(Debug, Clone)]
pub(crate) struct ActionLog<A> {
    pub(crate) agent: A,
    /// One per block: none for the initial field.
    pub(crate) actions: Vec<Option<Action>>,
}

impl<A> ActionLog<A> {
    pub(crate) fn new(agent: A) -> Self {
        Self { agent, actions: vec![None] }
    }
}

impl<A: Agent> Agent for ActionLog<A> {
    fn act(&mut self, field: &Field) -> Action {
        self.agent.act(field)
    }

    fn observe(&mut self, outcome: &StepOutcome) {
        self.actions.push(Some(outcome.action));
        self.agent.observe(outcome);
    }

    fn begin_episode(&mut self) {
        self.agent.begin_episode();
    }

    fn policy(&self) -> Option<u8> {
        self.agent.policy()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robotaxi::verify::verify;

    #[test]
    fn a_played_episode_is_what_the_cli_plays_and_logs_every_action() {
        let shown = ShownEpisode::play(StudyAgent::Mixed, 7, EpisodeConfig::STUDY);
        let (env_rng, agent_rng) = episode::seeded_rngs(7, 0);
        let direct =
            episode::play(Env::new(EpisodeConfig::STUDY, env_rng), MixedAgent::new(agent_rng));
        assert_eq!(shown.recording, direct);
        assert_eq!(shown.actions.len(), 201);
        assert!(shown.actions[1..].iter().all(Option::is_some));
        assert_eq!(shown.id, "mixed-seed7");
        let counted = shown.actions.iter().flatten().filter(|&&a| a == Action::Keep).count() as i64;
        assert_eq!(direct.statistic("action_counter_0"), Some(counted));
    }

    #[test]
    fn inferred_actions_agree_with_the_logged_ones() {
        let shown = ShownEpisode::play(StudyAgent::Random, 3, EpisodeConfig::STUDY);
        assert!(verify(&shown.recording, EpisodeConfig::STUDY).violations.is_empty());
        let mut known = 0;
        for (i, pair) in shown.recording.steps.windows(2).enumerate() {
            if let Some(action) = inferred_action(&pair[0].field, &pair[1].field) {
                known += 1;
                let logged = shown.actions[i + 1].unwrap();
                let bus = pair[0].field.bus();
                assert_eq!(resolve_move(bus, action), resolve_move(bus, logged));
            }
        }
        assert!(known > 100, "{known}");
    }
}
