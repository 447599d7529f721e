//! What replay, training, evaluation and export read from an opened session: the
//! episode as a legacy recording, the observer's timeline, the reward events placed on
//! the reaction clock, and pooled feature frames.
//!
//! The reaction clock is the first segment's OpenFace `timestamp`; events shown at
//! session time `t` happened at reaction time `t - offset`. Frames of later segments
//! (OpenFace restarted) are moved onto it by the difference of the offsets.

use serde::Serialize;

use super::error::SessionError;
use super::format::{EpisodeOrigin, META_FILE, Status, TIMELINE_FILE, Task};
use super::open::Session;
use super::segment::{LIVE_DELAY_S, ReactionSegment};
use crate::reactions::annotations::Annotations;
use crate::reactions::features::{FeatureExtractor, PooledFrame, Stride};
use crate::reactions::openface::Frame;
use crate::robotaxi::episode::{Summary, observer_timeline};
use crate::robotaxi::record::{RecordedStep, Recording, StatValue};
use crate::robotaxi::statistics::Behaviour;
use crate::robotaxi::{Action, ObjectKind};
use crate::study::protocol::StudyAgent;
use crate::timeline::Timeline;

/// Why robot sorting sessions are not training data.
const SORTING_UNTRAINABLE: &str = "it is a robot sorting session: the mapping trains on Robotaxi \
     sessions (the paper tests it on the robot task)";

/// A non-zero reward the observer was shown.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RewardEvent {
    pub step: usize,
    /// When it was shown, on the session clock.
    pub session_s: f64,
    /// The same moment on the reaction clock; `None` when the reactions cannot be placed.
    pub reaction_s: Option<f64>,
    pub value: i32,
    /// The object the bus reached.
    pub object: Option<ObjectKind>,
}

/// Everything training needs of one session.
#[derive(Debug, Clone)]
pub struct TrainingEpisode {
    pub participant: String,
    /// The session's name: unique within its sessions folder.
    pub session: String,
    /// The episode shown (several sessions may show the same one).
    pub episode: String,
    /// Whether the reactions are simulated (results must say so).
    pub simulated: bool,
    pub stride: Stride,
    /// Pooled frames in time order, timestamps on the reaction clock.
    pub frames: Vec<PooledFrame>,
    /// The reward events; every one has its `reaction_s`.
    pub events: Vec<RewardEvent>,
    /// Gesture intervals on the reaction clock, if the session was annotated.
    pub annotations: Option<Annotations>,
}

/// How much of an episode its reactions cover: the steps and the reward events shown
/// while a reaction segment was running.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Coverage {
    pub steps: usize,
    pub steps_covered: usize,
    pub rewards: usize,
    pub rewards_covered: usize,
}

impl Coverage {
    /// The coverage of `shown` (each step after the initial field: when it was shown on
    /// the reaction clock, and its reward) by the reaction time `spans` (first and last
    /// frame of each segment, on the same clock).
    pub fn of(shown: impl IntoIterator<Item = (f64, i32)>, spans: &[(f64, f64)]) -> Self {
        let mut coverage = Self { steps: 0, steps_covered: 0, rewards: 0, rewards_covered: 0 };
        for (time_s, reward) in shown {
            let covered = spans.iter().any(|&(first, last)| (first..=last).contains(&time_s));
            coverage.steps += 1;
            coverage.steps_covered += usize::from(covered);
            if reward != 0 {
                coverage.rewards += 1;
                coverage.rewards_covered += usize::from(covered);
            }
        }
        coverage
    }

    /// Whether no step at all was shown while reactions were recorded.
    pub fn is_none(&self) -> bool {
        self.steps > 0 && self.steps_covered == 0
    }

    /// Whether some steps or reward events were shown outside the reactions.
    pub fn is_partial(&self) -> bool {
        self.steps_covered < self.steps || self.rewards_covered < self.rewards
    }
}

