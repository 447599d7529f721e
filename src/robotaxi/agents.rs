//! The agents that drive the bus: the study's pseudo-optimal and mixed agents, the
//! belief-driven agent of online learning, a random baseline and a keyboard driver.

use rand::Rng;
use rand::distr::{Distribution, weighted::WeightedIndex};
use rand_chacha::ChaCha8Rng;

use super::dynamics::{Action, StepOutcome};
use super::field::{Field, Heading};
use super::planner::{Planner, Replanning, RewardMapping, greedy};
use super::python::{PyRandom, SharedPyRandom};

/// Chance per step that the study agent switches to one of its two other policies.
pub const SWITCH_PROBABILITY: f64 = 0.1;
/// Share of the belief-driven agent's choices that sample the belief (the reference's).
pub const REFERENCE_SAMPLE_SHARE: f64 = 0.8;

/// Something that drives the bus.
pub trait Agent {
    /// Chooses the action for the next step on `field`.
    fn act(&mut self, field: &Field) -> Action;

    /// Learns what the step did.
    fn observe(&mut self, _outcome: &StepOutcome) {}

    /// A new episode starts (agents persist across the episodes of a run).
    fn begin_episode(&mut self) {}

    /// The active pseudo-optimal policy (the legacy `Agent:` number), if the agent has one.
    fn policy(&self) -> Option<u8> {
        None
    }
}

/// Agents behind a box or a borrow drive as the agent itself (one agent can so play a
/// whole run of episodes).
macro_rules! forward_agent {
    ($($wrapper:ty),*) => {$(
        impl<T: Agent + ?Sized> Agent for $wrapper {
            fn act(&mut self, field: &Field) -> Action {
                (**self).act(field)
            }

            fn observe(&mut self, outcome: &StepOutcome) {
                (**self).observe(outcome);
            }

            fn begin_episode(&mut self) {
                (**self).begin_episode();
            }

            fn policy(&self) -> Option<u8> {
                (**self).policy()
            }
        }
    )*};
}

forward_agent!(Box<T>, &mut T);

/// The draws of the study agent, from whichever stream drives it.
pub trait StudyRandom {
    /// Uniform in [0, 1).
    fn random(&mut self) -> f64;
    /// Uniform in 0..n.
    fn below(&mut self, n: u32) -> u32;
}

impl StudyRandom for ChaCha8Rng {
    fn random(&mut self) -> f64 {
        Rng::random(self)
    }

    fn below(&mut self, n: u32) -> u32 {
        self.random_range(0..n.max(1))
    }
}

impl StudyRandom for SharedPyRandom {
    fn random(&mut self) -> f64 {
        self.with(PyRandom::random)
    }

    fn below(&mut self, n: u32) -> u32 {
        self.with(|random| random.below(n))
    }
}

/// The planners of the three pseudo-optimal policies, replanning as the study agent's.
fn study_planners() -> [Planner; 3] {
    RewardMapping::PSEUDO_OPTIMAL.map(|m| Planner::with_replanning(m, Replanning::AsTheStudyAgent))
}

/// Always follows one pseudo-optimal policy, replanning whenever the objects change (so
/// the passenger policy is the optimal one under the study's rewards).
#[derive(Debug, Clone)]
pub struct PseudoOptimalAgent {
    index: u8,
    planner: Planner,
}

impl PseudoOptimalAgent {
    /// `index` 0, 1, 2: go for passenger, roadblock, parked car.
    pub fn new(index: u8) -> Self {
        let index = index.min(2);
        Self { index, planner: Planner::new(RewardMapping::PSEUDO_OPTIMAL[usize::from(index)]) }
    }
}

impl Agent for PseudoOptimalAgent {
    fn act(&mut self, field: &Field) -> Action {
        self.planner.act(field)
    }

    fn policy(&self) -> Option<u8> {
        Some(self.index)
    }
}

/// The user study's agent, exactly as it ran (spec ROBOTAXI.md, Agents):
/// three pseudo-optimal planners that live for the whole run; a policy picked uniformly
/// at each episode's start; before every step a switch, with probability 0.1, to one of
/// the two other policies (and always while the active planner has never acted); only
/// the active planner acts. Pickups do not make it re-pick.
///
/// Its draws, in the authors' order: one unused `random()`, the switch test, a redrawn
/// `randint(0, 2)` on a switch, and the planner's unused random fallback action.
#[derive(Debug, Clone)]
pub struct MixedAgent<R = ChaCha8Rng> {
    planners: [Planner; 3],
    active: usize,
    random: R,
}

