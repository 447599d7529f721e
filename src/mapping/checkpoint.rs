//! Checkpoints: safetensors weights (the reference's tensor names) plus a JSON sidecar
//! saying what produced them, and the import of the reference's PyTorch checkpoint.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor};
use candle_nn::VarMap;
use serde::{Deserialize, Serialize};

use super::MappingError;
use super::config::{HyperParams, RawHyperParams, WindowSpec};
use super::dataset::Provenance;
use super::model::{ReactionNet, tensor_specs, varmap_from};
use super::train::TrainingRecord;
use crate::reactions::annotations;
use crate::reactions::features::{FAU_LEN, HEAD_LEN};

/// Version of the sidecar's layout; bumped when a field changes meaning.
pub const FORMAT_VERSION: u32 = 1;

/// Where the bundled checkpoint lives in the repository: a `train` output folder holding
/// one final model, trained on the bundled simulated cohort (`models/README.md`).
pub const BUNDLED_PATH: &str = "models/bundled-cohort";
/// How reports and views name the bundled checkpoint.
pub const BUNDLED_NAME: &str = "bundled";
/// The command that made it, run in the repository after removing the folder.
pub const BUNDLED_COMMAND: &str = "empathic train --sessions sessions --epochs 100 \
    --repetitions 1 --seed 1 --stride 5 --out models/bundled-cohort";
const BUNDLED_WEIGHTS: &[u8] = include_bytes!("../../models/bundled-cohort/final_0.safetensors");
const BUNDLED_SIDECAR: &str = include_str!("../../models/bundled-cohort/final_0.json");

/// Everything a checkpoint records besides its tensors (the JSON sidecar).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointMeta {
    pub format_version: u32,
    /// `empathic` version that wrote the checkpoint.
    pub tool_version: String,
    pub hyper_params: HyperParams,
    /// Raw OpenFace rows per pooled frame of the features the model was trained on
    /// (`None` when unknown, as for the imported reference checkpoint).
    pub feature_stride: Option<usize>,
    /// Where the weights came from (a training run, or the imported file).
    pub origin: String,
    /// Seed, data split and loss curves of the training run (`None` when imported).
    pub training: Option<TrainingRecord>,
    /// The data trained on: sessions, whether and how they were simulated, the target
    /// and how its labels were computed (`None` when imported).
    #[serde(default)]
    pub data: Option<Provenance>,
}

/// A reaction mapping ready to run or to train further.
#[derive(Clone)]
pub struct Checkpoint {
    pub meta: CheckpointMeta,
    pub varmap: VarMap,
}

impl std::fmt::Debug for Checkpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Checkpoint").field("meta", &self.meta).finish_non_exhaustive()
    }
}

