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
#[command(
    after_help = "Examples:\n  # The application on the bundled sessions and the SIMULATED observer.\n  empathic\n  \
# Its Live and Practice views recording OpenFace on camera 0.\n  \
empathic --openface FeatureExtraction --camera 0\n  # In the light theme, taking the mouse.\n  \
empathic --theme light --mouse"
)]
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
    #[command(
        after_help = "Examples:\n  # The pooled feature frames of an OpenFace CSV, every 5 rows.\n  empathic features webcam.csv --stride 5"
    )]
    Features(features::FeaturesArgs),
    /// Generate data from simulated participants.
    Simulate(simulate::SimulateArgs),
    /// Run a reaction mapping over an OpenFace CSV: class probabilities per window.
    #[command(
        after_help = "Examples:\n  # The bundled cohort's model on an OpenFace CSV.\n  empathic predict --model models/bundled-cohort webcam.csv\n  # The authors' checkpoint.\n  empathic predict --model best_model.pth webcam.csv"
    )]
    Predict(mapping::PredictArgs),
    /// Train a reaction mapping on sessions: search, final models, curves, summary.
    #[command(override_usage = "empathic train [OPTIONS] --sessions <DIR>... --out <DIR>\n       \
                                empathic train --resume <RUN>")]
    #[command(
        after_help = "Examples:\n  # Train on the bundled sessions (5 epochs: a tiny run).\n  empathic train --sessions sessions --epochs 5 --out runs/bundled\n  # Watch it train in the Train view.\n  empathic train --sessions sessions --epochs 5 --out runs/watched --view\n  # Continue an interrupted run.\n  empathic train --resume runs/bundled"
    )]
    Train(mapping::TrainArgs),
    /// Run one of the paper's experiments (H1 ranking, priors, proxies, null control, H2, H3)
    /// on trained mappings and sessions, with a Markdown report and SVG figures.
    Eval(eval::EvalArgs),
    /// Record one observed episode as a session (reactions live or simulated).
    #[command(
        after_help = "Examples:\n  # The study agent's episode, watched by the SIMULATED observer, in a terminal view.\n  empathic record --participant p01 --out first\n  # Start OpenFace on camera 0 and record what it sees.\n  empathic record --participant p07 --out lab --openface FeatureExtraction --camera 0\n  # Follow a CSV that OpenFace (started by hand) writes, without a view.\n  empathic record --participant p07 --out lab --follow webcam.csv --headless"
    )]
    Record(record::RecordArgs),
    /// Online learning: the belief-driven agent drives Robotaxi and learns the reward
    /// ranking from the reactions as they come, recorded as a session.
    #[command(
        after_help = "Examples:\n  # Learn online from the SIMULATED observer.\n  empathic live --participant p01 --out lab\n  # From OpenFace on camera 0, published on LSL for LabRecorder.\n  empathic live --participant p07 --out lab --openface FeatureExtraction --camera 0 --lsl"
    )]
    Live(setup::LiveArgs),
    /// Import, export and check sessions.
    Session(session::SessionArgs),
    /// The robot sorting task: built-in trajectories, checks, playback.
    Sorting(sorting::SortingArgs),
    /// Run a study protocol with a participant.
    Study(study::StudyArgs),
    /// The human proxy test on a session: a masked replay whose colours you rank; the
    /// answer is scored and appended to the session's proxy.jsonl.
    #[command(
        after_help = "Examples:\n  # Proxy p01 ranks the objects of a recorded session.\n  empathic proxy-test lab/p01-mixed-seed0 --proxy p01"
    )]
    ProxyTest(proxy::ProxyTestArgs),
    /// Mark onsets and offsets of the 7 gestures and the 3 sentiments on a session's
    /// reaction stream (the episode is not shown); saved to its annotations.json.
    #[command(
        after_help = "Examples:\n  # Mark the gestures of a recorded session.\n  empathic annotate lab/p01-mixed-seed0"
    )]
    Annotate(annotate::AnnotateArgs),
    /// Print one frame of a view as text (for bug reports and tests).
    #[command(
        after_help = "Examples:\n  # Observe at 20 s.\n  empathic render --view observe --at 20s\n  # A recorded session replayed at step 12, larger.\n  empathic render --view replay --session sessions/sim-01-mixed-seed2021 --at 12 --size 160x48"
    )]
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

    /// `--long`'s value placeholder and help in every command that takes it.
    fn every_use_of(long: &str) -> Vec<(String, Option<String>, String)> {
        let mut uses = Vec::new();
        for (path, command) in every_command(&Cli::command(), "") {
            for arg in command.get_arguments().filter(|a| a.get_long() == Some(long)) {
                let value = arg.get_value_names().map(|names| names.join(" "));
                let help = arg.get_help().map(ToString::to_string).unwrap_or_default();
                uses.push((format!("empathic {path} --{long}"), value, help));
            }
        }
        uses
    }

    #[test]
    fn one_flag_and_one_placeholder_per_idea() {
        let retired = ["subjects", "robot-subjects", "agent-seed", "observer-seed"];
        for long in retired.into_iter().chain(["steps-per-second", "checkpoint"]) {
            assert_eq!(every_use_of(long), [], "--{long} is retired");
        }
        let placeholders = [
            ("seed", "S"),
            ("population-seed", "S"),
            ("pace", "R"),
            ("persons", "N"),
            ("size", "WxH"),
            ("participant", "ID"),
        ];
        for (long, placeholder) in placeholders {
            for (at, value, _) in every_use_of(long) {
                assert_eq!(value.as_deref(), Some(placeholder), "{at}");
            }
        }
        for (path, command) in every_command(&Cli::command(), "") {
            let Some(seed) = command.get_arguments().find(|a| a.get_long() == Some("seed")) else {
                continue;
            };
            let default: Vec<_> =
                seed.get_default_values().iter().map(clap::builder::OsStr::to_os_string).collect();
            let drawn = path == "proxy-test" && default.is_empty();
            assert!(drawn || default == ["0"], "empathic {path} --seed defaults to {default:?}");
        }
        for (at, value, _) in every_use_of("model") {
            assert!(matches!(value.as_deref(), Some("RUN" | "RUN|FILE")), "{at}: {value:?}");
        }
        for (at, _, help) in every_use_of("json") {
            assert!(help.starts_with("Standard output as JSON instead of text"), "{at}: {help}");
        }
        let eval = Cli::command().find_subcommand("eval").cloned().unwrap();
        for experiment in eval.get_subcommands().map(clap::Command::get_name) {
            let error = Cli::command().try_get_matches_from(["empathic", "eval", experiment]);
            let missing = error.unwrap_err().to_string();
            assert!(missing.contains("--out <DIR>"), "eval {experiment}: {missing}");
        }
    }

    #[test]
    fn every_command_has_examples_and_each_parses() {
        for (path, command) in every_command(&Cli::command(), "") {
            if command.has_subcommands() && !path.is_empty() {
                continue;
            }
            let help = command.get_after_help().map(ToString::to_string).unwrap_or_default();
            assert!(help.starts_with("Examples:\n"), "empathic {path} has no examples");
            let examples: Vec<&str> =
                help.lines().filter_map(|line| line.strip_prefix("  empathic")).collect();
            assert!(!examples.is_empty(), "empathic {path}: {help}");
            for example in examples {
                // clap wraps help at 100 columns; a wrapped example no longer runs as shown.
                assert!(example.len() <= 90, "empathic{example} is too long to show unwrapped");
                let words = std::iter::once("empathic").chain(example.split_whitespace());
                let parsed = Cli::command().try_get_matches_from(words);
                assert!(parsed.is_ok(), "empathic{example}: {}", parsed.unwrap_err());
                assert!(example.trim_start().starts_with(&path), "empathic{example} under {path}");
            }
        }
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
