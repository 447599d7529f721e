//! Simulated persons: their parameters and the seeded population they are drawn from.
//!
//! Every parameter OBSERVER.md lists is a field of [`Person`], drawn per person from
//! ranges set by the [`Difficulty`]. Person `i` of a population depends only on the
//! population's seed, difficulty and `i`, so cohorts of any size share their first
//! members.

use std::fmt;
use std::str::FromStr;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::Gesture;

/// How readable the population's reactions are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Difficulty {
    /// Expressive people who react to nearly every event with gestures that tell the
    /// sign apart; -5 clearly stronger than -1.
    Easy,
    /// As in the paper's study: low and varied reaction rates, smiles for both signs,
    /// many spontaneous gestures, some people nearly unreadable, -1 and -5 alike.
    PaperLike,
    /// Paper-like faces whose gestures are independent of events (the null control):
    /// the same repertoire at random times, whatever the timeline.
    Null,
}

impl Difficulty {
    pub const ALL: [Self; 3] = [Self::Easy, Self::PaperLike, Self::Null];

    pub fn name(self) -> &'static str {
        match self {
            Self::Easy => "easy",
            Self::PaperLike => "paper-like",
            Self::Null => "null",
        }
    }
}

impl fmt::Display for Difficulty {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The text was not one of `easy`, `paper-like`, `null`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown difficulty `{0}` (expected easy, paper-like or null)")]
pub struct UnknownDifficulty(String);

impl FromStr for Difficulty {
    type Err = UnknownDifficulty;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|d| d.name() == text)
            .ok_or_else(|| UnknownDifficulty(text.to_owned()))
    }
}

/// A gesture a person uses, with how often they pick it among their choices.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Preference {
    pub gesture: Gesture,
    pub weight: f64,
}

/// The parameters of one simulated person (all times in seconds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Person {
    /// Always true: results on these persons must say they are simulated.
    pub simulated: bool,
    pub population_seed: u64,
    pub difficulty: Difficulty,
    /// Position in the population (person 0 is the first drawn).
    pub index: usize,
    /// Seed of this person's own random streams (reactions, face noise, annotator).
    pub seed: u64,
    /// Gain on every gesture's intensity and amplitude.
    pub expressiveness: f64,
    /// Chance of reacting to a positive reward event.
    pub react_positive: f64,
    /// Chance of reacting to a negative reward event.
    pub react_negative: f64,
    /// How much a reward's magnitude strengthens and lengthens the reaction:
    /// strength `1 + magnitude_effect * ln|value|`.
    pub magnitude_effect: f64,
    /// Mean delay from an event to the reaction's onset.
    pub latency_mean_s: f64,
    /// Spread of that delay (log-normal).
    pub latency_sd_s: f64,
    /// Chance of reacting already when the agent visibly heads for an object.
    pub anticipation: f64,
    /// Gestures used for positive events (a subset of the repertoire).
    pub positive_gestures: Vec<Preference>,
    /// Gestures used for negative events.
    pub negative_gestures: Vec<Preference>,
    /// Chance that a smile comes with a reaction to a positive event.
    pub smile_when_positive: f64,
    /// Chance that a smile comes with a reaction to a negative event (amusement).
    pub smile_when_negative: f64,
    /// Chance of a surprised eyebrow raise when the agent abandons its plan.
    pub surprise: f64,
    /// Chance that a gesture is a micro-expression (under 0.5 s).
    pub micro_expressions: f64,
    /// Gestures unrelated to events, per minute.
    pub spontaneous_per_min: f64,
    /// What spontaneous gestures are.
    pub spontaneous_gestures: Vec<Preference>,
    /// Null level only: reactions at random times, per minute, standing in for the
    /// event reactions (0 at other levels).
    pub null_reactions_per_min: f64,
    /// Resting intensity of each AU (`AU_r` order).
    pub au_rest: [f64; crate::reactions::openface::AU_R.len()],
    /// Standard deviation of the intensity noise (temporally correlated).
    pub au_noise: f64,
    /// Standard deviation of the presence classifier's noise around `AU_r` = 1.
    pub presence_noise: f64,
    pub blinks_per_min: f64,
    /// Resting head pose: mm then radians.
    pub pose_offset: [f64; 6],
    /// Standard deviation of the slow head drift, translation (mm).
    pub drift_mm: f64,
    /// Standard deviation of the slow head drift, rotation (radians).
    pub drift_rad: f64,
    /// Time constant of the drift.
    pub drift_time_s: f64,
    /// Tracking losses per minute (runs of success = 0).
    pub dropouts_per_min: f64,
    /// Mean length of a tracking loss.
    pub dropout_mean_s: f64,
}