impl<R: StudyRandom> MixedAgent<R> {
    /// Draws an initial policy, as the authors' constructor did (each episode re-picks).
    pub fn new(mut random: R) -> Self {
        let active = random.below(3) as usize;
        Self { planners: study_planners(), active, random }
    }

    /// The planners of the three policies, in policy order.
    pub fn planners(&self) -> &[Planner; 3] {
        &self.planners
    }

    /// The agent with the same planners (values and memory) following policy `active`
    /// (0, 1, 2) and drawing from `random`.
    pub fn resumed<S: StudyRandom>(&self, active: u8, random: S) -> MixedAgent<S> {
        MixedAgent { planners: self.planners.clone(), active: usize::from(active.min(2)), random }
    }

    /// Lets policy `policy`'s planner act on `field`, as the mixer does once it has
    /// chosen that policy; returns the action and its Q values.
    pub fn act_as(&mut self, policy: u8, field: &Field) -> (Action, [f64; 3]) {
        let planner = &mut self.planners[usize::from(policy.min(2))];
        let q = planner.action_values(field);
        (greedy(q), q)
    }

    fn switch(&mut self) {
        let current = self.active;
        while self.active == current {
            self.active = self.random.below(3) as usize;
        }
    }
}

impl<R: StudyRandom> Agent for MixedAgent<R> {
    fn act(&mut self, field: &Field) -> Action {
        self.random.random();
        if !self.planners[self.active].has_acted() || self.random.random() < SWITCH_PROBABILITY {
            self.switch();
        }
        self.random.below(3);
        self.planners[self.active].act(field)
    }

    fn begin_episode(&mut self) {
        self.active = self.random.below(3) as usize;
    }

    fn policy(&self) -> Option<u8> {
        u8::try_from(self.active).ok()
    }
}

/// A uniformly random action every step: the baseline online learning must beat.
#[derive(Debug, Clone)]
pub struct RandomAgent {
    rng: ChaCha8Rng,
}

impl RandomAgent {
    pub fn new(rng: ChaCha8Rng) -> Self {
        Self { rng }
    }
}

impl Agent for RandomAgent {
    fn act(&mut self, _field: &Field) -> Action {
        Action::ALL[self.rng.random_range(0..3)]
    }
}

/// Follows the value-iteration policy of a ranking chosen from a belief over the six
/// reward rankings ([`RewardMapping::RANKINGS`]).
///
/// The ranking is chosen at the start, at every pickup, and whenever the belief
/// changes: the most probable one (ties broken at random), except that a share of the
/// choices samples a ranking from the belief instead.
#[derive(Debug, Clone)]
pub struct BeliefDrivenAgent {
    planners: [Planner; 6],
    belief: [f64; 6],
    sample_share: f64,
    active: usize,
    choice_pending: bool,
    rng: ChaCha8Rng,
}

/// A belief the agent cannot use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BeliefError {
    #[error("belief probabilities must be finite and non-negative with a positive sum, got {0:?}")]
    NotADistribution([f64; 6]),
    #[error("the sample share must be between 0 and 1, got {0}")]
    SampleShare(f64),
}

impl BeliefDrivenAgent {
    /// Starts from a uniform belief.
    pub fn new(sample_share: f64, rng: ChaCha8Rng) -> Result<Self, BeliefError> {
        Ok(Self {
            planners: RewardMapping::RANKINGS.map(Planner::new),
            belief: [1.0 / 6.0; 6],
            sample_share: checked_sample_share(sample_share)?,
            active: 0,
            choice_pending: true,
            rng,
        })
    }

    /// Replaces the belief (probabilities over [`RewardMapping::RANKINGS`]); the agent
    /// re-chooses its ranking before its next action.
    pub fn set_belief(&mut self, belief: [f64; 6]) -> Result<(), BeliefError> {
        self.belief = checked_belief(belief)?;
        self.choice_pending = true;
        Ok(())
    }

    /// The index of the ranking being followed.
    pub fn active_ranking(&self) -> usize {
        self.active
    }
}

fn checked_sample_share(sample_share: f64) -> Result<f64, BeliefError> {
    if (0.0..=1.0).contains(&sample_share) {
        Ok(sample_share)
    } else {
        Err(BeliefError::SampleShare(sample_share))
    }
}

fn checked_belief(belief: [f64; 6]) -> Result<[f64; 6], BeliefError> {
    let valid =
        belief.iter().all(|p| p.is_finite() && *p >= 0.0) && belief.iter().sum::<f64>() > 0.0;
    if valid { Ok(belief) } else { Err(BeliefError::NotADistribution(belief)) }
}

