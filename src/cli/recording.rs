//! Recording a session from a command: where its reactions come from, what is checked
//! before it starts, how it runs without a terminal, and what is said when it ends
//! (also for the sessions the application's Live and Practice views leave running).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Result, bail};
use clap::Args;

use super::console::{require_terminal, say, warn};
use super::lsl::LslOpenFaceArgs;
use super::numbers;
use super::openface::OpenFaceArgs;
use crate::app::action::Action;
use crate::app::capture::ReactionPlan;
use crate::app::learning::LearningFinished;
use crate::app::live::LiveState;
use crate::app::practice::PracticeState;
use crate::app::recording::{Finished, RecordingRun, self_ending};
use crate::app::session_slot::SessionMessage;
use crate::reactions::live::Wakeup;
use crate::reactions::observer::{Difficulty, Population};
use crate::robotaxi::RewardMapping;
use crate::terminal::{Ending, Signals};

#[derive(Debug, Args)]
#[command(next_help_heading = "Reactions (default: the simulated observer)")]
#[command(group(clap::ArgGroup::new("reaction_source").multiple(true)
    .args(["follow", "stdin", "lsl_openface", "openface", "camera", "video"])))]
pub(super) struct RecordReactions {
    #[command(flatten)]
    started: OpenFaceArgs,
    /// Follow the CSV an OpenFace started by hand is writing (`FeatureExtraction
    /// -device 0 -aus -pose -of FILE`).
    #[arg(long, value_name = "FILE.csv",
          conflicts_with_all = ["stdin", "lsl_openface", "openface", "camera", "video"])]
    follow: Option<PathBuf>,
    /// With --follow: record even though the file does not exist yet (OpenFace is
    /// about to create it); without it, a missing file is an error.
    #[arg(long, requires = "follow")]
    wait_for_file: bool,
    /// Read OpenFace lines from standard input.
    #[arg(long, conflicts_with_all = ["lsl_openface", "openface", "camera", "video"])]
    stdin: bool,
    #[command(flatten)]
    lsl: LslOpenFaceArgs,
    /// With OpenFace's output: the face to read in output of several faces
    /// (`face_id`; 0 is the first); the other faces' rows are recorded, not used.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "reaction_source",
          value_parser = numbers::count(0_u32, 1000))]
    face: u32,
    /// Seed of the simulated population.
    #[arg(long, value_name = "S", default_value_t = 0, conflicts_with = "reaction_source",
          value_parser = numbers::seed)]
    population_seed: u64,
    /// easy, paper-like, or null (gestures independent of events).
    #[arg(
        long,
        value_name = "D",
        default_value = "paper-like",
        conflicts_with = "reaction_source"
    )]
    difficulty: Difficulty,
    /// Which person of the population watches.
    #[arg(long, value_name = "I", default_value_t = 0, conflicts_with = "reaction_source",
          value_parser = numbers::count(0_usize, 999))]
    person: usize,
    /// Which of the person's sessions this is (fresh randomness, same person).
    #[arg(long, value_name = "K", default_value_t = 0, conflicts_with = "reaction_source",
          value_parser = numbers::count(0_u64, 1_000_000))]
    observer_session: u64,
}

impl RecordReactions {
    /// Takes the reactions from OpenFace started as `started` says (the application's
    /// Live and Practice views take the command line's).
    pub(super) fn start_openface(&mut self, started: OpenFaceArgs) {
        self.started = started;
    }

    /// Takes the reactions from the LSL stream `lsl` names, if it names one (the
    /// application's Live view takes the command line's).
    pub(super) fn take_lsl_openface(&mut self, lsl: LslOpenFaceArgs) {
        self.lsl = lsl;
    }
}

/// What a recording needs before it starts: a tail of 0 to 600 s, a terminal unless
/// `headless`, and a followed file that exists (unless waiting for it was asked).
pub(super) fn check_recording(
    tail: f64,
    reactions: &RecordReactions,
    headless: bool,
) -> Result<()> {
    check_tail(tail)?;
    if !headless {
        require_terminal(Some("--headless"))?;
    }
    check_follow(reactions)
}

/// A recording's tail and reactions, as [`check_recording`] checks them.
pub(super) fn check_reactions(tail: f64, reactions: &RecordReactions) -> Result<()> {
    check_tail(tail)?;
    check_follow(reactions)
}

fn check_tail(tail: f64) -> Result<()> {
    anyhow::ensure!(
        tail.is_finite() && (0.0..=600.0).contains(&tail),
        "--tail must be between 0 and 600 seconds (got {tail})"
    );
    Ok(())
}

