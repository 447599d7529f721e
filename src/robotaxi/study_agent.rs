//! The user study's agent as it ran: its 50 episodes regenerated from the authors' seed,
//! and recordings checked move by move against one persistent study agent.

use serde::Serialize;

use super::agents::MixedAgent;
use super::dynamics::{Action, Env, EpisodeConfig, resolve_move};
use super::episode::play;
use super::python::{PyRandom, SharedPyRandom};
use super::record::Recording;

/// The seed the authors' study agent gave Python's `random` when it was created.
pub const STUDY_SEED: u64 = 158_462_555;
/// Episodes in the study run.
pub const STUDY_EPISODES: usize = 50;

/// The study agent of the authors' run and the stream it shares with the environment.
pub fn authors_agent() -> (MixedAgent<SharedPyRandom>, SharedPyRandom) {
    let random = SharedPyRandom::new(PyRandom::new(STUDY_SEED));
    (MixedAgent::new(random.clone()), random)
}

/// The first `count` episodes of the authors' study run, as they recorded them (the 50
/// of the study are episodes 0..49; later ones continue the same run).
pub fn study_episodes(count: usize) -> Vec<Recording> {
    let (mut agent, random) = authors_agent();
    (0..count)
        .map(|_| play(Env::as_the_authors(EpisodeConfig::STUDY, random.clone()), &mut agent))
        .collect()
}

/// A recorded move the study agent did not make.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Miss {
    /// The block the move led to.
    pub step: usize,
    /// The 1-based line of that block.
    pub line: usize,
    /// The policy the block's `Agent:` names.
    pub policy: u8,
    /// That policy's Q values of keep, left, right.
    pub q: [f64; 3],
    pub chosen: Action,
    /// The actions that make the recorded move.
    pub recorded: Vec<Action>,
}

/// How many of a recording's moves the study agent reproduced.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Reproduction {
    pub moves: usize,
    pub reproduced: usize,
    pub misses: Vec<Miss>,
}

/// Why a recording cannot be checked against the study agent.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("step {step} (line {line}) has no `Agent:` line, so no policy to follow")]
pub struct NoPolicy {
    pub step: usize,
    pub line: usize,
}

/// One study agent fed recordings in turn: at step `t` the planner named by block `t`'s
/// `Agent:` acts on block `t - 1`, and the planners keep their values and memory from
/// file to file, as in the study's run.
#[derive(Debug, Clone)]
pub struct StudyAgentCheck {
    agent: MixedAgent,
}

impl Default for StudyAgentCheck {
    fn default() -> Self {
        Self::new()
    }
}

impl StudyAgentCheck {
    pub fn new() -> Self {
        Self { agent: MixedAgent::new(rand::SeedableRng::seed_from_u64(0)) }
    }

    /// Feeds one recording; the planners are left as the recording leaves them.
    pub fn check(&mut self, recording: &Recording) -> Result<Reproduction, NoPolicy> {
        if let Some((step, block)) =
            recording.steps.iter().enumerate().skip(1).find(|(_, b)| b.policy.is_none())
        {
            return Err(NoPolicy { step, line: block.line });
        }
        let mut report = Reproduction::default();
        for (index, pair) in recording.steps.windows(2).enumerate() {
            let (before, after) = (&pair[0], &pair[1]);
            let policy = after.policy.unwrap_or_default();
            let (chosen, q) = self.agent.act_as(policy, &before.field);
            let bus = before.field.bus();
            let moved = after.field.bus();
            let makes_the_move = |action: Action| {
                let heading = resolve_move(bus, action).heading;
                heading == moved.heading && bus.head.step(heading) == moved.head
            };
            report.moves += 1;
            if makes_the_move(chosen) {
                report.reproduced += 1;
            } else {
                let recorded = Action::ALL.into_iter().filter(|&a| makes_the_move(a)).collect();
                let (step, line) = (index + 1, after.line);
                report.misses.push(Miss { step, line, policy, q, chosen, recorded });
            }
        }
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_regenerated_run_passes_its_own_checks() {
        let episodes = study_episodes(2);
        let mut check = StudyAgentCheck::new();
        for recording in &episodes {
            assert_eq!(recording.step_count(), 200);
            assert_eq!(recording.steps[0].policy, Some(0));
            let config = recording.episode_config();
            assert_eq!(super::super::verify::verify(recording, config).violations, vec![]);
            let report = check.check(recording).unwrap();
            assert_eq!((report.reproduced, report.moves), (200, 200), "{:?}", report.misses);
        }
        assert_ne!(episodes[0].steps[0].field, episodes[1].steps[0].field);
    }

    #[test]
    fn a_file_without_agent_lines_cannot_be_checked() {
        let mut recording = study_episodes(1).remove(0);
        recording.steps[3].policy = None;
        recording.steps[3].line = 40;
        let error = StudyAgentCheck::new().check(&recording).unwrap_err();
        assert_eq!(error, NoPolicy { step: 3, line: 40 });
    }
}