/// The sidecar of a safetensors file: the same path with the extension `.json`.
pub fn sidecar_path(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

impl Checkpoint {
    /// The network over this checkpoint's tensors.
    pub fn net(&self) -> Result<ReactionNet, MappingError> {
        ReactionNet::from_varmap(&self.meta.hyper_params, &self.varmap)
    }

    /// Writes `path` (safetensors) and its JSON sidecar.
    pub fn save(&self, path: &Path) -> Result<(), MappingError> {
        let tensors: HashMap<String, Tensor> = {
            let data = self.varmap.data().lock().map_err(|_| MappingError::Poisoned)?;
            data.iter().map(|(name, var)| (name.clone(), var.as_tensor().clone())).collect()
        };
        candle_core::safetensors::save(&tensors, path)
            .map_err(|err| checkpoint_error(path, err.to_string()))?;
        let json = serde_json::to_string_pretty(&self.meta)
            .map_err(|err| checkpoint_error(path, err.to_string()))?;
        // The sidecar goes last and whole (a temporary file renamed), so a sidecar that
        // exists belongs to complete weights: an interrupted run trusts what it finds.
        let sidecar = sidecar_path(path);
        let name = sidecar.file_name().map(|n| n.to_string_lossy().into_owned());
        let partial = sidecar.with_file_name(format!(".{}.partial", name.unwrap_or_default()));
        std::fs::write(&partial, json + "\n")
            .map_err(|source| MappingError::Io { path: partial.clone(), source })?;
        std::fs::rename(&partial, &sidecar)
            .map_err(|source| MappingError::Io { path: sidecar, source })
    }

    /// Reads `path` (safetensors) and its sidecar, checking every tensor against the
    /// shapes the sidecar's hyper-parameters need.
    pub fn load(path: &Path) -> Result<Self, MappingError> {
        let sidecar = sidecar_path(path);
        let text = std::fs::read_to_string(&sidecar).map_err(|source| {
            if source.kind() == std::io::ErrorKind::NotFound {
                checkpoint_error(
                    path,
                    format!(
                        "its sidecar {} is missing (a native checkpoint is NAME.safetensors \
                         plus NAME.json; a PyTorch checkpoint must end in .pth or .pt)",
                        sidecar.display()
                    ),
                )
            } else {
                MappingError::Io { path: sidecar.clone(), source }
            }
        })?;
        let bytes = std::fs::read(path)
            .map_err(|source| MappingError::Io { path: path.to_owned(), source })?;
        Self::from_parts(&text, &sidecar, &bytes, path)
    }

    /// The checkpoint from its sidecar's text and its safetensors bytes; the paths name
    /// them in errors.
    fn from_parts(
        sidecar_text: &str,
        sidecar: &Path,
        weights: &[u8],
        path: &Path,
    ) -> Result<Self, MappingError> {
        let meta: CheckpointMeta = serde_json::from_str(sidecar_text)
            .map_err(|err| checkpoint_error(sidecar, err.to_string()))?;
        if meta.format_version != FORMAT_VERSION {
            return Err(checkpoint_error(
                sidecar,
                format!(
                    "setting `format_version` is {}, this tool reads {FORMAT_VERSION}",
                    meta.format_version
                ),
            ));
        }
        let tensors = candle_core::safetensors::load_buffer(weights, &Device::Cpu)
            .map_err(|err| checkpoint_error(path, err.to_string()))?;
        let varmap = checked_varmap(&meta.hyper_params, tensors, false)
            .map_err(|message| checkpoint_error(path, message))?;
        Ok(Self { meta, varmap })
    }

    /// The checkpoint bundled with the project ([`BUNDLED_PATH`]), built into the
    /// binary so it works from any folder.
    pub fn bundled() -> Result<Self, MappingError> {
        let weights = Path::new(BUNDLED_PATH).join("final_0.safetensors");
        let sidecar = sidecar_path(&weights);
        Self::from_parts(BUNDLED_SIDECAR, &sidecar, BUNDLED_WEIGHTS, &weights)
    }

    /// Imports the reference's PyTorch checkpoint (a zip with a pickled state dict).
    ///
    /// Widths and the window length are read from the tensor shapes; the split of the
    /// window into frames before and after the anchor is not recorded in the file, so
    /// `before` is given (the reference uses 0). The training-only settings (dropout,
    /// loss weights, learning rate, batch) are the paper's best ones.
    pub fn import_pth(path: &Path, before: usize) -> Result<Self, MappingError> {
        let tensors: HashMap<String, Tensor> = candle_core::pickle::read_all(path)
            .map_err(|err| checkpoint_error(path, format!("not a PyTorch state dict: {err}")))?
            .into_iter()
            .filter(|(name, _)| !name.ends_with(".num_batches_tracked"))
            .collect();
        let hyper_params = infer_hyper_params(&tensors, before)
            .map_err(|message| checkpoint_error(path, message))?;
        let varmap = checked_varmap(&hyper_params, tensors, true)
            .map_err(|message| checkpoint_error(path, message))?;
        let meta = CheckpointMeta {
            format_version: FORMAT_VERSION,
            tool_version: env!("CARGO_PKG_VERSION").to_owned(),
            hyper_params,
            feature_stride: None,
            origin: format!("imported from {}", path.display()),
            training: None,
            data: None,
        };
        Ok(Self { meta, varmap })
    }

    /// Loads a native checkpoint, or imports a `.pth` file (with `k = 0`).
    pub fn open(path: &Path) -> Result<Self, MappingError> {
        if path.extension().is_some_and(|ext| ext == "pth" || ext == "pt") {
            Self::import_pth(path, 0)
        } else {
            Self::load(path)
        }
    }
}

fn checkpoint_error(path: &Path, message: String) -> MappingError {
    MappingError::File { path: path.to_owned(), message }
}

/// The shape of `name`, or a message saying it is missing.
fn dims<'a>(tensors: &'a HashMap<String, Tensor>, name: &str) -> Result<&'a [usize], String> {
    tensors.get(name).map(Tensor::dims).ok_or_else(|| format!("tensor `{name}` is missing"))
}

