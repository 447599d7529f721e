//! The simulated observer (OBSERVER.md): a seeded model of a person watching an agent,
//! writing what OpenFace would and what an annotator would mark.
//!
//! An [`Observer`] is fed the [`Timeline`]'s events as they happen and produces 30 Hz
//! frames; reactions start at or after what triggered them (an event, or an
//! anticipation cue before it), so the same code serves batch generation
//! ([`simulate`]) and real-time pacing (the live source). The CSV carries the events
//! only through the modelled gestures: timing, noise, blinks, drift and tracking
//! losses are drawn from streams the events never touch.
//!
//! `person` holds the persons' parameters and the seeded population; `face` what OpenFace
//! would measure of a face.

mod face;
mod person;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, LogNormal};
use serde::{Deserialize, Serialize};

pub use person::{Difficulty, Person, Population, Preference, UnknownDifficulty};

use self::face::{Face, Performance, waiting_time};
use super::annotations::{Annotations, Channel, Interval};
use super::openface::{CsvWriter, Frame};
use crate::timeline::{EventKind, TimedEvent, Timeline};

/// Frames per second of the simulated camera.
pub const FPS: f64 = 30.0;
/// The most reaction frames one command simulates: 3.6 million, 33 hours of a face at
/// [`FPS`]. Simulated reactions are held in memory as OpenFace text (about 300 bytes a
/// frame) until they are written, a cohort's all at once, so this keeps a command under
/// a gigabyte (90 sessions of 1000 s, 2.7 million frames, peak at 510 MB and write
/// 430 MB). A two-hour session is 216,000 frames; 1000 persons watching three 40-step
/// episodes at the study's pace are about 3 million.
pub const MAX_SIMULATED_FRAMES: f64 = 3.6e6;
/// Bytes of OpenFace text a simulated frame takes, about.
const BYTES_PER_FRAME: usize = 300;
/// Earliest a reaction starts before the event it anticipates (paper Appx. D).
const MAX_ANTICIPATION_S: f64 = 2.8;
/// Half-width of the capture-time jitter on timestamps.
const TIMESTAMP_JITTER_S: f64 = 0.003;

/// The gestures of the annotation scheme (the first 7 annotation channels).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gesture {
    Smile,
    Pout,
    EyebrowRaise,
    EyebrowFrown,
    HeadNod,
    HeadShake,
    EyeRoll,
}

impl Gesture {
    pub const ALL: [Self; 7] = [
        Self::Smile,
        Self::Pout,
        Self::EyebrowRaise,
        Self::EyebrowFrown,
        Self::HeadNod,
        Self::HeadShake,
        Self::EyeRoll,
    ];

    /// The annotation channel that marks this gesture: gestures are the first channels,
    /// in the same order.
    pub fn channel(self) -> Channel {
        Channel::ALL[self as usize]
    }

    /// How an annotator reads the gesture's sentiment, without seeing the agent.
    fn looks_negative(self) -> bool {
        matches!(self, Self::Pout | Self::EyebrowFrown | Self::HeadShake | Self::EyeRoll)
    }
}

/// Independent random streams of one observed session.
#[derive(Debug, Clone, Copy)]
enum Stream {
    /// Whether and how the person reacts to events.
    Reactions = 0,
    /// Per-frame measurement noise, blinks, drift, tracking losses, timestamp jitter.
    Face = 1,
    /// Gestures that have nothing to do with events (spontaneous, and the null level's).
    Background = 2,
    /// The annotator's marking errors.
    Annotator = 3,
}

/// One person watching one episode, frame by frame.
pub struct Observer {
    person: Person,
    reactions: ChaCha8Rng,
    face_rng: ChaCha8Rng,
    background: ChaCha8Rng,
    annotator: ChaCha8Rng,
    face: Face,
    /// Gestures not yet over, in no particular order.
    gestures: Vec<Performance>,
    marks: Vec<Interval>,
    next_spontaneous_s: f64,
    next_null_reaction_s: f64,
    frames: u64,
    last_time_s: f64,
}

