//! H2 as an experiment (INFERENCE.md, H2): novel simulated observers watch the
//! belief-driven agent for one episode each on a simulated clock ([`crate::online`]
//! runs the trials); this module chooses observers outside the mapping's training set,
//! gathers the paper's counts and writes the report with its traces.

use std::fmt::Write as _;

use serde::Serialize;

use super::ExperimentError;
use super::figure::{self, Series};
use super::report::Report;
use crate::inference::{RANKING_COUNT, UpdateRule};
use crate::mapping::checkpoint::Checkpoint;
use crate::mapping::dataset::Provenance;
use crate::online::{
    AUTHORS_OUTPUTS, AUTHORS_PAUSE_S, OnlineAgent, OnlineSettings, OnlineSummary, Trial,
    run_trials, summarise,
};
use crate::reactions::observer::{Difficulty, Population};
use crate::robotaxi::EpisodeConfig;
use crate::robotaxi::agents::REFERENCE_SAMPLE_SHARE;
use crate::robotaxi::episode::STUDY_STEPS_PER_SECOND;

/// What the paper reports for its 10 online trials (Sec. 6 and the appendix).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperOnline {
    pub trials: usize,
    pub beat_random: usize,
    pub positive_return: usize,
    pub significantly_above_random: usize,
    /// "p = 0.0134 by binomial test", which neither 9 nor 8 of 10 gives exactly.
    pub p: f64,
    pub passenger_first_highest: usize,
    pub converged: usize,
}

pub const PAPER_ONLINE: PaperOnline = PaperOnline {
    trials: 10,
    beat_random: 9,
    positive_return: 9,
    significantly_above_random: 8,
    p: 0.0134,
    passenger_first_highest: 7,
    converged: 3,
};

/// Which test gives each p-value of the summary, in words.
pub const TESTS: &str = "beat_random_p and significantly_above_random_p: exact one-sided \
    binomial sign test (p0 = 0.5) of the count over the trials (9 of 10 gives 0.0107, 8 of 10 \
    0.0547; the paper's 0.0134 matches neither); a trial is significantly above random when \
    fewer than 5% of the random policy's episodes on its fields return at least as much \
    (empirical one-sided p, the trial counted in)";

/// Random-policy episodes per trial behind each trial's empirical p.
pub const RANDOM_EPISODES: usize = 200;
/// Reactions watched after the last step, seconds: longer than any window's look-ahead.
pub const TAIL_S: f64 = 4.0;

/// The observers of an online experiment: the first persons of a population none of
/// whose persons trained the mapping.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Observers {
    pub population: Population,
    /// Always true: the observers are the simulated observer.
    pub simulated: bool,
    /// Who they are and why they are novel, in words.
    pub statement: String,
}

/// Observers for a mapping trained on `training` (`None`: unknown, as for the authors'
/// checkpoint): population `seed` [default: one above the largest training population
/// seed] at `difficulty` [default: the training data's, when it has one, else
/// paper-like]. A population the mapping was trained on is refused: its persons are not
/// novel.
pub fn novel_observers(
    training: Option<&Provenance>,
    seed: Option<u64>,
    difficulty: Option<Difficulty>,
) -> Result<Observers, ExperimentError> {
    let trained = training.map_or(&[][..], |p| p.populations.as_slice());
    let seed = seed.unwrap_or_else(|| {
        trained.iter().map(|p| p.seed).max().map_or(1, |largest| largest.wrapping_add(1))
    });
    if let Some(taken) = trained.iter().find(|p| p.seed == seed) {
        return Err(ExperimentError::Observers(format!(
            "population seed {seed} ({}) trained this mapping, so its persons are not novel \
             observers; choose another --population-seed",
            taken.difficulty
        )));
    }
    let difficulty = difficulty.unwrap_or(match trained {
        [first, rest @ ..] if rest.iter().all(|p| p.difficulty == first.difficulty) => {
            first.difficulty
        }
        _ => Difficulty::PaperLike,
    });
    let training_text = match training {
        None => "the mapping records no training data".to_owned(),
        Some(p) if trained.is_empty() => {
            format!("the mapping was trained on {}", p.statement())
        }
        Some(_) => {
            let seeds: Vec<String> = trained.iter().map(|p| p.seed.to_string()).collect();
            format!(
                "none of them trained the mapping (its simulated training persons come from \
                 population seed {})",
                seeds.join(", ")
            )
        }
    };
    Ok(Observers {
        population: Population::new(seed, difficulty),
        simulated: true,
        statement: format!(
            "SIMULATED observers: persons of population seed {seed}, difficulty {difficulty} \
             (person i watches trial i); {training_text}; these are not human results"
        ),
    })
}