fn check_follow(reactions: &RecordReactions) -> Result<()> {
    reactions.started.launch()?;
    if let Some(path) = &reactions.follow {
        let fifo = std::fs::metadata(path)
            .is_ok_and(|m| std::os::unix::fs::FileTypeExt::is_fifo(&m.file_type()));
        if fifo {
            bail!(
                "--follow {}: a named pipe cannot be followed: the features need OpenFace's \
                 -aus, and with -aus OpenFace ends by reading its CSV back to rewrite it, which \
                 blocks for ever on a pipe; let OpenFace write a regular file, or pipe it into \
                 --stdin",
                path.display()
            );
        }
        if !reactions.wait_for_file && !path.exists() {
            bail!(
                "--follow {}: the file does not exist; start OpenFace first (FeatureExtraction \
                 -device 0 -of FILE), or give --wait-for-file to wait for it",
                path.display()
            );
        }
        if let Some(idle) = finished_file(path) {
            warn(&format!(
                "warning: --follow {}: nothing was written to it for {idle} s and it already \
                 holds data: if OpenFace has finished it, its lines arrive at once and the \
                 session gets no live reactions (unusable: `session check` says so); follow \
                 the file while FeatureExtraction writes it",
                path.display()
            ));
        }
    }
    Ok(())
}

/// A file is taken for one OpenFace has finished when it holds more than a header and
/// was last written this long ago (OpenFace writes every frame as it comes, 30 a second).
const FINISHED_AFTER_S: u64 = 5;

/// How many whole seconds ago `path` was last written, when it holds more than a header
/// line and that is at least [`FINISHED_AFTER_S`] ago.
fn finished_file(path: &std::path::Path) -> Option<u64> {
    let metadata = std::fs::metadata(path).ok()?;
    let idle = metadata.modified().ok()?.elapsed().ok()?.as_secs();
    let mut reader = std::io::BufReader::new(std::fs::File::open(path).ok()?);
    let mut line = Vec::new();
    let mut lines = 0;
    while lines < 2 && std::io::BufRead::read_until(&mut reader, b'\n', &mut line).ok()? > 0 {
        if !line.ends_with(b"\n") {
            break;
        }
        lines += 1;
        line.clear();
    }
    (idle >= FINISHED_AFTER_S && lines > 1).then_some(idle)
}

/// Where `reactions` says the reactions come from: OpenFace started, an LSL stream
/// (found and checked), a file, standard input or the simulated observer.
pub(super) fn reaction_plan(reactions: &RecordReactions) -> Result<ReactionPlan> {
    let face = reactions.face;
    if let Some(launch) = reactions.started.launch()? {
        return Ok(ReactionPlan::Started { launch, face });
    }
    if let Some(plan) = reactions.lsl.plan(face)? {
        return Ok(plan);
    }
    Ok(match (&reactions.follow, reactions.stdin) {
        (Some(path), _) => ReactionPlan::Follow { path: path.clone(), face },
        (None, true) => ReactionPlan::Stdin { face },
        (None, false) => ReactionPlan::Simulated {
            population: Population::new(reactions.population_seed, reactions.difficulty),
            person: reactions.person,
            session: reactions.observer_session,
        },
    })
}

/// Says where a recording is written and where its reactions come from.
pub(super) fn announce(live: &(impl RecordingRun + ?Sized)) {
    say(&format!("recording {}", live.dir().display()));
    say(&format!("reactions: {}", live.source_status().label));
}

/// Why a session's recording ended, as stored in it.
pub(super) fn end_reason(
    live: &impl RecordingRun,
    ended: &std::io::Result<Ending>,
) -> &'static str {
    self_ending(live).unwrap_or_else(|| {
        ended.as_ref().map_or("the terminal view failed", |ending| ending.reason())
    })
}

pub(super) fn saved_line(finished: &Finished) -> String {
    let clock = finished.clock.map_or_else(
        || "no clock estimate".to_owned(),
        |c| format!("clock offset {:+.3} s ± {:.3} s", c.offset_s, c.spread_s),
    );
    format!("saved {}, {clock}", finished.outline())
}

/// How long a headless session sleeps at most between ticks: its steps' and its
/// signals' granularity (reactions wake it at once).
const HEADLESS_TICK: Duration = Duration::from_millis(20);

