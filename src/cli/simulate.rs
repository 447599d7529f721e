//! `empathic simulate`: data from simulated participants.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use rayon::prelude::*;
use serde::Serialize;

use crate::reactions::observer::{Difficulty, FPS, Person, Population, simulate};
use crate::timeline::Timeline;

/// Arguments of `empathic simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(subcommand)]
    pub command: SimulateCommand,
}

#[derive(Debug, Subcommand)]
pub enum SimulateCommand {
    /// Simulated persons watching an episode: OpenFace CSVs, annotations, parameters.
    Observer(ObserverArgs),
}

/// Arguments of `empathic simulate observer`.
#[derive(Debug, Args)]
pub struct ObserverArgs {
    /// The episode as a timeline of events (JSON, `empathic::timeline::Timeline`).
    #[arg(long, value_name = "FILE.json")]
    pub timeline: PathBuf,
    /// Seed of the population the persons are drawn from.
    #[arg(long, value_name = "S")]
    pub seed: u64,
    /// easy, paper-like, or null (gestures independent of events).
    #[arg(long, value_name = "D", default_value = "paper-like")]
    pub difficulty: Difficulty,
    /// How many persons of the population watch (persons 0..N).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub persons: usize,
    /// Which of each person's sessions this is (fresh randomness, same person).
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub session: u64,
    /// Output folder (created; must not already hold a cohort).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// What the output folder holds, so results on it always say they are simulated.
#[derive(Debug, Serialize)]
struct Cohort {
    simulated: bool,
    population_seed: u64,
    difficulty: Difficulty,
    persons: usize,
    session: u64,
    fps: f64,
}

pub fn run(args: SimulateArgs) -> anyhow::Result<ExitCode> {
    match args.command {
        SimulateCommand::Observer(args) => observer(&args),
    }
}

fn observer(args: &ObserverArgs) -> anyhow::Result<ExitCode> {
    let text = std::fs::read_to_string(&args.timeline)
        .with_context(|| format!("cannot read {}", args.timeline.display()))?;
    let timeline: Timeline = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a valid timeline", args.timeline.display()))?;
    let cohort_file = args.out.join("cohort.json");
    if cohort_file.exists() {
        bail!(
            "{} already holds a simulated cohort; choose another --out",
            args.out.display()
        );
    }
    let population = Population::new(args.seed, args.difficulty);
    let persons = population.persons(args.persons);
    let simulations: Vec<_> = persons
        .par_iter()
        .map(|person| simulate(person, &timeline, args.session))
        .collect();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    for (person, simulation) in persons.iter().zip(&simulations) {
        let folder = args.out.join(format!("person-{:02}", person.index));
        std::fs::create_dir_all(&folder)
            .with_context(|| format!("cannot create {}", folder.display()))?;
        write(&folder.join("openface.csv"), &simulation.csv)?;
        write(
            &folder.join("annotations.json"),
            &simulation.annotations.to_json(),
        )?;
        write(&folder.join("person.json"), &to_json(person)?)?;
    }
    write(&args.out.join("timeline.json"), &text)?;
    let cohort = Cohort {
        simulated: true,
        population_seed: args.seed,
        difficulty: args.difficulty,
        persons: args.persons,
        session: args.session,
        fps: FPS,
    };
    write(&cohort_file, &serde_json::to_string_pretty(&cohort)?)?;
    eprintln!(
        "simulated {} {} person(s) (population seed {}) watching {:.0} s: {}",
        args.persons,
        args.difficulty,
        args.seed,
        timeline.duration_s,
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn to_json(person: &Person) -> anyhow::Result<String> {
    Ok(serde_json::to_string_pretty(person)?)
}

fn write(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}
