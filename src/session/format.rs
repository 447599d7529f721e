//! The files of a session folder and their serde types (format version 1).
//!
//! ```text
//! session.json        metadata (rewritten atomically when the session is finalised)
//! timeline.jsonl      one JSON object per step shown, the initial field first
//! openface.csv        the reaction lines exactly as received (an OpenFace CSV)
//! arrivals.csv        line,arrival_s,kind for every line of openface.csv (live only)
//! openface-2.csv ...  a new segment after the OpenFace output restarted (live only)
//! openface-final.csv  OpenFace's own final version of a segment's file, byte for byte:
//!                     with -aus it rewrites its CSV at the end with renormalised AU
//!                     values (live only; openface-final-2.csv for segment 2, ...)
//! clock.jsonl         clock-alignment samples, about one per second (live only)
//! annotations.json    gesture intervals (the reactions module's format), optional
//! proxy.jsonl         proxy-test answers, one per line, optional
//! trajectory.csv      robot sorting sessions: the trajectory shown, as its file was
//! table.json          robot sorting sessions: the table it was shown on
//! ```
//!
//! In a robot sorting session `timeline.jsonl` holds one [`ShownSample`] per 40 Hz
//! sample of the trajectory as it was shown, and "steps" are those samples.
//!
//! Times: `t_s` and `arrival_s` are seconds on the session clock (monotonic, 0 when the
//! session started); OpenFace's `timestamp` is seconds on the reaction clock. The
//! clock offset is session time minus reaction time: a reaction stamped `τ` happened at
//! session time `τ + offset_s`.

use serde::{Deserialize, Serialize};

use crate::reactions::observer::{Difficulty, Person};
use crate::robotaxi::field::SIDE;
use crate::robotaxi::record::RecordedStep;
use crate::robotaxi::{Action, Field, Heading, ObjectKind, Point, RewardConfig, RewardMapping};
use crate::sorting::Trajectory;
use crate::sorting::trajectory::SAMPLE_HZ;
use crate::study::protocol::StudyAgent;

use super::clock::ClockEstimate;
use super::plan::ShownEpisode;
use crate::reactions::process::OpenFaceRecord;

/// The session format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
pub const META_FILE: &str = "session.json";
pub const TIMELINE_FILE: &str = "timeline.jsonl";
pub const CLOCK_FILE: &str = "clock.jsonl";
pub const ANNOTATIONS_FILE: &str = "annotations.json";
pub const PROXY_FILE: &str = "proxy.jsonl";
pub const UPDATES_FILE: &str = "updates.jsonl";
pub const TRAJECTORY_FILE: &str = "trajectory.csv";
pub const TABLE_FILE: &str = "table.json";
/// The tool that wrote a session, as stored in it.
pub const TOOL_VERSION: &str = concat!("empathic ", env!("CARGO_PKG_VERSION"));

/// The reaction lines of segment `segment` (1-based).
pub fn openface_file(segment: usize) -> String {
    if segment <= 1 { "openface.csv".to_owned() } else { format!("openface-{segment}.csv") }
}

/// OpenFace's final (post-processed) file of segment `segment`.
pub fn openface_final_file(segment: usize) -> String {
    if segment <= 1 {
        "openface-final.csv".to_owned()
    } else {
        format!("openface-final-{segment}.csv")
    }
}

/// The arrival times of segment `segment`'s lines.
pub fn arrivals_file(segment: usize) -> String {
    if segment <= 1 { "arrivals.csv".to_owned() } else { format!("arrivals-{segment}.csv") }
}

