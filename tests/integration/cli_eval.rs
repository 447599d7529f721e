//! `empathic eval` end to end on tiny runs: H1 on the bundled sessions (with an
//! ablation), the prior curves, proxy answers and the null control. Epochs and
//! repetitions are kept tiny so the suite stays fast; the numbers are not the point,
//! their shape, provenance and the reports are.

use crate::support;

use std::path::{Path, PathBuf};

use empathic::robotaxi::field::ObjectKind::{ParkedCar, Passenger, Roadblock};
use empathic::session::format::ProxyAnswer;
use serde_json::Value;
use support::{empathic, stderr, stdout};

fn bundled() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions")
}

const BUNDLED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sessions");

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn run_json(args: &[&str]) -> Value {
    let output = empathic(args);
    assert!(output.status.success(), "{}", stderr(&output));
    serde_json::from_str(stdout(&output).trim()).unwrap()
}

fn train(out: &Path, extra: &[&str]) {
    let sessions = bundled();
    let mut args = vec!["train", "--sessions", path(&sessions), "--out", path(out)];
    args.extend(["--repetitions", "2", "--seed", "1"]);
    args.extend(extra);
    let output = empathic(&args);
    assert!(output.status.success(), "{}", stderr(&output));
}

#[test]
fn ranking_scores_every_subject_on_its_holdout_and_writes_a_report_once() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    train(&run, &["--epochs", "4", "--ablation", "fau-only"]);
    let report = dir.path().join("h1");
    let args = ["eval", "ranking", "--model", path(&run), "--sessions", BUNDLED];
    let json = run_json(&[&args[..], &["--out", path(&report), "--json"]].concat());
    let subjects = json["subjects"].as_array().unwrap();
    assert_eq!(subjects.len(), 3, "three bundled persons, one holdout episode each");
    let taus: Vec<f64> = subjects.iter().map(|s| s["tau"].as_f64().unwrap()).collect();
    assert!(taus.iter().all(|t| (-1.0..=1.0).contains(t)), "{taus:?}");
    assert!(subjects.iter().all(|s| s["repetition_taus"].as_array().unwrap().len() == 2));
    let mean = taus.iter().sum::<f64>() / 3.0;
    assert!((json["mean_tau"].as_f64().unwrap() - mean).abs() < 1e-12);
    assert!(json["wilcoxon_p"].is_f64() || taus.iter().all(|t| *t == 0.0));
    assert_eq!(json["beta"], 1.0);
    assert_eq!(json["simulated"], true);
    assert!(json["data"].as_str().unwrap().starts_with("SIMULATED"));
    assert!(json["ablation"].as_str().unwrap().starts_with("FAU only"));
    assert!(json["training"].as_str().unwrap().contains("no early stopping"));
    assert!(!json["tau_by_events"].as_array().unwrap().is_empty());
    let markdown = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(markdown.contains("SIMULATED") && markdown.contains("tau_per_subject.svg"));
    for figure in ["tau_per_subject.svg", "tau_by_events.svg"] {
        assert!(std::fs::read_to_string(report.join(figure)).unwrap().starts_with("<svg"));
    }
    let again =
        empathic(&[&args[..], &["--out", path(&report), "--rule", "authors-offline"]].concat());
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("never overwritten"), "{}", stderr(&again));
    let offline = dir.path().join("offline");
    let json = run_json(
        &[&args[..], &["--out", path(&offline), "--rule", "authors-offline", "--json"]].concat(),
    );
    assert_eq!(json["beta"], 0.01);

    let priors = dir.path().join("priors");
    let args = ["eval", "priors", "--model", path(&run), "--sessions", BUNDLED];
    let extra = ["--repetitions", "3", "--max-events", "10", "--out", path(&priors), "--json"];
    let json = run_json(&[&args[..], &extra[..]].concat());
    assert_eq!(json["curves"].as_array().unwrap().len(), 7);
    let csv = std::fs::read_to_string(priors.join("priors.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 7 * 11, "7 priors x 0..=10 events");
    assert!(csv.lines().nth(1).unwrap().starts_with("uniform,0,"));
}

#[test]
fn ranking_needs_a_finished_run_and_its_sessions() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let args = ["eval", "ranking", "--model", path(dir.path()), "--sessions", BUNDLED];
    let output = empathic(&[&args[..], &["--out", path(&out)]].concat());
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("run.json"), "{}", stderr(&output));
    assert!(!out.exists(), "no report without a result");
}