/// How an online experiment runs.
#[derive(Debug, Clone, PartialEq)]
pub struct OnlineSpec {
    /// Each runs every trial, on the same observers and fields.
    pub agents: Vec<OnlineAgent>,
    pub trials: usize,
    /// Trial `i` plays the fields of episode seed `seed + i`.
    pub seed: u64,
    pub observers: Observers,
    pub rule: UpdateRule,
    pub steps: u32,
}

impl OnlineSpec {
    /// The paper's setting for the principled loop: 200-step episodes at the study's
    /// pace, the Bayesian update.
    pub fn paper(trials: usize, seed: u64, observers: Observers) -> Self {
        Self {
            agents: vec![OnlineAgent::Principled],
            trials,
            seed,
            observers,
            rule: UpdateRule::BAYES,
            steps: EpisodeConfig::STUDY.steps,
        }
    }
}

/// One agent's trials and their counts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AgentOutcome {
    /// The agent's short name.
    pub agent: &'static str,
    /// How it learns and acts, in words.
    pub description: String,
    /// Its update's tempering exponent (`None` for the authors' exp(P) rule).
    pub beta: Option<f64>,
    pub rule: String,
    pub summary: OnlineSummary,
    pub trials: Vec<Trial>,
}

/// An online experiment's result: what `eval online --json` prints.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OnlineEvaluation {
    pub model: String,
    /// What the mapping was trained on.
    pub training_data: String,
    pub observers: Observers,
    pub simulated: bool,
    /// The principled loop's tempering exponent (each run states its own).
    pub beta: Option<f64>,
    pub rule: String,
    pub seed: u64,
    /// The settings of the first run (the others differ only in their agent).
    pub settings: OnlineSettings,
    pub runs: Vec<AgentOutcome>,
    pub tests: &'static str,
    pub paper: PaperOnline,
}

/// Runs the trials of `spec` with `checkpoint` (described as `model`), pooling frames
/// every `stride` rows.
pub fn online_experiment(
    checkpoint: &Checkpoint,
    stride: usize,
    model: &str,
    spec: &OnlineSpec,
) -> Result<OnlineEvaluation, ExperimentError> {
    let settings = OnlineSettings {
        agent: OnlineAgent::Principled,
        trials: spec.trials,
        seed: spec.seed,
        population: spec.observers.population,
        steps_per_second: STUDY_STEPS_PER_SECOND,
        sample_share: REFERENCE_SAMPLE_SHARE,
        rule: spec.rule,
        stride,
        config: EpisodeConfig { steps: spec.steps, ..EpisodeConfig::STUDY },
        random_episodes: RANDOM_EPISODES,
        tail_s: TAIL_S,
    };
    if spec.agents.is_empty() {
        return Err(ExperimentError::Observers("no agent to watch".to_owned()));
    }
    let net = checkpoint.net()?;
    let runs = spec
        .agents
        .iter()
        .map(|&agent| {
            let settings = OnlineSettings { agent, ..settings };
            let trials = run_trials(&net, &settings)?;
            let rule = match agent {
                OnlineAgent::Principled => spec.rule,
                OnlineAgent::Authors => UpdateRule::AuthorsOnline,
            };
            Ok(AgentOutcome {
                agent: agent.name(),
                description: describe(agent, rule, settings.sample_share),
                beta: rule.beta(),
                rule: rule.to_string(),
                summary: summarise(&trials)?,
                trials,
            })
        })
        .collect::<Result<Vec<_>, ExperimentError>>()?;
    let settings = OnlineSettings { agent: spec.agents[0], ..settings };
    Ok(OnlineEvaluation {
        model: model.to_owned(),
        training_data: checkpoint.meta.data.as_ref().map_or_else(
            || "not recorded (an imported checkpoint)".to_owned(),
            Provenance::statement,
        ),
        observers: spec.observers.clone(),
        simulated: true,
        beta: spec.rule.beta(),
        rule: spec.rule.to_string(),
        seed: spec.seed,
        settings,
        runs,
        tests: TESTS,
        paper: PAPER_ONLINE,
    })
}

