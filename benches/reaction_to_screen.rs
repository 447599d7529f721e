//! Reaction to screen: OpenFace rows written by another process, through the real
//! follower and the application's Live view, to the belief and to the terminal.
//!
//! The OpenFace test double (`openface-double`, SIMULATED frames) writes its CSV as
//! FeatureExtraction does, through an 8 KB buffer whose writes end mid-line, and logs
//! for each write the rows it completes with the wall clock just before the write
//! (`OPENFACE_DOUBLE_WRITE_LOG`). The application runs as `empathic live --follow`
//! runs it: the bundled checkpoint, a live session following that CSV, the Live view
//! on screen, the same event loop ([`terminal::run_on`]) drawing through crossterm into
//! a real pseudo-terminal (120x40, read by a thread as a terminal emulator would),
//! written as standard output is (a `LineWriter`). The screen the loop runs is the
//! application's, observed from outside:
//! - after each update the loop hands it, the OpenFace frame number of the latest row
//!   the belief holds ([`LearningSession::latest_frame`]): a row reached the belief at
//!   the first update after which that number is at least its own;
//! - the frame drawn after that update: a row reached the screen when the first frame
//!   drawn from a state holding it was flushed to the terminal.
//!
//! Per row, the write to the belief and the write to the screen, p50, p99 and the
//! largest, with the load average beside (the machine is shared); "updating" counts the
//! rows whose tick changed the belief (a pickup's window completed), timed from the
//! earliest write among the rows that tick took. The targets (#23): p99 under 5 ms to the
//! belief, under one frame (33 ms) to the screen.
//!
//! Runs: a camera at 30 frames a second with every column (FeatureExtraction's default
//! output, about 5 KB a row: a write every one or two rows), with what a session starts
//! OpenFace with (`-aus -pose -gaze -2Dfp`, about 1.5 KB a row: a write every few rows),
//! with `-aus -pose` alone (about 250 bytes a row: a write a second), and a video of the
//! session's columns written as fast as the double can (a backlog the loop catches up on).

use std::cell::RefCell;
use std::fs::File;
use std::io::{LineWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::rc::Rc;
use std::sync::mpsc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crossterm::event::KeyEvent;
use empathic::app::action::Action;
use empathic::app::capture::ReactionPlan;
use empathic::app::learning::{LearningSession, LearningSetup};
use empathic::app::live::LiveState;
use empathic::app::view::View;
use empathic::app::view_id::ViewId;
use empathic::app::work::Effect;
use empathic::cli::app::{AppScreen, bundled_live, bundled_practice, start_with};
use empathic::reactions::process::{FEATURE_FLAGS, LATENCY_FLAGS};
use empathic::terminal::{self, Event, Screen};
use empathic::ui::theme::{ColorMode, Theme};
use ratatui::backend::CrosstermBackend;
use ratatui::layout::Rect;
use ratatui::{Frame, Terminal, TerminalOptions, Viewport};
use rustix::pty::{OpenptFlags, grantpt, openpt, ptsname, unlockpt};
use rustix::termios::{Winsize, tcsetwinsize};

const SIZE: (u16, u16) = (120, 40);
/// A run that takes no new row for this long has failed.
const STALLED: Duration = Duration::from_secs(60);

/// One run of the double.
struct Run {
    name: &'static str,
    columns: Columns,
    camera: bool,
    frames: u64,
    /// Frames a second (the camera's), or 0: as fast as it can.
    fps: u32,
}

/// Which columns the double writes.
#[derive(Clone, Copy)]
enum Columns {
    /// FeatureExtraction's default: all of them.
    Every,
    /// What a session starts OpenFace with.
    Session,
    /// What the features read, alone.
    Features,
}

impl Columns {
    fn flags(self) -> Vec<&'static str> {
        match self {
            Self::Every => Vec::new(),
            Self::Session => FEATURE_FLAGS.iter().chain(&LATENCY_FLAGS).copied().collect(),
            Self::Features => FEATURE_FLAGS.to_vec(),
        }
    }
}

const RUNS: [Run; 4] = [
    Run {
        name: "camera 30 fps, every column",
        columns: Columns::Every,
        camera: true,
        frames: 900,
        fps: 30,
    },
    Run {
        name: "camera 30 fps, -aus -pose -gaze -2Dfp",
        columns: Columns::Session,
        camera: true,
        frames: 900,
        fps: 30,
    },
    Run {
        name: "camera 30 fps, -aus -pose",
        columns: Columns::Features,
        camera: true,
        frames: 900,
        fps: 30,
    },
    Run {
        name: "video as fast as it can, -aus -pose -gaze -2Dfp",
        columns: Columns::Session,
        camera: false,
        frames: 6000,
        fps: 0,
    },
];

fn unix_ns() -> u128 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos())
}

fn load_average() -> String {
    let text = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    text.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
}

