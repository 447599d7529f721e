//! `empathic simulate cohort`, `session check` and the help of the session commands,
//! as a user runs them.

use crate::support;

use empathic::session::format::{EpisodeOrigin, ReactionOrigin, SessionMeta};
use empathic::session::{Session, SessionSet};
use insta::assert_snapshot;
use support::{empathic, stderr, stdout};

#[test]
fn help_is_stable() {
    assert_snapshot!("record", stdout(&empathic(&["record", "--help"])));
    assert_snapshot!("session", stdout(&empathic(&["session", "--help"])));
    assert_snapshot!("import", stdout(&empathic(&["session", "import", "--help"])));
    assert_snapshot!("export", stdout(&empathic(&["session", "export", "--help"])));
    assert_snapshot!("cohort", stdout(&empathic(&["simulate", "cohort", "--help"])));
}

#[test]
fn a_default_cohort_watches_the_papers_episodes_three_per_person() {
    // From a folder with no ../shared beside it: the study's episodes are regenerated.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cohort");
    let output = support::empathic_in(
        dir.path(),
        &[
            "simulate",
            "cohort",
            "--persons",
            "2",
            "--population-seed",
            "4",
            "--difficulty",
            "null",
            "--out",
            "cohort",
        ],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stdout(&output)
            .starts_with("wrote 6 SIMULATED sessions of 2 persons (population seed 4, null)")
    );
    let set = SessionSet::open(&[out]).unwrap();
    assert!(set.unusable.is_empty());
    let watched: Vec<(String, String)> =
        set.sessions.iter().map(|s| (s.meta.participant.clone(), s.meta.episode.clone())).collect();
    let expected = [
        ("sim-00", "episode_2"),
        ("sim-00", "episode_37"),
        ("sim-00", "episode_41"),
        ("sim-01", "episode_31"),
        ("sim-01", "episode_37"),
        ("sim-01", "episode_41"),
    ];
    let expected: Vec<(String, String)> =
        expected.iter().map(|(p, e)| ((*p).to_owned(), (*e).to_owned())).collect();
    assert_eq!(watched, expected);
    let session: &Session = &set.sessions[0];
    assert_eq!(session.meta.episode_origin, EpisodeOrigin::StudyRun { episode: 2 });
    assert_eq!(session.step_count(), 200);
    assert_eq!(session.frame_count(), 5001);
    let SessionMeta { simulated, reactions, .. } = &session.meta;
    assert!(simulated);
    let ReactionOrigin::Simulated {
        population_seed, difficulty, person, session: slot, live, ..
    } = reactions
    else {
        panic!("{reactions:?}");
    };
    assert_eq!(
        (*population_seed, difficulty.name(), *person, *slot, *live),
        (4, "null", 0, 0, false)
    );
    let check = empathic(&["session", "check", dir.path().join("cohort").to_str().unwrap()]);
    assert!(check.status.success());
    assert!(stdout(&check).contains("reactions: simulated observer, person 1 (seed 4, null)"));
}

#[test]
fn cohort_mistakes_are_explained() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let cohort = |extra: &[&str]| {
        let mut args = vec!["simulate", "cohort", "--persons", "1", "--population-seed", "1"];
        args.extend(extra);
        args.extend(["--out", out.to_str().unwrap()]);
        empathic(&args)
    };
    let output = cohort(&["--played", "0"]);
    let refusal = "invalid value '0' for '--played <E>': expected a whole number from 1 to 1000";
    assert!(stderr(&output).contains(refusal), "{}", stderr(&output));
    let output = cohort(&["--episodes", "99", "--recordings", dir.path().to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("episode_99.record"), "{}", stderr(&output));
    let output = cohort(&["--episodes", "2,50"]);
    assert!(stderr(&output).contains("episode 50 is not one of the study's 50 (0 to 49)"));
    let output = empathic(&["session", "check", dir.path().to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1));
    assert_eq!(stdout(&output), "no sessions found (a session is a folder holding session.json)\n");
}

/// The JSON examples of the documented session format (docs/sessions.md), in order.
fn readme_json_examples() -> Vec<String> {
    let page =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/sessions.md")).unwrap();
    let section = &page[page.find("## The session format").unwrap()..];
    section
        .split("```json\n")
        .skip(1)
        .map(|block| block[..block.find("```").unwrap()].to_owned())
        .collect()
}