impl std::fmt::Debug for Observer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Observer")
            .field("person", &self.person.index)
            .field("frames", &self.frames)
            .field("gestures", &self.gestures.len())
            .finish_non_exhaustive()
    }
}

impl Observer {
    /// The person at the start of a session; `session` tells apart the episodes one
    /// person watches (same person, fresh randomness).
    pub fn new(person: &Person, session: u64) -> Self {
        let seed = person.seed.wrapping_add(session.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let stream = |s: Stream| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(s as u64);
            rng
        };
        let mut face_rng = stream(Stream::Face);
        let mut background = stream(Stream::Background);
        let face = Face::new(person, &mut face_rng);
        let next_spontaneous_s = waiting_time(&mut background, person.spontaneous_per_min);
        let next_null_reaction_s = waiting_time(&mut background, person.null_reactions_per_min);
        Self {
            person: person.clone(),
            reactions: stream(Stream::Reactions),
            face_rng,
            background,
            annotator: stream(Stream::Annotator),
            face,
            gestures: Vec::new(),
            marks: Vec::new(),
            next_spontaneous_s,
            next_null_reaction_s,
            frames: 0,
            last_time_s: 0.0,
        }
    }

    pub fn person(&self) -> &Person {
        &self.person
    }

    /// The nominal time of the next frame, seconds from the episode start.
    pub fn next_time(&self) -> f64 {
        self.frames as f64 / FPS
    }

    /// Lets the person perceive an event (at the latest by its time: reactions start
    /// at `event.time_s` or later). At the null level events are ignored.
    pub fn observe(&mut self, event: &TimedEvent) {
        if self.person.difficulty == Difficulty::Null {
            return;
        }
        let t = event.time_s;
        match event.kind {
            EventKind::Reward { value } => self.react_to_reward(t, value),
            EventKind::Anticipation { value, arrival_s } => {
                self.anticipate(t, value, arrival_s);
            }
            EventKind::PlanChange => {
                if chance(&mut self.reactions, self.person.surprise) {
                    let onset = t + 0.6 * self.latency();
                    let performance =
                        self.perform(Gesture::EyebrowRaise, onset, 0.8, Role::Reactions);
                    self.schedule(vec![performance]);
                }
            }
        }
    }

    fn react_to_reward(&mut self, t: f64, value: f64) {
        if value == 0.0 || !value.is_finite() {
            return;
        }
        let log_magnitude = value.abs().ln().max(0.0);
        let base =
            if value > 0.0 { self.person.react_positive } else { self.person.react_negative };
        if !chance(&mut self.reactions, base * (1.0 + 0.1 * log_magnitude)) {
            return;
        }
        let strength = (1.0 + self.person.magnitude_effect * log_magnitude).clamp(0.5, 3.0);
        let onset = t + self.latency();
        let reaction = self.compose(value > 0.0, strength, onset, Role::Reactions);
        self.schedule(reaction);
    }

    fn anticipate(&mut self, t: f64, value: f64, arrival_s: f64) {
        if value == 0.0 || !chance(&mut self.reactions, self.person.anticipation) {
            return;
        }
        let earliest = t.max(arrival_s - MAX_ANTICIPATION_S);
        let onset =
            if arrival_s > earliest { self.reactions.random_range(earliest..arrival_s) } else { t };
        let reaction = self.compose(value > 0.0, 0.7, onset, Role::Reactions);
        self.schedule(reaction);
    }

    /// Delay from an event to a reaction's onset (log-normal with the person's mean and
    /// spread).
    fn latency(&mut self) -> f64 {
        let mean = self.person.latency_mean_s.max(0.05);
        let sigma2 = (1.0 + (self.person.latency_sd_s / mean).powi(2)).ln();
        let latency = LogNormal::new(mean.ln() - sigma2 / 2.0, sigma2.sqrt())
            .map_or(mean, |d| d.sample(&mut self.reactions));
        latency.clamp(0.15, 4.0)
    }

