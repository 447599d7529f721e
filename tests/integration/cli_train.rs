//! `empathic train` end to end on the bundled sessions (3 simulated persons x 3 episodes
//! of 40 steps): the output folder, honesty about simulated data, continuing and
//! refusing runs, unusable sessions, task-statistic targets and cancellation. Epochs,
//! repetitions and rollouts are kept tiny so the suite stays fast.

use crate::support;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use empathic::mapping::checkpoint::Checkpoint;
use empathic::mapping::protocol::Role;
use serde_json::Value;
use support::{empathic, stderr, stdout};

fn bundled() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions")
}

fn train_on(sessions: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["train", "--sessions", sessions.to_str().unwrap()];
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend(extra);
    empathic(&args)
}

fn train(out: &Path, extra: &[&str]) -> std::process::Output {
    train_on(&bundled(), out, extra)
}

fn json_lines(output: &std::process::Output) -> Vec<Value> {
    stdout(output).lines().map(|line| serde_json::from_str(line).unwrap()).collect()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn trains_the_paper_set_on_the_bundled_sessions_and_says_they_are_simulated() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let output = train(&out, &["--epochs", "2", "--repetitions", "2", "--json"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let lines = json_lines(&output);
    let epochs = lines.iter().filter(|l| l["event"] == "epoch").count();
    assert_eq!(epochs, 6, "2 final models x (the untrained network, then 2 epochs)");
    let summary = &lines.last().unwrap()["summary"];
    assert_eq!(lines.last().unwrap()["event"], "summary");
    assert!(summary["data_statement"].as_str().unwrap().starts_with("SIMULATED"));
    assert_eq!(summary["data"]["simulated_sessions"], 9);
    assert_eq!(summary["data"]["populations"][0]["seed"], 2020);
    assert_eq!(summary["data"]["populations"][0]["difficulty"], "easy");
    assert_eq!(summary["final_models"].as_array().unwrap().len(), 2);
    assert!(summary["mean_holdout"].as_f64().is_some());
    assert!(summary["mean_holdout_baseline"].as_f64().is_some());
    assert!(summary["caveat"].is_null());
    assert_eq!(read_json(&out.join("summary.json")), *summary);
    assert!(stderr(&output).contains("SIMULATED reactions"), "{}", stderr(&output));

    for repetition in 0..2 {
        let weights = out.join(format!("final_{repetition}.safetensors"));
        let checkpoint = Checkpoint::load(&weights).unwrap();
        let meta = &checkpoint.meta;
        assert_eq!(meta.feature_stride, Some(5));
        let data = meta.data.as_ref().unwrap();
        assert!(data.simulated() && data.sources.len() == 9);
        let record = meta.training.as_ref().unwrap();
        // The authors' schedule scores before epochs 0, 2, ...: of 2 epochs, only the
        // untrained network is scored.
        let scored: Vec<usize> =
            record.curves.iter().filter(|c| c.test.is_some()).map(|c| c.epoch).collect();
        assert_eq!((record.curves.len(), scored), (3, vec![0]));
        let holdouts = record.split.assignments.iter().filter(|a| a.role == Role::Holdout);
        assert_eq!(holdouts.count(), 3, "one holdout episode per participant");
        assert!(record.curves.iter().all(|c| c.validation.is_some() == c.test.is_some()));
    }
    let curves = std::fs::read_to_string(out.join("curves.csv")).unwrap();
    let rows: Vec<&str> = curves.lines().collect();
    assert!(rows[0].starts_with("phase,trial,fold,repetition,epoch,train,test,validation"));
    assert_eq!(rows.len(), 1 + 6);
    assert!(rows[1..].iter().all(|r| r.starts_with("final,")));

    // The checkpoint runs on a session's reactions.
    let csv = bundled().join("sim-00-mixed-seed2020/openface.csv");
    let weights = out.join("final_0.safetensors");
    let predicted =
        empathic(&["predict", "--model", weights.to_str().unwrap(), csv.to_str().unwrap()]);
    assert!(predicted.status.success(), "{}", stderr(&predicted));
    assert!(stdout(&predicted).starts_with("frame,p_minus5,p_minus1,p_plus6\n"));

    // The same command again finds the finished run; other settings are refused.
    let again = train(&out, &["--epochs", "2", "--repetitions", "2"]);
    assert!(again.status.success(), "{}", stderr(&again));
    assert!(stderr(&again).contains("finished already"), "{}", stderr(&again));
    assert!(stdout(&again).contains("mean over 2 models: holdout"), "{}", stdout(&again));
    let other = train(&out, &["--epochs", "3", "--repetitions", "2"]);
    assert_eq!(other.status.code(), Some(2));
    assert!(stderr(&other).contains("`settings.max_epochs` differs"), "{}", stderr(&other));
}

#[test]
fn an_interrupted_run_continues_where_it_stopped_with_the_same_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let args = ["--epochs", "2", "--repetitions", "2", "--search", "2", "--seed", "3"];
    let output = train(&out, &args);
    assert!(output.status.success(), "{}", stderr(&output));
    let search = std::fs::read_to_string(out.join("search.jsonl")).unwrap();
    assert_eq!(search.lines().count(), 3, "a header and two trials");
    let curves = std::fs::read_to_string(out.join("curves.csv")).unwrap();
    let search_rows = curves.lines().filter(|r| r.starts_with("search,")).count();
    assert_eq!(search_rows, 2 * 3 * 3, "2 trials x 3 folds x (epoch 0 and 2 epochs)");
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["search"]["trials"], 2);

    // As if stopped during the second final model and the second trial.
    let final_1 = std::fs::read_to_string(out.join("final_1.json")).unwrap();
    for file in ["summary.json", "curves.csv", "final_1.json"] {
        std::fs::remove_file(out.join(file)).unwrap();
    }
    // Trials run in parallel, so their lines may come in either order.
    let header = search.lines().next().unwrap();
    let trial_0 = search.lines().find(|l| l.starts_with("{\"trial\":0,")).unwrap();
    std::fs::write(out.join("search.jsonl"), format!("{header}\n{trial_0}\n")).unwrap();
    let continued = train(&out, &[&args[..], &["--json"]].concat());
    assert!(continued.status.success(), "{}", stderr(&continued));
    assert!(stderr(&continued).contains("continuing the run"), "{}", stderr(&continued));
    let lines = json_lines(&continued);
    assert!(lines.iter().any(|l| l["event"] == "resumed" && l["done"] == serde_json::json!([0])));
    assert!(
        lines
            .iter()
            .any(|l| l["event"] == "repetitions_resumed" && l["done"] == serde_json::json!([0]))
    );
    assert_eq!(std::fs::read_to_string(out.join("final_1.json")).unwrap(), final_1);
    let sorted = |text: &str| {
        let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
        lines.sort();
        lines
    };
    let resumed = std::fs::read_to_string(out.join("search.jsonl")).unwrap();
    assert_eq!(sorted(&resumed), sorted(&search));
    assert_eq!(std::fs::read_to_string(out.join("curves.csv")).unwrap(), curves);
    assert_eq!(read_json(&out.join("summary.json")), summary);
}

