//! The agents that drive the bus: the study's pseudo-optimal and mixed agents, the
//! belief-driven agent of online learning, a random baseline and a keyboard driver.

use rand::Rng;
use rand::distr::{Distribution, weighted::WeightedIndex};
use rand_chacha::ChaCha8Rng;

use super::dynamics::{Action, StepOutcome};
use super::field::{Field, Heading};
use super::planner::{Planner, RewardMapping};

/// Chance per step that the study agent re-picks its policy mid-course.
pub const REPICK_PROBABILITY: f64 = 0.1;
/// Share of the belief-driven agent's choices that sample the belief (the reference's).
pub const REFERENCE_SAMPLE_SHARE: f64 = 0.8;

/// Something that drives the bus.
pub trait Agent {
    /// Chooses the action for the next step on `field`.
    fn act(&mut self, field: &Field) -> Action;

    /// Learns what the step did; pickups make the study agents re-plan.
    fn observe(&mut self, _outcome: &StepOutcome) {}

    /// The active pseudo-optimal policy (the legacy `Agent:` number), if the agent has one.
    fn policy(&self) -> Option<u8> {
        None
    }
}

impl<T: Agent + ?Sized> Agent for Box<T> {
    fn act(&mut self, field: &Field) -> Action {
        (**self).act(field)
    }

    fn observe(&mut self, outcome: &StepOutcome) {
        (**self).observe(outcome);
    }

    fn policy(&self) -> Option<u8> {
        (**self).policy()
    }
}

/// Always follows one pseudo-optimal policy.
#[derive(Debug, Clone)]
pub struct PseudoOptimalAgent {
    index: u8,
    planner: Planner,
}

impl PseudoOptimalAgent {
    /// `index` 0, 1, 2: go for passenger, roadblock, parked car.
    pub fn new(index: u8) -> Self {
        let mapping = RewardMapping::PSEUDO_OPTIMAL[usize::from(index.min(2))];
        Self { index: index.min(2), planner: Planner::new(mapping) }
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

/// The user study's agent: one of the three pseudo-optimal policies, picked uniformly
/// at the start and after every pickup, and again with probability 0.1 at other steps.
#[derive(Debug, Clone)]
pub struct MixedAgent {
    planners: [Planner; 3],
    active: usize,
    pickup_pending: bool,
    rng: ChaCha8Rng,
}

impl MixedAgent {
    /// Picks the first policy at once, so the initial field's record can name it.
    pub fn new(mut rng: ChaCha8Rng) -> Self {
        let active = rng.random_range(0..3);
        let planners = RewardMapping::PSEUDO_OPTIMAL.map(Planner::new);
        Self { planners, active, pickup_pending: false, rng }
    }

    /// The agent as it stands mid-episode: following policy `active` (0, 1, 2), a re-pick
    /// due before its next action if it has just picked something up, drawing from
    /// `rng`. The planners are copied, values and all, so nothing is solved again.
    pub fn resumed(&self, active: u8, pickup_pending: bool, rng: ChaCha8Rng) -> Self {
        let active = usize::from(active.min(2));
        Self { planners: self.planners.clone(), active, pickup_pending, rng }
    }

    /// The greedy action of each pseudo-optimal policy on `field`, in policy order.
    pub fn policy_actions(&mut self, field: &Field) -> [Action; 3] {
        [0, 1, 2].map(|i| self.planners[i].act(field))
    }
}

impl Agent for MixedAgent {
    fn act(&mut self, field: &Field) -> Action {
        let repick = self.rng.random_bool(REPICK_PROBABILITY);
        if self.pickup_pending || repick {
            self.active = self.rng.random_range(0..3);
            self.pickup_pending = false;
        }
        self.planners[self.active].act(field)
    }

    fn observe(&mut self, outcome: &StepOutcome) {
        self.pickup_pending |= outcome.taken.is_some();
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
        if !(0.0..=1.0).contains(&sample_share) {
            return Err(BeliefError::SampleShare(sample_share));
        }
        Ok(Self {
            planners: RewardMapping::RANKINGS.map(Planner::new),
            belief: [1.0 / 6.0; 6],
            sample_share,
            active: 0,
            choice_pending: true,
            rng,
        })
    }

    /// Replaces the belief (probabilities over [`RewardMapping::RANKINGS`]); the agent
    /// re-chooses its ranking before its next action.
    pub fn set_belief(&mut self, belief: [f64; 6]) -> Result<(), BeliefError> {
        let valid =
            belief.iter().all(|p| p.is_finite() && *p >= 0.0) && belief.iter().sum::<f64>() > 0.0;
        if !valid {
            return Err(BeliefError::NotADistribution(belief));
        }
        self.belief = belief;
        self.choice_pending = true;
        Ok(())
    }

    /// The index of the ranking being followed.
    pub fn active_ranking(&self) -> usize {
        self.active
    }

    fn choose(&mut self) -> usize {
        if self.rng.random_bool(self.sample_share) {
            if let Ok(weights) = WeightedIndex::new(self.belief) {
                return weights.sample(&mut self.rng);
            }
        }
        let best = self.belief.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let tied: Vec<usize> = (0..6).filter(|&i| self.belief[i] >= best).collect();
        tied[self.rng.random_range(0..tied.len())]
    }
}

impl Agent for BeliefDrivenAgent {
    fn act(&mut self, field: &Field) -> Action {
        if self.choice_pending {
            self.active = self.choose();
            self.choice_pending = false;
        }
        self.planners[self.active].act(field)
    }

    fn observe(&mut self, outcome: &StepOutcome) {
        self.choice_pending |= outcome.taken.is_some();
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
    fn mixed_agent_repicks_after_pickups_and_rarely_otherwise() {
        let field = Field::new(Bus { head: Point::new(3, 3), heading: Heading::North });
        let mut agent = MixedAgent::new(rng(3));
        let mut changes_without_pickup = 0;
        for _ in 0..2000 {
            let before = agent.policy();
            agent.act(&field);
            changes_without_pickup += usize::from(agent.policy() != before);
        }
        // A re-pick happens with p = 0.1 and lands on a new policy 2/3 of the time.
        let expected = 2000.0 * 0.1 * 2.0 / 3.0;
        assert!(
            (changes_without_pickup as f64 - expected).abs() < 40.0,
            "{changes_without_pickup}"
        );
        let mut forced = 0;
        for _ in 0..300 {
            let before = agent.policy();
            agent.observe(&outcome(Some(ObjectKind::Passenger)));
            agent.act(&field);
            forced += usize::from(agent.policy() != before);
        }
        assert!(forced > 180, "after pickups the policy changes 2/3 of the time, got {forced}/300");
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
