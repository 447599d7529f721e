//! `empathic robotaxi` as a user runs it.

use empathic::robotaxi::Recording;

use crate::support;

use support::{empathic, stdout};

#[test]
fn verify_passes_all_reference_episodes() {
    let Some(reference) = support::authors_data() else { return };
    let dir = reference.join("recordings");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .expect("reference recordings")
        .map(|e| e.expect("entry").path().display().to_string())
        .collect();
    files.sort();
    let mut args = vec!["robotaxi", "verify"];
    args.extend(files.iter().map(String::as_str));
    let output = empathic(&args);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(
        stdout(&output)
            .ends_with("total: 50 files, 10000 transitions, 0 violations, 0 unreadable\n")
    );
}

#[test]
fn verify_reports_the_step_of_a_corrupted_copy_and_fails() {
    let Some(reference) = support::authors_data() else { return };
    let original = std::fs::read_to_string(reference.join("recordings/episode_2.record")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("corrupt.record");
    std::fs::write(&path, original.replacen("R=6", "R=-5", 1)).unwrap();
    let output = empathic(&["robotaxi", "verify", path.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1));
    let text = stdout(&output);
    assert!(text.contains("5 violations"), "{text}");
    assert!(text.contains("entering a passenger pays 6 at line 332 but -5 at line 197"), "{text}");
    assert!(text.contains("sum_episode_rewards is -3, the steps give -14"), "{text}");
    assert!(
        text.contains("step 13 (line 197): the reward is -5 but entering (3, 5) pays 6"),
        "{text}"
    );
}

#[test]
fn verify_names_file_and_line_of_a_malformed_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.record");
    std::fs::write(&path, "max_step_limit:200\n66666666\n6031200\n").unwrap();
    let output = empathic(&["robotaxi", "verify", path.to_str().unwrap(), "--json"]);
    assert_eq!(output.status.code(), Some(1));
    let text = stdout(&output);
    assert!(text.contains("bad.record:3: field row 2 is \\\"6031200\\\""), "{text}");
    assert!(text.contains("\"unreadable\":1"), "{text}");
}

/// One mixed agent plays all the episodes of a run: its exports verify, it reproduces its
/// every move, and it switches policy at one step in ten.
#[test]
fn exported_episodes_pass_verify() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("exported");
    let output = empathic(&[
        "robotaxi",
        "run",
        "--agent",
        "mixed",
        "--seed",
        "9",
        "--episodes",
        "25",
        "--export-record",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let lines: Vec<serde_json::Value> =
        stdout(&output).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 26);
    assert_eq!(lines[25]["episodes"], 25);
    let mut files: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().path().display().to_string()).collect();
    files.sort();
    assert_eq!(files.len(), 25);
    let mut args = vec!["robotaxi", "verify", "--agent", "mixed"];
    args.extend(files.iter().map(String::as_str));
    let verified = empathic(&args);
    let text = stdout(&verified);
    assert!(verified.status.success(), "{text}");
    assert!(text.contains("5000 transitions, 0 violations"), "{text}");
    assert!(text.ends_with("study agent: reproduced 5000 of 5000 recorded moves\n"), "{text}");
    let (mut changes, mut steps) = (0usize, 0usize);
    for file in &files {
        let recording = Recording::read(std::path::Path::new(file)).unwrap();
        assert_eq!(recording.steps[0].policy, Some(0), "the initial block says Agent:0");
        // From step 2 on: the initial block's label is not the active policy.
        for pair in recording.steps[1..].windows(2) {
            changes += usize::from(pair[0].policy != pair[1].policy);
            steps += 1;
        }
    }
    // Binomial(4975, 0.1): standard deviation 0.0043; allow four.
    let rate = changes as f64 / steps as f64;
    assert!((rate - 0.1).abs() < 0.017, "policy changes at {rate:.4} of {steps} steps");

    let again =
        empathic(&["robotaxi", "run", "--seed", "9", "--export-record", out.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(2), "existing recordings are never overwritten");
    assert!(String::from_utf8_lossy(&again.stderr).contains("never overwritten"));
}

#[test]
fn same_seed_same_episodes() {
    let run =
        || stdout(&empathic(&["robotaxi", "run", "--seed", "3", "--episodes", "2", "--json"]));
    assert_eq!(run(), run());
    let other = stdout(&empathic(&["robotaxi", "run", "--seed", "4", "--episodes", "2", "--json"]));
    assert_ne!(run(), other);
}

#[test]
fn replay_renders_a_step_as_text() {
    let dir = tempfile::tempdir().unwrap();
    let file = support::study_episode_file(dir.path(), 2);
    let output = empathic(&[
        "robotaxi",
        "replay",
        file.to_str().unwrap(),
        "--render-step",
        "13",
        "--size",
        "80x24",
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let text = stdout(&output);
    assert_eq!(text.lines().count(), 24);
    assert!(text.contains("13 / 200") && text.contains("took    passenger"), "{text}");
    let past = empathic(&["robotaxi", "replay", file.to_str().unwrap(), "--render-step", "201"]);
    assert_eq!(past.status.code(), Some(2));
}

#[test]
fn help_is_stable() {
    insta::assert_snapshot!("robotaxi_help", stdout(&empathic(&["robotaxi", "--help"])));
    insta::assert_snapshot!("robotaxi_run_help", stdout(&empathic(&["robotaxi", "run", "--help"])));
}