#[test]
fn proxy_answers_are_scored_per_proxy() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("sim-00");
    std::fs::create_dir(&session).unwrap();
    for entry in std::fs::read_dir(bundled().join("sim-00-mixed-seed2020")).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), session.join(entry.file_name())).unwrap();
    }
    for (proxy, ranking) in
        [("ann", [Passenger, Roadblock, ParkedCar]), ("bob", [Roadblock, Passenger, ParkedCar])]
    {
        let answer = ProxyAnswer { proxy: proxy.to_owned(), ranking, unix_ms: None, colours: None };
        empathic::session::recorder::append_proxy_answer(&session, &answer).unwrap();
    }
    let out = dir.path().join("report");
    let json =
        run_json(&["eval", "proxy", "--sessions", path(&session), "--out", path(&out), "--json"]);
    assert_eq!(json["answers"], 2);
    // ann: the truth (1); bob: passenger and roadblock swapped (1/3).
    assert!((json["mean_tau"].as_f64().unwrap() - 2.0 / 3.0).abs() < 1e-12);
    assert!(std::fs::read_to_string(out.join("report.md")).unwrap().contains("| bob | 1 |"));
    // Sessions without answers, one of them unusable: the error comes first, then the
    // session left out.
    let sessions = dir.path().join("sessions");
    for name in ["sim-00-mixed-seed2020", "sim-00-mixed-seed2021"] {
        std::fs::create_dir_all(sessions.join(name)).unwrap();
        for entry in std::fs::read_dir(bundled().join(name)).unwrap() {
            let entry = entry.unwrap();
            std::fs::copy(entry.path(), sessions.join(name).join(entry.file_name())).unwrap();
        }
    }
    std::fs::write(sessions.join("sim-00-mixed-seed2021/timeline.jsonl"), "oops\n").unwrap();
    let none = empathic(&[
        "eval",
        "proxy",
        "--sessions",
        path(&sessions),
        "--out",
        path(&dir.path().join("x")),
    ]);
    assert_eq!(none.status.code(), Some(2));
    let message = stderr(&none);
    let lines: Vec<&str> = message.lines().collect();
    assert_eq!(
        lines[0], "error: no proxy answers (proxy.jsonl) in the 1 session read",
        "{message}"
    );
    assert!(lines[1].starts_with("  left out: ") && lines[1].contains("timeline.jsonl:1"));
    assert_eq!(lines.len(), 2, "{message}");
}

#[test]
fn the_null_control_trains_on_simulated_null_reactions_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("null");
    let args = ["eval", "null", "--persons", "3", "--episodes", "3", "--steps", "40"];
    let extra = ["--epochs", "2", "--repetitions", "1", "--out", path(&out), "--json"];
    let json = run_json(&[&args[..], &extra[..]].concat());
    assert_eq!(json["subjects"].as_array().unwrap().len(), 3);
    assert_eq!(json["simulated"], true);
    assert!(json["data"].as_str().unwrap().contains("difficulty null"), "{}", json["data"]);
    let conclusion = json["conclusion"].as_str().unwrap();
    assert!(conclusion.starts_with("passed") || conclusion.starts_with("FAILED"), "{conclusion}");
    assert!(out.join("sessions").is_dir() && out.join("run/summary.json").is_file());
    assert!(std::fs::read_to_string(out.join("report.md")).unwrap().contains(conclusion));
}

#[test]
fn paper_runs_every_experiment_in_a_tiny_configuration_and_marks_it_simulated() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    let args = [
        "eval",
        "paper",
        "--out",
        path(&out),
        "--seed",
        "3",
        "--persons",
        "3",
        "--episodes",
        "3",
        "--robot-persons",
        "2",
        "--epochs",
        "2",
        "--prior-repetitions",
        "2",
        "--online-trials",
        "2",
        "--json",
    ];
    let json = run_json(&args);
    assert_eq!(json["simulated"], true);
    assert_eq!(json["settings"]["seed"], 3);
    assert_eq!(json["settings"]["training"]["max_epochs"], 2);
    for part in ["h1", "null"] {
        assert_eq!(json[part]["subjects"].as_array().unwrap().len(), 3, "{part}");
        assert_eq!(json[part]["simulated"], true, "{part}");
        assert!(json[part]["mean_tau"].is_f64(), "{part}");
        assert!(json[part]["data"].as_str().unwrap().starts_with("SIMULATED"), "{part}");
    }
    assert!(json["h1"]["data"].as_str().unwrap().contains("paper-like"));
    assert!(json["null"]["data"].as_str().unwrap().contains("difficulty null"));
    assert!(json["null"]["conclusion"].is_string());
    assert!(json["h1_in_band"].is_boolean());
    assert_eq!(json["priors"].as_array().unwrap().len(), 7);
    assert_eq!(json["robot"]["trajectories"].as_array().unwrap().len(), 8);
    assert_eq!(json["robot"]["subjects"].as_array().unwrap().len(), 2);
    assert!(json["robot_data"].as_str().unwrap().starts_with("SIMULATED"));
    assert!(json["proxy"].as_str().unwrap().starts_with("none"));
    let agents: Vec<&str> =
        json["online"].as_array().unwrap().iter().map(|c| c["agent"].as_str().unwrap()).collect();
    assert_eq!(agents, ["principled", "authors"]);
    assert_eq!(json["online"][0]["summary"]["trials"], 2);
    let observers = json["online_observers"].as_str().unwrap();
    assert!(observers.starts_with("SIMULATED") && observers.contains("population seed 6"));
    let command = json["command"].as_str().unwrap();
    assert!(command.starts_with("empathic eval paper") && command.contains("--seed 3"));

    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("SIMULATED") && report.contains(command), "{report}");
    for paper_number in
        ["p = 0.0024", "tau = 0.7, p = 0.034", "mean tau 0.209", "8/10 significantly (p = 0.0134)"]
    {
        assert!(report.contains(paper_number), "{paper_number} missing: {report}");
    }
    for file in [
        "paper.json",
        "h1/report.md",
        "h1/tau_per_subject.svg",
        "null/report.md",
        "priors/report.md",
        "priors/priors.csv",
        "robot/report.md",
        "robot/robot-ranking.svg",
        "robot/robot-subjects.svg",
        "online/report.md",
        "online/principled_trial_01.csv",
        "online/authors_trial_01.csv",
    ] {
        assert!(out.join(file).is_file(), "{file}");
    }
    let again = empathic(&args);
    assert!(!again.status.success(), "a second run must not overwrite the reports");
    assert!(stderr(&again).contains("never overwritten"), "{}", stderr(&again));
}

