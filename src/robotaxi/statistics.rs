//! Task statistics of a recorded episode (paper Appx. J), step by step: the value of
//! the action taken under the optimal policy and under the agent's own (behaviour)
//! policy, their advantages, whether the action was optimal, and the surprise.
//!
//! The optimal policy `pi*` is value iteration on the static map under the episode's true
//! rewards (the study's +6/-1/-5), re-solved whenever the objects change: the paper's
//! approximation. The behaviour policy `pi_b` is the agent that drove the episode,
//! simulated from the recorded state ([`Behaviour`]). Both policies' values are
//! estimated the same way, by Monte Carlo rollouts in the real dynamics (objects vanish
//! when taken and respawn at random), so each statistic compares like with like:
//!
//! - `Q(s, a)`: take `a` in `s`, then follow the policy for `horizon - 1` more steps; the
//!   mean discounted return (discount 0.95) over `rollouts` rollouts. The episode's own
//!   end is ignored, as the paper treated Robotaxi as infinite-horizon; the horizon cuts
//!   off at most `6 * 0.95^horizon / 0.05` of return (0.04 at the default 150).
//! - `V*(s) = Q*(s, pi*(s))`, `V^b(s) = sum_a pi_b(a | s) Q^b(s, a)`.
//! - `O(s, a) = 1` when `a` is one of pi*'s best actions on the static map.
//! - `A* = Q* - V*`, `A^b = Q^b - V^b`, surprise `S = Q^b - Q*`.
//!
//! A rollout starts from the field before the step with the respawn counters the
//! episode had reached (replayed from the earlier fields) and draws respawns from its own
//! seeded stream. Rollout `i` of step `t` uses the same environment stream for every
//! action and both policies (common random numbers), so the differences are not drowned
//! in sampling noise; actions that make the same move (at a wall) get the same values.

use rand::SeedableRng;
use rand::distr::{Distribution, weighted::WeightedIndex};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::agents::{Agent, MixedAgent, PseudoOptimalAgent, RandomAgent, SWITCH_PROBABILITY};
use super::dynamics::{
    Action, Env, EpisodeConfig, RespawnCounters, RewardConfig, StepOutcome, resolve_move,
};
use super::field::{Field, Heading};
use super::planner::{DISCOUNT, Planner, RewardMapping};
use super::record::RecordedStep;

/// Rollouts per value, unless set.
pub const DEFAULT_ROLLOUTS: usize = 32;
/// Steps per rollout, unless set: 0.95^150 leaves under 0.05% of the return uncounted.
pub const DEFAULT_HORIZON: usize = 150;
/// Static-map Q values this close to the best count as optimal (equal moves are equal).
const OPTIMAL_TOLERANCE: f64 = 1e-9;

/// How the Monte Carlo estimates are made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RolloutSettings {
    /// Rollouts averaged per value.
    pub rollouts: usize,
    /// Steps per rollout, the first (the action valued) included.
    pub horizon: usize,
    /// Seeds every rollout's environment and agent streams.
    pub seed: u64,
}

impl RolloutSettings {
    pub fn new(seed: u64) -> Self {
        Self { rollouts: DEFAULT_ROLLOUTS, horizon: DEFAULT_HORIZON, seed }
    }

    fn check(&self) -> Result<(), StatisticsError> {
        let bad = |setting, value: usize, expected| {
            Err(StatisticsError::Setting { setting, value: value.to_string(), expected })
        };
        if !(1..=1 << 30).contains(&self.rollouts) {
            return bad("rollouts", self.rollouts, "between 1 and 2^30");
        }
        if !(1..=1_000_000).contains(&self.horizon) {
            return bad("horizon", self.horizon, "between 1 and 1000000 steps");
        }
        Ok(())
    }
}

/// The agent that drove an episode, as the rollouts simulate it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Behaviour {
    /// The study agent. Its planners are replayed through the episode as they ran (the
    /// planner named by block `t`'s `Agent:` acts on block `t - 1`), starting as new
    /// planners: exact for an episode of a new agent; for a later episode of a run the
    /// values carried over from earlier episodes are not in the file.
    /// Before step `t` its active policy is the one recorded for block `t - 1` (unknown,
    /// so uniform, before step 1): it keeps it with probability 0.9 and switches to each
    /// other one with 0.05, and that policy's planner acts greedily. A rollout that
    /// forces action `a` continues with a policy drawn from `P(k | a)`, among the policies
    /// that choose `a` (from `P(k)` when none does), mixing as the agent does from then on.
    Mixed,
    /// Always the pseudo-optimal policy with this index (0, 1, 2).
    Fixed { policy: u8 },
    /// A uniformly random action every step.
    Random,
}

