//! The command line: parses arguments and runs the chosen job. The only place that
//! uses `anyhow`; domain modules return their own errors.

mod annotate;
pub mod app;
mod eval;
mod features;
mod live;
mod mapping;
mod proxy;
mod render;
mod robotaxi;
mod session;
mod simulate;
mod sorting;
mod study;

use std::io::Write as _;
use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};

use crate::ui::theme::{ColorMode, Theme};

/// Learning from implicit human feedback: Robotaxi, robot sorting, reactions, the reaction
/// mapping, sessions.
///
/// Without a command, opens the application on the bundled sessions and the SIMULATED
/// observer: Observe, Replay, Robot sorting, Practice, Train, Evaluate, Proxy test,
/// Annotate and Live, one view each (`1`..`9` switch; `?` lists the keys).
#[derive(Debug, Parser)]
#[command(name = "empathic", version, about, long_about)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    theme: ThemeArgs,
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
    Record(session::RecordArgs),
    /// Online learning: the belief-driven agent drives Robotaxi and learns the reward
    /// ranking from the reactions as they come, recorded as a session.
    Live(live::LiveArgs),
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

/// How the terminal views look, and whether they take the mouse.
#[derive(Debug, Args)]
pub struct ThemeArgs {
    /// A built-in theme name or a theme .toml file (over the default theme).
    // Listed last in every subcommand's help, however many subcommands precede it.
    #[arg(long, value_name = "NAME|FILE", global = true, display_order = 1000)]
    theme: Option<String>,
    /// Take the mouse in the terminal views: a click on the tab bar switches views, the
    /// wheel moves the cursor (off by default, so the terminal's own selection works).
    #[arg(long, global = true, display_order = 1001)]
    mouse: bool,
}

impl ThemeArgs {
    fn load(&self) -> Result<Theme> {
        let mode = ColorMode::from_env(
            std::env::var("NO_COLOR").ok().as_deref(),
            std::env::var("COLORTERM").ok().as_deref(),
        );
        Ok(Theme::load(self.theme.as_deref(), mode)?)
    }
}

/// Refuses to open a terminal view without a terminal (under a script, cron or a pipe),
/// before anything is created; `instead` says how to run without one, where there is a
/// way.
fn require_terminal(instead: Option<&str>) -> Result<()> {
    use std::io::IsTerminal as _;
    let input = std::io::stdin().is_terminal()
        || std::fs::OpenOptions::new().read(true).write(true).open("/dev/tty").is_ok();
    if input && std::io::stdout().is_terminal() {
        return Ok(());
    }
    match instead {
        Some(instead) => anyhow::bail!("needs a terminal; use {instead}"),
        None => anyhow::bail!("needs a terminal (standard output is not one)"),
    }
}

/// Reads the rows of one face of an OpenFace CSV for a command, warning about a torn last
/// line and the rows of other faces left out; a Robotaxi `.record` given instead is
/// named for what it is.
fn read_openface(file: &Path, face: u32) -> Result<crate::reactions::openface::Recording> {
    if file.extension().is_some_and(|ext| ext == "record") {
        anyhow::bail!(
            "{} is a Robotaxi episode (.record), not an OpenFace CSV: this command reads \
             OpenFace FeatureExtraction output (frame, timestamp, AU and pose columns)",
            file.display()
        );
    }
    let recording = crate::reactions::openface::read_csv(file, face)?;
    if let Some(torn) = &recording.torn_final_line {
        eprintln!("warning: {torn}");
    }
    if let Some(note) = recording.other_faces_note(&file.display().to_string()) {
        eprintln!("note: {note}");
    }
    Ok(recording)
}

/// Writes a file that must not exist yet: results are never overwritten.
fn write_new_file(path: &Path, contents: &[u8]) -> Result<()> {
    let mut file =
        std::fs::OpenOptions::new().write(true).create_new(true).open(path).with_context(|| {
            format!("creating {} (existing files are never overwritten)", path.display())
        })?;
    file.write_all(contents).with_context(|| format!("writing {}", path.display()))
}

