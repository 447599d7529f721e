//! `empathic sorting`: the robot sorting task's trajectories: write the built-in ones,
//! check trajectory files, play one back.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};

use super::args::{PRINTED_FRAME_SIZE, ViewArgs, parse_size};
use super::console::{error_report, say, show, write_new_file};
use super::inputs::load_checked;
use crate::app::action::Action;
use crate::app::trajectory::TrajectoryPlayback;
use crate::app::view::View as _;
use crate::app::view_id::ViewId;
use crate::session::format::TABLE_FILE;
use crate::sorting::builtin::builtin;
use crate::sorting::table::Table;
use crate::sorting::trajectory::RobotEvent;
use crate::ui::trajectory::TrajectoryView;

/// The layout file trajectories are read with unless `--table` names another.
#[derive(Debug, Args)]
pub struct SortingArgs {
    #[command(subcommand)]
    command: SortingCommand,
}

#[derive(Debug, Subcommand)]
enum SortingCommand {
    /// Write the table layout and the eight built-in trajectories into a folder.
    #[command(
        after_help = "Examples:\n  # The table and the eight trajectories, to edit.\n  empathic sorting generate --out trajectories"
    )]
    Generate(GenerateArgs),
    /// Check trajectory files against the rules and their table.
    #[command(
        after_help = "Examples:\n  # Check edited trajectories.\n  empathic sorting check trajectories/recycle-can.csv"
    )]
    Check(CheckArgs),
    /// Play a trajectory back in the terminal.
    #[command(
        after_help = "Examples:\n  # Play a trajectory in the terminal.\n  empathic sorting play sessions/sorting/wrong-then-can.csv\n  # Print its frame at 6 s as text.\n  empathic sorting play sessions/sorting/wrong-then-can.csv --render-at 6"
    )]
    Play(PlayArgs),
}

#[derive(Debug, Args)]
struct GenerateArgs {
    /// The folder to write `table.json` and `<trajectory>.csv` into (created if
    /// needed; existing files are never overwritten).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// Which table a trajectory is on.
#[derive(Debug, Args)]
struct TableArg {
    /// The table layout [default: `table.json` beside the trajectory file].
    #[arg(long, value_name = "FILE")]
    table: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct CheckArgs {
    /// Trajectory files (`.csv`, 40 Hz samples).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    #[command(flatten)]
    table: TableArg,
}

#[derive(Debug, Args)]
struct PlayArgs {
    #[command(flatten)]
    pub(super) view: ViewArgs,
    /// A trajectory file.
    file: PathBuf,
    #[command(flatten)]
    table: TableArg,
    /// Print the frame at this time (seconds) as text instead of opening the view.
    #[arg(long, value_name = "SECONDS")]
    render_at: Option<f64>,
    /// Size of the printed frame.
    #[arg(long, value_name = "WxH", default_value = PRINTED_FRAME_SIZE, value_parser = parse_size)]
    size: (u16, u16),
}

pub fn run(args: SortingArgs) -> Result<ExitCode> {
    match args.command {
        SortingCommand::Generate(args) => generate(&args.out),
        SortingCommand::Check(args) => Ok(check(&args)),
        SortingCommand::Play(args) => play(&args),
    }
}

fn generate(out: &Path) -> Result<ExitCode> {
    let trajectories = builtin()?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    write_new_file(&out.join(TABLE_FILE), Table::standard().to_json().as_bytes())?;
    for trajectory in &trajectories {
        write_new_file(
            &out.join(format!("{}.csv", trajectory.id)),
            trajectory.to_csv().as_bytes(),
        )?;
        say(&format!(
            "{}.csv: {:.2} s, return {:+}",
            trajectory.id,
            trajectory.duration_s(),
            trajectory.total_return()
        ));
    }
    say(&format!(
        "wrote {TABLE_FILE} and {} trajectories into {}",
        trajectories.len(),
        out.display()
    ));
    Ok(ExitCode::SUCCESS)
}

fn check(args: &CheckArgs) -> ExitCode {
    let mut failed = 0;
    for file in &args.files {
        match load_checked(file, args.table.table.as_deref()) {
            Ok((trajectory, table)) => {
                let events = trajectory.events(&table);
                let changes = events.iter().filter(|(_, e)| *e == RobotEvent::ChangesPlan).count();
                say(&format!(
                    "{}: {} samples, {:.2} s, return {:+}, {changes} plan {}",
                    file.display(),
                    trajectory.samples.len(),
                    trajectory.duration_s(),
                    trajectory.total_return(),
                    if changes == 1 { "change" } else { "changes" }
                ));
            }
            Err(error) => {
                failed += 1;
                say(&format!("{}: UNUSABLE: {}", file.display(), error_report(&error)));
            }
        }
    }
    say(&format!("total: {} files, {failed} unusable", args.files.len()));
    if failed == 0 { ExitCode::SUCCESS } else { ExitCode::from(1) }
}

fn play(args: &PlayArgs) -> Result<ExitCode> {
    let theme = args.view.theme.load()?;
    let (trajectory, table) = load_checked(&args.file, args.table.table.as_deref())?;
    let mut state = TrajectoryPlayback::new(trajectory.id.clone(), trajectory, table);
    if let Some(time_s) = args.render_at {
        if !(0.0..=state.duration_s()).contains(&time_s) {
            bail!(
                "--render-at {time_s} is outside the trajectory's 0 to {:.2} s",
                state.duration_s()
            );
        }
        state.seek_time(time_s);
        let (width, height) = args.size;
        show(&crate::ui::render_to_text(TrajectoryView::playback(&state, &theme), width, height));
        return Ok(ExitCode::SUCCESS);
    }
    let _ = state.update(Action::TogglePlay);
    let mut app = super::app::start()?;
    app.views.sorting = state;
    let (_, ending) = super::app::open(app, ViewId::Sorting, &args.view)?;
    Ok(ending.exit_code())
}
