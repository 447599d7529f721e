//! Value iteration on the static map: the pseudo-optimal policies of the study agent.
//!
//! States are interior cell x heading (144). Objects are treated as permanent, so the
//! reward of entering a cell is its object's value under the planner's mapping.

use std::sync::LazyLock;

use serde::{Deserialize, Serialize};

use super::dynamics::{Action, resolve_move};
use super::field::{Bus, Cell, Field, Heading, INTERIOR_CELLS, ObjectKind, ObjectMap, Point, SIDE};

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

/// What entering a cell is worth to a planner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Valuation {
    /// The object's value under the mapping, 0 for an empty cell (the study agent's).
    ObjectValues,
    /// The authors' online planners (INFERENCE.md): the mapping's best object 60, its
    /// worst -50, any other cell -1 (the step's cost); its middle object is worth -10, a
    /// wall's value, which their value iteration makes impassable (-inf).
    AuthorsOnline,
}

/// The authors' online planners' values of the mapping's best and worst objects and of
/// a step onto any other cell.
const AUTHORS_BEST: f64 = 60.0;
const AUTHORS_WORST: f64 = -50.0;
const AUTHORS_STEP: f64 = -1.0;

/// What entering each interior cell pays under `mapping` valued as `valuation`.
fn cell_rewards(
    objects: &ObjectMap,
    mapping: RewardMapping,
    valuation: Valuation,
) -> [f64; INTERIOR_CELLS] {
    let best = mapping.favourite();
    let worst = ObjectKind::ALL.into_iter().min_by_key(|&kind| mapping.value(kind));
    objects.map(|object| match (valuation, object) {
        (Valuation::ObjectValues, object) => {
            object.map_or(0.0, |kind| f64::from(mapping.value(kind)))
        }
        (Valuation::AuthorsOnline, None) => AUTHORS_STEP,
        (Valuation::AuthorsOnline, Some(kind)) if kind == best => AUTHORS_BEST,
        (Valuation::AuthorsOnline, Some(kind)) if Some(kind) == worst => AUTHORS_WORST,
        (Valuation::AuthorsOnline, Some(_)) => f64::NEG_INFINITY,
    })
}

fn q_value(rewards: &[f64; INTERIOR_CELLS], values: &[f64; STATES], next: usize) -> f64 {
    rewards[next / 4] + DISCOUNT * values[next]
}

/// When a planner solves again (always warm-started from its current values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Replanning {
    /// Whenever the objects differ from those of the last solve.
    OnObjectChange,
    /// As the authors' study agent: when a cell other than the bus's differs from the
    /// field the planner last acted on (ignoring the cell now under the head and any
    /// cell that is bus body in either field), so never because of a pickup, but after
    /// a respawn or when the planner acts again after sitting idle.
    AsTheStudyAgent,
    /// As the authors' online agent: as the study agent, and also when the bus has just
    /// taken an object (the cell under its head held one in the field last acted on).
    AsTheOnlineAgent,
}

/// One pseudo-optimal policy: value iteration for a mapping, re-solved (warm-started)
/// when [`Replanning`] says so.
#[derive(Debug, Clone)]
pub struct Planner {
    mapping: RewardMapping,
    replanning: Replanning,
    valuation: Valuation,
    values: Box<[f64; STATES]>,
    /// The objects of the last solve, or the field last acted on ([`Replanning`]).
    last_seen: Option<Field>,
    last_sweeps: usize,
}

/// Whether `now` differs from `before` anywhere but under the bus, as the study agent
/// compared its observations.
fn changed_beside_the_bus(before: &Field, now: &Field) -> bool {
    let (old, new) = (before.grid(), now.grid());
    let head = now.bus().head;
    let body = Cell::BusBody.code();
    old.iter().flatten().zip(new.iter().flatten()).enumerate().any(|(index, (&was, &is))| {
        let under_head = index == (head.y * SIDE + head.x) as usize;
        !under_head && was != body && is != body && was != is
    })
}

impl Planner {
    /// A planner that re-solves when the objects change.
    pub fn new(mapping: RewardMapping) -> Self {
        Self::with_replanning(mapping, Replanning::OnObjectChange)
    }

