//! One Robotaxi step: the wall rule, respawning, the move and its reward.

use rand::Rng;
use rand::seq::IteratorRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::field::{Bus, Field, Heading, OBJECTS_PER_KIND, ObjectKind, Point, SIDE};
use super::python::{CellSet, SharedPyRandom};

/// Steps an object type must be missing before one reappears.
pub const RESPAWN_DELAY: u32 = 3;

/// What the agent chooses, relative to its current heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    Keep = 0,
    Left = 1,
    Right = 2,
}

impl Action {
    /// In tie-breaking order: keep, then left, then right.
    pub const ALL: [Self; 3] = [Self::Keep, Self::Left, Self::Right];

    pub const fn index(self) -> usize {
        self as usize
    }

    /// The direction this action asks for from `heading`.
    pub const fn direction(self, heading: Heading) -> Heading {
        match self {
            Self::Keep => heading,
            Self::Left => heading.left(),
            Self::Right => heading.right(),
        }
    }

    /// The action that asks for `wanted` from `heading`; reversing is not an action,
    /// so asking for the opposite direction keeps the heading.
    pub fn towards(heading: Heading, wanted: Heading) -> Self {
        Self::ALL.into_iter().find(|a| a.direction(heading) == wanted).unwrap_or(Self::Keep)
    }
}

/// Where the bus goes after choosing an action, and whether the wall rule fired.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Move {
    pub heading: Heading,
    /// The wall cell the chosen direction ran into, when the wall rule fired.
    pub punched: Option<Point>,
}

/// Applies the wall rule: the bus never stops or reverses.
///
/// `heading` is the bus's current heading (head minus body), so a horizontal heading
/// means the body lies in the head's row.
pub fn resolve_move(bus: Bus, action: Action) -> Move {
    let chosen = action.direction(bus.heading);
    let ahead = bus.head.step(chosen);
    if ahead.is_interior() {
        return Move { heading: chosen, punched: None };
    }
    let open = |h: Heading| bus.head.step(h).is_interior();
    let first_open = |candidates: [Heading; 3]| {
        candidates.into_iter().find(|&h| open(h)).unwrap_or(candidates[2])
    };
    let heading = match (chosen.is_vertical(), bus.heading.is_vertical()) {
        (true, false) => first_open([bus.heading, Heading::South, Heading::North]),
        (false, true) => first_open([bus.heading, Heading::East, Heading::West]),
        (true, true) => {
            let farther = if bus.head.x < 4 { Heading::East } else { Heading::West };
            first_open([farther, farther.opposite(), farther.opposite()])
        }
        (false, false) => {
            let farther = if bus.head.y < 4 { Heading::South } else { Heading::North };
            first_open([farther, farther.opposite(), farther.opposite()])
        }
    };
    Move { heading, punched: Some(ahead) }
}

/// What each object type pays; rewards are configuration, not constants.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RewardConfig {
    pub passenger: i32,
    pub roadblock: i32,
    pub parked_car: i32,
}

impl RewardConfig {
    /// The user study: +6, -1, -5.
    pub const STUDY: Self = Self { passenger: 6, roadblock: -1, parked_car: -5 };
    /// The early pilot: +2, -1, -5.
    pub const PILOT: Self = Self { passenger: 2, roadblock: -1, parked_car: -5 };

    pub const fn reward(self, kind: ObjectKind) -> i32 {
        match kind {
            ObjectKind::Passenger => self.passenger,
            ObjectKind::Roadblock => self.roadblock,
            ObjectKind::ParkedCar => self.parked_car,
        }
    }
}

/// The settings of an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct EpisodeConfig {
    pub steps: u32,
    pub rewards: RewardConfig,
}

impl EpisodeConfig {
    /// The user study: 200 steps at +6/-1/-5.
    pub const STUDY: Self = Self { steps: 200, rewards: RewardConfig::STUDY };
    /// The pilot: 400 steps at +2/-1/-5.
    pub const PILOT: Self = Self { steps: 400, rewards: RewardConfig::PILOT };
}

/// The per-type respawn counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RespawnCounters([u32; 3]);

impl RespawnCounters {
    /// Advances the counters for `field` and returns the kinds due to spawn one object
    /// now, in [`ObjectKind::ALL`] order.
    pub fn advance(&mut self, field: &Field) -> Vec<ObjectKind> {
        let mut due = Vec::new();
        for kind in ObjectKind::ALL {
            let counter = &mut self.0[kind.index()];
            if field.count(kind) < OBJECTS_PER_KIND {
                *counter += 1;
                if *counter >= RESPAWN_DELAY {
                    due.push(kind);
                }
            } else {
                *counter = 0;
            }
        }
        due
    }

