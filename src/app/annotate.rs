//! The Annotate view's state: a session's reaction stream on its own clock (never the
//! episode, its rewards or a belief, which would bias the marks), and the gesture and
//! sentiment intervals a person marks on it (the auxiliary targets of the mapping).
//!
//! A channel's key marks an onset at the cursor, the same key again its offset. Every
//! completed change asks the runtime to save the session's `annotations.json` at once
//! (atomically), so a closed terminal loses no finished mark; marks the session already
//! had are loaded and kept.

use std::path::PathBuf;

use super::action::Action;
use super::cursor::Cursor;
use super::keymap::{ANNOTATE, ANNOTATE_PLAYBACK, Binding};
use super::observe::{PanelsSnapshot, ReactionPanels};
use super::view::{Outcome, View};
use super::work::Effect;
use crate::reactions::annotations::{Annotations, CHANNELS, Channel, Interval};
use crate::reactions::features::Stride;
use crate::session::{Session, SessionError};

/// Why the Annotate view shows no mapping: marks must come from the face alone.
const HIDDEN: &str = "hidden while annotating";
/// Playback speeds, times real time.
const SPEEDS: [f64; 5] = [0.25, 0.5, 1.0, 2.0, 4.0];
const REAL_TIME: usize = 2;
/// The cursor moves in tenths of a second; the step keys move a tenth, so an onset can
/// be placed to the frame span the pooled features have.
const TICKS_PER_S: f64 = 10.0;
const STEP_TICKS: usize = 1;

/// Where the marks stand on disk.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Saving {
    /// Nothing changed since the session was opened or last saved.
    Unchanged,
    /// Sent to the runtime to be written.
    Pending,
    /// Written to this file.
    Saved(String),
    /// Not written (why); the marks are still on screen and the next change retries.
    Failed(String),
    /// Not a session of the person's (the bundled one the application opens with).
    NotStored,
}

/// A session's reaction stream being annotated.
#[derive(Debug)]
pub struct AnnotateState {
    title: String,
    panels: ReactionPanels,
    /// Reaction-clock seconds at cursor index 0.
    start_s: f64,
    cursor: Cursor,
    annotations: Annotations,
    /// The onset marked on each channel whose offset is still to come.
    open: [Option<f64>; CHANNELS],
    /// The mark the list keys act on (an index into the intervals).
    selected: usize,
    save_to: Option<PathBuf>,
    saving: Saving,
    /// A refused key's reason, shown until the next key.
    problem: Option<String>,
    effects: Vec<Effect>,
}

/// What the Annotate view shows at the cursor.
#[derive(Debug, Clone)]
pub struct AnnotateSnapshot<'a> {
    pub title: &'a str,
    /// Reaction-clock seconds at the cursor, and at the stream's end.
    pub time_s: f64,
    pub end_s: f64,
    pub playing: bool,
    pub speed: f64,
    /// The reaction panels (no mapping, no belief).
    pub panels: PanelsSnapshot<'a>,
    pub intervals: &'a [Interval],
    pub open: &'a [Option<f64>; CHANNELS],
    pub selected: Option<usize>,
    pub saving: &'a Saving,
    pub problem: Option<&'a str>,
}

impl AnnotateState {
    /// The reactions `session` recorded, with the marks it already has; marks are saved
    /// into the session when `store` holds.
    pub fn new(session: &Session, store: bool, stride: Stride) -> Result<Self, SessionError> {
        let panels = ReactionPanels::of(session, None, HIDDEN, stride)?;
        let (first_s, end_s) = panels.time_range().unwrap_or((0.0, 0.0));
        // On whole ticks of the reaction clock, so marks fall on round times.
        let start_s = (first_s * TICKS_PER_S).floor() / TICKS_PER_S;
        let last = ((end_s - start_s) * TICKS_PER_S).ceil() as usize;
        Ok(Self {
            title: session.meta.id.clone(),
            panels,
            start_s,
            cursor: Cursor::new(last, &SPEEDS, REAL_TIME, TICKS_PER_S),
            annotations: session.annotations.clone().unwrap_or_default(),
            open: [None; CHANNELS],
            selected: 0,
            save_to: store.then(|| session.dir.clone()),
            saving: if store { Saving::Unchanged } else { Saving::NotStored },
            problem: None,
            effects: Vec::new(),
        })
    }

    /// Reaction-clock seconds at the cursor.
    pub fn time_s(&self) -> f64 {
        self.start_s + self.cursor.index() as f64 / TICKS_PER_S
    }

    /// Shows reaction-clock second `time_s` (clamped to the stream), pausing.
    pub fn seek_time(&mut self, time_s: f64) {
        let ticks = ((time_s - self.start_s).max(0.0) * TICKS_PER_S).round() as usize;
        self.cursor.seek(ticks);
    }

