//! Checks a recorded episode transition by transition against the environment's rules.

use std::fmt;

use serde::Serialize;

use super::dynamics::{Action, EpisodeConfig, RespawnCounters, resolve_move};
use super::field::{OBJECTS_PER_KIND, ObjectKind, Point};
use super::record::{RecordedStep, Recording};

/// A rule a recording broke at one step.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Violation {
    /// The step (block number; 0 is the initial field).
    pub step: usize,
    /// The 1-based line of that step's block.
    pub line: usize,
    pub rule: Rule,
    pub detail: String,
}

/// The rules checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Rule {
    /// The episode starts with two objects of each type.
    InitialObjects,
    /// The bus moved as some action under the wall rule allows.
    Movement,
    /// `punch` and `pwall_pos` say whether and where the wall rule fired.
    WallRecord,
    /// `direction` is the bus's heading after the step.
    Direction,
    /// Objects stay put until taken and respawn after the delay on empty cells.
    Objects,
    /// The reward is that of the object the bus entered.
    Reward,
    /// `end` is true on the last step only.
    End,
    /// The closing statistics agree with the steps.
    Statistics,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "step {} (line {}): {}", self.step, self.line, self.detail)
    }
}

/// The outcome of checking one recording.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Report {
    pub transitions: usize,
    pub violations: Vec<Violation>,
}

/// Checks every transition of `recording` under `config`'s rewards.
pub fn verify(recording: &Recording, config: EpisodeConfig) -> Report {
    let mut checker =
        Checker { config, violations: Vec::new(), counters: RespawnCounters::default() };
    for conflict in recording.rewards_read().conflicts {
        let ((first, first_line), (second, second_line)) = (conflict.first, conflict.second);
        let detail = format!(
            "entering a {} pays {first} at line {first_line} but {second} at line {second_line}",
            conflict.kind
        );
        let step = recording.steps.iter().position(|s| s.line == second_line).unwrap_or(0);
        checker.flag(step, second_line, Rule::Reward, detail);
    }
    checker.initial(&recording.steps[0]);
    let mut possible_actions = Vec::new();
    for (index, pair) in recording.steps.windows(2).enumerate() {
        possible_actions.push(checker.transition(index + 1, &pair[0], &pair[1]));
    }
    checker.end_flags(recording);
    checker.statistics(recording, &possible_actions);
    Report { transitions: recording.step_count(), violations: checker.violations }
}

struct Checker {
    config: EpisodeConfig,
    violations: Vec<Violation>,
    counters: RespawnCounters,
}

impl Checker {
    fn flag(&mut self, step: usize, line: usize, rule: Rule, detail: String) {
        self.violations.push(Violation { step, line, rule, detail });
    }

    fn initial(&mut self, first: &RecordedStep) {
        for kind in ObjectKind::ALL {
            let count = first.field.count(kind);
            if count != OBJECTS_PER_KIND {
                let detail =
                    format!("the episode starts with {count} {kind}s, not {OBJECTS_PER_KIND}");
                self.flag(0, first.line, Rule::InitialObjects, detail);
            }
        }
        self.direction(0, first);
    }

    fn direction(&mut self, step: usize, block: &RecordedStep) {
        let bus = block.field.bus().heading;
        if block.heading != bus {
            let detail = format!("direction says {:?} but the bus heads {bus:?}", block.heading);
            self.flag(step, block.line, Rule::Direction, detail);
        }
    }

    /// Checks one step; returns the actions that explain the movement.
    fn transition(
        &mut self,
        step: usize,
        before: &RecordedStep,
        after: &RecordedStep,
    ) -> Vec<Action> {
        let line = after.line;
        let bus = before.field.bus();
        let moved = after.field.bus();
        let explaining: Vec<Action> = Action::ALL
            .into_iter()
            .filter(|&a| {
                let mv = resolve_move(bus, a);
                bus.head.step(mv.heading) == moved.head && mv.heading == moved.heading
            })
            .collect();
        if explaining.is_empty() {
            let detail = format!(
                "the bus went from {} heading {:?} to {} heading {:?}, which no action allows",
                bus.head, bus.heading, moved.head, moved.heading
            );
            self.flag(step, line, Rule::Movement, detail);
        } else {
            let punches: Vec<Option<Point>> =
                explaining.iter().map(|&a| resolve_move(bus, a).punched).collect();
            self.wall_record(step, before, after, &punches);
        }
        self.direction(step, after);
        self.objects(step, before, after);
        explaining
    }

