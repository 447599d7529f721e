//! H2 on a simulated clock: a novel simulated observer watches the belief-driven agent
//! for one episode, its reactions timed as in real time but computed as fast as the
//! machine allows; the random policy plays the same fields beside it.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::learner::Learner;
use super::run::{OnlineRun, OnlineStep};
use super::{OnlineAgent, OnlineError};
use crate::inference::{RANKING_COUNT, UpdateRule};
use crate::mapping::model::ReactionNet;
use crate::reactions::features::Stride;
use crate::reactions::observer::{Observer, Population};
use crate::robotaxi::episode::{play, seeded_rngs};
use crate::robotaxi::{Env, EpisodeConfig, RandomAgent};
use crate::stats::sign_test_greater;

/// Rankings 0 and 1 put the passenger first (INFERENCE.md): following either is optimal.
const PASSENGER_FIRST: [usize; 2] = [0, 1];
/// A belief has converged when this much of it lies on the passenger-first rankings
/// (an even split between them has entropy ln 2 = 0.69, the paper's "low entropy").
pub const CONVERGED_MASS: f64 = 0.95;
/// A trial is significantly above random when fewer than this share of the random
/// policy's episodes on its fields return at least as much (one-sided, empirical).
pub const SIGNIFICANCE: f64 = 0.05;

/// How the trials are run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OnlineSettings {
    pub agent: OnlineAgent,
    pub trials: usize,
    /// Trial `i` plays the fields of episode seed `seed + i`.
    pub seed: u64,
    /// The observers: person `i` of this population watches trial `i`.
    pub population: Population,
    pub steps_per_second: f64,
    /// Share of the agent's choices that sample the belief (the rest take the MAP).
    pub sample_share: f64,
    /// The principled loop's update (the authors' agent always multiplies by exp(P)).
    pub rule: UpdateRule,
    /// Raw OpenFace rows per pooled frame, as the mapping was trained.
    pub stride: usize,
    pub config: EpisodeConfig,
    /// Random-policy episodes per trial on its fields, to judge significance.
    pub random_episodes: usize,
    /// Reactions still watched after the last step, seconds.
    pub tail_s: f64,
}

/// One observer watching one episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trial {
    /// The person's index in the population.
    pub person: usize,
    pub episode_seed: u64,
    /// Per step: belief, entropy, return so far, MAP tau (written as the trial's CSV
    /// rather than in its JSON).
    #[serde(skip)]
    pub steps: Vec<OnlineStep>,
    /// The belief after the last update, the tail's included.
    pub final_belief: [f64; RANKING_COUNT],
    pub final_entropy: f64,
    pub pickups: usize,
    /// Pickups taken into the belief.
    pub updates: usize,
    #[serde(rename = "return")]
    pub total: i64,
    /// The random policy's return on the same fields (its seed's agent stream).
    pub random_return: i64,
    /// That random episode's return so far at each step (0 for the initial field).
    #[serde(skip)]
    pub random_totals: Vec<i64>,
    /// The mean over `random_episodes` random episodes on the same fields.
    pub random_mean: f64,
    /// Share of those episodes returning at least `total` (with the trial counted in).
    pub random_p: f64,
}

impl Trial {
    /// The share of the final belief on the passenger-first rankings.
    pub fn passenger_first_mass(&self) -> f64 {
        PASSENGER_FIRST.iter().map(|&i| self.final_belief[i]).sum()
    }

    /// Whether a passenger-first ranking is the most probable at the end.
    pub fn passenger_first_highest(&self) -> bool {
        let best = self.final_belief.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        PASSENGER_FIRST.iter().any(|&i| self.final_belief[i] >= best)
    }

    pub fn converged(&self) -> bool {
        self.passenger_first_mass() >= CONVERGED_MASS
    }

    pub fn beats_random(&self) -> bool {
        self.total > self.random_return
    }

    pub fn significantly_above_random(&self) -> bool {
        self.random_p < SIGNIFICANCE
    }
}