#[test]
fn a_task_statistic_target_trains_against_the_label_mean_and_says_it_overfits_in_the_paper() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("surprise");
    let args = ["--target", "surprise", "--rollouts", "2", "--horizon", "12"];
    let output = train(&out, &[&args[..], &["--epochs", "2", "--repetitions", "1"]].concat());
    assert!(output.status.success(), "{}", stderr(&output));
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["target"], "surprise");
    assert_eq!(summary["score"], "mean squared error");
    assert!(summary["caveat"].as_str().unwrap().contains("overfit"));
    assert_eq!(summary["data"]["rollouts"]["horizon"], 12);
    let model = &summary["final_models"][0];
    let (holdout, baseline) =
        (model["holdout"].as_f64().unwrap(), model["holdout_baseline"].as_f64().unwrap());
    // The value head starts at the training mean, so it is near the baseline, not far off.
    assert!(holdout < 3.0 * baseline, "holdout {holdout} vs baseline {baseline}");
    let csv = bundled().join("sim-01-mixed-seed2021/openface.csv");
    let weights = out.join("final_0.safetensors");
    let predicted =
        empathic(&["predict", "--model", weights.to_str().unwrap(), csv.to_str().unwrap()]);
    assert!(predicted.status.success(), "{}", stderr(&predicted));
    assert!(stdout(&predicted).starts_with("frame,surprise\n"));

    let optimality = dir.path().join("optimality");
    let output = train(
        &optimality,
        &["--target", "optimality", "--rollouts", "1", "--horizon", "2", "--epochs", "1"],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(read_json(&optimality.join("summary.json"))["score"], "cross-entropy");
}

