//! `empathic simulate cohort`: a simulated cohort written as ordinary sessions, watching
//! Robotaxi episodes or robot sorting trajectories.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::app::recording::DEFAULT_TAIL;
use crate::cli::args::parse_pace;
use crate::cli::console::say;
use crate::cli::inputs::load_checked;
use crate::cli::numbers;
use crate::reactions::observer::{Difficulty, Population};
use crate::report::counted;
use crate::robotaxi::EpisodeConfig;
use crate::robotaxi::episode::STUDY_STEPS_PER_SECOND;
use crate::robotaxi::study_agent::STUDY_EPISODES;
use crate::session::SessionError;
use crate::session::simulated::{
    CohortSpec, EPISODES_PER_PERSON, EpisodeChoice, PAPER_EPISODES, RobotCohortSpec,
    TRAJECTORIES_PER_PERSON, generate, generate_robot,
};
use crate::sorting::{Table, Trajectory};

/// Arguments of `empathic simulate cohort`.
#[derive(Debug, Args)]
pub struct CohortArgs {
    /// What the persons watch: Robotaxi episodes, or robot sorting trajectories.
    #[arg(long, value_enum, default_value_t = CohortTask::Robotaxi)]
    task: CohortTask,
    /// How many simulated persons (persons 0..N of the population).
    #[arg(long, value_name = "N", value_parser = numbers::count(1_usize, 1000))]
    persons: usize,
    /// With `--task sorting`: a folder of trajectory files (`*.csv`, with its
    /// `table.json`) [default: the eight built-in trajectories, as in sessions/sorting/].
    #[arg(long, value_name = "DIR")]
    trajectories: Option<PathBuf>,
    /// Study episodes by number [default: 2,37,41,31,30,46, the paper's], regenerated
    /// from the authors' seed (`robotaxi run --agent mixed --study`).
    #[arg(long, value_name = "LIST", value_delimiter = ',', conflicts_with = "played",
          value_parser = numbers::count(0_u32, 999))]
    episodes: Vec<u32>,
    /// Read the episodes from `episode_<n>.record` files in this folder instead.
    #[arg(long, value_name = "DIR", conflicts_with = "played")]
    recordings: Option<PathBuf>,
    /// Instead of reference episodes: E fresh episodes of the study agent, episode e
    /// played from seed `--seed + e`.
    #[arg(long, value_name = "E", value_parser = numbers::count(1_usize, 1000))]
    played: Option<usize>,
    /// The first seed of the played episodes.
    #[arg(long, value_name = "S", default_value_t = 0, requires = "played",
          value_parser = numbers::seed)]
    seed: u64,
    /// Steps of each played episode.
    #[arg(long, value_name = "N", default_value_t = EpisodeConfig::STUDY.steps, requires = "played",
          value_parser = numbers::count(1_u32, 10_000))]
    steps: u32,
    /// Episodes (or trajectories) each person watches: person i watches list entries
    /// i, i+1, ... (cyclic) [default: 3 episodes, or 7 trajectories, as in the study].
    #[arg(long, value_name = "K", value_parser = numbers::count(1_usize, 1000))]
    per_person: Option<usize>,
    /// Seed of the population the persons are drawn from.
    #[arg(long, value_name = "S", default_value_t = 0, value_parser = numbers::seed)]
    population_seed: u64,
    /// easy, paper-like, or null (gestures independent of events).
    #[arg(long, value_name = "D", default_value = "paper-like")]
    difficulty: Difficulty,
    /// Steps per second the episodes are shown at (the study showed about 1.2).
    #[arg(long, value_name = "R", default_value_t = STUDY_STEPS_PER_SECOND, value_parser = parse_pace)]
    pace: f64,
    /// The sessions folder to write (new or empty).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// What a simulated cohort watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum CohortTask {
    Robotaxi,
    Sorting,
}