/// Runs every trial, one after another (each is deterministic in its seeds).
pub fn run_trials(net: &ReactionNet, settings: &OnlineSettings) -> Result<Vec<Trial>, OnlineError> {
    check(settings)?;
    (0..settings.trials).map(|i| run_trial(net, settings, i)).collect()
}

fn check(settings: &OnlineSettings) -> Result<(), OnlineError> {
    let fail = |message: String| Err(OnlineError::Settings(message));
    if settings.trials == 0 {
        return fail("there must be at least one trial".into());
    }
    if !(settings.steps_per_second.is_finite() && settings.steps_per_second > 0.0) {
        return fail(format!("the pace must be positive, got {}", settings.steps_per_second));
    }
    if !(settings.tail_s.is_finite() && settings.tail_s >= 0.0) {
        return fail(format!("the tail must be at least 0 s, got {}", settings.tail_s));
    }
    if settings.random_episodes == 0 {
        return fail("at least one random episode is needed per trial".into());
    }
    Ok(())
}

/// Trial `index`: person `index` watches episode `seed + index` on a simulated clock.
fn run_trial(
    net: &ReactionNet,
    settings: &OnlineSettings,
    index: usize,
) -> Result<Trial, OnlineError> {
    let episode_seed = settings.seed.wrapping_add(index as u64);
    let stride = Stride::new(settings.stride).map_err(|e| OnlineError::Settings(e.to_string()))?;
    let (config, share) = (settings.config, settings.sample_share);
    let learner = match settings.agent {
        OnlineAgent::Principled => Learner::new(net.clone(), stride, settings.rule)?,
        OnlineAgent::Authors => Learner::authors(net.clone(), stride)?,
    };
    let mut run = OnlineRun::new(settings.agent, config, episode_seed, share, learner, 0.0)?;
    // The simulated observer's clock starts with the episode.
    run.set_clock_offset(0.0);
    let person = settings.population.person(index);
    let mut observer = Observer::new(&person, episode_seed);
    let period = 1.0 / settings.steps_per_second;
    let (mut step, mut paused_s) = (0_u32, 0.0);
    while !run.is_done() {
        step += 1;
        paused_s += run.take_pause();
        let t = f64::from(step) * period + paused_s;
        watch_until(&mut observer, &mut run, t)?;
        let Some(seen) = run.step(t) else { break };
        for event in &seen {
            observer.observe(event);
        }
    }
    let end = f64::from(step) * period + paused_s + settings.tail_s;
    watch_until(&mut observer, &mut run, end)?;
    let baseline = random_baseline(settings, episode_seed, run.total());
    let belief = run.learner().belief();
    Ok(Trial {
        person: person.index,
        episode_seed,
        final_belief: belief.probabilities(),
        final_entropy: belief.entropy(),
        pickups: run.log().iter().filter(|s| s.reward != 0).count(),
        updates: run.updates().len(),
        total: run.total(),
        random_return: baseline.totals.last().copied().unwrap_or(0),
        random_totals: baseline.totals,
        random_mean: baseline.mean,
        random_p: baseline.p,
        steps: run.log().to_vec(),
    })
}

/// Feeds the run every frame the observer makes before `t` (its nominal clock).
fn watch_until(observer: &mut Observer, run: &mut OnlineRun, t: f64) -> Result<(), OnlineError> {
    while observer.next_time() < t {
        run.push_frame(&observer.next_frame())?;
    }
    Ok(())
}

/// The random policy on the fields of one trial.
struct RandomBaseline {
    /// Its return so far at each step, with the seed's own agent stream.
    totals: Vec<i64>,
    /// The mean return over `random_episodes` other streams.
    mean: f64,
    /// The share of those returning at least the trial's return (the trial counted as
    /// one of them, so never 0).
    p: f64,
}