/// Reads widths and window length from the reference's tensor shapes.
fn infer_hyper_params(
    tensors: &HashMap<String, Tensor>,
    before: usize,
) -> Result<HyperParams, String> {
    let matrix = |name: &str| match dims(tensors, name)? {
        &[outputs, inputs] => Ok((outputs, inputs)),
        other => Err(format!("tensor `{name}` has shape {other:?}, expected a matrix")),
    };
    let (fau_embed, fau_inputs) = matrix("facs_input.weight")?;
    let (head_embed, _) = matrix("pose_input.weight")?;
    if fau_inputs % FAU_LEN != 0 || fau_inputs / FAU_LEN <= before {
        return Err(format!(
            "tensor `facs_input.weight` has {fau_inputs} inputs: not a whole number of frames of {FAU_LEN} FAU values with more than {before} before the anchor"
        ));
    }
    let frames = fau_inputs / FAU_LEN;
    let mut widths = Vec::new();
    while let Ok((width, _)) = matrix(&format!("hidden.{}.weight", 4 * widths.len())) {
        widths.push(width);
    }
    let raw = RawHyperParams {
        window: WindowSpec { before, after: frames - 1 - before },
        fau_embed,
        head_embed,
        widths,
        ..RawHyperParams::paper()
    };
    raw.check().map_err(|err| format!("the tensor shapes give invalid hyper-parameters: {err} (FAU {FAU_LEN}, head {HEAD_LEN}, annotation {} values per frame)", annotations::CHANNELS))
}

/// Checks that `tensors` holds exactly the network's tensors with the shapes `hp` needs,
/// and puts them into a [`VarMap`].
fn checked_varmap(
    hp: &HyperParams,
    mut tensors: HashMap<String, Tensor>,
    lenient_dtype: bool,
) -> Result<VarMap, String> {
    let specs = tensor_specs(hp);
    let mut values = Vec::with_capacity(specs.len());
    for spec in specs {
        let tensor = tensors.remove(&spec.name).ok_or_else(|| {
            format!(
                "tensor `{}` is missing (the hyper-parameters need shape {:?})",
                spec.name, spec.shape
            )
        })?;
        if tensor.dims() != spec.shape.as_slice() {
            return Err(format!(
                "tensor `{}` has shape {:?}, but window {}+1+{}, embeddings {}/{} and widths {:?} need {:?}",
                spec.name,
                tensor.dims(),
                hp.window.before,
                hp.window.after,
                hp.fau_embed,
                hp.head_embed,
                hp.widths(),
                spec.shape
            ));
        }
        if tensor.dtype() != DType::F32 && !lenient_dtype {
            return Err(format!("tensor `{}` is {:?}, expected f32", spec.name, tensor.dtype()));
        }
        let flat = tensor
            .to_dtype(DType::F32)
            .and_then(|t| t.flatten_all())
            .and_then(|t| t.to_vec1::<f32>())
            .map_err(|err| format!("tensor `{}`: {err}", spec.name))?;
        values.push((spec.name, flat, spec.shape));
    }
    let mut extra: Vec<&String> = tensors.keys().collect();
    extra.sort();
    if let Some(name) = extra.first() {
        return Err(format!(
            "tensor `{name}` is not part of a network with these hyper-parameters"
        ));
    }
    varmap_from(values.into_iter()).map_err(|err| err.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_checkpoint_is_the_one_in_the_repository() {
        let bundled = Checkpoint::bundled().unwrap();
        let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join(BUNDLED_PATH);
        let on_disk = Checkpoint::load(&folder.join("final_0.safetensors")).unwrap();
        assert_eq!(bundled.meta.feature_stride, Some(5));
        assert_eq!(
            serde_json::to_value(&bundled.meta).unwrap(),
            serde_json::to_value(&on_disk.meta).unwrap()
        );
        let provenance = bundled.meta.data.as_ref().unwrap();
        assert!(provenance.statement().starts_with("SIMULATED"), "{}", provenance.statement());
        bundled.net().unwrap();
    }
}