#[test]
fn the_readme_examples_are_valid_session_files() {
    let examples = readme_json_examples();
    assert_eq!(examples.len(), 2);
    let meta: SessionMeta = serde_json::from_str(&examples[0]).unwrap();
    assert_eq!(meta.id, "p07-episode_2");
    let step: empathic::session::format::TimelineStep =
        serde_json::from_str(examples[1].trim()).unwrap();
    step.to_block().unwrap();
}

#[test]
fn check_counts_a_readable_session_without_reactions_as_not_usable_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let bundled = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    let session = dir.path().join("sim-00-mixed-seed2020");
    std::fs::create_dir(&session).unwrap();
    for name in ["session.json", "timeline.jsonl"] {
        std::fs::copy(bundled.join("sim-00-mixed-seed2020").join(name), session.join(name))
            .unwrap();
    }
    let csv = std::fs::read_to_string(bundled.join("sim-00-mixed-seed2020/openface.csv")).unwrap();
    std::fs::write(session.join("openface.csv"), csv.lines().next().unwrap().to_owned() + "\n")
        .unwrap();
    let output = empathic(&["session", "check", dir.path().to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1), "{}", stdout(&output));
    let text = stdout(&output);
    assert!(text.contains("not usable for training: it has no reaction frames"), "{text}");
    assert!(
        text.ends_with(
            "1 session of 1 participant: 1 readable (0 usable for training, 1 not), 0 unreadable\n"
        ),
        "{text}"
    );
}

#[test]
fn a_session_of_two_faces_reads_face_0_and_check_says_what_was_left_out() {
    let dir = tempfile::tempdir().unwrap();
    let bundled = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    let original = bundled.join("sim-00-mixed-seed2020");
    let session = dir.path().join("sim-00-mixed-seed2020");
    std::fs::create_dir(&session).unwrap();
    for name in ["session.json", "timeline.jsonl"] {
        std::fs::copy(original.join(name), session.join(name)).unwrap();
    }
    let csv = std::fs::read_to_string(original.join("openface.csv")).unwrap();
    let mut lines = csv.lines();
    let mut doubled = lines.next().unwrap().to_owned() + "\n";
    let mut rows = 0;
    for line in lines {
        doubled.extend([line, "\n", &line.replacen(",0,", ",1,", 1), "\n"]);
        rows += 1;
    }
    std::fs::write(session.join("openface.csv"), doubled).unwrap();
    let opened = Session::open(&session).unwrap();
    assert_eq!(opened.frame_count(), Session::open(&original).unwrap().frame_count());
    assert_eq!(opened.segments[0].other_faces, rows);
    let output = empathic(&["session", "check", session.to_str().unwrap()]);
    let text = stdout(&output);
    assert!(
        text.contains(&format!("{rows} frames of face 0 ({rows} rows of other faces left out)")),
        "{text}"
    );
}

#[test]
fn record_reads_the_face_asked_for_and_keeps_every_line() {
    let Some(reference) = support::authors_data() else { return };
    let dir = tempfile::tempdir().unwrap();
    let single = std::fs::read_to_string(reference.join("openface/pyfeat_test.csv")).unwrap();
    let doubled_text = support::two_faces(&single);
    let out = dir.path().join("recorded");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_empathic"))
        .args(["record", "--headless", "--stdin", "--face", "1", "--participant", "p1"])
        .args(["--steps", "12", "--pace", "10", "--tail", "0.5", "--out"])
        .arg(&out)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::io::Write::write_all(&mut child.stdin.take().unwrap(), doubled_text.as_bytes()).unwrap();
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("kept face 1 (100 rows), left out 100 rows of other faces"),
        "{}",
        stderr(&output)
    );
    let recorded = Session::open(&out.join("p1-mixed-seed0")).unwrap();
    assert_eq!(recorded.meta.face, 1);
    assert_eq!((recorded.frame_count(), recorded.segments[0].other_faces), (100, 100));
    let copy = std::fs::read_to_string(out.join("p1-mixed-seed0/openface.csv")).unwrap();
    assert_eq!(copy, doubled_text, "every line is recorded as received");

    let simulated = dir.path().join("simulated");
    let output = empathic(&[
        "record",
        "--headless",
        "--face",
        "1",
        "--participant",
        "p1",
        "--out",
        simulated.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2), "--face needs OpenFace's output");
    let said = stderr(&output);
    assert!(
        said.contains("<--follow <FILE.csv>|--stdin|--lsl-openface <NAME>|--openface <FILE>|"),
        "{said}"
    );
    assert!(!simulated.exists(), "nothing written");
}