/// Generates a simulated cohort as ordinary sessions.
pub(super) fn run(args: &CohortArgs) -> Result<ExitCode> {
    if std::fs::read_dir(&args.out).is_ok_and(|mut entries| entries.next().is_some()) {
        bail!(
            "--out {} exists and is not empty: a cohort is written into a new or empty folder \
             (another cohort's persons would share its participant ids)",
            args.out.display()
        );
    }
    let population = Population::new(args.population_seed, args.difficulty);
    let written = match args.task {
        CohortTask::Robotaxi => robotaxi_cohort(args, population)?,
        CohortTask::Sorting => robot_cohort(args, population)?,
    };
    say(&format!(
        "wrote {} of {} (population seed {}, {}) into {}",
        counted(written.len(), "SIMULATED session", "SIMULATED sessions"),
        counted(args.persons, "person", "persons"),
        args.population_seed,
        args.difficulty,
        args.out.display()
    ));
    Ok(ExitCode::SUCCESS)
}

fn robotaxi_cohort(args: &CohortArgs, population: Population) -> Result<Vec<PathBuf>> {
    anyhow::ensure!(args.trajectories.is_none(), "--trajectories needs --task sorting");
    let episodes = if let Some(count) = args.played {
        EpisodeChoice::Played { count, seed: args.seed, steps: args.steps }
    } else {
        let numbers =
            if args.episodes.is_empty() { PAPER_EPISODES.to_vec() } else { args.episodes.clone() };
        if let Some(recordings) = &args.recordings {
            EpisodeChoice::Recorded { numbers, recordings: recordings.clone() }
        } else {
            if let Some(n) = numbers.iter().find(|&&n| n as usize >= STUDY_EPISODES) {
                bail!(
                    "episode {n} is not one of the study's {STUDY_EPISODES} (0 to {})",
                    STUDY_EPISODES - 1
                );
            }
            EpisodeChoice::Study { numbers }
        }
    };
    let spec = CohortSpec {
        subjects: args.persons,
        episodes,
        per_person: args.per_person.unwrap_or(EPISODES_PER_PERSON),
        population,
        steps_per_second: args.pace,
    };
    generate(&spec, &args.out).map_err(|error| match error {
        SessionError::TooMuchToSimulate(too_much) => anyhow::anyhow!(
            "{too_much}: ask for fewer --persons, fewer episodes each (--per-person), shorter \
             ones (--steps) or a faster --pace"
        ),
        other => anyhow::Error::new(other)
            .context(format!("generating the cohort into {}", args.out.display())),
    })
}

fn robot_cohort(args: &CohortArgs, population: Population) -> Result<Vec<PathBuf>> {
    anyhow::ensure!(
        args.played.is_none() && args.episodes.is_empty(),
        "--task sorting shows trajectories (--trajectories DIR), not Robotaxi episodes"
    );
    let (trajectories, table) = match &args.trajectories {
        Some(dir) => trajectory_folder(dir)?,
        None => (crate::sorting::builtin::builtin_named()?, Table::standard()),
    };
    let spec = RobotCohortSpec {
        subjects: args.persons,
        trajectories,
        table,
        per_person: args.per_person.unwrap_or(TRAJECTORIES_PER_PERSON),
        population,
        tail_s: DEFAULT_TAIL.as_secs_f64(),
    };
    generate_robot(&spec, &args.out).map_err(|error| match error {
        SessionError::TooMuchToSimulate(too_much) => anyhow::anyhow!(
            "{too_much}: ask for fewer --persons or fewer trajectories each (--per-person)"
        ),
        other => anyhow::Error::new(other)
            .context(format!("generating the robot cohort into {}", args.out.display())),
    })
}

/// Every trajectory file (`*.csv`) of `dir`, in name order, checked against the folder's
/// `table.json`.
fn trajectory_folder(dir: &Path) -> Result<(Vec<(Trajectory, String)>, Table)> {
    let entries = std::fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|entry| entry.path())
        .filter(|path| path.extension().is_some_and(|ext| ext == "csv"))
        .collect();
    files.sort();
    anyhow::ensure!(!files.is_empty(), "{} holds no trajectory files (*.csv)", dir.display());
    let mut table = None;
    let mut trajectories = Vec::new();
    for file in files {
        let (trajectory, checked) = load_checked(&file, None)?;
        table = Some(checked);
        trajectories.push((trajectory, file.display().to_string()));
    }
    Ok((trajectories, table.context("no table")?))
}
