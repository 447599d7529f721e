//! `empathic predict` with the authors' checkpoint on real OpenFace recordings.

use crate::support;

use empathic::mapping::checkpoint::Checkpoint;
use empathic::mapping::model::{NetInput, probabilities};
use support::{empathic, stderr, stdout};

/// The features fixtures have no header line.
fn values(csv: &str) -> Vec<Vec<f64>> {
    csv.lines().map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect()
}

fn parse(csv: &str) -> (String, Vec<Vec<f64>>) {
    let (header, body) = csv.split_once('\n').unwrap();
    let rows = body.lines().map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    (header.to_owned(), rows)
}

#[test]
fn predict_runs_the_reference_checkpoint_on_real_recordings() {
    let Some(reference) = support::authors_data() else { return };
    let pth = reference.join("best_model.pth");
    for name in ["pyfeat_test", "facsvatar_demo"] {
        let csv = reference.join(format!("openface/{name}.csv"));
        let output =
            empathic(&["predict", "--model", pth.to_str().unwrap(), csv.to_str().unwrap()]);
        assert!(output.status.success(), "{}", stderr(&output));
        let (header, rows) = parse(&stdout(&output));
        assert_eq!(header, "frame,p_minus5,p_minus1,p_plus6");
        // Stride 1 (the reference's): one pooled frame per row, 12 frames of look-ahead.
        let features = std::fs::read_to_string(
            reference.join(format!("openface/{name}.features.stride1.csv")),
        )
        .unwrap();
        let pooled = values(&features);
        assert_eq!(rows.len(), pooled.len() - 12, "{name}");
        for (row, frame) in rows.iter().zip(&pooled) {
            assert!((row[0] - frame[0]).abs() < 1e-9, "anchor frame numbers of {name}");
            assert!((row[1] + row[2] + row[3] - 1.0).abs() < 1e-5);
        }
        // The first row is the network on the first 13 pooled frames of the features fixture.
        let checkpoint = Checkpoint::import_pth(&pth, 0).unwrap();
        let net = checkpoint.net().unwrap();
        let window: Vec<f32> =
            pooled[..13].iter().flat_map(|f| f[1..].iter().map(|&v| v as f32)).collect();
        let input = NetInput::from_windows([window.as_slice()].into_iter(), net.window()).unwrap();
        let want = probabilities(&net.classify(&input).unwrap())[0];
        for (got, want) in rows[0][1..].iter().zip(want) {
            assert!((got - f64::from(want)).abs() < 1e-5, "{name}: {got} vs {want}");
        }
    }
}

#[test]
fn predict_refuses_a_stride_the_checkpoint_was_not_trained_on() {
    let Some(reference) = support::authors_data() else { return };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("strided.safetensors");
    let mut checkpoint = Checkpoint::import_pth(&reference.join("best_model.pth"), 0).unwrap();
    checkpoint.meta.feature_stride = Some(5);
    checkpoint.save(&path).unwrap();
    let csv = reference.join("openface/pyfeat_test.csv");
    let output = empathic(&[
        "predict",
        "--model",
        path.to_str().unwrap(),
        csv.to_str().unwrap(),
        "--stride",
        "3",
    ]);
    assert_eq!(output.status.code(), Some(2));
    let message = stderr(&output);
    assert!(
        message.contains("feature_stride") && message.contains("strided.safetensors"),
        "{message}"
    );
    let output = empathic(&["predict", "--model", path.to_str().unwrap(), csv.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let (_, rows) = parse(&stdout(&output));
    let pooled = values(
        &std::fs::read_to_string(reference.join("openface/pyfeat_test.features.stride5.csv"))
            .unwrap(),
    );
    assert_eq!(rows.len(), pooled.len() - 12);
}

#[test]
fn help_is_stable() {
    insta::assert_snapshot!(stdout(&empathic(&["predict", "--help"])));
}

#[test]
fn train_help_is_stable() {
    insta::assert_snapshot!(stdout(&empathic(&["train", "--help"])));
}

#[test]
fn a_checkpoint_without_its_sidecar_says_what_is_missing() {
    let Some(reference) = support::authors_data() else { return };
    let dir = tempfile::tempdir().unwrap();
    let weights = dir.path().join("model.bin");
    std::fs::write(&weights, b"not weights").unwrap();
    let csv = reference.join("openface/pyfeat_test.csv");
    let output =
        empathic(&["predict", "--model", weights.to_str().unwrap(), csv.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    let message = stderr(&output);
    assert!(
        message.contains("its sidecar") && message.contains("model.json is missing"),
        "{message}"
    );
    assert_eq!(message.matches("model.json").count(), 1, "{message}");
}

#[test]
fn predict_mistakes_say_what_the_file_is_and_print_nothing() {
    let Some(reference) = support::authors_data() else { return };
    let dir = tempfile::tempdir().unwrap();
    let pth = reference.join("best_model.pth");
    let csv = reference.join("openface/pyfeat_test.csv");
    let sidecar = dir.path().join("final_0.json");
    std::fs::write(&sidecar, "{}").unwrap();
    let short = dir.path().join("short.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let first_rows: Vec<&str> = text.lines().take(6).collect();
    std::fs::write(&short, first_rows.join("\n") + "\n").unwrap();
    let cases: [(&[&str], &str); 4] = [
        (
            &["--model", sidecar.to_str().unwrap(), csv.to_str().unwrap()],
            "final_0.json is a checkpoint's sidecar (its settings); give the weights",
        ),
        (&["--model", pth.to_str().unwrap(), csv.to_str().unwrap(), "--stride", "0"], "stride"),
        (
            &["--model", pth.to_str().unwrap(), csv.to_str().unwrap(), "--stride", "5"],
            "the authors' checkpoint was trained on the live detector's pooled frames, one per row (stride 1)",
        ),
        (
            &["--model", pth.to_str().unwrap(), short.to_str().unwrap()],
            "short.csv: 5 pooled frames at stride 1 (5 rows of face 0), fewer than the 13 frames",
        ),
    ];
    for (args, expected) in cases {
        let output = empathic(&[&["predict"], args].concat());
        assert_eq!(output.status.code(), Some(2), "{args:?}");
        assert!(stderr(&output).contains(expected), "{args:?}: {}", stderr(&output));
        assert!(stdout(&output).is_empty(), "{args:?}: nothing is printed");
    }
    let zero = empathic(&[&["predict"], cases[1].0].concat());
    assert!(!stderr(&zero).contains("does not fit"), "{}", stderr(&zero));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "nothing is written");
}
