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
    let Some(reference) = support::authors_data() else { return };
    for stride in ["1", "5"] {
        let csv = reference.join("openface/pyfeat_test.csv");
        let output = empathic(&["features", csv.to_str().unwrap(), "--stride", stride]);
        assert!(output.status.success(), "{}", stderr(&output));
        let text = stdout(&output);
        let (header, body) = text.split_once('\n').unwrap();
        assert!(header.starts_with("frame,AU01_c,"));
        assert_eq!(header.split(',').count(), 1 + FRAME_LEN);
        let expected = std::fs::read_to_string(
            reference.join(format!("openface/pyfeat_test.features.stride{stride}.csv")),
        )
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
    let refusal = "invalid value '0' for '--stride <S>': expected a whole number from 1 to 1000";
    assert!(stderr(&output).contains(refusal), "{}", stderr(&output));
}

#[test]
fn features_on_a_file_without_a_feature_frame_says_why_and_fails() {
    let dir = tempfile::tempdir().unwrap();
    let bundled =
        concat!(env!("CARGO_MANIFEST_DIR"), "/sessions/sim-00-mixed-seed2020/openface.csv");
    let csv = std::fs::read_to_string(bundled).unwrap();
    let header = csv.lines().next().unwrap();
    let only_header = dir.path().join("header.csv");
    std::fs::write(&only_header, format!("{header}\n")).unwrap();
    let output = empathic(&["features", only_header.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    assert_eq!(stdout(&output), "", "no header line without frames");
    let said = format!(
        "error: {}: no feature frame to write: no data row of face 0 after the header\n",
        only_header.display()
    );
    assert_eq!(stderr(&output), said);
    // Rows that OpenFace could not track (`success` 0) pool into nothing either.
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    let success = columns.iter().position(|&c| c == "success").unwrap();
    let mut untracked = vec![header.to_owned()];
    for row in csv.lines().skip(1).take(3) {
        let mut cells: Vec<String> = row.split(',').map(str::to_owned).collect();
        cells[success] = "0".to_owned();
        untracked.push(cells.join(","));
    }
    let file = dir.path().join("untracked.csv");
    std::fs::write(&file, untracked.join("\n") + "\n").unwrap();
    let output = empathic(&["features", file.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("none of its 3 rows of face 0 was tracked (`success` 0)"),
        "{}",
        stderr(&output)
    );
    // A row cut off mid-line is dropped with a warning, said under the error it explains.
    let torn = dir.path().join("torn.csv");
    let row = csv.lines().nth(1).unwrap();
    std::fs::write(&torn, format!("{header}\n{}", &row[..row.len() / 2])).unwrap();
    let output = empathic(&["features", torn.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    let message = stderr(&output);
    let lines: Vec<&str> = message.lines().collect();
    assert!(lines[0].starts_with("error: ") && lines[0].ends_with("after the header"), "{message}");
    assert!(lines[1].starts_with("  warning: ") && lines[1].contains("torn.csv:2"), "{message}");
    assert_eq!(lines.len(), 2, "{message}");
}

fn simulate(out: &Path, extra: &[&str]) -> Output {
    let episode = support::study_episode_file(out.parent().unwrap(), 0);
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
fn simulations_say_what_they_wrote_on_stdout_and_refuse_folders_of_other_data() {
    let dir = tempfile::tempdir().unwrap();
    let output = simulate(&dir.path().join("sim"), &["--population-seed", "1"]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stdout(&output).starts_with("simulated 1 paper-like person (population seed 1)"));
    assert_eq!(stderr(&output), "");
    let two = simulate(&dir.path().join("two"), &["--persons", "2"]);
    assert!(stdout(&two).starts_with("simulated 2 paper-like persons (population seed 0)"));
    let run = dir.path().join("run");
    std::fs::create_dir(&run).unwrap();
    std::fs::write(run.join("run.json"), "{}").unwrap();
    let output = simulate(&run, &["--population-seed", "1"]);
    assert_eq!(output.status.code(), Some(2));
    let refusal = format!("--out {} is a training run (it holds run.json)", run.display());
    assert!(stderr(&output).contains(&refusal), "{}", stderr(&output));

    let sessions = dir.path().join("sessions");
    std::fs::create_dir(&sessions).unwrap();
    support::copied_session("sim-00-mixed-seed2020", &sessions, &[]);
    let cohort = |out: &Path| {
        let out = out.to_str().unwrap();
        let args = [
            "--persons",
            "1",
            "--played",
            "3",
            "--steps",
            "5",
            "--population-seed",
            "2",
            "--out",
            out,
        ];
        empathic(&[&["simulate", "cohort"][..], &args].concat())
    };
    let output = cohort(&sessions);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("exists and is not empty"), "{}", stderr(&output));
    assert_eq!(std::fs::read_dir(&sessions).unwrap().count(), 1, "nothing added");
    let output = cohort(&dir.path().join("fresh"));
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stdout(&output).starts_with("wrote 3 SIMULATED sessions of 1 person"),
        "{}",
        stdout(&output)
    );

    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = root.join("models/bundled-cohort");
    let args = ["eval", "ranking", "--model", model.to_str().unwrap()];
    let given = ["--sessions", sessions.to_str().unwrap(), "--out", sessions.to_str().unwrap()];
    let output = empathic(&[&args[..], &given].concat());
    assert_eq!(output.status.code(), Some(2));
    let refusal = format!("--out {} is a sessions folder", sessions.display());
    assert!(stderr(&output).contains(&refusal), "{}", stderr(&output));
    assert!(!sessions.join("report.md").exists());
}

#[test]
fn simulate_observer_writes_csvs_annotations_and_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let args = ["--population-seed", "5", "--persons", "2", "--difficulty", "easy"];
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
    let recording = read_csv(&a.join("person-01/openface.csv"), 0).unwrap();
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
            "--population-seed",
            "1",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let out = dir.path().join("out");
    let output = run(&out);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(read_csv(&out.join("person-00/openface.csv"), 0).unwrap().frames.len(), 361);

    std::fs::write(&timeline, "{").unwrap();
    let output = run(&dir.path().join("bad"));
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("robot.json: not a valid timeline"), "{}", stderr(&output));
}

#[test]
fn help_is_stable() {
    insta::assert_snapshot!("features_help", stdout(&empathic(&["features", "--help"])));
    insta::assert_snapshot!(
        "simulate_observer_help",
        stdout(&empathic(&["simulate", "observer", "--help"]))
    );
}

#[test]
fn a_file_of_two_faces_reads_one_face_and_says_how_many_rows_were_left_out() {
    let Some(reference) = support::authors_data() else { return };
    let dir = tempfile::tempdir().unwrap();
    let csv = reference.join("openface/pyfeat_test.csv");
    let doubled = dir.path().join("two-faces.csv");
    std::fs::write(&doubled, support::two_faces(&std::fs::read_to_string(&csv).unwrap())).unwrap();
    let one = empathic(&["features", csv.to_str().unwrap(), "--stride", "1"]);
    let two = empathic(&["features", doubled.to_str().unwrap(), "--stride", "1"]);
    assert!(two.status.success(), "{}", stderr(&two));
    assert_eq!(stdout(&two), stdout(&one), "face 0's rows are the single face's rows");
    assert!(
        stderr(&two).contains("two-faces.csv: several faces (face_id): kept face 0 (100 rows), left out 100 rows of other faces"),
        "{}",
        stderr(&two)
    );
    let second = empathic(&["features", doubled.to_str().unwrap(), "--face", "1"]);
    assert!(stderr(&second).contains("kept face 1 (100 rows)"), "{}", stderr(&second));
}

#[test]
fn features_on_a_record_says_it_is_an_episode_not_an_openface_csv() {
    let dir = tempfile::tempdir().unwrap();
    let record = support::study_episode_file(dir.path(), 2);
    let output = empathic(&["features", record.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output)
            .contains("episode_2.record is a Robotaxi episode (.record), not an OpenFace CSV"),
        "{}",
        stderr(&output)
    );
    assert!(stdout(&output).is_empty());
    let output = empathic(&["sorting", "check", record.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stdout(&output).contains("is a Robotaxi episode (.record), not a robot trajectory"),
        "{}",
        stdout(&output)
    );
}