/// A ranking sampled from `belief` for `sample_share` of the choices, else the most
/// probable one (ties broken at random).
fn choose_ranking(belief: &[f64; 6], sample_share: f64, rng: &mut ChaCha8Rng) -> usize {
    if rng.random_bool(sample_share) {
        if let Ok(weights) = WeightedIndex::new(belief) {
            return weights.sample(rng);
        }
    }
    let best = belief.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let tied: Vec<usize> = (0..6).filter(|&i| belief[i] >= best).collect();
    tied[rng.random_range(0..tied.len())]
}

impl Agent for BeliefDrivenAgent {
    fn act(&mut self, field: &Field) -> Action {
        if self.choice_pending {
            self.active = choose_ranking(&self.belief, self.sample_share, &mut self.rng);
            self.choice_pending = false;
        }
        self.planners[self.active].act(field)
    }

    fn observe(&mut self, outcome: &StepOutcome) {
        self.choice_pending |= outcome.taken.is_some();
    }
}

/// The authors' online agent (INFERENCE.md), kept for comparison with
/// [`BeliefDrivenAgent`]: six [`Planner::authors_online`] planners, one per ranking; the
/// ranking is re-chosen only when the active planner's change flag is set (its first
/// step, a pickup, a respawn), from the belief as it stands then, so a new belief waits
/// for the next such step. When every action is impassable it drives at random, as
/// their planner's random fallback did.
#[derive(Debug, Clone)]
pub struct AuthorsOnlineAgent {
    planners: [Planner; 6],
    belief: [f64; 6],
    sample_share: f64,
    active: usize,
    rng: ChaCha8Rng,
}

impl AuthorsOnlineAgent {
    /// Starts from a uniform belief.
    pub fn new(sample_share: f64, rng: ChaCha8Rng) -> Result<Self, BeliefError> {
        Ok(Self {
            planners: RewardMapping::RANKINGS.map(Planner::authors_online),
            belief: [1.0 / 6.0; 6],
            sample_share: checked_sample_share(sample_share)?,
            active: 0,
            rng,
        })
    }

    /// Replaces the belief; the ranking stays until the next change flag.
    pub fn set_belief(&mut self, belief: [f64; 6]) -> Result<(), BeliefError> {
        self.belief = checked_belief(belief)?;
        Ok(())
    }

    /// The index of the ranking being followed.
    pub fn active_ranking(&self) -> usize {
        self.active
    }
}

impl Agent for AuthorsOnlineAgent {
    fn act(&mut self, field: &Field) -> Action {
        if self.planners[self.active].is_stale(field) {
            self.active = choose_ranking(&self.belief, self.sample_share, &mut self.rng);
        }
        let q = self.planners[self.active].action_values(field);
        if q.iter().all(|&value| value == f64::NEG_INFINITY) {
            Action::ALL[self.rng.random_range(0..3)]
        } else {
            greedy(q)
        }
    }
}

/// A person at the keyboard: arrow keys name the direction wanted; without a key the
/// bus keeps its heading, and it cannot reverse.
#[derive(Debug, Clone, Default)]
pub struct KeyboardDriver {
    wanted: Option<Heading>,
}

impl KeyboardDriver {
    /// Records the direction of the last arrow key pressed before the next step.
    pub fn steer(&mut self, heading: Heading) {
        self.wanted = Some(heading);
    }
}

impl Agent for KeyboardDriver {
    fn act(&mut self, field: &Field) -> Action {
        let heading = field.bus().heading;
        self.wanted.take().map_or(Action::Keep, |wanted| Action::towards(heading, wanted))
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::robotaxi::field::{Bus, ObjectKind, Point};

    fn rng(seed: u64) -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(seed)
    }

    fn outcome(taken: Option<ObjectKind>) -> StepOutcome {
        StepOutcome {
            action: Action::Keep,
            reward: 0,
            taken,
            spawned: vec![],
            punched: None,
            done: false,
        }
    }

    #[test]
    fn mixed_agent_switches_to_another_policy_one_step_in_ten_pickups_or_not() {
        let field = Field::new(Bus { head: Point::new(3, 3), heading: Heading::North });
        let mut agent = MixedAgent::new(rng(3));
        // Until each planner it lands on has acted, the mixer moves on at once.
        for _ in 0..3 {
            agent.act(&field);
        }
        let mut changes = 0;
        for step in 0..4000 {
            let before = agent.policy();
            if step % 2 == 0 {
                agent.observe(&outcome(Some(ObjectKind::Passenger)));
            }
            agent.act(&field);
            changes += usize::from(agent.policy() != before);
        }
        // Binomial(4000, 0.1): mean 400, standard deviation 19.
        assert!((changes as f64 - 400.0).abs() < 80.0, "{changes} changes in 4000 steps");
    }

