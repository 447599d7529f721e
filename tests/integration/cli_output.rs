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