    /// The gestures of one reaction of the given sign.
    fn compose(
        &mut self,
        positive: bool,
        strength: f64,
        onset: f64,
        role: Role,
    ) -> Vec<Performance> {
        let preferences = if positive {
            self.person.positive_gestures.clone()
        } else {
            self.person.negative_gestures.clone()
        };
        let mut chosen = Vec::with_capacity(3);
        chosen.extend(pick(self.rng(role), &preferences));
        if preferences.len() > 1 && self.rng(role).random_bool(0.35) {
            let rest: Vec<Preference> =
                preferences.iter().copied().filter(|p| !chosen.contains(&p.gesture)).collect();
            chosen.extend(pick(self.rng(role), &rest));
        }
        let smile = if positive {
            self.person.smile_when_positive
        } else {
            self.person.smile_when_negative
        };
        if !chosen.contains(&Gesture::Smile) && chance(self.rng(role), smile) {
            chosen.push(Gesture::Smile);
        }
        let mut performances = Vec::with_capacity(chosen.len());
        for (i, gesture) in chosen.into_iter().enumerate() {
            let delay = if i == 0 { 0.0 } else { self.rng(role).random_range(0.0..0.4) };
            performances.push(self.perform(gesture, onset + delay, strength, role));
        }
        performances
    }

    /// One gesture's time course: 0.3-2 s long, or a micro-expression under 0.5 s.
    fn perform(
        &mut self,
        gesture: Gesture,
        onset_s: f64,
        strength: f64,
        role: Role,
    ) -> Performance {
        let micro = self.person.micro_expressions;
        let expressiveness = self.person.expressiveness;
        let rng = self.rng(role);
        let duration_s = if chance(rng, micro) {
            rng.random_range(0.2..0.45)
        } else {
            (rng.random_range(0.5..1.4) * strength.sqrt()).clamp(0.3, 2.0)
        };
        Performance {
            gesture,
            onset_s,
            duration_s,
            amplitude: expressiveness * strength * rng.random_range(0.7..1.3),
            frequency_hz: rng.random_range(2.0..3.0),
        }
    }

    fn rng(&mut self, role: Role) -> &mut ChaCha8Rng {
        match role {
            Role::Reactions => &mut self.reactions,
            Role::Background => &mut self.background,
        }
    }

    /// Starts a reaction's gestures and records what an annotator would mark of them.
    fn schedule(&mut self, reaction: Vec<Performance>) {
        let visible: Vec<Performance> =
            reaction.iter().copied().filter(|p| self.annotator_sees(p)).collect();
        let mut span: Option<(f64, f64)> = None;
        for performance in &visible {
            let (onset, offset) = self.mark(performance.onset_s, performance.end_s());
            self.marks.push(Interval {
                channel: performance.gesture.channel(),
                onset_s: onset,
                offset_s: offset,
            });
            span = Some(span.map_or((onset, offset), |(a, b)| (a.min(onset), b.max(offset))));
        }
        if let Some((onset, offset)) = span {
            let negative = visible.iter().any(|p| p.gesture.looks_negative());
            let positive =
                visible.iter().any(|p| matches!(p.gesture, Gesture::Smile | Gesture::HeadNod));
            let channel = match (negative, positive) {
                (true, _) => Channel::Negative,
                (false, true) => Channel::Positive,
                (false, false) => Channel::Neutral,
            };
            self.marks.push(Interval { channel, onset_s: onset, offset_s: offset });
        }
        self.gestures.extend(reaction);
    }

    /// Faint gestures go unnoticed, and so do half the micro-expressions.
    fn annotator_sees(&mut self, performance: &Performance) -> bool {
        let faint = match performance.gesture {
            Gesture::HeadNod | Gesture::HeadShake => performance.amplitude < 0.25,
            _ => performance.apex_intensity() < 0.8,
        };
        let micro = performance.duration_s < 0.5;
        let missed = self.annotator.random_bool(0.5);
        !(faint || (micro && missed))
    }

    /// Where the annotator marks a gesture's onset and offset.
    fn mark(&mut self, onset: f64, offset: f64) -> (f64, f64) {
        let onset = onset + self.annotator.random_range(-0.1..0.1);
        let offset = offset + self.annotator.random_range(-0.15..0.15);
        (onset.max(0.0), offset.max(onset.max(0.0)))
    }

