//! Opening reaction mappings: a checkpoint with the stride its windows need, or the
//! final models of a `train` run.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::mapping::checkpoint::{BUNDLED_PATH, Checkpoint};
use crate::reactions::features::Stride;

/// The reference's live detector pooled at every row; imported checkpoints record no
/// stride, so theirs is assumed.
const REFERENCE_STRIDE: usize = 1;

/// Loads a checkpoint (native or the reference's `.pth`, or the first final model of a
/// `train` output folder; `None`: the bundled one) and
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
        Some(run) if run.is_dir() => {
            let first = run_models(run)?.swap_remove(0);
            (load_checkpoint(&first)?, first.display().to_string())
        }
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

/// The mappings that score, and how to name them in a report.
pub(crate) struct Models {
    pub checkpoints: Vec<Checkpoint>,
    pub stride: Stride,
    pub description: String,
}

impl Models {
    /// A run folder's final models, a checkpoint file, or the bundled checkpoint.
    pub fn load(model: Option<&Path>) -> Result<Self> {
        let Some(path) = model else {
            let checkpoint = Checkpoint::bundled()?;
            let stride = Stride::new(checkpoint.meta.feature_stride.unwrap_or(REFERENCE_STRIDE))?;
            return Ok(Self {
                checkpoints: vec![checkpoint],
                stride,
                description: format!(
                    "the checkpoint bundled with empathic ({}), trained on the bundled \
                     SIMULATED cohort by `{}`",
                    crate::mapping::checkpoint::BUNDLED_PATH,
                    crate::mapping::checkpoint::BUNDLED_COMMAND
                ),
            });
        };
        let files = if path.is_dir() { run_models(path)? } else { vec![path.to_owned()] };
        let checkpoints = files
            .iter()
            .map(|file| {
                Checkpoint::open(file).with_context(|| format!("loading {}", file.display()))
            })
            .collect::<Result<Vec<_>>>()?;
        let strides: Vec<usize> =
            checkpoints.iter().map(|c| c.meta.feature_stride.unwrap_or(REFERENCE_STRIDE)).collect();
        if strides.iter().any(|&s| s != strides[0]) {
            bail!("{}: its models were trained at different strides {strides:?}", path.display());
        }
        let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        Ok(Self {
            checkpoints,
            stride: Stride::new(strides[0])?,
            description: format!("{} model(s): {}", names.len(), names.join(", ")),
        })
    }
}

/// The final models `final_N.safetensors` of a `train` output folder, in order.
fn run_models(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|entry| entry.path())
        .filter(|path| {
            let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
            name.is_some_and(|n| n.starts_with("final_") && n.ends_with(".safetensors"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        bail!(
            "{} holds no final models (final_N.safetensors): give a finished `empathic train` \
             output folder or a checkpoint file",
            dir.display()
        );
    }
    Ok(files)
}
