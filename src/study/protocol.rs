//! A study file (TOML) describing the paper's protocol (Appx. B.3): instructions, the
//! payout rules, the cosmetic vehicle choice, a practice episode and the observed
//! episodes. Raw serde types are checked into a [`Protocol`]; mistakes name the field.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::robotaxi::EpisodeConfig;
use crate::sorting::{Table, Trajectory};

/// The agents a study can show (besides recorded episodes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StudyAgent {
    Mixed,
    Passenger,
    Roadblock,
    ParkedCar,
    Random,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProtocol {
    name: Option<String>,
    instructions: Option<String>,
    payout: Option<RawPayout>,
    vehicles: Option<Vec<String>>,
    practice: Option<RawPractice>,
    #[serde(default, rename = "episode")]
    episodes: Vec<RawEpisode>,
    #[serde(default, rename = "trajectory")]
    trajectories: Vec<RawTrajectory>,
    steps_per_second: Option<f64>,
    steps: Option<u32>,
    openface: Option<RawOpenFace>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOpenFace {
    binary: Option<PathBuf>,
    camera: Option<u32>,
    video: Option<PathBuf>,
}

/// The OpenFace a study starts for each of its sessions: FeatureExtraction (`binary`,
/// else the command's `--openface` or `$EMPATHIC_OPENFACE`) on a camera or a video.
/// Paths are relative to the study file's folder.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct OpenFaceTable {
    pub binary: Option<PathBuf>,
    pub camera: Option<u32>,
    pub video: Option<PathBuf>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPayout {
    starting_stake: Option<f64>,
    lease_cost: Option<f64>,
    dollars_per_point: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPractice {
    seed: Option<u64>,
    enabled: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEpisode {
    record: Option<PathBuf>,
    agent: Option<StudyAgent>,
    seed: Option<u64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTrajectory {
    file: PathBuf,
    table: Option<PathBuf>,
}

/// A robot trajectory shown after the Robotaxi episodes (no lease, no payout), read
/// and checked against its table when the study is read.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrajectoryPlan {
    pub file: PathBuf,
    #[serde(skip_serializing)]
    pub trajectory: Trajectory,
    /// The table it is shown on: `table.json` beside the file unless the study names one.
    #[serde(skip_serializing)]
    pub table: Table,
}

/// What the participant's money does: the paper's $12 stake and $4 lease per episode,
/// with rewards paid in dollars.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Payout {
    pub starting_stake: f64,
    pub lease_cost: f64,
    pub dollars_per_point: f64,
}

impl Payout {
    pub const PAPER: Self = Self { starting_stake: 12.0, lease_cost: 4.0, dollars_per_point: 1.0 };
}

/// One observed episode: a recorded one played back, or an agent playing live.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EpisodePlan {
    Recorded { path: PathBuf },
    Agent { agent: StudyAgent, seed: u64 },
}

/// A checked study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Protocol {
    pub name: String,
    pub instructions: String,
    pub payout: Payout,
    pub vehicles: Vec<String>,
    /// The practice episode's seed, if the study has one.
    pub practice_seed: Option<u64>,
    pub episodes: Vec<EpisodePlan>,
    /// Robot sorting trajectories watched after the episodes, in order.
    pub trajectories: Vec<TrajectoryPlan>,
    pub steps_per_second: f64,
    pub config: EpisodeConfig,
    /// The OpenFace to start for each session (`[openface]`), if the study names one.
    pub openface: Option<OpenFaceTable>,
}

/// The paper's instructions to participants (Appx. B.3), used when a study gives none.
pub const PAPER_INSTRUCTIONS: &str = "\
Hello human! Welcome to Robo Valley, an experimental city where humans don't work but \
make money through hiring robots!

You'll start with $12 for hiring Robotaxi, and after each session you will be paid or \
fined according to the performance of the autonomous vehicle.

For each session with a Robotaxi, you begin by choosing an autonomous vehicle to lease. \
The cost to lease one of these vehicles will be $4 each session.

The vehicle earns $6 for every passenger it picks up, but it will be fined $1 each time \
it hits a roadblock and fined $5 each time it hits a parked car.

You will watch the Robotaxi earn money for you, and your reactions to its performance \
will be recorded for research purposes.

You will have a chance to practice driving in this world, but the amount earned during \
the test session won't count towards your final payout.";

/// A study file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    #[error("cannot read the study file {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