/// What `session.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionMeta {
    pub format_version: u32,
    /// The session's folder name.
    pub id: String,
    pub participant: String,
    pub task: Task,
    /// Which episode was shown (a recording's file stem, or agent and seed).
    pub episode: String,
    /// The study condition, e.g. `observe` or `practice`.
    pub condition: String,
    /// Whether the reactions come from the simulated observer; results on such sessions
    /// must say so.
    pub simulated: bool,
    pub episode_origin: EpisodeOrigin,
    pub reactions: ReactionOrigin,
    /// The face (`face_id`) whose rows are the reactions, in files of several faces;
    /// the other faces' rows stay in the file as received. Absent: face 0.
    #[serde(default, skip_serializing_if = "is_first_face")]
    pub face: u32,
    pub tool_version: String,
    /// When the session started (RFC 3339, UTC); absent for generated sessions.
    pub started_at: Option<String>,
    pub started_unix_ms: Option<u64>,
    /// The Robotaxi rewards (absent for robot sorting, whose rewards are its table's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rewards: Option<RewardConfig>,
    /// Steps of the episode (robot sorting: samples of the trajectory).
    pub step_limit: u32,
    /// The steady pace the episode was shown at, when it was steady.
    pub steps_per_second: Option<f64>,
    pub notes: String,
    pub status: Status,
    /// How the session ended, once it has.
    pub end: Option<EndNote>,
    pub clock: ClockSetting,
    /// The OpenFace the session started itself (`--openface`): its path, version,
    /// arguments, SHA-256 and how it ended.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub openface: Option<OpenFaceRecord>,
}

#[expect(
    clippy::trivially_copy_pass_by_ref,
    reason = "serde's skip_serializing_if passes a reference"
)]
fn is_first_face(face: &u32) -> bool {
    *face == 0
}

/// What a new session shows, for [`SessionMeta::watching`].
struct Watched {
    task: Task,
    episode: String,
    origin: EpisodeOrigin,
    rewards: Option<RewardConfig>,
    step_limit: u32,
    steps_per_second: Option<f64>,
}

impl SessionMeta {
    /// The metadata of a new session of `participant` watching `episode`: condition
    /// `observe`, status `recording`, no start time, pace or notes yet.
    pub fn new(
        participant: &str,
        episode: &ShownEpisode,
        reactions: ReactionOrigin,
        clock: ClockSetting,
    ) -> Self {
        let watched = Watched {
            task: Task::Robotaxi,
            episode: episode.id.clone(),
            origin: episode.origin.clone(),
            rewards: Some(episode.recording.episode_config().rewards),
            step_limit: episode.recording.step_limit,
            steps_per_second: None,
        };
        Self::watching(participant, watched, reactions, clock)
    }

    /// The metadata of a new session of `participant` watching the robot trajectory
    /// `trajectory` (read from `file`), like [`SessionMeta::new`].
    pub fn for_trajectory(
        participant: &str,
        trajectory: &Trajectory,
        file: &str,
        reactions: ReactionOrigin,
        clock: ClockSetting,
    ) -> Self {
        let watched = Watched {
            task: Task::Sorting,
            episode: trajectory.id.clone(),
            origin: EpisodeOrigin::Trajectory { file: file.to_owned() },
            rewards: None,
            step_limit: u32::try_from(trajectory.samples.len()).unwrap_or(u32::MAX),
            steps_per_second: Some(SAMPLE_HZ),
        };
        Self::watching(participant, watched, reactions, clock)
    }

    fn watching(
        participant: &str,
        watched: Watched,
        reactions: ReactionOrigin,
        clock: ClockSetting,
    ) -> Self {
        Self {
            format_version: FORMAT_VERSION,
            id: String::new(),
            participant: participant.to_owned(),
            task: watched.task,
            episode: watched.episode,
            condition: "observe".to_owned(),
            simulated: matches!(reactions, ReactionOrigin::Simulated { .. }),
            episode_origin: watched.origin,
            reactions,
            face: 0,
            tool_version: TOOL_VERSION.to_owned(),
            openface: None,
            started_at: None,
            started_unix_ms: None,
            rewards: watched.rewards,
            step_limit: watched.step_limit,
            steps_per_second: watched.steps_per_second,
            notes: String::new(),
            status: Status::Recording,
            end: None,
            clock,
        }
    }

    /// The Robotaxi rewards; opening a Robotaxi session without them fails, so the
    /// study's are only a fallback for robot sorting sessions, which have none.
    pub fn robotaxi_rewards(&self) -> RewardConfig {
        self.rewards.unwrap_or(RewardConfig::STUDY)
    }
}

/// The task observed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    Robotaxi,
    /// The robot sorting task (SORTING.md).
    Sorting,
}

