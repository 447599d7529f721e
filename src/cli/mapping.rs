//! `empathic predict` and `empathic train`: a reaction mapping run over an OpenFace CSV,
//! and trained on sessions.

mod slurm;
mod train;

pub use train::{TrainArgs, train};

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;

use crate::mapping::checkpoint::{BUNDLED_PATH, Checkpoint};
use crate::mapping::predict::{output_columns, predict_outputs};
use crate::reactions::features::{Stride, extract};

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
    /// The face to read in files of several faces (`face_id`; 0 is the first).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub face: u32,
}

/// Loads a checkpoint (native or the reference's `.pth`; `None`: the bundled one) and
/// the stride its windows need: the one it records, which `asked` must match, or the
/// reference's 1.
pub(super) fn open_checkpoint(
    path: Option<&std::path::Path>,
    asked: Option<usize>,
) -> anyhow::Result<(Checkpoint, Stride)> {
    if let Some(asked) = asked {
        Stride::new(asked)?;
    }
    let (checkpoint, name) = match path {
        Some(path) => (load_checkpoint(path)?, path.display().to_string()),
        None => (Checkpoint::bundled()?, format!("the bundled checkpoint {BUNDLED_PATH}")),
    };
    let stride = match (checkpoint.meta.feature_stride, asked) {
        (Some(trained), Some(asked)) if trained != asked => bail!(
            "--stride {asked} does not fit the checkpoint: setting `feature_stride` is {trained} in {name} \
             (its windows span {trained}-row pooled frames)"
        ),
        (None, Some(asked)) if asked != REFERENCE_STRIDE => bail!(
            "--stride {asked} does not fit {name}: the authors' checkpoint was trained on the live \
             detector's pooled frames, one per row (stride {REFERENCE_STRIDE}); leave --stride out"
        ),
        (Some(trained), _) => trained,
        (None, _) => REFERENCE_STRIDE,
    };
    Ok((checkpoint, Stride::new(stride)?))
}

fn load_checkpoint(path: &std::path::Path) -> anyhow::Result<Checkpoint> {
    if path.extension().is_some_and(|ext| ext == "json") {
        bail!(
            "{} is a checkpoint's sidecar (its settings); give the weights, {}, and the \
             sidecar is read beside them",
            path.display(),
            path.with_extension("safetensors").display()
        );
    }
    Checkpoint::open(path).with_context(|| format!("loading the checkpoint {}", path.display()))
}

/// Prints `frame,p_minus5,p_minus1,p_plus6`, then one line per full window: the anchor's
/// raw frame number and the three class probabilities (for a checkpoint of another
/// target: its class probabilities, or its value, under its own column names).
pub fn run(args: PredictArgs) -> anyhow::Result<ExitCode> {
    let PredictArgs { checkpoint: path, file, stride, face } = args;
    let (checkpoint, stride) = open_checkpoint(Some(&path), stride)?;
    let recording = super::read_openface(&file, face)?;
    let net = checkpoint.net()?;
    let frames = extract(&recording.frames, stride);
    let window = net.window().frames();
    if frames.len() < window {
        bail!(
            "{}: {} pooled frames at stride {} ({} rows of face {face}), fewer than the {window} \
             frames of the checkpoint's window: no full window to predict",
            file.display(),
            frames.len(),
            stride.rows(),
            recording.frames.len()
        );
    }
    let outputs = predict_outputs(&net, &frames)?;
    super::print_stdout("predictions", |out| {
        writeln!(out, "frame,{}", output_columns(net.target()).join(","))?;
        for output in &outputs {
            let values: Vec<String> = output.values.iter().map(f32::to_string).collect();
            writeln!(out, "{},{}", output.frame, values.join(","))?;
        }
        Ok(())
    })
}