impl Protocol {
    /// Reads and checks a study file; episode paths are relative to its folder.
    pub fn read(path: &Path) -> Result<Self, ProtocolError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| ProtocolError::Io { path: path.to_owned(), source })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let invalid = |message| ProtocolError::Invalid { path: path.to_owned(), message };
        let protocol = Self::parse(&text, base).map_err(invalid)?;
        protocol.check_recordings().map_err(invalid)?;
        Ok(protocol)
    }

    /// Reads every recorded episode now, so that a study does not stop at a missing or
    /// broken file when the participant reaches it; names each one that cannot be used.
    fn check_recordings(&self) -> Result<(), String> {
        let problems: Vec<String> = self
            .episodes
            .iter()
            .enumerate()
            .filter_map(|(index, plan)| match plan {
                EpisodePlan::Recorded { path } => crate::robotaxi::record::Recording::read(path)
                    .err()
                    .map(|error| format!("episode {}: {error}", index + 1)),
                EpisodePlan::Agent { .. } => None,
            })
            .collect();
        match problems.as_slice() {
            [] => Ok(()),
            [one] => Err(one.clone()),
            many => Err(format!(
                "{} of its episodes cannot be used:\n  {}",
                many.len(),
                many.join("\n  ")
            )),
        }
    }

    /// Parses and checks study text; relative episode paths are taken from `base`.
    pub fn parse(text: &str, base: &Path) -> Result<Self, String> {
        let raw: RawProtocol = toml::from_str(text).map_err(|e| e.to_string())?;
        raw.check(base)
    }
}

fn non_negative(value: Option<f64>, default: f64, field: &str) -> Result<f64, String> {
    let value = value.unwrap_or(default);
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(format!("{field} = {value} must be a non-negative number"))
    }
}

impl RawProtocol {
    fn check(self, base: &Path) -> Result<Protocol, String> {
        let payout = self.payout.unwrap_or(RawPayout {
            starting_stake: None,
            lease_cost: None,
            dollars_per_point: None,
        });
        let payout = Payout {
            starting_stake: non_negative(
                payout.starting_stake,
                Payout::PAPER.starting_stake,
                "payout.starting_stake",
            )?,
            lease_cost: non_negative(
                payout.lease_cost,
                Payout::PAPER.lease_cost,
                "payout.lease_cost",
            )?,
            dollars_per_point: non_negative(
                payout.dollars_per_point,
                Payout::PAPER.dollars_per_point,
                "payout.dollars_per_point",
            )?,
        };
        if self.episodes.is_empty() {
            return Err("the study has no [[episode]]; add at least one with `record = \"FILE\"` or `agent = \"mixed\"`".into());
        }
        let episodes = self
            .episodes
            .into_iter()
            .enumerate()
            .map(|(i, e)| e.check(i + 1, base))
            .collect::<Result<Vec<_>, _>>()?;
        let trajectories = self
            .trajectories
            .into_iter()
            .enumerate()
            .map(|(i, t)| t.check(i + 1, base))
            .collect::<Result<Vec<_>, _>>()?;
        let vehicles = self
            .vehicles
            .unwrap_or_else(|| vec!["yellow bus".into(), "green van".into(), "blue cab".into()]);
        if vehicles.is_empty() || vehicles.iter().any(|v| v.trim().is_empty()) {
            return Err("vehicles must list at least one non-empty name".into());
        }
        let steps_per_second =
            self.steps_per_second.unwrap_or(crate::robotaxi::episode::STUDY_STEPS_PER_SECOND);
        if !(steps_per_second.is_finite() && (0.05..=50.0).contains(&steps_per_second)) {
            return Err(format!(
                "steps_per_second = {steps_per_second} must be between 0.05 and 50"
            ));
        }
        let steps = self.steps.unwrap_or(EpisodeConfig::STUDY.steps);
        if !(1..=10_000).contains(&steps) {
            return Err(format!("steps = {steps} must be between 1 and 10000"));
        }
        let openface = self.openface.map(|raw| raw.check(base)).transpose()?;
        let practice = self.practice.unwrap_or(RawPractice { seed: None, enabled: None });
        let practice_seed = practice.enabled.unwrap_or(true).then_some(practice.seed.unwrap_or(0));
        Ok(Protocol {
            name: self.name.unwrap_or_else(|| "Robotaxi study".into()),
            instructions: self.instructions.unwrap_or_else(|| PAPER_INSTRUCTIONS.into()),
            payout,
            vehicles,
            practice_seed,
            episodes,
            trajectories,
            steps_per_second,
            config: EpisodeConfig { steps, ..EpisodeConfig::STUDY },
            openface,
        })
    }
}

