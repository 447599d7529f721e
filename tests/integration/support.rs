//! Helpers shared by the integration tests.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use empathic::ui::theme::Theme;
use ratatui::buffer::Buffer;
use ratatui::style::{Color, Modifier, Style};

/// What a style shows: colours (reset counts as none) and modifiers.
fn look(style: Style) -> (Option<Color>, Option<Color>, Modifier) {
    let shown = |c: Option<Color>| c.filter(|&c| c != Color::Reset);
    (shown(style.fg), shown(style.bg), style.add_modifier)
}

/// The theme roles that look like `style` ("plain" for none), joined by `|`.
fn roles_of(theme: &Theme, style: Style) -> String {
    if look(style) == look(Style::default()) {
        return "plain".to_owned();
    }
    let names: Vec<&str> = theme
        .roles()
        .into_iter()
        .filter(|(_, s)| look(*s) == look(style))
        .map(|(n, _)| n)
        .collect();
    if names.is_empty() { format!("{style:?}") } else { names.join("|") }
}

/// The frames of a session's reaction segment, read from its file.
pub fn segment_frames(
    segment: &empathic::session::ReactionSegment,
) -> Vec<empathic::reactions::openface::Frame> {
    segment.frames().unwrap().collect::<Result<_, _>>().unwrap()
}