/// The random policy on episode `seed`'s fields, against the trial's return `total`.
fn random_baseline(settings: &OnlineSettings, seed: u64, total: i64) -> RandomBaseline {
    let random_totals = |agent_rng: ChaCha8Rng| -> Vec<i64> {
        let (env_rng, _) = seeded_rngs(seed, 0);
        let recording = play(Env::new(settings.config, env_rng), RandomAgent::new(agent_rng));
        recording
            .steps
            .iter()
            .scan(0_i64, |sum, s| {
                *sum += i64::from(s.reward);
                Some(*sum)
            })
            .collect()
    };
    let totals = random_totals(seeded_rngs(seed, 0).1);
    let returns: Vec<i64> = (0..settings.random_episodes)
        .map(|k| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(1000 + k as u64);
            random_totals(rng).last().copied().unwrap_or(0)
        })
        .collect();
    let mean = returns.iter().sum::<i64>() as f64 / returns.len() as f64;
    let at_least = returns.iter().filter(|&&r| r >= total).count();
    let p = (at_least + 1) as f64 / (returns.len() + 1) as f64;
    RandomBaseline { totals, mean, p }
}

/// Every count the paper reports for H2, and the tests behind its p-values.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OnlineSummary {
    pub trials: usize,
    /// Returns above the random policy's on the same fields (paper, Sec. 6: 9 of 10).
    pub beat_random: usize,
    /// One-sided exact binomial sign test (p0 = 0.5) of `beat_random`.
    pub beat_random_p: f64,
    /// Positive final returns (paper, Appx.: 9 of 10).
    pub positive_return: usize,
    /// Significantly above random (paper, Appx.: 8 of 10, "p = 0.0134").
    pub significantly_above_random: usize,
    /// One-sided exact binomial sign test of `significantly_above_random`.
    pub significantly_above_random_p: f64,
    /// A passenger-first ranking most probable at the end (paper, Sec. 6: 7 of 10).
    pub passenger_first_highest: usize,
    /// At least [`CONVERGED_MASS`] on the passenger-first rankings (paper, Appx.: 3 of 10).
    pub converged: usize,
    pub mean_return: f64,
    pub mean_random_return: f64,
    /// Mean MAP tau over trials at each step (random guessing: 0).
    pub mean_tau_by_step: Vec<f64>,
    /// Mean entropy over trials at each step.
    pub mean_entropy_by_step: Vec<f64>,
    /// Mean return so far over trials at each step.
    pub mean_return_by_step: Vec<f64>,
    /// The same for the random policy on the trials' fields.
    pub mean_random_return_by_step: Vec<f64>,
}

