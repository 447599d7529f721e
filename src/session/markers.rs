//! The game's events as markers: one JSON object per event, the same in a session's XDF
//! file and on the live LSL outlet (`empathic-events`), so a LabRecorder file of a live
//! session and an exported session import alike.
//!
//! ```text
//! {"event":"episode_start","t_s":0.0,"task":"robotaxi","episode":"passenger-3","participant":"p1"}
//! {"event":"step","step":4,"t_s":3.33,"field":[...],"action":"left","reward":6,...}
//! {"event":"pickup","step":4,"object":"passenger","reward":6}
//! {"event":"respawn","step":9,"object":"roadblock","at":[3,5]}
//! {"event":"release","sample":212,"object":"can-a","reward":-5}     (robot sorting)
//! {"event":"episode_end","status":"complete","steps":300,"return":12,"reason":"..."}
//! ```
//! A `step` marker is the timeline line of that step (`timeline.jsonl`), so the episode
//! can be rebuilt from the markers alone; pickups, respawns and releases are read from
//! the steps for analysts and are not needed to rebuild it. `episode_start` also holds
//! the session's `session.json` as it was when the episode started (`session`), so a
//! LabRecorder file of a live outlet holds everything an import needs.
//!
//! [`MarkerTrack`] makes the markers as the episode is shown (the live outlet) and
//! [`session_markers`] from a recorded session (the XDF file), the same way.

use serde::{Deserialize, Serialize};

use super::format::{EndNote, SessionMeta, ShownSample, Status, Task, TimelineStep};
use super::open::Session;
use crate::robotaxi::field::SIDE;
use crate::robotaxi::{ObjectKind, Point, RewardConfig};
use crate::sorting::Trajectory;

/// One event of the episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Marker {
    /// The episode starts being shown, at session time `t_s` (how an XDF file's time
    /// stamps are put back on the session clock).
    EpisodeStart {
        t_s: f64,
        task: Task,
        episode: String,
        participant: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        session: Option<Box<SessionMeta>>,
    },
    /// A step shown (step 0: the initial field).
    Step(TimelineStep),
    /// The bus reached an object.
    Pickup { step: usize, object: ObjectKind, reward: i32 },
    /// An object appeared on an empty cell.
    Respawn { step: usize, object: ObjectKind, at: [i32; 2] },
    /// The robot let go of an object at trajectory sample `sample`.
    Release { sample: usize, object: String, reward: i32 },
    EpisodeEnd {
        status: Status,
        steps: usize,
        #[serde(rename = "return")]
        total: i64,
        reason: String,
    },
}

impl Marker {
    /// The marker's text: one line of JSON.
    pub fn to_text(&self) -> String {
        // Serialising these plain types cannot fail.
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Reads a marker's text; the error says what is wrong.
    pub fn parse(text: &str) -> Result<Self, String> {
        serde_json::from_str(text).map_err(|e| e.to_string())
    }

    /// The marker opening an episode of `meta`, shown from session time `t_s`.
    pub fn start(meta: &SessionMeta, t_s: f64) -> Self {
        Self::EpisodeStart {
            t_s,
            task: meta.task,
            episode: meta.episode.clone(),
            participant: meta.participant.clone(),
            session: Some(Box::new(meta.clone())),
        }
    }

    /// The marker closing an episode that ended as `end` says.
    pub fn end(status: Status, end: &EndNote) -> Self {
        Self::EpisodeEnd { status, steps: end.steps, total: end.total, reason: end.reason.clone() }
    }
}

/// The markers of one Robotaxi step shown, after the step before it (`None` for the
/// initial field): the step itself, then what it picked up and what appeared.
pub fn step_markers(
    previous: Option<&TimelineStep>,
    step: &TimelineStep,
    rewards: &RewardConfig,
) -> Vec<Marker> {
    let mut markers = vec![Marker::Step(step.clone())];
    let (Some(before), Ok(now)) = (previous.map(TimelineStep::to_block), step.to_block()) else {
        return markers;
    };
    let Ok(before) = before else { return markers };
    if step.reward != 0 {
        let object = before
            .field
            .object_at(now.field.bus().head)
            .or_else(|| ObjectKind::ALL.into_iter().find(|&k| rewards.reward(k) == step.reward));
        if let Some(object) = object {
            markers.push(Marker::Pickup { step: step.step, object, reward: step.reward });
        }
    }
    for y in 0..SIDE {
        for x in 0..SIDE {
            let cell = Point::new(x, y);
            if let (None, Some(object)) = (before.field.object_at(cell), now.field.object_at(cell))
            {
                markers.push(Marker::Respawn { step: step.step, object, at: [x, y] });
            }
        }
    }
    markers
}

/// The markers of an episode as it is shown, each with its time on the session clock:
/// `episode_start` with the first step or sample, then each step's or each release's.
#[derive(Debug, Clone)]
pub struct MarkerTrack {
    start: Marker,
    rewards: RewardConfig,
    started: bool,
    previous: Option<TimelineStep>,
    /// The time of the last step or sample shown.
    last_s: f64,
}

impl MarkerTrack {
    /// The markers of the episode of the session `meta` describes.
    pub fn new(meta: &SessionMeta) -> Self {
        Self {
            start: Marker::start(meta, 0.0),
            rewards: meta.robotaxi_rewards(),
            started: false,
            previous: None,
            last_s: 0.0,
        }
    }

