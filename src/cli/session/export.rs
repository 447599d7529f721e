//! `empathic session export`: a session's episode as `.record`, its features or windows
//! as CSV, or the whole session as XDF.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::Args;

use crate::cli::console::{say, write_new_file};
use crate::cli::numbers;
use crate::reactions::features::Stride;
use crate::reactions::windows::WindowSpec;
use crate::session::xdf as session_xdf;
use crate::session::{Session, export};

#[derive(Debug, Args)]
pub(super) struct ExportArgs {
    /// The session folder.
    session: PathBuf,
    #[command(flatten)]
    outputs: ExportOutputs,
    /// Emit a pooled frame every S data rows (features and windows).
    #[arg(long, value_name = "S", default_value_t = Stride::DEFAULT.rows(),
          value_parser = numbers::count(1_usize, 1000))]
    stride: usize,
    /// Pooled frames before the anchor in each window (k).
    #[arg(long, value_name = "K", default_value_t = WindowSpec::REFERENCE.before,
          value_parser = numbers::count(0_usize, 1000))]
    window_before: usize,
    /// Pooled frames after the anchor in each window (l).
    #[arg(long, value_name = "L", default_value_t = WindowSpec::REFERENCE.after,
          value_parser = numbers::count(0_usize, 1000))]
    window_after: usize,
}

#[derive(Debug, Args)]
#[group(required = true, multiple = true)]
struct ExportOutputs {
    /// The episode as a legacy `.record` file.
    #[arg(long, value_name = "FILE.record")]
    record: Option<PathBuf>,
    /// The pooled feature frames as CSV.
    #[arg(long, value_name = "FILE.csv")]
    features: Option<PathBuf>,
    /// The model input window around each reward event as CSV.
    #[arg(long, value_name = "FILE.csv")]
    windows: Option<PathBuf>,
    /// The whole session as one XDF file (pyxdf, MNE-Python and EEGLAB read it): its
    /// OpenFace frames, events, robot trajectory and beliefs as streams.
    #[arg(long, value_name = "FILE.xdf")]
    xdf: Option<PathBuf>,
}

pub(super) fn run(args: &ExportArgs) -> Result<ExitCode> {
    let session = Session::open(&args.session)?;
    for note in &session.recovered {
        eprintln!("note: {note}");
    }
    let stride = Stride::new(args.stride)?;
    if let Some(path) = &args.outputs.record {
        if session.sorting.is_some() {
            bail!(
                "{} is a robot sorting session: it has no Robotaxi episode to write as .record \
                 (its trajectory is {} inside it)",
                session.dir.display(),
                crate::session::format::TRAJECTORY_FILE
            );
        }
        write_new_file(path, export::record_text(&session).as_bytes())?;
        say(&format!("wrote {}", path.display()));
    }
    if let Some(path) = &args.outputs.features {
        write_new_file(path, export::features_csv(&session, stride)?.as_bytes())?;
        say(&format!("wrote {}", path.display()));
    }
    if let Some(path) = &args.outputs.xdf {
        write_new_file(path, &session_xdf::export(&session)?)?;
        say(&format!("wrote {}", path.display()));
    }
    if let Some(path) = &args.outputs.windows {
        let spec = WindowSpec { before: args.window_before, after: args.window_after };
        write_new_file(path, export::windows_csv(&session, stride, spec)?.as_bytes())?;
        say(&format!("wrote {}", path.display()));
    }
    Ok(ExitCode::SUCCESS)
}
