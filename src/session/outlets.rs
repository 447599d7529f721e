//! The sessions a command records, published live on LSL outlets (`--lsl`) so that
//! LabRecorder records them beside EEG or eye tracking.
//!
//! ```text
//! empathic-events   Markers  every marker of each episode (markers.rs), pushed when
//!                            its step or sample is shown, stamped at that moment
//! empathic-belief   Belief   learning sessions: the belief over the six rankings and its
//!                            entropy with each step shown under it
//! empathic-mapping  ClassProbabilities  learning sessions: at each pickup taken into the
//!                            belief, its step and the mapping's [P(-5), P(-1), P(+6)]
//! ```
//! The outlets ([`Outlets`]) are opened once per command and serve every session it
//! records (each episode of a study, each start of the Live view), so LabRecorder keeps
//! one stream each; every session publishes through its own [`Publisher`]. The streams
//! are described as the XDF file of a session describes them (`session::xdf`), and the
//! stamps are on LSL's clock: a session's clock reading 0 is LSL's clock at its start.

use std::sync::Arc;
use std::time::{Duration, Instant};

use super::format::{BeliefUpdateLine, EndNote, SessionMeta, ShownSample, Status, TimelineStep};
use super::markers::{Marker, MarkerTrack};
use super::xdf::{belief_info, belief_values, live_events_info, mapping_info, mapping_values};
use crate::lsl::{Lsl, LslError, Outlet};
use crate::sorting::Trajectory;

/// The outlets a command publishes its sessions on; cloning shares them.
#[derive(Debug, Clone)]
pub struct Outlets {
    opened: Arc<Opened>,
}

#[derive(Debug)]
struct Opened {
    lsl: Lsl,
    events: Outlet,
    /// The belief and the mapping's outlets, for commands that learn online.
    learning: Option<(Outlet, Outlet)>,
}

impl Outlets {
    /// Opens the marker outlet for `participant`'s sessions, and the belief and mapping
    /// outlets when the command learns online (`learning`).
    pub fn open(lsl: &Lsl, participant: &str, learning: bool) -> Result<Self, LslError> {
        let events = lsl.outlet(&live_events_info(participant))?;
        let learning = if learning {
            let source = |stream: &str| format!("empathic:{participant}:{stream}");
            Some((
                lsl.outlet(&belief_info(source("belief")))?,
                lsl.outlet(&mapping_info(source("mapping")))?,
            ))
        } else {
            None
        };
        Ok(Self { opened: Arc::new(Opened { lsl: lsl.clone(), events, learning }) })
    }

    /// The names of the streams open, for the user.
    pub fn names(&self) -> Vec<&'static str> {
        let mut names = vec![super::xdf::EVENTS_STREAM];
        if self.opened.learning.is_some() {
            names.extend([super::xdf::BELIEF_STREAM, super::xdf::MAPPING_STREAM]);
        }
        names
    }

    /// Waits up to `timeout` for a consumer (LabRecorder, an inlet) of the markers;
    /// whether one came.
    pub fn wait_for_consumer(&self, timeout: Duration) -> bool {
        let waited = Instant::now();
        while !self.opened.events.has_consumers() {
            if waited.elapsed() >= timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        true
    }
}

/// How long closing the outlets waits while an inlet is connected: liblsl drops what
/// it has not sent yet when an outlet is destroyed, and the last markers (the episode's
/// end) are pushed just before.
const LINGER: Duration = Duration::from_millis(500);

impl Drop for Opened {
    fn drop(&mut self) {
        if self.events.has_consumers() {
            std::thread::sleep(LINGER);
        }
    }
}

/// One session's events on a command's outlets.
#[derive(Debug)]
pub struct Publisher {
    outlets: Outlets,
    /// LSL's clock when the session clock read 0.
    zero: f64,
    track: MarkerTrack,
    /// The trajectory a robot session shows, for its releases.
    trajectory: Option<Trajectory>,
}

impl Publisher {
    /// Publishes the session `meta` describes, whose clock reads 0 at `start`
    /// (`trajectory`: the one a robot session shows).
    pub fn new(
        outlets: &Outlets,
        meta: &SessionMeta,
        start: Instant,
        trajectory: Option<Trajectory>,
    ) -> Self {
        let zero = outlets.opened.lsl.local_clock() - start.elapsed().as_secs_f64();
        Self { outlets: outlets.clone(), zero, track: MarkerTrack::new(meta), trajectory }
    }

    fn markers(&self, markers: &[(f64, Marker)]) -> Result<(), LslError> {
        for (t_s, marker) in markers {
            self.outlets.opened.events.push_strings(&[&marker.to_text()], self.zero + t_s)?;
        }
        Ok(())
    }

    /// A Robotaxi step shown: its markers, and the belief it is shown under.
    pub fn step(&mut self, step: &TimelineStep) -> Result<(), LslError> {
        let markers = self.track.step(step);
        self.markers(&markers)?;
        if let (Some((belief, _)), Some(values)) =
            (&self.outlets.opened.learning, belief_values(step))
        {
            belief.push_numbers(&values, self.zero + step.t_s)?;
        }
        Ok(())
    }

    /// A robot trajectory's sample shown: the episode's start, or a release.
    pub fn sample(&mut self, shown: &ShownSample) -> Result<(), LslError> {
        let Some(trajectory) = &self.trajectory else { return Ok(()) };
        let markers = self.track.sample(shown, trajectory);
        self.markers(&markers)
    }

    /// A pickup taken into the belief, with what the mapping read in its window.
    pub fn update(&self, update: &BeliefUpdateLine) -> Result<(), LslError> {
        let Some((_, mapping)) = &self.outlets.opened.learning else { return Ok(()) };
        mapping.push_numbers(&mapping_values(update), self.zero + update.t_s)
    }

    /// The episode ended as `end` says.
    pub fn end(&self, status: Status, end: &EndNote) -> Result<(), LslError> {
        self.markers(&self.track.end(status, end).into_iter().collect::<Vec<_>>())
    }
}