    /// Starts background gestures due by time `t`.
    fn start_background(&mut self, t: f64) {
        while self.next_spontaneous_s <= t {
            let onset = self.next_spontaneous_s;
            let preferences = self.person.spontaneous_gestures.clone();
            if let Some(gesture) = pick(&mut self.background, &preferences) {
                let strength = self.background.random_range(0.5..1.2);
                let performance = self.perform(gesture, onset, strength, Role::Background);
                self.schedule(vec![performance]);
            }
            self.next_spontaneous_s +=
                waiting_time(&mut self.background, self.person.spontaneous_per_min);
        }
        while self.next_null_reaction_s <= t {
            let onset = self.next_null_reaction_s;
            let positive = self.background.random_bool(0.5);
            let strength = self.background.random_range(1.0..1.4);
            let reaction = self.compose(positive, strength, onset, Role::Background);
            self.schedule(reaction);
            self.next_null_reaction_s +=
                waiting_time(&mut self.background, self.person.null_reactions_per_min);
        }
    }

    /// The next frame, as OpenFace would measure it.
    pub fn next_frame(&mut self) -> Frame {
        let nominal = self.next_time();
        self.start_background(nominal);
        self.gestures.retain(|g| g.end_s() >= nominal);
        let jitter = self.face_rng.random_range(-TIMESTAMP_JITTER_S..TIMESTAMP_JITTER_S);
        let t = (nominal + jitter).max(self.last_time_s);
        self.frames += 1;
        let frame = self.face.frame(
            &self.person,
            &mut self.face_rng,
            self.frames,
            t,
            1.0 / FPS,
            &self.gestures,
        );
        self.last_time_s = t;
        frame
    }

    /// What the annotator marked, limited to the part of the session recorded so far.
    pub fn annotations(&self) -> Annotations {
        let end = self.last_time_s;
        Annotations::new(
            self.marks
                .iter()
                .filter(|m| m.onset_s <= end)
                .map(|m| Interval { offset_s: m.offset_s.min(end), ..*m })
                .collect(),
        )
    }
}

/// Which stream a gesture's randomness comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Reactions,
    Background,
}

/// True with probability `p`; parameters read from a file may lie outside [0, 1].
fn chance(rng: &mut ChaCha8Rng, p: f64) -> bool {
    rng.random_bool(if p.is_nan() { 0.0 } else { p.clamp(0.0, 1.0) })
}

/// A gesture chosen with probability proportional to its weight.
fn pick(rng: &mut ChaCha8Rng, preferences: &[Preference]) -> Option<Gesture> {
    let total: f64 = preferences.iter().map(|p| p.weight.max(0.0)).sum();
    if !(total > 0.0 && total.is_finite()) {
        return None;
    }
    let mut draw = rng.random_range(0.0..total);
    for preference in preferences {
        draw -= preference.weight.max(0.0);
        if draw < 0.0 {
            return Some(preference.gesture);
        }
    }
    preferences.last().map(|p| p.gesture)
}

/// One simulated session: OpenFace's CSV and the annotator's marks.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// An OpenFace `-aus -pose` CSV (`", "` separated), header included.
    pub csv: String,
    pub annotations: Annotations,
}

/// `person` watches the whole `timeline` (session `session` of theirs), as fast as the
/// machine allows.
pub fn simulate(person: &Person, timeline: &Timeline, session: u64) -> Simulation {
    let mut observer = Observer::new(person, session);
    let frame_count = frames_of(timeline.duration_s).min(MAX_SIMULATED_FRAMES) as usize;
    let mut csv = String::with_capacity(BYTES_PER_FRAME * frame_count + 1000);
    CsvWriter.write_header(&mut csv);
    let mut events = timeline.events.iter().peekable();
    while observer.next_time() <= timeline.duration_s {
        let now = observer.next_time();
        while let Some(event) = events.next_if(|e| e.time_s <= now) {
            observer.observe(event);
        }
        CsvWriter.write_row(&mut csv, &observer.next_frame());
    }
    Simulation { csv, annotations: observer.annotations() }
}

