//! `empathic features` and `empathic simulate observer` as a user runs them.

use crate::support;

use std::path::Path;
use std::process::Output;

use empathic::reactions::annotations::Annotations;
use empathic::reactions::features::FRAME_LEN;
use empathic::reactions::observer::{Difficulty, Person, Population};
use empathic::reactions::openface::read_csv;

use support::{empathic, stderr, stdout};

fn rows(csv: &str) -> Vec<Vec<f64>> {
    csv.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.trim().split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn features_prints_the_fixture_values() {
    for stride in ["1", "5"] {
        let csv = support::reference("openface/pyfeat_test.csv");
        let output = empathic(&["features", csv.to_str().unwrap(), "--stride", stride]);
        assert!(output.status.success(), "{}", stderr(&output));
        let text = stdout(&output);
        let (header, body) = text.split_once('\n').unwrap();
        assert!(header.starts_with("frame,AU01_c,"));
        assert_eq!(header.split(',').count(), 1 + FRAME_LEN);
        let expected = std::fs::read_to_string(support::reference(&format!(
            "openface/pyfeat_test.features.stride{stride}.csv"
        )))
        .unwrap();
        let (got, want) = (rows(body), rows(&expected));
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().flatten().zip(want.iter().flatten()) {
            assert!((g - w).abs() <= 1e-6 * g.abs().max(w.abs()) + 1e-12, "{g} vs {w}");
        }
    }
}

#[test]
fn features_errors_name_the_file() {
    let output = empathic(&["features", "/nonexistent/webcam.csv"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).starts_with("error: cannot read /nonexistent/webcam.csv: "));
    let output = empathic(&["features", "x.csv", "--stride", "0"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("stride must be at least 1"), "{}", stderr(&output));
}

fn simulate(out: &Path, extra: &[&str]) -> Output {
    let episode = support::reference("recordings/episode_0.record");
    let mut args = vec![
        "simulate",
        "observer",
        "--episode",
        episode.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    empathic(&args)
}

#[test]
fn simulate_observer_writes_csvs_annotations_and_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let args = ["--seed", "5", "--persons", "2", "--difficulty", "easy"];
    for out in [&a, &b] {
        let output = simulate(out, &args);
        assert!(output.status.success(), "{}", stderr(&output));
    }
    for file in
        ["cohort.json", "timeline.json", "person-00/openface.csv", "person-01/annotations.json"]
    {
        let (x, y) = (std::fs::read(a.join(file)).unwrap(), std::fs::read(b.join(file)).unwrap());
        assert!(x == y, "{file} differs between runs with the same seed");
    }
    let recording = read_csv(&a.join("person-01/openface.csv")).unwrap();
    // 200 steps at 1.2 steps/s: 166.7 s at 30 Hz.
    assert_eq!(recording.frames.len(), 5001);
    let person: Person =
        serde_json::from_str(&std::fs::read_to_string(a.join("person-01/person.json")).unwrap())
            .unwrap();
    assert_eq!(person, Population::new(5, Difficulty::Easy).person(1));
    let annotations = Annotations::from_json(
        &std::fs::read_to_string(a.join("person-01/annotations.json")).unwrap(),
        "annotations.json",
    )
    .unwrap();
    assert!(!annotations.intervals.is_empty());
    let cohort = std::fs::read_to_string(a.join("cohort.json")).unwrap();
    assert!(cohort.contains("\"simulated\": true") && cohort.contains("\"difficulty\": \"easy\""));

    let again = simulate(&a, &args);
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("existing files are never overwritten"), "{}", stderr(&again));
}

#[test]
fn simulate_observer_reads_a_timeline_file() {
    let dir = tempfile::tempdir().unwrap();
    let timeline = dir.path().join("robot.json");
    std::fs::write(
        &timeline,
        r#"{"duration_s": 12.0, "events": [{"time_s": 4.0, "kind": {"kind": "reward", "value": 2.0}}]}"#,
    )
    .unwrap();
    let run = |out: &Path| {
        empathic(&[
            "simulate",
            "observer",
            "--timeline",
            timeline.to_str().unwrap(),
            "--seed",
            "1",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let out = dir.path().join("out");
    let output = run(&out);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(read_csv(&out.join("person-00/openface.csv")).unwrap().frames.len(), 361);

    std::fs::write(&timeline, "{").unwrap();
    let output = run(&dir.path().join("bad"));
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("robot.json: not a valid timeline"), "{}", stderr(&output));
}

#[test]
fn help_is_stable() {
    insta::assert_snapshot!(stdout(&empathic(&["features", "--help"])));
    insta::assert_snapshot!(stdout(&empathic(&["simulate", "observer", "--help"])));
}