/// How `agent` learns and acts, in words.
fn describe(agent: OnlineAgent, rule: UpdateRule, sample_share: f64) -> String {
    let share = 100.0 * sample_share;
    match agent {
        OnlineAgent::Principled => format!(
            "the belief-driven agent: each pickup's window, once complete, updates the belief \
             ({rule}); it re-chooses its ranking at once, the MAP one or, for {share:.0}% of \
             its choices, one sampled from the belief"
        ),
        OnlineAgent::Authors => format!(
            "the authors' online agent: a pickup is noticed one step later, the game then \
             stands still {AUTHORS_PAUSE_S} s (0.5 s freeze, 1.6 s wait) and the mean of the \
             detector's {AUTHORS_OUTPUTS} newest outputs (windows ending at the newest pooled \
             frames) updates the belief ({rule}); the ranking is re-chosen ({share:.0}% \
             sampled from the belief, else the MAP) only when its planner's change flag is \
             set (step 1, pickups, respawns: at a pickup from the belief before its update); \
             its planners value the ranked objects 60 / -10 / -50 and a step -1, and -10 is a \
             wall's value, so the middle-ranked object is impassable"
        ),
    }
}

/// The per-step log of a trial as CSV: belief, entropy, return (and the random
/// policy's on the same fields), MAP and its tau.
pub fn trial_csv(trial: &Trial) -> String {
    let mut csv = String::from("step,t_s,reward,return,random_return,");
    for m in 0..RANKING_COUNT {
        let _ = write!(csv, "belief_{m},");
    }
    csv.push_str("entropy,map,map_tau,events\n");
    for (i, step) in trial.steps.iter().enumerate() {
        let random = trial.random_totals.get(i).map_or_else(String::new, ToString::to_string);
        let _ =
            write!(csv, "{},{:.6},{},{},{random},", step.step, step.t_s, step.reward, step.total);
        for p in step.belief {
            let _ = write!(csv, "{p:.6},");
        }
        let _ =
            writeln!(csv, "{:.6},{},{:.6},{}", step.entropy, step.map, step.map_tau, step.events);
    }
    csv
}

