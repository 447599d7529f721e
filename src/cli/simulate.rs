//! `empathic simulate`: data from simulated participants: an observer's OpenFace CSV
//! here, a whole cohort of sessions in `cohort`.

mod cohort;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Subcommand};
use rayon::prelude::*;
use serde::Serialize;

use super::args::parse_pace;
use super::console::check_out_folder;
use super::console::{say, write_new_file};
use super::inputs::load_checked;
use super::numbers;
use crate::reactions::observer::{Difficulty, FPS, Population, check_simulation_size, simulate};
use crate::report::counted;
use crate::robotaxi::episode::{STUDY_STEPS_PER_SECOND, observer_timeline, steady_step_times};
use crate::robotaxi::record::Recording;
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
    #[command(
        after_help = "Examples:\n  # 17 simulated persons watching a robot trajectory.\n  empathic simulate observer --trajectory sessions/sorting/wrong-then-can.csv --persons 17 --out obs"
    )]
    Observer(ObserverArgs),
    /// A cohort of simulated persons watching episodes, written as ordinary sessions.
    #[command(
        after_help = "Examples:\n  # A cohort shaped like the study: 17 persons, 3 episodes each.\n  empathic simulate cohort --persons 17 --population-seed 1 --out cohort\n  # 14 persons watching the robot.\n  empathic simulate cohort --task sorting --persons 14 --out robot"
    )]
    Cohort(cohort::CohortArgs),
}

/// Arguments of `empathic simulate observer`.
#[derive(Debug, Args)]
pub struct ObserverArgs {
    #[command(flatten)]
    pub source: EpisodeSource,
    /// Steps per second the episode is shown at, for `--episode`.
    #[arg(long, value_name = "R", default_value_t = STUDY_STEPS_PER_SECOND, value_parser = parse_pace)]
    pub pace: f64,
    /// Seed of the population the persons are drawn from.
    #[arg(long, value_name = "S", default_value_t = 0, value_parser = numbers::seed)]
    pub population_seed: u64,
    /// easy, paper-like, or null (gestures independent of events).
    #[arg(long, value_name = "D", default_value = "paper-like")]
    pub difficulty: Difficulty,
    /// How many persons of the population watch (persons 0..N).
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = numbers::count(1_usize, 1000))]
    pub persons: usize,
    /// Which of each person's sessions this is (fresh randomness, same person).
    #[arg(long, value_name = "K", default_value_t = 0,
          value_parser = numbers::count(0_u64, 1_000_000))]
    pub session: u64,
    /// Output folder (created; must not already hold a cohort).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// What the persons watch.
#[derive(Debug, Args)]
#[group(required = true, multiple = false)]
pub struct EpisodeSource {
    /// A Robotaxi episode in the legacy `.record` format, shown at a steady pace.
    #[arg(long, value_name = "FILE.record")]
    pub episode: Option<PathBuf>,
    /// Any task's episode as a timeline of events (JSON, `empathic::timeline::Timeline`).
    #[arg(long, value_name = "FILE.json")]
    pub timeline: Option<PathBuf>,
    /// A robot sorting trajectory (with `table.json` beside it), shown at its 40 Hz.
    #[arg(long, value_name = "FILE.csv")]
    pub trajectory: Option<PathBuf>,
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
        SimulateCommand::Cohort(args) => cohort::run(&args),
    }
}

fn observer(args: &ObserverArgs) -> anyhow::Result<ExitCode> {
    check_out_folder(&args.out)?;
    let timeline = episode_timeline(args)?;
    check_simulation_size(vec![timeline.duration_s; args.persons]).map_err(|too_much| {
        let pace = if args.source.episode.is_some() { " or a faster --pace" } else { "" };
        anyhow::anyhow!("{too_much}: ask for fewer --persons, a shorter episode{pace}")
    })?;
    let population = Population::new(args.population_seed, args.difficulty);
    let persons = population.persons(args.persons);
    let simulations: Vec<_> =
        persons.par_iter().map(|person| simulate(person, &timeline, args.session)).collect();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let cohort = Cohort {
        simulated: true,
        population_seed: args.population_seed,
        difficulty: args.difficulty,
        persons: args.persons,
        session: args.session,
        fps: FPS,
    };
    // The cohort file first: it is what refuses a folder that already holds one.
    write_new_file(
        &args.out.join("cohort.json"),
        serde_json::to_string_pretty(&cohort)?.as_bytes(),
    )?;
    write_new_file(
        &args.out.join("timeline.json"),
        serde_json::to_string_pretty(&timeline)?.as_bytes(),
    )?;
    for (person, simulation) in persons.iter().zip(&simulations) {
        let folder = args.out.join(format!("person-{:02}", person.index));
        std::fs::create_dir_all(&folder)
            .with_context(|| format!("cannot create {}", folder.display()))?;
        write_new_file(&folder.join("openface.csv"), simulation.csv.as_bytes())?;
        write_new_file(
            &folder.join("annotations.json"),
            simulation.annotations.to_json().as_bytes(),
        )?;
        write_new_file(
            &folder.join("person.json"),
            serde_json::to_string_pretty(person)?.as_bytes(),
        )?;
    }
    // On standard output, as `simulate cohort` says what it wrote.
    say(&format!(
        "simulated {} (population seed {}) watching {:.0} s: {}",
        counted(
            args.persons,
            &format!("{} person", args.difficulty),
            &format!("{} persons", args.difficulty)
        ),
        args.population_seed,
        timeline.duration_s,
        args.out.display()
    ));
    Ok(ExitCode::SUCCESS)
}

/// The timeline the persons watch, from a `.record` episode, a robot trajectory or a
/// timeline file.
fn episode_timeline(args: &ObserverArgs) -> anyhow::Result<Timeline> {
    if let Some(path) = &args.source.trajectory {
        let (trajectory, table) = load_checked(path, None)?;
        return Ok(trajectory.timeline(&table));
    }
    if let Some(path) = &args.source.episode {
        let recording = Recording::read(path)?;
        let times = steady_step_times(recording.steps.len(), args.pace);
        return Ok(observer_timeline(&recording, &times));
    }
    let path =
        args.source.timeline.as_ref().context("give the episode with --episode or --timeline")?;
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a valid timeline", path.display()))
}