    #[test]
    fn an_idle_planner_replans_when_it_acts_again() {
        let mut field = Field::new(Bus { head: Point::new(3, 4), heading: Heading::North });
        field.set_object(Point::new(1, 1), Some(ObjectKind::Passenger));
        let mut agent = MixedAgent::new(rng(1));
        agent.act_as(0, &field);
        assert!(agent.planners()[0].last_sweeps() > 0);
        agent.act_as(0, &field);
        assert_eq!(agent.planners()[0].last_sweeps(), 0);
        field.set_bus(Bus { head: Point::new(3, 2), heading: Heading::North });
        agent.act_as(0, &field);
        assert!(agent.planners()[0].last_sweeps() > 0, "its old head cell is empty now");
    }

    #[test]
    fn belief_agent_follows_a_certain_belief() {
        let mut field = Field::new(Bus { head: Point::new(3, 4), heading: Heading::North });
        field.set_object(Point::new(1, 4), Some(ObjectKind::Roadblock));
        field.set_object(Point::new(6, 4), Some(ObjectKind::Passenger));
        let mut agent = BeliefDrivenAgent::new(REFERENCE_SAMPLE_SHARE, rng(1)).unwrap();
        agent.set_belief([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]).unwrap();
        assert_eq!(agent.act(&field), Action::Left);
        assert_eq!(agent.active_ranking(), 2);
        agent.set_belief([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
        assert_eq!(agent.act(&field), Action::Right);
    }

    #[test]
    fn belief_agent_without_sampling_takes_the_map_ranking() {
        let field = Field::new(Bus { head: Point::new(3, 4), heading: Heading::North });
        let mut agent = BeliefDrivenAgent::new(0.0, rng(2)).unwrap();
        agent.set_belief([0.1, 0.1, 0.1, 0.5, 0.1, 0.1]).unwrap();
        agent.act(&field);
        assert_eq!(agent.active_ranking(), 3);
    }

    #[test]
    fn the_authors_agent_rechooses_only_on_its_change_flag() {
        let mut field = Field::new(Bus { head: Point::new(3, 4), heading: Heading::North });
        field.set_object(Point::new(3, 3), Some(ObjectKind::Passenger));
        field.set_object(Point::new(1, 1), Some(ObjectKind::ParkedCar));
        let mut agent = AuthorsOnlineAgent::new(0.0, rng(4)).unwrap();
        agent.set_belief([0.0, 0.0, 0.0, 0.0, 1.0, 0.0]).unwrap();
        agent.act(&field);
        assert_eq!(agent.active_ranking(), 4, "step 1 sets the flag");
        agent.set_belief([0.0, 0.0, 0.0, 1.0, 0.0, 0.0]).unwrap();
        let mut moved = field.clone();
        moved.set_bus(Bus { head: Point::new(2, 4), heading: Heading::West });
        agent.act(&moved);
        assert_eq!(agent.active_ranking(), 4, "a new belief alone changes nothing");
        let mut taken = moved.clone();
        taken.set_bus(Bus { head: Point::new(1, 4), heading: Heading::West });
        taken.set_object(Point::new(1, 4), None);
        moved.set_object(Point::new(1, 4), Some(ObjectKind::Roadblock));
        agent.act(&moved);
        assert_eq!(agent.active_ranking(), 3, "a respawn sets the flag");
        agent.set_belief([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
        agent.act(&taken);
        assert_eq!(agent.active_ranking(), 1, "so does a pickup");
    }

    #[test]
    fn bad_beliefs_are_refused() {
        let mut agent = BeliefDrivenAgent::new(0.5, rng(2)).unwrap();
        assert!(agent.set_belief([f64::NAN, 0.0, 0.0, 0.0, 0.0, 1.0]).is_err());
        assert!(agent.set_belief([0.0; 6]).is_err());
        assert!(BeliefDrivenAgent::new(1.5, rng(2)).is_err());
    }

    #[test]
    fn keyboard_driver_turns_towards_the_arrow_once() {
        let field = Field::new(Bus { head: Point::new(3, 4), heading: Heading::North });
        let mut driver = KeyboardDriver::default();
        driver.steer(Heading::East);
        assert_eq!(driver.act(&field), Action::Right);
        assert_eq!(driver.act(&field), Action::Keep);
        driver.steer(Heading::South);
        assert_eq!(driver.act(&field), Action::Keep);
    }
}
