//! A session a view records: its setup until it starts, the running session, then what
//! was saved (or why nothing was).
//!
//! Starting and finalising touch files, so the view asks for them as effects and the
//! runtime performs them: the view hands the setup over with [`SessionSlot::ask_start`]
//! and the running session with [`SessionSlot::take_running`], and the runtime reports
//! back with a [`SessionMessage`] the view passes to [`SessionSlot::receive`].

/// What the runtime reports of a session it was asked to start or to finalise.
#[derive(Debug)]
pub enum SessionMessage<Run, Saved> {
    /// The session started, or why it could not.
    Started(Result<Box<Run>, String>),
    /// How finalising the session went.
    Finished(Result<Box<Saved>, String>),
}

/// Where a view's session stands.
#[derive(Debug)]
pub enum SlotStage<Run, Saved> {
    /// Not started: the view's key starts it.
    Ready,
    /// Asked to start; the runtime is starting it.
    Starting,
    Running(Box<Run>),
    /// Asked to finish; the runtime is finalising it.
    Finishing,
    Saved(Box<Saved>),
    /// It could not start, or could not be finalised: why.
    Failed(String),
}

/// One session of a view, from its setup to what was saved.
#[derive(Debug)]
pub struct SessionSlot<Setup, Run, Saved> {
    setup: Option<Setup>,
    stage: SlotStage<Run, Saved>,
}

impl<Setup, Run, Saved> SessionSlot<Setup, Run, Saved> {
    /// A session not started yet.
    pub fn new(setup: Setup) -> Self {
        Self { setup: Some(setup), stage: SlotStage::Ready }
    }

    pub fn stage(&self) -> &SlotStage<Run, Saved> {
        &self.stage
    }

    /// Whether the session can be asked to start.
    pub fn is_ready(&self) -> bool {
        self.setup.is_some() && matches!(self.stage, SlotStage::Ready)
    }

    /// Marks the session asked to start: the setup to start it with, or none when it is
    /// not ready (asked already).
    pub fn ask_start(&mut self) -> Option<Setup> {
        if !self.is_ready() {
            return None;
        }
        self.stage = SlotStage::Starting;
        self.setup.take()
    }

    /// Takes in what the runtime reported.
    pub fn receive(&mut self, message: SessionMessage<Run, Saved>) {
        match message {
            SessionMessage::Started(run) => self.started(run),
            SessionMessage::Finished(saved) => self.finished(saved),
        }
    }

    fn started(&mut self, run: Result<Box<Run>, String>) {
        self.stage = match run {
            Ok(run) => SlotStage::Running(run),
            Err(problem) => SlotStage::Failed(format!("the session did not start: {problem}")),
        };
    }

    /// The session running, if one is.
    pub fn running(&self) -> Option<&Run> {
        match &self.stage {
            SlotStage::Running(run) => Some(run),
            _ => None,
        }
    }

    pub fn running_mut(&mut self) -> Option<&mut Run> {
        match &mut self.stage {
            SlotStage::Running(run) => Some(run),
            _ => None,
        }
    }

    /// The running session, handed over to be finalised.
    pub fn take_running(&mut self) -> Option<Run> {
        match std::mem::replace(&mut self.stage, SlotStage::Finishing) {
            SlotStage::Running(run) => Some(*run),
            other => {
                self.stage = other;
                None
            }
        }
    }

    fn finished(&mut self, saved: Result<Box<Saved>, String>) {
        self.stage = match saved {
            Ok(saved) => SlotStage::Saved(saved),
            Err(problem) => SlotStage::Failed(format!("the session was not finalised: {problem}")),
        };
    }

    /// A new session from `setup` once this one is over (saved, or failed); returns
    /// what this one saved. Nothing changes while a session is starting or running.
    pub fn again(&mut self, setup: Setup) -> Result<Option<Saved>, Setup> {
        if !self.is_over() {
            return Err(setup);
        }
        self.setup = Some(setup);
        Ok(match std::mem::replace(&mut self.stage, SlotStage::Ready) {
            SlotStage::Saved(saved) => Some(*saved),
            _ => None,
        })
    }

    /// Whether the session is saved, or failed to start or to be finalised.
    pub fn is_over(&self) -> bool {
        matches!(self.stage, SlotStage::Saved(_) | SlotStage::Failed(_))
    }

    /// What was saved, once it is.
    pub fn saved(&self) -> Option<&Saved> {
        match &self.stage {
            SlotStage::Saved(saved) => Some(saved),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_session_starts_once_runs_and_is_saved() {
        let mut slot: SessionSlot<&str, u32, String> = SessionSlot::new("setup");
        assert_eq!(slot.ask_start(), Some("setup"));
        assert_eq!(slot.ask_start(), None, "asked once");
        slot.receive(SessionMessage::Started(Ok(Box::new(7))));
        assert_eq!(slot.running(), Some(&7));
        assert_eq!(slot.take_running(), Some(7));
        assert!(matches!(slot.stage(), SlotStage::Finishing));
        assert_eq!(slot.take_running(), None, "taken once");
        slot.receive(SessionMessage::Finished(Ok(Box::new("saved".to_owned()))));
        assert_eq!(slot.saved().map(String::as_str), Some("saved"));
    }

    #[test]
    fn a_new_session_follows_only_one_that_is_over() {
        let mut slot: SessionSlot<&str, u32, String> = SessionSlot::new("first");
        assert_eq!(slot.again("early"), Err("early"), "the first has not run");
        slot.ask_start();
        slot.receive(SessionMessage::Started(Ok(Box::new(1))));
        assert_eq!(slot.again("early"), Err("early"), "the first is running");
        slot.take_running();
        assert_eq!(slot.again("early"), Err("early"), "the first is being finalised");
        slot.receive(SessionMessage::Finished(Ok(Box::new("first saved".to_owned()))));
        assert_eq!(slot.again("second"), Ok(Some("first saved".to_owned())));
        assert!(slot.is_ready() && slot.saved().is_none());
        assert_eq!(slot.ask_start(), Some("second"));
        slot.receive(SessionMessage::Started(Err("no room".to_owned())));
        assert_eq!(slot.again("third"), Ok(None), "a failed start saved nothing");
        assert!(slot.is_ready());
    }

    #[test]
    fn failures_say_which_step_failed() {
        let mut slot: SessionSlot<(), u32, ()> = SessionSlot::new(());
        slot.ask_start();
        slot.receive(SessionMessage::Started(Err("no room".to_owned())));
        assert!(
            matches!(slot.stage(), SlotStage::Failed(p) if p == "the session did not start: no room")
        );
        assert_eq!(slot.take_running(), None);
        assert!(!slot.is_ready());
    }
}
