//! What an observer sees happen while watching an agent, on the episode's clock.
//!
//! The simulated observer reacts to a [`Timeline`] whatever the task: Robotaxi episodes
//! and robot trajectories are both turned into one. Times are seconds from the moment
//! the episode starts being shown.

use serde::{Deserialize, Serialize};

/// The events of one observed episode, sorted by time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timeline {
    /// How long the episode is shown, in seconds.
    pub duration_s: f64,
    pub events: Vec<TimedEvent>,
}

/// One thing that happened at a moment of the episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimedEvent {
    pub time_s: f64,
    pub kind: EventKind,
}

/// What the observer can perceive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    /// The agent reached an object and earned `value` (non-zero).
    Reward { value: f64 },
    /// The agent is visibly heading for an object worth `value`, which it will reach
    /// at `arrival_s`; observers may react before the event.
    Anticipation { value: f64, arrival_s: f64 },
    /// The agent abandoned its plan (a policy re-selection mid-course), which can
    /// surprise an observer regardless of reward.
    PlanChange,
}

impl Timeline {
    /// Builds a timeline, sorting the events by time (stable for equal times).
    pub fn new(duration_s: f64, mut events: Vec<TimedEvent>) -> Self {
        events.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        Self { duration_s, events }
    }

    /// The reward events only, in time order.
    pub fn rewards(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.events.iter().filter_map(|event| match event.kind {
            EventKind::Reward { value } => Some((event.time_s, value)),
            _ => None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn new_sorts_events_and_rewards_skips_cues() {
        let timeline = Timeline::new(
            10.0,
            vec![
                TimedEvent { time_s: 5.0, kind: EventKind::Reward { value: 6.0 } },
                TimedEvent { time_s: 1.0, kind: EventKind::PlanChange },
                TimedEvent {
                    time_s: 3.0,
                    kind: EventKind::Anticipation { value: 6.0, arrival_s: 5.0 },
                },
                TimedEvent { time_s: 2.0, kind: EventKind::Reward { value: -1.0 } },
            ],
        );
        let times: Vec<f64> = timeline.events.iter().map(|e| e.time_s).collect();
        assert_eq!(times, [1.0, 2.0, 3.0, 5.0]);
        assert_eq!(timeline.rewards().collect::<Vec<_>>(), [(2.0, -1.0), (5.0, 6.0)]);
    }

    #[test]
    fn serialises_with_a_kind_tag() {
        let event = TimedEvent { time_s: 1.5, kind: EventKind::Reward { value: -5.0 } };
        let json = serde_json::to_string(&event).unwrap();
        assert_eq!(json, r#"{"time_s":1.5,"kind":{"kind":"reward","value":-5.0}}"#);
    }
}
