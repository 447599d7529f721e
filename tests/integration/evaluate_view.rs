//! The Evaluate view: parts drawn as they arrive (or why they are missing), one real
//! evaluation of the bundled run through the view's worker, and Train opening Evaluate
//! on its finished run.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc;

use crate::support::{app_on, draw_app, evaluation_plan, style_runs};
use empathic::app::action::Action;
use empathic::app::evaluate::{EvaluateState, Stage};
use empathic::app::jobs::evaluation::{EvaluateMessage, Part, RobotSessions, run_evaluation};
use empathic::app::jobs::training::TrainMessage;
use empathic::app::view_id::ViewId;
use empathic::app::work::{Effect, Message};
use empathic::ui::theme::{ColorMode, Theme};
use insta::assert_snapshot;

fn theme() -> Theme {
    Theme::load(None, ColorMode::TrueColor).unwrap()
}

#[test]
fn a_part_that_fails_says_why_and_the_others_wait() {
    let mut app = app_on(ViewId::Evaluate);
    app.update(Action::Start);
    assert!(matches!(app.take_effects().as_slice(), [Effect::Evaluate(_)]));
    let error = "no robot sorting session could be scored".to_owned();
    app.receive(Message::Evaluate(EvaluateMessage::PartFailed { part: Part::Robot, error }));
    let theme = theme();
    let terminal = draw_app(&app, &theme, 80, 24);
    let text = terminal.backend().to_string();
    assert!(text.contains("H3 failed: no robot") && text.contains("computing"), "{text}");
    assert_snapshot!("part_failed_styles_80x24", style_runs(terminal.backend().buffer(), &theme));
    app.update(Action::Cancel);
    assert!(matches!(app.take_effects().as_slice(), [Effect::CancelEvaluation]));
}

#[test]
fn the_bundled_run_evaluated_through_the_worker() {
    let dir = tempfile::tempdir().unwrap();
    // Relative to the package root, where tests run, so the frames do not name the clone.
    let mut plan = evaluation_plan();
    plan.robot = RobotSessions::Simulated { subjects: 2, dir: dir.path().join("robot") };
    plan.online_trials = 2;
    plan.online_steps = 40;
    plan.prior_repetitions = 10;
    let (sender, messages) = mpsc::channel();
    let send = move |message| sender.send(message).unwrap();
    run_evaluation(&plan, &send, &AtomicBool::new(false));
    let mut app = app_on(ViewId::Evaluate);
    app.views.evaluate = EvaluateState::new(evaluation_plan());
    app.update(Action::Start);
    for message in messages.try_iter() {
        app.receive(Message::Evaluate(message));
    }
    let state = &app.views.evaluate;
    assert_eq!(state.stage(), &Stage::Finished);
    for part in [Part::Ranking, Part::Priors, Part::Robot, Part::Online] {
        assert_eq!(state.failure(part), None, "{part:?}");
    }
    assert_eq!(state.ranking().unwrap().subjects.len(), 3);
    assert_eq!(state.priors().len(), 7);
    assert_eq!(state.robot().unwrap().trajectories.len(), 8);
    assert_eq!(state.online().unwrap().trials.len(), 2);
    let theme = theme();
    let terminal = draw_app(&app, &theme, 160, 48);
    let text = terminal.backend().to_string();
    let shown = ["Wilcoxon p", "sim-00", "Priors", "H3 · tau", "recycle-can", "H2", "SIMULATED"];
    for shown in shown.into_iter().chain(["H2 · return", "agent random"]) {
        assert!(text.contains(shown), "{shown} missing: {text}");
    }
    // The SIMULATED statement, tau bars by sign, the H3 ranking's marks.
    assert_snapshot!("bundled_styles_160x48", style_runs(terminal.backend().buffer(), &theme));
    assert_snapshot!("bundled_80x24", draw_app(&app, &theme, 80, 24).backend());
    assert_snapshot!("bundled_160x48", text);
}

#[test]
fn train_opens_evaluate_on_its_finished_run() {
    let mut app = app_on(ViewId::Train);
    assert_eq!(app.action_for(key('e')), None, "nothing to evaluate yet");
    app.update(Action::Start);
    let start = empathic::app::jobs::training::RunStart {
        out: PathBuf::from("runs/train-3"),
        data: "simulated".to_owned(),
        simulated: true,
        sessions: 9,
        participants: 3,
        settings: app.views.train.plan().settings.clone(),
        hyper_params: None,
        models: 1,
        notes: Vec::new(),
    };
    app.receive(Message::Train(TrainMessage::Started(Box::new(start))));
    let summary: empathic::mapping::run::RunSummary = serde_json::from_str(
        &std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("models/bundled-cohort/summary.json"),
        )
        .unwrap(),
    )
    .unwrap();
    app.receive(Message::Train(TrainMessage::Finished(Box::new(summary))));
    let _ = app.take_effects();
    app.press(key('e'));
    assert_eq!(app.active(), ViewId::Evaluate);
    let effects = app.take_effects();
    let [Effect::Evaluate(plan)] = effects.as_slice() else { panic!("{effects:?}") };
    assert_eq!(plan.run, PathBuf::from("runs/train-3"));
    assert_eq!(plan.sessions, app.views.train.plan().sessions);
}

fn key(c: char) -> crossterm::event::KeyEvent {
    crossterm::event::KeyEvent::new(
        crossterm::event::KeyCode::Char(c),
        crossterm::event::KeyModifiers::NONE,
    )
}

#[test]
fn render_evaluates_a_run_on_its_sessions_and_refuses_a_moment() {
    let dir = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let run = dir.path().join("run");
    std::fs::create_dir(&run).unwrap();
    for entry in std::fs::read_dir(root.join("models/bundled-cohort")).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), run.join(entry.file_name())).unwrap();
    }
    let sessions = root.join("sessions");
    let args = ["render", "--view", "evaluate", "--session", "run", "--size", "80x24"];
    let given = ["--sessions", sessions.to_str().unwrap()];
    // H3's cohort is written where --out says, never into the current folder unasked.
    let unasked = crate::support::empathic_in(dir.path(), &[&args[..], &given].concat());
    assert_eq!(unasked.status.code(), Some(2));
    let said = crate::support::stderr(&unasked);
    assert!(said.contains("give the folder for it with --out DIR"), "{said}");
    assert!(!dir.path().join("runs").exists(), "nothing written unasked");
    let given = [&given[..], &["--out", "runs/robot-cohort-seed0"]].concat();
    let output = crate::support::empathic_in(dir.path(), &[&args[..], &given].concat());
    assert!(output.status.success(), "{}", crate::support::stderr(&output));
    let frame = crate::support::stdout(&output);
    assert!(frame.contains("done · run") && frame.contains("H3 · tau"), "{frame}");
    assert!(
        dir.path().join("runs/robot-cohort-seed0").is_dir(),
        "H3's cohort, as the view keeps it"
    );
    assert_snapshot!("render_bundled_run_80x24", frame);
    let at = crate::support::empathic_in(dir.path(), &[&args[..], &["--at", "3"]].concat());
    assert_eq!(at.status.code(), Some(2));
    assert!(crate::support::stderr(&at).contains("--at 3: the Evaluate view shows a whole"));
    let none = crate::support::empathic_in(
        dir.path(),
        &["render", "--view", "evaluate", "--session", "nowhere"],
    );
    assert!(crate::support::stderr(&none).contains("nowhere"), "{}", crate::support::stderr(&none));
}
