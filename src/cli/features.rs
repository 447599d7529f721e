//! `empathic features`: an OpenFace CSV's pooled feature frames as CSV on stdout.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use super::console::stream_stdout;
use super::inputs::{open_openface, openface_left_out, warn_openface};
use super::numbers;

use crate::reactions::features::{Stride, feature_names, pool};

/// Arguments of `empathic features`.
#[derive(Debug, Args)]
pub struct FeaturesArgs {
    /// OpenFace FeatureExtraction CSV (full output or a `-aus -pose` run).
    pub file: PathBuf,
    /// Emit a pooled frame every S data rows (1 = the reference live detector).
    #[arg(long, value_name = "S", default_value_t = Stride::DEFAULT.rows(),
          value_parser = numbers::count(1_usize, 1000))]
    pub stride: usize,
    /// The face to read in files of several faces (`face_id`; 0 is the first).
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = numbers::count(0_u32, 1000))]
    pub face: u32,
}

/// Writes a header, then per pooled frame the raw `frame` number and the 89 values at
/// full precision, each as soon as its row is read.
pub fn run(args: FeaturesArgs) -> anyhow::Result<ExitCode> {
    let FeaturesArgs { file, stride, face } = args;
    let stride = Stride::new(stride)?;
    let mut frames = open_openface(&file, face)?;
    let mut pooled = pool(frames.by_ref(), stride);
    // Nothing is written before the first pooled frame: a file without one, or with a
    // mistake before it, leaves the output empty.
    let Some(first) = pooled.next().transpose()? else {
        drop(pooled);
        let left_out = openface_left_out(&frames);
        let why = match frames.kept() {
            0 => format!("no data row of face {face} after the header"),
            rows => format!(
                "none of its {} of face {face} was tracked (`success` 0)",
                crate::report::counted(rows, "row", "rows")
            ),
        };
        let none = anyhow::anyhow!("{}: no feature frame to write: {why}", file.display());
        return Err(left_out.under(none, Vec::new()));
    };
    let written = stream_stdout("features", |out| {
        writeln!(out, "frame,{}", feature_names().join(","))?;
        for pooled in std::iter::once(Ok(first)).chain(pooled) {
            let pooled = pooled?;
            write!(out, "{}", pooled.frame)?;
            for value in pooled.values {
                write!(out, ",{value}")?;
            }
            writeln!(out)?;
        }
        Ok(())
    })?;
    warn_openface(&frames);
    Ok(written)
}
