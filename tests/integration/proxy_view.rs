//! The proxy test view: nothing on screen names an object or a reward, a ranking typed
//! in the view is stored where `eval proxy` scores it, and earlier answers are kept.

use std::path::Path;

use crate::support::{self, app_on, draw_app};

use crossterm::event::{KeyCode, KeyEvent};
use empathic::app::proxy::{ProxyTest, Stage};
use empathic::app::shell::App;
use empathic::app::view_id::ViewId;
use empathic::app::work::{Effect, Message};
use empathic::experiments::Masking;
use empathic::reactions::features::Stride;
use empathic::robotaxi::ObjectKind;
use empathic::session::Session;
use empathic::ui::theme::{ColorMode, Theme};
use insta::assert_snapshot;

fn theme() -> Theme {
    Theme::load(None, ColorMode::TrueColor).unwrap()
}

fn press(app: &mut App, code: KeyCode) {
    app.press(KeyEvent::from(code));
}

/// Opens the id prompt, types `id`, ranks the colours of `order` and submits, then stores what the view
/// asked to store as the runtime does.
fn take_the_test(app: &mut App, id: &str, order: [ObjectKind; 3]) {
    press(app, KeyCode::Enter);
    for c in id.chars() {
        press(app, KeyCode::Char(c));
    }
    press(app, KeyCode::Enter);
    let masking = app.views.proxy.masking();
    for kind in order {
        press(app, KeyCode::Char(masking.colour(kind).initial()));
    }
    press(app, KeyCode::Enter);
    let effects = app.take_effects();
    let [Effect::SaveProxyAnswer { dir, answer }] = effects.as_slice() else {
        panic!("one answer to store: {effects:?}");
    };
    let outcome = empathic::cli::app::save_proxy_answer(dir, answer.clone(), 1_700_000_000_000);
    app.receive(Message::ProxySaved(outcome));
}

fn test_app(dir: &Path, seed: u64) -> App {
    let session = Session::open(dir).unwrap();
    let mut app = app_on(ViewId::Proxy);
    app.views.proxy =
        ProxyTest::new(&session, Masking::seeded(seed), None, true, Stride::DEFAULT).unwrap();
    app
}

#[test]
fn an_answer_entered_in_the_view_is_scored_by_eval_proxy() {
    use ObjectKind::{ParkedCar, Passenger, Roadblock};
    let out = tempfile::tempdir().unwrap();
    let dir = support::copied_session("sim-00-mixed-seed2020", out.path(), &[]);
    let mut app = test_app(&dir, 11);
    take_the_test(&mut app, "ann", [Passenger, Roadblock, ParkedCar]);
    assert!(matches!(app.views.proxy.stage(), Stage::Done(Ok(_))), "{:?}", app.views.proxy.stage());
    let text = draw_app(&app, &theme(), 160, 48).backend().to_string();
    assert!(
        text.contains("tau    +1.00 against the truth") && text.contains("stored in"),
        "{text}"
    );
    let mut again = test_app(&dir, 12);
    take_the_test(&mut again, "bob", [ParkedCar, Roadblock, Passenger]);
    let lines = std::fs::read_to_string(dir.join("proxy.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 2, "the first answer is kept: {lines}");
    assert!(lines.contains("\"colours\""), "the colours shown are stored: {lines}");
    let report = out.path().join("report");
    let output = support::empathic(&[
        "eval",
        "proxy",
        "--sessions",
        dir.to_str().unwrap(),
        "--out",
        report.to_str().unwrap(),
        "--json",
    ]);
    assert!(output.status.success(), "{}", support::stderr(&output));
    let json: serde_json::Value = serde_json::from_str(support::stdout(&output).trim()).unwrap();
    assert_eq!(json["answers"], 2);
    assert_eq!(json["proxies"][0]["proxy"], "ann");
    assert!((json["proxies"][0]["mean_tau"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!((json["proxies"][1]["mean_tau"].as_f64().unwrap() + 1.0).abs() < 1e-12);
}

#[test]
fn nothing_on_screen_names_an_object_or_a_reward() {
    let mut app = app_on(ViewId::Proxy);
    for step in [0, 13, 40] {
        app.update(empathic::app::action::Action::First);
        for _ in 0..step {
            app.update(empathic::app::action::Action::StepForward);
        }
        let text = draw_app(&app, &theme(), 160, 48).backend().to_string();
        for leak in [
            "☺",
            "≡",
            "■",
            "passenger",
            "roadblock",
            "parked",
            "+6",
            "-5",
            "took",
            "return",
            "Mapping",
            "Posterior",
        ] {
            assert!(!text.contains(leak), "{leak:?} on screen at step {step}:\n{text}");
        }
        assert!(text.contains("AU intensity") && text.contains("SIMULATED"), "{text}");
    }
}

#[test]
fn a_bad_proxy_id_is_refused_with_the_reason() {
    let out = tempfile::tempdir().unwrap();
    let mut app = test_app(&support::copied_session("sim-00-mixed-seed2020", out.path(), &[]), 1);
    press(&mut app, KeyCode::Enter);
    press(&mut app, KeyCode::Enter);
    assert_eq!(*app.views.proxy.stage(), Stage::Naming);
    let text = draw_app(&app, &theme(), 80, 24).backend().to_string();
    assert!(text.contains("it is empty"), "{text}");
    for c in "q1?".chars() {
        press(&mut app, KeyCode::Char(c));
    }
    assert_eq!(app.views.proxy.proxy(), "q1", "letters and digits are typed, `?` is not");
    assert!(!app.should_quit() && app.active() == ViewId::Proxy);
}

#[test]
fn the_hint_and_the_help_say_esc_leaves_the_id_prompt() {
    let out = tempfile::tempdir().unwrap();
    let mut app = test_app(&support::copied_session("sim-00-mixed-seed2020", out.path(), &[]), 1);
    let text = draw_app(&app, &theme(), 80, 24).backend().to_string();
    let hint = text.lines().last().unwrap_or_default();
    assert!(hint.contains("Enter type the proxy id") && hint.contains("q quit"), "{text}");
    assert!(text.contains("Enter to type your proxy id"), "{text}");
    press(&mut app, KeyCode::Enter);
    let text = draw_app(&app, &theme(), 80, 24).backend().to_string();
    let hint = text.lines().last().unwrap_or_default();
    assert!(hint.contains("Esc leave the prompt") && !hint.contains("quit"), "{text}");
    press(&mut app, KeyCode::Char('?'));
    let help = draw_app(&app, &theme(), 80, 24).backend().to_string();
    assert!(help.contains("leave the prompt") && !help.contains("Observe"), "{help}");
    press(&mut app, KeyCode::Esc);
    press(&mut app, KeyCode::Esc);
    assert_eq!(*app.views.proxy.stage(), Stage::Unnamed);
    let text = draw_app(&app, &theme(), 80, 24).backend().to_string();
    assert!(text.contains("Enter to type your proxy id"), "{text}");
    press(&mut app, KeyCode::Char('1'));
    assert!(app.active() == ViewId::ALL[0] && !app.should_quit());
}

#[test]
fn ranking_at_80x24_and_160x48() {
    let app = app_on(ViewId::Proxy);
    assert_snapshot!("ranking_80x24", draw_app(&app, &theme(), 80, 24).backend());
    assert_snapshot!("ranking_160x48", draw_app(&app, &theme(), 160, 48).backend());
}