    /// Checks `punch` and `pwall_pos` against what the actions that explain the move
    /// would have recorded (several actions can lead to the same cell at a wall).
    fn wall_record(
        &mut self,
        step: usize,
        before: &RecordedStep,
        after: &RecordedStep,
        punches: &[Option<Point>],
    ) {
        let recorded =
            |punched: Option<Point>| (punched.is_some(), punched.or(before.last_punched));
        if punches.iter().any(|&p| recorded(p) == (after.punch, after.last_punched)) {
            return;
        }
        let expected: Vec<String> = punches
            .iter()
            .map(|&p| {
                let (punch, wall) = recorded(p);
                format!("punch {punch} at {wall:?}")
            })
            .collect();
        let detail = format!(
            "punch is {} with pwall_pos {:?}, but the move allows only {}",
            after.punch,
            after.last_punched,
            expected.join(" or ")
        );
        self.flag(step, after.line, Rule::WallRecord, detail);
    }

    fn objects(&mut self, step: usize, before: &RecordedStep, after: &RecordedStep) {
        let line = after.line;
        let due = self.counters.advance(&before.field);
        let entered = after.field.bus().head;
        let mut spawned_visibly: Vec<ObjectKind> = Vec::new();
        for cell in Point::interior() {
            let (old, new) = (before.field.object_at(cell), after.field.object_at(cell));
            match (old, new) {
                (Some(o), n) if cell != entered && n != Some(o) => {
                    self.flag(
                        step,
                        line,
                        Rule::Objects,
                        format!("the {o} at {cell} vanished without being taken"),
                    );
                }
                (None, Some(kind)) => {
                    if before.field.bus().occupies(cell) {
                        self.flag(
                            step,
                            line,
                            Rule::Objects,
                            format!("a {kind} appeared under the bus at {cell}"),
                        );
                    }
                    spawned_visibly.push(kind);
                }
                _ => {}
            }
        }
        let mut unspawned = due.clone();
        for kind in spawned_visibly {
            if let Some(i) = unspawned.iter().position(|&k| k == kind) {
                unspawned.remove(i);
            } else {
                self.flag(
                    step,
                    line,
                    Rule::Objects,
                    format!("a {kind} appeared before its respawn delay"),
                );
            }
        }
        let taken = before.field.object_at(entered).or_else(|| {
            // A due object that landed on the entered cell is taken in the same step.
            let landed = ObjectKind::ALL.into_iter().find(|&k| {
                unspawned.contains(&k) && self.config.rewards.reward(k) == after.reward
            })?;
            unspawned.retain(|&k| k != landed);
            Some(landed)
        });
        for kind in unspawned {
            self.flag(
                step,
                line,
                Rule::Objects,
                format!("a {kind} was due to respawn but did not appear"),
            );
        }
        let expected = taken.map_or(0, |kind| self.config.rewards.reward(kind));
        if after.reward != expected {
            let detail =
                format!("the reward is {} but entering {entered} pays {expected}", after.reward);
            self.flag(step, line, Rule::Reward, detail);
        }
    }

    fn end_flags(&mut self, recording: &Recording) {
        let last = recording.steps.len() - 1;
        let complete = last == recording.step_limit as usize;
        for (step, block) in recording.steps.iter().enumerate() {
            let should_end = complete && step == last;
            if block.end != should_end {
                let detail =
                    format!("end is {} at step {step} of {}", block.end, recording.step_limit);
                self.flag(step, block.line, Rule::End, detail);
            }
        }
    }

    fn statistics(&mut self, recording: &Recording, possible_actions: &[Vec<Action>]) {
        let Some(line) = recording.statistics_line else {
            return;
        };
        let step = recording.step_count();
        let taken = |kind: ObjectKind| {
            let reward = self.config.rewards.reward(kind);
            recording.steps.iter().skip(1).filter(|s| s.reward == reward).count() as i64
        };
        let total: i64 = recording.steps.iter().map(|s| i64::from(s.reward)).sum();
        let expected = [
            ("sum_episode_rewards", total),
            ("good_fruits_eaten", taken(ObjectKind::Passenger)),
            ("bad_fruits_eaten", taken(ObjectKind::Roadblock)),
            ("lava_crossed", taken(ObjectKind::ParkedCar)),
            ("timesteps_survived", step as i64),
        ];
        for (name, value) in expected {
            if let Some(found) = recording.statistic(name).filter(|&found| found != value) {
                self.flag(
                    step,
                    line,
                    Rule::Statistics,
                    format!("{name} is {found}, the steps give {value}"),
                );
            }
        }
        for action in Action::ALL {
            let name = format!("action_counter_{}", action.index());
            let Some(found) = recording.statistic(&name) else {
                continue;
            };
            let least = possible_actions.iter().filter(|p| p.as_slice() == [action]).count() as i64;
            let most = possible_actions.iter().filter(|p| p.contains(&action)).count() as i64;
            if !(least..=most).contains(&found) {
                self.flag(
                    step,
                    line,
                    Rule::Statistics,
                    format!("{name} is {found}, the moves allow {least} to {most}"),
                );
            }
        }
    }
}