/// Copies the session folder `from` to `to`.
fn copy_session(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for file in std::fs::read_dir(from).unwrap() {
        let file = file.unwrap().path();
        std::fs::copy(&file, to.join(file.file_name().unwrap())).unwrap();
    }
}

/// A copy of the bundled sessions in `dir`.
fn copy_bundled(dir: &Path) -> PathBuf {
    let copy = dir.join("sessions");
    for entry in std::fs::read_dir(bundled()).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            copy_session(&path, &copy.join(path.file_name().unwrap()));
        }
    }
    copy
}

/// Rewrites a session's `session.json` through `edit`.
fn edit_meta(session: &Path, edit: impl FnOnce(&mut Value)) {
    let path = session.join("session.json");
    let mut meta = read_json(&path);
    edit(&mut meta);
    std::fs::write(&path, serde_json::to_string_pretty(&meta).unwrap()).unwrap();
}

/// A copy of the bundled sessions in `dir`, with `broken` sessions' timelines cut.
fn copy_with_broken(dir: &Path, broken: &[&str]) -> PathBuf {
    let copy = copy_bundled(dir);
    for name in broken {
        let timeline = copy.join(name).join("timeline.jsonl");
        let text = std::fs::read_to_string(&timeline).unwrap();
        let mut lines: Vec<&str> = text.lines().collect();
        lines[5] = "{\"step\": 5, \"t_s\": oops}";
        std::fs::write(&timeline, lines.join("\n") + "\n").unwrap();
    }
    copy
}