/// A seeded population of persons at one difficulty.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Population {
    pub seed: u64,
    pub difficulty: Difficulty,
}

impl Population {
    pub fn new(seed: u64, difficulty: Difficulty) -> Self {
        Self { seed, difficulty }
    }

    /// Person `index` of this population.
    pub fn person(self, index: usize) -> Person {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(index as u64);
        Ranges::of(self.difficulty).draw(&mut rng, self, index)
    }

    /// The first `count` persons.
    pub fn persons(self, count: usize) -> Vec<Person> {
        (0..count).map(|i| self.person(i)).collect()
    }
}

/// A closed range parameters are drawn from uniformly.
#[derive(Debug, Clone, Copy)]
struct Span(f64, f64);

impl Span {
    fn draw(self, rng: &mut ChaCha8Rng) -> f64 {
        if self.1 > self.0 { rng.random_range(self.0..=self.1) } else { self.0 }
    }
}

/// Where a difficulty's parameters are drawn from.
#[derive(Debug, Clone, Copy)]
struct Ranges {
    /// Chance that a person is nearly unreadable (expressiveness from `faint`).
    unreadable: f64,
    faint: Span,
    expressiveness: Span,
    react: Span,
    magnitude_effect: Span,
    latency_mean_s: Span,
    latency_sd_s: Span,
    anticipation: Span,
    smile_when_positive: Span,
    smile_when_negative: Span,
    surprise: Span,
    micro_expressions: Span,
    spontaneous_per_min: Span,
    null_reactions_per_min: Span,
    au_noise: Span,
    presence_noise: Span,
    dropouts_per_min: Span,
    dropout_mean_s: Span,
}

impl Ranges {
    fn of(difficulty: Difficulty) -> Self {
        // Calibrated (README, "eval paper") so that mappings trained on 17 such persons
        // reach a mean holdout tau inside OBSERVER.md's 0.2-0.4 band on average over
        // seeds: 0.348 over eval paper's seeds 0-5.
        let paper_like = Self {
            unreadable: 0.4,
            faint: Span(0.0, 0.1),
            expressiveness: Span(0.5, 1.3),
            react: Span(0.2, 0.6),
            magnitude_effect: Span(0.0, 0.15),
            latency_mean_s: Span(1.0, 1.8),
            latency_sd_s: Span(0.4, 0.9),
            anticipation: Span(0.1, 0.4),
            smile_when_positive: Span(0.3, 0.7),
            smile_when_negative: Span(0.2, 0.6),
            surprise: Span(0.1, 0.4),
            micro_expressions: Span(0.1, 0.3),
            spontaneous_per_min: Span(2.0, 6.0),
            null_reactions_per_min: Span(0.0, 0.0),
            au_noise: Span(0.1, 0.3),
            presence_noise: Span(0.2, 0.4),
            dropouts_per_min: Span(0.2, 2.0),
            dropout_mean_s: Span(0.3, 0.8),
        };
        match difficulty {
            Difficulty::PaperLike => paper_like,
            Difficulty::Null => Self { null_reactions_per_min: Span(3.0, 8.0), ..paper_like },
            Difficulty::Easy => Self {
                unreadable: 0.0,
                faint: Span(1.0, 1.0),
                expressiveness: Span(1.0, 1.5),
                react: Span(0.85, 1.0),
                magnitude_effect: Span(0.4, 0.6),
                latency_mean_s: Span(0.8, 1.3),
                latency_sd_s: Span(0.2, 0.35),
                anticipation: Span(0.1, 0.3),
                smile_when_positive: Span(0.5, 0.8),
                smile_when_negative: Span(0.0, 0.05),
                surprise: Span(0.05, 0.15),
                micro_expressions: Span(0.0, 0.05),
                spontaneous_per_min: Span(0.5, 2.0),
                null_reactions_per_min: Span(0.0, 0.0),
                au_noise: Span(0.05, 0.1),
                presence_noise: Span(0.1, 0.2),
                dropouts_per_min: Span(0.0, 0.5),
                dropout_mean_s: Span(0.2, 0.4),
            },
        }
    }

