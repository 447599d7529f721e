//! Properties of the Robotaxi dynamics: the wall rule at every border cell and
//! heading, and invariants of whole episodes under any actions.

use empathic::robotaxi::dynamics::{Move, resolve_move};
use empathic::robotaxi::episode::play;
use empathic::robotaxi::verify::verify;
use empathic::robotaxi::{Action, Agent, Bus, Env, EpisodeConfig, Field, Heading, Point};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn open(head: Point, heading: Heading) -> bool {
    head.step(heading).is_interior()
}

/// The wall rule as ROBOTAXI.md states it, case by case.
fn expected_heading(bus: Bus, chosen: Heading) -> Heading {
    use Heading::{East, North, South, West};
    let first_open = |order: &[Heading]| {
        *order.iter().find(|&&h| open(bus.head, h)).unwrap_or(&order[order.len() - 1])
    };
    let body_horizontal = !bus.heading.is_vertical();
    if chosen.is_vertical() {
        if body_horizontal {
            first_open(&[bus.heading, South, North])
        } else if bus.head.x < 4 {
            first_open(&[East, West])
        } else {
            first_open(&[West, East])
        }
    } else if !body_horizontal {
        first_open(&[bus.heading, East, West])
    } else if bus.head.y < 4 {
        first_open(&[South, North])
    } else {
        first_open(&[North, South])
    }
}

fn all_buses() -> Vec<Bus> {
    Point::interior()
        .flat_map(|head| Heading::ALL.map(|heading| Bus { head, heading }))
        .filter(|bus| bus.body().is_interior())
        .collect()
}

#[test]
fn wall_rule_at_every_cell_heading_and_action() {
    let mut walls_hit = 0;
    for bus in all_buses() {
        for action in Action::ALL {
            let chosen = action.direction(bus.heading);
            let Move { heading, punched } = resolve_move(bus, action);
            assert!(bus.head.step(heading).is_interior(), "{bus:?} {action:?} leaves the field");
            assert_ne!(heading, bus.heading.opposite(), "{bus:?} {action:?} reverses");
            if open(bus.head, chosen) {
                assert_eq!((heading, punched), (chosen, None), "{bus:?} {action:?}");
            } else {
                walls_hit += 1;
                assert_eq!(punched, Some(bus.head.step(chosen)), "{bus:?} {action:?}");
                assert_eq!(heading, expected_heading(bus, chosen), "{bus:?} {action:?}");
            }
        }
    }
    assert!(walls_hit > 0);
}

#[test]
fn every_border_cell_sees_the_wall_rule() {
    for head in Point::interior().filter(|p| [1, 6].contains(&p.x) || [1, 6].contains(&p.y)) {
        let fired = all_buses()
            .into_iter()
            .filter(|bus| bus.head == head)
            .any(|bus| Action::ALL.into_iter().any(|a| resolve_move(bus, a).punched.is_some()));
        assert!(fired, "the wall rule never fires at {head}");
    }
}

/// Plays a fixed list of actions, cycling.
struct Scripted(Vec<Action>, usize);

impl Agent for Scripted {
    fn act(&mut self, _field: &Field) -> Action {
        self.1 += 1;
        self.0[(self.1 - 1) % self.0.len()]
    }
}

fn action() -> impl Strategy<Value = Action> {
    prop_oneof![Just(Action::Keep), Just(Action::Left), Just(Action::Right)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn any_actions_give_episodes_that_obey_the_rules(seed in any::<u64>(), actions in prop::collection::vec(action(), 1..40)) {
        let env = Env::new(EpisodeConfig::STUDY, ChaCha8Rng::seed_from_u64(seed));
        let recording = play(env, Scripted(actions, 0));
        prop_assert_eq!(recording.step_count(), 200);
        prop_assert_eq!(verify(&recording, EpisodeConfig::STUDY).violations, vec![]);
        for step in &recording.steps {
            let bus = step.field.bus();
            prop_assert!(bus.head.is_interior() && bus.body().is_interior());
            for kind in empathic::robotaxi::ObjectKind::ALL {
                prop_assert!(step.field.count(kind) <= 2);
                prop_assert!(step.field.positions(kind).all(|p| !bus.occupies(p)));
            }
        }
    }

    #[test]
    fn pilot_episodes_obey_the_pilot_rules(seed in any::<u64>()) {
        let env = Env::new(EpisodeConfig::PILOT, ChaCha8Rng::seed_from_u64(seed));
        let recording = play(env, Scripted(vec![Action::Keep, Action::Left, Action::Keep, Action::Right], 0));
        prop_assert_eq!(recording.step_count(), 400);
        // The table read from the file is the pilot's for every type the bus entered.
        let read = recording.rewards_read();
        for kind in empathic::robotaxi::ObjectKind::ALL {
            if read.read_at[kind.index()].is_some() {
                prop_assert_eq!(read.rewards.reward(kind), EpisodeConfig::PILOT.rewards.reward(kind));
            }
        }
        prop_assert_eq!(verify(&recording, recording.episode_config()).violations, vec![]);
        prop_assert_eq!(verify(&recording, EpisodeConfig::PILOT).violations, vec![]);
    }
}