#[test]
fn unusable_sessions_are_named_and_too_few_left_is_an_error_saying_what_is_needed() {
    let dir = tempfile::tempdir().unwrap();
    let sessions = copy_with_broken(dir.path(), &["sim-01-mixed-seed2021"]);
    let out = dir.path().join("run");
    let output = train_on(&sessions, &out, &["--epochs", "1", "--repetitions", "1"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let message = stderr(&output);
    assert!(
        message.contains("sim-01-mixed-seed2021/timeline.jsonl:6: not a valid line"),
        "{message}"
    );
    assert!(message.contains("participant sim-01 has 2 usable session(s)"), "{message}");
    assert!(message.contains("training on 6 sessions of 2 participants"), "{message}");
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["data"]["sessions"], 6);

    let dir = tempfile::tempdir().unwrap();
    let broken = ["sim-00-mixed-seed2020", "sim-01-mixed-seed2020", "sim-02-mixed-seed2020"];
    let sessions = copy_with_broken(dir.path(), &broken);
    let out = dir.path().join("run");
    let output = train_on(&sessions, &out, &[]);
    assert_eq!(output.status.code(), Some(2));
    let message = stderr(&output);
    let lines: Vec<&str> = message.lines().collect();
    assert_eq!(
        lines[0], "error: no participant has the 3 usable sessions the protocol needs (3 have 2)",
        "the error's one line comes first: {message}"
    );
    assert!(lines[1..].iter().all(|l| l.starts_with("  ")), "details after: {message}");
    assert!(message.contains("  usable sessions per participant: sim-00: 2, sim-01: 2, sim-02: 2"));
    let left_out = lines.iter().filter(|l| l.starts_with("  left out: ")).count();
    assert_eq!(left_out, 3, "{message}");
    assert!(!out.exists(), "nothing is written when nothing can be trained");
}

#[test]
fn sigint_stops_training_cleanly_and_says_how_to_continue() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let sessions = bundled();
    let mut child = Command::new(env!("CARGO_BIN_EXE_empathic"))
        .args(["train", "--sessions", sessions.to_str().unwrap()])
        .args(["--out", out.to_str().unwrap(), "--epochs", "10000"])
        .args(["--repetitions", "1", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let first: Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
    assert_eq!(first["event"], "epoch");
    Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    let output = child.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(130));
    let message = stderr(&output);
    assert!(message.contains("cancelled") && message.contains("run the same command again"));
    assert!(out.join("run.json").exists());
    assert!(!out.join("summary.json").exists() && !out.join("final_0.json").exists());
}

const QUICK: [&str; 4] = ["--epochs", "1", "--repetitions", "1"];

#[test]
fn aborted_sessions_are_left_out_by_default_and_flagged_when_included() {
    let dir = tempfile::tempdir().unwrap();
    let sessions = copy_bundled(dir.path());
    edit_meta(&sessions.join("sim-01-mixed-seed2021"), |meta| {
        meta["status"] = "aborted".into();
    });
    let out = dir.path().join("run");
    let output = train_on(&sessions, &out, &QUICK);
    assert!(output.status.success(), "{}", stderr(&output));
    let message = stderr(&output);
    assert!(
        message.contains("sim-01-mixed-seed2021: it was aborted (40 of 40 steps shown); only whole sessions are trained on (--include-aborted"),
        "{message}"
    );
    assert!(message.contains("training on 6 sessions of 2 participants"), "{message}");

    let out = dir.path().join("with-aborted");
    let output = train_on(&sessions, &out, &[&QUICK[..], &["--include-aborted"]].concat());
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("included (--include-aborted): session sim-01-mixed-seed2021")
    );
    let run = read_json(&out.join("run.json"));
    let flagged: Vec<&Value> = run["data"]["sources"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|source| source.get("incomplete").is_some())
        .collect();
    assert_eq!(flagged.len(), 1);
    assert_eq!(flagged[0]["session"], "sim-01-mixed-seed2021");
    assert!(
        stdout(&output)
            .contains("warning: session sim-01-mixed-seed2021 was trained on though incomplete")
    );
}

#[test]
fn the_same_participant_and_episode_twice_is_used_once_and_the_other_named() {
    let dir = tempfile::tempdir().unwrap();
    let sessions = copy_bundled(dir.path());
    let rerun = sessions.join("sim-01-mixed-seed2021-2");
    copy_session(&sessions.join("sim-01-mixed-seed2021"), &rerun);
    edit_meta(&rerun, |meta| meta["id"] = "sim-01-mixed-seed2021-2".into());
    let out = dir.path().join("run");
    let output = train_on(&sessions, &out, &QUICK);
    assert!(output.status.success(), "{}", stderr(&output));
    let message = stderr(&output);
    assert!(
        message.contains("sim-01-mixed-seed2021-2: participant sim-01 watched episode mixed-seed2021 in session sim-01-mixed-seed2021 too, which is used"),
        "{message}"
    );
    assert!(message.contains("training on 9 sessions of 3 participants"), "{message}");
    let check = empathic(&["session", "check", sessions.to_str().unwrap()]);
    assert_eq!(check.status.code(), Some(1));
    assert!(stdout(&check).ends_with("10 sessions of 3 participants: 10 readable (9 usable for training, 1 not), 0 unreadable\n"), "{}", stdout(&check));
}