/// Where the episode shown came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum EpisodeOrigin {
    /// An agent played it with this seed (`robotaxi::episode::seeded_rngs(seed, 0)`).
    Agent { agent: StudyAgent, seed: u64, steps: u32 },
    /// A legacy `.record` file was played back. `action_counts` are the file's
    /// `action_counter_0..2`, kept because an action into a wall cannot be read off the
    /// moves (absent when the file has none).
    Recorded {
        file: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        action_counts: Option<[i64; 3]>,
    },
    /// Episode `episode` of the study's run, regenerated from the authors' seed.
    StudyRun { episode: u32 },
    /// A person drove it with the arrow keys on the field of this seed (practice).
    Driven { seed: u64, steps: u32 },
    /// A robot trajectory file was played back (a copy is in the session).
    Trajectory { file: String },
    /// The belief-driven agent learned online on the field of this seed from the
    /// reactions, with the mapping `model`; `learning` states the update rule and the
    /// agent's share of sampled choices.
    Online { seed: u64, steps: u32, model: String, learning: String },
}

/// Who or what produced the reactions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReactionOrigin {
    /// A live OpenFace CSV followed as it was written.
    Followed { file: String },
    /// OpenFace lines on standard input.
    Stdin,
    /// OpenFace's FeatureExtraction started by the session on `input` (`camera N` or
    /// `video FILE`), its CSV followed; `session.json`'s `openface` says which.
    Started { input: String },
    /// OpenFace rows from an LSL stream (an OpenFace bridge's outlet) named `stream`.
    Lsl { stream: String },
    /// The simulated observer: `person` of the population (seed, difficulty), in its
    /// `session`-th session; `live` when paced in real time during a recording.
    Simulated {
        live: bool,
        population_seed: u64,
        difficulty: Difficulty,
        person: usize,
        session: u64,
        parameters: Box<Person>,
    },
    /// An OpenFace CSV recorded separately and imported.
    Imported { file: String },
}

impl ReactionOrigin {
    /// How the source is named to users; simulated sources always say so.
    pub fn label(&self) -> String {
        match self {
            Self::Followed { file } => format!("OpenFace {file}"),
            Self::Stdin => "OpenFace on standard input".to_owned(),
            Self::Started { input } => format!("OpenFace (started by empathic) on {input}"),
            Self::Lsl { stream } => format!("OpenFace over LSL, stream {stream}"),
            Self::Simulated { population_seed, difficulty, person, .. } => {
                format!(
                    "simulated observer, person {person} (seed {population_seed}, {difficulty})"
                )
            }
            Self::Imported { file } => format!("imported {file}"),
        }
    }
}

/// Which reaction rows of a session are used: the rows as received live (what the
/// agent saw), or OpenFace's final file (its `-aus` rewrite, AU values renormalised).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReactionRows {
    #[default]
    Live,
    Final,
}

impl ReactionRows {
    pub fn name(self) -> &'static str {
        match self {
            Self::Live => "live",
            Self::Final => "final",
        }
    }
}

/// Where the session stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Being recorded, or the recording stopped without finalising (killed).
    Recording,
    /// The whole episode was shown.
    Complete,
    /// Stopped early (quit, signal, or an error); what was recorded is kept.
    Aborted,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Self::Recording => "recording",
            Self::Complete => "complete",
            Self::Aborted => "aborted",
        }
    }
}

/// How a session ended.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EndNote {
    pub reason: String,
    /// Steps shown (the initial field not counted).
    pub steps: usize,
    #[serde(rename = "return")]
    pub total: i64,
}

/// How reaction timestamps map onto the session clock.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case", deny_unknown_fields)]
pub enum ClockSetting {
    /// A known offset (imports with `--offset-ms`, generated sessions).
    Given { offset_s: f64 },
    /// Estimated from the arrival times of the lines, one estimate per segment (filled
    /// in when the session is finalised; readers recompute it from `arrivals.csv`).
    Estimated { segments: Vec<ClockEstimate> },
}