impl std::fmt::Display for Coverage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let share = |part: usize, whole: usize| {
            if whole == 0 { 100.0 } else { 100.0 * part as f64 / whole as f64 }
        };
        write!(
            f,
            "the reactions cover {} of {} steps ({:.0} %) and {} of {} reward events ({:.0} %)",
            self.steps_covered,
            self.steps,
            share(self.steps_covered, self.steps),
            self.rewards_covered,
            self.rewards,
            share(self.rewards_covered, self.rewards)
        )
    }
}

impl TrainingEpisode {
    /// `(time on the reaction clock, reward value)` of each event.
    pub fn placed_rewards(&self) -> Vec<(f64, f64)> {
        self.events.iter().filter_map(|e| Some((e.reaction_s?, f64::from(e.value)))).collect()
    }
}

impl Session {
    /// When each step was shown, seconds on the session clock (the initial field first).
    pub fn step_times(&self) -> Vec<f64> {
        self.steps.iter().map(|s| s.t_s).collect()
    }

    /// The legacy blocks of the steps (checked when the session was opened).
    pub fn blocks(&self) -> Vec<RecordedStep> {
        self.steps.iter().filter_map(|s| s.to_block().ok()).collect()
    }

    /// The episode as a legacy recording, with the closing statistics the reference
    /// environment writes (action counts when every action is known, or the played
    /// file's).
    pub fn recording(&self) -> Recording {
        let mut recording = Recording {
            step_limit: self.meta.step_limit,
            steps: self.blocks(),
            statistics: Vec::new(),
            statistics_line: None,
        };
        recording.statistics = self.legacy_statistics(&recording, self.action_counts());
        recording
    }

    /// How often each action was taken, by action index, when it is known.
    fn action_counts(&self) -> Option<[i64; 3]> {
        let actions: Option<Vec<Action>> = self.steps.iter().skip(1).map(|s| s.action).collect();
        match (actions, &self.meta.episode_origin) {
            (Some(actions), _) => Some(
                Action::ALL.map(|action| actions.iter().filter(|&&a| a == action).count() as i64),
            ),
            (None, EpisodeOrigin::Recorded { action_counts, .. }) => *action_counts,
            (None, _) => None,
        }
    }

    fn legacy_statistics(
        &self,
        recording: &Recording,
        action_counts: Option<[i64; 3]>,
    ) -> Vec<(String, StatValue)> {
        let summary = Summary::of(recording, self.meta.robotaxi_rewards());
        let steps = recording.step_count() as i64;
        let int = |name: &str, v: i64| (name.to_owned(), StatValue::Int(v));
        let mut statistics = Vec::new();
        for (index, count) in action_counts.iter().flatten().enumerate() {
            statistics.push(int(&format!("action_counter_{index}"), *count));
        }
        let [passengers, roadblocks, parked_cars] = summary.pickups.map(|n| n as i64);
        let complete = recording.step_count() == self.meta.step_limit as usize;
        let termination = if complete { "timestep_limit_exceeded" } else { "interrupted" };
        statistics.extend([
            int("bad_fruits_eaten", roadblocks),
            int("good_fruits_eaten", passengers),
            int("lava_crossed", parked_cars),
            (
                "mean_reward".to_owned(),
                StatValue::Float(summary.total as f64 / steps.max(1) as f64),
            ),
            int("sum_episode_rewards", summary.total),
            ("termination_reason".to_owned(), StatValue::Text(termination.to_owned())),
            int("timesteps_survived", steps),
        ]);
        statistics
    }

    /// Returns and pickups of the steps shown.
    pub fn summary(&self) -> Summary {
        Summary::of(&self.recording(), self.meta.robotaxi_rewards())
    }

    /// What the observer saw happen, on the session clock.
    pub fn observer_timeline(&self) -> Timeline {
        observer_timeline(&self.recording(), &self.step_times())
    }

    /// The non-zero rewards shown, placed on the reaction clock when possible.
    pub fn reward_events(&self) -> Vec<RewardEvent> {
        let offset = self.offset_s();
        let blocks = self.blocks();
        self.steps
            .iter()
            .enumerate()
            .skip(1)
            .filter(|(_, step)| step.reward != 0)
            .map(|(index, step)| {
                let object = blocks
                    .get(index)
                    .zip(blocks.get(index - 1))
                    .and_then(|(now, before)| before.field.object_at(now.field.bus().head));
                let object = object.or_else(|| {
                    ObjectKind::ALL
                        .into_iter()
                        .find(|&k| self.meta.robotaxi_rewards().reward(k) == step.reward)
                });
                RewardEvent {
                    step: index,
                    session_s: step.t_s,
                    reaction_s: offset.map(|o| step.t_s - o),
                    value: step.reward,
                    object,
                }
            })
            .collect()
    }