/// The frames [`simulate`] makes of a timeline lasting `duration_s` (infinite for an
/// infinite one).
pub fn frames_of(duration_s: f64) -> f64 {
    duration_s.max(0.0) * FPS + 1.0
}

/// Sessions whose simulated reactions would be more than one command makes
/// ([`MAX_SIMULATED_FRAMES`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{} lasting {} in all would be {:.1} million simulated reaction frames ({FPS} a second); \
     one command simulates at most {:.1} million ({}: they are held in memory as OpenFace \
     text, about {BYTES_PER_FRAME} bytes a frame, until written)",
    crate::report::counted(*.sessions, "session", "sessions"),
    duration_text(*.seconds),
    .frames / 1e6,
    MAX_SIMULATED_FRAMES / 1e6,
    duration_text(MAX_SIMULATED_FRAMES / FPS)
)]
pub struct TooMuchToSimulate {
    pub sessions: usize,
    pub seconds: f64,
    pub frames: f64,
}

/// Refuses sessions lasting `durations_s` (one each) whose reactions together would be
/// more than [`MAX_SIMULATED_FRAMES`], before any is simulated.
pub fn check_simulation_size(
    durations_s: impl IntoIterator<Item = f64>,
) -> Result<(), TooMuchToSimulate> {
    let (sessions, seconds, frames) = durations_s
        .into_iter()
        .fold((0, 0.0, 0.0), |(n, s, f), d| (n + 1, s + d.max(0.0), f + frames_of(d)));
    if frames > MAX_SIMULATED_FRAMES {
        return Err(TooMuchToSimulate { sessions, seconds, frames });
    }
    Ok(())
}

