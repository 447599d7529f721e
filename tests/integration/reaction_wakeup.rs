//! A row written by another process (the OpenFace double, in 8 KB chunks) reaches the
//! follower and the belief without waiting for a timer: the follower looks at its file
//! only when inotify wakes it (its polling fallback disabled), and the session takes
//! rows in only at the ticks its wakeup asks for. A timer left on the path would leave
//! these tests waiting; none measures time.

use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;

use empathic::app::action::Action;
use empathic::app::capture::ReactionPlan;
use empathic::app::learning::{LearningSession, LearningSetup};
use empathic::app::recording::RecordingRun;
use empathic::app::view::View;
use empathic::app::work::Effect;
use empathic::reactions::live::{LiveEvent, LiveSource, Wakeup};

use crate::openface_double::{clip, double};

/// A polling interval never reached: only a change of the file wakes the follower.
const NEVER: Duration = Duration::MAX;
/// How long a wakeup may take before the test gives up (a hang guard, not a measure).
const HANG: Duration = Duration::from_secs(120);
const ROWS: u64 = 300;

fn counted_wakeup() -> (Wakeup, Receiver<()>) {
    let (wake, wakes) = channel();
    (
        Wakeup::new(move || {
            let _ = wake.send(());
        }),
        wakes,
    )
}

/// The double's video run of [`ROWS`] frames (`-aus -pose`, as fast as it can) into `csv`.
fn write_rows(dir: &std::path::Path, csv: &std::path::Path) -> std::process::Child {
    let video = clip(dir);
    let args = ["-f", video.to_str().unwrap(), "-aus", "-pose", "-of", csv.to_str().unwrap()];
    double(&args, &[("OPENFACE_DOUBLE_FRAMES", ROWS.to_string())]).spawn().unwrap()
}

#[test]
fn rows_from_another_process_wake_a_follower_that_never_polls() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("webcam.csv");
    let mut source = LiveSource::follow_every(&csv, NEVER);
    let (wakeup, wakes) = counted_wakeup();
    source.wake_with(wakeup);
    let mut child = write_rows(dir.path(), &csv);
    let mut frames = Vec::new();
    while frames.len() < ROWS as usize {
        assert!(wakes.recv_timeout(HANG).is_ok(), "no wakeup after frame {:?}", frames.last());
        frames.extend(source.poll().into_iter().filter_map(|event| match event {
            LiveEvent::Frame { frame, .. } => Some(frame.frame),
            _ => None,
        }));
    }
    assert!(child.wait().unwrap().success());
    assert_eq!(frames, (1..=ROWS).collect::<Vec<u64>>(), "every row once, in order");
}

#[test]
fn a_live_session_takes_the_rows_in_at_the_ticks_its_wakeup_asks_for() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("webcam.csv");
    let mut live = empathic::cli::app::bundled_live().unwrap();
    live.update(Action::Start);
    let Some(Effect::StartLive(setup)) = live.take_effects().pop() else {
        panic!("Enter starts the Live view's session")
    };
    let setup = LearningSetup {
        sessions_dir: dir.path().join("sessions"),
        reactions: ReactionPlan::Follow { path: csv.clone(), face: 0 },
        ..*setup
    };
    let mut session = LearningSession::start(setup, std::time::Instant::now()).unwrap();
    let (wakeup, wakes) = counted_wakeup();
    session.wake_on_reactions(wakeup);
    let mut child = write_rows(dir.path(), &csv);
    while session.latest_frame() < Some(ROWS) {
        let taken = session.latest_frame();
        assert!(wakes.recv_timeout(HANG).is_ok(), "no wakeup after frame {taken:?}");
        // A tick in which no time passes: nothing but the rows can change the belief.
        session.update(Action::Tick(Duration::ZERO));
    }
    assert!(child.wait().unwrap().success());
    assert_eq!(session.source_status().frames, ROWS, "every row recorded once");
    session.finish("test over").unwrap();
}