    /// How much of the episode the placed reaction segments cover; `None` when the
    /// reactions cannot be placed in time.
    pub fn coverage(&self) -> Option<Coverage> {
        let first = self.offset_s()?;
        let spans: Vec<(f64, f64)> = self
            .placed_segments()
            .filter_map(|(segment, shift)| {
                let (start, end) = segment.rows.span()?;
                Some((start + shift, end + shift))
            })
            .collect();
        let shown = self.steps.iter().skip(1).map(|step| (step.t_s - first, step.reward));
        Some(Coverage::of(shown, &spans))
    }

    /// Why a session that says it was shown whole is not whole on disk: it holds fewer
    /// steps than `session.json` records (its timeline lost its end).
    fn lost_steps(&self) -> Option<String> {
        if self.meta.status != Status::Complete {
            return None;
        }
        let stated = self.meta.end.as_ref().map_or(self.meta.step_limit as usize, |end| end.steps);
        let held = self.step_count();
        let what = if self.meta.task == Task::Sorting { "samples" } else { "steps" };
        (held < stated).then(|| {
            format!(
                "{META_FILE} says the whole episode was shown ({stated} {what}) but {TIMELINE_FILE} \
                 holds {held}: the rest of the timeline is lost"
            )
        })
    }

    /// Why a recording's reactions say nothing about its episode though they have arrival
    /// times: they did not arrive as they were captured but were already written (a
    /// finished OpenFace file followed, or piped in) and came at once, so only the last
    /// moment of them arrived live. Frames count as live when they arrived within
    /// [`LIVE_DELAY_S`] of the least delayed one of their segment (the live rows',
    /// whichever rows are in use). An episode too short to tell live from late that way
    /// ([`LIVE_DELAY_S`] is a second) is told by the frames' arrivals: those of a file
    /// already written came in a burst, in a fraction of both the episode and the
    /// OpenFace time they stamp.
    fn not_live(&self) -> Option<String> {
        let episode_s = self.steps.last()?.t_s - self.steps.first()?.t_s;
        let (mut frames, mut live_s, mut stamped_s) = (0, 0.0, 0.0);
        let (mut first_arrival, mut last_arrival) = (f64::INFINITY, f64::NEG_INFINITY);
        for arrived in self.segments.iter().filter_map(|s| s.arrived) {
            live_s += arrived.live_s;
            stamped_s += arrived.stamped_s;
            first_arrival = first_arrival.min(arrived.first_arrival_s);
            last_arrival = last_arrival.max(arrived.last_arrival_s);
            frames += arrived.frames;
        }
        let arrived_s = last_arrival - first_arrival;
        let too_little = frames > 0 && episode_s > 4.0 * LIVE_DELAY_S && live_s < episode_s / 4.0;
        let at_once = frames > 0 && arrived_s < episode_s / 4.0 && arrived_s < stamped_s / 4.0;
        (too_little || at_once).then(|| {
            format!(
                "its reactions did not arrive as they were captured: {frames} frames ({stamped_s:.1} \
                 s of OpenFace time) came within {arrived_s:.1} s, {live_s:.1} s of them live, of \
                 a {episode_s:.1} s episode (the lines were written before the recording began: \
                 record while OpenFace writes them)"
            )
        })
    }

    /// Why training leaves the session out by default though it could use it: it was
    /// aborted, or never finalised.
    pub fn incomplete(&self) -> Option<String> {
        let shown = format!("{} of {} steps shown", self.step_count(), self.meta.step_limit);
        match self.meta.status {
            Status::Complete => None,
            Status::Aborted => Some(format!("it was aborted ({shown})")),
            Status::Recording => Some(format!(
                "it was never finalised (status `recording`: the recording was killed; {shown})"
            )),
        }
    }