#[test]
fn online_trials_of_novel_observers_are_counted_logged_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("online");
    let args = ["eval", "online", "--trials", "3", "--steps", "60", "--seed", "5"];
    let json = run_json(&[&args[..], &["--out", path(&out), "--json"]].concat());
    assert_eq!(json["simulated"], true);
    assert_eq!(json["beta"], 1.0);
    assert_eq!(json["seed"], 5);
    let observers = &json["observers"];
    assert_eq!(observers["population"]["seed"], 2021, "one above the bundled cohort's 2020");
    assert!(observers["statement"].as_str().unwrap().starts_with("SIMULATED"));
    let [run] = &json["runs"].as_array().unwrap()[..] else { panic!("one agent") };
    let trials = run["trials"].as_array().unwrap();
    assert_eq!(trials.len(), 3);
    let beat = trials
        .iter()
        .filter(|t| t["return"].as_i64().unwrap() > t["random_return"].as_i64().unwrap())
        .count();
    let summary = &run["summary"];
    assert_eq!(summary["beat_random"], beat);
    let p = empathic::stats::sign_test_greater(beat as u64, 3).unwrap();
    assert!((summary["beat_random_p"].as_f64().unwrap() - p).abs() < 1e-12);
    assert_eq!(summary["mean_entropy_by_step"].as_array().unwrap().len(), 61);
    for (i, trial) in trials.iter().enumerate() {
        assert_eq!(trial["episode_seed"], 5 + i);
        assert_eq!(trial["person"], i);
        let csv = std::fs::read_to_string(out.join(format!("trial_{i:02}.csv"))).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 62, "header and steps 0..=60");
        assert!(lines[0].starts_with("step,t_s,reward,return,random_return,belief_0"));
        let last: Vec<&str> = lines[61].split(',').collect();
        assert_eq!(last[3], trial["return"].to_string());
        assert_eq!(last[4], trial["random_return"].to_string());
    }
    let markdown = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(markdown.contains("SIMULATED") && markdown.contains("9/10 (Sec. 6)"), "{markdown}");
    for figure in ["online_entropy.svg", "online_tau.svg", "online_return.svg"] {
        assert!(std::fs::read_to_string(out.join(figure)).unwrap().starts_with("<svg"));
    }
    // Seeded: the same trials again.
    let again = dir.path().join("again");
    let again = run_json(&[&args[..], &["--out", path(&again), "--json"]].concat());
    assert_eq!(again["runs"], json["runs"]);
    let refused = dir.path().join("refused");
    let trained =
        empathic(&[&args[..], &["--population-seed", "2020", "--out", path(&refused)]].concat());
    assert_eq!(trained.status.code(), Some(2));
    assert!(stderr(&trained).contains("not novel"), "{}", stderr(&trained));
}

#[test]
fn the_authors_online_agent_runs_beside_the_principled_one_on_the_same_observers() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("both");
    let args = ["eval", "online", "--trials", "2", "--steps", "40", "--seed", "5", "--agent"];
    let json = run_json(&[&args[..], &["both", "--out", path(&out), "--json"]].concat());
    let [principled, authors] = &json["runs"].as_array().unwrap()[..] else { panic!("two runs") };
    assert_eq!(principled["agent"], "principled");
    assert_eq!(principled["beta"], 1.0);
    assert_eq!(authors["agent"], "authors");
    assert_eq!(authors["beta"], Value::Null, "the exp(P) rule has no tempering exponent");
    assert!(authors["description"].as_str().unwrap().contains("impassable"));
    for (p, a) in
        principled["trials"].as_array().unwrap().iter().zip(authors["trials"].as_array().unwrap())
    {
        assert_eq!(p["person"], a["person"]);
        assert_eq!(p["episode_seed"], a["episode_seed"]);
        assert_eq!(p["random_return"], a["random_return"], "the same fields");
    }
    let alone = dir.path().join("alone");
    let alone = run_json(&[&args[..], &["authors", "--out", path(&alone), "--json"]].concat());
    assert_eq!(alone["runs"][0], json["runs"][1], "an agent's trials do not depend on the other's");
    let markdown = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(markdown.contains("| count | `principled` | `authors` |"), "{markdown}");
    for file in ["principled_trial_01.csv", "authors_trial_01.csv"] {
        assert!(out.join(file).is_file(), "{file}");
    }
}
