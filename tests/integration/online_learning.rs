//! Online learning end to end: `empathic live --headless` with the simulated observer
//! and the authors' checkpoint runs an episode whose belief moves, and the session it
//! records opens again with the belief and entropy of every step.

use empathic::session::Session;
use empathic::session::format::{EpisodeOrigin, Status};

use crate::support::{self, empathic, stderr, stdout};

#[test]
fn a_live_session_learns_and_replays_with_its_beliefs() {
    let Some(reference) = support::authors_data() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sessions");
    let model = reference.join("best_model.pth");
    let args = [
        "live",
        "--headless",
        "--participant",
        "p7",
        "--out",
        out.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--steps",
        "40",
        "--pace",
        "40",
        "--tail",
        "1",
        "--seed",
        "3",
        "--difficulty",
        "easy",
    ];
    let output = empathic(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    let said = stdout(&output);
    assert!(said.contains("simulated observer"), "{said}");
    assert!(said.contains("complete, 40 steps"), "{said}");
    let session = Session::open(&out.join("p7-online-seed3")).unwrap();
    assert_eq!(session.meta.status, Status::Complete);
    assert!(session.meta.simulated);
    assert!(matches!(
        session.meta.episode_origin,
        EpisodeOrigin::Online { seed: 3, steps: 40, .. }
    ));
    assert_eq!(session.steps.len(), 41);
    let uniform = 6_f64.ln();
    for step in &session.steps {
        let belief = step.belief.expect("every step carries the belief");
        assert!((belief.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        assert!(step.entropy.unwrap() <= uniform + 1e-12);
    }
    let pickups = session.steps.iter().filter(|s| s.reward != 0).count();
    assert!(pickups > 0, "40 steps take something");
    let moved = session.steps.iter().any(|s| s.entropy.unwrap() < uniform - 1e-6);
    let learned =
        said.contains("pickups learned from") && !said.contains(" 0 pickups learned from");
    assert!(learned, "{said}");
    // The last pickup's window may complete in the tail, after the last step is shown.
    assert!(moved || pickups == 1, "{said}");
    let dir = out.join("p7-online-seed3");
    let replay = empathic(&["robotaxi", "replay", dir.to_str().unwrap(), "--render-step", "40"]);
    assert!(replay.status.success(), "{}", stderr(&replay));
    assert!(stdout(&replay).contains("40"), "{}", stdout(&replay));
}

#[test]
fn live_without_a_model_says_it_uses_the_bundled_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sessions");
    let args = ["live", "--headless", "--participant", "p1", "--steps", "3", "--pace", "20"];
    let output = empathic(&[&args[..], &["--tail", "0", "--out", out.to_str().unwrap()]].concat());
    assert!(output.status.success(), "{}", stderr(&output));
    let first = stdout(&output).lines().next().unwrap_or_default().to_owned();
    assert!(
        first.starts_with("mapping: models/bundled-cohort (bundled with empathic), "),
        "{first}"
    );
}

#[test]
fn a_live_timeline_says_when_each_step_was_shown_and_the_ranking_it_followed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sessions");
    let args = ["live", "--headless", "--participant", "p1", "--steps", "4", "--pace", "20"];
    let output = empathic(&[&args[..], &["--tail", "0", "--out", out.to_str().unwrap()]].concat());
    assert!(output.status.success(), "{}", stderr(&output));
    let folder = std::fs::read_dir(&out).unwrap().next().unwrap().unwrap().path();
    let session = Session::open(&folder).unwrap();
    assert_eq!(session.steps.len(), 5);
    let start = session.meta.started_unix_ms.unwrap();
    for step in &session.steps {
        let shown = step.unix_ms.unwrap() - start;
        assert_eq!(shown, (step.t_s * 1000.0).round() as u64, "step {}", step.step);
    }
    assert!(session.steps.windows(2).all(|pair| pair[0].unix_ms < pair[1].unix_ms));
    assert_eq!(session.steps[0].ranking, None, "nothing chose the initial field");
    assert!(session.steps[1..].iter().all(|step| step.ranking.is_some_and(|r| r < 6)));
}