/// The report: the counts beside the paper's, the traces (entropy, MAP tau, return
/// against random) and one CSV per trial.
pub fn online_report(evaluation: &OnlineEvaluation) -> Result<Report, ExperimentError> {
    let mut files = figures(&evaluation.runs)?;
    let mut md = String::from("# H2: online learning from a simulated observer\n\n");
    let _ = writeln!(md, "**{}**\n", evaluation.observers.statement);
    let settings = &evaluation.settings;
    let _ = writeln!(md, "- Model: {}", evaluation.model);
    let _ = writeln!(md, "- Its training data: {}", evaluation.training_data);
    let _ = writeln!(
        md,
        "- Trials: {}, trial i plays the fields of episode seed {} + i ({} steps at {} steps/s \
         on a simulated clock: reactions timed as in real time, computed as fast as the \
         machine allows; {} s of reactions after the last step)",
        settings.trials,
        settings.seed,
        settings.config.steps,
        settings.steps_per_second,
        settings.tail_s
    );
    let _ = writeln!(
        md,
        "- Random policy: on the same fields; its return with the episode's own agent stream \
         is the one compared, and {} more random episodes per trial give the trial's \
         empirical p",
        settings.random_episodes
    );
    let _ = writeln!(md, "- Reactions pooled every {} rows", settings.stride);
    let _ = writeln!(md, "- Tests: {}\n", evaluation.tests);
    for run in &evaluation.runs {
        let _ = writeln!(md, "- Agent `{}`: {}", run.agent, run.description);
    }
    md.push_str("\n## The paper's counts\n\n");
    counts_table(&mut md, evaluation);
    md.push_str(
        "\n![entropy](online_entropy.svg)\n\n![MAP tau](online_tau.svg)\n\n\
         ![return against random](online_return.svg)\n",
    );
    for (index, run) in evaluation.runs.iter().enumerate() {
        let prefix = run_prefix(evaluation, index);
        let _ = writeln!(md, "\n## Trials of the `{}` agent\n", run.agent);
        md.push_str(
            "| trial | person | episode seed | return | random | random mean | random p | \
             pickups | updates | final entropy | passenger-first mass | log |\n\
             |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
        );
        for (i, trial) in run.trials.iter().enumerate() {
            let name = format!("{prefix}trial_{i:02}.csv");
            let _ = writeln!(
                md,
                "| {i} | {} | {} | {:+} | {:+} | {:.1} | {:.3} | {} | {} | {:.3} | {:.3} | [{name}]({name}) |",
                trial.person,
                trial.episode_seed,
                trial.total,
                trial.random_return,
                trial.random_mean,
                trial.random_p,
                trial.pickups,
                trial.updates,
                trial.final_entropy,
                trial.passenger_first_mass()
            );
            files.push((name, trial_csv(trial)));
        }
    }
    Ok(Report { markdown: md, files })
}

/// File names of run `index`: plain with one agent, prefixed by the agent with several.
fn run_prefix(evaluation: &OnlineEvaluation, index: usize) -> String {
    if evaluation.runs.len() == 1 {
        String::new()
    } else {
        format!("{}_", evaluation.runs[index].agent)
    }
}

fn counts_table(md: &mut String, evaluation: &OnlineEvaluation) {
    let paper = &evaluation.paper;
    let mut header = String::from("| count |");
    let mut rule = String::from("|---|");
    for run in &evaluation.runs {
        let _ = write!(header, " `{}` |", run.agent);
        rule.push_str("---:|");
    }
    let _ = writeln!(md, "{header} the paper (10 trials) |\n{rule}---|");
    let row =
        |md: &mut String, name: &str, value: &dyn Fn(&OnlineSummary) -> String, theirs: &str| {
            let mut line = format!("| {name} |");
            for run in &evaluation.runs {
                let _ = write!(line, " {} |", value(&run.summary));
            }
            let _ = writeln!(md, "{line} {theirs} |");
        };
    row(
        md,
        "return above random (sign test p)",
        &|s| format!("{}/{} (p = {:.4})", s.beat_random, s.trials, s.beat_random_p),
        &format!("{}/{} (Sec. 6)", paper.beat_random, paper.trials),
    );
    row(
        md,
        "positive return",
        &|s| format!("{}/{}", s.positive_return, s.trials),
        &format!("{}/{} (Appx.)", paper.positive_return, paper.trials),
    );
    row(
        md,
        "significantly above random (sign test p)",
        &|s| {
            format!(
                "{}/{} (p = {:.4})",
                s.significantly_above_random, s.trials, s.significantly_above_random_p
            )
        },
        &format!("{}/{} (Appx., p = {})", paper.significantly_above_random, paper.trials, paper.p),
    );
    row(
        md,
        "passenger-first ranking highest at the end",
        &|s| format!("{}/{}", s.passenger_first_highest, s.trials),
        &format!("{}/{} (Sec. 6)", paper.passenger_first_highest, paper.trials),
    );
    row(
        md,
        "converged (passenger-first mass >= 0.95)",
        &|s| format!("{}/{}", s.converged, s.trials),
        &format!("{}/{} (Appx.)", paper.converged, paper.trials),
    );
    row(
        md,
        "mean return (random)",
        &|s| format!("{:.1} ({:.1})", s.mean_return, s.mean_random_return),
        "not reported",
    );
}

