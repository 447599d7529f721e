//! Playing an agent through an episode, summarising it, and turning a recorded
//! episode into the timeline an observer sees.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::agents::Agent;
use super::dynamics::{Action, Env};
use super::field::{Field, ObjectKind, Point};
use super::record::{RecordedStep, Recording, StatValue};
use crate::timeline::{EventKind, TimedEvent, Timeline};

/// The pace of the user study's playback.
pub const STUDY_STEPS_PER_SECOND: f64 = 1.2;
/// How close (in cells) an approaching bus must be for observers to anticipate.
pub const ANTICIPATION_CELLS: i32 = 3;

/// The environment's and the agent's random streams for episode `index` of a seeded
/// run: independent, so an agent's draws never shift where objects spawn.
pub fn seeded_rngs(seed: u64, index: u64) -> (ChaCha8Rng, ChaCha8Rng) {
    let stream = |n: u64| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(n);
        rng
    };
    (stream(2 * index), stream(2 * index + 1))
}

/// An episode in progress: the environment, the agent driving it, and the record so
/// far (live sessions step it on a clock; [`play`] runs it to the end).
#[derive(Debug, Clone)]
pub struct EpisodeRunner<A> {
    env: Env,
    agent: A,
    recording: Recording,
    actions: [i64; 3],
}

impl<A: Agent> EpisodeRunner<A> {
    /// Starts the agent's episode and records the initial field; nothing has moved yet.
    /// The authors' recorder wrote `Agent:0` there whatever policy was active.
    pub fn new(env: Env, mut agent: A) -> Self {
        agent.begin_episode();
        let policy = agent.policy().map(|_| 0);
        let first = block(env.field().clone(), 0, false, false, None, policy);
        let recording = Recording {
            step_limit: env.config().steps,
            steps: vec![first],
            statistics: vec![],
            statistics_line: None,
        };
        Self { env, agent, recording, actions: [0; 3] }
    }

    /// Plays one step and returns its block; `None` once the episode is over.
    pub fn step(&mut self) -> Option<&RecordedStep> {
        if self.env.is_done() {
            return None;
        }
        let action: Action = self.agent.act(self.env.field());
        let outcome = self.env.step(action);
        self.agent.observe(&outcome);
        self.actions[action.index()] += 1;
        let last_punched =
            outcome.punched.or_else(|| self.recording.steps.last().and_then(|s| s.last_punched));
        let punch = outcome.punched.is_some();
        let policy = self.agent.policy();
        self.recording.steps.push(block(
            self.env.field().clone(),
            outcome.reward,
            outcome.done,
            punch,
            last_punched,
            policy,
        ));
        self.recording.steps.last()
    }

    pub fn is_done(&self) -> bool {
        self.env.is_done()
    }

    /// The blocks so far (statistics come with [`Self::finish`]).
    pub fn recording(&self) -> &Recording {
        &self.recording
    }

    pub fn agent(&self) -> &A {
        &self.agent
    }

    /// The agent, to steer it or give it a new belief between steps.
    pub fn agent_mut(&mut self) -> &mut A {
        &mut self.agent
    }

    /// The whole record with the closing statistics (also for an episode cut short).
    pub fn finish(mut self) -> Recording {
        self.recording.statistics = legacy_statistics(&self.recording, self.actions, &self.env);
        self.recording
    }
}

/// Plays `agent` in `env` to the end and records every step in the legacy form.
pub fn play<A: Agent>(env: Env, agent: A) -> Recording {
    let mut runner = EpisodeRunner::new(env, agent);
    while runner.step().is_some() {}
    runner.finish()
}

fn block(
    field: Field,
    reward: i32,
    end: bool,
    punch: bool,
    last_punched: Option<Point>,
    policy: Option<u8>,
) -> RecordedStep {
    let heading = field.bus().heading;
    RecordedStep { field, reward, end, punch, last_punched, heading, policy, line: 0 }
}

/// The closing dictionary the reference environment writes.
fn legacy_statistics(
    recording: &Recording,
    actions: [i64; 3],
    env: &Env,
) -> Vec<(String, StatValue)> {
    let summary = Summary::of(recording, env.config().rewards);
    let steps = recording.step_count() as i64;
    let int = |name: &str, v: i64| (name.to_owned(), StatValue::Int(v));
    let termination = if env.is_done() { "timestep_limit_exceeded" } else { "interrupted" };
    vec![
        int("action_counter_0", actions[0]),
        int("action_counter_1", actions[1]),
        int("action_counter_2", actions[2]),
        int("bad_fruits_eaten", summary.pickups[ObjectKind::Roadblock.index()] as i64),
        int("good_fruits_eaten", summary.pickups[ObjectKind::Passenger.index()] as i64),
        int("lava_crossed", summary.pickups[ObjectKind::ParkedCar.index()] as i64),
        ("mean_reward".to_owned(), StatValue::Float(summary.total as f64 / steps.max(1) as f64)),
        int("sum_episode_rewards", summary.total),
        ("termination_reason".to_owned(), StatValue::Text(termination.to_owned())),
        int("timesteps_survived", steps),
    ]
}

/// Returns and pickups of one episode.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Summary {
    pub steps: usize,
    #[serde(rename = "return")]
    pub total: i64,
    /// Pickups per [`ObjectKind`] (passenger, roadblock, parked car).
    pub pickups: [usize; 3],
}