/// One line of `timeline.jsonl`: a step as it was shown.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimelineStep {
    /// 0 for the initial field.
    pub step: usize,
    /// When it was shown, seconds on the session clock.
    pub t_s: f64,
    /// When it was shown, milliseconds since the Unix epoch (live sessions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unix_ms: Option<u64>,
    /// The field after the step: 8 rows of legacy digit codes.
    pub field: Vec<String>,
    /// The action chosen, when known (none for the initial field).
    pub action: Option<Action>,
    pub reward: i32,
    pub end: bool,
    /// Whether the wall rule fired.
    pub punch: bool,
    /// The last wall cell punched so far, `[x, y]`.
    pub wall: Option<[i32; 2]>,
    pub heading: Heading,
    /// The active pseudo-optimal policy (the legacy `Agent:` number).
    pub policy: Option<u8>,
    /// Stage 2: the ranking whose policy chose this step's move (an index into the six
    /// rankings; none for the initial field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ranking: Option<usize>,
    /// Stage 2: the belief over the six rankings after this step's update.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub belief: Option<[f64; 6]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub entropy: Option<f64>,
}

impl TimelineStep {
    /// A step of a legacy block, shown at `t_s`.
    pub fn from_block(
        step: usize,
        block: &RecordedStep,
        action: Option<Action>,
        t_s: f64,
        unix_ms: Option<u64>,
    ) -> Self {
        let field = block
            .field
            .grid()
            .iter()
            .map(|row| row.iter().map(|&code| char::from(b'0' + code)).collect())
            .collect();
        Self {
            step,
            t_s: round_us(t_s),
            unix_ms,
            field,
            action,
            reward: block.reward,
            end: block.end,
            punch: block.punch,
            wall: block.last_punched.map(|p| [p.x, p.y]),
            heading: block.heading,
            policy: block.policy,
            ranking: None,
            belief: None,
            entropy: None,
        }
    }

    /// The legacy block of this step; the error says what is wrong with the field.
    pub fn to_block(&self) -> Result<RecordedStep, String> {
        let side = SIDE as usize;
        let mut grid = [[0_u8; SIDE as usize]; SIDE as usize];
        if self.field.len() != side {
            return Err(format!("the field has {} rows; it needs 8", self.field.len()));
        }
        for (row, (cells, text)) in grid.iter_mut().zip(&self.field).enumerate() {
            if text.len() != side || !text.bytes().all(|b| (b'0'..=b'6').contains(&b)) {
                return Err(format!("field row {} is {text:?}; a row is 8 digits 0 to 6", row + 1));
            }
            for (cell, byte) in cells.iter_mut().zip(text.bytes()) {
                *cell = byte - b'0';
            }
        }
        let field = Field::from_grid(&grid).map_err(|e| format!("bad field: {e}"))?;
        if self.policy.is_some_and(|p| p > 2) {
            return Err(format!("policy {:?} is not 0, 1 or 2", self.policy));
        }
        if let Some(ranking) = self.ranking.filter(|&r| r >= RewardMapping::RANKINGS.len()) {
            return Err(format!("ranking {ranking} is not one of the six (0 to 5)"));
        }
        Ok(RecordedStep {
            field,
            reward: self.reward,
            end: self.end,
            punch: self.punch,
            last_punched: self.wall.map(|[x, y]| Point::new(x, y)),
            heading: self.heading,
            policy: self.policy,
            line: 0,
        })
    }
}

/// One line of a robot sorting session's `timeline.jsonl`: a trajectory sample as it
/// was shown.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShownSample {
    /// The sample's index in the trajectory.
    pub sample: usize,
    /// When it was shown, seconds on the session clock.
    pub t_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unix_ms: Option<u64>,
}

impl ShownSample {
    /// Every sample of `trajectory` shown at its own time, the session clock starting
    /// with the first sample (generated and imported sessions).
    pub fn steady(trajectory: &Trajectory) -> Vec<Self> {
        let samples = trajectory.samples.iter().enumerate();
        samples.map(|(sample, s)| Self { sample, t_s: s.time_s, unix_ms: None }).collect()
    }
}

/// What a line of the reaction stream was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineKind {
    Header,
    Frame,
    /// Could not be used when it arrived (counted, shown, skipped).
    Bad,
}