/// The statistics of one step: the transition from the block before to this block.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepStatistics {
    /// The block the step led to (1 for the first step).
    pub step: usize,
    pub action: Action,
    pub reward: i32,
    pub q_star: f64,
    pub v_star: f64,
    /// Whether the action was one of pi*'s best (static map).
    pub optimal: bool,
    pub q_behaviour: f64,
    pub v_behaviour: f64,
    /// How likely the behaviour policy was to make this move.
    pub behaviour_probability: f64,
}

/// One of the statistics of Appx. J.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskStatistic {
    /// `Q*(s, a)`.
    QStar,
    /// `O(s, a)`, 1 for an optimal action, else 0.
    Optimality,
    /// `Q^pi_b(s, a)`.
    QBehaviour,
    /// `A*(s, a) = Q*(s, a) - V*(s)`.
    AdvantageStar,
    /// `A^pi_b(s, a) = Q^pi_b(s, a) - V^pi_b(s)`.
    AdvantageBehaviour,
    /// `S(s, a) = Q^pi_b(s, a) - Q*(s, a)`.
    Surprise,
}

impl TaskStatistic {
    pub const ALL: [Self; 6] = [
        Self::QStar,
        Self::Optimality,
        Self::QBehaviour,
        Self::AdvantageStar,
        Self::AdvantageBehaviour,
        Self::Surprise,
    ];

    /// The name in files (`q_star`, ...), as serde writes it.
    pub fn name(self) -> &'static str {
        match self {
            Self::QStar => "q_star",
            Self::Optimality => "optimality",
            Self::QBehaviour => "q_behaviour",
            Self::AdvantageStar => "advantage_star",
            Self::AdvantageBehaviour => "advantage_behaviour",
            Self::Surprise => "surprise",
        }
    }

    /// The statistic's value for a step (optimality as 0 or 1).
    pub fn value(self, step: &StepStatistics) -> f64 {
        match self {
            Self::QStar => step.q_star,
            Self::Optimality => f64::from(u8::from(step.optimal)),
            Self::QBehaviour => step.q_behaviour,
            Self::AdvantageStar => step.q_star - step.v_star,
            Self::AdvantageBehaviour => step.q_behaviour - step.v_behaviour,
            Self::Surprise => step.q_behaviour - step.q_star,
        }
    }
}

/// Why an episode's statistics cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatisticsError {
    #[error("step {step}: {problem}")]
    Step { step: usize, problem: String },
    #[error("rollout setting `{setting}` is {value}, expected {expected}")]
    Setting { setting: &'static str, value: String, expected: &'static str },
}

/// The statistics of every step of a recorded episode (`steps`: the initial field, then
/// one block per step; `actions`: the action of each block where known, else it is read
/// off the move), under the true `rewards`, with `behaviour` the agent that drove it.
///
/// Steps are computed in parallel; the result depends only on the inputs and the seed.
pub fn episode_statistics(
    steps: &[RecordedStep],
    actions: &[Option<Action>],
    rewards: RewardConfig,
    behaviour: Behaviour,
    settings: &RolloutSettings,
) -> Result<Vec<StepStatistics>, StatisticsError> {
    settings.check()?;
    let transitions = transitions(steps, actions, behaviour)?;
    let truth = RewardMapping::new(rewards.passenger, rewards.roadblock, rewards.parked_car);
    Ok(transitions
        .par_iter()
        .map(|transition| step_statistics(transition, truth, rewards, behaviour, settings))
        .collect())
}

/// A step to value: the state before it and what the agent did.
struct Transition<'a> {
    step: usize,
    before: &'a Field,
    action: Action,
    reward: i32,
    counters: RespawnCounters,
    /// The study agent before the step: its active policy, if known, and its planners.
    study_agent: Option<(Option<u8>, MixedAgent)>,
}

