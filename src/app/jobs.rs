//! Background jobs: for each, what it is asked to do, the messages it reports and the
//! work itself, apart from the view that shows it (the runtime starts them for an
//! [`super::work::Effect`] and hands their [`super::work::Message`]s back).
//!
//! - [`training`]: a reaction mapping trained (or searched for) into a run folder.
//! - [`evaluation`]: the paper's experiments on a trained run, part by part.
//! - [`study_episodes`]: a study's episodes started and finalised, its progress saved.

pub mod evaluation;
pub mod study_episodes;
pub mod training;
