//! Value iteration on the static map: the pseudo-optimal policies of the study agent.
//!
//! States are interior cell x heading (144). Objects are treated as permanent, so the
//! reward of entering a cell is its object's value under the planner's mapping.

use std::sync::LazyLock;

use serde::{Deserialize, Serialize};

use super::dynamics::{Action, resolve_move};
use super::field::{Bus, Field, Heading, INTERIOR_CELLS, ObjectKind, ObjectMap, Point};

/// States of the static map.
pub const STATES: usize = INTERIOR_CELLS * 4;
/// The study's discount.
pub const DISCOUNT: f64 = 0.95;
/// Iteration stops once the largest change is below this.
pub const TOLERANCE: f64 = 0.05;

/// A value for each object type: a reward function the planner optimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct RewardMapping {
    pub passenger: i32,
    pub roadblock: i32,
    pub parked_car: i32,
}

impl RewardMapping {
    /// Every ranking of the three types onto -5, -1, +6, the true one first; index 1 is
    /// the second best (passenger first, negatives swapped) and index 5 the reverse of
    /// the truth.
    pub const RANKINGS: [Self; 6] = [
        Self::new(6, -1, -5),
        Self::new(6, -5, -1),
        Self::new(-1, 6, -5),
        Self::new(-5, 6, -1),
        Self::new(-1, -5, 6),
        Self::new(-5, -1, 6),
    ];

    /// The study agent's three pseudo-optimal mappings: go for passenger, roadblock,
    /// parked car (the `Agent:` numbers of the recordings).
    pub const PSEUDO_OPTIMAL: [Self; 3] = [Self::RANKINGS[0], Self::RANKINGS[2], Self::RANKINGS[4]];

    pub const fn new(passenger: i32, roadblock: i32, parked_car: i32) -> Self {
        Self { passenger, roadblock, parked_car }
    }

    pub const fn value(self, kind: ObjectKind) -> i32 {
        match kind {
            ObjectKind::Passenger => self.passenger,
            ObjectKind::Roadblock => self.roadblock,
            ObjectKind::ParkedCar => self.parked_car,
        }
    }

    /// The object type this mapping values most.
    pub fn favourite(self) -> ObjectKind {
        ObjectKind::ALL
            .into_iter()
            .max_by_key(|&kind| self.value(kind))
            .unwrap_or(ObjectKind::Passenger)
    }
}

fn state_index(bus: Bus) -> Option<usize> {
    bus.head.interior_index().map(|cell| cell * 4 + bus.heading.index())
}

fn state_bus(state: usize) -> Bus {
    Bus { head: Point::from_interior_index(state / 4), heading: Heading::ALL[state % 4] }
}

/// The state each (state, action) leads to; the same for every object layout.
static NEXT_STATE: LazyLock<[[usize; 3]; STATES]> = LazyLock::new(|| {
    std::array::from_fn(|state| {
        let bus = state_bus(state);
        Action::ALL.map(|action| {
            let heading = resolve_move(bus, action).heading;
            let head = bus.head.step(heading);
            state_index(Bus { head, heading }).unwrap_or(state)
        })
    })
});

/// What entering each interior cell pays under `mapping`.
fn cell_rewards(objects: &ObjectMap, mapping: RewardMapping) -> [f64; INTERIOR_CELLS] {
    objects.map(|object| object.map_or(0.0, |kind| f64::from(mapping.value(kind))))
}

fn q_value(rewards: &[f64; INTERIOR_CELLS], values: &[f64; STATES], next: usize) -> f64 {
    rewards[next / 4] + DISCOUNT * values[next]
}

/// One pseudo-optimal policy: value iteration for a mapping, re-solved (warm-started)
/// whenever the objects on the field change.
#[derive(Debug, Clone)]
pub struct Planner {
    mapping: RewardMapping,
    values: Box<[f64; STATES]>,
    solved_for: Option<ObjectMap>,
    last_sweeps: usize,
}

impl Planner {
    pub fn new(mapping: RewardMapping) -> Self {
        Self { mapping, values: Box::new([0.0; STATES]), solved_for: None, last_sweeps: 0 }
    }

    pub fn mapping(&self) -> RewardMapping {
        self.mapping
    }

    /// Sweeps the last solve needed (0 when the layout had not changed).
    pub fn last_sweeps(&self) -> usize {
        self.last_sweeps
    }

    /// The state values (index: interior cell * 4 + heading).
    pub fn values(&self) -> &[f64; STATES] {
        &self.values
    }