fn transitions<'a>(
    steps: &'a [RecordedStep],
    actions: &[Option<Action>],
    behaviour: Behaviour,
) -> Result<Vec<Transition<'a>>, StatisticsError> {
    let mut counters = RespawnCounters::default();
    let mut study_agent =
        (behaviour == Behaviour::Mixed).then(|| MixedAgent::new(ChaCha8Rng::seed_from_u64(0)));
    let mut out = Vec::with_capacity(steps.len().saturating_sub(1));
    for (index, pair) in steps.windows(2).enumerate() {
        let (before, after) = (&pair[0], &pair[1]);
        let step = index + 1;
        let problem = |problem: String| StatisticsError::Step { step, problem };
        let action = step_action(before.field.bus(), after, actions.get(step).copied().flatten())
            .map_err(problem)?;
        let snapshot = match &mut study_agent {
            Some(agent) => {
                let Some(policy) = after.policy else {
                    return Err(problem(
                        "no `Agent:` policy is recorded for it, so the study agent cannot be replayed"
                            .to_owned(),
                    ));
                };
                let active = (index > 0).then_some(before.policy).flatten();
                let snapshot = (active, agent.clone());
                agent.act_as(policy, &before.field);
                Some(snapshot)
            }
            None => None,
        };
        out.push(Transition {
            step,
            before: &before.field,
            action,
            reward: after.reward,
            counters,
            study_agent: snapshot,
        });
        counters.advance(&before.field);
    }
    Ok(out)
}

/// The recorded action if it makes the recorded move, or the first action that does.
fn step_action(
    bus: super::field::Bus,
    after: &RecordedStep,
    recorded: Option<Action>,
) -> Result<Action, String> {
    let moved = after.field.bus();
    let fits = |action: Action| {
        let heading = resolve_move(bus, action).heading;
        heading == moved.heading && bus.head.step(heading) == moved.head
    };
    match recorded {
        Some(action) if fits(action) => Ok(action),
        Some(action) => {
            Err(format!("the recorded action {action:?} does not make the recorded move"))
        }
        None => Action::ALL
            .into_iter()
            .find(|&a| fits(a))
            .ok_or_else(|| "the bus's move fits no action".to_owned()),
    }
}

/// Follows a value-iteration policy, re-solving when the objects change.
#[derive(Clone)]
struct Greedy(Planner);

impl Agent for Greedy {
    fn act(&mut self, field: &Field) -> Action {
        self.0.act(field)
    }
}

/// What the behaviour policy does in one state: its choices with their probabilities,
/// and the agents that continue a rollout.
struct BehaviourModel {
    /// `(probability, action)` per internal choice: a policy for the study agent, the
    /// single policy of a fixed agent, an action for the random one.
    choices: Vec<(f64, Action)>,
    template: Template,
}

enum Template {
    Mixed(Box<MixedAgent>),
    Fixed(PseudoOptimalAgent),
    Random,
}

impl BehaviourModel {
    fn new(behaviour: Behaviour, transition: &Transition<'_>) -> Self {
        let field = transition.before;
        match behaviour {
            Behaviour::Mixed => {
                let (active, agent) = transition
                    .study_agent
                    .clone()
                    .unwrap_or_else(|| (None, MixedAgent::new(ChaCha8Rng::seed_from_u64(0))));
                let choices = (0..3u8)
                    .map(|k| {
                        let p = match active {
                            None => 1.0 / 3.0,
                            Some(a) if a == k => 1.0 - SWITCH_PROBABILITY,
                            Some(_) => SWITCH_PROBABILITY / 2.0,
                        };
                        (p, agent.clone().act_as(k, field).0)
                    })
                    .collect();
                Self { choices, template: Template::Mixed(Box::new(agent)) }
            }
            Behaviour::Fixed { policy } => {
                let mut agent = PseudoOptimalAgent::new(policy);
                let action = agent.act(field);
                Self { choices: vec![(1.0, action)], template: Template::Fixed(agent) }
            }
            Behaviour::Random => Self {
                choices: Action::ALL.into_iter().map(|a| (1.0 / 3.0, a)).collect(),
                template: Template::Random,
            },
        }
    }

