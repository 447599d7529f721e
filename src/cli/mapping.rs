//! `empathic predict` and `empathic train`: a reaction mapping run over an OpenFace CSV,
//! and trained on sessions: here (`train`, its arguments and progress) or as a Slurm
//! job array (`slurm`).

mod slurm;
mod train;

pub use train::TrainArgs;

use train::{OpenRun, run_settings, train_in_view};

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;

use super::checkpoints::open_checkpoint;
use super::console::stream_stdout;
use super::inputs::{open_openface, openface_left_out, warn_openface};
use super::numbers;

use crate::mapping::config::Target;
use crate::mapping::predict::{OutputStream, output_columns};
use crate::reactions::features::{Stride, pool};

/// Arguments of `empathic predict`.
#[derive(Debug, Args)]
pub struct PredictArgs {
    /// The reaction mapping: a `train` output folder (its first final model), a native
    /// checkpoint (`.safetensors` with its `.json` sidecar) or the reference's PyTorch
    /// `.pth` file.
    #[arg(long, value_name = "RUN|FILE")]
    pub model: PathBuf,
    /// OpenFace FeatureExtraction CSV.
    #[arg(value_name = "OPENFACE.csv")]
    pub file: PathBuf,
    /// Pool every S data rows; must match the checkpoint's stride when it records one
    /// (default: the checkpoint's, or 1 for the reference checkpoint).
    #[arg(long, value_name = "S", value_parser = numbers::count(1_usize, 1000))]
    pub stride: Option<usize>,
    /// The face to read in files of several faces (`face_id`; 0 is the first).
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = numbers::count(0_u32, 1000))]
    pub face: u32,
}

/// Prints `frame,p_minus5,p_minus1,p_plus6`, then one line per full window: the anchor's
/// raw frame number and the three class probabilities (for a checkpoint of another
/// target: its class probabilities, or its value, under its own column names).
pub fn run(args: PredictArgs) -> anyhow::Result<ExitCode> {
    let PredictArgs { model: path, file, stride, face } = args;
    let (checkpoint, stride) = open_checkpoint(Some(&path), stride)?;
    let mut frames = open_openface(&file, face)?;
    let net = checkpoint.net()?;
    let pooled = pool(frames.by_ref(), stride).map(|frame| frame.map_err(anyhow::Error::from));
    let mut outputs = OutputStream::new(&net, pooled);
    // Nothing is written before the first output: a file too short for a window, or
    // with a mistake before it, leaves the output empty.
    let Some(first) = outputs.next().transpose()? else {
        let pooled = outputs.frames_read();
        drop(outputs);
        let too_short = anyhow::anyhow!(
            "{}: {pooled} pooled frames at stride {} ({} rows of face {face}), fewer than the {} \
             frames of the checkpoint's window: no full window to predict",
            file.display(),
            stride.rows(),
            frames.kept(),
            net.window().frames()
        );
        return Err(openface_left_out(&frames).under(too_short, Vec::new()));
    };
    let written = stream_stdout("predictions", |out| {
        writeln!(out, "frame,{}", output_columns(net.target()).join(","))?;
        for output in std::iter::once(Ok(first)).chain(outputs) {
            let output = output?;
            let values: Vec<String> = output.values.iter().map(f32::to_string).collect();
            writeln!(out, "{},{}", output.frame, values.join(","))?;
        }
        Ok(())
    })?;
    warn_openface(&frames);
    Ok(written)
}

/// Trains under the protocol: opens the sessions, builds the cohort (reporting what is
/// left out and why), then searches and trains the final models into `--out`,
/// continuing an interrupted run of the same settings. With `--slurm` it writes the
/// search as a job array instead, with `--trial` runs one trial of it, and `--resume`
/// finishes such a run; `--view` trains in the application's Train view.
pub fn train(args: &TrainArgs) -> anyhow::Result<ExitCode> {
    if let Some(run) = &args.resume {
        return slurm::resume(run);
    }
    if args.output.view {
        let settings = run_settings(&args.protocol, Target::from(args.data.target));
        let stride = Stride::new(args.data.stride)?;
        let out = args.output.out.clone().context("--out DIR is needed")?;
        return train_in_view(&args.data, settings, stride, out, &args.view);
    }
    if let (Some(trial), Some(trials)) = (args.cluster.trial, args.protocol.search) {
        if trial >= trials {
            bail!("--trial {trial} is not in a search of {trials} trials (0 to {})", trials - 1);
        }
    }
    let run = OpenRun::open(args)?;
    if args.cluster.slurm {
        return slurm::write_jobs(args, &run);
    }
    if let Some(trial) = args.cluster.trial {
        return slurm::run_task(&run, trial);
    }
    run.train(args.output.json)
}