    /// Solves for the field's objects unless they are those of the last solve.
    pub fn update(&mut self, field: &Field) {
        if self.solved_for.as_ref() == Some(field.objects()) {
            self.last_sweeps = 0;
            return;
        }
        self.last_sweeps = self.solve(field.objects());
        self.solved_for = Some(*field.objects());
    }

    /// Runs value iteration from the current values; returns the sweeps it took.
    ///
    /// Values are updated in place, row by row and N, E, S, W within a cell, as the
    /// reference agent does; the order matters only through where iteration stops.
    pub fn solve(&mut self, objects: &ObjectMap) -> usize {
        let rewards = cell_rewards(objects, self.mapping);
        let mut sweeps = 0;
        loop {
            sweeps += 1;
            let mut largest_change: f64 = 0.0;
            for state in 0..STATES {
                let best = NEXT_STATE[state]
                    .map(|next| q_value(&rewards, &self.values, next))
                    .into_iter()
                    .fold(f64::NEG_INFINITY, f64::max);
                largest_change = largest_change.max((best - self.values[state]).abs());
                self.values[state] = best;
            }
            if largest_change < TOLERANCE {
                return sweeps;
            }
        }
    }

    /// Q values of the three actions from the bus's state, after updating for `field`.
    pub fn action_values(&mut self, field: &Field) -> [f64; 3] {
        self.update(field);
        let rewards = cell_rewards(field.objects(), self.mapping);
        let state = state_index(field.bus()).unwrap_or_default();
        NEXT_STATE[state].map(|next| q_value(&rewards, &self.values, next))
    }

    /// The greedy action; ties go to keep, then left, then right.
    pub fn act(&mut self, field: &Field) -> Action {
        let q = self.action_values(field);
        let mut best = Action::Keep;
        for action in [Action::Left, Action::Right] {
            if q[action.index()] > q[best.index()] {
                best = action;
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_with(bus: Bus, objects: &[(i32, i32, ObjectKind)]) -> Field {
        let mut field = Field::new(bus);
        for &(x, y, kind) in objects {
            field.set_object(Point::new(x, y), Some(kind));
        }
        field
    }

    #[test]
    fn heads_for_the_object_it_values() {
        let bus = Bus { head: Point::new(3, 4), heading: Heading::North };
        let field =
            field_with(bus, &[(1, 4, ObjectKind::Passenger), (6, 4, ObjectKind::ParkedCar)]);
        let mut passenger = Planner::new(RewardMapping::PSEUDO_OPTIMAL[0]);
        assert_eq!(passenger.act(&field), Action::Left);
        let mut parked_car = Planner::new(RewardMapping::PSEUDO_OPTIMAL[2]);
        assert_eq!(parked_car.act(&field), Action::Right);
    }

    #[test]
    fn avoids_what_it_fears() {
        let bus = Bus { head: Point::new(3, 4), heading: Heading::North };
        let field =
            field_with(bus, &[(3, 3, ObjectKind::ParkedCar), (1, 1, ObjectKind::Passenger)]);
        let mut planner = Planner::new(RewardMapping::PSEUDO_OPTIMAL[0]);
        assert_ne!(planner.act(&field), Action::Keep);
    }

    #[test]
    fn ties_keep_the_heading() {
        let bus = Bus { head: Point::new(3, 4), heading: Heading::North };
        let mut planner = Planner::new(RewardMapping::PSEUDO_OPTIMAL[0]);
        assert_eq!(planner.act(&Field::new(bus)), Action::Keep);
    }

    #[test]
    fn resolves_only_when_objects_change_and_warm_starts() {
        let bus = Bus { head: Point::new(3, 4), heading: Heading::North };
        let mut field = field_with(bus, &[(1, 1, ObjectKind::Passenger)]);
        let mut planner = Planner::new(RewardMapping::PSEUDO_OPTIMAL[0]);
        planner.update(&field);
        let cold = planner.last_sweeps();
        assert!(cold > 10, "a cold solve takes many sweeps, took {cold}");
        field.set_bus(Bus { head: Point::new(3, 3), heading: Heading::North });
        planner.update(&field);
        assert_eq!(planner.last_sweeps(), 0);
        field.set_object(Point::new(6, 6), Some(ObjectKind::Roadblock));
        planner.update(&field);
        assert!(planner.last_sweeps() < cold);
    }

    #[test]
    fn favourites_follow_the_mapping() {
        let favourites = RewardMapping::PSEUDO_OPTIMAL.map(RewardMapping::favourite);
        assert_eq!(
            favourites,
            [ObjectKind::Passenger, ObjectKind::Roadblock, ObjectKind::ParkedCar]
        );
    }
}