    /// The counters an episode has reached after steps from each of `fields` in turn
    /// (the field before each step, the initial field first): they depend only on how
    /// many objects of each type each field held.
    pub fn after<'a>(fields: impl IntoIterator<Item = &'a Field>) -> Self {
        let mut counters = Self::default();
        for field in fields {
            counters.advance(field);
        }
        counters
    }
}

/// What one step did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StepOutcome {
    pub action: Action,
    pub reward: i32,
    /// The object the bus reached, if any.
    pub taken: Option<ObjectKind>,
    pub spawned: Vec<(ObjectKind, Point)>,
    pub punched: Option<Point>,
    /// Whether this was the episode's last step.
    pub done: bool,
}

/// Where objects spawn.
#[derive(Debug, Clone)]
#[expect(
    clippy::large_enum_variant,
    reason = "the large variant is the common one; boxing it would allocate per rollout"
)]
enum Spawner {
    /// A uniformly random empty cell.
    Uniform(ChaCha8Rng),
    /// As the authors' environment chose: `random.choice(list(empty_cells))`, with the
    /// empty cells kept in a CPython 3.6 set.
    AsTheAuthors { random: SharedPyRandom, empty: CellSet },
}

impl Spawner {
    /// Puts one `kind` on an empty cell; none when the field is full.
    fn spawn(&mut self, field: &mut Field, kind: ObjectKind) -> Option<Point> {
        let cell = match self {
            Self::Uniform(rng) => field.empty_cells().choose(rng)?,
            Self::AsTheAuthors { random, empty } => {
                let length = u32::try_from(empty.len()).ok().filter(|&n| n > 0)?;
                let cell = empty.iter().nth(random.with(|r| r.below(length)) as usize)?;
                empty.remove(cell);
                cell
            }
        };
        field.set_object(cell, Some(kind));
        Some(cell)
    }

    /// The bus left `vacated` and entered `entered`, in the order the authors' field
    /// updated its cells.
    fn bus_moved(&mut self, vacated: Point, entered: Point) {
        if let Self::AsTheAuthors { empty, .. } = self {
            empty.insert(vacated);
            empty.remove(entered);
        }
    }
}

/// A running Robotaxi episode.
#[derive(Debug, Clone)]
pub struct Env {
    field: Field,
    counters: RespawnCounters,
    step: u32,
    config: EpisodeConfig,
    spawner: Spawner,
}

impl Env {
    /// Starts an episode: the bus on a random cell with a random heading that keeps its
    /// body inside, then two objects of each type on random empty cells.
    pub fn new(config: EpisodeConfig, mut rng: ChaCha8Rng) -> Self {
        let buses: Vec<Bus> = Point::interior()
            .flat_map(|head| Heading::ALL.map(|heading| Bus { head, heading }))
            .filter(|bus| bus.body().is_interior())
            .collect();
        let bus = buses[rng.random_range(0..buses.len())];
        Self::spawning(Field::new(bus), config, Spawner::Uniform(rng))
    }

    /// Starts an episode as the authors' environment did: it reseeds the shared stream
    /// with `randint(12345, 99999)` drawn from it, puts the bus at (4, 3) heading north,
    /// and spawns the objects (spec ROBOTAXI.md, "Regenerating the study's
    /// 50 episodes").
    pub fn as_the_authors(config: EpisodeConfig, random: SharedPyRandom) -> Self {
        random.with(|r| {
            let seed = r.randint(12_345, 99_999);
            r.seed(u64::from(seed));
        });
        let bus = Bus { head: Point::new(4, 3), heading: Heading::North };
        // The authors' level has the bus's head in place; its body is then drawn over an
        // empty cell.
        let mut empty = CellSet::new(
            (0..SIDE)
                .flat_map(|y| (0..SIDE).map(move |x| Point::new(x, y)))
                .filter(|&p| p.is_interior() && p != bus.head),
        );
        empty.remove(bus.body());
        Self::spawning(Field::new(bus), config, Spawner::AsTheAuthors { random, empty })
    }

    fn spawning(mut field: Field, config: EpisodeConfig, mut spawner: Spawner) -> Self {
        for kind in ObjectKind::ALL {
            for _ in 0..OBJECTS_PER_KIND {
                spawner.spawn(&mut field, kind);
            }
        }
        Self { field, counters: RespawnCounters::default(), step: 0, config, spawner }
    }

    /// Continues from a given field (counters at zero, step 0).
    pub fn from_field(field: Field, config: EpisodeConfig, rng: ChaCha8Rng) -> Self {
        let spawner = Spawner::Uniform(rng);
        Self { field, counters: RespawnCounters::default(), step: 0, config, spawner }
    }

