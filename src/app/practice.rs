//! The Practice view's state: a person drives Robotaxi with the arrow keys (the study's
//! practice episode), recorded as a session like any other while the reactions stream in.
//!
//! Nothing is written before the first arrow key (or space): that key asks the runtime
//! to start the session ([`Effect::StartPractice`]) and is passed on to it once it runs,
//! so the drive starts with it. The session keeps recording whichever view is shown, but
//! the drive pauses when the person looks at another view. When the episode and the
//! reactions after it are recorded, or `c` is pressed, the view asks for the session to
//! be finalised ([`Effect::FinishPractice`]). Once it is saved, Enter sets up another
//! drive on the same field, recorded as a session of its own.

use std::path::PathBuf;

use super::action::Action;
use super::capture::ReactionPlan;
use super::capture::reaction_origin;
use super::episode::{EpisodeSnapshot, Playback};
use super::keymap::{Binding, DRIVE};
use super::live::STOPPED;
use super::recording::{Finished, RecordingRun, RecordingSession, RecordingSetup, self_ending};
use super::session_slot::{SessionMessage, SessionSlot, SlotStage};
use super::view::{Outcome, Records, View};
use super::work::Effect;
use crate::session::format::ReactionOrigin;

/// Where a practice drive will be recorded, as shown before it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct PracticePlan {
    /// The sessions folder it is written into.
    pub sessions_dir: PathBuf,
    pub participant: String,
    /// Where the reactions come from (a simulated source says so).
    pub source: String,
    pub simulated: bool,
}

/// Where the practice session stands.
pub type PracticeStage = SlotStage<RecordingSession, Finished>;

/// The Practice view: one driven episode, recorded from its first key.
#[derive(Debug)]
pub struct PracticeState {
    plan: PracticePlan,
    title: String,
    /// What every drive of the view is set up from (its field shown before it starts).
    setup: RecordingSetup,
    slot: SessionSlot<RecordingSetup, RecordingSession, Finished>,
    /// The drives saved before the one in the slot, oldest first.
    earlier: Vec<Finished>,
    /// The key that asked for the session, passed on once it runs.
    first_key: Option<Action>,
    effects: Vec<Effect>,
}

impl PracticeState {
    /// A practice drive of `setup` (its episode driven), started by the first key.
    pub fn new(setup: RecordingSetup) -> Self {
        let origin = reaction_origin(&setup.reactions);
        let shown = setup.episode.shown();
        Self {
            plan: PracticePlan {
                sessions_dir: setup.sessions_dir.clone(),
                participant: setup.participant.clone(),
                source: origin.label(),
                simulated: matches!(origin, ReactionOrigin::Simulated { .. }),
            },
            title: format!("{} · {}", setup.participant, shown.id),
            slot: SessionSlot::new(setup.clone()),
            setup,
            earlier: Vec::new(),
            first_key: None,
            effects: Vec::new(),
        }
    }

    pub fn plan(&self) -> &PracticePlan {
        &self.plan
    }

    pub fn stage(&self) -> &PracticeStage {
        self.slot.stage()
    }

    /// The session being recorded, if one is.
    pub fn session(&self) -> Option<&RecordingSession> {
        self.slot.running()
    }

    pub fn is_recording(&self) -> bool {
        self.session().is_some()
    }

    /// Takes in what the runtime reported of the session: one started is passed the
    /// key that asked for it.
    pub fn receive(&mut self, message: SessionMessage<RecordingSession, Finished>) {
        self.slot.receive(message);
        if let (Some(session), Some(key)) = (self.slot.running_mut(), self.first_key.take()) {
            session.update(key);
        }
    }

    /// The running session, to be finalised by the command the application left
    /// running it.
    pub fn take_session(&mut self) -> Option<RecordingSession> {
        self.slot.take_running()
    }

    /// The saved session, once it is.
    pub fn saved(&self) -> Option<&Finished> {
        self.slot.saved()
    }

    /// Every drive saved so far, oldest first (the one shown last).
    pub fn drives(&self) -> impl Iterator<Item = &Finished> {
        self.earlier.iter().chain(self.slot.saved())
    }

    /// Whether another drive can follow this one: it is over, and its reactions do not
    /// come from standard input (which the first drive read to its end).
    pub fn can_drive_again(&self) -> bool {
        self.slot.is_over() && !matches!(self.setup.reactions, ReactionPlan::Stdin { .. })
    }

    /// Sets up another drive on the same field, the saved one kept in [`Self::drives`].
    fn drive_again(&mut self) {
        if let Ok(saved) = self.slot.again(self.setup.clone()) {
            self.earlier.extend(saved);
        }
    }

    /// Stops the bus while the person looks elsewhere (the recording goes on). A drive
    /// asked for and not started yet starts waiting: the key that asked for it is not
    /// passed on, or the bus would drive while another view is shown.
    pub fn pause(&mut self) {
        self.first_key = None;
        if let Some(session) = self.slot.running_mut() {
            if session.is_running() {
                session.update(Action::TogglePlay);
            }
        }
    }

    /// The field the drive starts on, before it starts.
    pub fn preview(&self) -> EpisodeSnapshot<'_> {
        let recording = &self.setup.episode.shown().recording;
        // `RecordingSetup`'s driven episode always holds its initial field.
        let first = &recording.steps[0];
        EpisodeSnapshot {
            title: &self.title,
            field: &first.field,
            step: 0,
            last: recording.step_limit as usize,
            reward: 0,
            total: 0,
            taken: None,
            policy_target: None,
            ranking: None,
            rewards: recording.episode_config().rewards,
            playback: Playback::Paused { steps_per_second: self.setup.steps_per_second },
        }
    }

    fn finish(&mut self, reason: &str) {
        if let Some(session) = self.slot.take_running() {
            let reason = reason.to_owned();
            self.effects.push(Effect::FinishPractice { session: Box::new(session), reason });
        }
    }
}

impl View for PracticeState {
    fn keys(&self) -> Vec<Binding> {
        let ready = self.slot.is_ready();
        let driving = self.session().is_some_and(|s| s.position().0 < s.position().1);
        let recording = self.is_recording();
        DRIVE
            .iter()
            .map(|&binding| {
                binding.when(match binding.action {
                    Action::Cancel => recording,
                    Action::Confirm => self.can_drive_again(),
                    _ => ready || driving,
                })
            })
            .collect()
    }

    fn update(&mut self, action: Action) -> Outcome {
        let starts = matches!(action, Action::Steer(_) | Action::TogglePlay);
        if let Some(setup) = starts.then(|| self.slot.ask_start()).flatten() {
            self.first_key = Some(action);
            self.effects.push(Effect::StartPractice(Box::new(setup)));
            return Outcome::Used;
        }
        if action == Action::Confirm && self.can_drive_again() {
            self.drive_again();
            return Outcome::Used;
        }
        let ending = match (self.slot.running_mut(), action) {
            (Some(session), Action::Steer(_) | Action::TogglePlay | Action::Tick(_)) => {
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
        self.is_recording()
    }

    fn records(&self) -> Option<Records> {
        let session = self.session()?;
        let going = session.is_running() || session.position().0 >= session.position().1;
        Some(if going { Records::Going } else { Records::Paused })
    }

    fn take_effects(&mut self) -> Vec<Effect> {
        std::mem::take(&mut self.effects)
    }
}
