//! The Train view: a fixed sequence of progress messages drawn (curves, the kept epoch,
//! trials, cancel), and one real tiny training through the view's worker.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc;

use crate::support::{self, app_on, draw_app, style_runs, training_plan};
use empathic::app::action::Action;
use empathic::app::jobs::training::{RunStart, TrainMessage, run_training};
use empathic::app::shell::App;
use empathic::app::train::Phase;
use empathic::app::view_id::ViewId;
use empathic::app::work::{Effect, Message};
use empathic::mapping::config::HyperParams;
use empathic::mapping::search::TrialResult;
use empathic::mapping::train::{EpochLosses, JobId, TrainEvent};
use empathic::ui::theme::{ColorMode, Theme};
use insta::assert_snapshot;

fn theme() -> Theme {
    Theme::load(None, ColorMode::TrueColor).unwrap()
}

fn started(search_trials: Option<usize>, models: usize) -> Message {
    let mut settings = training_plan().settings;
    settings.search_trials = search_trials;
    Message::Train(TrainMessage::Started(Box::new(RunStart {
        out: PathBuf::from("runs/train-1"),
        data: "simulated reactions (9 sessions, seed 2020)".to_owned(),
        simulated: true,
        sessions: 9,
        participants: 3,
        hyper_params: search_trials.is_none().then(HyperParams::paper),
        settings,
        models,
        notes: vec!["left out: sessions/practice: a practice drive".to_owned()],
    })))
}

/// A loss curve that falls, its test loss lowest at epoch 3.
fn epochs(job: &JobId, upto: usize) -> Vec<Message> {
    (0..=upto)
        .map(|epoch| {
            let e = epoch as f64;
            let losses = EpochLosses {
                epoch,
                train: (epoch > 0).then_some(1.4 - 0.15 * e),
                test: Some(1.1 - 0.1 * e + if epoch > 3 { 0.3 } else { 0.0 }),
                validation: Some(1.15 - 0.08 * e),
            };
            Message::Train(TrainMessage::Progress(TrainEvent::Epoch {
                job: job.clone(),
                max_epochs: 5,
                losses,
            }))
        })
        .collect()
}

fn trial(number: usize, mean_validation: f64) -> Message {
    Message::Train(TrainMessage::Progress(TrainEvent::TrialDone(TrialResult {
        trial: number,
        hyper_params: HyperParams::paper(),
        folds: Vec::new(),
        mean_validation,
    })))
}

fn started_app(search_trials: Option<usize>, models: usize) -> App {
    let mut app = app_on(ViewId::Train);
    app.update(if search_trials.is_some() { Action::StartSearch } else { Action::Start });
    app.receive(started(search_trials, models));
    app
}

#[test]
fn one_participant_is_said_in_the_singular() {
    let mut app = app_on(ViewId::Train);
    app.update(Action::Start);
    let Message::Train(TrainMessage::Started(mut start)) = started(None, 1) else {
        panic!("started() makes a Started message")
    };
    (start.sessions, start.participants) = (2, 1);
    app.receive(Message::Train(TrainMessage::Started(start)));
    let text = draw_app(&app, &theme(), 160, 48).backend().to_string();
    assert!(text.contains("sessions 2 of 1 participant "), "{text}");
}

#[test]
fn a_final_model_training_draws_its_curves_and_the_kept_epoch() {
    let mut app = started_app(None, 1);
    let job = JobId { repetition: Some(0), ..JobId::default() };
    for message in epochs(&job, 4) {
        app.receive(message);
    }
    let theme = theme();
    for (name, width, height) in [("training_80x24", 80, 24), ("training_160x48", 160, 48)] {
        assert_snapshot!(name, draw_app(&app, &theme, width, height).backend());
    }
    let text = draw_app(&app, &theme, 160, 48).backend().to_string();
    assert!(text.contains("kept 3") && text.contains("SIMULATED"), "{text}");
    assert!(text.contains("4/5 epochs"), "{text}");
}

#[test]
fn tab_focuses_the_run_and_z_zooms_the_curves() {
    let mut app = started_app(None, 1);
    let job = JobId { repetition: Some(0), ..JobId::default() };
    for message in epochs(&job, 4) {
        app.receive(message);
    }
    let theme = theme();
    app.update(Action::NextPanel);
    for (width, height) in [(80, 24), (160, 48)] {
        let name = format!("run_focused_{width}x{height}");
        assert_snapshot!(name, draw_app(&app, &theme, width, height).backend());
    }
    app.update(Action::PreviousPanel);
    app.update(Action::ToggleZoom);
    for (width, height) in [(80, 24), (160, 48)] {
        let name = format!("curves_zoomed_{width}x{height}");
        assert_snapshot!(name, draw_app(&app, &theme, width, height).backend());
    }
    let terminal = draw_app(&app, &theme, 80, 24);
    assert_snapshot!("curves_zoomed_styles", style_runs(terminal.backend().buffer(), &theme));
}

#[test]
fn a_search_lists_its_trials_as_they_finish_and_marks_the_best() {
    let mut app = started_app(Some(4), 4 * 3 + 1);
    let job = JobId { trial: Some(1), fold: Some("sim-01".to_owned()), repetition: None };
    for message in epochs(&job, 2) {
        app.receive(message);
    }
    app.receive(trial(1, 0.9721));
    app.receive(trial(0, 0.9513));
    let theme = theme();
    let terminal = draw_app(&app, &theme, 160, 48);
    assert_snapshot!("search_160x48", terminal.backend());
    let text = terminal.backend().to_string();
    let best = text.lines().find(|line| line.contains("◀ best")).unwrap();
    assert!(best.contains("0.9513"), "{text}");
    assert_snapshot!("search_styles", style_runs(terminal.backend().buffer(), &theme));
}