/// What the observed screen and the terminal's writer note, on the wall clock.
#[derive(Default)]
struct Marks {
    /// `(latest frame the belief holds, when)`, each time it grew.
    taken: Vec<(u64, u128)>,
    /// `(the rows a tick took, when)` for the ticks that updated the belief.
    updating: Vec<((u64, u64), u128)>,
    /// The latest frame of the state last drawn, until its frame is flushed.
    drawn_unflushed: Option<u64>,
    /// `(latest frame on screen, when it was flushed)`, each time it grew.
    drawn: Vec<(u64, u128)>,
}

/// The pseudo-terminal the application draws on, noting when a drawn frame is flushed.
struct StampedTerminal {
    out: LineWriter<File>,
    marks: Rc<RefCell<Marks>>,
}

impl Write for StampedTerminal {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        self.out.write(bytes)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()?;
        let mut marks = self.marks.borrow_mut();
        if let Some(frame) = marks.drawn_unflushed.take() {
            marks.drawn.push((frame, unix_ns()));
        }
        Ok(())
    }
}

/// The application's screen, watched after each update and each draw; it starts the
/// double once the live session runs, and quits once the last row is on screen.
struct Observed {
    screen: AppScreen,
    marks: Rc<RefCell<Marks>>,
    double: Option<Command>,
    child: Option<Child>,
    rows: u64,
    taken: u64,
    updates: usize,
    last_news: Instant,
}

impl Observed {
    fn session(&self) -> Option<&LearningSession> {
        self.screen.app().views.live.session()
    }
}

impl Screen for Observed {
    fn action_for(&self, key: KeyEvent) -> Option<Action> {
        self.screen.action_for(key)
    }

    fn update(&mut self, action: Action) {
        self.screen.update(action);
        let now = unix_ns();
        let Some(session) = self.session() else { return };
        let (latest, updates) = (session.latest_frame().unwrap_or(0), session.updates());
        if latest > self.taken {
            let mut marks = self.marks.borrow_mut();
            marks.taken.push((latest, now));
            if updates > self.updates {
                marks.updating.push(((self.taken + 1, latest), now));
            }
            (self.taken, self.updates) = (latest, updates);
            self.last_news = Instant::now();
        }
    }

    fn draw(&self, frame: &mut Frame) {
        self.screen.draw(frame);
        let mut marks = self.marks.borrow_mut();
        if marks.drawn.last().is_none_or(|&(shown, _)| shown < self.taken) {
            marks.drawn_unflushed = Some(self.taken);
        }
    }

    fn should_quit(&self) -> bool {
        let on_screen = self.marks.borrow().drawn.last().is_some_and(|&(f, _)| f >= self.rows);
        on_screen || self.screen.should_quit() || self.last_news.elapsed() > STALLED
    }

    fn animating(&self) -> bool {
        self.screen.animating()
    }

    fn receive(&mut self, message: empathic::app::work::Message) {
        self.screen.receive(message);
    }

    fn perform(&mut self, events: &mpsc::Sender<Event>) {
        self.screen.perform(events);
        if self.session().is_some() {
            if let Some(mut double) = self.double.take() {
                self.child = Some(double.spawn().expect("openface-double runs"));
                self.last_news = Instant::now();
            }
        }
    }
}

/// The double's command for `run`, writing `csv` and its write log `log`.
fn double(run: &Run, dir: &Path, csv: &Path, log: &Path) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_openface-double"));
    if run.camera {
        command.args(["-device", "0"]).env("OPENFACE_DOUBLE_FPS", run.fps.to_string());
    } else {
        let video = dir.join("clip.avi");
        std::fs::write(&video, b"not really a video").expect("a stand-in video");
        command.arg("-f").arg(video).env("OPENFACE_DOUBLE_SPEED", run.fps.to_string());
    }
    command
        .args(run.columns.flags())
        .arg("-of")
        .arg(csv)
        .env("OPENFACE_DOUBLE_FRAMES", run.frames.to_string())
        .env("OPENFACE_DOUBLE_WRITE_LOG", log)
        // The rewrite of `-aus` comes long after the bench is done with the live rows.
        .env("OPENFACE_DOUBLE_POSTPROCESS_MS", "600000")
        .stdout(Stdio::null());
    command
}

/// A pseudo-terminal of [`SIZE`], its output read (and dropped) by a thread.
fn pseudo_terminal() -> File {
    let master = openpt(OpenptFlags::RDWR | OpenptFlags::NOCTTY | OpenptFlags::CLOEXEC)
        .expect("a pseudo-terminal");
    grantpt(&master).expect("grantpt");
    unlockpt(&master).expect("unlockpt");
    let name = ptsname(&master, Vec::new()).expect("ptsname");
    let size = Winsize { ws_row: SIZE.1, ws_col: SIZE.0, ws_xpixel: 0, ws_ypixel: 0 };
    tcsetwinsize(&master, size).expect("the terminal's size");
    let terminal = File::options()
        .read(true)
        .write(true)
        .open(name.to_str().expect("a pty name"))
        .expect("the pty's terminal side");
    let mut master = File::from(master);
    std::thread::spawn(move || {
        let mut buffer = vec![0_u8; 64 * 1024];
        while matches!(master.read(&mut buffer), Ok(1..)) {}
    });
    terminal
}