    /// The segments that can be placed in time, each with the shift that puts its
    /// timestamps on the first segment's reaction clock.
    fn placed_segments(&self) -> impl Iterator<Item = (&ReactionSegment, f64)> {
        let first = self.offset_s();
        self.segments
            .iter()
            .filter_map(move |segment| Some((segment, segment.alignment.offset_s()? - first?)))
    }

    /// Pooled feature frames of every placed segment, on the reaction clock, read
    /// again from the reaction files a line at a time. Each segment is a fresh OpenFace
    /// run, so it gets a fresh extractor.
    pub fn pooled_frames(&self, stride: Stride) -> Result<Vec<PooledFrame>, SessionError> {
        let mut pooled = Vec::new();
        for (segment, shift) in self.placed_segments() {
            let mut extractor = FeatureExtractor::new(stride);
            for frame in segment.frames()? {
                if let Some(mut frame) = extractor.push(&frame?) {
                    frame.timestamp += shift;
                    pooled.push(frame);
                }
            }
        }
        Ok(pooled)
    }

    /// The OpenFace frames of every placed segment, on the reaction clock.
    pub fn placed_frames(&self) -> Result<Vec<Frame>, SessionError> {
        let mut placed = Vec::new();
        for (segment, shift) in self.placed_segments() {
            for frame in segment.frames()? {
                let frame = frame?;
                placed.push(Frame { timestamp: frame.timestamp + shift, ..frame });
            }
        }
        Ok(placed)
    }

    /// The agent that drove the episode, as task-statistic rollouts simulate it: the
    /// seeded agent that played it, or for a recording whose every block names its active
    /// policy (`Agent:`), the study's mixed agent; none for an episode a person drove.
    pub fn behaviour(&self) -> Result<Behaviour, String> {
        match &self.meta.episode_origin {
            EpisodeOrigin::Agent { agent, .. } => Ok(match agent {
                StudyAgent::Mixed => Behaviour::Mixed,
                StudyAgent::Passenger => Behaviour::Fixed { policy: 0 },
                StudyAgent::Roadblock => Behaviour::Fixed { policy: 1 },
                StudyAgent::ParkedCar => Behaviour::Fixed { policy: 2 },
                StudyAgent::Random => Behaviour::Random,
            }),
            EpisodeOrigin::StudyRun { .. } => Ok(Behaviour::Mixed),
            EpisodeOrigin::Recorded { .. } if self.steps.iter().all(|s| s.policy.is_some()) => {
                Ok(Behaviour::Mixed)
            }
            EpisodeOrigin::Recorded { file, .. } => Err(format!(
                "its episode ({file}) does not record the active policy of every step \
                 (`Agent:` lines), so the behaviour policy cannot be simulated"
            )),
            EpisodeOrigin::Driven { .. } => {
                Err("a person drove this episode, so there is no behaviour policy to simulate"
                    .to_owned())
            }
            EpisodeOrigin::Trajectory { .. } => Err(SORTING_UNTRAINABLE.to_owned()),
            EpisodeOrigin::Online { .. } => Err("the belief-driven agent changed its ranking as \
                 it learned from the reactions, so there is no behaviour policy to simulate"
                .to_owned()),
        }
    }