    pub fn with_replanning(mapping: RewardMapping, replanning: Replanning) -> Self {
        Self {
            mapping,
            replanning,
            valuation: Valuation::ObjectValues,
            values: Box::new([0.0; STATES]),
            last_seen: None,
            last_sweeps: 0,
        }
    }

    /// A planner of the authors' online agent: [`Valuation::AuthorsOnline`], re-solving
    /// [`Replanning::AsTheOnlineAgent`].
    pub fn authors_online(mapping: RewardMapping) -> Self {
        Self {
            valuation: Valuation::AuthorsOnline,
            ..Self::with_replanning(mapping, Replanning::AsTheOnlineAgent)
        }
    }

    pub fn mapping(&self) -> RewardMapping {
        self.mapping
    }

    /// Sweeps the last solve needed (0 when nothing asked for one).
    pub fn last_sweeps(&self) -> usize {
        self.last_sweeps
    }

    /// The state values (index: interior cell * 4 + heading).
    pub fn values(&self) -> &[f64; STATES] {
        &self.values
    }

    /// Whether the planner has seen a field yet.
    pub fn has_acted(&self) -> bool {
        self.last_seen.is_some()
    }

    /// Whether [`Replanning`] asks for a solve on `field` (the authors' change flag).
    pub fn is_stale(&self, field: &Field) -> bool {
        self.last_seen.as_ref().is_none_or(|seen| match self.replanning {
            Replanning::OnObjectChange => seen.objects() != field.objects(),
            Replanning::AsTheStudyAgent => changed_beside_the_bus(seen, field),
            Replanning::AsTheOnlineAgent => {
                seen.object_at(field.bus().head).is_some() || changed_beside_the_bus(seen, field)
            }
        })
    }

    /// Solves for the field's objects if [`Replanning`] asks for it.
    pub fn update(&mut self, field: &Field) {
        let stale = self.is_stale(field);
        self.last_sweeps = if stale { self.solve(field.objects()) } else { 0 };
        if stale || self.replanning != Replanning::OnObjectChange {
            self.last_seen = Some(field.clone());
        }
    }