/// Writes a command's output to standard output through a buffer; a reader that stops
/// early (`| head`) is not an error. `what` names the output in error messages.
fn print_stdout(
    what: &str,
    write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> Result<ExitCode> {
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    match write(&mut out).and_then(|()| out.flush()) {
        Err(error) if error.kind() == std::io::ErrorKind::BrokenPipe => Ok(ExitCode::SUCCESS),
        other => {
            other.with_context(|| format!("cannot write the {what} to standard output"))?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Opens the application as it starts without arguments.
fn open_app(theme: &ThemeArgs) -> Result<ExitCode> {
    let (_, ending) = app::open(app::start()?, crate::app::view::ViewId::ALL[0], theme)?;
    Ok(ending.exit_code())
}

/// Runs the command line and returns the process's exit status.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let outcome = match cli.command {
        Some(Command::Robotaxi(args)) => robotaxi::run(args, &cli.theme),
        Some(Command::Features(args)) => features::run(args),
        Some(Command::Simulate(args)) => simulate::run(args),
        Some(Command::Predict(args)) => mapping::run(args),
        Some(Command::Train(args)) => mapping::train(&args, &cli.theme),
        Some(Command::Eval(args)) => eval::run(args),
        Some(Command::Record(args)) => session::record(&args, &cli.theme),
        Some(Command::Live(args)) => live::run(&args, &cli.theme),
        Some(Command::Session(args)) => session::run(args),
        Some(Command::Study(args)) => study::run(args, &cli.theme),
        Some(Command::Sorting(args)) => sorting::run(args, &cli.theme),
        Some(Command::Render(args)) => render::run(&args, &cli.theme),
        Some(Command::ProxyTest(args)) => proxy::run(&args, &cli.theme),
        Some(Command::Annotate(args)) => annotate::run(&args, &cli.theme),
        None => open_app(&cli.theme),
    };
    match outcome {
        Ok(code) => code,
        Err(error) => {
            warn(&format!("error: {}", error_report(&error)));
            ExitCode::from(2)
        }
    }
}

/// Prints a line on standard output (see [`show`]).
fn say(text: &str) {
    show(&format!("{text}\n"));
}

/// Prints text on standard output, ignoring a closed one: a reader that stopped early
/// (`| head -1`) or a terminal that is gone is no reason to panic or to stop the work.
fn show(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes());
    let _ = out.flush();
}

/// Prints a line on standard error, ignoring a closed one (the terminal is gone).
fn warn(text: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{text}");
}

/// Writes a job array and the job gathering its results; with `submit`, hands both to
/// sbatch and prints their ids (`<array> job ID`, `final job ID`), else says how to.
/// `array` names the tasks' work, `gather` the final job's, in what is said.
fn hand_to_slurm(
    jobs: &crate::cluster::ArrayAndGather,
    submit: bool,
    (array, gather): (&str, &str),
    out: &Path,
) -> Result<ExitCode> {
    warn(&jobs.write()?);
    if !submit {
        warn(&format!("submit with: {}", jobs.submit_command()));
        return Ok(ExitCode::SUCCESS);
    }
    let ids = jobs.submit()?;
    say(&format!("{array} job {}", ids.array));
    say(&format!("final job {}", ids.gather));
    warn(&format!(
        "submitted: the {array} as job array {}, {gather} as job {} after it; results in {}",
        ids.array,
        ids.gather,
        out.display()
    ));
    Ok(ExitCode::SUCCESS)
}

/// The error and its causes on one line (see [`crate::report::one_line`]).
pub(crate) fn error_report(error: &anyhow::Error) -> String {
    crate::report::one_line(error.as_ref())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_already_quoted_is_not_repeated() {
        let io = std::io::Error::other("disk full");
        let quoting = anyhow::Error::new(crate::mapping::MappingError::Io {
            path: "a.json".into(),
            source: io,
        });
        assert_eq!(error_report(&quoting.context("saving")), "saving: a.json: disk full");
        let plain = anyhow::anyhow!("bad digit").context("reading x.record");
        assert_eq!(error_report(&plain), "reading x.record: bad digit");
    }
}