#[test]
fn a_run_whose_sessions_changed_is_refused_naming_the_session() {
    let dir = tempfile::tempdir().unwrap();
    let sessions = copy_bundled(dir.path());
    let out = dir.path().join("run");
    assert!(train_on(&sessions, &out, &QUICK).status.success());
    edit_meta(&sessions.join("sim-02-mixed-seed2022"), |meta| {
        meta["clock"]["offset_s"] = 0.5.into();
    });
    let output = train_on(&sessions, &out, &QUICK);
    assert_eq!(output.status.code(), Some(2));
    let message = stderr(&output);
    assert!(
        message.contains("session sim-02-mixed-seed2022 changed since the run began"),
        "{message}"
    );
    assert!(!message.contains("continuing"), "{message}");
}

#[test]
fn without_annotations_the_loss_trained_says_the_auxiliary_term_was_off() {
    let dir = tempfile::tempdir().unwrap();
    let sessions = copy_bundled(dir.path());
    for entry in std::fs::read_dir(&sessions).unwrap() {
        let annotations = entry.unwrap().path().join("annotations.json");
        if annotations.exists() {
            std::fs::remove_file(annotations).unwrap();
        }
    }
    let out = dir.path().join("run");
    let output = train_on(&sessions, &out, &QUICK);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = stdout(&output);
    let first: Vec<&str> = text.lines().take(3).collect();
    assert!(
        first[1].starts_with("loss trained: main term + 2 * binary CE, no auxiliary term"),
        "{text}"
    );
    assert!(first[2].contains("lambda2 = 1 switched off"), "{text}");
    let sidecar = read_json(&out.join("final_0.json"));
    let loss = &sidecar["training"]["loss"];
    assert_eq!(
        (loss["lambda2"].as_f64(), loss["annotated_samples"].as_u64()),
        (Some(0.0), Some(0))
    );
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["final_models"][0]["loss"]["lambda2"], 0.0);

    let annotated = dir.path().join("annotated");
    let output = train_on(&bundled(), &annotated, &QUICK);
    assert!(
        stdout(&output).lines().nth(1).unwrap().contains("+ 1 * L2(aux)"),
        "{}",
        stdout(&output)
    );
}

#[test]
fn no_sessions_at_all_is_said_so_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    std::fs::write(empty.join("notes.txt"), "not a session").unwrap();
    let out = dir.path().join("run");
    let output = train_on(&empty, &out, &QUICK);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("no sessions found in"), "{}", stderr(&output));
    assert!(!out.exists());
}

#[test]
fn a_session_whose_reactions_miss_its_rewards_is_left_out_and_named() {
    let dir = tempfile::tempdir().unwrap();
    let sessions = copy_bundled(dir.path());
    // An import with a wrong offset: the reactions are placed 500 s after the episode.
    edit_meta(&sessions.join("sim-01-mixed-seed2021"), |meta| {
        meta["clock"] = serde_json::json!({ "method": "given", "offset_s": 500.0 });
    });
    let out = dir.path().join("run");
    let output = train_on(&sessions, &out, &QUICK);
    assert!(output.status.success(), "{}", stderr(&output));
    let message = stderr(&output);
    assert!(
        message.contains(
            "sim-01-mixed-seed2021: none of its reward events falls within its reactions"
        ),
        "{message}"
    );
    assert!(message.contains("check the clock offset"), "{message}");
    assert!(message.contains("training on 6 sessions of 2 participants"), "{message}");
}