    pub fn annotations(&self) -> &Annotations {
        &self.annotations
    }

    /// The runtime wrote the marks (`Ok` names the file) or could not.
    pub fn saved(&mut self, outcome: Result<String, String>) {
        self.saving = match outcome {
            Ok(file) => Saving::Saved(file),
            Err(problem) => Saving::Failed(problem),
        };
    }

    pub fn snapshot(&self) -> AnnotateSnapshot<'_> {
        let time_s = self.time_s();
        let intervals = &self.annotations.intervals[..];
        AnnotateSnapshot {
            title: &self.title,
            time_s,
            end_s: self.start_s + self.cursor.last() as f64 / TICKS_PER_S,
            playing: self.cursor.is_playing(),
            speed: self.cursor.speed(),
            panels: self.panels.at_reaction_time(time_s),
            intervals,
            open: &self.open,
            selected: (!intervals.is_empty()).then_some(self.selected),
            saving: &self.saving,
            problem: self.problem.as_deref(),
        }
    }

    /// Marks `channel`'s onset at the cursor, or its offset when an onset is open.
    fn mark(&mut self, channel: Channel) {
        let now = self.time_s();
        let Some(onset_s) = self.open[channel.index()].take() else {
            self.open[channel.index()] = Some(now);
            return;
        };
        let (onset_s, offset_s) = if now < onset_s { (now, onset_s) } else { (onset_s, now) };
        let interval = Interval { channel, onset_s, offset_s };
        let mut intervals = std::mem::take(&mut self.annotations.intervals);
        intervals.push(interval);
        self.annotations = Annotations::new(intervals);
        self.selected =
            self.annotations.intervals.iter().rposition(|i| *i == interval).unwrap_or_default();
        self.changed();
    }

    fn delete_selected(&mut self) {
        if self.selected < self.annotations.intervals.len() {
            self.annotations.intervals.remove(self.selected);
            self.selected = self.selected.min(self.annotations.intervals.len().saturating_sub(1));
            self.changed();
        }
    }

    /// Moves the selected mark's onset (or offset) to the cursor.
    fn adjust_selected(&mut self, onset: bool) {
        let now = self.time_s();
        let Some(interval) = self.annotations.intervals.get(self.selected).copied() else {
            return;
        };
        let adjusted = if onset {
            Interval { onset_s: now, ..interval }
        } else {
            Interval { offset_s: now, ..interval }
        };
        if adjusted.offset_s < adjusted.onset_s {
            let which = if onset { "onset after its offset" } else { "offset before its onset" };
            self.problem = Some(format!("not moved: that puts the {which}"));
            return;
        }
        let mut intervals = std::mem::take(&mut self.annotations.intervals);
        intervals[self.selected] = adjusted;
        self.annotations = Annotations::new(intervals);
        self.selected =
            self.annotations.intervals.iter().position(|i| *i == adjusted).unwrap_or_default();
        self.changed();
    }

    fn changed(&mut self) {
        if let Some(dir) = &self.save_to {
            self.effects.push(Effect::SaveAnnotations {
                dir: dir.clone(),
                annotations: self.annotations.clone(),
            });
            self.saving = Saving::Pending;
        }
    }

    fn select(&mut self, action: Action) {
        let count = self.annotations.intervals.len();
        self.selected = match action {
            Action::SelectNext => (self.selected + 1).min(count.saturating_sub(1)),
            _ => self.selected.saturating_sub(1),
        };
    }

    fn can(&self, action: Action) -> bool {
        let count = self.annotations.intervals.len();
        match action {
            Action::SelectNext => self.selected + 1 < count,
            Action::SelectPrevious => self.selected > 0,
            Action::Delete | Action::SetOnset | Action::SetOffset | Action::Confirm => count > 0,
            other => self.cursor.can(other),
        }
    }
}

impl View for AnnotateState {
    fn keys(&self) -> Vec<Binding> {
        ANNOTATE_PLAYBACK
            .iter()
            .chain(ANNOTATE)
            .map(|&binding| binding.when(self.can(binding.action)))
            .collect()
    }

    fn update(&mut self, action: Action) -> Outcome {
        if !matches!(action, Action::Tick(_)) {
            self.problem = None;
        }
        match action {
            Action::Mark(channel) => self.mark(channel),
            Action::Delete => self.delete_selected(),
            Action::SetOnset => self.adjust_selected(true),
            Action::SetOffset => self.adjust_selected(false),
            Action::SelectNext | Action::SelectPrevious => self.select(action),
            Action::Confirm => {
                if let Some(interval) = self.annotations.intervals.get(self.selected) {
                    self.seek_time(interval.onset_s);
                }
            }
            other => return self.cursor.apply(other, STEP_TICKS),
        }
        Outcome::Used
    }

