//! `empathic session import`: a session made from a `.record` episode (or a robot
//! trajectory) and a separately recorded OpenFace CSV, or from an XDF file.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::cli::args::parse_pace;
use crate::cli::console::say;
use crate::cli::inputs::load_checked;
use crate::cli::numbers;
use crate::robotaxi::episode::STUDY_STEPS_PER_SECOND;
use crate::session::import::{
    ImportSpec, Imported, StepTimes, TrajectoryImportSpec, import, import_trajectory,
    read_step_times,
};
use crate::session::xdf::{self as session_xdf, XdfImportSpec};

#[derive(Debug, Args)]
pub(super) struct ImportArgs {
    #[command(flatten)]
    shown: ImportedEpisode,
    /// The trajectory's table [default: `table.json` beside it].
    #[arg(long, value_name = "FILE", requires = "trajectory")]
    table: Option<PathBuf>,
    /// The OpenFace CSV of the person watching it (recorded separately; `record
    /// --openface` is OpenFace's program, started by empathic).
    #[arg(
        long = "openface-csv",
        value_name = "FILE.csv",
        required_unless_present = "xdf",
        conflicts_with = "xdf"
    )]
    openface: Option<PathBuf>,
    /// With --xdf: the stream to take where the file has several candidates, by name or
    /// type (the OpenFace stream, or empathic's marker stream); may be repeated.
    #[arg(long, value_name = "NAME", requires = "xdf")]
    stream: Vec<String>,
    /// OpenFace's timestamp, in ms, when the episode's first step (or the trajectory's
    /// first sample) was shown: how far into the video it starts; negative if the video
    /// started later.
    #[arg(long, value_name = "N", default_value_t = 0.0, allow_negative_numbers = true)]
    offset_ms: f64,
    /// The face to read in files of several faces (`face_id`; 0 is the first).
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = numbers::count(0_u32, 1000))]
    face: u32,
    #[command(flatten)]
    times: StepTimesArgs,
    /// The participant's id (ASCII letters, digits, `-`, `_`, `.`); an XDF file names its own.
    #[arg(long, value_name = "ID", required_unless_present = "xdf", conflicts_with = "xdf")]
    participant: Option<String>,
    /// Gesture annotations of the reactions (`annotations.json` format).
    #[arg(long, value_name = "FILE.json")]
    annotations: Option<PathBuf>,
    /// The study condition.
    #[arg(long, default_value = "observe")]
    condition: String,
    /// Free-text notes stored with the session.
    #[arg(long, default_value = "")]
    notes: String,
    /// The sessions folder to add the session to (created if needed).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// What the imported reactions watched.
#[derive(Debug, Args)]
#[group(required = true, multiple = false)]
struct ImportedEpisode {
    /// A Robotaxi episode, in the legacy `.record` format.
    #[arg(long, value_name = "FILE.record")]
    record: Option<PathBuf>,
    /// A robot sorting trajectory, shown at its 40 Hz from its first sample.
    #[arg(long, value_name = "FILE.csv")]
    trajectory: Option<PathBuf>,
    /// A whole session in an XDF file: one `session export --xdf` wrote, or LabRecorder's
    /// with an OpenFace stream and empathic's marker stream (empathic-events). Other
    /// streams are kept untouched in the session's extra.xdf.
    #[arg(long, value_name = "FILE.xdf")]
    xdf: Option<PathBuf>,
}

#[derive(Debug, Args)]
#[group(multiple = false, conflicts_with = "trajectory")]
struct StepTimesArgs {
    /// Steps per second the episode was shown at, steadily [default: 1.2].
    #[arg(long, value_name = "R", value_parser = parse_pace)]
    pace: Option<f64>,
    /// When each step was shown: one time in seconds per line, the initial field first.
    #[arg(long, value_name = "FILE")]
    step_times: Option<PathBuf>,
}

pub(super) fn run(args: &ImportArgs) -> Result<ExitCode> {
    anyhow::ensure!(args.offset_ms.is_finite(), "--offset-ms must be a number of milliseconds");
    if let Some(file) = &args.shown.xdf {
        return import_xdf_session(args, file);
    }
    let imported = match (&args.shown.record, &args.shown.trajectory) {
        (_, Some(file)) => import_robot_session(args, file)?,
        (Some(record), None) => import_robotaxi_session(args, record)?,
        (None, None) => bail!("give the episode with --record, --trajectory or --xdf"),
    };
    for warning in &imported.warnings {
        eprintln!("warning: {warning}");
    }
    say(&format!("imported {}", imported.dir.display()));
    Ok(ExitCode::SUCCESS)
}

fn import_xdf_session(args: &ImportArgs, file: &Path) -> Result<ExitCode> {
    let spec = XdfImportSpec { file: file.to_owned(), streams: args.stream.clone() };
    let imported = session_xdf::import(&spec, &args.out)
        .with_context(|| format!("importing {} into {}", file.display(), args.out.display()))?;
    for warning in &imported.warnings {
        eprintln!("warning: {warning}");
    }
    say(&format!("imported {}", imported.dir.display()));
    if !imported.extra.is_empty() {
        say(&format!(
            "other streams kept in {}: {}",
            imported.dir.join(session_xdf::EXTRA_FILE).display(),
            imported.extra.join(", ")
        ));
    }
    Ok(ExitCode::SUCCESS)
}

/// The reactions and participant a CSV import needs (clap requires them without --xdf).
fn csv_import(args: &ImportArgs) -> Result<(PathBuf, String)> {
    let (Some(openface), Some(participant)) = (&args.openface, &args.participant) else {
        bail!("--openface-csv and --participant are needed with --record or --trajectory");
    };
    Ok((openface.clone(), participant.clone()))
}

fn import_robotaxi_session(args: &ImportArgs, record: &Path) -> Result<Imported> {
    let step_times = match (&args.times.step_times, args.times.pace) {
        (Some(path), _) => StepTimes::Given(read_step_times(path)?),
        (None, rate) => {
            StepTimes::Steady { steps_per_second: rate.unwrap_or(STUDY_STEPS_PER_SECOND) }
        }
    };
    let (openface, participant) = csv_import(args)?;
    let spec = ImportSpec {
        record: record.to_owned(),
        openface,
        face: args.face,
        episode_start_s: args.offset_ms / 1000.0,
        step_times,
        participant,
        annotations: args.annotations.clone(),
        condition: args.condition.clone(),
        notes: args.notes.clone(),
    };
    import(&spec, &args.out)
        .with_context(|| format!("importing {} into {}", record.display(), args.out.display()))
}

fn import_robot_session(args: &ImportArgs, file: &Path) -> Result<Imported> {
    let (trajectory, table) = load_checked(file, args.table.as_deref())?;
    let (openface, participant) = csv_import(args)?;
    let spec = TrajectoryImportSpec {
        trajectory,
        table,
        file: file.to_owned(),
        openface,
        face: args.face,
        trajectory_start_s: args.offset_ms / 1000.0,
        participant,
        annotations: args.annotations.clone(),
        condition: args.condition.clone(),
        notes: args.notes.clone(),
    };
    import_trajectory(&spec, &args.out)
        .with_context(|| format!("importing {} into {}", file.display(), args.out.display()))
}