impl RawOpenFace {
    fn check(self, base: &Path) -> Result<OpenFaceTable, String> {
        match (self.camera, &self.video) {
            (Some(_), Some(_)) => Err("[openface] names both camera and video: choose one".into()),
            (None, None) => Err("[openface] needs camera = N (0 is the first camera) or \
                                 video = \"FILE\""
                .into()),
            _ => Ok(OpenFaceTable {
                binary: self.binary.map(|b| base.join(b)),
                camera: self.camera,
                video: self.video.map(|v| base.join(v)),
            }),
        }
    }
}

impl RawTrajectory {
    /// The plan, its trajectory read and checked against its table now, so a study
    /// does not stop at a bad file midway and each file is read once.
    fn check(self, number: usize, base: &Path) -> Result<TrajectoryPlan, String> {
        let file = base.join(self.file);
        let table = match self.table {
            Some(table) => base.join(table),
            None => file.with_file_name("table.json"),
        };
        let (trajectory, table) = crate::sorting::load_checked(&file, &table)
            .map_err(|e| format!("trajectory {number}: {e}"))?;
        Ok(TrajectoryPlan { file, trajectory, table })
    }
}

impl RawEpisode {
    fn check(self, number: usize, base: &Path) -> Result<EpisodePlan, String> {
        match (self.record, self.agent) {
            (Some(path), None) => {
                if self.seed.is_some() {
                    return Err(format!(
                        "episode {number}: `seed` goes with `agent`, not with `record`"
                    ));
                }
                Ok(EpisodePlan::Recorded { path: base.join(path) })
            }
            (None, Some(agent)) => {
                Ok(EpisodePlan::Agent { agent, seed: self.seed.unwrap_or(number as u64) })
            }
            (Some(_), Some(_)) => {
                Err(format!("episode {number}: give either `record` or `agent`, not both"))
            }
            (None, None) => Err(format!(
                "episode {number}: needs `record = \"FILE.record\"` or `agent = \"mixed\"`"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER_STUDY: &str = r#"
        name = "CoRL 2020 Robotaxi study"
        [payout]
        starting_stake = 12
        lease_cost = 4
        [[episode]]
        record = "recordings/episode_2.record"
        [[episode]]
        agent = "mixed"
        seed = 7
    "#;

    #[test]
    fn reads_a_study_with_defaults_from_the_paper() {
        let protocol = Protocol::parse(PAPER_STUDY, Path::new("/studies")).unwrap();
        assert_eq!(protocol.payout, Payout::PAPER);
        assert_eq!(
            protocol.episodes[0],
            EpisodePlan::Recorded { path: "/studies/recordings/episode_2.record".into() }
        );
        assert_eq!(protocol.episodes[1], EpisodePlan::Agent { agent: StudyAgent::Mixed, seed: 7 });
        assert_eq!(protocol.practice_seed, Some(0));
        assert!(protocol.instructions.contains("Robo Valley"));
        assert!((protocol.steps_per_second - 1.2).abs() < 1e-12);
    }

    #[test]
    fn mistakes_name_the_field() {
        let cases = [
            ("[[episode]]\nagent = \"mixed\"\nrecrod = \"x\"\n", "recrod"),
            ("[[episode]]\nagent = \"sneaky\"\n", "sneaky"),
            ("[[episode]]\nrecord = \"a\"\nagent = \"mixed\"\n", "episode 1: give either"),
            ("[[episode]]\n", "episode 1: needs"),
            (
                "[payout]\nlease_cost = -4\n[[episode]]\nagent = \"mixed\"\n",
                "payout.lease_cost = -4",
            ),
            ("name = \"x\"\n", "no [[episode]]"),
            ("steps_per_second = 0\n[[episode]]\nagent = \"mixed\"\n", "steps_per_second = 0"),
            ("steps = 0\n[[episode]]\nagent = \"mixed\"\n", "steps = 0"),
            ("vehicles = []\n[[episode]]\nagent = \"mixed\"\n", "vehicles"),
        ];
        for (text, expected) in cases {
            let message = Protocol::parse(text, Path::new(".")).unwrap_err();
            assert!(message.contains(expected), "{text:?} gave {message}");
        }
    }

    #[test]
    fn read_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("study.toml");
        std::fs::write(&path, "name = 3\n").unwrap();
        let message = Protocol::read(&path).unwrap_err().to_string();
        assert!(message.contains("study.toml") && message.contains("name"), "{message}");
    }
}
