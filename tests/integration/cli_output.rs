//! Commands writing into a reader that has already gone (`| head -1`): no panic, and
//! the exit status the command has when its output is read whole.

use std::path::Path;
use std::process::{Command, Output, Stdio};

use crate::support::{self, empathic, stderr};

/// Runs the binary with its standard output a pipe whose reading end is already closed,
/// so its first write meets a broken pipe whatever the timing.
fn into_closed_pipe(args: &[&str]) -> Output {
    let (reader, writer) = rustix::pipe::pipe().unwrap();
    drop(reader);
    Command::new(env!("CARGO_BIN_EXE_empathic"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap()
}

fn bundled(relative: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative).display().to_string()
}

#[test]
fn commands_printing_into_a_closed_pipe_do_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let record = support::study_episode_file(dir.path(), 2).display().to_string();
    let trajectory = bundled("sessions/sorting/recycle-can.csv");
    let sessions = bundled("sessions");
    let commands: [&[&str]; 6] = [
        &["sorting", "check", &trajectory],
        &["robotaxi", "verify", &record],
        &["robotaxi", "verify", &record, "--json"],
        &["robotaxi", "run", "--agent", "random", "--episodes", "3"],
        &["robotaxi", "replay", &record, "--render-step", "3", "--size", "80x24"],
        &["session", "check", &sessions],
    ];
    for args in commands {
        let closed = into_closed_pipe(args);
        let whole = empathic(args);
        let message = stderr(&closed);
        assert!(!message.contains("panicked"), "{args:?} panicked: {message}");
        assert!(!message.contains("Broken pipe"), "{args:?}: {message}");
        assert_eq!(closed.status.code(), whole.status.code(), "{args:?}: {message}");
    }
}

#[test]
fn counts_are_bounded_and_negative_numbers_get_a_plain_message() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    let cases: [(&[&str], &str); 6] = [
        (
            &["robotaxi", "run", "--episodes", "1000000000"],
            "invalid value '1000000000' for '--episodes <EPISODES>': expected a whole number \
             from 1 to 10000",
        ),
        (
            &["simulate", "cohort", "--persons", "1000000000", "--out", out],
            "invalid value '1000000000' for '--persons <N>': expected a whole number from 1 \
             to 1000",
        ),
        (
            &["train", "--sessions", "sessions", "--out", out, "--epochs", "-5"],
            "invalid value '-5' for '--epochs <N>': expected a whole number from 1 to 10000",
        ),
        (
            &["train", "--sessions", "sessions", "--out", out, "--patience", "0"],
            "invalid value '0' for '--patience <N>': expected a whole number from 1 to 10000",
        ),
        (
            &["robotaxi", "run", "--episodes", "0"],
            "invalid value '0' for '--episodes <EPISODES>': expected a whole number from 1 to \
             10000",
        ),
        (
            &["robotaxi", "run", "--seed", "-1"],
            "invalid value '-1' for '--seed <S>': expected a seed: a whole number from 0 to \
             18446744073709551615",
        ),
    ];
    for (args, said) in cases {
        let output = empathic(args);
        assert_eq!(output.status.code(), Some(2), "{args:?}");
        let text = stderr(&output);
        assert!(text.starts_with(&format!("error: {said}\n")), "{args:?}: {text}");
        assert!(!text.contains("-- -"), "no tip to write `-- -5`: {text}");
    }
    assert!(!Path::new(out).exists(), "nothing written");
}

#[test]
fn what_a_simulation_would_make_is_bounded_as_a_product_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    // Each count within its bounds, together 55.6 hours of one face.
    let output = empathic(&[
        "simulate",
        "cohort",
        "--persons",
        "1",
        "--played",
        "1",
        "--steps",
        "10000",
        "--pace",
        "0.05",
        "--out",
        out,
    ]);
    assert_eq!(output.status.code(), Some(2));
    assert_eq!(
        stderr(&output),
        "error: 1 session lasting 55.6 hours in all would be 6.0 million simulated reaction \
         frames (30 a second); one command simulates at most 3.6 million (33.3 hours: they are \
         held in memory as OpenFace text, about 300 bytes a frame, until written): ask for \
         fewer --persons, fewer episodes each (--per-person), shorter ones (--steps) or a \
         faster --pace\n"
    );
    // A timeline of a year, for 2 persons.
    let year = dir.path().join("year.json");
    std::fs::write(&year, r#"{"duration_s": 31536000.0, "events": []}"#).unwrap();
    let output = empathic(&[
        "simulate",
        "observer",
        "--timeline",
        year.to_str().unwrap(),
        "--persons",
        "2",
        "--out",
        out,
    ]);
    assert_eq!(output.status.code(), Some(2));
    let said = stderr(&output);
    assert!(said.starts_with("error: 2 sessions lasting 17520.0 hours in all"), "{said}");
    assert!(said.ends_with("ask for fewer --persons, a shorter episode\n"), "{said}");
    assert!(!Path::new(out).exists(), "nothing written");
}