    /// Runs value iteration from the current values; returns the sweeps it took.
    ///
    /// Values are updated in place, row by row and N, E, S, W within a cell, as the
    /// reference agent does; the order matters only through where iteration stops.
    /// States on an impassable cell are worth -inf and do not count as changes.
    pub fn solve(&mut self, objects: &ObjectMap) -> usize {
        let rewards = cell_rewards(objects, self.mapping, self.valuation);
        let mut sweeps = 0;
        loop {
            sweeps += 1;
            let mut largest_change: f64 = 0.0;
            for state in 0..STATES {
                if rewards[state / 4] == f64::NEG_INFINITY {
                    self.values[state] = f64::NEG_INFINITY;
                    continue;
                }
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
        let rewards = cell_rewards(field.objects(), self.mapping, self.valuation);
        let state = state_index(field.bus()).unwrap_or_default();
        NEXT_STATE[state].map(|next| q_value(&rewards, &self.values, next))
    }

    /// The greedy action; ties go to keep, then left, then right.
    pub fn act(&mut self, field: &Field) -> Action {
        greedy(self.action_values(field))
    }
}

/// The action with the highest Q value; ties go to keep, then left, then right.
pub fn greedy(q: [f64; 3]) -> Action {
    let mut best = Action::Keep;
    for action in [Action::Left, Action::Right] {
        if q[action.index()] > q[best.index()] {
            best = action;
        }
    }
    best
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
    fn the_study_agents_planner_ignores_pickups_but_not_respawns() {
        let bus = Bus { head: Point::new(3, 4), heading: Heading::North };
        let mut field = field_with(bus, &[(3, 3, ObjectKind::Passenger)]);
        let mut planner =
            Planner::with_replanning(RewardMapping::PSEUDO_OPTIMAL[0], Replanning::AsTheStudyAgent);
        planner.update(&field);
        assert!(planner.last_sweeps() > 0);
        // The bus takes the passenger: the only change is under its head.
        field.set_bus(Bus { head: Point::new(3, 3), heading: Heading::North });
        field.set_object(Point::new(3, 3), None);
        planner.update(&field);
        assert_eq!(planner.last_sweeps(), 0, "a pickup is no reason to re-solve");
        field.set_bus(Bus { head: Point::new(3, 2), heading: Heading::North });
        planner.update(&field);
        assert_eq!(planner.last_sweeps(), 0, "the cells the bus left are body or were head");
        field.set_object(Point::new(6, 6), Some(ObjectKind::Passenger));
        planner.update(&field);
        assert!(planner.last_sweeps() > 0, "a respawn is");
    }

    fn impassable(value: f64) -> bool {
        value.is_infinite() && value.is_sign_negative()
    }

    #[test]
    fn the_authors_online_planner_never_enters_its_middle_ranked_object() {
        // Ranking 0 puts the roadblock in the middle: impassable; ranking 1 makes it the
        // worst object: merely costly.
        let bus = Bus { head: Point::new(3, 4), heading: Heading::North };
        let field =
            field_with(bus, &[(3, 3, ObjectKind::Roadblock), (3, 1, ObjectKind::Passenger)]);
        let mut middle = Planner::authors_online(RewardMapping::RANKINGS[0]);
        let q = middle.action_values(&field);
        assert!(impassable(q[Action::Keep.index()]));
        assert!(q[Action::Left.index()].is_finite() && q[Action::Right.index()].is_finite());
        let inside = state_index(Bus { head: Point::new(3, 3), heading: Heading::North });
        assert!(impassable(middle.values()[inside.unwrap()]));
        let mut worst = Planner::authors_online(RewardMapping::RANKINGS[1]);
        assert!(worst.action_values(&field)[Action::Keep.index()].is_finite());
    }

    #[test]
    fn the_authors_online_planner_matches_the_reference_value_iteration() {
        // The reference's planner (study_agent.py, Planner) with the online agent's values,
        // {EMPTY: -1, GOOD: 60, BAD: -10, LAVA: -50, HEAD: -1, BODY: -1, WALL: -10}, on
        // its level with HEAD at row 3 column 4 heading north (BODY below), BAD at row 2
        // column 4, GOOD at row 1 column 2, LAVA at row 5 column 6: `act` solves in 71
        // sweeps, q_values() = [-inf, 261.78657015135286, 234.31237956159595].
        let bus = Bus { head: Point::new(4, 3), heading: Heading::North };
        let field = field_with(
            bus,
            &[
                (4, 2, ObjectKind::Roadblock),
                (2, 1, ObjectKind::Passenger),
                (6, 5, ObjectKind::ParkedCar),
            ],
        );
        let mut planner = Planner::authors_online(RewardMapping::RANKINGS[0]);
        let q = planner.action_values(&field);
        assert_eq!(planner.last_sweeps(), 71);
        assert!(impassable(q[0]));
        assert!((q[1] - 261.786_570_151_352_86).abs() < 1e-9, "{q:?}");
        assert!((q[2] - 234.312_379_561_595_95).abs() < 1e-9, "{q:?}");
    }

    #[test]
    fn the_authors_online_planner_is_stale_after_a_pickup() {
        let bus = Bus { head: Point::new(3, 4), heading: Heading::North };
        let mut field =
            field_with(bus, &[(3, 3, ObjectKind::Passenger), (1, 1, ObjectKind::ParkedCar)]);
        let mut planner = Planner::authors_online(RewardMapping::RANKINGS[0]);
        assert!(planner.is_stale(&field), "it has not acted yet");
        planner.update(&field);
        field.set_bus(Bus { head: Point::new(3, 3), heading: Heading::North });
        field.set_object(Point::new(3, 3), None);
        assert!(planner.is_stale(&field), "the bus took the passenger");
        planner.update(&field);
        assert!(planner.last_sweeps() > 0);
        field.set_bus(Bus { head: Point::new(3, 2), heading: Heading::North });
        assert!(!planner.is_stale(&field), "only the bus moved");
        let study =
            Planner::with_replanning(RewardMapping::RANKINGS[0], Replanning::AsTheStudyAgent);
        assert!(study.is_stale(&field), "a planner that never acted");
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
