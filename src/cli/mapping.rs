//! `empathic predict` and `empathic train`: a reaction mapping run over an OpenFace CSV,
//! and trained on sessions.

mod train;

pub use train::{TrainArgs, train};

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;

use crate::mapping::checkpoint::Checkpoint;
use crate::mapping::predict::{output_columns, predict_outputs};
use crate::reactions::features::{Stride, extract};
use crate::reactions::openface::read_csv;

/// The reference's live detector pooled at every row; imported checkpoints record no
/// stride, so theirs is assumed.
const REFERENCE_STRIDE: usize = 1;

/// Arguments of `empathic predict`.
#[derive(Debug, Args)]
pub struct PredictArgs {
    /// A native checkpoint (`.safetensors` with its `.json` sidecar) or the reference's
    /// PyTorch `.pth` file.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: PathBuf,
    /// OpenFace FeatureExtraction CSV.
    #[arg(value_name = "OPENFACE.csv")]
    pub file: PathBuf,
    /// Pool every S data rows; must match the checkpoint's stride when it records one
    /// (default: the checkpoint's, or 1 for the reference checkpoint).
    #[arg(long, value_name = "S")]
    pub stride: Option<usize>,
}

/// Prints `frame,p_minus5,p_minus1,p_plus6`, then one line per full window: the anchor's
/// raw frame number and the three class probabilities (for a checkpoint of another
/// target: its class probabilities, or its value, under its own column names).
pub fn run(args: PredictArgs) -> anyhow::Result<ExitCode> {
    let PredictArgs { checkpoint: path, file, stride } = args;
    let checkpoint = Checkpoint::open(&path)
        .with_context(|| format!("loading the checkpoint {}", path.display()))?;
    let stride = match (checkpoint.meta.feature_stride, stride) {
        (Some(trained), Some(asked)) if trained != asked => bail!(
            "--stride {asked} does not fit the checkpoint: setting `feature_stride` is {trained} in {} \
             (its windows span {trained}-row pooled frames)",
            path.display()
        ),
        (Some(trained), _) => trained,
        (None, asked) => asked.unwrap_or(REFERENCE_STRIDE),
    };
    let stride = Stride::new(stride)?;
    let recording = read_csv(&file)?;
    if let Some(torn) = &recording.torn_final_line {
        eprintln!("warning: {torn}");
    }
    let net = checkpoint.net()?;
    let outputs = predict_outputs(&net, &extract(&recording.frames, stride))?;
    super::print_stdout("predictions", |out| {
        writeln!(out, "frame,{}", output_columns(net.target()).join(","))?;
        for output in &outputs {
            let values: Vec<String> = output.values.iter().map(f32::to_string).collect();
            writeln!(out, "{},{}", output.frame, values.join(","))?;
        }
        Ok(())
    })
}