impl LineKind {
    pub fn name(self) -> &'static str {
        match self {
            Self::Header => "header",
            Self::Frame => "frame",
            Self::Bad => "bad",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        [Self::Header, Self::Frame, Self::Bad].into_iter().find(|k| k.name() == name)
    }
}

/// The header of `arrivals.csv`.
pub const ARRIVALS_HEADER: &str = "line,arrival_s,kind";

/// One row of `arrivals.csv`: when line `line` of the segment's CSV arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrival {
    /// 1-based line of the CSV (the header is line 1).
    pub line: usize,
    pub arrival_s: f64,
    pub kind: LineKind,
}

impl Arrival {
    /// The CSV row, with its line ending.
    pub fn to_row(&self) -> String {
        format!("{},{},{}\n", self.line, round_us(self.arrival_s), self.kind.name())
    }

    /// Parses a row (without its line ending).
    pub fn parse(row: &str) -> Result<Self, String> {
        let mut parts = row.trim_end_matches('\r').split(',');
        let (Some(line), Some(arrival), Some(kind), None) =
            (parts.next(), parts.next(), parts.next(), parts.next())
        else {
            return Err(format!("expected `line,arrival_s,kind`, found {row:?}"));
        };
        let line = line.parse().map_err(|_| format!("`{line}` is not a line number"))?;
        let arrival_s = arrival
            .parse::<f64>()
            .ok()
            .filter(|t| t.is_finite())
            .ok_or_else(|| format!("`{arrival}` is not a time in seconds"))?;
        let kind = LineKind::from_name(kind)
            .ok_or_else(|| format!("`{kind}` is not header, frame or bad"))?;
        Ok(Self { line, arrival_s, kind })
    }
}

/// One line of `clock.jsonl`: a (arrival, OpenFace timestamp) pair and the running
/// estimate at that moment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClockSample {
    pub segment: usize,
    pub arrival_s: f64,
    pub timestamp_s: f64,
    pub offset_s: f64,
    pub spread_s: f64,
}

/// One line of `updates.jsonl`: a pickup taken into the belief of a session that
/// learned online, with what the mapping read in its reaction window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeliefUpdateLine {
    /// The step of the pickup.
    pub step: usize,
    /// When it was taken into the belief (its window complete), on the session clock.
    pub t_s: f64,
    /// The mapping's `[P(-5), P(-1), P(+6)]` on its window.
    pub probabilities: [f64; 3],
}

/// One line of `proxy.jsonl`: a proxy's ranking of the objects after a masked replay.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProxyAnswer {
    pub proxy: String,
    /// The three objects, highest reward first.
    pub ranking: [ObjectKind; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unix_ms: Option<u64>,
    /// The colour each object type was shown in (passenger, roadblock, parked car),
    /// when the answer was entered in the masked replay.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colours: Option<[MaskColour; 3]>,
}

/// An anonymous colour a proxy test shows an object type in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MaskColour {
    Blue,
    Orange,
    Violet,
}

impl MaskColour {
    pub const ALL: [Self; 3] = [Self::Blue, Self::Orange, Self::Violet];

    pub fn name(self) -> &'static str {
        match self {
            Self::Blue => "blue",
            Self::Orange => "orange",
            Self::Violet => "violet",
        }
    }

    /// The colour's initial: its key, and its symbol where colour cannot be shown.
    pub fn initial(self) -> char {
        match self {
            Self::Blue => 'b',
            Self::Orange => 'o',
            Self::Violet => 'v',
        }
    }
}

impl ProxyAnswer {
    /// Whether the ranking names each object once.
    pub fn is_valid(&self) -> bool {
        ObjectKind::ALL.iter().all(|k| self.ranking.contains(k))
    }
}

/// Rounds to microseconds, so times read well and stay exact enough for any frame rate.
pub fn round_us(seconds: f64) -> f64 {
    (seconds * 1e6).round() / 1e6
}

/// The Unix time in milliseconds of session second `t_s`, in a session started at
/// `started_unix_ms` (when known).
pub fn unix_ms_at(started_unix_ms: Option<u64>, t_s: f64) -> Option<u64> {
    started_unix_ms.map(|start| start.saturating_add((t_s.max(0.0) * 1000.0).round() as u64))
}

