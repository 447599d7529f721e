//! The Annotate view: nothing of the episode, its rewards or a belief is drawn, marks
//! typed in the application land in the session's `annotations.json` (those it had
//! kept), the session reader reads them back, and training takes them as auxiliary
//! targets.

use std::path::{Path, PathBuf};

use crate::support::{self, app_on, draw_app};

use crossterm::event::{KeyCode, KeyEvent};
use empathic::app::annotate::{AnnotateState, Saving};
use empathic::app::shell::App;
use empathic::app::view_id::ViewId;
use empathic::app::work::{Effect, Message};
use empathic::mapping::config::{Target, WindowSpec};
use empathic::mapping::loss::{LossUsed, LossWeights};
use empathic::reactions::annotations::{Annotations, Channel, Interval};
use empathic::reactions::features::Stride;
use empathic::session::Session;
use empathic::session::cohort::SessionSet;
use empathic::ui::theme::{ColorMode, Theme};

fn theme() -> Theme {
    Theme::load(None, ColorMode::TrueColor).unwrap()
}

fn press(app: &mut App, code: KeyCode) {
    app.press(KeyEvent::from(code));
}

/// A copy of a bundled session in `out` without the simulated observer's own marks, to
/// be annotated.
fn copied_session(out: &Path) -> PathBuf {
    support::copied_session("sim-01-mixed-seed2021", out, &["annotations.json"])
}

/// Performs the saves the application asked for, as the runtime does.
fn perform(app: &mut App) -> usize {
    let effects = app.take_effects();
    for effect in &effects {
        let Effect::SaveAnnotations { dir, annotations } = effect else {
            panic!("only saves expected: {effects:?}");
        };
        let outcome = empathic::cli::app::save_annotations(dir, annotations);
        app.receive(Message::AnnotationsSaved(outcome));
    }
    effects.len()
}

fn annotating(dir: &Path) -> App {
    let mut app = app_on(ViewId::Annotate);
    let session = Session::open(dir).unwrap();
    app.views.annotate = AnnotateState::new(&session, true, Stride::DEFAULT).unwrap();
    app
}

/// Presses `key` at reaction-clock second `at`.
fn mark_at(app: &mut App, at: f64, key: char) {
    app.views.annotate.seek_time(at);
    press(app, KeyCode::Char(key));
}

#[test]
fn nothing_of_the_episode_the_rewards_or_the_belief_is_drawn() {
    let mut app = app_on(ViewId::Annotate);
    for at in [0.0, 20.0, 60.0] {
        app.views.annotate.seek_time(at);
        for (width, height) in [(80, 24), (160, 48), (200, 60)] {
            let text = draw_app(&app, &theme(), width, height).backend().to_string();
            for leak in [
                "☺",
                "≡",
                "■",
                "Robotaxi",
                "passenger",
                "roadblock",
                "parked",
                "reward",
                "return",
                "step",
                "+6",
                "Mapping",
                "Posterior",
                "entropy",
                "Entropy",
                "Robot sorting ·",
                "From above",
            ] {
                assert!(!text.contains(leak), "{leak:?} at {at} s, {width}x{height}:\n{text}");
            }
            assert!(text.contains("AU intensity") && text.contains("head_nod"), "{text}");
        }
    }
}

#[test]
fn marks_typed_are_saved_with_the_old_ones_and_read_back() {
    let out = tempfile::tempdir().unwrap();
    let dir = copied_session(out.path());
    let earlier = Interval { channel: Channel::Neutral, onset_s: 1.0, offset_s: 2.0 };
    empathic::session::recorder::save_annotations(&dir, &Annotations::new(vec![earlier])).unwrap();
    let mut app = annotating(&dir);
    mark_at(&mut app, 10.0, 's');
    assert_eq!(perform(&mut app), 0, "an onset alone is not saved");
    mark_at(&mut app, 12.5, 's');
    mark_at(&mut app, 20.0, 'n');
    mark_at(&mut app, 21.0, 'n');
    mark_at(&mut app, 30.0, '-');
    mark_at(&mut app, 31.0, '-');
    assert_eq!(perform(&mut app), 3);
    // The last mark (negative) is selected: move its offset, then delete the shake.
    app.views.annotate.seek_time(33.0);
    press(&mut app, KeyCode::Char('}'));
    press(&mut app, KeyCode::Up);
    press(&mut app, KeyCode::Char('x'));
    assert_eq!(perform(&mut app), 2);
    assert!(
        matches!(app.views.annotate.snapshot().saving, Saving::Saved(file) if file.ends_with("annotations.json"))
    );
    let read = Session::open(&dir).unwrap().annotations.unwrap();
    assert_eq!(read, *app.views.annotate.annotations(), "the reader round-trips the file");
    let expected = vec![
        earlier,
        Interval { channel: Channel::Smile, onset_s: 10.0, offset_s: 12.5 },
        Interval { channel: Channel::Negative, onset_s: 30.0, offset_s: 33.0 },
    ];
    assert_eq!(read.intervals.len(), expected.len(), "{read:?}");
    for (got, want) in read.intervals.iter().zip(&expected) {
        assert_eq!(got.channel, want.channel);
        assert!((got.onset_s - want.onset_s).abs() < 1e-9, "{got:?} {want:?}");
        assert!((got.offset_s - want.offset_s).abs() < 1e-9, "{got:?} {want:?}");
    }
    let text = draw_app(&app, &theme(), 160, 48).backend().to_string();
    assert!(text.contains("Marks · 3") && text.contains("saved to"), "{text}");
}

#[test]
fn training_takes_the_marks_as_auxiliary_targets() {
    let out = tempfile::tempdir().unwrap();
    let dir = copied_session(out.path());
    let window = WindowSpec::REFERENCE;
    let weights = LossWeights { lambda1: 0.0, lambda2: 0.5 };
    let used = |dir: &Path| {
        let (cohort, _) =
            SessionSet::open(&[dir.to_owned()]).unwrap().mapping_cohort(Stride::DEFAULT);
        let set = cohort.samples(window);
        let samples: Vec<_> = set.episodes.iter().flat_map(|e| &e.samples).collect();
        (LossUsed::of(weights, Target::Reward, &samples), set)
    };
    let (before, _) = used(&dir);
    assert_eq!((before.annotated_samples, before.lambda2), (0, 0.0), "not annotated yet");

    let mut app = annotating(&dir);
    let session = Session::open(&dir).unwrap();
    let event = session.reward_events().into_iter().find_map(|e| e.reaction_s).unwrap();
    mark_at(&mut app, event - 0.5, 'y');
    mark_at(&mut app, event + 1.0, 'y');
    assert_eq!(perform(&mut app), 1);

    let (after, set) = used(&dir);
    assert!(after.annotated_samples > 0 && after.annotated_samples == after.samples, "{after}");
    assert!((after.lambda2 - 0.5).abs() < 1e-12, "the auxiliary term is on: {after}");
    let nod: f32 = set
        .episodes
        .iter()
        .flat_map(|e| &e.samples)
        .filter_map(|s| s.annotations.as_ref())
        .flat_map(|bits| bits.chunks(10).map(|frame| frame[Channel::HeadNod.index()]))
        .sum();
    assert!(nod > 0.0, "the nod marked around the event lights its window");
}
