//! The Live view's state: a live online-learning session started from the application
//! (the belief-driven agent driving Robotaxi from the reactions streaming in, recorded
//! as it happens), before it starts, while it runs and once it is saved.
//!
//! Starting and finishing create and finalise a session folder, so they are effects
//! ([`Effect::StartLive`], [`Effect::FinishLive`]) the runtime performs: it takes the
//! setup out with [`LiveState::take_setup`], starts the session at the moment its clock
//! reads 0 and hands it back with [`LiveState::started`]; finishing takes it out with
//! [`LiveState::take_session`] and reports with [`LiveState::finished`].

use std::path::PathBuf;

use super::action::Action;
use super::capture::reaction_origin;
use super::keymap::{Binding, LIVE_VIEW};
use super::learning::{LearningFinished, LearningSession, LearningSetup};
use super::live::LiveRun;
use super::view::{Outcome, View};
use super::work::Effect;
use crate::session::format::ReactionOrigin;

/// Why a live session ended when the person stopped it with its key.
pub const STOPPED: &str = "stopped by the user";
/// Why a live session ended when it was shown to the end and its tail recorded.
pub const COMPLETED: &str = "completed";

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
#[derive(Debug)]
pub enum LiveStage {
    /// Not started: Enter starts it.
    Ready,
    /// Asked to start; the runtime is starting it.
    Starting,
    Running(Box<LearningSession>),
    /// Asked to finish; the runtime is finalising it.
    Finishing,
    /// Saved (the folder, how it ended, the belief it reached).
    Saved(Box<LearningFinished>),
    /// It could not start, or could not be finalised: why.
    Failed(String),
}

/// The Live view: one live session, started by a key or at once.
#[derive(Debug)]
pub struct LiveState {
    plan: LivePlan,
    setup: Option<LearningSetup>,
    stage: LiveStage,
    /// The entropy of every step shown, kept once the session is handed over to finish.
    history: Vec<(f64, f64)>,
    effects: Vec<Effect>,
}

impl LiveState {
    /// A session that starts when the person presses Enter.
    pub fn new(setup: LearningSetup) -> Self {
        Self {
            plan: LivePlan::of(&setup),
            setup: Some(setup),
            stage: LiveStage::Ready,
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
        &self.stage
    }

    /// The session running, if one is.
    pub fn session(&self) -> Option<&LearningSession> {
        match &self.stage {
            LiveStage::Running(session) => Some(session),
            _ => None,
        }
    }

    pub fn is_running(&self) -> bool {
        self.session().is_some()
    }

    /// The setup to start the session with, once (the runtime's side of
    /// [`Effect::StartLive`]).
    pub fn take_setup(&mut self) -> Option<LearningSetup> {
        self.setup.take()
    }

    /// The session the runtime started, or why it could not.
    pub fn started(&mut self, session: Result<LearningSession, String>) {
        self.stage = match session {
            Ok(session) => LiveStage::Running(Box::new(session)),
            Err(problem) => LiveStage::Failed(format!("the live session did not start: {problem}")),
        };
    }

    /// The running session, to be finalised (the runtime's side of
    /// [`Effect::FinishLive`], and of leaving the application).
    pub fn take_session(&mut self) -> Option<LearningSession> {
        match std::mem::replace(&mut self.stage, LiveStage::Finishing) {
            LiveStage::Running(session) => {
                self.history = session.learning_snapshot().entropy;
                Some(*session)
            }
            other => {
                self.stage = other;
                None
            }
        }
    }

    /// How finalising the session went.
    pub fn finished(&mut self, finished: Result<LearningFinished, String>) {
        self.stage = match finished {
            Ok(finished) => LiveStage::Saved(Box::new(finished)),
            Err(problem) => LiveStage::Failed(format!("the session was not finalised: {problem}")),
        };
    }

    /// The belief's entropy at every step of the session handed over to finish.
    pub fn entropy_history(&self) -> &[(f64, f64)] {
        &self.history
    }

    /// The saved session, once it is.
    pub fn saved(&self) -> Option<&LearningFinished> {
        match &self.stage {
            LiveStage::Saved(finished) => Some(finished),
            _ => None,
        }
    }

    fn start(&mut self) {
        if self.setup.is_some() && matches!(self.stage, LiveStage::Ready) {
            self.stage = LiveStage::Starting;
            self.effects.push(Effect::StartLive);
        }
    }

    fn finish(&mut self, reason: &str) {
        self.effects.push(Effect::FinishLive { reason: reason.to_owned() });
    }

    /// Why the running session should end now, if it should.
    fn ending(session: &LearningSession) -> Option<&'static str> {
        if session.is_complete() {
            Some(COMPLETED)
        } else if session.failure().is_some() {
            Some("recording failed")
        } else {
            None
        }
    }
}

impl View for LiveState {
    fn keys(&self) -> Vec<Binding> {
        let ready = matches!(self.stage, LiveStage::Ready) && self.setup.is_some();
        let running = self.is_running();
        LIVE_VIEW
            .iter()
            .map(|&binding| {
                binding.when(if binding.action == Action::Start { ready } else { running })
            })
            .collect()
    }

    fn update(&mut self, action: Action) -> Outcome {
        let finishing = self.effects.iter().any(|e| matches!(e, Effect::FinishLive { .. }));
        let ending = match (&mut self.stage, action) {
            (LiveStage::Ready, Action::Start) => {
                self.start();
                return Outcome::Used;
            }
            (LiveStage::Running(session), Action::TogglePlay | Action::Tick(_)) => {
                session.update(action);
                Self::ending(session)
            }
            (LiveStage::Running(_), Action::Cancel) => Some(STOPPED),
            (_, Action::Tick(_)) => None,
            _ => return Outcome::Ignored,
        };
        if let Some(reason) = ending.filter(|_| !finishing) {
            self.finish(reason);
        }
        Outcome::Used
    }

    fn animating(&self) -> bool {
        self.is_running()
    }

    fn take_effects(&mut self) -> Vec<Effect> {
        std::mem::take(&mut self.effects)
    }
}