    /// Continues with the respawn counters an episode had reached, so objects reappear
    /// when they would have in it (see [`RespawnCounters::after`]).
    pub fn with_counters(mut self, counters: RespawnCounters) -> Self {
        self.counters = counters;
        self
    }

    pub fn field(&self) -> &Field {
        &self.field
    }

    /// Steps taken so far.
    pub fn step_count(&self) -> u32 {
        self.step
    }

    pub fn config(&self) -> EpisodeConfig {
        self.config
    }

    pub fn is_done(&self) -> bool {
        self.step >= self.config.steps
    }

    /// Takes one step: wall rule, respawn (before the move), move, reward.
    pub fn step(&mut self, action: Action) -> StepOutcome {
        let bus = self.field.bus();
        let mv = resolve_move(bus, action);
        let spawned = self
            .counters
            .advance(&self.field)
            .into_iter()
            .filter_map(|kind| self.spawner.spawn(&mut self.field, kind).map(|p| (kind, p)))
            .collect();
        let head = bus.head.step(mv.heading);
        self.spawner.bus_moved(bus.body(), head);
        self.field.set_bus(Bus { head, heading: mv.heading });
        let taken = self.field.object_at(head);
        self.field.set_object(head, None);
        self.step += 1;
        StepOutcome {
            action,
            reward: taken.map_or(0, |kind| self.config.rewards.reward(kind)),
            taken,
            spawned,
            punched: mv.punched,
            done: self.is_done(),
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    fn bus(x: i32, y: i32, heading: Heading) -> Bus {
        Bus { head: Point::new(x, y), heading }
    }

    #[test]
    fn open_cells_are_driven_into_without_the_wall_rule() {
        let mv = resolve_move(bus(3, 3, Heading::North), Action::Right);
        assert_eq!(mv, Move { heading: Heading::East, punched: None });
    }

    #[test]
    fn wall_rule_cases_from_the_reference_recordings() {
        // Episode 2, step 10: heading east at (6, 6), keep -> the wall at (7, 6); the
        // body is horizontal and head.y >= 4, so the bus goes north.
        let mv = resolve_move(bus(6, 6, Heading::East), Action::Keep);
        assert_eq!(mv, Move { heading: Heading::North, punched: Some(Point::new(7, 6)) });
        // Vertical body at x < 4 running into the top wall goes east (farther side).
        let mv = resolve_move(bus(2, 1, Heading::North), Action::Keep);
        assert_eq!(mv.heading, Heading::East);
        // Turning into a wall with a horizontal body keeps the body's heading.
        let mv = resolve_move(bus(3, 1, Heading::East), Action::Left);
        assert_eq!(mv, Move { heading: Heading::East, punched: Some(Point::new(3, 0)) });
        // ... and at a corner, where that is a wall too, goes south.
        let mv = resolve_move(bus(6, 1, Heading::East), Action::Left);
        assert_eq!(mv.heading, Heading::South);
    }

    #[test]
    fn towards_never_reverses() {
        assert_eq!(Action::towards(Heading::North, Heading::West), Action::Left);
        assert_eq!(Action::towards(Heading::North, Heading::East), Action::Right);
        assert_eq!(Action::towards(Heading::North, Heading::South), Action::Keep);
    }

    #[test]
    fn objects_reappear_three_steps_after_they_are_taken() {
        let mut field = Field::new(bus(3, 4, Heading::North));
        field.set_object(Point::new(3, 3), Some(ObjectKind::Passenger));
        field.set_object(Point::new(6, 6), Some(ObjectKind::Passenger));
        let mut env = Env::from_field(field, EpisodeConfig::STUDY, ChaCha8Rng::seed_from_u64(1));
        let first = env.step(Action::Keep);
        assert_eq!((first.taken, first.reward), (Some(ObjectKind::Passenger), 6));
        let spawned_passengers =
            |o: &StepOutcome| o.spawned.iter().filter(|(k, _)| *k == ObjectKind::Passenger).count();
        let later: Vec<usize> =
            (0..3).map(|_| spawned_passengers(&env.step(Action::Keep))).collect();
        assert_eq!(later, [0, 0, 1]);
        assert_eq!(env.field().count(ObjectKind::Passenger), 2);
    }

    #[test]
    fn same_seed_same_episode() {
        let run = |seed| {
            let mut env = Env::new(EpisodeConfig::STUDY, ChaCha8Rng::seed_from_u64(seed));
            let start = env.field().clone();
            let rewards: Vec<i32> = (0..50).map(|i| env.step(Action::ALL[i % 3]).reward).collect();
            (start, rewards, env.field().clone())
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7).0, run(8).0);
    }
}