/// The application `empathic live --follow CSV` opens, recording into `sessions`.
fn live_app(csv: &Path, sessions: PathBuf) -> empathic::app::shell::App {
    let mut live = bundled_live().expect("the bundled checkpoint opens");
    live.update(Action::Start);
    let Some(Effect::StartLive(setup)) = live.take_effects().pop() else {
        panic!("Enter starts the Live view's session")
    };
    let setup = LearningSetup {
        sessions_dir: sessions,
        reactions: ReactionPlan::Follow { path: csv.to_owned(), face: 0 },
        ..*setup
    };
    let practice = bundled_practice().expect("the Practice view's setup");
    let mut app =
        start_with(LiveState::starting_at_once(setup), practice).expect("the application opens");
    app.update(Action::ShowView(ViewId::Live));
    app
}

/// `(frame, written)` from the double's write log.
fn writes(log: &Path) -> Vec<(u64, u128)> {
    let text = std::fs::read_to_string(log).expect("the write log");
    let field = |word: Option<&str>| word.and_then(|w| w.parse().ok()).expect("a logged number");
    text.lines()
        .map(|line| {
            let mut words = line.split_whitespace();
            (field(words.next()) as u64, field(words.next()))
        })
        .collect()
}

/// For each write, the time until the first mark holding its frame, in milliseconds.
fn latencies(writes: &[(u64, u128)], marks: &[(u64, u128)]) -> Vec<f64> {
    let mut at = 0;
    let mut out = Vec::new();
    for &(frame, written) in writes {
        while marks.get(at).is_some_and(|&(held, _)| held < frame) {
            at += 1;
        }
        let Some(&(_, when)) = marks.get(at) else { break };
        out.push(when.saturating_sub(written) as f64 / 1e6);
    }
    out
}

fn figures(mut values: Vec<f64>, counted: &str) -> String {
    if values.is_empty() {
        return format!("no {counted}");
    }
    values.sort_by(f64::total_cmp);
    let at =
        |q: f64| values[((q * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1];
    format!(
        "p50 {:6.2} ms  p99 {:6.2} ms  max {:6.2} ms  ({} {counted})",
        at(0.5),
        at(0.99),
        values[values.len() - 1],
        values.len()
    )
}

fn measure(run: &Run, theme: &Theme) {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let (csv, log) = (dir.path().join("webcam.csv"), dir.path().join("writes.log"));
    let app = live_app(&csv, dir.path().join("sessions"));
    let marks = Rc::new(RefCell::new(Marks::default()));
    let out = StampedTerminal { out: LineWriter::new(pseudo_terminal()), marks: Rc::clone(&marks) };
    let viewport = Viewport::Fixed(Rect::new(0, 0, SIZE.0, SIZE.1));
    let mut terminal =
        Terminal::with_options(CrosstermBackend::new(out), TerminalOptions { viewport })
            .expect("a terminal on the pty");
    let mut screen = Observed {
        screen: AppScreen::new(app, theme.clone()),
        marks: Rc::clone(&marks),
        double: Some(double(run, dir.path(), &csv, &log)),
        child: None,
        rows: run.frames,
        taken: 0,
        updates: 0,
        last_news: Instant::now(),
    };
    let before = load_average();
    let started = Instant::now();
    let (sender, events) = mpsc::channel();
    terminal::run_on(&mut terminal, &mut screen, (&sender, &events));
    let took = started.elapsed();
    let after = load_average();
    if let Some(mut child) = screen.child.take() {
        let _ = child.kill();
        let _ = child.wait();
    }
    let written = writes(&log);
    let marks = marks.borrow();
    let chunks = {
        let mut stamps: Vec<u128> = written.iter().map(|w| w.1).collect();
        stamps.dedup();
        stamps.len()
    };
    let first_write =
        |rows: (u64, u64)| written.iter().find(|w| w.0 >= rows.0 && w.0 <= rows.1).map(|w| w.1);
    let updating: Vec<f64> = marks
        .updating
        .iter()
        .filter_map(|&(rows, when)| Some(when.saturating_sub(first_write(rows)?) as f64 / 1e6))
        .collect();
    println!(
        "{}: {} rows in {chunks} writes, {:.1} s; load average {before} before, {after} after",
        run.name,
        written.len(),
        took.as_secs_f64()
    );
    println!("  write to belief  {}", figures(latencies(&written, &marks.taken), "rows"));
    println!("  write to screen  {}", figures(latencies(&written, &marks.drawn), "rows"));
    println!("  belief updated   {}", figures(updating, "ticks"));
}

fn main() {
    // `cargo bench` passes `--bench`; a filter picks runs by name.
    let filter: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let theme = Theme::load(None, ColorMode::TrueColor).expect("the default theme loads");
    println!(
        "reaction to screen: openface-double (SIMULATED frames) -> follower (inotify) -> \
         Live view {}x{} on a pty",
        SIZE.0, SIZE.1
    );
    for run in RUNS.iter().filter(|r| filter.iter().all(|f| r.name.contains(f.as_str()))) {
        measure(run, &theme);
    }
}
