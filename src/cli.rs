//! The command line: parses arguments and runs the chosen job. The only place that
//! uses `anyhow`; domain modules return their own errors.
//!
//! A command never imports another command: what two of them share has a home below
//! them (`tests/integration/module_map.rs` fails on an import circle).
//!
//! Commands, one module each:
//! - `annotate`, `eval` (one file per experiment), `features`, `live`,
//!   `mapping` (`predict` and `train`), `proxy`, `record`, `render`,
//!   `robotaxi`, `session` (one file per subcommand), `simulate`, `sorting`,
//!   `study`.
//!
//! What they share:
//! - `app`: the application's views as it opens, and running it (free or locked);
//! - `setup`: the sessions `live` and `robotaxi drive` start, and the views' defaults;
//! - `recording`: a session's reactions, checks, headless run and final lines;
//! - `lsl`: `--lsl`, the sessions recorded published on LSL outlets;
//! - `openface`: OpenFace started by a command (`--openface`, `--camera`, `--video`);
//! - `checkpoints`: reaction mappings opened from files;
//! - `inputs`: OpenFace CSVs and robot trajectories read for a command;
//! - `slurm`: handing job arrays to Slurm;
//! - `args`: arguments and parsers several commands take;
//! - `numbers`: every count's bounds, seeds, and negative numbers taken as values;
//! - `console`: standard output and error, files written once, the terminal.

mod annotate;
pub mod app;
mod args;
mod checkpoints;
mod console;
mod eval;
mod features;
mod inputs;
mod live;
mod lsl;
mod mapping;
mod numbers;
mod openface;
mod proxy;
mod record;
mod recording;
mod render;
mod robotaxi;
mod session;
mod setup;
mod simulate;
mod slurm;
mod sorting;
mod study;

use std::process::ExitCode;

use clap::{CommandFactory as _, FromArgMatches as _, Parser, Subcommand};

use args::ViewArgs;
use console::{error_report, warn};

/// Learning from implicit human feedback: Robotaxi, robot sorting, reactions, the reaction
/// mapping, sessions.
///
/// Without a command, opens the application on the bundled sessions and the SIMULATED
/// observer: Observe, Replay, Robot sorting, Practice, Train, Evaluate, Proxy test,
/// Annotate and Live, one view each (`1`..`9` switch; `?` lists the keys).
#[derive(Debug, Parser)]
#[command(name = "empathic", version, about, long_about)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    view: ViewArgs,
    /// The Live view's sessions (without a command).
    #[command(flatten)]
    lsl: lsl::LslArgs,
    /// The application's Live and Practice views record the reactions of this OpenFace
    /// (else the simulated observer).
    #[command(flatten, next_help_heading = "OpenFace for the Live and Practice views")]
    openface: openface::OpenFaceArgs,
    /// The application's Live and Practice views take the reactions from this LSL stream.
    #[command(flatten, next_help_heading = "OpenFace for the Live and Practice views")]
    lsl_openface: lsl::LslOpenFaceArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The Robotaxi task: verify recordings, run agents, replay episodes.
    Robotaxi(robotaxi::RobotaxiArgs),
    /// Compute the model's pooled feature frames from an OpenFace CSV.
    Features(features::FeaturesArgs),
    /// Generate data from simulated participants.
    Simulate(simulate::SimulateArgs),
    /// Run a reaction mapping over an OpenFace CSV: class probabilities per window.
    Predict(mapping::PredictArgs),
    /// Train a reaction mapping on sessions: search, final models, curves, summary.
    #[command(override_usage = "empathic train [OPTIONS] --sessions <DIR>... --out <DIR>\n       \
                                empathic train --resume <RUN>")]
    Train(mapping::TrainArgs),
    /// Run one of the paper's experiments (H1 ranking, priors, proxies, null control, H2, H3)
    /// on trained mappings and sessions, with a Markdown report and SVG figures.
    Eval(eval::EvalArgs),
    /// Record one observed episode as a session (reactions live or simulated).
    Record(record::RecordArgs),
    /// Online learning: the belief-driven agent drives Robotaxi and learns the reward
    /// ranking from the reactions as they come, recorded as a session.
    Live(setup::LiveArgs),
    /// Import, export and check sessions.
    Session(session::SessionArgs),
    /// The robot sorting task: built-in trajectories, checks, playback.
    Sorting(sorting::SortingArgs),
    /// Run a study protocol with a participant.
    Study(study::StudyArgs),
    /// The human proxy test on a session: a masked replay whose colours you rank; the
    /// answer is scored and appended to the session's proxy.jsonl.
    ProxyTest(proxy::ProxyTestArgs),
    /// Mark onsets and offsets of the 7 gestures and the 3 sentiments on a session's
    /// reaction stream (the episode is not shown); saved to its annotations.json.
    Annotate(annotate::AnnotateArgs),
    /// Print one frame of a view as text (for bug reports and tests).
    Render(render::RenderArgs),
}