    /// The probability of each resulting heading (one per distinct move).
    fn move_probabilities(&self, heading_of: impl Fn(Action) -> Heading) -> [f64; 4] {
        let mut probabilities = [0.0; 4];
        for &(p, action) in &self.choices {
            probabilities[heading_of(action).index()] += p;
        }
        probabilities
    }

    /// The agent that carries on after `forced` was taken.
    fn continuation(
        &self,
        field: &Field,
        forced: Heading,
        heading_of: impl Fn(Action) -> Heading,
        mut rng: ChaCha8Rng,
    ) -> Box<dyn Agent> {
        match &self.template {
            Template::Mixed(agent) => {
                let prior: Vec<f64> = self.choices.iter().map(|&(p, _)| p).collect();
                let fitting: Vec<f64> = self
                    .choices
                    .iter()
                    .map(|&(p, a)| if heading_of(a) == forced { p } else { 0.0 })
                    .collect();
                let weights = if fitting.iter().sum::<f64>() > 0.0 { fitting } else { prior };
                let policy = WeightedIndex::new(&weights)
                    .map_or(0, |w| u8::try_from(w.sample(&mut rng)).unwrap_or(0));
                // Its planner acted on the field the rollout starts from, as it did.
                let mut agent = agent.resumed(policy, rng);
                agent.act_as(policy, field);
                Box::new(agent)
            }
            Template::Fixed(agent) => Box::new(agent.clone()),
            Template::Random => Box::new(RandomAgent::new(rng)),
        }
    }
}

/// The random stream of one rollout: `purpose` 0 for the environment, 1 for the agent.
fn rollout_rng(seed: u64, step: usize, rollout: usize, purpose: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(((step as u64) << 32) | ((rollout as u64) << 1) | purpose);
    rng
}

fn step_statistics(
    transition: &Transition<'_>,
    truth: RewardMapping,
    rewards: RewardConfig,
    behaviour: Behaviour,
    settings: &RolloutSettings,
) -> StepStatistics {
    let field = transition.before;
    let bus = field.bus();
    let heading_of = |action: Action| resolve_move(bus, action).heading;
    let first_with = |heading: Heading| {
        Action::ALL.into_iter().find(|&a| heading_of(a) == heading).unwrap_or(Action::Keep)
    };
    let mut optimal = Planner::new(truth);
    let static_q = optimal.action_values(field);
    let best_static = static_q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let star_action = optimal.act(field);
    let model = BehaviourModel::new(behaviour, transition);
    let run = |heading: Heading, agent_for: &dyn Fn(usize) -> Box<dyn Agent>| {
        let total: f64 = (0..settings.rollouts)
            .map(|i| {
                let env_rng = rollout_rng(settings.seed, transition.step, i, 0);
                let mut agent = agent_for(i);
                discounted_return(
                    transition,
                    rewards,
                    first_with(heading),
                    &mut *agent,
                    env_rng,
                    settings.horizon,
                )
            })
            .sum();
        total / settings.rollouts as f64
    };
    let star_value =
        |heading: Heading| run(heading, &|_| Box::new(Greedy(optimal.clone())) as Box<dyn Agent>);
    let behaviour_value = |heading: Heading| {
        run(heading, &|i| {
            model.continuation(
                field,
                heading,
                heading_of,
                rollout_rng(settings.seed, transition.step, i, 1),
            )
        })
    };
    let taken = heading_of(transition.action);
    let q_star = star_value(taken);
    let star_heading = heading_of(star_action);
    let v_star = if star_heading == taken { q_star } else { star_value(star_heading) };
    let probabilities = model.move_probabilities(heading_of);
    let q_behaviour = behaviour_value(taken);
    let v_behaviour = Heading::ALL
        .into_iter()
        .filter(|h| probabilities[h.index()] > 0.0)
        .map(|h| {
            let q = if h == taken { q_behaviour } else { behaviour_value(h) };
            probabilities[h.index()] * q
        })
        .sum();
    StepStatistics {
        step: transition.step,
        action: transition.action,
        reward: transition.reward,
        q_star,
        v_star,
        optimal: static_q[transition.action.index()] >= best_static - OPTIMAL_TOLERANCE,
        q_behaviour,
        v_behaviour,
        behaviour_probability: probabilities[taken.index()],
    }
}

