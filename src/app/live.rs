//! The Live view's state: a live online-learning session started from the application
//! (the belief-driven agent driving Robotaxi from the reactions streaming in, recorded
//! as it happens), before it starts, while it runs and once it is saved.
//!
//! Starting and finishing create and finalise a session folder, so they are effects
//! ([`Effect::StartLive`], [`Effect::FinishLive`]) the runtime performs, reporting back
//! what the view's [`SessionSlot`] takes in.

use std::path::PathBuf;

use super::action::Action;
use super::capture::reaction_origin;
use super::keymap::{Binding, LIVE_VIEW};
use super::learning::{LearningFinished, LearningSession, LearningSetup};
use super::recording::{RecordingRun, self_ending};
use super::session_slot::{SessionMessage, SessionSlot, SlotStage};
use super::view::{Outcome, Records, View};
use super::work::Effect;
use crate::session::format::ReactionOrigin;

/// Why a live session ended when the person stopped it with its key.
pub const STOPPED: &str = "stopped by the user";

/// What a live session will be, as shown before it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct LivePlan {
    /// The sessions folder it is written into.
    pub sessions_dir: PathBuf,
    pub participant: String,
    /// Where the reactions come from (a simulated source says so).
    pub source: String,
    pub simulated: bool,
    pub model: String,
    pub steps: u32,
    pub steps_per_second: f64,
}

impl LivePlan {
    fn of(setup: &LearningSetup) -> Self {
        let origin = reaction_origin(&setup.reactions);
        Self {
            sessions_dir: setup.sessions_dir.clone(),
            participant: setup.participant.clone(),
            source: origin.label(),
            simulated: matches!(origin, ReactionOrigin::Simulated { .. }),
            model: setup.model.clone(),
            steps: setup.config.steps,
            steps_per_second: setup.steps_per_second,
        }
    }
}

/// Where the Live view's session stands.
pub type LiveStage = SlotStage<LearningSession, LearningFinished>;

/// The Live view: one live session, started by a key or at once.
#[derive(Debug)]
pub struct LiveState {
    plan: LivePlan,
    slot: SessionSlot<LearningSetup, LearningSession, LearningFinished>,
    /// The entropy of every step shown, kept once the session is handed over to finish.
    history: Vec<(f64, f64)>,
    effects: Vec<Effect>,
}

impl LiveState {
    /// A session that starts when the person presses Enter.
    pub fn new(setup: LearningSetup) -> Self {
        Self {
            plan: LivePlan::of(&setup),
            slot: SessionSlot::new(setup),
            history: Vec::new(),
            effects: Vec::new(),
        }
    }

    /// A session that starts as soon as the application runs (`empathic live`).
    pub fn starting_at_once(setup: LearningSetup) -> Self {
        let mut state = Self::new(setup);
        state.start();
        state
    }

    pub fn plan(&self) -> &LivePlan {
        &self.plan
    }

    pub fn stage(&self) -> &LiveStage {
        self.slot.stage()
    }

    /// The session running, if one is.
    pub fn session(&self) -> Option<&LearningSession> {
        self.slot.running()
    }

    pub fn is_running(&self) -> bool {
        self.session().is_some()
    }

    /// Takes in what the runtime reported of the session.
    pub fn receive(&mut self, message: SessionMessage<LearningSession, LearningFinished>) {
        self.slot.receive(message);
    }

    /// The running session, to be finalised by the command the application left
    /// running it.
    pub fn take_session(&mut self) -> Option<LearningSession> {
        let session = self.slot.take_running()?;
        self.history = session.learning_snapshot().entropy;
        Some(session)
    }

    /// The belief's entropy at every step of the session handed over to finish.
    pub fn entropy_history(&self) -> &[(f64, f64)] {
        &self.history
    }

    /// The saved session, once it is.
    pub fn saved(&self) -> Option<&LearningFinished> {
        self.slot.saved()
    }

    fn start(&mut self) {
        if let Some(setup) = self.slot.ask_start() {
            self.effects.push(Effect::StartLive(Box::new(setup)));
        }
    }

    fn finish(&mut self, reason: &str) {
        if let Some(session) = self.take_session() {
            let reason = reason.to_owned();
            self.effects.push(Effect::FinishLive { session: Box::new(session), reason });
        }
    }
}

impl View for LiveState {
    fn keys(&self) -> Vec<Binding> {
        let ready = self.slot.is_ready();
        let running = self.is_running();
        // Once started, Enter starts nothing more: the hint line stops offering it.
        LIVE_VIEW
            .iter()
            .map(|&binding| {
                if binding.action == Action::Start {
                    Binding { hint: ready, ..binding.when(ready) }
                } else {
                    binding.when(running)
                }
            })
            .collect()
    }

    fn update(&mut self, action: Action) -> Outcome {
        if action == Action::Start && matches!(self.slot.stage(), LiveStage::Ready) {
            self.start();
            return Outcome::Used;
        }
        let ending = match (self.slot.running_mut(), action) {
            (Some(session), Action::TogglePlay | Action::Tick(_)) => {
                session.update(action);
                self_ending(session)
            }
            (Some(_), Action::Cancel) => Some(STOPPED),
            (_, Action::Tick(_)) => None,
            _ => return Outcome::Ignored,
        };
        if let Some(reason) = ending {
            self.finish(reason);
        }
        Outcome::Used
    }

    fn animating(&self) -> bool {
        self.is_running()
    }

    fn records(&self) -> Option<Records> {
        let session = self.session()?;
        Some(if session.is_paused() { Records::Paused } else { Records::Going })
    }

    fn take_effects(&mut self) -> Vec<Effect> {
        std::mem::take(&mut self.effects)
    }
}