    /// Why the session cannot be trained on, if it cannot.
    pub fn untrainable(&self) -> Option<String> {
        // What the session is comes first: a robot session or a practice drive is never
        // training data, whatever its data hold.
        if self.meta.task == Task::Sorting {
            Some(SORTING_UNTRAINABLE.to_owned())
        } else if matches!(self.meta.episode_origin, EpisodeOrigin::Driven { .. }) {
            Some(
                "it is a practice drive: reactions to one's own driving are not training data"
                    .to_owned(),
            )
        } else if let Some(lost) = self.lost_steps() {
            Some(lost)
        } else if let Some(file) = &self.missing_reactions {
            Some(format!("its reaction file {} is missing", file.display()))
        } else if let Some(late) = self.not_live() {
            Some(late)
        } else if self.frame_count() == 0 {
            Some("it has no reaction frames".to_owned())
        } else if let Some(number) = self.missing_final_rows() {
            Some(format!(
                "its reaction segment {number} has no OpenFace final file (openface-final.csv: \
                 OpenFace ran without -aus or was stopped before its rewrite); --reactions live \
                 trains on the rows as received"
            ))
        } else if let Some(repeated) = self.repeated_segment().transpose() {
            Some(match repeated {
                Ok((later, earlier)) => format!(
                    "its reaction segment {later} repeats the frames of segment {earlier} \
                     (OpenFace's -aus rewrite of its file, or the same video again, read as a \
                     new run): they would be counted twice"
                ),
                Err(error) => {
                    format!(
                        "its reactions cannot be read again: {}",
                        crate::report::one_line(&error)
                    )
                }
            })
        } else {
            match self.coverage() {
                None => Some(
                    "its reactions cannot be placed in time (no arrival times, no offset)"
                        .to_owned(),
                ),
                Some(coverage) if coverage.rewards > 0 && coverage.rewards_covered == 0 => {
                    Some(format!(
                        "none of its reward events falls within its reactions ({coverage}); \
                         check the clock offset"
                    ))
                }
                Some(_) => None,
            }
        }
    }

    /// With the final rows chosen, the first segment (1-based) that has none.
    fn missing_final_rows(&self) -> Option<usize> {
        if self.reaction_rows != super::format::ReactionRows::Final {
            return None;
        }
        self.segments.iter().position(|s| s.final_rows.is_none()).map(|i| i + 1)
    }

    /// A segment (1-based) whose frames repeat, frame number and timestamp, the start of
    /// an earlier one's, and that earlier one: a file read twice, never a new run.
    fn repeated_segment(&self) -> Result<Option<(usize, usize)>, SessionError> {
        let key = |f: &Frame| (f.frame, f.timestamp.to_bits());
        for (later, segment) in self.segments.iter().enumerate().skip(1) {
            for (earlier, before) in self.segments[..later].iter().enumerate() {
                if segment.rows.frames > before.rows.frames
                    || !segment.rows.same_first(&before.rows)
                {
                    continue;
                }
                let mut earlier_frames = before.frames()?;
                let mut repeats = true;
                for frame in segment.frames()? {
                    let earlier_frame = earlier_frames.next().transpose()?;
                    if earlier_frame.map(|f| key(&f)) != Some(key(&frame?)) {
                        repeats = false;
                        break;
                    }
                }
                if repeats {
                    return Ok(Some((later + 1, earlier + 1)));
                }
            }
        }
        Ok(None)
    }

    /// The pooled frames, placed reward events and annotations training needs.
    pub fn training_episode(&self, stride: Stride) -> Result<TrainingEpisode, String> {
        if let Some(reason) = self.untrainable() {
            return Err(format!("{}: {reason}", self.dir.display()));
        }
        Ok(TrainingEpisode {
            participant: self.meta.participant.clone(),
            session: self.meta.id.clone(),
            episode: self.meta.episode.clone(),
            simulated: self.meta.simulated,
            stride,
            frames: self.pooled_frames(stride).map_err(|error| crate::report::one_line(&error))?,
            events: self.reward_events(),
            annotations: self.annotations.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_counts_the_steps_and_rewards_inside_the_reactions() {
        let shown = [(1.0, 0), (2.0, 6), (3.0, 0), (4.0, -1), (9.0, -5)];
        let partial = Coverage::of(shown, &[(0.5, 2.5), (3.5, 4.5)]);
        assert_eq!(
            partial,
            Coverage { steps: 5, steps_covered: 3, rewards: 3, rewards_covered: 2 }
        );
        assert!(partial.is_partial() && !partial.is_none());
        assert_eq!(
            partial.to_string(),
            "the reactions cover 3 of 5 steps (60 %) and 2 of 3 reward events (67 %)"
        );
        assert!(Coverage::of(shown, &[(20.0, 30.0)]).is_none());
        assert!(Coverage::of(shown, &[]).is_none());
        assert!(!Coverage::of(shown, &[(0.0, 10.0)]).is_partial());
    }
}