/// One rollout's discounted return: `first` from the transition's state, then `agent`.
fn discounted_return(
    transition: &Transition<'_>,
    rewards: RewardConfig,
    first: Action,
    agent: &mut dyn Agent,
    env_rng: ChaCha8Rng,
    horizon: usize,
) -> f64 {
    let config = EpisodeConfig { steps: u32::try_from(horizon).unwrap_or(u32::MAX), rewards };
    let mut env = Env::from_field(transition.before.clone(), config, env_rng)
        .with_counters(transition.counters);
    let mut outcome: StepOutcome = env.step(first);
    let mut total = f64::from(outcome.reward);
    let mut weight = 1.0;
    for _ in 1..horizon {
        agent.observe(&outcome);
        weight *= DISCOUNT;
        let action = agent.act(env.field());
        outcome = env.step(action);
        total += weight * f64::from(outcome.reward);
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robotaxi::episode::{self, EpisodeRunner};
    use crate::robotaxi::record::Recording;

    /// A short episode of `agent` from `seed`, with every action logged.
    fn played(agent: impl Agent, seed: u64, steps: u32) -> (Recording, Vec<Option<Action>>) {
        let (env_rng, _) = episode::seeded_rngs(seed, 0);
        let config = EpisodeConfig { steps, ..EpisodeConfig::STUDY };
        let mut runner = EpisodeRunner::new(Env::new(config, env_rng), Logged(agent, vec![None]));
        while runner.step().is_some() {}
        let actions = runner.agent().1.clone();
        (runner.finish(), actions)
    }

    struct Logged<A>(A, Vec<Option<Action>>);

    impl<A: Agent> Agent for Logged<A> {
        fn act(&mut self, field: &Field) -> Action {
            self.0.act(field)
        }
        fn observe(&mut self, outcome: &StepOutcome) {
            self.1.push(Some(outcome.action));
            self.0.observe(outcome);
        }
        fn begin_episode(&mut self) {
            self.0.begin_episode();
        }
        fn policy(&self) -> Option<u8> {
            self.0.policy()
        }
    }

    fn study_statistics(
        recording: &Recording,
        actions: &[Option<Action>],
        behaviour: Behaviour,
        settings: RolloutSettings,
    ) -> Result<Vec<StepStatistics>, StatisticsError> {
        episode_statistics(&recording.steps, actions, RewardConfig::STUDY, behaviour, &settings)
    }

    fn settings(rollouts: usize, horizon: usize) -> RolloutSettings {
        RolloutSettings { rollouts, horizon, seed: 5 }
    }

    #[test]
    fn replayed_counters_respawn_objects_when_the_episode_did() {
        let (recording, actions) = played(MixedAgent::new(ChaCha8Rng::seed_from_u64(2)), 9, 60);
        let transitions = transitions(&recording.steps, &actions, Behaviour::Mixed).unwrap();
        let mut respawns = 0;
        for (t, transition) in transitions.iter().enumerate() {
            let mut env = Env::from_field(
                transition.before.clone(),
                EpisodeConfig::STUDY,
                ChaCha8Rng::seed_from_u64(t as u64),
            )
            .with_counters(transition.counters);
            let outcome = env.step(transition.action);
            respawns += outcome.spawned.len();
            // Objects on the field plus the one taken (a respawn may land under the bus).
            let after = &recording.steps[t + 1];
            for kind in crate::robotaxi::ObjectKind::ALL {
                let ours = env.field().count(kind) + usize::from(outcome.taken == Some(kind));
                let recorded = after.field.count(kind)
                    + usize::from(after.reward == RewardConfig::STUDY.reward(kind));
                assert_eq!(ours, recorded, "step {} {kind:?}", t + 1);
            }
        }
        assert!(respawns > 3, "the episode respawned objects {respawns} times");
    }

    #[test]
    fn one_step_values_are_the_step_rewards_and_optimal_actions_have_no_advantage() {
        let (recording, actions) = played(MixedAgent::new(ChaCha8Rng::seed_from_u64(3)), 4, 40);
        let compute = |settings: RolloutSettings| {
            let stats = study_statistics(&recording, &actions, Behaviour::Mixed, settings);
            stats.unwrap()
        };
        let one_step = compute(settings(2, 1));
        assert_eq!(one_step.len(), 40);
        let transitions = transitions(&recording.steps, &actions, Behaviour::Mixed).unwrap();
        let mut exact = 0;
        for ((step, block), transition) in
            one_step.iter().zip(&recording.steps[1..]).zip(&transitions)
        {
            // A respawn before the move may land on the cell entered, at random.
            let mut counters = transition.counters;
            if counters.advance(transition.before).is_empty() {
                exact += 1;
                assert!((step.q_star - f64::from(block.reward)).abs() < 1e-12, "{step:?}");
                assert!((step.q_behaviour - f64::from(block.reward)).abs() < 1e-12);
            }
        }
        assert!(exact > 20, "{exact}");
        let mut same_as_pi_star = 0;
        for (step, transition) in compute(settings(4, 30)).iter().zip(&transitions) {
            let bus = transition.before.bus();
            let pi_star = Planner::new(RewardMapping::RANKINGS[0]).act(transition.before);
            if resolve_move(bus, pi_star).heading == resolve_move(bus, step.action).heading {
                same_as_pi_star += 1;
                assert!(step.optimal);
                assert!(TaskStatistic::AdvantageStar.value(step).abs() < 1e-12, "{step:?}");
            }
            assert!(step.behaviour_probability > 0.0, "the agent made this move: {step:?}");
        }
        assert!(same_as_pi_star > 5 && same_as_pi_star < 40, "{same_as_pi_star}");
    }

    #[test]
    fn an_agent_following_the_true_rewards_is_never_surprising() {
        // Pseudo-optimal policy 0 values objects as the study does, so it is pi*.
        let (recording, actions) = played(PseudoOptimalAgent::new(0), 6, 30);
        let stats =
            study_statistics(&recording, &actions, Behaviour::Fixed { policy: 0 }, settings(3, 40))
                .unwrap();
        for step in &stats {
            assert!(step.optimal);
            assert!(TaskStatistic::Surprise.value(step).abs() < 1e-12, "{step:?}");
            assert!(TaskStatistic::AdvantageBehaviour.value(step).abs() < 1e-12);
            assert!((step.behaviour_probability - 1.0).abs() < 1e-12);
        }
        assert!(stats.iter().any(|s| s.q_star > 1.0), "the policy earns something");
    }

    #[test]
    fn the_behaviour_value_averages_its_moves_and_a_seed_fixes_everything() {
        let (recording, actions) = played(RandomAgent::new(ChaCha8Rng::seed_from_u64(1)), 8, 12);
        let run = |seed| {
            let settings = RolloutSettings { seed, ..settings(6, 25) };
            study_statistics(&recording, &actions, Behaviour::Random, settings).unwrap()
        };
        let stats = run(1);
        assert_eq!(stats, run(1));
        assert_ne!(stats, run(2));
        // A random driver is worse than pi* on average.
        let surprise: f64 = stats.iter().map(|s| TaskStatistic::Surprise.value(s)).sum();
        assert!(surprise < 0.0, "{surprise}");
        for step in &stats {
            assert!((step.behaviour_probability * 3.0).round() >= 1.0);
        }
    }

    #[test]
    fn a_study_episode_without_policies_or_with_an_impossible_action_is_refused() {
        let (mut recording, actions) = played(MixedAgent::new(ChaCha8Rng::seed_from_u64(3)), 4, 10);
        let mut wrong = actions.clone();
        let bus = recording.steps[4].field.bus();
        wrong[5] = Action::ALL.into_iter().find(|&a| {
            let h = resolve_move(bus, a).heading;
            h != recording.steps[5].field.bus().heading
        });
        let err =
            study_statistics(&recording, &wrong, Behaviour::Mixed, settings(1, 1)).unwrap_err();
        assert!(err.to_string().starts_with("step 5: the recorded action"), "{err}");
        recording.steps[3].policy = None;
        let err =
            study_statistics(&recording, &actions, Behaviour::Mixed, settings(1, 1)).unwrap_err();
        assert!(err.to_string().contains("step 3: no `Agent:` policy"), "{err}");
        let err =
            study_statistics(&recording, &actions, Behaviour::Random, settings(0, 1)).unwrap_err();
        assert!(err.to_string().contains("`rollouts` is 0"), "{err}");
    }
}