    /// The start marker at `t_s` when nothing was shown before.
    fn begin(&mut self, t_s: f64, markers: &mut Vec<(f64, Marker)>) {
        self.last_s = t_s;
        if self.started {
            return;
        }
        self.started = true;
        if let Marker::EpisodeStart { t_s: start, .. } = &mut self.start {
            *start = t_s;
        }
        markers.push((t_s, self.start.clone()));
    }

    /// The markers of a Robotaxi step shown.
    pub fn step(&mut self, step: &TimelineStep) -> Vec<(f64, Marker)> {
        let mut markers = Vec::new();
        self.begin(step.t_s, &mut markers);
        let shown = step_markers(self.previous.as_ref(), step, &self.rewards);
        markers.extend(shown.into_iter().map(|m| (step.t_s, m)));
        self.previous = Some(step.clone());
        markers
    }

    /// The markers of a sample of `trajectory` shown: a release where the robot lets go.
    pub fn sample(&mut self, shown: &ShownSample, trajectory: &Trajectory) -> Vec<(f64, Marker)> {
        let mut markers = Vec::new();
        self.begin(shown.t_s, &mut markers);
        if let Some(object) = trajectory.released_at(shown.sample) {
            let reward = trajectory.samples[shown.sample].reward;
            let object = object.to_owned();
            markers.push((shown.t_s, Marker::Release { sample: shown.sample, object, reward }));
        }
        markers
    }

    /// The marker closing the episode, at the last step or sample shown; none when
    /// nothing was.
    pub fn end(&self, status: Status, end: &EndNote) -> Option<(f64, Marker)> {
        self.started.then(|| (self.last_s, Marker::end(status, end)))
    }
}

/// Every marker of a session with its time on the session clock, in time order.
pub fn session_markers(session: &Session) -> Vec<(f64, Marker)> {
    let mut track = MarkerTrack::new(&session.meta);
    let mut markers = Vec::new();
    match &session.sorting {
        Some(sorting) => {
            for shown in &sorting.shown {
                markers.extend(track.sample(shown, &sorting.trajectory));
            }
        }
        None => {
            for step in &session.steps {
                markers.extend(track.step(step));
            }
        }
    }
    if let Some(end) = &session.meta.end {
        markers.extend(track.end(session.meta.status, end));
    }
    markers
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robotaxi::EpisodeConfig;
    use crate::session::plan::ShownEpisode;
    use crate::study::protocol::StudyAgent;

    #[test]
    fn step_markers_round_trip_and_name_pickups_and_respawns() {
        let shown = ShownEpisode::play(StudyAgent::Passenger, 3, EpisodeConfig::STUDY);
        let times: Vec<f64> = (0..shown.recording.steps.len()).map(|i| i as f64 / 1.2).collect();
        let steps = shown.timeline_steps(&times, None);
        let rewards = shown.recording.episode_config().rewards;
        let (mut pickups, mut respawns) = (0, 0);
        let mut previous = None;
        for step in &steps {
            for marker in step_markers(previous, step, &rewards) {
                let text = marker.to_text();
                assert_eq!(Marker::parse(&text).unwrap(), marker, "{text}");
                match marker {
                    Marker::Pickup { object, reward, .. } => {
                        assert_eq!(rewards.reward(object), reward);
                        pickups += 1;
                    }
                    Marker::Respawn { .. } => respawns += 1,
                    _ => {}
                }
            }
            previous = Some(step);
        }
        let rewarded = steps.iter().filter(|s| s.reward != 0).count();
        assert_eq!(pickups, rewarded);
        assert!(rewarded > 0 && respawns > 0, "{rewarded} pickups, {respawns} respawns");
        let first = step_markers(None, &steps[0], &rewards);
        assert_eq!(first, [Marker::Step(steps[0].clone())]);
        assert!(first[0].to_text().starts_with(r#"{"event":"step","step":0,"t_s":0.0,"#));
    }

    #[test]
    fn a_marker_that_is_not_ours_says_why() {
        assert!(Marker::parse("stimulus 4").is_err());
        assert!(Marker::parse(r#"{"event":"blink"}"#).unwrap_err().contains("blink"));
    }
}