/// Runs the built binary with `args`.
pub fn empathic(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_empathic"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Runs the built binary with `args` in the folder `dir`.
pub fn empathic_in(dir: &Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_empathic"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// A finished command's standard output as text.
pub fn stdout(output: &std::process::Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// A finished command's standard error as text.
pub fn stderr(output: &std::process::Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// A copy of the bundled session `name` in `out` without the files `left_out`, for a
/// test to change.
pub fn copied_session(name: &str, out: &Path, left_out: &[&str]) -> PathBuf {
    let from = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions").join(name);
    let to = out.join(name);
    std::fs::create_dir(&to).unwrap();
    for entry in std::fs::read_dir(&from).unwrap() {
        let entry = entry.unwrap();
        if !left_out.iter().any(|file| entry.file_name() == *file) {
            std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
        }
    }
    to
}

/// The folder of the authors' reference data: `EMPATHIC_AUTHORS_DATA`, by default
/// `../shared/reference` beside the clone.
fn authors_data_folder() -> PathBuf {
    std::env::var_os("EMPATHIC_AUTHORS_DATA").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/reference"),
        PathBuf::from,
    )
}

/// What a test calls first when it needs the authors' reference data, which a user's
/// clone does not have: the data's folder, or `None` once the test is to be skipped.
/// The first skip says, in one line, how many tests skip and how to provide the data;
/// under `CI=true` or `EMPATHIC_REQUIRE_AUTHORS_DATA` a missing folder fails the test.
pub fn authors_data() -> Option<PathBuf> {
    static SKIPS_SAID: std::sync::Once = std::sync::Once::new();
    let folder = authors_data_folder();
    if folder.join("recordings").is_dir() {
        return Some(folder);
    }
    let required = std::env::var("CI").is_ok_and(|ci| ci == "true")
        || std::env::var_os("EMPATHIC_REQUIRE_AUTHORS_DATA").is_some();
    assert!(!required, "the authors' data is required here and {} has none", folder.display());
    SKIPS_SAID.call_once(|| {
        // Straight to the process's stderr: the harness captures `eprintln!` of tests that pass.
        let _ = writeln!(
            std::io::stderr(),
            "skipped {} tests that need the authors' data: {} has none (put the authors' \
             reference data there, or point EMPATHIC_AUTHORS_DATA at it)",
            tests_needing_authors_data(),
            folder.display()
        );
    });
    None
}

/// How many tests call [`authors_data`] (each calls it once, first), read from the test
/// sources so that the count cannot drift from them.
fn tests_needing_authors_data() -> usize {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/integration");
    let call = concat!("support::authors_data", "() else");
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(|entry| std::fs::read_to_string(entry.ok()?.path()).ok())
        .map(|source| source.matches(call).count())
        .sum()
}

/// Episode `index` of the authors' study run, regenerated draw for draw from their seed
/// (the same steps as their `episode_<index>.record`, which a user's clone does not have).
pub fn study_episode(index: usize) -> empathic::robotaxi::Recording {
    let mut run = empathic::robotaxi::study_agent::study_episodes(index + 1);
    run.swap_remove(index)
}

/// [`study_episode`] written into `dir` as the authors named it, `episode_<index>.record`.
pub fn study_episode_file(dir: &Path, index: usize) -> PathBuf {
    let path = dir.join(format!("episode_{index}.record"));
    std::fs::write(&path, study_episode(index).to_legacy_text()).unwrap();
    path
}

/// Each row's runs of equally styled cells, named by theme role, for style snapshots.
pub fn style_runs(buf: &Buffer, theme: &Theme) -> String {
    let mut out = String::new();
    for y in buf.area.top()..buf.area.bottom() {
        let mut runs: Vec<(u16, u16, String)> = Vec::new();
        for x in buf.area.left()..buf.area.right() {
            let style = buf[(x, y)].style();
            let role = roles_of(theme, style);
            match runs.last_mut() {
                Some((_, end, last)) if *last == role => *end = x,
                _ => runs.push((x, x, role)),
            }
        }
        let row: Vec<String> = runs.iter().map(|(a, b, role)| format!("{a}-{b} {role}")).collect();
        let _ = writeln!(out, "{y:>2}: {}", row.join(", "));
    }
    out
}

/// The application as it opens (the bundled session `sim-00-mixed-seed2020` observed and
/// replayed with the bundled checkpoint, the built-in `recycle-can` trajectory, a
/// practice field on seed 0) at fixed states: observed at 20 s and replayed at step 13,
/// the bundled `can-then-cup` trajectory at 5.5 s, its proxy test at step 13 (colours
/// from seed 5, proxy `ann`, violet ranked first), annotated at 20 s (a smile from 14 s
/// to 16.5 s, a nod opened at 18 s, not stored), training and evaluating with paths that
/// draw the same everywhere; on `view`.
pub fn app_on(view: empathic::app::view_id::ViewId) -> empathic::app::shell::App {
    use empathic::app::action::Action;
    use empathic::app::trajectory::TrajectoryPlayback;
    use empathic::app::view::View as _;
    use empathic::reactions::features::Stride;
    use empathic::session::Session;
    use empathic::sorting::table::Table;
    use empathic::sorting::trajectory::Trajectory;

    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let session = Session::open(&root.join("sessions/sim-00-mixed-seed2020")).unwrap();
    let mut app = empathic::cli::app::start().unwrap();
    let views = &mut app.views;
    views.replay.seek(13);
    views.observe.seek_time(20.0);
    let sorting_dir = root.join("sessions/sorting");
    let table = Table::read(&sorting_dir.join("table.json")).unwrap();
    let trajectory = Trajectory::read(&sorting_dir.join("can-then-cup.csv")).unwrap();
    views.sorting = TrajectoryPlayback::new("can-then-cup", trajectory, table);
    views.sorting.seek_time(5.5);
    views.train = empathic::app::train::TrainState::new(training_plan(), 4);
    views.proxy = empathic::app::proxy::ProxyTest::new(
        &session,
        empathic::experiments::Masking::seeded(5),
        Some("ann".to_owned()),
        false,
        Stride::DEFAULT,
    )
    .unwrap();
    views.proxy.update(Action::Rank(empathic::session::format::MaskColour::Violet));
    for _ in 0..13 {
        views.proxy.update(Action::StepForward);
    }
    views.evaluate = empathic::app::evaluate::EvaluateState::new(evaluation_plan());
    views.annotate = annotated(&session);
    app.update(Action::ShowView(view));
    app
}

/// `session` annotated as [`app_on`] shows it.
fn annotated(session: &empathic::session::Session) -> empathic::app::annotate::AnnotateState {
    use empathic::app::action::Action;
    use empathic::app::view::View as _;
    use empathic::reactions::annotations::Channel;

    let mut annotate = empathic::app::annotate::AnnotateState::new(
        session,
        false,
        empathic::reactions::features::Stride::DEFAULT,
    )
    .unwrap();
    for (time, channel) in
        [(14.0, Channel::Smile), (16.5, Channel::Smile), (18.0, Channel::HeadNod)]
    {
        annotate.seek_time(time);
        annotate.update(Action::Mark(channel));
    }
    annotate.seek_time(20.0);
    annotate
}

/// The tab bar of the application drawn `width` columns wide.
pub fn tab_bar(app: &empathic::app::shell::App, theme: &Theme, width: u16) -> String {
    let text = draw_app(app, theme, width, 24).backend().to_string();
    text.lines().next().unwrap_or_default().trim_matches('"').to_owned()
}

/// The application drawn into a test terminal of the given size.
pub fn draw_app<S: empathic::ui::shell::Drawn>(
    app: &empathic::app::shell::App<S>,
    theme: &Theme,
    width: u16,
    height: u16,
) -> ratatui::Terminal<ratatui::backend::TestBackend> {
    let backend = ratatui::backend::TestBackend::new(width, height);
    let mut terminal = ratatui::Terminal::new(backend).unwrap();
    terminal
        .draw(|frame| {
            frame.render_widget(empathic::ui::shell::AppView { app, theme }, frame.area());
        })
        .unwrap();
    terminal
}

/// The text of the application drawn in `terminal`, the two status rows above its hint
/// line left out: what they say depends on when a simulated observer's first frame
/// arrives, in real time.
pub fn without_live_status(terminal: &ratatui::Terminal<ratatui::backend::TestBackend>) -> String {
    let text = terminal.backend().to_string();
    let rows: Vec<&str> = text.lines().collect();
    let status = rows.len().saturating_sub(3)..rows.len().saturating_sub(1);
    let kept = rows.iter().enumerate().filter(|(row, _)| !status.contains(row));
    kept.map(|(_, line)| *line).collect::<Vec<_>>().join("\n")
}

/// The Train view's default plan with paths that draw the same on every machine.
pub fn training_plan() -> empathic::app::jobs::training::TrainPlan {
    use empathic::app::jobs::training::OutFolder;
    let mut plan = empathic::cli::app::bundled_training().unwrap();
    plan.sessions = vec![std::path::PathBuf::from("sessions")];
    plan.out = OutFolder::FirstFreeIn(std::path::PathBuf::from("runs"));
    plan
}

/// A robot sorting session in `out`: one simulated person (seed 9, easy) watching the
/// bundled `can-then-cup` trajectory; returns its folder.
pub fn robot_session(out: &Path) -> PathBuf {
    use empathic::reactions::observer::{Difficulty, Population};
    use empathic::session::simulated::{RobotCohortSpec, generate_robot};
    use empathic::sorting::{Table, Trajectory};

    let sorting = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sorting");
    let trajectory = Trajectory::read(&sorting.join("can-then-cup.csv")).unwrap();
    let spec = RobotCohortSpec {
        subjects: 1,
        trajectories: vec![(trajectory, "can-then-cup.csv".to_owned())],
        table: Table::read(&sorting.join("table.json")).unwrap(),
        per_person: 1,
        population: Population::new(9, Difficulty::Easy),
        tail_s: 1.0,
    };
    generate_robot(&spec, out).unwrap().remove(0)
}

/// The Evaluate view's default plan with paths that draw the same on every machine.
pub fn evaluation_plan() -> empathic::app::jobs::evaluation::EvaluatePlan {
    use empathic::app::jobs::evaluation::RobotSessions;
    let mut plan = empathic::cli::app::bundled_evaluation().unwrap();
    plan.run = PathBuf::from("models/bundled-cohort");
    plan.sessions = vec![PathBuf::from("sessions")];
    plan.robot =
        RobotSessions::Simulated { subjects: 4, dir: PathBuf::from("runs/robot-cohort-seed0") };
    plan
}

/// `csv` with every row twice, as face 0 and face 1 (the layout `FaceLandmarkVidMulti`
/// writes when someone walks behind the participant); a `face_id` column is added after
/// `frame` when the file has none.
pub fn two_faces(csv: &str) -> String {
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let face_column = names.iter().position(|&name| name == "face_id");
    let mut out = match face_column {
        Some(_) => header.to_owned(),
        None => header.replacen("frame, ", "frame, face_id, ", 1),
    } + "\n";
    for line in lines {
        for face in ["0", "1"] {
            let mut fields: Vec<&str> = line.split(',').collect();
            match face_column {
                Some(column) => fields[column] = face,
                None => fields.insert(1, face),
            }
            out.push_str(&fields.join(","));
            out.push('\n');
        }
    }
    out
}

/// The 17 AU intensities of data row `row` (0-based) of an OpenFace CSV's text.
pub fn openface_au_r(text: &str, row: usize) -> [f64; 17] {
    let frames = empathic::reactions::openface::parse_csv(text.as_bytes(), "csv").unwrap().frames;
    frames[row].au_r
}