/// Opens the application as it starts without arguments, its Live and Practice views
/// recording the OpenFace `started` names or the LSL stream `lsl_openface` names (else
/// the simulated observer), the Live view's sessions published as `lsl` asks.
fn open_app(
    started: &openface::OpenFaceArgs,
    lsl_openface: &lsl::LslOpenFaceArgs,
    lsl: &lsl::LslArgs,
    view: &ViewArgs,
) -> anyhow::Result<ExitCode> {
    let start = app::start_on(started, lsl_openface, lsl)?;
    let (_, ending) = app::open(start, crate::app::view_id::ViewId::ALL[0], view)?;
    Ok(ending.exit_code())
}

/// A flag of a command given before its name (`empathic --theme light record`) gets a tip
/// saying where it goes: before any command, flags are the application's own.
fn flag_after_its_command(mut error: clap::Error) -> clap::Error {
    use clap::error::{ContextKind, ContextValue};
    let flag = match error.get(ContextKind::PriorArg) {
        Some(ContextValue::String(flag)) => flag.split(' ').next().unwrap_or_default().to_owned(),
        _ => "--flag".to_owned(),
    };
    if let Some(ContextValue::String(command)) = error.get(ContextKind::InvalidSubcommand) {
        let tip = format!(
            "a command's flags go after its name (`empathic {command} {flag} ...`); before \
             any command, flags are for the application"
        );
        error.insert(ContextKind::Suggested, ContextValue::StyledStrs(vec![tip.into()]));
    }
    error
}

/// Runs the command line and returns the process's exit status.
pub fn main() -> ExitCode {
    let matches = numbers::negative_numbers_are_values(Cli::command())
        .try_get_matches()
        .unwrap_or_else(|error| flag_after_its_command(error).exit());
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|error| error.exit());
    let outcome = match cli.command {
        Some(Command::Robotaxi(args)) => robotaxi::run(args),
        Some(Command::Features(args)) => features::run(args),
        Some(Command::Simulate(args)) => simulate::run(args),
        Some(Command::Predict(args)) => mapping::run(args),
        Some(Command::Train(args)) => mapping::train(&args),
        Some(Command::Eval(args)) => eval::run(args),
        Some(Command::Record(args)) => record::record(&args),
        Some(Command::Live(args)) => live::run(&args),
        Some(Command::Session(args)) => session::run(args),
        Some(Command::Study(args)) => study::run(args),
        Some(Command::Sorting(args)) => sorting::run(args),
        Some(Command::Render(args)) => render::run(&args),
        Some(Command::ProxyTest(args)) => proxy::run(&args),
        Some(Command::Annotate(args)) => annotate::run(&args),
        None => open_app(&cli.openface, &cli.lsl_openface, &cli.lsl, &cli.view),
    };
    match outcome {
        Ok(code) => code,
        Err(error) => {
            warn(&format!("error: {}", error_report(&error)));
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every command reachable from `command`, by the words that reach it (`"robotaxi run"`).
    fn every_command(command: &clap::Command, path: &str) -> Vec<(String, clap::Command)> {
        let mut found = vec![(path.to_owned(), command.clone())];
        for sub in command.get_subcommands() {
            let deeper = format!("{path} {}", sub.get_name()).trim().to_owned();
            found.extend(every_command(sub, &deeper));
        }
        found
    }

    fn commands_taking(flag: &str) -> Vec<String> {
        every_command(&Cli::command(), "")
            .into_iter()
            .filter(|(_, command)| command.get_arguments().any(|a| a.get_long() == Some(flag)))
            .map(|(path, _)| path)
            .collect()
    }

    #[test]
    fn only_commands_that_draw_take_a_theme_and_only_views_the_mouse() {
        let views = [
            "",
            "robotaxi replay",
            "robotaxi drive",
            "train",
            "record",
            "live",
            "sorting play",
            "study run",
            "proxy-test",
            "annotate",
        ];
        assert_eq!(commands_taking("mouse"), views);
        let mut drawing = views.to_vec();
        drawing.push("render");
        assert_eq!(commands_taking("theme"), drawing);
    }

    #[test]
    fn a_flag_before_its_command_is_refused_with_where_it_goes() {
        let error = Cli::command().try_get_matches_from(["empathic", "--lsl", "record"]);
        let text = flag_after_its_command(error.unwrap_err()).to_string();
        assert!(
            text.contains("tip: a command's flags go after its name (`empathic record --lsl ...`)")
        );
    }
}