/// The H2 counts over `trials` (at least one).
pub fn summarise(trials: &[Trial]) -> Result<OnlineSummary, OnlineError> {
    let n = trials.len();
    if n == 0 {
        return Err(OnlineError::Settings("there are no trials to summarise".into()));
    }
    let count = |test: fn(&Trial) -> bool| trials.iter().filter(|t| test(t)).count();
    let beat_random = count(Trial::beats_random);
    let significantly = count(Trial::significantly_above_random);
    let steps = trials.iter().map(|t| t.steps.len().min(t.random_totals.len())).min().unwrap_or(0);
    let mean_by_step = |value: fn(&OnlineStep) -> f64| -> Vec<f64> {
        (0..steps)
            .map(|i| trials.iter().map(|t| value(&t.steps[i])).sum::<f64>() / n as f64)
            .collect()
    };
    Ok(OnlineSummary {
        trials: n,
        beat_random,
        beat_random_p: sign_test_greater(beat_random as u64, n as u64)?,
        positive_return: trials.iter().filter(|t| t.total > 0).count(),
        significantly_above_random: significantly,
        significantly_above_random_p: sign_test_greater(significantly as u64, n as u64)?,
        passenger_first_highest: count(Trial::passenger_first_highest),
        converged: count(Trial::converged),
        mean_return: trials.iter().map(|t| t.total as f64).sum::<f64>() / n as f64,
        mean_random_return: trials.iter().map(|t| t.random_return as f64).sum::<f64>() / n as f64,
        mean_tau_by_step: mean_by_step(|s| s.map_tau),
        mean_entropy_by_step: mean_by_step(|s| s.entropy),
        mean_return_by_step: mean_by_step(|s| s.total as f64),
        mean_random_return_by_step: (0..steps)
            .map(|i| trials.iter().map(|t| t.random_totals[i] as f64).sum::<f64>() / n as f64)
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::online::learner::tests::untrained_net;
    use crate::reactions::observer::Difficulty;
    use crate::robotaxi::agents::REFERENCE_SAMPLE_SHARE;

    fn settings(trials: usize) -> OnlineSettings {
        OnlineSettings {
            agent: OnlineAgent::Principled,
            trials,
            seed: 40,
            population: Population::new(77, Difficulty::Easy),
            steps_per_second: 1.2,
            sample_share: REFERENCE_SAMPLE_SHARE,
            rule: UpdateRule::BAYES,
            stride: 5,
            config: EpisodeConfig { steps: 40, ..EpisodeConfig::STUDY },
            random_episodes: 20,
            tail_s: 4.0,
        }
    }

    #[test]
    fn trials_are_seeded_and_take_every_pickup_into_the_belief() {
        let net = untrained_net(5);
        let first = run_trials(&net, &settings(2)).unwrap();
        assert_eq!(first, run_trials(&net, &settings(2)).unwrap());
        for trial in &first {
            assert_eq!(trial.steps.len(), 41);
            // The tail is longer than any window's look-ahead.
            assert_eq!(trial.updates, trial.pickups);
            assert_eq!(trial.steps.last().unwrap().total, trial.total);
            assert!(trial.random_p > 0.0 && trial.random_p <= 1.0);
            assert_eq!(trial.random_totals.len(), trial.steps.len());
            assert_eq!(trial.random_totals.last(), Some(&trial.random_return));
        }
        assert_ne!(first[0].episode_seed, first[1].episode_seed);
    }

    #[test]
    fn the_authors_agent_plays_the_same_fields_with_its_pauses() {
        let net = untrained_net(5);
        let authors = OnlineSettings { agent: OnlineAgent::Authors, ..settings(1) };
        let [ours] = &run_trials(&net, &settings(1)).unwrap()[..] else { panic!("one") };
        let [theirs] = &run_trials(&net, &authors).unwrap()[..] else { panic!("one") };
        assert_eq!(ours.steps[0], theirs.steps[0], "the same initial field and belief");
        assert_eq!(ours.random_totals, theirs.random_totals);
        // Each pickup noticed before the last step stands the game still 2.1 s.
        let last = |t: &Trial| t.steps.last().unwrap().t_s;
        let noticed =
            theirs.steps[..theirs.steps.len() - 2].iter().filter(|s| s.reward != 0).count();
        let expected = last(ours) + noticed as f64 * crate::online::AUTHORS_PAUSE_S;
        assert!((last(theirs) - expected).abs() < 1e-9, "{} vs {expected}", last(theirs));
        assert!(theirs.updates <= noticed);
    }

    #[test]
    fn the_summary_counts_what_the_trials_show() {
        let mut trial = run_trials(&untrained_net(6), &settings(1)).unwrap().remove(0);
        trial.final_belief = [0.5, 0.47, 0.01, 0.01, 0.005, 0.005];
        trial.total = trial.random_return + 1;
        trial.random_p = 0.01;
        let mut worse = trial.clone();
        worse.final_belief = [0.1, 0.1, 0.5, 0.1, 0.1, 0.1];
        worse.total = -3;
        worse.random_p = 0.6;
        worse.random_return = 0;
        let summary = summarise(&[trial.clone(), trial, worse]).unwrap();
        assert_eq!(summary.beat_random, 2);
        assert_eq!(summary.significantly_above_random, 2);
        assert_eq!(summary.passenger_first_highest, 2);
        assert_eq!(summary.converged, 2);
        // P(X >= 2) for X ~ Bin(3, 1/2) = 4/8.
        assert!((summary.beat_random_p - 0.5).abs() < 1e-12);
        assert!(summarise(&[]).is_err());
    }

    #[test]
    fn bad_settings_are_refused() {
        let net = untrained_net(7);
        assert!(run_trials(&net, &settings(0)).is_err());
        let mut pace = settings(1);
        pace.steps_per_second = 0.0;
        assert!(run_trials(&net, &pace).is_err());
    }
}