#[test]
fn cancel_asks_the_worker_and_the_view_says_what_is_kept() {
    let mut app = started_app(None, 1);
    let _ = app.take_effects();
    app.update(Action::Cancel);
    assert!(matches!(app.take_effects().as_slice(), [Effect::CancelTraining]));
    app.update(Action::Cancel);
    assert!(app.take_effects().is_empty(), "asked once");
    app.receive(Message::Train(TrainMessage::Cancelled));
    let text = draw_app(&app, &theme(), 80, 24).backend().to_string();
    assert!(text.contains("cancelled"), "{text}");
    app.update(Action::Start);
    assert!(matches!(app.take_effects().as_slice(), [Effect::Train(_)]), "Enter continues it");
}

#[test]
fn a_tiny_real_training_through_the_worker_ends_in_a_run_folder() {
    let dir = tempfile::tempdir().unwrap();
    let mut plan = empathic::cli::app::bundled_training().unwrap();
    plan.settings.max_epochs = 2;
    plan.out = empathic::app::jobs::training::OutFolder::FirstFreeIn(dir.path().to_owned());
    let mut app = app_on(ViewId::Train);
    app.views.train = empathic::app::train::TrainState::new(plan.clone(), 2);
    app.update(Action::Start);
    let effects = app.take_effects();
    let [Effect::Train(asked)] = effects.as_slice() else { panic!("{effects:?}") };
    let (sender, messages) = mpsc::channel();
    let send = move |message| sender.send(message).unwrap();
    run_training(asked, &send, &AtomicBool::new(false));
    for message in messages.try_iter() {
        app.receive(Message::Train(message));
    }
    let state = &app.views.train;
    assert_eq!(state.phase(), &Phase::Finished, "{:?}", state.phase());
    let run = state.finished_run().unwrap().to_owned();
    assert_eq!(run, dir.path().join("train-1"));
    assert!(run.join("summary.json").exists() && run.join("final_0.safetensors").exists());
    assert_eq!(state.progress(), Some((2, 2)));
    let curves = &state.shown().unwrap().curves;
    assert_eq!(curves.len(), 3, "the untrained network and 2 epochs");
    let text = draw_app(&app, &theme(), 160, 48).backend().to_string();
    assert!(text.contains("finished") && text.contains("final 0"), "{text}");
}

#[test]
fn render_draws_a_finished_run_at_its_end_and_after_an_epoch() {
    let run = ["render", "--view", "train", "--session", "models/bundled-cohort"];
    let end = support::empathic(&[&run[..], &["--size", "80x24"]].concat());
    assert!(end.status.success(), "{}", support::stderr(&end));
    let frame = support::stdout(&end);
    assert!(frame.contains("finished") && frame.contains("100/100 epochs"), "{frame}");
    assert!(frame.contains("(baseline") && frame.contains("1.2057)"), "results first: {frame}");
    assert_snapshot!("render_bundled_run_80x24", frame);
    let after = support::empathic(&[&run[..], &["--at", "10", "--size", "160x48"]].concat());
    assert!(after.status.success(), "{}", support::stderr(&after));
    let frame = support::stdout(&after);
    assert!(frame.contains("10/100 epochs") && !frame.contains("kept epoch 96"), "{frame}");
    assert_snapshot!("render_bundled_run_after_epoch_10_160x48", frame);
    for (at, said) in [
        ("101", "trained 100 epochs at most (models/bundled-cohort/curves.csv)"),
        ("3.5s", "after an epoch"),
    ] {
        let refused = support::empathic(&[&run[..], &["--at", at]].concat());
        assert_eq!(refused.status.code(), Some(2), "{at}");
        assert!(support::stderr(&refused).contains(said), "{}", support::stderr(&refused));
    }
    let not_a_run = support::empathic(&["render", "--view", "train", "--session", "sessions"]);
    assert!(support::stderr(&not_a_run).contains("sessions: holds no training run (no run.json)"));
}

#[test]
fn the_held_out_losses_are_drawn_on_a_scale_of_their_own() {
    let mut app = started_app(None, 1);
    let job = JobId { repetition: Some(0), ..JobId::default() };
    for epoch in 0..=5 {
        let e = epoch as f64;
        let losses = EpochLosses {
            epoch,
            train: (epoch > 0).then_some(9.0 / e),
            test: Some(1.3 - 0.04 * e),
            validation: Some(1.25 - 0.03 * e),
        };
        let event = TrainEvent::Epoch { job: job.clone(), max_epochs: 5, losses };
        app.receive(Message::Train(TrainMessage::Progress(event)));
    }
    let text = draw_app(&app, &theme(), 80, 24).backend().to_string();
    let lines: Vec<&str> = text.lines().collect();
    // The highest value of each plot is its first label.
    let top_label = |title: &str| -> f64 {
        let row = lines.iter().position(|line| line.contains(title)).unwrap();
        let label = lines[row + 1].split(['│', '┃']).nth(1).unwrap_or_default();
        label.trim().parse().unwrap_or_else(|_| panic!("{title}: {text}"))
    };
    assert!(top_label("Training loss") >= 9.0, "{text}");
    assert!(top_label("Held-out loss") < 1.5, "not squashed under 9: {text}");
}
