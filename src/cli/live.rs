//! `empathic live`: the belief-driven agent learning online from a person's reactions
//! (OpenFace followed or on standard input, or the simulated observer), recorded as a
//! session whose timeline carries the belief and its entropy at every step.

use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};

use super::console::say;
use super::recording::{
    announce, check_recording, end_reason, learned_line, note_other_faces, run_headless,
};
use super::setup::{LiveArgs, live_setup};
use crate::app::learning::LearningSession;
use crate::app::live::{LiveStage, LiveState};
use crate::app::recording::session_base;
use crate::app::view_id::ViewId;
use crate::session::name;
use crate::terminal::Signals;

/// Runs one online-learning episode (in the application's Live view, or headless) and
/// says what was saved.
pub fn run(args: &LiveArgs) -> Result<ExitCode> {
    check_recording(args.tail, &args.reactions, args.headless)?;
    name::check("participant", &args.participant).context("--participant")?;
    session_base(args.name.as_deref(), &args.participant, "online").context("--name")?;
    let (setup, origin) = live_setup(args)?;
    say(&format!(
        "mapping: {}, {origin}; belief update: {}",
        setup.model,
        setup.learner.belief().rule()
    ));
    if !args.headless {
        let live = LiveState::starting_at_once(setup);
        let app = super::app::start_with(live, super::app::bundled_practice()?)?;
        let (app, ending) = super::app::open(app, ViewId::Live, &args.view)?;
        if let LiveStage::Failed(problem) = app.views.live.stage() {
            bail!("{problem}");
        }
        return Ok(ending.exit_code());
    }
    // Watched before the session starts, so no signal is missed.
    let signals = Signals::watch().context("installing the signal handlers")?;
    let start = Instant::now();
    let mut live = LearningSession::start(setup, start)
        .with_context(|| format!("starting a session in {}", args.out.display()))?;
    announce(&live);
    let ending = run_headless(&mut live, start, &signals);
    let reason = end_reason(&live, &Ok(ending));
    let finished = live.finish(reason)?;
    note_other_faces(finished.faces_note.as_deref());
    say(&learned_line(&finished));
    Ok(ending.exit_code())
}