/// The traces over steps, one line per agent (means over its trials).
fn figures(runs: &[AgentOutcome]) -> Result<Vec<(String, String)>, ExperimentError> {
    let by_step = |values: &[f64]| -> Vec<(f64, f64)> {
        values.iter().enumerate().map(|(i, &v)| (i as f64, v)).collect()
    };
    let series = |value: fn(&OnlineSummary) -> &[f64]| -> Vec<Series> {
        runs.iter()
            .map(|run| Series { name: run.agent.to_owned(), points: by_step(value(&run.summary)) })
            .collect()
    };
    let entropy = figure::lines(
        "Entropy of the belief (mean over trials)",
        "step",
        "entropy (nats)",
        &series(|s| &s.mean_entropy_by_step),
    )?;
    let mut tau_lines = series(|s| &s.mean_tau_by_step);
    let steps = runs.first().map_or(0, |run| run.summary.mean_tau_by_step.len());
    tau_lines.push(Series {
        name: "random guessing".to_owned(),
        points: vec![(0.0, 0.0), (steps.saturating_sub(1) as f64, 0.0)],
    });
    let tau = figure::lines(
        "Kendall tau of the MAP ranking (mean over trials)",
        "step",
        "tau",
        &tau_lines,
    )?;
    let mut returns = series(|s| &s.mean_return_by_step);
    if let Some(first) = runs.first() {
        returns.push(Series {
            name: "random policy".to_owned(),
            points: by_step(&first.summary.mean_random_return_by_step),
        });
    }
    let ret = figure::lines("Return so far (mean over trials)", "step", "return", &returns)?;
    Ok(vec![
        ("online_entropy.svg".to_owned(), entropy),
        ("online_tau.svg".to_owned(), tau),
        ("online_return.svg".to_owned(), ret),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::config::Target;
    use crate::mapping::dataset::{SessionSource, SimulatedPopulation};

    fn trained_on(populations: &[(u64, Difficulty)]) -> Provenance {
        let sources = populations
            .iter()
            .map(|&(seed, difficulty)| SessionSource {
                participant: "sim-00".to_owned(),
                session: format!("s{seed}"),
                episode: "e".to_owned(),
                reactions: "simulated observer".to_owned(),
                simulated: true,
                population: Some(SimulatedPopulation { seed, difficulty }),
                incomplete: None,
                data_digest: String::new(),
            })
            .collect();
        Provenance::of(sources, Target::Reward, None)
    }

    #[test]
    fn observers_come_from_a_population_the_mapping_never_saw() {
        let training = trained_on(&[(2020, Difficulty::Easy), (7, Difficulty::Easy)]);
        let observers = novel_observers(Some(&training), None, None).unwrap();
        assert_eq!(observers.population, Population::new(2021, Difficulty::Easy));
        assert!(observers.statement.starts_with("SIMULATED"), "{}", observers.statement);
        assert!(observers.statement.contains("2020, 7"), "{}", observers.statement);
        let err = novel_observers(Some(&training), Some(7), None).unwrap_err().to_string();
        assert!(err.contains("seed 7") && err.contains("not novel"), "{err}");
        let mixed = trained_on(&[(1, Difficulty::Easy), (2, Difficulty::PaperLike)]);
        let observers = novel_observers(Some(&mixed), Some(9), None).unwrap();
        assert_eq!(observers.population.difficulty, Difficulty::PaperLike);
        let unknown = novel_observers(None, None, Some(Difficulty::Easy)).unwrap();
        assert_eq!(unknown.population, Population::new(1, Difficulty::Easy));
        assert!(unknown.statement.contains("records no training data"));
    }
}