/// Runs the session without a terminal, a progress line per second, until it is
/// complete, recording fails or a signal arrives.
pub(super) fn run_headless(
    live: &mut (impl RecordingRun + ?Sized),
    start: Instant,
    signals: &Signals,
) -> Ending {
    let mut last = start;
    let mut next_report = 1.0;
    let (wake, reactions) = std::sync::mpsc::channel();
    live.wake_on_reactions(Wakeup::new(move || {
        let _ = wake.send(());
    }));
    loop {
        if let Some(ending) = signals.received() {
            return ending;
        }
        if live.is_complete() || live.failure().is_some() {
            return Ending::Quit;
        }
        let _ = reactions.recv_timeout(HEADLESS_TICK);
        let now = Instant::now();
        live.update(Action::Tick(now - last));
        last = now;
        let t = live.elapsed().as_secs_f64();
        if t >= next_report {
            next_report = t.floor() + 1.0;
            say(&progress_line(live));
        }
    }
}

fn progress_line(live: &(impl RecordingRun + ?Sized)) -> String {
    let (step, last) = live.position();
    let source = live.source_status();
    let clock = source.clock.map_or_else(
        || "clock -".to_owned(),
        |c| format!("clock {:+.3}±{:.3} s", c.offset_s, c.spread_s),
    );
    let missing = source
        .missing_file
        .map_or_else(String::new, |path| format!(" FILE MISSING: {path} (waiting for OpenFace)"));
    let faces = match source.other_faces {
        0 => String::new(),
        n => format!(" face {} ({n} rows of other faces left out)", source.face),
    };
    let notes = source.notes().iter().fold(String::new(), |mut notes, note| {
        notes.push_str("; ");
        notes.push_str(note);
        notes
    });
    format!(
        "t={:.1}s {} {step}/{last} return {:+} frames {} ({:.1} fps) bad {} {clock}{faces}{missing}{notes}",
        live.elapsed().as_secs_f64(),
        live.unit(),
        live.total(),
        source.frames,
        source.fps,
        source.bad_lines
    )
}

/// Says what a recording left out of output of several faces, once it ended.
pub(super) fn note_other_faces(note: Option<&str>) {
    if let Some(note) = note {
        warn(&format!("note: {note}"));
    }
}

/// Finalises the Live view's session still running when the application closed (or
/// says where the one it finished was saved); `ended` is how the application ended.
pub(super) fn finish_live_on_exit(
    live: &mut LiveState,
    ended: &std::io::Result<crate::terminal::Ending>,
) {
    if let Some(session) = live.take_session() {
        let reason = end_reason(&session, ended);
        let finished = session.finish(reason);
        match &finished {
            Ok(finished) => {
                note_other_faces(finished.faces_note.as_deref());
                say(&learned_line(finished));
            }
            Err(error) => say(&format!("the live session was not finalised: {error}")),
        }
        let finished = finished.map(Box::new).map_err(|error| crate::report::one_line(&error));
        live.receive(SessionMessage::Finished(finished));
    } else if let Some(finished) = live.saved() {
        say(&learned_line(finished));
    }
}

pub(super) fn learned_line(finished: &LearningFinished) -> String {
    let belief: Vec<String> = finished.final_belief.iter().map(|p| format!("{p:.3}")).collect();
    format!(
        "saved {}; belief after the tail [{}] over rankings {}",
        finished.summary(),
        belief.join(", "),
        rankings(),
    )
}

/// The rankings' values in order, e.g. `0 = (+6, -1, -5)` for (passenger, roadblock,
/// parked car).
fn rankings() -> String {
    let names: Vec<String> = RewardMapping::RANKINGS
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let [p, r, c] = crate::robotaxi::ObjectKind::ALL.map(|k| m.value(k));
            format!("{i} = ({p:+}, {r:+}, {c:+})")
        })
        .collect();
    format!("{} (passenger, roadblock, parked car)", names.join("; "))
}

/// Finalises the practice session still recording when the application closed (or
/// says where the one it finished was saved); `ended` is how the application ended.
pub(super) fn finish_practice_on_exit(
    practice: &mut PracticeState,
    ended: &std::io::Result<crate::terminal::Ending>,
) {
    if let Some(session) = practice.take_session() {
        let reason = end_reason(&session, ended);
        let finished = session.finish(reason);
        if let Ok(finished) = &finished {
            note_other_faces(finished.faces_note.as_deref());
        }
        let failure = finished.as_ref().err().map(ToString::to_string);
        let finished = finished.map(Box::new).map_err(|error| crate::report::one_line(&error));
        practice.receive(SessionMessage::Finished(finished));
        if let Some(error) = failure {
            say(&format!("the practice session was not finalised: {error}"));
        }
    }
    for finished in practice.drives() {
        say(&saved_line(finished));
    }
}
