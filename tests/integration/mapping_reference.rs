//! The authors' checkpoint imported into our network reproduces their outputs.
//!
//! `best_model_fixtures.json` (shared reference data) holds five windows and the outputs
//! of `best_model.pth` in PyTorch eval mode; its stated tolerance is 1e-5.

use crate::support;

use empathic::mapping::checkpoint::Checkpoint;
use empathic::mapping::model::{NetInput, probabilities};
use serde::Deserialize;

#[derive(Deserialize)]
struct Fixtures {
    tolerance: f64,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    window: Vec<Vec<f32>>,
    logits: Vec<f32>,
    probs: Vec<f32>,
    aux: Vec<f32>,
}

fn assert_close(what: &str, case: usize, got: &[f32], want: &[f32], tolerance: f64) {
    assert_eq!(got.len(), want.len(), "{what} length, case {case}");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let diff = f64::from((g - w).abs());
        assert!(diff <= tolerance, "{what}[{i}] of case {case}: got {g}, want {w} (diff {diff:e})");
    }
}

#[test]
fn imported_reference_checkpoint_reproduces_the_fixtures() {
    let Some(reference) = support::authors_data() else { return };
    let fixtures: Fixtures = serde_json::from_str(
        &std::fs::read_to_string(reference.join("best_model_fixtures.json")).unwrap(),
    )
    .unwrap();
    let checkpoint = Checkpoint::import_pth(&reference.join("best_model.pth"), 0).unwrap();
    let hp = &checkpoint.meta.hyper_params;
    assert_eq!(hp.widths(), [128, 128, 64, 8]);
    assert_eq!((hp.window().before, hp.window().after), (0, 12));
    let net = checkpoint.net().unwrap();
    let windows: Vec<Vec<f32>> = fixtures.cases.iter().map(|c| c.window.concat()).collect();
    let input = NetInput::from_windows(windows.iter().map(Vec::as_slice), net.window()).unwrap();
    let output = net.forward(&input).unwrap();
    let probs = probabilities(&output);
    let rows = output.logit_rows().zip(output.aux_rows()).zip(&probs);
    for (i, (case, ((logits, aux), probs))) in fixtures.cases.iter().zip(rows).enumerate() {
        assert_close("logits", i, logits, &case.logits, fixtures.tolerance);
        assert_close("probs", i, probs, &case.probs, fixtures.tolerance);
        assert_close("aux", i, aux, &case.aux, fixtures.tolerance);
    }
    assert_eq!(probs.len(), fixtures.cases.len());
    let classified = net.classify(&input).unwrap();
    assert_eq!(classified.logits, output.logits);
}

#[test]
fn native_checkpoint_round_trips_and_mismatches_name_the_tensor_or_setting() {
    let Some(reference) = support::authors_data() else { return };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.safetensors");
    let checkpoint = Checkpoint::import_pth(&reference.join("best_model.pth"), 0).unwrap();
    checkpoint.save(&path).unwrap();
    let loaded = Checkpoint::load(&path).unwrap();
    let probe = vec![0.3f32; loaded.meta.hyper_params.window().values()];
    let run = |c: &Checkpoint| {
        let net = c.net().unwrap();
        let input = NetInput::from_windows([probe.as_slice()].into_iter(), net.window()).unwrap();
        net.forward(&input).unwrap().logits
    };
    assert_eq!(run(&checkpoint), run(&loaded));

    // A sidecar whose window disagrees with the tensors names the tensor and both shapes.
    let sidecar = path.with_extension("json");
    let text = std::fs::read_to_string(&sidecar).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["hyper_params"]["window"]["after"] = serde_json::json!(10);
    std::fs::write(&sidecar, serde_json::to_string(&json).unwrap()).unwrap();
    let err = Checkpoint::load(&path).unwrap_err().to_string();
    assert!(
        err.contains("facs_input.weight") && err.contains("[64, 455]") && err.contains("[64, 385]"),
        "{err}"
    );

    // A sidecar with a bad setting names it.
    json["hyper_params"]["window"]["after"] = serde_json::json!(12);
    json["hyper_params"]["dropout"] = serde_json::json!(1.5);
    std::fs::write(&sidecar, serde_json::to_string(&json).unwrap()).unwrap();
    let err = Checkpoint::load(&path).unwrap_err().to_string();
    assert!(err.contains("dropout") && err.contains("model.json"), "{err}");

    // Widths that do not match name the first tensor that differs.
    json["hyper_params"]["dropout"] = serde_json::json!(0.5);
    json["hyper_params"]["widths"] = serde_json::json!([128, 64, 64, 8]);
    std::fs::write(&sidecar, serde_json::to_string(&json).unwrap()).unwrap();
    let err = Checkpoint::load(&path).unwrap_err().to_string();
    assert!(err.contains("hidden.4.weight"), "{err}");

    // Depth 3 leaves the last block's tensors unexplained.
    json["hyper_params"]["widths"] = serde_json::json!([128, 128, 64]);
    std::fs::write(&sidecar, serde_json::to_string(&json).unwrap()).unwrap();
    let err = Checkpoint::load(&path).unwrap_err().to_string();
    assert!(err.contains("out.weight") || err.contains("hidden.12"), "{err}");
}
