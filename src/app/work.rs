//! Background work as values: what views ask the runtime to do ([`Effect`]) and what
//! the work reports back ([`Message`]), one message at a time on the application's
//! event channel, so state changes only in `update`/`receive` and tests can feed any
//! sequence of messages.

use std::path::PathBuf;

use super::jobs::evaluation::{EvaluateMessage, EvaluatePlan};
use super::jobs::study_episodes::{StudyEffect, StudyMessage};
use super::jobs::training::{TrainMessage, TrainPlan};
use super::learning::{LearningFinished, LearningSession, LearningSetup};
use super::recording::{Finished, RecordingSession, RecordingSetup};
use super::session_slot::SessionMessage;
use crate::reactions::annotations::Annotations;
use crate::session::format::ProxyAnswer;

/// Work a view asks for; the runtime performs it (threads, files), never the state.
#[derive(Debug)]
pub enum Effect {
    /// Train (or search) in the background, reporting [`Message::Train`].
    Train(TrainPlan),
    /// Set the running training's cancel flag.
    CancelTraining,
    /// Run the experiments in the background, reporting [`Message::Evaluate`].
    Evaluate(EvaluatePlan),
    /// Set the running evaluation's cancel flag.
    CancelEvaluation,
    /// Append a proxy-test answer to the session's `proxy.jsonl`, reporting
    /// [`Message::ProxySaved`].
    SaveProxyAnswer { dir: PathBuf, answer: ProxyAnswer },
    /// Replace the session's `annotations.json` (atomically), reporting
    /// [`Message::AnnotationsSaved`].
    SaveAnnotations { dir: PathBuf, annotations: Annotations },
    /// Start the Live view's session (its folder, its reaction source) on the loop's
    /// clock, reporting [`Message::Live`].
    StartLive(Box<LearningSetup>),
    /// Finalise the Live view's session, ended for `reason`, reporting [`Message::Live`].
    FinishLive { session: Box<LearningSession>, reason: String },
    /// Start the Practice view's session on the loop's clock, reporting
    /// [`Message::Practice`].
    StartPractice(Box<RecordingSetup>),
    /// Finalise the Practice view's session, ended for `reason`, reporting
    /// [`Message::Practice`].
    FinishPractice { session: Box<RecordingSession>, reason: String },
    /// A study's episode started or finalised, or its progress saved, reporting
    /// [`Message::Study`].
    Study(StudyEffect),
}

/// What background work reports.
#[derive(Debug)]
pub enum Message {
    Train(TrainMessage),
    Evaluate(EvaluateMessage),
    /// The proxy answer was stored (the file) or not (why).
    ProxySaved(Result<String, String>),
    /// The annotations were written (the file) or not (why).
    AnnotationsSaved(Result<String, String>),
    /// The Live view's session started or was finalised.
    Live(SessionMessage<LearningSession, LearningFinished>),
    /// The Practice view's session started or was finalised.
    Practice(SessionMessage<RecordingSession, Finished>),
    Study(StudyMessage),
}
