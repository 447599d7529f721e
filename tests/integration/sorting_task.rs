//! The robot sorting task from the command line: the bundled trajectories regenerate
//! byte for byte and check clean, a damaged file is named with its line, and the
//! playback view draws the arm from above and from the side.

use crate::support;

use std::path::{Path, PathBuf};

use empathic::app::trajectory::TrajectoryPlayback;
use empathic::sorting::{Table, Trajectory};
use empathic::ui::theme::{ColorMode, Theme};
use empathic::ui::trajectory::{MIN_SIZE, TrajectoryView};
use insta::assert_snapshot;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use support::{empathic, stderr, stdout};

fn bundled() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sorting")
}

fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn the_bundled_trajectories_regenerate_byte_for_byte_and_check_clean() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sorting");
    let output = empathic(&["sorting", "generate", "--out", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(names(&out), names(&bundled()));
    for name in names(&out) {
        let fresh = std::fs::read(out.join(&name)).unwrap();
        assert!(
            fresh == std::fs::read(bundled().join(&name)).unwrap(),
            "{name} differs from a fresh run"
        );
    }
    let again = empathic(&["sorting", "generate", "--out", out.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("never overwritten"), "{}", stderr(&again));
    let mut check = vec!["sorting".to_owned(), "check".to_owned()];
    check.extend(
        names(&out)
            .iter()
            .filter(|n| Path::new(n).extension().is_some_and(|e| e == "csv"))
            .map(|n| out.join(n).display().to_string()),
    );
    let args: Vec<&str> = check.iter().map(String::as_str).collect();
    let output = empathic(&args);
    assert!(output.status.success(), "{}", stdout(&output));
    assert!(stdout(&output).ends_with("total: 8 files, 0 unusable\n"), "{}", stdout(&output));
    assert!(stdout(&output).contains("return -1, 1 plan change\n"), "{}", stdout(&output));
    assert!(stdout(&output).contains("return +2, 0 plan changes\n"), "{}", stdout(&output));
}

#[test]
fn a_damaged_trajectory_is_named_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(bundled().join("recycle-can.csv")).unwrap();
    let damaged: String =
        text.lines().enumerate().filter(|(i, _)| *i != 40).flat_map(|(_, l)| [l, "\n"]).collect();
    let file = dir.path().join("recycle-can.csv");
    std::fs::write(&file, damaged).unwrap();
    let table = bundled().join("table.json");
    let output =
        empathic(&["sorting", "check", file.to_str().unwrap(), "--table", table.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1));
    assert!(stdout(&output).contains("recycle-can.csv:41: time 1"), "{}", stdout(&output));
    let alone = empathic(&["sorting", "play", file.to_str().unwrap(), "--render-at", "1"]);
    assert_eq!(alone.status.code(), Some(2));
    assert!(stderr(&alone).contains("no table.json beside it"), "{}", stderr(&alone));
}

fn playback_at(name: &str, time_s: f64) -> TrajectoryPlayback {
    let trajectory = Trajectory::read(&bundled().join(format!("{name}.csv"))).unwrap();
    let table = Table::read(&bundled().join("table.json")).unwrap();
    let mut state = TrajectoryPlayback::new(name, trajectory, table);
    state.seek_time(time_s);
    state
}

fn draw(
    state: &TrajectoryPlayback,
    theme: &Theme,
    width: u16,
    height: u16,
) -> Terminal<TestBackend> {
    let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
    terminal
        .draw(|frame| frame.render_widget(TrajectoryView::playback(state, theme), frame.area()))
        .unwrap();
    terminal
}

#[test]
fn carrying_the_cup_to_the_bin_at_80x24() {
    let theme = Theme::load(None, ColorMode::TrueColor).unwrap();
    let terminal = draw(&playback_at("can-then-cup", 5.5), &theme, 80, 24);
    assert_snapshot!(terminal.backend());
}

#[test]
fn the_can_in_the_bin_at_120x40() {
    let theme = Theme::load(None, ColorMode::TrueColor).unwrap();
    let terminal = draw(&playback_at("recycle-can", 8.0), &theme, 120, 40);
    assert_snapshot!(terminal.backend());
    let runs = support::style_runs(terminal.backend().buffer(), &theme);
    assert!(runs.contains("positive"), "the can and the return are drawn as positive");
}

#[test]
fn below_the_minimum_size_it_says_so() {
    let theme = Theme::load(None, ColorMode::None).unwrap();
    let state = playback_at("recycle-can", 0.0);
    let fits = draw(&state, &theme, MIN_SIZE.0, MIN_SIZE.1);
    assert!(!format!("{:?}", fits.backend()).contains("too small"));
    let small = draw(&state, &theme, MIN_SIZE.0 - 1, MIN_SIZE.1);
    assert!(format!("{:?}", small.backend()).contains("too small"));
}

#[test]
fn help_is_stable() {
    assert_snapshot!("sorting_help", stdout(&empathic(&["sorting", "--help"])));
    assert_snapshot!("sorting_play_help", stdout(&empathic(&["sorting", "play", "--help"])));
}

#[test]
fn simulated_persons_watch_a_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot");
    let file = bundled().join("wrong-then-can.csv");
    let output = empathic(&[
        "simulate",
        "observer",
        "--trajectory",
        file.to_str().unwrap(),
        "--population-seed",
        "3",
        "--persons",
        "2",
        "--difficulty",
        "easy",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let timeline: empathic::timeline::Timeline =
        serde_json::from_str(&std::fs::read_to_string(out.join("timeline.json")).unwrap()).unwrap();
    assert_eq!(timeline.rewards().map(|(_, v)| v).collect::<Vec<_>>(), [2.0]);
    for person in ["person-00", "person-01"] {
        let csv = std::fs::read_to_string(out.join(person).join("openface.csv")).unwrap();
        // 30 fps over the trajectory's 11.8 s, and the header.
        assert!(csv.lines().count() > 300, "{person}");
    }
}