    fn draw(&self, rng: &mut ChaCha8Rng, population: Population, index: usize) -> Person {
        let seed = rng.random();
        let expressiveness = if rng.random_bool(self.unreadable) {
            self.faint.draw(rng)
        } else {
            self.expressiveness.draw(rng)
        };
        let au_rest = std::array::from_fn(|_| {
            if rng.random_bool(0.3) { rng.random_range(0.0..0.4) } else { 0.0 }
        });
        Person {
            simulated: true,
            population_seed: population.seed,
            difficulty: population.difficulty,
            index,
            seed,
            expressiveness,
            react_positive: self.react.draw(rng),
            react_negative: self.react.draw(rng),
            magnitude_effect: self.magnitude_effect.draw(rng),
            latency_mean_s: self.latency_mean_s.draw(rng),
            latency_sd_s: self.latency_sd_s.draw(rng),
            anticipation: self.anticipation.draw(rng),
            positive_gestures: subset(
                rng,
                &[Gesture::HeadNod, Gesture::EyebrowRaise, Gesture::Smile],
                2,
            ),
            negative_gestures: subset(
                rng,
                &[Gesture::EyebrowFrown, Gesture::HeadShake, Gesture::Pout, Gesture::EyeRoll],
                2,
            ),
            smile_when_positive: self.smile_when_positive.draw(rng),
            smile_when_negative: self.smile_when_negative.draw(rng),
            surprise: self.surprise.draw(rng),
            micro_expressions: self.micro_expressions.draw(rng),
            spontaneous_per_min: self.spontaneous_per_min.draw(rng),
            // Smiles are the most frequent gesture overall (paper Appx. D).
            spontaneous_gestures: Gesture::ALL
                .into_iter()
                .map(|gesture| Preference {
                    gesture,
                    weight: if gesture == Gesture::Smile {
                        rng.random_range(2.0..4.0)
                    } else {
                        rng.random_range(0.2..1.0)
                    },
                })
                .collect(),
            null_reactions_per_min: self.null_reactions_per_min.draw(rng),
            au_rest,
            au_noise: self.au_noise.draw(rng),
            presence_noise: self.presence_noise.draw(rng),
            blinks_per_min: rng.random_range(10.0..=20.0),
            pose_offset: [
                rng.random_range(-60.0..60.0),
                rng.random_range(-40.0..40.0),
                rng.random_range(450.0..750.0),
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.1..0.1),
            ],
            drift_mm: rng.random_range(3.0..12.0),
            drift_rad: rng.random_range(0.01..0.04),
            drift_time_s: rng.random_range(5.0..15.0),
            dropouts_per_min: self.dropouts_per_min.draw(rng),
            dropout_mean_s: self.dropout_mean_s.draw(rng),
        }
    }
}

/// A random subset of at least `min` of `gestures`, with random weights.
fn subset(rng: &mut ChaCha8Rng, gestures: &[Gesture], min: usize) -> Vec<Preference> {
    let count = rng.random_range(min.min(gestures.len())..=gestures.len());
    let mut pool = gestures.to_vec();
    let mut chosen = Vec::with_capacity(count);
    for _ in 0..count {
        let gesture = pool.swap_remove(rng.random_range(0..pool.len()));
        chosen.push(Preference { gesture, weight: rng.random_range(0.3..1.0) });
    }
    chosen.sort_by_key(|p| p.gesture);
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn persons_depend_only_on_seed_difficulty_and_index() {
        let population = Population::new(7, Difficulty::PaperLike);
        let cohort = population.persons(5);
        assert_eq!(cohort[3], population.person(3));
        assert_ne!(cohort[3], cohort[4]);
        assert_ne!(cohort[3], Population::new(8, Difficulty::PaperLike).person(3));
        assert!(cohort.iter().all(|p| p.simulated && p.positive_gestures.len() >= 2));
    }

    #[test]
    fn parameters_round_trip_through_json() {
        let person = Population::new(1, Difficulty::Easy).person(0);
        let json = serde_json::to_string_pretty(&person).unwrap();
        assert!(json.contains("\"difficulty\": \"easy\""), "{json}");
        let back: Person = serde_json::from_str(&json).unwrap();
        assert_eq!(back, person);
    }

    #[test]
    fn difficulty_names_parse() {
        for difficulty in Difficulty::ALL {
            assert_eq!(difficulty.name().parse::<Difficulty>().unwrap(), difficulty);
        }
        let error = "hard".parse::<Difficulty>().unwrap_err();
        assert_eq!(
            error.to_string(),
            "unknown difficulty `hard` (expected easy, paper-like or null)"
        );
    }

    #[test]
    fn only_the_null_level_has_event_free_reactions() {
        for difficulty in Difficulty::ALL {
            let person = Population::new(3, difficulty).person(0);
            assert_eq!(person.null_reactions_per_min > 0.0, difficulty == Difficulty::Null);
        }
    }
}