    fn animating(&self) -> bool {
        self.cursor.is_playing()
    }

    fn take_effects(&mut self) -> Vec<Effect> {
        std::mem::take(&mut self.effects)
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    /// A bundled session's stream, the simulated observer's own marks deleted.
    fn state(store: bool) -> AnnotateState {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sim-00-mixed-seed2020");
        let mut state =
            AnnotateState::new(&Session::open(&dir).unwrap(), store, Stride::DEFAULT).unwrap();
        assert!(!state.annotations().intervals.is_empty(), "the bundled marks are loaded");
        while enabled(&state, Action::Delete) {
            state.update(Action::Delete);
        }
        state.take_effects();
        state
    }

    fn enabled(state: &AnnotateState, action: Action) -> bool {
        state.keys().iter().any(|b| b.action == action && b.enabled)
    }

    #[test]
    fn a_channel_key_marks_onset_then_offset_at_the_cursor() {
        let mut state = state(true);
        state.seek_time(12.0);
        state.update(Action::Mark(Channel::HeadNod));
        assert_eq!(state.snapshot().open[Channel::HeadNod.index()], Some(12.0));
        assert!(state.take_effects().is_empty(), "an open onset is not saved yet");
        for _ in 0..15 {
            state.update(Action::StepForward);
        }
        state.update(Action::Mark(Channel::HeadNod));
        let [interval] = state.annotations().intervals[..] else { panic!() };
        assert_eq!(interval.channel, Channel::HeadNod);
        assert!((interval.onset_s - 12.0).abs() < 1e-9 && (interval.offset_s - 13.5).abs() < 1e-9);
        assert!(state.snapshot().open.iter().all(Option::is_none));
        let effects = state.take_effects();
        let [Effect::SaveAnnotations { annotations, .. }] = effects.as_slice() else {
            panic!("{effects:?}");
        };
        assert_eq!(annotations, state.annotations());
        assert_eq!(*state.snapshot().saving, Saving::Pending);
        state.saved(Err("disk full".to_owned()));
        assert_eq!(*state.snapshot().saving, Saving::Failed("disk full".to_owned()));
    }

    #[test]
    fn an_offset_before_its_onset_swaps_them() {
        let mut state = state(false);
        state.seek_time(20.0);
        state.update(Action::Mark(Channel::Smile));
        state.seek_time(18.0);
        state.update(Action::Mark(Channel::Smile));
        let interval = state.annotations().intervals[0];
        assert!((interval.onset_s - 18.0).abs() < 1e-9 && (interval.offset_s - 20.0).abs() < 1e-9);
        assert!(state.take_effects().is_empty(), "the bundled session is not written");
    }

    #[test]
    fn marks_are_selected_adjusted_and_deleted() {
        let mut state = state(true);
        assert!(!enabled(&state, Action::Delete) && !enabled(&state, Action::SetOnset));
        for (channel, from, to) in [(Channel::Smile, 5.0, 6.0), (Channel::Negative, 8.0, 9.0)] {
            state.seek_time(from);
            state.update(Action::Mark(channel));
            state.seek_time(to);
            state.update(Action::Mark(channel));
        }
        assert_eq!(state.snapshot().selected, Some(1));
        state.update(Action::SelectPrevious);
        assert!(!enabled(&state, Action::SelectPrevious));
        state.seek_time(5.5);
        state.update(Action::SetOffset);
        assert!((state.annotations().intervals[0].offset_s - 5.5).abs() < 1e-9);
        state.seek_time(7.0);
        state.update(Action::SetOnset);
        assert!(state.snapshot().problem.is_some_and(|p| p.contains("onset after")));
        assert!((state.annotations().intervals[0].onset_s - 5.0).abs() < 1e-9);
        state.update(Action::Confirm);
        assert!((state.time_s() - 5.0).abs() < 1e-9, "Enter goes to the selected onset");
        state.update(Action::Delete);
        let [left] = state.annotations().intervals[..] else { panic!() };
        assert_eq!(left.channel, Channel::Negative);
        assert_eq!(state.take_effects().len(), 4, "two marks, one move, one deletion saved");
    }

    #[test]
    fn the_cursor_stays_on_the_stream() {
        let mut state = state(false);
        let end = state.snapshot().end_s;
        state.seek_time(end + 100.0);
        assert!((state.time_s() - end).abs() < 1e-9);
        assert!(!enabled(&state, Action::StepForward));
        state.update(Action::First);
        assert!(state.time_s() <= 0.1 + 1e-9, "{}", state.time_s());
    }
}