#[test]
fn practice_drives_and_never_finalised_sessions_are_left_out_and_named() {
    let dir = tempfile::tempdir().unwrap();
    let sessions = copy_bundled(dir.path());
    edit_meta(&sessions.join("sim-01-mixed-seed2021"), |meta| {
        meta["episode_origin"] = serde_json::json!({ "kind": "driven", "seed": 9, "steps": 40 });
    });
    edit_meta(&sessions.join("sim-02-mixed-seed2021"), |meta| {
        meta["status"] = "recording".into();
    });
    let out = dir.path().join("run");
    let output = train_on(&sessions, &out, &QUICK);
    assert!(output.status.success(), "{}", stderr(&output));
    let message = stderr(&output);
    assert!(
        message.contains("sim-01-mixed-seed2021: it is a practice drive: reactions to one's own driving are not training data"),
        "{message}"
    );
    assert!(
        message.contains("sim-02-mixed-seed2021: it was never finalised (status `recording`"),
        "{message}"
    );
    // Each of the two participants is left with 2 sessions, too few for the protocol.
    assert!(message.contains("training on 3 sessions of 1 participant: "), "{message}");
    let run = read_json(&out.join("run.json"));
    let used: Vec<&str> = run["data"]["sources"]
        .as_array()
        .unwrap()
        .iter()
        .map(|source| source["session"].as_str().unwrap())
        .collect();
    assert!(!used.contains(&"sim-01-mixed-seed2021") && !used.contains(&"sim-02-mixed-seed2021"));
}

#[test]
fn settings_are_checked_before_anything_is_written_so_the_corrected_command_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let output = train(&out, &["--epochs", "0"]);
    assert_eq!(output.status.code(), Some(2));
    let refusal = "invalid value '0' for '--epochs <N>': expected a whole number from 1 to 10000";
    assert!(stderr(&output).contains(refusal), "{}", stderr(&output));
    assert!(!out.exists(), "nothing written for a refused run");
    let output = train(&out, &["--epochs", "1", "--repetitions", "1"]);
    assert!(output.status.success(), "{}", stderr(&output));
    // One epoch scores only the untrained network: the summary says so on stdout.
    assert!(
        stdout(&output).contains(
            "warning: final_0.safetensors: kept epoch 0, the UNTRAINED network: the schedule \
             scores the test loss every 2 epochs from epoch 0, so of 1 epochs only the untrained \
             network was scored: train 3 or more"
        ),
        "{}",
        stdout(&output)
    );
}

#[test]
fn a_stride_that_leaves_no_full_window_is_refused_not_trained_on_padding() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    // 40 steps at 1.2 steps/s: about 1,000 rows at 30 Hz, one pooled frame at stride 1000
    // (a window of the paper's set takes 13).
    let output = train(&out, &["--stride", "1000", "--epochs", "1"]);
    assert_eq!(output.status.code(), Some(2));
    let text = stderr(&output);
    assert!(
        text.contains(
            "no session has the 13 pooled frames of a window at stride 1000: use a \
                       smaller --stride"
        ),
        "{text}"
    );
    assert!(!out.exists(), "nothing written for a refused run");
}

#[test]
fn when_no_session_is_usable_the_error_comes_first_and_each_reason_after_it() {
    let dir = tempfile::tempdir().unwrap();
    let sessions = copy_bundled(dir.path());
    for entry in std::fs::read_dir(&sessions).unwrap() {
        let _ = std::fs::remove_file(entry.unwrap().path().join("openface.csv"));
    }
    let output = train_on(&sessions, &dir.path().join("run"), &[]);
    assert_eq!(output.status.code(), Some(2));
    let message = stderr(&output);
    let lines: Vec<&str> = message.lines().collect();
    assert_eq!(
        lines[0], "error: no session is usable for training (9 left out, each below with why):",
        "{message}"
    );
    assert_eq!(lines.len(), 10, "{message}");
    assert!(lines[1..].iter().all(|l| l.starts_with("  ")), "{message}");
    let missing = lines.iter().filter(|l| l.contains("openface.csv is missing")).count();
    assert_eq!(missing, 9, "{message}");
}