/// Seconds as a person reads them: seconds, minutes or hours.
fn duration_text(seconds: f64) -> String {
    if seconds < 120.0 {
        format!("{seconds:.0} s")
    } else if seconds < 7200.0 {
        format!("{:.0} minutes", seconds / 60.0)
    } else {
        format!("{:.1} hours", seconds / 3600.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reactions::openface::parse_csv;

    #[test]
    fn what_one_command_simulates_is_bounded_in_frames_and_a_two_hour_session_fits() {
        assert_eq!(check_simulation_size([7200.0]), Ok(()));
        assert_eq!(check_simulation_size(vec![40.0 / 1.2; 3000]), Ok(()));
        // `simulate cohort --persons 1 --played 1 --steps 10000 --pace 0.05`.
        let error = check_simulation_size([10_000.0 / 0.05]).unwrap_err();
        assert_eq!(
            error.to_string(),
            "1 session lasting 55.6 hours in all would be 6.0 million simulated reaction frames \
             (30 a second); one command simulates at most 3.6 million (33.3 hours: they are \
             held in memory as OpenFace text, about 300 bytes a frame, until written)"
        );
        let endless = check_simulation_size([f64::INFINITY]).unwrap_err();
        assert!(endless.frames.is_infinite(), "{endless}");
    }

    #[test]
    fn each_gesture_is_marked_by_the_channel_of_its_name() {
        for gesture in Gesture::ALL {
            let name = serde_json::to_value(gesture).unwrap();
            assert_eq!(name, gesture.channel().name(), "{gesture:?}");
        }
    }

    fn timeline(duration_s: f64, events: &[(f64, f64)]) -> Timeline {
        Timeline::new(
            duration_s,
            events
                .iter()
                .map(|&(time_s, value)| TimedEvent { time_s, kind: EventKind::Reward { value } })
                .collect(),
        )
    }

    #[test]
    fn the_same_seed_gives_byte_identical_output() {
        let person = Population::new(11, Difficulty::PaperLike).person(2);
        let episode = timeline(20.0, &[(3.0, 6.0), (8.0, -5.0), (12.0, -1.0)]);
        let a = simulate(&person, &episode, 0);
        let b = simulate(&person, &episode, 0);
        assert_eq!(a, b);
        assert_ne!(a.csv, simulate(&person, &episode, 1).csv, "sessions differ");
    }

    #[test]
    fn the_csv_is_an_ordinary_openface_file() {
        let person = Population::new(5, Difficulty::Easy).person(0);
        let simulation = simulate(&person, &timeline(10.0, &[(2.0, 6.0)]), 0);
        assert!(
            simulation.csv.starts_with("frame, face_id, timestamp, confidence, success, pose_Tx")
        );
        let recording = parse_csv(simulation.csv.as_bytes(), "sim.csv").unwrap();
        assert_eq!(recording.frames.len(), 301);
        assert!(
            recording
                .frames
                .windows(2)
                .all(|w| w[1].timestamp >= w[0].timestamp && w[1].frame == w[0].frame + 1)
        );
        let last = recording.frames.last().unwrap().timestamp;
        assert!((last - 10.0).abs() <= TIMESTAMP_JITTER_S + 1e-9, "{last}");
    }

    #[test]
    fn the_null_level_ignores_the_timeline() {
        let person = Population::new(4, Difficulty::Null).person(1);
        let busy = timeline(30.0, &[(2.0, 6.0), (5.0, -5.0), (9.0, 6.0), (20.0, -1.0)]);
        let quiet = timeline(30.0, &[]);
        let a = simulate(&person, &busy, 0);
        let b = simulate(&person, &quiet, 0);
        assert_eq!(a.csv, b.csv);
        assert_eq!(a.annotations, b.annotations);
        assert!(!a.annotations.intervals.is_empty(), "null persons still gesture");
    }

    #[test]
    fn reactions_start_no_earlier_than_what_triggered_them() {
        let person = Population::new(9, Difficulty::Easy).person(3);
        let mut observer = Observer::new(&person, 0);
        let events = [
            TimedEvent { time_s: 4.0, kind: EventKind::Reward { value: -5.0 } },
            TimedEvent {
                time_s: 5.0,
                kind: EventKind::Anticipation { value: 6.0, arrival_s: 9.0 },
            },
            TimedEvent { time_s: 6.0, kind: EventKind::PlanChange },
        ];
        for event in &events {
            for _ in 0..20 {
                let before = observer.gestures.len();
                observer.observe(event);
                assert!(observer.gestures[before..].iter().all(|g| g.onset_s >= event.time_s));
                if let EventKind::Anticipation { arrival_s, .. } = event.kind {
                    assert!(
                        observer.gestures[before..]
                            .iter()
                            .all(|g| g.onset_s >= arrival_s - MAX_ANTICIPATION_S)
                    );
                }
            }
        }
    }

    #[test]
    fn out_of_range_parameters_from_a_file_do_not_panic() {
        let mut person = Population::new(1, Difficulty::PaperLike).person(0);
        person.react_positive = 7.0;
        person.react_negative = -2.0;
        person.micro_expressions = 1e300;
        person.latency_sd_s = -1.0;
        person.dropout_mean_s = 0.0;
        person.dropouts_per_min = 1e6;
        person.drift_time_s = -5.0;
        person.positive_gestures[0].weight = f64::MAX;
        person.positive_gestures[1].weight = f64::MAX;
        let episode = timeline(3.0, &[(1.0, 6.0), (1.5, -1.0)]);
        let simulation = simulate(&person, &episode, 0);
        assert!(parse_csv(simulation.csv.as_bytes(), "odd.csv").is_ok());
    }

    #[test]
    fn easy_persons_react_with_sign_specific_gestures() {
        let person = Population::new(2, Difficulty::Easy).person(0);
        let mut observer = Observer::new(&person, 0);
        let mut negative = 0;
        for i in 0..50 {
            let before = observer.gestures.len();
            observer.observe(&TimedEvent {
                time_s: f64::from(i) * 5.0,
                kind: EventKind::Reward { value: -5.0 },
            });
            negative +=
                observer.gestures[before..].iter().filter(|g| g.gesture.looks_negative()).count();
        }
        assert!(negative >= 40, "{negative}");
    }
}