/// A Unix time in milliseconds as RFC 3339 UTC, e.g. `2026-03-01T14:05:09.123Z`.
pub fn rfc3339(unix_ms: u64) -> String {
    let days = unix_ms / 86_400_000;
    let ms_of_day = unix_ms % 86_400_000;
    let (year, month, day) = civil_from_days(days);
    let (h, m, s, ms) =
        (ms_of_day / 3_600_000, ms_of_day / 60_000 % 60, ms_of_day / 1000 % 60, ms_of_day % 1000);
    format!("{year:04}-{month:02}-{day:02}T{h:02}:{m:02}:{s:02}.{ms:03}Z")
}

/// Year, month, day of a day count since 1970-01-01 (H. Hinnant's `civil_from_days`).
fn civil_from_days(days: u64) -> (u64, u64, u64) {
    let z = days + 719_468;
    let era = z / 146_097;
    let doe = z % 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + u64::from(month <= 2);
    (year, month, day)
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::robotaxi::episode::play;
    use crate::robotaxi::{Env, EpisodeConfig, MixedAgent};

    #[test]
    fn steps_round_trip_through_json_and_blocks() {
        let env = Env::new(EpisodeConfig::STUDY, ChaCha8Rng::seed_from_u64(3));
        let recording = play(env, MixedAgent::new(ChaCha8Rng::seed_from_u64(4)));
        for (i, block) in recording.steps.iter().enumerate() {
            let step = TimelineStep::from_block(i, block, Some(Action::Left), i as f64 / 1.2, None);
            let json = serde_json::to_string(&step).unwrap();
            let back: TimelineStep = serde_json::from_str(&json).unwrap();
            assert_eq!(back, step);
            assert_eq!(back.to_block().unwrap(), *block);
        }
        let json = serde_json::to_string(&TimelineStep::from_block(
            0,
            &recording.steps[0],
            None,
            0.0,
            Some(5),
        ))
        .unwrap();
        assert!(
            json.starts_with(r#"{"step":0,"t_s":0.0,"unix_ms":5,"field":["66666666","#),
            "{json}"
        );
    }

    #[test]
    fn a_bad_field_says_which_row() {
        let env = Env::new(EpisodeConfig::STUDY, ChaCha8Rng::seed_from_u64(3));
        let block = env.field().clone();
        let first = RecordedStep {
            field: block,
            reward: 0,
            end: false,
            punch: false,
            last_punched: None,
            heading: Heading::North,
            policy: None,
            line: 0,
        };
        let mut step = TimelineStep::from_block(0, &first, None, 0.0, None);
        step.field[2] = "6000x006".into();
        assert!(step.to_block().unwrap_err().contains("field row 3"));
        step.field.pop();
        assert!(step.to_block().unwrap_err().contains("7 rows"));
    }

    #[test]
    fn arrival_rows_round_trip_and_bad_rows_say_why() {
        let row = Arrival { line: 12, arrival_s: 0.123_456_78, kind: LineKind::Bad }.to_row();
        assert_eq!(row, "12,0.123457,bad\n");
        let back = Arrival::parse(row.trim_end()).unwrap();
        assert_eq!((back.line, back.kind), (12, LineKind::Bad));
        assert!(Arrival::parse("12,x,frame").unwrap_err().contains("`x`"));
        assert!(Arrival::parse("12,1.0,odd").unwrap_err().contains("`odd`"));
        assert!(Arrival::parse("12,1.0").is_err());
        assert!(Arrival::parse("12,NaN,frame").is_err());
    }

    #[test]
    fn unix_times_print_as_rfc3339() {
        assert_eq!(rfc3339(0), "1970-01-01T00:00:00.000Z");
        // 2020-11-16 (CoRL 2020) 12:34:56.789 UTC.
        assert_eq!(rfc3339(1_605_530_096_789), "2020-11-16T12:34:56.789Z");
        assert_eq!(rfc3339(951_782_400_000), "2000-02-29T00:00:00.000Z");
    }
}