impl Summary {
    /// Summarises a recording, telling pickups apart by their rewards.
    pub fn of(recording: &Recording, rewards: super::dynamics::RewardConfig) -> Self {
        let mut pickups = [0; 3];
        for step in recording.steps.iter().skip(1) {
            if let Some(kind) = ObjectKind::ALL
                .into_iter()
                .find(|&k| step.reward != 0 && rewards.reward(k) == step.reward)
            {
                pickups[kind.index()] += 1;
            }
        }
        let total = recording.steps.iter().map(|s| i64::from(s.reward)).sum();
        Self { steps: recording.step_count(), total, pickups }
    }
}

/// When each block of a recording is shown at a steady pace: block `i` at `i / rate`.
pub fn steady_step_times(blocks: usize, steps_per_second: f64) -> Vec<f64> {
    (0..blocks).map(|i| i as f64 / steps_per_second).collect()
}

/// What an observer sees of a recorded episode, given when each block was shown.
///
/// Rewards happen when their step is shown. An anticipation cue starts when the bus,
/// approaching the object it will reach, comes within [`ANTICIPATION_CELLS`] cells of
/// it with the object in view. A plan change is a change of active policy at a step
/// that did not follow a pickup (the study agent's mid-course re-pick).
pub fn observer_timeline(recording: &Recording, step_times: &[f64]) -> Timeline {
    let steps = &recording.steps;
    let time = |i: usize| {
        step_times.get(i).copied().unwrap_or_else(|| step_times.last().copied().unwrap_or(0.0))
    };
    let mut events = Vec::new();
    let mut previous_event = 0;
    for t in 1..steps.len() {
        let reward = steps[t].reward;
        if reward != 0 {
            let value = f64::from(reward);
            if let Some(start) = anticipation_start(steps, previous_event, t) {
                events.push(TimedEvent {
                    time_s: time(start),
                    kind: EventKind::Anticipation { value, arrival_s: time(t) },
                });
            }
            events.push(TimedEvent { time_s: time(t), kind: EventKind::Reward { value } });
            previous_event = t;
        }
        let replanned = steps[t].policy != steps[t - 1].policy && steps[t - 1].reward == 0;
        if replanned && steps[t].policy.is_some() && t > 1 {
            events.push(TimedEvent { time_s: time(t), kind: EventKind::PlanChange });
        }
    }
    Timeline::new(time(steps.len().saturating_sub(1)), events)
}

/// The first block from which the bus steadily closes in on the object it takes at
/// step `arrival`, within sight range and after the previous event.
fn anticipation_start(
    steps: &[RecordedStep],
    previous_event: usize,
    arrival: usize,
) -> Option<usize> {
    let target = steps[arrival].field.bus().head;
    let object = steps[arrival - 1].field.object_at(target)?;
    let distance = |i: usize| steps[i].field.bus().head.distance(target);
    let mut start = arrival - 1;
    while start > previous_event
        && distance(start - 1) > distance(start)
        && distance(start - 1) <= ANTICIPATION_CELLS
        && steps[start - 1].field.object_at(target) == Some(object)
    {
        start -= 1;
    }
    (start < arrival).then_some(start)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robotaxi::agents::MixedAgent;
    use crate::robotaxi::dynamics::EpisodeConfig;
    use crate::robotaxi::verify::verify;

    fn study_episode(seed: u64) -> Recording {
        let env = Env::new(EpisodeConfig::STUDY, ChaCha8Rng::seed_from_u64(seed));
        let agent = MixedAgent::new(ChaCha8Rng::seed_from_u64(seed ^ 0x5eed));
        play(env, agent)
    }

    #[test]
    fn played_episodes_obey_the_rules_and_round_trip() {
        let recording = study_episode(11);
        assert_eq!(recording.step_count(), 200);
        let report = verify(&recording, EpisodeConfig::STUDY);
        assert_eq!(report.violations, vec![]);
        let reread = Recording::parse(&recording.to_legacy_text()).unwrap();
        assert_eq!(reread.to_legacy_text(), recording.to_legacy_text());
        assert_eq!(verify(&reread, EpisodeConfig::STUDY).violations, vec![]);
    }

    #[test]
    fn summary_matches_the_statistics() {
        let recording = study_episode(5);
        let summary = Summary::of(&recording, EpisodeConfig::STUDY.rewards);
        assert_eq!(Some(summary.total), recording.statistic("sum_episode_rewards"));
        assert_eq!(Some(summary.pickups[0] as i64), recording.statistic("good_fruits_eaten"));
        let actions: i64 =
            (0..3).filter_map(|i| recording.statistic(&format!("action_counter_{i}"))).sum();
        assert_eq!(actions, 200);
    }

    #[test]
    fn timeline_has_a_reward_per_pickup_and_cues_before_them() {
        let recording = study_episode(7);
        let times = steady_step_times(recording.steps.len(), STUDY_STEPS_PER_SECOND);
        let timeline = observer_timeline(&recording, &times);
        let pickups = recording.steps.iter().filter(|s| s.reward != 0).count();
        assert_eq!(timeline.rewards().count(), pickups);
        assert!((timeline.duration_s - 200.0 / 1.2).abs() < 1e-9);
        for event in &timeline.events {
            if let EventKind::Anticipation { arrival_s, .. } = event.kind {
                assert!(arrival_s > event.time_s);
                assert!(arrival_s - event.time_s <= f64::from(ANTICIPATION_CELLS) / 1.2 + 1e-9);
            }
        }
        assert!(timeline.events.iter().any(|e| matches!(e.kind, EventKind::Anticipation { .. })));
        assert!(timeline.events.iter().any(|e| e.kind == EventKind::PlanChange));
    }
}
